"""A scene's vertices and lights laid out once for the methods: every vertex in its cell's
frame and in landblock space (``SceneFrames``), the light pool split by how retail uses it
(``LightSplit``, for the float32 methods), and the spatial order (Morton) that culling and
float32's centring rely on. The arithmetic is ``aclight.physics``'s (``engines.model``'s
``frames_into``), so a vertex has the same bits here as in an engine."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from aclight import physics as ph
from aclight.engines.base import (
    BAKE_RANGE_PER_FALLOFF,
    HARDWARE_RANGE_PER_FALLOFF,
    LIGHT_DIRECTIONAL,
    LIGHT_POINT,
    MAX_LIGHTS,
    LightArrays,
    quaternion_matrix,
)
from aclight.engines.model import Frames, frames_into
from aclight.scenegen import SceneArrays

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

CULL_MARGIN = 1e-6
"""m added to every cull radius (with a 1e-9 relative part): the kernel's distance is
rounded by ~1e-12 m at landblock scale (3000 m · 2⁻⁵² · a few); culling a pair that the
strict gate d < R would let through would change a bit, including an extra pair cannot."""


def to_local_points(points: FloatArray, origin: FloatArray, rotation: FloatArray) -> FloatArray:
    """Rᵀ (p − origin) for (n, 3) points (``physics.to_local``), as (n, 3)."""
    return np.stack(ph.to_local(points[:, 0], points[:, 1], points[:, 2], rotation, origin), axis=1).reshape(-1, 3)


def to_local_vectors(vectors: FloatArray, rotation: FloatArray) -> FloatArray:
    return np.stack(ph.to_local(vectors[:, 0], vectors[:, 1], vectors[:, 2], rotation), axis=1).reshape(-1, 3)


@dataclass(frozen=True, eq=False)
class SceneFrames:
    """Per-vertex quantities every method needs, computed once, as (3, V) rows.

    rotations : (C, 3, 3) each cell's placement rotation.
    lp, ln    : each vertex's position (m) and raw normal in its cell's frame, Rᵀ (P − o)
                and Rᵀ N (§2).
    pos       : landblock positions (m).
    un        : landblock N̂ = N/|N| (§3), 0 where |N| = 0 or N is not finite (a zero
                normal takes no hardware light, and the kernels must see no NaN).
    zero      : (V,) |N| = 0.
    finite    : (V,) position and normal finite.
    """

    rotations: FloatArray
    lp: FloatArray
    ln: FloatArray
    pos: FloatArray
    un: FloatArray
    zero: NDArray[np.bool_]
    finite: NDArray[np.bool_]

    def cell(self, rows: IntArray) -> Frames:
        """The vertices ``rows`` as ``engines.model.Frames``."""
        return Frames(*(np.take(a, rows, axis=1) for a in (self.lp, self.ln, self.pos, self.un)),
                      self.zero[rows], self.finite[rows])


def scene_frames(scene: SceneArrays) -> SceneFrames:
    """Every vertex in its cell's frame, cell by cell into preallocated rows (fresh V-sized
    temporaries cost more in page faults than in arithmetic)."""
    rot = np.stack([quaternion_matrix(*q) for q in scene.rotations]) if scene.n_cells else np.zeros((0, 3, 3))
    # one block for the five (3, V) arrays: numpy asks for huge pages from 4 MB up
    block = np.empty((5, 3, scene.n_vertices))
    pos, nrm, lp, ln, un = block
    pos[...] = scene.positions.T
    nrm[...] = scene.normals.T
    zero = np.zeros(scene.n_vertices, bool)
    for c in range(scene.n_cells):
        s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
        if s < e:
            zero[s:e] = frames_into(pos[:, s:e], nrm[:, s:e], rot[c], scene.origins[c],
                                    lp[:, s:e], ln[:, s:e], un[:, s:e])
    finite = np.isfinite(pos).all(axis=0) & np.isfinite(nrm).all(axis=0)
    bad = ~finite | zero
    if bad.any():
        un[:, bad] = 0.0
    return SceneFrames(rot, lp, ln, pos, un, zero, finite)


# ----------------------------------------------------------------------------- lights


@dataclass(frozen=True, eq=False)
class LightSplit:
    """A light pool sorted by how retail uses it, with each class's parameters pulled out
    once: static point / directional lights go to the bake (§2; static spots add
    nothing); the first 8 dynamic lights in capture order get hardware slots (§3), point
    or directional (a dynamic spot adds 0). Rows are capture order within each class."""

    static_point: IntArray
    static_directional: IntArray
    slot_point: IntArray
    slot_directional: IntArray
    bake_pos: FloatArray
    bake_reach: FloatArray
    bake_int: FloatArray
    bake_col: FloatArray
    bdir_head: FloatArray
    bdir_int: FloatArray
    bdir_col: FloatArray
    hw_pos: FloatArray
    hw_reach: FloatArray
    hw_int: FloatArray
    hw_col: FloatArray
    hdir_head: FloatArray
    hdir_ok: NDArray[np.bool_]
    hdir_int: FloatArray
    hdir_col: FloatArray
    nonneg: bool


def split_lights(lights: LightArrays) -> LightSplit:
    static = ~lights.is_dynamic
    slots = np.flatnonzero(lights.is_dynamic)[:MAX_LIGHTS]
    sp = np.flatnonzero(static & (lights.type == LIGHT_POINT))
    sd = np.flatnonzero(static & (lights.type == LIGHT_DIRECTIONAL))
    hp = slots[lights.type[slots] == LIGHT_POINT]
    hd = slots[lights.type[slots] == LIGHT_DIRECTIONAL]
    head = lights.heading[hd]
    length = np.sqrt((head * head).sum(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        unit = np.where(length[:, None] > 0, head / np.where(length > 0, length, 1.0)[:, None], 0.0)
    return LightSplit(
        static_point=sp, static_directional=sd, slot_point=hp, slot_directional=hd,
        bake_pos=lights.position[sp], bake_reach=BAKE_RANGE_PER_FALLOFF * lights.falloff[sp],
        bake_int=lights.intensity[sp], bake_col=lights.color[sp],
        bdir_head=np.nan_to_num(lights.heading[sd]), bdir_int=lights.intensity[sd], bdir_col=lights.color[sd],
        hw_pos=lights.position[hp], hw_reach=HARDWARE_RANGE_PER_FALLOFF * lights.falloff[hp],
        hw_int=lights.intensity[hp], hw_col=lights.color[hp],
        hdir_head=unit, hdir_ok=length > 0, hdir_int=lights.intensity[hd], hdir_col=lights.color[hd],
        nonneg=bool((lights.color[sp] >= 0).all()),
    )


@dataclass(frozen=True, eq=False)
class CellLights:
    """One cell's lights as the kernels take them: the ``LightSplit`` with the bake's
    point positions (m) and directional headings moved into the cell's frame (§2: the
    light's own rotation dropped); the hardware slots stay in landblock space (§3).
    ``bake_pos`` etc. follow ``split.static_point`` order (capture order)."""

    split: LightSplit
    bake_pos: FloatArray
    bdir_head: FloatArray

    def __getattr__(self, name: str):
        if name == "split":  # not set yet (copy, unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.split, name)


def cell_lights(split: LightSplit, origin: FloatArray, rotation: FloatArray) -> CellLights:
    """``split``'s lights seen from the cell placed at (origin, rotation)."""
    return CellLights(split, to_local_points(split.bake_pos, origin, rotation),
                      to_local_vectors(split.bdir_head, rotation))


