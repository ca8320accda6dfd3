"""RenderDoc's exports of one acdream draw, as arrays (lighting-models.md §10). No printing.

- `read_mesh_csv`: the Mesh Viewer's CSV of the EnvCell shell draw (vertex input and/or
  vertex output), one `MeshExport` each;
- `match_to_cell`: the export's vertices matched to a captured cell's vertices, giving the
  `lit` acdream computed per cell vertex (`CellMatch`); `export_geometry` when there is no
  captured cell;
- `read_light_set`, `read_global_lights`: the buffers bound at the draw (bindings 5 and 4),
  from the buffer viewer's CSV or raw bytes;
- writers for all of these in RenderDoc's own layout, for fixtures.

Format, as RenderDoc writes it
------------------------------
Read in the public source of baldurk/renderdoc: ``qrenderdoc/Windows/BufferViewer.cpp``
(``BufferViewer::exportData``, the table model's ``headerData`` and ``data``,
``interpretVariant``, ``UnrollConstant``, ``ConfigureColumnsForShader``,
``RT_FetchVertexPipeData``) and ``qrenderdoc/Code/QRDUtils.cpp`` (``Formatter::Format`` for
floating point and its default settings); for how Qt spells infinity, Qt 5's
``QLocaleData::doubleToString`` (``src/corelib/tools/qlocale.cpp``).

Mesh Viewer, Export to CSV (the VS In, VS Out and GS/DS Out tables share one writer):

- A header line, then a line per table row. Cells are joined by a comma and one space; a
  line ends in ``\\n`` (the file is opened in text mode, so CRLF on Windows). No quoting, no
  trailing comma, no byte order mark.
- The header is the column titles: ``VTX``, ``IDX``, then for each element (a vertex
  attribute in VS In; a shader output in VS Out, titled by its variable name, such as
  ``vLit``, else its semantic, with the position output moved to the front) its bare name
  when it has one component, else ``<name>.x``, ``.y``, ``.z``, ``.w``, one per component
  (an element has at most four).
- One row per index of the draw, in draw order (three rows a triangle for a triangle list).
  VTX is the row number from 0; IDX is the index buffer's value for that row plus the base
  vertex (equal to VTX for a draw without indices). So IDX names the vertex, and an indexed
  draw repeats it on every row that uses it. VS In and VS Out of one draw have the same rows
  with the same VTX and IDX. Both print as bare unsigned integers.
- Floats: ``Formatter::Format`` with the user's settings, in the C locale (always ``.``).
  The defaults: fixed notation with 5 decimals, trailing zeros trimmed but 2 decimals kept
  (``1.00``, ``0.12346``); exponent notation with 5 decimals (``1.23457E-06``) when the
  magnitude is below 1e-5 or above 1e7. A value that is not negative gets one leading space
  so the columns line up (`` 1.00``, ``-0.25``, `` 0.00`` also for -0.0), NaN is written
  `` NaN``, and an infinity takes the exponent branch, where Qt upper-cases it: `` INF``,
  ``-INF``. Signed integers get the same leading space (`` 5``, ``-1``); unsigned do not.
- Placeholders: ``---`` for data out of bounds; IDX ``--`` with `` Restart`` for a
  primitive-restart index; ``...`` rows where the table was clamped.
- A matrix element writes its rows into one cell separated by bare newlines, which no CSV
  reader can take apart; acdream's vertex data has none.

Buffer viewer, Export to CSV (a buffer shown with a format such as ``int idx[]``,
``int idx[8]`` or ``GlobalLight gLights[]``): the same writer, with ``Element`` (the element
number) as the first column, then one column per scalar of the row's format: arrays
unrolled to ``name[0]``, ``name[1]``..., struct members prefixed ``outer.inner``, vectors
split into ``.x``..``.w`` (acdream's ``GlobalLight`` gives ``posAndKind.x`` ...
``coneAngleEtc.w``). A buffer's fixed, non-repeated part is exported differently:
``Name,Value,Byte Offset,Type``, one line per entry, the value in double quotes.

Export to Bytes: for a buffer, the bytes of the viewed range as they are in GPU memory
(little-endian on everything RenderDoc runs on); for the Mesh Viewer, per row the bytes of
each element of that row's vertex.

What this module accepts beyond that: any spacing around commas, fields in double quotes,
CRLF or LF, a UTF-8 byte order mark, one trailing comma, numbers in any form Python's
``float`` reads (``nan``, ``NaN``, ``inf``, ``INF``, ``1e-6``) and MSVC's ``1.#INF`` /
``1.#QNAN``. Non-finite values are kept as read and reported, never replaced.
"""

from __future__ import annotations

import csv
import difflib
import io
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ImportStageError, LocatedError, input_error
from ..schemas import Diagnostic

__all__ = [
    "GLOBAL_LIGHT_FIELDS",
    "GLOBAL_LIGHT_FLOATS",
    "LIT_AGREE_RTOL",
    "MATCH_TOLERANCE_M",
    "CellMatch",
    "GlobalLights",
    "MeshExport",
    "RenderDocError",
    "attribute",
    "export_geometry",
    "match_to_cell",
    "normal_attribute",
    "parse_mesh_csv",
    "position_attribute",
    "read_global_lights",
    "read_light_set",
    "read_mesh_csv",
    "write_global_lights_bytes",
    "write_global_lights_csv",
    "write_light_set_bytes",
    "write_light_set_csv",
    "write_mesh_csv",
]

MATCH_TOLERANCE_M = 1e-3
"""1 mm: both clients upload the dat's float32 positions, so one vertex differs only by
float rounding and RenderDoc's 5 decimals (< 1e-5 m), while a cell's distinct vertices lie
centimetres apart or more."""

LIT_AGREE_RTOL = 1e-6
"""Rows of one vertex come from one shader invocation's output: they agree to the digit."""

NORMAL_AGREE_DOT = 0.866
"""cos 30°: a matched vertex whose normal turns further than this from the cell's is
reported — the export's normals and the capture's should be the same authored vectors."""

MAX_MESSAGES = 10
"""Individual messages per kind of problem in a match; the rest are counted in one line."""

MAX_ROW_MESSAGES = 50
"""Individual messages per kind of bad row in a file; the rest are counted in one line."""

GLOBAL_LIGHT_FLOATS = 16
"""float32 per light in binding 4: four vec4s."""

GLOBAL_LIGHT_FIELDS = ("posAndKind", "dirAndRange", "colorAndIntensity", "coneAngleEtc")
"""The vec4 members of acdream's `GlobalLight`, as the buffer viewer titles them."""

LIGHT_KINDS = {0: "directional", 1: "point", 2: "spot"}
"""posAndKind.w as acdream's packer writes it."""

_BAD_TEXT_CHARS = 40
_COMPONENTS = "xyzw"
_MSVC_SPECIALS = {"1.#inf": np.inf, "-1.#inf": -np.inf, "1.#qnan": np.nan, "-1.#qnan": np.nan,
                  "1.#ind": np.nan, "-1.#ind": np.nan, "1.#snan": np.nan, "-1.#snan": np.nan}
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f]")
_CLIP_POSITIONS = ("gl_position", "sv_position")
_MESH_HINT = "a CSV saved with Export to CSV from RenderDoc's Mesh Viewer"
_BUFFER_HINT = "a file saved with Export to CSV or Export to Bytes from RenderDoc's buffer viewer"


class RenderDocError(LocatedError, ImportStageError):
    """An export that cannot be used: ``str()`` is one line, ``file:line: what was wrong``,
    and what would be valid."""


# ---------------------------------------------------------------------------------------
# Mesh Viewer CSV


