"""Ways to evaluate the ``retail`` engine's on-screen vertex colour over a whole scene, in
one registry.

    from aclight.methods import get_method
    color = get_method("culled")(scene, options)      # (V, 3) float64

Every method is a pure numpy function ``(SceneArrays, Options) -> (V, 3) float64``: for
every vertex of the scene, the colour ``EngineResult.color`` that ``aclight.engines.retail``
gives when run on that vertex's cell (§2-§4):

    E     = Σ_static bake terms (cell frame, raw N), clamped to [0, 1], stored as
            trunc(255·E)/255 when ``options.quantize``
    color = saturate(E + m·A + m·Σ_{first 8 dynamic} hardware term)   (landblock, N̂)

``exact``, ``culled`` compute that; ``float32`` approximates it in single precision;
``select8`` and ``wall-centre`` are different answers on purpose (acdream's light set, one
sample a wall). A vertex whose position or normal is not finite gets a NaN row in every
method (as retail). ``METHODS`` maps names to :class:`Method` records; ``get_method``
validates a name.

Summation order (a model choice, stated because ``culled`` must reproduce ``exact``
bit for bit): per vertex, the static point lights in capture order, then the static
directional lights in capture order; the hardware slots likewise, points then directional.
A light that cannot reach a vertex adds exactly +0.0, so skipping it changes no bit.
Retail's own ``sum(axis=1)`` may group differently: the results agree to ~1e-16.

Section numbers (§n) refer to ``docs/lighting-models.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aclight.engines.base import (
    BAKE_RANGE_PER_FALLOFF,
    DEFAULT_OPTIONS,
    HARDWARE_RANGE_PER_FALLOFF,
    LIGHT_DIRECTIONAL,
    LIGHT_POINT,
    MAX_LIGHTS,
    LightArrays,
    Options,
    ambient_as_byte,
    quaternion_matrix,
    unit_normals,
)
from aclight.engines.terms import bounding_sphere, select_for_object
from aclight.errors import AclightError, ChoiceError
from aclight.evaluate import clipped_linear_mean, group_triangles, sampled_triangle_mean
from aclight.scenegen import SceneArrays

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class MethodError(AclightError, ValueError):
    """A method's input that it cannot take (a bad shape, an unknown variant)."""


# ----------------------------------------------------------------------------- tuning

EXACT_BLOCK_BYTES = 256 * 1024
"""``exact``'s (lights × vertices) tile, float64: 256 KB, so the dozen scratch arrays of
the kernel (~3 MB) stay near L2 whatever the light count. Far below the 32 MB ceiling."""
EXACT_LIGHT_TILE = 256
"""Lights per tile: with 3600 lights a tile of all of them would leave 9 vertices a row,
and numpy's inner loops would run short; 256 lights × 128 vertices keeps rows long."""

CULL_BLOCK = 32
"""Vertices per culling block (a run of a cell's Morton order): small blocks have tight
boxes (few wasted pairs), large ones fewer rank steps. Measured on the default town (best
of 5, block × group): 16 × 512: 120 ms, 32 × 512: 114 ms, 64 × 256: 116 ms, 128 × 512:
146 ms; the town then evaluates 3.4 pairs a vertex (of 304 lights)."""
CULL_GROUP = 512
"""Blocks evaluated together by one kernel call (32 × 512 slots = 128 KB float64 arrays;
128-1024 measure within noise of each other)."""
CULL_MARGIN = 1e-6
"""m added to every cull radius (with a 1e-9 relative part): the kernel's distance is
rounded by ~1e-12 m at landblock scale (3000 m · 2⁻⁵² · a few); culling a pair that the
strict gate d < R would let through would change a bit, including an extra pair cannot."""

F32_ELEMENTS = 40960
"""Pairs a float32 tile spans (chunk × light tile): 160 KB a scratch array, the kernel's
dozen in L2 (2 MB). With 40 lights: chunks of 1024 vertices. Measured on 1e5 vertices ×
40 lights: chunks of 256 / 512 / 1024 / 2048 / 4096 take 139 / 134 / 121 / 121 / 129 ms,
with the same error (1.5-2.4e-6)."""
F32_LIGHT_TILE = 128
"""Lights per float32 tile (a scene with thousands of lights is tiled). On 3606 lights,
tiles of 40-512 lights all run at 7.5-8.2e7 pairs/s: memory-bound there."""
F32_TINY = 1e-30
"""d² floor in float32: keeps d > 0 so w/d never turns 0/0 into NaN. (A light exactly on
a vertex: retail's strict w > 0 gives 0; float32 lights a vertex within 1e-15 m of a
light as its neighbours are. The cancellation of the expanded d² makes "exactly" moot.)"""
TINY64 = 1e-300
"""Denominator floor in float64: d·max(d², 1) is ≥ 2e-162 for any d > 0 (the smallest
positive d² is 5e-324), so the floor changes nothing but 0/0 at d = 0 into 0/1e-300 = 0."""


# ----------------------------------------------------------------------------- frames


def _to_local_points(points: FloatArray, origin: FloatArray, rotation: FloatArray) -> FloatArray:
    """Rᵀ (p − origin) for (n, 3) points, written out element by element: the same
    operations in the same order whatever the batch, so ``exact`` and ``culled`` get the
    same bits for a light (a BLAS 3 × 3 product may round a row differently per batch)."""
    q0 = points[:, 0] - origin[0]
    q1 = points[:, 1] - origin[1]
    q2 = points[:, 2] - origin[2]
    r = rotation
    return np.stack([q0 * r[0, j] + q1 * r[1, j] + q2 * r[2, j] for j in range(3)], axis=1)


def _to_local_vectors(vectors: FloatArray, rotation: FloatArray) -> FloatArray:
    v, r = vectors, rotation
    return np.stack([v[:, 0] * r[0, j] + v[:, 1] * r[1, j] + v[:, 2] * r[2, j] for j in range(3)], axis=1)


def _soa_to_local(x: FloatArray, rotation: FloatArray, out: FloatArray, origin: FloatArray | None = None) -> None:
    """The same transform on (3, n) rows (contiguous), into ``out`` (3, n)."""
    q = x if origin is None else [x[k] - origin[k] for k in range(3)]
    r = rotation
    for j in range(3):
        np.multiply(q[0], r[0, j], out=out[j])
        out[j] += q[1] * r[1, j]
        out[j] += q[2] * r[2, j]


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


def scene_frames(scene: SceneArrays) -> SceneFrames:
    """Every vertex in its cell's frame, cell by cell into preallocated rows (a cell's
    temporaries are small and reused; fresh V-sized temporaries cost more in page faults
    than in arithmetic)."""
    rot = np.stack([quaternion_matrix(*q) for q in scene.rotations]) if scene.n_cells else np.zeros((0, 3, 3))
    # one block for the five (3, V) arrays: numpy asks for huge pages from 4 MB up, and
    # first-touch page faults are most of the cost of fresh V-sized arrays
    block = np.empty((5, 3, scene.n_vertices))
    pos, nrm, lp, ln, un = block
    pos[...] = scene.positions.T
    nrm[...] = scene.normals.T
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        for c in range(scene.n_cells):
            s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
            if s < e:
                _soa_to_local(pos[:, s:e], rot[c], lp[:, s:e], scene.origins[c])
                _soa_to_local(nrm[:, s:e], rot[c], ln[:, s:e])
        length = np.multiply(nrm[0], nrm[0])
        length += nrm[1] * nrm[1]
        length += nrm[2] * nrm[2]
        np.sqrt(length, out=length)
        zero = length == 0.0
        np.divide(nrm, length, out=un)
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
    return CellLights(split, _to_local_points(split.bake_pos, origin, rotation),
                      _to_local_vectors(split.bdir_head, rotation))


