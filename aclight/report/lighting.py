"""The lighting commands' results as tables: ``eval`` (each wall under each engine, the
bake against the captured bytes), ``diff`` (b against a, wall by wall, why, what to change)
and ``explain`` (one wall's vertices). Inputs are the pipeline's typed results. Nothing here
prints."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from rich.console import Group
from rich.table import Table
from rich.text import Text

from ..evaluate import CAUSES, STEP
from ..schemas import slot_label
from .common import PlainTable, compact_table, fixed, note, number, swatch

if TYPE_CHECKING:  # the results' types only: the pipeline imports the engines
    from ..evaluate import FrameEvaluation
    from ..pipeline import DiffResult, EvalResult

VERDICT_STYLE = {
    "matches": "green",
    "undetermined": "yellow",
    "blown out": "bold red",
    "too dark": "bold blue",
    "hue shifted": "magenta",
    "undefined": "bold red",
}


def steps(delta: float) -> Text:
    """A brightness difference in 8-bit steps, signed."""
    if not math.isfinite(delta):
        return number(delta)
    return Text(f"{delta / STEP:+.1f}")


def range_cell(r) -> Text:
    """A wall's range over a light-set family (D-2): darkest…brightest, each a swatch and Y."""
    out = swatch(r.min_rgb, with_numbers=False)
    out.append_text(fixed(r.min, 3))
    out.append("…", style="dim")
    out.append_text(swatch(r.max_rgb, with_numbers=False))
    out.append_text(fixed(r.max, 3))
    return out


def brightness_cell(b) -> Text:
    """A wall's mean colour as a swatch and its luminance; over a light-set family (D-2),
    the two ends of its range."""
    if b.range is not None:
        return range_cell(b.range)
    out = swatch(b.mean_rgb, with_numbers=False)
    out.append(" ")
    out.append_text(fixed(b.luminance, 3))
    if b.saturated_share > 0:
        out.append(f" {b.saturated_share:.0%}", style="dim")
    return out


def eval_table(evaluation, engines: Sequence[str], source: str) -> Table:
    """One row a wall, one column an engine: swatch, luminance Y, share of saturated vertices."""
    frame = evaluation.frame
    table = compact_table(
        title=f"Wall brightness — {source}, lights of frame {frame.index}"
        f" ({frame.trigger or 'no breakpoint named'}), {len(frame.lights)} lights",
        title_justify="left",
    )
    table.add_column("wall", no_wrap=True)
    table.add_column("faces", no_wrap=True)
    table.add_column("m²", justify="right", no_wrap=True)
    for name in engines:
        table.add_column(name, no_wrap=True)
    per_engine = {name: {b.wall: b for b in evaluation.brightness(name)} for name in engines}
    for cell in evaluation.cells:
        for wall, place in zip(cell.geometry.walls, cell.places):
            row = [wall.name, place.label, f"{wall.area:.1f}"]
            row += [brightness_cell(per_engine[name][wall.name]) for name in engines]
            table.add_row(*row)
    table.caption = (
        "swatch: mean colour before texture; number: luminance Y; % : vertices with a"
        " saturated channel"
    )
    if any(b.range is not None for name in engines for b in per_engine[name].values()):
        table.caption += "; lo…hi: darkest and brightest over every light set D-2 may have leaked"
    table.caption_justify = "left"
    return table


def ground_truth_table(truths) -> Table:
    table = PlainTable(
        title="retail bake against the captured vertex colours", title_justify="left",
        header_style="bold",
    )
    table.add_column("cell")
    table.add_column("vertices", justify="right")
    table.add_column("channels equal", justify="right")
    table.add_column("max step", justify="right")
    table.add_column("mean step", justify="right")
    for t in truths:
        if not t.channels_compared:
            table.add_row(f"{t.cell_id:08X}", str(t.vertices_compared), "no colours captured", "", "")
            continue
        ok = t.max_step_difference <= 1 and t.fraction_equal >= 0.999
        style = "green" if ok else "red"
        table.add_row(
            f"{t.cell_id:08X}",
            str(t.vertices_compared),
            Text(f"{t.fraction_equal:.2%} of {t.channels_compared}", style=style),
            Text(str(t.max_step_difference), style=style),
            f"{t.mean_step_difference:+.3f}",
        )
    return table


def verdict_text(c) -> str:
    """The verdict as a person reads it: an open one names what leaves it open."""
    return f"{c.verdict} ({c.undetermined_by})" if c.undetermined_by else c.verdict


def _shade(rgb, value: float, decimals: int = 3) -> Text:
    """A swatch block in the colour itself, then the number in the terminal's own colour:
    readable on dark and light backgrounds alike."""
    out = swatch(rgb, with_numbers=False)
    out.append(" ")
    out.append_text(fixed(value, decimals))
    return out


