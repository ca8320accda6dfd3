"""The light terms the engines share: the bake's point light (§2), the hardware point light
(§3), the sun (§5) and acdream's light selection (§5). Pure numpy, no project state.

Shapes: V vertices, L lights; a term array is (V, L, 3). Units: metres; colours per channel.
"""

from __future__ import annotations

import numpy as np

from .base import (
    BAKE_RANGE_PER_FALLOFF,
    HARDWARE_RANGE_PER_FALLOFF,
    LIGHT_DIRECTIONAL,
    LIGHT_POINT,
    LIGHT_SPOT,
    MAX_LIGHTS,
    BoolArray,
    FloatArray,
    IntArray,
    LightArrays,
)


def bake_point(
    positions: FloatArray,
    normals: FloatArray,
    light_positions: FloatArray,
    color: FloatArray,
    intensity: FloatArray,
    falloff: FloatArray,
    wrap: bool = True,
) -> FloatArray:
    """The retail bake's point light, `calc_point_light` (§2, steps 1-7); also acdream's
    static light (§5), which is the same term with N̂ for N (``wrap`` False: its OBJECT mode).

    With P the vertex (m), N its normal (used as given: the raw authored normal for
    retail, N̂ for acdream), L the light (m), c its colour, I its intensity, F its falloff (m):

        D = L − P,  d = |D|,  R = 1.3·F
        w = (0.5·d + N·D) / 1.5
        a = w / d          if d² ≤ 1
            w / (d²·d)     otherwise
        s = a · (1 − d/R) · I
        term_k = min(s·c_k, c_k)      only if d < R (strict) and w > 0 (strict), else 0

    At d = 0, w = 0 and the strict back-face gate drops the light (no NaN). A zero N gives
    w = d/3 > 0: the vertex glows. ``wrap`` False takes w = N·D instead of the wrap term
    (acdream's OBJECT mode, §5; bug D-3 on the EnvCell shell, §6); acdream's a = w/d for
    d ≤ 1 is the same gate as d² ≤ 1. Positions (V, 3), normals (V, 3), lights (L, ...).
    Returns (V, L, 3).
    """
    delta = light_positions[None, :, :] - positions[:, None, :]  # D, (V, L, 3)
    d2 = np.einsum("vlk,vlk->vl", delta, delta)
    d = np.sqrt(d2)
    reach = BAKE_RANGE_PER_FALLOFF * falloff  # R, (L,)
    n_dot_d = np.einsum("vk,vlk->vl", normals, delta)
    w = (0.5 * d + n_dot_d) / 1.5 if wrap else n_dot_d
    counts = (d < reach[None, :]) & (w > 0.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a = np.where(d2 <= 1.0, w / d, w / (d2 * d))
        s = a * (1.0 - d / reach[None, :]) * intensity[None, :]
        term = np.minimum(s[:, :, None] * color[None, :, :], color[None, :, :])
    return np.where(counts[:, :, None], term, 0.0)


def bake_directional(normals: FloatArray, heading: FloatArray, color: FloatArray, intensity: FloatArray) -> FloatArray:
    """A directional light in the static list (§2): c·I·(N·dir) when N·dir > 0, no cap and
    no range. dir is the light frame's heading in the same frame as N. Returns (V, L, 3)."""
    n_dot = np.einsum("vk,lk->vl", normals, heading)
    scale = np.where(n_dot > 0.0, n_dot, 0.0) * intensity[None, :]
    return scale[:, :, None] * color[None, :, :]


def hardware_point(
    positions: FloatArray,
    unit_normals: FloatArray,
    normal_ok: BoolArray,
    light_positions: FloatArray,
    color: FloatArray,
    intensity: FloatArray,
    falloff: FloatArray,
    min_distance: float = 0.0,
) -> tuple[FloatArray, IntArray]:
    """A Direct3D 9 fixed-function point light (§3), per vertex; also acdream's dynamic
    light (§5), which divides by max(d, ``min_distance``) (10⁻³ m) instead of d.

    Diffuse = c·I; attenuation 1/(0 + 1·d + 0·d²) = 1/d; Range = 1.5·F (m):

        term = c·I · max(0, N̂·L̂) / d      when d < Range (strict), else 0

    with L̂ = (L − P)/d and N̂ the unit normal (D3DRS_NORMALIZENORMALS is on). Model choice
    (§3): at d = 0, or where the normal is zero (``normal_ok`` False), the light adds 0; the
    d = 0 cases are counted per vertex for the diagnostics.

    Returns the (V, L, 3) terms and the (V,) count of lights exactly at the vertex.
    """
    delta = light_positions[None, :, :] - positions[:, None, :]
    d = np.sqrt(np.einsum("vlk,vlk->vl", delta, delta))
    reach = HARDWARE_RANGE_PER_FALLOFF * falloff
    on_vertex = d == 0.0
    counts = (~on_vertex) & normal_ok[:, None] & (d < reach[None, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        cosine = np.einsum("vk,vlk->vl", unit_normals, delta) / d
        scale = intensity[None, :] * np.maximum(cosine, 0.0) / np.maximum(d, min_distance)
    scale = np.where(counts, scale, 0.0)
    return scale[:, :, None] * color[None, :, :], on_vertex.sum(axis=1).astype(np.int64)


def hardware_directional(
    unit_normals: FloatArray, normal_ok: BoolArray, heading: FloatArray, color: FloatArray, intensity: FloatArray
) -> FloatArray:
    """A D3D directional light: c·I·max(0, N̂·ĥ), no attenuation and no range.

    Model choice (not in the reference, which describes point lights only): ĥ is the
    normalised heading, pointing toward the light as in the bake's directional term (§2).
    """
    length = np.sqrt(np.einsum("lk,lk->l", heading, heading))
    with np.errstate(divide="ignore", invalid="ignore"):
        h = heading / length[:, None]
    cosine = np.einsum("vk,lk->vl", unit_normals, h)
    scale = np.where(normal_ok[:, None] & (length[None, :] > 0) & (cosine > 0.0), cosine, 0.0) * intensity[None, :]
    return scale[:, :, None] * color[None, :, :]


def hardware_terms(
    positions: FloatArray,
    unit_normals: FloatArray,
    normal_ok: BoolArray,
    lights: LightArrays,
    rows: IntArray,
    light_positions: FloatArray | None = None,
) -> tuple[FloatArray, IntArray, IntArray]:
    """Every light of ``rows`` through the hardware form, into a (V, L, 3) array (0 outside
    ``rows``). Point: §3; directional: ``hardware_directional``; spot: not modelled, 0, and
    listed. Returns (terms, per-vertex d = 0 count, ignored rows)."""
    v, n = positions.shape[0], len(lights)
    out = np.zeros((v, n, 3))
    d_zero = np.zeros(v, dtype=np.int64)
    lp = lights.position if light_positions is None else light_positions
    point = rows[lights.type[rows] == LIGHT_POINT]
    if point.size:
        term, d_zero = hardware_point(
            positions, unit_normals, normal_ok, lp[point], lights.color[point],
            lights.intensity[point], lights.falloff[point],
        )
        out[:, point] = term
    directional = rows[lights.type[rows] == LIGHT_DIRECTIONAL]
    if directional.size:
        out[:, directional] = hardware_directional(
            unit_normals, normal_ok, lights.heading[directional], lights.color[directional],
            lights.intensity[directional],
        )
    ignored = rows[lights.type[rows] == LIGHT_SPOT]
    return out, d_zero, ignored


def bake_terms(
    positions: FloatArray,
    normals: FloatArray,
    lights: LightArrays,
    rows: IntArray,
    light_positions: FloatArray | None = None,
    heading: FloatArray | None = None,
) -> FloatArray:
    """Every light of ``rows`` through the bake (§2) into a (V, L, 3) array (0 outside
    ``rows``): point lights by `calc_point_light`, directional by c·I·(N·dir)⁺, spot lights
    add nothing. ``light_positions`` / ``heading`` override the lights' own (to pass them
    in the cell's frame)."""
    v, n = positions.shape[0], len(lights)
    out = np.zeros((v, n, 3))
    lp = lights.position if light_positions is None else light_positions
    hd = lights.heading if heading is None else heading
    point = rows[lights.type[rows] == LIGHT_POINT]
    if point.size:
        out[:, point] = bake_point(
            positions, normals, lp[point], lights.color[point], lights.intensity[point], lights.falloff[point]
        )
    directional = rows[lights.type[rows] == LIGHT_DIRECTIONAL]
    if directional.size:
        out[:, directional] = bake_directional(
            normals, hd[directional], lights.color[directional], lights.intensity[directional]
        )
    return out


def cone_gate(positions: FloatArray, lights: LightArrays, rows: IntArray,
              light_positions: FloatArray | None = None) -> BoolArray:
    """acdream's spot cone test (§5), (V, K) for the lights of ``rows``: True for a light
    that is not a spot; for a spot, the angle between its heading and the direction from
    the light to the vertex must be strictly below half its cone angle (radians). A spot
    whose heading or cone is not finite, or a vertex on the light, passes nothing."""
    lp = (lights.position if light_positions is None else light_positions)[rows]
    spot = lights.type[rows] == LIGHT_SPOT
    out = np.ones((positions.shape[0], rows.size), dtype=bool)
    if not spot.any():
        return out
    s = np.flatnonzero(spot)
    to_vertex = positions[:, None, :] - lp[None, s, :]
    heading = lights.heading[rows[s]]
    with np.errstate(divide="ignore", invalid="ignore"):
        h = heading / np.linalg.norm(heading, axis=1)[:, None]
        cosine = np.einsum("vsk,sk->vs", to_vertex, h) / np.linalg.norm(to_vertex, axis=2)
        angle = np.arccos(np.clip(cosine, -1.0, 1.0))
        out[:, s] = angle < lights.cone[rows[s]][None, :] / 2.0
    return out


def sun_term(unit_normals: FloatArray, sunlight_color: FloatArray, sunlight: FloatArray) -> FloatArray:
    """§5: sunlight_color · max(0, N̂·sunlight); ``sunlight`` points toward the sun and its
    length is the sun's strength (not normalised). Returns (V, 3)."""
    cosine = unit_normals @ sunlight
    return np.maximum(cosine, 0.0)[:, None] * sunlight_color[None, :]


def light_reach(lights: LightArrays) -> FloatArray:
    """R_k of selection (§5): 1.3·F for a static light, 1.5·F for a dynamic one (m)."""
    return np.where(lights.is_dynamic, HARDWARE_RANGE_PER_FALLOFF, BAKE_RANGE_PER_FALLOFF) * lights.falloff


def select_nearest(
    positions: FloatArray, reach: FloatArray, centre: FloatArray, radius: float, limit: int = MAX_LIGHTS
) -> IntArray:
    """acdream's `SelectForObject(centre, radius)` over lights given in pool order (§5).

    A light is a candidate when |L − centre|² < (R + radius)² (strict); candidates are
    ordered by squared distance ascending, ties kept in the order given (a stable sort: a
    later light replaces the 8th only when strictly nearer); the first ``limit`` are kept.
    positions (P, 3) m, reach (P,) m. Returns indices into the given arrays, in that order.
    """
    if positions.shape[0] == 0 or not np.isfinite(centre).all():
        return np.zeros(0, dtype=np.int64)
    offset = positions - centre[None, :]
    d2 = np.einsum("pk,pk->p", offset, offset)
    candidate = np.flatnonzero(d2 < (reach + radius) ** 2)
    order = candidate[np.argsort(d2[candidate], kind="stable")]
    return order[:limit].astype(np.int64)


def select_for_object(lights: LightArrays, centre: FloatArray, radius: float, limit: int = MAX_LIGHTS) -> IntArray:
    """``select_nearest`` over every light, in row order, each with its list's reach
    (``light_reach``). Returns rows."""
    return select_nearest(lights.position, light_reach(lights), centre, radius, limit)


def bounding_sphere(positions: FloatArray) -> tuple[FloatArray, float]:
    """§6: the centre of the vertices' axis-aligned box and half its diagonal (m). Vertices
    with a non-finite position are left out; with none left the centre is NaN."""
    finite = np.isfinite(positions).all(axis=1)
    if not finite.any():
        return np.full(3, np.nan), 0.0
    lo = positions[finite].min(axis=0)
    hi = positions[finite].max(axis=0)
    return (lo + hi) / 2.0, float(np.linalg.norm(hi - lo) / 2.0)
