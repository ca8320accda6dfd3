"""`aclight bench` for the evaluation methods: error statistics, walls by plane, the Pareto
front and the targets on hand-made rows, the benchmark itself on small scenes (full and
sampled), the charts, and the CLI."""

from __future__ import annotations

import json
from pathlib import Path
import re

import numpy as np
import pytest
from conftest import ROOT
from typer.testing import CliRunner

from aclight import bench
from aclight import scenegen as sg
from aclight.auto import choose
from aclight.bench import ErrorStats, MethodRow, fastest_within, pareto_front, scene_walls, target_checks, wall_means
from aclight.report.charts import write_charts
from aclight.cli import EXIT_OK, EXIT_USAGE, app
from aclight.engines import LightArrays
from aclight.errors import InputError
from aclight.methods import METHODS

STEP = 1 / 255
HALL = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")
runner = CliRunner()


def flat(text: str) -> str:
    """Rich boxes and wraps long messages: the words without the frame."""
    return " ".join(text.replace("│", " ").split())


def needs_hall():
    if not sg.HALL_CAPTURE.is_file():
        pytest.skip("the meeting-hall capture is not in this checkout")


def row(method: str, median: float, err: float = 0.0, *, scene: str = "town", nonfinite: int = 0,
        vertices: int = 1000, lights: int = 100, pairs_per_s: float | None = None, bound: float | None = 0.0,
        note: str = "") -> MethodRow:
    return MethodRow(
        scene=scene, method=method, vertices=vertices, lights=lights, runs=1, median_s=median, min_s=median,
        max_s=median, speedup=1.0, pairs_per_s=vertices * lights / median if pairs_per_s is None else pairs_per_s,
        vertex_error=ErrorStats(err, err, err, nonfinite), wall_error=ErrorStats(0.0, 0.0, 0.0, 0),
        note=note, bound_steps=bound,
    )


# ----------------------------------------------------------------------------- ErrorStats


def test_error_stats_in_steps_of_the_largest_channel():
    ref = np.zeros((4, 3))
    got = np.array([[0.0, 0.0, 0.0], [STEP, -0.5 * STEP, 0.0], [0.0, -2 * STEP, STEP], [0.0, 0.0, 3 * STEP]])
    e = ErrorStats.of(got, ref)
    # per row: 0, 1, 2, 3 steps
    assert e.max == pytest.approx(3.0)
    assert e.mean == pytest.approx(1.5)
    assert e.p95 == pytest.approx(2.85)  # linear between the 3rd and 4th of 4: 2 + 0.85
    assert e.nonfinite == 0


def test_error_stats_count_rows_finite_on_one_side_only():
    ref = np.array([[0.5, 0.5, 0.5], [0.5, 0.5, 0.5], [np.nan, 0.0, 0.0], [np.nan] * 3])
    got = np.array([[0.5, 0.5, 0.5 + STEP], [np.nan, 0.5, 0.5], [0.1, 0.1, 0.1], [np.nan] * 3])
    e = ErrorStats.of(got, ref)
    assert e.nonfinite == 2  # row 1 (NaN in got), row 2 (NaN in ref); row 3 NaN in both is fine
    assert e.max == pytest.approx(1.0) and e.mean == pytest.approx(1.0) and e.p95 == pytest.approx(1.0)


def test_error_stats_with_nothing_comparable():
    e = ErrorStats.of(np.full((2, 3), np.nan), np.zeros((2, 3)))
    assert (e.max, e.mean, e.p95, e.nonfinite) == (0.0, 0.0, 0.0, 2)


# ----------------------------------------------------------------------------- walls


def one_box(size=(3.0, 2.0, 1.5), spacing=0.5, quaternion=(1.0, 0.0, 0.0, 0.0), origin=(10.0, 20.0, 5.0)):
    mesh = sg.box_cell(size, spacing)
    return sg.assemble("box", "one box", [mesh], [quaternion], [origin], LightArrays.of([[0.0, 0.0, 0.0]], sg.WHITE,
                                                                                       1.0, 1.0))


