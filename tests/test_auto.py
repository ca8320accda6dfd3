"""``auto``: it never exceeds its tolerance, the facts it checks are the scene's, each bound
holds where ``auto`` relies on it (select8 with ≤ 8 lights around every cell, float32-checked
near lights), and ``apply_method`` swaps retail's colours and nothing else.

Errors are read in 8-bit steps of a colour channel: |Δ|·255.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest

from aclight import auto
from aclight import scenegen as sg
from aclight.auto import AutoError, SceneFacts, bounds, choose, estimate_seconds, scene_facts
from aclight.bench import spread_scene
from aclight.engines import LightArrays, Options
from aclight.errors import ChoiceError
from aclight.methods import F32_BAKE_ERROR, F32_CHECKED_STEPS, METHODS, float32_checked_color

SEEDS = (0, 1, 2)
SCENES = ("town", "dungeon", "ladder", "hall", "spread")
INF = float("inf")


def steps(got: np.ndarray, want: np.ndarray) -> float:
    """Worst |Δ| in 8-bit steps over the rows finite in both (NaN rows must agree)."""
    np.testing.assert_array_equal(np.isnan(got).any(axis=1), np.isnan(want).any(axis=1))
    ok = np.isfinite(want).all(axis=1)
    return float(np.abs(got[ok] - want[ok]).max() * 255) if ok.any() else 0.0


def needs_hall():
    if not sg.HALL_CAPTURE.is_file():
        pytest.skip("the meeting-hall capture is not in this checkout")


@functools.lru_cache(maxsize=None)
def scene(name: str, seed: int) -> sg.SceneArrays:
    if name == "town":
        return sg.town(seed, rooms=6, vertices=8000, lights=40)
    if name == "dungeon":
        return sg.dungeon(seed, grid=(3, 3), vertices=20000, lights=120)
    if name == "ladder":
        return sg.ladder(seed, cells=12)
    if name == "hall":
        needs_hall()
        return sg.hall(seed)
    return spread_scene(seed, vertices=8000, lights=40)


@functools.lru_cache(maxsize=None)
def exact(name: str, seed: int, quantize: bool = True) -> np.ndarray:
    return METHODS["exact"](scene(name, seed), Options(quantize=quantize))


def separated(torches: int = 3, extra_in_cell0: int = 0, seed: int = 0) -> sg.SceneArrays:
    """20 box rooms (6 × 6 × 3 m) 40 m apart with ``torches`` each (+ ``extra_in_cell0`` in
    room 0): a torch reaches 3.9 m, a room's selection sphere is 4.5 m across its centre,
    so each room's sphere holds its own torches only. 6840 vertices × 60 lights: well over
    SMALL_SCENE_PAIRS, so the facts are computed."""
    rng = np.random.default_rng(seed)
    size = (6.0, 6.0, 3.0)
    mesh = sg.box_cell(size, 0.8)
    origins = [(40.0 * (k % 5), 40.0 * (k // 5), 0.0) for k in range(20)]
    counts = [torches + (extra_in_cell0 if k == 0 else 0) for k in range(20)]
    pos = np.concatenate([sg.torch_positions(rng, size, n) + np.asarray(o) for n, o in zip(counts, origins)])
    lights = LightArrays.of(pos, sg.CREAM, 100.0, 3.0)
    return sg.assemble("separated", "rooms far apart", [mesh] * 20, [(1.0, 0.0, 0.0, 0.0)] * 20, origins, lights)


# ----------------------------------------------------------------------------- the key property


CHOSEN: set[str] = set()


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", SCENES)
@pytest.mark.parametrize("quantize, tolerance", [(True, 0.5), (False, 0.5), (True, 1.5)])
def test_auto_never_exceeds_its_tolerance(name, seed, quantize, tolerance):
    s = scene(name, seed)
    options = Options(quantize=quantize)
    choice = choose(s, options, tolerance)
    assert choice.tolerance == tolerance
    assert choice.bounds[choice.method] <= tolerance
    err = steps(choice.run(s, options), exact(name, seed, quantize))
    assert err <= tolerance, (choice.method, err)
    CHOSEN.add(choice.method)
    if name != "hall":  # the generated scenes are big enough for auto to look at them
        assert s.n_vertices * len(s.lights) > auto.SMALL_SCENE_PAIRS
        assert choice.facts.reachable_pairs is not None


def test_the_key_property_was_not_vacuous():
    # run after the parametrised test: some scene must have taken a method other than exact
    if not CHOSEN:
        pytest.skip("run with the key-property test")
    assert CHOSEN - {"exact"}, CHOSEN


def test_default_tolerance_is_half_a_step():
    # half a step: whatever auto picks, no vertex is more than half an 8-bit step from exact
    assert auto.DEFAULT_TOLERANCE_STEPS == 0.5
    for name in ("ladder", "spread"):
        s = scene(name, 0)
        got, want = auto.auto_color(s), METHODS["exact"](s)
        finite = np.isfinite(want)
        assert np.array_equal(np.isfinite(got), finite)
        assert np.max(np.abs(got[finite] - want[finite])) * 255 <= 0.5


# ----------------------------------------------------------------------------- the choice itself


def test_small_scenes_take_exact_without_any_fact(monkeypatch):
    needs_hall()
    monkeypatch.setattr(auto, "_kernel_loaded", lambda: False)  # as in a fresh process
    s = scene("hall", 0)
    assert s.n_vertices * len(s.lights) <= auto.SMALL_SCENE_PAIRS
    choice = choose(s)
    assert choice.method == "exact"
    assert choice.facts.reachable_pairs is None and choice.facts.max_selected is None
    assert choice.facts.max_reaching is None and choice.facts.select_misses is None
    assert choice.bounds == {"exact": 0.0}
    assert len(choice.reasons) == 1 and choice.reasons[0].startswith("exact:")


def test_a_small_scene_takes_culled_once_its_compiled_kernel_is_loaded(monkeypatch):
    # the hall: exact takes some 3 ms, culled with its kernel loaded 0.4 ms; loading the
    # kernel is what a small scene must not pay for
    needs_hall()
    from aclight import kernels
    from aclight.methods import use_compiled

    s = scene("hall", 0)
    for engine in ("retail", "acdream"):
        if not kernels.available():
            assert not auto._kernel_loaded()
            assert choose(s, engine=engine).method == "exact"  # (no numba here: the numpy path)
            continue
        assert use_compiled() and auto._kernel_loaded()
        choice = choose(s, engine=engine)
        assert choice.method == "culled" and choice.bounds == {"culled": 0.0}
        assert choice.facts.reachable_pairs is None  # still no per-cell fact
        assert choice.reasons[0].startswith("culled:") and "loaded" in choice.reasons[0]
        assert choice.run(s).tobytes() == METHODS["exact"](s, engine=engine).tobytes()  # exact's bits
        monkeypatch.setenv("ACLIGHT_NO_NUMBA", "1")  # turned off: nothing is loaded that counts
        assert not auto._kernel_loaded() and choose(s, engine=engine).method == "exact"
        monkeypatch.delenv("ACLIGHT_NO_NUMBA")


def test_the_small_scene_threshold_counts_vertices_times_lights():
    base = scene("town", 0)
    static = np.flatnonzero(~base.lights.is_dynamic)
    v = base.n_vertices
    k = auto.SMALL_SCENE_PAIRS // v  # v·k ≤ SMALL < v·(k + 1)
    assert 0 < k < static.size
    pools = {n: base.lights.position[static[:n]] for n in (k, k + 1)}
    for n, expect_small in ((k, True), (k + 1, False)):
        lights = LightArrays.of(pools[n], sg.CREAM, 100.0, 4.0)
        s = dataclasses.replace(base, lights=lights)
        choice = choose(s)
        assert (choice.facts.reachable_pairs is None) is expect_small, n
        assert choice.facts.dense_pairs == v * n


def test_choice_is_the_cheapest_eligible_estimate():
    for name in ("town", "dungeon", "spread"):
        s = scene(name, 1)
        for tolerance in (0.0, 0.01, 0.5, 3.0):
            choice = choose(s, tolerance_steps=tolerance)
            eligible = {m for m, b in choice.bounds.items() if b <= tolerance and m in auto.COSTS}
            assert set(choice.estimates) == eligible
            # no method it could have taken is estimated cheaper than the one it took
            assert all(choice.estimates[choice.method] <= e for e in choice.estimates.values())
            # a tolerance of 0 leaves only the methods equal to exact
            if tolerance == 0.0:
                assert eligible == {"exact", "culled"} | ({"select8"} if choice.bounds["select8"] == 0 else set())
            # one reason a method, then the facts
            assert [r.split(":")[0] for r in choice.reasons[:len(METHODS)]] == list(METHODS)
            assert choice.reasons[-1].startswith("facts:")


def test_estimates_grow_with_the_pairs_each_method_evaluates():
    # behaviour, not the formula restated: the dense methods pay for every pair, culled only
    # for the pairs in range (all of them when that is unknown), select8 for at most 8 lights
    # a vertex; each estimate is an overhead plus a share linear in those pairs
    facts = SceneFacts(vertices=1000, lights=50, cells=4, dense_pairs=50_000, reachable_pairs=7_000,
                       max_reaching=9, max_selected=3, select_misses=0)

    def twice(**change):
        return dataclasses.replace(facts, **change)

    for m in ("exact", "float32", "float32-checked"):
        one, two, none = (estimate_seconds(f, m) for f in (facts, twice(dense_pairs=100_000), twice(dense_pairs=0)))
        assert two - one == pytest.approx(one - none) and one > none
        assert estimate_seconds(twice(reachable_pairs=1), m) == one  # culling is not theirs
    culled = estimate_seconds(facts, "culled")
    assert estimate_seconds(twice(dense_pairs=10**9), "culled") == culled
    assert estimate_seconds(twice(reachable_pairs=14_000), "culled") > culled
    assert estimate_seconds(twice(reachable_pairs=None), "culled") == estimate_seconds(
        twice(reachable_pairs=50_000), "culled")
    s8 = estimate_seconds(facts, "select8")
    assert estimate_seconds(twice(max_selected=6), "select8") > s8
    assert estimate_seconds(twice(max_selected=40), "select8") == estimate_seconds(twice(max_selected=8), "select8")


@pytest.mark.parametrize("bad", [-0.1, -1, math.nan, "0.5", None])
def test_tolerance_must_be_a_number_at_least_zero(bad):
    with pytest.raises(AutoError, match="tolerance"):
        choose(scene("ladder", 0), tolerance_steps=bad)
    assert issubclass(AutoError, ValueError)


def test_tolerance_zero_and_infinite_are_accepted():
    s = scene("ladder", 0)
    assert choose(s, tolerance_steps=0).bounds[choose(s, tolerance_steps=0).method] == 0.0
    # an infinite tolerance still takes only methods with a cost model (never wall-centre)
    assert choose(s, tolerance_steps=INF).method in auto.COSTS


# ----------------------------------------------------------------------------- facts


def two_cells(dynamic_third: bool = True) -> sg.SceneArrays:
    """Cell A: a 2 m cube at the origin (54 vertices); cell B: a 1 m cube at x = 100
    (24 vertices). L1 (static, F 1, reach 1.3) inside A; L2 (static, F 40, reach 52) half
    way, 49 m from either box; L3 (F 0.7) 1 m before B's face: reach 1.05 as a dynamic
    light (1.5·F), 0.91 as a static one (1.3·F)."""
    a = sg.box_cell((2.0, 2.0, 2.0), 1.0)
    b = sg.box_cell((1.0, 1.0, 1.0), 1.0)
    lights = LightArrays.of([[1.0, 1.0, 1.0], [51.0, 1.0, 1.0], [99.0, 0.5, 0.5]], sg.WHITE, [100.0, 100.0, 5.0],
                            [1.0, 40.0, 0.7], is_dynamic=[False, False, dynamic_third])
    return sg.assemble("two", "two cells", [a, b], [(1.0, 0.0, 0.0, 0.0)] * 2, [(0.0, 0.0, 0.0), (100.0, 0.0, 0.0)],
                       lights)


def test_reachable_pairs_counted_by_hand():
    s = two_cells()
    assert list(np.diff(s.vertex_start)) == [54, 24]
    f = scene_facts(s)
    assert (f.vertices, f.lights, f.cells, f.dense_pairs) == (78, 3, 2, 78 * 3)
    # A: L1 and L2 reach it; B: L2 and L3 (dynamic: 1.05 m > its 1 m gap)
    assert f.reachable_pairs == 54 * 2 + 24 * 2
    assert f.max_reaching == 2
    # selection spheres: A (centre (1,1,1), radius √3) holds L1, L2; B holds L2, L3
    assert f.max_selected == 2 and f.select_misses == 0
    assert f.quantize is True and scene_facts(s, Options(quantize=False)).quantize is False


def test_reachable_pairs_use_the_bake_range_for_a_static_light():
    f = scene_facts(two_cells(dynamic_third=False))
    assert f.reachable_pairs == 54 * 2 + 24 * 1  # L3 static: 0.91 m does not cover the 1 m gap
    assert f.max_reaching == 2


def test_facts_without_full_are_sizes_only():
    f = scene_facts(two_cells(), full=False)
    assert (f.vertices, f.lights, f.dense_pairs) == (78, 3, 234)
    assert f.reachable_pairs is None and f.max_reaching is None and f.max_selected is None


def test_facts_count_only_the_first_8_dynamic_lights():
    s = two_cells()
    extra = LightArrays.of([[500.0 + k, 0.0, 0.0] for k in range(10)], sg.WHITE, 1.0, 1.0, is_dynamic=True)
    f = scene_facts(dataclasses.replace(s, lights=s.lights.concat(extra)))
    assert f.lights == 2 + 8  # 2 static, 11 dynamic of which 8 take slots
    assert f.dense_pairs == 78 * 10
    assert f.reachable_pairs == 54 * 2 + 24 * 2  # the far ones reach nothing


# ----------------------------------------------------------------------------- select8


def test_select8_is_eligible_when_every_cell_sees_at_most_8_lights():
    s = separated()
    facts = scene_facts(s)
    assert facts.max_selected == 3 and facts.select_misses == 0
    assert bounds(facts)["select8"] == 0.0
    want = METHODS["exact"](s)
    np.testing.assert_allclose(METHODS["select8"](s), want, atol=1e-9, rtol=0)
    choice = choose(s)
    np.testing.assert_allclose(choice.run(s), want, atol=1e-9, rtol=0)
    # eligible, and with far fewer pairs per vertex than any dense method, the cost model
    # takes it unless culled (exact, compiled) is cheaper still
    assert "select8" in choice.estimates
    assert choice.estimates["select8"] < choice.estimates["exact"]
    assert choice.method == min(choice.estimates, key=choice.estimates.__getitem__)
    assert choice.method in ("select8", "culled")


def test_select8_is_not_eligible_with_9_lights_around_one_cell():
    s = separated(extra_in_cell0=6)  # room 0: 9 torches
    facts = scene_facts(s)
    assert facts.max_selected == 9
    assert bounds(facts)["select8"] == INF
    choice = choose(s)
    assert choice.method != "select8"
    assert any("select8" in r and "9 lights" in r for r in choice.reasons)
    want = METHODS["exact"](s)
    assert steps(choice.run(s), want) <= 0.5
    # and the bound is needed: select8 drops a torch of room 0
    room0 = slice(int(s.vertex_start[0]), int(s.vertex_start[1]))
    assert steps(METHODS["select8"](s)[room0], want[room0]) > 1


@pytest.mark.parametrize("dynamic", [False, True])
def test_select8_is_not_eligible_when_a_directional_light_is_outside_the_spheres(dynamic):
    # retail adds a directional light to every vertex (static: the bake; dynamic, in one of
    # the 8 slots: the hardware); select8 only if it is selected
    s = separated()
    sun = LightArrays.of([[1e4, 1e4, 50.0]], sg.WHITE, 0.5, 1.0, type=1, heading=[[0.0, 0.0, 1.0]],
                         is_dynamic=dynamic)
    s = dataclasses.replace(s, lights=s.lights.concat(sun))
    facts = scene_facts(s)
    # every cell checked misses it (a sample of them, when that already decides)
    assert facts.max_selected == 3 and facts.select_misses == facts.cells_checked > 0
    assert bounds(facts)["select8"] == INF
    want = METHODS["exact"](s)
    assert steps(METHODS["select8"](s), want) > 1  # what the bound guards against
    assert steps(choose(s).run(s), want) <= 0.5


def test_select8_is_not_eligible_when_a_dynamic_light_past_the_8th_is_near_a_cell():
    # retail gives the 9th dynamic light no slot; select8 would give it one
    s = separated()
    far = [[1e4 + k, 1e4, 0.0] for k in range(8)]
    dyn = LightArrays.of(far + [[3.0, 3.0, 1.5]], sg.WHITE, 5.0, 5.0, is_dynamic=True)
    s = dataclasses.replace(s, lights=s.lights.concat(dyn))
    facts = scene_facts(s)
    assert facts.select_misses == 1  # room 0 only
    assert bounds(facts)["select8"] == INF
    want = METHODS["exact"](s)
    assert steps(METHODS["select8"](s), want) > 1
    assert steps(choose(s).run(s), want) <= 0.5


# ----------------------------------------------------------------------------- float32


@pytest.mark.parametrize("quantize", [True, False])
def test_plain_float32_is_never_eligible(quantize):
    for name in ("town", "ladder", "spread"):
        for tolerance in (0.5, 1.5, 100.0):
            choice = choose(scene(name, 0), Options(quantize=quantize), tolerance)
            assert choice.bounds["float32"] == INF
            assert "float32" not in choice.estimates and choice.method != "float32"
    # float32-checked's bound is float32's rounding of what it does not recompute
    assert bounds(choice.facts)["float32-checked"] == F32_CHECKED_STEPS < 0.5


def on_light_scene() -> tuple[sg.SceneArrays, list[int]]:
    """The 12-room ladder (332k pairs: auto looks at it) with a dim static light exactly on
    one vertex (d = 0), one 1 mm in front of another and one 1 mm behind a third, each on a
    vertex that no torch reaches (ambient only), so the light's own term is what shows."""
    s = scene("ladder", 0)
    dark = np.argsort(exact("ladder", 0, False).sum(axis=1), kind="stable")
    rows = [int(dark[0]), int(dark[40]), int(dark[80])]
    p, n = s.positions[rows], s.normals[rows]
    pos = np.array([p[0], p[1] + 0.001 * n[1], p[2] - 0.001 * n[2]])
    extra = LightArrays.of(pos, sg.WHITE, 0.5, 3.0)
    return dataclasses.replace(s, lights=s.lights.concat(extra)), rows


