"""``aclight stability``: where each evaluation method breaks.

    from aclight.stability import stability_map
    smap = stability_map()                 # every method (and ``auto``) × every condition
    smap.cell("float32", "d→0").steps      # worst error there, in 8-bit steps
    # aclight.report.stability_table(smap): the map as a rich Table

Each entry of :data:`CONDITIONS` builds a small scene that puts one edge of the lighting
model (§2-§4) under strain, together with the colours to compare against. For every
(method, condition) the map holds the worst per-vertex, per-channel error
|method − reference|·255 in 8-bit steps over the vertices finite in both, or a status:
``non-finite`` (the method gave NaN/inf where the reference is finite, or the other way
round: the count of such vertices is kept) or ``refused`` (an ``AclightError`` was raised,
the message is kept). Nothing is timed: the map is deterministic.

References. For the five point edges (``d→0``, ``d=R±1ulp``, ``d²=1±ε``, ``N·L̂=−0.5``,
``grazing+zero normals``) it is *exact* arithmetic that is examined, so the reference is
:func:`decimal_reference`: §2-§4 for point lights, vertex by vertex in ``decimal`` at 50
digits from the float64 inputs taken exactly (R = 1.3·F with the real 13/10), and the
``exact`` row shows exact's own error. There every cell also records the error against
``exact`` (``steps_vs_exact``). For the other conditions the reference is ``exact``.

The map's default options leave the bake unquantised (``MAP_OPTIONS``): with the byte,
trunc(255·E) turns any rounding difference at a byte boundary into a whole step and
hides the size of the error; pass ``options=Options()`` to see retail's stored bytes.

Geometry. The five point edges are isolated probe vertices (no triangles): every
vertex is lit on its own, so ``wall-centre`` falls back to its per-vertex exact colour
there (its own failure is a property of walls, condition ``light near a large wall``).
``d=R±1ulp``, ``d²=1±ε`` and ``N·L̂=−0.5`` use the identity placement with lights at x = 0
and vertices on the x axis through them, so D = L − P, d = |D| and N·D are exact in
float64 (√(x²) = |x| in IEEE arithmetic) and the probed distances hold to the ulp;
``d→0`` and ``grazing+zero normals`` turn and move their cells as captured cells are.
The other conditions are rooms and walls with triangles, turned and moved.

What to conclude (measured by ``stability_map()`` with ``MAP_OPTIONS``;
``tests/test_stability.py`` pins every cell, with the reason):

- ``exact`` and ``culled`` are safe everywhere. Against the 50-digit reference exact is
  within 5e-12 steps at every point edge (d = 0, the strict gates d < R and w > 0, the
  d² = 1 switch, zero and grazing normals; the largest is at d = 1e-9 m under a turned
  placement, where the float64 transform's rounding of ~1e-15 m tilts D̂), and 4e-13 at
  1e5 m. ``culled`` equals ``exact`` bit for bit. A non-finite vertex gives a NaN row, as
  in retail; a non-finite light is refused before any method runs (``LightArrays``).
- ``float32`` holds to ~2e-4 steps (unquantised; one step when quantised) in ordinary
  geometry, and as well at 1e5 m as at the origin (it works in cell-local, chunk-centred
  coordinates: the same error in every placement). It breaks at three edges:
  a vertex *exactly* on a light (d = 0), which retail leaves unlit (w = 0) and float32
  lights as a glowing vertex (d is floored at 1e-15 m, N·D = 0, so 3w/d = 1 and
  s = I/3: +c·min(I/3, 1), 204 steps for a §9 torch over 0.2 ambient); a vertex within
  half a float32 ulp inside a hardware light's range 1.5·F, where D3D's strict gate
  d < Range is a jump of c·I·cosθ/Range (38.25 steps for the viewer light) and float32
  rounds d onto the edge; and, at I ~ 1e6, the thin shell near the bake's range where
  s = a·(1 − d/R)·I is below 1: float32's absolute rounding of I/3 − d·I/(3R) is
  ~0.03 there, about one step (measured 1.18). The bake's own gates are harmless: s → 0
  continuously as d → R and as w → 0.
- ``float32-checked`` repairs all three: vertices within 0.1·√I m of a static light (a
  torch: 1 m; closer, float32's distance error times I/d moves the back-face band by
  steps), within 1 cm of a hardware light or a share of 1e-4 of its R² are recomputed in
  float64, and a scene with a light brighter than 1000 goes to ``exact`` whole; what is
  left is float32's rounding of continuous terms (≤ 2e-4 steps here, bound 0.1).
- ``select8`` equals ``exact`` whenever acdream's selection sphere holds at most 8 lights,
  and is wrong without bound past 8: a corridor of 20 torches keeps the 8 nearest its
  middle and its ends go dark (204 steps).
- ``wall-centre`` is wrong on any wall whose light varies (122-204 steps in every room
  here): a torch 0.1 m from a 20 m × 5 m wall of 4 vertices lights the whole wall where
  retail, whose vertices are 10 m away, shows ambient only (204 steps). A wall with no
  usable normal (every triangle touches a non-finite one) leaves its finite vertices
  their own exact colours. Use it for nothing but previews.
- ``auto`` takes ``exact`` for every scene of at most ``aclight.auto.SMALL_SCENE_PAIRS``
  light-vertex pairs (every condition but the corridor), never ``select8`` past 8 lights
  and never plain ``float32`` (it has no bound a cheap check can give); in the corridor it
  takes what its cost model ranks first among ``exact``, ``culled`` and
  ``float32-checked``, each within half a step.

Section numbers (§n) refer to ``docs/lighting-models.md``. Pure: no printing.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from decimal import ROUND_FLOOR, Decimal, localcontext
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from aclight.auto import auto_color
from aclight.engines.base import (
    LIGHT_DIRECTIONAL,
    LIGHT_POINT,
    MAX_LIGHTS,
    Environment,
    LightArrays,
    Options,
    quaternion_matrix,
)
from aclight.errors import AclightError, ChoiceError
from aclight.methods import METHODS
from aclight.scenegen import AMBIENT, CREAM, ORANGE, WHITE, SceneArrays, box_cell, z_quaternion
from aclight.schemas import Model

FloatArray = NDArray[np.float64]

DECIMAL_DIGITS = 50
"""Precision of the independent reference (decimal digits)."""

MAP_OPTIONS = Options(quantize=False)
"""The map's default options: retail's model with the bake unquantised (see the module
docstring); ambient rounded to a byte and m = 1 as by default."""

AUTO = "auto"
"""The extra row: ``aclight.auto.auto_color``."""

Status = Literal["ok", "non-finite", "refused"]
ReferenceName = Literal["decimal", "exact", "engine"]


class StabilityError(AclightError, ValueError):
    """A scene the decimal reference does not model (a directional light)."""


# ----------------------------------------------------------------------------- decimal reference


def _dec(x: float) -> Decimal:
    return Decimal(float(x))


def _trunc(x: Decimal) -> Decimal:
    return x.to_integral_value(rounding=ROUND_FLOOR) if x >= 0 else -((-x).to_integral_value(rounding=ROUND_FLOOR))


def _clamp01(x: Decimal) -> Decimal:
    return min(max(x, Decimal(0)), Decimal(1))


def _matrix(q: Sequence[float]) -> list[list[Decimal]]:
    """The rotation of the quaternion (w, x, y, z), normalised first, in Decimal (the same
    matrix as ``engines.base.quaternion_matrix``)."""
    w, x, y, z = (_dec(v) for v in q)
    n = (w * w + x * x + y * y + z * z).sqrt()
    if n == 0:
        raise StabilityError(f"quaternion {tuple(q)} has no rotation")
    w, x, y, z = w / n, x / n, y / n, z / n
    one, two = Decimal(1), Decimal(2)
    return [
        [one - two * (y * y + z * z), two * (x * y - w * z), two * (x * z + w * y)],
        [two * (x * y + w * z), one - two * (x * x + z * z), two * (y * z - w * x)],
        [two * (x * z - w * y), two * (y * z + w * x), one - two * (x * x + y * y)],
    ]


def _to_local(r: list[list[Decimal]], v: Sequence[Decimal]) -> list[Decimal]:
    """Rᵀ v."""
    return [r[0][j] * v[0] + r[1][j] * v[1] + r[2][j] * v[2] for j in range(3)]


def _dot(a: Sequence[Decimal], b: Sequence[Decimal]) -> Decimal:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _as_dec(x: float | Decimal) -> Decimal:
    return x if isinstance(x, Decimal) else _dec(x)


def _decs(values: Sequence[float | Decimal]) -> list[Decimal]:
    return [_as_dec(v) for v in values]


def bake_point_decimal(
    position: Sequence[float | Decimal], normal: Sequence[float | Decimal], light: Sequence[float | Decimal],
    color: Sequence[float | Decimal], intensity: float | Decimal, falloff: float | Decimal,
) -> tuple[Decimal, Decimal, Decimal]:
    """§2's ``calc_point_light`` for one vertex and one light, in the caller's decimal
    context (all in one frame: the cell's). Floats are taken exactly (``Decimal(float)``),
    R = 1.3·F with the real 13/10:

        D = L − P, d = |D|; only if d < R and w = (0.5·d + N·D)/1.5 > 0:
        a = w/d (d² ≤ 1) or w/(d²·d); s = a·(1 − d/R)·I; term_k = min(s·c_k, c_k)
    """
    p, n, lpos, c = (_decs(v) for v in (position, normal, light, color))
    i, f = _as_dec(intensity), _as_dec(falloff)
    zero = Decimal(0)
    big_r = Decimal(13) / Decimal(10) * f
    dv = [lpos[k] - p[k] for k in range(3)]
    d2 = _dot(dv, dv)
    d = d2.sqrt()
    if not d < big_r:
        return zero, zero, zero
    w = (d / 2 + _dot(n, dv)) / Decimal("1.5")
    if not w > 0:
        return zero, zero, zero
    a = w / d if d2 <= 1 else w / (d2 * d)
    s = a * (1 - d / big_r) * i
    return tuple(min(s * ck, ck) for ck in c)  # type: ignore[return-value]


def hardware_point_decimal(
    position: Sequence[float | Decimal], normal: Sequence[float | Decimal], light: Sequence[float | Decimal],
    color: Sequence[float | Decimal], intensity: float | Decimal, falloff: float | Decimal,
) -> tuple[Decimal, Decimal, Decimal]:
    """§3's D3D9 point light for one vertex (landblock space), in Decimal:
    c·I·max(0, N̂·D̂)/d when d < 1.5·F; 0 at d = 0 or for a zero normal (§3 model choice)."""
    p, n, lpos, c = (_decs(v) for v in (position, normal, light, color))
    i, f = _as_dec(intensity), _as_dec(falloff)
    zero = Decimal(0)
    dv = [lpos[k] - p[k] for k in range(3)]
    d = _dot(dv, dv).sqrt()
    length = _dot(n, n).sqrt()
    if d == 0 or length == 0 or not d < Decimal("1.5") * f:
        return zero, zero, zero
    cosine = _dot(n, dv) / (length * d)
    if cosine <= 0:
        return zero, zero, zero
    scale = i * cosine / d
    return tuple(ck * scale for ck in c)  # type: ignore[return-value]


def decimal_reference(scene: SceneArrays, options: Options = MAP_OPTIONS) -> FloatArray:
    """Retail's on-screen colour (§2-§4) vertex by vertex in ``decimal`` at
    ``DECIMAL_DIGITS`` digits, for scenes of point lights (and static spots, which add
    nothing); the result is rounded to float64 once, at the end. Independent of
    ``aclight.methods``: no numpy arithmetic, the cell transform redone in Decimal.

        E = clamp(Σ_static bake_point(Rᵀ(P − o), Rᵀ N, Rᵀ(L − o)), 0, 1), trunc(255·E)/255
            when quantising
        C = saturate(E + m·A + m·Σ_{first 8 dynamic} hardware_point(P, N, L))

    A non-finite vertex gives a NaN row (as retail). A directional light raises
    :class:`StabilityError` (not modelled here). Slow (pure Python): small scenes only."""
    lights = scene.lights
    types = lights.type
    if (types == LIGHT_DIRECTIONAL).any():
        raise StabilityError("decimal_reference models point lights only; the scene has a directional light")
    static = [k for k in range(len(lights)) if not lights.is_dynamic[k] and types[k] == LIGHT_POINT]
    slots = [int(k) for k in np.flatnonzero(lights.is_dynamic)[:MAX_LIGHTS] if types[k] == LIGHT_POINT]
    out = np.full((scene.n_vertices, 3), np.nan)
    with localcontext() as ctx:
        ctx.prec = DECIMAL_DIGITS
        m = _dec(options.diffuse_val)
        amb = [_dec(a) for a in scene.env.ambient]
        if options.ambient_byte in (None, True):
            amb = [_trunc(255 * a + Decimal("0.5")) / 255 for a in amb]
        lpos = [[_dec(v) for v in lights.position[k]] for k in range(len(lights))]
        lcol = [[_dec(v) for v in lights.color[k]] for k in range(len(lights))]
        for c in range(scene.n_cells):
            rot = _matrix(scene.rotations[c])
            origin = [_dec(v) for v in scene.origins[c]]
            local_lights = {k: _to_local(rot, [lpos[k][j] - origin[j] for j in range(3)]) for k in static}
            for v in range(int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])):
                pos, nrm = scene.positions[v], scene.normals[v]
                if not (np.isfinite(pos).all() and np.isfinite(nrm).all()):
                    continue
                pd, nd = [_dec(x) for x in pos], [_dec(x) for x in nrm]
                lp = _to_local(rot, [pd[j] - origin[j] for j in range(3)])
                ln = _to_local(rot, nd)
                e = [Decimal(0)] * 3
                for k in static:
                    t = bake_point_decimal(lp, ln, local_lights[k], lcol[k], _dec(lights.intensity[k]),
                                           _dec(lights.falloff[k]))
                    e = [e[j] + t[j] for j in range(3)]
                e = [_clamp01(x) for x in e]
                if options.quantize:
                    e = [_trunc(255 * x) / 255 for x in e]
                h = [Decimal(0)] * 3
                for k in slots:
                    t = hardware_point_decimal(pd, nd, lpos[k], lcol[k], _dec(lights.intensity[k]),
                                               _dec(lights.falloff[k]))
                    h = [h[j] + t[j] for j in range(3)]
                out[v] = [float(_clamp01(e[j] + m * amb[j] + m * h[j])) for j in range(3)]
    return out


# ----------------------------------------------------------------------------- scenes


@dataclass(frozen=True)
class _Cell:
    """One cell of a condition's scene: landblock positions and normals (as a capture
    holds them), triangles (cell-local indices) and the placement."""

    positions: FloatArray
    normals: FloatArray
    triangles: NDArray[np.int64]
    quaternion: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _scene(name: str, description: str, cells: Sequence[_Cell], lights: LightArrays,
           env: Environment | None = None) -> SceneArrays:
    counts = [c.positions.shape[0] for c in cells]
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    tris = [np.asarray(c.triangles, dtype=np.int64).reshape(-1, 3) + s for c, s in zip(cells, start[:-1])]
    return SceneArrays(
        name=name, description=description,
        positions=np.concatenate([c.positions for c in cells]).reshape(-1, 3),
        normals=np.concatenate([c.normals for c in cells]).reshape(-1, 3),
        cell_of_vertex=np.repeat(np.arange(len(cells)), counts),
        cell_ids=(0xA9B4 << 16) + 0x100 + np.arange(len(cells), dtype=np.int64),
        origins=np.array([c.origin for c in cells], dtype=np.float64).reshape(-1, 3),
        rotations=np.array([c.quaternion for c in cells], dtype=np.float64).reshape(-1, 4),
        vertex_start=start,
        triangles=np.concatenate(tris) if tris else np.zeros((0, 3), np.int64),
        cell_of_triangle=np.repeat(np.arange(len(cells)), [t.shape[0] for t in tris]),
        lights=lights, env=env if env is not None else Environment(ambient=np.array(AMBIENT)),
    )


def _probe(points: Sequence[Sequence[float]], normals: Sequence[Sequence[float]],
           quaternion=(1.0, 0.0, 0.0, 0.0), origin=(0.0, 0.0, 0.0)) -> _Cell:
    return _Cell(np.asarray(points, dtype=np.float64).reshape(-1, 3),
                 np.asarray(normals, dtype=np.float64).reshape(-1, 3),
                 np.zeros((0, 3), np.int64), tuple(quaternion), tuple(origin))


def _place_points(points, quaternion, origin) -> FloatArray:
    """Cell-local points (n, 3) in the landblock: R·p + origin."""
    return np.asarray(points, dtype=np.float64).reshape(-1, 3) @ quaternion_matrix(*quaternion).T + np.asarray(
        origin, dtype=np.float64)


def _place_vectors(vectors, quaternion) -> FloatArray:
    return np.asarray(vectors, dtype=np.float64).reshape(-1, 3) @ quaternion_matrix(*quaternion).T


def _placed(mesh: tuple[FloatArray, FloatArray, NDArray[np.int64]], quaternion, origin) -> _Cell:
    """A cell-local mesh (positions, normals, triangles) placed in the landblock."""
    p, n, t = mesh
    return _Cell(_place_points(p, quaternion, origin), _place_vectors(n, quaternion), t, tuple(quaternion),
                 tuple(origin))


def _lights(rows: Sequence[tuple[Sequence[float], Sequence[float], float, float, bool]]) -> LightArrays:
    """(position, colour, intensity, falloff, dynamic) rows, capture order."""
    return LightArrays.of(
        np.array([r[0] for r in rows], dtype=np.float64).reshape(-1, 3),
        np.array([r[1] for r in rows], dtype=np.float64).reshape(-1, 3),
        np.array([r[2] for r in rows], dtype=np.float64), np.array([r[3] for r in rows], dtype=np.float64),
        is_dynamic=np.array([r[4] for r in rows], dtype=bool),
    )


TORCH = (ORANGE, 100.0, 4.0)
"""§9's wall torch: orange, I = 100, F = 4 (R = 5.2 m). It saturates (s ≥ 1) within ~4 m."""
DIM = (CREAM, 0.5, 4.0)
"""A dim cream light, I = 0.5, F = 4: s = 0.5·(w/d)·(1 − d/R) < 1, so its terms are not
capped and the probes see the formula itself, not min(s·c, c) = c."""
VIEWER = (WHITE, 2.25, 10.0)
"""§9's viewer light (dynamic: hardware range 15 m)."""

