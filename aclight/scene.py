"""Hand-written scene files: cells nobody captured, as TOML. No printing.

A scene file adds cells to a capture's lights (``aclight eval CAPTURE --scene FILE``)::

    version = 1
    description = "an annex beside the meeting hall"

    [[cells]]
    cell_id = "0xA9B40130"            # or an integer: 0xA9B40130, 2847146288
    origin = [118.3, 93.2, 60.0]      # landblock placement, m (default [0, 0, 0])
    rotation = [0.947, 0, 0, 0.321]   # (w, x, y, z), unit (default identity)

    [[cells.boxes]]                   # a room: 4 walls, floor and ceiling
    min = [-3.0, -2.5, 0.0]           # cell-local, m
    max = [3.0, 2.5, 3.5]
    subdivide = 2                     # quads per face edge (default 1)
    inward = true                     # normals into the box (default true)

    [[cells]]
    cell_id = 0xA9B40131
    vertices = [                      # cell-local, m; normals as authored
        { position = [0, 0, 0], normal = [0, 1, 0] },
        { position = [2, 0, 0], normal = [0, 1, 0] },
        { position = [2, 0, 2], normal = [0, 1, 0] },
    ]
    triangles = [[0, 2, 1]]

A cell gives either ``boxes`` or ``vertices`` with ``triangles``. Units: metres; the
rotation is a quaternion (w, x, y, z) turning cell-local into landblock space (z up).
"""

from __future__ import annotations

import inspect
import json
import math
import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

from pydantic import (
    BeforeValidator,
    Field,
    Strict,
    ValidationError,
    WithJsonSchema,
    field_validator,
    model_validator,
)

from .errors import InputError, LocatedError, input_error
from .schemas import Cell, Model, Placement, Vertex

SCENE_VERSION = 1
"""The only scene file format there is: a file says so (``version = 1``) so that a later
format can be told apart instead of misread."""

ROTATION_NORM_TOLERANCE = 1e-3
"""A rotation further than this from unit length is refused: four decimals per component
(0.7071) already land within 1e-4, so a larger error is a typo, not rounding, and
normalising it silently would place the cell somewhere the author did not write."""

CELL_ID_MAX = 0xFFFF_FFFF
"""Cell ids are the client's 32-bit unsigned dwords (landblock << 16 | cell)."""

SUBDIVIDE_MAX = 64
"""Quads per box face edge at most: 64 gives 6·64²·2 = 49,152 triangles a box, far finer
than per-vertex lighting can show; a typo like 1000 would build 12 million."""

SCENE_VERTEX_BUDGET = 10_000
"""Vertices a scene file may add in all, counted from the declared shapes before any is
built: each costs a model and per-vertex work in every engine, about 0.3 ms and 20 kB
end to end, so 10,000 keep ``eval --scene`` within a few seconds and a few hundred MB.
Boxes are what multiply: one line ``subdivide = 64`` asks for 6·65² = 25,350 vertices,
so 20 such boxes in 1.6 kB of TOML once took 45 s and 3.8 GB. A single box fits up to
``subdivide = 39`` (9,600 vertices); explicit vertices count one each."""

SCENE_NESTING_MAX = 32
"""Tables and arrays nested deeper are refused: a scene needs 5 levels (cells, a cell, its
boxes, a box, its min), and each level costs Python recursion in tomllib and in messages."""

# (?<!\s): a search starts on the first space of a run only, not again on each later one
TOML_POSITION = re.compile(r"(?<!\s)\s*\(at line ([0-9]+), column ([0-9]+)\)\s*$")
TOML_AT_END = re.compile(r"(?<!\s)\s*\(at end of document\)\s*$")


class SceneError(LocatedError, ValueError):
    """A scene file that parses but does not describe valid cells, or is not TOML.

    ``str()`` is one line: ``source:line: what was wrong, and what would be valid``.
    """


class _Problem(ValueError):
    """A validator's complaint about a part of the value it checks: ``subpath`` is appended
    to pydantic's loc so the message names the exact field (``triangles[3]``)."""

    def __init__(self, subpath: tuple[str | int, ...], message: str) -> None:
        super().__init__(message)
        self.subpath = subpath


