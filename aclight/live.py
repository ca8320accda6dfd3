"""Following a log that cdb is still writing, and starting cdb to write one.

The log grows in bursts and can end in the middle of a line; the stream decoder keeps the
unfinished line until its end arrives, so a half-written line is never parsed.

Following keeps the newest world_lights dump for the screen (other scripts' hits go to a
status line), waits for a log that does not exist yet, and starts again from the top when
cdb restarts the log under the same name. What it has read goes to a screen as a
``WatchStatus``; drawing it is the report layer's (``report.live``).
"""

from __future__ import annotations

import os
import queue
import sys
import threading
import time
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Protocol

from .errors import InputError
from .parse import FrameStream, capture_of
from .schemas import Capture, Diagnostic, Frame

READ_BYTES = 1 << 20
HEAD_BYTES = 256
"""The first bytes of the log, read again at each poll: a log rewritten from its start
under the same name no longer begins with them."""
CUT_OFF_CODES = frozenset({"truncated", "missing-slot", "missing-field"})
"""What a dump that stops part way leaves behind: its last line unfinished, slots the
counts promise and fields of a slot never reached."""


# -- reading ---------------------------------------------------------------------------------
def _new_stream(source: str) -> FrameStream:
    return FrameStream(None, source)  # type: ignore[arg-type]  # fed, never read


def _identity(st: os.stat_result) -> tuple:
    """Which file this is. The inode (a file index on Windows) and, where the system keeps
    one, the creation time; on Linux st_ctime changes at every write, so it is not used."""
    born = getattr(st, "st_birthtime", None)
    if born is None and sys.platform == "win32":
        born = st.st_ctime
    return st.st_dev, st.st_ino, born