AXES = ((1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, -1.0))

D_TINY = (1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3)
"""``d→0``: the probed distances (m), each along the six axis directions, plus d = 0."""


def _near_light(light: Sequence[float], quaternion, origin) -> _Cell:
    """Vertices at L + d·u (u: ±x, ±y, ±z; d in ``D_TINY``) facing the light (N = −u), and
    one vertex exactly on the light (N = +z). Symmetric about L, so a float32 chunk of
    them is centred on the light."""
    lp = np.asarray(light, dtype=np.float64)
    pts, nrm = [lp.copy()], [(0.0, 0.0, 1.0)]
    for d in D_TINY:
        for u in AXES:
            pts.append(lp + d * np.asarray(u))
            nrm.append(tuple(-x for x in u))
    return _probe(pts, nrm, quaternion, origin)


def _build_d_zero() -> SceneArrays:
    l0, l1 = (12.25, 7.5, 2.0), (42.25, 7.5, 2.0)
    cells = [_near_light(l0, z_quaternion(0.7), (10.0, 5.0, 0.0)),
             _near_light(l1, z_quaternion(-1.1), (40.0, 5.0, 0.0))]
    lights = _lights([(l0, *TORCH, False), (l1, *DIM, False)])
    return _scene("d→0", "vertices 0 and 1e-9..1e-3 m from a §9 torch and from a dim light", cells, lights)