@pytest.mark.parametrize("quaternion", [(1.0, 0.0, 0.0, 0.0), sg.z_quaternion(0.7)])
def test_scene_walls_of_a_box_are_its_six_faces(quaternion):
    s = one_box(quaternion=quaternion)
    wall, area = scene_walls(s)
    assert wall.shape == (s.n_triangles,) and area.shape == (s.n_triangles,)
    assert len(np.unique(wall)) == 6
    per_wall = np.bincount(wall, weights=area)
    # 3 × 2 × 1.5 m: floor and ceiling 6 m², two walls 4.5 m², two 3 m²
    np.testing.assert_allclose(np.sort(per_wall), [3.0, 3.0, 4.5, 4.5, 6.0, 6.0], rtol=1e-9)


def test_scene_walls_keep_cells_apart():
    mesh = sg.box_cell((2.0, 2.0, 2.0), 1.0)
    # the same box twice at the same place: the same planes, but two cells
    s = sg.assemble("two", "", [mesh, mesh], [(1.0, 0.0, 0.0, 0.0)] * 2, [(0.0, 0.0, 0.0)] * 2,
                    LightArrays.of([[0.0, 0.0, 0.0]], sg.WHITE, 1.0, 1.0))
    wall, _ = scene_walls(s)
    assert len(np.unique(wall)) == 12
    assert not set(wall[s.cell_of_triangle == 0]) & set(wall[s.cell_of_triangle == 1])


def test_wall_means_of_a_constant_colour_are_that_colour():
    s = one_box(quaternion=sg.z_quaternion(1.1))
    colour = np.array([0.3, 0.55, 0.8])
    means = wall_means(s, np.tile(colour, (s.n_vertices, 1)), scene_walls(s))
    assert means.shape == (6, 3)
    np.testing.assert_allclose(means, np.tile(colour, (6, 1)), rtol=0, atol=1e-12)


def _two_triangles(second):
    pos = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0],
                    [3.0, 0.0, 0.0], [4.0, 0.0, 0.0], [3.0, 1.0, 0.0]])
    nrm = np.tile([0.0, 0.0, 1.0], (6, 1))
    tri = np.array([[0, 1, 2], second])
    return sg.assemble("two triangles", "", [(pos, nrm, tri)], [(1.0, 0.0, 0.0, 0.0)], [(0.0, 0.0, 0.0)],
                       LightArrays.of([[0.0, 0.0, 0.0]], sg.WHITE, 1.0, 1.0))


def test_wall_means_weight_triangles_by_area():
    # two coplanar triangles on z = 0 sharing the edge (2,0)-(0,1): one wall, areas 1 and 0.5
    s = _two_triangles([1, 3, 2])
    walls = scene_walls(s)
    np.testing.assert_array_equal(walls[0], [0, 0])
    np.testing.assert_allclose(walls[1], [1.0, 0.5])
    colors = np.array([[0.0, 1.0, 0.0], [0.3, 1.0, 0.0], [0.6, 1.0, 0.0],  # triangle 0 mean (0.3, 1, 0)
                       [0.9, 0.0, 0.3], [0.5, 0.5, 0.5], [0.5, 0.5, 0.5]])
    # triangle 1 (vertices 1, 3, 2): mean (0.6, 2/3, 0.1)
    means = wall_means(s, colors, walls)
    np.testing.assert_allclose(means, [[(1.0 * 0.3 + 0.5 * 0.6) / 1.5, (1.0 + 0.5 * 2 / 3) / 1.5, 0.05 / 1.5]],
                               atol=1e-12)


def test_coplanar_triangles_that_do_not_touch_are_two_walls():
    # the one wall rule (§8: coplanar and connected), as eval and diff read walls
    s = _two_triangles([3, 4, 5])
    wall, area = scene_walls(s)
    np.testing.assert_array_equal(wall, [0, 1])
    np.testing.assert_allclose(area, [1.0, 0.5])


# ----------------------------------------------------------------------------- front, targets


def test_pareto_front_drops_dominated_rows_and_keeps_ties():
    a = row("exact", 1.0, 0.0)
    b = row("float32", 0.5, 1.0)
    c = row("wall-centre", 0.6, 2.0)  # slower and worse than b
    d = row("select8", 0.5, 1.0)      # b's twin: neither beats the other
    e = row("culled", 2.0, 0.0)       # as good as a, slower
    f = row("float32-checked", 1.0, 0.0)  # a's twin
    front = pareto_front([a, b, c, d, e, f])
    assert [r.method for r in front] == ["float32", "select8", "exact", "float32-checked"]
    assert pareto_front([]) == []
    assert pareto_front([c]) == [c]


