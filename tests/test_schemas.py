import json

from conftest import ROOT

from aclight.schemagen import schema_files


def test_committed_json_schemas_match_the_models():
    for name, text in schema_files().items():
        path = ROOT / "schemas" / name
        assert path.exists(), f"{path} missing: run `aclight schema`"
        assert path.read_text(encoding="utf-8") == text, f"{name} drifted: run `aclight schema`"


def test_light_contract_fields_are_in_the_schema():
    import json

    schema = json.loads(schema_files()["capture.schema.json"])
    light = schema["$defs"]["Light"]["properties"]
    for key in ("list", "index", "type", "position", "color", "intensity", "falloff",
                "cone_angle", "cell_id", "path"):
        assert key in light
    diagnostic = schema["$defs"]["Diagnostic"]["properties"]
    for key in ("line", "severity", "message", "light"):
        assert key in diagnostic


def test_eval_diff_and_explain_json_are_their_contract_documents():
    from typer.testing import CliRunner

    from aclight.cli import app
    from aclight.contracts import CONTRACTS

    runner = CliRunner()
    hall = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")
    runs = {
        "eval": ["eval", hall, "--json"],
        "diff": ["diff", hall, "--json"],
        "explain": ["explain", hall, "--wall", "c0100/w0", "--json"],
    }
    for name, args in runs.items():
        text = runner.invoke(app, args).stdout
        document = CONTRACTS[name].model_validate_json(text)  # the committed schema's model
        assert json.loads(document.model_dump_json(exclude_unset=True)) == json.loads(text), name
    diff = json.loads(runner.invoke(app, runs["diff"]).stdout)
    schema = json.loads((ROOT / "schemas" / "diff.schema.json").read_text())
    wall_fields = set(schema["$defs"]["DiffWall"]["properties"])
    assert set(diff["walls"][0]) <= wall_fields
    # the fields the contract promised before stay, by name
    assert {"cell_id", "wall", "a_rgb", "b_rgb", "a_luminance", "b_luminance", "delta_luminance",
            "delta_max_channel", "hue_shift_deg", "verdict", "why"} <= wall_fields
