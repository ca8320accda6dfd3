"""The per-pair light terms of every engine, each written once (§2, §3, §5).

Every function here is elementwise: it takes numpy arrays of any broadcast shape, or plain
floats, and uses only arithmetic, ``np.sqrt``, ``np.maximum``, ``np.minimum`` and
``select`` (``np.where`` on arrays). So the same source serves

- the engines (dense (V, L) arrays),
- the numpy methods (tiles of a scene),
- the compiled kernels of ``aclight.kernels``, which hand these very functions to numba
  (``register_jitable``; ``select`` becomes a scalar if/else there) instead of keeping a
  copy of the formulas.

Each operation is written in the order the result depends on: two callers that pass the
same floats get the same bits whatever the shapes (numpy's elementwise add, multiply,
divide and sqrt are correctly rounded on every path). Callers silence numpy's warnings
(``np.errstate``): a gate that fails may divide 0 by 0 before ``select`` drops the value.

Section numbers (§n) refer to ``docs/lighting-models.md``.
"""

from __future__ import annotations

import numpy as np

BAKE_RANGE_PER_FALLOFF = 1.3
"""§2: the bake's range R = 1.3·F (also acdream's static reach in selection, §5)."""

HARDWARE_RANGE_PER_FALLOFF = 1.5
"""§3: a configured D3D light's Range = 1.5·F (also acdream's dynamic reach, §5)."""

DYNAMIC_MIN_DISTANCE = 1e-3
"""§5: acdream divides a dynamic light by max(d, 10⁻³ m)."""


def select(condition, if_true, if_false):
    """``np.where``; a scalar if/else in compiled code (``aclight.kernels``)."""
    return np.where(condition, if_true, if_false)


def point_geometry(px, py, pz, nx, ny, nz, lx, ly, lz):
    """D = L − P, and (N·D, d², d) with d = |D|: the start of every point light's term.
    P the vertex, N its normal (raw or unit, as the caller's model says), L the light."""
    dx = lx - px
    dy = ly - py
    dz = lz - pz
    n_dot_d = nx * dx + ny * dy + nz * dz
    d2 = dx * dx + dy * dy + dz * dz
    return n_dot_d, d2, np.sqrt(d2)


def bake_point_weight(n_dot_d, d, wrap):
    """§2 step 2: w = (0.5·d + N·D) / 1.5 (``wrap``); acdream's OBJECT mode takes w = N·D
    (bug D-3, §5)."""
    return (0.5 * d + n_dot_d) / 1.5 if wrap else n_dot_d


def bake_point_gate(w, d, reach):
    """§2: the bake's point light counts only where d < R (strict) and w > 0 (strict)."""
    return (d < reach) & (w > 0.0)


def bake_point_falloff(w, d2, d, reach, intensity):
    """§2 steps 3-6, where the gate passes:

        a = w / d          if d² ≤ 1
            w / (d²·d)     otherwise
        s = a · (1 − d/R) · I

    (one division: the denominator is chosen, then divided by)."""
    return w / select(d2 <= 1.0, d, d2 * d) * (1.0 - d / reach) * intensity


def bake_point_scale(n_dot_d, d2, d, reach, intensity, wrap):
    """`calc_point_light` (§2, steps 1-6); also acdream's static light (§5, with N̂ for N):
    ``bake_point_weight``, ``bake_point_gate``, ``bake_point_falloff``.

    Returns (s, gate). At d = 0, w = 0 and the light drops out; a zero N gives w = d/3 > 0
    (the vertex glows). R is the bake's 1.3·F (``BAKE_RANGE_PER_FALLOFF``)."""
    w = bake_point_weight(n_dot_d, d, wrap)
    return bake_point_falloff(w, d2, d, reach, intensity), bake_point_gate(w, d, reach)


def bake_point_channel(s, gate, c):
    """§2 step 7: the term of one colour channel c, min(s·c, c) where the gate passes, else
    0 (each light capped on its own, before the sum)."""
    return select(gate, np.minimum(s * c, c), 0.0)


def hardware_point_gate(d, reach, normal_ok):
    """§3: a D3D point light counts where 0 < d < Range (strict) and the normal is not zero
    (model choice: at d = 0, or with a zero normal, it adds 0)."""
    return (d > 0.0) & (d < reach) & normal_ok


def hardware_point_falloff(n_dot_d, d, intensity, min_distance):
    """§3, where the gate passes: I · max(0, N̂·D/d) / max(d, min_distance)."""
    return intensity * np.maximum(n_dot_d / d, 0.0) / np.maximum(d, min_distance)