@pytest.mark.parametrize("quantize", [True, False])
def test_float32_checked_takes_exact_at_a_light_on_the_vertex_and_1_mm_off(quantize):
    s, rows = on_light_scene()
    options = Options(quantize=quantize)
    want = METHODS["exact"](s, options)
    # retail: 0 at d = 0 (w = 0 fails w > 0): the vertex keeps its colour without that light
    without = METHODS["exact"](dataclasses.replace(s, lights=scene("ladder", 0).lights), options)
    np.testing.assert_allclose(want[rows[0]], without[rows[0]], atol=1e-12)
    assert (want[rows[1]] > without[rows[1]] + 0.1).all()  # 1 mm in front: lit
    got = float32_checked_color(s, options)
    np.testing.assert_allclose(got[rows], want[rows], atol=1e-12, rtol=0)
    assert steps(got, want) < 0.5
    assert np.abs(got - want).max() <= F32_BAKE_ERROR


@pytest.mark.parametrize("quantize", [True, False])
def test_auto_stays_within_tolerance_with_a_light_on_a_vertex(quantize):
    # the case that keeps plain float32 out (it lights the d = 0 vertex as its neighbours)
    s, _ = on_light_scene()
    options = Options(quantize=quantize)
    for tolerance in (0.5, 1.5):
        choice = choose(s, options, tolerance)
        assert steps(choice.run(s, options), METHODS["exact"](s, options)) <= tolerance, choice.method


