"""What every report shares: numbers as people read them, colour swatches, compact tables.
Nothing here prints."""

from __future__ import annotations

import math
from collections.abc import Sequence

from rich import box
from rich.table import Table
from rich.text import Text

from ..schemas import Light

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


FIXED_LIMIT = 1e9
"""Beyond this a value is no lighting figure but a corrupt one: shown as %g."""


def fixed(value: float | None, decimals: int) -> Text:
    """A float with fixed decimals, for columns that line up; one too large for a column
    (a corrupt 1e308) in the short form of ``number``, never as its 300 digits."""
    if value is None or not math.isfinite(value) or abs(value) >= FIXED_LIMIT:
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
    # (a Text's own style covers all it holds: the block is a span of its own)
    out = Text()
    out.append("██", style=f"rgb({r},{g},{b})")
    if with_numbers:
        out.append(Text(" "))
        out.append_text(vector(rgb[:3], 3))
    return out


def _plain(value):
    return Text(value) if isinstance(value, str) else value


class PlainTable(Table):
    """A rich Table whose titles, captions and cells given as ``str`` are plain text: a
    captured trigger, path or value ("[/x]", "file:100:") is shown as it is on any console,
    never read as markup or as an emoji code. Styled parts come as ``Text``."""

    def __init__(self, *headers, title=None, caption=None, **kwargs) -> None:
        super().__init__(*headers, title=_plain(title), caption=_plain(caption), **kwargs)

    def add_row(self, *renderables, **kwargs) -> None:
        super().add_row(*(_plain(r) for r in renderables), **kwargs)


def compact_table(**kwargs) -> Table:
    """A table of figures drawn without side borders and with one space between columns,
    so that it fits 80 columns."""
    kwargs.setdefault("box", box.SIMPLE_HEAD)
    kwargs.setdefault("header_style", "bold")
    kwargs.setdefault("padding", (0, 0))  # the column separator is the one space
    return PlainTable(pad_edge=False, show_edge=False, collapse_padding=True, **kwargs)


def cell_name(cell_id: int | None) -> Text | str:
    return Text("—", style="dim") if cell_id is None else f"{cell_id:08X}"


def light_range(light: Light) -> float | None:
    if light.falloff is None:
        return None
    return light.falloff * (BAKE_RANGE if light.path == "bake" else HARDWARE_RANGE)



def note(text: str, style: str = "") -> Text:
    """One line of commentary under a table (a model choice the reader must know of)."""
    return Text(text, style=style)
