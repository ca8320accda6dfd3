"""Evaluation methods of the retail vertex colour: the exact ones against the retail engine
and each other (bit for bit), float32 against exact within a derived error budget, select8
as the 8-light approximation it is, wall-centre as one colour a wall, and the edges (NaN
input, zero normals, d = 0, directional, spot, negative colour, more than 8 dynamic lights).

Sections (§n) refer to docs/lighting-models.md.
"""

from __future__ import annotations

import numpy as np
import pytest

from aclight import methods as me
from aclight import scenegen as sg
from aclight.engines import Environment, LightArrays, Options, retail
from aclight.errors import ChoiceError
from aclight.evaluate import clipped_linear_mean, group_triangles, sampled_triangle_mean
from aclight.scenegen import SceneArrays

EXACT = 1e-12
STEP = 1 / 255
REFERENCE_WARNS = pytest.mark.filterwarnings("ignore:invalid value encountered in matmul:RuntimeWarning")
"""The retail engine itself warns when it turns the edge scene's infinite normal."""
EXACT_METHODS = [name for name, m in me.METHODS.items() if m.exact]
OPTION_SETS = [Options(), Options(quantize=False), Options(diffuse_val=0.6, ambient_byte=False)]


def retail_color(scene: SceneArrays, options: Options = Options()) -> np.ndarray:
    """The reference: ``engines.retail`` run on every cell with the whole light pool."""
    out = np.empty((scene.n_vertices, 3))
    for c in range(scene.n_cells):
        va, _ = scene.cell(c)
        out[scene.vertex_start[c]:scene.vertex_start[c + 1]] = retail(va, scene.lights, scene.env, options).color
    return out


def retail_bake(scene: SceneArrays) -> np.ndarray:
    """Retail's clamped, unquantised bake E per vertex (§2)."""
    out = np.empty((scene.n_vertices, 3))
    for c in range(scene.n_cells):
        va, _ = scene.cell(c)
        out[scene.vertex_start[c]:scene.vertex_start[c + 1]] = retail(
            va, scene.lights, scene.env, Options(quantize=False)).bake
    return out


def rebuild(scene: SceneArrays, **changes) -> SceneArrays:
    fields = {n: getattr(scene, n) for n in ("name", "description", "positions", "normals", "cell_of_vertex",
                                             "cell_ids", "origins", "rotations", "vertex_start", "triangles",
                                             "cell_of_triangle", "lights", "env")}
    fields.update(changes)
    return SceneArrays(**fields)


@pytest.fixture(scope="module")
def hall() -> SceneArrays:
    if not sg.HALL_CAPTURE.is_file():
        pytest.skip("the meeting-hall capture is not in this checkout")
    return sg.hall()


@pytest.fixture(scope="module")
def town() -> SceneArrays:
    return sg.town(1, rooms=5, vertices=5000, lights=40, dynamic=3)


@pytest.fixture(scope="module")
def ladder() -> SceneArrays:
    return sg.ladder(2, cells=12)


