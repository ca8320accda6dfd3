"""`aclight eval`, `diff` and `explain` on the bundled meeting hall."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import ROOT
from typer.testing import CliRunner

from aclight.cli import EXIT_FINDINGS, EXIT_INPUT, EXIT_OK, EXIT_USAGE, app
from aclight.engines import ENGINES

runner = CliRunner()
HALL = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")


def flat(text: str) -> str:
    """Usage errors come in a box that wraps: the words without the frame."""
    return " ".join(text.replace("│", " ").split())


def run(*args):
    return runner.invoke(app, list(args))


def test_eval_json_contract_and_ground_truth():
    result = run("eval", "--json", HALL)
    assert result.exit_code == EXIT_OK, result.output
    doc = json.loads(result.stdout)
    engines = {w["engine"] for w in doc["walls"]}
    assert engines == set(ENGINES)
    for wall in doc["walls"]:
        assert {"cell_id", "wall", "engine", "rgb", "luminance", "max_channel",
                "saturated_fraction"} <= set(wall)
        assert isinstance(wall["cell_id"], int) and len(wall["rgb"]) == 3
        assert 0.0 <= wall["saturated_fraction"] <= 1.0
    # Each wall once per engine.
    assert len(doc["walls"]) == len(ENGINES) * len({w["wall"] for w in doc["walls"]})
    truths = doc["ground_truth"]
    assert len(truths) == 4
    total = sum(t["channels_compared"] for t in truths)
    equal = sum(t["channels_equal"] for t in truths)
    assert equal / total >= 0.999 and max(t["max_step_difference"] for t in truths) <= 1


def test_eval_engine_choice_comes_from_the_registry():
    result = run("eval", "--json", "-e", "retail", "-e", "d3d-naive", HALL)
    assert {w["engine"] for w in json.loads(result.stdout)["walls"]} == {"retail", "d3d-naive"}
    bad = run("eval", "-e", "retial", HALL)
    assert bad.exit_code == EXIT_USAGE and "did you mean 'retail'" in flat(bad.stderr)


def test_eval_table_shows_every_engine():
    result = run("eval", HALL)
    assert result.exit_code == EXIT_OK
    for name in ENGINES:
        assert name in result.stdout
    assert "retail bake against the captured vertex colours" in result.stdout


def test_diff_exits_1_when_walls_differ_and_says_why():
    result = run("diff", "--fix-d2", HALL)
    assert result.exit_code == EXIT_FINDINGS
    assert "walls differ" in result.stdout
    doc = json.loads(run("diff", "--json", "--fix-d2", HALL).stdout)
    differ = [w for w in doc["walls"] if w["verdict"] != "matches"]
    assert doc["summary"]["differ"] == len(differ) > 0
    assert all(w["why"] for w in differ)
    assert doc["leaked_set"] is None and all("range" not in w for w in doc["walls"])


def test_an_undetermined_wall_neither_fails_nor_silently_passes_the_gate():
    # acdream before Fix D on the hall: D-2's family spans retail's Y on every wall (its
    # "empty" member is ambient only, 0.2, below every retail wall; bright members pass it)
    result = run("diff", HALL)
    doc = json.loads(run("diff", "--json", HALL).stdout)
    open_ = [w for w in doc["walls"] if w["verdict"] == "undetermined"]
    summary = {k: doc["summary"][k] for k in ("walls", "differ", "undetermined")}
    assert summary == {"walls": 24, "differ": 0, "undetermined": len(open_)} and open_
    assert doc["summary"]["by_cause"][0]["cause"] == "undetermined"
    tolerance = doc["tolerance"]
    for w in open_:
        r = w["range"]
        assert r["min"] - tolerance <= w["a_luminance"] <= r["max"] + tolerance
        assert w["undetermined_by"] == "D-2" and r["min_member"] and r["max_member"]
        assert r["min"] <= w["b_luminance"] <= r["max"]
    assert result.exit_code == EXIT_OK  # no wall differs under every member ...
    assert f"{len(open_)} undetermined (D-2)" in flat(result.stdout)  # ... and the summary says so


def test_diff_leak_pins_one_member_and_lists_the_members_when_wrong():
    pinned = json.loads(run("diff", "--json", "--leak", "empty", HALL).stdout)
    assert pinned["summary"]["undetermined"] == 0 and all("range" not in w for w in pinned["walls"])
    # ambient only: every wall is 0.2 grey, darker than retail wherever a light reaches it
    assert {round(w["b_luminance"], 6) for w in pinned["walls"]} == {0.2}
    bad = run("diff", "--leak", "object:S99", HALL)
    assert bad.exit_code == EXIT_USAGE and "object:S37" in flat(bad.stderr)


def test_diff_of_an_engine_with_itself_matches_everywhere():
    result = run("diff", "--a", "retail", "--b", "retail", HALL)
    assert result.exit_code == EXIT_OK, result.output
    assert "0 of 24 walls differ" in result.stdout


def test_diff_tolerance_loosens_the_gate():
    tight = json.loads(run("diff", "--json", "--b", "acdream-fixd", HALL).stdout)
    # the largest |ΔY| of acdream-fixd on the hall is 18.5 steps, its largest channel offset
    # once brightness matches below 30: at 40 steps every wall matches
    loose = json.loads(run("diff", "--json", "--b", "acdream-fixd", "--tolerance", "40", HALL).stdout)
    assert loose["summary"]["differ"] == 0 < tight["summary"]["differ"]
    assert all(w["verdict"] == "matches" for w in loose["walls"])
    assert tight["tolerance_steps"] == 1.0 and tight["tolerance"] == pytest.approx(1 / 255)


@pytest.mark.parametrize("value,words", [
    ("0.00392156862745098", "looks like a luminance fraction"),
    ("nan", "finite number of 8-bit steps"),
    ("-1", "finite number of 8-bit steps"),
])
def test_diff_tolerance_is_checked_at_the_door(value, words):
    result = run("diff", "--tolerance", value, HALL)
    assert result.exit_code == EXIT_USAGE and words in flat(result.stderr)


def test_fix_switches_change_the_acdream_result():
    base = json.loads(run("diff", "--json", "--b", "acdream", HALL).stdout)
    own_set = json.loads(run("diff", "--json", "--b", "acdream", "--fix-d2", HALL).stdout)
    assert base["walls"] != own_set["walls"]
    assert own_set["leaked_set"] is None
    # D-1 alone: acdream with D-2 fixed and D-1 fixed is acdream-fixd (D-3 and D-4 are
    # fixed by default on the hall: the wrap is kept, and the capture's sun is invalid)
    fixd = json.loads(run("diff", "--json", "--b", "acdream-fixd", HALL).stdout)
    both = json.loads(run("diff", "--json", "--b", "acdream", "--fix-d2", "--fix-d1", HALL).stdout)
    assert [w["b_rgb"] for w in both["walls"]] == [w["b_rgb"] for w in fixd["walls"]]
    # the hall's walls are each reached by at most 8 lights: the design note's 8 by the
    # cell's sphere light them as the whole pool does (tests/test_engines.py tells them apart)
    sphere = json.loads(run("diff", "--json", "--b", "acdream-fixd", "--fixd-set", "sphere8", HALL).stdout)
    assert [w["b_rgb"] for w in sphere["walls"]] == [w["b_rgb"] for w in fixd["walls"]]
    assert run("diff", "--fixd-set", "sphere9", HALL).exit_code == EXIT_USAGE
    d3 = json.loads(run("diff", "--json", "--b", "acdream-fixd", "--no-fix-d3", HALL).stdout)
    assert [w["b_rgb"] for w in d3["walls"]] != [w["b_rgb"] for w in fixd["walls"]]


def test_explain_shows_the_clamps():
    result = run("explain", HALL, "--wall", "c0100/w5", "--engine", "acdream")
    assert result.exit_code == EXIT_OK, result.output
    assert "Σ lights" in result.stdout and "no cap (D-1)" in result.stdout
    assert "the final clamp at 1" in result.stdout
    assert "each light set acdream may read" in flat(result.stdout) and "viewer-x8" in result.stdout
    retail = run("explain", HALL, "--wall", "c0100/w5", "--engine", "retail").stdout
    assert "after its cap" in retail and "trunc(255·E)" in retail
    doc = json.loads(run("explain", "--json", HALL, "--wall", "c0100/w5").stdout)
    assert doc["wall"] == "c0100/w5" and len(doc["vertices"]) == 4


def test_explain_unknown_wall_suggests_one():
    result = run("explain", HALL, "--wall", "c0100/w55")
    assert result.exit_code == EXIT_USAGE and "did you mean" in result.stderr


def test_eval_without_cells_or_lights_is_an_input_error():
    result = run("eval", str(ROOT / "captures" / "fixtures" / "dd-rows.log"))
    assert result.exit_code == EXIT_INPUT and "no cells" in result.stderr
    result = run("eval", "--frame", "6", HALL)  # a minimize_envcell_lighting hit: no lights
    assert result.exit_code == EXIT_INPUT


def test_cells_without_triangles_are_not_a_passing_gate(tmp_path):
    """A log cut off before the triangles: no wall can be compared, so diff must not exit 0
    ("0 of 0 walls differ") but say why, with the parser's own diagnostics."""
    data = (ROOT / "aclight" / "data" / "holtburg-meeting-hall.log").read_bytes()
    cut = tmp_path / "cut.log"
    cut.write_bytes(data[:data.index(b"ACL1 tri ")])
    for command in ("diff", "eval"):
        result = run(command, str(cut))
        assert result.exit_code == EXIT_INPUT, result.output
        assert "no cell with a wall to light" in result.stderr
        assert "triangles missing from the dump" in result.stderr
        assert " 0 of " not in result.stderr  # only what is missing is named


