"""``float32`` and ``float32-checked``: retail's colour in single precision (§2-§4).

These serve the ``retail`` engine only. The fast bake (``_float32_bake``) is the one
rearrangement of ``physics.bake_point_scale`` kept for speed, valid where I ≥ 0 and c ≥ 0:
min(s·c, c) = c·min(s, 1), and the two gates become the ⁺ of (3w) and of (I/3 − d·I/(3R));
every other term (lights with a negative channel or intensity, the hardware slots, the
directional lights) takes the ``physics`` functions themselves in float32. The tests hold
both to ``exact`` within the stated bounds.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aclight import physics as ph
from aclight.engines.base import (
    BAKE_RANGE_PER_FALLOFF,
    DEFAULT_OPTIONS,
    HARDWARE_RANGE_PER_FALLOFF,
    Options,
)
from aclight.errors import AclightError
from aclight.scenegen import SceneArrays

from aclight.engines.model import compose

from .frames import CellLights, cell_lights, morton_order, scene_frames, split_lights, to_local_points, vertex_subset

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class MethodError(AclightError, ValueError):
    """A method's input that it cannot take (a bad shape, an unknown variant)."""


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

class _Work:
    """Scratch arrays of one shape (and the constants 0, 1, tiny as arrays: numpy 2.4's
    maximum/minimum with a scalar operand run ~3× slower than with an array), reused so a
    kernel call allocates nothing."""

    FLOATS = ("dx", "dy", "dz", "ndd", "tmp", "d", "t0", "t1", "t2")

    def __init__(self, shape: tuple[int, ...], dtype: type = np.float64, tiny: float = 1e-30) -> None:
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


def _soa_to_local(x: FloatArray, rotation: FloatArray, out: FloatArray) -> None:
    """Rᵀ v on (3, n) rows, into ``out`` (``physics.to_local``)."""
    out[0], out[1], out[2] = ph.to_local(x[0], x[1], x[2], rotation)


def _bake_directional_add(e: FloatArray, normals: FloatArray, cl: CellLights) -> None:
    """§2's directional lights (``physics.bake_directional_scale``), light by light into
    e (3, n); normals (3, n) raw, cell frame."""
    for k in range(cl.bdir_int.size):
        h = cl.bdir_head[k]
        scale = ph.bake_directional_scale(normals[0] * h[0] + normals[1] * h[1] + normals[2] * h[2], cl.bdir_int[k])
        for ch in range(3):
            e[ch] += scale * cl.bdir_col[k, ch]


def _hardware_directional_add(h_sum: FloatArray, units: FloatArray, zero: NDArray[np.bool_], cl: CellLights,
                              m: float) -> None:
    """D3D's directional lights (``physics.hardware_directional_scale``), times m, light by
    light into h_sum (3, n); units (3, n) N̂ (0 for a zero normal)."""
    for k in range(cl.hdir_int.size):
        h = cl.hdir_head[k]
        cosine = units[0] * h[0] + units[1] * h[1] + units[2] * h[2]
        scale = ph.hardware_directional_scale(cosine, cl.hdir_int[k], cl.hdir_ok[k] & ~zero)
        for ch in range(3):
            h_sum[ch] += m * (scale * cl.hdir_col[k, ch])


def _ambient_term(scene: SceneArrays, options: Options) -> FloatArray:
    """§4: m·A, A rounded to a byte unless ``options.ambient_byte`` is False."""
    a = ph.ambient_byte(scene.env.ambient) if options.ambient_byte in (None, True) else scene.env.ambient
    return options.diffuse_val * a


def _finish(e: FloatArray, h: FloatArray, ambient_term: FloatArray, quantize: bool) -> tuple[FloatArray, FloatArray]:
    """§2/§4 on (3, n) rows in e's dtype (``engines.model.compose``, retail's composition):
    total = (stored(E) + m·A) + m·Σ hardware, and saturate(total). Returns (total, color),
    each (n, 3)."""
    _, total, color = compose(e, h, 0.0, ambient_term.astype(e.dtype)[:, None], 1, quantize, False, True, 0)
    return total.T, color.T


