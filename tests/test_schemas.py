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


def _names_in(schema) -> tuple[set[str], set[str]]:
    """Every property name, and every enum or const string value, anywhere in a schema."""
    fields: set[str] = set()
    values: set[str] = set()

    def walk(node):
        if isinstance(node, dict):
            fields.update(node.get("properties", {}))
            for v in node.get("enum", []) + ([node["const"]] if "const" in node else []):
                if isinstance(v, str):
                    values.add(v)
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(schema)
    return fields, values


def _contract_bullets() -> dict[str, str]:
    """README's "JSON contracts" section: the model each bullet names -> the bullet's text."""
    import re

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## JSON contracts", 1)[1].split("\n## ", 1)[0]
    bullets = re.split(r"\n- ", section)[1:]
    out = {}
    for b in bullets:
        m = re.search(r"\(`(\w+Document)`", b)
        if m:
            out[m.group(1)] = b
    return out


def test_the_readme_contract_section_names_only_fields_of_the_documents_and_every_top_level_one():
    import re

    from aclight import contracts

    bullets = _contract_bullets()
    files = {id(model): name for name, model in contracts.CONTRACTS.items()}
    assert sorted(files[id(getattr(contracts, b))] for b in bullets) == sorted(files.values()), \
        "a contract without its README bullet"
    for model_name, bullet in bullets.items():
        file_name = files[id(getattr(contracts, model_name))]
        schema = json.loads((ROOT / "schemas" / f"{file_name}.schema.json").read_text(encoding="utf-8"))
        fields, values = _names_in(schema)
        named = set(re.findall(r"`([a-z_][a-z0-9_]*)(?:\[\])?`", bullet))
        unknown = named - fields - values
        assert not unknown, f"README names {sorted(unknown)} for {model_name}, not in its schema"
        top = set(schema.get("properties", {}))
        if not top:  # parse: a capture document, or a list of them
            top = set(schema["$defs"]["Capture"]["properties"])
        missing = top - named
        assert not missing, f"README's {model_name} bullet does not name {sorted(missing)}"


def test_parse_and_two_capture_diff_json_are_their_contract_documents():
    from typer.testing import CliRunner

    from aclight.cli import app
    from aclight.contracts import CaptureDiffDocument, ParseDocument

    runner = CliRunner()
    hall = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")
    other = str(ROOT / "captures" / "fixtures" / "dt-renderlight-r2.log")
    for args in (["parse", hall, "--json"], ["parse", hall, other, "--json"]):
        text = runner.invoke(app, args).stdout
        doc = ParseDocument.model_validate_json(text)
        assert json.loads(doc.model_dump_json()) == json.loads(text)
    text = runner.invoke(app, ["diff", hall, other, "--json"]).stdout
    doc = CaptureDiffDocument.model_validate_json(text)
    assert json.loads(doc.model_dump_json()) == json.loads(text)
    assert doc.summary.removed == len(doc.removed) > 0


def test_the_capture_diff_document_has_every_field_of_the_light_diff():
    from aclight.capdiff import LightDiff
    from aclight.contracts import CaptureDiffDocument

    assert set(CaptureDiffDocument.model_fields) == set(LightDiff.model_fields) | {"summary"}
