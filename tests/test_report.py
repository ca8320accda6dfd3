"""The report layer on its own: renderers take typed inputs and return renderables (nothing
prints); captured text is shown as text, never read as markup or emoji."""

from __future__ import annotations

import math

import pytest
from conftest import FIXTURES, ROOT
from rich.console import Console
from rich.table import Table

from aclight import pipeline, report
from aclight.engines import Options
from aclight.evaluate import WallComparison
from aclight.live import WatchStatus
from aclight.parse import read_capture
from aclight.report.live import WatchScreen, WatchView
from aclight.schemas import Diagnostic

HALL = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")


def text_of(renderable, width: int = 120, height: int | None = None) -> str:
    console = Console(width=width, height=height or 200, record=True, color_system=None, file=open("/dev/null", "w"))
    console.print(renderable)
    return console.export_text()


def test_numbers_keep_nan_and_infinity_and_swatches_survive_huge_values():
    assert report.number(math.nan).plain == "NaN" and report.number(-math.inf).plain == "-Infinity"
    assert report.number(None).plain == "—"
    assert report.fixed(0.5, 3).plain == "0.500"
    # 1e308 · 255 overflows int(); the swatch clamps first and shows the number as it is
    shown = report.swatch((1e308, math.nan, 0.25))
    assert shown.plain == "██ 1e+308 NaN 0.250"  # not its 309 digits
    block = [span for span in shown.spans if span.start == 0]
    assert [(b.end, str(b.style)) for b in block] == [(2, "rgb(255,0,64)")]  # full red, NaN as 0, 0.25·255 rounded


def test_a_swatch_colours_its_block_only_and_its_numbers_stay_in_the_terminals_colour():
    # a white light's numbers in white vanish on a light terminal, a dark one's on a dark one
    console = Console(width=80, color_system="truecolor", force_terminal=True, record=True,
                      file=open("/dev/null", "w"))
    for rgb in ((1.0, 1.0, 1.0), (0.05, 0.05, 0.1)):
        for text in (report.swatch(rgb), report.swatch(rgb, with_numbers=False)):
            parts = list(text.render(console))
            coloured = "".join(s.text for s in parts if s.style and s.style.color is not None)
            assert coloured == "██", (rgb, [(s.text, str(s.style)) for s in parts])


def test_a_diagnostic_line_is_file_line_severity_message_code():
    d = Diagnostic(line=12, severity="error", code="non-finite", message="x is NaN")
    assert report.diagnostic_line("a.log", d) == "a.log:12: error: x is NaN [non-finite]"
    no_line = d.model_copy(update={"line": None})
    assert report.diagnostic_line("a.log", no_line) == "a.log: error: x is NaN [non-finite]"


def test_captured_text_is_never_markup_or_emoji():
    capture = read_capture(HALL)
    frame = next(f for f in capture.frames if f.lights)
    hostile = frame.model_copy(update={"trigger": "[/x] [bold]hit :100: here"})
    shown = text_of(report.frame_view(hostile, "odd[/b]:smile:.log"))
    assert "[/x] [bold]hit :100: here" in shown and "odd[/b]:smile:.log" in shown
    d = Diagnostic(line=100, severity="error", code="x", message="value [/b] at :100:")
    assert "value [/b] at :100:" in text_of(report.diagnostics_table("f:100:.log", [d]))


def test_eval_view_holds_the_walls_the_bake_check_and_the_method():
    result = pipeline.eval_capture(HALL, ["retail", "acdream"], Options())
    shown = text_of(report.eval_view(result), width=160)
    assert "Wall brightness" in shown and "retail bake against the captured vertex colours" in shown
    assert shown.count("c0100/w") == 6 and "retail colours by" in shown
    without = pipeline.eval_capture(HALL, ["acdream"], Options())
    assert "captured vertex colours" not in text_of(report.eval_view(without), width=160)


def test_diff_view_says_how_many_walls_differ_from_the_result():
    result = pipeline.diff_capture(HALL, "retail", "acdream-fixd", Options())
    shown = " ".join(text_of(report.diff_view(result), width=200).split())
    assert f"{len(result.differ)} of {len(result.rows)} walls differ" in shown
    assert "What to change" in shown and "acdream-fixd against retail" in shown


def comparison(wall, verdict, verdicts, undetermined_by=None) -> WallComparison:
    return WallComparison(
        wall=wall, reference="retail", engine="acdream", reference_luminance=0.5, luminance=0.6,
        delta_luminance=0.1, delta_max_channel=0.1, largest_channel_delta=0.1, largest_delta_channel="R",
        hue_shift_deg=0.0, verdict=verdict, reference_rgb=(0.5,) * 3, rgb=(0.6,) * 3, reference_member=None,
        member=None, delta_luminance_range=None, undetermined_by=undetermined_by, verdicts=verdicts,
        delta_rgb_steps=(25.5,) * 3, colour_offset_steps=0.0, delta_e2000=5.0, hue_a_deg=0.0, hue_b_deg=0.0,
        chroma_a=0.0, chroma_b=0.0,
    )


