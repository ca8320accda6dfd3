"""The fuzz campaign (aclight.fuzz, `aclight fuzz`): a small campaign run here, the checks
shown to fail when they should, and the parser's findings kept as minimal files.

The large campaign is `aclight fuzz --mutants 100000` (README, *Fuzzing*). The cases under
tests/fuzz_cases/ are what it found inside the parser: each is a few-kB capture built from
a fixture (a `base-*.log` beside it is the same capture unbroken, both written by
make_cases.py), and its test states what the parser should do; each pins its fix.
"""

from __future__ import annotations

import io
import json
import math
import struct
import time
from pathlib import Path

import pytest
from conftest import ROOT
from typer.testing import CliRunner

from aclight import fuzz
from aclight.cli import EXIT_FINDINGS, EXIT_OK, app
from aclight.parse import read_text

CASES = ROOT / "tests" / "fuzz_cases"


# ----------------------------------------------------------------------------- a small campaign

SMALL = 20 * len(fuzz.MUTATIONS)  # 20 of each kind: about 10 s on two workers


@pytest.fixture(scope="module")
def small_campaign() -> fuzz.Campaign:
    return fuzz.run_campaign(fuzz.find_targets(), SMALL, seed=0, timeout=10.0, jobs=2, deep_every=8,
                             subprocess_every=0)


PARSER_FAMILIES = ("one-light-extra-token", "one-light-split-word", "one-light-dt-echo-deleted")
"""The mutation kinds whose findings are the parser's (tests/fuzz_cases): its row arithmetic."""


def test_small_campaign_tries_every_kind_on_every_kind_of_input(small_campaign):
    assert sum(small_campaign.tried.values()) == SMALL
    assert set(small_campaign.tried) == set(fuzz.MUTATIONS)
    assert small_campaign.targets["capture"] >= 30 and small_campaign.targets["scene"] >= 1
    # every 8th mutant, and every 16th of the engine-values ones, also ran the commands
    assert SMALL // 10 < small_campaign.deep_runs < SMALL // 6


def test_small_campaign_finds_no_crash_hang_schema_or_exit_failure(small_campaign):
    """No crash, hang, schema or exit failure, whatever the parser's row arithmetic does."""
    unexpected = [f for f in small_campaign.findings.values()
                  if f.check not in ("other-light", "silent") or not f.kind.startswith(PARSER_FAMILIES)]
    assert not unexpected, [f.message for f in unexpected]


def test_small_campaign_finds_nothing(small_campaign):
    assert small_campaign.failures == 0, [f.message for f in small_campaign.findings.values()]


# ----------------------------------------------------------------------------- the machinery


def test_a_mutant_is_made_again_from_its_seed_and_number():
    targets = fuzz.find_targets()
    for index in range(0, 200, 7):
        a, b = fuzz.mutant(targets, 3, index), fuzz.mutant(targets, 3, index)
        assert (a.data, a.what, a.target) == (b.data, b.what, b.target)
    assert any(fuzz.mutant(targets, 3, i).data != fuzz.mutant(targets, 4, i).data for i in range(20))


def test_light_bits_tell_nan_payloads_and_signed_zeros_apart():
    quiet = struct.unpack("<d", struct.pack("<Q", 0x7FF8000000000000))[0]
    other = struct.unpack("<d", struct.pack("<Q", 0x7FF8000000000001))[0]
    assert math.isnan(quiet) and math.isnan(other)
    assert fuzz.light_bits({"x": quiet}) != fuzz.light_bits({"x": other})
    assert fuzz.light_bits({"x": 0.0}) != fuzz.light_bits({"x": -0.0})
    assert fuzz.light_bits({"x": quiet}) == fuzz.light_bits({"x": quiet})