def _axis_cell(y: float, z: float, distances: Sequence[float], normals: Sequence[Sequence[float]] | None = None,
               both_sides: bool = True) -> _Cell:
    """Vertices at (∓d, y, z) for a light at (0, y, z), facing it (N = ±x) unless
    ``normals`` gives one normal a distance (for the −x side; mirrored for +x): D = (±d, 0, 0)
    exactly, identity placement."""
    pts, nrm = [], []
    for i, d in enumerate(distances):
        n = (1.0, 0.0, 0.0) if normals is None else tuple(normals[i])
        pts.append((-d, y, z))
        nrm.append(n)
        if both_sides:
            pts.append((d, y, z))
            nrm.append((-n[0], n[1], n[2]))
    return _probe(pts, nrm)


def _ulps(x: float, k: int) -> list[float]:
    """x − k ulp .. x + k ulp (float64)."""
    below, above, out = x, x, [x]
    for _ in range(k):
        below, above = float(np.nextafter(below, -np.inf)), float(np.nextafter(above, np.inf))
        out = [below, *out, above]
    return out


def _build_range_edge() -> SceneArrays:
    specs = [(*TORCH, False), (CREAM, 100.0, 3.0, False), (ORANGE, 100.0, 5.0, False), (*DIM, False),
             (*VIEWER, True)]
    cells, rows = [], []
    for k, (col, inten, fall, dyn) in enumerate(specs):
        y = 40.0 * k
        reach = (1.5 if dyn else 1.3) * fall  # the methods' float64 R (1.3·F rounded)
        cells.append(_axis_cell(y, 2.0, _ulps(reach, 1)))
        rows.append(((0.0, y, 2.0), col, inten, fall, dyn))
    return _scene("d=R±1ulp", "vertices at d = R − 1 ulp, R, R + 1 ulp (float64) from bake lights of "
                  "F = 4, 3, 5 and the viewer light (hardware range 15 m)", cells, _lights(rows))


