"""Whole scenes as flat arrays, built from a seed: the bundled meeting hall, a town, a
dungeon and a light-count ladder. Pure numpy, deterministic per seed, no printing.

A :class:`SceneArrays` holds many cells at once (vertices of a cell contiguous, then its
triangles contiguous), the lights that light them (one pool for the whole scene, as
retail's `world_lights`) and the environment. ``scene.cell(c)`` gives one cell as the
engines take it, so ``aclight.engines.retail`` can be run cell by cell as a reference.

Units: metres, landblock space (z up); colours per channel. Generated cells are boxes
(rooms) whose six faces are subdivided grids with their own vertices (a mesh duplicates a
corner per face, as authored meshes do), normals pointing into the room. Cell placements
turn about z only, so landblock -> cell-local and back lose nothing but float64 rounding.
Torches sit 0.1-0.5 m in front of a wall, inside the room, 1.5-3 m up: the wall right
behind a torch saturates while the far side of the room stays dim.

Section numbers (§n) refer to ``docs/lighting-models.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aclight.engines.base import (
    Environment,
    LightArrays,
    RigidTransform,
    VertexArrays,
    quaternion_matrix,
)
from aclight.bundled import hall_capture
from aclight.errors import ChoiceError, EngineStageError, InputError

ORANGE = (1.0, 0.588, 0.314)
CREAM = (0.980, 0.843, 0.612)
"""§9: the two torch colours of the meeting hall."""
MAGENTA = (0.784, 0.0, 0.784)
WHITE = (1.0, 1.0, 1.0)

TORCH_INTENSITY = 100.0
TORCH_FALLOFF = (3.0, 5.0)
"""§9: wall torches are intensity 100, falloff 3 to 5 m (bake range 3.9 to 6.5 m)."""
TORCH_OFFSET = (0.1, 0.5)
"""How far in front of its wall a torch hangs (m): close enough that the wall behind it
saturates, so a wall holds both saturated and dim vertices."""
TORCH_HEIGHT = (1.5, 3.0)
AMBIENT = (0.2, 0.2, 0.2)
"""§4: a sealed interior's ambient."""

HALL_CAPTURE = hall_capture()


class SceneArraysError(EngineStageError):
    """Scene arrays that do not fit together (shapes, offsets, a triangle across cells)."""


IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class SceneArrays:
    """A multi-cell scene as flat arrays.

    name, description : what the scene is (for reports).
    positions        : (V, 3) m, landblock space.
    normals          : (V, 3) landblock space, as authored (not renormalised: the bake
                       reads the raw N, §2).
    cell_of_vertex   : (V,) the cell (row of ``cell_ids``) each vertex belongs to.
    cell_ids         : (C,) the cells' ids (0xAAAACCCC: landblock, cell).
    origins          : (C, 3) m, each cell's placement origin.
    rotations        : (C, 4) each cell's placement quaternion (w, x, y, z):
                       p_landblock = R p_local + origin.
    vertex_start     : (C + 1,) vertices of cell c are rows vertex_start[c]:vertex_start[c+1].
    triangles        : (T, 3) global vertex indices; a cell's triangles are contiguous,
                       in cell order, and index only that cell's vertices.
    cell_of_triangle : (T,) the cell of each triangle (non-decreasing).
    lights           : the scene's whole light pool (retail's static + dynamic lists).
    env              : ambient and sun.

    Arrays are copied, typed (float64 / int64) and made read-only.
    """

    name: str
    description: str
    positions: FloatArray
    normals: FloatArray
    cell_of_vertex: IntArray
    cell_ids: IntArray
    origins: FloatArray
    rotations: FloatArray
    vertex_start: IntArray
    triangles: IntArray
    cell_of_triangle: IntArray
    lights: LightArrays
    env: Environment

    def __post_init__(self) -> None:
        def floats(name: str, cols: int) -> FloatArray:
            arr = np.array(getattr(self, name), dtype=np.float64, copy=True)
            if arr.ndim != 2 or arr.shape[1] != cols:
                raise SceneArraysError(f"SceneArrays.{name} must have shape (n, {cols}); got {arr.shape}")
            return arr

        def ints(name: str, ndim: int) -> IntArray:
            raw = np.asarray(getattr(self, name))
            if raw.size and not np.issubdtype(raw.dtype, np.integer):
                raise SceneArraysError(f"SceneArrays.{name} must hold integers; got dtype {raw.dtype}")
            arr = np.array(raw, dtype=np.int64, copy=True)
            if arr.ndim != ndim:
                raise SceneArraysError(f"SceneArrays.{name} must be {ndim}-D; got shape {arr.shape}")
            return arr

        pos, nrm = floats("positions", 3), floats("normals", 3)
        org, rot = floats("origins", 3), floats("rotations", 4)
        cov, ids, start = ints("cell_of_vertex", 1), ints("cell_ids", 1), ints("vertex_start", 1)
        tri = ints("triangles", 2).reshape(-1, 3) if np.size(self.triangles) else np.zeros((0, 3), np.int64)
        cot = ints("cell_of_triangle", 1)
        v, c = pos.shape[0], ids.shape[0]
        if nrm.shape[0] != v or cov.shape[0] != v:
            raise SceneArraysError(f"SceneArrays: {v} positions but {nrm.shape[0]} normals and "
                             f"{cov.shape[0]} cell_of_vertex entries")
        if org.shape[0] != c or rot.shape[0] != c or start.shape[0] != c + 1:
            raise SceneArraysError(f"SceneArrays: {c} cells need {c} origins, {c} rotations and {c + 1} "
                             f"vertex_start offsets; got {org.shape[0]}, {rot.shape[0]}, {start.shape[0]}")
        if start[0] != 0 or start[-1] != v or (np.diff(start) < 0).any():
            raise SceneArraysError(f"SceneArrays.vertex_start must rise from 0 to {v}; got "
                             f"{start[:3].tolist()}...{start[-3:].tolist()}")
        if not np.array_equal(cov, np.repeat(np.arange(c), np.diff(start))):
            raise SceneArraysError("SceneArrays.cell_of_vertex disagrees with vertex_start "
                             "(a cell's vertices must be contiguous, in cell order)")
        if cot.shape[0] != tri.shape[0]:
            raise SceneArraysError(f"SceneArrays: {tri.shape[0]} triangles but {cot.shape[0]} cell_of_triangle entries")
        if cot.size:
            if (np.diff(cot) < 0).any() or cot[0] < 0 or cot[-1] >= c:
                raise SceneArraysError("SceneArrays.cell_of_triangle must be non-decreasing cell rows "
                                 f"in 0..{c - 1} (a cell's triangles contiguous)")
            lo, hi = start[cot][:, None], start[cot + 1][:, None]
            bad = (tri < lo) | (tri >= hi)
            if bad.any():
                row = int(np.flatnonzero(bad.any(axis=1))[0])
                raise SceneArraysError(f"SceneArrays.triangles[{row}] = {tri[row].tolist()} leaves its cell "
                                 f"{int(cot[row])} (vertices {int(start[cot[row]])}..{int(start[cot[row] + 1]) - 1})")
        if not np.isfinite(org).all() or not np.isfinite(rot).all():
            raise SceneArraysError("SceneArrays: cell origins and rotations must be finite")
        for name, arr in (("positions", pos), ("normals", nrm), ("origins", org), ("rotations", rot),
                          ("cell_of_vertex", cov), ("cell_ids", ids), ("vertex_start", start),
                          ("triangles", tri), ("cell_of_triangle", cot)):
            object.__setattr__(self, name, _frozen(arr))
        if not isinstance(self.lights, LightArrays) or not isinstance(self.env, Environment):
            raise SceneArraysError("SceneArrays.lights must be LightArrays and env an Environment")

    # -- sizes

    @property
    def n_vertices(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n_cells(self) -> int:
        return int(self.cell_ids.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    def __len__(self) -> int:
        return self.n_vertices

    @property
    def triangle_start(self) -> IntArray:
        """(C + 1,) triangles of cell c are rows triangle_start[c]:triangle_start[c+1]."""
        return np.searchsorted(self.cell_of_triangle, np.arange(self.n_cells + 1)).astype(np.int64)

    # -- one cell

    def rotation_matrix(self, c: int) -> FloatArray:
        """Cell c's placement rotation (normalised first, as the engines do)."""
        return quaternion_matrix(*self.rotations[c])

    def transform(self, c: int) -> RigidTransform:
        return RigidTransform.from_quaternion(self.rotations[c], self.origins[c])

    def cell(self, c: int) -> tuple[VertexArrays, IntArray]:
        """Cell c as an engine takes it: its vertices (landblock space, with the placement)
        and its triangles as indices into those vertices."""
        c = self._row(c)
        s, e = int(self.vertex_start[c]), int(self.vertex_start[c + 1])
        ts = self.triangle_start
        tri = self.triangles[ts[c]:ts[c + 1]] - s
        return VertexArrays(self.positions[s:e], self.normals[s:e], self.transform(c)), tri

    def subset(self, cells: Sequence[int] | ArrayLike) -> SceneArrays:
        """The same lights and environment with only ``cells`` (rows, kept in their order)."""
        rows = [self._row(int(c)) for c in np.asarray(cells).reshape(-1)]
        ts = self.triangle_start
        vs = [(int(self.vertex_start[c]), int(self.vertex_start[c + 1])) for c in rows]
        offsets = np.cumsum([0] + [e - s for s, e in vs])
        tris = [self.triangles[ts[c]:ts[c + 1]] - s + off for c, (s, _), off in zip(rows, vs, offsets)]
        sel = np.concatenate([np.arange(s, e) for s, e in vs]) if vs else np.zeros(0, np.int64)
        return SceneArrays(
            name=self.name, description=f"{self.description} (cells {rows[:4]}{'...' if len(rows) > 4 else ''})",
            positions=self.positions[sel], normals=self.normals[sel],
            cell_of_vertex=np.repeat(np.arange(len(rows)), [e - s for s, e in vs]),
            cell_ids=self.cell_ids[rows], origins=self.origins[rows], rotations=self.rotations[rows],
            vertex_start=offsets,
            triangles=np.concatenate(tris) if tris else np.zeros((0, 3), np.int64),
            cell_of_triangle=np.repeat(np.arange(len(rows)), [len(t) for t in tris]),
            lights=self.lights, env=self.env,
        )

    def _row(self, c: int) -> int:
        if not (-self.n_cells <= c < self.n_cells):
            raise SceneArraysError(f"{self.name}: no cell row {c} (rows 0..{self.n_cells - 1})")
        return c % self.n_cells


# ----------------------------------------------------------------------------- building blocks


def z_quaternion(angle: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a turn by ``angle`` radians about +z."""
    return (math.cos(angle / 2.0), 0.0, 0.0, math.sin(angle / 2.0))


def _face(corner: Sequence[float], u: Sequence[float], v: Sequence[float], nu: int, nv: int,
          normal: Sequence[float]) -> tuple[FloatArray, FloatArray, IntArray]:
    """A flat nu × nv grid spanning corner + [0,1]·u + [0,1]·v: positions, normals and its
    2(nu−1)(nv−1) triangles (local indices)."""
    s = np.linspace(0.0, 1.0, nu)
    t = np.linspace(0.0, 1.0, nv)
    p = (np.asarray(corner, dtype=np.float64)[None, None, :]
         + s[:, None, None] * np.asarray(u, dtype=np.float64)[None, None, :]
         + t[None, :, None] * np.asarray(v, dtype=np.float64)[None, None, :]).reshape(-1, 3)
    n = np.broadcast_to(np.asarray(normal, dtype=np.float64), p.shape)
    i, j = np.meshgrid(np.arange(nu - 1), np.arange(nv - 1), indexing="ij")
    a = (i * nv + j).reshape(-1)
    b, c, d = a + nv, a + nv + 1, a + 1
    tri = np.concatenate([np.stack([a, b, c], axis=1), np.stack([a, c, d], axis=1)])
    return p, n, tri


def _divisions(length: float, spacing: float) -> int:
    return max(2, int(round(length / spacing)) + 1)


def box_cell(size: Sequence[float], spacing: float) -> tuple[FloatArray, FloatArray, IntArray]:
    """A room spanning [0, W] × [0, D] × [0, H] in its own frame (m): floor, ceiling and
    four walls, each a grid with vertices about ``spacing`` m apart and its own vertices,
    normals pointing into the room. Returns local positions, normals, triangles."""
    w, d, h = (float(x) for x in size)
    nw, nd, nh = _divisions(w, spacing), _divisions(d, spacing), _divisions(h, spacing)
    faces = [
        ((0, 0, 0), (w, 0, 0), (0, d, 0), nw, nd, (0, 0, 1)),     # floor
        ((0, 0, h), (w, 0, 0), (0, d, 0), nw, nd, (0, 0, -1)),    # ceiling
        ((0, 0, 0), (w, 0, 0), (0, 0, h), nw, nh, (0, 1, 0)),     # wall y = 0
        ((0, d, 0), (w, 0, 0), (0, 0, h), nw, nh, (0, -1, 0)),    # wall y = D
        ((0, 0, 0), (0, d, 0), (0, 0, h), nd, nh, (1, 0, 0)),     # wall x = 0
        ((w, 0, 0), (0, d, 0), (0, 0, h), nd, nh, (-1, 0, 0)),    # wall x = W
    ]
    ps, ns, ts, base = [], [], [], 0
    for corner, u, v, nu, nv, normal in faces:
        p, n, t = _face(corner, u, v, nu, nv, normal)
        ps.append(p)
        ns.append(n)
        ts.append(t + base)
        base += p.shape[0]
    return np.concatenate(ps), np.concatenate(ns), np.concatenate(ts)


def box_vertex_count(size: Sequence[float], spacing: float) -> int:
    w, d, h = (float(x) for x in size)
    nw, nd, nh = _divisions(w, spacing), _divisions(d, spacing), _divisions(h, spacing)
    return 2 * nw * nd + 2 * nw * nh + 2 * nd * nh


def spacing_for(sizes: Sequence[Sequence[float]], vertices: int) -> float:
    """The grid spacing (m) that gives these boxes about ``vertices`` vertices in all: a
    first guess from their area, refined a few times against the exact count."""
    area = sum(2 * (w * d + w * h + d * h) for w, d, h in sizes)
    s = math.sqrt(area / max(vertices, 1))
    for _ in range(6):
        got = sum(box_vertex_count(sz, s) for sz in sizes)
        if got == 0:
            break
        s *= math.sqrt(got / vertices)
    return max(s, 1e-3)


def torch_positions(rng: np.random.Generator, size: Sequence[float], n: int) -> FloatArray:
    """n torch positions (room frame, m) on random walls of a W × D × H room: along the wall
    at least 0.3 m from a corner, ``TORCH_HEIGHT`` up (below the ceiling), ``TORCH_OFFSET``
    in front of the wall, inside the room."""
    w, d, h = (float(x) for x in size)
    wall = rng.integers(0, 4, n)
    along_len = np.where(wall < 2, w, d)
    along = 0.3 + rng.random(n) * np.maximum(along_len - 0.6, 0.0)
    top = min(TORCH_HEIGHT[1], h - 0.3)
    z = TORCH_HEIGHT[0] + rng.random(n) * max(top - TORCH_HEIGHT[0], 0.0)
    off = rng.uniform(*TORCH_OFFSET, n)
    x = np.select([wall == 0, wall == 1, wall == 2], [along, along, off], w - off)
    y = np.select([wall == 0, wall == 1, wall == 2], [off, d - off, along], along)
    return np.stack([x, y, z], axis=1)


def torch_colors(rng: np.random.Generator, n: int) -> FloatArray:
    """§9: orange or cream, evenly."""
    return np.where((rng.random(n) < 0.5)[:, None], np.array(ORANGE), np.array(CREAM))


def _place(points: FloatArray, quaternion: Sequence[float], origin: Sequence[float]) -> FloatArray:
    return points @ quaternion_matrix(*quaternion).T + np.asarray(origin, dtype=np.float64)


def assemble(
    name: str,
    description: str,
    meshes: Sequence[tuple[FloatArray, FloatArray, IntArray]],
    quaternions: Sequence[Sequence[float]],
    origins: Sequence[Sequence[float]],
    lights: LightArrays,
    env: Environment | None = None,
    cell_ids: Sequence[int] | None = None,
    landblock: int = 0xA9B4,
) -> SceneArrays:
    """A scene from cell-local meshes (positions, normals, triangles) and placements: each
    mesh is turned and moved into landblock space (positions and normals)."""
    c = len(meshes)
    counts = [m[0].shape[0] for m in meshes]
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    rots = [quaternion_matrix(*q) for q in quaternions]
    pos = np.concatenate([m[0] @ r.T + np.asarray(o, dtype=np.float64)
                          for m, r, o in zip(meshes, rots, origins)]) if c else np.zeros((0, 3))
    nrm = np.concatenate([m[1] @ r.T for m, r in zip(meshes, rots)]) if c else np.zeros((0, 3))
    tri = np.concatenate([m[2] + s for m, s in zip(meshes, start[:-1])]) if c else np.zeros((0, 3), np.int64)
    ids = (np.asarray(cell_ids, dtype=np.int64) if cell_ids is not None
           else (landblock << 16) + 0x100 + np.arange(c, dtype=np.int64))
    return SceneArrays(
        name=name, description=description, positions=pos, normals=nrm,
        cell_of_vertex=np.repeat(np.arange(c), counts), cell_ids=ids,
        origins=np.asarray(origins, dtype=np.float64).reshape(c, 3),
        rotations=np.asarray(quaternions, dtype=np.float64).reshape(c, 4),
        vertex_start=start, triangles=tri,
        cell_of_triangle=np.repeat(np.arange(c), [m[2].shape[0] for m in meshes]),
        lights=lights, env=env if env is not None else Environment(ambient=np.array(AMBIENT)),
    )


def _lights(static_pos: FloatArray, static_col: FloatArray, static_fall: FloatArray,
            dyn: Sequence[tuple[Sequence[float], Sequence[float], float, float]] = ()) -> LightArrays:
    """Static torches (intensity 100) then dynamic lights (position, colour, I, F), each list
    indexed from 0 in order (§5's tie-break)."""
    n = static_pos.shape[0]
    pos = np.concatenate([static_pos.reshape(-1, 3), np.array([d[0] for d in dyn], dtype=np.float64).reshape(-1, 3)])
    col = np.concatenate([static_col.reshape(-1, 3), np.array([d[1] for d in dyn], dtype=np.float64).reshape(-1, 3)])
    inten = np.concatenate([np.full(n, TORCH_INTENSITY), np.array([d[2] for d in dyn], dtype=np.float64)])
    fall = np.concatenate([static_fall, np.array([d[3] for d in dyn], dtype=np.float64)])
    dynamic = np.concatenate([np.zeros(n, bool), np.ones(len(dyn), bool)])
    return LightArrays.of(pos, col, inten, fall, is_dynamic=dynamic)


# ----------------------------------------------------------------------------- generators


def hall(seed: int = 0, *, path: str | Path | None = None) -> SceneArrays:
    """The bundled Holtburg meeting hall (§9: 38 static + 2 dynamic lights, 4 cells), read
    through the same path as ``aclight.evaluate.evaluate_frame``: ``read_capture``,
    ``assemble_scene``, ``light_arrays``, ``environment``, ``cell_arrays``. Cells without a
    placement are left out (as ``evaluate_frame`` skips them). ``seed`` is unused: the
    capture is the capture."""
    from aclight import evaluate as ev
    from aclight.parse import read_capture

    source = Path(path) if path is not None else HALL_CAPTURE
    if not source.is_file():
        raise InputError(f"{source}: the meeting-hall capture is not there (pass path=...)")
    frame, _ = ev.assemble_scene(read_capture(source))
    lights = ev.light_arrays(frame.lights).lights
    env, _ = ev.environment(frame)
    cells = [cell for cell in frame.cells if cell.placement is not None]
    arrays = [ev.cell_arrays(cell) for cell in cells]
    return from_cells(
        "hall",
        f"{source.name}: {len(cells)} cells, {sum(len(a) for a in arrays)} vertices, "
        f"{int((~lights.is_dynamic).sum())} static + {int(lights.is_dynamic.sum())} dynamic lights",
        cells, arrays, lights, env,
    )


def from_cells(name: str, description: str, cells: Sequence, arrays: Sequence[VertexArrays],
               lights: LightArrays, env: Environment) -> SceneArrays:
    """A scene from captured cells (``aclight.schemas.Cell``, each with a placement) and
    their landblock-space vertices (``aclight.evaluate.cell_arrays``), in that order."""
    counts = [len(a) for a in arrays]
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    tris = [np.asarray(cell.triangles, dtype=np.int64).reshape(-1, 3) + s for cell, s in zip(cells, start[:-1])]
    return SceneArrays(
        name=name, description=description,
        positions=np.concatenate([a.positions for a in arrays]) if arrays else np.zeros((0, 3)),
        normals=np.concatenate([a.normals for a in arrays]) if arrays else np.zeros((0, 3)),
        cell_of_vertex=np.repeat(np.arange(len(cells)), counts),
        cell_ids=np.array([cell.cell_id for cell in cells], dtype=np.int64),
        origins=np.array([cell.placement.origin for cell in cells], dtype=np.float64).reshape(-1, 3),
        rotations=np.array([cell.placement.rotation for cell in cells], dtype=np.float64).reshape(-1, 4),
        vertex_start=start,
        triangles=np.concatenate(tris) if tris else np.zeros((0, 3), np.int64),
        cell_of_triangle=np.repeat(np.arange(len(cells)), [len(t) for t in tris]),
        lights=lights, env=env,
    )


def town(
    seed: int = 0,
    *,
    rooms: int = 40,
    vertices: int = 100_000,
    lights: int = 300,
    dynamic: int = 4,
    base: Sequence[float] = (3072.0, 2304.0, 40.0),
) -> SceneArrays:
    """A 192 × 192 m landblock of ``rooms`` box rooms, far from the world origin (``base``,
    m: a few thousand metres, so float32 positions lose ~0.2 mm there), with ``lights``
    static torches (§9: intensity 100, falloff 3-5 m, orange or cream; each in a random room
    near a wall) and ``dynamic`` dynamic lights: the viewer light (white, I 2.25, F 10,
    2 m above the floor of room 0), the portal (magenta, I 100, F 6, near a wall of room
    1), then spell lights (bluish white, I 1-5, F 3-6). Rooms are 6-14 m by 6-14 m by
    3-5 m, each in its own slot of a square grid, turned about z by a random angle; wall
    grids are spaced so the scene has about ``vertices`` vertices."""
    rng = np.random.default_rng(seed)
    rooms = max(1, int(rooms))
    cols = math.ceil(math.sqrt(rooms))
    pitch = 192.0 / cols
    sizes = np.column_stack([rng.uniform(6.0, 14.0, rooms), rng.uniform(6.0, 14.0, rooms), rng.uniform(3.0, 5.0, rooms)])
    spacing = spacing_for(sizes, vertices)
    angles = rng.uniform(0.0, 2.0 * math.pi, rooms)
    slots = np.arange(rooms)
    centres = np.column_stack([(slots % cols + 0.5) * pitch, (slots // cols + 0.5) * pitch, np.zeros(rooms)])
    centres[:, :2] += rng.uniform(-0.1, 0.1, (rooms, 2)) * pitch
    centres[:, 2] = rng.uniform(0.0, 6.0, rooms)
    quats = [z_quaternion(a) for a in angles]
    origins = [np.asarray(base) + c - quaternion_matrix(*q) @ np.array([s[0] / 2, s[1] / 2, 0.0])
               for c, q, s in zip(centres, quats, sizes)]
    meshes = [box_cell(s, spacing) for s in sizes]

    room_of = rng.integers(0, rooms, lights)
    static_pos = np.zeros((lights, 3))
    for r in range(rooms):
        here = np.flatnonzero(room_of == r)
        if here.size:
            static_pos[here] = _place(torch_positions(rng, sizes[r], here.size), quats[r], origins[r])
    static_col = torch_colors(rng, lights)
    static_fall = rng.uniform(*TORCH_FALLOFF, lights)
    dyn = _dynamic_lights(rng, dynamic, sizes, quats, origins)
    return assemble(
        "town", f"town seed {seed}: {rooms} rooms, {sum(m[0].shape[0] for m in meshes)} vertices, "
                f"{lights} torches + {len(dyn)} dynamic lights, base {tuple(base)} m",
        meshes, quats, origins, _lights(static_pos, static_col, static_fall, dyn),
    )


def _dynamic_lights(rng: np.random.Generator, n: int, sizes: Sequence[Sequence[float]],
                    quats: Sequence[Sequence[float]], origins: Sequence[Sequence[float]]) -> list:
    """Viewer light, portal, then spell lights, in rooms 0, 1, 2, ... (cycling)."""
    out = []
    for k in range(max(0, int(n))):
        r = k % len(sizes)
        w, d, h = sizes[r]
        if k == 0:
            local = np.array([[w / 2, d / 2, 2.0]])
            spec = (WHITE, 2.25, 10.0)
        elif k == 1:
            local = torch_positions(rng, sizes[r], 1)
            spec = (MAGENTA, 100.0, 6.0)
        else:
            local = np.array([[rng.uniform(1, w - 1), rng.uniform(1, d - 1), rng.uniform(1.0, min(2.5, h - 0.5))]])
            spec = ((0.7, 0.8, 1.0), float(rng.uniform(1.0, 5.0)), float(rng.uniform(3.0, 6.0)))
        out.append((tuple(_place(local, quats[r], origins[r])[0]), spec[0], spec[1], spec[2]))
    return out


def dungeon(
    seed: int = 0,
    *,
    grid: tuple[int, int] = (20, 20),
    vertices: int = 1_000_000,
    lights: int = 3600,
    dynamic: int = 6,
    cell_size: tuple[float, float, float] = (8.0, 8.0, 4.0),
    gap: float = 0.5,
    base: Sequence[float] = (1536.0, 5184.0, -60.0),
) -> SceneArrays:
    """A ``grid`` of equal box cells (``cell_size`` m) ``gap`` m apart, the whole dungeon
    turned about z by one random angle, far from the origin (``base``); ``lights`` torches
    spread over random cells near walls (§9 torches) and ``dynamic`` dynamic lights as in
    ``town``. With the defaults (400 cells, 9 torches a cell, reach up to 6.5 m) a cell
    is reached by its own torches and its neighbours', up to about 60. About ``vertices``
    vertices in all. Built by tiling one cell mesh, so 1e6 vertices take well under 3 s."""
    rng = np.random.default_rng(seed)
    nx, ny = (max(1, int(g)) for g in grid)
    c = nx * ny
    size = np.asarray(cell_size, dtype=np.float64)
    spacing = spacing_for([size], max(1, vertices // c))
    p0, n0, t0 = box_cell(size, spacing)
    angle = float(rng.uniform(0.0, 2.0 * math.pi))
    q = z_quaternion(angle)
    rot = quaternion_matrix(*q)
    i, j = np.divmod(np.arange(c), ny)
    grid_xy = np.column_stack([i * (size[0] + gap), j * (size[1] + gap), np.zeros(c)])
    origins = np.asarray(base, dtype=np.float64) + grid_xy @ rot.T

    m = p0.shape[0]
    pos = (p0 @ rot.T)[None, :, :] + origins[:, None, :]
    nrm = np.broadcast_to(n0 @ rot.T, (c, m, 3))
    tri = t0[None, :, :] + (np.arange(c) * m)[:, None, None]
    cell_of = rng.integers(0, c, lights)
    local = torch_positions(rng, size, lights)
    static_pos = local @ rot.T + origins[cell_of]
    static_col = torch_colors(rng, lights)
    static_fall = rng.uniform(*TORCH_FALLOFF, lights)
    dyn = _dynamic_lights(rng, dynamic, [size] * c, [q] * c, list(origins))
    landblock = 0x01D9
    return SceneArrays(
        name="dungeon",
        description=f"dungeon seed {seed}: {nx}×{ny} cells of {tuple(float(x) for x in size)} m, {c * m} vertices, "
                    f"{lights} torches + {len(dyn)} dynamic lights",
        positions=pos.reshape(-1, 3), normals=nrm.reshape(-1, 3),
        cell_of_vertex=np.repeat(np.arange(c), m),
        cell_ids=(landblock << 16) + 0x100 + np.arange(c, dtype=np.int64),
        origins=origins, rotations=np.tile(np.asarray(q), (c, 1)),
        vertex_start=np.arange(c + 1, dtype=np.int64) * m,
        triangles=tri.reshape(-1, 3), cell_of_triangle=np.repeat(np.arange(c), t0.shape[0]),
        lights=_lights(static_pos, static_col, static_fall, dyn),
        env=Environment(ambient=np.array(AMBIENT)),
    )


def ladder(
    seed: int = 0,
    *,
    cells: int = 60,
    cell_size: tuple[float, float, float] = (8.0, 8.0, 4.0),
    spacing: float = 1.0,
    pitch: float = 24.0,
    base: Sequence[float] = (2112.0, 960.0, 20.0),
) -> SceneArrays:
    """``cells`` rooms where room k (row k − 1) holds k torches and is reached by exactly
    those k lights: rooms sit ``pitch`` m apart (8 a row), so a torch (reach ≤ 6.5 m) can
    touch no other room, and no other room's torch is even a selection candidate of this
    one (§5: |L − centre| < R + radius needs < 6.5 + 8.2 m, radius being half the diagonal
    of the turned room's landblock box; the nearest foreign torch is ≥ 24 − 5.7 m away). Rooms up to 8 lights fit acdream's 8-light set; past 8 it drops
    some. Static torches only (§9), no dynamic lights; all rooms turn about z by random
    angles."""
    rng = np.random.default_rng(seed)
    n = max(1, int(cells))
    size = np.asarray(cell_size, dtype=np.float64)
    mesh = box_cell(size, spacing)
    quats, origins, pos, col, fall = [], [], [], [], []
    for k in range(n):
        q = z_quaternion(float(rng.uniform(0.0, 2.0 * math.pi)))
        centre = np.asarray(base, dtype=np.float64) + np.array([(k % 8 + 0.5) * pitch, (k // 8 + 0.5) * pitch, 0.0])
        origin = centre - quaternion_matrix(*q) @ np.array([size[0] / 2, size[1] / 2, 0.0])
        quats.append(q)
        origins.append(origin)
        pos.append(_place(torch_positions(rng, size, k + 1), q, origin))
        col.append(torch_colors(rng, k + 1))
        fall.append(rng.uniform(*TORCH_FALLOFF, k + 1))
    lights_ = _lights(np.concatenate(pos), np.concatenate(col), np.concatenate(fall))
    return assemble(
        "ladder", f"ladder seed {seed}: {n} rooms, room k lit by k torches ({lights_.position.shape[0]} in all)",
        [mesh] * n, quats, origins, lights_,
    )


GENERATORS: dict[str, Callable[..., SceneArrays]] = {
    "hall": hall,
    "town": town,
    "dungeon": dungeon,
    "ladder": ladder,
}
"""Every scene generator by name: ``fn(seed=0, **sizes) -> SceneArrays``."""


def generate(name: str, seed: int = 0, **sizes: Any) -> SceneArrays:
    """The scene ``name`` for ``seed`` (sizes passed on as keywords); a
    :class:`ChoiceError` naming the valid generators otherwise."""
    try:
        fn = GENERATORS[name]
    except (KeyError, TypeError):
        raise ChoiceError("scene generator", str(name), list(GENERATORS)) from None
    return fn(seed, **sizes)


__all__ = [
    "GENERATORS",
    "SceneArrays",
    "SceneArraysError",
    "assemble",
    "box_cell",
    "dungeon",
    "from_cells",
    "generate",
    "hall",
    "ladder",
    "town",
    "z_quaternion",
]