def _wall_b_cell(comparison, b) -> Text:
    """b's side of a diff row: the wall's value, or over a family its darkest…brightest."""
    if b.range is not None:
        return range_cell(b.range)
    return _shade(comparison.rgb or b.mean_rgb, comparison.luminance)


def diff_table(rows, a: str, b: str, places) -> Table:
    """One row a wall, figures only, narrow enough for 80 columns; the prose (each wall's
    detail, the causes) goes under it (``diff_details``, ``diff_changes``).
    `rows`: (comparison, brightness under a, brightness under b); `places`: by wall."""
    table = compact_table()
    table.add_column("wall", no_wrap=True)
    table.add_column("faces", no_wrap=True)
    table.add_column(a, no_wrap=True)
    table.add_column(b, no_wrap=True)
    table.add_column("ΔY", justify="right", no_wrap=True)
    table.add_column("ΔE00", justify="right", no_wrap=True)
    table.add_column("verdict")
    for c, ba, bb in rows:
        place = places.get(c.wall)
        table.add_row(
            c.wall,
            place.label if place else "?",
            _shade(c.reference_rgb or ba.mean_rgb, c.reference_luminance),
            _wall_b_cell(c, bb),
            steps(c.delta_luminance),
            fixed(c.delta_e2000, 1),
            Text(verdict_text(c), style=VERDICT_STYLE.get(c.verdicts[0] if c.verdicts else c.verdict, "")),
        )
    return table


def diff_legend(a: str, b: str, families: bool) -> Text:
    text = (
        f"{a}, {b}: swatch and luminance Y of each wall's mean colour before texture."
        f" ΔY: {b} − {a} in 8-bit steps; ΔE00: CIEDE2000 (1 ≈ just noticeable); faces: where"
        " the wall's surface looks (floor, ceiling, or north/east/south/west: +y is north)."
    )
    if families:
        text += (
            f" lo…hi: {b}'s Y over every light set D-2 may have leaked; ΔY, ΔE00 there: to the set"
            " nearest retail. undetermined: retail lies inside that range, so the capture cannot tell"
            " (`aclight explain --wall W` lists the sets; `--leak SET` pins one)."
        )
    return Text(text, style="dim")


def _signed(values, decimals: int = 1) -> str:
    return " ".join(f"{v:+.{decimals}f}" if math.isfinite(v) else "NaN" for v in values)


def diff_details(rows, causes, places) -> Text:
    """Under the table, one entry a wall that does not match: where it is, ΔR ΔG ΔB in
    steps, the CIELAB hue shift, and why, in the models' terms."""
    out = Text()
    for c, _, _ in rows:
        if c.verdict == "matches":
            continue
        place = places.get(c.wall)
        out.append(c.wall, style="bold")
        if place is not None:
            x, y, z = place.centroid
            out.append(f" ({place.label}, at {x:.1f} {y:.1f} {z:.1f})", style="dim")
        out.append(": ")
        if c.delta_rgb_steps is not None:
            out.append(f"ΔRGB {_signed(c.delta_rgb_steps)}")
        if c.hue_shift_deg is not None and math.isfinite(c.hue_shift_deg):
            out.append(f", hue {c.hue_shift_deg:+.1f}°")
        if c.chroma_a is not None and c.chroma_b is not None and abs(c.chroma_b - c.chroma_a) >= 2.0:
            out.append(f", chroma {c.chroma_a:.0f} → {c.chroma_b:.0f}")
        found = causes.get(c.wall, ())
        if found:
            out.append("; " + "; ".join(x.text for x in found))
        out.append("\n")
    out.rstrip()
    return out


def diff_changes(groups, catalogue, undetermined_family: str | None = None) -> Group:
    """What to change: the walls grouped by cause, most walls first, each with what in
    acdream produces it and what fixes it (``aclight.evaluate.CAUSES``)."""
    items: list = []
    if not groups:
        return Group()
    items.append(Text("What to change", style="bold"))
    for code, walls in groups:
        what, fix = catalogue[code]
        line = Text()
        n = len(walls)
        line.append(f"{n} wall{'s' if n != 1 else ''}: ", style="bold")
        line.append(f"{what}: ")
        line.append(fix, style="green")
        shown = ", ".join(walls[:6]) + (f" and {n - 6} more" if n > 6 else "")
        line.append(f" ({shown})", style="dim")
        items.append(line)
    return Group(*items)


