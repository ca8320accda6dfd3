"""`follow`, the engine of `aclight watch`: a view that keeps the light table, fits the
terminal, waits for the log, notices a restarted log, follows standard input, hands each
frame on as it completes, and says a cut-off dump in one line."""

from __future__ import annotations

import io
import json
import os
import re
import sys
import threading
import time
from types import SimpleNamespace

import pytest
from conftest import ROOT
from rich.console import Console

from aclight.errors import InputError
from aclight.live import follow
from aclight.report.live import WatchScreen
from aclight.parse import read_capture, read_text

HALL = ROOT / "aclight" / "data" / "holtburg-meeting-hall.log"
RECORDS = ROOT / "captures" / "fixtures" / "printf-records.log"  # 5 frames, no quit:
CUT_OFF = ROOT / "captures" / "fixtures" / "cut-off.log"
ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")
HIDDEN = re.compile(
    r"… S\d+–S37 not shown \(\d+ static lights; widen/heighten the terminal or use aclight parse\)"
)


def screen(height: int = 40, width: int = 100) -> tuple[Console, io.StringIO]:
    buffer = io.StringIO()
    return Console(file=buffer, width=width, height=height, force_terminal=True), buffer


def renders(buffer: io.StringIO) -> list[str]:
    """Each screen Live drew, as plain text (a redraw starts by erasing the last one)."""
    parts = (ANSI.sub("", part) for part in buffer.getvalue().split("\x1b[2K"))
    return [part.rstrip("\n") for part in parts if part.strip()]


def lines_of(hall_lines: int, half: bool = False) -> bytes:
    lines = HALL.read_bytes().split(b"\n")
    data = b"\n".join(lines[:hall_lines]) + b"\n"
    return data + lines[hall_lines][:60] if half else data


