"""The cdb log reader: lines in, frames and diagnostics out, streaming.

A log interleaves prompt echoes (`0:000> cmd`, `1:001:x86> `, `0: kd> `, a remote
`[HOST\\user (tcp ...)] ` prefix), the output of each command, and noise cdb prints anywhere
(banners, module loads, register dumps, symbol warnings). The reader classifies each line by
its own shape, keeps the command that is producing output, and collects one frame per
breakpoint hit. An empty command line repeats the last command; since every dump lands on
addresses, a repeated dump rewrites the same words: one dump, not two.
"""

from __future__ import annotations

import binascii
import re
from collections.abc import Callable
from functools import lru_cache
from dataclasses import dataclass, field

import numpy as np
from numpy.lib.stride_tricks import as_strided

from .. import layouts
from ..errors import CaptureError, OnError
from ..schemas import Cell, Diagnostic, Frame, HardwareSlot, LightRef, Placement, Vertex, build
from . import expr
from .dt import BulkReader, DtDump
from .image import MAX_BATCH, MemoryImage, RecordRun, WorldState, decode_batch
from .text import RAW_PAD, cut, excerpt
from .values import f32_from_bits, fits_f32, parse_address, parse_float

MAX_LINE_CHARS = 64 * 1024
"""Longer lines are reported and skipped: cdb's longest are under 1 KiB, so they are damage."""

_PIECE = re.compile(
    r"((?:[ \t+][^\n]*+\n)+)|((?:ACL1 (?:mem|begin|end) [^\n]*+\n)+)|([^\n]*+\n)"
)
_PROMPT = re.compile(
    r"(?:\[[^\]\n]*\]\s?)?(?:\d+:\s?kd|\d+:\d+(?::[A-Za-z0-9_]+)?|kd)>(?: (.*)|\s*)\Z"
)
# The rest of the row up to its last non-space, in one pass (see dt.FIELD).
_ROW = re.compile(r"([0-9a-fA-F]{8}(?:`[0-9a-fA-F]{8})?)  +(\S(?:.*\S)?)\s*\Z")
_BREAK = re.compile(
    r"(Breakpoint \d+ hit)\s*\Z"
    r"|\([0-9a-fA-F]+\.[0-9a-fA-F]+\): (.*?) - code [0-9a-fA-F]+ \((?:first|second) chance\)"
)
_ELEMENT = re.compile(r"\[[0-9]+\] @ ([0-9a-fA-F`]+)\s*\Z")
_LOCAL = re.compile(r"(?:Local var|Global var) @ (0x[0-9a-fA-F`]+) Type (\S+)")
_HEX8 = re.compile(r"[0-9a-fA-F]{8}\Z")
_ADDRESS_FIELD = re.compile(r"[0-9a-fA-F]{8} ")
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\ufffd]")

_RESUME = frozenset("g gc gh gn gu p pa pc pt t ta tc tt wt".split())
_MEMORY_COMMANDS = {
    "dd": "dword", "dp": "pointer", "dq": "qword", "df": "float",
    "dds": "symbols", "dps": "symbols", "dqs": "symbols",
}
_OTHER_DISPLAY = frozenset("db dc dw da du dD dy dyb dyd dpa dpu".split())
_DT_OPTIONS_WITH_ARG = frozenset({"-n", "-s", "-l"})
_RECORD_FIELDS = {"cell": 10, "vtx": 9, "tri": 5, "hwslot": 2, "begin": 1, "end": 1}
MAX_BINARY_REPORTS = 20
MAX_DIAGNOSTICS = 10_000
"""Diagnostics listed per capture; the rest are counted by kind (see CaptureParser.keep)."""


class CellData:
    """A cell dump as decoded and checked, its model built when first asked for (a log
    re-dumps each cell hit after hit; a reader that keeps only the latest builds one)."""

    __slots__ = ("cell_id", "_parts", "_model")

    def __init__(self, cell_id: int, parts: tuple) -> None:
        self.cell_id = cell_id
        self._parts = parts
        self._model: Cell | None = None

    def model(self) -> Cell:
        if self._model is None:
            self._model = _cell_model(*self._parts)
            self._parts = ()
        return self._model


@dataclass
class FrameData:
    """One breakpoint hit as decoded: lights still in columns, cells still in arrays, until
    a model is wanted."""

    index: int
    line: int
    trigger: str | None
    world: WorldState | None
    cell_data: list[CellData]
    hardware_slots: list[HardwareSlot]

    @property
    def light_count(self) -> int:
        return self.world.light_count if self.world else 0

    @property
    def cells(self) -> list[Cell]:
        return [c.model() for c in self.cell_data]

    def header(self) -> dict:
        """The frame's fields before its lights, in the model's order."""
        w = self.world
        return {
            "index": self.index,
            "line": self.line,
            "trigger": self.trigger,
            "ambient_color": w.ambient_color if w else None,
            "sunlight_color": w.sunlight_color if w else None,
            "sunlight": w.sunlight if w else None,
            "sunlight_valid": w.sunlight_valid if w else None,
            "num_static_lights": w.num_static_lights if w else None,
            "num_dynamic_lights": w.num_dynamic_lights if w else None,
        }

    def model(self, lights: list) -> Frame:
        return build(Frame, **self.header(), lights=lights, cells=self.cells, hardware_slots=self.hardware_slots)


@dataclass
class _CellBuilder:
    cell_id: int
    line: int
    placement: Placement | None
    vertices: np.ndarray  # (n, 7) uint32: x y z nx ny nz diffuse
    vertex_seen: np.ndarray
    triangles: np.ndarray  # (n, 3)
    triangle_seen: np.ndarray


@dataclass
class _FrameBuilder:
    line: int
    trigger: str | None
    image: MemoryImage = field(default_factory=MemoryImage)
    cells: dict[int, _CellBuilder] = field(default_factory=dict)
    hardware_slots: list[HardwareSlot] = field(default_factory=list)
    site: bool = False  # opened by an `ACL1 begin` record: its `ACL1 end` closes it

    @property
    def empty(self) -> bool:
        return not (self.image.touched or self.cells or self.hardware_slots)