def test_pareto_front_a_row_beaten_on_one_axis_only_by_an_equal():
    # equal time, lower error dominates; equal error, lower time dominates
    assert [r.method for r in pareto_front([row("x", 1.0, 0.5), row("y", 1.0, 0.2)])] == ["y"]
    assert [r.method for r in pareto_front([row("x", 1.0, 0.5), row("y", 0.9, 0.5)])] == ["y"]


def test_fastest_within_the_tolerance():
    rows = [row("exact", 1.0), row("culled", 0.4), row("float32", 0.1, 1.0),
            row("auto", 0.05), row("select8", 0.01, 0.0, nonfinite=3)]
    assert fastest_within(rows, 0.5).method == "culled"    # not auto, not the one with NaN rows
    assert fastest_within(rows, 1.0).method == "float32"   # 1.0 ≤ 1.0
    assert fastest_within(rows, 0.99).method == "culled"
    assert fastest_within([row("auto", 0.1), row("float32", 0.1, 2.0)], 0.5) is None


def checks_named(checks, start):
    return [c for c in checks if c[0].startswith(start)]


@pytest.mark.parametrize("rate, met", [(3e8, True), (2.6e8, True), (2e8, False)])
def test_culled_target_on_town_and_dungeon(rate, met):
    for scene in ("town", "dungeon"):
        checks = target_checks([row("culled", 0.1, scene=scene, pairs_per_s=rate)], 2e8, 0.5)
        (c,) = checks_named(checks, f"culled on {scene}")
        assert c[3] is met
        assert c[1].startswith(f"{rate / bench.CULLED_TARGET_PAIRS_S:.2f}×")
    # culled on other scenes, float32 elsewhere than spread: no target
    assert target_checks([row("culled", 0.1, scene="hall", pairs_per_s=1e6)], 2e8, 0.5) == []
    assert target_checks([row("float32", 0.1, scene="town", pairs_per_s=1e6)], 2e8, 0.5) == []


@pytest.mark.parametrize("rate, met", [(1.4e8, True), (1.2e8, False)])
def test_float32_target_on_spread(rate, met):
    (c,) = checks_named(target_checks([row("float32", 0.1, scene="spread", pairs_per_s=rate)], 2e8, 0.5),
                        "float32 dense on spread")
    assert c[3] is met


@pytest.mark.parametrize("ratio, met", [(1.0, True), (1.05, True), (1.2, False)])
def test_auto_target_against_the_fastest_within_tolerance(ratio, met):
    rows = [row("exact", 1.0, scene="hall"), row("culled", 0.2, scene="hall"),
            row("auto", 0.2 * ratio, scene="hall", bound=None, note="chose culled")]
    (c,) = checks_named(target_checks(rows, 2e8, 0.5), "auto on hall")
    assert "culled" in c[0]
    assert c[1].startswith(f"{ratio:.2f}×")
    assert c[3] is met


def test_auto_target_takes_the_alternating_runs_when_there_are_some():
    # medians taken at different moments say 1.4×; alternating runs say 1.02×: they decide
    import dataclasses

    auto = dataclasses.replace(row("auto", 0.28, scene="hall", bound=None, note="chose culled"),
                               head_to_head=(0.204, 0.2), head_to_head_runs=7)
    rows = [row("exact", 1.0, scene="hall"), row("culled", 0.2, scene="hall"), auto]
    (c,) = checks_named(target_checks(rows, 2e8, 0.5), "auto on hall")
    assert c[1].startswith("1.02×") and "medians of 7 alternating runs" in c[0] and c[3] is True
    slow = dataclasses.replace(auto, head_to_head=(0.3, 0.2))
    (c,) = checks_named(target_checks([*rows[:2], slow], 2e8, 0.5), "auto on hall")
    assert c[1].startswith("1.50×") and c[3] is False


def test_auto_target_fails_when_auto_is_fast_but_wrong():
    rows = [row("exact", 1.0), row("auto", 0.5, 0.7, bound=None)]
    (c,) = checks_named(target_checks(rows, 2e8, 0.5), "auto on town")
    assert c[3] is False
    rows = [row("exact", 1.0), row("auto", 0.5, 0.0, nonfinite=1, bound=None)]
    (c,) = checks_named(target_checks(rows, 2e8, 0.5), "auto on town")
    assert c[3] is False


