"""The command line through typer's CliRunner: output, JSON contract, exit codes."""

from __future__ import annotations

import json
import sys

import pytest
from conftest import FIXTURES, ROOT, world_records
from typer.testing import CliRunner

from aclight import __version__
from aclight.cli import EXIT_FINDINGS, EXIT_INPUT, EXIT_OK, EXIT_USAGE, app

runner = CliRunner()
HALL = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")


def run(*args, input=None):
    return runner.invoke(app, list(args), input=input)


def test_version():
    result = run("--version")
    assert result.exit_code == EXIT_OK and __version__ in result.stdout


def test_parse_hall_prints_tables_and_the_summary():
    result = run("parse", HALL)
    assert result.exit_code == EXIT_OK, result.output
    assert "38 static → bake, 2 dynamic → hardware" in result.stdout
    assert "A9B40100" in result.stdout


def test_parse_json_contract():
    result = run("parse", "--json", HALL)
    assert result.exit_code == EXIT_OK
    doc = json.loads(result.stdout)  # stdout holds the document and nothing else
    frame = next(f for f in doc["frames"] if len(f["lights"]) == 40)
    for light in frame["lights"]:
        assert {"list", "index", "type", "position", "color", "intensity", "falloff",
                "cone_angle", "cell_id", "path"} <= set(light)
        assert light["type"] in ("point", "directional", "spot")
        assert isinstance(light["cell_id"], int)
        assert light["path"] == {"static": "bake", "dynamic": "hardware"}[light["list"]]
        assert len(light["position"]) == 3 and len(light["color"]) == 3


def test_parse_json_spells_non_finite_as_strings():
    result = run("parse", "--json", str(FIXTURES / "bad-nan-old.log"))
    doc = json.loads(result.stdout)
    light = doc["frames"][0]["lights"][0]
    assert light["intensity"] == "NaN"
    diag = doc["diagnostics"][0]
    assert {"line", "severity", "message", "light"} <= set(diag)
    assert diag["light"] == {"list": "static", "index": 0}
    assert any(v == "Infinity" for v in doc["frames"][0]["lights"][2]["color"])


def test_strict_turns_findings_into_exit_1():
    bad = str(FIXTURES / "bad-unreadable.log")
    assert run("parse", bad).exit_code == EXIT_OK
    result = run("parse", "--strict", bad)
    assert result.exit_code == EXIT_FINDINGS
    assert "bad-unreadable.log:70: error:" in result.stderr
    assert run("parse", "--strict", HALL).exit_code == EXIT_OK


def test_diagnostics_go_to_stderr_one_line_each_with_file_and_line():
    result = run("parse", str(FIXTURES / "bad-not-a-number.log"))
    lines = [l for l in result.stderr.splitlines() if l.strip()]
    assert len(lines) == 2
    assert all("bad-not-a-number.log:" in l and ": error: " in l for l in lines)
    assert "Traceback" not in result.output


def test_missing_file_is_exit_3_with_one_line():
    result = run("parse", "no-such-capture.log")
    assert result.exit_code == EXIT_INPUT
    assert result.stderr.strip().splitlines() == [
        "aclight: error: no-such-capture.log: no such file"
    ]


def test_directory_and_non_capture_are_unreadable(tmp_path):
    assert run("parse", str(tmp_path)).exit_code == EXIT_INPUT
    junk = tmp_path / "photo.jpg"
    junk.write_bytes(bytes(range(256)) * 4)
    result = run("parse", str(junk))
    assert result.exit_code == EXIT_INPUT
    assert "no cdb dump aclight can read" in result.stderr


def test_usage_errors_are_exit_2():
    assert run("parse").exit_code == EXIT_USAGE
    assert run("frobnicate").exit_code == EXIT_USAGE
    assert run("parse", "--frame", "99", HALL).exit_code == EXIT_USAGE
    assert run("scripts", "no-such-script").exit_code == EXIT_USAGE


def test_parse_reads_standard_input():
    result = run("parse", "--json", "-", input=world_records(n_static=2))
    assert result.exit_code == EXIT_OK
    assert len(json.loads(result.stdout)["frames"][0]["lights"]) == 2


def test_several_files_in_one_json_document():
    result = run("parse", "--json", HALL, str(FIXTURES / "dd-rows.log"))
    doc = json.loads(result.stdout)
    assert [len(c["frames"]) > 0 for c in doc["captures"]] == [True, True]


def test_frame_option_shows_one_frame():
    result = run("parse", "--frame", "2", HALL)
    assert result.exit_code == EXIT_OK
    assert "Frame 2 " in result.stdout and "Frame 3 " not in result.stdout


def test_scripts_lists_and_prints():
    listing = run("scripts")
    for name in ("world_lights", "hardware_lights", "bake_vertices", "envcell_lighting"):
        assert name in listing.stdout
    script = run("scripts", "world_lights")
    assert script.exit_code == EXIT_OK and ".printf" in script.stdout
    assert "ACL1 begin DrawEnvCell" in script.stdout


@pytest.mark.parametrize("name", ["world_lights", "hardware_lights", "bake_vertices",
                                  "envcell_lighting"])