D_SWITCH = (*_ulps(1.0, 3), 1.0 - 1e-7, 1.0 + 1e-7)
"""``d²=1±ε``: 1 ± 1..3 ulp, 1, and 1 ± 1e-7 m."""


def _build_switch() -> SceneArrays:
    cells = [_axis_cell(0.0, 2.0, D_SWITCH), _axis_cell(20.0, 2.0, D_SWITCH)]
    lights = _lights([((0.0, 0.0, 2.0), *TORCH, False), ((0.0, 20.0, 2.0), *DIM, False)])
    return _scene("d²=1±ε", "vertices at d = 1 ± a few ulp and 1 ± 1e-7 m: the switch of the distance term",
                  cells, lights)


WRAP_NX = (*_ulps(-0.5, 2), -0.5 - 1e-7, -0.5 + 1e-7, -0.5 - 1e-3, -0.5 + 1e-3)
"""``N·L̂=−0.5``: the normal's component along D̂ (N·D = nx·d, |N| = 1)."""
WRAP_D = (0.5, 2.0)
"""Powers of two, so nx·d and 0.5·d + nx·d are exact: w = 0 exactly at nx = −0.5."""


def _build_wrap() -> SceneArrays:
    cells, rows = [], []
    for k, (col, inten, fall) in enumerate((TORCH, DIM)):
        y = 20.0 * k
        dist = [d for d in WRAP_D for _ in WRAP_NX]
        normals = [(nx, math.sqrt(1.0 - nx * nx), 0.0) for _ in WRAP_D for nx in WRAP_NX]
        # N·D = nx·d for D = (d, 0, 0): the vertex at (−d, y, z) with N = (nx, ny, 0)
        cells.append(_axis_cell(y, 2.0, dist, normals, both_sides=False))
        rows.append(((0.0, y, 2.0), col, inten, fall, False))
    return _scene("N·L̂=−0.5", "normals at N·D = −0.5·d exactly and a few ulp / 1e-7 / 1e-3 either side "
                  "(the wrap's back-face edge w = 0)", cells, _lights(rows))


