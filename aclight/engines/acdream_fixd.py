"""Engine ``acdream-fixd``: acdream with Fix D as shipped (§6)."""

from __future__ import annotations

from .acdream import acdream_lighting
from .base import DEFAULT_OPTIONS, EngineResult, Environment, LightArrays, Options, VertexArrays

NAME = "acdream-fixd"


def acdream_fixd(
    vertices: VertexArrays, lights: LightArrays, env: Environment, options: Options = DEFAULT_OPTIONS
) -> EngineResult:
    """acdream with Fix D as shipped (§6): the shell binds its own set, the whole pool
    (``options.fixd_set`` "pool": every pool light, at most 47; "sphere8": the design
    note's ≤ 8 lights at the cell's bounding sphere), in ENVCELL mode (the wrap, no sun),
    with the light sum clamped on its own:

        lit = A + min(Σ_{k∈pool} p_k, 1)      (per vertex; on screen min(interpolated lit, 1))

    Each part can be switched off alone (``options.fix_d1`` .. ``fix_d4`` False) to see
    what the others do without it. See ``acdream.acdream_lighting`` for the terms.
    """
    return acdream_lighting(vertices, lights, env, options, name=NAME, defaults=(True, True, True, True))
