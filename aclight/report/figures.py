"""Figures as tables: ``aclight bench`` (methods, fragment clamp, parse speed, cold start,
the targets) and ``aclight stability`` (where each method breaks). Inputs are the bench's and
the stability map's rows. Nothing here prints."""

from __future__ import annotations

from typing import TYPE_CHECKING

from rich.console import Group
from rich.table import Table
from rich.text import Text

from .common import PlainTable, compact_table

if TYPE_CHECKING:
    from ..stability import StabilityCell, StabilityMap

def _small(x: float) -> str:
    """An error in steps, short: below a thousandth of a step only its bound is worth a
    column (--json has every digit)."""
    if x == 0:
        return "0"
    return "<.001" if abs(x) < 1e-3 else f"{x:.2g}"


def _steps_cell(stats, label: str = "") -> Text:
    if stats.nonfinite:
        return Text(f"{label}{stats.nonfinite} non-finite", style="magenta")
    style = "green" if stats.max == 0 else ("yellow" if stats.max <= 0.5 else "red")
    return Text(f"{label}{_small(stats.max)}/{_small(stats.mean)}/{_small(stats.p95)}", style=style)


def method_table(rows, ceiling: float | None = None) -> Table:
    """`aclight bench`: a row a (scene, method): time, speed-up over exact, dense-equivalent
    rate (and its ratio to numpy's elementwise ceiling), errors per vertex and per wall.
    Two lines a row (the range under the median, the wall error under the vertex error) so
    that every figure stays whole at 80 columns."""
    title = "evaluation methods: speed against accuracy (one thread)"
    if ceiling:
        title += f"; numpy's elementwise ceiling here: {ceiling:.3g} pairs/s"
    table = compact_table(title=title, title_justify="left")
    for name, justify in (("scene", "left"), ("method", "left"), ("V×L", "right"),
                          ("median s\nmin–max\n×exact", "right"), ("pairs/s\n÷ceiling", "right"),
                          ("err vertex\nerr wall", "right")):
        # a method's note wraps in its column (its name stays whole); every figure stays on its lines
        table.add_column(name, justify=justify, no_wrap=name != "method",  # type: ignore[arg-type]
                         min_width=len("float32-checked") if name == "method" else None,
                         max_width=28 if name == "method" else None, overflow="fold")
    last = None
    for r in rows:
        method = Text(r.method, style="bold" if r.chosen_by_auto else "")
        if r.note:
            method.append(f"\n({r.note})", style="dim")
        errors = _steps_cell(r.vertex_error, "v ")
        errors.append("\n")
        errors.append_text(_steps_cell(r.wall_error, "w "))
        table.add_row(
            r.scene if r.scene != last else "", method, f"{r.vertices}×{r.lights}",
            f"{r.median_s:.4f}\n{r.min_s:.4f}–{r.max_s:.4f}\n{r.speedup:.2f}×",
            f"{r.pairs_per_s:.3g}\n" + (f"{r.pairs_per_s / ceiling:.2f}" if ceiling else "—"),
            errors,
        )
        last = r.scene
    table.caption = (
        "errors: against exact, in 8-bit steps of the largest channel, max/mean/p95 per vertex (v)"
        " and per wall (w) (green 0, yellow ≤ ½, red more). pairs/s: V·L / time, dense-equivalent."
        " Bold: the method auto chose. Walls: coplanar, connected triangles of one cell, as eval and diff"
        f" take them. {len(rows)} rows."
    )
    table.caption_justify = "left"
    return table


def targets_view(checks) -> Table:
    """The issue's targets, each measured as a ratio in the same run."""
    table = compact_table(title="targets", title_justify="left", show_lines=True)
    for name in ("target", "measured", "needed", "met"):
        table.add_column(name, justify="left" if name in ("target", "measured") else "right",
                         no_wrap=name in ("needed", "met"))
    for label, measured, needed, met in checks:
        table.add_row(label, measured, needed, Text("yes" if met else "no", style="green" if met else "red"))
    return table


def fragment_table(rows) -> Table:
    """acdream's fragment clamp: the closed form against k samples a triangle."""
    table = compact_table(title="acdream's fragment clamp (acdream-fixd lit): closed form against k samples"
                                " a triangle", title_justify="left")
    for name in ("scene", "method", "triangles", "median s", "× closed\nform", "triangle err\nmax/mean/p95"):
        table.add_column(name, justify="left" if name in ("scene", "method") else "right", no_wrap=True)
    last = None
    for r in rows:
        table.add_row(r.scene if r.scene != last else "", r.method, f"{r.triangles:,}", f"{r.median_s:.5f}",
                      f"{r.speedup:.2f}×", _steps_cell(r.triangle_error))
        last = r.scene
    table.caption = ("error: against the closed form, 8-bit steps of the largest channel. 1 sample is the"
                     " centroid: the clamp of the triangle's mean, which §8 says is not the mean of the clamp.")
    table.caption_justify = "left"
    return table


