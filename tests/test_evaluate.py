"""evaluate: models -> arrays, wall grouping, §8 brightness (exact and sampled), compare,
explain, ground truth, and one frame end to end.

Expected values are computed by hand in the comments. The §8 tests build engine results by
hand (``fake_result``) so they do not depend on the engines.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aclight.engines import EngineResult, VertexDiagnostics, get_engine
from aclight.engines.base import Environment, LightArrays, Options, VertexArrays
from aclight.evaluate import (
    EvaluateError,
    FrameChoiceError,
    WallBrightness,
    SceneAssembler,
    assemble_scene,
    cell_arrays,
    clipped_linear_mean,
    compare,
    diffuse_bytes,
    environment,
    evaluate_frame,
    explain,
    ground_truth,
    group_triangles,
    group_walls,
    colour_offset,
    light_arrays,
    light_heading,
    luminance,
    sampled_triangle_mean,
    triangle_samples,
    wall_brightness,
    wall_brightness_sampled,
)
from aclight.schemas import Cell, Frame, Light, Placement, Vertex

S45 = math.sin(math.pi / 4)


# ----------------------------------------------------------------------------- helpers


def fake_result(color, lit=None, engine="fake") -> EngineResult:
    """An EngineResult holding only what §8 reads (per-vertex colour, and lit)."""
    color = np.asarray(color, dtype=np.float64)
    lit_arr = None if lit is None else np.asarray(lit, dtype=np.float64)
    v = color.shape[0]
    zeros = np.zeros((v, 3))
    return EngineResult(
        engine=engine, color=color, total=color if lit_arr is None else lit_arr, lit=lit_arr,
        fragment_clamp=lit_arr is not None, contributions=np.zeros((v, 0, 3)),
        in_light_sum=np.zeros(0, dtype=bool), light_sum=zeros, light_sum_used=zeros, light_sum_cap=None,
        ambient_term=np.zeros(3), sun_term=zeros, light_set=np.zeros(0, dtype=np.int64),
        diagnostics=VertexDiagnostics(np.zeros(v, bool), np.zeros(v, np.int64), np.zeros(v, bool),
                                      np.isnan(color).any(axis=1)),
    )


def make_light(**over) -> Light:
    base = dict(
        list="static", index=0, address=0x008673A8, type="point", position=(0.0, 0.0, 2.0),
        orientation=(1.0, 0.0, 0.0, 0.0), color=(1.0, 0.5, 0.25), intensity=1.0, falloff=2.0,
        cone_angle=None, cell_id=0x01D90105, distance_sq=None, d3d_light_index=None, d3d=None,
        exact=True, line=10,
    )
    base.update(over)
    return Light(**base)


SQUARE_P = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0)]
SQUARE_T = [(0, 1, 2), (0, 2, 3)]


def box(shared: bool = True):
    """A unit cube: 8 shared corners, or 4 vertices per face (24), 12 triangles."""
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    if shared:
        tris = [t for a, b, c, d in faces for t in ((a, b, c), (a, c, d))]
        return corners, tris
    pos, tris = [], []
    for f in faces:
        base = len(pos)
        pos.extend(corners[list(f)])
        tris += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(pos), tris


# ----------------------------------------------------------------------------- closed form


@pytest.mark.parametrize(
    "values,expected",
    [
        # all below 1: the plain mean (0.2 + 0.5 + 0.9)/3
        ((0.2, 0.5, 0.9), 0.5333333),
        # all above: 1
        ((1.5, 2.0, 3.0), 1.0),
        # one vertex above, f = (2, 0, 0): h = f - 1 = (1, -1, -1), c³/(3(c-a)(c-b)) = 1/12;
        # mean f = 2/3 -> 2/3 - 1/12 = 7/12 (the region f > 1 is the corner u > 1/2: area 1/4,
        # mean of f - 1 there 1/3 -> 1/12)
        ((2.0, 0.0, 0.0), 7 / 12),
        # two above, f = (2, 2, 0): 1 - (1/4)·(1/3) = 11/12
        ((2.0, 2.0, 0.0), 11 / 12),
        # one exactly at the ceiling: nothing clipped, (1 + 0 + 0)/3
        ((1.0, 0.0, 0.0), 1 / 3),
        # §5's D-1 example: (3.2, 0.2, 0.2): h = (2.2, -0.8, -0.8): 2.2³/(3·3·3) = 0.3943704;
        # mean f = 1.2 -> 1.2 - 0.3943704 = 0.8056296
        ((3.2, 0.2, 0.2), 0.8056296),
    ],
)
def test_clipped_mean_hand_values(values, expected):
    assert float(clipped_linear_mean(values)) == pytest.approx(expected, abs=1e-7)


def test_clipped_mean_is_symmetric_and_vectorised():
    f = np.array([[[3.2, 0.2, 0.2], [0.2, 3.2, 0.2]], [[0.2, 0.2, 3.2], [2.0, 0.0, 0.0]]])
    out = clipped_linear_mean(f)
    assert out.shape == (2, 2)
    np.testing.assert_allclose(out.ravel(), [0.8056296, 0.8056296, 0.8056296, 7 / 12], atol=1e-7)


def test_clipped_mean_nan_in_nan_out():
    out = clipped_linear_mean([[np.nan, 0.0, 0.0], [0.5, 0.5, 0.5]])
    assert math.isnan(out[0]) and out[1] == pytest.approx(0.5)


def test_clipped_mean_close_vertex_values_lose_nothing():
    # h = (1e-12, -1e-12, -2e-12) around the ceiling: the mean of min(f, 1) stays ~1 - 0.67e-12
    out = float(clipped_linear_mean([1 + 1e-12, 1 - 1e-12, 1 - 2e-12]))
    assert abs(out - 1.0) < 1e-11


values = st.floats(-2.0, 6.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(f=st.tuples(values, values, values))
def test_clipped_mean_matches_dense_sampling(f):
    exact = float(clipped_linear_mean(f))
    dense = float(sampled_triangle_mean(f, 120 ** 2))
    spread = max(f) - min(f)
    assert abs(exact - dense) <= 1e-4 * (1.0 + spread)
    assert min(min(f), 1.0) - 1e-12 <= exact <= min(np.mean(f), 1.0) + 1e-12  # Jensen: min is concave


def test_sampling_converges_to_the_closed_form():
    f = (3.2, 0.2, 0.2)
    exact = float(clipped_linear_mean(f))
    errors = [abs(float(sampled_triangle_mean(f, n * n)) - exact) for n in (1, 4, 16, 64)]
    assert errors == sorted(errors, reverse=True) and errors[-1] < 1e-3
    # k = 1 is the centroid: the clamp of the mean, min(1.2, 1) = 1
    assert float(sampled_triangle_mean(f, 1)) == pytest.approx(1.0)


def test_triangle_samples_are_an_equal_area_grid():
    w = triangle_samples(9)
    assert w.shape == (9, 3)
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    np.testing.assert_allclose(w.mean(axis=0), [1 / 3] * 3)
    assert (w > 0).all()


def test_triangle_samples_need_a_perfect_square():
    with pytest.raises(EvaluateError, match=r"perfect square.*got 10 \(nearest: 9, 16\)"):
        triangle_samples(10)


# ----------------------------------------------------------------------------- walls


def test_box_has_six_walls():
    pos, tris = box()
    geo = group_triangles(pos, tris, cell_id=0x01D90105)
    assert len(geo.walls) == 6
    assert [w.name for w in geo.walls] == [f"c0105/w{i}" for i in range(6)]
    for w in geo.walls:
        assert w.area == pytest.approx(1.0)
        assert len(w.triangles) == 2


def test_box_with_a_vertex_per_face_corner_has_six_walls():
    pos, tris = box(shared=False)
    assert len(group_triangles(pos, tris).walls) == 6


def test_two_coplanar_disconnected_quads_are_two_walls():
    pos = SQUARE_P + [(x + 3.0, y, z) for x, y, z in SQUARE_P]
    tris = SQUARE_T + [(a + 4, b + 4, c + 4) for a, b, c in SQUARE_T]
    geo = group_triangles(pos, tris)
    assert len(geo.walls) == 2
    assert [w.triangle_rows.tolist() for w in geo.walls] == [[0, 1], [2, 3]]


def test_coplanar_quads_touching_at_a_corner_only_are_two_walls():
    pos = SQUARE_P + [(x + 1.0, y + 1.0, z) for x, y, z in SQUARE_P]  # share the point (1, 1)
    tris = SQUARE_T + [(a + 4, b + 4, c + 4) for a, b, c in SQUARE_T]
    assert len(group_triangles(pos, tris).walls) == 2


def test_duplicated_vertices_are_welded_for_connectivity():
    # the quad's second triangle uses its own copies of the diagonal's ends
    pos = SQUARE_P + [SQUARE_P[0], SQUARE_P[2]]
    assert len(group_triangles(pos, [(0, 1, 2), (4, 5, 3)]).walls) == 1


@pytest.mark.parametrize(
    "lift_m,walls",
    [
        (5e-4, 1),  # 0.5 mm off the seed's plane, 0.04° bend: one wall
        (2e-3, 2),  # 2 mm off (beyond PLANE_OFFSET_M) though only 0.16° bent: two
        (0.125, 2),  # 10° bent: two
    ],
)
def test_bent_quad_splits_only_beyond_the_tolerances(lift_m, walls):
    # the second triangle's far vertex (0, 1) is lifted by lift_m; it is 1/√2 m from the
    # shared diagonal, so the bend is atan(lift·√2)
    pos = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, lift_m)]
    assert len(group_triangles(pos, SQUARE_T).walls) == walls


def test_degenerate_triangle_joins_no_wall():
    geo = group_triangles(SQUARE_P, SQUARE_T + [(0, 1, 1)])
    assert len(geo.walls) == 1 and geo.degenerate_triangles.tolist() == [2]


def test_bad_triangle_index_is_named():
    with pytest.raises(EvaluateError, match=r"triangle 1 = \(0, 2, 9\) indexes past the 4 vertices"):
        group_triangles(SQUARE_P, [(0, 1, 2), (0, 2, 9)])


def test_wall_names_are_stable_by_first_triangle():
    pos, tris = box()
    a = [w.name for w in group_triangles(pos, tris, 0x0105).walls]
    b = [w.triangle_rows.tolist() for w in group_triangles(pos, tris, 0x0105).walls]
    assert a == [f"c0105/w{i}" for i in range(6)]
    assert b == [[0, 1], [2, 3], [4, 5], [6, 7], [8, 9], [10, 11]]


# ----------------------------------------------------------------------------- §8 brightness


def test_vertex_saturated_wall_is_the_area_weighted_mean_of_vertex_means():
    # Triangle A (0,0)(1,0)(1,1): area 0.5; triangle B (0,0)(1,1)(-2,1): edges (1,1), (-2,1),
    # cross = 1·1 - 1·(-2) = 3 -> area 1.5. R at vertices: 0, 0.3, 0.6, 0.9 (vertex 3 = (-2,1)).
    # mean A = (0 + 0.3 + 0.6)/3 = 0.3; mean B = (0 + 0.6 + 0.9)/3 = 0.5
    # wall = (0.5·0.3 + 1.5·0.5)/2 = 0.45
    pos = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (-2.0, 1.0, 0.0)]
    (wall,) = group_triangles(pos, [(0, 1, 2), (0, 2, 3)]).walls
    color = [[0.0, 0.1, 0.0], [0.3, 0.1, 0.0], [0.6, 0.1, 0.0], [0.9, 0.1, 1.0]]
    out = wall_brightness(wall, fake_result(color))
    np.testing.assert_allclose(out.mean_rgb, [0.45, 0.1, 0.25], atol=1e-12)  # blue: (1.5·1/3)/2
    # Y = 0.2126·0.45 + 0.7152·0.1 + 0.0722·0.25 = 0.09567 + 0.07152 + 0.01805 = 0.18524
    assert out.luminance == pytest.approx(0.18524)
    assert out.max_channel == pytest.approx(0.45)
    assert out.saturated_share == pytest.approx(0.25)  # vertex 3's blue channel is 1
    assert out.area == pytest.approx(2.0) and out.method == "exact"


def test_fragment_clamp_wall_mean_is_not_the_clamp_of_the_mean():
    # One triangle, lit R = (3.2, 0.2, 0.2) (§5's torch-corner example).
    # acdream: mean of min(lit, 1) = 0.8056296 (hand value above); retail-style per-vertex
    # saturation: (1 + 0.2 + 0.2)/3 = 0.4666667; clamp of the mean: min(1.2, 1) = 1.
    (wall,) = group_triangles(SQUARE_P[:3], [(0, 1, 2)]).walls
    lit = np.array([[3.2, 0.0, 0.0], [0.2, 0.0, 0.0], [0.2, 0.0, 0.0]])
    acdream = wall_brightness(wall, fake_result(np.minimum(lit, 1.0), lit))
    retail = wall_brightness(wall, fake_result(np.minimum(lit, 1.0)))
    centroid = wall_brightness_sampled(wall, fake_result(np.minimum(lit, 1.0), lit), 1)
    assert acdream.mean_rgb[0] == pytest.approx(0.8056296, abs=1e-7)
    assert retail.mean_rgb[0] == pytest.approx(0.4666667, abs=1e-7)
    assert centroid.mean_rgb[0] == pytest.approx(1.0)
    assert acdream.saturated_share == pytest.approx(1 / 3)


def test_sampled_wall_brightness_approaches_exact():
    (wall,) = group_triangles(SQUARE_P, SQUARE_T).walls
    lit = np.array([[3.2, 0.5, 0.1], [0.2, 1.5, 0.1], [0.2, 0.5, 2.0], [0.9, 0.1, 0.1]])
    res = fake_result(np.minimum(lit, 1.0), lit)
    exact = np.array(wall_brightness(wall, res).mean_rgb)
    coarse = np.array(wall_brightness_sampled(wall, res, 4).mean_rgb)
    fine = np.array(wall_brightness_sampled(wall, res, 100 ** 2).mean_rgb)
    assert np.abs(fine - exact).max() < 1e-4 < np.abs(coarse - exact).max()


def test_nan_vertex_makes_the_wall_undefined():
    (wall,) = group_triangles(SQUARE_P, SQUARE_T).walls
    lit = np.array([[np.nan] * 3, [0.5] * 3, [0.5] * 3, [0.5] * 3])
    out = wall_brightness(wall, fake_result(np.minimum(lit, 1.0), lit))
    assert math.isnan(out.luminance) and out.undefined_vertices == 1
    assert out.saturated_share == 0.0  # over the 3 defined vertices


def test_luminance_weights():
    assert luminance((1.0, 1.0, 1.0)) == pytest.approx(1.0)
    assert luminance((1.0, 0.0, 0.0)) == pytest.approx(0.2126)


# ----------------------------------------------------------------------------- compare


def wb(rgb, wall="c0105/w0", engine="b") -> WallBrightness:
    return WallBrightness(
        wall=wall, cell_id=0x0105, engine=engine, method="exact", samples_per_triangle=None,
        mean_rgb=rgb, luminance=luminance(rgb), max_channel=max(rgb), saturated_share=0.0,
        vertices=3, undefined_vertices=0, area=1.0,
    )


@pytest.mark.parametrize(
    "b,verdict",
    [
        ((0.6, 0.6, 0.6), "blown out"),  # ΔY = +0.1, same grey
        ((0.4, 0.4, 0.4), "too dark"),  # ΔY = -0.1, same grey
        # R + 0.1, G - 0.029726: ΔY = 0.02126 - 0.7152·0.029726 = 0, but R moves 25.5 steps
        ((0.6, 0.470274, 0.5), "hue shifted"),
        # darker and redder: ΔY = 0.2126·0.1 - 0.7152·0.1 = -0.05026; scaled a = 0.44974·(1,1,1)
        # leaves R 0.15 above: both verdicts
        ((0.6, 0.4, 0.5), "too dark, hue shifted"),
        ((0.501, 0.501, 0.501), "matches"),  # ΔY = 0.001 < 1/255
        ((math.nan, 0.5, 0.5), "undefined"),
    ],
)
def test_compare_verdicts(b, verdict):
    (out,) = compare([wb((0.5, 0.5, 0.5), engine="retail")], [wb(b, engine="acdream")])
    assert out.verdict == verdict
    assert out.verdicts == tuple(verdict.split(", "))
    assert out.reference == "retail" and out.engine == "acdream"


def test_a_wall_whose_luminance_matches_but_colour_does_not_never_matches():
    # the hall's c0102/w2 under acdream before Fix D (pinned): retail (155, 99, 155) against
    # acdream (245, 59, 245): ΔY = (0.2126 + 0.0722)·90/255 - 0.7152·40/255 = -0.0116 (-3 steps)
    a, b = (155 / 255, 99 / 255, 155 / 255), (245 / 255, 59 / 255, 245 / 255)
    (out,) = compare([wb(a)], [wb(b)])
    assert out.verdict == "too dark, hue shifted"
    # and a pure hue change at equal Y: orange and cream torches of §9 scaled to one Y
    orange, cream = np.array((1.0, 0.588, 0.314)), np.array((0.980, 0.843, 0.612))
    cream = cream * luminance(orange) / luminance(cream)
    (same_y,) = compare([wb(tuple(orange))], [wb(tuple(cream))])
    assert abs(same_y.delta_luminance) < 1e-12 and same_y.verdict == "hue shifted"


def test_compare_reports_channels_in_steps_and_cielab():
    (out,) = compare([wb((0.5, 0.5, 0.5))], [wb((0.6, 0.470274, 0.5))])
    assert out.delta_rgb_steps == pytest.approx((25.5, -7.58, 0.0), abs=0.01)
    assert out.colour_offset_steps == pytest.approx(25.5, abs=0.01)  # Y equal: offsets as they are
    assert abs(out.delta_luminance) < 1e-6
    assert out.largest_delta_channel == "R" and out.largest_channel_delta == pytest.approx(0.1)
    assert out.delta_max_channel == pytest.approx(0.1)
    assert math.isnan(out.hue_a_deg)  # a grey has no hue (chroma < 2)
    assert out.delta_e2000 > 1.0
    # sRGB red in CIELAB (D65) is L* 53.24, a* 80.09, b* 67.20: hue atan2(67.20, 80.09) = 40.0°
    (red,) = compare([wb((1.0, 0.0, 0.0))], [wb((1.0, 0.0, 0.0))])
    assert red.hue_a_deg == pytest.approx(40.0, abs=0.05) and red.delta_e2000 == 0.0
    assert red.hue_shift_deg == 0.0 and red.verdict == "matches"


def test_colour_offset_ignores_a_change_of_brightness():
    assert colour_offset((0.2, 0.4, 0.6), (0.1, 0.2, 0.3)) == pytest.approx(0.0, abs=1e-15)
    # b = a/2 plus 0.05 on G: Y_b = 0.5·Y_a + 0.03576; scaled a = a·Y_b/Y_a
    a, b = np.array((0.2, 0.4, 0.6)), np.array((0.1, 0.25, 0.3))
    ya, yb = luminance(a), luminance(b)
    assert colour_offset(a, b) == pytest.approx(np.abs(b - a * yb / ya).max())
    # a black reference: channels as they are
    assert colour_offset((0.0, 0.0, 0.0), (0.0, 0.5, 0.0)) == pytest.approx(0.5)


def test_compare_refuses_different_walls():
    with pytest.raises(EvaluateError, match="missing from b: c0105/w1"):
        compare([wb((0.5,) * 3), wb((0.5,) * 3, wall="c0105/w1")], [wb((0.5,) * 3)])


# ----------------------------------------------------------------------------- models -> arrays


def test_lights_with_missing_or_nonfinite_fields_are_skipped_and_reported():
    lights = [
        make_light(),
        make_light(index=1, intensity=None, line=20),
        make_light(index=2, falloff=math.nan, line=30),
        make_light(list="dynamic", index=0, type="directional", orientation=None, line=40),
        make_light(list="dynamic", index=1, color=(1.0, 1.0, 1.0), intensity=2.25, falloff=10.0),
    ]
    conv = light_arrays(lights)
    assert len(conv.lights) == 2
    assert [(r.list, r.index) for r in conv.refs] == [("static", 0), ("dynamic", 1)]
    assert conv.lights.is_dynamic.tolist() == [False, True]
    codes = [(d.code, d.line) for d in conv.skipped]
    assert codes == [("light-missing-field", 20), ("light-non-finite", 30), ("light-missing-field", 40)]
    assert "intensity" in conv.skipped[0].message and "orientation" in conv.skipped[2].message


def test_directional_heading_is_the_frames_turned_y_axis():
    # 90° about x: +y -> +z
    np.testing.assert_allclose(light_heading((S45, S45, 0.0, 0.0)), (0.0, 0.0, 1.0), atol=1e-12)
    conv = light_arrays([make_light(type="directional", orientation=(S45, S45, 0.0, 0.0))])
    np.testing.assert_allclose(conv.lights.heading[0], (0.0, 0.0, 1.0), atol=1e-12)
    assert conv.lights.type.tolist() == [1]


def test_cell_placement_moves_local_into_landblock():
    # 90° about z, origin (10, 20, 0): local (1, 0, 0) -> (10, 21, 0); normal +x -> +y
    cell = Cell(cell_id=0x0105, placement=Placement(origin=(10.0, 20.0, 0.0), rotation=(S45, 0.0, 0.0, S45)),
                vertices=[Vertex(position=(1.0, 0.0, 0.0), normal=(1.0, 0.0, 0.0), diffuse=None)],
                triangles=[], line=5)
    v = cell_arrays(cell)
    np.testing.assert_allclose(v.positions[0], (10.0, 21.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(v.normals[0], (0.0, 1.0, 0.0), atol=1e-12)


def test_cell_without_placement_is_refused():
    cell = Cell(cell_id=0x0105, placement=None, vertices=[], triangles=[], line=5)
    with pytest.raises(EvaluateError, match="has no placement"):
        cell_arrays(cell)


def test_environment_reports_what_it_assumes():
    frame = Frame(index=0, line=1, trigger=None, ambient_color=None, sunlight_valid=True)
    env, notes = environment(frame)
    np.testing.assert_array_equal(env.ambient, 0.0)
    assert not env.sunlight_valid
    assert [n.code for n in notes] == ["ambient-missing", "sun-missing"]


# ----------------------------------------------------------------------------- explain, ground truth


def test_explain_shows_terms_running_sum_and_where_the_clamps_cut():
    # Retail, vertex 0 (N = +z) with three torches each giving its colour c = (1, 0.5, 0.25)
    # (d = 1, s >= 1): bake sum (3, 1.5, 0.75) -> clamp (1, 1, 0.75) -> bytes (255, 255,
    # trunc(191.25) = 191); a hardware light at d = 3, I = 0.3: 0.1; A = 0.2.
    # Final: saturate(1 + 0.3, 1 + 0.3, 191/255 + 0.3) = (1, 1, 1).
    lights = LightArrays.of(
        [[0, 0, 1], [0.6, 0, 0.8], [0, 0.6, 0.8], [0, 0, 3]], [[1, 0.5, 0.25]] * 3 + [[1, 1, 1]],
        [100.0, 100.0, 100.0, 0.3], [4.0, 4.0, 4.0, 10.0], is_dynamic=[False, False, False, True],
    )
    # the triangle's other two vertices sit far out of every light's reach: only A there
    vertices = VertexArrays([[0.0, 0, 0], [40.0, 0, 0], [0.0, 40, 0]], [[0.0, 0, 1]] * 3)
    result = get_engine("retail")(vertices, lights, Environment(ambient=[0.2] * 3))
    (wall,) = group_triangles(vertices.positions, [(0, 1, 2)]).walls
    out = explain(wall, result)
    v, far, _ = out.vertices
    assert far.light_sum_steps == () and far.other_steps == () and far.final_cut == (False, False, False)
    assert [s.row for s in v.light_sum_steps] == [0, 1, 2]
    np.testing.assert_allclose([s.running[0] for s in v.light_sum_steps], [1.0, 2.0, 3.0], atol=1e-9)
    np.testing.assert_allclose(v.light_sum, (3.0, 1.5, 0.75), atol=1e-9)
    np.testing.assert_allclose(v.light_sum_after_cap, (1.0, 1.0, 191 / 255), atol=1e-9)
    assert v.light_sum_cut == (True, True, False)
    assert [s.row for s in v.other_steps] == [3]
    np.testing.assert_allclose(v.other_steps[0].running, (1.3, 1.3, 191 / 255 + 0.3), atol=1e-9)
    assert v.final_cut == (True, True, True) and v.color == (1.0, 1.0, 1.0)
    assert out.vertices_light_sum_cut == 1 and out.vertices_final_cut == 1


def test_ground_truth_counts_equal_channels_and_steps():
    # R1 of test_engines: bytes (14, 7, 3). Captured: vertex 0 exact, vertex 1 R = 15, vertex 2 none.
    lights = LightArrays.of([[0.0, 0, 2]], (1.0, 0.5, 0.25), 1.0, 2.0)
    verts = [Vertex(position=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0), diffuse=0xFF0E0703),
             Vertex(position=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0), diffuse=0xFF0F0703),
             Vertex(position=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0), diffuse=None)]
    cell = Cell(cell_id=0x0105, placement=Placement(origin=(0.0, 0.0, 0.0), rotation=(1.0, 0.0, 0.0, 0.0)),
                vertices=verts, triangles=[], line=1)
    result = get_engine("retail")(cell_arrays(cell), lights, Environment())
    gt = ground_truth(cell, result)
    assert (gt.vertices_compared, gt.vertices_without_diffuse, gt.channels_compared) == (2, 1, 6)
    assert gt.channels_equal == 5 and gt.fraction_equal == pytest.approx(5 / 6)
    assert gt.max_step_difference == 1 and gt.mean_step_difference == pytest.approx(-1 / 6)
    assert gt.worst_vertex == 1


def test_ground_truth_needs_a_bake():
    cell = Cell(cell_id=0x0105, placement=None, vertices=[], triangles=[], line=1)
    with pytest.raises(EvaluateError, match="no bake"):
        ground_truth(cell, fake_result(np.zeros((0, 3)), np.zeros((0, 3)), engine="acdream"))


def test_diffuse_bytes():
    assert diffuse_bytes(0xFF0E0703) == (14, 7, 3)


# ----------------------------------------------------------------------------- one frame


def box_cell(cell_id=0x01D90105, placement=True) -> Cell:
    # a 4 m box around the origin, normals pointing in
    pos, tris = box(shared=False)
    pos = (pos - 0.5) * 4.0
    verts = []
    for f in range(6):
        a, b, c = pos[tris[2 * f][0]], pos[tris[2 * f][1]], pos[tris[2 * f][2]]
        n = -np.cross(b - a, c - a)
        n /= np.linalg.norm(n)
        for i in range(4):
            verts.append(Vertex(position=tuple(pos[4 * f + i]), normal=tuple(n), diffuse=None))
    return Cell(cell_id=cell_id, placement=Placement(origin=(50.0, 50.0, 0.0), rotation=(1.0, 0.0, 0.0, 0.0))
                if placement else None, vertices=verts, triangles=tris, line=100)


def test_evaluate_frame_end_to_end():
    frame = Frame(
        index=0, line=1, trigger="DrawEnvCell", ambient_color=(0.2, 0.2, 0.2), sunlight_valid=False,
        lights=[make_light(position=(51.0, 50.0, 0.5), color=(1.0, 0.588, 0.314), intensity=100.0, falloff=4.0),
                make_light(list="dynamic", index=0, position=(50.0, 50.0, 1.0), color=(1.0, 1.0, 1.0),
                           intensity=2.25, falloff=10.0),
                make_light(index=5, intensity=None, line=77)],
        cells=[box_cell(), box_cell(0x01D90106, placement=False)],
    )
    ev = evaluate_frame(frame)
    assert ev.engines == ("retail", "acdream", "acdream-fixd", "d3d-naive")
    assert len(ev.cells) == 1
    for engine in ev.engines:
        walls = ev.brightness(engine)
        assert [w.wall for w in walls] == [f"c0105/w{i}" for i in range(6)]
        assert all(0.0 <= w.luminance <= 1.0 for w in walls)
    codes = {d.code for d in ev.diagnostics}
    assert {"light-missing-field", "cell-no-placement", "d2-leaked-set"} <= codes
    leak = [d.message for d in ev.diagnostics if d.code == "d2-leaked-set"]
    assert len(leak) == 1 and leak[0].startswith("acdream:") and "D-2 evaluated over" in leak[0]
    assert all(w.range is not None for w in ev.brightness("acdream"))
    assert all(w.range is None for w in ev.brightness("acdream-fixd"))
    comparison = compare(ev.brightness("retail"), ev.brightness("d3d-naive"))
    assert len(comparison) == 6
    assert any("blown out" in c.verdicts for c in comparison)  # the wrong oracle whitens walls
    expl = ev.explain("c0105/w0", "acdream-fixd")
    assert expl.engine == "acdream-fixd" and len(expl.vertices) == 4
    assert len(ev.sampled("acdream", 4)) == 6
    (gt,) = ev.ground_truth()
    assert gt.vertices_without_diffuse == 24 and gt.channels_compared == 0
    with pytest.raises(EvaluateError, match="did you mean 'c0105/w1'"):
        ev.find_wall("c0105/w11")


def test_evaluate_frame_uses_full_cell_ids_when_short_ones_collide():
    frame = Frame(index=0, line=1, trigger=None, ambient_color=(0.2, 0.2, 0.2),
                  cells=[box_cell(0x01D90105), box_cell(0x01DA0105)])
    ev = evaluate_frame(frame, engines=["retail"])
    names = [w.wall for w in ev.brightness("retail")]
    assert names[0] == "c01d90105/w0" and names[6] == "c01da0105/w0"


def test_evaluate_frame_names_an_unknown_engine():
    frame = Frame(index=0, line=1, trigger=None)
    with pytest.raises(Exception, match="did you mean 'retail'"):
        evaluate_frame(frame, engines=["retial"])


def test_evaluate_frame_options_reach_every_engine():
    frame = Frame(index=0, line=1, trigger=None, ambient_color=(0.25, 0.25, 0.25), cells=[box_cell()])
    ev = evaluate_frame(frame, engines=["retail"], options=Options(ambient_byte=False))
    assert ev.brightness("retail")[0].mean_rgb == pytest.approx((0.25, 0.25, 0.25))


def test_group_walls_from_a_cell():
    assert len(group_walls(box_cell()).walls) == 6


def test_directional_light_without_a_rotation_is_skipped():
    conv = light_arrays([make_light(type="directional", orientation=(0.0, 0.0, 0.0, 0.0), line=12),
                         make_light(index=1, orientation=(0.0, 0.0, 0.0, 0.0))])  # a point light needs none
    assert len(conv.lights) == 1 and conv.refs[0].index == 1
    assert [(d.code, d.line) for d in conv.skipped] == [("light-bad-orientation", 12)]


def test_zero_normal_vertex_leaves_acdream_walls_undefined_and_is_reported():
    cell = box_cell()
    verts = list(cell.vertices)
    verts[0] = Vertex(position=verts[0].position, normal=(0.0, 0.0, 0.0), diffuse=None)
    frame = Frame(index=0, line=1, trigger=None, ambient_color=(0.2, 0.2, 0.2),
                  cells=[cell.model_copy(update={"vertices": verts})])
    ev = evaluate_frame(frame, engines=["retail", "acdream-fixd"])
    retail, fixd = ev.brightness("retail"), ev.brightness("acdream-fixd")
    assert all(math.isfinite(w.luminance) for w in retail)  # retail's zero normal glows (§2)
    assert math.isnan(fixd[0].luminance) and fixd[0].undefined_vertices == 1
    assert all(math.isfinite(w.luminance) for w in fixd[1:])
    assert compare(retail, fixd)[0].verdict == "undefined"
    notes = [d.message for d in ev.diagnostics if d.code == "vertex-diagnostics"]
    assert any("acdream-fixd" in m and "1 vertices undefined" in m for m in notes)


def test_scene_assembler_takes_the_latest_dump_of_each_cell_and_the_chosen_lights():
    lights_a = Frame(index=1, line=10, trigger="DrawEnvCell", lights=[make_light()], num_static_lights=1)
    lights_b = Frame(index=3, line=30, trigger="DrawEnvCell", lights=[make_light(index=1)])
    old = box_cell(0x0100)
    new = old.model_copy(update={"line": 40})
    frames = [
        Frame(index=0, line=5, trigger="SetStaticLightingVertexColors", cells=[old]),
        lights_a,
        Frame(index=2, line=20, trigger="SetStaticLightingVertexColors", cells=[box_cell(0x0101)]),
        lights_b,
        Frame(index=4, line=40, trigger="SetStaticLightingVertexColors", cells=[new]),
    ]

    def assembled(index):
        assembler = SceneAssembler("t.log", index)
        for f in frames:
            assembler.add(f)
        return assembler.scene()

    scene, notes = assembled(None)
    # frame 1 is the last to carry the world's light counts, so it beats frame 3
    assert scene.index == 1 and notes == ()
    assert [(c.cell_id, c.line) for c in scene.cells] == [(0x0100, 40), (0x0101, 100)]
    assert assembled(3)[0].index == 3 and assembled(-2)[0].index == 3
    with pytest.raises(FrameChoiceError, match="no frame 5"):
        assembled(5)
    with pytest.raises(FrameChoiceError, match="no frame -6"):
        assembled(-6)
    with pytest.raises(EvaluateError, match="frame 4 holds no lights .frames with lights: 1, 3"):
        assembled(-1)


HALL = Path(__file__).resolve().parent.parent / "aclight" / "data" / "holtburg-meeting-hall.log"


@pytest.mark.skipif(not HALL.exists(), reason="the meeting-hall capture is not in this checkout")
def test_hall_retail_bake_matches_the_captured_bytes():
    # The synthetic hall's vertex colours come from captures/make_hall.py's own float32
    # implementation of §2 (it does not import aclight): the retail engine must give every byte.
    from aclight.parse import read_capture

    scene, _ = assemble_scene(read_capture(HALL))
    truths = evaluate_frame(scene, engines=["retail"]).ground_truth()
    assert len(truths) == 4
    for g in truths:
        assert g.channels_compared > 0 and g.fraction_equal == 1.0 and g.max_step_difference == 0


def test_ciede2000_and_cielab_against_published_values():
    from aclight.colour import colour_difference, lab

    # Sharma, Wu & Dalal's CIEDE2000 test data, pair 1: Lab (50, 2.6772, -79.7751) against
    # (50, 0, -82.7485) is 2.0425; through sRGB the same pair is not reachable exactly, so the
    # published sRGB -> CIELAB (D65) values of the primaries are checked, then ΔE's symmetry
    from basic_colormath import get_delta_e_lab

    assert get_delta_e_lab((50, 2.6772, -79.7751), (50, 0, -82.7485)) == pytest.approx(2.0425, abs=1e-4)
    np.testing.assert_allclose(lab((1.0, 0.0, 0.0)), (53.24, 80.09, 67.20), atol=0.01)
    np.testing.assert_allclose(lab((0.0, 1.0, 0.0)), (87.73, -86.18, 83.18), atol=0.01)
    ab = colour_difference((0.6, 0.4, 0.2), (0.5, 0.45, 0.3))
    ba = colour_difference((0.5, 0.45, 0.3), (0.6, 0.4, 0.2))
    assert ab.delta_e2000 == pytest.approx(ba.delta_e2000) and ab.hue_shift_deg == pytest.approx(-ba.hue_shift_deg)