class _LogFile:
    """The log at a path: what was appended since the last read, and whether the file at
    the path is still the one being read."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            self.handle = path.open("rb")
        except OSError as exc:
            raise InputError(f"{path}: cannot be read ({exc.strerror})") from None
        self.identity = _identity(os.fstat(self.handle.fileno()))
        self.offset = 0
        self.head = b""

    def read(self, size: int = READ_BYTES) -> bytes:
        """Up to `size` bytes (-1: all there is)."""
        data = self.handle.read(size)
        if data:
            if len(self.head) < HEAD_BYTES:
                self.head += data[: HEAD_BYTES - len(self.head)]
            self.offset += len(data)
        return data

    def restarted(self) -> bool:
        """Truncated below what was read, replaced by another file (renamed over it, or
        deleted and created again), or rewritten from its start."""
        try:
            st = os.stat(self.path)
        except OSError:
            return False  # gone for now: what was read stands, and a new one is noticed
        if _identity(st) != self.identity or st.st_size < self.offset:
            return True
        if not self.head:
            return False
        self.handle.seek(0)
        now = self.handle.read(len(self.head))
        self.handle.seek(self.offset)
        return now != self.head

    def replaced(self) -> bool:
        try:
            return _identity(os.stat(self.path)) != self.identity
        except OSError:
            return True

    def close(self) -> None:
        self.handle.close()


class _Pipe:
    """Standard input (or any stream that blocks) read by a thread, so that the loop can
    stop at a timeout or Ctrl-C while no data comes."""

    def __init__(self, stream: BinaryIO) -> None:
        self.chunks: queue.Queue[bytes | None] = queue.Queue()
        self.done = False
        self.error: OSError | None = None
        threading.Thread(target=self._pump, args=(stream,), daemon=True, name="aclight-stdin").start()

    def _pump(self, stream: BinaryIO) -> None:
        # A real descriptor is read with os.read: a thread blocked inside the buffered
        # reader would hold its lock, and the interpreter aborts at exit waiting for it.
        try:
            fd = stream.fileno()
        except (AttributeError, OSError, ValueError):
            fd = None
        if fd is not None:
            def read(size: int) -> bytes:
                return os.read(fd, size)
        else:
            read = getattr(stream, "read1", None) or stream.read
        try:
            while data := read(1 << 16):
                self.chunks.put(data)
        except OSError as exc:
            self.error = exc
        except ValueError:  # closed under us
            pass
        finally:
            self.chunks.put(None)

    def read(self, wait: float) -> bytes | None:
        """What arrived within `wait` seconds (b"" if nothing did); None at the end."""
        if self.done:
            return None
        parts: list[bytes] = []
        size = 0
        try:
            item = self.chunks.get(timeout=wait) if wait > 0 else self.chunks.get_nowait()
            while True:
                if item is None:
                    self.done = True
                    break
                parts.append(item)
                size += len(item)
                if size >= READ_BYTES:
                    break
                item = self.chunks.get_nowait()
        except queue.Empty:
            pass
        if parts:
            return b"".join(parts)
        return None if self.done else b""


def _finish(stream: FrameStream) -> tuple[list[Frame], Frame | None, list[Diagnostic], list[Diagnostic]]:
    """End of input: (frames the end completed, the last of them if it was cut off, the
    diagnostics to keep, the ones the cut caused)."""
    before = {id(d) for d in stream.diagnostics}
    tail = stream.finish()
    after = stream.diagnostics
    if not tail:
        return tail, None, after, []
    last = tail[-1]
    caused = [
        d for d in after
        if id(d) not in before and d.code in CUT_OFF_CODES and (d.line is None or d.line >= last.line)
    ]
    if not caused:
        return tail, None, after, []
    caused_ids = {id(d) for d in caused}
    return tail[:-1], last, [d for d in after if id(d) not in caused_ids], caused


def _is_world(frame: Frame) -> bool:
    """A dump of world_lights itself (its counts), not of one light or other state."""
    return bool(frame.lights) and frame.num_static_lights is not None


# -- what a screen shows ------------------------------------------------------------------
@dataclass(frozen=True)
class WatchStatus:
    """What following has read so far, for a screen to show (``report.live.WatchScreen``)."""


    source: str
    state: str = "following"
    shown: Frame | None = None  # the light table's frame
    last: Frame | None = None  # the newest hit, on the status line when it is not `shown`
    frames: int = 0
    earlier: int = 0  # of them, read before the log last restarted
    problems: int = 0
    note: str | None = None
    waited: float | None = None  # seconds waited for the log to appear, while it does not
    wait: float = 0.0


class Screen(Protocol):
    """Where following shows what it has read: entered before the first status, left after
    the last (``report.live.WatchScreen`` draws on a terminal)."""

    def __enter__(self) -> object: ...

    def __exit__(self, *exc: object) -> object: ...

    def update(self, status: WatchStatus, refresh: bool = True) -> None: ...


# -- following -------------------------------------------------------------------------------
class _Follower:
    def __init__(self, source: str, on_frame: Callable[[Frame], None] | None, screen: Screen | None) -> None:
        self.source = source
        self.on_frame = on_frame
        self.screen = screen
        self.stream = _new_stream(source)
        self.frames: list[Frame] = []  # of the log as it is now
        self.earlier = 0
        self.restarts = 0
        self.shown: Frame | None = None
        self.last: Frame | None = None
        self.note: str | None = None
        self.state = "following"
        self.problems: int | None = None  # the capture's count, once it is made

    def status(self, **changes) -> WatchStatus:
        return WatchStatus(
            source=self.source, state=self.state, shown=self.shown, last=self.last,
            frames=self.earlier + len(self.frames), earlier=self.earlier,
            problems=len(self.stream.diagnostics) if self.problems is None else self.problems,
            note=self.note, **changes,
        )

    def draw(self, refresh: bool = True, **changes) -> None:
        if self.screen is not None:
            self.screen.update(self.status(**changes), refresh=refresh)

    def show(self, frame: Frame) -> None:
        if _is_world(frame) or (frame.lights and (self.shown is None or not _is_world(self.shown))):
            self.shown = frame
        self.last = frame

    def take(self, frames: list[Frame]) -> None:
        """Frames completed: counted, handed on, shown."""
        if not frames:
            return
        for frame in frames:
            self.frames.append(frame)
            if self.on_frame is not None:
                self.on_frame(frame)
            self.show(frame)
        if self.restarts:
            self.note = None  # the restarted log has its own frames now
        self.draw()

    def feed(self, data: bytes) -> None:
        self.take(self.stream.feed(data))

    def idle(self) -> None:
        """No new data: a short log's encoding can be settled now."""
        self.take(self.stream.settle())

    def restart(self) -> None:
        """The log began again: the old one's frames stay counted, the new one is read
        from its start."""
        tail, cut, _, _ = _finish(self.stream)
        self.take(tail)
        self.earlier += len(self.frames) + (cut is not None)
        self.frames = []
        self.stream = _new_stream(self.source)
        self.restarts += 1
        times = "" if self.restarts == 1 else f" ({self.restarts} times)"
        self.note = f"log restarted{times}: reading from the start"
        self.draw()

    def end(self) -> Capture:
        tail, cut, kept, caused = _finish(self.stream)
        self.take(tail)
        diagnostics = kept
        if cut is not None:
            self.frames.append(cut)
            if (_is_world(cut) and not (self.shown and _is_world(self.shown))) or (
                self.shown is None and cut.lights
            ):
                self.shown = cut  # as far as it goes: nothing better to show
            if self.last is None:
                self.last = cut
            many = f"{len(caused)} problem{'s' if len(caused) > 1 else ''}"
            if self.shown is None:
                self.note = f"the last dump was cut off (frame {cut.index}); no complete frame to show"
                message = f"{self.note} (aclight parse lists its {many})"
            elif self.shown is cut:
                self.note = f"the last dump was cut off; showing frame {cut.index}"
                message = f"{self.note} as far as it goes (aclight parse lists its {many})"
            else:
                self.note = f"the last dump was cut off; showing frame {self.shown.index}"
                message = f"{self.note} (frame {cut.index} stops part way; aclight parse lists its {many})"
            collapsed = Diagnostic.model_construct(
                line=cut.line, severity="warning", code="cut-off", message=message, light=None
            )
            diagnostics = sorted([*kept, collapsed], key=lambda d: (d.line is None, d.line or 0))
        capture = capture_of(self.stream, self.frames).model_copy(update={"diagnostics": diagnostics})
        self.state = "read"
        self.problems = len(diagnostics)
        self.draw()
        return capture