def subset_lights(lights: LightArrays, rows: IntArray) -> LightArrays:
    return LightArrays(lights.position[rows], lights.color[rows], lights.intensity[rows], lights.falloff[rows],
                       lights.type[rows], lights.heading[rows], lights.is_dynamic[rows], lights.index[rows],
                       lights.cone[rows])


# ----------------------------------------------------------------------------- spatial order


def _spread_table() -> NDArray[np.uint64]:
    """x -> x with bit i moved to bit 3i, for x < 1024 (one axis of a Morton code)."""
    x = np.arange(1024, dtype=np.uint64)
    out = np.zeros(1024, dtype=np.uint64)
    for bit in range(10):
        out |= ((x >> np.uint64(bit)) & np.uint64(1)) << np.uint64(3 * bit)
    return out


_SPREAD = _spread_table()


def morton_order(scene: SceneArrays, fr: SceneFrames) -> tuple[IntArray, IntArray]:
    """The finite vertices sorted by cell, then by the Morton (z-order) code of their
    cell-frame position on a 1024³ grid over the cell's box (isotropic: the step is the
    box's longest side / 1023). Contiguous runs of this order are spatially compact, which
    culling (tight block boxes) and float32 (small coordinates about a chunk centre) both
    rely on. Returns (order, start): cell c's vertices are order[start[c]:start[c+1]]."""
    idx = np.flatnonzero(fr.finite)
    cells = scene.cell_of_vertex[idx]
    counts = np.bincount(cells, minlength=scene.n_cells)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    if idx.size == 0:
        return idx.astype(np.int64), start
    lp = fr.lp if idx.size == fr.lp.shape[1] else np.take(fr.lp, idx, axis=1)
    present = np.flatnonzero(counts)
    lo = np.zeros((3, scene.n_cells))
    hi = np.zeros((3, scene.n_cells))
    lo[:, present] = np.minimum.reduceat(lp, start[present], axis=1)
    hi[:, present] = np.maximum.reduceat(lp, start[present], axis=1)
    extent = (hi - lo).max(axis=0)
    scale = (1023.0 / np.where(extent > 0, extent, 1.0))[cells]
    key = cells.astype(np.uint64) << np.uint64(30)
    for k in range(3):
        q = np.clip((lp[k] - lo[k][cells]) * scale, 0.0, 1023.0).astype(np.intp)
        key |= _SPREAD[q] << np.uint64(k)
    # ties (coincident vertices) may come in any order: each vertex is evaluated alone
    return idx[np.argsort(key)].astype(np.int64), start


