"""The benchmark's generated captures are real captures, and its figures add up."""

from __future__ import annotations

import pytest

from aclight import bench
from aclight.errors import ChoiceError
from aclight.parse import read_capture


@pytest.mark.parametrize("form", sorted(bench.FORMS))
def test_generated_capture_parses_cleanly_with_every_light(tmp_path, form):
    path = tmp_path / f"{form}.log"
    written = bench.write_capture(path, form, 0.2)
    assert written == path.stat().st_size >= 0.2e6
    capture = read_capture(str(path))
    assert capture.diagnostics == []
    world = [f for f in capture.frames if f.lights]
    assert world, "no frame with lights"
    for frame in world:
        assert frame.num_static_lights == 38 and frame.num_dynamic_lights == 2
        assert sum(l.list == "static" for l in frame.lights) == 38
        assert sum(l.list == "dynamic" for l in frame.lights) == 2
    # the raw-dword records are exact, the dt text is not
    assert all(l.exact for l in world[0].lights) == (form == "printf")


def test_parse_benchmark_rows_are_consistent():
    rows = bench.parse_benchmark(["printf"], 0.4, small_mb=0.1)
    assert [(r.form, r.mode) for r in rows] == [("printf", m) for m in ("json", "data")] * 2
    for r in rows:
        assert r.mb_per_s == pytest.approx(r.size_mb / r.seconds)
        assert r.ratio == pytest.approx(r.mb_per_s / bench.PARSE_TARGETS_MB_S["printf"])
        assert r.lights == 40 * r.frames and r.diagnostics == 0
        assert r.floor_mb_per_s > 0
        # the paced ratio: the share of the floor reached over the share the target asked
        assert r.paced_ratio == pytest.approx(
            (r.mb_per_s / r.floor_mb_per_s) / (200.0 / bench.PARSE_TARGET_FLOORS_MB_S["printf"]))
        assert r.as_dict()["ratio_at_the_floors_pace"] == r.paced_ratio
    # both modes read the same hits of each file
    for size in {r.size_mb for r in rows}:
        assert len({(r.frames, r.lights) for r in rows if r.size_mb == size}) == 1
    checks = bench.memory_checks(rows)
    assert [(c.form, c.mode) for c in checks] == [("printf", "json"), ("printf", "data")]
    for c in checks:
        assert c.small_mb < c.large_mb
        assert c.met == (c.large_peak_mb <= 1.2 * c.small_peak_mb)


def test_parse_benchmark_refuses_an_unknown_form():
    with pytest.raises(ChoiceError, match="did you mean 'dt'"):
        bench.parse_benchmark(["dtt"], 0.1)


def test_cold_start_times_a_real_process():
    row = bench.cold_start(["--version"], runs=1)
    assert row.command == "aclight --version"
    assert 0 < row.min_s <= row.median_s <= row.max_s
    assert row.as_dict()["ratio_to_target"] == pytest.approx(row.median_s / bench.DIFF_TARGET_S)
