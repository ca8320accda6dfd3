"""Captures as tables: every light of a frame, the frame's header and summary, the
diagnostics, two captures' lights side by side (``diff A B``), and the parts the live view
(``report.live``) fits to a terminal. Nothing here prints."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

from rich.console import Group
from rich.table import Table
from rich.text import Text

from ..schemas import Capture, Diagnostic, Frame, Light, slot_label
from .common import (
    PATH_STYLE, SEVERITY_STYLE, PlainTable, cell_name, compact_table, fixed, light_range, number, swatch, vector,
)

if TYPE_CHECKING:  # the two-capture diff's result: a diff of one capture does without capdiff
    from ..capdiff import LightDiff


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
    table = PlainTable(title=f"{len(diagnostics)} problems in {source}", title_justify="left")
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


def capture_diff_view(result: LightDiff) -> Group:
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
        header = PlainTable(title="world_lights header", title_justify="left")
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