@dataclass(frozen=True, eq=False)
class MeshExport:
    """One Mesh Viewer table (VS In or VS Out) of one draw, as read.

    Rows are the file's usable data rows, in file (= draw) order; a skipped row is in
    `diagnostics`, not in the arrays.
    """

    source: str
    vtx: NDArray[np.int64]
    """(N,) the VTX column: the row's place in the draw, from 0."""
    idx: NDArray[np.int64]
    """(N,) the IDX column: the vertex the row uses (index value + base vertex)."""
    attributes: dict[str, NDArray[np.float64]]
    """element name -> (N, k) components, in header order ("POSITION" -> (N, 3), "vLit" ...)."""
    lines: NDArray[np.int64]
    """(N,) 1-based line of each row in the file."""
    diagnostics: tuple[Diagnostic, ...] = ()
    header_line: int = 1
    rows_in_file: int = -1
    """Data rows the file has, skipped ones included (-1: the same as len(vtx))."""

    def __post_init__(self) -> None:
        if self.rows_in_file < 0:
            object.__setattr__(self, "rows_in_file", int(len(self.vtx)))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.attributes)

    def __len__(self) -> int:
        return int(len(self.vtx))


def read_mesh_csv(path: str | Path) -> MeshExport:
    """The Mesh Viewer CSV at ``path``. Bad rows are skipped and reported in the result's
    diagnostics; a file without a header, VTX/IDX columns or usable rows raises
    `RenderDocError`, one that cannot be opened `InputError`."""
    source, text = _read_text(path, "RenderDoc CSV export", _MESH_HINT)
    return parse_mesh_csv(text, source)


def parse_mesh_csv(text: str, source: str = "<text>") -> MeshExport:
    """`read_mesh_csv` over text already in memory."""
    if text.startswith("\ufeff"):
        text = text[1:]
    lines = text.split("\n")
    header_line = 0
    header: list[str] = []
    for number, raw in enumerate(lines, 1):
        if raw.strip():
            header_line, header = number, _fields(raw)
            break
    if not header_line:
        raise RenderDocError(source, 1, "empty file: a RenderDoc mesh export starts with a header"
                             " line 'VTX, IDX, <name>.x, ...'")
    if len(header) > 1 and header[-1] == "":
        header.pop()
    upper = [h.upper() for h in header]
    if all(_is_number(h) for h in header):
        raise RenderDocError(source, header_line, "no header row: this line holds numbers; a"
                             " RenderDoc mesh export starts with 'VTX, IDX, <name>.x, ...'")
    if "VTX" not in upper or "IDX" not in upper:
        hint = (" (an 'Element' column: this is a buffer viewer export, not the Mesh Viewer's)"
                if upper and upper[0] == "ELEMENT" else "")
        raise RenderDocError(source, header_line, f"no VTX and IDX columns{hint}; the header has"
                             f" {_quote_list(header)}; a Mesh Viewer export starts 'VTX, IDX, ...'")
    for i, name in enumerate(header):
        if not name:
            raise RenderDocError(source, header_line, f"column {i + 1} of the header has no name")
    vtx_col, idx_col = upper.index("VTX"), upper.index("IDX")
    groups, notes = _group_columns(header, [c for c in range(len(header)) if c not in (vtx_col, idx_col)],
                                   header_line)
    value_cols = [c for cols in groups.values() for c in cols]
    ncols = len(header)

    vtx: list[int] = []
    idx: list[int] = []
    rows: list[list[float]] = []
    row_lines: list[int] = []
    skipped = _RowProblems()
    rows_in_file = 0
    for number in range(header_line + 1, len(lines) + 1):
        raw = lines[number - 1]
        if not raw.strip():
            continue
        rows_in_file += 1
        f = _fields(raw)
        if len(f) == ncols + 1 and f[-1] == "":
            f.pop()
        if len(f) != ncols:
            skipped.add(number, "row-length", f"{len(f)} fields where the header has {ncols};"
                        " row skipped")
            continue
        v, x = f[vtx_col], f[idx_col]
        if v == "..." or x == "...":
            skipped.add(number, "truncated", "'...': RenderDoc clamped the table here, so rows are"
                        " missing from the export; row skipped")
            continue
        if x == "--":
            skipped.add(number, "restart", "primitive restart (IDX '--'); row skipped", "warning")
            continue
        indices = []
        for text, col in ((v, vtx_col), (x, idx_col)):
            try:
                indices.append(int(text))
            except ValueError:
                skipped.add(number, "bad-index", f"column {header[col]!r}: {_clip(text)!r} is not an"
                            " integer; row skipped")
                break
        if len(indices) < 2:
            continue
        vi, xi = indices
        try:
            values = [_number(f[c]) for c in value_cols]
        except ValueError:
            bad = next(c for c in value_cols if not _is_number(f[c]))
            skipped.add(number, "bad-number", f"column {header[bad]!r}: {_clip(f[bad])!r} is not a"
                        " number; row skipped")
            continue
        vtx.append(vi)
        idx.append(xi)
        rows.append(values)
        row_lines.append(number)

    diagnostics = notes + skipped.diagnostics()
    if not rows:
        if rows_in_file == 0:
            raise RenderDocError(source, header_line, "no data rows after the header")
        first = skipped.first[0] if skipped.first else None
        why = f" (first: line {first.line}: {first.message})" if first else ""
        raise RenderDocError(source, header_line, f"no usable data row: all {rows_in_file} rows"
                             f" were skipped{why}")
    data = np.array(rows, dtype=np.float64).reshape(len(rows), len(value_cols))
    attributes: dict[str, NDArray[np.float64]] = {}
    at = 0
    for name, cols in groups.items():
        attributes[name] = data[:, at:at + len(cols)].copy()
        at += len(cols)
    lines_arr = np.asarray(row_lines, dtype=np.int64)
    vtx_arr = np.asarray(vtx, dtype=np.int64)
    diagnostics += _duplicate_vtx(vtx_arr, lines_arr)
    diagnostics += _nonfinite_notes(attributes, lines_arr)
    diagnostics.sort(key=lambda d: (d.line is None, d.line or 0))
    return MeshExport(source=source, vtx=vtx_arr, idx=np.asarray(idx, dtype=np.int64),
                      attributes=attributes, lines=lines_arr, diagnostics=tuple(diagnostics),
                      header_line=header_line, rows_in_file=rows_in_file)


def attribute(mesh: MeshExport, name_or_candidates: str | Iterable[str]) -> NDArray[np.float64] | None:
    """The first of the names the export has, compared case-insensitively; None if none."""
    name = _find_name(mesh, name_or_candidates)
    return None if name is None else mesh.attributes[name]


def position_attribute(mesh: MeshExport) -> NDArray[np.float64] | None:
    """The first element whose name contains "pos" other than the clip-space position
    (gl_Position, SV_Position): acdream's VS In ``aPosition`` (cell-local), VS Out
    ``vWorldPos`` (world space)."""
    name = _position_name(mesh)
    return None if name is None else mesh.attributes[name]


def normal_attribute(mesh: MeshExport) -> NDArray[np.float64] | None:
    """The first element whose name contains "norm" (``aNormal``, ``vNormal``)."""
    name = _normal_name(mesh)
    return None if name is None else mesh.attributes[name]


# ---------------------------------------------------------------------------------------
# Matching an export to a captured cell


