"""A fuzz campaign over every saved capture and scene file, as data. No printing.

Each mutant is made from a seed and its number alone (``mutant(targets, seed, i)``), so any
finding can be made again; each is checked for:

- ``crash``: an exception that is not one of the project's own (``AclightError``), in the
  parser, the JSON of ``parse --json``, the scene reader, or (for a sample) the commands
  themselves run in process: ``parse``, ``parse --strict``, ``eval``, ``diff``;
- ``hang``: no answer within the time bound (twice: the second time with 4 × the bound, so a
  loaded machine is not taken for a hang); the worker is killed and replaced;
- ``memory``: a MemoryError under the workers' address-space limit;
- ``warning``: a Python warning (numpy's RuntimeWarning on a huge value, say) that the
  command line would print to stderr beside its one-line messages;
- ``schema``: ``parse --json`` as the command streams it that is not valid JSON, not a valid
  ``ParseDocument`` (the model ``schemas/parse.schema.json`` is generated from; a test pins
  the file to the model), or not the document the models give;
- ``exit``: a command run in process or as a real subprocess (a sample) that exits outside
  {0, 1, 2, 3}, prints a traceback, or whose ``--strict`` exit is not 1 while a diagnostic is
  an error or a warning (3 when nothing could be read, 0 when nothing was found);
- ``other-light``: a corruption confined to the dump lines of one light that changes any
  other light (raw float bits compared, so NaN and -0.0 count) or the number of frames;
- ``silent``: a corruption of a row's token count or shape, or a deleted dt command line,
  that changes or loses a light with no error or warning to say so.

``run_campaign`` spreads the mutants over worker processes, each mutant under the time
bound; ``minimize`` cuts a crashing input down line by line while it still fails the same
way.
"""

from __future__ import annotations

import codecs
import io
import json
import os
import random
import re
import struct
import sys
import tempfile
import time
import traceback
from bisect import bisect_right
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

from .errors import AclightError

MAX_LINE = 64 * 1024
"""The parser's line limit (``parse.stream.MAX_LINE_CHARS``): long-line mutants straddle it."""

ALLOWED_EXITS = frozenset({0, 1, 2, 3})
"""Exit codes a command may give for any input: 4 is aclight's own bug, anything else a crash."""

HANG_RETRY_FACTOR = 4
"""A mutant over the time bound is run once more, alone in a fresh worker, with this many
times the bound: only then is it a hang (two campaigns share this 2-core machine)."""

MEMORY_LIMIT = 3 << 30
"""Address space of a worker: a mutant that blows memory up meets MemoryError, not the OOM killer."""

CLI_TIMEOUT = 60.0
"""Seconds a real ``aclight`` subprocess may take (start-up included) before it is a hang."""

DEEP_TIMEOUT = 30.0
"""Seconds added to the bound of a mutant that also runs the commands in process (eval and
diff on the hall take 0.4 s; the margin is for a machine shared with other work)."""


# ----------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class Target:
    """One input file the mutants are made from: a capture or a scene file."""

    name: str
    kind: str  # "capture" | "scene"
    data: bytes


def _kind_of(path: Path) -> str:
    return "scene" if path.suffix.lower() == ".toml" else "capture"


def find_targets(paths: Sequence[str | Path] = ()) -> list[Target]:
    """Every saved capture and scene file: the bundled ones, ``captures/**/*.log`` and
    ``captures/scenes/*`` of a source checkout (found beside the package or in the current
    folder), and ``paths`` (files, or folders searched the same way)."""
    from .bundled import hall_capture

    found: list[Path] = [hall_capture()]
    roots = [Path.cwd(), Path(__file__).resolve().parent.parent]
    for root in roots:
        captures = root / "captures"
        if captures.is_dir():
            found += sorted(captures.glob("**/*.log")) + sorted(p for p in (captures / "scenes").glob("*")
                                                               if p.is_file())
            break
    for p in map(Path, paths):
        if p.is_dir():
            found += sorted(p.glob("**/*.log")) + sorted(p.glob("**/*.toml"))
        else:
            found.append(p)
    seen: set[Path] = set()
    targets = []
    for p in found:
        key = p.resolve()
        if key in seen:
            continue
        seen.add(key)
        try:
            data = p.read_bytes()
        except OSError as exc:
            from .errors import input_error

            raise input_error(p, exc, "capture or scene file") from None
        try:
            name = os.path.relpath(p)
        except ValueError:
            name = str(p)
        targets.append(Target(name if not name.startswith("..") else str(p), _kind_of(p), data))
    return targets


# ----------------------------------------------------------------------------- text of an input

_UTF16_BOM = codecs.BOM_UTF16_LE


@dataclass(frozen=True)
class Text:
    """An input as lines (each without its "\\n"; a "\\r" stays), and how to write it back."""

    lines: tuple[str, ...]
    tail: str
    utf16: bool

    def encode(self, lines: Sequence[str], tail: str | None = None) -> bytes:
        text = "".join(line + "\n" for line in lines) + (self.tail if tail is None else tail)
        if self.utf16:
            return _UTF16_BOM + text.encode("utf-16-le", errors="surrogatepass")
        return text.encode("utf-8", errors="surrogateescape")


@cache
def text_of(data: bytes) -> Text:
    if data.startswith(_UTF16_BOM):
        text = data[2:].decode("utf-16-le", errors="surrogatepass")
        utf16 = True
    else:
        text = data.decode("utf-8", errors="surrogateescape")
        utf16 = False
    *lines, tail = text.split("\n")
    return Text(tuple(lines), tail, utf16)


# ----------------------------------------------------------------------------- which lines carry which light

_PROMPT = re.compile(r"(?:\[[^\]]*\]\s?)?(?:\d+:\s?kd|\d+:\d+(?::\w+)?|kd)>(?: (.*)|\s*)\Z")
_ELEMENT = re.compile(r"\[(\d+)\] @ ([0-9a-fA-F`]+)\s*\Z")
_BOUNDARY = re.compile(r"Breakpoint \d+ hit|\(.*\): .* - code [0-9a-fA-F]+ \(|quit:|ACL1 (?:begin|end)\b")
_ROW = re.compile(r"([0-9a-fA-F]{8}(?:`[0-9a-fA-F]{8})?)  +(\S.*?)\s*\Z")
_MEM = re.compile(r"ACL1 mem ([0-9a-fA-F]{8})((?: \S+)+)\s*\Z")
_HEX = re.compile(r"(?:0x)?[0-9a-fA-F`]+\Z")


def _address(token: str) -> int | None:
    if not _HEX.match(token):
        return None
    return int(token.replace("`", "").removeprefix("0x"), 16)


LightKey = tuple[int, str, int]
"""(frame index, list, slot) of one light of a capture."""


