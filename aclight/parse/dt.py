"""`dt` (display type) output -> words of the world-lights image.

cdb prints one member a line, `+0xOFF name : value`, names padded to 16 columns; a nested
struct indents its members 3 more spaces and restarts offsets at +0x000, unions repeat
offsets, arrays show their first element only. So members are keyed by their *path* of
names (resolved through the client's layouts), never by the printed offset, and nesting is
read from indentation. A block of member lines whose shape was seen before is decoded in
one vectorised step; anything unusual takes the line-by-line path that names each problem.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.lib.stride_tricks import as_strided

from .. import layouts
from ..schemas import Diagnostic
from .image import WORDS, MemoryImage, group_rows
from .text import RAW_PAD, excerpt
from .values import FLT_MAX, INT_RANGES, fits, parse_float, parse_int

# The value is everything after ": " up to its last non-space: `.*\S` takes it in one pass
# (a lazy `.*?\s*\Z` retried the whole run of spaces after each character: n² on a line of
# spaces or tabs followed by anything else).
FIELD = re.compile(r"( *)\+0x([0-9a-fA-F]+) ([^\s:]+) *:(?: (.*\S|))?\s*\Z")
_BLOCK_FIELD = re.compile(r"^( *\+0x[0-9a-fA-F]+ [^\s:]+) *: ?([^\n]*)", re.M)
_UNREADABLE = re.compile(r"\?\?+\Z")

MAX_SHAPES = 16
"""Block shapes remembered for the bulk path (a capture has two or three)."""
MAX_KEY = 240
"""The longest fixed text of a line a shape may have (cdb's are under 80 characters)."""
_PAD = RAW_PAD
assert _PAD >= MAX_KEY + 16  # a key read past a short last line meets zeros

# Bytes a float value may hold in the bulk path. Within them float() accepts exactly
# FLOAT_GRAMMAR (no spaces, underscores, NaN words or other scripts' digits), so the bulk
# and the careful path read every text alike; a text with any other byte takes the careful
# path, which names what is wrong with it.
_FLOAT_CHARS = b"0123456789.+-eE"
_FLOAT_BYTE = np.zeros(256, bool)
_FLOAT_BYTE[list(_FLOAT_CHARS)] = True
_LOW_BYTES = np.array([(1 << (8 * k)) - 1 for k in range(9)], np.uint64)  # the low k bytes of a word

# The first top-level member of each struct we decode, to name a dump cdb printed without
# its command (inside a breakpoint's command string nothing is echoed).
_FIRST_MEMBER = {layouts.STRUCTS[s][0].name: s for s in ("LightParms", "RenderLight", "LIGHTINFO")}
_FIRST_MEMBER["Type"] = "_D3DLIGHT9"

_UNSEEN = object()
_WORLD = layouts.WORLD_LIGHTS_ADDRESS

# a line's first 8 bytes, little-endian, for the records a piece may start with
_LINE_KIND = np.zeros(256, np.int8)
_LINE_KIND[[32, 9, 43]] = 1  # " ", tab, "+": a dt member line
_ACL1_MEM, _ACL1_END, _ACL1_BEG, _ACL1_VTX, _ACL1_TRI = (
    int.from_bytes(t, "little") for t in (b"ACL1 mem", b"ACL1 end", b"ACL1 beg", b"ACL1 vtx", b"ACL1 tri"))

# Where a dump of a struct with no address can only be one thing.
_SINGLETON_ADDRESS = {"LightParms": layouts.WORLD_LIGHTS_ADDRESS}


@dataclass
class _Plan:
    """A block shape seen before: its lines' fixed text and where each value goes.

    Every line of a block of this shape starts with the same key text (indent, offset,
    name, padding, ": "); member lines that hold no value (struct and array headers) are
    the same whole line every time.
    """

    struct: str
    lines: int
    first_key: str
    key_words: np.ndarray  # (lines, width): each row's fixed text, 8 bytes a word (little-endian u64)
    key_masks: np.ndarray  # the bytes of each word that are fixed text (none past the row's key)
    key_len: np.ndarray  # each row's fixed length
    fixed_rows: np.ndarray  # rows that are fixed text through their end
    float_rows: np.ndarray
    int_rows: np.ndarray
    int_ranges: list[tuple[int, int]]  # what each int row's kind can hold
    rows: np.ndarray  # every value row: the floats, then the ints
    words: np.ndarray  # relative word (from the struct's base) of each, same order
    last_word: int
    distinct_words: bool  # no two rows name the same word (no union member read twice)
    end_stack: tuple[tuple[int, str], ...]


@dataclass
class DtDump:
    """One `dt` command's output, fed to the image as its lines arrive."""

    struct: str | None
    base: int | None
    line: int
    type_name: str | None = None
    listing: bool = False  # a type layout (no address): no values to read
    stack: list[tuple[int, str]] = field(default_factory=list)
    started: bool = False
    reported: bool = False
    next_dump: Callable[[int], DtDump] | None = None
    """The dump that follows this one when its members start over without a command line
    in between (the next `dt` of the same command line, if any)."""

    # -- the bulk path ------------------------------------------------------------------
    def feed_block(
        self,
        block: str,
        first_line: int,
        image: MemoryImage,
        report: Callable[[Diagnostic], None],
        bulk: BulkReader,
        start: int,
        lines: int | None = None,
    ) -> DtDump:
        """A run of member lines (at offset `start` of the chunk `bulk` is reading): left to
        the bulk reader when it starts a dump and has a shape seen before; line by line,
        after the blocks held so far, otherwise. Returns the dump the block ended in."""
        if self.listing:
            return self
        if not self.stack and bulk.defer(self, block, start, first_line, image, report, lines):
            return self
        bulk.flush()  # a dump that goes on: its earlier blocks first, in order
        return self.feed_lines(block, first_line, image, report)

    def feed_lines(self, block: str, first_line: int, image: MemoryImage, report) -> DtDump:
        """Every member line of `block`; returns the dump the last line belonged to."""
        dump = self
        for i, text in enumerate(block.split("\n")):
            if text.strip():
                dump = dump.feed_line(text, first_line + i, image, report)
        return dump

    # -- the careful path ----------------------------------------------------------------
    def feed_line(
        self, text: str, line: int, image: MemoryImage, report: Callable[[Diagnostic], None]
    ) -> DtDump:
        """One member line; returns the dump it belongs to (a new one when the struct's
        first member comes again: a second dump that lost its command line)."""
        if self.listing:
            return self
        m = FIELD.match(text.rstrip("\r"))
        if not m:
            if "+0x" in text:
                msg = f"malformed dt line {excerpt(text.strip(), 80)}"
                report(_diag(line, "error", "malformed", msg))
            return self
        indent, name, value = len(m.group(1)), m.group(3), m.group(4)
        while self.stack and self.stack[-1][0] >= indent:
            self.stack.pop()
        if not self.stack and self.started and self.struct is not None and name == _first_name(self.struct):
            return self._next(line, report).feed_line(text, line, image, report)
        self._member(indent, name, value, line, image, report)
        return self

    def _next(self, line: int, report) -> DtDump:
        """The dump whose members start at `line`, where this dump's start over."""
        following = self.next_dump(line) if self.next_dump is not None else None
        if following is not None and following.struct is not None:
            following.next_dump = self.next_dump
            return following
        if self.struct in _SINGLETON_ADDRESS:  # the same memory again: one dump, not two
            return DtDump(struct=self.struct, base=_SINGLETON_ADDRESS[self.struct], line=line,
                          next_dump=self.next_dump)
        msg = (
            f"a second {self.struct} dump starts here with no dt command before it: its"
            " address is unknown, so its values are not used (nor written over the first)"
        )
        report(_diag(line, "warning", "no-address", msg))
        return DtDump(struct=self.struct, base=None, line=line, reported=True,
                      next_dump=self.next_dump)

    def _member(self, indent: int, name: str, value, line: int, image: MemoryImage, report) -> None:
        if not self.stack and self.struct is None:
            self.struct = _FIRST_MEMBER.get(name)
            if self.struct is None and not self.reported:
                self.reported = True
                msg = f"dt dump of an unknown struct (first member {excerpt(name)}): ignored"
                report(_diag(line, "warning", "unknown-struct", msg))
        if self.struct is None:
            return
        if self.base is None:
            self.base = _SINGLETON_ADDRESS.get(self.struct)
            if self.base is None and not self.reported:
                self.reported = True
                msg = (
                    f"dt dump of {self.struct} with no address: its list and slot are unknown,"
                    " so it is not used (give dt the address)"
                )
                report(_diag(line, "warning", "no-address", msg))
        self.started = True
        path = tuple(n for _, n in self.stack) + (name,)
        self.stack.append((indent, name))
        leaf = layouts.leaves(self.struct).get(path)
        if leaf is None or self.base is None:
            return
        offset, kind = leaf
        address = self.base + offset
        if not layouts.in_world_lights(address):
            return
        index = (address - layouts.WORLD_LIGHTS_ADDRESS) // 4
        if value is None or value == "":
            image.put_garbage(index, "", line)
            return
        if _UNREADABLE.match(value) or value.startswith("Memory read error"):
            image.put_unreadable(index, line)
            return
        number = parse_float(value) if kind == "f32" else parse_int(value)
        if kind == "ptr" and value.startswith("(null)"):
            number = 0
        if number is None:
            image.put_garbage(index, value, line)
            return
        if not fits(kind, value, number):
            image.put_out_of_range(index, value, line, kind)
            return
        image.put_printed(index, float(number), line, text=value)


def _learn(struct: str, block: str) -> _Plan | None:
    """The plan of a block whose every line is a member line, or None."""
    pairs = _BLOCK_FIELD.findall(block)
    texts = block.split("\n")[:-1]
    if not pairs or len(pairs) != len(texts):
        return None
    return _make_plan(struct, tuple(key for key, _ in pairs), texts)


def _make_plan(struct: str, keys: tuple[str, ...], texts: list[str]) -> _Plan | None:
    """The float and int rows of a block, or None when any row is not a plain member."""
    leaves = layouts.leaves(struct)
    known = layouts.member_paths(struct)
    stack: list[tuple[int, str]] = []
    float_rows, float_words, int_rows, int_words, int_ranges = [], [], [], [], []
    fixed, fixed_rows = [], []
    for row, key in enumerate(keys):
        m = FIELD.match(key + " :")
        if not m:
            return None
        indent, name = len(m.group(1)), m.group(3)
        while stack and stack[-1][0] >= indent:
            stack.pop()
        path = tuple(n for _, n in stack) + (name,)
        stack.append((indent, name))
        if not stack[:-1] and row and name == _first_name(struct):
            return None  # a second dump of the same struct without an echo in between
        text = texts[row]
        if not text.isascii():
            return None
        leaf = leaves.get(path)
        if leaf is None:
            if path not in known:
                return None  # not a member of this struct: the careful path says so
            fixed.append(text.removesuffix("\r"))
            fixed_rows.append(row)
            continue
        offset, kind = leaf
        colon = text.find(":")
        if offset % 4 or text[colon : colon + 2] != ": ":
            return None
        fixed.append(text[: colon + 2])
        if kind == "f32":
            float_rows.append(row)
            float_words.append(offset // 4)
        else:
            int_rows.append(row)
            int_words.append(offset // 4)
            int_ranges.append(INT_RANGES[kind])
    if not float_rows and not int_rows:
        return None  # nothing to read
    if max(len(k) for k in fixed) > MAX_KEY:
        return None
    lengths = np.array([len(k) for k in fixed], np.int64)
    width = -(-max(len(k) for k in fixed) // 8)
    words = np.zeros((len(fixed), width), np.uint64)
    masks = np.zeros((len(fixed), width), np.uint64)
    for row, key in enumerate(fixed):
        raw = key.encode("ascii")
        for col in range(0, len(raw), 8):
            piece = raw[col : col + 8]
            words[row, col // 8] = int.from_bytes(piece.ljust(8, b"\0"), "little")
            masks[row, col // 8] = (1 << (8 * len(piece))) - 1
    return _Plan(
        struct=struct,
        lines=len(keys),
        first_key=fixed[0],
        key_words=words,
        key_masks=masks,
        key_len=lengths,
        fixed_rows=np.array(fixed_rows, np.int64),
        float_rows=np.array(float_rows, np.int64),
        int_rows=np.array(int_rows, np.int64),
        int_ranges=int_ranges,
        rows=np.array(float_rows + int_rows, dtype=np.int64),
        words=np.array(float_words + int_words, dtype=np.int64),
        last_word=max(float_words + int_words),
        distinct_words=len(set(float_words + int_words)) == len(float_words + int_words),
        end_stack=tuple(stack),
    )


class BulkReader:
    """Reads the `dt` blocks of a chunk of text together.

    A block that starts a dump and has a shape seen before is held back, and the dump
    takes the state it will have once read. When the chunk ends (or anything must see the
    image first), every held block is checked and read in a few numpy steps per shape: the
    fixed text of every line compared byte for byte, every float value's bytes checked
    against the grammar and parsed in one call. A block that fails any check is read by
    the careful path, line by line, from the state its dump had before it.
    """

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled
        self.shapes: dict[tuple[str, int], list[_Plan]] = {}
        self._known = 0
        self._text = ""
        self._ascii = False
        self._buf: np.ndarray | None = None
        self._newlines: np.ndarray | None = None
        self._words: np.ndarray | None = None
        self._raw = b""
        self._given: bytes | None = None
        self._pool: np.ndarray | None = None
        self._last_plan: _Plan | None = None
        self._ints: dict[str, int | None] = {}
        self._held: list[tuple] = []

    def begin(self, text: str, raw: memoryview | None = None) -> None:
        """A new chunk: the blocks held from the last one must have been flushed. `raw`,
        when at hand, holds its bytes and then zeros (``Decoder.raw``)."""
        self._text, self._ascii = text, text.isascii()
        self._buf = self._newlines = None
        fits = raw is not None and len(raw) >= len(text) + _PAD
        self._given = raw if self._ascii and fits else None

    def _prepare(self) -> None:
        size = len(self._text) + _PAD
        if self._given is not None:  # the chunk's bytes with zeros after them: read in place
            self._raw = self._given[: len(self._text)]
            self._buf = np.frombuffer(self._given, np.uint8, size)
            self._newlines = np.flatnonzero(self._buf == 10)
            self._words = np.ndarray((size - 7,), "<u8", self._buf, 0, (1,))
            return
        raw = self._raw = self._text.encode("ascii")
        # The bytes go into one buffer kept from chunk to chunk (a fresh one a chunk costs
        # its page faults), with zeros past the end: a key read past a short last line
        # meets bytes no key has.
        if self._pool is None or len(self._pool) < size:
            self._pool = np.zeros(max(size, 2 * len(self._pool) if self._pool is not None else size), np.uint8)
        pool = self._pool
        pool[: len(raw)] = np.frombuffer(raw, np.uint8)
        pool[len(raw) : size] = 0
        self._buf = pool[:size]
        self._newlines = np.flatnonzero(self._buf == 10)
        # the 8 bytes from every offset, as one little-endian word: keys compare 8 at once
        self._words = np.ndarray((size - 7,), "<u8", pool, 0, (1,))

    def pieces(self) -> tuple[list, list, list, list] | None:
        """The chunk cut as ``stream._PIECE`` cuts it, in numpy steps: (kind, start, end,
        lines) of each run of member lines (kind 1), of `ACL1 mem|begin|end ` records (2)
        and of each other line (0), ends past the newline; and, where the pattern sees
        single lines, runs of `ACL1 vtx|tri ` records (3). None for a chunk that is not
        ASCII (its characters are not its bytes) or when the bulk path is off."""
        if not (self._ascii and self.enabled) or not self._text:
            return None
        self._prepare()
        buf, nl, words = self._buf, self._newlines, self._words
        starts = np.empty_like(nl)
        starts[0] = 0
        starts[1:] = nl[:-1] + 1
        first = buf[starts]
        kind = _LINE_KIND[first]  # 1 for a member line's first byte, else 0
        maybe = np.flatnonzero(first == 65)  # "A": a record maybe
        if len(maybe):
            at = starts[maybe]
            head = words[at]  # 8 bytes from the line start (zeros past the end)
            record = (((head == _ACL1_MEM) | (head == _ACL1_END)) & (buf[at + 8] == 32)) | (
                (head == _ACL1_BEG) & (buf[at + 8] == 105) & (buf[at + 9] == 110)
                & (buf[at + 10] == 32))
            kind[maybe[record]] = 2
            geometry = ((head == _ACL1_VTX) | (head == _ACL1_TRI)) & (buf[at + 8] == 32)
            kind[maybe[geometry]] = 3
        cut = np.ones(len(kind), bool)
        cut[1:] = (kind[1:] != kind[:-1]) | (kind[1:] == 0)
        at = np.flatnonzero(cut)
        lines = np.diff(np.append(at, len(kind)))
        ends = nl[at + lines - 1] + 1
        return kind[at].tolist(), starts[at].tolist(), ends.tolist(), lines.tolist()

    def defer(
        self, dump: DtDump, block: str, start: int, first_line: int, image, report, lines=None
    ) -> bool:
        if not (self._ascii and self.enabled):
            return False
        struct = dump.struct
        if struct is None:
            head = block.split(":", 1)[0].split()
            struct = _FIRST_MEMBER.get(head[-1] if head else "")
        base = dump.base
        if base is None and struct is not None:
            base = _SINGLETON_ADDRESS.get(struct)
        if struct is None or base is None:
            return False
        rel, misaligned = divmod(base - _WORLD, 4)
        if misaligned or rel < 0:
            return False
        lines = block.count("\n") if lines is None else lines
        plan = self._shape(struct, block, lines)
        if plan is None or rel + plan.last_word >= WORDS:
            return False
        self._held.append((dump, plan, start, first_line, image, report, rel,
                           (dump.struct, dump.base, dump.started)))
        dump.struct, dump.base, dump.started = struct, base, True
        dump.stack = list(plan.end_stack)
        image.touched = True  # the frame is not empty, whatever the checks find
        return True

    def _shape(self, struct: str, block: str, lines: int) -> _Plan | None:
        last = self._last_plan  # dumps of one shape come one after another
        if last is not None and last.struct == struct and last.lines == lines and block.startswith(last.first_key):
            return last
        for plan in self.shapes.get((struct, lines), ()):
            if block.startswith(plan.first_key):
                self._last_plan = plan
                return plan
        if self._known >= MAX_SHAPES:
            return None
        plan = _learn(struct, block)
        if plan is not None:
            self.shapes.setdefault((struct, lines), []).append(plan)
            self._known += 1
        return plan

    def flush(self) -> None:
        """Read every held block."""
        if not self._held:
            return
        held, self._held = self._held, []
        if self._buf is None:
            self._prepare()
        groups: dict[int, list[int]] = {}
        for k, entry in enumerate(held):
            groups.setdefault(id(entry[1]), []).append(k)
        values: list[list | None] = [None] * len(held)
        for ks in groups.values():
            self._read(held, ks, values)
        for entry, got in zip(held, values):  # in the order of the text: a later dump wins
            dump, plan, start, first_line, image, report, rel, before = entry
            if got is not None:
                image.put_printed_block(rel, plan, got, first_line)
                continue
            dump.struct, dump.base, dump.started = before
            dump.stack = []
            end = int(self._newlines[np.searchsorted(self._newlines, start) + plan.lines - 1]) + 1
            dump.feed_lines(self._text[start:end], first_line, image, report)

    def _read(self, held: list[tuple], ks: list[int], values: list) -> None:
        """Read the blocks `ks` (all of one shape) into `values`: each block's numbers in
        the plan's order, left None for a block that fails a check."""
        plan: _Plan = held[ks[0]][1]
        starts = np.array([held[k][2] for k in ks], np.int64)
        ok, floats, int_begin, int_end = self._check(plan, starts)
        good = np.flatnonzero(ok)
        if not len(good):
            return
        if len(plan.int_rows):
            ints, fits = self._ints_of(plan, int_begin[good], int_end[good])
            if not fits.all():
                good, ints = good[fits], ints[fits]
            block_values = np.concatenate([floats[good], ints], axis=1)
        else:
            block_values = floats[good]
        for j, b in enumerate(good.tolist()):
            values[ks[b]] = block_values[j]

    def _check(self, plan: _Plan, starts: np.ndarray):
        """The checks of blocks of one shape in numpy steps: (ok, floats, int_begin,
        int_end), the last two each int text's span (after its key, up to its newline)."""
        buf, nl = self._buf, self._newlines
        n = len(starts)
        first = np.searchsorted(nl, starts)
        ends = nl[first[:, None] + np.arange(plan.lines)]  # each line's newline
        begins = np.empty_like(ends)
        begins[:, 0] = starts
        begins[:, 1:] = ends[:, :-1] + 1
        # each line's first `width` words in one row gather (a view: row i is the words
        # at bytes i, i + 8, ...; the padding keeps the last line's row inside the buffer)
        width = plan.key_words.shape[1]
        rows = as_strided(self._words, (len(self._words) - 8 * (width - 1), width), (1, 8))
        words = rows[begins.ravel()].reshape(n, plan.lines, width)
        ok = ((words & plan.key_masks) == plan.key_words).all(axis=(1, 2))
        if len(plan.fixed_rows):
            stop = ends[:, plan.fixed_rows]
            stop = stop - (buf[stop - 1] == 13)  # a CR before the LF
            ok &= (stop - begins[:, plan.fixed_rows] == plan.key_len[plan.fixed_rows]).all(axis=1)
        # float values: from after the key to the end of the line, less trailing blanks
        vs = begins[:, plan.float_rows] + plan.key_len[plan.float_rows]
        ve = ends[:, plan.float_rows].copy()
        for _ in range(4):
            tail = buf[np.maximum(ve - 1, 0)]
            blank = ((tail == 32) | (tail == 9) | (tail == 13)) & (ve > vs)
            if not blank.any():
                break
            ve -= blank
        else:
            ok &= ~blank.any(axis=1)
        ok &= (ve > vs).all(axis=1)
        nf = len(plan.float_rows)
        floats = np.zeros((n, nf))
        if nf and ok.any():
            a, b = vs[ok].ravel(), ve[ok].ravel()
            parsed = np.zeros(len(a))
            # "0", most of what a dump prints, needs no parsing; the other texts are
            # gathered into one run, a blank after each, and parsed in one call
            todo = np.flatnonzero((b - a != 1) | (buf[a] != 48))
            if len(todo):
                parsed[todo] = self._parse_texts(a[todo], b[todo])
            floats[ok] = parsed.reshape(-1, nf)
            with np.errstate(invalid="ignore"):
                ok &= (np.abs(floats) <= FLT_MAX).all(axis=1)  # NaN: a text outside the grammar
        int_begin = begins[:, plan.int_rows] + plan.key_len[plan.int_rows]
        return ok, floats, int_begin, ends[:, plan.int_rows]

    def _parse_texts(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The float each text ``buf[a:b]`` reads as; NaN for a text outside the grammar.

        A capture prints the same few numbers hit after hit, so the texts are grouped by
        their bytes (``_group``) and each distinct text is parsed once."""
        if len(a) < 256:
            return self._parse_run(a, b)
        first, inverse = self._group(a, b, 2)
        return self._parse_run(a[first], b[first])[inverse]

    def _group(self, a: np.ndarray, b: np.ndarray, n_words: int, tag: np.ndarray | None = None):
        """The texts ``buf[a:b]`` grouped by their bytes (and `tag`, when given), as
        ``image.group_rows`` groups rows: each text's length, tag and first `n_words`
        words; a text longer than those words is a group of its own."""
        length = b - a
        words = self._words
        lanes = [length.astype(np.uint64)]
        if tag is not None:
            lanes.append(tag.astype(np.uint64))
        for w in range(n_words):
            lanes.append(words[a + 8 * w] & _LOW_BYTES[np.clip(length - 8 * w, 0, 8)])
        long = length > 8 * n_words
        if long.any():
            lanes.append(np.where(long, np.arange(1, len(a) + 1), 0).astype(np.uint64))
        return group_rows(np.stack(lanes, axis=1))

    def _parse_run(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """`_parse_texts` without the grouping: every text gathered into one run for strtod."""
        buf = self._buf
        length = b - a
        total = int(length.sum())
        run = np.repeat(a - (np.cumsum(length) - length), length) + np.arange(total)
        chars = buf[run]
        if _FLOAT_BYTE[chars].all():  # no blank inside a text, no byte outside the grammar
            joined = np.full(total + len(a), 32, np.uint8)
            joined[np.arange(total) + np.repeat(np.arange(len(a)), length)] = chars
            # Within these bytes strtod accepts what float() does, no more; a text it
            # accepts only in part stops the run (an error, or a short count).
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", DeprecationWarning)
                    parsed = np.fromstring(joined.tobytes(), np.float64, sep=" ")
            except ValueError:
                parsed = None
            if parsed is not None and len(parsed) == len(a):
                return parsed
        raw = self._raw  # find the texts at fault, one by one
        return np.array([_grammar_float(bytes(raw[x:y])) for x, y in zip(a.tolist(), b.tolist())], np.float64)

    def _ints_of(self, plan: _Plan, begin: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The int values of blocks (their texts' spans, a column per int row) as floats,
        and whether each block's every text reads as an int in its row's range. Each
        distinct text of a row is read and checked once."""
        width = len(plan.int_rows)
        a, b = begin.ravel(), end.ravel()
        row = np.tile(np.arange(width), len(begin))
        if len(a) >= 256:
            reps, inverse = self._group(a, b, 4, row)  # the texts read: one a group
        else:
            reps, inverse = np.arange(len(a)), np.arange(len(a))
        text, cache = self._text, self._ints
        read = [cache[t] if t in cache else self._int(t)
                for t in [text[x:y] for x, y in zip(a[reps].tolist(), b[reps].tolist())]]
        fits = np.array([v is not None and plan.int_ranges[r][0] <= v <= plan.int_ranges[r][1]
                         for v, r in zip(read, row[reps].tolist())], bool)
        values = np.array([float(v) if f else 0.0 for v, f in zip(read, fits.tolist())], np.float64)
        return values[inverse].reshape(-1, width), fits[inverse].reshape(-1, width).all(axis=1)

    def _int(self, text: str) -> int | None:
        value = parse_int(text)
        if len(self._ints) < 4096:  # a capture has a few dozen distinct int texts
            self._ints[text] = value
        return value


def _grammar_float(text: bytes) -> float:
    """The float a text in the grammar reads as; NaN (a failed check) for any other."""
    if text.translate(None, _FLOAT_CHARS):
        return math.nan
    try:
        return float(text)
    except ValueError:
        return math.nan


def _first_name(struct: str) -> str:
    return layouts.STRUCTS[struct][0].name


def _diag(line: int, severity: str, code: str, message: str) -> Diagnostic:
    return Diagnostic.model_construct(
        line=line, severity=severity, code=code, message=message, light=None
    )