@dataclass(frozen=True, eq=False)
class CellMatch:
    """An export's vertex output laid onto a cell's vertices. Diagnostic lines are lines
    of the vertex output file."""

    lit: NDArray[np.float64]
    """(V, 3) the varying per cell vertex (first 3 components); NaN where unmatched."""
    matched: NDArray[np.bool_]
    """(V,) the cell vertex has an export row."""
    triangles: NDArray[np.int64]
    """(T, 3) in cell vertex indices, from the draw's index order (three rows a triangle)."""
    row_to_vertex: NDArray[np.int64]
    """(N,) the cell vertex of each export row, -1 when unmatched."""
    diagnostics: tuple[Diagnostic, ...]


def match_to_cell(
    vs_out: MeshExport,
    cell_positions: ArrayLike,
    cell_normals: ArrayLike | None,
    *,
    vs_in: MeshExport | None = None,
    lit_varying: str = "vLit",
    tolerance_m: float = MATCH_TOLERANCE_M,
    cell_label: str = "the cell",
) -> CellMatch:
    """Each row of ``vs_out`` matched to a cell vertex, and the cell's `lit` from it.

    Positions (and normals) are taken from ``vs_in``'s vertex input when given (cell-local,
    as acdream uploads them; its rows are paired with ``vs_out``'s by VTX), else from
    ``vs_out``'s own position/normal outputs other than the clip position (acdream's are in
    world space: pass the cell's vertices in that frame), else the IDX column is taken as
    the cell's vertex index, with a warning. A row matches the cell vertex within
    ``tolerance_m``; where several lie there (a room corner has one per face), the one
    whose unit normal is closest. Problems are diagnostics; a missing varying or exports of
    different draws raise `RenderDocError`.
    """
    cell_p = np.asarray(cell_positions, dtype=np.float64).reshape(-1, 3)
    cell_n = None if cell_normals is None else np.asarray(cell_normals, dtype=np.float64).reshape(-1, 3)
    if cell_n is not None and len(cell_n) != len(cell_p):
        raise ValueError(f"{len(cell_p)} cell positions but {len(cell_n)} normals")
    v_count = len(cell_p)
    n_rows = len(vs_out)
    lit_rows = _lit_rows(vs_out, lit_varying)
    diags: list[Diagnostic] = []

    reason = np.zeros(n_rows, dtype=np.int8)  # why a row is unmatched, for its message
    row_to_vertex = np.full(n_rows, -1, dtype=np.int64)
    positions, normals, unpaired = _export_frame(vs_out, vs_in, diags)
    if positions is not None:
        reason[~np.isfinite(positions).all(axis=1)] = _NO_POSITION
        reason[unpaired] = _NO_INPUT_ROW
        best, ambiguous, weak = _nearest_vertex(positions, normals, cell_p, cell_n, tolerance_m)
        row_to_vertex[:] = best
        reason[(best < 0) & (reason == 0)] = _TOO_FAR
        if ambiguous.any():
            diags.append(_diag(int(vs_out.lines[ambiguous][0]), "warning", "ambiguous",
                               f"{int(ambiguous.sum())} rows lie within {_mm(tolerance_m)} of"
                               " several cell vertices and no normals tell them apart; took the"
                               " nearest"))
        if weak.any():
            diags.append(_diag(int(vs_out.lines[weak][0]), "warning", "normal-mismatch",
                               f"{int(weak.sum())} rows matched a cell vertex whose normal turns"
                               " more than 30° from the export's; check the cell is the one drawn"))
    else:
        base = 0
        if n_rows and int(vs_out.idx.max()) >= v_count and int(vs_out.idx.max() - vs_out.idx.min()) < v_count:
            base = int(vs_out.idx.min())
        inside = (vs_out.idx - base >= 0) & (vs_out.idx - base < v_count)
        row_to_vertex[inside] = vs_out.idx[inside] - base
        reason[~inside] = _OUT_OF_RANGE
        shift = f" minus {base} (taken as the draw's base vertex)" if base else ""
        diags.append(_diag(vs_out.header_line, "warning", "index-fallback",
                           f"{vs_out.source} has no position besides the clip position and no"
                           f" vertex input was given: took IDX{shift} as {cell_label}'s vertex"
                           " index, unchecked"))

    unmatched = row_to_vertex < 0
    diags += _unmatched_notes(vs_out, positions, cell_p, row_to_vertex, reason, tolerance_m)
    if n_rows and unmatched.all():
        diags.append(_diag(None, "error", "no-match",
                           f"no vertex of {vs_out.source} matches {cell_label}"
                           f" (within {_mm(tolerance_m)} of its {v_count} vertices)"))

    lit = np.full((v_count, 3), np.nan)
    matched = np.zeros(v_count, dtype=bool)
    ok_rows = np.flatnonzero(~unmatched)
    if len(ok_rows):
        vertices, first = np.unique(row_to_vertex[ok_rows], return_index=True)
        first_rows = ok_rows[first]
        lit[vertices] = lit_rows[first_rows]
        matched[vertices] = True
        diags += _disagreements(vs_out, lit_rows, row_to_vertex, ok_rows, lit, lit_varying)
        bad = ~np.isfinite(lit[vertices]).all(axis=1)
        if bad.any():
            rows_bad = first_rows[bad]
            shown = ", ".join(str(int(v)) for v in vertices[bad][:MAX_MESSAGES])
            more = "..." if bad.sum() > MAX_MESSAGES else ""
            diags.append(_diag(int(vs_out.lines[rows_bad[0]]), "warning", "nonfinite-lit",
                               f"{int(bad.sum())} cell vertices ({shown}{more}) have a non-finite"
                               f" {lit_varying} (NaN or INF), first at lines"
                               f" {_line_list(vs_out.lines[rows_bad])}; kept as read"))
        absent = v_count - int(matched.sum())
        if absent:
            diags.append(_diag(None, "info", "cell-vertices-missing",
                               f"{absent} of {cell_label}'s {v_count} vertices have no row in"
                               f" {vs_out.source} (drawn by another draw, or not at all)"))

    triangles, dropped, partial = _triangles(vs_out.vtx, row_to_vertex)
    if partial:
        diags.append(_diag(None, "warning", "not-triangle-list",
                           f"the draw's rows run to VTX {int(vs_out.vtx.max())}, not a whole number"
                           " of triangles: is it a triangle list?"))
    if dropped:
        diags.append(_diag(None, "warning", "triangles-dropped",
                           f"{dropped} triangles dropped: a corner's row was skipped or matched no"
                           f" vertex of {cell_label}"))
    diags.sort(key=lambda d: (d.line is None, d.line or 0))
    return CellMatch(lit=lit, matched=matched, triangles=triangles,
                     row_to_vertex=row_to_vertex, diagnostics=tuple(diags))


