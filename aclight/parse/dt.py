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
from collections.abc import Callable
from dataclasses import dataclass, field
from operator import itemgetter

import numpy as np

from .. import layouts
from ..schemas import Diagnostic
from .image import WORDS, MemoryImage
from .text import excerpt
from .values import FLT_MAX, INT_RANGES, fits, parse_float, parse_int

# The value is everything after ": " up to its last non-space: `.*\S` takes it in one pass
# (a lazy `.*?\s*\Z` retried the whole run of spaces after each character: n² on a line of
# spaces or tabs followed by anything else).
FIELD = re.compile(r"( *)\+0x([0-9a-fA-F]+) ([^\s:]+) *:(?: (.*\S|))?\s*\Z")
_BLOCK_FIELD = re.compile(r"^( *\+0x[0-9a-fA-F]+ [^\s:]+) *: ?([^\n]*)", re.M)
_UNREADABLE = re.compile(r"\?\?+\Z")

# The first top-level member of each struct we decode, to name a dump cdb printed without
# its command (inside a breakpoint's command string nothing is echoed).
_FIRST_MEMBER = {layouts.STRUCTS[s][0].name: s for s in ("LightParms", "RenderLight", "LIGHTINFO")}
_FIRST_MEMBER["Type"] = "_D3DLIGHT9"

_UNSEEN = object()

# Where a dump of a struct with no address can only be one thing.
_SINGLETON_ADDRESS = {"LightParms": layouts.WORLD_LIGHTS_ADDRESS}


def _is_header(value: str | None) -> bool:
    """A struct or array member line: it names a type, its members follow (or not)."""
    return value is None or value.startswith("[") or not value[:1].isdigit() and (
        value[:1] not in "-+.(" and parse_float(value) is None and parse_int(value) is None
    )


@dataclass
class _Plan:
    """How a block of known shape maps onto the image."""

    float_rows: Callable  # picks the value text of each float row
    int_rows: list[int]
    int_ranges: list[tuple[int, int]]  # what each int row's kind can hold
    rows: np.ndarray  # every value row: the floats, then the ints
    words: np.ndarray  # relative word (from the struct's base) of each, same order
    last_word: int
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

    # -- the shape-cached path ---------------------------------------------------------
    def feed_block(
        self,
        block: str,
        first_line: int,
        image: MemoryImage,
        report: Callable[[Diagnostic], None],
        cache: dict,
    ) -> None:
        if self.listing:
            return
        pairs = _BLOCK_FIELD.findall(block)
        if pairs and not self.stack and len(pairs) == block.count("\n"):
            struct = self.struct or _FIRST_MEMBER.get(pairs[0][0].rsplit(" ", 1)[-1])
            base = self.base
            if base is None and struct is not None:
                base = _SINGLETON_ADDRESS.get(struct)
            if struct is not None and base is not None:
                keys = tuple(map(itemgetter(0), pairs))
                plan = cache.get((struct, keys), _UNSEEN)
                if plan is _UNSEEN:
                    plan = cache[(struct, keys)] = _make_plan(struct, keys)
                if plan is not None and self._apply(plan, pairs, base, first_line, image):
                    self.struct, self.base, self.started = struct, base, True
                    self.stack = list(plan.end_stack)
                    return
        for i, text in enumerate(block.split("\n")):
            if text.strip():
                self.feed_line(text, first_line + i, image, report)

    def _apply(self, plan: _Plan, pairs, base: int, first_line: int, image: MemoryImage) -> bool:
        rel = (base - layouts.WORLD_LIGHTS_ADDRESS) // 4
        if (base - layouts.WORLD_LIGHTS_ADDRESS) % 4 or rel < 0:
            return False
        if rel + plan.last_word >= WORDS:
            return False
        values = list(map(itemgetter(1), pairs))
        ints = [parse_int(values[r]) for r in plan.int_rows]
        if None in ints:
            return False
        if not all(lo <= v <= hi for v, (lo, hi) in zip(ints, plan.int_ranges)):
            return False  # the careful path names each value out of its kind's range
        floats = plan.float_rows(values)
        joined = "".join(floats)
        if not joined.isascii() or "_" in joined:
            return False  # numpy, like float(), reads "1_0" and other scripts' digits
        try:
            numbers = np.array(floats + tuple(ints), dtype=np.float64)
        except ValueError:
            return False
        if not math.isfinite(numbers.sum()):
            return False  # the careful path names each non-finite value on its line
        if np.abs(numbers).max() > FLT_MAX:
            return False  # and each float beyond float32's range
        image.put_printed_many(rel + plan.words, numbers, first_line + plan.rows)
        return True

    # -- the careful path ----------------------------------------------------------------
    def feed_line(
        self, text: str, line: int, image: MemoryImage, report: Callable[[Diagnostic], None]
    ) -> None:
        if self.listing:
            return
        m = FIELD.match(text.rstrip("\r"))
        if not m:
            if "+0x" in text:
                msg = f"malformed dt line {excerpt(text.strip(), 80)}"
                report(_diag(line, "error", "malformed", msg))
            return
        indent, name, value = len(m.group(1)), m.group(3), m.group(4)
        while self.stack and self.stack[-1][0] >= indent:
            self.stack.pop()
        if not self.stack and self.started and self.struct is not None and self.base is None:
            pass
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
        if value is not None and _is_header(value) and kind != "f32" and parse_int(value) is None:
            pass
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


def _make_plan(struct: str, keys: tuple[str, ...]) -> _Plan | None:
    """The float and int rows of a block, or None when any row is not a plain member."""
    leaves = layouts.leaves(struct)
    known = layouts.member_paths(struct)
    stack: list[tuple[int, str]] = []
    float_rows, float_words, int_rows, int_words, int_ranges = [], [], [], [], []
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
        leaf = leaves.get(path)
        if leaf is None:
            if path not in known:
                return None  # not a member of this struct: the careful path says so
            continue
        offset, kind = leaf
        if offset % 4:
            return None
        if kind == "f32":
            float_rows.append(row)
            float_words.append(offset // 4)
        else:
            int_rows.append(row)
            int_words.append(offset // 4)
            int_ranges.append(INT_RANGES[kind])
    if not float_rows:
        return None  # nothing worth the fast path
    pick = itemgetter(*float_rows)
    return _Plan(
        float_rows=(lambda v: pick(v)) if len(float_rows) > 1 else (lambda v: (pick(v),)),
        int_rows=int_rows,
        int_ranges=int_ranges,
        rows=np.array(float_rows + int_rows, dtype=np.int64),
        words=np.array(float_words + int_words, dtype=np.int64),
        last_word=max(float_words + int_words),
        end_stack=tuple(stack),
    )


def _first_name(struct: str) -> str:
    return layouts.STRUCTS[struct][0].name


def _diag(line: int, severity: str, code: str, message: str) -> Diagnostic:
    return Diagnostic.model_construct(
        line=line, severity=severity, code=code, message=message, light=None
    )