@dataclass(frozen=True)
class LightLines:
    """The lines that carry one light each, worked out from the text and the layout alone
    (not from the parser): ``owner[k]`` is the light of line k + 1, or None when the line
    carries no light, several, or is a command, element or frame boundary line.
    ``echo[k]``: for a `dt TYPE ADDR` command line, (its light, the light of the dump
    before it, or None). Only lights whose first line (as the clean parse says) is one of
    their own lines are kept, so the notion and the parser agree on every light used."""

    owner: tuple[LightKey | None, ...]
    echo: dict[int, tuple[LightKey, LightKey | None]]
    row_lines: tuple[int, ...]  # 0-based lines that are memory rows or records of one light

    def lines_of_lights(self) -> list[int]:
        return [k for k, o in enumerate(self.owner) if o is not None]


def light_lines(text: Text, frame_lines: Sequence[int], lights: dict[LightKey, int]) -> LightLines:
    """``frame_lines``: each frame's first line (1-based, clean parse); ``lights``: each
    light of the clean parse and its first line."""
    from .layouts import light_slot

    def frame_of(lineno: int) -> int:
        return bisect_right(frame_lines, lineno) - 1

    n = len(text.lines)
    owner: list[LightKey | None] = [None] * n
    echo_slot: dict[int, tuple[str, int] | None] = {}
    unit_slot: tuple[str, int] | None = None
    unit_prev: tuple[str, int] | None = None
    next_prompt_empty: dict[int, bool] = {}
    last_prompt = None
    last_command = ""
    rows: list[int] = []
    for k, raw in enumerate(text.lines):
        line = raw.rstrip("\r")
        head = line[:1] not in (" ", "\t", "+")
        prompt = _PROMPT.match(line) if head and not _ROW.match(line) else None
        if prompt is not None:
            command = (prompt.group(1) or "").strip()
            if last_prompt is not None:
                next_prompt_empty[last_prompt] = not command
            last_prompt = k
            unit_prev, unit_slot = unit_slot, None
            if command:
                last_command = command
            words = (command or last_command).split()  # an empty prompt repeats the last command
            if words and words[0].lower() == "dt":
                addresses = [a for a in (_address(w) for w in words[1:] if not w.startswith("-")) if a is not None]
                where = light_slot(addresses[0]) if len(addresses) == 1 else None
                if where is not None:
                    unit_slot = where[:2]
                    if command:
                        echo_slot[k] = unit_prev
            continue
        element = _ELEMENT.match(line) if head and line.startswith("[") else None
        if element is not None:
            where = light_slot(_address(element.group(2)) or 0)
            unit_prev, unit_slot = unit_slot, (where[:2] if where else None)
            continue
        if head and _BOUNDARY.match(line):
            unit_prev = unit_slot = None
            continue
        row = _ROW.match(line) if head else None
        mem = _MEM.match(line) if head else None
        slot = unit_slot
        if row or mem:
            m = row or mem
            start = int(m.group(1).replace("`", ""), 16)
            tokens = m.group(2).split()
            size = 8 if any("`" in t for t in tokens) else 4
            first, last = light_slot(start), light_slot(start + size * len(tokens) - 1)
            slot = first[:2] if first is not None and last is not None and first[:2] == last[:2] else None
            if slot is not None:
                rows.append(k)
        if slot is not None:
            owner[k] = (frame_of(k + 1), *slot)
    # keep only lights the clean parse has, whose first line is one of their own
    good = {key for key, line in lights.items() if 1 <= line <= n and owner[line - 1] == key}
    owner = [o if o in good else None for o in owner]
    echo = {}
    for k, prev in echo_slot.items():
        if next_prompt_empty.get(k):  # an empty prompt repeats this command: not one light's
            continue
        nxt = k + 1
        key = owner[nxt] if nxt < n else None
        if key is None:
            continue
        before = (frame_of(k + 1), *prev) if prev is not None else None
        echo[k] = (key, before if before in good else None)
    return LightLines(tuple(owner), echo, tuple(k for k in rows if owner[k] is not None))


# ----------------------------------------------------------------------------- the clean parse


@dataclass(frozen=True)
class Clean:
    """What the unmutated input gives: each light's raw bits, and which lines carry which light."""

    frames: int
    lights: dict[LightKey, bytes]
    lines: LightLines | None
    cells: bool  # any cell geometry: eval and diff have walls to light


def light_bits(value) -> bytes:
    """A light's every value with each float as its 8 raw bytes: equal means bit-identical
    (NaN payloads and -0.0 included), which comparing values would not say."""
    out = bytearray()

    def walk(v) -> None:
        if isinstance(v, float):
            out.extend(b"f" + struct.pack("<d", v))
        elif isinstance(v, dict):
            for k in sorted(v):
                out.extend(k.encode() + b"=")
                walk(v[k])
        elif isinstance(v, (list, tuple)):
            out.extend(b"[")
            for item in v:
                walk(item)
            out.extend(b"]")
        else:
            out.extend(repr(v).encode())
        out.extend(b",")

    walk(value)
    return bytes(out)


def light_table(capture) -> dict[LightKey, bytes]:
    return {(i, light.list, light.index): light_bits(light.model_dump(exclude={"line"}))
            for i, frame in enumerate(capture.frames) for light in frame.lights}


_CLEAN: dict[str, Clean] = {}


def clean_of(target: Target) -> Clean:
    found = _CLEAN.get(target.name)
    if found is None:
        from .parse import read_text

        capture = read_text(target.data, target.name)
        first = {(i, light.list, light.index): light.line
                 for i, f in enumerate(capture.frames) for light in f.lights}
        ll = light_lines(text_of(target.data), [f.line for f in capture.frames], first) if first else None
        found = _CLEAN[target.name] = Clean(len(capture.frames), light_table(capture), ll,
                                            any(f.cells for f in capture.frames))
    return found


# ----------------------------------------------------------------------------- mutations


@dataclass(frozen=True)
class Mutant:
    index: int
    target: str
    kind: str
    data: bytes
    what: str  # how it was made, for a reproducer
    confined: frozenset[LightKey] | None = None  # lights it may change; None: any
    must_report: bool = False  # a corruption no parser may take silently
    # of ``confined``, the lights it may change only with a diagnostic naming them (the
    # dump before a deleted dt command: its lines then run on into that dump)
    named: frozenset[LightKey] = frozenset()


HOSTILE_NUMBERS = (
    "f" * 300, "0x" + "f" * 300, "9" * 5000, "1e308", "-1e308", "3.4028236e38", "0n99999999999999999999",
    "0n-99999999999999999999", "٣١٢", "１２３", "1.#QNAN0", "-1.#IND00", "1.#J", "-nan(ind)", "nan", "inf",
    "1.#INF", "-0", "0x", "0n", "4294967296", "0x100000000", "-2147483649", "1e-400", "  ", "",
)
"""Numbers past every type's range, in other scripts, and NaN/inf in cdb's spellings."""

MARKUP = ("[/x]", "[bold]", "[/]", ":100:", "[link=file:///etc/passwd]x[/link]", "\x1b[31m", ":smile:",
          "[red]red[/red]", "\\[", "%s%n")
"""Strings a terminal renderer could take for styling, emoji or escapes."""

