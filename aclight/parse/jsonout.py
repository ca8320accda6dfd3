"""`parse --json` as a stream: each frame is written as soon as it is parsed.

The document is the :class:`~aclight.schemas.Capture` contract (``schemas/capture.schema.json``)
with its keys in the model's order except ``lines``, which is known only at the end and so
comes after ``frames``. Lights are written from their columns: a capture repeats the same
lights hit after hit, so each distinct light (same slot, same words, same states) is turned
into JSON text once per batch and reused with its own line number. Memory stays that of one
batch of hits, whatever the size of the log.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TextIO

import numpy as np

from .image import LightColumns, light_records
from .stream import FrameData
from .values import spell_nonfinite

_DUMPS = json.JSONEncoder(separators=(",", ":"), ensure_ascii=False, allow_nan=False).encode
_LIST_ORDER = {"static": 0, "dynamic": 1}
_HASH_WEIGHTS = np.random.default_rng(20261222).integers(1, 2**63, 256, dtype=np.uint64) | np.uint64(1)
"""Odd multipliers of a row hash (fixed, so output never depends on a run: the hash only
groups rows; equal texts are decided by comparing every byte)."""
_TEMPLATE_CACHE = 4096
"""Distinct lights whose JSON is remembered across batches (a capture has tens)."""


@dataclass
class JsonWriter:
    """Writes one capture document to `out` a frame at a time.

    ``frame`` keeps only the frame of that index (``parse --json --frame N``); a negative
    one counts from the end, holding that many frames' text until the end.
    """

    out: TextIO
    source: str
    frame: int | None = None
    frames_seen: int = 0
    frames_written: int = 0
    lights_written: int = 0
    _open: bool = False
    _templates: dict[bytes, tuple[str, str]] = field(default_factory=dict)
    _last: list[tuple[str, int]] = field(default_factory=list)

    def start(self, encoding: str) -> None:
        if not self._open:
            self.out.write(f'{{"source":{_DUMPS(self.source)},"encoding":{_DUMPS(encoding)},"frames":[')
            self._open = True

    def frames(self, frames: Iterable[FrameData], encoding: str) -> None:
        frames = list(frames)
        self.frames_seen += len(frames)
        if self.frame is not None and self.frame >= 0:
            frames = [f for f in frames if f.index == self.frame]
        if not frames:
            return
        self.start(encoding)
        texts = self._batch_lights(frames)
        for frame, lights in zip(frames, texts):
            text = self.frame_json(frame, lights)
            if self.frame is not None and self.frame < 0:
                # counted from the end: only the last -frame frames are kept until the end
                self._last.append((text, len(lights)))
                del self._last[: max(0, len(self._last) + self.frame)]
                continue
            self._write_frame(text, len(lights))

    def _write_frame(self, text: str, lights: int) -> None:
        if self.frames_written:
            self.out.write(",")
        self.out.write(text)
        self.frames_written += 1
        self.lights_written += lights

    def finish(self, encoding: str, lines: int, diagnostics: list) -> None:
        self.start(encoding)
        if self.frame is not None and self.frame < 0 and len(self._last) == -self.frame:
            self._write_frame(*self._last[0])
        parts = ",".join(d.model_dump_json() for d in diagnostics)
        self.out.write(f'],"lines":{lines},"diagnostics":[{parts}]}}')

    # -- one frame -------------------------------------------------------------------------
    def frame_json(self, frame: FrameData, lights: list[str]) -> str:
        head = frame.header()
        cells = ",".join(c.model_dump_json() for c in frame.cells)
        slots = ",".join(s.model_dump_json() for s in frame.hardware_slots)
        return (
            _DUMPS(_finite(head))[:-1]
            + f',"lights":[{",".join(lights)}],"cells":[{cells}],"hardware_slots":[{slots}]}}'
        )

    def _batch_lights(self, frames: list[FrameData]) -> list[list[str]]:
        """The JSON of every light of each frame, in the models' order: the plain lights of
        a whole batch formatted in one pass per list, lights with a problem by pydantic."""
        per_frame: list[list[tuple[int, int, str]]] = [[] for _ in frames]
        by_list: dict[str, list[tuple[int, LightColumns]]] = {}
        for k, frame in enumerate(frames):
            if frame.world is None:
                continue
            for cols in frame.world.columns:
                by_list.setdefault(cols.list_name, []).append((k, cols))
            per_frame[k].extend(
                (_LIST_ORDER[l.list], l.index, l.model_dump_json()) for l in frame.world.fallback
            )
        for list_name, parts in by_list.items():
            order = _LIST_ORDER[list_name]
            joined = LightColumns.concat([c for _, c in parts])
            texts = iter(self._columns_json(joined))
            for k, cols in parts:
                per_frame[k].extend((order, slot, next(texts)) for slot in cols.slots.tolist())
        out = []
        for k, frame in enumerate(frames):
            texts = per_frame[k]
            if frame.world is not None and frame.world.fallback or len(by_list) > 1:
                texts.sort(key=lambda t: (t[0], t[1]))
            out.append([t[2] for t in texts])
        return out

    def _columns_json(self, cols: LightColumns) -> list[str]:
        """The JSON of each light of `cols`: distinct lights are formatted once."""
        n = len(cols)
        if n == 0:
            return []
        key = np.ascontiguousarray(np.concatenate(
            [
                cols.slots.astype("<i8").reshape(n, 1).view(np.uint8),
                np.ascontiguousarray(cols.F).view(np.uint8),
                np.ascontiguousarray(cols.I).view(np.uint8),
                np.ascontiguousarray(cols.S).view(np.uint8),
            ],
            axis=1,
        ))
        # Rows are grouped by a hash of their bytes, then every row is compared with its
        # group's first in full: two distinct lights never share a text.
        width = -(-key.shape[1] // 8) * 8
        padded = np.zeros((n, width), np.uint8)
        padded[:, : key.shape[1]] = key
        lanes = padded.view("<u8")
        digest = (lanes * np.resize(_HASH_WEIGHTS, lanes.shape[1])).sum(axis=1, dtype=np.uint64)
        _, first, inverse = np.unique(digest, return_index=True, return_inverse=True)
        inverse = inverse.ravel()
        same = (lanes == lanes[first[inverse]]).all(axis=1)
        if not same.all():  # a hash collision: those rows are their own groups
            odd = np.flatnonzero(~same)
            inverse[odd] = len(first) + np.arange(len(odd))
            first = np.concatenate([first, odd])
        keys = [padded[f].tobytes() for f in first.tolist()]
        missing = [k for k, b in enumerate(keys) if b not in self._templates]
        if missing:
            if len(self._templates) + len(missing) > _TEMPLATE_CACHE:
                self._templates.clear()
            records = light_records(cols.take(first[missing]))
            for k, record in zip(missing, records):
                self._templates[keys[k]] = _split_at_line(record)
        templates = [self._templates[b] for b in keys]
        lines = cols.lines().tolist()
        return [
            f"{templates[u][0]}{line}{templates[u][1]}" for u, line in zip(inverse.tolist(), lines)
        ]


def _split_at_line(record: dict) -> tuple[str, str]:
    """A light record's JSON around its line number, which is all that differs between
    two dumps of the same light."""
    record = dict(record)
    if record["d3d"] is not None:
        record["d3d"] = dict(record["d3d"])
    record["line"] = 0
    text = _DUMPS(_finite(record))
    marker = '"line":0,'
    at = text.index(marker) + len('"line":')
    return text[:at], text[at + 1 :]


def _finite(record: dict) -> dict:
    """Columns hold finite floats only (non-finite lights take the careful path); a header
    may not: NaN and infinity are written as the strings the schema names."""
    out = {}
    for k, v in record.items():
        if isinstance(v, float) and not math.isfinite(v):
            v = spell_nonfinite(v)
        elif isinstance(v, tuple):
            v = tuple(spell_nonfinite(x) if isinstance(x, float) and not math.isfinite(x) else x for x in v)
        elif isinstance(v, dict):
            v = _finite(v)
        out[k] = v
    return out



__all__ = ["JsonWriter"]
