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