GRAZING_D = (0.25, 0.5, 1.0, 2.0, 4.0)


def _build_grazing() -> SceneArrays:
    def cell(light, quaternion, origin) -> _Cell:
        lp = np.asarray(light)
        pts, nrm = [], []
        for d in GRAZING_D:
            for u, perpendicular in (((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
                                     ((0.0, 0.0, -1.0), (1.0, 0.0, 0.0))):
                for n in (perpendicular, (0.0, 0.0, 0.0)):
                    pts.append(lp + d * np.asarray(u))
                    nrm.append(n)
        return _probe(pts, nrm, quaternion, origin)

    l0, l1 = (15.5, 9.25, 2.5), (45.5, 9.25, 2.5)
    cells = [cell(l0, z_quaternion(0.4), (10.0, 5.0, 0.0)), cell(l1, z_quaternion(2.9), (40.0, 5.0, 0.0))]
    lights = _lights([(l0, *TORCH, False), (l1, *DIM, False), (l0, *VIEWER, True)])
    return _scene("grazing+zero normals", "normals perpendicular to D and zero normals at 0.25..4 m from a torch "
                  "(with the viewer light on it) and from a dim light", cells, lights)


INTENSITIES = (0.0, 1e-6, 1.0, 100.0, 1e4, 1e6)
ROOM = (3.0, 3.0, 3.0)
"""``intensity 0..1e6``: a 3 m cube room, 0.5 m grid, torch 0.3 m from the wall x = 0."""
SHELL = tuple(1.0 - k * 1e-5 for k in range(1, 7))
"""Probe fractions of R: vertices at d = R·(1 − k·1e-5), facing the light, where the bake's
s = (1/d²)(1 − d/R)·I is near 1 for I = 1e6 (the thin shell where it is not capped)."""


def _build_intensity() -> SceneArrays:
    mesh = box_cell(ROOM, 0.5)
    cells, rows = [], []
    reach = 1.3 * TORCH[2]
    for k, inten in enumerate(INTENSITIES):
        q, origin = z_quaternion(0.3 + 0.5 * k), (100.0 + 30.0 * k, 50.0, 0.0)
        room = _placed(mesh, q, origin)
        torch = _place_points([0.3, 1.5, 1.5], q, origin)[0]
        # shell probes along the room's −x axis from the torch (outside the room; they
        # face the light): only the bake's range and the cap matter there
        axis = _place_vectors([1.0, 0.0, 0.0], q)[0]
        probes = torch[None, :] - np.array([f * reach for f in SHELL])[:, None] * axis[None, :]
        cells.append(_Cell(np.concatenate([room.positions, probes]),
                           np.concatenate([room.normals, np.broadcast_to(axis, probes.shape)]),
                           room.triangles, q, origin))
        rows.append((tuple(torch), ORANGE, inten, TORCH[2], False))
    return _scene("intensity 0..1e6", f"a 3 m room with a torch 0.3 m from a wall, I in {INTENSITIES}, plus probes "
                  "at d = R·(1 − k·1e-5)", cells, _lights(rows))


CORRIDOR = (40.0, 4.0, 4.0)
CORRIDOR_SPACING = 0.25
CORRIDOR_TORCHES = 20


def corridor_torches() -> FloatArray:
    """``>8 lights``: 20 torches along a 40 m corridor, every 2 m (x = 1, 3, ..., 39),
    alternately 0.3 m from the walls y = 0 and y = 4, 2 m up (cell-local, m)."""
    x = 1.0 + 2.0 * np.arange(CORRIDOR_TORCHES)
    y = np.where(np.arange(CORRIDOR_TORCHES) % 2 == 0, 0.3, CORRIDOR[1] - 0.3)
    return np.column_stack([x, y, np.full(CORRIDOR_TORCHES, 2.0)])


def _build_many() -> SceneArrays:
    q, origin = z_quaternion(0.25), (2000.0, 3000.0, 10.0)
    room = _placed(box_cell(CORRIDOR, CORRIDOR_SPACING), q, origin)
    torches = _place_points(corridor_torches(), q, origin)
    lights = _lights([(t, ORANGE if k % 2 == 0 else CREAM, 100.0, 4.0, False) for k, t in enumerate(torches)])
    return _scene(">8 lights", "a 40 m × 4 m × 4 m corridor reached by 20 torches, 2 m apart", [room], lights)


def _build_big_wall() -> SceneArrays:
    q, origin = z_quaternion(1.2), (1000.0, 2000.0, 10.0)
    # the wall y = 0 of the cell, 20 m × 5 m, 4 corners, facing +y; torch 0.1 m in front of its middle
    local = np.array([[0.0, 0.0, 0.0], [20.0, 0.0, 0.0], [20.0, 0.0, 5.0], [0.0, 0.0, 5.0]])
    mesh = (local, np.tile([0.0, 1.0, 0.0], (4, 1)), np.array([[0, 1, 2], [0, 2, 3]]))
    wall = _placed(mesh, q, origin)
    torch = _place_points([10.0, 0.1, 2.5], q, origin)[0]
    return _scene("light near a large wall", "a torch 0.1 m from the middle of a 20 m × 5 m wall of 4 vertices",
                  [wall], _lights([(torch, *TORCH, False)]))


FAR_ORIGINS = ((12.0, 30.0, 0.0), (1.2e4, 2.3e4, 20.0), (3.4e4, 4.1e4, -30.0), (1.0e5, 0.9e5, 50.0))
"""``far from origin``: the same room placed near the origin (a control) and at
landblock coordinates 1e4..1e5 m."""
FAR_ROOM = (8.0, 8.0, 4.0)
FAR_TORCHES = ((0.3, 2.0, 2.0), (7.7, 5.5, 2.5), (3.0, 0.4, 1.8), (6.0, 7.6, 2.2))


def _build_far() -> SceneArrays:
    mesh = box_cell(FAR_ROOM, 0.5)
    q = z_quaternion(0.6)
    cells, rows = [], []
    for origin in FAR_ORIGINS:
        cells.append(_placed(mesh, q, origin))
        for k, t in enumerate(_place_points(FAR_TORCHES, q, origin)):
            rows.append((tuple(t), ORANGE if k % 2 == 0 else CREAM, 100.0, 4.0, False))
    for origin in FAR_ORIGINS:  # the viewer light, 2 m up in the middle of each room
        rows.append((tuple(_place_points([4.0, 4.0, 2.0], q, origin)[0]), *VIEWER, True))
    return _scene("far from origin (float32)", "an 8 m room with 4 torches and the viewer light, at the "
                  f"origins {FAR_ORIGINS} m", cells, _lights(rows))


def _nan_wall() -> tuple[_Cell, tuple[float, float, float]]:
    """A 2 m × 2 m wall, 3 × 3 vertices, two triangles a square, torch 0.5 m in front."""
    g = np.linspace(0.0, 2.0, 3)
    local = np.array([[x, 0.0, z] for x in g for z in g])
    tri = []
    for i in range(2):
        for j in range(2):
            a = 3 * i + j
            tri += [[a, a + 3, a + 4], [a, a + 4, a + 1]]
    q, origin = z_quaternion(0.9), (500.0, 600.0, 0.0)
    cell = _placed((local, np.tile([0.0, 1.0, 0.0], (9, 1)), np.array(tri)), q, origin)
    torch = _place_points([1.0, 0.5, 1.0], q, origin)[0]
    return cell, tuple(torch)


NAN_VERTEX, INF_NORMAL = 4, 2
"""``NaN/inf vertex``: the wall's middle vertex has a NaN position, a corner an infinite normal."""


def _build_nan_vertex() -> SceneArrays:
    cell, torch = _nan_wall()
    pos, nrm = cell.positions.copy(), cell.normals.copy()
    pos[NAN_VERTEX] = (np.nan, pos[NAN_VERTEX, 1], pos[NAN_VERTEX, 2])
    nrm[INF_NORMAL] = (np.inf, 0.0, 0.0)
    bad = _Cell(pos, nrm, cell.triangles, cell.quaternion, cell.origin)
    return _scene("NaN/inf vertex", "a 3 × 3 wall with a NaN vertex position and an infinite normal", [bad],
                  _lights([(torch, *TORCH, False)]))


def _build_nan_light() -> SceneArrays:
    cell, torch = _nan_wall()
    lights = _lights([(torch, *TORCH, False), (torch, CREAM, float("nan"), 4.0, False)])  # refused here
    return _scene("NaN light", "a 3 × 3 wall lit by a torch and a light of NaN intensity", [cell], lights)


def _nan_light_vertices() -> int:
    return _nan_wall()[0].positions.shape[0]


# ----------------------------------------------------------------------------- registry


@dataclass(frozen=True)
class Case:
    """A condition, built: the scene and the colours to compare with, or why it could not
    be built (``refused``: an input the library refuses before any method runs).

    reference_name : "decimal" (``decimal_reference``) or "exact" (the ``exact`` method).
    vertices       : the scene's vertex count (also when refused).
    """

    condition: str
    scene: SceneArrays | None
    reference: FloatArray | None
    reference_name: ReferenceName
    vertices: int
    refused: str | None = None


@dataclass(frozen=True)
class Condition:
    """One entry of :data:`CONDITIONS`.

    name      : the registry name (a column of the map).
    summary   : one line: what is put under strain.
    scene     : () -> SceneArrays, deterministic; may raise an ``AclightError`` (the
                condition's input is refused).
    reference : "decimal" (the point edges: exact arithmetic itself is examined) or "exact".
    vertices  : how many vertices the scene has (known even when it is refused).
    """

    name: str
    summary: str
    scene: Callable[[], SceneArrays]
    reference: ReferenceName
    vertices: Callable[[], int] | None = None

    def build(self, options: Options = MAP_OPTIONS) -> Case:
        """The scene and its reference colours under ``options``."""
        try:
            scene = self.scene()
        except AclightError as exc:
            n = self.vertices() if self.vertices is not None else 0
            return Case(self.name, None, None, self.reference, n, f"{type(exc).__name__}: {exc}")
        ref = decimal_reference(scene, options) if self.reference == "decimal" else METHODS["exact"](scene, options)
        return Case(self.name, scene, ref, self.reference, scene.n_vertices)


def _condition(name: str, summary: str, scene, reference: ReferenceName, vertices=None) -> tuple[str, Condition]:
    return name, Condition(name, summary, scene, reference, vertices)


CONDITIONS: dict[str, Condition] = dict([
    _condition("d→0", "vertices 1e-9..1e-3 m from a light, and exactly on it (§2.4: w = 0 at d = 0)",
               _build_d_zero, "decimal"),
    _condition("d=R±1ulp", "d = R − 1 ulp, R, R + 1 ulp: the strict range gates d < 1.3·F (bake) and d < 1.5·F "
               "(hardware)", _build_range_edge, "decimal"),
    _condition("d²=1±ε", "d = 1 ± a few ulp and ± 1e-7: the switch a = w/d ↔ w/(d²·d)", _build_switch, "decimal"),
    _condition("N·L̂=−0.5", "the wrap's edge w = 0 (N·D = −0.5·d) and either side", _build_wrap, "decimal"),
    _condition("grazing+zero normals", "N ⊥ D and N = 0: the bake glows (w = d/3), the hardware adds 0",
               _build_grazing, "decimal"),
    _condition("intensity 0..1e6", "one room lit at I = 0, 1e-6, 1, 100, 1e4, 1e6, and probes near the range",
               _build_intensity, "exact"),
    _condition(">8 lights", "a corridor reached by 20 torches (acdream's set holds 8)", _build_many, "exact"),
    _condition("light near a large wall", "a torch 0.1 m from a 20 m × 5 m wall of 4 vertices", _build_big_wall,
               "exact"),
    _condition("far from origin (float32)", "the same room at 0 and at 1e4..1e5 m landblock coordinates",
               _build_far, "exact"),
    _condition("NaN/inf vertex", "a vertex with a NaN position and one with an infinite normal: NaN rows",
               _build_nan_vertex, "exact"),
    _condition("NaN light", "a light of NaN intensity: refused by LightArrays before any method runs",
               _build_nan_light, "exact", _nan_light_vertices),
])
"""Every condition by name, in map order."""


# ----------------------------------------------------------------------------- the map


class StabilityCell(Model):
    """One (method, condition) of the map.

    status         : "ok"; "non-finite" (``nonfinite`` vertices are finite in one of
                     method and reference and not in the other); "refused" (an
                     ``AclightError`` was raised: ``message``).
    steps          : worst |method − reference|·255 over channels and the vertices finite
                     in both (8-bit steps); None when refused.
    worst_vertex   : the vertex row of ``steps`` (None when refused or no vertex compared).
    steps_vs_exact : the same against ``exact`` where the reference is the decimal one
                     (None otherwise).
    vertices       : the condition's vertex count.
    nonfinite      : vertices where finiteness disagrees.
    both_nonfinite : vertices non-finite in both (agreement: a NaN input gives a NaN row).
    """

    method: str
    condition: str
    status: Status
    steps: float | None
    worst_vertex: int | None
    steps_vs_exact: float | None
    vertices: int
    nonfinite: int
    both_nonfinite: int
    message: str | None


class StabilityMap(Model):
    """Every (method, condition) cell, rows in ``methods`` order and columns in
    ``conditions`` order. ``references`` names each condition's reference; ``quantize``
    records whether the bake was stored as bytes."""

    methods: tuple[str, ...]
    conditions: tuple[str, ...]
    references: dict[str, ReferenceName]
    quantize: bool
    cells: tuple[StabilityCell, ...] = Field(repr=False)

    def cell(self, method: str, condition: str) -> StabilityCell:
        for c in self.cells:
            if c.method == method and c.condition == condition:
                return c
        raise ChoiceError("stability cell", f"{method} × {condition}",
                          [f"{c.method} × {c.condition}" for c in self.cells])


def row_label(method: str, engine: str = "retail") -> str:
    """A row of the map: the method's name for retail, ``method@engine`` for another engine."""
    return method if engine == "retail" else f"{method}@{engine}"


def split_label(label: str) -> tuple[str, str]:
    """(method, engine) of a row label."""
    method, _, engine = label.partition("@")
    return method, engine or "retail"


def method_names(engines: Sequence[str] | None = None) -> list[str]:
    """The rows ``stability_map`` can take: for each engine (default: retail alone), every
    registered method that serves it, then ``auto`` (``row_label``)."""
    rows = []
    for engine in (["retail"] if engines is None else engines):
        rows += [row_label(m, engine) for m in [*METHODS, AUTO] if m == AUTO or METHODS[m].serves(engine)]
    return rows


def engine_reference(scene: SceneArrays, options: Options, engine: str) -> FloatArray:
    """The engine itself, cell by cell (its first light-set member's colour): the reference of
    every condition for an engine other than retail (the decimal reference is retail's §2-§4)."""
    from aclight.engines import get_engine

    out = np.full((scene.n_vertices, 3), np.nan)
    with np.errstate(all="ignore"):
        for c in range(scene.n_cells):
            s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
            if s < e:
                va, _ = scene.cell(c)
                out[s:e] = get_engine(engine)(va, scene.lights, scene.env, options).color
    return out


def _run(name: str, scene: SceneArrays, options: Options) -> FloatArray:
    method, engine = split_label(name)
    if method == AUTO:
        return np.asarray(auto_color(scene, options, engine), dtype=np.float64)
    return np.asarray(METHODS[method](scene, options, engine), dtype=np.float64)


def _compare(got: FloatArray, ref: FloatArray) -> tuple[float | None, int | None, int, int]:
    """(worst steps, its vertex, vertices whose finiteness disagrees, vertices non-finite
    in both)."""
    fg, fr = np.isfinite(got).all(axis=1), np.isfinite(ref).all(axis=1)
    both = fg & fr
    if not both.any():
        return None, None, int((fg != fr).sum()), int((~fg & ~fr).sum())
    err = np.where(both[:, None], np.abs(got - ref), 0.0).max(axis=1) * 255.0
    v = int(np.argmax(err))
    return float(err[v]), v, int((fg != fr).sum()), int((~fg & ~fr).sum())


def evaluate_cell(method: str, case: Case, options: Options = MAP_OPTIONS,
                  exact: FloatArray | None = None) -> StabilityCell:
    """One cell: run ``method`` on the case's scene and compare (see ``StabilityCell``).
    ``exact`` (the ``exact`` method's colours) is compared too when the reference is the
    decimal one."""
    base = dict(method=method, condition=case.condition, vertices=case.vertices)
    if case.refused is not None or case.scene is None or case.reference is None:
        return StabilityCell(**base, status="refused", steps=None, worst_vertex=None, steps_vs_exact=None,
                             nonfinite=0, both_nonfinite=0, message=case.refused)
    try:
        got = _run(method, case.scene, options)
    except AclightError as exc:
        return StabilityCell(**base, status="refused", steps=None, worst_vertex=None, steps_vs_exact=None,
                             nonfinite=0, both_nonfinite=0, message=f"{type(exc).__name__}: {exc}")
    steps, worst, nonfinite, both = _compare(got, case.reference)
    vs_exact = None
    if case.reference_name == "decimal" and exact is not None:
        vs_exact = _compare(got, exact)[0]
    return StabilityCell(**base, status="non-finite" if nonfinite else "ok", steps=steps, worst_vertex=worst,
                         steps_vs_exact=vs_exact, nonfinite=nonfinite, both_nonfinite=both, message=None)


def stability_map(methods: Sequence[str] | None = None, conditions: Sequence[str] | None = None,
                  options: Options = MAP_OPTIONS, engines: Sequence[str] | None = None) -> StabilityMap:
    """Every method in ``methods`` (default: all, and ``auto``) for every engine in
    ``engines`` that it serves (default: every engine; rows ``row_label``) against every
    condition in ``conditions`` (default: all of :data:`CONDITIONS`). An engine other than
    retail is compared with itself, run cell by cell (``engine_reference``). Unknown names
    raise ``ChoiceError``."""
    from aclight.engines import ENGINES, get_engine

    names = [*METHODS, AUTO]
    chosen = list(names if methods is None else methods)
    for m in chosen:
        if split_label(m)[0] not in names:
            raise ChoiceError("method", str(m), names)
    engine_list = list(ENGINES if engines is None else engines)
    for e in engine_list:
        get_engine(e)
    rows = []
    for m in chosen:
        if "@" in m:
            rows.append(m)
            continue
        rows += [row_label(m, e) for e in engine_list if m == AUTO or METHODS[m].serves(e)]
    order = [split_label(m)[0] for m in chosen]
    rows = sorted(dict.fromkeys(rows), key=lambda r: (engine_list.index(split_label(r)[1])
                                                      if split_label(r)[1] in engine_list else len(engine_list),
                                                      order.index(split_label(r)[0])))
    cols = list(CONDITIONS if conditions is None else conditions)
    for c in cols:
        if c not in CONDITIONS:
            raise ChoiceError("stability condition", str(c), list(CONDITIONS))
    cells = []
    for c in cols:
        case = CONDITIONS[c].build(options)
        exact = None
        if case.scene is not None and case.reference_name == "decimal":
            exact = METHODS["exact"](case.scene, options)
        cases = {"retail": case}
        for r in rows:
            engine = split_label(r)[1]
            if engine not in cases:
                ref = None if case.scene is None else engine_reference(case.scene, options, engine)
                cases[engine] = Case(case.condition, case.scene, ref, "engine", case.vertices, case.refused)
        for r in rows:
            engine = split_label(r)[1]
            cell = evaluate_cell(r, cases[engine], options, exact if engine == "retail" else None)
            cells.append(cell)
    by_key = {(x.method, x.condition): x for x in cells}
    return StabilityMap(methods=tuple(rows), conditions=tuple(cols),
                        references={c: CONDITIONS[c].reference for c in cols}, quantize=options.quantize,
                        cells=tuple(by_key[(m, c)] for m in rows for c in cols))


__all__ = [
    "AUTO",
    "CONDITIONS",
    "Case",
    "Condition",
    "DECIMAL_DIGITS",
    "MAP_OPTIONS",
    "StabilityCell",
    "StabilityError",
    "StabilityMap",
    "bake_point_decimal",
    "decimal_reference",
    "evaluate_cell",
    "engine_reference",
    "hardware_point_decimal",
    "method_names",
    "row_label",
    "split_label",
    "stability_map",
]
