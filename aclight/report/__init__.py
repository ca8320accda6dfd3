"""The report layer: results -> rich renderables (tables, swatches, live views) and chart
files. Renderers take typed inputs (the parser's models, the pipeline's results, the bench's
and the stability map's rows) and never print: the CLI decides where output goes.

- ``common``: numbers, swatches, compact tables, notes.
- ``capture``: a capture's lights, frames and diagnostics; two captures' lights (``diff A B``).
- ``lighting``: ``eval``, ``diff`` and ``explain``.
- ``figures``: ``bench`` and ``stability``.
- ``live``: the screen of ``watch`` and ``capture`` (rich.live).
- ``charts``: bench rows -> PNG / SVG (matplotlib, imported on first use).
"""

from __future__ import annotations

from .capture import (
    capture_diff_view, capture_view, diagnostic_line, diagnostics_table, frame_header, frame_title, frame_view,
    hidden_lights_note, hit_line, lights_table, lights_table_part, other_contents, path_summary, same_world,
    waiting_for_log,
)
from .common import (
    BAKE_RANGE, HARDWARE_RANGE, PATH_STYLE, SEVERITY_STYLE, cell_name, compact_table, fixed, light_range, note,
    number, swatch, vector,
)
from .figures import (
    cell_text, cold_start_table, fragment_table, method_table, parse_table, stability_table, targets_view,
)
from .lighting import (
    STEP, VERDICT_STYLE, brightness_cell, diff_changes, diff_details, diff_legend, diff_summary, diff_table,
    diff_view, eval_table, eval_view, explain_view, family_table, ground_truth_table, light_namer, method_note,
    place_line, range_cell, steps, verdict_text,
)

__all__ = [
    "BAKE_RANGE", "HARDWARE_RANGE", "PATH_STYLE", "SEVERITY_STYLE", "STEP", "VERDICT_STYLE", "brightness_cell",
    "capture_diff_view", "capture_view", "cell_name", "cell_text", "cold_start_table", "compact_table",
    "diagnostic_line", "diagnostics_table", "diff_changes", "diff_details", "diff_legend", "diff_summary",
    "diff_table", "diff_view", "eval_table", "eval_view", "explain_view", "family_table", "fixed", "fragment_table",
    "frame_header", "frame_title", "frame_view", "ground_truth_table", "hidden_lights_note", "hit_line",
    "light_namer", "light_range", "lights_table", "lights_table_part", "method_note", "method_table", "note",
    "number", "other_contents", "parse_table", "path_summary", "place_line", "range_cell", "same_world",
    "stability_table", "steps", "swatch", "targets_view", "vector", "verdict_text", "waiting_for_log",
]
