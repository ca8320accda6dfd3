"""`aclight watch` on a growing log and `aclight capture` with a stand-in cdb."""

from __future__ import annotations

import json
import shutil
import stat
import sys
import threading
import time

from conftest import ROOT
from typer.testing import CliRunner

from aclight.cli import EXIT_FINDINGS, EXIT_INPUT, EXIT_OK, app
from aclight.scripts import get_script
from aclight.capture import cdb_argv

HALL = ROOT / "aclight" / "data" / "holtburg-meeting-hall.log"
runner = CliRunner()


def flat(text: str) -> str:
    return " ".join(text.split())


def grow(path, data: bytes, pieces: int = 30, pause: float = 0.01) -> threading.Thread:
    def write():
        size = max(1, len(data) // pieces)
        with open(path, "wb") as out:
            for start in range(0, len(data), size):
                out.write(data[start : start + size])  # cuts lines in half on purpose
                out.flush()
                time.sleep(pause)

    thread = threading.Thread(target=write)
    thread.start()
    return thread


def test_watch_follows_a_growing_log_until_quit(tmp_path):
    log = tmp_path / "live.log"
    writer = grow(log, HALL.read_bytes())
    result = runner.invoke(app, ["watch", str(log), "--interval", "0.01", "--timeout", "20"])
    writer.join()
    assert result.exit_code == EXIT_OK, result.output
    assert "38 static → bake, 2 dynamic → hardware" in result.stdout
    assert "12 frames" in result.stdout
    assert result.stderr == ""  # half-written lines were never parsed as broken ones


def test_watch_stops_at_timeout_on_a_log_that_never_ends(tmp_path):
    log = tmp_path / "live.log"
    data = HALL.read_bytes()
    log.write_bytes(data[: len(data) // 2])
    started = time.monotonic()
    result = runner.invoke(app, ["watch", str(log), "--interval", "0.01", "--timeout", "0.5"])
    assert result.exit_code == EXIT_OK
    assert time.monotonic() - started < 10


def test_watch_without_a_log_is_exit_3(tmp_path):
    result = runner.invoke(app, ["watch", str(tmp_path / "none.log"), "--wait", "0.1"])
    assert result.exit_code == EXIT_INPUT
    assert "no such file" in result.stderr


def fake_cdb(tmp_path):
    target = tmp_path / "cdb"
    shutil.copy(ROOT / "tests" / "fake_cdb.py", target)
    text = target.read_text()
    target.write_text(f"#!{sys.executable}\n" + text.split("\n", 1)[1])
    target.chmod(target.stat().st_mode | stat.S_IXUSR)
    return target


def stand_in(tmp_path, monkeypatch, mode: str):
    cdb = fake_cdb(tmp_path)
    monkeypatch.setenv("FAKE_CDB_ARGV", str(tmp_path / "argv.json"))
    monkeypatch.setenv("FAKE_CDB_STDIN", str(tmp_path / "stdin.json"))
    monkeypatch.setenv("FAKE_CDB_SOURCE", str(HALL))
    monkeypatch.setenv("FAKE_CDB_MODE", mode)
    return cdb


def capture(cdb, log, *more):
    return runner.invoke(app, ["capture", "--pid", "4242", "--cdb", str(cdb), "--out", str(log),
                               "--interval", "0.01", *more])


def test_capture_runs_the_scripts_then_g_with_an_argument_list(tmp_path, monkeypatch):
    cdb = stand_in(tmp_path, monkeypatch, "replay")
    log = tmp_path / "session; rm -rf x.log"  # a shell would split this; a list does not
    result = capture(cdb, log, "--script", "world_lights", "--script", "hardware_lights")
    assert result.exit_code == EXIT_OK, result.output
    argv = json.loads((tmp_path / "argv.json").read_text())
    scripts = [get_script("world_lights").path, get_script("hardware_lights").path]
    assert argv == cdb_argv(str(cdb), 4242, scripts, str(log))[1:]
    assert argv[:4] == ["-p", "4242", "-logo", str(log)]
    assert argv[5] == f"$$><{scripts[0]};$$><{scripts[1]};g"  # the client runs on after the scripts
    assert "38 static → bake, 2 dynamic → hardware" in result.stdout
    assert "cdb: Microsoft (R) Windows Debugger" in result.output  # cdb's own words are shown
    assert "exited with code" not in result.output


def test_capture_detaches_after_n_frames_and_the_client_lives_on(tmp_path, monkeypatch):
    cdb = stand_in(tmp_path, monkeypatch, "interactive")
    result = capture(cdb, tmp_path / "s.log", "--frames", "2")
    assert result.exit_code == EXIT_OK, result.output
    sent = json.loads((tmp_path / "stdin.json").read_text())
    assert sent == ["bc *", "qd"]  # breakpoints cleared, then quit *and detach*; never `q`
    assert "cdb detached; the client keeps running" in flat(result.stderr)
    assert "ended" not in result.stderr


def test_capture_detaches_after_t_seconds(tmp_path, monkeypatch):
    cdb = stand_in(tmp_path, monkeypatch, "interactive")
    result = capture(cdb, tmp_path / "s.log", "--seconds", "1.5")
    assert result.exit_code == EXIT_OK, result.output
    assert json.loads((tmp_path / "stdin.json").read_text())[-1] == "qd"
    assert "stopped after 1.5 s" in flat(result.stderr)


def test_a_cdb_that_does_not_answer_is_ended_and_says_so(tmp_path, monkeypatch):
    import aclight.capture as session

    monkeypatch.setattr(session, "DETACH_WAIT", 0.5)
    cdb = stand_in(tmp_path, monkeypatch, "hang")
    result = capture(cdb, tmp_path / "s.log", "--frames", "1")
    assert result.exit_code == EXIT_FINDINGS
    assert "did not answer the break-in and was ended" in flat(result.stderr)


def test_a_cdb_that_writes_no_log_is_given_up_on_at_seconds(tmp_path, monkeypatch):
    # --seconds bounds the whole session: a cdb stuck before writing its log was waited
    # for the full attach wait (30 s) whatever --seconds said
    import aclight.capture as session

    assert session.ATTACH_WAIT >= 30
    cdb = stand_in(tmp_path, monkeypatch, "stuck")
    started = time.monotonic()
    result = capture(cdb, tmp_path / "s.log", "--seconds", "1")
    assert time.monotonic() - started < 10
    assert result.exit_code == EXIT_INPUT, result.output
    said = flat(result.stderr)
    assert "waited 1 s for it to appear" in said and "cdb did not start the capture" in said


def test_a_cdb_that_cannot_attach_is_reported_in_its_own_words(tmp_path, monkeypatch):
    cdb = stand_in(tmp_path, monkeypatch, "attach-fail")
    result = capture(cdb, tmp_path / "s.log")
    assert result.exit_code == EXIT_INPUT
    assert "Cannot debug pid 4242, Win32 error 0n87" in result.stderr
    assert "cdb exited with code 1 before writing" in flat(result.stderr) and "waited" not in result.stderr
    assert "0 frames" not in result.output and "Traceback" not in result.output


def test_cdb_error_lines_are_diagnostics_and_a_non_zero_exit(tmp_path, monkeypatch):
    cdb = stand_in(tmp_path, monkeypatch, "errors")
    result = capture(cdb, tmp_path / "s.log", "--frames", "1")
    assert result.exit_code == EXIT_FINDINGS, result.output
    assert "[cdb-syntax-error]" in result.stderr and "[cdb-unresolved]" in result.stderr


def test_a_cdb_that_dies_mid_capture_is_exit_3(tmp_path, monkeypatch):
    cdb = stand_in(tmp_path, monkeypatch, "die")
    result = capture(cdb, tmp_path / "s.log")
    assert result.exit_code == EXIT_INPUT
    assert "cdb exited with code 3" in flat(result.stderr)


def test_a_cdb_that_fails_while_detaching_is_not_called_detached(tmp_path, monkeypatch):
    # found by hand: the stand-in that dies answers the break-in by exiting 3, which was
    # reported as "cdb detached; the client keeps running" and exit 0
    cdb = stand_in(tmp_path, monkeypatch, "die")
    result = capture(cdb, tmp_path / "s.log", "--frames", "2")
    assert result.exit_code == EXIT_INPUT
    assert "detached" not in result.stderr and "cdb exited with code 3" in flat(result.stderr)


def test_capture_with_a_missing_cdb_is_a_usage_error(tmp_path):
    result = runner.invoke(
        app, ["capture", "--pid", "1", "--cdb", str(tmp_path / "nope"), "--out", str(tmp_path / "l")]
    )
    assert result.exit_code == 2
    assert "not found" in result.stderr


def test_capture_with_a_directory_or_a_file_that_cannot_run_is_a_usage_error(tmp_path):
    plain = tmp_path / "cdb.exe"
    plain.write_text("not a program")
    for cdb, words in ((tmp_path, "is a directory"), (plain, "not executable")):
        result = runner.invoke(app, ["capture", "--pid", "1", "--cdb", str(cdb), "--out", str(tmp_path / "l")])
        assert result.exit_code == 2 and words in result.stderr and "Traceback" not in result.output


def test_capture_with_an_unknown_script_names_the_valid_ones(tmp_path):
    result = runner.invoke(app, ["capture", "--pid", "1", "--script", "world_light"])
    assert result.exit_code == 2
    assert "did you mean 'world_lights'" in result.stderr


def test_capture_out_a_directory_is_a_usage_error(tmp_path, monkeypatch):
    cdb = stand_in(tmp_path, monkeypatch, "replay")
    result = capture(cdb, tmp_path)
    assert result.exit_code == 2 and "is a directory" in result.stderr