def test_memory_target_only_with_the_dungeon():
    rows = [row("exact", 1.0, scene="dungeon")]
    (c,) = checks_named(target_checks(rows, 2e8, 0.5, peak_rss_mb=1000.0), "peak memory")
    assert c[3] is True
    (c,) = checks_named(target_checks(rows, 2e8, 0.5, peak_rss_mb=3000.0), "peak memory")
    assert c[3] is False
    assert not checks_named(target_checks([row("exact", 1.0)], 2e8, 0.5, peak_rss_mb=3000.0), "peak memory")


# ----------------------------------------------------------------------------- the benchmark


@pytest.fixture(scope="module")
def small_rows():
    needs_hall()
    scenes = {"hall": sg.hall(), "spread": bench.spread_scene(vertices=5000)}
    return scenes, bench.method_benchmark(scenes, ["exact", "culled", "float32-checked", "auto"], runs=1,
                                          engines=["retail"], reference=False)


def test_method_benchmark_times_auto_against_its_match_in_alternating_runs(small_rows):
    _, rows = small_rows
    autos = [r for r in rows if r.method == "auto"]
    assert autos and all(r.head_to_head is not None and min(r.head_to_head) > 0 for r in autos)
    assert all(r.head_to_head_runs >= bench.HEAD_TO_HEAD_RUNS for r in autos)


def test_a_slow_method_gets_as_many_alternating_runs_as_the_budget_holds(monkeypatch):
    needs_hall()
    calls = []
    monkeypatch.setattr(bench, "_alternating", lambda a, b, runs: calls.append(runs) or (1.0, 1.0))

    def every_run_takes_a_tenth(fn, runs, budget_s):  # one call for its result, a fixed time
        return [0.1], fn()

    monkeypatch.setattr(bench, "_repeat", every_run_takes_a_tenth)
    scenes = {"hall": sg.hall()}

    def alternations(budget_s):
        calls.clear()
        rows = bench.method_benchmark(scenes, ["exact", "auto"], runs=1, engines=["retail"], reference=False,
                                      budget_s=budget_s)
        return calls[:], next(r for r in rows if r.method == "auto").head_to_head_runs

    assert alternations(100.0) == ([bench.HEAD_TO_HEAD_RUNS], bench.HEAD_TO_HEAD_RUNS)
    assert alternations(0.9) == ([4], 4)  # 4 pairs of 0.1 s runs fit in 0.9 s
    assert alternations(0.5) == ([], None)  # 2 would: too few, the medians are compared


def test_method_benchmark_rows_are_consistent(small_rows):
    scenes, rows = small_rows
    assert [(r.scene, r.method) for r in rows] == [
        (s, m) for s in scenes for m in ("exact", "culled", "float32-checked", "auto")]
    for name, s in scenes.items():
        mine = {r.method: r for r in rows if r.scene == name}
        choice = choose(s)
        for r in mine.values():
            assert r.vertices == s.n_vertices and r.lights == choice.facts.lights
            assert r.runs == 1 and r.min_s <= r.median_s <= r.max_s and r.median_s > 0
            assert r.pairs == s.n_vertices * choice.facts.lights
            assert r.pairs_per_s == pytest.approx(r.pairs / r.median_s)
            assert r.speedup == pytest.approx(mine["exact"].median_s / r.median_s)
            assert r.chosen_by_auto is (r.method == choice.method)
        assert mine["exact"].speedup == 1.0
        for m in ("exact", "culled"):  # equal to exact: no error at all
            assert mine[m].vertex_error == ErrorStats(0.0, 0.0, 0.0, 0)
            assert mine[m].wall_error == ErrorStats(0.0, 0.0, 0.0, 0)
        assert mine["float32-checked"].vertex_error.max < 0.5
        assert mine["auto"].note == f"chose {choice.method}"
        assert mine["auto"].vertex_error.max <= 0.5
        assert mine["exact"].note == "" and mine["culled"].note == ""
        d = mine["culled"].as_dict()
        assert d["pairs"] == mine["culled"].pairs and d["vertex_error"]["max"] == 0.0


def test_method_benchmark_runs_exact_first_whatever_the_order():
    needs_hall()
    rows = bench.method_benchmark({"hall": sg.hall()}, ["culled", "exact", "culled"], runs=1, engines=["retail"],
                                  reference=False)
    assert [r.method for r in rows] == ["exact", "culled"]
    rows = bench.method_benchmark({"hall": sg.hall()}, ["select8"], runs=1, engines=["retail"], reference=False)
    assert [r.method for r in rows] == ["exact", "select8"]
    assert rows[0].speedup == 1.0