def export_geometry(
    mesh: MeshExport, vs_out: MeshExport | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Vertices and triangles from an export itself, for a draw no capture has the cell of.

    One vertex per distinct IDX (the column that names the vertex), in first-seen order:
    positions (V, 3) and normals (V, 3) from ``mesh``'s position and normal elements;
    triangles (T, 3) from the index order, a triangle whose row was skipped left out.
    ``vs_out``, when given, is checked to be the same draw, so that
    ``match_to_cell(vs_out, positions, normals, vs_in=mesh)`` finds these vertices.
    """
    pos_name, nrm_name = _position_name(mesh), _normal_name(mesh)
    for what, name in (("position", pos_name), ("normal", nrm_name)):
        if name is None:
            raise RenderDocError(mesh.source, mesh.header_line, f"no {what} element: the header has"
                                 f" {_quote_list(mesh.names)}; export the VS In table")
    pos = mesh.attributes[pos_name]
    nrm = mesh.attributes[nrm_name]
    for name, a in ((pos_name, pos), (nrm_name, nrm)):
        if a.shape[1] < 3:
            raise RenderDocError(mesh.source, mesh.header_line,
                                 f"{name!r} has {a.shape[1]} components, not 3")
    if vs_out is not None:
        _pair_rows(mesh, vs_out)
    values, first, inverse = np.unique(mesh.idx, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty(len(values), dtype=np.int64)
    rank[order] = np.arange(len(values))
    vertex_of_row = rank[inverse.reshape(-1)]
    first_rows = first[order]
    positions = pos[first_rows, :3].copy()
    normals = nrm[first_rows, :3].copy()
    off = np.abs(pos[:, :3] - positions[vertex_of_row]).max(axis=1)
    bad = np.flatnonzero(off > MATCH_TOLERANCE_M)
    if len(bad):
        row = int(bad[0])
        seen = int(first_rows[vertex_of_row[row]])
        raise RenderDocError(mesh.source, int(mesh.lines[row]),
                             f"IDX {int(mesh.idx[row])} is at {_vec(pos[row])} here but at"
                             f" {_vec(pos[seen])} on line {int(mesh.lines[seen])}: rows of one"
                             " vertex must agree (export the VS In table, not a transformed output)")
    triangles, _, _ = _triangles(mesh.vtx, vertex_of_row)
    return positions, normals, triangles


# ---------------------------------------------------------------------------------------
# Buffers: light sets (binding 5) and global lights (binding 4)


@dataclass(frozen=True, eq=False)
class GlobalLights:
    """acdream's global light buffer, one entry per light (P lights)."""

    position: NDArray[np.float64]
    """(P, 3) world position (posAndKind.xyz)."""
    kind: NDArray[np.int64]
    """(P,) 0 directional, 1 point, 2 spot (posAndKind.w)."""
    direction: NDArray[np.float64]
    """(P, 3) dirAndRange.xyz."""
    range: NDArray[np.float64]
    """(P,) m, already 1.3 x falloff (static) or 1.5 x (dynamic) (dirAndRange.w)."""
    color: NDArray[np.float64]
    """(P, 3) colorAndIntensity.xyz."""
    intensity: NDArray[np.float64]
    """(P,) colorAndIntensity.w."""
    cone: NDArray[np.float64]
    """(P,) full cone angle, radians (coneAngleEtc.x)."""
    dynamic: NDArray[np.bool_]
    """(P,) coneAngleEtc.y > 0.5, as the shader tests it."""

    def __len__(self) -> int:
        return int(len(self.kind))

    def to_floats(self) -> NDArray[np.float32]:
        """(P, 16) float32, the buffer's layout; the two unused floats are 0."""
        out = np.zeros((len(self), GLOBAL_LIGHT_FLOATS), dtype=np.float32)
        out[:, 0:3] = self.position
        out[:, 3] = self.kind
        out[:, 4:7] = self.direction
        out[:, 7] = self.range
        out[:, 8:11] = self.color
        out[:, 11] = self.intensity
        out[:, 12] = self.cone
        out[:, 13] = self.dynamic.astype(np.float32)
        return out


def read_light_set(path: str | Path, stride: int, instance: int | None = None) -> NDArray[np.int64]:
    """The light-set buffer (binding 5): (instances, stride) entries, each an index into
    the global lights or negative for none (the shader skips any index < 0; acdream writes
    -1). With ``instance``, that instance's (stride,) entries.

    ``path``: RenderDoc's Export to Bytes of the buffer (int32, little-endian) or its buffer
    viewer CSV (any format whose values are the int32 entries in order, such as
    ``int instanceLightIdx[]`` or ``int idx[47]``).
    """
    if stride < 1:
        raise ValueError(f"stride must be at least 1, not {stride}")
    source, raw = _read_bytes(path)
    text = _as_text(raw)
    if text is None:
        _check_size(source, len(raw), 4 * stride, f"{stride} int32 entries of 4 bytes per instance")
        values = np.frombuffer(raw, dtype="<i4").astype(np.int64)
    else:
        table = _parse_buffer_csv(text, source, integer=True)
        values = table.values.astype(np.int64)
        if len(values) % stride:
            raise RenderDocError(source, table.header_line,
                                 f"{len(values)} values, not a multiple of the stride {stride}:"
                                 " check the stride (8 in the dispatcher's buffer, 47 in the"
                                 " shell's own) and that the whole buffer was shown")
    sets = values.reshape(-1, stride)
    if instance is None:
        return sets
    if not 0 <= instance < len(sets):
        raise RenderDocError(source, None, f"instance {instance} is not in the buffer: it holds"
                             f" {len(sets)} instances of {stride} entries (0..{len(sets) - 1})")
    return sets[instance].copy()


def read_global_lights(path: str | Path) -> GlobalLights:
    """The global light buffer (binding 4): four float32 vec4 per light (position + kind,
    direction + range, colour + intensity, cone angle + dynamic flag), from Export to Bytes
    or the buffer viewer's CSV (``GlobalLight gLights[]`` or any format listing the 16
    floats of each light in order). A kind that is not 0, 1 or 2, or a flag that is not
    integral, raises `RenderDocError` naming the light."""
    source, raw = _read_bytes(path)
    text = _as_text(raw)
    if text is None:
        _check_size(source, len(raw), 4 * GLOBAL_LIGHT_FLOATS, "four vec4 of float32 per light")
        floats = np.frombuffer(raw, dtype="<f4").astype(np.float64).reshape(-1, GLOBAL_LIGHT_FLOATS)
        light_lines = None
    else:
        table = _parse_buffer_csv(text, source, integer=False)
        if len(table.values) % GLOBAL_LIGHT_FLOATS:
            raise RenderDocError(source, table.header_line,
                                 f"{len(table.values)} values, not a multiple of"
                                 f" {GLOBAL_LIGHT_FLOATS} (four vec4 per light)")
        floats = table.values.reshape(-1, GLOBAL_LIGHT_FLOATS)
        light_lines = table.lines[::GLOBAL_LIGHT_FLOATS]
    kind_f, flag = floats[:, 3], floats[:, 13]
    for i in range(len(floats)):
        line = None if light_lines is None else int(light_lines[i])
        k = kind_f[i]
        if not (np.isfinite(k) and k == round(k) and int(k) in LIGHT_KINDS):
            raise RenderDocError(source, line, f"light {i}: kind (posAndKind.w) {_g(k)} is not 0"
                                 " (directional), 1 (point) or 2 (spot)")
        if not (np.isfinite(flag[i]) and flag[i] == round(flag[i])):
            raise RenderDocError(source, line, f"light {i}: dynamic flag (coneAngleEtc.y)"
                                 f" {_g(flag[i])} is not integral (1 dynamic, 0 static)")
    return GlobalLights(
        position=floats[:, 0:3].copy(), kind=kind_f.astype(np.int64),
        direction=floats[:, 4:7].copy(), range=floats[:, 7].copy(),
        color=floats[:, 8:11].copy(), intensity=floats[:, 11].copy(),
        cone=floats[:, 12].copy(), dynamic=flag > 0.5,
    )


# ---------------------------------------------------------------------------------------
# Writers (fixtures)


def write_mesh_csv(
    path_or_file: str | Path | IO[str],
    columns: dict[str, ArrayLike],
    vtx: ArrayLike,
    idx: ArrayLike,
    *,
    figures: int | None = None,
    newline: str = "\n",
) -> None:
    """A Mesh Viewer CSV in RenderDoc's layout: header ``VTX, IDX, name.x, ...``, cells
    joined by ", ", non-negative numbers led by a space.

    columns : element name -> (N,) or (N, k) values, k <= 4; float arrays print as floats,
        signed integers with RenderDoc's leading space, unsigned and bool without.
    figures : decimals as RenderDoc's formatter writes them (5, its default setting, loses
        precision); None writes the shortest digits that read back as the same float32 value
        in the same notation (what RenderDoc shows with enough figures set), so reading the
        file back is bit-exact (but for -0.0, which RenderDoc writes as 0 either way). Float
        columns are stored as float32, as RenderDoc holds them.
    newline : "\\n"; RenderDoc on Windows writes "\\r\\n".
    """
    vtx_a = np.asarray(vtx).reshape(-1)
    idx_a = np.asarray(idx).reshape(-1)
    n = len(vtx_a)
    if len(idx_a) != n:
        raise ValueError(f"{n} VTX values but {len(idx_a)} IDX values")
    titles = ["VTX", "IDX"]
    cells: list[list[str]] = [[str(int(v)) for v in vtx_a], [str(int(x)) for x in idx_a]]
    for name, values in columns.items():
        a = np.asarray(values)
        if a.ndim == 1:
            a = a.reshape(-1, 1)
        if a.ndim != 2 or len(a) != n:
            raise ValueError(f"column {name!r}: shape {a.shape}, expected ({n},) or ({n}, k)")
        k = a.shape[1]
        if not 1 <= k <= 4:
            raise ValueError(f"column {name!r}: {k} components; a RenderDoc element has 1 to 4")
        titles += [name] if k == 1 else [f"{name}.{c}" for c in _COMPONENTS[:k]]
        cells += [_format_column(a[:, j], figures) for j in range(k)]
    _write_table(path_or_file, titles, cells, n, newline)


def write_light_set_csv(
    path_or_file: str | Path | IO[str],
    sets: ArrayLike,
    *,
    name: str = "instanceLightIdx",
    per_row: int | None = None,
    newline: str = "\n",
) -> None:
    """The light-set buffer as the buffer viewer exports it: ``Element, instanceLightIdx``
    with one int per row (the shader's ``int instanceLightIdx[]``), or with ``per_row``
    ``Element, name[0], ..., name[per_row-1]`` (a format such as ``int idx[8]``)."""
    flat = np.asarray(sets, dtype=np.int64).reshape(-1)
    width = 1 if per_row is None else per_row
    if width < 1 or len(flat) % width:
        raise ValueError(f"{len(flat)} entries do not fill rows of {width}")
    rows = flat.reshape(-1, width)
    titles = ["Element"] + ([name] if per_row is None else [f"{name}[{i}]" for i in range(width)])
    cells = [[str(i) for i in range(len(rows))]]
    cells += [_format_column(rows[:, j].astype(np.int32), None) for j in range(width)]
    _write_table(path_or_file, titles, cells, len(rows), newline)


def write_global_lights_csv(
    path_or_file: str | Path | IO[str],
    lights: GlobalLights,
    *,
    figures: int | None = None,
    newline: str = "\n",
) -> None:
    """The global light buffer as the buffer viewer exports ``GlobalLight gLights[]``:
    ``Element, posAndKind.x, ..., coneAngleEtc.w``, one light a row."""
    floats = lights.to_floats()
    titles = ["Element"] + [f"{m}.{c}" for m in GLOBAL_LIGHT_FIELDS for c in _COMPONENTS]
    cells = [[str(i) for i in range(len(floats))]]
    cells += [_format_column(floats[:, j], figures) for j in range(GLOBAL_LIGHT_FLOATS)]
    _write_table(path_or_file, titles, cells, len(floats), newline)


def write_light_set_bytes(path: str | Path, sets: ArrayLike) -> None:
    """The light-set buffer as Export to Bytes writes it: int32 little-endian, row-major."""
    a = np.asarray(sets)
    if a.size and (a.min() < np.iinfo(np.int32).min or a.max() > np.iinfo(np.int32).max):
        raise ValueError("light-set entries must fit in int32")
    Path(path).write_bytes(a.astype("<i4").tobytes())


def write_global_lights_bytes(path: str | Path, lights: GlobalLights) -> None:
    """The global light buffer as Export to Bytes writes it: 16 float32 per light, LE."""
    Path(path).write_bytes(lights.to_floats().astype("<f4").tobytes())


# ---------------------------------------------------------------------------------------
# Internals: reading


def _read_bytes(path: str | Path) -> tuple[str, bytes]:
    p = Path(path)
    try:
        return str(path), p.read_bytes()
    except OSError as exc:
        raise input_error(p, exc, "RenderDoc buffer export", _BUFFER_HINT) from None


def _read_text(path: str | Path, kind: str, hint: str) -> tuple[str, str]:
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise input_error(p, exc, kind, hint) from None
    # Qt 5 writes the locale's code page; names are ASCII, so replace anything undecodable
    return str(path), raw.decode("utf-8-sig", errors="replace")


def _as_text(raw: bytes) -> str | None:
    """The content as text when it is a CSV export (UTF-8 text whose first line is a
    header), else None: raw bytes of int32 or float32 hold NULs or invalid UTF-8."""
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    if not raw.strip() or b"\x00" in raw:
        return None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        return None
    if _CONTROL.search(text):
        return None
    first = next((ln for ln in text.split("\n") if ln.strip()), "")
    if not re.match(r"\s*\"?[A-Za-z_]", first):
        return None
    return text


def _check_size(source: str, size: int, element: int, what: str) -> None:
    if size % element:
        raise RenderDocError(source, None, f"{size} bytes is not a multiple of {element} ({what}):"
                             " export the whole buffer with Export to Bytes")


@dataclass(frozen=True)
class _BufferTable:
    values: NDArray[np.float64]
    lines: NDArray[np.int64]
    header_line: int


def _parse_buffer_csv(text: str, source: str, *, integer: bool) -> _BufferTable:
    """The values of a buffer viewer CSV, in order: the table form (``Element, ...``: every
    column but Element, row by row) or the fixed-variables form (``Name,Value,...``: the
    value of every leaf entry)."""
    if text.startswith("\ufeff"):
        text = text[1:]
    lines = text.split("\n")
    header_line, header = next(((i, _fields(ln)) for i, ln in enumerate(lines, 1) if ln.strip()))
    if len(header) > 1 and header[-1] == "":
        header.pop()
    upper = [h.upper() for h in header]
    if "VTX" in upper and "IDX" in upper:
        raise RenderDocError(source, header_line, "this is a Mesh Viewer export (VTX, IDX): export"
                             " the buffer from the buffer viewer instead")
    fixed = len(upper) >= 2 and upper[0] == "NAME" and upper[1] == "VALUE"
    skip_first = bool(upper) and upper[0] == "ELEMENT"
    values: list[float] = []
    where: list[int] = []
    parse = _integer if integer else _number
    kind = "an integer" if integer else "a number"
    for number in range(header_line + 1, len(lines) + 1):
        raw = lines[number - 1]
        if not raw.strip():
            continue
        f = _fields(raw)
        if fixed:
            if len(f) < 2 or f[1] == "":
                continue  # a struct or array entry; its members follow
            items = [(f[0], s.strip()) for s in f[1].split(",")]
        else:
            if len(f) == len(header) + 1 and f[-1] == "":
                f.pop()
            if len(f) != len(header):
                raise RenderDocError(source, number, f"{len(f)} fields where the header has"
                                     f" {len(header)}")
            items = list(zip(header, f))[1 if skip_first else 0:]
        for name, s in items:
            try:
                values.append(parse(s))
            except ValueError:
                hint = " (RenderDoc's mark for data out of bounds)" if s.strip() == "---" else ""
                raise RenderDocError(source, number, f"column {name!r}: {_clip(s)!r} is not"
                                     f" {kind}{hint}") from None
            where.append(number)
    return _BufferTable(np.asarray(values, dtype=np.float64), np.asarray(where, dtype=np.int64),
                        header_line)


def _fields(line: str) -> list[str]:
    if '"' in line:
        row = next(csv.reader([line.strip()], skipinitialspace=True), [])
    else:
        row = line.split(",")
    return [f.strip() for f in row]


def _number(s: str) -> float:
    try:
        return float(s)
    except ValueError:
        special = _MSVC_SPECIALS.get(s.strip().lower())
        if special is None:
            raise
        return float(special)


def _integer(s: str) -> float:
    return float(int(s))


def _is_number(s: str) -> bool:
    try:
        _number(s)
    except ValueError:
        return False
    return True


def _group_columns(header: list[str], cols: list[int], header_line: int
                   ) -> tuple[dict[str, list[int]], list[Diagnostic]]:
    """Element name -> its columns in component order: ``name.x`` .. ``name.w`` form one
    element, any other title an element of one component."""
    groups: dict[str, list[tuple[int, int]]] = {}
    notes: list[Diagnostic] = []
    last = None
    for c in cols:
        title = header[c]
        base, dot, comp = title.rpartition(".")
        if dot and base and len(comp) == 1 and comp.lower() in _COMPONENTS:
            key, order = base, _COMPONENTS.index(comp.lower())
        else:
            key, order = title, 0
        if key in groups and key != last:
            n = 2
            while f"{key}#{n}" in groups:
                n += 1
            notes.append(_diag(header_line, "warning", "duplicate-column",
                               f"element {key!r} appears twice in the header; the second is"
                               f" read as {key + '#' + str(n)!r}"))
            key = f"{key}#{n}"
        groups.setdefault(key, []).append((order, c))
        last = key
    return {k: [c for _, c in sorted(v)] for k, v in groups.items()}, notes


class _RowProblems:
    """Skipped rows, one diagnostic each up to MAX_ROW_MESSAGES per code, then a count."""

    def __init__(self) -> None:
        self.first: list[Diagnostic] = []
        self.counts: dict[str, int] = {}
        self.first_line: dict[str, int] = {}
        self.severity: dict[str, str] = {}

    def add(self, line: int, code: str, message: str, severity: str = "error") -> None:
        count = self.counts.get(code, 0) + 1
        self.counts[code] = count
        self.severity[code] = severity
        if count <= MAX_ROW_MESSAGES:
            self.first.append(_diag(line, severity, code, message))
        elif count == MAX_ROW_MESSAGES + 1:
            self.first_line[code] = line

    def diagnostics(self) -> list[Diagnostic]:
        out = list(self.first)
        for code, count in self.counts.items():
            if count > MAX_ROW_MESSAGES:
                out.append(_diag(self.first_line[code], self.severity[code], code,
                                 f"{count - MAX_ROW_MESSAGES} more rows skipped for the same"
                                 " reason from this line on"))
        return out


def _duplicate_vtx(vtx: NDArray[np.int64], lines: NDArray[np.int64]) -> list[Diagnostic]:
    if len(vtx) < 2:
        return []
    order = np.argsort(vtx, kind="stable")
    dup = np.flatnonzero(np.diff(vtx[order]) == 0) + 1
    if not len(dup):
        return []
    row = int(order[dup[0]])
    return [_diag(int(lines[row]), "warning", "duplicate-vtx",
                  f"{len(dup)} rows repeat a VTX already seen (first: VTX {int(vtx[row])});"
                  " triangles use its first row")]


def _nonfinite_notes(attributes: dict[str, NDArray[np.float64]], lines: NDArray[np.int64]
                     ) -> list[Diagnostic]:
    out = []
    for name, a in attributes.items():
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            out.append(_diag(int(lines[bad][0]), "warning", "nonfinite",
                             f"{name!r}: {int(bad.sum())} rows hold NaN or INF (lines"
                             f" {_line_list(lines[bad])}); kept as read"))
    return out


# ---------------------------------------------------------------------------------------
# Internals: matching

_NO_POSITION, _NO_INPUT_ROW, _TOO_FAR, _OUT_OF_RANGE = 1, 2, 3, 4


def _lit_rows(vs_out: MeshExport, lit_varying: str) -> NDArray[np.float64]:
    lit = attribute(vs_out, lit_varying)
    if lit is None:
        close = difflib.get_close_matches(lit_varying, vs_out.names, n=1, cutoff=0.5)
        if not close:
            close = difflib.get_close_matches(lit_varying.lower(), [n.lower() for n in vs_out.names],
                                              n=1, cutoff=0.5)
            close = [n for n in vs_out.names if close and n.lower() == close[0]][:1]
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise RenderDocError(vs_out.source, vs_out.header_line,
                             f"no varying {lit_varying!r}{hint} (elements: {_quote_list(vs_out.names)});"
                             " export the VS Out table, or name the varying that holds lit")
    if lit.shape[1] < 3:
        raise RenderDocError(vs_out.source, vs_out.header_line,
                             f"{lit_varying!r} has {lit.shape[1]} components; lit needs 3")
    return lit[:, :3]


def _export_frame(vs_out: MeshExport, vs_in: MeshExport | None, diags: list[Diagnostic]
                  ) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None, NDArray[np.bool_]]:
    """Positions and normals per vs_out row (None: the export has none), and which rows
    have no vertex input row to take them from."""
    unpaired = np.zeros(len(vs_out), dtype=bool)
    if vs_in is not None:
        pos_name, nrm_name = _position_name(vs_in), _normal_name(vs_in)
        if pos_name is None:
            raise RenderDocError(vs_in.source, vs_in.header_line,
                                 f"no position element in the vertex input (elements:"
                                 f" {_quote_list(vs_in.names)})")
        pair = _pair_rows(vs_in, vs_out)
        pos = _take(vs_in.attributes[pos_name], pair, pos_name, vs_in)
        nrm = None if nrm_name is None else _take(vs_in.attributes[nrm_name], pair, nrm_name, vs_in)
        if nrm is None:
            diags.append(_diag(vs_in.header_line, "warning", "no-normals",
                               f"{vs_in.source} has no normal element: vertices that share a"
                               " position cannot be told apart"))
        return pos, nrm, pair < 0
    pos_name, nrm_name = _position_name(vs_out), _normal_name(vs_out)
    if pos_name is None:
        return None, None, unpaired
    pos = _take(vs_out.attributes[pos_name], None, pos_name, vs_out)
    nrm = None if nrm_name is None else _take(vs_out.attributes[nrm_name], None, nrm_name, vs_out)
    used = pos_name + ("" if nrm_name is None else f" and {nrm_name!r}")
    diags.append(_diag(vs_out.header_line, "info", "positions-from-output",
                       f"matched by the vertex output's {used!r} (no vertex input given): the cell's"
                       " vertices must be in the same frame (acdream's vWorldPos is world space)"))
    return pos, nrm, unpaired