def test_light_lines_give_each_row_to_the_slot_it_lies_in():
    base = CASES / "base-dd.log"
    clean = fuzz.clean_of(fuzz.Target("base-dd.log", "capture", base.read_bytes()))
    lines = base.read_text().split("\n")
    owner = {lines[k].split()[0]: key for k, key in enumerate(clean.lines.owner) if key is not None}
    # 0x008673a8 + 0xDC = 0x00867484: the first light's rows start before it, the second's at it
    assert owner["008673a8"] == owner["00867478"] == (0, "static", 0)
    assert owner["00867484"] == owner["00867554"] == (0, "static", 1)
    assert "008672a0" not in owner  # the world's own fields belong to no light
    assert not clean.lines.echo  # dd commands: a row carries its own address


def confined_mutant(base: str, old: bytes, new: bytes, confined, must_report=False) -> fuzz.Mutant:
    data = (CASES / base).read_bytes()
    assert data.count(old) == 1
    return fuzz.Mutant(0, base, "test", data.replace(old, new), "test", frozenset(confined), must_report)


def test_other_light_check_fails_when_a_light_outside_the_corruption_changes():
    target = fuzz.Target("base-dd.log", "capture", (CASES / "base-dd.log").read_bytes())
    # a value of the second light changed while the first is the one said to be corrupted
    m = confined_mutant("base-dd.log", b"00867544  3f7ae148", b"00867544  3f7ae149", {(0, "static", 0)})
    failures = fuzz._check_confined(m, target, read_text(m.data, "m"))
    assert [f.check for f in failures] == ["other-light"]
    assert "(0, 'static', 1) changed" in failures[0].message
    # the same change, said to be the second light's, is no failure
    m = confined_mutant("base-dd.log", b"00867544  3f7ae148", b"00867544  3f7ae149", {(0, "static", 1)})
    assert fuzz._check_confined(m, target, read_text(m.data, "m")) == []


def test_json_check_fails_on_a_streamed_document_that_is_invalid_or_not_the_models(monkeypatch):
    import aclight.parse

    data = (CASES / "base-dd.log").read_bytes()
    target = fuzz.Target("base-dd.log", "capture", data)
    m = fuzz.Mutant(0, "base-dd.log", "test", data, "test")
    capture = read_text(data, "base-dd.log")
    assert fuzz._check_json(m, target, capture) == []
    real = aclight.parse.write_json

    def writes(text):
        return lambda fs, out, frame=None: out.write(text)

    monkeypatch.setattr(aclight.parse, "write_json", writes('{"source": 1}'))
    assert [f.check for f in fuzz._check_json(m, target, capture)] == ["schema"]
    out = io.StringIO()
    real(aclight.parse.FrameStream(io.BytesIO(data), "base-dd.log"), out)
    assert '"lines":52' in out.getvalue()  # the base's 52 lines, said one too many below
    monkeypatch.setattr(aclight.parse, "write_json", writes(out.getvalue().replace('"lines":52', '"lines":53')))
    assert [f.signature for f in fuzz._check_json(m, target, capture)] == ["schema parse --json differs from the models"]


def test_silent_check_fails_on_a_changed_light_with_no_error_or_warning():
    target = fuzz.Target("base-dd.log", "capture", (CASES / "base-dd.log").read_bytes())
    m = confined_mutant("base-dd.log", b"00867544  3f7ae148", b"00867544  3f7ae149", {(0, "static", 1)},
                        must_report=True)
    failures = fuzz._check_confined(m, target, read_text(m.data, "m"))
    assert [f.check for f in failures] == ["silent"]


def boom_on_breakpoint(original, clean: bytes):
    def read_text(data, source="<text>", on_error="collect"):
        if b"Breakpoint 0 hit" in data and data != clean:
            raise ZeroDivisionError("planted")
        return original(data, source, on_error)

    return read_text


