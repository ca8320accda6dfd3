"""JSON Schemas of the models, as the text committed under schemas/."""

from __future__ import annotations

import json

from pydantic.json_schema import GenerateJsonSchema

from .schemas import SCHEMA_MODELS

NON_FINITE = ["NaN", "Infinity", "-Infinity"]
"""How the documents spell a float that is not finite (``ser_json_inf_nan="strings"``)."""


class _Schema(GenerateJsonSchema):
    """Pydantic's schema, except that a float says it may be "NaN", "Infinity" or
    "-Infinity" (every document model writes them so, ``ser_json_inf_nan="strings"``) unless
    the field refuses them (the scene file's numbers): a capture with a NaN light is a
    valid document."""

    def float_schema(self, schema):
        number = super().float_schema(schema)
        if schema.get("allow_inf_nan") is False:
            return number
        return {"anyOf": [number, {"enum": NON_FINITE}]}


def schema_files() -> dict[str, str]:
    """File name -> JSON text, for every model in SCHEMA_MODELS and the scene file."""
    # scene.py imports schemas.py, so schemas.py cannot name SceneFile itself; the
    # documents of eval, diff and explain are the contracts module's
    from .contracts import CONTRACTS
    from .scene import SceneFile

    files = {}
    for name, model in {**SCHEMA_MODELS, "scene": SceneFile, **CONTRACTS}.items():
        schema = model.model_json_schema(mode="serialization", schema_generator=_Schema)
        files[f"{name}.schema.json"] = json.dumps(schema, indent=2, sort_keys=True) + "\n"
    return files