def test_method_benchmark_samples_dense_methods_on_a_big_scene(monkeypatch):
    s = sg.town(0, rooms=6, vertices=6000, lights=30)
    choice = choose(s)
    assert s.n_vertices * choice.facts.lights > 1e5
    monkeypatch.setattr(bench, "EXACT_FULL_PAIRS", 5e4)
    rows = {r.method: r for r in bench.method_benchmark({"town": s}, ["exact", "culled", "float32", "auto"],
                                                        runs=1, engines=["retail"], reference=False)}
    for m in ("exact", "float32"):  # SLOW_METHODS: run on a sample of cells
        found = re.fullmatch(r"(\d+) of 6 cells, time scaled ×([\d.]+)", rows[m].note)
        assert found, rows[m].note
        assert 1 <= int(found.group(1)) < 6 and float(found.group(2)) > 1.0
        assert rows[m].vertices == s.n_vertices  # the row stands for the whole scene
    assert rows["culled"].note == "the error reference here"
    assert rows["auto"].note == f"chose {choice.method}"
    # culled is exact bit for bit, and the reference: exact's sample has no error against it
    assert rows["exact"].vertex_error == ErrorStats(0.0, 0.0, 0.0, 0)
    assert rows["culled"].vertex_error == ErrorStats(0.0, 0.0, 0.0, 0)
    assert rows["exact"].speedup == 1.0
    assert rows["auto"].vertex_error.max <= 0.5


def test_method_benchmark_covers_every_engine_and_the_compiled_reference():
    s = sg.town(1, rooms=3, vertices=2000, lights=20, dynamic=2)
    notes: list[str] = []
    rows = bench.method_benchmark({"town": s}, ["exact", "culled", "float32", "auto"], runs=1, notes=notes)
    engines = list(dict.fromkeys(r.engine for r in rows))
    assert engines == ["retail", "acdream", "acdream-fixd", "d3d-naive"]
    for engine in engines:
        mine = {r.method: r for r in rows if r.engine == engine}
        # float32 serves retail only; every engine has exact, culled and auto, culled exact
        assert ("float32" in mine) is (engine == "retail")
        assert {"exact", "culled", "auto"} <= set(mine)
        assert mine["culled"].vertex_error == ErrorStats(0.0, 0.0, 0.0, 0)
        if engine != "retail":
            assert mine["exact"].note == engine
    native = [r for r in rows if r.method == bench.REFERENCE]
    if native:  # a C compiler is there: the reference is bytes-equal to exact (-ffp-contract=off)
        assert len(native) == 1 and native[0].engine == "retail"
        assert native[0].vertex_error == ErrorStats(0.0, 0.0, 0.0, 0)
        checks = [c for c in bench.target_checks(rows, 1e9, 0.5) if "C reference" in c[0]]
        assert len(checks) == 1 and checks[0][0].startswith("culled on town")
        mine, theirs = native[0].head_to_head
        assert mine > 0 and theirs > 0
        assert checks[0][3] is (mine <= theirs)
    else:
        assert any("C compiler" in n for n in notes)


def test_spread_scene_lights_reach_about_half_the_room():
    s = bench.spread_scene(vertices=4000, lights=10)
    assert abs(s.n_vertices - 4000) < 400 and len(s.lights) == 10 and s.n_cells == 1
    d = np.linalg.norm(s.positions[:, None, :] - s.lights.position[None, :, :], axis=2)
    share = (d < 1.3 * bench.SPREAD_FALLOFF).mean()
    assert 0.3 < share < 0.7


def test_bench_scene_names():
    assert bench.bench_scene("spread").name == "spread"
    assert bench.bench_scene("ladder").name == "ladder"
    from aclight.errors import ChoiceError

    with pytest.raises(ChoiceError, match="did you mean 'town'"):
        bench.bench_scene("twon")
    assert set(bench.BENCH_SCENES) == {"hall", "ladder", "spread", "town", "dungeon"}


def test_bench_scene_of_a_capture_file_is_named_after_it(tmp_path):
    needs_hall()
    path = tmp_path / "my-hall.log"
    path.write_bytes(Path(HALL).read_bytes())
    scene = bench.bench_scene(str(path))
    assert scene.name == "my-hall" and scene.n_vertices > 0


