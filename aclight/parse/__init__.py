"""cdb text -> schemas. `read_capture` for a whole file, `iter_frames` to stream one."""

from __future__ import annotations

import io
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO, TextIO

import numpy as np

from ..classify import D3DState, check_d3d, check_d3d_state, check_hardware_slots
from ..errors import InputError, OnError, input_error
from ..schemas import Capture, Diagnostic, Frame
from .jsonout import JsonWriter
from .stream import CaptureParser, FrameData
from .text import CHUNK_BYTES, Decoder

__all__ = [
    "CaptureParser", "FrameStream", "capture_of", "open_capture", "read_capture", "read_text", "write_json",
]


class FrameStream:
    """Frames of one capture as they are read, classified; diagnostics as they come."""

    def __init__(self, stream: BinaryIO, source: str, on_error: OnError | str = OnError.COLLECT, bulk: bool = True) -> None:
        self.stream = stream
        self.source = source
        self.parser = CaptureParser(source, on_error=on_error, bulk=bulk)
        self.parser.batch_hook = self._check_columns
        self.decoder = Decoder()

    @property
    def diagnostics(self) -> list[Diagnostic]:
        return sorted(self.parser.diagnostics, key=lambda d: (d.line is None, d.line or 0))

    @property
    def encoding(self) -> str:
        return self.decoder.encoding or "utf-8"

    @property
    def lines(self) -> int:
        """Lines read so far, a cut-off last line included."""
        return self.parser.lines + (1 if self.decoder.partial.strip() else 0)

    def _checked(self, frames: list[FrameData]) -> list[FrameData]:
        """Check the lights decoded field by field, and the hardware slots, as frames arrive.

        Plain lights were checked by `_check_columns`, a batch at a time; static lights
        only when a D3DLIGHT9 was captured configured (a baked light normally has an
        all-zero one), so the common case costs one array test.
        """
        for frame in frames:
            world = frame.world
            if world is not None:
                for light in world.fallback:
                    self._keep(check_d3d(light))
            self._keep(check_hardware_slots(frame.hardware_slots))
        return frames

    def _check_columns(self, columns: dict) -> None:
        """The D3D check over every plain light of a batch of hits at once."""
        for cols in columns.values():
            if cols.list_name == "static":
                cols = cols.take(np.flatnonzero(cols.d3d_configured()))
            if len(cols):
                self._keep(check_d3d_state(_d3d_state(cols)))

    def _keep(self, diagnostics: list[Diagnostic]) -> None:
        for d in diagnostics:
            self.parser.keep(d)

    def feed_data(self, data: bytes) -> list[FrameData]:
        """Decoded frames completed by these bytes (for following a growing log)."""
        text = self.decoder.feed(data)
        return self._checked(self.parser.feed(text, self.decoder.raw))

    def settle(self) -> list[Frame]:
        """Frames completed once a quiet input's encoding is settled (``Decoder.settle``)."""
        return [to_model(f) for f in self._checked(self.parser.feed(self.decoder.settle()))]

    def finish_data(self) -> list[FrameData]:
        text = self.decoder.feed(b"", final=True)
        frames = self.parser.feed(text)
        frames = self._checked(frames + self.parser.close(self.decoder.partial))
        self.parser.list_unlisted()  # what the last frames' checks counted
        return frames

    def feed(self, data: bytes) -> list[Frame]:
        return [to_model(f) for f in self.feed_data(data)]

    def finish(self) -> list[Frame]:
        return [to_model(f) for f in self.finish_data()]

    def iter_data(self) -> Iterator[FrameData]:
        """Decoded, checked frames without building a model per light: the fast path."""
        while data := self.stream.read(CHUNK_BYTES):
            yield from self.feed_data(data)
        yield from self.finish_data()

    def __iter__(self) -> Iterator[Frame]:
        for frame in self.iter_data():
            yield to_model(frame)


def _d3d_state(cols) -> D3DState:
    def vec(prefix: str, names: str) -> np.ndarray:
        return np.stack([cols.floats(prefix + n) for n in names], axis=1)

    return D3DState(
        list_name=cols.list_name,
        index=cols.slots,
        line=cols.lines(),
        exact=(cols.S == 1).sum(axis=1) == (cols.S != 0).sum(axis=1),
        light_type=cols.floats("info.type").astype(np.int64),
        falloff=cols.floats("info.falloff"),
        intensity=cols.floats("info.intensity"),
        color=vec("info.color.", "rgb"),
        d3d_type=cols.floats("light.Type"),
        range=cols.floats("light.Range"),
        diffuse=vec("light.Diffuse.", "rgb"),
        attenuation=np.stack([cols.floats(f"light.Attenuation{k}") for k in range(3)], axis=1),
    )


_LIST_ORDER = {"static": 0, "dynamic": 1}


def to_model(frame: FrameData) -> Frame:
    """The frame as schema models, every light with its path."""
    lights = []
    world = frame.world
    if world is not None:
        for cols in world.columns:
            lights.extend(cols.models())
        lights.extend(world.fallback)
        lights.sort(key=lambda l: (_LIST_ORDER[l.list], l.index))
    return frame.model(lights)


def open_capture(path: str | Path, on_error: OnError | str = OnError.COLLECT) -> FrameStream:
    """A FrameStream over a file, or standard input for "-"."""
    if str(path) == "-":
        return FrameStream(sys.stdin.buffer, "<stdin>", on_error)
    p = Path(path)
    try:
        handle = p.open("rb")
    except OSError as exc:
        raise input_error(p, exc, "capture") from None
    return FrameStream(handle, str(path), on_error)


def read_capture(path: str | Path, on_error: OnError | str = OnError.COLLECT) -> Capture:
    """The whole capture: every frame, every diagnostic."""
    fs = open_capture(path, on_error)
    try:
        frames = list(fs)
    except OSError as exc:
        raise InputError(f"{path}: read failed ({exc.strerror})") from None
    finally:
        if fs.stream is not sys.stdin.buffer:
            fs.stream.close()
    return capture_of(fs, frames)


def read_text(text: str | bytes, source: str = "<text>", on_error: OnError | str = OnError.COLLECT) -> Capture:
    data = text.encode("utf-8") if isinstance(text, str) else text
    fs = FrameStream(io.BytesIO(data), source, on_error)
    return capture_of(fs, list(fs))


def capture_of(fs: FrameStream, frames: list[Frame]) -> Capture:
    return Capture.model_construct(
        source=fs.source,
        encoding=fs.encoding,
        lines=fs.lines,
        frames=frames,
        diagnostics=fs.diagnostics,
    )


def write_json(fs: FrameStream, out: TextIO, frame: int | None = None) -> JsonWriter:
    """The capture as one JSON document (the `Capture` contract) written to `out` while it
    is read, a batch of frames at a time; `frame` keeps only that frame. Returns the
    writer, which counts what it wrote."""
    writer = JsonWriter(out, fs.source, frame)
    while data := fs.stream.read(CHUNK_BYTES):
        writer.frames(fs.feed_data(data), fs.encoding)
    writer.frames(fs.finish_data(), fs.encoding)
    writer.finish(fs.encoding, fs.lines, fs.diagnostics)
    return writer
