"""The lighting engines: one pure numpy function per model, one signature, one registry.

    from aclight.engines import get_engine
    result = get_engine("retail")(vertices, lights, env, options)

Every engine is ``(VertexArrays, LightArrays, Environment, Options) -> EngineResult``
(see ``aclight.engines.base``). ``ENGINES`` maps each registry name to an :class:`Engine`
record; ``get_engine`` validates a name and suggests the closest valid one.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Callable

from aclight.errors import ChoiceError

from .acdream import acdream, acdream_model
from .acdream_fixd import acdream_fixd
from .base import (
    DEFAULT_OPTIONS,
    IDENTITY,
    LIGHT_DIRECTIONAL,
    LIGHT_POINT,
    LIGHT_SPOT,
    LIGHT_TYPE_CODES,
    MAX_LIGHTS,
    EngineFunction,
    EngineInputError,
    EngineResult,
    Environment,
    LightArrays,
    LightSetFamily,
    Options,
    RigidTransform,
    VertexArrays,
    VertexDiagnostics,
    quaternion_matrix,
)
from .d3d_naive import d3d_model, d3d_naive
from .model import Model
from .retail import retail, retail_model

ModelFunction = Callable[..., Model]
"""``(positions (n, 3), lights, env, options) -> Model``: an engine's model for one cell."""


@dataclass(frozen=True)
class Engine:
    """A registered engine.

    name     : registry name (also ``EngineResult.engine``).
    function : the pure engine function.
    summary  : one line for a report.
    sections : the reference sections it implements.
    options  : the ``Options`` fields it reads (the others it ignores).
    truth    : True only for the engine that models what retail shows.
    model    : the engine as a model (``aclight.engines.model``): which lights, which form,
               which clamp where, for one cell; the methods evaluate it over a scene.
    per_cell : the model depends on the cell's vertices (acdream's light sets do).
    """

    name: str
    function: EngineFunction
    summary: str
    sections: str
    options: frozenset[str]
    truth: bool = False
    model: ModelFunction | None = None
    per_cell: bool = False

    def __call__(
        self, vertices: VertexArrays, lights: LightArrays, env: Environment, options: Options = DEFAULT_OPTIONS
    ) -> EngineResult:
        return self.function(vertices, lights, env, options)


_ACDREAM_OPTIONS = frozenset({
    "ambient_byte", "fix_d1", "fix_d2", "fix_d3", "fix_d4", "fixd_set", "leak", "leak_point", "viewer_light",
    "bound_set",
})

ENGINES: dict[str, Engine] = {
    "retail": Engine(
        "retail", retail,
        "retail client: per-light-capped bake + up to 8 hardware lights, saturated per vertex",
        "§2, §3, §4", frozenset({"diffuse_val", "quantize", "ambient_byte"}), truth=True, model=retail_model,
    ),
    "acdream": Engine(
        "acdream", acdream,
        "acdream before Fix D: unclamped light sum (D-1), another draw's light set (D-2, a family), sun (D-4)",
        "§5, §6", _ACDREAM_OPTIONS, model=partial(acdream_model, name="acdream", defaults=(False, False, True, False)),
        per_cell=True,
    ),
    "acdream-fixd": Engine(
        "acdream-fixd", acdream_fixd,
        "acdream with Fix D as shipped: the whole pool, ENVCELL mode, no sun, min(Σp, 1)",
        "§5, §6", _ACDREAM_OPTIONS,
        model=partial(acdream_model, name="acdream-fixd", defaults=(True, True, True, True)), per_cell=True,
    ),
    "d3d-naive": Engine(
        "d3d-naive", d3d_naive,
        "wrong oracle: every light through D3D's 1/d point light, saturated",
        "§7", frozenset({"ambient_byte"}), model=d3d_model,
    ),
}
"""Every engine by registry name, in the order a report lists them."""


def get_engine(name: str) -> Engine:
    """The engine registered as ``name``; a :class:`ChoiceError` naming the valid choices
    (and the closest one) otherwise."""
    try:
        return ENGINES[name]
    except (KeyError, TypeError):
        raise ChoiceError("engine", str(name), list(ENGINES)) from None


__all__ = [
    "DEFAULT_OPTIONS",
    "ENGINES",
    "IDENTITY",
    "LIGHT_DIRECTIONAL",
    "LIGHT_POINT",
    "LIGHT_SPOT",
    "LIGHT_TYPE_CODES",
    "MAX_LIGHTS",
    "Engine",
    "EngineFunction",
    "EngineInputError",
    "EngineResult",
    "Environment",
    "LightArrays",
    "LightSetFamily",
    "Options",
    "RigidTransform",
    "VertexArrays",
    "VertexDiagnostics",
    "get_engine",
    "quaternion_matrix",
]
