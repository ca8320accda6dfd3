"""What keeps `aclight diff hall` quick from a cold start (`aclight bench diff`): each test
names a cost that once was there and checks it stays out."""

from __future__ import annotations

import subprocess
import sys


def run_python(code: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return out.stdout.strip().splitlines()


def test_the_entry_point_imports_with_the_collector_paused_and_runs_with_it_on():
    # the collector walked the imported modules' objects pass after pass (some 15% of a cold
    # diff); they are frozen once imported, and the command itself collects as usual
    code = (
        "import gc, sys, io, contextlib\n"
        "sys.argv = ['aclight', '--version']\n"
        "from aclight.__main__ import main\n"
        "with contextlib.redirect_stdout(io.StringIO()) as text:\n"
        "    try:\n"
        "        main()\n"
        "    except SystemExit as exc:\n"
        "        code = exc.code\n"
        "print(code, text.getvalue().strip())\n"
        "print(gc.isenabled(), gc.get_freeze_count() > 10000)\n"
    )
    ran, gc_state = run_python(code)
    assert ran == "0 aclight 0.1.0"
    assert gc_state == "True True"


def test_the_aclight_script_starts_through_that_entry_point():
    from importlib.metadata import entry_points

    (script,) = [e for e in entry_points(group="console_scripts") if e.name == "aclight"]
    assert script.value == "aclight.__main__:main"


def _same(a, b) -> bool:
    """Equal and of the same type all the way down (NaN equal to NaN)."""
    from pydantic import BaseModel

    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return a == b or (a != a and b != b)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, BaseModel):
        return a is b or (a.model_fields_set == b.model_fields_set and _same(list(a.__dict__.items()),
                                                                               list(b.__dict__.items())))
    return a == b


def _models(x, seen):
    from pydantic import BaseModel

    if isinstance(x, BaseModel):
        if id(x) not in seen:
            seen[id(x)] = x
            for v in x.__dict__.values():
                _models(v, seen)
    elif isinstance(x, (tuple, list)):
        for v in x:
            _models(v, seen)
    elif isinstance(x, dict):
        for v in x.values():
            _models(v, seen)


def test_the_diff_models_built_without_validation_are_what_validation_makes():
    # the diff's walls, ranges, comparisons, places, causes, light refs and diagnostics are
    # made with model_construct: validating them would build seven pydantic schemas and scan
    # every installed distribution for pydantic plugins on each cold start
    from conftest import FIXTURES, ROOT

    from aclight import pipeline
    from aclight.engines import Options

    hall = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")
    runs = [(hall, b, Options(**o)) for b in ("acdream", "acdream-fixd", "d3d-naive")
            for o in ({}, {"leak": "player"}, {"fix_d1": True, "fix_d3": False}, {"fix_d4": False})]
    runs += [(str(p), "acdream", Options()) for p in sorted(FIXTURES.glob("*.log"))]
    seen: dict = {}
    evaluated = 0
    for path, b, options in runs:
        try:
            result = pipeline.diff_capture(path, "retail", b, options)
        except Exception:  # a fixture with nothing to light: its models are checked elsewhere
            continue
        evaluated += 1
        ev = result.evaluated.evaluation
        _models([result.rows, result.causes, list(result.places.values()), ev.diagnostics,
                 ev.lights.refs, ev.lights.skipped, result.evaluated.diagnostics], seen)
    assert evaluated >= 12
    kinds = {type(m).__name__ for m in seen.values()}
    assert {"WallBrightness", "WallRange", "WallComparison", "WallPlace", "Cause", "LightRef",
            "Diagnostic"} <= kinds
    for m in seen.values():
        validated = type(m)(**{k: getattr(m, k) for k in m.model_fields_set})
        assert _same(validated, m), (type(m).__name__, m)


AFTER_A_DIFF_OF_THE_HALL = (
        "import sys, io, contextlib\n"
        "sys.argv = ['aclight', 'diff', 'hall']\n"
        "from aclight.__main__ import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        "        main()\n"
        "    except SystemExit:\n"
        "        pass\n"
)
"""A fresh interpreter's code that runs `aclight diff hall` as the command does, quietly: what
follows it looks at what the diff left behind."""