def parse_table(rows, memory=()) -> Group:
    """`aclight bench parse`: a row a (form, output, size), one line each at 80 columns,
    then what the columns mean and the memory checks, as wide as the terminal."""
    title = Text("aclight parse speed: one core, a fresh process a row, imports excluded", style="bold")
    table = compact_table()
    for name, justify in (
        ("form", "left"), ("output", "left"), ("MB", "right"), ("s", "right"),
        ("MB/s", "right"), ("vs\ntarget", "right"), ("floor\nMB/s", "right"),
        ("paced", "right"), ("lights", "right"), ("peak\nMB", "right"),
    ):
        table.add_column(name, justify=justify, no_wrap=True)
    targets = {}  # form: (target MB/s, the floor it was set against)
    for r in rows:
        form = "records" if r.form == "printf" else r.form
        style = ("green" if r.ratio >= 1 else "red") if r.mode == "json" else ""
        if r.mode == "json":
            targets[form] = (r.target_mb_per_s, r.target_mb_per_s / r.target_floor_share)
        table.add_row(
            form,
            "--json" if r.mode == "json" else "arrays",
            f"{r.size_mb:.0f}",
            f"{r.seconds:.2f}",
            Text(f"{r.mb_per_s:.1f}", style=style),
            Text(f"{r.ratio:.2f}×", style=style) if r.mode == "json" else "",
            f"{r.floor_mb_per_s:.0f} {r.floor_share:.0%}",
            f"{r.paced_ratio:.2f}×" if r.mode == "json" else "",
            f"{r.lights:,}",
            f"{r.peak_rss_mb:.0f}",
        )
    notes = [
        f"peak memory {'records' if m.form == 'printf' else m.form} {'--json' if m.mode == 'json' else 'arrays'}:"
        f" {m.small_peak_mb:.0f} MB at {m.small_mb:.0f} MB, {m.large_peak_mb:.0f} at {m.large_mb:.0f} MB:"
        f" {m.growth:.2f}× (≤ {m.limit:.1f}×) {'met' if m.met else 'NOT met'}"
        for m in memory
    ]
    shown = ", ".join(f"{form} {mb:.0f} MB/s" for form, (mb, _) in targets.items())
    floors = ", ".join(f"{form} {mb:.0f} of {floor:.0f}" for form, (mb, floor) in targets.items())
    notes = Text("\n".join([
        "--json: parse --json to a null device; arrays: the decoded, checked lights engines read.",
        f"vs target: MB/s over the target's{f' ({shown})' if shown else ''}.",
        "floor: reading, decoding and splitting the same file into lines in Python alone, same"
        " process, and aclight's share of it: it tells a slow machine from a slow parser.",
        "paced: the share of the floor over the share the target asked for when it was set"
        f"{f' ({floors} MB/s)' if floors else ''}: the ratio at this machine's pace today,"
        " beside the target's own.",
        *notes,
    ]))
    return Group(title, table, notes)


def cold_start_table(rows) -> Table:
    """`aclight bench diff`: a row a command, timed from a cold start."""
    table = PlainTable(title="cold start, fresh process per run", title_justify="left")
    # (the median over its range, and the ratio of its target: the table fits 80 columns)
    for name in ("command", "runs", "median s (min–max)", "imports s", "python alone s", "vs target s"):
        table.add_column(name, justify="left" if name == "command" else "right",
                         no_wrap=name in ("median s (min–max)", "vs target s"))
    for r in rows:
        style = "green" if r.median_s <= r.target_s else "red"
        table.add_row(
            r.command, str(r.runs),
            Text.assemble((f"{r.median_s:.3f}", style), f"\n{r.min_s:.3f}–{r.max_s:.3f}"),
            f"{r.import_median_s:.3f} ({r.import_median_s / r.median_s:.0%})",
            f"{r.interpreter_median_s:.3f}",
            Text(f"{r.median_s / r.target_s:.2f}× of {r.target_s:.1f}", style=style),
        )
    return table


# -- stability: method × condition ---------------------------------------------------------


def cell_text(cell: StabilityCell) -> tuple[str, str]:
    """(text, rich style) of a cell: green exactly 0, yellow ≤ 1 step, red > 1, magenta
    non-finite / refused."""
    if cell.status == "refused":
        return "refused", "magenta"
    if cell.status == "non-finite":
        extra = "" if cell.steps is None else f" ({_number(cell.steps)})"
        return f"non-finite ×{cell.nonfinite}{extra}", "magenta"
    if cell.steps is None:
        return "—", "dim"
    style = "green" if cell.steps == 0 else "yellow" if cell.steps <= 1 else "red"
    return _number(cell.steps), style


def _number(x: float) -> str:
    if x == 0:
        return "0"
    if x < 1e-3:
        return f"{x:.1e}"
    return f"{x:.3g}"


def stability_table(smap: StabilityMap) -> Table:
    """Conditions (rows) × methods (columns), each cell the worst error in 8-bit steps,
    coloured; the caption explains the units and the references. Not printed."""
    decimal = [c for c in smap.conditions if smap.references[c] == "decimal"]
    caption = (
        "Worst per-vertex, per-channel |method − reference| in 8-bit steps (1 step = 1/255 of a channel), "
        "over vertices finite in both; bake " + ("quantised (trunc(255·E))" if smap.quantize else "unquantised")
        + ". Reference: " + (f"50-digit decimal §2-§4 for {', '.join(decimal)}; " if decimal else "")
        + "the exact method (float64) elsewhere; a method@engine column against that engine itself, cell by"
        " cell. Green 0, yellow ≤ 1 step, red > 1, magenta: non-finite "
        "(×vertices whose finiteness disagrees with the reference) or refused (an input aclight refuses)."
    )
    table = PlainTable(title="aclight stability: where each method breaks", caption=caption, caption_justify="left",
                  title_justify="left", header_style="bold")
    # conditions down, methods across: seven short method names fit a terminal's width
    table.add_column("condition (* decimal reference)", no_wrap=True)
    for m in smap.methods:
        table.add_column(m, justify="right", no_wrap=True)
    for c in smap.conditions:
        row = []
        for m in smap.methods:
            text, style = cell_text(smap.cell(m, c))
            row.append(Text(text, style=style))
        table.add_row(c + (" *" if smap.references[c] == "decimal" else ""), *row)
    return table
