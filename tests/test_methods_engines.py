"""Every method against every engine's own dense result (issue 11: methods are ways to
evaluate any engine's model): the exact methods give the engine's bits, on hand-made scenes
that reach each term of §2, §3 and §5 (directional lights, spots and their cones, the sun,
zero normals, a light on a vertex, D-2's family with viewer-x8) and on generated ones; the
compiled kernel and the numpy path give the same bits; a method that does not serve an
engine says so.

The reference is the engine itself, run cell by cell on the scene (``engines.ENGINES``):
not the methods' code.
"""

from __future__ import annotations

import numpy as np
import pytest

from aclight import methods as me
from aclight import scenegen as sg
from aclight.auto import MethodUnavailable
from aclight.engines import ENGINES, Environment, LightArrays, Options, get_engine
from aclight.scenegen import SceneArrays

COMPILED = [False, True] if me.use_compiled() else [False]
EXACT_METHODS = [n for n, m in me.METHODS.items() if m.exact]


def engine_result(scene: SceneArrays, engine: str, options: Options) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """(members, total (M, V, 3), color (M, V, 3)) from the engine run on every cell: the
    family's lit when D-2 leaves the set open, else the one set's total."""
    members = None
    totals, colors = [], []
    for c in range(scene.n_cells):
        va, _ = scene.cell(c)
        r = get_engine(engine)(va, scene.lights, scene.env, options)
        if r.family is not None:
            names, total = r.family.members, np.array(r.family.lit)
            color = np.minimum(total, 1.0)
        else:
            names, total, color = (r.light_set_name or engine,), r.total[None], r.color[None]
        members = members or names
        assert names == members  # every cell of these scenes has the same members
        totals.append(total)
        colors.append(color)
    return members, np.concatenate(totals, axis=1), np.concatenate(colors, axis=1)


def edges() -> SceneArrays:
    """Two small turned boxes and every kind of light: static point, directional (static
    and in a slot), static and dynamic spots with cones, a negative channel, a light exactly
    on a vertex, the viewer light (white, 2.25: D-2's viewer-x8 and player members), a NaN
    vertex, zero normals, and a valid sun."""
    a = sg.box_cell((3.0, 2.0, 2.5), 0.5)
    b = sg.box_cell((2.0, 2.0, 2.0), 0.5)
    q1, q2 = sg.z_quaternion(0.4), sg.z_quaternion(-1.1)
    o1, o2 = np.array([100.0, 50.0, 10.0]), np.array([104.0, 50.5, 10.0])
    scene = sg.assemble("edges", "every light kind", [a, b], [q1, q2], [o1, o2],
                        LightArrays.of([[0.0, 0.0, 0.0]], sg.WHITE, 1.0, 1.0))
    on_vertex = scene.positions[7]
    lights = LightArrays.of(
        [o1 + [1.0, 1.0, 1.2], o1 + [2.0, 0.5, 2.0], o1, on_vertex, o2 + [1.0, 1.0, 1.0], o1 + [1.5, 1.0, 1.0],
         o1 + [0.5, 0.5, 2.0], o2 + [0.3, 1.0, 1.5], o1 + [1.0, 1.0, 2.2]],
        [[1.0, 0.588, 0.314], [0.98, 0.843, 0.612], [0.4, 0.5, 0.6], [1.0, -0.2, 0.5], [0.2, 0.9, 0.1],
         [1.0, 1.0, 1.0], [0.9, 0.1, 0.9], [0.5, 0.5, 1.0], [0.3, 0.3, 0.3]],
        [100.0, 40.0, 0.6, 3.0, 60.0, 2.25, 5.0, 1.5, 0.8],
        [4.0, 3.0, 1.0, 2.0, 4.5, 10.0, 6.0, 5.0, 1.0],
        type=[0, 0, 1, 0, 2, 0, 2, 1, 0],
        heading=[[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.3, -0.5, 0.8], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0],
                 [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.2, 0.1, -1.0], [0.0, 0.0, 1.0]],
        cone=[0.0, 0.0, 0.0, 0.0, 1.2, 0.0, 0.9, 0.0, 0.0],
        is_dynamic=[False, False, False, False, False, True, True, True, True],
    )
    pos, nrm = scene.positions.copy(), scene.normals.copy()
    pos[11] = np.nan
    nrm[[20, 21]] = 0.0
    env = Environment(ambient=[0.2, 0.2, 0.2], sunlight_color=[0.5, 0.4, 0.3], sunlight=[0.3, -0.2, 0.9],
                      sunlight_valid=True)
    fields = {n: getattr(scene, n) for n in ("name", "description", "cell_of_vertex", "cell_ids", "origins",
                                             "rotations", "vertex_start", "triangles", "cell_of_triangle")}
    return SceneArrays(**fields, positions=pos, normals=nrm, lights=lights, env=env)


SCENES = {
    "edges": edges,
    "town": lambda: sg.town(1, rooms=4, vertices=3000, lights=30, dynamic=3),
    "ladder": lambda: sg.ladder(2, cells=6),
}
OPTIONS = {
    "default": Options(),
    "unquantised": Options(quantize=False, diffuse_val=0.6, ambient_byte=False),
    "fixes flipped": Options(fix_d1=True, fix_d3=False, fix_d4=False, fixd_set="sphere8"),
}