def hardware_point_scale(n_dot_d, d, reach, intensity, min_distance, normal_ok):
    """A Direct3D 9 fixed-function point light (§3); also acdream's dynamic light (§5).

        scale = I · max(0, N̂·D/d) / max(d, min_distance)      where 0 < d < Range (strict)

    (Diffuse = c·I, attenuation 1/(0 + 1·d + 0·d²) = 1/d, Range = 1.5·F; acdream divides by
    max(d, 10⁻³ m), ``DYNAMIC_MIN_DISTANCE``; retail by d, ``min_distance`` 0). N̂ must be
    the unit normal (D3DRS_NORMALIZENORMALS). Model choice (§3): at d = 0, or where the
    normal is zero (``normal_ok`` False), the light adds 0. A channel's term is scale·c."""
    return select(hardware_point_gate(d, reach, normal_ok),
                  hardware_point_falloff(n_dot_d, d, intensity, min_distance), 0.0)


def bake_directional_scale(n_dot_h, intensity):
    """A directional light in the static list (§2): I·(N·dir) where N·dir > 0, no cap and
    no range; dir is the light frame's heading in the frame of N. A channel's term is
    scale·c."""
    return select(n_dot_h > 0.0, n_dot_h, 0.0) * intensity


def hardware_directional_scale(n_dot_h, intensity, ok):
    """A D3D directional light: I·max(0, N̂·ĥ), no attenuation and no range. Model choice
    (not in the reference, which describes point lights only): ĥ is the normalised heading,
    pointing toward the light as in the bake's directional term; ``ok`` False (a zero
    normal, or a zero heading) adds 0. A channel's term is scale·c."""
    return select(ok & (n_dot_h > 0.0), n_dot_h, 0.0) * intensity


def cone_passes(tx, ty, tz, hx, hy, hz, half_angle):
    """acdream's spot cone test (§5): the angle between the unit heading ĥ and the direction
    T from the light to the vertex is strictly below half the cone angle (radians). A vertex
    on the light (T = 0) or a non-finite heading passes nothing (the NaN compares False)."""
    cosine = (tx * hx + ty * hy + tz * hz) / np.sqrt(tx * tx + ty * ty + tz * tz)
    return np.arccos(np.minimum(np.maximum(cosine, -1.0), 1.0)) < half_angle


def sun_scale(nx, ny, nz, sx, sy, sz):
    """§5: max(0, N̂·sunlight), ``sunlight`` pointing toward the sun, its length the sun's
    strength (not normalised). A channel's term is scale·sunlight_color."""
    return np.maximum(nx * sx + ny * sy + nz * sz, 0.0)


def stored_bake(e, quantize):
    """§2: the bake sum as stored: E clamped to [0, 1] and, with ``quantize``, the byte
    trunc(255·E) read back as byte/255. Returns (stored, bytes) (bytes as floats)."""
    clamped = np.minimum(np.maximum(e, 0.0), 1.0)
    byte = np.trunc(255.0 * clamped)
    return (byte / 255.0 if quantize else clamped), byte


def ambient_byte(ambient):
    """§4: A rounded to a byte, trunc(255·A + 0.5)/255 (D3DCOLOR_COLORVALUE's rounding)."""
    return np.trunc(255.0 * ambient + 0.5) / 255.0


def saturate(x):
    """§4: the per-vertex clamp to [0, 1] (D3D's colour saturation)."""
    return np.minimum(np.maximum(x, 0.0), 1.0)


def to_local(x, y, z, rotation, origin=None):
    """Rᵀ (p − origin) (a point) or Rᵀ v (a vector, ``origin`` None), component arrays in,
    component arrays out, written element by element: the same operations in the same order
    whatever the batch (a BLAS 3 × 3 product may round a row differently per batch size)."""
    if origin is not None:
        x = x - origin[0]
        y = y - origin[1]
        z = z - origin[2]
    r = rotation
    return (x * r[0, 0] + y * r[1, 0] + z * r[2, 0],
            x * r[0, 1] + y * r[1, 1] + z * r[2, 1],
            x * r[0, 2] + y * r[1, 2] + z * r[2, 2])


def unit_vectors(x, y, z):
    """(v/|v| components, |v| == 0): N̂ for the hardware form and acdream (§3, §5). The
    quotient is NaN where |v| = 0; callers decide what a zero normal means."""
    length = np.sqrt(x * x + y * y + z * z)
    return x / length, y / length, z / length, length == 0.0


__all__ = [
    "BAKE_RANGE_PER_FALLOFF",
    "DYNAMIC_MIN_DISTANCE",
    "HARDWARE_RANGE_PER_FALLOFF",
    "ambient_byte",
    "bake_directional_scale",
    "bake_point_channel",
    "bake_point_falloff",
    "bake_point_gate",
    "bake_point_scale",
    "bake_point_weight",
    "cone_passes",
    "hardware_directional_scale",
    "hardware_point_falloff",
    "hardware_point_gate",
    "hardware_point_scale",
    "point_geometry",
    "saturate",
    "select",
    "stored_bake",
    "sun_scale",
    "to_local",
    "unit_vectors",
]