@pytest.mark.parametrize("name", ["town", "ladder", "spread"])
def test_float32_checked_keeps_exact_bytes_on_generated_scenes(name):
    for seed in (0, 2):
        got = float32_checked_color(scene(name, seed))
        want = exact(name, seed)
        assert steps(got, want) < 0.5
        assert np.abs(got - want).max() <= F32_BAKE_ERROR
        if name != "town":
            # static lights only: colour = (stored byte + ambient byte) / 255, so the bytes
            # themselves can be compared
            assert np.abs(want * 255 - np.rint(want * 255)).max() < 1e-9
            np.testing.assert_array_equal(np.rint(got * 255), np.rint(want * 255))


def test_float32_checked_gives_nan_rows_for_non_finite_vertices():
    s = scene("town", 0)
    pos, nrm = s.positions.copy(), s.normals.copy()
    pos[5] = np.nan
    pos[6, 2] = np.inf
    nrm[17, 1] = np.inf
    bad = dataclasses.replace(s, positions=pos, normals=nrm)
    for options in (Options(), Options(quantize=False)):
        got = float32_checked_color(bad, options)
        assert np.isnan(got[[5, 6, 17]]).all()
        keep = np.setdiff1d(np.arange(s.n_vertices), [5, 6, 17])
        assert np.isfinite(got[keep]).all()
        assert steps(got, METHODS["exact"](bad, options)) < 0.5