# ----------------------------------------------------------------------------- charts


def chart_rows(scenes=(("hall", 135), ("spread", 8000))) -> list[MethodRow]:
    rows = []
    for scene, v in scenes:
        for m, t, e in (("exact", 0.01, 0.0), ("float32", 0.002, 1.0), ("culled", 0.02, 0.0), ("auto", 0.003, 0.0)):
            rows.append(row(m, t * v / 135, e, scene=scene, vertices=v, lights=40))
    return rows


@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG\r\n\x1a\n"), (".SVG", None)])
def test_write_charts_writes_the_format_of_the_suffix(tmp_path, suffix, magic):
    rows = chart_rows() if suffix == ".png" else chart_rows((("hall", 135),))
    path = write_charts(rows, tmp_path / f"chart{suffix}")
    assert path == tmp_path / f"chart{suffix}"
    data = path.read_bytes()
    if magic:
        assert data.startswith(magic)
    else:
        assert b"<svg" in data[:2000]


def test_write_charts_refuses_other_suffixes_and_unwritable_paths(tmp_path):
    with pytest.raises(InputError, match=r"\.txt"):
        write_charts(chart_rows(), tmp_path / "chart.txt")
    with pytest.raises(InputError, match="no suffix"):
        write_charts(chart_rows(), tmp_path / "chart")
    with pytest.raises(InputError, match="cannot write"):
        write_charts(chart_rows((("hall", 135),)), tmp_path / "missing" / "chart.png")
    assert not (tmp_path / "chart.txt").exists()


# ----------------------------------------------------------------------------- CLI


def run(*args):
    return runner.invoke(app, list(args))


def test_cli_bench_json():
    needs_hall()
    result = run("bench", "--scene", "hall", "--runs", "1", "--json")
    assert result.exit_code == EXIT_OK, result.output
    doc = json.loads(result.stdout)
    assert doc["numpy_ceiling_pairs_per_s"] > 0
    retail = [r for r in doc["rows"] if r["engine"] == "retail" and r["method"] != bench.REFERENCE]
    assert [r["method"] for r in retail] == [*METHODS, "auto"]
    assert {r["engine"] for r in doc["rows"]} == {"retail", "acdream", "acdream-fixd", "d3d-naive"}
    assert {r["scene"] for r in doc["rows"]} == {"hall"}
    assert isinstance(doc["notes"], list) and doc["notes"]
    by = {r["method"]: r for r in retail}
    assert by["exact"]["speedup"] == 1.0 and by["culled"]["vertex_error"]["max"] == 0.0
    # the hall is a small scene: exact, unless culled's kernel is loaded (the bench loads it)
    from aclight import kernels

    assert by["auto"]["note"] == ("chose culled" if kernels.available() else "chose exact")
    assert all(r["pairs"] == r["vertices"] * r["lights"] for r in doc["rows"])
    assert isinstance(doc["targets"], list)


def test_cli_bench_refuses_unknown_scenes_and_methods():
    result = run("bench", "--scene", "nosuch", "--runs", "1")
    assert result.exit_code == EXIT_USAGE
    assert "unknown scene (or capture file) 'nosuch'" in flat(result.stderr)
    result = run("bench", "--scene", "twon", "--runs", "1")
    assert result.exit_code == EXIT_USAGE and "did you mean 'town'" in flat(result.stderr)
    result = run("bench", "--scene", "hall", "--method", "culed")
    assert result.exit_code == EXIT_USAGE and "did you mean 'culled'" in flat(result.stderr)
    result = run("bench", "--scene", "hall", "--runs", "0")
    assert result.exit_code == EXIT_USAGE and "--runs" in flat(result.stderr)


def test_cli_bench_methods_in_any_order():
    needs_hall()
    result = run("bench", "--scene", "hall", "--runs", "1", "--method", "culled", "--method", "exact",
                 "--engine", "acdream", "--json")
    assert result.exit_code == EXIT_OK, result.output
    rows = json.loads(result.stdout)["rows"]
    assert [(r["method"], r["engine"]) for r in rows] == [("exact", "acdream"), ("culled", "acdream")]