_NUMBER_TOKEN = re.compile(r"(?<![\w.#])(?:0n-?\d+|0x[0-9a-fA-F`]+|-?\d+(?:\.\d+)?(?:e[-+]?\d+)?|[0-9a-fA-F]{8})(?![\w.#])")


def _pick_line(rng: random.Random, lines: Sequence[str], pattern: re.Pattern | None = None) -> int | None:
    if not lines:
        return None
    if pattern is None:
        return rng.randrange(len(lines))
    hits = [k for k, line in enumerate(lines) if pattern.search(line)]
    return rng.choice(hits) if hits else None


def _replace_number(rng: random.Random, line: str, number: str) -> str | None:
    spans = [m.span() for m in _NUMBER_TOKEN.finditer(line)]
    if not spans:
        return None
    a, b = rng.choice(spans)
    return line[:a] + number + line[b:]


def _show(text: str | bytes, limit: int = 60) -> str:
    r = repr(text)
    return r if len(r) <= limit else f"{r[:limit - 3]}... ({len(text)} chars)"


Mutation = Callable[[random.Random, Target], tuple[bytes, str] | tuple[bytes, str, frozenset, bool] | None]


def _bytes_flip(rng, t):
    b = bytearray(t.data)
    if not b:
        return None
    spots = sorted({rng.randrange(len(b)) for _ in range(rng.randint(1, 8))})
    for i in spots:
        b[i] ^= 1 << rng.randrange(8)
    return bytes(b), f"bits flipped at bytes {spots}"


def _line_edit(op):
    def mutate(rng, t):
        tx = text_of(t.data)
        lines = list(tx.lines)
        if len(lines) < 2:
            return None
        done = []
        for _ in range(rng.randint(1, 3)):
            k = rng.randrange(len(lines))
            if op == "delete":
                del lines[k]
            elif op == "duplicate":
                lines.insert(k, lines[k])
            else:
                j = rng.randrange(len(lines))
                lines[k], lines[j] = lines[j], lines[k]
                k = (k, j)
            done.append(k)
            if len(lines) < 2:
                break
        return tx.encode(lines), f"line {op} at {done} (0-based, in turn)"

    return mutate


def _truncate(rng, t):
    if not t.data:
        return None
    at = rng.randrange(len(t.data))
    return t.data[:at], f"cut at byte {at} of {len(t.data)}"


def _nul(rng, t):
    at = rng.randrange(len(t.data) + 1)
    count = rng.choice((1, 1, 2, 7, 64))
    return t.data[:at] + b"\0" * count + t.data[at:], f"{count} NUL at byte {at}"