# A regression test: float32-checked once recomputed only vertices within 1 cm of a light;
# at 1.5 cm behind a floor vertex (N·L̂ ≈ -0.49, the w → 0 band) float32's centred expanded
# d² is off by ~1e-5 m², and s = 3w·I/(3d) moved by I·δd/(3d): 16 steps.
def test_float32_checked_keeps_exact_bytes_with_a_light_15_mm_behind_a_surface():
    room = scene("ladder", 0).subset([11])  # an 8 × 8 × 4 m room, turned and far out
    rot = room.rotation_matrix(0)
    worst = 0.0
    for c in np.linspace(-0.5, -0.45, 11):
        local = np.array([4.0, 5.0, 0.0]) + 0.015 * np.array([0.6 * math.sqrt(1 - c * c), 0.8 * math.sqrt(1 - c * c), c])
        light = LightArrays.of((room.origins[0] + rot @ local)[None], sg.WHITE, 10.0, 3.13)
        s = dataclasses.replace(room, lights=light)
        worst = max(worst, steps(float32_checked_color(s), METHODS["exact"](s)))
    assert worst < 0.5


# ----------------------------------------------------------------------------- apply_method


@pytest.fixture(scope="module")
def hall_evaluation():
    needs_hall()
    from aclight.evaluate import evaluate_frame, scene_frame
    from aclight.parse import read_capture

    return evaluate_frame(scene_frame(read_capture(sg.HALL_CAPTURE))[0])


