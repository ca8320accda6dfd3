"""The registries' names, importable without numpy: the CLI's choices and help text are
built from these, and a test holds each equal to its registry's keys
(``aclight.engines.ENGINES``, ``aclight.methods.METHODS``)."""

from __future__ import annotations

from typing import Literal, get_args

EngineName = Literal["retail", "acdream", "acdream-fixd", "d3d-naive"]
MethodName = Literal["exact", "float32", "float32-checked", "culled", "select8", "wall-centre"]

ENGINE_NAMES: tuple[str, ...] = get_args(EngineName)
METHOD_NAMES: tuple[str, ...] = get_args(MethodName)
