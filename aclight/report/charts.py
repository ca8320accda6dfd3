"""Benchmark rows -> chart files (PNG or SVG, by the file's suffix). Never prints.

Two charts, as `aclight bench --chart FILE` draws them side by side in one figure:

- error against time, one panel per scene: each method's median time (log) against its worst
  per-vertex error in 8-bit steps (symlog: 0 is a real value here), the Pareto front drawn
  through the methods nothing beats on both;
- time against V·L: how each method's cost grows with the light-vertex pairs of a scene.

matplotlib is imported here only, and with the non-interactive Agg backend: charts are
files, and the machine may have no screen.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import InputError

if TYPE_CHECKING:  # the rows' type only: the bench is a producer, charts draw what it made
    from ..bench import MethodRow

FORMATS = (".png", ".svg")

LABEL_STEP_PT = 9
"""Points a point's label is raised by for each label it would run into."""
LABEL_CHAR_DECADES = 0.045
"""The width of one character of a 7-point label, in decades of a panel's log time axis
(a panel spans about 3 decades in some 350 pixels)."""


def _label_levels(points: Sequence[tuple[float, float, str]]) -> list[int]:
    """For each (time, error, label), how many steps its label is raised so that it does
    not run into the label of a point at the same error a little to its left (labels are
    written to the right of their point): methods of equal error and near times (culled
    and auto, exact and float32-checked at 0 steps) would print over each other."""
    import math

    def height(err: float) -> int:  # errors the symlog axis draws at one height: a row
        return 0 if not err > 1e-3 else 1 + round(4 * (math.log10(err) + 3))

    order = sorted(range(len(points)), key=lambda k: (height(points[k][1]), points[k][0]))
    placed: list[tuple[float, int, int, int]] = []  # (log time, row, level, label length)
    levels = [0] * len(points)
    for k in order:
        t, err, label = points[k]
        x, row = (math.log10(t) if t > 0 else -12.0), height(err)
        level = 0
        while any(r == row and lv == level and x - px < LABEL_CHAR_DECADES * n
                  for px, r, lv, n in placed):
            level += 1
        placed.append((x, row, level, len(label)))
        levels[k] = level
    return levels


def write_charts(rows: Sequence[MethodRow], path: str | Path,
                 fronts: Mapping[str, Sequence[MethodRow]] | None = None) -> Path:
    """Draw both charts into ``path`` (.png or .svg); returns the path written.

    fronts : each scene's Pareto front (``bench.pareto_front``), drawn through its rows;
             a scene without one has no front drawn.
    """
    rows = [r for r in rows if r.engine == "retail"]  # the charts compare methods on retail
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise InputError(f"{path}: a chart is written as {' or '.join(FORMATS)}; got {path.suffix or 'no suffix'!r}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    scenes = list(dict.fromkeys(r.scene for r in rows))
    methods = list(dict.fromkeys(r.method for r in rows))
    colours = {m: plt.get_cmap("tab10")(i % 10) for i, m in enumerate(methods)}
    panels = len(scenes) + 1
    cols = min(3, panels)
    rows_n = -(-panels // cols)
    fig, grid = plt.subplots(rows_n, cols, figsize=(4.6 * cols, 4.0 * rows_n), squeeze=False)
    axes = list(grid.flat)
    for ax in axes[panels:]:
        ax.set_visible(False)
    for ax, scene in zip(axes, scenes):
        mine = [r for r in rows if r.scene == scene]
        levels = _label_levels([(r.median_s, r.vertex_error.max, r.method) for r in mine])
        for r, level in zip(mine, levels):
            ax.scatter(r.median_s, r.vertex_error.max, color=colours[r.method], s=40, zorder=3,
                       edgecolor="black" if r.chosen_by_auto else "none", label=r.method)
            ax.annotate(r.method, (r.median_s, r.vertex_error.max), fontsize=7,
                        xytext=(4, 4 + LABEL_STEP_PT * level), textcoords="offset points")
        front = list((fronts or {}).get(scene, ()))
        ax.plot([r.median_s for r in front], [r.vertex_error.max for r in front],
                color="grey", linestyle="--", linewidth=1, zorder=2, label="Pareto front")
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())  # minor labels of a short range collide
        ax.set_yscale("symlog", linthresh=0.01)
        ax.set_ylim(0, 5 * max(1.0, max(r.vertex_error.max for r in mine)))
        ax.set_xlabel("median time (s)")
        ax.set_ylabel("worst vertex error (8-bit steps)")
        v, l = mine[0].vertices, mine[0].lights
        ax.set_title(f"{scene}: {v:,} vertices × {l} lights", fontsize=9, pad=12)
        ax.grid(True, which="both", linewidth=0.3)
    ax = axes[panels - 1]
    for m in methods:
        mine = sorted((r for r in rows if r.method == m), key=lambda r: r.pairs)
        ax.plot([r.pairs for r in mine], [r.median_s for r in mine], marker="o", color=colours[m], label=m)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("V·L (light-vertex pairs)")
    ax.set_ylabel("median time (s)")
    ax.set_title("cost against scene size", fontsize=9)
    ax.grid(True, which="both", linewidth=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=110)
    except OSError as exc:
        raise InputError(f"{path}: cannot write the chart ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)
    return path