def test_a_crash_is_found_and_minimized_to_the_line_that_causes_it(monkeypatch):
    """A planted bug (read_text raising on one line) is a crash finding whose reproducer is
    cut down to that line alone; the workers are forked, so they see the plant."""
    import aclight.parse

    clean = (CASES / "base-dd.log").read_bytes()
    monkeypatch.setattr(aclight.parse, "read_text", boom_on_breakpoint(aclight.parse.read_text, clean))
    targets = [fuzz.Target("base-dd.log", "capture", clean)]
    campaign = fuzz.run_campaign(targets, 6, seed=1, timeout=10.0, jobs=2, deep_every=0, subprocess_every=0)
    crashes = [f for f in campaign.findings.values() if f.check == "crash"]
    assert crashes and crashes[0].signature.startswith("crash parse ZeroDivisionError")
    assert crashes[0].minimized and crashes[0].reproducer.strip() == b"Breakpoint 0 hit"


def test_a_hang_is_bounded_and_the_campaign_goes_on(monkeypatch):
    """A mutant that never returns costs its time bound twice (the retry), then is a hang;
    the other mutants are still checked by the replacement worker."""
    original = fuzz.check_capture

    def slow_on_3(m, target, deep, sub, workdir):
        if m.index == 3:
            time.sleep(60)
        return original(m, target, deep, sub, workdir)

    monkeypatch.setattr(fuzz, "check_capture", slow_on_3)
    targets = [fuzz.Target("base-dd.log", "capture", (CASES / "base-dd.log").read_bytes())]
    started = time.monotonic()
    campaign = fuzz.run_campaign(targets, 8, seed=0, timeout=0.5, jobs=2, deep_every=0, subprocess_every=0)
    assert time.monotonic() - started < 30
    hangs = [f for f in campaign.findings.values() if f.check == "hang"]
    assert [f.index for f in hangs] == [3]
    assert sum(campaign.tried.values()) == 8


def test_a_sample_runs_the_real_command_and_checks_its_exit():
    targets = [fuzz.Target("base-dd.log", "capture", (CASES / "base-dd.log").read_bytes())]
    campaign = fuzz.run_campaign(targets, 4, seed=0, timeout=10.0, jobs=2, deep_every=2, subprocess_every=2)
    assert campaign.subprocess_runs == 2 and campaign.deep_runs == 2
    assert not [f for f in campaign.findings.values() if f.check in ("crash", "exit", "schema", "hang")]


def test_exit_check_says_a_strict_exit_that_contradicts_the_findings():
    assert fuzz._exit_failures("parse --strict", 0, "", 1)[0].check == "exit"
    assert fuzz._exit_failures("parse", 4, "aclight: internal error", None)[0].check == "exit"
    assert fuzz._exit_failures("parse", 1, "Traceback (most recent call last):", None)[0].check == "crash"
    assert fuzz._exit_failures("parse --strict", 1, "", 1) == []


# ----------------------------------------------------------------------------- the command


def test_fuzz_command_exits_0_with_no_finding_and_1_with_one(monkeypatch, tmp_path):
    def campaign_with(findings: int):
        def run(targets, mutants, **kwargs):
            c = fuzz.Campaign(kwargs["seed"], mutants, kwargs["timeout"], kwargs["jobs"])
            c.tried["byte-flip"] = mutants
            if findings:
                c.failed["byte-flip"] = findings
                c.by_check["crash"] = findings
                c.findings["crash parse X"] = fuzz.Finding("crash", "crash parse X", "parse: X at a.py:1", "byte-flip",
                                                           "t.log", 5, "bits flipped", findings, b"bad\n")
            return c

        return run

    monkeypatch.setattr(fuzz, "run_campaign", campaign_with(0))
    result = CliRunner().invoke(app, ["fuzz", "--mutants", "7", "--json"])
    assert result.exit_code == EXIT_OK, result.output
    assert json.loads(result.stdout)["mutants"] == 7
    monkeypatch.setattr(fuzz, "run_campaign", campaign_with(2))
    result = CliRunner().invoke(app, ["fuzz", "--mutants", "7", "--save", str(tmp_path)])
    assert result.exit_code == EXIT_FINDINGS
    assert "parse: X at a.py:1" in result.stdout
    (saved,) = tmp_path.glob("*.log")
    assert saved.read_bytes() == b"bad\n"
    assert "mutant 5 of seed 0" in saved.with_suffix(".txt").read_text()