def test_diff_summary_counts_each_verdict_and_leaves_undetermined_walls_out_of_the_gate():
    rows = [
        comparison("c1/w0", "blown out, hue shifted", ("blown out", "hue shifted")),
        comparison("c1/w1", "matches", ("matches",)),
        comparison("c1/w2", "undetermined", ("undetermined",), "D-2"),
    ]
    line = report.diff_summary(rows, "retail", "acdream").plain
    assert line.startswith("1 of 3 walls differ (1 blown out, 1 hue shifted, 1 matches)")
    assert "1 undetermined (D-2)" in line and line.endswith("acdream against retail")


def test_two_identical_captures_say_nothing_changed():
    same = pipeline.diff_two_captures(HALL, HALL)
    shown = text_of(report.capture_diff_view(same.diff))
    assert "no light added, removed or changed" in shown and "0 added, 0 removed, 0 changed" in shown
    other = pipeline.diff_two_captures(HALL, str(FIXTURES / "dt-renderlight-r2.log"))
    assert "removed" in text_of(report.capture_diff_view(other.diff), width=200)


def test_stability_cells_and_the_bench_tables_take_rows_and_return_tables():
    from aclight.stability import StabilityCell

    cell = StabilityCell(method="m", condition="c", status="ok", steps=38.25, worst_vertex=0, steps_vs_exact=None,
                         vertices=3, nonfinite=0, both_nonfinite=0, message=None)
    assert report.cell_text(cell) == ("38.2", "red")
    report.parse_table([])  # no rows: the table and its notes, no target to name


def test_the_parse_bench_table_gives_a_row_one_line_at_80_columns():
    from aclight.bench import MemoryCheck, ParseRow

    rows = [ParseRow(form=form, mode=mode, size_mb=300, seconds=1.4, mb_per_s=214.1, target_mb_per_s=target,
                     frames=4815, lights=577_760, diagnostics=0, peak_rss_mb=98, baseline_rss_mb=20,
                     floor_mb_per_s=423)
            for form, target in (("dt", 100), ("printf", 200)) for mode in ("json", "arrays")]
    shown = text_of(report.parse_table(rows, [MemoryCheck("dt", "json", 10, 300, 88, 95)]), width=80)
    lines = shown.splitlines()
    assert max(len(line.rstrip()) for line in lines) <= 80
    records = [line for line in lines if line.startswith("records")]
    assert [line.split()[:2] for line in records] == [["records", "--json"], ["records", "arrays"]]
    assert "1.07×" in records[0] and "423 51%" in records[0] and "577,760" in records[0]
    assert "(dt 100 MB/s, records 200 MB/s)" in " ".join(lines)
    assert "(dt 100 of 359, records 200 of 543 MB/s)" in " ".join(lines)
    assert any(line.startswith("peak memory dt --json: 88 MB at 10 MB, 95 at 300 MB: 1.08× (≤ 1.2×) met") for line in lines)


def test_the_watch_view_fits_a_short_terminal_and_keeps_the_dynamic_lights():
    frame = [f for f in read_capture(HALL).frames if f.lights and f.num_static_lights is not None][-1]
    status = WatchStatus(source="hall.log", shown=frame, last=frame, frames=3)
    tall = text_of(WatchView(status), height=200)
    assert "S37" in tall and "D1" in tall
    console = Console(width=100, height=20, record=True, force_terminal=True, color_system=None,
                      file=open("/dev/null", "w"))
    console.print(WatchView(status))
    short = console.export_text()
    assert len(short.splitlines()) <= 20 and "D0" in short and "D1" in short and "not shown" in short
    waiting = text_of(WatchView(WatchStatus(source="x.log", waited=3.0, wait=30.0)))
    assert "waiting for x.log to appear (3 s)" in waiting


def test_the_watch_screen_draws_each_status_and_stops():
    console = Console(width=100, height=40, record=True, force_terminal=True, color_system=None,
                      file=open("/dev/null", "w"))
    with WatchScreen(console) as screen:
        screen.update(WatchStatus(source="a.log"))
        screen.update(WatchStatus(source="a.log", state="read", frames=2))
    assert screen._live is None
    assert "read a.log: 2 frames, 0 problems" in console.export_text()


@pytest.mark.parametrize("name", ["capture_view", "lights_table", "eval_table", "diff_view", "stability_table"])
def test_renderers_live_in_the_report_package(name):
    assert getattr(report, name).__module__.startswith("aclight.report.")


def test_the_bench_tables_style_their_figures_instead_of_printing_markup():
    from types import SimpleNamespace

    row = SimpleNamespace(command="aclight diff hall", runs=5, median_s=0.45, min_s=0.4, max_s=0.5,
                          import_median_s=0.15, interpreter_median_s=0.02, target_s=0.5)
    shown = text_of(report.cold_start_table([row]), width=160)
    assert "0.450" in shown and "0.90×" in shown and "[" not in shown


def test_the_cold_start_table_fits_80_columns_uncut():
    from types import SimpleNamespace

    rows = [SimpleNamespace(command=c, runs=7, median_s=0.463, min_s=0.417, max_s=0.681,
                            import_median_s=0.206, interpreter_median_s=0.013, target_s=0.5)
            for c in ("aclight diff hall", "aclight --version")]
    shown = text_of(report.cold_start_table(rows), width=80)
    assert "…" not in shown and "0.417–0.681" in shown and "0.93× of 0.5" in shown
    assert max(len(line) for line in shown.splitlines()) <= 80