def _long_line(rng, t):
    tx = text_of(t.data)
    lines = list(tx.lines) or [""]
    k = rng.randrange(len(lines))
    size = rng.choice((MAX_LINE - 1, MAX_LINE, MAX_LINE + 1, MAX_LINE - 100, MAX_LINE + 5000, 3 * MAX_LINE))
    base = rng.choice(("digits", "spaces", "tabs", "hex", "repeat", "row"))
    unit = {"digits": "9", "spaces": " ", "tabs": "\t", "hex": "cdcdcdcd ", "repeat": lines[k] or "x",
            "row": "00000000 "}[base]
    prefix = {"row": "008673a8  ", "digits": "      +0x05c intensity        : "}.get(base, "")
    body = prefix + unit * (size // max(1, len(unit)) + 1)
    lines[k] = body[:size] + rng.choice(("", "x", ".", " 1"))
    return tx.encode(lines), f"line {k} replaced by {len(lines[k])} characters ({base})"


def _crlf(rng, t):
    tx = text_of(t.data)
    out = []
    for line in tx.lines:
        r = rng.random()
        # CRLF, CRCRLF, LF, or a lone CR before the LF's line
        end = "\r" if r < 0.4 else "\r\r" if r < 0.45 else "" if r < 0.9 else "\rx"
        out.append(line.rstrip("\r") + end)
    if rng.random() < 0.3 and out:
        k = rng.randrange(len(out))
        out[k] = out[k] + "\rstray"
    return tx.encode(out), "line ends: a mix of LF, CRLF, CRCRLF and lone CR"


def _utf16(rng, t):
    tx = text_of(t.data)
    text = "".join(line + "\n" for line in tx.lines) + tx.tail
    if rng.random() < 0.5:
        text = text.replace("\r\n", "\n").replace("\n", "\r\n")
    bom = rng.random() < 0.5
    body = text.encode("utf-16-le", errors="surrogatepass")
    if rng.random() < 0.3 and len(body) > 2:  # odd length: half a code unit at the end
        body = body[:-1]
    return (_UTF16_BOM if bom else b"") + body, f"UTF-16LE {'with' if bom else 'without'} BOM"


_BAD_UTF8 = (b"\xff", b"\xfe", b"\xc3", b"\xc0\xaf", b"\xed\xa0\x80", b"\xf4\x90\x80\x80", b"\x80\x80",
             b"\xe2\x82", b"\xef\xbb\xbf", b"\xff\xfe", b"\xfe\xff")


def _invalid_utf8(rng, t):
    b = t.data
    for _ in range(rng.randint(1, 4)):
        at = rng.randrange(len(b) + 1)
        b = b[:at] + rng.choice(_BAD_UTF8) + b[at:]
    return b, "invalid UTF-8 sequences inserted"


def _hostile_number(rng, t):
    tx = text_of(t.data)
    lines = list(tx.lines)
    for _ in range(8):
        k = _pick_line(rng, lines, _NUMBER_TOKEN)
        if k is None:
            return None
        number = rng.choice(HOSTILE_NUMBERS)
        new = _replace_number(rng, lines[k], number)
        if new is not None:
            lines[k] = new
            return tx.encode(lines), f"line {k}: a number replaced by {_show(number)}"
    return None


def _markup(rng, t):
    tx = text_of(t.data)
    lines = list(tx.lines) or [""]
    k = rng.randrange(len(lines))
    s = rng.choice(MARKUP)
    line = lines[k]
    at = rng.choice((0, len(line), rng.randrange(len(line) + 1)))
    lines[k] = line[:at] + s + line[at:]
    if rng.random() < 0.3:  # where captured text is shown: a trigger line, a frame's title
        lines.insert(k, rng.choice((f"Breakpoint 74 hit {s}", f"ACL1 begin DrawEnvCell{s}", f"aclight warning {s}",
                                     f"aclight-warning: {s}", f"ModLoad: 00400000 00a8a000   C:\\{s}\\a.exe")))
    return tx.encode(lines), f"line {k}: {_show(s)} inserted"


def _control_in_rows(rng, t):
    tx = text_of(t.data)
    lines = list(tx.lines)
    k = _pick_line(rng, lines, re.compile(r"^(?:[0-9a-fA-F]{8}(?:`[0-9a-fA-F]{8})?  |ACL1 mem )"))
    if k is None:
        return None
    ch = rng.choice(("\f", "\u2014", "\v", "\x85", "\u2028", "\t"))
    line = lines[k]
    at = rng.randrange(len(line) + 1)
    lines[k] = line[:at] + ch + line[at:]
    return tx.encode(lines), f"line {k}: {_show(ch)} at column {at}"


def _scene_edit(rng, t):
    """Scene files only: values a scene's fields would not hold, nesting, repeats."""
    tx = text_of(t.data)
    lines = list(tx.lines)
    choice = rng.randrange(6)
    if choice == 0:
        k = _pick_line(rng, lines, re.compile(r"subdivide|cell_id|version"))
        if k is None:
            return None
        key = lines[k].split("=")[0]
        value = rng.choice(("64", "39", "40", "0", "-1", "1e308", "nan", "inf", "true", '"2"', "9" * 5000,
                            "0x" + "f" * 300, "[1]", "{}"))
        lines[k] = f"{key}= {value}"
        return tx.encode(lines), f"line {k}: value {_show(value)}"
    if choice == 1:
        depth = rng.choice((31, 32, 33, 400, 3000))
        lines.append("deep = " + "[" * depth + "]" * depth)
        return tx.encode(lines), f"{depth} nested arrays appended"
    if choice == 2:
        k = _pick_line(rng, lines, re.compile(r"^\[\[cells"))
        if k is None:
            return None
        count = rng.choice((2, 20, 200))
        block = lines[k:]
        lines += [line.replace("0xA9B4013", f"0xA9B5{i:03X}") for i in range(count) for line in block]
        return tx.encode(lines), f"the cells from line {k} repeated {count} times"
    if choice == 3:
        k = _pick_line(rng, lines, re.compile(r"=\s*\["))
        if k is None:
            return None
        number = rng.choice(("1e308", "-1e308", "nan", "inf", "1e-400", "9" * 400, "3.4028236e38"))
        new = _replace_number(rng, lines[k], number)
        if new is None:
            return None
        lines[k] = new
        return tx.encode(lines), f"line {k}: a coordinate replaced by {_show(number)}"
    if choice == 4:
        depth = rng.choice((33, 1000, 3000))
        lines.append("[" + ".".join(["a"] * depth) + "]")
        return tx.encode(lines), f"a table header {depth} dotted keys deep appended"
    s = rng.choice(MARKUP)
    lines.insert(rng.randrange(len(lines) + 1), f'{s} = "{s}"' if rng.random() < 0.5 else f'description = "{s}"')
    return tx.encode(lines), f"key or string {_show(s)} inserted"


HOSTILE_DWORDS = ("7f7fffff", "ff7fffff", "7f800000", "ff800000", "7fc00000", "ffc00000", "7f800001", "00000001",
                  "80000000", "80000001", "00800000", "4f000000", "5f800000", "ffffffff", "7fffffff", "3f800001")
"""float32 bit patterns at every edge: ±FLT_MAX, ±inf, NaNs, denormals, -0, 2^31, 2^64, 1 + ulp."""

_DWORD_ROW = re.compile(r"^(?:ACL1 (?:mem|vtx|cell|tri|hwslot) |[0-9a-fA-F]{8}  )")


def _engine_values(rng, t):
    """Captures with walls only: dwords of lights, vertices or placements set to float32
    edge values, so that eval and diff (run on a share of these) meet them in the engines."""
    if not clean_of(t).cells:
        return None
    tx = text_of(t.data)
    lines = list(tx.lines)
    changed = []
    for _ in range(rng.randint(1, 3)):
        k = _pick_line(rng, lines, _DWORD_ROW)
        if k is None:
            return None
        spans = [m.span() for m in re.finditer(r"(?<![0-9a-fA-F`])[0-9a-fA-F]{8}(?![0-9a-fA-F`])", lines[k])][1:]
        if not spans:
            continue
        a, b = rng.choice(spans)
        dword = rng.choice(HOSTILE_DWORDS)
        lines[k] = lines[k][:a] + dword + lines[k][b:]
        changed.append((k, dword))
    return tx.encode(lines), f"dwords set to float32 edge values: {changed} (line, dword)"


# --- corruptions confined to one light's lines ------------------------------------------


def _confined(rng, t, pick: Callable[[LightLines], Sequence[int]]):
    clean = clean_of(t)
    if clean.lines is None:
        return None
    candidates = pick(clean.lines)
    if not candidates:
        return None
    k = rng.choice(candidates)
    return text_of(t.data), list(text_of(t.data).lines), k, clean.lines.owner[k]


def _light_number(rng, t):
    got = _confined(rng, t, lambda ll: [k for k in ll.lines_of_lights() if _NUMBER_TOKEN.search(text_of(t.data).lines[k])])
    if got is None:
        return None
    tx, lines, k, key = got
    number = rng.choice(HOSTILE_NUMBERS)
    new = _replace_number(rng, lines[k], number)
    if new is None:
        return None
    lines[k] = new
    return tx.encode(lines), f"line {k}: a number of light {key} replaced by {_show(number)}", frozenset({key}), False


def _row_form(line: str) -> str:
    """Which dump a row is: an ACL1 mem record, or a dd, dq (backticks) or df (decimals) row."""
    if line.startswith("ACL1 mem"):
        return "mem"
    return "dq" if "`" in line else "df" if "." in line else "dd"


def _row_tokens(line: str) -> list[tuple[int, int]]:
    """The spans of a row's value tokens (its address, and a record's two words, left out)."""
    end = len(line.rstrip("\r"))
    spans = [m.span() for m in re.finditer(r"\S+", line[:end])]
    return spans[2:] if line.startswith("ACL1 mem") else spans[1:]


def _light_extra_token(rng, t):
    """One token more in one light's memory row or ACL1 mem record than its command asked for."""
    got = _confined(rng, t, lambda ll: list(ll.row_lines))
    if got is None:
        return None
    tx, lines, k, key = got
    line = lines[k]
    tokens = _row_tokens(line)
    if not tokens:
        return None
    _, b = rng.choice(tokens)
    extra = rng.choice(("00000000", "3f800000", "????????", "12345678`9abcdef0", "1", "-1.#IND"))
    lines[k] = line[:b] + " " + extra + line[b:]
    return (tx.encode(lines), f"line {k} (a {_row_form(line)} row of light {key}): extra token {extra!r} after"
            f" column {b}", frozenset({key}), True)


def _light_split_word(rng, t):
    """A form feed or an em dash inside one word of one light's memory row or ACL1 mem record
    (a dword of a record cut in two, say)."""
    got = _confined(rng, t, lambda ll: list(ll.row_lines))
    if got is None:
        return None
    tx, lines, k, key = got
    line = lines[k]
    tokens = [(a, b) for a, b in _row_tokens(line) if b - a > 1]
    if not tokens:
        return None
    a, b = rng.choice(tokens)
    ch = rng.choice(("\f", "\u2014"))
    cut = rng.randrange(a + 1, b)
    lines[k] = line[:cut] + ch + line[cut:]
    return (tx.encode(lines), f"line {k} (a {_row_form(line)} row of light {key}): {_show(ch)} inside the word"
            f" at column {a}", frozenset({key}), True)


def _light_echo_delete(rng, t):
    clean = clean_of(t)
    if clean.lines is None or not clean.lines.echo:
        return None
    k = rng.choice(sorted(clean.lines.echo))
    key, before = clean.lines.echo[k]
    tx = text_of(t.data)
    lines = list(tx.lines)
    del lines[k]
    allowed = frozenset(x for x in (key, before) if x is not None)
    named = frozenset({before}) if before is not None else frozenset()
    return tx.encode(lines), f"line {k} (the dt command of light {key}) deleted", allowed, True, named


def _light_line(rng, t):
    """Delete, flip a byte of, or add NUL to one line of one light."""
    got = _confined(rng, t, lambda ll: ll.lines_of_lights())
    if got is None:
        return None
    tx, lines, k, key = got
    how = rng.randrange(3)
    if how == 0:
        del lines[k]
        what = "deleted"
    elif how == 1 and lines[k]:
        at = rng.randrange(len(lines[k]))
        ch = chr(ord(lines[k][at]) ^ (1 << rng.randrange(7)))
        if ch in "\n":
            ch = "\0"
        lines[k] = lines[k][:at] + ch + lines[k][at + 1:]
        what = f"character {at} changed to {ch!r}"
    else:
        at = rng.randrange(len(lines[k]) + 1)
        lines[k] = lines[k][:at] + "\0" + lines[k][at:]
        what = f"NUL at column {at}"
    return tx.encode(lines), f"line {k} (of light {key}) {what}", frozenset({key}), False


MUTATIONS: dict[str, tuple[Mutation, frozenset[str]]] = {
    "byte-flip": (_bytes_flip, frozenset({"capture", "scene"})),
    "line-delete": (_line_edit("delete"), frozenset({"capture", "scene"})),
    "line-duplicate": (_line_edit("duplicate"), frozenset({"capture", "scene"})),
    "line-swap": (_line_edit("swap"), frozenset({"capture", "scene"})),
    "truncate": (_truncate, frozenset({"capture", "scene"})),
    "nul": (_nul, frozenset({"capture", "scene"})),
    "long-line": (_long_line, frozenset({"capture", "scene"})),
    "crlf-mix": (_crlf, frozenset({"capture", "scene"})),
    "utf-16": (_utf16, frozenset({"capture", "scene"})),
    "invalid-utf-8": (_invalid_utf8, frozenset({"capture", "scene"})),
    "hostile-number": (_hostile_number, frozenset({"capture", "scene"})),
    "markup": (_markup, frozenset({"capture", "scene"})),
    "control-in-row": (_control_in_rows, frozenset({"capture"})),
    "engine-values": (_engine_values, frozenset({"capture"})),
    "scene-values": (_scene_edit, frozenset({"scene"})),
    "one-light-number": (_light_number, frozenset({"capture"})),
    "one-light-extra-token": (_light_extra_token, frozenset({"capture"})),
    "one-light-split-word": (_light_split_word, frozenset({"capture"})),
    "one-light-dt-echo-deleted": (_light_echo_delete, frozenset({"capture"})),
    "one-light-line": (_light_line, frozenset({"capture"})),
}
"""Every kind of mutation, and the inputs it applies to."""


def mutant(targets: Sequence[Target], seed: int, index: int) -> Mutant:
    """Mutant number ``index`` of the campaign ``seed``: the same for the same inputs."""
    rng = random.Random(f"aclight-fuzz:{seed}:{index}")
    kinds = list(MUTATIONS)
    kind = kinds[index % len(kinds)]
    function, applies = MUTATIONS[kind]
    fits = [t for t in targets if t.kind in applies]
    rng.shuffle(fits)
    for target in fits:  # a kind that fits only some inputs (rows, walls) tries each in turn
        made = function(rng, target)
        if made is not None:
            data, what, *rest = made
            confined, must, named = (*rest, frozenset())[:3] if rest else (None, False, frozenset())
            return Mutant(index, target.name, kind, data, what, confined, must, named)
    target = rng.choice(list(targets))
    data, what = _bytes_flip(rng, target) or (target.data + b"\0", "a NUL appended")
    return Mutant(index, target.name, "byte-flip", data, what)


# ----------------------------------------------------------------------------- checks


@dataclass(frozen=True)
class Failure:
    """One check a mutant failed. ``signature`` groups failures of the same cause."""

    check: str
    signature: str
    message: str


def _crash(stage: str, exc: BaseException) -> Failure:
    frames = traceback.extract_tb(exc.__traceback__)
    ours = [f for f in frames if "aclight" in f.filename.replace("\\", "/").split("/site-packages/")[-1]]
    where = ours[-1] if ours else (frames[-1] if frames else None)
    place = f"{Path(where.filename).name}:{where.lineno}" if where else "?"
    if isinstance(exc, MemoryError):
        return Failure("memory", f"memory {stage} {place}", f"{stage}: MemoryError at {place}")
    text = " ".join(str(exc).split())[:120]
    return Failure("crash", f"crash {stage} {type(exc).__name__} {place}",
                   f"{stage}: {type(exc).__name__} at {place}: {text}")


class _Warnings:
    """Warnings raised inside the block, as findings: the command line would print each
    to stderr (numpy's RuntimeWarning on a huge value: several lines, not aclight's one)."""

    def __init__(self, stage: str) -> None:
        self.stage = stage
        self.failures: list[Failure] = []

    def __enter__(self) -> _Warnings:
        import warnings

        self._context = warnings.catch_warnings(record=True)
        self._caught = self._context.__enter__()
        warnings.simplefilter("always")
        from .cli import quiet_numeric_warnings

        quiet_numeric_warnings()  # as `aclight` itself runs: only what it would print counts
        return self

    def __exit__(self, *exc) -> None:
        self._context.__exit__(*exc)
        for w in self._caught[:1]:
            place = f"{Path(w.filename).name}:{w.lineno}"
            self.failures.append(Failure("warning", f"warning {self.stage} {w.category.__name__} {place}",
                                         f"{self.stage}: {w.category.__name__} at {place} reaches stderr:"
                                         f" {' '.join(str(w.message).split())[:100]}"))


def _finding(d) -> bool:
    return d.severity in ("error", "warning")


def check_capture(m: Mutant, target: Target, deep: bool, subprocess_run: bool, workdir: Path) -> list[Failure]:
    from .contracts import ParseDocument
    from .parse import read_text

    failures: list[Failure] = []
    with _Warnings("parse") as caught:
        try:
            capture = read_text(m.data, target.name)
        except AclightError:
            capture = None
        except Exception as exc:  # noqa: BLE001 -- the check is that nothing else escapes
            return [_crash("parse", exc)]
    failures += caught.failures
    if capture is None:
        return failures
    failures += _check_json(m, target, capture)
    if m.confined is not None:
        failures += _check_confined(m, target, capture)
    if deep or subprocess_run:
        path = workdir / ("mutant.log")
        path.write_bytes(m.data)
        expected = 3 if not capture.frames else 1 if any(_finding(d) for d in capture.diagnostics) else 0
        if deep:
            from .schemas import Frame

            failures += _in_process(["parse", "--strict", str(path)], "parse --strict", expected)
            failures += _in_process(["watch", "--json", "--interval", "0.01", "-"], "watch --json -", None,
                                    stdin=m.data, ndjson=Frame)
            clean = workdir / "clean.log"
            clean.write_bytes(target.data)
            failures += _in_process(["diff", str(clean), str(path)], "diff CLEAN MUTANT", None)
            if any(f.cells for f in capture.frames):
                failures += _in_process(["diff", str(path)], "diff", None)
                failures += _in_process(["eval", "--json", str(path)], "eval --json", None)
        if subprocess_run:
            failures += _subprocess(["parse", "--strict", "--json", str(path)], "parse --strict --json",
                                    expected, json_schema=ParseDocument)
    return failures


def _check_json(m: Mutant, target: Target, capture) -> list[Failure]:
    """``parse --json`` as the command writes it (streamed while reading, not from the
    models): a valid ``ParseDocument`` (the model ``schemas/parse.schema.json`` and
    ``capture.schema.json`` are generated from), and the same document the models give."""
    from .contracts import ParseDocument
    from .parse import FrameStream, write_json

    out = io.StringIO()
    with _Warnings("parse --json") as caught:
        try:
            write_json(FrameStream(io.BytesIO(m.data), target.name), out)
        except AclightError:
            return caught.failures
        except Exception as exc:  # noqa: BLE001
            return [_crash("parse --json", exc)]
    failures = caught.failures
    text = out.getvalue()
    try:
        streamed = json.loads(text)
        ParseDocument.model_validate_json(text)
    except Exception as exc:  # noqa: BLE001
        return failures + [Failure("schema", f"schema parse --json {type(exc).__name__}",
                                   f"parse --json is not a valid document: {' '.join(str(exc).split())[:160]}")]
    if streamed != json.loads(capture.model_dump_json()):
        failures.append(Failure("schema", "schema parse --json differs from the models",
                                "parse --json (streamed) is not the document the models give"))
    return failures


def _check_confined(m: Mutant, target: Target, capture) -> list[Failure]:
    clean = clean_of(target)
    form = re.search(r"\(an? (\w+) row", m.what)
    kind = f"{m.kind} {form.group(1)}" if form else m.kind
    if len(capture.frames) != clean.frames:
        return [Failure("other-light", f"other-light frames {kind}",
                        f"{m.what}: {clean.frames} frames became {len(capture.frames)}")]
    after = light_table(capture)
    changed = [key for key, bits in clean.lights.items() if key not in m.confined and after.get(key) != bits]
    added = [key for key in after if key not in clean.lights and key not in m.confined]
    failures = []
    if changed or added:
        first = (changed or added)[0]
        how = "lost" if first not in after else "changed" if first in clean.lights else "appeared"
        failures.append(Failure(
            "other-light", f"other-light {kind}",
            f"{m.what}: light {first} {how} ({len(changed)} changed, {len(added)} added outside {sorted(m.confined)})"))
    altered = [key for key in sorted(m.confined) if after.get(key) != clean.lights.get(key)]
    said = {(d.light.list, d.light.index) for d in capture.diagnostics if d.light is not None and _finding(d)}
    for key in altered:
        if key in m.named and key[1:] not in said:
            failures.append(Failure(
                "other-light", f"other-light unnamed {kind}",
                f"{m.what}: light {key} {'changed' if key in after else 'lost'} with no diagnostic naming it"))
            break
    if m.must_report and altered and not any(_finding(d) for d in capture.diagnostics):
        failures.append(Failure("silent", f"silent {kind}",
                                f"{m.what}: light {altered[0]} {'changed' if altered[0] in after else 'lost'}"
                                " with no error or warning"))
    return failures


def check_scene(m: Mutant, target: Target, deep: bool, subprocess_run: bool, workdir: Path) -> list[Failure]:
    from .scene import load_scene

    path = workdir / "mutant.toml"
    path.write_bytes(m.data)
    with _Warnings("scene") as caught:
        try:
            load_scene(path)
            readable = True
        except AclightError:
            readable = False
        except Exception as exc:  # noqa: BLE001
            return [_crash("scene", exc)]
    failures: list[Failure] = list(caught.failures)
    if deep:
        from .bundled import hall_capture

        failures += _in_process(["eval", str(hall_capture()), "--scene", str(path)], "eval --scene",
                                None if readable else 3)
    if subprocess_run:
        from .bundled import hall_capture

        failures += _subprocess(["eval", str(hall_capture()), "--scene", str(path)], "eval --scene",
                                None if readable else 3)
    return failures


def _exit_failures(command: str, code: int, stderr: str, expected: int | None) -> list[Failure]:
    out = []
    if code not in ALLOWED_EXITS:
        out.append(Failure("exit", f"exit {command} {code}", f"aclight {command} exited {code}: {stderr.strip()[-160:]}"))
    elif expected is not None and code != expected:
        out.append(Failure("exit", f"exit {command} {code} not {expected}",
                           f"aclight {command} exited {code} where its findings give {expected}"))
    if "Traceback" in stderr:
        out.append(Failure("crash", f"traceback {command}", f"aclight {command} printed a traceback"))
    elif "Warning:" in stderr:
        out.append(Failure("warning", f"warning {command}", f"aclight {command} printed a Python warning:"
                           f" {' '.join(stderr.split())[:120]}"))
    return out


_COMMAND = None


def run_command(args: list[str], stdin: bytes = b"") -> tuple[int, str, str]:
    """``aclight ARGS`` in this process as ``aclight.cli.main`` runs it, but with the
    click command built once (building it costs 50 ms) and an exception that is not a
    click one left to propagate, so its place is known: (exit code, stdout, stderr)."""
    global _COMMAND
    from typer._click import exceptions as click_errors

    from .cli import cli_command

    if _COMMAND is None:
        _COMMAND = cli_command()
    out, err = io.StringIO(), io.StringIO()
    saved = sys.stdout, sys.stderr, sys.stdin
    sys.stdout, sys.stderr, sys.stdin = out, err, io.TextIOWrapper(io.BytesIO(stdin))
    try:
        code = _COMMAND.main(args=args, prog_name="aclight", standalone_mode=False)
    except click_errors.UsageError:
        code = 2
    except click_errors.ClickException as exc:
        code = exc.exit_code
    except SystemExit as exc:
        code = exc.code
    finally:
        sys.stdout, sys.stderr, sys.stdin = saved
    return (code if isinstance(code, int) else 0), out.getvalue(), err.getvalue()


def _in_process(args: list[str], command: str, expected: int | None, stdin: bytes = b"",
                ndjson=None) -> list[Failure]:
    """``ndjson``: the model each line of stdout must be (``watch --json``)."""
    with _Warnings(command) as caught:
        try:
            code, stdout, stderr = run_command(args, stdin)
        except Exception as exc:  # noqa: BLE001 -- main() would call it an internal error (exit 4)
            return [_crash(command, exc)]
    failures = caught.failures + _exit_failures(command, code, stderr, expected)
    if ndjson is not None:
        for n, line in enumerate(stdout.splitlines(), start=1):
            try:
                ndjson.model_validate_json(line)
            except Exception as exc:  # noqa: BLE001
                failures.append(Failure("schema", f"schema {command} {type(exc).__name__}",
                                        f"aclight {command}: line {n} of its output is not a valid frame"))
                break
    return failures


def _subprocess(args: list[str], command: str, expected: int | None, json_schema=None) -> list[Failure]:
    import subprocess

    try:
        done = subprocess.run([sys.executable, "-m", "aclight", *args], capture_output=True,
                              timeout=CLI_TIMEOUT, env={**os.environ, "COLUMNS": "120"})
    except subprocess.TimeoutExpired:
        return [Failure("hang", f"hang cli {command}", f"aclight {command} ran past {CLI_TIMEOUT:g} s")]
    stderr = done.stderr.decode("utf-8", errors="replace")
    failures = _exit_failures(f"{command} (process)", done.returncode, stderr, expected)
    if json_schema is not None and done.returncode in (0, 1):
        try:
            json_schema.model_validate_json(done.stdout)
        except Exception as exc:  # noqa: BLE001
            failures.append(Failure("schema", f"schema cli {type(exc).__name__}",
                                    f"aclight {command} printed JSON that is not a valid document"))
    return failures


# ----------------------------------------------------------------------------- one mutant


@dataclass(frozen=True)
class Settings:
    seed: int = 0
    deep_every: int = 32  # every Nth mutant also runs the commands in process
    subprocess_every: int = 0  # every Nth mutant also runs a real aclight process (0: never)


ENGINE_VALUES_DEEP_EVERY = 16
"""Of the engine-values mutants, every 16th runs eval and diff in process: they take 0.4 s
on the hall, 80 times a plain mutant, so all of them would triple the campaign's time."""


def is_deep(settings: Settings, index: int) -> bool:
    """Whether mutant ``index`` also runs the commands in process."""
    if not settings.deep_every:
        return False
    kinds = list(MUTATIONS)
    if kinds[index % len(kinds)] == "engine-values":
        return (index // len(kinds)) % ENGINE_VALUES_DEEP_EVERY == 0
    return index % settings.deep_every == 0


def is_subprocess(settings: Settings, index: int) -> bool:
    """Whether mutant ``index`` also runs as a real aclight process."""
    return settings.subprocess_every > 0 and index % settings.subprocess_every == 1 % settings.subprocess_every


def check_index(targets: Sequence[Target], settings: Settings, index: int, workdir: Path) -> tuple[Mutant, list[Failure]]:
    m = mutant(targets, settings.seed, index)
    target = next(t for t in targets if t.name == m.target)
    deep = is_deep(settings, index)
    sub = is_subprocess(settings, index)
    check = check_scene if target.kind == "scene" else check_capture
    return m, check(m, target, deep, sub, workdir)


def still_fails(targets: Sequence[Target], m: Mutant, data: bytes, signature: str, workdir: Path) -> bool:
    target = next(t for t in targets if t.name == m.target)
    trial = Mutant(m.index, m.target, m.kind, data, m.what)
    check = check_scene if target.kind == "scene" else check_capture
    deep = not signature.startswith(("crash parse", "crash scene", "schema", "memory"))
    return any(f.signature == signature for f in check(trial, target, deep, False, workdir))


def minimize(targets: Sequence[Target], m: Mutant, signature: str, workdir: Path,
             max_trials: int = 400, max_seconds: float = 20.0) -> bytes:
    """The mutant cut down, line by line (halves, then quarters, ... then single lines), to
    a smaller input that fails with the same signature; bounded in trials and time."""
    tx = text_of(m.data)
    lines = list(tx.lines) + ([tx.tail] if tx.tail else [])
    start, trials = time.monotonic(), 0

    def encode(ls: list[str]) -> bytes:
        return tx.encode(ls, "")

    chunk = max(1, len(lines) // 2)
    while chunk >= 1 and trials < max_trials and time.monotonic() - start < max_seconds:
        i, removed = 0, False
        while i < len(lines) and trials < max_trials and time.monotonic() - start < max_seconds:
            candidate = lines[:i] + lines[i + chunk:]
            trials += 1
            if candidate and still_fails(targets, m, encode(candidate), signature, workdir):
                lines, removed = candidate, True
            else:
                i += chunk
        if not removed:
            chunk //= 2
    data = encode(lines)
    return data if still_fails(targets, m, data, signature, workdir) else m.data


# ----------------------------------------------------------------------------- the campaign


@dataclass
class Finding:
    """The first mutant of one failure signature, and how many mutants shared it."""

    check: str
    signature: str
    message: str
    kind: str
    target: str
    index: int
    what: str
    count: int = 1
    reproducer: bytes = b""
    minimized: bool = False
    saved: str | None = None

    def as_dict(self) -> dict:
        return {"check": self.check, "signature": self.signature, "message": self.message, "kind": self.kind,
                "target": self.target, "mutant": self.index, "what": self.what, "count": self.count,
                "reproducer_bytes": len(self.reproducer), "minimized": self.minimized, "saved": self.saved}


@dataclass
class Campaign:
    """What a campaign tried and found, as data (``as_dict`` for JSON)."""

    seed: int
    mutants: int
    timeout: float
    jobs: int
    targets: dict[str, int] = field(default_factory=dict)  # kind -> files
    tried: Counter = field(default_factory=Counter)  # mutation kind -> mutants
    failed: Counter = field(default_factory=Counter)  # mutation kind -> failing mutants
    by_check: Counter = field(default_factory=Counter)  # check -> failing mutants
    findings: dict[str, Finding] = field(default_factory=dict)
    deep_runs: int = 0
    subprocess_runs: int = 0
    slow: int = 0  # over the bound once, within it on the retry
    seconds: float = 0.0

    @property
    def failures(self) -> int:
        return sum(self.failed.values())

    def as_dict(self) -> dict:
        return {
            "seed": self.seed, "mutants": self.mutants, "timeout_s": self.timeout, "jobs": self.jobs,
            "seconds": round(self.seconds, 2), "targets": dict(self.targets), "tried": dict(self.tried),
            "failed": dict(self.failed), "failures": self.failures, "by_check": dict(self.by_check),
            "in_process_command_runs": self.deep_runs, "subprocess_runs": self.subprocess_runs,
            "slow_then_within_bound": self.slow,
            "findings": [f.as_dict() for f in self.findings.values()],
        }


def _worker(conn, targets: Sequence[Target], settings: Settings) -> None:
    try:
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    except (ImportError, ValueError, OSError):  # not on Windows; a lower hard limit already
        pass
    with tempfile.TemporaryDirectory(prefix="aclight-fuzz-") as tmp:
        workdir = Path(tmp)
        while True:
            try:
                request = conn.recv()
            except EOFError:
                return
            if request is None:
                return
            what, index, signature = request
            if what == "check":
                try:
                    m, failures = check_index(targets, settings, index, workdir)
                    conn.send((index, m.kind, [(f.check, f.signature, f.message) for f in failures]))
                except Exception as exc:  # noqa: BLE001 -- the campaign's own bug: a finding too
                    f = _crash("fuzz", exc)
                    conn.send((index, "?", [(f.check, f.signature, f.message)]))
            else:
                m = mutant(targets, settings.seed, index)
                try:
                    conn.send(minimize(targets, m, signature, workdir))
                except Exception:  # noqa: BLE001
                    conn.send(m.data)


class _Pool:
    """Worker processes answering one mutant at a time; a worker past its deadline is
    killed and replaced, so a hang costs one mutant, never the campaign."""

    def __init__(self, jobs: int, targets: Sequence[Target], settings: Settings) -> None:
        import multiprocessing

        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        self.ctx = multiprocessing.get_context(method)
        self.targets, self.settings = targets, settings
        self.workers = [self._start() for _ in range(jobs)]

    def _start(self):
        parent, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=_worker, args=(child, self.targets, self.settings), daemon=True)
        proc.start()
        child.close()
        return [proc, parent, None, 0.0]  # process, pipe, index in hand, deadline

    def replace(self, w) -> None:
        w[0].kill()
        w[0].join(5)
        w[1].close()
        w[:] = self._start()

    def close(self) -> None:
        for w in self.workers:
            try:
                w[1].send(None)
            except (BrokenPipeError, OSError):
                pass
        for w in self.workers:
            w[0].join(5)
            if w[0].is_alive():
                w[0].kill()

    def call(self, request, timeout: float):
        """One request answered by a fresh worker, or None past ``timeout``."""
        w = self._start()
        try:
            w[1].send(request)
            if w[1].poll(timeout):
                return w[1].recv()
            return None
        finally:
            w[0].kill()
            w[0].join(5)


def run_campaign(targets: Sequence[Target], mutants: int, seed: int = 0, timeout: float = 2.0, jobs: int = 2,
                 deep_every: int = 32, subprocess_every: int | None = None, minimize_first: bool = True,
                 progress: Callable[[int, int], None] | None = None) -> Campaign:
    """``mutants`` mutants of ``targets`` from ``seed``, checked over ``jobs`` workers, each
    within ``timeout`` seconds (in-process command runs and subprocess runs get their own,
    longer bounds). The first mutant of each failure signature is minimized."""
    from multiprocessing.connection import wait

    if subprocess_every is None:
        # about 100 real processes a campaign: each costs a start-up (0.5 s), 100 plain mutants
        subprocess_every = max(100, mutants // 100) if mutants >= 100 else 0
    settings = Settings(seed, deep_every, subprocess_every)
    result = Campaign(seed, mutants, timeout, jobs)
    result.targets = dict(Counter(t.kind for t in targets))

    def bound(index: int) -> float:
        extra = 0.0
        if is_deep(settings, index):
            extra += DEEP_TIMEOUT
        if is_subprocess(settings, index):
            extra += CLI_TIMEOUT
        return timeout + extra

    started = time.monotonic()
    pool = _Pool(max(1, jobs), targets, settings)
    pending = iter(range(mutants))
    done = 0
    retry: list[int] = []

    def record(index: int, kind: str, failures: Iterable[tuple[str, str, str]]) -> None:
        nonlocal done
        done += 1
        result.tried[kind] += 1
        if is_deep(settings, index):
            result.deep_runs += 1
        if is_subprocess(settings, index):
            result.subprocess_runs += 1
        failures = list(failures)
        if failures:
            result.failed[kind] += 1
        for check, signature, message in failures:
            result.by_check[check] += 1
            found = result.findings.get(signature)
            if found is None:
                m = mutant(targets, seed, index)
                result.findings[signature] = Finding(check, signature, message, kind, m.target, index, m.what,
                                                     reproducer=m.data)
            else:
                found.count += 1
        if progress is not None:
            progress(done, mutants)

    try:
        for w in pool.workers:
            index = next(pending, None)
            if index is not None:
                w[1].send(("check", index, None))
                w[2], w[3] = index, time.monotonic() + bound(index)
        while any(w[2] is not None for w in pool.workers):
            busy = [w for w in pool.workers if w[2] is not None]
            now = time.monotonic()
            ready = wait([w[1] for w in busy], timeout=max(0.0, min(w[3] for w in busy) - now))
            for w in busy:
                if w[1] in ready:
                    try:
                        index, kind, failures = w[1].recv()
                    except (EOFError, OSError):  # the worker died (killed by the system)
                        index, kind = w[2], mutant(targets, seed, w[2]).kind
                        failures = [("crash", "crash worker died", "the worker process died")]
                        pool.replace(w)
                    record(index, kind, failures)
                elif time.monotonic() > w[3]:
                    retry.append(w[2])
                    pool.replace(w)
                else:
                    continue
                nxt = next(pending, None)
                w[2] = nxt
                if nxt is not None:
                    w[1].send(("check", nxt, None))
                    w[3] = time.monotonic() + bound(nxt)
        for index in retry:
            m = mutant(targets, seed, index)
            answer = pool.call(("check", index, None), bound(index) * HANG_RETRY_FACTOR)
            if answer is None:
                record(index, m.kind, [("hang", f"hang {m.kind} {m.target}",
                                        f"{m.what}: no answer within {bound(index) * HANG_RETRY_FACTOR:g} s")])
            else:
                result.slow += 1
                record(*answer)
        if minimize_first:
            for found in result.findings.values():
                if found.check in ("crash", "schema", "memory"):
                    small = pool.call(("minimize", found.index, found.signature), 60.0)
                    if small is not None and len(small) < len(found.reproducer):
                        found.reproducer, found.minimized = small, True
    finally:
        pool.close()
    result.seconds = time.monotonic() - started
    return result


def save_findings(campaign: Campaign, directory: Path) -> None:
    """Each finding's reproducer as a file in ``directory`` (the input's own suffix), with
    a ``.txt`` beside it saying what it is and how it was made."""
    directory.mkdir(parents=True, exist_ok=True)
    for n, found in enumerate(campaign.findings.values()):
        slug = re.sub(r"[^A-Za-z0-9]+", "-", found.signature).strip("-")[:80]
        suffix = Path(found.target).suffix or ".log"
        path = directory / f"{n:03d}-{slug}{suffix}"
        path.write_bytes(found.reproducer)
        path.with_suffix(".txt").write_text(
            f"{found.message}\ncheck: {found.check}\nsignature: {found.signature}\n"
            f"made from: {found.target}, mutant {found.index} of seed {campaign.seed} ({found.kind}: {found.what})\n"
            f"minimized: {found.minimized}\nmutants with this signature: {found.count}\n", encoding="utf-8")
        found.saved = str(path)