def _subset(lights: LightArrays, rows: IntArray) -> LightArrays:
    return LightArrays(lights.position[rows], lights.color[rows], lights.intensity[rows], lights.falloff[rows],
                       lights.type[rows], lights.heading[rows], lights.is_dynamic[rows], lights.index[rows],
                       lights.cone[rows])


# ----------------------------------------------------------------------------- kernels


class _Work:
    """Scratch arrays of one shape (and the constants 0, 1, tiny as arrays: numpy 2.4's
    maximum/minimum with a scalar operand run ~3× slower than with an array), reused so a
    kernel call allocates nothing."""

    FLOATS = ("dx", "dy", "dz", "ndd", "tmp", "d", "t0", "t1", "t2")

    def __init__(self, shape: tuple[int, ...], dtype: type = np.float64, tiny: float = TINY64) -> None:
        self.shape = shape
        for name in self.FLOATS:
            setattr(self, name, np.empty(shape, dtype))
        self.zero = np.zeros(shape, dtype)
        self.one = np.ones(shape, dtype)
        self.tiny = np.full(shape, tiny, dtype)
        self.keep = np.empty(shape, bool)

    def cols(self, n: int) -> SimpleNamespace:
        """Views of the first n columns."""
        return SimpleNamespace(**{k: getattr(self, k)[..., :n] for k in (*self.FLOATS, "zero", "one", "tiny", "keep")})


def _normal_dot_and_distance(ws, px, py, pz, nx, ny, nz, lx, ly, lz):
    """D = L − P, then N·D, d² and d into the work arrays (ndd, dx, d): the start both
    point-light forms share, with retail's operations in retail's order. ws.dy and ws.dz are
    left free for the caller."""
    dx = np.subtract(lx, px, out=ws.dx)
    dy = np.subtract(ly, py, out=ws.dy)
    dz = np.subtract(lz, pz, out=ws.dz)
    ndd = np.multiply(nx, dx, out=ws.ndd)
    tmp = np.multiply(ny, dy, out=ws.tmp)
    ndd += tmp
    np.multiply(nz, dz, out=tmp)
    ndd += tmp
    d2 = np.multiply(dx, dx, out=dx)
    d2 += np.multiply(dy, dy, out=dy)
    d2 += np.multiply(dz, dz, out=dz)
    return ndd, d2, np.sqrt(d2, out=ws.d)


def _bake_point_terms(ws, px, py, pz, nx, ny, nz, lx, ly, lz, reach, inten, c0, c1, c2, out, nonneg: bool):
    """`calc_point_light` (§2) for broadcast light/vertex arrays, into ``out`` (3 arrays):

        D = L − P, d = |D|, w = (0.5·d + N·D)/1.5, a = w⁺ / max(d·max(d², 1), tiny),
        s = (a·(1 − d/R)⁺)·I, term_k = min(s·c_k, c_k)

    Where retail's gate (d < R and w > 0) passes, w⁺ = w and (1 − d/R)⁺ = 1 − d/R, and
    w/(d·max(d², 1)) is w/d for d² ≤ 1 and w/(d²·d) beyond, bit for bit (d·1 = d and
    d·d² = d²·d): the operations are retail's, in its order. Where the gate fails, one of
    the two ⁺ is 0, so s = 0 and min(0·c, c) = 0 for c ≥ 0 (``nonneg``); with a negative
    channel the gate is applied to the terms as well. At d = 0, w = 0 and the floor turns
    0/0 into 0."""
    ndd, d2, d = _normal_dot_and_distance(ws, px, py, pz, nx, ny, nz, lx, ly, lz)
    w = np.multiply(d, 0.5, out=ws.dy)
    w += ndd
    w /= 1.5
    if not nonneg:
        keep = np.less(d, reach, out=ws.keep)
        keep &= w > 0.0
    np.maximum(w, ws.zero, out=w)
    den = np.maximum(d2, ws.one, out=ws.dz)
    den *= d
    np.maximum(den, ws.tiny, out=den)
    s = np.divide(w, den, out=w)
    u = np.divide(d, reach, out=ws.dz)
    np.subtract(1.0, u, out=u)
    np.maximum(u, ws.zero, out=u)
    s *= u
    s *= inten
    for c, t in zip((c0, c1, c2), out):
        np.multiply(s, c, out=t)
        np.minimum(t, c, out=t)
        if not nonneg:
            t *= keep
    return out


def _hardware_point_terms(ws, px, py, pz, ux, uy, uz, lx, ly, lz, reach, inten, c0, c1, c2, m, out):
    """A D3D9 point light (§3), times m, into ``out``:

        term_k = m·(c_k · I·max(0, N̂·D/d)/d)   if d < 1.5·F, else 0

    landblock space, as retail; N̂ is 0 for a zero normal (so it adds 0, §3's model
    choice) and d is floored at ``tiny`` so d = 0 gives N̂·0/tiny = 0, also the model
    choice, with no NaN. For d > 0 the operations are retail's, in its order."""
    ndd, d2, d = _normal_dot_and_distance(ws, px, py, pz, ux, uy, uz, lx, ly, lz)
    keep = np.less(d, reach, out=ws.keep)
    np.maximum(d, ws.tiny, out=d)
    cosine = np.divide(ndd, d, out=ndd)
    np.maximum(cosine, ws.zero, out=cosine)
    scale = np.multiply(inten, cosine, out=cosine)
    scale /= d
    scale *= keep
    for c, t in zip((c0, c1, c2), out):
        np.multiply(scale, c, out=t)
        t *= m
    return out


def _bake_directional_add(e: FloatArray, normals: FloatArray, cl: CellLights) -> None:
    """§2's directional term, c·I·(N·dir) where N·dir > 0 (no cap, no range), added light
    by light to e (3, n); normals (3, n) raw, cell frame."""
    for k in range(cl.bdir_int.size):
        h = cl.bdir_head[k]
        n_dot = normals[0] * h[0] + normals[1] * h[1] + normals[2] * h[2]
        scale = np.where(n_dot > 0.0, n_dot, 0.0) * cl.bdir_int[k]
        for ch in range(3):
            e[ch] += scale * cl.bdir_col[k, ch]


def _hardware_directional_add(h_sum: FloatArray, units: FloatArray, cl: CellLights, m: float) -> None:
    """D3D's directional light c·I·max(0, N̂·ĥ), times m (``terms.hardware_directional``),
    added light by light to h_sum (3, n); units (3, n), 0 for a zero normal."""
    for k in range(cl.hdir_int.size):
        h = cl.hdir_head[k]
        cosine = units[0] * h[0] + units[1] * h[1] + units[2] * h[2]
        scale = np.where(cl.hdir_ok[k] & (cosine > 0.0), cosine, 0.0) * cl.hdir_int[k]
        for ch in range(3):
            h_sum[ch] += m * (scale * cl.hdir_col[k, ch])