def test_fuzz_command_takes_more_inputs_and_refuses_a_missing_one(tmp_path):
    result = CliRunner().invoke(app, ["fuzz", "--mutants", "1", str(tmp_path / "nope.log")])
    assert result.exit_code == 3
    assert "nope.log: no such file" in result.stderr
    extra = tmp_path / "mine.toml"
    extra.write_text((ROOT / "captures/scenes/meeting-hall-annex.toml").read_text())
    names = [t.name for t in fuzz.find_targets([extra])]
    assert any(n.endswith("mine.toml") for n in names)
    assert sum(n.endswith(".toml") for n in names) >= 2


# ----------------------------------------------------------------------------- what it found in the parser


def lights(path: Path) -> tuple:
    capture = read_text(path.read_bytes(), path.name)
    return capture, {(light.list, light.index): light for frame in capture.frames for light in frame.lights}


def reported(capture, key) -> bool:
    return any(d.severity in ("error", "warning") and d.light is not None and (d.light.list, d.light.index) == key
               for d in capture.diagnostics)


def bits(light) -> bytes:
    return fuzz.light_bits(light.model_dump(exclude={"line"}))


# (case, its unbroken base, the light the corruption lies in, what went wrong): the parser
# took these rows at face value until its row arithmetic was rewritten; each now damages
# its own light only, with an error naming it
ROW_CASES = [
    ("dd-extra-token.log", "base-dd.log", ("static", 0),
     "a dd row of 5 dwords where `dd` prints 4: the extra token shifted the row's last two values silently"),
    ("dq-extra-token.log", "base-dq.log", ("static", 0),
     "a dq row of 3 qwords where `dq` prints 2: a value was taken from the extra token silently"),
    ("mem-extra-token.log", "base-mem.log", ("static", 0),
     "an ACL1 mem record of 56 dwords for a 55-dword RenderLight: every field after it shifted silently"),
    ("mem-formfeed-spills-into-next-light.log", "base-mem-reordered.log", ("dynamic", 0),
     "a form feed inside a dword of an ACL1 mem record: 56 tokens, the last landed on the next light's first"
     " dword"),
]


def check_row_case(case: str, base: str, corrupted: tuple[str, int], why: str) -> None:
    clean, before = lights(CASES / base)
    broken, after = lights(CASES / case)
    assert set(after) == set(before)
    for key, light in before.items():
        if key != corrupted:
            assert bits(after[key]) == bits(light), f"{case}: {key} changed ({why})"
    assert reported(broken, corrupted), f"{case}: no error or warning names {corrupted} ({why})"


@pytest.mark.parametrize("case, base, corrupted, why", ROW_CASES, ids=[c[0] for c in ROW_CASES])
def test_parser_row_of_the_wrong_shape_is_reported_and_changes_no_other_light(case, base, corrupted, why):
    check_row_case(case, base, corrupted, why)


@pytest.mark.parametrize("case", ["dd-formfeed-spills-into-next-light.log", "dd-extra-token-in-the-last-row-spills.log"])
def test_parser_dd_fourth_token_in_the_last_row_changes_no_other_light(case):
    """`4080000\f0` (a word split by a form feed) or one token more makes the last row of
    `dd 008673a8 L37` four tokens where it prints three: the fourth is static light 1's
    D3DLIGHT9 Type, dumped before it. It landed there with only a d3d-mismatch warning
    until main's da0390b. (Found in bad-not-a-number.log, where the spilled dword filled a
    field the next light's own dump had left unreadable.)"""
    check_row_case(case, "base-dd-reordered.log", ("static", 0), "the row's fourth token is the next light's")


