"""acdream's own output as the b side of a diff (§10): RenderDoc exports of the EnvCell
shell draw, laid onto a captured cell. No printing.

``parse_spec`` reads the ``renderdoc:VSOUT.csv[,key=value...]`` form the CLI takes;
``renderdoc_cell`` turns an export into a cell when the capture has no geometry;
``attach_renderdoc`` joins the export to an evaluation: the matched cell gets a result
named ``renderdoc`` whose `lit` is what acdream computed, and whose decomposition (where
the bound light set was exported too) is the acdream model's for that very set, so
`explain` and the diff's causes name the lights acdream really bound.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aclight.engines import get_engine
from aclight.engines.acdream import EMPTY, acdream_pool, light_name
from aclight.errors import ImportStageError, UsageError
from aclight.evaluate import CellEvaluation, FrameEvaluation, cell_brightness, cell_label
from aclight.schemas import Cell, Diagnostic, Placement, Vertex

Located = tuple[str, Diagnostic]
"""A diagnostic and the file it is about (the export's own files, not the capture)."""

from . import renderdoc as rd

NAME = "renderdoc"
"""The result's engine name in tables and JSON."""

SPEC_PREFIX = "renderdoc:"

LIGHT_MATCH_M = 1e-2
"""A global light of acdream's buffer is a captured light when their positions agree
within 1 cm (and both are dynamic or both static): acdream stores float32 world positions
taken from the same dat values, so they agree to ~1e-5 m; two torches are metres apart."""

STRIDE_BEFORE_FIXD = 8
"""§10: the dispatcher's light-set buffer holds 8 entries an instance (what D-2 read)."""

STRIDE_AFTER_FIXD = 47
"""§10: the shell's own buffer after Fix D holds 47 an instance."""

SPEC_KEYS = ("vsin", "lightset", "lights", "stride", "instance", "cell")


class SpecError(ImportStageError, UsageError):
    """A ``renderdoc:`` specification that cannot be read, or names a cell the capture lacks."""


class ExportMatchError(ImportStageError):
    """An export whose vertices cannot be laid onto one captured cell (the input's fault)."""


@dataclass(frozen=True)
class RenderDocSpec:
    """Where acdream's exports are and how to read them.

    vs_out    : Mesh Viewer CSV of the shell draw's vertex output (lit's varying).
    vs_in     : its vertex input (cell-local position and normal), or None.
    light_set : the light-set buffer bound at the draw (binding 5), or None.
    lights    : the global light buffer (binding 4), or None.
    stride    : light-set entries per instance (8 before Fix D, 47 after).
    instance  : which instance's entries the shell read.
    cell      : the captured cell the draw is of (None: the cell its vertices match best).
    """

    vs_out: Path
    vs_in: Path | None = None
    light_set: Path | None = None
    lights: Path | None = None
    stride: int = STRIDE_BEFORE_FIXD
    instance: int = 0
    cell: int | None = None


def is_spec(text: str) -> bool:
    return text.startswith(SPEC_PREFIX)


def parse_spec(text: str) -> RenderDocSpec:
    """``renderdoc:VSOUT.csv[,vsin=VSIN.csv][,lightset=FILE][,lights=FILE][,stride=8]
    [,instance=0][,cell=0xA9B40100]``."""
    body = text[len(SPEC_PREFIX):] if is_spec(text) else text
    parts = [p for p in body.split(",")]
    if not parts or not parts[0] or "=" in parts[0]:
        raise SpecError(f"{text!r}: give the vertex output's CSV first, as renderdoc:VSOUT.csv[,vsin=VSIN.csv]")
    values: dict[str, str] = {}
    for part in parts[1:]:
        key, sep, value = part.partition("=")
        if not sep or key not in SPEC_KEYS or not value:
            raise SpecError(f"{text!r}: {part!r} is not key=value with a key of {', '.join(SPEC_KEYS)}")
        values[key] = value

    def integer(key: str, default: int | None, low: int) -> int | None:
        if key not in values:
            return default
        try:
            n = int(values[key], 0)
        except ValueError:
            raise SpecError(f"{text!r}: {key}={values[key]!r} is not an integer") from None
        if n < low:
            raise SpecError(f"{text!r}: {key}={n} must be at least {low}")
        return n

    def path(key: str) -> Path | None:
        return Path(values[key]) if key in values else None

    return RenderDocSpec(
        vs_out=Path(parts[0]), vs_in=path("vsin"), light_set=path("lightset"), lights=path("lights"),
        stride=integer("stride", STRIDE_BEFORE_FIXD, 1), instance=integer("instance", 0, 0),
        cell=integer("cell", None, 0),
    )


Exports = tuple[rd.MeshExport, "rd.MeshExport | None"]
"""The vertex output and (when given) the vertex input of the shell draw, as read."""


def read_exports(spec: RenderDocSpec) -> Exports:
    """The spec's Mesh Viewer CSVs, read once for everything that needs them."""
    vs_out = rd.read_mesh_csv(spec.vs_out)
    vs_in = rd.read_mesh_csv(spec.vs_in) if spec.vs_in is not None else None
    return vs_out, vs_in


def renderdoc_cell(spec: RenderDocSpec, exports: Exports, origin, rotation) -> tuple[Cell, tuple[Located, ...]]:
    """A cell built from the export itself (positions, normals and triangles of the vertex
    input, or of the output when it carries them), placed at ``origin`` (m) turned by
    ``rotation`` (w, x, y, z): for a capture that holds lights and no geometry. The
    exports' own diagnostics are ``attach_renderdoc``'s to report."""
    vs_out, vs_in = exports
    mesh = vs_in if vs_in is not None else vs_out
    positions, normals, triangles = rd.export_geometry(mesh, vs_out if vs_in is not None else None)
    cell = Cell(
        cell_id=spec.cell if spec.cell is not None else 0,
        placement=Placement(origin=tuple(origin), rotation=tuple(rotation)),
        vertices=[Vertex(position=tuple(p), normal=tuple(n), diffuse=None) for p, n in zip(positions, normals)],
        triangles=[tuple(int(i) for i in t) for t in triangles],
        line=1,
    )
    note = Diagnostic(line=None, severity="info", code="renderdoc-geometry",
                      message=f"the walls come from {mesh.source}: {len(positions)} vertices,"
                              f" {len(triangles)} triangles, placed at {tuple(origin)}")
    return cell, ((mesh.source, note),)


def _bound_rows(spec: RenderDocSpec, evaluation: FrameEvaluation) -> tuple[tuple[int, ...] | None, list[Located]]:
    """The light-set entries the shell read, as rows of the evaluation's lights (−1 for an
    empty entry), and what could not be mapped."""
    found: list[Diagnostic] = []
    if spec.light_set is None:
        return None, []
    entries = rd.read_light_set(spec.light_set, spec.stride, spec.instance)
    lights = evaluation.lights.lights
    src = str(spec.light_set)
    if spec.lights is not None:
        table = rd.read_global_lights(spec.lights)
        mapping = np.full(len(table), EMPTY, dtype=np.int64)
        for k in range(len(table)):
            if table.kind[k] == 0:  # directional: not a pool light (§5)
                continue
            near = np.linalg.norm(lights.position - table.position[k], axis=1) < LIGHT_MATCH_M
            near &= lights.is_dynamic == bool(table.dynamic[k])
            if near.any():
                mapping[k] = int(np.flatnonzero(near)[0])
        how = f"matched to the capture by position (within {LIGHT_MATCH_M * 100:g} cm)"
    else:
        mapping = acdream_pool(lights, evaluation.options.viewer_light).rows
        how = "taken as acdream's pool rebuilt from the capture (no global light buffer given)"
        found.append(Diagnostic(line=None, severity="warning", code="renderdoc-pool-assumed",
                                message="the entries index acdream's global lights; without"
                                        " lights=FILE they are " + how))
    rows: list[int] = []
    for i, e in enumerate(int(x) for x in entries):
        if e < 0:
            rows.append(EMPTY)
        elif e >= len(mapping) or mapping[e] == EMPTY:
            rows.append(EMPTY)
            found.append(Diagnostic(line=None, severity="error", code="renderdoc-light-unknown",
                                    message=f"instance {spec.instance} entry {i} names light {e},"
                                            " which is no captured light (left out of the set)"))
        else:
            rows.append(int(mapping[e]))
    shown = ", ".join(light_name(lights, r) for r in rows if r != EMPTY) or "no light"
    found.append(Diagnostic(line=None, severity="info", code="renderdoc-light-set",
                            message=f"instance {spec.instance} (stride {spec.stride}) bound {shown};"
                                    f" entries {how}"))
    return tuple(rows), [(src, d) for d in found]


def attach_renderdoc(evaluation: FrameEvaluation, spec: RenderDocSpec, exports: Exports, model: str = "acdream",
                     lit_varying: str = "vLit") -> tuple[FrameEvaluation, tuple[Located, ...]]:
    """The evaluation narrowed to the cell the export draws, with a ``renderdoc`` result
    on it: lit from the export (NaN where no row matched), on screen min(lit, 1) per
    fragment (§8). With the light set exported, its decomposition is ``model``'s for the
    set acdream bound; without, it holds no light terms (``light_set_name`` "unknown").
    Raises ``RenderDocError`` for an unreadable export, ``ExportMatchError`` when no one cell
    matches, ``SpecError`` for a cell= the capture does not have."""
    vs_out, vs_in = exports
    out_src = vs_out.source
    notes: list[Located] = [(out_src, d) for d in vs_out.diagnostics]
    notes += [(vs_in.source, d) for d in (vs_in.diagnostics if vs_in else ())]
    candidates = [c for c in evaluation.cells if spec.cell is None or c.cell.cell_id == spec.cell]
    if not candidates:
        ids = ", ".join(f"0x{c.cell.cell_id:08x}" for c in evaluation.cells)
        raise SpecError(f"cell=0x{spec.cell:08x} is not among the capture's cells ({ids})")
    # acdream's vertex input is cell-local; its vertex output's positions are world space
    # (vWorldPos), which for a capture is landblock space: without the input, try both
    frames = ("cell-local",) if vs_in is not None else ("cell-local", "landblock")
    for frame in frames:
        matches = []
        for c in candidates:
            if frame == "cell-local":
                pos = np.array([v.position for v in c.cell.vertices], dtype=np.float64).reshape(-1, 3)
                nrm = np.array([v.normal for v in c.cell.vertices], dtype=np.float64).reshape(-1, 3)
            else:
                pos, nrm = c.vertices.positions, c.vertices.normals
            matches.append(rd.match_to_cell(vs_out, pos, nrm, vs_in=vs_in, lit_varying=lit_varying,
                                            cell_label=cell_label(c.cell.cell_id)))
        counts = [int(m.matched.sum()) for m in matches]
        if max(counts):
            break
    best = int(np.argmax(counts))
    if counts[best] == 0:
        raise ExportMatchError(f"{vs_out.source}: no vertex matches any captured cell within"
                        f" {rd.MATCH_TOLERANCE_M * 1000:g} mm (name the cell with cell=0x...)")
    if counts.count(counts[best]) > 1 and spec.cell is None:
        tied = ", ".join(f"0x{c.cell.cell_id:08x}" for c, n in zip(candidates, counts) if n == counts[best])
        raise ExportMatchError(f"{vs_out.source} matches cells {tied} equally well: name one with cell=0x...")
    cell, match = candidates[best], matches[best]
    notes += [(out_src, d) for d in match.diagnostics]
    label = cell_label(cell.cell.cell_id)
    notes.append((out_src, Diagnostic(
        line=None, severity="info", code="renderdoc-cell",
        message=f"{counts[best]} of {label}'s {len(cell.cell.vertices)} vertices matched"
                f" (within {rd.MATCH_TOLERANCE_M * 1000:g} mm, then by normal; positions {frame})")))

    rows, set_notes = _bound_rows(spec, evaluation)
    notes += set_notes
    lights, env = evaluation.lights.lights, evaluation.environment
    base_options = dataclasses.replace(evaluation.options, bound_set=rows if rows is not None else (),
                                       leak=None)
    modelled = get_engine(model)(cell.vertices, lights, env, base_options)
    lit = match.lit
    with np.errstate(invalid="ignore"):
        color = np.minimum(lit, 1.0)
    if rows is not None:
        both = match.matched & np.isfinite(modelled.lit).all(axis=1) & np.isfinite(lit).all(axis=1)
        if both.any():
            gap = np.abs(modelled.lit[both] - lit[both]).max(axis=1)
            worst = int(np.flatnonzero(both)[int(gap.argmax())])
            notes.append((out_src, Diagnostic(
                line=None, severity="info", code="renderdoc-model-gap",
                message=f"{label}: the {model} model with the bound set predicts this lit"
                        f" within {float(gap.max()):.3g} (largest at vertex {worst})")))
    contributions = modelled.contributions if rows is not None else np.zeros_like(modelled.contributions)
    result = dataclasses.replace(
        modelled, engine=NAME, lit=lit, total=lit, color=color,
        contributions=contributions,
        in_light_sum=modelled.in_light_sum if rows is not None else np.zeros_like(modelled.in_light_sum),
        light_set=modelled.light_set if rows is not None else np.zeros(0, dtype=np.int64),
        light_set_name="imported" if rows is not None else "unknown",
        leak_source=f"RenderDoc export {vs_out.source}", leak_point=None, family=None,
    )
    results = {**cell.results, NAME: result}
    brightness = {**cell.brightness, NAME: cell_brightness(cell.geometry, result)}
    joined: CellEvaluation = dataclasses.replace(cell, results=results, brightness=brightness)
    return dataclasses.replace(evaluation, cells=(joined,), engines=(*evaluation.engines, NAME)), tuple(notes)