Distances = Literal["expanded", "direct"]
Frame = Literal["local", "landblock"]


def float32_color(
    scene: SceneArrays, options: Options = DEFAULT_OPTIONS, *, distances: Distances = "expanded",
    frame: Frame = "local", chunk: int | None = None, light_tile: int = F32_LIGHT_TILE,
    bake_out: NDArray[np.float32] | None = None, near_out: NDArray[np.bool_] | None = None,
    total_out: FloatArray | None = None,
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
    total_out  : (V, 3) float64, filled with the total before the final saturate.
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
                bake_pos, hw_pos = cl.bake_pos, to_local_points(cl.hw_pos, origin, rot)
            else:
                pts, nrm = np.take(fr.pos, rows, axis=1), np.ascontiguousarray(scene.normals[rows].T)
                lu = np.take(fr.un, rows, axis=1)
                bake_pos, hw_pos = lights.position[sp], cl.hw_pos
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
                                      (hw_pos - centre).astype(f32), cl.hw_reach, cl.hw_int, cl.hw_col, m)
            if cl.bdir_int.size or cl.hdir_int.size:
                e64, h64 = np.zeros((3, rows.size)), np.zeros((3, rows.size))
                _bake_directional_add(e64, np.take(fr.ln, rows, axis=1), cl)
                _hardware_directional_add(h64, np.take(fr.un, rows, axis=1), fr.zero[rows], cl, m)
                e_cell += e64.T.astype(f32)
                h_cell += h64.T.astype(f32)
            if bake_out is not None:
                bake_out[rows] = e_cell
            if near_out is not None:
                near_out[rows] = near_cell
            total, out[rows] = _finish(e_cell.T, h_cell.T, ambient, options.quantize)
            if total_out is not None:
                total_out[rows] = total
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


def float32_checked_color(scene: SceneArrays, options: Options = DEFAULT_OPTIONS,
                          total_out: FloatArray | None = None) -> FloatArray:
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
    from . import exact

    n = scene.n_vertices
    if len(scene.lights) and float(np.abs(scene.lights.intensity).max()) > F32_INTENSITY_LIMIT:
        result = exact(scene, options)
        if total_out is not None:
            total_out[...] = result.total[0]
        return np.array(result.color[0])
    bake = np.empty((n, 3), np.float32)
    near = np.zeros(n, bool)
    color = float32_color(scene, options, bake_out=bake, near_out=near, total_out=total_out)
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
        again = exact(vertex_subset(scene, rows), options)
        color[rows] = again.color[0]
        if total_out is not None:
            total_out[rows] = again.total[0]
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
    """§2 term by term in float32 (``physics``) for lights the fast form does not cover
    (I < 0, c < 0). p, n: (v, 3); lpos (L, 3); adds into e (v, 3), light after light."""
    f = np.float32
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        n_dot_d, d2, d = ph.point_geometry(*(p[None, :, k] for k in range(3)), *(n[None, :, k] for k in range(3)),
                                           *(lpos[:, k:k + 1].astype(f) for k in range(3)))
        s, gate = ph.bake_point_scale(n_dot_d, d2, d, reach.astype(f)[:, None], inten.astype(f)[:, None], True)
        for k in range(3):
            t = ph.bake_point_channel(s, gate, col[:, k].astype(f)[:, None]).astype(f)
            for row in t:
                e[:, k] += row


def _float32_hardware(h, p, u, lpos, reach, inten, col, m) -> None:
    """Hardware slots in float32 (``physics.hardware_point_scale``), times m. p, u: (v, 3)
    (u: N̂, 0 for a zero normal, so it adds 0); adds into h (v, 3)."""
    f = np.float32
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        n_dot_d, _, d = ph.point_geometry(*(p[:, k:k + 1] for k in range(3)), *(u[:, k:k + 1] for k in range(3)),
                                          *(lpos[None, :, k] for k in range(3)))
        scale = ph.hardware_point_scale(n_dot_d, d, reach.astype(f)[None, :], inten.astype(f)[None, :], f(0.0), True)
    h += (scale @ (col * m).astype(f)).astype(f)
