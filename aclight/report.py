"""Results -> rich renderables. Nothing here prints; the CLI decides where output goes."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from rich.console import Group
from rich.table import Table
from rich.text import Text

from .schemas import Capture, Diagnostic, Frame, Light, slot_label

BAKE_RANGE = 1.3
HARDWARE_RANGE = 1.5
"""Range as a multiple of falloff: the bake's gate (1.3·F) and D3D's Range (1.5·F)."""

SEVERITY_STYLE = {"error": "bold red", "warning": "yellow", "info": "cyan"}
PATH_STYLE = {"bake": "dark_orange", "hardware": "deep_sky_blue1"}


def number(value: float | None, digits: int = 6) -> Text:
    """A float as people read it; NaN and infinity stand out, missing values are dim."""
    if value is None:
        return Text("—", style="dim")
    if math.isnan(value):
        return Text("NaN", style="bold red")
    if math.isinf(value):
        return Text("Infinity" if value > 0 else "-Infinity", style="bold red")
    return Text(f"{value:.{digits}g}")


def fixed(value: float | None, decimals: int) -> Text:
    """A float with fixed decimals, for columns that line up."""
    if value is None or not math.isfinite(value):
        return number(value)
    return Text(f"{value:.{decimals}f}")


def vector(values: Sequence[float] | None, decimals: int = 2) -> Text:
    if values is None:
        return Text("—", style="dim")
    out = Text()
    for i, v in enumerate(values):
        if i:
            out.append(" ")
        out.append_text(fixed(v, decimals))
    return out


def _byte(channel: float) -> int:
    """A display byte of a channel: clamped to [0, 1] first, so a huge value (1e308 · 255
    would overflow) shows as full, a NaN as 0."""
    if not math.isfinite(channel):
        return 0
    return int(max(0.0, min(1.0, channel)) * 255 + 0.5)


def swatch(rgb: Sequence[float] | None, with_numbers: bool = True) -> Text:
    """A block of the colour (clamped for display) and, by default, its numbers."""
    if rgb is None:
        return Text("—", style="dim")
    r, g, b = (_byte(c) for c in rgb[:3])
    # a block in the colour's foreground, the numbers apart in the terminal's own colour:
    # a background style would carry over to them and hide light text on a light colour
    out = Text("██", style=f"rgb({r},{g},{b})")
    if with_numbers:
        out.append(Text(" "))
        out.append_text(vector(rgb[:3], 3))
    return out


def compact_table(**kwargs) -> Table:
    """A table of figures drawn without side borders and with one space between columns,
    so that it fits 80 columns."""
    from rich import box

    kwargs.setdefault("box", box.SIMPLE_HEAD)
    kwargs.setdefault("header_style", "bold")
    kwargs.setdefault("padding", (0, 0))  # the column separator is the one space
    return Table(pad_edge=False, show_edge=False, collapse_padding=True, **kwargs)


def cell_name(cell_id: int | None) -> Text | str:
    return Text("—", style="dim") if cell_id is None else f"{cell_id:08X}"


def light_range(light: Light) -> float | None:
    if light.falloff is None:
        return None
    return light.falloff * (BAKE_RANGE if light.path == "bake" else HARDWARE_RANGE)


def frame_title(frame: Frame, source: str | None = None) -> str:
    where = f"{source}, " if source else ""
    trigger = frame.trigger or "no breakpoint named"
    return f"Frame {frame.index} — {trigger} ({where}line {frame.line})"


def lights_table(frame: Frame, source: str | None = None) -> Table:
    table = compact_table(title=frame_title(frame, source), title_justify="left")
    # a column of "point" says nothing: shown only when some light is of another type
    types = {light.type for light in frame.lights}
    show_type = types != {"point"}
    table.add_column("slot", justify="right", no_wrap=True)
    table.add_column("path", no_wrap=True)
    if show_type:
        table.add_column("type", no_wrap=True)
    table.add_column("colour r g b", no_wrap=True)
    table.add_column("I", justify="right", no_wrap=True)
    table.add_column("F", justify="right", no_wrap=True)
    table.add_column("range", justify="right", no_wrap=True)
    table.add_column("position x y z m", no_wrap=True)
    table.add_column("cell", no_wrap=True)
    for light in frame.lights:
        path = Text(light.path or "?", style=PATH_STYLE.get(light.path or "", ""))
        slot = slot_label(light.list, light.index)
        row = [slot, path]
        if show_type:
            row.append(light.type or Text("?", style="red"))
        row += [
            swatch(light.color),
            number(light.intensity),
            number(light.falloff),
            fixed(light_range(light), 2),
            vector(light.position, 2),
            cell_name(light.cell_id),
        ]
        table.add_row(*row)
    table.caption = ("slot: S static, D dynamic · I intensity · F falloff (m) · range: 1.3·F bake, 1.5·F hardware"
                     + ("" if show_type else " · every light a point light"))
    table.caption_justify = "left"
    return table


def frame_header(frame: Frame) -> Text:
    """Ambient, sun and the counts the client reported."""
    out = Text()
    out.append("ambient ")
    out.append_text(swatch(frame.ambient_color))
    out.append("   sun ")
    if frame.sunlight_valid:
        out.append_text(swatch(frame.sunlight_color))
        out.append(" toward ")
        out.append_text(vector(frame.sunlight))
    else:
        out.append("off" if frame.sunlight_valid is False else "—", style="dim")
    out.append(
        f"   client counts: {_count(frame.num_static_lights)} static,"
        f" {_count(frame.num_dynamic_lights)} dynamic"
    )
    return out


def _count(value: int | None) -> str:
    return "?" if value is None else str(value)


def path_summary(frame: Frame) -> Text:
    """`38 static → bake, 2 dynamic → hardware`."""
    counts: dict[tuple[str, str], int] = {}
    for light in frame.lights:
        key = (light.list, light.path or "?")
        counts[key] = counts.get(key, 0) + 1
    if not counts:
        return Text("no lights", style="dim")
    parts = [f"{n} {lst} → {path}" for (lst, path), n in sorted(counts.items(), reverse=True)]
    return Text(", ".join(parts), style="bold")


def other_contents(frame: Frame) -> Text | None:
    """Cells and hardware slots of a frame, one line each kind."""
    parts = []
    for cell in frame.cells:
        parts.append(
            f"cell 0x{cell.cell_id:08X}: {len(cell.vertices)} vertices, "
            f"{len(cell.triangles)} triangles"
        )
    if frame.hardware_slots:
        slots = ", ".join(
            f"{s.slot}→{'?' if s.light is None else s.light.list[0].upper() + str(s.light.index)}"
            for s in frame.hardware_slots
        )
        parts.append(f"hardware slots {slots}")
    return Text("; ".join(parts)) if parts else None


def frame_view(frame: Frame, source: str | None = None) -> Group:
    items: list = []
    if frame.lights:
        items += [lights_table(frame, source), frame_header(frame), path_summary(frame)]
    else:
        items.append(Text(frame_title(frame, source), style="bold"))
    extra = other_contents(frame)
    if extra is not None:
        items.append(extra)
    items.append(Text(""))
    return Group(*items)


def same_world(a: Frame, b: Frame) -> bool:
    """Two hits that dumped the same lights and world state."""
    keys = ("ambient_color", "sunlight_color", "sunlight", "sunlight_valid", "lights")
    return bool(a.lights) and all(getattr(a, k) == getattr(b, k) for k in keys)


def capture_view(capture: Capture, frames: Iterable[Frame] | None = None) -> Group:
    """Each frame's table; a frame that repeats the last table shown is one line."""
    items = []
    shown: Frame | None = None
    for frame in capture.frames if frames is None else frames:
        if shown is not None and same_world(frame, shown):
            line = Text(frame_title(frame, capture.source), style="bold")
            line.append(f": the same {len(frame.lights)} lights as frame {shown.index}", style="")
            extra = other_contents(frame)
            items += [line] + ([extra] if extra else []) + [Text("")]
            continue
        items.append(frame_view(frame, capture.source))
        if frame.lights:
            shown = frame
    return Group(*items)