def writer(path, data: bytes, pieces: int = 40, pause: float = 0.005, mode: str = "wb",
           before: float = 0.0, then=None) -> threading.Thread:
    def write():
        time.sleep(before)
        size = max(1, len(data) // pieces)
        with open(path, mode) as out:
            for start in range(0, len(data), size):
                out.write(data[start : start + size])  # cuts lines in half on purpose
                out.flush()
                time.sleep(pause)
        if then is not None:
            then()

    thread = threading.Thread(target=write, daemon=True)
    thread.start()
    return thread


def test_the_light_table_stays_while_other_hits_update_the_status_line(tmp_path):
    log = tmp_path / "live.log"
    console, buffer = screen(height=70)
    got = []
    thread = writer(log, HALL.read_bytes(), pieces=60)
    capture = follow(str(log), WatchScreen(console), interval=0.01, timeout=10, on_frame=got.append)
    thread.join()
    assert len(capture.frames) == 12 and capture.diagnostics == []
    assert [f.index for f in got] == list(range(12))
    drawn = renders(buffer)
    first = next(i for i, r in enumerate(drawn) if "38 static → bake" in r)
    later = drawn[first:]
    assert all("38 static → bake, 2 dynamic → hardware" in r for r in later)
    assert any("last hit: frame" in r and "minimize_envcell_lighting" in r for r in later)
    assert "last hit: frame 11 — SetStaticLightingVertexColors" in drawn[-1]
    assert "read " in drawn[-1] and "12 frames, 0 problems" in drawn[-1]


def test_a_small_complete_hit_shows_while_following(tmp_path):
    # 3.4 KB: one DrawEnvCell dump ending in `ACL1 end`, then cdb waits at the next break
    small = b"\n".join(RECORDS.read_bytes().split(b"\n")[:20]) + b"\n"
    assert len(small) < 4096
    log = tmp_path / "live.log"
    log.write_bytes(small)
    got = []
    started = time.monotonic()
    capture = follow(str(log), None, interval=0.01, timeout=4, alive=lambda: not got,
                     on_frame=got.append)
    assert time.monotonic() - started < 2  # shown at once, not at the end of input
    assert [len(f.lights) for f in got] == [5]
    assert len(capture.frames) == 1 and capture.diagnostics == []


def restart_then(tmp_path, swap) -> tuple:
    """Follow a log of 5 frames; once they are read, `swap` puts the hall in its place."""
    log = tmp_path / "live.log"
    got, seen = [], threading.Event()
    console, buffer = screen(height=70, width=250)

    def on_frame(frame):
        got.append(frame)
        if len(got) == 5:
            seen.set()

    def second():
        assert seen.wait(5)
        swap(log)

    thread = writer(log, RECORDS.read_bytes(), then=second)
    capture = follow(str(log), WatchScreen(console), interval=0.01, timeout=10, on_frame=on_frame)
    thread.join()
    return capture, got, renders(buffer)


def test_a_truncated_and_rewritten_log_is_read_from_its_start(tmp_path):
    def truncate_and_rewrite(log):
        with open(log, "r+b") as out:
            out.truncate(0)
        time.sleep(0.3)
        writer(log, HALL.read_bytes(), mode="ab").join()

    capture, got, drawn = restart_then(tmp_path, truncate_and_rewrite)
    assert len(got) == 5 + 12
    assert len(capture.frames) == 12 and capture.diagnostics == []  # the log as it is now
    assert capture.frames[0].line == 44
    assert any("log restarted: reading from the start" in r for r in drawn)
    assert "17 frames (5 before the log restarted), 0 problems" in drawn[-1]
    assert "38 static → bake" in drawn[-1]


def test_a_new_file_renamed_over_the_log_is_read_from_its_start(tmp_path):
    def rename_over(log):
        fresh = tmp_path / "fresh.log"
        fresh.write_bytes(HALL.read_bytes())
        os.replace(fresh, log)

    capture, got, drawn = restart_then(tmp_path, rename_over)
    assert len(got) == 5 + 12
    assert len(capture.frames) == 12 and capture.diagnostics == []
    assert any("log restarted: reading from the start" in r for r in drawn)
    assert "17 frames (5 before the log restarted)" in drawn[-1]


@pytest.mark.parametrize("height", [40, 24])
def test_the_table_fits_the_terminal(tmp_path, height):
    log = tmp_path / "live.log"
    console, buffer = screen(height=height)
    writer(log, HALL.read_bytes(), pieces=10).join()
    capture = follow(str(log), WatchScreen(console), interval=0.01, timeout=10)
    assert len(capture.frames) == 12
    drawn = renders(buffer)
    assert all(len(r.split("\n")) <= height for r in drawn)
    last = drawn[-1]
    for shown in ("D0 hardware", "D1 hardware", "S0 bake", "ambient ██ 0.200",
                  "client counts: 38 static, 2 dynamic", "38 static → bake, 2 dynamic → hardware",
                  "12 frames, 0 problems"):
        assert shown in last
    assert HIDDEN.search(last)
    assert "S37 bake" not in last


def test_a_waiting_screen_until_the_log_appears(tmp_path):
    log = tmp_path / "later.log"
    console, buffer = screen(width=400)
    thread = writer(log, HALL.read_bytes(), pieces=5, before=0.4)
    capture = follow(str(log), WatchScreen(console), interval=0.01, wait=5, timeout=10)
    thread.join()
    assert len(capture.frames) == 12
    drawn = renders(buffer)
    assert f"waiting for {log} to appear (0 s) — is cdb writing it with .logopen?" in drawn[0]
    assert "giving up after 5 s" in drawn[0]
    assert "38 static → bake" in drawn[-1]


def test_a_log_that_never_appears_is_an_input_error_after_wait(tmp_path):
    console, buffer = screen(width=400)
    started = time.monotonic()
    with pytest.raises(InputError, match="no such file"):
        follow(str(tmp_path / "never.log"), WatchScreen(console), interval=0.01, wait=0.3)
    assert 0.3 <= time.monotonic() - started < 3
    assert "waiting for" in buffer.getvalue()


def test_standard_input_through_a_pipe_until_its_end(tmp_path):
    read_end, write_end = os.pipe()
    data = RECORDS.read_bytes()

    def write():
        with os.fdopen(write_end, "wb") as out:
            for start in range(0, len(data), 500):
                out.write(data[start : start + 500])
                out.flush()
                time.sleep(0.005)

    thread = threading.Thread(target=write, daemon=True)
    thread.start()
    got = []
    started = time.monotonic()
    with os.fdopen(read_end, "rb") as pipe:
        capture = follow("-", None, interval=0.01, timeout=10, on_frame=got.append,
                         stdin=pipe)
    thread.join()
    assert time.monotonic() - started < 5  # ended at the end of input, not at the timeout
    assert capture.source == "<stdin>"
    expected = read_capture(RECORDS)
    assert [f.model_dump_json() for f in capture.frames] == [f.model_dump_json() for f in expected.frames]
    assert len(got) == 5 and capture.diagnostics == []


def test_dash_reads_sys_stdin(monkeypatch):
    monkeypatch.setattr(sys, "stdin", SimpleNamespace(buffer=io.BytesIO(HALL.read_bytes())))
    console, buffer = screen()
    capture = follow("-", WatchScreen(console), interval=0.01, timeout=10)
    assert len(capture.frames) == 12
    assert "read <stdin>: 12 frames" in renders(buffer)[-1]


def test_json_mode_hands_each_frame_on_once_and_draws_nothing(tmp_path):
    log = tmp_path / "live.log"
    console, buffer = screen()
    documents = []
    thread = writer(log, HALL.read_bytes(), pieces=50)
    capture = follow(str(log), None, interval=0.01, timeout=10,
                     on_frame=lambda frame: documents.append(frame.model_dump_json()))
    thread.join()
    assert buffer.getvalue() == ""
    assert [json.loads(d)["index"] for d in documents] == list(range(12))
    assert documents == [f.model_dump_json() for f in read_capture(HALL).frames]
    assert len(capture.frames) == 12


def test_a_dump_cut_off_at_the_end_is_one_warning(tmp_path):
    log = tmp_path / "live.log"
    data = lines_of(75, half=True)  # in the mem records of the first DrawEnvCell dump
    assert len(read_text(data).diagnostics) > 20  # what a plain parse says of it
    log.write_bytes(data)
    console, buffer = screen()
    got = []
    capture = follow(str(log), WatchScreen(console), interval=0.01, timeout=0.3, on_frame=got.append)
    assert [(d.severity, d.code, d.line) for d in capture.diagnostics] == [("warning", "cut-off", 53)]
    assert capture.diagnostics[0].message.startswith(
        "the last dump was cut off; showing frame 2 as far as it goes"
    )
    assert len(capture.frames) == 3 and len(got) == 2  # the cut frame is not handed on
    assert "the last dump was cut off; showing frame 2" in renders(buffer)[-1]
    assert "1 problem" in renders(buffer)[-1]


def test_ctrl_c_mid_dump_shows_the_last_complete_table(tmp_path):
    log = tmp_path / "live.log"
    log.write_bytes(lines_of(230, half=True))  # in the second DrawEnvCell dump

    def ctrl_c():
        raise KeyboardInterrupt

    console, buffer = screen(height=60)
    capture = follow(str(log), WatchScreen(console), interval=0.01, timeout=5, alive=ctrl_c)
    assert len(capture.diagnostics) == 1
    d = capture.diagnostics[0]
    assert (d.code, d.severity, d.line) == ("cut-off", "warning", 217)
    assert d.message.startswith("the last dump was cut off; showing frame 2 (frame 5 stops part way")
    last = renders(buffer)[-1]
    assert "Frame 2 — DrawEnvCell" in last and "the last dump was cut off; showing frame 2" in last


def test_a_cut_off_dt_log_is_one_warning(tmp_path):
    log = tmp_path / "live.log"
    log.write_bytes(CUT_OFF.read_bytes())
    capture = follow(str(log), None, interval=0.01, timeout=0.3)
    assert [d.code for d in capture.diagnostics] == ["cut-off"]
    assert "showing frame 0 as far as it goes" in capture.diagnostics[0].message
    assert len(capture.frames[0].lights) == 5


@pytest.mark.parametrize("name, cut", [("utf16.log", 3001), ("crlf-ansi.log", 1501), ("dd-rows.log", 777)])
def test_an_idle_short_head_is_decoded_as_the_whole_file_is(tmp_path, name, cut):
    # less than 4096 bytes, then a pause: the encoding is settled from what is there
    source = ROOT / "captures" / "fixtures" / name
    data = source.read_bytes()
    log = tmp_path / name

    def write():
        with open(log, "wb") as out:
            out.write(data[:cut])
            out.flush()
            time.sleep(0.2)
            out.write(data[cut:])

    thread = threading.Thread(target=write, daemon=True)
    thread.start()
    while not log.exists():
        time.sleep(0.01)
    capture = follow(str(log), None, interval=0.01, timeout=10, alive=thread.is_alive)
    expected = read_capture(source)
    assert capture.encoding == expected.encoding
    assert [f.model_dump_json() for f in capture.frames] == [f.model_dump_json() for f in expected.frames]
    assert capture.diagnostics == expected.diagnostics


def test_off_a_terminal_the_last_screen_ends_its_line(tmp_path):
    # rich's Live writes its last screen once off a terminal, with no line end: the error
    # printed next ran on from "giving up after 30 s — Ctrl-C stops"
    from rich.console import Console

    buf = io.StringIO()
    console = Console(file=buf, force_terminal=False, width=200)
    with pytest.raises(InputError):
        follow(str(tmp_path / "never.log"), WatchScreen(console), interval=0.01, wait=0.2)
    console.print("aclight: error: next")
    assert buf.getvalue().splitlines()[-1] == "aclight: error: next"
    assert buf.getvalue().splitlines()[-2].startswith("giving up after")