@pytest.fixture(scope="module")
def edge_scene(town) -> SceneArrays:
    """The small town with every edge the reference names: a NaN position, an infinite
    normal, zero normals, a static directional light, static and dynamic spots, a light
    with a negative channel, a dynamic light exactly on a vertex (d = 0 in landblock space,
    where the hardware form runs) and 11 dynamic lights in all (only the first 8 take
    slots, §3)."""
    pos = town.positions.copy()
    nrm = town.normals.copy()
    pos[5] = np.nan
    nrm[17, 1] = np.inf
    nrm[[30, 31, 1200]] = 0.0
    on_vertex = pos[400]
    extra = LightArrays.of(
        [pos[100] + [0.0, 0.0, 0.3], pos[200], on_vertex, pos[600] + [0.2, 0.2, 0.2], pos[800] + [0.1, 0.0, 0.5],
         pos[900] + [0.0, 0.3, 0.0], pos[950], pos[1000] + [0.5, 0.0, 0.0], pos[1100] + [0.0, 0.0, 1.0]],
        [[1.0, -0.2, 0.5], [0.3, 0.4, 0.5], [1.0, 1.0, 1.0], [0.2, 0.9, 0.1], [0.9, 0.1, 0.1],
         [0.5, 0.5, 1.0], [0.1, 0.8, 0.2], [0.6, 0.6, 0.6], [1.0, 0.0, 1.0]],
        [100.0, 0.05, 3.0, 2.0, 5.0, 1.0, 0.7, 4.0, 2.0],
        [4.0, 1.0, 8.0, 6.0, 5.0, 4.0, 1.0, 5.0, 6.0],
        type=[0, 1, 0, 2, 0, 1, 0, 0, 0],
        heading=[[0.0, 0.0, 1.0], [0.3, -0.5, 0.8], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0],
                 [0.0, 0.0, -2.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
        is_dynamic=[False, False, True, True, True, True, True, True, True],
    )
    lights = town.lights.concat(extra)
    assert int(lights.is_dynamic.sum()) == 10
    return rebuild(town, positions=pos, normals=nrm, lights=lights)


# ----------------------------------------------------------------------------- exact vs retail


@REFERENCE_WARNS
@pytest.mark.parametrize("options", OPTION_SETS)
@pytest.mark.parametrize("scene_name", ["hall", "town", "ladder", "edge_scene"])
def test_exact_equals_the_retail_engine_per_cell(request, scene_name, options):
    scene = request.getfixturevalue(scene_name)
    # one physics layer and one summation order: the method gives the engine's bits
    got, want = me.exact_color(scene, options), retail_color(scene, options)
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("name", EXACT_METHODS)
@pytest.mark.parametrize("scene_name", ["hall", "town", "ladder", "edge_scene"])
def test_exact_methods_equal_exact_bit_for_bit(request, name, scene_name):
    scene = request.getfixturevalue(scene_name)
    for options in OPTION_SETS:
        np.testing.assert_array_equal(me.get_method(name)(scene, options), me.exact_color(scene, options))


COMPILED = [False, True] if me.use_compiled() else [False]


@pytest.mark.parametrize("compiled", COMPILED)
@pytest.mark.parametrize("block", [1, 7, 64, 10**6])
def test_culled_equals_exact_for_any_blocking(town, block, compiled):
    # one-vertex blocks, short last blocks, blocks bigger than a cell; numpy and compiled
    scene = town.subset([0, 3]) if block == 1 else town
    np.testing.assert_array_equal(me.culled_color(scene, block=block, compiled=compiled), me.exact_color(scene))


def test_exact_tiles_do_not_change_the_sum(town):
    # tiles of 1 vertex and 1 light: the running-sum row carries each vertex's sum on
    scene = town.subset([1, 4])
    np.testing.assert_array_equal(me.exact_color(scene, vertex_tile=1, entry_tile=1), me.exact_color(scene))
    np.testing.assert_array_equal(me.exact_color(scene, vertex_tile=7, entry_tile=3), me.exact_color(scene))


@pytest.mark.skipif(not me.use_compiled(), reason="the pair counts come from the compiled kernel")
def test_culled_skips_most_pairs_on_a_spread_out_scene():
    # the point of culling: in the default town a vertex is in range of ~2 of 300 lights;
    # the kernel evaluates the pairs whose distance is within range (and screens the rest
    # of its block's candidates by distance alone)
    scene = sg.town(0, rooms=8, vertices=8000, lights=120, dynamic=2)
    stats = np.zeros(2, np.int64)
    me.culled(scene, stats=stats)
    dense = scene.n_vertices * len(scene.lights)
    assert stats[0] < 0.1 * dense
    assert stats[0] + stats[1] < 0.3 * dense


# ----------------------------------------------------------------------------- edges


def test_every_method_gives_nan_rows_exactly_for_non_finite_vertices(edge_scene):
    bad = ~(np.isfinite(edge_scene.positions).all(axis=1) & np.isfinite(edge_scene.normals).all(axis=1))
    assert bad.sum() == 2
    for name, method in me.METHODS.items():
        out = method(edge_scene, Options())
        assert out.shape == (edge_scene.n_vertices, 3), name
        np.testing.assert_array_equal(np.isnan(out).any(axis=1), bad, err_msg=name)
        np.testing.assert_array_equal(np.isnan(out).all(axis=1), bad, err_msg=name)
        assert (out[~bad] >= 0).all() and (out[~bad] <= 1).all(), name


def test_a_light_on_the_vertex_adds_nothing():
    # §2: at d = 0, w = 0 fails the strict w > 0; §3 model choice: d = 0 adds 0. One
    # vertex at the origin of an unturned cell, so cell frame = landblock exactly.
    lights = LightArrays.of([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], [1.0, 1.0, 1.0], [100.0, 5.0], [4.0, 4.0],
                            is_dynamic=[False, True])
    scene = sg.assemble("one", "one vertex", [(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]),
                                               np.zeros((0, 3), np.int64))],
                        [(1.0, 0.0, 0.0, 0.0)], [(0.0, 0.0, 0.0)], lights)
    ambient = np.trunc(255 * 0.2 + 0.5) / 255  # §4: A as a byte
    for name in ("exact", "culled", "select8"):
        np.testing.assert_allclose(me.get_method(name)(scene), ambient, atol=EXACT, err_msg=name)
    np.testing.assert_allclose(retail_color(scene), ambient, atol=EXACT)