def test_frame_scene_is_the_evaluated_cells(hall_evaluation):
    s, spans = auto.frame_scene(hall_evaluation)
    assert s.n_cells == len(hall_evaluation.cells)
    assert [b - a for a, b in spans] == [len(c.vertices) for c in hall_evaluation.cells]
    assert spans[0][0] == 0 and spans[-1][1] == s.n_vertices
    assert all(spans[i][1] == spans[i + 1][0] for i in range(len(spans) - 1))
    # exact on the frame scene is the retail engine's colour, cell by cell
    colors = METHODS["exact"](s, hall_evaluation.options)
    for cell, (a, b) in zip(hall_evaluation.cells, spans):
        np.testing.assert_allclose(colors[a:b], cell.results["retail"].color, atol=1e-12)


def test_apply_method_exact_and_small_auto_return_the_evaluation_itself(hall_evaluation):
    for method in ("exact", "auto"):
        evaluation, choice = auto.apply_method(hall_evaluation, method)
        assert evaluation is hall_evaluation
        assert choice.method == "exact"


@pytest.fixture(scope="module")
def hall_retail_evaluation():
    needs_hall()
    from aclight.evaluate import evaluate_frame, scene_frame
    from aclight.parse import read_capture

    return evaluate_frame(scene_frame(read_capture(sg.HALL_CAPTURE))[0], ["retail"])