def diagnostics_table(source: str, diagnostics: Sequence[Diagnostic]) -> Table:
    table = Table(title=f"{len(diagnostics)} problems in {source}", title_justify="left")
    table.add_column("line", justify="right")
    table.add_column("severity")
    table.add_column("light")
    table.add_column("problem", overflow="fold")
    for d in diagnostics:
        table.add_row(
            "—" if d.line is None else str(d.line),
            Text(d.severity, style=SEVERITY_STYLE[d.severity]),
            "" if d.light is None else f"{d.light.list} {d.light.index}",
            d.message,
        )
    return table


def diagnostic_line(source: str, d: Diagnostic) -> str:
    """`file:line: severity: message [code]`, the form editors and grep understand."""
    where = source if d.line is None else f"{source}:{d.line}"
    return f"{where}: {d.severity}: {d.message} [{d.code}]"


# -- lighting: eval, diff, explain --------------------------------------------------------

VERDICT_STYLE = {
    "matches": "green",
    "undetermined": "yellow",
    "blown out": "bold red",
    "too dark": "bold blue",
    "hue shifted": "magenta",
    "undefined": "bold red",
}
STEP = 1 / 255
"""One 8-bit step: the retail pipeline's resolution, and the unit differences are read in."""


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
    table = Table(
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


def note(text: str, style: str = "") -> Text:
    """One line of commentary under a table (a model choice the reader must know of)."""
    return Text(text, style=style)


CHANGE_STYLE = {"added": "green", "removed": "red", "changed": "yellow"}


def _slot(list_name: str, index: int | None) -> str:
    return "—" if index is None else slot_label(list_name, index)


def _field_value(value) -> Text:
    if isinstance(value, tuple):
        return vector(value, 3)
    if isinstance(value, float):
        return number(value)
    return Text("—", style="dim") if value is None else Text(str(value))


def _changes_text(change) -> Text:
    out = Text()
    if change.slot_changed:
        out.append(f"slot {_slot(change.list, change.index_a)} → {_slot(change.list, change.index_b)}")
    for f in change.fields:
        if out:
            out.append("; ")
        if f.name == "position" and change.moved_m is not None:
            out.append(f"moved {change.moved_m:.3g} m")
            continue
        out.append(f"{f.name} ")
        out.append_text(_field_value(f.a))
        out.append(" → ")
        out.append_text(_field_value(f.b))
    return out


def capture_diff_view(result) -> Group:
    """Two captures' lights: one row per light added, removed or changed, then a summary."""
    table = compact_table(
        title=f"{result.a_source} (frame {result.a_frame}) → {result.b_source} (frame {result.b_frame})",
        title_justify="left",
    )
    for name, justify in (("change", "left"), ("list", "left"), ("slot a", "right"),
                          ("slot b", "right"), ("light", "left"), ("position", "right"),
                          ("what differs", "left")):
        # figures whole on one line; the prose column takes what is left
        table.add_column(name, justify=justify, no_wrap=name != "what differs")  # type: ignore[arg-type]
    for change in [*result.removed, *result.added, *result.changed]:
        position = change.position_b if change.position_b is not None else change.position_a
        light = swatch(change.color, with_numbers=False)
        light.append(f" I {change.intensity:g} F {change.falloff:g}" if change.intensity is not None
                     and change.falloff is not None else " ?")
        table.add_row(
            Text(change.change, style=CHANGE_STYLE[change.change]), change.list,
            _slot(change.list, change.index_a), _slot(change.list, change.index_b),
            light, vector(position, 2), _changes_text(change),
        )
    parts: list = []
    if result.frame_fields:
        header = Table(title="world_lights header", title_justify="left")
        for name in ("field", "a", "b"):
            header.add_column(name)
        for f in result.frame_fields:
            header.add_row(f.name, _field_value(f.a), _field_value(f.b))
        parts.append(header)
    s = result.summary
    summary = Text(
        f"{s.lights_a} → {s.lights_b} lights: {s.added} added, {s.removed} removed,"
        f" {s.changed} changed ({s.slot_changed} in another slot, {s.moved} moved),"
        f" {s.unchanged} unchanged",
        style="bold" if not result.identical else "green",
    )
    if s.lights_a or s.lights_b:
        parts.insert(0, table if (result.added or result.removed or result.changed) else
                     Text("no light added, removed or changed", style="green"))
    parts.append(summary)
    return Group(*parts)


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
        table.add_column(name, justify=justify, no_wrap=True)  # type: ignore[arg-type]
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
    table = Table(title="targets", title_justify="left", header_style="bold")
    for name in ("target", "measured", "needed", "met"):
        table.add_column(name, justify="left" if name == "target" else "right")
    for label, measured, needed, met in checks:
        table.add_row(label, measured, needed, Text("yes" if met else "no", style="green" if met else "red"))
    return table


def method_note(choice, explain: bool = False) -> Text:
    """One line: how retail's colours were computed; with ``explain``, auto's reasons too."""
    out = Text(f"retail colours by {choice.method}", style="dim")
    if explain:
        for reason in choice.reasons:
            out.append(f"\n  {reason}", style="")
    return out


def fragment_table(rows) -> Table:
    """acdream's fragment clamp: the closed form against k samples a triangle."""
    table = Table(title="acdream's fragment clamp (acdream-fixd lit): closed form against k samples a triangle",
                  title_justify="left", header_style="bold")
    for name in ("scene", "method", "triangles", "median s", "× closed form", "triangle err max/mean/p95"):
        table.add_column(name, justify="left" if name in ("scene", "method") else "right")
    last = None
    for r in rows:
        table.add_row(r.scene if r.scene != last else "", r.method, f"{r.triangles:,}", f"{r.median_s:.5f}",
                      f"{r.speedup:.2f}×", _steps_cell(r.triangle_error))
        last = r.scene
    table.caption = ("error: against the closed form, 8-bit steps of the largest channel. 1 sample is the"
                     " centroid: the clamp of the triangle's mean, which §8 says is not the mean of the clamp.")
    table.caption_justify = "left"
    return table


def parse_table(rows) -> Table:
    """`aclight bench parse`: a row a (form, output, size)."""
    table = Table(
        title="aclight parse speed (one core, fresh process per row, import time excluded)",
        title_justify="left",
    )
    for name, justify in (
        ("form", "left"), ("output", "left"), ("size MB", "right"), ("s", "right"),
        ("MB/s", "right"), ("target", "right"), ("ratio", "right"), ("lights", "right"),
        ("peak RSS MB", "right"), ("of which imports", "right"), ("line split MB/s", "right"),
    ):
        table.add_column(name, justify=justify)
    for r in rows:
        style = "green" if r.ratio >= 1 else "red"
        table.add_row(
            r.form,
            "arrays" if r.mode == "data" else "models",
            f"{r.size_mb:.0f}",
            f"{r.seconds:.2f}",
            f"[{style}]{r.mb_per_s:.1f}[/]",
            f"{r.target_mb_per_s:.0f}",
            f"[{style}]{r.ratio:.2f}×[/]",
            f"{r.lights:,}",
            f"{r.peak_rss_mb:.0f}",
            f"{r.baseline_rss_mb:.0f}",
            f"{r.floor_mb_per_s:.0f} ({r.mb_per_s / r.floor_mb_per_s:.0%})",
        )
    table.caption = (
        "arrays: decoded, validated and checked lights, as engines read them; models: also"
        " one pydantic model per light, as --json and the tables need. Peak memory should"
        " not grow with size. line split: reading and splitting the same file in Python"
        " alone, the floor under any line parser on this machine (and aclight's share of it)."
    )
    table.caption_justify = "left"
    return table


def cold_start_table(rows) -> Table:
    """`aclight bench diff`: a row a command, timed from a cold start."""
    table = Table(title="cold start, fresh process per run", title_justify="left")
    for name in ("command", "runs", "median s", "min–max s", "imports s", "python alone s", "target s", "ratio"):
        table.add_column(name, justify="left" if name == "command" else "right")
    for r in rows:
        style = "green" if r.median_s <= r.target_s else "red"
        table.add_row(
            r.command, str(r.runs), f"[{style}]{r.median_s:.3f}[/]",
            f"{r.min_s:.3f}–{r.max_s:.3f}",
            f"{r.import_median_s:.3f} ({r.import_median_s / r.median_s:.0%})",
            f"{r.interpreter_median_s:.3f}",
            f"{r.target_s:.1f}", f"[{style}]{r.median_s / r.target_s:.2f}×[/]",
        )
    return table


# -- watch: a live view that fits the terminal --------------------------------------------
def lights_table_part(frame: Frame, shown: Sequence[Light], source: str | None = None) -> Table:
    """The frame's light table with only the lights `shown` and no legend: the compact
    form for a terminal too short for every row (the rows left out are named by
    `hidden_lights_note`)."""
    table = lights_table(frame.model_copy(update={"lights": list(shown)}), source)
    table.caption = None
    return table


def _slot_span(lights: Sequence[Light]) -> str:
    first, last = slot_label(lights[0].list, lights[0].index), slot_label(lights[-1].list, lights[-1].index)
    return first if len(lights) == 1 else f"{first}–{last}"


def hidden_lights_note(hidden: Sequence[Light]) -> Text:
    """`… S12–S37 not shown (26 static lights; …)`: the lights a compact table left out."""
    spans, counts = [], []
    for list_name in ("static", "dynamic"):
        of_list = [light for light in hidden if light.list == list_name]
        if of_list:
            spans.append(_slot_span(of_list))
            counts.append(f"{len(of_list)} {list_name}")
    noun = "light" if len(hidden) == 1 else "lights"
    return Text(
        f"… {', '.join(spans)} not shown ({' and '.join(counts)} {noun};"
        " widen/heighten the terminal or use aclight parse)",
        style="yellow",
    )


def hit_line(frame: Frame) -> Text:
    """One line for a hit that is not the world's lights: which it was, what it dumped."""
    out = Text("last hit: ", style="bold")
    out.append(f"frame {frame.index} — {frame.trigger or 'no breakpoint named'} (line {frame.line}): ")
    parts = []
    if frame.lights:
        labels = [slot_label(light.list, light.index) for light in frame.lights]
        shown = ", ".join(labels[:8]) + (f" and {len(labels) - 8} more" if len(labels) > 8 else "")
        parts.append(f"light{'s' if len(labels) > 1 else ''} {shown}")
    contents = other_contents(frame)
    if contents is not None:
        parts.append(contents.plain)
    out.append("; ".join(parts) or "nothing dumped")
    out.no_wrap = True
    out.overflow = "ellipsis"
    return out


def waiting_for_log(source: str, waited: float, wait: float) -> Group:
    """The screen while the log does not exist yet."""
    return Group(
        Text(f"waiting for {source} to appear ({waited:.0f} s) — is cdb writing it with .logopen?"),
        Text(f"giving up after {wait:g} s — Ctrl-C stops", style="dim"),
    )