@REFERENCE_WARNS
def test_zero_normal_glows_in_the_bake_and_takes_no_hardware_light(edge_scene):
    # §2: w = d/3 > 0 for N = 0; §3 model choice: a zero normal adds 0 under hardware lights
    out = me.exact_color(edge_scene, Options(quantize=False))
    ref = retail_color(edge_scene, Options(quantize=False))
    np.testing.assert_allclose(out[[30, 31, 1200]], ref[[30, 31, 1200]], atol=EXACT)


# ----------------------------------------------------------------------------- float32


def test_float32_error_is_its_rounding_plus_at_most_one_byte_boundary(town):
    # Budget. float32 keeps 24 bits (u = 2⁻²⁴ ≈ 6e-8). Coordinates are centred on compact
    # chunks of the cell frame, so |p| ≲ 10 m and, for lights in range, |l| ≲ 17 m: the
    # expanded d² = |p|² − 2p·l + |l|² is off by ~u·(|p|² + |l|²) ≈ 2.4e-5 m², i.e. d by
    # ≲ 3e-6 m where a term is not yet capped (s < 1 needs d ≳ 0.9·R ≈ 4 m at I = 100).
    # There ds/dd ≈ −I·c·(3/d + 1/(R − d))·s ≲ 30 per metre, so a term moves by ≲ 1e-4;
    # the hardware and final sums add a few u. Hence ε (unquantised) ≤ 1e-4, a fortieth
    # of a byte step.
    eps = np.abs(me.float32_color(town, Options(quantize=False)) - me.exact_color(town, Options(quantize=False))).max()
    assert eps <= 1e-4, eps
    # Quantised, trunc(255·E) can move only where E lies within ε of a step k/255 (and ε
    # is far below a step, so by one step at most): |Δ| ≤ 1/255 + ε, and wherever the
    # float32 colour is off by more than its own rounding, exact E sits next to a step.
    got, want = me.float32_color(town), me.exact_color(town)
    delta = np.abs(got - want)
    assert delta.max() <= STEP + eps + 1e-9
    stepped = delta > 2 * eps + 1e-6
    e = retail_bake(town)[stepped]
    distance_to_step = np.abs(e * 255 - np.round(e * 255)) / 255
    assert (distance_to_step <= 2 * eps + 1e-6).all()
    assert stepped.mean() < 0.001


@pytest.mark.parametrize("distances", ["expanded", "direct"])
def test_float32_variants_agree_in_the_cell_frame(town, distances):
    want = me.exact_color(town, Options(quantize=False))
    got = me.float32_color(town, Options(quantize=False), distances=distances, chunk=300, light_tile=7)
    assert np.abs(got - want).max() <= 1e-4


def test_float32_expanded_distances_fail_in_landblock_coordinates(town):
    # The reason for the cell frame: at x ≈ 3000 m, |P|² ≈ 1e7 m² and float32 keeps
    # ~0.6 m² of it, so d² near a wall (~1 m²) is noise; direct differences there lose only
    # the 0.2-0.5 mm position steps.
    want = me.exact_color(town, Options(quantize=False))
    bad = np.abs(me.float32_color(town, Options(quantize=False), frame="landblock") - want).max()
    direct = np.abs(me.float32_color(town, Options(quantize=False), distances="direct", frame="landblock") - want).max()
    assert bad > 0.05
    assert direct < 0.01


def test_float32_handles_the_edges(edge_scene):
    want = me.exact_color(edge_scene, Options(quantize=False))
    got = me.float32_color(edge_scene, Options(quantize=False))
    finite = ~np.isnan(want).any(axis=1)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    assert np.abs(got[finite] - want[finite]).max() <= 1e-4


def test_float32_refuses_unknown_variants(town):
    with pytest.raises(me.MethodError, match="distances"):
        me.float32_color(town, distances="fast")
    with pytest.raises(me.MethodError, match="frame"):
        me.float32_color(town, frame="world")


# ----------------------------------------------------------------------------- select8


def test_select8_holds_up_to_8_lights_and_only_darkens_beyond(ladder):
    exact, s8 = me.exact_color(ladder), me.select8_color(ladder)
    darker_somewhere = False
    for c in range(ladder.n_cells):
        k = c + 1  # room k holds k torches (scenegen.ladder)
        rows = slice(ladder.vertex_start[c], ladder.vertex_start[c + 1])
        if k <= 8:
            # every light that reaches the cell is a candidate, so all are selected; the
            # sum skips only terms that are exactly 0: the same bits
            np.testing.assert_array_equal(s8[rows], exact[rows], err_msg=f"room {k}")
            continue
        # Never brighter: each term is ≥ 0 (min(s·c, c) with s > 0, c ≥ 0; c·I·cos⁺/d),
        # select8's terms are a subset of exact's, summed in the same order, and every
        # later step (float addition of a term ≥ 0, clamp, trunc, + m·A, saturate) is
        # non-decreasing: dropping a term can only lower or keep each channel.
        assert (s8[rows] <= exact[rows]).all(), f"room {k}"
        darker_somewhere |= bool((s8[rows] < exact[rows] - STEP / 2).any())
    assert darker_somewhere, "no room past 8 lights lost any light"