def test_a_diff_of_the_hall_builds_no_pydantic_schema():
    code = AFTER_A_DIFF_OF_THE_HALL + (
        "from aclight import evaluate, schemas\n"
        "models = [getattr(m, n) for m in (evaluate, schemas) for n in dir(m)]\n"
        "models = [c for c in models if isinstance(c, type) and issubclass(c, schemas.Model)]\n"
        "print(len(models), sorted(c.__name__ for c in models if c.__pydantic_complete__))\n"
    )
    count, built = run_python(code)[-1].split(" ", 1)
    assert int(count) > 15 and built == "[]"


def test_a_command_line_builds_the_command_it_names_alone(monkeypatch):
    from aclight.cli import cli_command

    every = set(cli_command().commands)
    assert {"diff", "eval", "bench", "parse"} <= every
    assert list(cli_command(["diff", "hall"]).commands) == ["diff"]
    assert list(cli_command(["eval", "hall"]).commands) == ["eval"]
    assert list(cli_command(["bench", "diff"]).commands) == ["bench"]
    for args in ([], ["--help"], ["-h", "diff"], ["--version"], ["nosuch"], ["diff_"]):
        assert set(cli_command(args).commands) == every, args
    monkeypatch.setenv("_ACLIGHT_COMPLETE", "complete_bash")  # completion lists every command
    assert set(cli_command(["diff"]).commands) == every


def test_a_command_built_alone_reads_as_in_the_whole_group(monkeypatch):
    from typer.testing import CliRunner

    from aclight.cli import app, cli_command

    for args in (["diff", "-h"], ["eval", "--help"], ["bench", "-h"], ["bench", "diff", "-h"], ["diff"],
                 ["diff", "hall", "--tolerance", "x"], ["explain", "hall"]):
        shown = []
        for command in (cli_command(), cli_command(args)):
            monkeypatch.setattr("typer.testing._get_command", lambda _, c=command: c)
            result = CliRunner().invoke(app, args, env={"COLUMNS": "80"})
            shown.append((result.exit_code, result.output))
        assert shown[0] == shown[1], args
        assert shown[0][1], args


def _all_params(command):
    yield from ((command, p) for p in command.params)
    for sub in getattr(command, "commands", {}).values():
        yield from _all_params(sub)


def test_options_left_as_given_are_what_typers_coercion_makes_of_them():
    # typer builds a pydantic TypeAdapter per option on first use, and the first one imports
    # pydantic's plugin loader (importlib.metadata): a value that is already what the option
    # takes (None, a str for a str, a default float, an enum member) is taken as it is
    from typer._click import Context
    from typer._coercion import build_runtime_param

    from aclight import cli

    samples = [None, "", "1.5", "3", "retail", "pool", "x,y", 1.0, 0.0, 2, True, cli.FixDSet.pool,
               cli.View.eye, ("hall",), ["a", "b"], ("a", 1)]
    root = cli.cli_command()
    quick = kinds = 0
    for command, param in _all_params(root):
        assert isinstance(param._runtime_param, cli._QuickCoercion), (command.name, param.name)
        ctx = Context(command)
        default = param.default if not callable(param.default) else None
        for value in [*samples, default]:
            given = cli._as_given(param.type_descriptor, param, value)
            if given is cli._SLOW:
                continue
            made = build_runtime_param(param.type_descriptor).coerce(value, param=param, ctx=ctx)
            assert type(made) is type(given) and made == given, (command.name, param.name, value)
            quick += 1
        kinds += 1
    assert kinds > 100 and quick > 400


def test_a_diff_of_the_hall_builds_no_typeadapter_and_reads_no_distribution():
    code = AFTER_A_DIFF_OF_THE_HALL + (
        "print(sorted(m for m in ('importlib.metadata', 'pydantic.type_adapter', 'pydantic.plugin._loader')\n"
        "             if m in sys.modules))\n"
    )
    assert run_python(code)[-1] == "[]"