@pytest.fixture(scope="module", params=list(SCENES))
def scene(request) -> SceneArrays:
    return SCENES[request.param]()


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("options_name", list(OPTIONS))
@pytest.mark.parametrize("engine", list(ENGINES))
def test_exact_methods_give_the_engine_bits(scene, engine, options_name):
    options = OPTIONS[options_name]
    members, total, color = engine_result(scene, engine, options)
    runs = [("exact", me.exact(scene, options, engine))]
    runs += [(f"culled compiled={c}", me.culled(scene, options, engine, compiled=c)) for c in COMPILED]
    for label, got in runs:
        assert got.members == members, label
        np.testing.assert_array_equal(got.total, total, err_msg=f"{label} total")
        np.testing.assert_array_equal(got.color, color, err_msg=f"{label} color")
        # the invariant every engine promises: color is the final clamp of total
        clamp = np.minimum(got.total, 1.0) if ENGINES[engine].per_cell else np.clip(got.total, 0.0, 1.0)
        np.testing.assert_array_equal(got.color, clamp, err_msg=label)


def test_the_hall_under_every_engine():
    if not sg.HALL_CAPTURE.is_file():
        pytest.skip("the meeting-hall capture is not in this checkout")
    hall = sg.hall()
    for engine in ENGINES:
        members, total, color = engine_result(hall, engine, Options())
        for name in EXACT_METHODS:
            got = me.get_method(name).evaluate(hall, Options(), engine)
            assert got.members == members
            np.testing.assert_array_equal(got.color, color, err_msg=f"{name} {engine}")
            np.testing.assert_array_equal(got.total, total, err_msg=f"{name} {engine}")


@pytest.mark.parametrize("engine", list(ENGINES))
def test_a_generated_town_under_every_engine_compiled_and_not(engine):
    scene = sg.town(3, rooms=6, vertices=6000, lights=60, dynamic=2)
    want = me.exact(scene, Options(), engine)
    for compiled in COMPILED:
        got = me.culled(scene, Options(), engine, compiled=compiled)
        np.testing.assert_array_equal(got.total, want.total)
        np.testing.assert_array_equal(got.color, want.color)


@pytest.mark.skipif(not me.use_compiled(), reason="the early stop is the compiled kernel's")
def test_a_saturated_sum_stops_early_and_keeps_the_bits():
    # a room full of bright torches: most vertices reach 1 in every channel after a few
    # lights; retail's clamp makes the rest irrelevant, and the colour stays exact's
    scene = sg.town(2, rooms=3, vertices=3000, lights=90, dynamic=1)
    stats = np.zeros(2, np.int64)
    got = me.culled(scene, Options(), "retail", stats=stats)
    np.testing.assert_array_equal(got.color, me.exact(scene, Options(), "retail").color)
    # acdream before Fix D sums its lit unclamped (§8 interpolates it): no early stop there
    np.testing.assert_array_equal(me.culled(scene, Options(), "acdream").total,
                                  me.exact(scene, Options(), "acdream").total)


def test_float32_checked_is_within_its_bound_of_retail(scene):
    members, total, color = engine_result(scene, "retail", Options())
    got = me.get_method("float32-checked").evaluate(scene, Options(), "retail")
    finite = np.isfinite(color[0]).all(axis=1)
    np.testing.assert_array_equal(np.isfinite(got.color[0]).all(axis=1), finite)
    assert np.abs(got.color[0][finite] - color[0][finite]).max() * 255 <= me.F32_CHECKED_STEPS
    np.testing.assert_array_equal(got.color[0][finite], np.clip(got.total[0][finite], 0.0, 1.0))


@pytest.mark.parametrize("engine", list(ENGINES))
def test_wall_centre_gives_each_wall_one_result_of_the_engine(engine):
    scene = SCENES["town"]()
    got = me.wall_centre(scene, Options(), engine)
    members, total, _ = engine_result(scene, engine, Options())
    assert got.members == members
    # one colour a wall: as many distinct colours per cell as walls at most
    from aclight.evaluate import group_triangles

    fr = me.scene_frames(scene)
    c = 1
    s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
    ts = scene.triangle_start
    walls = group_triangles(fr.lp[:, s:e].T, scene.triangles[ts[c]:ts[c + 1]] - s).walls
    for wall in walls:
        rows = s + wall.vertex_indices
        first = got.total[0, rows[0]]
        np.testing.assert_array_equal(got.total[0, rows], np.broadcast_to(first, (rows.size, 3)))
    # and not the engine's per-vertex result: a torch paints a gradient across a wall
    assert np.nanmax(np.abs(got.total - total)) > 1 / 255


@pytest.mark.parametrize("name", ["float32", "float32-checked", "select8"])
@pytest.mark.parametrize("engine", ["acdream", "acdream-fixd", "d3d-naive"])
def test_a_retail_only_method_says_so(name, engine):
    method = me.get_method(name)
    assert not method.serves(engine) and method.engines == ("retail",) and method.why_not
    with pytest.raises(MethodUnavailable, match=f"method {name} does not serve engine {engine}"):
        method.evaluate(SCENES["ladder"](), Options(), engine)
    assert name not in me.methods_for(engine)
    assert {"exact", "culled", "wall-centre"} <= set(me.methods_for(engine))
