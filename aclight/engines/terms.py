"""acdream's light selection (§5, §6): reach, `SelectForObject`, the bounding sphere. Pure
numpy, no project state. The per-pair light terms themselves live in ``aclight.physics``.
"""

from __future__ import annotations

import numpy as np

from .base import (
    BAKE_RANGE_PER_FALLOFF,
    HARDWARE_RANGE_PER_FALLOFF,
    MAX_LIGHTS,
    FloatArray,
    IntArray,
    LightArrays,
)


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