def _take(a: NDArray[np.float64], pair: NDArray[np.int64] | None, name: str, mesh: MeshExport
          ) -> NDArray[np.float64]:
    if a.shape[1] < 3:
        raise RenderDocError(mesh.source, mesh.header_line, f"{name!r} has {a.shape[1]}"
                             " components, not 3")
    a = a[:, :3]
    if pair is None:
        return a
    out = np.full((len(pair), 3), np.nan)
    ok = pair >= 0
    out[ok] = a[pair[ok]]
    return out


def _pair_rows(vs_in: MeshExport, vs_out: MeshExport) -> NDArray[np.int64]:
    """For each vs_out row, the vs_in row of the same VTX (-1: skipped in vs_in). Raises
    when the two are not tables of one draw."""
    if vs_in.rows_in_file != vs_out.rows_in_file:
        raise RenderDocError(vs_out.source, vs_out.header_line,
                             f"{vs_out.rows_in_file} rows, but {vs_in.source} has"
                             f" {vs_in.rows_in_file}: the vertex input and output of one draw have"
                             " one row per index each; export both tables of the same draw")
    order = np.argsort(vs_in.vtx, kind="stable")
    sorted_vtx = vs_in.vtx[order]
    at = np.searchsorted(sorted_vtx, vs_out.vtx)
    at_clipped = np.minimum(at, max(len(sorted_vtx) - 1, 0))
    found = (at < len(sorted_vtx)) & (sorted_vtx[at_clipped] == vs_out.vtx) if len(sorted_vtx) else \
        np.zeros(len(vs_out.vtx), dtype=bool)
    pair = np.where(found, order[at_clipped] if len(order) else -1, -1).astype(np.int64)
    both = np.flatnonzero(pair >= 0)
    differ = both[vs_in.idx[pair[both]] != vs_out.idx[both]]
    if len(differ):
        r = int(differ[0])
        raise RenderDocError(vs_out.source, int(vs_out.lines[r]),
                             f"VTX {int(vs_out.vtx[r])} has IDX {int(vs_out.idx[r])} here but"
                             f" {int(vs_in.idx[pair[r]])} in {vs_in.source}:{int(vs_in.lines[pair[r]])}:"
                             " the two exports are not of the same draw")
    return pair


