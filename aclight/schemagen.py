"""JSON Schemas of the models, as the text committed under schemas/."""

from __future__ import annotations

import json

from .schemas import SCHEMA_MODELS


def schema_files() -> dict[str, str]:
    """File name -> JSON text, for every model in SCHEMA_MODELS and the scene file."""
    # scene.py imports schemas.py, so schemas.py cannot name SceneFile itself; the
    # documents of eval, diff and explain are the contracts module's
    from .contracts import CONTRACTS
    from .scene import SceneFile

    files = {}
    for name, model in {**SCHEMA_MODELS, "scene": SceneFile, **CONTRACTS}.items():
        schema = model.model_json_schema(mode="serialization")
        files[f"{name}.schema.json"] = json.dumps(schema, indent=2, sort_keys=True) + "\n"
    return files