def _ambient_term(scene: SceneArrays, options: Options) -> FloatArray:
    """§4: m·A, A rounded to a byte unless ``options.ambient_byte`` is False."""
    a = ambient_as_byte(scene.env.ambient) if options.ambient_byte in (None, True) else scene.env.ambient
    return options.diffuse_val * a


def _finish(e: FloatArray, h: FloatArray, ambient_term: FloatArray, quantize: bool, in_place: bool = False) -> FloatArray:
    """§2/§4 on (3, n) rows: saturate(stored(clamp(E, 0, 1)) + m·A + m·Σ hardware), with
    stored(x) = trunc(255·x)/255 when quantising, else x. Returns (n, 3) (a transposed
    view), in e's dtype; with ``in_place`` the work is done in e itself."""
    f = e.dtype.type
    x = np.clip(e, f(0.0), f(1.0), out=e if in_place else None)
    if quantize:
        x *= f(255.0)
        np.trunc(x, out=x)
        x /= f(255.0)
    x += ambient_term.astype(e.dtype)[:, None]
    x += h
    np.clip(x, f(0.0), f(1.0), out=x)
    return x.T


# ----------------------------------------------------------------------------- exact


def _colour_points(
    lp: FloatArray, ln: FloatArray, pos: FloatArray, un: FloatArray,
    cl: CellLights, ambient_term: FloatArray, options: Options, block_bytes: int = EXACT_BLOCK_BYTES,
) -> FloatArray:
    """Retail's colour at n points of one cell, every light of ``cl`` against every point,
    float64: lp, ln (3, n) in the cell frame (bake), pos, un (3, n) landblock (hardware).
    Returns (n, 3)."""
    n = lp.shape[1]
    m = options.diffuse_val
    e = np.zeros((3, n))
    h = np.zeros((3, n))
    nonneg = cl.nonneg
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        _dense_tiles(n, cl.bake_int.size, block_bytes, e, lambda ws, out, ls, vs: _bake_point_terms(
            ws, *(lp[k, vs][None, :] for k in range(3)), *(ln[k, vs][None, :] for k in range(3)),
            *(cl.bake_pos[ls, k][:, None] for k in range(3)), cl.bake_reach[ls][:, None],
            cl.bake_int[ls][:, None], *(cl.bake_col[ls, k][:, None] for k in range(3)), out, nonneg))
        _bake_directional_add(e, ln, cl)
        _dense_tiles(n, cl.hw_int.size, block_bytes, h, lambda ws, out, ls, vs: _hardware_point_terms(
            ws, *(pos[k, vs][None, :] for k in range(3)), *(un[k, vs][None, :] for k in range(3)),
            *(cl.hw_pos[ls, k][:, None] for k in range(3)), cl.hw_reach[ls][:, None],
            cl.hw_int[ls][:, None], *(cl.hw_col[ls, k][:, None] for k in range(3)), m, out))
        _hardware_directional_add(h, un, cl, m)
    return _finish(e, h, ambient_term, options.quantize)


