"""Driving cdb against the live client: attach, run the capture scripts, let the client
run, then break in, clear the breakpoints and detach so the client keeps running. No
printing: what cdb says is handed to a callback, and the outcome comes back as data.

cdb's own rules this follows (Microsoft's debugger documentation):

- ``-c "cmd1;cmd2"`` runs commands once attached; ``$$><file`` runs a script as one
  command block and, unlike ``$<`` and ``$><``, may be followed by ``;`` and more commands.
- ``g`` resumes the target; while it runs, cdb reads no commands. Ctrl+Break (or Ctrl+C)
  sent to cdb's console breaks in, and cdb prompts again.
- ``bc *`` clears every breakpoint; ``qd`` ends the session and *detaches*, so the client
  lives on (``q`` would end the client with it).

Stopping: on Ctrl-C, ``frames`` dumps or ``seconds``, the break-in is sent (Windows: a
``CTRL_BREAK_EVENT`` to cdb's own process group; elsewhere SIGINT, for stand-ins), then
``bc *`` and ``qd`` on cdb's standard input; only if cdb has not exited ``DETACH_WAIT``
seconds later is it ended, and the result says so.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .errors import AclightError, InputError
from .schemas import Capture, Diagnostic

DETACH_WAIT = 10.0
"""Seconds cdb gets to break in and detach before it is ended: a break-in answers within
a second on a responsive machine; ten covers a loaded one loading symbols."""

ATTACH_WAIT = 30.0
"""Seconds to wait for cdb to create its log before giving up (symbol loading first)."""

CDB_ERRORS = (
    ("attach-failed", re.compile(r"Cannot debug pid|Win32 error 0n\d+|Could not attach|Unable to attach", re.I)),
    ("cdb-syntax-error", re.compile(r"\bSyntax error\b", re.I)),
    ("cdb-unresolved", re.compile(r"Couldn't resolve error at|Unable to resolve|Bp expression .* could not be resolved", re.I)),
    ("cdb-memory-error", re.compile(r"Memory access error", re.I)),
    ("cdb-breakpoint-error", re.compile(r"Unable to insert breakpoint|Couldn't set breakpoint|Unable to set breakpoint", re.I)),
)
"""What cdb prints when something went wrong, as diagnostic codes. Each is an error:
a capture that printed one is not what its scripts meant to capture."""


class CaptureSetupError(AclightError):
    """cdb cannot be started: not found, a directory, not executable."""


class CaptureNoLog(AclightError):
    """cdb ended before it wrote the log (it could not attach, or failed at once)."""


@dataclass
class CaptureRun:
    """What a capture session did.

    cdb_lines   : every line cdb printed on its output.
    problems    : diagnostics from cdb's own words (attach failures, script errors).
    detached    : cdb detached (``qd``) and the client keeps running.
    ended       : cdb did not answer and was ended (the client may have gone with it).
    exit_code   : cdb's exit code (None if it never started).
    stopped_by  : "frames", "seconds", "interrupt", "cdb exited".
    capture     : the log as parsed.
    """

    cdb_lines: list[str] = field(default_factory=list)
    problems: list[Diagnostic] = field(default_factory=list)
    detached: bool = False
    ended: bool = False
    exit_code: int | None = None
    stopped_by: str = ""
    capture: Capture | None = None


def check_cdb(cdb: str) -> str:
    """The cdb to run: found on PATH or at the given path, a file, executable. Raises
    ``CaptureSetupError`` with one line otherwise."""
    import shutil

    path = Path(cdb)
    if path.is_dir():
        raise CaptureSetupError(f"--cdb {cdb}: is a directory; give the path of cdb.exe itself")
    found = shutil.which(cdb) if not path.parent.parts else (str(path) if path.exists() else None)
    if found is None:
        if path.exists():
            raise CaptureSetupError(f"--cdb {cdb}: not executable (no run permission)")
        raise CaptureSetupError(
            f"--cdb {cdb}: not found; install the Debugging Tools for Windows and pass --cdb PATH\\cdb.exe"
        )
    if not os.access(found, os.X_OK):
        raise CaptureSetupError(f"--cdb {cdb}: not executable (no run permission)")
    return found


def cdb_argv(cdb: str, pid: int, scripts: Sequence[Path], log: str) -> list[str]:
    """cdb attached to ``pid``, logging to ``log``: each script once, then ``g``."""
    commands = ";".join([*(f"$$><{s}" for s in scripts), "g"])
    return [cdb, "-p", str(pid), "-logo", log, "-c", commands]


def scan(lines: Sequence[str], source: str) -> list[Diagnostic]:
    """cdb's own error lines among ``lines`` (1-based line numbers of ``source``)."""
    found = []
    for number, line in enumerate(lines, 1):
        for code, pattern in CDB_ERRORS:
            if pattern.search(line):
                text = line.strip()
                text = text if len(text) <= 120 else text[:117] + "..."
                found.append(Diagnostic(line=number, severity="error", code=code,
                                        message=f"cdb says: {text}"))
                break
    return found