def _final_clamp(result):
    """The engine's final clamp of its total, as its docstring promises (§4, §8)."""
    if result.fragment_clamp:
        return np.minimum(result.total, 1.0)
    return np.clip(result.total, 0.0, 1.0)


def test_culled_replaces_every_engine_with_the_same_bits(hall_evaluation):
    # culled serves every engine; it is exact, so every vertex result is the engine's own
    evaluation, choice = auto.apply_method(hall_evaluation, "culled")
    assert choice.method == "culled" and evaluation is not hall_evaluation
    assert choice.reasons == ("culled: asked for with --method",)
    assert choice.facts.reachable_pairs is None  # sizes only: nothing was chosen
    for old, new in zip(hall_evaluation.cells, evaluation.cells):
        assert new.cell is old.cell and new.geometry is old.geometry
        for engine in hall_evaluation.engines:
            a, b = old.results[engine], new.results[engine]
            assert b.method == "culled" and a.method is None
            np.testing.assert_array_equal(b.color, a.color)
            np.testing.assert_array_equal(b.total, a.total)
            np.testing.assert_array_equal(b.color, _final_clamp(b))
            if a.family is not None:
                np.testing.assert_array_equal(b.family.lit, a.family.lit)
            # the decomposition (explain's input) stays the engine's own
            assert b.contributions is a.contributions
        for engine in hall_evaluation.engines:
            for x, y in zip(new.brightness[engine], old.brightness[engine]):
                np.testing.assert_array_equal(x.mean_rgb, y.mean_rgb)