class CaptureParser:
    """Feed text, get frames. Diagnostics accumulate in `diagnostics`.

    ``on_error=OnError.RAISE`` stops at the first error with a :class:`CaptureError` that
    carries the diagnostics found until then.
    ``bulk=False`` reads every dt line by the careful path (the reference the bulk path is
    tested against: both give the same frames and diagnostics).
    """

    def __init__(
        self, source: str = "<stdin>", on_error: OnError | str = OnError.COLLECT, bulk: bool = True
    ) -> None:
        self.source = source
        self.on_error = OnError.of(on_error)
        self.diagnostics: list[Diagnostic] = []
        self.lines = 0
        self.frames_emitted = 0
        self.ended = False
        self._frame = _FrameBuilder(line=1, trigger=None)
        self._out: list[tuple[_FrameBuilder, int, list[CellData]]] = []
        self._decoded: list[FrameData] = []
        self.batch_hook: Callable[[dict], None] | None = None
        """Called with each batch's plain lights per list (the checks that run on arrays)."""
        self._last_command: str | None = None
        self._pending: list[str] = []
        self._dt: DtDump | None = None
        self._memory: str | None = None
        self._columns: int | None = None
        self._extent: tuple[int, int] | None = None
        self._bulk = BulkReader(enabled=bulk)
        self._next_dump = self._dump_from_queue  # one bound method, not one a dump
        self._unlisted: dict[tuple[str, str], int] = {}
        self._binary_lines = 0

    # -- reporting -----------------------------------------------------------------------
    def report(self, diagnostic: Diagnostic) -> None:
        self.keep(diagnostic)
        if self.on_error is OnError.RAISE and diagnostic.severity == "error":
            raise CaptureError(self.source, diagnostic.line, diagnostic.message, self.diagnostics)

    def keep(self, diagnostic: Diagnostic) -> None:
        """Keep a diagnostic; past MAX_DIAGNOSTICS only count it, by severity and code, so
        a damaged gigabyte costs no more memory than a clean one."""
        if len(self.diagnostics) < MAX_DIAGNOSTICS:
            self.diagnostics.append(diagnostic)
        else:
            key = (diagnostic.severity, diagnostic.code)
            self._unlisted[key] = self._unlisted.get(key, 0) + 1

    def _say(self, line, severity, code, message, light=None) -> None:
        self.report(
            Diagnostic.model_construct(
                line=line, severity=severity, code=code, message=message, light=light
            )
        )

    # -- feeding -------------------------------------------------------------------------
    def feed(self, text: str, raw: bytes | None = None) -> list[FrameData]:
        """Consume complete lines (text ending in a newline); return the frames finished.
        `raw`, when given, is the text's bytes, one for each character if it is ASCII.

        A line longer than MAX_LINE_CHARS is reported and skipped, never parsed.
        """
        if len(text) > MAX_LINE_CHARS:
            done = 0
            for start, end in _long_lines(text):
                self._feed(text[done:start])
                self.lines += 1
                msg = (
                    f"a line of {end - start:,} characters, longer than any cdb prints"
                    f" (the limit is {MAX_LINE_CHARS:,}): skipped, not parsed"
                )
                self._say(self.lines, "warning", "line-too-long", msg)
                done = end + 1
            if done:
                text, raw = text[done:], None
        self._feed(text, raw)
        return self._take_decoded()

    def _feed(self, text: str, raw: bytes | None = None) -> None:
        if not text.endswith("\n"):  # no piece matches a line without its end: drop it at
            text, raw = text[: text.rfind("\n") + 1], None  # once, not retried at each character
        self._bulk.begin(text, raw)
        self._feed_pieces(text, *(self._bulk.pieces() or _pattern_pieces(text)))

    def _feed_pieces(self, text: str, kinds: list, starts: list, ends: list, counts: list) -> None:
        """Every piece of `text` in order: (kind, start, end, lines) as ``_pattern_pieces``
        or, in numpy steps, ``BulkReader.pieces`` cut it."""
        line = self.lines
        bulk, report = self._bulk, self.report
        for kind, start, end, lines in zip(kinds, starts, ends, counts):
            if kind == 1:
                if self._dt is None:
                    self._dt = self._dump_from_queue(line + 1)
                self._dt = self._dt.feed_block(text[start:end], line + 1, self._frame.image, report, bulk, start, lines)
                line += lines
            elif kind == 2:
                line = self._records(text, start, end, lines, line)
            elif kind == 3:
                line = self._geometry(start, lines, line)
            else:
                line += 1
                self.lines = line
                stop = end - 2 if end - 2 >= start and text[end - 2] == "\r" else end - 1  # one CR off
                self._line(text[start:stop], line)
        self._bulk.flush()
        self.lines = line

    def _take_decoded(self) -> list[FrameData]:
        out, self._decoded = self._decoded + self._decode_ready(), []
        return out

    def close(self, partial: str = "") -> list[FrameData]:
        """End of input: a cut-off last line is reported, then the open frame is finished."""
        if partial.strip():
            msg = "the log ends in the middle of this line; it is ignored"
            self._say(self.lines + 1, "warning", "truncated", msg)
        if self._binary_lines > MAX_BINARY_REPORTS:
            more = self._binary_lines - MAX_BINARY_REPORTS
            self._say(None, "warning", "binary", f"{more} more lines of binary data not listed")
        self._boundary(None, self.lines + 1)
        frames = self._take_decoded()
        self.list_unlisted()
        return frames

    def list_unlisted(self) -> None:
        """One diagnostic for each kind of those counted past MAX_DIAGNOSTICS."""
        for (severity, code), count in sorted(self._unlisted.items()):
            self.diagnostics.append(Diagnostic.model_construct(
                line=None, severity=severity, code=code, light=None,
                message=f"{count:,} more {code} {severity}s not listed (the first"
                        f" {MAX_DIAGNOSTICS:,} diagnostics of the capture are)",
            ))
        self._unlisted = {}

    def _decode_ready(self) -> list[FrameData]:
        """Decode every hit finished so far, all in one batch."""
        self._bulk.flush()
        ready, self._out = self._out, []
        if not ready:
            return []
        touched = [fb.image for fb, _, _ in ready if fb.image.touched]
        worlds, columns = decode_batch(touched, self.report) if touched else ([], {})
        if self.batch_hook is not None and columns:
            self.batch_hook(columns)
        it = iter(worlds)
        return [
            FrameData(
                index=index,
                line=fb.line,
                trigger=fb.trigger,
                world=next(it) if fb.image.touched else None,
                cell_data=cells,
                hardware_slots=fb.hardware_slots,
            )
            for fb, index, cells in ready
        ]

    # -- one line that is not a dt member ------------------------------------------------
    def _line(self, text: str, line: int) -> None:
        kind, a, b = _classify(text)
        if kind is _COMMAND:
            self._command(a, line)
        elif kind is _ROW_LINE:
            self._row(a, b, line)
        elif kind is _RECORD:
            self._record(text, line)
        elif kind is _BOUNDARY:
            self._boundary(a, line)
        elif kind is _SCRIPT_WARNING:
            self._say(line, "warning", "script-warning", a)
        elif kind is _ELEMENT_LINE:
            self._element(a, line)
        elif kind is _LOCAL_LINE:
            self._local(a, b, line)
        elif kind is _QUIT:
            self._boundary(None, line)
            self.ended = True
        elif kind is _BINARY:
            self._binary_lines += 1
            if self._binary_lines <= MAX_BINARY_REPORTS:
                self._say(line, "warning", "binary", "binary data, not cdb text: ignored")

    # -- commands ------------------------------------------------------------------------
    def _command(self, text: str, line: int) -> None:
        text = text.strip()
        if not text:
            if self._last_command is None:
                return
            text = self._last_command  # an empty line repeats the last command
        else:
            self._last_command = text
        self._dt = None
        resumes, dumps, self._memory, self._columns, self._extent = _analyse_command(text)
        if resumes:
            self._boundary(None, line)
        self._pending = list(dumps[1:])
        if dumps:
            self._dt = self._dt_dump(dumps[0], line)

    def _dump_from_queue(self, line: int) -> DtDump:
        if not self._pending:
            return DtDump(struct=None, base=None, line=line)
        return self._dt_dump(self._pending.pop(0), line)

    def _dt_dump(self, command: str, line: int) -> DtDump:
        """The dump a `dt` command line starts: the struct and address it names."""
        struct, base, type_name, listing, warning = _parse_dt(command)
        if warning:
            self._say(line, "warning", "unknown-struct", warning)
        dump = DtDump(struct, base, line, type_name, listing)
        dump.next_dump = self._next_dump  # "dt a; dt b": b's members follow a's
        return dump

    # -- memory rows ---------------------------------------------------------------------
    def _row(self, address_text: str, rest: str, line: int) -> None:
        address = parse_address(address_text)
        if address is None or self._memory == "other":
            return
        tokens = rest.split()
        kind = self._memory or _guess_row(tokens)
        if kind == "pointer":
            kind = "qword" if "`" in address_text else "dword"
        if kind == "symbols":
            tokens, kind = tokens[:1], ("qword" if "`" in tokens[0] else "dword")
        if not any(layouts.in_world_lights(address + 8 * i) for i in range(len(tokens) + 1)):
            return  # a disassembly line or other memory: nothing to write, nothing to wait for
        self._bulk.flush()  # a dt block read before this row must be written before it
        image = self._frame.image
        unit = 8 if kind == "qword" else 4
        per_row = (self._columns if self._memory else None) or ROW_VALUES[kind]
        extent = self._extent if self._memory else None
        past = extent is not None and extent[0] <= address < extent[1] < address + unit * len(tokens)
        if len(tokens) > per_row or past:
            # a token split in two (a form feed, a stray space) or one too many: where each
            # value belongs is lost, so the row's own words are read as unreadable and
            # nothing is written past them (into the next field or light)
            words = per_row * unit // 4
            if extent is not None and extent[0] <= address < extent[1]:
                words = min(words, (extent[1] - address) // 4)
            first = (address - layouts.WORLD_LIGHTS_ADDRESS) // 4
            for index in range(first, first + words):
                image.put_damaged(index, line)
            where = _light_label(address)
            if len(tokens) > per_row:
                said = f"where its command prints {per_row} a row"
            else:
                said = f"running past {extent[1]:08x}, the end of what its command asked for"
            msg = (f"{kind} row at {address:08x}{where} has {len(tokens)} values {said}:"
                   " its values cannot be placed, so none is used")
            self._say(line, "error", "bad-row", msg, _light_ref(address))
            return
        for i, token in enumerate(tokens):
            at = address + unit * i
            index = (at - layouts.WORLD_LIGHTS_ADDRESS) // 4
            if kind == "qword":
                halves = token.split("`")
                if len(halves) == 2 and all(_HEX8.match(h) for h in halves):
                    words = np.array([int(halves[1], 16), int(halves[0], 16)], np.uint32)
                    image.put_bits(at, words, line)
                elif set(token) <= set("?`"):
                    image.put_unreadable(index, line)
                    image.put_unreadable(index + 1, line)
                else:
                    image.put_garbage(index, token, line)
                    image.put_garbage(index + 1, token, line)
            elif kind == "dword":
                if _HEX8.match(token):
                    image.put_bits(at, np.array([int(token, 16)], np.uint32), line)
                elif set(token) == {"?"}:
                    image.put_unreadable(index, line)
                else:
                    image.put_garbage(index, token, line)
            else:
                value = parse_float(token)
                if set(token) == {"?"}:
                    image.put_unreadable(index, line)
                elif value is None:
                    image.put_garbage(index, token, line)
                elif not fits_f32(token, value):  # df prints float32, whatever the field
                    image.put_out_of_range(index, token, line, "f32")
                else:
                    image.put_printed(index, value, line, text=token, as_float=True)

    # -- dt headers ----------------------------------------------------------------------
    def _element(self, address_text: str, line: int) -> None:
        address = parse_address(address_text)
        template = self._dt
        struct = template.struct if template else None
        self._dt = DtDump(struct=struct, base=address, line=line)

    def _local(self, address_text: str, type_name: str, line: int) -> None:
        struct = layouts.resolve_type(type_name)
        self._dt = DtDump(struct=struct, base=parse_address(address_text), line=line)

    # -- the project's own records -------------------------------------------------------
    def _records(self, text: str, start: int, end: int, count: int, line: int) -> int:
        """A run of `ACL1 mem`, `begin` and `end` records (`count` lines from offset `start`
        of the chunk `text`), the bulk of a scripted capture; returns the last line. The mem
        records of the whole run are decoded in one step, then handed to the frame each
        belongs to as the begin records go by."""
        bulk = self._bulk
        bulk.flush()  # dt blocks read before these records are written before them
        if bulk._buf is not None and bulk._ascii:  # the chunk's bytes are at hand
            decoded = _decode_mem_records(text, bulk._buf, *_line_bounds(bulk._newlines, start, count))
        else:
            block = text[start:end]
            decoded = _decode_mem_records(block) if block.isascii() else None
        if decoded is None:
            texts = text[start:end].split("\n")
            texts.pop()
            for i, record in enumerate(texts):
                self._record(record.removesuffix("\r"), line + 1 + i)
            self.lines = line + len(texts)
            return self.lines
        n_lines, other, texts, addresses, counts, words = decoded
        if other:
            is_mem = np.ones(n_lines, bool)
            is_mem[other] = False
            where = np.flatnonzero(is_mem)
        else:
            where = np.arange(n_lines)
        run, kept = RecordRun.of(addresses, counts, words, where + (line + 1))
        done = 0
        for k, o in enumerate(other + [n_lines]):
            upto = o - k  # the mem records before line o: the k other lines are not
            if upto > done:
                self._frame.image.put_records(run, kept[done], kept[upto])
                done = upto
            if o < n_lines:
                self._record(texts[k].removesuffix("\r"), line + 1 + o)
        self.lines = line + n_lines
        return self.lines

    def _geometry(self, start: int, count: int, line: int) -> int:
        """A run of `ACL1 vtx` and `ACL1 tri` records (the cells' vertex buffers, most of a
        hall-like capture) at offset `start` of the chunk: decoded and written in one step
        when every record is well formed and lands in a cell of this hit, each record at
        its own index; otherwise record by record, which names each fault. Returns the
        last line."""
        bulk = self._bulk
        starts, ends = _line_bounds(bulk._newlines, start, count)
        decoded = _decode_geometry(bulk._buf, starts, ends)
        if decoded is None or not self._put_geometry(*decoded):
            text = bulk._text
            for i, (a, b) in enumerate(zip(starts.tolist(), ends.tolist())):
                self._record(text[a:b].removesuffix("\r"), line + 1 + i)
        self.lines = line + count
        return self.lines

    def _put_geometry(self, vtx: np.ndarray, tri: np.ndarray) -> bool:
        """Write decoded vtx rows (cell, index, 7 words) and tri rows (cell, index, 3
        corners) into their cells; False, writing nothing, when any would be refused or
        two share a cell and index (the record-by-record path decides those)."""
        cells = self._frame.cells
        writes = []
        for rows, limit_attr, kind in ((vtx, "vertices", 0), (tri, "triangles", 1)):
            if not len(rows):
                continue
            ids = rows[:, 0]
            # (sets and a sort, not np.unique: that one imports numpy.ma, a tenth of a cold start)
            for cell_id in sorted(set(ids.tolist())):
                cell = cells.get(cell_id)
                if cell is None:
                    return False
                mine = rows[ids == cell_id] if (ids != cell_id).any() else rows
                index = mine[:, 1].astype(np.int64)
                ordered = np.sort(index)
                if ordered[-1] >= len(getattr(cell, limit_attr)) or (ordered[1:] == ordered[:-1]).any():
                    return False
                writes.append((cell, kind, index, mine))
        for cell, kind, index, mine in writes:
            if kind == 0:
                cell.vertices[index] = mine[:, 2:9]
                cell.vertex_seen[index] = True
            else:
                cell.triangles[index] = mine[:, 2:5]
                cell.triangle_seen[index] = True
        return True

    def _record(self, text: str, line: int) -> None:
        parts = text.split()
        kind = parts[1] if len(parts) > 1 else ""
        if kind == "mem":
            self._mem_record(parts, line)
            return
        want = _RECORD_FIELDS.get(kind)
        if want is None:
            self._say(line, "error", "bad-record", f"unknown record kind {excerpt(kind)}")
            return
        fields = parts[2:]
        if len(fields) != want:
            msg = f"ACL1 {kind} record has {len(fields)} fields, expected {want}"
            self._say(line, "error", "bad-record", msg)
            return
        if kind == "begin":
            self._boundary(fields[0], line, site=True)
            return
        if kind == "end":
            # the dump of this hit is complete: the frame is finished now, not at the next
            # hit, so a live view shows it while cdb waits at the next breakpoint
            # a hit the scripts bracketed stays a frame even when nothing in it could be
            # read, so the frames after it keep their numbers
            if not self._frame.empty or self._frame.site:
                self._boundary(None, line, force=True)
            return
        if not all(_HEX8.match(f) for f in fields):
            bad = next(f for f in fields if not _HEX8.match(f))
            msg = f"ACL1 {kind} record: {excerpt(bad)} is not eight hex digits"
            self._say(line, "error", "not-a-number", msg)
            return
        values = [int(f, 16) for f in fields]
        getattr(self, f"_rec_{kind}")(values, line)

    def _mem_record(self, parts: list[str], line: int) -> None:
        if len(parts) < 4 or not _HEX8.match(parts[2]):
            self._say(line, "error", "bad-record", "ACL1 mem record needs an address and dwords")
            return
        address = int(parts[2], 16)
        self._bulk.flush()
        image = self._frame.image
        tokens = parts[3:]
        first = (address - layouts.WORLD_LIGHTS_ADDRESS) // 4
        slot_end = _slot_end(address)
        cut = next((i for i, t in enumerate(tokens) if len(t) != 8 and set(t) != {"?"}), None)
        if cut is None and slot_end is not None and address + 4 * len(tokens) > slot_end:
            # the scripts print a slot a record: a record running into the next slot has a
            # dword too many, and which one is not known, so none of them is used
            for index in range(first, first + (slot_end - address) // 4):
                image.put_damaged(index, line)
            msg = (f"ACL1 mem record at {address:08x}{_light_label(address)} has {len(tokens)}"
                   f" dwords and runs {address + 4 * len(tokens) - slot_end} bytes into the next"
                   " slot: its values cannot be placed, so none is used")
            self._say(line, "error", "bad-record", msg, _light_ref(address))
            return
        for i, token in enumerate(tokens[:cut]):
            index = first + i
            if _HEX8.match(token):
                image.put_bits(address + 4 * i, np.array([int(token, 16)], np.uint32), line)
            elif set(token) == {"?"}:
                image.put_unreadable(index, line)
            else:
                image.put_garbage(index, token, line)
        if cut is not None:
            # a dword cut in two (or two run together): what comes before it stands; the
            # rest of the record, up to the end of its slot, cannot be placed
            end = first + len(tokens)
            if slot_end is not None:
                end = min(end, (slot_end - layouts.WORLD_LIGHTS_ADDRESS) // 4)
            for index in range(first + cut, end):
                image.put_damaged(index, line)
            msg = (f"ACL1 mem record at {address:08x}{_light_label(address)}: dword {cut}"
                   f" {excerpt(tokens[cut])} is not eight hex digits, so the dwords from it on"
                   " cannot be placed and are not used")
            self._say(line, "error", "bad-record", msg, _light_ref(address + 4 * cut))

    def _rec_cell(self, v: list[int], line: int) -> None:
        cell_id, nvert, ntri = v[0], v[1], v[2]
        if nvert > 1 << 20 or ntri > 1 << 21:
            msg = f"cell 0x{cell_id:08x}: {nvert} vertices / {ntri} triangles is not believable"
            self._say(line, "error", "bad-record", msg)
            return
        q = [f32_from_bits(x) for x in v[3:10]]
        self._frame.cells[cell_id] = _CellBuilder(
            cell_id=cell_id,
            line=line,
            placement=Placement.model_construct(origin=tuple(q[4:7]), rotation=tuple(q[0:4])),
            vertices=np.zeros((nvert, 7), np.uint32),
            vertex_seen=np.zeros(nvert, bool),
            triangles=np.zeros((ntri, 3), np.int64),
            triangle_seen=np.zeros(ntri, bool),
        )

    def _cell_for(self, cell_id: int, what: str, index: int, limit_attr: str, line: int):
        cell = self._frame.cells.get(cell_id)
        if cell is None:
            msg = f"{what} {index} of cell 0x{cell_id:08x} comes before that cell's record"
            self._say(line, "error", "bad-record", msg)
            return None
        if index >= len(getattr(cell, limit_attr)):
            limit = len(getattr(cell, limit_attr))
            msg = f"{what} {index} of cell 0x{cell_id:08x}: the cell record promised {limit}"
            self._say(line, "error", "bad-record", msg)
            return None
        return cell

    def _rec_vtx(self, v: list[int], line: int) -> None:
        cell = self._cell_for(v[0], "vertex", v[1], "vertices", line)
        if cell is not None:
            cell.vertices[v[1]] = v[2:9]
            cell.vertex_seen[v[1]] = True

    def _rec_tri(self, v: list[int], line: int) -> None:
        cell = self._cell_for(v[0], "triangle", v[1], "triangles", line)
        if cell is not None:
            cell.triangles[v[1]] = v[2:5]
            cell.triangle_seen[v[1]] = True

    def _rec_hwslot(self, v: list[int], line: int) -> None:
        where = layouts.light_slot(v[1])
        ref = None
        if where is not None and where[2] == 0:
            ref = LightRef.model_construct(list=where[0], index=where[1])
        else:
            msg = f"hardware slot {v[0]}: 0x{v[1]:08x} is not the start of a world_lights slot"
            self._say(line, "warning", "bad-slot", msg)
        self._frame.hardware_slots.append(
            HardwareSlot.model_construct(slot=v[0], light=ref, address=v[1], line=line)
        )

    # -- frames --------------------------------------------------------------------------
    def _boundary(self, trigger: str | None, line: int, site: bool = False, force: bool = False) -> None:
        """A breakpoint hit (or the end): finish the open frame, start the next. An empty
        frame is not finished (a hit with no dump) unless `force`."""
        frame = self._frame
        if frame.empty and not force:
            if site and frame.trigger:
                trigger = f"{trigger} ({frame.trigger})"
            # nothing holds an empty frame: it is reopened here, not made anew
            frame.line, frame.trigger, frame.site = line, trigger or frame.trigger, site or frame.site
        else:
            cells = [self._finish_cell(c) for c in frame.cells.values()]
            self._out.append((frame, self.frames_emitted, [c for c in cells if c is not None]))
            self.frames_emitted += 1
            if len(self._out) >= MAX_BATCH:
                self._decoded += self._decode_ready()
            self._frame = _FrameBuilder(line=line, trigger=trigger, site=site)
        if self._dt is not None and self._dt.started:
            self._dt = None

    def _finish_cell(self, cb: _CellBuilder) -> CellData | None:
        """The cell's checks, said now; its model is built later (``CellData``)."""
        label = f"cell 0x{cb.cell_id:08x}"
        missing_v = np.flatnonzero(~cb.vertex_seen)
        missing_t = np.flatnonzero(~cb.triangle_seen)
        if missing_v.size or missing_t.size:
            parts = [f"{n.size} of {len(seen)} {what}" for n, seen, what in (
                (missing_v, cb.vertex_seen, "vertices"), (missing_t, cb.triangle_seen, "triangles")) if n.size]
            msg = f"{label}: {' and '.join(parts)} missing from the dump"
            self._say(cb.line, "error", "missing-field", msg)
        with np.errstate(invalid="ignore"):  # a signalling NaN is widened quietly, then said
            floats = cb.vertices[:, :6].copy().view(np.float32).astype(np.float64)
        bad = ~np.isfinite(floats).all(axis=1) & cb.vertex_seen
        if bad.any():
            msg = f"{label}: vertices {_ranges(np.flatnonzero(bad))} carry NaN or infinity"
            self._say(cb.line, "error", "non-finite", msg)
        placement = cb.placement
        if placement is not None and not np.isfinite(
            np.array(placement.origin + placement.rotation)
        ).all():
            self._say(cb.line, "error", "non-finite", f"{label}: placement holds NaN or infinity")
        nvert = len(cb.vertex_seen)
        tri_ok = cb.triangle_seen & (cb.triangles < nvert).all(axis=1)
        bad_tri = cb.triangle_seen & ~tri_ok
        if bad_tri.any():
            msg = f"{label}: triangles {_ranges(np.flatnonzero(bad_tri))} index past the vertices"
            self._say(cb.line, "error", "bad-record", msg)
        return CellData(cb.cell_id, (cb, floats, tri_ok, placement))


def _cell_model(cb: _CellBuilder, floats: np.ndarray, tri_ok: np.ndarray, placement) -> Cell:
    nvert = len(cb.vertex_seen)
    seen = cb.vertex_seen
    remap = np.cumsum(seen) - 1
    usable = tri_ok & seen[np.minimum(cb.triangles, nvert - 1)].all(axis=1) if nvert else tri_ok
    vertices = [
        Vertex.model_construct(
            position=tuple(floats[i, 0:3].tolist()),
            normal=tuple(floats[i, 3:6].tolist()),
            diffuse=int(cb.vertices[i, 6]),
        )
        for i in np.flatnonzero(seen)
    ]
    triangles = [tuple(int(remap[k]) for k in t) for t in cb.triangles[usable]]
    return Cell.model_construct(
        cell_id=cb.cell_id,
        placement=placement,
        vertices=vertices,
        triangles=triangles,
        line=cb.line,
    )


def _pattern_pieces(text: str) -> tuple[list, list, list, list]:
    """The pieces of `text` as ``_PIECE`` finds them: (kind, start, end, lines) of each run of
    member lines (kind 1), of `ACL1 mem|begin|end ` records (2) and of each other line (0),
    ends past the newline. The careful reader's cut, and any chunk that is not ASCII."""
    kinds, starts, ends, counts = [], [], [], []
    for m in _PIECE.finditer(text):
        kind = 1 if m.group(1) is not None else 2 if m.group(2) is not None else 0
        kinds.append(kind)
        starts.append(m.start())
        ends.append(m.end())
        counts.append(m.group(0).count("\n") if kind else 1)
    return kinds, starts, ends, counts


_VTX_FIELDS, _TRI_FIELDS = _RECORD_FIELDS["vtx"], _RECORD_FIELDS["tri"]
_HEX_VALUE = np.full(256, 255, np.uint8)
_HEX_VALUE[np.frombuffer(b"0123456789", np.uint8)] = np.arange(10)
_HEX_VALUE[np.frombuffer(b"abcdef", np.uint8)] = np.arange(10, 16)
_HEX_VALUE[np.frombuffer(b"ABCDEF", np.uint8)] = np.arange(10, 16)


def _line_bounds(newlines: np.ndarray, start: int, count: int) -> tuple[np.ndarray, np.ndarray]:
    """(starts, newlines) of `count` lines from offset `start` of the chunk."""
    first = int(np.searchsorted(newlines, start))
    ends = newlines[first : first + count]
    starts = np.empty_like(ends)
    starts[0] = start
    starts[1:] = ends[:-1] + 1
    return starts, ends


def _decode_geometry(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray):
    """The vtx rows (cell, index, x, y, z, nx, ny, nz, diffuse) and tri rows (cell, index,
    a, b, c) of a run of records (lines `starts` to `ends`), as uint32; None unless every
    record is exactly `ACL1 vtx|tri ` and its fields, each eight hex digits after one
    space, then the line end (CRLF or LF)."""
    stop = ends - (buf[ends - 1] == 13)  # a CR before the LF
    is_vtx = buf[starts + 5] == ord("v")
    out = []
    for fields, rows in ((_VTX_FIELDS, is_vtx), (_TRI_FIELDS, ~is_vtx)):
        s = starts[rows]
        width = 9 + 9 * fields - 1
        if not len(s):
            out.append(np.zeros((0, fields), np.uint32))
            continue
        if ((stop[rows] - s) != width).any():
            return None
        text = as_strided(buf, (len(buf) - width, width), (1, 1))[s]  # (n, width) bytes
        body = text[:, 8:].reshape(len(s), fields, 9)  # " xxxxxxxx" a field
        if (body[:, :, 0] != 32).any():
            return None
        nibbles = _HEX_VALUE[body[:, :, 1:]]
        if (nibbles == 255).any():
            return None
        value = np.zeros((len(s), fields), np.uint32)
        for k in range(8):
            value = (value << np.uint32(4)) | nibbles[:, :, k]
        out.append(value)
    return out[0], out[1]


_MAX_DWORDS = 64
"""The most dwords a record's line may hold (the scripts print at most 0x37)."""
RECORD_PAD = 9 * (_MAX_DWORDS + 1) + 8
"""Bytes the records' reader may read past the start of a run's last line."""
assert RECORD_PAD <= RAW_PAD  # the chunk's buffers hold that many after its bytes
_TOKEN = np.arange(_MAX_DWORDS + 1)


def _decode_mem_records(
    source: str, buf: np.ndarray | None = None, starts: np.ndarray | None = None, ends: np.ndarray | None = None
):
    """A run of records (each line starting `ACL1 mem `, `ACL1 begin ` or `ACL1 end `) of
    ASCII `source` decoded in one step: (lines, the lines that are not mem records and
    their texts, addresses, dword counts, dwords of the mem records); None when any mem
    record is not well formed, leaving the run to the record-by-record path that names the
    fault. `buf` holds `source`'s bytes and at least RECORD_PAD bytes after the run, and
    `starts` and `ends` are the starts and newlines of the run's lines in it, when the
    caller has them; else the run is all of `source`.

    Well formed: `ACL1 mem `, then the address and each dword as eight hex digits, one
    space before each, and nothing else before the line end (CRLF or LF).
    """
    if buf is None:
        raw = source.encode("ascii")
        buf = np.zeros(len(raw) + RECORD_PAD, np.uint8)
        buf[: len(raw)] = np.frombuffer(raw, np.uint8)
        ends = np.flatnonzero(buf[: len(raw)] == 10)
        starts = np.empty_like(ends)
        starts[0] = 0
        starts[1:] = ends[:-1] + 1
    is_mem = buf[starts + 5] == ord("m")  # the run's pattern saw "ACL1 mem|begin|end "
    other = np.flatnonzero(~is_mem).tolist()
    other_texts = [source[a:z] for a, z in zip(starts[other].tolist(), ends[other].tolist())]
    s = starts[is_mem]
    e = ends[is_mem]
    cr = buf[e - 1] == 13  # a CR before the LF
    tail = e - cr - s - 17  # after "ACL1 mem " and the address
    counts = tail // 9
    if not len(s) or not ((tail % 9 == 0) & (counts >= 1) & (counts <= _MAX_DWORDS)).all():
        return None
    # Each line's tokens (the address, then its dwords) as a row, 9 bytes apart from 9 past
    # the line's start, as wide as the longest line: a shorter line's row runs on into the
    # lines after it, and those tokens are not its own (`mine`).
    width = int(counts.max()) + 1
    if int(s[-1]) + 9 * width + 8 > len(buf):
        return None  # (not for a buffer with RECORD_PAD bytes after the run)
    mine = _TOKEN[:width] <= counts[:, None]
    blank = as_strided(buf, (len(buf) - 9 * width + 9, width), (1, 9))[s + 8]
    if not ((blank == 32) | ~mine).all():
        return None  # a token not after one blank
    rows = np.ndarray((len(buf) - 9 * width + 2, width), "<u8", buf, 0, (1, 9))[s + 9]  # 8 digits a token
    mine[:, 0] = False  # the dwords, without the address
    try:  # anything but eight hex digits a token raises (the lengths were checked above)
        addresses = np.frombuffer(binascii.unhexlify(rows[:, 0].tobytes()), ">u4").astype(np.int64)
        words = np.frombuffer(binascii.unhexlify(rows[mine].tobytes()), ">u4").astype(np.uint32)
    except ValueError:
        return None
    if _crosses_a_slot(addresses, counts):
        return None  # the record-by-record path says which
    return len(starts), other, other_texts, addresses, counts.astype(np.int64), words


def _long_lines(text: str):
    """(start, end) of each complete line of `text` longer than MAX_LINE_CHARS, `end` at its
    newline. Jumps from the last newline of each window of MAX_LINE_CHARS + 1 characters to
    the next, so text of short lines costs one search per 64 KiB."""
    limit, pos, size = MAX_LINE_CHARS, 0, len(text)
    while size - pos > limit:
        newline = text.rfind("\n", pos, pos + limit + 1)
        if newline >= 0:
            pos = newline + 1
            continue
        end = text.find("\n", pos + limit)
        if end < 0:
            return  # not a line yet: the rest of the text
        yield pos, end
        pos = end + 1


def _crosses_a_slot(addresses: np.ndarray, counts: np.ndarray) -> bool:
    """Whether any record runs from inside a RenderLight slot into the next one."""
    for base, capacity in ((layouts.STATIC_BASE, layouts.STATIC_CAPACITY),
                           (layouts.DYNAMIC_BASE, layouts.DYNAMIC_CAPACITY)):
        rel = addresses - base
        inside = (rel >= 0) & (rel < capacity * layouts.RENDER_LIGHT_SIZE)
        end = rel + 4 * counts
        limit = (rel // layouts.RENDER_LIGHT_SIZE + 1) * layouts.RENDER_LIGHT_SIZE
        if (inside & (end > limit)).any():
            return True
    return False


def _slot_end(address: int) -> int | None:
    """The end of the RenderLight slot `address` lies in, or None outside the slots."""
    where = layouts.light_slot(address)
    if where is None:
        return None
    return address - where[2] + layouts.RENDER_LIGHT_SIZE


def _light_ref(address: int) -> LightRef | None:
    where = layouts.light_slot(address)
    return None if where is None else LightRef.model_construct(list=where[0], index=where[1])


def _light_label(address: int) -> str:
    where = layouts.light_slot(address)
    return "" if where is None else f" ({where[0]} light {where[1]})"


def _ranges(indices: np.ndarray) -> str:
    shown = ", ".join(str(int(i)) for i in indices[:8])
    return shown + (f" and {len(indices) - 8} more" if len(indices) > 8 else "")


def _guess_row(tokens: list[str]) -> str:
    """A row printed with no command echo: its values say what command made it."""
    if tokens and all("`" in t for t in tokens):
        return "qword"
    hexes = sum(1 for t in tokens if _HEX8.match(t) or set(t) == {"?"})
    return "dword" if hexes * 2 > len(tokens) else "float"


(_NOISE, _COMMAND, _ROW_LINE, _RECORD, _BOUNDARY, _SCRIPT_WARNING, _ELEMENT_LINE, _LOCAL_LINE,
 _QUIT, _BINARY) = ("noise", "command", "row", "record", "boundary", "script-warning", "element",
                    "local", "quit", "binary")


@lru_cache(maxsize=4096)
def _classify(text: str) -> tuple[str, str | None, str | None]:
    """(kind, and up to two parts) of a line that is not a dt member, by its own shape
    alone; a log repeats the same prompts and noise hit after hit, so the answer is cached."""
    if text.startswith("ACL1"):
        return _RECORD, None, None
    if text.startswith("aclight-warning"):  # a script telling the user what it cut short
        return _SCRIPT_WARNING, cut(text.removeprefix("aclight-warning").strip(), 80), None
    m = _ROW.match(text)
    if m:
        return _ROW_LINE, m.group(1), m.group(2)
    m = _PROMPT.match(text)
    if m:
        return _COMMAND, m.group(1) or "", None
    m = _BREAK.match(text)
    if m:
        return _BOUNDARY, m.group(1) or m.group(2), None
    if text.startswith("["):
        m = _ELEMENT.match(text)
        if m:
            return _ELEMENT_LINE, m.group(1), None
    if text.startswith(("Local var", "Global var")):
        m = _LOCAL.match(text)
        if m:
            return _LOCAL_LINE, m.group(1), m.group(2)
    if text.startswith("quit:"):
        return _QUIT, None, None
    if _CONTROL.search(text):
        return _BINARY, None, None
    return _NOISE, None, None


@lru_cache(maxsize=4096)
def _analyse_command(text: str) -> tuple[bool, tuple[str, ...], str | None, int | None]:
    """(resumes the client, its dt commands, the memory display it makes, the values a
    row of that display holds when `/c` says) of a command line; sessions repeat the same
    few commands, so the answer is cached."""
    commands = _split_commands(text)
    names = [c.split(None, 1)[0].lower().split("/", 1)[0] for c in commands]
    memory, columns, extent = None, None, None
    displays = 0
    for command, name in zip(commands, names):
        if name in _MEMORY_COMMANDS:
            memory, columns = _MEMORY_COMMANDS[name], _columns_option(command)
            extent = _display_extent(command, memory)
            displays += 1
        elif name in _OTHER_DISPLAY:
            memory, columns, extent = "other", None, None
    if displays > 1:
        extent = None  # rows of two displays cannot be told apart by their command
    dumps = tuple(c for c, name in zip(commands, names) if name == "dt")
    return bool(names) and names[0] in _RESUME, dumps, memory, columns, extent


_UNIT = {"dword": 4, "float": 4, "qword": 8}


def _display_extent(command: str, kind: str) -> tuple[int, int] | None:
    """(first address, address past the last value) a display command with an `L` count
    asks for (`dd 008673a8 L37`); None when it does not say (or only the process could)."""
    unit = _UNIT.get(kind)
    args = _split_args(command)[1:]
    positional, skip = [], False
    for arg in args:
        if skip:
            skip = False
        elif arg.startswith("/"):
            skip = arg.lower() == "/c"  # "/c 8": the width follows
        else:
            positional.append(arg)
    if unit is None or len(positional) != 2 or positional[1][:1] not in "lL":
        return None
    start = expr.evaluate(positional[0])
    count = expr.evaluate(positional[1][1:].lstrip("?"))
    if start is None or count is None:
        return None
    return start, start + unit * count


def _columns_option(command: str) -> int | None:
    """N of a display command's `/cN` or `/c N` (in cdb's default radix, 16)."""
    args = command.split()[1:]
    for k, arg in enumerate(args):
        if arg.lower().startswith("/c"):
            value = arg[2:] or (args[k + 1] if k + 1 < len(args) else "")
            number = expr.evaluate(value) if value else None
            return number if number and number <= 256 else None
    return None


ROW_VALUES = {"dword": 4, "float": 4, "qword": 2, "symbols": 1}
"""The values a row of each display holds when no `/c` says otherwise (a 32-bit client)."""


def _split_commands(text: str) -> list[str]:
    """`cmd1; cmd2` -> commands, not splitting inside quotes."""
    if '"' not in text:
        return [c.strip() for c in text.split(";") if c.strip()]
    out, current, quoted = [], [], False
    for ch in text:
        if ch == '"':
            quoted = not quoted
        if ch == ";" and not quoted:
            out.append("".join(current).strip())
            current = []
        else:
            current.append(ch)
    out.append("".join(current).strip())
    return [c for c in out if c]


def _split_args(text: str) -> list[str]:
    """Whitespace-separated arguments, keeping parenthesised expressions whole."""
    if "(" not in text and "[" not in text:
        return text.split()
    out, current, depth = [], [], 0
    for ch in text:
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth = max(0, depth - 1)
        if ch.isspace() and depth == 0:
            if current:
                out.append("".join(current))
                current = []
        else:
            current.append(ch)
    if current:
        out.append("".join(current))
    return out


@lru_cache(maxsize=4096)
def _parse_dt(command: str) -> tuple[str | None, int | None, str | None, bool, str | None]:
    """(struct, address, type name, is a type listing, warning) of a `dt` command line."""
    args = _split_args(command)[1:]
    positional: list[str] = []
    skip = False
    for arg in args:
        if skip:
            skip = False
            continue
        if arg.startswith("-") and len(arg) > 1 and not arg[1].isdigit():
            skip = arg.lower() in _DT_OPTIONS_WITH_ARG
            continue
        positional.append(arg)
    type_name: str | None = None
    struct: str | None = None
    base: int | None = None
    address_given = False
    for arg in positional:
        symbol = layouts.resolve_symbol(arg)
        known = layouts.resolve_type(arg)
        if type_name is None and (symbol or known or "!" in arg or expr.evaluate(arg) is None):
            if "(" in arg and not symbol and not known:
                address_given = True  # an expression only the live process could evaluate
                continue
            type_name = arg
            if symbol:
                struct, base = symbol
                address_given = True
            else:
                struct = known
            continue
        if base is None and not address_given:
            value = expr.evaluate(arg)
            address_given = True
            if value is not None:
                base = value
            continue
        # Anything after the type and address names members to show: nothing to resolve.
    if type_name is not None and struct is None:
        warning = f"dt of {cut(type_name, 80)}: not a struct aclight reads"
        return None, None, type_name, True, warning
    listing = type_name is not None and not address_given
    return struct, base, type_name, listing, None