def diff_summary(comparisons, a: str, b: str) -> Text:
    counts: dict[str, int] = {}
    for c in comparisons:
        for v in (c.verdicts or (c.verdict,)):
            counts[v] = counts.get(v, 0) + 1
    open_ = counts.get("undetermined", 0)
    differ = sum(1 for c in comparisons if c.verdict not in ("matches", "undetermined"))
    out = Text()
    out.append(f"{differ} of {len(comparisons)} walls differ", style="bold red" if differ else "bold green")
    parts = [f"{n} {v}" for v, n in sorted(counts.items()) if v != "undetermined"]
    out.append(f" ({', '.join(parts)})" if parts else "")
    if open_:
        family = next(c.undetermined_by for c in comparisons if c.verdict == "undetermined")
        out.append(f"; {open_} undetermined ({family}): the capture cannot tell which light set acdream read",
                   style="yellow")
    out.append(f" — {b} against {a}")
    return out


def _peak(rgb, over: bool = True) -> Text:
    """The largest channel of a colour term; red where it passes 1 (a clamp has work to do)."""
    value = max(rgb)
    if not math.isfinite(value):
        return number(value)
    return Text(f"{value:.2f}", style="bold red" if over and value > 1.0 else "")


def explain_view(expl, refs_label, width: int | None = None) -> Group:
    """One wall under one engine as a matrix, a column per vertex: each light's term after
    its own cap, the light sum before and after its cap, ambient and sun, lights outside
    the sum, the total, and what reaches the screen. Numbers are the largest channel; red
    marks a value above 1, which is where a clamp cuts (or, under D-1, fails to). With a
    ``width``, vertices that do not fit one table go on in the next."""
    items: list = [
        *([Text(place_line(expl.place), style="dim")] if expl.place is not None else []),
        Text(f"{expl.wall} under {expl.engine}: {len(expl.vertices)} vertices; the light sum passes 1"
             f" at {sum(max(v.light_sum) > 1.0 for v in expl.vertices)}, its cap cuts at"
             f" {expl.vertices_light_sum_cut}, the final clamp at {expl.vertices_final_cut}",
             style="bold"),
    ]
    if expl.family:
        items.append(family_table(expl, refs_label))
        items.append(Text(f"vertices under {expl.light_set}: {expl.leak_source} (pick another with --leak)",
                          style="yellow"))
    elif expl.light_set in ("imported", "unknown"):  # acdream's own output (§10)
        items.append(Text(
            f"{expl.leak_source}: total and on screen are acdream's exported lit; "
            + ("the light terms are the acdream model's for the set acdream bound"
               if expl.light_set == "imported" else "no light set exported, so no light terms"),
            style="yellow"))
    elif expl.leak_source:
        items.append(Text(f"light set {expl.light_set}: {expl.leak_source}", style="yellow"))
    first = expl.vertices[0] if expl.vertices else None
    cap = first.light_sum_cap if first else None
    final = first.final_clamp if first else ""
    inside = sorted({s.row: s.light for v in expl.vertices for s in v.light_sum_steps}.items())
    outside = sorted({s.row: s.light for v in expl.vertices for s in v.other_steps}.items())
    labels = [refs_label(light) for _, light in inside] + [f"+ {refs_label(light)}" for _, light in outside]
    label_width = max([len(x) for x in labels] + [len("after its cap"), len("on screen")])
    # as many vertex columns a table as the width holds (each 7 wide), the rest below it
    per_table = max(1, (width - label_width - 1) // 8) if width else len(expl.vertices) or 1
    chunks = [expl.vertices[i:i + per_table] for i in range(0, len(expl.vertices), per_table)] or [()]
    for chunk in chunks:
        table = compact_table()
        table.add_column("step", no_wrap=True)
        for v in chunk:
            table.add_column(f"v{v.vertex}", justify="right", no_wrap=True, min_width=7)

        def row_of(label, values, style: str = "", end_section: bool = False) -> None:
            table.add_row(Text(label, style=style), *values, end_section=end_section)

        def terms_of(steps_of, row):
            return [next((s.term for s in steps_of(v) if s.row == row), (0.0, 0.0, 0.0)) for v in chunk]

        for row, light in inside:
            row_of(refs_label(light), [_peak(t, over=False) for t in terms_of(lambda v: v.light_sum_steps, row)])
        row_of("Σ lights", [_peak(v.light_sum) for v in chunk], "bold")
        row_of("after its cap" if cap else "no cap (D-1)", [_peak(v.light_sum_after_cap) for v in chunk],
               "bold" if cap else "bold red", end_section=True)
        row_of("+ ambient", [_peak(v.ambient, over=False) for v in chunk])
        if any(any(v.sun) for v in expl.vertices):
            row_of("+ sun", [_peak(v.sun, over=False) for v in chunk])
        for row, light in outside:
            row_of(f"+ {refs_label(light)}", [_peak(t, over=False) for t in terms_of(lambda v: v.other_steps, row)])
        row_of("= total", [_peak(v.total) for v in chunk], "bold", end_section=True)
        shown = []
        for v in chunk:
            cell = swatch(v.color, with_numbers=False)
            cell.append(f" {max(v.color):.2f}")
            shown.append(cell)
        row_of("on screen", shown, "bold")
        items.append(table)
    items.append(Text(
        f"numbers: the largest channel; red: above 1. Light terms are after each light's own cap."
        f" Light sum's cap: {cap or 'none'}. Final clamp: {final}.", style="dim"))
    return Group(*items)


def place_line(place) -> str:
    x, y, z = place.centroid
    lx, ly, lz = place.centroid_local
    nx, ny, nz = place.normal
    return (f"{place.wall}: {place.label}, centroid {x:.2f} {y:.2f} {z:.2f} (cell-local {lx:.2f} {ly:.2f}"
            f" {lz:.2f}), normal {nx:+.2f} {ny:+.2f} {nz:+.2f}, {place.area:.1f} m²")


def family_table(expl, refs_label) -> Table:
    """Every light set of the family (D-2) and the wall under each, darkest first."""
    table = compact_table(
        title=f"{expl.wall} under each light set acdream may read (D-2: undetermined by the capture)",
        title_justify="left",
    )
    table.add_column("light set", overflow="fold", ratio=1)
    table.add_column("wall", no_wrap=True)
    table.add_column("its lights", overflow="fold", ratio=1)
    groups: dict[tuple, list] = {}
    for m in expl.family:  # members with the same set and the same result share a row
        groups.setdefault((m.lights, m.luminance), []).append(m)
    order = sorted(groups.values(), key=lambda g: (not math.isfinite(g[0].luminance), g[0].luminance))
    for group in order:
        m = group[0]
        cell = swatch(m.rgb, with_numbers=False)
        cell.append(" ")
        cell.append_text(fixed(m.luminance, 3))
        names = [refs_label(ref).split(" ")[0] for ref in m.lights]
        shown = ", ".join(dict.fromkeys(names)) or "none"
        label = ", ".join(x.member for x in group)
        table.add_row(label, cell, shown, style="bold" if any(x.member == expl.light_set for x in group) else "")
    return table


def method_note(choice, explain: bool = False) -> Text:
    """One line: how retail's colours were computed; with ``explain``, auto's reasons too."""
    out = Text(f"retail colours by {choice.method}", style="dim")
    if explain:
        for reason in choice.reasons:
            out.append(f"\n  {reason}", style="")
    return out


def eval_view(result: EvalResult, explain_method: bool = False) -> Group:
    """``aclight eval``: the walls under each engine, the bake against the captured bytes,
    and how retail's colours were computed."""
    evaluated = result.evaluated
    parts: list = [eval_table(evaluated.evaluation, result.engines, evaluated.source)]
    if result.ground_truth:
        parts.append(ground_truth_table(result.ground_truth))
    parts.append(method_note(evaluated.choice, explain_method))
    return Group(*parts)


def diff_view(result: DiffResult, explain_method: bool = False) -> Group:
    """``aclight diff CAPTURE``: the walls' table and legend, each differing wall's reasons,
    what to change, the verdict's summary and the notes the reader must know of."""
    a, b, rows, places = result.a, result.b, list(result.rows), result.places
    parts: list = [
        Text(f"{b} against {a} — {result.evaluated.source} (tolerance {result.tolerance_steps:g} step of Y and"
             " of each channel)", style="bold"),
        diff_table(rows, a, b, places),
        diff_legend(a, b, result.has_range),
    ]
    details = diff_details(rows, result.causes, places)
    if details.plain:
        parts.append(details)
    parts.append(diff_changes(result.groups, CAUSES))
    parts.append(diff_summary(result.comparisons, a, b))
    parts += [note(line, style="yellow") for line in result.leaked_sets]
    parts += [note(f"{src}: {d.message}", style="cyan") for src, d in result.evaluated.imported if d.severity == "info"]
    parts.append(method_note(result.evaluated.choice, explain_method))
    return Group(*parts)


def light_namer(evaluation: FrameEvaluation):
    """How ``explain_view`` names a light: its slot, with its falloff and intensity."""
    by_ref = {(l.list, l.index): l for l in evaluation.frame.lights}

    def label(ref) -> str:
        if ref is None:
            return "?"
        what = slot_label(ref.list, ref.index)
        light = by_ref.get((ref.list, ref.index))
        return what if light is None else f"{what} (F {light.falloff:g}, I {light.intensity:g})"

    return label