@dataclass(frozen=True, eq=False)
class Blocks:
    """Vertices in blocks of ``size`` slots, each block a run of one cell's Morton order.

    vertex : (nb, size) vertex rows; a short block repeats its last vertex (so its box is
             not enlarged and no slot holds garbage).
    valid  : (nb, size) the slot holds a vertex of its own (not a repeat).
    cell   : (nb,) the block's cell (non-decreasing).
    lo, hi : (nb, 3) the block's box in its cell's frame (m).
    """

    size: int
    vertex: IntArray
    valid: NDArray[np.bool_]
    cell: IntArray
    lo: FloatArray
    hi: FloatArray


def make_blocks(scene: SceneArrays, fr: SceneFrames, size: int) -> Blocks:
    order, start = morton_order(scene, fr)
    counts = np.diff(start)
    per_cell = -(-counts // size)
    cell = np.repeat(np.arange(scene.n_cells), per_cell)
    first_block = np.concatenate([[0], np.cumsum(per_cell)])[:-1]
    j = np.arange(cell.size) - np.repeat(first_block, per_cell)
    begin = start[cell] + j * size
    fill = np.minimum(size, start[cell + 1] - begin)
    slot = np.arange(size)[None, :]
    if cell.size == 0:
        empty = np.zeros((0, 3))
        return Blocks(size, np.zeros((0, size), np.int64), np.zeros((0, size), bool), cell, empty, empty)
    vertex = order[begin[:, None] + np.minimum(slot, fill[:, None] - 1)]
    lo = np.stack([fr.lp[k][vertex].min(axis=1) for k in range(3)], axis=1)
    hi = np.stack([fr.lp[k][vertex].max(axis=1) for k in range(3)], axis=1)
    return Blocks(size, vertex, slot < fill[:, None], cell, lo, hi)


def box_distance2(points: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Squared distance (m²) from points (..., 3) to boxes (..., 3), broadcast."""
    gap = np.maximum(np.maximum(lo - points, points - hi), 0.0)
    return (gap * gap).sum(axis=-1)


def cull_radius(reach: FloatArray) -> FloatArray:
    return reach * (1.0 + 1e-9) + CULL_MARGIN


def vertex_subset(scene: SceneArrays, rows: IntArray) -> SceneArrays:
    """The scene's vertices ``rows`` (sorted), each with its cell's placement, no triangles."""
    rows = np.asarray(rows, dtype=np.int64)
    cells, local = np.unique(scene.cell_of_vertex[rows], return_inverse=True)
    counts = np.bincount(local, minlength=cells.size)
    return SceneArrays(
        name=scene.name, description=f"{rows.size} vertices of {scene.name}",
        positions=scene.positions[rows], normals=scene.normals[rows], cell_of_vertex=local,
        cell_ids=scene.cell_ids[cells], origins=scene.origins[cells], rotations=scene.rotations[cells],
        vertex_start=np.concatenate([[0], np.cumsum(counts)]), triangles=np.zeros((0, 3), np.int64),
        cell_of_triangle=np.zeros(0, np.int64), lights=scene.lights, env=scene.env,
    )


