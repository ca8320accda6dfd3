"""The memory of `Render::world_lights` as one breakpoint hit's dumps reveal it.

Every text form reduces to facts about addresses: a `dd` row or an `ACL1 mem` record gives
raw dwords (exact), a `dt` line or a `df` row gives a printed number (lossy). The image holds
one slot per dword of the struct, so a dump repeated by an empty command line lands on the
same slots (one dump, not two), and decoding reads each light through the layout whatever
form its memory came in. Decoding is vectorised over all slots of a list at once.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.lib.stride_tricks import as_strided

from .. import layouts
from .text import cut, excerpt
from .values import RANGE_NOTES, f32_from_bits, int_from_float_text, spell_nonfinite
from ..classify import path_for
from ..schemas import LIGHT_TYPES, D3DLight, Diagnostic, Light, LightRef, build

NONE, EXACT, PRINTED, UNREADABLE, GARBAGE, FLOAT_TEXT, OUT_OF_RANGE, DAMAGED = range(8)
"""What is known of one dword: nothing, its bits, a number `dt` printed for its field, that
it could not be read, text that is no number, a float `df` printed whatever the field, a
number no dword of its kind can hold (1e308 as a float32, 0n99999999999 as an i32), that
the row or record that held it was damaged (a value too many, a dword cut in two)."""

WORDS = layouts.WORLD_LIGHTS_SIZE // 4
_STATIC0 = (layouts.STATIC_BASE - layouts.WORLD_LIGHTS_ADDRESS) // 4
_DYNAMIC0 = (layouts.DYNAMIC_BASE - layouts.WORLD_LIGHTS_ADDRESS) // 4
_LIGHT_WORDS = layouts.RENDER_LIGHT_SIZE // 4

_RL = layouts.scalar_at("RenderLight")
_FLOAT_WORD = np.zeros(WORDS, bool)
for _offset, (_path, _kind) in layouts.scalar_at("LightParms").items():
    _FLOAT_WORD[_offset // 4] = _kind == "f32"


def _w(path: str) -> int:
    """Word index inside a RenderLight of a dotted field path."""
    wanted = tuple(path.split("."))
    for offset, (p, _kind) in _RL.items():
        if p == wanted:
            return offset // 4
    raise KeyError(path)


# The light fields we decode, as (name used in messages, word in the RenderLight, kind).
_LIGHT_FIELDS: tuple[tuple[str, int, str], ...] = tuple(
    (name, _w(name), kind)
    for name, kind in (
        ("info.type", "i32"),
        ("info.offset.qw", "f32"),
        ("info.offset.qx", "f32"),
        ("info.offset.qy", "f32"),
        ("info.offset.qz", "f32"),
        ("info.offset.m_fOrigin.x", "f32"),
        ("info.offset.m_fOrigin.y", "f32"),
        ("info.offset.m_fOrigin.z", "f32"),
        ("info.color.r", "f32"),
        ("info.color.g", "f32"),
        ("info.color.b", "f32"),
        ("info.intensity", "f32"),
        ("info.falloff", "f32"),
        ("info.cone_angle", "f32"),
        ("cellID", "u32"),
        ("distancesq", "f32"),
        ("d3dLightIndex", "i32"),
    )
)
_D3D_FIELDS: tuple[tuple[str, int, str], ...] = tuple(
    (".".join(p), off // 4, kind) for off, (p, kind) in sorted(_RL.items()) if p[0] == "light"
)
# Fields whose absence is not worth a diagnostic: a cone angle or a rotation matters only to
# spot and directional lights, the slot index and distance only to the reader.
_OPTIONAL = {"info.cone_angle", "d3dLightIndex", "distancesq"} | {
    f"info.offset.q{c}" for c in "wxyz"
}
_ALL_WORDS = np.array([w for _, w, _ in _LIGHT_FIELDS + _D3D_FIELDS])


class MemoryImage:
    """What one frame's dumps tell of `Render::world_lights`, dword by dword.

    Raw dwords are kept back until the frame is decoded, then written with the rest of
    its batch in one vectorised step (scripted captures print them by the thousand). Exact
    words win over printed ones whatever the order, so delaying them changes nothing. The
    per-word arrays exist only once something other than raw dwords is written.
    """

    __slots__ = (
        "state", "bits", "printed", "line", "garbage", "printed_text", "nonfinite",
        "out_of_range", "touched", "has_printed", "_pending", "_runs", "_blocks", "bad_words",
    )

    def __init__(self) -> None:
        self.state: np.ndarray | None = None
        self.bits: np.ndarray | None = None
        self.printed: np.ndarray | None = None
        self.line: np.ndarray | None = None
        self.garbage: dict[int, str] = {}
        self.printed_text: dict[int, str] = {}
        self.nonfinite: list[tuple[int, int, str]] = []
        self.out_of_range: dict[int, str] = {}  # word -> the kind whose range it is outside
        self.touched = False
        self.has_printed = False  # any word known only as printed text (dt, df)
        # Raw records held back: (first word, big-endian bytes as printed, line) ...
        self._pending: list[tuple[int, bytes, int]] = []
        # ... and records decoded together: (run, first record, past the last).
        self._runs: list[tuple[RecordRun, int, int]] = []
        # dt blocks read in bulk, written in one step when the image is next read or
        # written word by word: (first word, plan, values, first line).
        self._blocks: list[tuple[int, object, list, int]] = []
        # words a dump printed as damage (not a number, out of range, a damaged row), kept
        # so a later good dump of the same word cannot make the damage go unsaid
        self.bad_words: list[tuple[int, int, str]] = []

    @property
    def written(self) -> bool:
        return self.state is not None

    def _arrays(self) -> None:
        if self.state is None:
            self.state = np.zeros(WORDS, np.uint8)
            self.bits = np.zeros(WORDS, np.uint32)
            self.printed = np.zeros(WORDS, np.float64)
            self.line = np.zeros(WORDS, np.int32)
        if self._blocks:
            self._write_blocks()

    def put_printed_block(self, rel: int, plan, values: list, first_line: int) -> None:
        """A dt block's printed numbers (``plan.words`` from word `rel`, on lines
        ``first_line + plan.rows``); written with the image's other blocks in one step."""
        self._blocks.append((rel, plan, values, first_line))
        self.has_printed = True
        self.touched = True

    def _write_blocks(self) -> None:
        """Every pending block in the order it was read, so a later dump of a word wins:
        each run of blocks of one shape that do not overlap is written in one step, runs
        one after another; anything else through `_write_overlapping`."""
        blocks, self._blocks = self._blocks, []
        runs: list[tuple[object, list]] = []
        for block in blocks:
            if runs and runs[-1][0] is block[1]:
                runs[-1][1].append(block)
            else:
                runs.append((block[1], [block]))
        for plan, run in runs:
            rels = [b[0] for b in run]
            if not plan.distinct_words:  # a union: two rows of one block name one word
                self._write_overlapping(run)
                continue
            if len(run) > 1:
                ordered = sorted(rels)
                span = plan.last_word + 1
                if any(y - x < span for x, y in zip(ordered, ordered[1:])):
                    self._write_overlapping(run)
                    continue
            rel = np.array(rels, np.int64)
            first = np.array([b[3] for b in run], np.int64)
            index = (rel[:, None] + plan.words).ravel()
            self.printed[index] = np.array([b[2] for b in run], np.float64).ravel()
            self.state[index] = PRINTED
            self.line[index] = (first[:, None] + plan.rows).ravel()

    def _write_overlapping(self, blocks: list) -> None:
        """Blocks of one shape some of whose words are dumped twice: each word's last."""
        plan = blocks[0][1]
        rel = np.array([b[0] for b in blocks], np.int64)
        first = np.array([b[3] for b in blocks], np.int64)
        index = (rel[:, None] + plan.words).ravel()
        values = np.array([b[2] for b in blocks], np.float64).ravel()
        lines = (first[:, None] + plan.rows).ravel()
        _, last = np.unique(index[::-1], return_index=True)
        keep = len(index) - 1 - last
        index, values, lines = index[keep], values[keep], lines[keep]
        self.printed[index] = values
        self.state[index] = PRINTED
        self.line[index] = lines

    def put_bits(self, address: int, words: np.ndarray, line: int) -> None:
        """Raw dwords starting at `address` (only the part inside world_lights is kept)."""
        self.put_raw(address, words.astype(">u4").tobytes(), line)

    def put_raw(self, address: int, raw: bytes, line: int) -> None:
        """Dwords as `bytes.fromhex` of their printed hex: big-endian, in address order."""
        rel = address - layouts.WORLD_LIGHTS_ADDRESS
        if rel % 4 or rel >= 4 * WORDS or rel + len(raw) <= 0:
            return
        self._pending.append((rel // 4, raw, line))
        self.touched = True

    def put_records(self, run: RecordRun, lo: int, hi: int) -> None:
        """Records lo to hi of `run` (decoded with the records of other hits): the image
        keeps only the range, and the batch's words are gathered in one step."""
        if hi > lo:
            self._runs.append((run, lo, hi))
            self.touched = True

    def put_printed(
        self, index: int, value: float, line: int, text: str | None = None, as_float=False
    ) -> None:
        """A printed number at word `index` (a raw dword of the same word still wins)."""
        if not 0 <= index < WORDS:
            return
        self._arrays()
        self.printed[index] = value
        self.has_printed = True
        self.state[index] = FLOAT_TEXT if as_float else PRINTED
        if _FLOAT_WORD[index] and not math.isfinite(value):
            self.nonfinite.append((index, line, text or repr(value)))
        self.line[index] = line
        if text is not None:
            self.printed_text[index] = text
        self.touched = True

    def put_unreadable(self, index: int, line: int, state: int = UNREADABLE) -> None:
        if 0 <= index < WORDS:
            self._arrays()
            self.state[index] = state
            self.line[index] = line
            self.touched = True

    def put_damaged(self, index: int, line: int) -> None:
        """A word whose row or record was damaged: its value cannot be placed."""
        self.put_unreadable(index, line, DAMAGED)
        if 0 <= index < WORDS:
            self.bad_words.append((index, line, ""))

    def put_garbage(self, index: int, text: str, line: int) -> None:
        if 0 <= index < WORDS:
            self._arrays()
            self.state[index] = GARBAGE
            self.line[index] = line
            self.garbage[index] = text
            self.touched = True
            self.bad_words.append((index, line, text))

    def put_out_of_range(self, index: int, text: str, line: int, kind: str) -> None:
        """A number no `kind` can hold: reported, and the field read as missing."""
        if 0 <= index < WORDS:
            self.put_garbage(index, text, line)
            self.state[index] = OUT_OF_RANGE
            self.out_of_range[index] = kind


ROW_WEIGHTS: np.ndarray | None = None
"""Odd multipliers of a row hash (fixed, so output never depends on a run: the hash only
groups rows; equal rows are decided by comparing every lane). Made by ``row_weights`` on
first use: numpy.random is an import a reader that groups no rows (a diff) does without."""


def row_weights() -> np.ndarray:
    global ROW_WEIGHTS
    if ROW_WEIGHTS is None:
        ROW_WEIGHTS = np.random.default_rng(20261222).integers(1, 2**63, 256, dtype=np.uint64) | np.uint64(1)
    return ROW_WEIGHTS


def group_rows(lanes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The equal rows of `lanes` (n, k) uint64, grouped: (first, inverse), the first row of
    each group and each row's group. Rows are grouped by a hash of their lanes, then every
    row is compared with its group's first in full: a row that differs from it (a hash
    collision) is a group of its own, so two distinct rows never share a group."""
    digest = lanes @ np.resize(row_weights(), lanes.shape[1])  # wraps around: a hash
    _, first, inverse = np.unique(digest, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    same = (lanes == lanes[first[inverse]]).all(axis=1)
    if not same.all():
        odd = np.flatnonzero(~same)
        inverse[odd] = len(first) + np.arange(len(odd))
        first = np.concatenate([first, odd])
    return first, inverse


class RecordRun:
    """Raw records decoded together, kept only where they touch world_lights: record k holds
    ``lengths[k]`` dwords from word ``first[k]`` of the struct, its dwords being
    ``word_at[k]:word_at[k + 1]`` of `words`, on line ``lines[k]``. A run of a scripted
    capture holds the records of many hits; each image keeps the range of records that are
    its own, so a batch gathers its words in a few slices."""

    __slots__ = ("first", "lengths", "words", "lines", "word_at")

    def __init__(self, first: np.ndarray, lengths: np.ndarray, words: np.ndarray, lines: np.ndarray) -> None:
        self.first = first
        self.lengths = lengths
        self.words = words
        self.lines = lines.astype(np.int32)
        word_at = np.zeros(len(first) + 1, np.int64)
        np.cumsum(lengths, out=word_at[1:])
        self.word_at = word_at.tolist()

    def __len__(self) -> int:
        return len(self.first)

    @staticmethod
    def of(addresses: np.ndarray, lengths: np.ndarray, words: np.ndarray, lines: np.ndarray) -> tuple[RecordRun, list[int]]:
        """The run of the records that touch world_lights (at a dword boundary, starting
        before its end and ending past its start), and for each k, how many of records
        0..k-1 were kept (so a range of records maps to a range of the run)."""
        rel = addresses.astype(np.int64) - layouts.WORLD_LIGHTS_ADDRESS
        lengths = lengths.astype(np.int64)
        keep = (rel % 4 == 0) & (rel < 4 * WORDS) & (rel + 4 * lengths > 0)
        if keep.all():
            kept = list(range(len(rel) + 1))
        else:
            kept = [0] + np.cumsum(keep).tolist()
            words = words[np.repeat(keep, lengths)]
            rel, lengths, lines = rel[keep], lengths[keep], lines[keep]
        return RecordRun(rel // 4, lengths, words, lines), kept


@dataclass
class _Records:
    """The raw records of a batch of hits, in the order they were read: record k lands on
    word ``first[k]`` of hit ``hit[k]``'s struct, holds ``lengths[k]`` dwords (``words``
    from ``offsets[k]``) and is on line ``lines[k]``."""

    first: np.ndarray
    lengths: np.ndarray
    hit: np.ndarray
    lines: np.ndarray
    words: np.ndarray
    offsets: np.ndarray

    def subset(self, keep: np.ndarray) -> _Records:
        lengths = self.lengths[keep]
        starts = np.cumsum(lengths) - lengths
        at = np.repeat(self.offsets[keep] - starts, lengths) + np.arange(int(lengths.sum()))
        return _Records(self.first[keep], lengths, self.hit[keep], self.lines[keep], self.words[at], starts)


def _batch_records(images: list[MemoryImage], take: bool) -> _Records | None:
    """Every raw record the images hold back, gathered in a few slices (the records of
    consecutive hits lie side by side in their run); `take` empties the images of them.
    None when there are none."""
    pieces: list[tuple[RecordRun, int, int, int]] = []
    for b, img in enumerate(images):
        if img._pending:
            p = img._pending
            if take:
                img._pending = []
            run = RecordRun(
                np.array([x[0] for x in p], np.int64),
                np.array([len(x[1]) // 4 for x in p], np.int64),
                np.frombuffer(b"".join(x[1] for x in p), ">u4").astype(np.uint32),
                np.array([x[2] for x in p], np.int32),
            )
            pieces.append((run, 0, len(p), b))
        pieces += [(run, lo, hi, b) for run, lo, hi in img._runs]
        if take:
            img._runs = []
    if not pieces:
        return None
    stretches: list[list] = []
    for run, lo, hi, _ in pieces:
        if stretches and stretches[-1][0] is run and stretches[-1][2] == lo:
            stretches[-1][2] = hi
        else:
            stretches.append([run, lo, hi])

    def gather(name: str, by_word: bool):
        parts = []
        for run, lo, hi in stretches:
            a, z = (run.word_at[lo], run.word_at[hi]) if by_word else (lo, hi)
            parts.append(getattr(run, name)[a:z])
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    lengths = gather("lengths", False)
    hit = np.repeat(np.array([b for *_, b in pieces], np.int64), [hi - lo for _, lo, hi, _ in pieces])
    return _Records(gather("first", False), lengths, hit, gather("lines", False), gather("words", True),
                    np.cumsum(lengths) - lengths)


@dataclass
class LightColumns:
    """Lights of one list whose every captured word is a plain number, as arrays.

    Models are built only when asked for: a long capture is mostly read to count, check
    and feed arrays to engines, and building a model per light would dominate the parse.
    """

    list_name: str
    slots: np.ndarray
    F: np.ndarray  # (n, fields) every field as float
    I: np.ndarray  # (n, fields) every field as int
    S: np.ndarray  # (n, fields) what is known of each field
    L: np.ndarray  # (n, fields) line of each field
    _words: np.ndarray | None = field(default=None, repr=False, compare=False)
    """The records' direct lane: (n, light words) the dwords each row was read from."""
    _lines: np.ndarray | None = field(default=None, repr=False, compare=False)
    """The first line of each row's dump, once worked out (or given by the direct lane)."""

    def __len__(self) -> int:
        return len(self.slots)

    def d3d_configured(self) -> np.ndarray:
        """Rows whose D3DLIGHT9.Type was captured and is not 0."""
        j = _COL["light.Type"]
        return (self.S[:, j] != NONE) & (self.I[:, j] != 0)

    def rows(self, lo: int, hi: int) -> LightColumns:
        return _LightRows(self, lo, hi)

    def take(self, rows: np.ndarray) -> LightColumns:
        return LightColumns(
            self.list_name, self.slots[rows], self.F[rows], self.I[rows], self.S[rows], self.L[rows]
        )

    def floats(self, name: str) -> np.ndarray:
        """A field of every row as float, NaN where it was not captured."""
        j = _COL[name]
        column = self.F[:, j] if _KINDS[j] == "f32" else self.I[:, j].astype(np.float64)
        return np.where(self.S[:, j] != NONE, column, np.nan)

    def words(self) -> np.ndarray | None:
        """(n, light words) the dwords each row was read from, when every field of every
        row is those words read exactly (the records' direct lane): then a row's list, slot
        and words are all it is. None otherwise."""
        return self._words

    def lines(self) -> np.ndarray:
        """The first line of each row's dump (worked out once: the columns do not change)."""
        if self._lines is None:
            self._lines = np.where(self.L > 0, self.L, np.iinfo(self.L.dtype).max).min(axis=1)
        return self._lines

    def models(self) -> list[Light]:
        """One model per light, with the path its list gives it (§1)."""
        return [light_model(r) for r in light_records(self)]


class _LightRows(LightColumns):
    """Rows lo to hi of larger columns, sliced when read: a batch's columns are cut into
    the lights of each of its frames, most of which are only counted or written out."""

    def __init__(self, whole: LightColumns, lo: int, hi: int) -> None:
        self.list_name = whole.list_name
        self.within = (whole, lo, hi)

    def __len__(self) -> int:
        return self.within[2] - self.within[1]

    def _part(self, name: str) -> np.ndarray:
        whole, lo, hi = self.within
        return getattr(whole, name)[lo:hi]

    def lines(self) -> np.ndarray:
        whole, lo, hi = self.within
        return whole.lines()[lo:hi]

    def words(self) -> np.ndarray | None:
        whole, lo, hi = self.within
        words = whole.words()
        return None if words is None else words[lo:hi]

    slots = property(lambda self: self._part("slots"))
    F = property(lambda self: self._part("F"))
    I = property(lambda self: self._part("I"))  # noqa: E741
    S = property(lambda self: self._part("S"))
    L = property(lambda self: self._part("L"))


class WorldState:
    """What a frame's dumps tell of world_lights: the header's fields, and its plain lights
    as rows of its batch's columns, one run a list (sliced only when asked for)."""

    __slots__ = (
        "ambient_color", "sunlight_color", "sunlight", "sunlight_valid", "num_static_lights",
        "num_dynamic_lights", "fallback", "_lists", "_at", "_columns",
    )

    def __init__(
        self,
        ambient_color: tuple[float, float, float] | None,
        sunlight_color: tuple[float, float, float] | None,
        sunlight: tuple[float, float, float] | None,
        sunlight_valid: bool | None,
        num_static_lights: int | None,
        num_dynamic_lights: int | None,
        fallback: list[Light],
        lists: tuple[tuple[LightColumns, list[int]], ...] = (),
        at: int = 0,
    ) -> None:
        self.ambient_color = ambient_color
        self.sunlight_color = sunlight_color
        self.sunlight = sunlight
        self.sunlight_valid = sunlight_valid
        self.num_static_lights = num_static_lights
        self.num_dynamic_lights = num_dynamic_lights
        self.fallback = fallback
        """Lights with a problem, decoded field by field (their problems already reported)."""
        self._lists = lists  # (columns, the first row of each frame of the batch, and past the last)
        self._at = at  # this frame's place in its batch
        self._columns: list[LightColumns] | None = None

    def runs(self) -> list[tuple[LightColumns, int, int]]:
        """(the batch's columns, first row, past the last) of the lights of each list that
        has any here: static, then dynamic."""
        b = self._at
        return [(cols, bounds[b], bounds[b + 1]) for cols, bounds in self._lists if bounds[b + 1] > bounds[b]]

    @property
    def columns(self) -> list[LightColumns]:
        """The plain lights of each list that has any here, as columns: static, then dynamic."""
        if self._columns is None:
            self._columns = [cols.rows(lo, hi) for cols, lo, hi in self.runs()]
        return self._columns

    @property
    def light_count(self) -> int:
        b = self._at
        return sum(bounds[b + 1] - bounds[b] for _, bounds in self._lists) + len(self.fallback)


_KINDS = [kind for _, _, kind in _LIGHT_FIELDS + _D3D_FIELDS]
_FLOAT_COLS = np.array([k == "f32" for k in _KINDS])
_REQUIRED_COLS = np.array(
    [n not in _OPTIONAL for n, _, _ in _LIGHT_FIELDS] + [False] * len(_D3D_FIELDS)
)
_COL = {name: j for j, (name, _, _) in enumerate(_LIGHT_FIELDS + _D3D_FIELDS)}
_PLAIN_STATE = np.zeros(256, bool)
_PLAIN_STATE[[EXACT, PRINTED, NONE]] = True  # the states a plain light's fields may have
_D3D_COLS = np.array([_COL[n] for n, _, _ in _D3D_FIELDS])
_INT_COLS = np.array([j for j, k in enumerate(_KINDS) if k != "f32"])


class _Reader:
    """Field-by-field decoding for the header and for lights with a problem.

    Problems of one light are gathered and reported once per kind, naming every field.
    """

    def __init__(self, img: MemoryImage, report: Callable[[Diagnostic], None], values) -> None:
        self.img = img
        self.report = report
        self.values = values
        self.found: list[tuple[str, str, int, str]] = []  # (code, field, line, detail)

    def number(self, index: int, kind: str, what: str) -> float | int | None:
        img = self.img
        s = img.state[index]
        line = int(img.line[index])
        if s == UNREADABLE:
            self.found.append(("unreadable", what, line, ""))
            return None
        if s == DAMAGED:
            self.found.append(("damaged", what, line, ""))
            return None
        if s == GARBAGE:
            text = img.garbage[index]
            self.found.append(("not-a-number", what, line, excerpt(text) if text else ""))
            return None
        if s == OUT_OF_RANGE:
            detail = f"{excerpt(img.garbage[index])} ({RANGE_NOTES[img.out_of_range[index]]})"
            self.found.append(("out-of-range", what, line, detail))
            return None
        if s == NONE:
            return None
        if kind == "f32":
            return float(self.values[index])
        if s == EXACT:
            raw = int(img.bits[index])
            if kind == "bool":
                return raw & 0xFF
            return raw - (1 << 32) if kind == "i32" and raw & 0x80000000 else raw
        value = float(img.printed[index])
        if s != FLOAT_TEXT:
            return int(value)
        # df printed this integer field as a float: recover the dword where 6 digits allow.
        bits, unique = int_from_float_text(value)
        if not unique:
            shown = excerpt(img.printed_text.get(index, repr(value)))
            self.found.append(("lossy", what, line, shown))
        if kind == "i32" and bits & 0x80000000:
            return bits - (1 << 32)
        return bits & 0xFF if kind == "bool" else bits

    def vec(self, first: int, names: str, what: str):
        parts = [self.number(first + i, "f32", f"{what}.{n}") for i, n in enumerate(names)]
        return None if any(p is None for p in parts) else tuple(parts)

    def flush(self, label: str, ref: LightRef | None) -> None:
        """Report what was found since the last flush, one diagnostic per kind."""
        found, self.found = self.found, []
        for code, severity, verb in (
            ("unreadable", "error", "memory unreadable (????????): missing, not zero"),
            ("damaged", "error", "its row or record was damaged (see that line): missing, not zero"),
            ("not-a-number", "error", "not a number"),
            ("lossy", "warning", "only a lossy df float was dumped: the integer is uncertain"),
            ("out-of-range", "error", "out of range for its type, read as missing"),
        ):
            items = [f for f in found if f[0] == code]
            if not items:
                continue
            fields = ", ".join(f[1] + (f" {f[3]}" if f[3] else "") for f in items)
            line = min(f[2] for f in items) or None
            self.report(_diag(line, severity, code, f"{label}{fields}: {verb}", ref))


def _flush(images: list[MemoryImage], state, bits, line) -> None:
    """Write every image's pending raw dwords into the stacked arrays, in one step; a later
    dump of a word replaces an earlier one."""
    records = _batch_records(images, take=True)
    if records is not None:
        for b, local, at, text in _scatter(records, state, bits, line):
            images[b].nonfinite.append((local, at, text))


def _scatter(rec: _Records, state, bits, line) -> list[tuple[int, int, int, str]]:
    """Write `rec` into the stacked arrays (a later dump of a word replaces an earlier
    one); returns (hit, word, line, dword) of each float word that holds NaN or infinity."""
    n_words = len(rec.words)
    # a platform-sized index: numpy scatters with it without converting it each time
    index = np.repeat((rec.first + rec.hit * WORDS - rec.offsets).astype(np.intp), rec.lengths)
    index += np.arange(n_words, dtype=np.intp)
    words, lines = rec.words, np.repeat(rec.lines, rec.lengths)
    inside = bool((rec.first >= 0).all() and (rec.first + rec.lengths <= WORDS).all())
    keep = None
    if not inside:  # a record running past either end of the struct
        local = index - np.repeat(rec.hit * WORDS, rec.lengths)
        keep = (local >= 0) & (local < WORDS)
    starts = rec.first + rec.hit * WORDS
    order = np.argsort(starts, kind="stable")
    if len(starts) > 1 and ((starts + rec.lengths)[order][:-1] > starts[order][1:]).any():
        # Overlapping dumps of one hit: keep each word's last occurrence.
        _, last = np.unique(index[::-1], return_index=True)
        chosen = np.zeros(len(index), bool)
        chosen[len(index) - 1 - last] = True
        keep = chosen if keep is None else keep & chosen
    if keep is not None and not keep.all():
        index, words, lines = index[keep], words[keep], lines[keep]
    state.reshape(-1)[index] = EXACT
    bits.reshape(-1)[index] = words
    line.reshape(-1)[index] = lines
    maybe = np.flatnonzero((words & 0x7F800000) == 0x7F800000)  # NaN or infinity as a float
    hit, local = np.divmod(index[maybe], WORDS)
    floats = _FLOAT_WORD[local]  # (an int word's bits may read as one: -1 does)
    maybe, hit, local = maybe[floats], hit[floats], local[floats]
    return [(h, w, int(lines[k]), f"0x{int(words[k]):08x}")
            for k, h, w in zip(maybe.tolist(), hit.tolist(), local.tolist())]


_SLOTS = layouts.STATIC_CAPACITY + layouts.DYNAMIC_CAPACITY
_STATIC_END = _STATIC0 + layouts.STATIC_CAPACITY * _LIGHT_WORDS
_DYNAMIC_END = _DYNAMIC0 + layouts.DYNAMIC_CAPACITY * _LIGHT_WORDS
_OUTSIDE_SLOTS = ((0, _STATIC0), (_STATIC_END, _DYNAMIC0), (_DYNAMIC_END, WORDS))
"""The words of world_lights in no light slot: the header, the dynamic count, the tail."""


@dataclass
class _SlotRecords:
    """A batch of hits each of whose records is a whole light slot or lies outside the
    slots, no slot dumped twice in a hit (what the scripts write): each slot's words are
    read from its record where it lies, with no per-hit image of the slots."""

    words: np.ndarray
    """The batch's dwords."""
    start: np.ndarray
    """(hits, static then dynamic slots): the first word of each slot's record in `words`,
    or ``missing`` (past the end) for a slot not dumped."""
    line: np.ndarray
    """(hits, slots): the line of each slot's record, 0 for none."""
    header: _Records | None
    """The records outside the slots."""

    @property
    def missing(self) -> int:
        return len(self.words)

    @staticmethod
    def of(images: list[MemoryImage]) -> _SlotRecords | None:
        """None when anything of the batch needs the image: a printed or damaged word, a
        record over part of a slot, a slot dumped twice, a float word holding NaN or
        infinity (each is decoded, and said, word by word)."""
        if any(img.written or img._pending or img._blocks or img.has_printed for img in images):
            return None
        rec = _batch_records(images, take=False)
        if rec is None:
            return None
        first, lengths = rec.first, rec.lengths
        end = first + lengths
        outside = np.zeros(len(first), bool)
        for lo, hi in _OUTSIDE_SLOTS:
            outside |= (first >= lo) & (end <= hi)
        slot = np.full(len(first), -1, np.int64)
        for (_, _, base, capacity), offset in zip(_LISTS, _LIST_SLOT0):
            rel = first - base
            whole = (lengths == _LIGHT_WORDS) & (rel >= 0) & (rel % _LIGHT_WORDS == 0) & (
                rel < capacity * _LIGHT_WORDS
            )
            slot[whole] = offset + rel[whole] // _LIGHT_WORDS
        is_slot = slot >= 0
        if not (outside | is_slot).all():
            return None
        maybe = np.flatnonzero((rec.words & 0x7F800000) == 0x7F800000)
        if len(maybe):
            k = np.searchsorted(rec.offsets, maybe, side="right") - 1
            if _FLOAT_WORD[first[k] + maybe - rec.offsets[k]].any():
                return None
        n = len(images)
        words = rec.words
        start = np.full(n * _SLOTS, len(words), np.int64)
        key = rec.hit[is_slot] * _SLOTS + slot[is_slot]
        at = rec.offsets[is_slot]
        start[key] = at
        if (start[key] != at).any():
            return None  # a slot dumped twice: the image decides which words stand
        line = np.zeros(n * _SLOTS, np.int32)
        line[key] = rec.lines[is_slot]
        header = rec.subset(outside) if outside.any() else None
        return _SlotRecords(words, start.reshape(n, _SLOTS), line.reshape(n, _SLOTS), header)


MAX_BATCH = 128
"""Hits decoded together: enough to spread numpy's per-call cost, few enough that the
stacked arrays stay near 10 MB whatever the log."""

_HEADER_FLOATS = np.arange(9)  # ambient, sun colour, sun vector
_HEADER_INTS = np.array([9, 0x104 // 4, 0x35A8 // 4])  # sun valid, the two counts
_LISTS = (
    ("static", 0x104 // 4, _STATIC0, layouts.STATIC_CAPACITY),
    ("dynamic", 0x35A8 // 4, _DYNAMIC0, layouts.DYNAMIC_CAPACITY),
)
_LIST_SLOT0 = tuple(sum(capacity for *_, capacity in _LISTS[:k]) for k in range(len(_LISTS)))
"""Each list's first slot in the slots taken together (static, then dynamic)."""


def decode_batch(
    images: list[MemoryImage], report: Callable[[Diagnostic], None]
) -> tuple[list[WorldState], dict[str, LightColumns]]:
    """The world state and lights of each image, reporting what is wrong.

    All images of a batch (the hits finished in one chunk of the log) are decoded together:
    headers and lights whose every word is plain come straight from stacked arrays; a
    header or light with any problem (unreadable, not a number, non-finite, missing, a
    lossy integer) is decoded field by field so each problem is named, on its line, with
    its light. Also returns every plain light of the batch per list, for checks that run
    over all of them at once.
    """
    direct = _SlotRecords.of(images)
    if direct is not None:
        done = _decode(images, report, direct)
        if done is not None:
            for img in images:
                img._runs = []
            return done
    return _decode(images, report, None)


def _decode(
    images: list[MemoryImage], report: Callable[[Diagnostic], None], direct: _SlotRecords | None
) -> tuple[list[WorldState], dict[str, LightColumns]] | None:
    """`decode_batch` from the stacked images, or, given `direct`, with each light read
    from its record: None then, having said nothing, when anything of the batch is not
    plain (the stacked images name it)."""
    n = len(images)
    # Given `direct`, only the words outside the slots are written (the header records)
    # and read (the header): the rest of the stacked arrays is never touched, so only
    # those words are cleared.
    make = np.zeros if direct is None else np.empty
    state = make((n, WORDS), np.uint8)
    bits = make((n, WORDS), np.uint32)
    printed = make((n, WORDS), np.float64)  # (read only where a word was printed: none here)
    line = make((n, WORDS), np.int32)
    if direct is not None:
        for a, z in _OUTSIDE_SLOTS:
            state[:, a:z] = NONE
            bits[:, a:z] = 0
            line[:, a:z] = 0
    if direct is None:
        for b, img in enumerate(images):
            if img._blocks:
                img._arrays()
            if img.written:
                state[b], bits[b], printed[b], line[b] = img.state, img.bits, img.printed, img.line
        _flush(images, state, bits, line)
        for b, img in enumerate(images):  # the per-hit views the careful path reads
            img.state, img.bits, img.printed, img.line = state[b], bits[b], printed[b], line[b]
    elif direct.header is not None:
        _scatter(direct.header, state, bits, line)  # its float words are finite: checked
    flat_state, flat_bits, flat_printed = state.reshape(-1), bits.reshape(-1), printed.reshape(-1)

    any_printed = any(img.has_printed for img in images)

    # A signalling NaN widened to float64 sets numpy's invalid flag: it stays a NaN, which
    # the checks below report, so the flag is not a warning of its own.
    def floats_at(index: np.ndarray) -> np.ndarray:
        exact = flat_bits[index].view(np.float32)
        with np.errstate(invalid="ignore"):
            if not any_printed:  # raw dwords only (the scripts' records): nothing to merge
                return exact.astype(np.float64)
            return np.where(flat_state[index] == EXACT, exact, flat_printed[index])

    def row_values(b: int) -> np.ndarray:
        """Every word of hit b as float, for the field-by-field path."""
        with np.errstate(invalid="ignore"):
            return np.where(state[b] == EXACT, bits[b].view(np.float32), printed[b])

    def ints_at(index: np.ndarray) -> np.ndarray:
        flat = index.reshape(-1) if index.ndim else index
        s = state.reshape(-1)[flat]
        signed = bits.reshape(-1)[flat].view(np.int32).astype(np.int64)
        if not any_printed:
            return signed.reshape(index.shape)
        with np.errstate(invalid="ignore"):  # NaN in float words: their int view is unused
            shown = np.nan_to_num(printed.reshape(-1)[flat], nan=0.0, posinf=0.0, neginf=0.0)
        return np.where(s == EXACT, signed, shown.astype(np.int64)).reshape(index.shape)

    rows = np.arange(n)[:, None] * WORDS
    head_state = state[:, : _HEADER_INTS.max() + 1][:, np.r_[_HEADER_FLOATS, _HEADER_INTS]]
    head_ints = ints_at(rows + _HEADER_INTS)
    head_floats = floats_at(rows + _HEADER_FLOATS)
    plain_head = ((head_state == EXACT) | (head_state == PRINTED)).all(axis=1) & np.isfinite(
        head_floats
    ).all(axis=1)
    if direct is not None and not plain_head.all():
        return None
    headers: list[tuple] = []
    head_values = head_floats.tolist()
    head_int_list = head_ints.tolist()
    for b, img in enumerate(images):
        if plain_head[b]:
            v, iv = head_values[b], head_int_list[b]
            headers.append(
                (tuple(v[0:3]), tuple(v[3:6]), tuple(v[6:9]), bool(iv[0] & 0xFF), iv[1], iv[2])
            )
            continue
        reader = _Reader(img, report, row_values(b))
        head = (
            reader.vec(0, "rgb", "ambient_color"),
            reader.vec(3, "rgb", "sunlight_color"),
            reader.vec(6, "xyz", "sunlight"),
            reader.number(9, "bool", "m_bSunlightValid"),
            reader.number(0x104 // 4, "i32", "num_static_lights"),
            reader.number(0x35A8 // 4, "i32", "num_dynamic_lights"),
        )
        reader.flush("", None)
        headers.append(head[:3] + (None if head[3] is None else bool(head[3]),) + head[3 + 1 :])

    lists: list[tuple[LightColumns, list[int]]] = []  # static, then dynamic: the order of _LISTS
    fallback: list[list[Light]] = [[] for _ in images]
    batch_columns: dict[str, LightColumns] = {}
    decoded_slots: list[tuple[list[int], dict[int, np.ndarray]]] = []  # per list

    def slots_of(b: int) -> dict[str, np.ndarray]:
        """The slots decoded as lights of frame b, per list."""
        return {
            name: dumped[b] if b in dumped else np.arange(sizes[b])
            for (name, *_), (sizes, dumped) in zip(_LISTS, decoded_slots)
        }
    for k, (list_name, count_word, first, capacity) in enumerate(_LISTS):
        list_offset = _LIST_SLOT0[k]  # its slots' columns in `direct.start`
        counts = [h[4 + k] for h in headers]

        def dumped_slots(b: int) -> np.ndarray:
            """The slots of frame b that hold any word of a light."""
            words = state[b, first : first + capacity * _LIGHT_WORDS].reshape(capacity, _LIGHT_WORDS)
            return np.flatnonzero((words[:, _ALL_WORDS] != NONE).any(axis=1))

        sizes = []  # slots 0..size-1 of a frame whose count is known
        dumped = {}  # the slots dumped of a frame whose count is not
        for b, count in enumerate(counts):  # (the direct lane knows every count: its header is plain)
            if count is None:
                dumped[b] = dumped_slots(b)
                sizes.append(len(dumped[b]))
            else:
                if not 0 <= count <= capacity:
                    if direct is not None:
                        return None  # the image says it, and reads what the slots hold
                    at = int(line[b, count_word]) or None
                    msg = f"num_{list_name}_lights is {count}: the client has {capacity} slots"
                    report(_diag(at, "error", "bad-count", msg, None))
                sizes.append(max(0, min(count, capacity)))
        decoded_slots.append((sizes, dumped))
        total = sum(sizes)
        frame_of = np.repeat(np.arange(n, dtype=np.int64), sizes)
        slot_of = np.arange(total, dtype=np.int64) - np.repeat(
            np.cumsum(sizes, dtype=np.int64) - sizes, sizes
        )
        for b, slots in dumped.items():
            slot_of[frame_of == b] = slots
        if not len(slot_of):
            continue
        if direct is None:
            W = (frame_of * WORDS + first + slot_of * _LIGHT_WORDS)[:, None] + _ALL_WORDS
            S = flat_state[W]
            F = floats_at(W)
            I = np.zeros(W.shape, np.int64)
            I[:, _INT_COLS] = ints_at(W[:, _INT_COLS])
            L = line.reshape(-1)[W]
        else:
            where = list_offset + slot_of
            at = direct.start[frame_of, where]
            if (at == direct.missing).any():
                return None
            # each light's record as a row of the words (a slice each), then its fields
            words, step = direct.words, direct.words.strides[0]
            raw = as_strided(words, (len(words) - _LIGHT_WORDS + 1, _LIGHT_WORDS), (step, step))[at][:, _ALL_WORDS]
            S = np.full(raw.shape, EXACT, np.uint8)
            with np.errstate(invalid="ignore"):  # an int field's bits may read as a NaN
                F = raw.view(np.float32).astype(np.float64)
            I = np.zeros(raw.shape, np.int64)
            I[:, _INT_COLS] = raw[:, _INT_COLS].view(np.int32)
            L = np.broadcast_to(direct.line[frame_of, where][:, None], raw.shape)  # one line a light
        kind = I[:, _COL["info.type"]]
        if direct is not None:
            # every word captured exactly, every float finite (checked): only the type can
            # make a light one with a problem
            if not ((kind >= 0) & (kind <= 2)).all():
                return None
            plain = np.ones(len(kind), bool)
        else:
            none = S == NONE
            present = ~none.all(axis=1)  # the slot holds some word of the light
            plain = (
                _PLAIN_STATE[S].all(axis=1)
                & ~(none & _REQUIRED_COLS).any(axis=1)
                & (kind >= 0)
                & (kind <= 2)
                & present
            )
            odd = ~np.isfinite(F)
            odd &= _FLOAT_COLS  # an int field's bits may read as NaN: they are not a float
            if odd.any():  # NaN or infinity in a captured float field
                plain &= ~(odd & ~none).any(axis=1)
        if plain.all():  # the usual case: no light with a problem, nothing to copy
            cols = LightColumns(list_name, slot_of, F, I, S, L)
            if direct is not None:  # every field of a light is on its record's line
                cols._lines = L[:, 0]
                cols._words = raw
            bounds = np.searchsorted(frame_of, np.arange(n + 1))
        else:
            cols = LightColumns(list_name, slot_of[plain], F[plain], I[plain], S[plain], L[plain])
            bounds = np.searchsorted(frame_of[plain], np.arange(n + 1))
        batch_columns[list_name] = cols
        lists.append((cols, bounds.tolist()))
        for row in np.flatnonzero(~plain).tolist():
            b, slot = int(frame_of[row]), int(slot_of[row])
            ref = LightRef.model_construct(list=list_name, index=slot)
            if not present[row]:
                at = int(line[b, count_word]) or None
                msg = (
                    f"{list_name} light {slot} missing: num_{list_name}_lights is {counts[b]}"
                    " but the capture holds no dump of that slot"
                )
                report(_diag(at, "error", "missing-slot", msg, ref))
            else:
                reader = _Reader(images[b], report, row_values(b))
                fallback[b].append(light_model(_light_record(reader, list_name, slot, first, ref)))
    for b, img in enumerate(images):
        if img.nonfinite:
            _report_nonfinite(img, slots_of(b), report)
        if img.bad_words:
            _report_overridden(img, slots_of(b), report)
    lists_ = tuple(lists)
    return [WorldState(*head, fallback[b], lists_, b) for b, head in enumerate(headers)], batch_columns


_WORLD_SCALARS = layouts.scalar_at("LightParms")


def _report_nonfinite(img: MemoryImage, slots: dict[str, np.ndarray], report) -> None:
    """Every NaN or infinity captured in a float field that belongs to the frame's state,
    on the line that carried it (a value dumped twice is reported twice)."""
    decoded = _decoded_words(slots)
    for index, line, text in img.nonfinite:
        if not decoded[index]:
            continue  # a slot past the client's count: stale memory, not a light
        value = float(img.printed[index]) if img.state[index] != EXACT else f32_from_bits(int(img.bits[index]))
        ref, label = _word_label(index)
        kind = "NaN" if text and _looks_nan(text) else spell_nonfinite(value)
        message = f"{label} is {kind} ({cut(text, 40)})"
        report(_diag(line or None, "error", "non-finite", message, ref))


def _word_label(index: int) -> tuple[LightRef | None, str]:
    """The light a word of world_lights belongs to, and how a message names the word."""
    where = layouts.light_slot(layouts.WORLD_LIGHTS_ADDRESS + 4 * index)
    if where is None:
        return None, ".".join(_WORLD_SCALARS.get(4 * index, ((f"+0x{4 * index:x}",), ""))[0])
    list_name, slot, offset = where
    ref = LightRef.model_construct(list=list_name, index=slot)
    return ref, f"{list_name} light {slot} " + ".".join(_RL.get(offset, ((f"+0x{offset:x}",), ""))[0])


def _decoded_words(slots: dict[str, np.ndarray]) -> np.ndarray:
    """The words of the frame's state: the header and each slot the counts (or the dumps)
    say is a light; a slot past the client's count is stale memory."""
    decoded = np.zeros(WORDS, bool)
    decoded[:_STATIC0] = True  # the header
    for list_name, count_word, first, _ in _LISTS:
        decoded[count_word] = True
        for slot in slots.get(list_name, np.zeros(0, np.int64)).tolist():
            decoded[first + slot * _LIGHT_WORDS : first + (slot + 1) * _LIGHT_WORDS] = True
    return decoded


def _report_overridden(img: MemoryImage, slots: dict[str, np.ndarray], report) -> None:
    """A word one dump printed as damage and a later dump gave a value: the value is used,
    and the damage is said (a light's figures may come from the later dump alone)."""
    decoded = _decoded_words(slots)
    said: set[int] = set()
    for index, line, text in img.bad_words:
        if not decoded[index] or index in said or img.state[index] not in (EXACT, PRINTED, FLOAT_TEXT):
            continue
        said.add(index)
        ref, label = _word_label(index)
        what = f"printed {excerpt(text)}, not a number" if text else "was in a damaged row or record"
        message = (f"{label}: this line's dump {what}; a later dump of the same word (line"
                   f" {int(img.line[index])}) gave the value used")
        report(_diag(line or None, "warning", "damaged-dump", message, ref))


def _looks_nan(text: str) -> bool:
    t = text.lower()
    return "nan" in t or "#ind" in t or (text.startswith("0x") and _bits_nan(int(text, 16)))


def _bits_nan(bits: int) -> bool:
    return (bits & 0x7F800000) == 0x7F800000 and bool(bits & 0x007FFFFF)


def light_records(cols: LightColumns) -> list[dict]:
    """Each plain light of `cols` as the values of a :class:`Light`, in field order, decoded
    column-wise: what `models` builds and what the streaming JSON writer prints."""
    list_name, F, I, S = cols.list_name, cols.F, cols.I, cols.S
    path, reason = path_for(list_name)
    slots = cols.slots.tolist()
    c = _COL
    present = S != NONE

    def column(name: str) -> list:
        j = c[name]
        vals = (F[:, j] if _KINDS[j] == "f32" else I[:, j]).tolist()
        return [v if ok else None for v, ok in zip(vals, present[:, j].tolist())]

    def group(prefix: str, names: str) -> list:
        js = [c[prefix + n] for n in names]
        vals = F[:, js].tolist()
        oks = present[:, js].all(axis=1).tolist()
        return [tuple(v) if ok else None for v, ok in zip(vals, oks)]

    has_d3d = present[:, _D3D_COLS].any(axis=1).tolist()
    d3d: list[dict | None] = [None] * len(slots)
    if any(has_d3d):
        fields = {
            "type": column("light.Type"),
            "diffuse": group("light.Diffuse.", "rgba"),
            "specular": group("light.Specular.", "rgba"),
            "ambient": group("light.Ambient.", "rgba"),
            "position": group("light.Position.", "xyz"),
            "direction": group("light.Direction.", "xyz"),
            "range": column("light.Range"),
            "falloff": column("light.Falloff"),
            "attenuation": list(zip(*(column(f"light.Attenuation{k}") for k in range(3)))),
            "theta": column("light.Theta"),
            "phi": column("light.Phi"),
        }
        for row, has in enumerate(has_d3d):
            if has:
                d3d[row] = {k: v[row] for k, v in fields.items()}
    types = I[:, c["info.type"]].tolist()
    cells = (I[:, c["cellID"]] & 0xFFFFFFFF).tolist()
    exact = ((S == EXACT) | ~present).all(axis=1).tolist()
    lines = cols.lines().tolist()
    position = group("info.offset.m_fOrigin.", "xyz")
    orientation = group("info.offset.q", "wxyz")
    color = group("info.color.", "rgb")
    intensity = F[:, c["info.intensity"]].tolist()
    falloff = F[:, c["info.falloff"]].tolist()
    cone = column("info.cone_angle")
    dist = column("distancesq")
    index = column("d3dLightIndex")
    return [
        {
            "list": list_name,
            "index": slot,
            "address": layouts.slot_address(list_name, slot),
            "type": LIGHT_TYPES[types[row]],
            "position": position[row],
            "orientation": orientation[row],
            "color": color[row],
            "intensity": intensity[row],
            "falloff": falloff[row],
            "cone_angle": cone[row],
            "cell_id": cells[row],
            "distance_sq": dist[row],
            "d3d_light_index": index[row],
            "d3d": d3d[row],
            "exact": exact[row],
            "line": lines[row],
            "path": path,
            "path_reason": reason,
        }
        for row, slot in enumerate(slots)
    ]


def light_model(record: dict) -> Light:
    """A :class:`Light` from a record of `light_records` or `_light_record` (values already
    decoded and range-checked by the parser)."""
    d3d = record["d3d"]
    if d3d is not None:
        record = record | {"d3d": build(D3DLight, **d3d)}
    return build(Light, **record)


def _light_record(reader: _Reader, list_name: str, slot: int, first: int, ref: LightRef) -> dict:
    """A light with a problem, decoded field by field so each problem is named once."""
    img = reader.img
    base = first + slot * _LIGHT_WORDS
    words = base + _ALL_WORDS
    lines = img.line[words]
    line = int(lines[lines > 0].min()) if (lines > 0).any() else 0
    label = f"{list_name} light {slot}"
    missing = [
        name
        for name, w, _ in _LIGHT_FIELDS
        if img.state[base + w] == NONE and name not in _OPTIONAL
    ]
    if missing:
        msg = f"{label}: {', '.join(missing)} missing from the dump (is the dt depth -r3?)"
        reader.report(_diag(line or None, "error", "missing-field", msg, ref))
    got = {name: reader.number(base + w, kind, name) for name, w, kind in _LIGHT_FIELDS}
    d3d = None
    if (img.state[base + np.array([w for _, w, _ in _D3D_FIELDS])] != NONE).any():
        d3d = _d3d({name: reader.number(base + w, kind, name) for name, w, kind in _D3D_FIELDS})
    reader.flush(f"{label}: ", ref)
    type_code = got["info.type"]
    light_type = None
    if type_code is not None:
        light_type = LIGHT_TYPES.get(int(type_code))
        if light_type is None:
            msg = f"{label}: LIGHTINFO.type {type_code} is none of 0 point, 1 directional, 2 spot"
            reader.report(_diag(line or None, "error", "bad-type", msg, ref))
    exact = bool((img.state[words][img.state[words] != NONE] == EXACT).all())
    path, reason = path_for(list_name)
    return {
        "list": list_name,
        "index": slot,
        "address": layouts.slot_address(list_name, slot),
        "type": light_type,
        "position": _tup(got, "info.offset.m_fOrigin.", "xyz"),
        "orientation": _tup(got, "info.offset.q", "wxyz"),
        "color": _tup(got, "info.color.", "rgb"),
        "intensity": got["info.intensity"],
        "falloff": got["info.falloff"],
        "cone_angle": got["info.cone_angle"],
        "cell_id": None if got["cellID"] is None else int(got["cellID"]),
        "distance_sq": got["distancesq"],
        "d3d_light_index": None if got["d3dLightIndex"] is None else int(got["d3dLightIndex"]),
        "d3d": d3d,
        "exact": exact,
        "line": line,
        "path": path,
        "path_reason": reason,
    }


def _tup(got: dict, prefix: str, names: str):
    parts = [got[prefix + c] for c in names]
    return None if any(p is None for p in parts) else tuple(float(p) for p in parts)


def _d3d(dv: dict) -> dict:
    def t(prefix: str, names: str):
        return _tup(dv, f"light.{prefix}.", names)

    return {
        "type": None if dv["light.Type"] is None else int(dv["light.Type"]),
        "diffuse": t("Diffuse", "rgba"),
        "specular": t("Specular", "rgba"),
        "ambient": t("Ambient", "rgba"),
        "position": t("Position", "xyz"),
        "direction": t("Direction", "xyz"),
        "range": dv["light.Range"],
        "falloff": dv["light.Falloff"],
        "attenuation": (dv["light.Attenuation0"], dv["light.Attenuation1"], dv["light.Attenuation2"]),
        "theta": dv["light.Theta"],
        "phi": dv["light.Phi"],
    }



def _diag(line, severity, code, message, ref) -> Diagnostic:
    return Diagnostic.model_construct(
        line=line, severity=severity, code=code, message=message, light=ref
    )