def test_parser_mem_formfeed_in_a_dword_shifts_no_field():
    """Dword 30 of the record (+0x78: the light frame's qx) is cut in two. It used to shift
    position, colour, intensity, falloff, cone and distance by one word; now each field is
    either as captured or unreadable (None), and an error names the light."""
    _, before = lights(CASES / "base-mem.log")
    broken, after = lights(CASES / "mem-formfeed-in-a-dword.log")
    a, b = before[("static", 0)], after[("static", 0)]
    assert reported(broken, ("static", 0))
    for name in ("position", "orientation", "color", "intensity", "falloff", "cone_angle", "distance_sq"):
        assert getattr(b, name) in (getattr(a, name), None), name
    for key in before:
        if key != ("static", 0):
            assert bits(after[key]) == bits(before[key])


def test_parser_em_dash_in_a_dd_word_is_reported_though_a_dt_dump_follows():
    """`00000—000` in the first light's dd row (+0x64, its D3DLIGHT9 Phi) is no number: the light
    then takes that field from the dt dump after it and stops being exact, and a warning
    (damaged-dump) names the refused token (with no dt after it, a not-a-number error)."""
    _, before = lights(CASES / "base-dd-then-dt.log")
    broken, after = lights(CASES / "dd-em-dash-in-a-word-then-dt.log")
    assert before[("static", 0)].exact and not after[("static", 0)].exact
    assert reported(broken, ("static", 0))


def test_parser_dt_member_line_repeated_with_lone_crs_is_no_crash():
    """Found as a 65 kB line (one dt member repeated, each ending in a lone CR) and cut down
    by the campaign's minimizer and by hand to 25 lines, 4 repeats: IndexError in
    ``dt._read`` until main's da0390b. Written as found, not by make_cases.py."""
    capture = read_text((CASES / "dt-lone-cr-repeated-member.log").read_bytes(), "dt-lone-cr-repeated-member.log")
    assert capture.frames is not None


def test_parser_dt_echo_deleted_never_writes_into_the_previous_light():
    """Without `dt acclient!RenderLight 00867484 -r3`, light 1's members follow light 0's
    dump: light 1 is missing (said), and light 0 keeps its values or is named as damaged."""
    _, before = lights(CASES / "base-dt.log")
    broken, after = lights(CASES / "dt-echo-deleted.log")
    s0 = ("static", 0)
    assert bits(after[s0]) == bits(before[s0]) or reported(broken, s0)


# ----------------------------------------------------------------------------- what it found outside the parser

RECORDS = ROOT / "captures" / "fixtures" / "printf-records.log"


def run_aclight(*args: str):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "aclight", *args], capture_output=True, text=True, timeout=120)


def with_dword(tmp_path, old: str, new: str) -> Path:
    text = RECORDS.read_text(encoding="utf-8")
    assert text.count(old) == 1
    path = tmp_path / "hostile.log"
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


@pytest.mark.parametrize("old, new", [
    # a vertex at x = FLT_MAX: the wall grouping's weld keys overflowed their cast
    ("ACL1 vtx a9b40105 00000000 c0000000", "ACL1 vtx a9b40105 00000000 7f7fffff"),
    # a vertex at z = infinity: the cell-to-landblock transform and the face normals multiplied inf by 0
    ("ACL1 vtx a9b40105 00000000 c0000000 c0000000 00000000", "ACL1 vtx a9b40105 00000000 c0000000 c0000000 7f800000"),
], ids=["vertex-at-float32-max", "vertex-at-infinity"])
def test_hostile_float_in_a_cell_prints_no_runtime_warning(tmp_path, old, new):
    """numpy printed two lines of its source per operation on stderr (RuntimeWarning), beside
    aclight's one-line messages; every line on stderr is aclight's own now."""
    path = with_dword(tmp_path, old, new)
    for command in (["diff", str(path)], ["eval", str(path)], ["parse", "--strict", str(path)]):
        done = run_aclight(*command)
        assert done.returncode in (0, 1, 3), done.stderr
        assert "Warning" not in done.stderr, done.stderr
    debug = run_aclight("diff", str(path), "--debug")  # --debug keeps them, for whoever looks into it
    assert "RuntimeWarning" in debug.stderr