def test_float32_checked_keeps_retail_invariants(hall_retail_evaluation):
    evaluation, choice = auto.apply_method(hall_retail_evaluation, "float32-checked")
    assert choice.method == "float32-checked"
    for old, new in zip(hall_retail_evaluation.cells, evaluation.cells):
        a, b = old.results["retail"], new.results["retail"]
        assert b.method == "float32-checked"
        # the docstring's promise: color is the final clamp of total, whatever computed it
        np.testing.assert_array_equal(b.color, _final_clamp(b))
        np.testing.assert_allclose(b.color, a.color, atol=F32_CHECKED_STEPS / 255, rtol=0)
        np.testing.assert_allclose(b.total, a.total, atol=F32_CHECKED_STEPS / 255, rtol=0)
        assert b.contributions is a.contributions


@pytest.mark.parametrize("method", ["float32", "float32-checked", "select8"])
def test_a_retail_only_method_refuses_the_other_engines(hall_evaluation, method):
    with pytest.raises(auto.MethodUnavailable, match=f"--method {method} cannot evaluate engine acdream"):
        auto.apply_method(hall_evaluation, method)


def test_apply_method_with_select8_recomputes_the_walls(hall_retail_evaluation):
    # an approximation: the walls follow its colours
    evaluation, _ = auto.apply_method(hall_retail_evaluation, "select8")
    s, spans = auto.frame_scene(hall_retail_evaluation)
    colors = METHODS["select8"](s, hall_retail_evaluation.options)
    for cell, (a, b) in zip(evaluation.cells, spans):
        np.testing.assert_array_equal(cell.results["retail"].color, colors[a:b])
        np.testing.assert_array_equal(cell.results["retail"].color, _final_clamp(cell.results["retail"]))


def test_apply_method_refuses_an_unknown_method(hall_evaluation):
    with pytest.raises(ChoiceError, match="nosuch"):
        auto.apply_method(hall_evaluation, "nosuch")


# ----------------------------------------------------------------------------- sampled facts


def test_facts_from_a_sample_only_when_it_already_rules_select8_out(monkeypatch):
    monkeypatch.setattr(auto, "FACT_SAMPLE_CELLS", 5)
    monkeypatch.setattr(auto, "FIRST_SAMPLE_CELLS", 1000)  # (the next test's)
    # every room holds 3 torches: no sample can rule select8 out, so every cell is checked
    few = scene_facts(separated(torches=3))
    assert few.cells_checked == 20 and few.max_selected == 3 and bounds(few)["select8"] == 0.0
    # 12 torches a room: the first sample cell shows more than 8, the other 15 are skipped
    crowded = separated(torches=12)
    sampled = scene_facts(crowded)
    assert sampled.cells_checked == 5 and sampled.max_selected > 8
    assert bounds(sampled)["select8"] == float("inf")
    monkeypatch.setattr(auto, "FACT_SAMPLE_CELLS", 1000)
    whole = scene_facts(crowded)
    assert whole.cells_checked == 20
    # the rooms are alike, so the scaled-up estimate is near the count over every cell
    assert abs(sampled.reachable_pairs - whole.reachable_pairs) <= 0.25 * whole.reachable_pairs


def test_a_first_small_sample_when_the_pairs_cannot_change_the_choice(monkeypatch):
    crowded = separated(torches=12)
    monkeypatch.setattr(auto, "FIRST_SAMPLE_CELLS", 2)
    monkeypatch.setattr(auto, "FACT_SAMPLE_CELLS", 5)
    # culled's compiled cost is below every dense method's: one cell ruling select8 out decides
    monkeypatch.setattr(auto, "cost_of", lambda m: auto.COMPILED_CULLED_COST if m == "culled" else auto.COSTS[m])
    assert auto._pairs_decide_nothing()
    assert scene_facts(crowded).cells_checked == 2
    assert choose(crowded).method == "culled"
    # numpy's culled costs more a pair than exact: the count matters, the larger sample is taken
    monkeypatch.setattr(auto, "cost_of", lambda m: auto.COSTS[m])
    assert not auto._pairs_decide_nothing()
    assert scene_facts(crowded).cells_checked == 5
    # and a scene the first sample cannot rule select8 out of is checked cell by cell
    monkeypatch.setattr(auto, "cost_of", lambda m: auto.COMPILED_CULLED_COST if m == "culled" else auto.COSTS[m])
    assert scene_facts(separated(torches=3)).cells_checked == 20