def _wait_for(path: Path, wait: float, alive: Callable[[], bool], tick: Callable[[float], None]) -> None:
    started = time.monotonic()
    while not path.exists():
        waited = time.monotonic() - started
        if waited > wait or not alive():
            raise InputError(f"{path}: no such file (waited {wait:g} s for it to appear)")
        tick(waited)
        time.sleep(0.05)


def follow(
    log: str,
    screen: Screen | None = None,
    interval: float = 0.2,
    wait: float = 30.0,
    timeout: float | None = None,
    alive: Callable[[], bool] | None = None,
    *,
    on_frame: Callable[[Frame], None] | None = None,
    stdin: BinaryIO | None = None,
    stop: Callable[[int], str | None] | None = None,
    ended: list[str] | None = None,
) -> Capture:
    """Read `log` as it grows until `quit:`, Ctrl-C, `timeout`, or `alive()` turning false.

    `screen` is shown every change (a ``WatchStatus``); None shows nothing (for --json).
    `log` "-" reads standard input (or `stdin`) until its end. A missing log is waited for
    `wait` seconds (then InputError); a log truncated or replaced under the same name is
    read again from its start. `on_frame` gets each completed frame once, as it completes
    (not a dump cut off at the end). `stop`,
    given the count of frames completed, returns a reason to stop or None; `ended`, when
    given, gets why following ended ("quit", "timeout", "writer gone", "end of input",
    "interrupt", or stop's reason).

    Returns the log as it is now (since its last restart); a dump cut off at the end keeps
    its frame, with the problems the cut caused as one `cut-off` warning.
    """
    from_stdin = log == "-"
    source = "<stdin>" if from_stdin else str(Path(log))
    waiting = not from_stdin and not Path(log).exists()
    follower = _Follower(source, on_frame, screen)
    pipe: _Pipe | None = None
    file: _LogFile | None = None
    still = alive or (lambda: True)
    with screen if screen is not None else nullcontext():
        follower.draw(**({"waited": 0.0, "wait": wait} if waiting else {}))
        if from_stdin:
            pipe = _Pipe(stdin if stdin is not None else sys.stdin.buffer)
        else:
            path = Path(log)
            shown_second = [-1]

            def tick(waited: float) -> None:
                if int(waited) != shown_second[0]:
                    shown_second[0] = int(waited)
                    follower.draw(waited=waited, wait=wait)

            try:
                _wait_for(path, wait, still, tick)
            except KeyboardInterrupt:
                raise InputError(f"{path}: no such file (stopped while waiting for it)") from None
            file = _LogFile(path)
            follower.draw()
        started = time.monotonic()
        why = "interrupt"
        try:
            while True:
                if stop is not None:
                    reason = stop(follower.earlier + len(follower.frames))
                    if reason is not None:
                        why = reason
                        break
                if file is not None and file.restarted():
                    if file.replaced():
                        follower.feed(file.read(-1))  # what was written before it went
                    file.close()
                    file = _LogFile(file.path)
                    follower.restart()
                    continue
                data = file.read() if file is not None else pipe.read(interval)  # type: ignore[union-attr]
                if data is None:
                    why = "end of input"
                    break  # the end of standard input
                if data:
                    follower.feed(data)
                    if follower.stream.parser.ended:
                        why = "quit"
                        break
                if timeout is not None and time.monotonic() - started > timeout:
                    why = "timeout"
                    break
                if data:
                    continue
                follower.idle()
                if alive is not None and not alive():
                    # The writer is gone: one last read picks up what it flushed on exit.
                    rest = file.read(-1) if file is not None else pipe.read(0)  # type: ignore[union-attr]
                    if rest:
                        follower.feed(rest)
                    why = "writer gone"
                    break
                if file is not None:
                    time.sleep(interval)
        except KeyboardInterrupt:
            pass
        finally:
            if file is not None:
                file.close()
        if pipe is not None and pipe.error is not None:
            raise InputError(f"<stdin>: read failed ({pipe.error.strerror})")
        if ended is not None:
            ended.append(why)
        return follower.end()