_GRID_CELL_TOLERANCES = 4
"""Grid cells four tolerances wide: a query's tolerance ball then reaches into a second
cell along an axis only half the time, about 3.4 cell look-ups a query instead of 27."""

_CORNERS = [(bx, by, bz) for bx in (0, 1) for by in (0, 1) for bz in (0, 1)]
_HASH = np.array([0x9E3779B97F4A7C15, 0xC2B2AE3D27D4EB4F, 0x165667B19E3779F9], dtype=np.uint64)


def _grid_hash(cells: NDArray[np.int64]) -> NDArray[np.uint64]:
    """One 64-bit key per grid cell; a collision only adds candidates, which the distance
    test then rejects, so it cannot cause a wrong match."""
    c = cells.astype(np.uint64)
    with np.errstate(over="ignore"):
        return (c[:, 0] * _HASH[0]) ^ (c[:, 1] * _HASH[1]) ^ (c[:, 2] * _HASH[2])


def _grid_cells(p: NDArray[np.float64], size: float) -> NDArray[np.int64]:
    return np.clip(np.floor(p / size), -(2 ** 60), 2 ** 60).astype(np.int64)


def _nearest_vertex(
    q_pos: NDArray[np.float64], q_nrm: NDArray[np.float64] | None,
    c_pos: NDArray[np.float64], c_nrm: NDArray[np.float64] | None, tol: float,
) -> tuple[NDArray[np.int64], NDArray[np.bool_], NDArray[np.bool_]]:
    """Per query, the cell vertex within ``tol`` whose normal is closest (then the nearest,
    then the lowest index), -1 if none; which queries had several candidates but no
    normals to choose; which matched a vertex with a normal more than 30° off."""
    nq = len(q_pos)
    best = np.full(nq, -1, dtype=np.int64)
    ambiguous = np.zeros(nq, dtype=bool)
    weak = np.zeros(nq, dtype=bool)
    q_ok = np.flatnonzero(np.isfinite(q_pos).all(axis=1))
    c_ok = np.flatnonzero(np.isfinite(c_pos).all(axis=1))
    if not len(q_ok) or not len(c_ok):
        return best, ambiguous, weak
    size = _GRID_CELL_TOLERANCES * tol
    origin = c_pos[c_ok].min(axis=0)
    c_keys = _grid_hash(_grid_cells(c_pos[c_ok] - origin, size))
    order = np.argsort(c_keys, kind="stable")
    sorted_keys = c_keys[order]
    run_start = np.flatnonzero(np.r_[True, sorted_keys[1:] != sorted_keys[:-1]])
    run_key = sorted_keys[run_start]
    run_length = np.diff(np.r_[run_start, len(sorted_keys)])
    # a vertex within tol of the query lies in the cell of (query - tol) or of (query + tol)
    # along each axis: at most 2 x 2 x 2 cells, fewer where both ends share a cell
    rel = q_pos[q_ok] - origin
    low, high = _grid_cells(rel - tol, size), _grid_cells(rel + tol, size)
    spans = high != low
    qs, cs = [], []
    for corner in _CORNERS:
        pick_high = np.array(corner, dtype=bool)
        wanted = spans[:, pick_high].all(axis=1)
        if not wanted.any():
            continue
        cells = np.where(pick_high, high[wanted], low[wanted])
        keys = _grid_hash(cells)
        at = np.minimum(np.searchsorted(run_key, keys), len(run_key) - 1)
        hit = run_key[at] == keys
        if not hit.any():
            continue
        at = at[hit]
        count = run_length[at]
        total = int(count.sum())
        within = np.arange(total) - np.repeat(np.cumsum(count) - count, count)
        qs.append(np.repeat(q_ok[wanted][hit], count))
        cs.append(c_ok[order[np.repeat(run_start[at], count) + within]])
    if not qs:
        return best, ambiguous, weak
    q_idx = np.concatenate(qs)
    c_idx = np.concatenate(cs)
    dist = np.linalg.norm(q_pos[q_idx] - c_pos[c_idx], axis=1)
    near = dist <= tol
    q_idx, c_idx, dist = q_idx[near], c_idx[near], dist[near]
    if not len(q_idx):
        return best, ambiguous, weak
    if q_nrm is not None and c_nrm is not None:
        dot = np.einsum("ij,ij->i", _unit(q_nrm[q_idx]), _unit(c_nrm[c_idx]))
        dot = np.where(np.isfinite(dot), dot, -2.0)
    else:
        dot = np.zeros(len(q_idx))
    # sort by query, then best normal, then distance, then vertex index: the first wins
    pick = np.lexsort((c_idx, dist, -dot, q_idx))
    q_sorted = q_idx[pick]
    first = np.flatnonzero(np.r_[True, q_sorted[1:] != q_sorted[:-1]])
    winners = pick[first]
    best[q_idx[winners]] = c_idx[winners]
    if q_nrm is None or c_nrm is None:
        # distinct candidates per query (a hash collision can list one vertex twice)
        c_sorted = c_idx[pick]
        distinct = np.r_[True, (q_sorted[1:] != q_sorted[:-1]) | (c_sorted[1:] != c_sorted[:-1])]
        ambiguous[q_sorted[first[np.add.reduceat(distinct, first) > 1]]] = True
    else:
        weak[q_idx[winners]] = dot[winners] < NORMAL_AGREE_DOT
    return best, ambiguous, weak


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / length