# ----------------------------------------------------------------------------- value types


def _show(value: Any, limit: int = 80) -> str:
    """A value as TOML would spell it, on one line, cut to about ``limit`` characters."""
    text = _spell(value, limit)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _spell(value: Any, budget: int) -> str:
    """``value`` spelt whole if that takes at most ``budget`` characters, else a prefix of
    the whole spelling longer than ``budget``: a huge or deeply nested value is spelt only
    as far as it is shown (each level spends at least one character of the budget)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        # str() refuses more than 4300 digits (and takes n² steps): hex shows what it is
        return str(value) if value.bit_length() <= 256 else hex(value)
    if isinstance(value, str):
        return json.dumps(value if len(value) <= budget else value[: budget + 1])
    if isinstance(value, (list, tuple, dict)):
        is_table = isinstance(value, dict)
        pairs = value.items() if is_table else ((None, v) for v in value)
        out = "{ " if is_table else "["
        for i, (key, item) in enumerate(pairs):
            if i:
                out += ", "
            if key is not None:
                out += str(key)[: max(0, budget - len(out)) + 1] + " = "
            if len(out) > budget:
                return out
            out += _spell(item, budget - len(out))
            if len(out) > budget:
                return out
        return out + (" }" if is_table else "]")
    return repr(value)


def _coords(values: tuple[float, ...]) -> str:
    """Checked numbers, short: [4, 0, 3] (the input's own spelling is lost by then)."""
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def _exactly(count: int, form: str) -> BeforeValidator:
    """An array of exactly ``count`` items, said as ``form`` when it is not: pydantic alone
    reports a short array as a 'missing' last item, which reads like a missing key."""

    def check(value: Any) -> Any:
        if not isinstance(value, (list, tuple)) or len(value) != count:
            raise ValueError(f"must be {form} ({count} numbers); got {_show(value)}")
        return value

    return BeforeValidator(check)


def _cell_id(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError(f'must be an integer or a hex string like "0xA9B40130"; got {_show(value)}')
    if isinstance(value, str):
        text = value.strip().replace("_", "")
        if not re.fullmatch(r"0[xX][0-9a-fA-F]+", text):
            raise ValueError(
                f'a string cell_id must be hex like "0xA9B40130"; got {_show(value)}'
                " (or write an integer: 0xA9B40130 is a TOML integer too)"
            )
        value = int(text, 16)
    if isinstance(value, int) and not 0 <= value <= CELL_ID_MAX:
        shown = f"{value:#x}" if value >= 0 else str(value)
        raise ValueError(f"must fit in 32 bits unsigned (0 to 0xFFFFFFFF); got {shown}")
    return value


def _version(value: Any) -> Any:
    # Literal[1] alone takes true and 1.0 (they equal 1): the version is an integer
    if type(value) is not int or value != SCENE_VERSION:
        raise ValueError(f"must be {SCENE_VERSION} (the only scene file version); got {_show(value)}")
    return value


Number = Annotated[float, Strict(), Field(allow_inf_nan=False)]
"""A finite TOML integer or float (strict: a string "1.5" or a bool is refused)."""

Index = Annotated[int, Strict()]

Vec3 = Annotated[tuple[Number, Number, Number], _exactly(3, "[x, y, z]")]
Quat = Annotated[tuple[Number, Number, Number, Number], _exactly(4, "[w, x, y, z]")]
Triangle = Annotated[tuple[Index, Index, Index], _exactly(3, "[i, j, k]")]

CellId = Annotated[
    int,
    BeforeValidator(_cell_id),
    Strict(),
    WithJsonSchema({
        "anyOf": [
            {"type": "integer", "minimum": 0, "maximum": CELL_ID_MAX},
            {"type": "string", "pattern": "^0[xX][0-9a-fA-F_]+$"},
        ],
        "description": 'the 32-bit cell id: an integer, or a hex string like "0xA9B40130"',
    }),
]


# ----------------------------------------------------------------------------- the file's models


def _optional(schema: dict[str, Any]) -> None:
    # a key left out of the file is None in Python, but a schema reader would take a null
    # alternative or `"default": null` for a value one may write, and TOML has no null.
    # (Not SkipJsonSchema[None]: it makes the field a union, whose errors name each member.)
    schema.pop("default", None)
    options = [option for option in schema.pop("anyOf", []) if option.get("type") != "null"]
    if len(options) == 1:
        schema.update(options[0])
    elif options:
        schema["anyOf"] = options


class SceneVertex(Model):
    """One explicit vertex, cell-local."""

    position: Vec3 = Field(description="cell-local position, m")
    normal: Vec3 = Field(description="cell-local normal, as authored (not renormalised)")


class SceneBox(Model):
    """A room: an axis-aligned box in cell-local space whose 6 faces (4 walls, floor and
    ceiling) each become a grid of ``subdivide`` × ``subdivide`` quads of 2 triangles."""

    min: Vec3 = Field(description="the lowest corner, cell-local, m")
    max: Vec3 = Field(description="the highest corner, cell-local, m; above min on every axis")
    subdivide: Index = Field(default=1, ge=1, le=SUBDIVIDE_MAX,
                             description="quads along each edge of every face")
    inward: Annotated[bool, Strict()] = Field(
        default=True, description="normals point into the box (a room's inside) or, when false, out"
    )

    @model_validator(mode="after")
    def _min_below_max(self) -> SceneBox:
        if not all(lo < hi for lo, hi in zip(self.min, self.max)):
            raise _Problem(("max",), f"must be larger than min on every axis "
                                     f"(min {_coords(self.min)}, max {_coords(self.max)})")
        return self


class SceneCell(Model):
    """One hand-written cell: its id, its placement, and either boxes or an explicit mesh."""

    cell_id: CellId = Field(description='32-bit cell id: an integer or a hex string "0x..."')
    origin: Vec3 = Field(default=(0.0, 0.0, 0.0), description="landblock placement of the cell origin, m")
    rotation: Quat = Field(default=(1.0, 0.0, 0.0, 0.0),
                           description="unit quaternion (w, x, y, z): cell-local -> landblock")
    # None (not given) stays apart from an empty array, which is refused: TOML has no null
    vertices: list[SceneVertex] | None = Field(
        default=None, min_length=1, json_schema_extra=_optional,
        description="explicit vertices (with triangles)")
    triangles: list[Triangle] | None = Field(
        default=None, min_length=1, json_schema_extra=_optional,
        description="vertex indices, 3 different ones each")
    boxes: list[SceneBox] | None = Field(
        default=None, min_length=1, json_schema_extra=_optional,
        description="rooms, instead of vertices and triangles")

    @field_validator("rotation")
    @classmethod
    def _unit_rotation(cls, q: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        norm = math.sqrt(sum(c * c for c in q))
        if abs(norm - 1.0) > ROTATION_NORM_TOLERANCE:
            raise ValueError(
                f"must be a unit quaternion [w, x, y, z]; got {_coords(q)} with norm {norm:.6g}"
                f" (allowed: 1 ± ROTATION_NORM_TOLERANCE = {ROTATION_NORM_TOLERANCE:g};"
                " the identity is [1, 0, 0, 0])"
            )
        return q

    @model_validator(mode="after")
    def _one_geometry(self) -> SceneCell:
        mesh = self.vertices is not None or self.triangles is not None
        if mesh and self.boxes is not None:
            raise _Problem((), "gives both boxes and vertices/triangles: give boxes, or vertices"
                               " with triangles, not both")
        if not mesh and self.boxes is None:
            raise _Problem((), "has no geometry: give boxes ([[cells.boxes]] with min and max),"
                               " or vertices with triangles")
        if mesh and self.vertices is None:
            raise _Problem(("vertices",), "missing: triangles index into vertices"
                                          " ({ position = [x, y, z], normal = [x, y, z] }, ...)")
        if mesh and self.triangles is None:
            raise _Problem(("triangles",), "missing: vertices need triangles ([[i, j, k], ...])")
        if self.vertices is not None and self.triangles is not None:
            count = len(self.vertices)
            for row, tri in enumerate(self.triangles):
                for index in tri:
                    if not 0 <= index < count:
                        raise _Problem(("triangles", row),
                                       f"index {index} of {_show(tri)} is out of range: the cell has"
                                       f" {count} vertices (valid: 0 to {count - 1})")
                if len(set(tri)) < 3:
                    raise _Problem(("triangles", row),
                                   f"{_show(tri)} repeats a vertex: a triangle needs 3 different"
                                   " vertex indices")
        return self

    def to_cell(self, line: int) -> Cell:
        """The cell as the evaluator takes it; ``line`` is where its table starts (1-based)."""
        if self.boxes is not None:
            vertices: list[Vertex] = []
            triangles: list[tuple[int, int, int]] = []
            for box in self.boxes:
                more, tris = box_mesh(box)
                base = len(vertices)
                vertices.extend(more)
                triangles.extend((a + base, b + base, c + base) for a, b, c in tris)
        else:
            assert self.vertices is not None and self.triangles is not None
            vertices = [Vertex(position=v.position, normal=v.normal, diffuse=None)
                        for v in self.vertices]
            triangles = list(self.triangles)
        return Cell(
            cell_id=self.cell_id,
            placement=Placement(origin=self.origin, rotation=self.rotation),
            vertices=vertices,
            triangles=triangles,
            line=line,
        )


class SceneFile(Model):
    """A scene file: hand-written cells, in TOML (see the module docstring)."""

    version: Annotated[Literal[1], BeforeValidator(_version)] = Field(
        description="the scene file format: 1")
    description: str | None = Field(
        default=None, json_schema_extra=_optional, description="free text, for the reader")
    cells: list[SceneCell] = Field(min_length=1, description="the [[cells]] tables, in order")


# ----------------------------------------------------------------------------- boxes

# Per face: the axis it is fixed on and at which end (0 min, 1 max), then the u and v axes
# and whether each runs max -> min, chosen so u × v is the inward normal: the triangles
# then wind counter-clockwise seen from inside, as the captured cells' do.
_FACES = (
    (0, 0, (1, False), (2, False), (1.0, 0.0, 0.0)),    # x = min
    (0, 1, (1, True), (2, False), (-1.0, 0.0, 0.0)),    # x = max
    (1, 0, (0, True), (2, False), (0.0, 1.0, 0.0)),     # y = min
    (1, 1, (0, False), (2, False), (0.0, -1.0, 0.0)),   # y = max
    (2, 0, (0, False), (1, False), (0.0, 0.0, 1.0)),    # floor
    (2, 1, (0, False), (1, True), (0.0, 0.0, -1.0)),    # ceiling
)


def _lerp(a: float, b: float, step: int, steps: int) -> float:
    # the ends exactly, so a face's corners are the box's corners to the bit
    if step == 0:
        return a
    if step == steps:
        return b
    return a + (b - a) * step / steps


def box_mesh(box: SceneBox) -> tuple[list[Vertex], list[tuple[int, int, int]]]:
    """A box's 6 faces, cell-local (m): (6·(s+1)² vertices, 6·s²·2 triangles), s =
    ``subdivide``. Each face has its own vertices, so its normal (unit, into the box when
    ``inward``, else out of it) is not averaged with a neighbour's at the edges."""
    s = box.subdivide
    lo, hi = box.min, box.max
    vertices: list[Vertex] = []
    triangles: list[tuple[int, int, int]] = []
    for axis, end, u, v, normal in _FACES:
        if not box.inward:
            # swapping u and v turns the winding over along with the normal
            u, v = v, u
            normal = tuple(0.0 - c for c in normal)  # 0 - 0 is +0, not -0
        base = len(vertices)
        for j in range(s + 1):
            for i in range(s + 1):
                p = [0.0, 0.0, 0.0]
                p[axis] = hi[axis] if end else lo[axis]
                for (k, backwards), step in ((u, i), (v, j)):
                    a, b = (hi[k], lo[k]) if backwards else (lo[k], hi[k])
                    p[k] = _lerp(a, b, step, s)
                vertices.append(Vertex(position=tuple(p), normal=normal, diffuse=None))
        row = s + 1
        for j in range(s):
            for i in range(s):
                a = base + j * row + i
                triangles.append((a, a + 1, a + row + 1))
                triangles.append((a, a + row + 1, a + row))
    return vertices, triangles


# ----------------------------------------------------------------------------- where things are


class _Layout:
    """Where the tables and keys of a TOML text start, for pointing messages at lines.

    A light scan, not a parser: it runs only on text tomllib has accepted, and skips
    multi-line strings and arrays so their content is never taken for a header or a key.
    """

    HEADER = re.compile(r"\s*(\[\[?)([^\[\]]+)\]\]?\s*(#.*)?$")
    KEY = re.compile(r"""\s*("(?:[^"\\]|\\.)*"|'[^']*'|[A-Za-z0-9_-]+)\s*[=.]""")

    def __init__(self, text: str) -> None:
        # (line, "array" | "table" | "key", name)
        self.entries: list[tuple[int, str, str]] = []
        depth, in_string = 0, None
        for number, line in enumerate(text.splitlines(), start=1):
            rest = line
            if in_string is None and depth == 0:
                header = self.HEADER.match(line)
                if header:
                    kind = "array" if header.group(1) == "[[" else "table"
                    self.entries.append((number, kind, self._name(header.group(2))))
                    continue
                key = self.KEY.match(line)
                if key:
                    self.entries.append((number, "key", self._name(key.group(1))))
                    rest = line[line.index("=") + 1:] if "=" in line else ""
            depth, in_string = self._scan(rest, depth, in_string)

    @staticmethod
    def _name(raw: str) -> str:
        parts = re.findall(r""""((?:[^"\\]|\\.)*)"|'([^']*)'|([^.\s]+)""", raw)
        return ".".join(next(p for p in part if p) if any(part) else "" for part in parts)

    @staticmethod
    def _scan(text: str, depth: int, in_string: str | None) -> tuple[int, str | None]:
        """Bracket depth and open multi-line string after ``text``."""
        i = 0
        while i < len(text):
            if in_string is not None:
                end = text.find(in_string, i)
                if end < 0:
                    return depth, in_string
                i, in_string = end + 3, None
                continue
            ch = text[i]
            if ch == "#":
                break
            if text.startswith('"""', i) or text.startswith("'''", i):
                in_string, i = text[i:i + 3], i + 3
                continue
            if ch in "\"'":
                pattern = r'"(?:[^"\\]|\\.)*"' if ch == '"' else r"'[^']*'"
                m = re.compile(pattern).match(text, i)
                i = m.end() if m else len(text)
                continue
            if ch in "[{":
                depth += 1
            elif ch in "]}":
                depth = max(0, depth - 1)
            i += 1
        return depth, in_string

    def _headers(self) -> list[int]:
        return [i for i, (_, kind, _) in enumerate(self.entries) if kind != "key"]

    def _section_end(self, start: int, inside: str | None = None) -> int:
        """Index of the entry after the section whose header is entry ``start``: the next
        header, or with ``inside``, the next header that is not a sub-table of it."""
        for i in range(start + 1, len(self.entries)):
            _, kind, name = self.entries[i]
            if kind != "key" and (inside is None or not name.startswith(inside + ".")):
                return i
        return len(self.entries)

    def _key(self, start: int, end: int, key: str) -> int | None:
        for line, kind, name in self.entries[start:end]:
            if kind != "key":
                break
            if name == key:
                return line
        return None

    def _cells(self) -> list[int]:
        return [i for i, (_, kind, name) in enumerate(self.entries) if kind == "array" and name == "cells"]

    def top_key(self, key: str) -> int | None:
        """A top-level key's line, or the first header of a table of that name."""
        found = self._key(0, len(self.entries), key)
        if found is None:
            found = next((line for line, kind, name in self.entries
                          if kind != "key" and (name == key or name.startswith(key + "."))), None)
        return found

    def cell_lines(self, count: int) -> list[int]:
        """Where each of ``count`` cells starts: its ``[[cells]]`` header, else (cells
        written inline) the ``cells =`` line, else line 1."""
        lines = [self.entries[i][0] for i in self._cells()]
        if len(lines) == count:
            return lines
        return [self.top_key("cells") or 1] * count

    def line_for(self, path: tuple[str | int, ...]) -> int | None:
        """The line most to blame for the field at ``path`` (a pydantic loc)."""
        if not path:
            return None
        if path[0] != "cells":
            return self.top_key(str(path[0]))
        cells = self._cells()
        if len(path) < 2 or not isinstance(path[1], int) or path[1] >= len(cells):
            return self.top_key("cells") or (self.entries[cells[0]][0] if cells else None)
        start = cells[path[1]]
        end = self._section_end(start, inside="cells")
        rest = path[2:]
        if len(rest) >= 2 and rest[0] in ("boxes", "vertices") and isinstance(rest[1], int):
            subs = [i for i in range(start + 1, end)
                    if self.entries[i][1] == "array" and self.entries[i][2] == f"cells.{rest[0]}"]
            if rest[1] < len(subs):
                sub = subs[rest[1]]
                inner = rest[2:]
                if inner and isinstance(inner[0], str):
                    found = self._key(sub + 1, self._section_end(sub), inner[0])
                    if found is not None:
                        return found
                return self.entries[sub][0]
        if rest and isinstance(rest[0], str):
            found = self._key(start + 1, end, rest[0])
            if found is not None:
                return found
        return self.entries[start][0]


# ----------------------------------------------------------------------------- messages


def _path(loc: tuple[str | int, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, str) and len(part) > 40:
            part = part[:40] + "..."  # a key is quoted, not all of a 50 MB one
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _model_at(loc: tuple[str | int, ...]) -> type[Model] | None:
    """The model whose field ``loc`` ends in (for listing the valid keys)."""

    def model_in(tp: Any) -> type[Model] | None:
        if inspect.isclass(tp) and issubclass(tp, Model):
            return tp
        for arg in get_args(tp):
            found = model_in(arg)
            if found is not None:
                return found
        return None

    model: type[Model] | None = SceneFile
    for part in loc[:-1]:
        if isinstance(part, int) or model is None:
            continue
        field = model.model_fields.get(part)
        model = model_in(field.annotation) if field is not None else None
    return model


_MISSING_HINTS = {
    "version": f"a scene file starts with `version = {SCENE_VERSION}`",
    "cells": "a scene holds at least one [[cells]] table",
    "cell_id": 'every cell needs one: an integer or a hex string like "0xA9B40130"',
    "min": "a box needs min = [x, y, z] and max = [x, y, z]",
    "max": "a box needs min = [x, y, z] and max = [x, y, z]",
    "position": "a vertex needs position = [x, y, z] and normal = [x, y, z]",
    "normal": "a vertex needs position = [x, y, z] and normal = [x, y, z]",
}


def _describe(error: dict[str, Any]) -> tuple[tuple[str | int, ...], str]:
    """A pydantic error as (field path, one-line message saying what would be valid)."""
    loc = tuple(error["loc"])
    kind = error["type"]
    value = error.get("input")
    ctx = error.get("ctx") or {}
    got = f"; got {_show(value)}"
    if kind == "value_error":
        cause = ctx.get("error")
        if isinstance(cause, _Problem):
            return loc + cause.subpath, str(cause)
        return loc, str(cause) if cause is not None else error["msg"]
    if kind == "extra_forbidden":
        model = _model_at(loc)
        valid = ", ".join(model.model_fields) if model is not None else "?"
        return loc, f"unknown key (valid here: {valid})"
    if kind == "missing":
        hint = _MISSING_HINTS.get(str(loc[-1]) if loc else "", "")
        return loc, "required, not given" + (f": {hint}" if hint else "")
    if kind == "finite_number":
        return loc, f"must be a finite number{got}"
    if kind in ("float_type", "float_parsing"):
        return loc, f"must be a number{got}"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return loc, f"must be an integer{got}"
    if kind in ("bool_type", "bool_parsing"):
        return loc, f"must be true or false{got}"
    if kind in ("string_type",):
        return loc, f"must be a string{got}"
    if kind in ("list_type", "tuple_type"):
        return loc, f"must be an array{got}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return loc, f"must be a table{got}"
    if kind == "too_short":
        return loc, "must not be empty"
    if kind == "greater_than_equal":
        return loc, f"must be at least {ctx.get('ge')}{got}"
    if kind == "less_than_equal":
        return loc, f"must be at most {ctx.get('le')}{got}"
    return loc, f"{error['msg']}{got}"


# ----------------------------------------------------------------------------- entry points


def parse_scene(text: str, source: str = "<scene>") -> list[Cell]:
    """The cells of a scene file's text, in file order; ``source`` names it in errors.

    Raises ``SceneError`` (one line: source, line, field, what would be valid) for TOML
    that does not parse or does not describe valid cells, and for a cell id given twice.
    """
    deep = _bracket_nesting(text)
    if deep is not None:
        raise SceneError(source, deep, _TOO_DEEP)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _toml_error(exc, text, source) from None
    except RecursionError:  # not expected past _bracket_nesting; never a traceback though
        raise SceneError(source, None, _TOO_DEEP) from None
    except ValueError:  # int() refusing an integer literal of more than 4300 digits
        raise SceneError(source, _long_number_line(text), "not valid TOML: an integer of more"
                         " than 4300 digits (a scene's integers fit in 32 bits)") from None

    layout = _Layout(text)
    deep_path = _nested_too_deep(data)
    if deep_path is not None:
        raise SceneError(source, layout.line_for(deep_path), _TOO_DEEP)
    try:
        scene = SceneFile.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        path, message = _describe(errors[0])
        more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})" if len(errors) > 1 else ""
        where = _path(path)
        raise SceneError(source, layout.line_for(path),
                         f"{where}: {message}{more}" if where else f"{message}{more}") from None

    over = _past_budget(scene)
    if over is not None:
        path, total = over
        advice = ("a box has 6·(subdivide+1)² vertices: lower subdivide, or use fewer boxes"
                  if "boxes" in path else "list fewer vertices")
        raise SceneError(source, layout.line_for(path),
                         f"{_path(path)}: the scene's cells would have {total:,} vertices by here,"
                         f" past the budget of {SCENE_VERTEX_BUDGET:,} a scene file may add"
                         f" (SCENE_VERTEX_BUDGET); {advice}")
    lines = layout.cell_lines(len(scene.cells))
    first: dict[int, int] = {}
    for index, cell in enumerate(scene.cells):
        if cell.cell_id in first:
            other = first[cell.cell_id]
            raise SceneError(
                source, layout.line_for(("cells", index, "cell_id")),
                f"cells[{index}].cell_id: 0x{cell.cell_id:08X} is also the id of cells[{other}]"
                f" (line {lines[other]}): every cell needs its own cell_id",
            )
        first[cell.cell_id] = index
    return [cell.to_cell(line) for cell, line in zip(scene.cells, lines)]


def box_vertex_count(subdivide: int) -> int:
    """The vertices ``box_mesh`` builds for a box: (s + 1)² on each of its 6 faces."""
    return 6 * (subdivide + 1) ** 2


def _past_budget(scene: SceneFile) -> tuple[tuple[str | int, ...], int] | None:
    """(the field whose shape first takes the running vertex total past
    SCENE_VERTEX_BUDGET, that total), or None: counted from the declared shapes, before
    any vertex is built."""
    total = 0
    for c, cell in enumerate(scene.cells):
        if cell.boxes is None:
            total += len(cell.vertices or ())
            if total > SCENE_VERTEX_BUDGET:
                return ("cells", c, "vertices"), total
            continue
        for b, box in enumerate(cell.boxes):
            total += box_vertex_count(box.subdivide)
            if total > SCENE_VERTEX_BUDGET:
                # subdivide is what multiplies; a box at 1 is past only because of the
                # many boxes before it, so the box itself is named
                where = ("cells", c, "boxes", b)
                return (where + ("subdivide",) if box.subdivide > 1 else where), total
    return None


_TOO_DEEP = (
    f"nesting deeper than {SCENE_NESTING_MAX} levels of tables and arrays"
    " (a scene needs 5: cells, a cell, its boxes, a box, its min)"
)


def _toml_error(exc: tomllib.TOMLDecodeError, text: str, source: str) -> SceneError:
    message = str(exc)
    at = TOML_POSITION.search(message)
    if at:
        line: int | None = int(at.group(1))
        message = f"{message[: at.start()]} (column {at.group(2)})"
    elif TOML_AT_END.search(message):
        line = max(1, len(text.splitlines()))
        message = TOML_AT_END.sub(" (at the end of the file)", message)
    else:
        line = None
    return SceneError(source, line, f"not valid TOML: {message}")


_NESTING_TOKEN = re.compile(r"""\"\"\"|'''|["'#\[\]{}\n]""")
# How each string form ends; a multi-line one may end in 4 or 5 quotes, 1 or 2 its own.
_STRING_END = {
    '"': re.compile(r'(?:[^"\\\n]|\\.)*+"'),
    "'": re.compile(r"[^'\n]*+'"),
    '"""': re.compile(r'(?:[^"\\]|\\.|"(?!""))*+""""{0,2}', re.S),
    "'''": re.compile(r"(?:[^']|'(?!''))*+''''{0,2}"),
}


def _bracket_nesting(text: str) -> int | None:
    """The line where arrays and inline tables first nest deeper than SCENE_NESTING_MAX
    (strings and comments skipped), or None. tomllib recurses once per level, so this is
    looked at before it is given the text."""
    depth, line, pos = 0, 1, 0
    while m := _NESTING_TOKEN.search(text, pos):
        token, pos = m.group(), m.end()
        if token == "\n":
            line += 1
        elif token in "[{":
            depth += 1
            if depth > SCENE_NESTING_MAX:
                return line
        elif token in "]}":
            depth = max(0, depth - 1)
        elif token == "#":
            end = text.find("\n", pos)
            pos = len(text) if end < 0 else end
        else:
            closed = _STRING_END[token].match(text, pos)
            end = closed.end() if closed else len(text)
            line += text.count("\n", pos, end)
            pos = end
    return None


def _nested_too_deep(data: Any) -> tuple[str | int, ...] | None:
    """The path of a table or array nested deeper than SCENE_NESTING_MAX, or None (dotted
    keys and table headers nest without brackets). Walked without recursion."""
    stack: list[tuple[Any, tuple[str | int, ...]]] = [(data, ())]
    while stack:
        value, path = stack.pop()
        if len(path) > SCENE_NESTING_MAX:
            return path
        items = value.items() if isinstance(value, dict) else enumerate(value)
        stack.extend((v, path + (k,)) for k, v in items if isinstance(v, (dict, list)))
    return None


def _long_number_line(text: str) -> int | None:
    """The line of the first run of more than 4300 digits, or None."""
    for m in re.finditer(r"[0-9_]+", text):
        if len(m.group()) > 4300:
            return text.count("\n", 0, m.start()) + 1
    return None


def load_scene(path: str | Path) -> list[Cell]:
    """The cells of the scene file at ``path`` (UTF-8 TOML; see ``parse_scene``).

    Raises ``InputError`` when the file cannot be read as UTF-8 text, ``SceneError`` when
    what it says is not a valid scene.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise input_error(p, exc, "scene file", "a scene file is TOML: version = 1, [[cells]]") from None
    try:
        # editors on Windows may start UTF-8 with a byte order mark; TOML itself does not
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise InputError(f"{p}:{line}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset"
                         f" {exc.start}): save the scene file as UTF-8") from None
    return parse_scene(text, str(p))