@pytest.mark.parametrize("b", ["acdream-fixd", "d3d-naive", "acdream", "renderdoc"])
def test_no_wall_whose_colour_differs_is_called_matches(b):
    from pathlib import Path

    folder = ROOT / "captures" / "renderdoc"
    spec = f"renderdoc:{folder / 'vs-out.csv'},vsin={folder / 'vs-in.csv'}" if b == "renderdoc" else b
    doc = json.loads(run("diff", "--json", "--b", spec, HALL).stdout)
    tolerance = doc["tolerance_steps"]
    for w in doc["walls"]:
        if w["verdict"] == "matches":
            assert abs(w["delta_luminance"]) * 255 <= tolerance, w["wall"]
            assert max(abs(d) for d in w["delta_rgb_steps"]) <= tolerance + 1e-9, w["wall"]


def test_a_damaged_capture_is_exit_3_not_a_finding(tmp_path):
    # the hall with static slot 0's intensity dword (RenderLight +0x70 LIGHTINFO, +0x5C:
    # dword 51 of the slot's record at 0x008673a8) made a NaN in every dump: unusable
    lines = Path(HALL).read_text(encoding="cp1252").splitlines(keepends=True)
    for k, line in enumerate(lines):
        if line.startswith("ACL1 mem 008673a8 "):
            words = line.split(" ")
            assert words[3 + 51] == "42c80000"  # 100.0, as the hall's torches are
            words[3 + 51] = "7fc00000"
            lines[k] = " ".join(words)
    damaged = tmp_path / "damaged.log"
    damaged.write_text("".join(lines), encoding="cp1252")
    result = run("diff", str(damaged), "--b", "acdream-fixd")
    assert result.exit_code == 3 and "the capture is damaged: 1 light unreadable" in flat(result.stderr)
    assert "c0100/w0" in result.stdout  # the comparison is still shown
    allowed = run("diff", str(damaged), "--b", "acdream-fixd", "--allow-damaged")
    assert allowed.exit_code == 1


@pytest.mark.parametrize("args", [
    ["diff", HALL, "--frame", "99"],
    ["eval", HALL, "--frame", "99"],
    ["explain", HALL, "--wall", "c0100/w0", "--frame", "99"],
    ["diff", HALL, "--diffuse-val", "-1"],
    ["diff", HALL, "--diffuse-val", "nan"],
    ["bench", "parse", "--size-mb", "-5"],
    ["watch", "x.log", "--interval", "0"],
])
def test_out_of_range_options_are_usage_errors(args):
    result = run(*args)
    assert result.exit_code == EXIT_USAGE, (args, result.output)