def test_scripts_only_read_and_resume(name):
    text = run("scripts", name).stdout
    code = [l.split("$$", 1)[0] for l in text.splitlines()]
    body = "\n".join(code).lower()
    assert ".shell" not in body
    for write in ("eb ", "ed ", "ew ", "eq ", "ea ", "eu ", "ef ", ".writemem", "f "):
        assert not any(l.strip().startswith(write) for l in code), write
    assert "gc" in body


def test_schema_check_passes_on_the_committed_files():
    result = run("schema", "--check", "--directory", str(ROOT / "schemas"))
    assert result.exit_code == EXIT_OK, result.output


def test_help_reads_as_a_person_expects(monkeypatch):
    from aclight.cli import cli_command
    from aclight.names import ENGINE_NAMES

    # `aclight` runs cli_command(), the tidied click command; have the runner do the same
    monkeypatch.setattr("typer.testing._get_command", lambda _: cli_command())
    for args in (["-h"], ["diff", "-h"], ["eval", "--help"], ["bench", "-h"], ["explain", "-h"]):
        result = CliRunner().invoke(app, args, env={"COLUMNS": "100"})
        assert result.exit_code == 0, args
        text = result.stdout
        assert "<bool>" not in text and "<str>" not in text and "<list[" not in text and "<float>" not in text, args
    diff_help = " ".join(CliRunner().invoke(app, ["diff", "-h"], env={"COLUMNS": "200"}).stdout.split())
    assert all(name in diff_help for name in ENGINE_NAMES)
    assert "0.0039" not in diff_help and "[default: 1.0]" in diff_help
    assert "--install-completion" in CliRunner().invoke(app, ["-h"]).stdout


def test_registry_names_match_the_registries():
    from aclight.engines import ENGINES
    from aclight.methods import METHODS
    from aclight.names import ENGINE_NAMES, METHOD_NAMES

    assert ENGINE_NAMES == tuple(ENGINES) and METHOD_NAMES == tuple(METHODS)


@pytest.mark.parametrize("name", ["world_lights", "hardware_lights", "bake_vertices", "envcell_lighting"])
def test_scripts_out_writes_what_cdb_reads(tmp_path, name):
    target = tmp_path / f"{name}.cdb"
    result = run("scripts", name, "--out", str(target))
    assert result.exit_code == EXIT_OK and f"$$><{target.resolve()}" in result.stderr
    data = target.read_bytes()
    data.decode("ascii")  # nothing cdb would read through a code page
    assert b"\r\n" in data and b"\n" not in data.replace(b"\r\n", b"")  # CRLF only
    printed = run("scripts", name).stdout
    assert data.decode("ascii").replace("\r\n", "\n") == printed


def test_scripts_out_to_a_folder_is_one_line(tmp_path):
    result = run("scripts", "world_lights", "--out", str(tmp_path))
    assert result.exit_code == EXIT_INPUT and "is a directory" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_hall_names_the_bundled_capture_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    doc = json.loads(run("parse", "hall", "--json").stdout)
    assert doc["source"].endswith("holtburg-meeting-hall.log") and len(doc["frames"]) == 12
    (tmp_path / "hall").write_text("0:000> g\n")  # a file of that name wins
    assert run("parse", "hall").exit_code == EXIT_INPUT


def _main(monkeypatch, capsys, *args):
    from aclight import cli

    monkeypatch.setattr(sys, "argv", ["aclight", *args])
    with pytest.raises(SystemExit) as exit_info:
        cli.main()
    captured = capsys.readouterr()
    return exit_info.value.code, captured.out, captured.err


@pytest.mark.parametrize("args,words", [
    (["diff", HALL, "--bogus"], "No such option: --bogus"),
    (["diff"], "Missing argument"),
    (["frobnicate"], "No such command 'frobnicate'"),
    (["diff", HALL, "--tolerance", "x"], "--tolerance"),
])
def test_usage_errors_are_one_line(monkeypatch, capsys, args, words):
    code, _, err = _main(monkeypatch, capsys, *args)
    assert code == EXIT_USAGE
    assert len(err.strip().splitlines()) == 1 and words in err and err.startswith("aclight: error:")


def test_an_internal_error_is_one_line_and_exit_4(monkeypatch, capsys):
    from aclight import report

    def broken(*a, **k):
        raise RuntimeError("a bug\\nacross lines")

    monkeypatch.setattr(report, "diff_view", broken)
    code, _, err = _main(monkeypatch, capsys, "diff", HALL)
    assert code == 4 and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert err.startswith("aclight: internal error: RuntimeError: a bug") and "--debug" in err
    with pytest.raises(RuntimeError):
        _main(monkeypatch, capsys, "diff", HALL, "--debug")


def test_captured_text_is_never_read_as_markup_or_emoji(tmp_path):
    import shutil

    odd = tmp_path / "hall [bold] [red]:100: .log"  # a slash cannot be in a file name
    shutil.copy(HALL, odd)
    for args in (["parse", str(odd), "--frame", "5"], ["eval", str(odd)], ["diff", str(odd)]):
        result = run(*args)
        assert result.exit_code in (0, 1), (args, result.output)
        assert "[bold] [red]:100:" in " ".join(result.stdout.split()), args  # the title names the file
    missing = run("parse", str(tmp_path / "[/b]" / ":100:.log"))  # a closing tag rich would refuse
    assert missing.exit_code == EXIT_INPUT and "[/b]/:100:.log: no such file" in missing.stderr