def test_select8_matches_exact_on_town_cells_with_few_candidates(town):
    from aclight.engines.terms import bounding_sphere

    exact, s8 = me.exact_color(town), me.select8_color(town)
    checked = 0
    for c in range(town.n_cells):
        rows = slice(town.vertex_start[c], town.vertex_start[c + 1])
        centre, radius = bounding_sphere(town.positions[rows])
        reach = np.where(town.lights.is_dynamic, 1.5, 1.3) * town.lights.falloff
        candidates = np.linalg.norm(town.lights.position - centre, axis=1) < reach + radius
        if candidates.sum() <= 8:
            checked += 1
            np.testing.assert_array_equal(s8[rows], exact[rows])
        else:
            assert (s8[rows] <= exact[rows]).all()
    assert checked >= 1


# ----------------------------------------------------------------------------- wall-centre


def test_wall_centre_gives_each_wall_one_exact_sample(town):
    out = me.wall_centre_color(town)
    fr = me.scene_frames(town)
    split = me.split_lights(town.lights)
    c = 2
    s, e = town.vertex_start[c], town.vertex_start[c + 1]
    va, tri = town.cell(c)
    geometry = group_triangles(va.transform.points_to_local(va.positions), tri)
    assert len(geometry.walls) == 6  # a box: floor, ceiling, 4 walls
    for wall in geometry.walls:
        colours = out[s + wall.vertex_indices]
        np.testing.assert_array_equal(colours, np.broadcast_to(colours[0], colours.shape))
        # that colour is exact's at the area-weighted centroid with the wall's normal
        corners = town.positions[s:e][wall.triangles]
        centre = (wall.triangle_areas[:, None] * corners.mean(axis=1)).sum(axis=0) / wall.area
        normal = town.normals[s + wall.vertex_indices[0]]
        probe = sg.assemble("probe", "one point", [(va.transform.points_to_local(centre[None]),
                                                    va.transform.vectors_to_local(normal[None]),
                                                    np.zeros((0, 3), np.int64))],
                            [town.rotations[c]], [town.origins[c]], town.lights)
        np.testing.assert_allclose(colours[0], me.exact_color(probe)[0], atol=1e-9)
    assert fr.finite.all() and split.static_point.size == 40


def test_wall_centre_differs_from_exact_across_a_lit_wall(town):
    # one sample a wall loses the gradient a torch paints on the wall behind it
    assert np.abs(me.wall_centre_color(town) - me.exact_color(town)).max() > 0.1


# ----------------------------------------------------------------------------- §8 fragment means


def test_fragment_means_wrap_the_evaluate_formulas():
    rng = np.random.default_rng(0)
    values = rng.uniform(0.0, 2.0, (50, 3, 3))  # (triangle, vertex, channel)
    want = clipped_linear_mean(np.swapaxes(values, 1, 2))
    np.testing.assert_array_equal(me.fragment_mean_exact(values), want)
    np.testing.assert_array_equal(me.fragment_mean_sampled(values, 16),
                                  sampled_triangle_mean(np.swapaxes(values, 1, 2), 16, 1.0))
    # many samples approach the exact clipped mean; the vertex mean (no clamp) is higher
    assert np.abs(me.fragment_mean_sampled(values, 1024) - want).max() < 2e-3
    assert (values.mean(axis=1) >= want - 1e-12).all()
    with pytest.raises(me.MethodError, match="T, 3 vertices, 3 channels"):
        me.fragment_mean_exact(np.zeros((4, 3)))


# ----------------------------------------------------------------------------- registry


def test_registry_records_and_unknown_names(town):
    assert set(me.METHODS) == {"exact", "float32", "float32-checked", "culled", "select8", "wall-centre"}
    assert {n for n, m in me.METHODS.items() if m.exact} == {"exact", "culled"}
    for name, method in me.METHODS.items():
        assert method.name == name and method.summary and method.approximates
    with pytest.raises(ChoiceError, match="did you mean 'culled'"):
        me.get_method("culed")
    np.testing.assert_array_equal(me.get_method("exact")(town), me.exact_color(town, Options()))


def test_methods_follow_the_environment(town):
    # the ambient is the scene's: black ambient lowers every unsaturated vertex by A
    dark = rebuild(town, env=Environment())
    a = np.trunc(255 * 0.2 + 0.5) / 255
    lit, unlit = me.exact_color(town, Options(quantize=False)), me.exact_color(dark, Options(quantize=False))
    open_ = lit < 1.0 - 1e-9
    np.testing.assert_allclose((lit - unlit)[open_], a, atol=1e-12)
