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
import struct
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TextIO

import numpy as np

from .image import _FLOAT_COLS, _INT_COLS, MAX_BATCH, LightColumns, group_rows, light_records
from .stream import FrameData
from .values import spell_nonfinite

_DUMPS = json.JSONEncoder(separators=(",", ":"), ensure_ascii=False, allow_nan=False).encode
_LIST_ORDER = {"static": 0, "dynamic": 1}
_PACK9 = struct.Struct("<9d").pack
_FLOAT_INDEX = np.flatnonzero(_FLOAT_COLS)
_OF_WORDS = 1 << 40
"""Marks the first lane of a light keyed by its words, so it never meets one keyed by its
fields."""
_WRITE_BATCH = MAX_BATCH
"""Hits whose text is made in one pass before it is written: enough to spread numpy's
per-call cost (the parser's batch), few enough that the text held at
once stays a few MB (about 3.5 MB for 128 hits of the hall's 40 lights)."""
_TEMPLATE_CACHE = 4096
"""Distinct lights whose JSON is remembered across batches (a capture has tens)."""
_FORM_CHARS = 1 << 23
"""Characters of run formats kept before they are dropped and made afresh: a hall's
static lights make one format of about 20 KB; a moving light makes a new one each hit."""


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
    _ids: dict[bytes, int] = field(default_factory=dict)
    """The template of each distinct light seen lately (``_distinct``), by its lanes."""
    _texts: dict[int, tuple[str, str]] = field(default_factory=dict)
    """Each template by its number: a light's JSON before and after its line number. A
    number is never given to another light, so a format made of them stays true."""
    _forms: dict[bytes, list] = field(default_factory=dict)
    """A run of templates (by their numbers) as the text around its lines (``_form``)."""
    _form_chars: int = 0
    _made: int = 0
    _last: list[tuple[str, int]] = field(default_factory=list)
    _headers: dict[tuple, str] = field(default_factory=dict)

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
        for at in range(0, len(frames), _WRITE_BATCH):  # the text of a few hits at a time
            part = frames[at : at + _WRITE_BATCH]
            lights = self._batch_lights(part)
            if self.frame is not None and self.frame < 0:
                # counted from the end: only the last -frame frames are kept until the end
                for frame, (pieces, count) in zip(part, lights):
                    self._last.append(("".join(self._frame_pieces(frame, pieces, [])), count))
                    del self._last[: max(0, len(self._last) + self.frame)]
                continue
            # the pieces of every frame of the part in one list, joined once, written once
            out: list[str] = []
            for frame, (pieces, count) in zip(part, lights):
                if self.frames_written:
                    out.append(",")
                self._frame_pieces(frame, pieces, out)
                self.frames_written += 1
                self.lights_written += count
            self.out.write("".join(out))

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
    def _frame_pieces(self, frame: FrameData, lights: list[str], out: list[str]) -> list[str]:
        """The frame's JSON around the pieces of its lights' JSON, added to `out`."""
        out.append(self._header(frame))
        out.append(',"lights":[')
        out += lights
        if frame.cell_data or frame.hardware_slots:  # (each cell's model is built once)
            cells = ",".join(c.model_dump_json() for c in frame.cells)
            slots = ",".join(s.model_dump_json() for s in frame.hardware_slots)
            out.append(f'],"cells":[{cells}],"hardware_slots":[{slots}]}}')
        else:
            out.append('],"cells":[],"hardware_slots":[]}')
        return out

    def _header(self, frame: FrameData) -> str:
        """The frame's fields before its lights as JSON, without the closing brace. Hits
        repeat the same world header, so its text after the index and line is remembered,
        keyed by the exact bits of its floats (0.0 and -0.0 print apart)."""
        w = frame.world
        key = None
        if w is None:
            key = (frame.trigger,)
        elif w.ambient_color is not None and w.sunlight_color is not None and w.sunlight is not None:
            try:
                floats = _PACK9(*w.ambient_color, *w.sunlight_color, *w.sunlight)
            except struct.error:
                floats = None
            if floats is not None:
                key = (frame.trigger, floats, w.sunlight_valid, w.num_static_lights, w.num_dynamic_lights)
        rest = self._headers.get(key) if key is not None else None
        if rest is None:
            head = frame.header()
            text = _DUMPS(_finite(head))[:-1]
            if key is None or type(head["index"]) is not int or type(head["line"]) is not int:
                return text
            lead = f'{{"index":{head["index"]},"line":{head["line"]},'
            if not text.startswith(lead):
                return text
            if len(self._headers) >= _TEMPLATE_CACHE:
                self._headers.clear()
            rest = self._headers[key] = text[len(lead):]
        return f'{{"index":{frame.index},"line":{frame.line},{rest}'

    def _batch_lights(self, frames: list[FrameData]) -> list[tuple[list[str], int]]:
        """The JSON of every light of each frame, as pieces to be joined, in the models'
        order, and how many lights: the plain lights of a whole batch formatted in one pass per list, lights
        with a problem by pydantic. Each list's columns hold a frame's lights by slot, so
        a frame with no light of a problem needs no sort: static, then dynamic."""
        by_list: dict[str, list[tuple[int, LightColumns, int, int]]] = {}
        for k, frame in enumerate(frames):
            if frame.world is not None:
                for whole, lo, hi in frame.world.runs():
                    by_list.setdefault(whole.list_name, []).append((k, whole, lo, hi))
        per_frame: list[list[str]] = [[] for _ in frames]
        for list_name in sorted(by_list, key=_LIST_ORDER.__getitem__):
            parts = by_list[list_name]
            spans: list[list] = []  # [columns, first row, past the last, first part, past the last]
            for i, (_, whole, lo, hi) in enumerate(parts):  # frames of a batch lie row after row
                if spans and spans[-1][0] is whole and spans[-1][2] == lo:
                    spans[-1][2], spans[-1][4] = hi, i + 1
                else:
                    spans.append([whole, lo, hi, i, i + 1])
            for whole, lo, hi, first, last in spans:
                cols = whole if lo == 0 and hi == len(whole) else whole.rows(lo, hi)
                mine = parts[first:last]
                for (k, _, a, z), pieces in zip(mine, self._runs_json(cols, [z - a for _, _, a, z in mine])):
                    if per_frame[k]:
                        per_frame[k].append(",")
                    per_frame[k] += pieces
        out = []
        for k, frame in enumerate(frames):
            fallback = frame.world.fallback if frame.world is not None else None
            if fallback:  # in slot order among the plain lights: each light's own text
                items = [(_LIST_ORDER[l.list], l.index, l.model_dump_json()) for l in fallback]
                for cols in frame.world.columns:
                    order = _LIST_ORDER[cols.list_name]
                    items.extend(zip([order] * len(cols), cols.slots.tolist(), self._light_texts(cols)))
                items.sort(key=lambda t: (t[0], t[1]))
                out.append(([",".join(t[2] for t in items)], len(items)))
            else:
                out.append((per_frame[k], frame.world.light_count if frame.world is not None else 0))
        return out

    def _distinct(self, cols: LightColumns) -> tuple[list[int], np.ndarray]:
        """The template of each distinct light of `cols` (same list, slot, words and states:
        the same text but for its line), made where it is new, and the distinct light of each
        row."""
        n = len(cols)
        list_slot = cols.slots + (_LIST_ORDER[cols.list_name] << 32)
        words = cols.words()
        if words is not None:
            # read straight from their words: a light's list, slot and words are all it is
            lanes = np.zeros((n, 1 + -(-words.shape[1] // 2)), np.uint64)
            lanes[:, 0] = list_slot | _OF_WORDS
            lanes[:, 1:].view(np.uint32)[:, : words.shape[1]] = words
        else:
            # What a light's text depends on, as 64-bit lanes: its list and slot, the float
            # fields as floats, the others as ints, and what is known of each field (the
            # line is put in afterwards).
            nf, ni, ns = len(_FLOAT_INDEX), len(_INT_COLS), cols.S.shape[1]
            lanes = np.zeros((n, 1 + nf + ni + -(-ns // 8)), np.uint64)
            lanes[:, 0] = list_slot
            lanes[:, 1 : 1 + nf] = cols.F.view(np.uint64)[:, _FLOAT_INDEX]
            lanes[:, 1 + nf : 1 + nf + ni] = cols.I.view(np.uint64)[:, _INT_COLS]
            lanes.view(np.uint8)[:, 8 * (1 + nf + ni) : 8 * (1 + nf + ni) + ns] = cols.S
        first, inverse = group_rows(lanes)  # two distinct lights never share a text
        keys = [lanes[f].tobytes() for f in first.tolist()]
        missing = [k for k, b in enumerate(keys) if b not in self._ids]
        if missing:
            if len(self._ids) + len(missing) > _TEMPLATE_CACHE:
                # start afresh, but with the texts this call still needs
                self._ids = {b: self._ids[b] for b in keys if b in self._ids}
                self._texts = {i: self._texts[i] for i in self._ids.values()}
            records = light_records(cols.take(first[missing]))
            for k, record in zip(missing, records):
                self._ids[keys[k]] = self._made
                self._texts[self._made] = _split_at_line(record)
                self._made += 1
        return [self._ids[b] for b in keys], inverse

    def _light_texts(self, cols: LightColumns) -> list[str]:
        """The JSON of each light of `cols`."""
        if not len(cols):
            return []
        ids, inverse = self._distinct(cols)
        texts = [self._texts[i] for i in ids]
        return [f"{texts[i][0]}{line}{texts[i][1]}" for i, line in zip(inverse.tolist(), cols.lines().tolist())]

    def _runs_json(self, cols: LightColumns, sizes: list[int]) -> list[list[str]]:
        """The JSON of the lights of each run of `sizes` rows of `cols` (a frame's lights
        of one list), as pieces to be joined. A capture repeats a frame's lights hit after hit: each
        sequence of distinct lights is made into one format once, then given its lines."""
        if not len(cols):
            return [[] for _ in sizes]
        ids, inverse = self._distinct(cols)
        key = np.asarray(ids, np.int64)[inverse].tobytes()
        lines = cols.lines().tolist()
        out = []
        at = 0
        for n in sizes:
            if not n:
                out.append([])
                continue
            run = key[8 * at : 8 * (at + n)]
            form = self._forms.get(run)
            if form is None:
                if self._form_chars > _FORM_CHARS:
                    self._forms, self._form_chars = {}, 0
                form = self._forms[run] = _form([self._texts[ids[i]] for i in inverse[at : at + n].tolist()])
                self._form_chars += sum(map(len, form[::2]))
            pieces = form.copy()
            pieces[1::2] = map(str, lines[at : at + n])
            out.append(pieces)
            at += n
        return out


def _form(templates: list[tuple[str, str]]) -> list:
    """A run of lights' templates joined by commas, as the text between their line numbers
    with a None where each number goes."""
    form: list = [templates[0][0]]
    for k, (_, after) in enumerate(templates):
        form.append(None)
        form.append(f"{after},{templates[k + 1][0]}" if k + 1 < len(templates) else after)
    return form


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