def test_cli_bench_writes_the_chart(tmp_path):
    needs_hall()
    out = tmp_path / "out.svg"
    result = run("bench", "--scene", "hall", "--runs", "1", "--method", "culled", "--chart", str(out))
    assert result.exit_code == EXIT_OK, result.output
    assert b"<svg" in out.read_bytes()[:2000]
    assert "charts written to" in flat(result.stdout)
    bad = run("bench", "--scene", "hall", "--runs", "1", "--method", "culled", "--chart", str(tmp_path / "o.txt"))
    assert bad.exit_code != EXIT_OK and ".txt" in flat(bad.stderr)


def test_cli_eval_explains_the_method():
    needs_hall()
    result = run("eval", HALL, "--explain")
    assert result.exit_code == EXIT_OK, result.output
    text = flat(result.stdout)
    assert "retail colours by exact" in text
    assert "exact:" in text  # the reason, with --explain only
    plain = flat(run("eval", HALL).stdout)
    assert "retail colours by exact" in plain and "exact: " not in plain.split("retail colours by exact")[1]


def test_cli_diff_takes_a_method():
    needs_hall()
    result = run("diff", HALL, "--method", "culled", "--json")
    assert result.exit_code in (0, 1), result.output
    doc = json.loads(result.stdout)
    assert doc["method"]["chosen"] == "culled"
    assert doc["method"]["reasons"] == ["culled: asked for with --method"]
    # culled gives every engine's own bits: the same walls as exact
    exact = json.loads(run("diff", HALL, "--method", "exact", "--json").stdout)
    assert doc["walls"] == exact["walls"]
    # a retail-only method against acdream (diff's default b): one line, exit 2
    refused = run("diff", HALL, "--method", "select8")
    assert refused.exit_code == 2
    assert "cannot evaluate engine acdream" in flat(refused.stderr) and "Traceback" not in refused.output
    retail_only = run("diff", HALL, "--method", "select8", "--b", "d3d-naive", "--json")
    assert retail_only.exit_code == 2
    auto = json.loads(run("diff", HALL, "--json").stdout)
    assert auto["method"]["chosen"] == "exact" and auto["method"]["tolerance_steps"] == 0.5


def test_cli_eval_refuses_an_unknown_method():
    needs_hall()
    result = run("eval", HALL, "--method", "nosuch")
    assert result.exit_code == EXIT_USAGE
    assert "nosuch" in flat(result.stderr)
    result = run("eval", HALL, "--method", "culed")
    assert result.exit_code == EXIT_USAGE and "did you mean 'culled'" in flat(result.stderr)


def test_chart_labels_that_would_print_over_each_other_are_raised():
    from aclight.report.charts import _label_levels

    # culled and auto at 0 steps and nearly the same time: auto's label goes up a step
    assert _label_levels([(0.0079, 0.0, "culled"), (0.0080, 0.0, "auto")]) == [0, 1]
    # a third near both goes up two; one a decade away, or at another error, stays down
    got = _label_levels([(0.0079, 0.0, "culled"), (0.0080, 0.0, "auto"), (0.0081, 0.0, "compiled C"),
                         (0.2, 0.0, "float32"), (0.0080, 1.0, "select8")])
    assert got == [0, 1, 2, 0, 0]
    # the order the rows come in does not matter, only where they lie
    assert _label_levels([(0.0080, 0.0, "auto"), (0.0079, 0.0, "culled")]) == [1, 0]
    # an error the axis draws at 0 (float32-checked's hundredths of a step) shares 0's row
    assert _label_levels([(0.6, 0.0004, "float32-checked"), (1.1, 0.0, "exact")]) == [0, 1]


def test_the_methods_table_keeps_names_and_figures_whole_at_80_columns():
    # the dungeon's red errors are the widest figures; a wrapping note took the method's room
    from rich.console import Console

    from aclight import report

    rows = [row(m, 0.0052, 2e2, scene="dungeon", vertices=1_020_000, lights=3606)
            for m in ("float32-checked", "wall-centre", "select8")]
    rows.append(row("compiled C (refbake.c)", 1e-4, scene="dungeon", note="cc -O2 -ffp-contract=off; 37.3 pairs"))
    console = Console(width=80, record=True, color_system=None, file=open("/dev/null", "w"))
    console.print(report.method_table(rows, 1.8e9))
    lines = console.export_text().splitlines()
    assert max(map(len, lines)) <= 80 and not any("…" in line for line in lines)
    assert sum(line.split()[:2] == ["dungeon", "float32-checked"] for line in lines) == 1
    assert sum("v 2e+02/2e+02/2e+02" in line for line in lines) == 3