def _break_in(process: subprocess.Popen) -> None:
    if sys.platform == "win32":  # pragma: no cover - exercised on Windows only
        process.send_signal(signal.CTRL_BREAK_EVENT)
    else:
        process.send_signal(signal.SIGINT)


def run(
    cdb: str,
    pid: int,
    scripts: Sequence[Path],
    log: str,
    follow: Callable[..., Capture],
    *,
    frames: int | None = None,
    seconds: float | None = None,
    on_line: Callable[[str], None] = lambda line: None,
) -> CaptureRun:
    """Attach cdb, follow its log with ``follow(log, alive=..., stop=...)`` until a stop
    condition, then detach. ``on_line`` gets each line cdb prints, as it prints it."""
    exe = check_cdb(cdb)
    result = CaptureRun()
    if Path(log).is_dir():
        raise CaptureSetupError(f"--out {log}: is a directory; give the log file to write")
    try:
        Path(log).unlink(missing_ok=True)
    except OSError as exc:
        raise CaptureSetupError(f"--out {log}: cannot be replaced ({exc.strerror or exc})") from None
    flags = subprocess.CREATE_NEW_PROCESS_GROUP if sys.platform == "win32" else 0  # type: ignore[attr-defined]
    try:
        process = subprocess.Popen(
            cdb_argv(exe, pid, scripts, log), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, creationflags=flags, text=True, encoding="cp1252", errors="replace",
            bufsize=1,
        )
    except OSError as exc:
        raise CaptureSetupError(f"--cdb {cdb}: cannot be started ({exc.strerror or exc})") from None

    def pump() -> None:
        assert process.stdout is not None
        for line in process.stdout:
            line = line.rstrip("\r\n")
            result.cdb_lines.append(line)
            on_line(line)

    reader = threading.Thread(target=pump, daemon=True)
    reader.start()
    started = time.monotonic()

    def stop(frame_count: int) -> str | None:
        if frames is not None and frame_count >= frames:
            return "frames"
        if seconds is not None and time.monotonic() - started >= seconds:
            return "seconds"
        return None

    try:
        result.capture, result.stopped_by = follow(log, alive=lambda: process.poll() is None, stop=stop)
    except KeyboardInterrupt:
        result.stopped_by = "interrupt"
    except InputError:
        if process.poll() is None:
            raise
        reader.join(timeout=2.0)
        raise CaptureNoLog(f"cdb exited with code {process.returncode} before writing {log}") from None
    finally:
        if process.poll() is None:
            _detach(process, result)
        else:
            result.stopped_by = result.stopped_by or "cdb exited"
        result.exit_code = process.wait()
        reader.join(timeout=2.0)
    result.problems = scan(result.cdb_lines, "cdb output")
    return result


def _detach(process: subprocess.Popen, result: CaptureRun) -> None:
    """Break in, clear the breakpoints, detach; end cdb only if it does not answer."""
    try:
        _break_in(process)
        time.sleep(0.2)
        assert process.stdin is not None
        process.stdin.write("bc *\nqd\n")
        process.stdin.flush()
    except (OSError, ValueError):
        pass
    try:
        # qd ends cdb with 0; any other code is cdb failing on the way out, not a detach
        result.detached = process.wait(timeout=DETACH_WAIT) == 0
    except subprocess.TimeoutExpired:
        process.kill()
        result.ended = True