def _unmatched_notes(vs_out: MeshExport, positions: NDArray[np.float64] | None,
                     cell_p: NDArray[np.float64], row_to_vertex: NDArray[np.int64],
                     reason: NDArray[np.int8], tol: float) -> list[Diagnostic]:
    """One error per export vertex (distinct IDX) that matched nothing, up to MAX_MESSAGES."""
    rows = np.flatnonzero(row_to_vertex < 0)
    if not len(rows):
        return []
    _, first = np.unique(vs_out.idx[rows], return_index=True)
    firsts = rows[np.sort(first)]
    out = []
    for r in firsts[:MAX_MESSAGES]:
        x = int(vs_out.idx[r])
        same = rows[vs_out.idx[rows] == x]
        where = f"lines {_line_list(vs_out.lines[same])}" if len(same) > 1 else "its only row"
        why = int(reason[r])
        if why == _NO_INPUT_ROW:
            text = "has no vertex input row (it was skipped there)"
        elif why == _NO_POSITION:
            text = "has a non-finite position"
        elif why == _OUT_OF_RANGE:
            text = f"is not a vertex index of the cell (it has {len(cell_p)} vertices)"
        else:
            p = positions[r]
            finite = np.isfinite(cell_p).all(axis=1)
            if finite.any():
                d = np.linalg.norm(cell_p[finite] - p, axis=1)
                k = int(np.argmin(d))
                nearest = f"; nearest is vertex {int(np.flatnonzero(finite)[k])} at {_mm(float(d[k]))}"
            else:
                nearest = ""
            text = f"at {_vec(p)} matches no cell vertex within {_mm(tol)}{nearest}"
        out.append(_diag(int(vs_out.lines[r]), "error", "unmatched",
                         f"export vertex IDX {x} ({where}) {text}"))
    if len(firsts) > MAX_MESSAGES:
        out.append(_diag(int(vs_out.lines[firsts[MAX_MESSAGES]]), "error", "unmatched",
                         f"{len(firsts) - MAX_MESSAGES} more export vertices match no cell vertex"
                         f" ({len(rows)} rows unmatched in all)"))
    return out