def _dense_tiles(n: int, n_lights: int, block_bytes: int, acc: FloatArray, kernel) -> None:
    """Run ``kernel`` over (light tile × vertex chunk) tiles and add the lights, in capture
    order, into acc (3, n). A tile buffer has one row more than its lights: row 0 carries
    the running sum, so np.add.reduce over axis 0 (sequential down the outer axis of a
    C-contiguous array; numpy sums pairwise only along the inner one) continues the sum
    light after light, as ``culled`` does."""
    if n_lights == 0 or n == 0:
        return
    lt = min(n_lights, EXACT_LIGHT_TILE)
    chunk = max(1, min(n, block_bytes // (8 * (lt + 1))))
    work: dict[tuple[int, int], tuple[_Work, list[FloatArray]]] = {}
    for v0 in range(0, n, chunk):
        vs = slice(v0, min(n, v0 + chunk))
        width = vs.stop - vs.start
        for l0 in range(0, n_lights, lt):
            ls = slice(l0, min(n_lights, l0 + lt))
            key = (ls.stop - ls.start, width)
            if key not in work:
                work[key] = (_Work(key), [np.empty((key[0] + 1, width)) for _ in range(3)])
            ws, bufs = work[key]
            for k in range(3):
                bufs[k][0] = acc[k, vs]
            kernel(ws, [b[1:] for b in bufs], ls, vs)
            for k in range(3):
                np.add.reduce(bufs[k], axis=0, out=acc[k, vs])


def exact_color(scene: SceneArrays, options: Options = DEFAULT_OPTIONS, *, block_bytes: int = EXACT_BLOCK_BYTES) -> FloatArray:
    """Retail's on-screen vertex colour (§2-§4), float64, every light against every
    vertex, cell by cell (the bake in the cell's frame with the raw N, the hardware slots
    in landblock space with N̂, as ``engines.retail``), in tiles of ``block_bytes``
    (never V × L × 3). Returns (V, 3); NaN rows for non-finite vertices."""
    split = split_lights(scene.lights)
    return _per_cell(scene, options, lambda c, fr: cell_lights(split, scene.origins[c], fr.rotations[c]),
                     block_bytes)


def _per_cell(scene: SceneArrays, options: Options, lights_of, block_bytes: int = EXACT_BLOCK_BYTES) -> FloatArray:
    """Retail's formula cell by cell, each cell's finite vertices against the
    ``CellLights`` that ``lights_of(c, frames)`` gives it; NaN rows elsewhere."""
    fr = scene_frames(scene)
    ambient = _ambient_term(scene, options)
    out = np.full((scene.n_vertices, 3), np.nan)
    for c in range(scene.n_cells):
        s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
        rows = s + np.flatnonzero(fr.finite[s:e])
        if rows.size == 0:
            continue
        out[rows] = _colour_points(*(np.take(a, rows, axis=1) for a in (fr.lp, fr.ln, fr.pos, fr.un)),
                                   lights_of(c, fr), ambient, options, block_bytes)
    return out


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


def _box_distance2(points: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Squared distance (m²) from points (..., 3) to boxes (..., 3), broadcast."""
    gap = np.maximum(np.maximum(lo - points, points - hi), 0.0)
    return (gap * gap).sum(axis=-1)


def _cull_radius(reach: FloatArray) -> FloatArray:
    return reach * (1.0 + 1e-9) + CULL_MARGIN


# ----------------------------------------------------------------------------- culled


@dataclass(frozen=True, eq=False)
class _RankPlan:
    """Which lights each block must be evaluated against, laid out for rank stepping.

    Blocks are sorted by their light count K, largest first, and cut into groups of G
    (the last padded with empty blocks). ``values[p, r, b]`` is parameter p of block b's
    r-th light (capture order). At rank r the blocks with K > r are a prefix of their
    group, so one kernel call does rank r of a whole group on contiguous column slices of
    (size × G) arrays: the light's parameters broadcast along rows of up to G, no gathers.

    vertex, valid : (groups, size, G) vertex rows of each slot, and which slots are real.
    count         : (groups·G,) K of each block in plan order.
    """

    vertex: IntArray
    valid: NDArray[np.bool_]
    count: IntArray
    values: FloatArray
    group: int


def _rank_plan(blocks: Blocks, parts: list[tuple[IntArray, IntArray, FloatArray]], n_values: int,
               group: int) -> _RankPlan:
    """parts: per cell (block rows, rank, values (n_values, entries)) of every kept pair."""
    nb = blocks.cell.size
    parts = [p for p in parts if p[0].size]
    brows = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, np.int64)
    count = np.bincount(brows, minlength=nb).astype(np.int64)
    order = np.argsort(-count, kind="stable")
    groups = -(-nb // group)
    padded = groups * group
    where = np.empty(nb, np.int64)
    where[order] = np.arange(nb)
    kmax = int(count.max()) if nb else 0
    values = np.zeros((n_values, kmax, padded))
    if parts:
        values[:, np.concatenate([p[1] for p in parts]), where[brows]] = np.concatenate([p[2] for p in parts], axis=1)
    vertex = np.zeros((padded, blocks.size), np.int64)
    valid = np.zeros((padded, blocks.size), bool)
    vertex[:nb] = blocks.vertex[order]
    valid[:nb] = blocks.valid[order]
    shape = (groups, group, blocks.size)
    return _RankPlan(
        vertex=np.ascontiguousarray(vertex.reshape(shape).transpose(0, 2, 1)),
        valid=np.ascontiguousarray(valid.reshape(shape).transpose(0, 2, 1)),
        count=np.concatenate([count[order], np.zeros(padded - nb, np.int64)]),
        values=values, group=group,
    )


def _run_ranks(plan: _RankPlan, arrays: Sequence[FloatArray], kernel, acc: FloatArray) -> FloatArray:
    """Evaluate every (block, light) pair of the plan: for each group, for each rank r, one
    kernel call on the blocks whose K > r, added to their sums. ``arrays`` are per-vertex
    rows gathered into the plan's (groups, size, G) layout. The (3, groups, size, G)
    sums in ``acc`` (overwritten). Adding rank after rank adds each vertex's lights in
    capture order."""
    groups, size, g = plan.vertex.shape
    acc[...] = 0.0
    ws_full = _Work((size, g))
    for gi in range(groups):
        counts = plan.count[gi * g:(gi + 1) * g]
        for r in range(int(counts[0])):
            n = int(np.searchsorted(-counts, -r, side="left"))
            ws = ws_full.cols(n)
            out = (ws.t0, ws.t1, ws.t2)
            cols = slice(gi * g, gi * g + n)
            kernel(ws, [a[gi][:, :n] for a in arrays], [v[r, cols][None, :] for v in plan.values], out)
            for k in range(3):
                acc[k, gi, :, :n] += out[k]
    return acc


def culled_color(
    scene: SceneArrays, options: Options = DEFAULT_OPTIONS, *, block: int = CULL_BLOCK, group: int = CULL_GROUP,
) -> FloatArray:
    """``exact``'s colour, evaluating only the light–vertex pairs the range gates can let
    through (bake d < 1.3·F, hardware d < 1.5·F); equal to ``exact_color`` bit for bit.

    Spatial structure, two levels, in each cell's own frame:

    1. per cell, the lights whose sphere (radius = reach + margin) meets the cell's box;
    2. per block of ``block`` vertices (a run of the cell's Morton order, so a compact
       patch of wall, ~1.5 m across in the generated scenes), the lights of (1) whose
       sphere meets the block's box.

    Why this and not a tree over lights or a uniform grid: vertices are many and lights
    few (L ≪ V), and the bake already works cell by cell in the cell's frame, where walls
    are axis-aligned so block boxes are tight. Sorting once by Morton code costs
    O(V log V), needs no tree and gives contiguous blocks; testing each cell's candidate
    lights against each block box is O(blocks × candidates), a small part of the pair work.

    Pairs are evaluated rank by rank (``_RankPlan``) with the same float64 kernel as
    ``exact``: each vertex adds its lights in capture order, and a culled pair would have
    added +0.0, so every sum has the same bits. Directional lights have no range: they are
    added densely after the point lights, as in ``exact``.

    block : vertices per block (a short block repeats its last vertex).
    group : blocks per kernel call (cache size: block × group float64 slots).
    """
    fr = scene_frames(scene)
    split = split_lights(scene.lights)
    m = options.diffuse_val
    blocks = make_blocks(scene, fr, max(1, int(block)))
    group = max(1, int(group))
    block_start = np.searchsorted(blocks.cell, np.arange(scene.n_cells + 1))

    bake_parts: list[tuple[IntArray, IntArray, FloatArray]] = []
    hw_parts: list[tuple[IntArray, IntArray, FloatArray]] = []
    nonneg = True
    directional: list[tuple[int, CellLights]] = []
    for c in range(scene.n_cells):
        b0, b1 = int(block_start[c]), int(block_start[c + 1])
        if b0 == b1:
            continue
        cl = cell_lights(split, scene.origins[c], fr.rotations[c])
        nonneg &= cl.nonneg
        if cl.bdir_int.size or cl.hdir_int.size:
            directional.append((c, cl))
        lo, hi = blocks.lo[b0:b1], blocks.hi[b0:b1]
        cell_lo, cell_hi = lo.min(axis=0), hi.max(axis=0)
        hw_local = _to_local_points(cl.hw_pos, scene.origins[c], fr.rotations[c])
        for parts, test_pos, eval_pos, reach, intensity, colour in (
            (bake_parts, cl.bake_pos, cl.bake_pos, cl.bake_reach, cl.bake_int, cl.bake_col),
            (hw_parts, hw_local, cl.hw_pos, cl.hw_reach, cl.hw_int, cl.hw_col),
        ):
            if reach.size == 0:
                continue
            r2 = _cull_radius(reach) ** 2
            near = np.flatnonzero(_box_distance2(test_pos, cell_lo, cell_hi) < r2)
            if near.size == 0:
                continue
            meets = _box_distance2(test_pos[near][None, :, :], lo[:, None, :], hi[:, None, :]) < r2[near][None, :]
            rank = np.cumsum(meets, axis=1) - 1
            brow, k = np.nonzero(meets)
            light = near[k]
            parts.append((b0 + brow, rank[brow, k], np.stack(
                [*eval_pos[light].T, reach[light], intensity[light], *colour[light].T])))

    e, h = np.zeros((2, 3, scene.n_vertices))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for parts, acc, frames_rows, kernel in (
            (bake_parts, e, (fr.lp, fr.ln),
             lambda ws, va, lv, out: _bake_point_terms(ws, *va, *lv, out, nonneg)),
            (hw_parts, h, (fr.pos, fr.un),
             lambda ws, va, lv, out: _hardware_point_terms(ws, *va, *lv, m, out)),
        ):
            if not parts:
                continue
            plan = _rank_plan(blocks, parts, 8, group)
            arrays = np.empty((9, *plan.vertex.shape))  # 6 gathered rows, 3 sums: one block
            for i, (rows, k) in enumerate((rows, k) for rows in frames_rows for k in range(3)):
                np.take(rows[k], plan.vertex, out=arrays[i])
            sums = _run_ranks(plan, arrays[:6], kernel, arrays[6:])
            ids = plan.vertex[plan.valid]
            for k in range(3):
                acc[k][ids] = sums[k][plan.valid]
        for c, cl in directional:
            s, t = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
            rows = s + np.flatnonzero(fr.finite[s:t])
            ev, hv = e[:, rows], h[:, rows]
            _bake_directional_add(ev, fr.ln[:, rows], cl)
            _hardware_directional_add(hv, fr.un[:, rows], cl, m)
            e[:, rows], h[:, rows] = ev, hv
    out = _finish(e, h, _ambient_term(scene, options), options.quantize, in_place=True)
    if not fr.finite.all():
        out[~fr.finite] = np.nan
    return out


# ----------------------------------------------------------------------------- float32

Distances = Literal["expanded", "direct"]
Frame = Literal["local", "landblock"]


def float32_color(
    scene: SceneArrays, options: Options = DEFAULT_OPTIONS, *, distances: Distances = "expanded",
    frame: Frame = "local", chunk: int | None = None, light_tile: int = F32_LIGHT_TILE,
    bake_out: NDArray[np.float32] | None = None, near_out: NDArray[np.bool_] | None = None,
) -> FloatArray:
    """Retail's colour in float32, every light against every vertex (dense).

    Per chunk of vertices (a run of the cell's Morton order: compact) and tile of lights,
    with p = P − centre, l = L − centre (centre: the chunk's box centre, cell frame,
    subtracted in float64 before rounding to float32):

        d²  = |p|² − 2 p·l + |l|²                    ``expanded``: one BLAS product (K = 5)
            = (l − p)·(l − p)                        ``direct``: differences
        3w  = d + 2 N·(l − p)                         one BLAS product (K = 4), or differences
        s   = (3w)⁺ · (I/3 − d·I/(3R))⁺ / (d·max(d², 1))
        E  += min(s, 1) @ C                           one BLAS product: c_k·min(s, 1)

    which is §2 for I ≥ 0 and c ≥ 0 (every light in the retail data): the two ⁺ are the
    gates w > 0 and d < R, and min(s·c, c) = c·min(s, 1). Lights with I < 0 or a negative
    channel take the literal formula (``_bake_point_terms``, float32). Hardware slots:
    c·I·m·max(0, N̂·D)/d² for 0 < d² < (1.5F)², by differences (N̂·D/d · 1/d). Then §4
    in float32; the result is returned as float64.

    ``frame="landblock"`` drops the cell frame and the centring (float32 landblock
    coordinates: 2.4e-4 m steps at 3000 m), to measure what that costs.

    Error: the expanded d² cancels, with an error ~ 2⁻²⁴·(|p| + |l|)², hence the
    centring; the direct form's error is ~ 2⁻²⁴·|D|·(|p| + |l|). Measured on the default
    town (max |Δ| against ``exact``, unquantised; quantised, share of channels a step off):

        expanded, cell frame   2.2e-6     1 step on 0.0003 % (a byte boundary within 2e-6)
        direct,   cell frame   1.4e-6     the same
        direct,   landblock    4.0e-4     1 step on 0.1 %
        expanded, landblock    0.79       up to 202 steps on 20 %: |P|² ≈ 1e7 m² keeps ~1 m²

    The expanded form is the faster: 0.33 s against 0.70 s on the town (304 lights),
    0.11 s against 0.17 s on 1e5 vertices × 40 lights (single thread, steady state).

    chunk      : vertices per chunk; default F32_ELEMENTS / min(L, light_tile), 256-4096.
    light_tile : lights per tile.
    bake_out   : (V, 3) float32, filled with the bake sum E before its clamp.
    near_out   : (V,) bool, set where a static point light of the fast form lies within
                 its ``f32_near_radius`` of the vertex (there float32's distance error is
                 too large a share of d).
    """
    if distances not in ("expanded", "direct"):
        raise MethodError(f"float32 distances must be 'expanded' or 'direct'; got {distances!r}")
    if frame not in ("local", "landblock"):
        raise MethodError(f"float32 frame must be 'local' or 'landblock'; got {frame!r}")
    split = split_lights(scene.lights)
    lights = scene.lights
    m = options.diffuse_val
    f32 = np.float32
    sp = split.static_point
    ok_rows = (lights.intensity[sp] >= 0) & (lights.color[sp] >= 0).all(axis=1)
    fast, odd = np.flatnonzero(ok_rows), np.flatnonzero(~ok_rows)
    light_tile = max(1, int(light_tile))
    if chunk is None:
        chunk = int(np.clip(F32_ELEMENTS // max(1, min(fast.size, light_tile)), 256, 4096))
    chunk = max(1, int(chunk))
    # per-tile constants as full arrays (row = vertex slot), shared by every chunk
    reach = BAKE_RANGE_PER_FALLOFF * lights.falloff[sp][fast]
    inten = lights.intensity[sp][fast]
    tiles = []
    for l0 in range(0, fast.size, light_tile):
        ls = slice(l0, min(fast.size, l0 + light_tile))
        t = ls.stop - ls.start
        full = lambda row: np.ascontiguousarray(np.broadcast_to(row.astype(f32), (chunk, t)))  # noqa: E731
        tiles.append(SimpleNamespace(
            ls=ls, i3=full(inten[ls] / 3.0), i3r=full(inten[ls] / (3.0 * reach[ls])),
            near2=(f32_near_radius(inten[ls]) ** 2).astype(f32)[None, :],
            col=lights.color[sp][fast][ls].astype(f32), ws=_Work((chunk, t), f32, F32_TINY), views={}))
    out = np.full((scene.n_vertices, 3), np.nan)
    ambient = _ambient_term(scene, options)
    local = frame == "local"
    fr = scene_frames(scene)
    order, start = morton_order(scene, fr)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for c in range(scene.n_cells):
            rows = order[start[c]:start[c + 1]]
            if rows.size == 0:
                continue
            rot, origin = fr.rotations[c], scene.origins[c]
            cl = cell_lights(split, origin, rot)
            if local:
                pts, nrm = np.take(fr.lp, rows, axis=1), np.take(fr.ln, rows, axis=1)
                lu = np.empty_like(pts)
                if cl.hw_pos.shape[0]:  # unit normals serve the hardware lights only
                    _soa_to_local(np.take(fr.un, rows, axis=1), rot, lu)
                bake_pos, hw_pos = cl.bake_pos, _to_local_points(cl.hw_pos, origin, rot)
            else:
                pts, nrm = np.take(fr.pos, rows, axis=1), np.ascontiguousarray(scene.normals[rows].T)
                lu = np.take(fr.un, rows, axis=1)
                bake_pos, hw_pos = lights.position[sp], cl.hw_pos
            hw_r2 = (cl.hw_reach ** 2).astype(f32)
            hw_cim = (cl.hw_col * (cl.hw_int * m)[:, None]).astype(f32)
            e_cell = np.zeros((rows.size, 3), f32)
            h_cell = np.zeros((rows.size, 3), f32)
            near_cell = np.zeros(rows.size, bool) if near_out is not None else None
            pieces = -(-rows.size // chunk)
            bounds = np.linspace(0, rows.size, pieces + 1).round().astype(np.int64)
            if local:
                centres = (np.minimum.reduceat(pts, bounds[:-1], axis=1)
                           + np.maximum.reduceat(pts, bounds[:-1], axis=1)) / 2.0  # (3, pieces)
            else:
                centres = np.zeros((3, pieces))
            pc = pts - np.repeat(centres, np.diff(bounds), axis=1)
            prep = _float32_prepare(pc, nrm, bake_pos[fast], centres, tiles, distances) if fast.size else None
            for i, (v0, v1) in enumerate(zip(bounds[:-1], bounds[1:])):
                sl = slice(int(v0), int(v1))
                centre = centres[:, i]
                if prep is not None:
                    _float32_bake(e_cell[sl], prep, i, sl, tiles, distances,
                                  None if near_cell is None else near_cell[sl])
                if odd.size:
                    _float32_bake_literal(e_cell[sl], pc[:, sl].T.astype(f32), nrm[:, sl].T.astype(f32),
                                          (bake_pos[odd] - centre).astype(f32), cl.bake_reach[odd],
                                          cl.bake_int[odd], cl.bake_col[odd])
                if hw_pos.shape[0]:
                    _float32_hardware(h_cell[sl], pc[:, sl].T.astype(f32), lu[:, sl].T.astype(f32),
                                      (hw_pos - centre).astype(f32), hw_r2, hw_cim)
            if cl.bdir_int.size or cl.hdir_int.size:
                e64, h64 = np.zeros((3, rows.size)), np.zeros((3, rows.size))
                _bake_directional_add(e64, np.take(fr.ln, rows, axis=1), cl)
                _hardware_directional_add(h64, np.take(fr.un, rows, axis=1), cl, m)
                e_cell += e64.T.astype(f32)
                h_cell += h64.T.astype(f32)
            if bake_out is not None:
                bake_out[rows] = e_cell
            if near_out is not None:
                near_out[rows] = near_cell
            out[rows] = _finish(e_cell.T, h_cell.T, ambient, options.quantize)
    return out


F32_BAKE_ERROR = 1e-4
"""A bound on |E₃₂ − E₆₄| (the bake sum before its clamp, where E ≤ 1): the centred
expanded d² cancels with an error ~ 2⁻²⁴·(|p| + |l|)² ≤ 1.5e-5 m² for chunk and light within
a few metres, a relative 1e-5 on s at d ~ 1 m, summed over tens of lights. Measured: ≤ 2.2e-6
on the town (test_methods), so the bound has a margin of 45."""

F32_NEAR_M = 0.01
"""Within 1 cm of a light the float32 distance is mostly rounding (√1.5e-5 m² ≈ 4 mm), and
retail's term jumps from c to 0 exactly at d = 0: such vertices are recomputed in float64
(a hardware light's; a static light's radius is ``f32_near_radius``)."""

F32_NEAR_PER_ROOT_I = 0.1
"""A static light's float32-checked radius, m per √I. In the back-face band (w → 0, where
retail's term fades to 0) s = 3w·I/(3d) moves by about I·δ(d²)/(3d²) for an error δ(d²) of
the centred expanded d² (~1e-5 m² in a turned room far out): 255·1e-5·I/(3d²) steps. At
d ≥ 0.1·√I that is ≤ 0.085 steps whatever I (a torch, I = 100: 1 m); closer, float64."""


def f32_near_radius(intensity: ArrayLike) -> FloatArray:
    """Per static light, the distance (m) within which float32-checked recomputes a vertex."""
    return np.maximum(F32_NEAR_M, F32_NEAR_PER_ROOT_I * np.sqrt(np.abs(np.asarray(intensity, dtype=np.float64))))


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


F32_CHECKED_STEPS = 0.1
"""float32-checked's bound, 8-bit steps: the larger of 255·F32_BAKE_ERROR (0.026) and the
back-face band's 0.085 just outside ``f32_near_radius``."""

F32_INTENSITY_LIMIT = 1000.0
"""Above this intensity ``F32_BAKE_ERROR`` no longer bounds float32's bake: s = a·(1 − d/R)·I
multiplies float32's rounding of d/R (~6e-8) by I, so at I = 1e6 a vertex in the shell just
inside R is off by about a step (aclight stability). Every light of the retail data is at
most 100."""

F32_EDGE_REL = 1e-4
"""A hardware light's term jumps at its range (c·I·N̂·L̂/d does not fade at d = 1.5·F): a
vertex whose d² is within this share of R² in float64 could fall on either side in float32
(a relative 1e-6 at most in centred coordinates), so it is recomputed."""


def _hardware_ambiguous(scene: SceneArrays) -> NDArray[np.bool_]:
    """Vertices near a hardware slot's range edge (``F32_EDGE_REL``) or within ``F32_NEAR_M``
    of one: the places float32's hardware term can be wrong by a whole term. float64, ≤ 8
    lights, so V × 8 cheap pairs."""
    split = split_lights(scene.lights)
    out = np.zeros(scene.n_vertices, bool)
    lights = scene.lights
    for row in split.slot_point:
        d2 = ((scene.positions - lights.position[row]) ** 2).sum(axis=1)
        r2 = (HARDWARE_RANGE_PER_FALLOFF * lights.falloff[row]) ** 2
        with np.errstate(invalid="ignore"):
            out |= (np.abs(d2 - r2) <= F32_EDGE_REL * r2) | (d2 < F32_NEAR_M * F32_NEAR_M)
    return out


def float32_checked_color(scene: SceneArrays, options: Options = DEFAULT_OPTIONS) -> FloatArray:
    """``float32``, then every vertex whose float32 answer could differ from exact's by a
    byte or a whole term recomputed by ``exact``:

    - where 255·E₃₂ lies within 255·``F32_BAKE_ERROR`` of an integer (trunc could fall
      either way; E clearly above 1 or below 0 is clamped alike), when quantising;
    - where a static light lies within its ``f32_near_radius`` (retail's term is c at d → 0
      and 0 at d = 0, and in the back-face band a float32 distance error is multiplied by
      I/d: ``F32_NEAR_PER_ROOT_I``);
    - where a hardware slot's range edge or position is close (``_hardware_ambiguous``).

    Elsewhere the stored byte is exact's, and what is left is float32's rounding of
    continuous terms: bytes agree with exact, colours within ``F32_CHECKED_STEPS``. With a light
    brighter than ``F32_INTENSITY_LIMIT`` that bound fails, and the whole scene goes to
    ``exact``."""
    n = scene.n_vertices
    if len(scene.lights) and float(np.abs(scene.lights.intensity).max()) > F32_INTENSITY_LIMIT:
        return exact_color(scene, options)
    bake = np.empty((n, 3), np.float32)
    near = np.zeros(n, bool)
    color = float32_color(scene, options, bake_out=bake, near_out=near)
    redo = near | _hardware_ambiguous(scene)
    if options.quantize:
        x = 255.0 * bake.astype(np.float64)
        margin = 255.0 * F32_BAKE_ERROR
        with np.errstate(invalid="ignore"):
            ambiguous = (np.abs(x - np.rint(x)) < margin) & (x < 255.0 + margin) & (x > -margin)
        redo = redo | ambiguous.any(axis=1)
    rows = np.flatnonzero(redo)
    if rows.size:
        color = np.array(color)  # the float32 result may be a view
        color[rows] = exact_color(vertex_subset(scene, rows), options)
    return color


def _float32_prepare(pc, nrm, lpos, centres, tiles, distances) -> SimpleNamespace:
    """One cell's float32 operands, built once for all its chunks (small numpy calls cost
    more than the arithmetic here). pc (3, n): positions minus their chunk's centre;
    nrm (3, n); lpos (L, 3) float64 cell frame; centres (3, chunks).

    expanded: rows aᵀ = [p; |p|²; 1] and a2ᵀ = [N; −N·p] (float32, (5, n) and (4, n)), and per
    tile and chunk b = [−2l; 1; |l|²], b2 = [2l; 2] with l = L − centre, so d² = a·b and
    2N·(l − p) = a2·b2 (BLAS takes the transposed views without a copy)."""
    f32 = np.float32
    n = pc.shape[1]
    out = SimpleNamespace()
    lc = lpos[None, :, :] - centres.T[:, None, :]  # (chunks, L, 3)
    if distances == "expanded":
        at = np.empty((5, n), f32)
        at[:3] = pc
        at[3] = pc[0] * pc[0] + pc[1] * pc[1] + pc[2] * pc[2]
        at[4] = 1.0
        a2t = np.empty((4, n), f32)
        a2t[:3] = nrm
        a2t[3] = -(nrm[0] * pc[0] + nrm[1] * pc[1] + nrm[2] * pc[2])
        b = np.empty((lc.shape[0], 5, lc.shape[1]), f32)
        b[:, :3] = -2.0 * lc.transpose(0, 2, 1)
        b[:, 3] = 1.0
        b[:, 4] = lc[..., 0] * lc[..., 0] + lc[..., 1] * lc[..., 1] + lc[..., 2] * lc[..., 2]
        b2 = np.empty((lc.shape[0], 4, lc.shape[1]), f32)
        b2[:, :3] = 2.0 * lc.transpose(0, 2, 1)
        b2[:, 3] = 2.0
        out.a, out.a2, out.b, out.b2 = at.T, a2t.T, b, b2
    else:
        out.p, out.n = pc.astype(f32), nrm.astype(f32)
        out.l = lc.astype(f32)
    return out


def _float32_bake(e, prep, chunk_index, sl, tiles, distances, near=None) -> None:
    """The fast float32 bake of one chunk (see ``float32_color``), tile by tile into e
    (v, 3): 12 elementwise passes and 3 BLAS products per (vertex, light) pair. With
    ``near`` (v,) bool, also marks the vertices that have a light within its
    ``f32_near_radius``."""
    v = sl.stop - sl.start
    for tile in tiles:
        ws = tile.views.get(v)
        if ws is None:
            ws = tile.views[v] = SimpleNamespace(**{k: getattr(tile.ws, k)[:v] for k in
                                                    (*_Work.FLOATS, "zero", "one", "tiny")},
                                                 i3=tile.i3[:v], i3r=tile.i3r[:v], e=np.empty((v, 3), np.float32))
        ls = tile.ls
        if distances == "expanded":
            d2 = np.matmul(prep.a[sl], prep.b[chunk_index][:, ls], out=ws.dx)
            w3 = np.matmul(prep.a2[sl], prep.b2[chunk_index][:, ls], out=ws.dy)
        else:
            p, n, l32 = prep.p[:, sl], prep.n[:, sl], prep.l[chunk_index, ls]
            dx = np.subtract(l32[None, :, 0], p[0][:, None], out=ws.dx)
            dy = np.subtract(l32[None, :, 1], p[1][:, None], out=ws.dy)
            dz = np.subtract(l32[None, :, 2], p[2][:, None], out=ws.dz)
            w3 = np.multiply(dx, n[0][:, None], out=ws.ndd)
            w3 += np.multiply(dy, n[1][:, None], out=ws.tmp)
            w3 += np.multiply(dz, n[2][:, None], out=ws.tmp)
            w3 *= 2.0
            d2 = np.multiply(dx, dx, out=dx)
            d2 += np.multiply(dy, dy, out=dy)
            d2 += np.multiply(dz, dz, out=dz)
        if near is not None:
            near |= (d2 < tile.near2).any(axis=1)
        np.maximum(d2, ws.tiny, out=d2)
        d = np.sqrt(d2, out=ws.d)
        w3 += d
        np.maximum(w3, ws.zero, out=w3)
        u = np.multiply(d, ws.i3r, out=ws.tmp)
        np.subtract(ws.i3, u, out=u)
        np.maximum(u, ws.zero, out=u)
        np.maximum(d2, ws.one, out=d2)
        d2 *= d
        w3 *= u
        w3 /= d2
        np.minimum(w3, ws.one, out=w3)
        e += np.matmul(w3, tile.col, out=ws.e)


def _float32_bake_literal(e, p, n, lpos, reach, inten, col) -> None:
    """§2 term by term in float32 for lights the fast form does not cover (I < 0, c < 0).
    p, n: (v, 3); lpos (L, 3); adds into e (v, 3)."""
    f = np.float32
    shape = (lpos.shape[0], p.shape[0])
    ws = _Work(shape, f, F32_TINY)
    out = [np.empty(shape, f) for _ in range(3)]
    _bake_point_terms(ws, *(p[None, :, k] for k in range(3)), *(n[None, :, k] for k in range(3)),
                      *(lpos[:, k:k + 1] for k in range(3)), reach.astype(f)[:, None], inten.astype(f)[:, None],
                      *(col[:, k].astype(f)[:, None] for k in range(3)), out, False)
    for k in range(3):
        e[:, k] += out[k].sum(axis=0)


def _float32_hardware(h, p, u, lpos, r2, cim) -> None:
    """Hardware slots in float32, by differences: c·I·m·max(0, N̂·D)/d², 0 < d² < (1.5F)²
    (N̂·D/d · 1/d = N̂·D/d²; a zero normal has N̂ = 0 and adds 0). p, u: (v, 3)."""
    dx = lpos[None, :, 0] - p[:, 0:1]
    dy = lpos[None, :, 1] - p[:, 1:2]
    dz = lpos[None, :, 2] - p[:, 2:3]
    nd = dx * u[:, 0:1] + dy * u[:, 1:2] + dz * u[:, 2:3]
    d2 = dx * dx + dy * dy + dz * dz
    q = np.maximum(nd, 0.0) / np.maximum(d2, F32_TINY)
    q *= (d2 < r2[None, :]) & (d2 > 0.0)
    h += q @ cim


# ----------------------------------------------------------------------------- select8, wall-centre


def select8_color(scene: SceneArrays, options: Options = DEFAULT_OPTIONS) -> FloatArray:
    """acdream's stand-in for retail: per cell, only the ≤ 8 lights ``select_for_object``
    picks for the cell's bounding sphere (§5, §6: centre of the landblock box of its
    vertices, radius half the diagonal), then retail's formula (§2-§4) with that subset,
    in capture order (its dynamic lights take the hardware slots). Not exact by design: a
    cell reached by more than 8 lights loses the ones farthest from its centre."""
    def lights_of(c: int, fr: SceneFrames) -> CellLights:
        s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
        centre, radius = bounding_sphere(scene.positions[s:e])
        chosen = np.sort(select_for_object(scene.lights, centre, radius))
        return cell_lights(split_lights(_subset(scene.lights, chosen)), scene.origins[c], fr.rotations[c])

    return _per_cell(scene, options, lights_of)


def wall_centre_color(scene: SceneArrays, options: Options = DEFAULT_OPTIONS) -> FloatArray:
    """One sample a wall: each wall of a cell (``aclight.evaluate.group_triangles`` on the
    cell's local positions: coplanar, edge-connected triangles) is lit once by the exact
    formula, at its area-weighted centroid Σ aᵢ·centroidᵢ / Σ aᵢ with its area-weighted
    mean authored normal Σ aᵢ·mean(Nᵢ) / Σ aᵢ (not renormalised: a flat wall of unit
    normals keeps a unit normal, and the bake reads the raw length as retail does); that
    colour goes to every vertex of the wall. A vertex in two walls takes the first wall's;
    a vertex in no wall (only in degenerate triangles, or in none) its own exact colour.
    Not exact: a per-wall flat colour, no gradient across a wall."""
    fr = scene_frames(scene)
    split = split_lights(scene.lights)
    ambient = _ambient_term(scene, options)
    out = np.full((scene.n_vertices, 3), np.nan)
    ts = scene.triangle_start
    for c in range(scene.n_cells):
        s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
        if s == e:
            continue
        rot = fr.rotations[c]
        cl = cell_lights(split, scene.origins[c], rot)
        tri = scene.triangles[ts[c]:ts[c + 1]] - s
        geometry = group_triangles(fr.lp[:, s:e].T, tri, int(scene.cell_ids[c]))
        owner = np.full(e - s, -1, np.int64)
        centres, normals = [], []
        for w, wall in enumerate(geometry.walls):
            corners = scene.positions[s:e][wall.triangles]  # (T, 3 corners, 3)
            nrm = scene.normals[s:e][wall.triangles]
            area = wall.triangle_areas
            centres.append((area[:, None] * corners.mean(axis=1)).sum(axis=0) / area.sum())
            ok = np.isfinite(nrm).all(axis=(1, 2))
            wa = np.where(ok, area, 0.0)
            tri_n = np.where(ok[:, None], np.nan_to_num(nrm).mean(axis=1), 0.0)
            normals.append((wa[:, None] * tri_n).sum(axis=0) / wa.sum() if wa.sum() > 0 else np.full(3, np.nan))
            if wa.sum() <= 0:
                # every triangle touches a non-finite normal: no wall normal to sample with,
                # so the wall's finite vertices take their own colours (below), not NaN
                continue
            vs = wall.vertex_indices
            owner[vs[owner[vs] < 0]] = w
        colour = np.zeros((0, 3))
        if centres:
            cp, cn = np.array(centres), np.array(normals)
            cu, _ = unit_normals(cn)
            colour = _colour_points(_to_local_points(cp, scene.origins[c], rot).T, _to_local_vectors(cn, rot).T,
                                    cp.T, np.where(np.isfinite(cu), cu, 0.0).T, cl, ambient, options)
        rows = s + np.arange(e - s)
        walled = owner >= 0
        out[rows[walled]] = colour[owner[walled]]
        alone = rows[~walled & fr.finite[s:e]]
        if alone.size:
            out[alone] = _colour_points(*(np.take(a, alone, axis=1) for a in (fr.lp, fr.ln, fr.pos, fr.un)), cl,
                                        ambient, options)
        out[rows[~fr.finite[s:e]]] = np.nan
    return out


# ----------------------------------------------------------------------------- §8 fragment means


def _triangle_values(values: ArrayLike) -> FloatArray:
    f = np.asarray(values, dtype=np.float64)
    if f.ndim != 3 or f.shape[1:] != (3, 3):
        raise MethodError(f"fragment means take (T, 3 vertices, 3 channels) values; got shape {f.shape}")
    return np.swapaxes(f, 1, 2)


def fragment_mean_exact(values: ArrayLike, ceiling: float = 1.0) -> FloatArray:
    """acdream's per-fragment clamp (§8): each triangle's exact mean of min(f, ceiling)
    per channel, f interpolated linearly from its vertices. values (T, 3 vertices,
    3 channels) -> (T, 3). Wraps ``aclight.evaluate.clipped_linear_mean``."""
    return clipped_linear_mean(_triangle_values(values), ceiling)


def fragment_mean_sampled(values: ArrayLike, k: int, ceiling: float | None = 1.0) -> FloatArray:
    """As ``fragment_mean_exact`` over k = n² barycentric grid samples a triangle
    (``aclight.evaluate.sampled_triangle_mean``). values (T, 3, 3) -> (T, 3)."""
    return sampled_triangle_mean(_triangle_values(values), k, ceiling)


# ----------------------------------------------------------------------------- registry


class MethodFunction(Protocol):
    def __call__(self, scene: SceneArrays, options: Options = ...) -> FloatArray: ...


@dataclass(frozen=True)
class Method:
    """A registered method.

    name         : registry name.
    function     : ``(SceneArrays, Options) -> (V, 3)`` float64 colours.
    summary      : one line for a report.
    exact        : True when it must equal ``exact`` (tests hold it to that).
    approximates : what it stands for, and how far it may be from ``exact``.
    """

    name: str
    function: MethodFunction
    summary: str
    exact: bool
    approximates: str

    def __call__(self, scene: SceneArrays, options: Options = DEFAULT_OPTIONS) -> FloatArray:
        return self.function(scene, options)


METHODS: dict[str, Method] = {
    "exact": Method(
        "exact", exact_color,
        "float64, every light against every vertex, cell by cell in tiles", True,
        "the retail engine's color itself (to float64 rounding, ≤ 1e-12)",
    ),
    "float32": Method(
        "float32", float32_color,
        "float32, dense, chunk-centred cell-frame coordinates, BLAS distances", False,
        "exact in single precision: within a byte step or two of exact",
    ),
    "float32-checked": Method(
        "float32-checked", float32_checked_color,
        "float32, then float64 for the vertices whose byte could differ (and lights within 1 cm)", False,
        "exact's bytes; colours within F32_CHECKED_STEPS (0.1 of a step)",
    ),
    "culled": Method(
        "culled", culled_color,
        "float64, only pairs within range (per cell, then per Morton block of vertices)", True,
        "exact, bit for bit",
    ),
    "select8": Method(
        "select8", select8_color,
        "acdream's per-cell 8-light set (§5), then retail's formula", False,
        "retail with at most 8 lights a cell: equal where ≤ 8 lights reach, never brighter",
    ),
    "wall-centre": Method(
        "wall-centre", wall_centre_color,
        "one exact sample a wall, at its centroid with its mean normal", False,
        "a per-wall flat colour: no gradient across a wall",
    ),
}
"""Every method by registry name."""


def get_method(name: str) -> Method:
    """The method registered as ``name``; a :class:`ChoiceError` naming the valid choices
    (and the closest one) otherwise."""
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        raise ChoiceError("method", str(name), list(METHODS)) from None


__all__ = [
    "METHODS",
    "Method",
    "MethodError",
    "culled_color",
    "exact_color",
    "float32_checked_color",
    "float32_color",
    "fragment_mean_exact",
    "fragment_mean_sampled",
    "get_method",
    "select8_color",
    "vertex_subset",
    "wall_centre_color",
]
