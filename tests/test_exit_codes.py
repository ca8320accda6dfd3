"""Every exit code the README's "Exit codes" table documents, for every command it names:
0 done, 1 findings, 2 usage, 3 unreadable input, 4 internal error. Run through
``aclight.cli.main`` (the console script), so usage errors take the same path as on a
terminal."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import FIXTURES, ROOT

from aclight import cli

HALL = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")
LIGHTS_ONLY = str(FIXTURES / "dt-renderlight-r2.log")  # lights, no cell geometry
NAN_LIGHTS = str(FIXTURES / "bad-nan-old.log")


def exit_code(monkeypatch, capsys, *args) -> tuple[int, str]:
    monkeypatch.setattr(sys, "argv", ["aclight", *map(str, args)])
    with pytest.raises(SystemExit) as info:
        cli.main()
    err = capsys.readouterr().err
    return info.value.code, err


@pytest.fixture
def empty_log(tmp_path):
    path = tmp_path / "empty.log"
    path.write_text("0:000> g\nnothing that aclight reads\n", encoding="ascii")
    return str(path)


def evaluating(*extra):
    """The commands that evaluate a capture, each with what it needs besides the capture."""
    return [("eval", *extra), ("diff", *extra), ("explain", "--wall", "c0100/w0", *extra)]


@pytest.mark.parametrize("args", [
    ("parse", HALL), ("parse", NAN_LIGHTS), ("eval", HALL), ("diff", HALL), ("diff", HALL, HALL),
    ("explain", HALL, "--wall", "c0100/w0"), ("scripts",), ("schema", "--check", "--directory", ROOT / "schemas"),
])
def test_0_done(monkeypatch, capsys, args):
    # parse without --strict is 0 even with diagnostics (bad-nan-old has five errors)
    assert exit_code(monkeypatch, capsys, *args)[0] == 0


def test_0_render(monkeypatch, capsys, tmp_path):
    assert exit_code(monkeypatch, capsys, "render", HALL, "--out", tmp_path / "hall.png")[0] == 0


@pytest.mark.parametrize("args", [
    ("parse", "--strict", NAN_LIGHTS),  # errors found
    ("diff", HALL, "--b", "acdream-fixd"),  # walls that differ under every scenario
    ("diff", HALL, LIGHTS_ONLY),  # two captures whose lights differ
])
def test_1_findings(monkeypatch, capsys, args):
    assert exit_code(monkeypatch, capsys, *args)[0] == 1


@pytest.mark.parametrize("args", [
    ("parse", HALL, "--bogus"), ("eval", HALL, "--bogus"), ("diff", HALL, "--bogus"),
    ("eval", HALL, "--engine", "retial"), ("diff", HALL, "--b", "nope"), ("explain", HALL, "--wall", "c0100/w0",
                                                                            "--engine", "nope"),
    ("explain", HALL, "--wall", "c9999/w0"),
    ("parse", HALL, "--frame", "99"), ("eval", HALL, "--frame", "99"), ("diff", HALL, "--frame", "99"),
    ("diff", HALL, HALL, "--frame", "99"), ("explain", HALL, "--wall", "c0100/w0", "--frame", "-99"),
    ("render", HALL, "--out", "x.png", "--frame", "99"),
    ("diff", HALL, "--tolerance", "nan"), ("eval", HALL, "--diffuse-val", "-1"),
])
def test_2_usage(monkeypatch, capsys, args):
    code, err = exit_code(monkeypatch, capsys, *args)
    assert code == 2 and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("command", [("parse",), *evaluating(), ("render", "--out", "x.png")])
@pytest.mark.parametrize("what", ["missing", "directory", "no dump"])
def test_3_unreadable_input(monkeypatch, capsys, tmp_path, empty_log, command, what):
    capture = {"missing": tmp_path / "no.log", "directory": tmp_path, "no dump": empty_log}[what]
    code, err = exit_code(monkeypatch, capsys, command[0], capture, *command[1:])
    assert code == 3 and err.startswith("aclight: error:") and "Traceback" not in err


@pytest.mark.parametrize("what", ["missing", "directory", "no dump"])
def test_3_unreadable_second_capture(monkeypatch, capsys, tmp_path, empty_log, what):
    capture = {"missing": tmp_path / "no.log", "directory": tmp_path, "no dump": empty_log}[what]
    assert exit_code(monkeypatch, capsys, "diff", HALL, capture)[0] == 3


@pytest.mark.parametrize("command", evaluating())
def test_3_no_cell_whose_walls_can_be_lit(monkeypatch, capsys, command):
    code, err = exit_code(monkeypatch, capsys, command[0], LIGHTS_ONLY, *command[1:])
    assert code == 3 and "no cells to light" in err


@pytest.mark.parametrize("command", ["eval", "diff", "explain", "render"])
def test_4_internal_error(monkeypatch, capsys, command, tmp_path):
    from aclight import pipeline

    def broken(*a, **k):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(pipeline, "evaluate_capture", broken)
    args = {"explain": ("--wall", "c0100/w0"), "render": ("--out", tmp_path / "x.png")}.get(command, ())
    code, err = exit_code(monkeypatch, capsys, command, HALL, *args)
    assert code == 4 and err.startswith("aclight: internal error: ZeroDivisionError: a bug")


def test_a_diff_of_the_hall_loads_no_module_it_does_not_need():
    # numpy.ma (pulled in by a plain np.unique), numba and matplotlib each cost a share of a
    # cold start that `aclight diff hall` must keep under half a second; so did numpy.random
    # (the row hash of a reader that groups rows) and capdiff (the two-capture diff's)
    code = (
        "import sys, io, contextlib\n"
        "from aclight import cli\n"
        "sys.argv = ['aclight', 'diff', 'hall']\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        "        cli.main()\n"
        "    except SystemExit:\n"
        "        pass\n"
        "print(sorted(m for m in ('numpy.ma', 'numba', 'matplotlib', 'numpy.random', 'aclight.capdiff')\n"
        "             if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"