def _disagreements(vs_out: MeshExport, lit_rows: NDArray[np.float64],
                   row_to_vertex: NDArray[np.int64], ok_rows: NDArray[np.int64],
                   lit: NDArray[np.float64], name: str) -> list[Diagnostic]:
    ref = lit[row_to_vertex[ok_rows]]
    agree = np.isclose(lit_rows[ok_rows], ref, rtol=LIT_AGREE_RTOL, atol=1e-12, equal_nan=True).all(axis=1)
    bad_rows = ok_rows[~agree]
    if not len(bad_rows):
        return []
    vertices, first = np.unique(row_to_vertex[bad_rows], return_index=True)
    out = []
    for k in np.argsort(first)[:MAX_MESSAGES]:
        v = int(vertices[k])
        rows = ok_rows[row_to_vertex[ok_rows] == v]
        out.append(_diag(int(vs_out.lines[bad_rows[first[k]]]), "warning", "lit-disagree",
                         f"cell vertex {v}: its rows disagree on {name} (lines"
                         f" {_line_list(vs_out.lines[rows])}: {_vec(lit_rows[rows[0]])} vs"
                         f" {_vec(lit_rows[bad_rows[first[k]]])}); took the first"))
    if len(vertices) > MAX_MESSAGES:
        out.append(_diag(None, "warning", "lit-disagree",
                         f"{len(vertices) - MAX_MESSAGES} more cell vertices whose rows disagree"))
    return out


def _triangles(vtx: NDArray[np.int64], vertex_of_row: NDArray[np.int64]
               ) -> tuple[NDArray[np.int64], int, bool]:
    """Triangles of a triangle list from each row's place in the draw (VTX // 3), so a
    skipped row loses only its own triangle; the number dropped; whether the draw's rows
    are not a whole number of triangles."""
    if not len(vtx):
        return np.zeros((0, 3), dtype=np.int64), 0, False
    keep = vtx >= 0
    count = int(vtx[keep].max()) // 3 + 1 if keep.any() else 0
    table = np.full((count, 3), -1, dtype=np.int64)
    rows = np.flatnonzero(keep)[::-1]  # reversed, so the first row of a repeated VTX wins
    table[vtx[rows] // 3, vtx[rows] % 3] = vertex_of_row[rows]
    whole = (table >= 0).all(axis=1)
    partial = bool(keep.any() and (int(vtx[keep].max()) + 1) % 3)
    return table[whole], int((~whole).sum()) - (1 if partial else 0), partial


def _find_name(mesh: MeshExport, name_or_candidates: str | Iterable[str]) -> str | None:
    candidates = [name_or_candidates] if isinstance(name_or_candidates, str) else list(name_or_candidates)
    lower = {n.lower(): n for n in reversed(list(mesh.attributes))}
    for c in candidates:
        if c.lower() in lower:
            return lower[c.lower()]
    return None


def _first_name(mesh: MeshExport, test: Callable[[str], bool]) -> str | None:
    return next((n for n in mesh.attributes if test(n.lower())), None)


def _position_name(mesh: MeshExport) -> str | None:
    return _first_name(mesh, lambda n: "pos" in n and not any(c in n for c in _CLIP_POSITIONS))


def _normal_name(mesh: MeshExport) -> str | None:
    return _first_name(mesh, lambda n: "norm" in n)


# ---------------------------------------------------------------------------------------
# Internals: writing and messages


def _format_column(values: NDArray, figures: int | None) -> list[str]:
    if values.dtype == np.bool_ or np.issubdtype(values.dtype, np.unsignedinteger):
        return [str(int(v)) for v in values]
    if np.issubdtype(values.dtype, np.integer):
        return [(" " if v >= 0 else "") + str(v) for v in values.astype(np.int64).tolist()]
    f32 = values.astype(np.float32)
    return [_format_float(v, figures) for v in f32]


def _format_float(v: np.float32, figures: int | None) -> str:
    """One float32 as RenderDoc's table shows it (``figures`` decimals at most, 2 at
    least) or, with None, with the shortest digits that read back as the same number."""
    x = float(v)
    exact = np.float64(x)
    if x != x:
        return " NaN"
    if x in (np.inf, -np.inf):
        return " INF" if x > 0 else "-INF"
    lead = "" if x < 0 else " "
    if x == 0:
        return " 0.00"
    if abs(x) < 1e-5 or abs(x) > 1e7:
        if figures is None:
            text = np.format_float_scientific(exact, unique=True, trim="0", exp_digits=2).upper()
        else:
            text = f"{x:.{figures}E}"
        return lead + text
    if figures is None:
        text = np.format_float_positional(exact, unique=True, trim="0")
    else:
        text = f"{x:.{figures}f}".rstrip("0")
    whole, _, decimals = text.partition(".")
    return f"{lead}{whole}.{decimals.ljust(2, '0')}"


def _write_table(path_or_file: str | Path | IO[str], titles: list[str], cells: list[list[str]],
                 n: int, newline: str) -> None:
    out = io.StringIO()
    out.write(", ".join(titles) + newline)
    for r in range(n):
        out.write(", ".join(col[r] for col in cells) + newline)
    text = out.getvalue()
    if isinstance(path_or_file, (str, Path)):
        with open(path_or_file, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
    else:
        path_or_file.write(text)


def _diag(line: int | None, severity: str, code: str, message: str) -> Diagnostic:
    return Diagnostic(line=line, severity=severity, code=code, message=message)


def _clip(text: str) -> str:
    return text if len(text) <= _BAD_TEXT_CHARS else text[: _BAD_TEXT_CHARS - 3] + "..."


def _quote_list(names: Sequence[str]) -> str:
    shown = ", ".join(repr(n) for n in list(names)[:20])
    return (shown + ", ...") if len(names) > 20 else (shown or "nothing")


def _line_list(lines: NDArray[np.int64], at_most: int = 5) -> str:
    shown = ", ".join(str(int(x)) for x in lines[:at_most])
    return shown + (", ..." if len(lines) > at_most else "")


def _vec(v: NDArray[np.float64]) -> str:
    return "(" + ", ".join(_g(float(x)) for x in v) + ")"


def _g(x: float) -> str:
    return f"{x:.6g}"


def _mm(metres: float) -> str:
    return f"{metres * 1000:.3g} mm"
