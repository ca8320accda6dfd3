"""Property tests: the parser on mutated real captures.

Every saved capture (captures/fixtures/*.log and the Holtburg hall capture) is mutated the
ways a real log gets damaged -- cut off, lines lost or repeated, bytes flipped, binary junk,
another encoding, debugger noise -- and the parser is held to its contract:

1. it never raises, whatever the bytes;
2. re-encoding a capture (UTF-8 with or without BOM, cp1252, UTF-16LE with or without BOM,
   CRLF or LF) changes nothing in its frames or diagnostics;
3. pure noise lines inserted between lines change no light and no frame (line numbers shift);
4. corrupting or deleting one line loses no light whose own dump lines stayed intact;
5. every diagnostic is well formed (a line inside the file, a known severity, one line of
   text), and the result is a valid schema instance.

Lines are counted on the decoded text (CRLF folded to LF), as the parser counts them.
"""

from __future__ import annotations

import codecs
import json
import os
import random
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aclight.parse import read_text
from aclight.schemas import Capture

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "captures" / "fixtures"
HALL = ROOT / "aclight" / "data" / "holtburg-meeting-hall.log"
LOGS = {p.name: p for p in [*sorted(FIXTURES.glob("*.log")), HALL]}
NAMES = sorted(LOGS)

SEVERITIES = {"error", "warning", "info"}
CAPACITY = {"static": 60, "dynamic": 10}


SCALE = float(os.environ.get("ACLIGHT_ROBUSTNESS_SCALE", "1"))
"""Multiplies every example count: ACLIGHT_ROBUSTNESS_SCALE=20 for a long bug hunt."""


def fast(n: int):
    """Hypothesis settings sized so the whole file runs in about ten seconds."""
    return settings(
        max_examples=max(1, round(n * SCALE)),
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )


# -- the captures as bytes and as text ---------------------------------------------------


@cache
def raw(name: str) -> bytes:
    return LOGS[name].read_bytes()


@cache
def text_of(name: str) -> str:
    """The capture decoded independently of the parser, CRLF folded to LF."""
    data = raw(name)
    if data.startswith(codecs.BOM_UTF16_LE):
        text = data[2:].decode("utf-16-le")
    else:
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            text = data.decode("cp1252", errors="replace")
    return text.replace("\r\n", "\n")


def split(text: str) -> tuple[list[str], str]:
    """Complete lines (without "\\n") and the unfinished tail ("" when the text ends in one)."""
    parts = text.split("\n")
    return parts[:-1], parts[-1]


def join(lines: list[str], tail: str = "") -> str:
    return "".join(line + "\n" for line in lines) + tail


@cache
def parsed(name: str):
    return read_text(raw(name), name)


@cache
def parsed_utf8(name: str):
    return read_text(text_of(name).encode("utf-8"), name)


ENCODINGS = ("utf-8", "utf-8-sig", "cp1252", "utf-16-le+bom", "utf-16-le")


def encode(text: str, encoding: str, crlf: bool) -> bytes:
    if crlf:
        text = text.replace("\n", "\r\n")
    if encoding == "utf-16-le+bom":
        return codecs.BOM_UTF16_LE + text.encode("utf-16-le")
    return text.encode(encoding)


def encodable(name: str, encoding: str) -> bool:
    try:
        encode(text_of(name), encoding, False)
    except UnicodeEncodeError:
        return False
    return True


# -- what a well-formed result looks like (property 5) ------------------------------------


def line_count(data: bytes, encoding: str) -> int:
    text = data.decode(encoding, errors="replace")
    return text.count("\n") + (1 if text.rsplit("\n", 1)[-1] else 0)


def check_wellformed(capture: Capture, data: bytes) -> None:
    """Property 5: diagnostics name a line of the file (or none), a known severity and a
    non-empty one-line message; frames hold lights of real slots; the result round-trips
    through the schema."""
    last = line_count(data, capture.encoding) + 1
    for d in capture.diagnostics:
        assert d.line is None or (type(d.line) is int and 1 <= d.line <= last), d
        assert d.severity in SEVERITIES, d
        assert isinstance(d.code, str) and d.code, d
        assert isinstance(d.message, str) and d.message.strip(), d
        assert len(d.message.splitlines()) == 1, d
    for frame in capture.frames:
        for light in frame.lights:
            assert 0 <= light.index < CAPACITY[light.list], light
    Capture.model_validate_json(capture.model_dump_json())


def parse_ok(data: bytes) -> Capture:
    """Property 1 and 5 on one input: read_text returns, and its result is well formed."""
    capture = read_text(data, "<mutated>")
    check_wellformed(capture, data)
    return capture


# -- lines to insert -----------------------------------------------------------------------

_DLLS = [
    r"C:\Windows\SysWOW64\d3d9.dll",
    r"C:\Windows\SYSTEM32\ntdll.dll",
    r"C:\Windows\System32\KERNELBASE.dll",
    r"C:\Turbine\Asheron's Call\acclient.exe",
    r"C:\Windows\SYSTEM32\d3dx9_30.dll",
]
_hex32 = st.integers(0, 0xFFFFFFFF)


def _modload(a: int, b: int, wide: bool, dll: str) -> str:
    if wide:
        return f"ModLoad: 00007ff8`{a:08x} 00007ff8`{b:08x}   {dll}"
    return f"ModLoad: {a:08x} {b:08x}   {dll}"


def _registers(v: list[int], which: int) -> str:
    if which == 0:
        names = ("eax", "ebx", "ecx", "edx", "esi", "edi")
        return " ".join(f"{n}={x:08x}" for n, x in zip(names, v))
    if which == 1:
        return (
            f"eip={v[0]:08x} esp={v[1]:08x} ebp={v[2]:08x} iopl=0         nv up ei pl nz na po nc"
        )
    return f"cs=0023  ss=002b  ds=002b  es=002b  fs=0053  gs=002b             efl={v[3]:08x}"


NOISE = st.one_of(
    st.builds(_modload, _hex32, _hex32, st.booleans(), st.sampled_from(_DLLS)),
    st.builds(_registers, st.lists(_hex32, min_size=6, max_size=6), st.integers(0, 2)),
    st.sampled_from(
        [
            "",
            "*** WARNING: Unable to verify checksum for acclient.exe",
            r"*** WARNING: Unable to verify checksum for C:\Turbine\Asheron's Call\acclient.exe",
            "*** ERROR: Symbol file could not be found.  Defaulted to export symbols for "
            r"C:\Windows\SYSTEM32\d3d9.dll - ",
            "*** ERROR: Module load completed but symbols could not be loaded for acclient.exe",
            "ntdll!DbgBreakPoint:",
            "77e34d40 cc              int     3",
            "acclient!DrawEnvCell:",
            "0059f170 55              push    ebp",
        ]
    ),
)
"""Lines cdb prints anywhere that carry no capture data: a reader must skip them."""

EVENTS = st.sampled_from(
    [
        "Breakpoint 1 hit",
        "Breakpoint 0 hit",
        "(1a2c.1f30): Break instruction exception - code 80000003 (first chance)",
        "(1a2c.1f30): C++ EH exception - code e06d7363 (first chance)",
        "0:000> g",
        "0:000> ",
        "quit:",
        "ACL1 begin DrawEnvCell",
        "ACL1 end DrawEnvCell",
    ]
)
"""cdb lines that legitimately change frames: fine for "never raises", not for "same result"."""

JUNK = st.binary(min_size=1, max_size=80).map(
    lambda b: b.replace(b"\r", b"\x00").replace(b"\n", b"\xff")
)
"""A line of binary junk: any byte but CR and LF (NULs and invalid UTF-8 included)."""


TEXT_CHARS = st.characters(blacklist_categories=("Cs",), blacklist_characters="\n")
"""Any character a line of text can hold (no lone surrogates: text must encode)."""


def insert_lines(lines: list[str], inserts: list[tuple[int, str]]) -> list[str]:
    """Insert each (position, line); a position counts among the original lines."""
    out = list(lines)
    for pos, new in sorted(inserts, key=lambda p: p[0], reverse=True):
        out.insert(min(pos, len(lines)), new)
    return out


# -- property 1: never raises --------------------------------------------------------------

name_st = st.sampled_from(NAMES)


@fast(120)
@given(name=name_st, data=st.data())
def test_cutting_the_file_at_any_byte_never_raises(name, data):
    original = raw(name)
    cut = data.draw(st.integers(0, len(original)), label="cut")
    parse_ok(original[:cut])
    # also the cut of a re-encoded copy (UTF-16 cut mid-character, CRLF cut between CR and LF)
    encoding = data.draw(st.sampled_from([e for e in ENCODINGS if encodable(name, e)]))
    other = encode(text_of(name), encoding, data.draw(st.booleans()))
    parse_ok(other[: data.draw(st.integers(0, len(other)), label="cut2")])


@st.composite
def line_edits(draw, lines: list[str]) -> list[str]:
    lines = list(lines)
    for _ in range(draw(st.integers(1, 4))):
        n = len(lines)
        if n == 0:
            break
        op = draw(st.sampled_from(["delete", "delete-run", "duplicate", "shuffle", "swap"]))
        i = draw(st.integers(0, n - 1))
        if op == "delete":
            del lines[i]
        elif op == "delete-run":
            del lines[i : i + draw(st.integers(1, 60))]
        elif op == "duplicate":
            j = min(n, i + draw(st.integers(1, 30)))
            lines[j:j] = lines[i:j] * draw(st.integers(1, 3))
        elif op == "shuffle":
            if n < 2:  # edits before this one may leave a single line
                continue
            j = min(n, i + draw(st.integers(2, n)))
            seg = lines[i:j]
            random.Random(draw(st.integers(0, 2**32 - 1))).shuffle(seg)
            lines[i:j] = seg
        else:
            j = draw(st.integers(0, n - 1))
            lines[i], lines[j] = lines[j], lines[i]
    return lines


@fast(120)
@given(name=name_st, data=st.data())
def test_deleting_duplicating_shuffling_lines_never_raises(name, data):
    lines, tail = split(text_of(name))
    edited = data.draw(line_edits(lines))
    encoding = data.draw(st.sampled_from([e for e in ENCODINGS if encodable(name, e)]))
    parse_ok(encode(join(edited, tail), encoding, data.draw(st.booleans())))


@st.composite
def byte_edits(draw, data: bytes) -> bytes:
    buf = bytearray(data)
    for _ in range(draw(st.integers(1, 12))):
        if not buf:
            break
        i = draw(st.integers(0, len(buf) - 1))
        op = draw(st.sampled_from(["flip", "set", "run", "delete", "insert"]))
        if op == "flip":
            buf[i] ^= draw(st.integers(1, 255))
        elif op == "set":
            buf[i] = draw(st.integers(0, 255))
        elif op == "run":
            junk = draw(st.binary(min_size=1, max_size=32))
            buf[i : i + len(junk)] = junk
        elif op == "delete":
            del buf[i : i + draw(st.integers(1, 16))]
        else:
            buf[i:i] = draw(st.binary(min_size=1, max_size=16))
    return bytes(buf)


@fast(150)
@given(name=name_st, data=st.data())
def test_flipping_and_overwriting_bytes_never_raises(name, data):
    original = raw(name)
    if data.draw(st.booleans(), label="re-encode first"):
        encoding = data.draw(st.sampled_from([e for e in ENCODINGS if encodable(name, e)]))
        original = encode(text_of(name), encoding, data.draw(st.booleans()))
    # the first bytes decide the encoding: hit them more often than uniform would
    if data.draw(st.booleans(), label="head"):
        head = data.draw(byte_edits(original[:8]))
        original = head + original[8:]
    parse_ok(data.draw(byte_edits(original)))


@fast(100)
@given(name=name_st, data=st.data())
def test_binary_junk_lines_never_raise(name, data):
    original = raw(name)
    starts = [0] + [m.end() for m in re.finditer(rb"\n", original)]
    picks = data.draw(
        st.lists(st.tuples(st.sampled_from(starts), JUNK, st.booleans()), min_size=1, max_size=30)
    )
    buf = original
    for at, junk, crlf in sorted(picks, key=lambda p: p[0], reverse=True):
        buf = buf[:at] + junk + (b"\r\n" if crlf else b"\n") + buf[at:]
    parse_ok(buf)


@fast(60)
@given(
    name=name_st,
    encoding=st.sampled_from(ENCODINGS + ("utf-16-be", "latin-1")),
    crlf=st.booleans(),
)
def test_any_encoding_never_raises(name, encoding, crlf):
    text = text_of(name)
    if encoding == "utf-16-be":
        data = (text.replace("\n", "\r\n") if crlf else text).encode("utf-16-be")
    elif encoding in ("cp1252", "latin-1"):
        data = (text.replace("\n", "\r\n") if crlf else text).encode(encoding, errors="replace")
    else:
        data = encode(text, encoding, crlf)
    parse_ok(data)


@fast(100)
@given(name=name_st, data=st.data())
def test_cdb_noise_and_events_anywhere_never_raise(name, data):
    lines, tail = split(text_of(name))
    inserts = data.draw(
        st.lists(
            st.tuples(st.integers(0, len(lines)), st.one_of(NOISE, EVENTS)), min_size=1, max_size=40
        )
    )
    parse_ok(encode(join(insert_lines(lines, inserts), tail), "utf-8", data.draw(st.booleans())))


@fast(150)
@given(name=name_st, data=st.data())
def test_everything_at_once_never_raises(name, data):
    lines, tail = split(text_of(name))
    if data.draw(st.booleans(), label="line edits"):
        lines = data.draw(line_edits(lines))
    if data.draw(st.booleans(), label="inserts"):
        extra = st.one_of(NOISE, EVENTS, st.text(TEXT_CHARS, max_size=60))
        inserts = data.draw(st.lists(st.tuples(st.integers(0, len(lines)), extra), max_size=20))
        lines = insert_lines(lines, inserts)
    encoding = data.draw(st.sampled_from(ENCODINGS))
    try:
        buf = encode(join(lines, tail), encoding, data.draw(st.booleans()))
    except UnicodeEncodeError:
        buf = encode(join(lines, tail), "utf-8", True)
    if data.draw(st.booleans(), label="byte edits"):
        buf = data.draw(byte_edits(buf))
    if data.draw(st.booleans(), label="cut"):
        buf = buf[: data.draw(st.integers(0, len(buf)))]
    parse_ok(buf)


@pytest.mark.parametrize(
    "data",
    [b"", b"\n", b"\r", b"\r\n", b"\xff\xfe", b"\xfe\xff", b"\xef\xbb\xbf", b"\0" * 7,
     b"\xff\xfe\0", b"\xff\xfe\n\0", b"ACL1 mem\n", b"0:000> dt\n   +0x000 x : 1\n"],
    ids=repr,
)
def test_degenerate_inputs_never_raise(data):
    parse_ok(data)


# -- property 2: re-encoding changes nothing ----------------------------------------------


def result(capture: Capture) -> str:
    """Frames, diagnostics and line count as JSON (NaN spelt out, so equal means equal)."""
    return capture.model_dump_json(include={"frames", "diagnostics", "lines"})


@pytest.mark.parametrize("name", NAMES)
def test_re_encoding_gives_the_same_frames_and_diagnostics(name):
    """Every encoding the capture's text fits in, with CRLF and with LF: the same frames,
    diagnostics and line count as the file as saved (all combinations: it is cheap)."""
    want = result(parsed(name))
    for encoding in ENCODINGS:
        if not encodable(name, encoding):
            continue  # bad-garbage-bytes holds U+FFFD (undefined cp1252 bytes): no cp1252
        for crlf in (True, False):
            again = read_text(encode(text_of(name), encoding, crlf), name)
            assert result(again) == want, (encoding, crlf)


# -- property 3: pure noise changes no light ----------------------------------------------


def _without_lines(value):
    if isinstance(value, dict):
        return {k: _without_lines(v) for k, v in value.items() if k != "line"}
    if isinstance(value, list):
        return [_without_lines(v) for v in value]
    return value


def frames_without_lines(capture: Capture) -> list:
    return [_without_lines(json.loads(f.model_dump_json())) for f in capture.frames]


@fast(150)
@given(name=name_st, data=st.data())
def test_noise_lines_anywhere_change_no_light(name, data):
    """ModLoad, symbol WARNING/ERROR, register and disassembly lines and blank lines, between
    any two lines (inside dumps too): every frame keeps the same lights with the same values
    (positions, colours, intensity, falloff, cell ids, D3D state, counts ...); only line
    numbers may shift. A cut-off last line stays last."""
    lines, tail = split(text_of(name))
    inserts = data.draw(
        st.lists(st.tuples(st.integers(0, len(lines)), NOISE), min_size=1, max_size=40)
    )
    noisy = read_text(join(insert_lines(lines, inserts), tail).encode("utf-8"), name)
    assert frames_without_lines(noisy) == frames_without_lines(parsed_utf8(name))


# -- property 4: an intact light is never lost --------------------------------------------

WORLD = 0x008672A0
LIST_BASE = {"static": 0x008673A8, "dynamic": 0x0086A84C}
SLOT = 0xDC
COUNT_ADDRESSES = (WORLD + 0x104, WORLD + 0x35A8)

_PROMPT = re.compile(r"(?:\[[^\]]*\]\s?)?(?:\d+:\s?kd|\d+:\d+(?::\w+)?|kd)>(?: (.*)|\s*)\Z")
_ELEMENT = re.compile(r"\[(\d+)\] @ ([0-9a-fA-F`]+)\s*\Z")
_BOUNDARY = re.compile(
    r"Breakpoint \d+ hit\s*\Z|\([0-9a-fA-F]+\.[0-9a-fA-F]+\): .* - code [0-9a-fA-F]+ "
    r"\((?:first|second) chance\)|quit:|ACL1 begin \S+\s*\Z"
)
_ROW = re.compile(r"([0-9a-fA-F]{8}(?:`[0-9a-fA-F]{8})?)  +(\S.*?)\s*\Z")
_MEM = re.compile(r"ACL1 mem ([0-9a-fA-F]{8})((?: \S+)+)\s*\Z")
_MEMBER = re.compile(r"( *)\+0x[0-9a-fA-F]+ (\S+?) *:")
_HEX = re.compile(r"(?:0x)?[0-9a-fA-F`]+\Z")
_RESUME = frozenset("g gc gh gn gu p pa pc pt t ta tc tt wt".split())
_FIRST_ELEMENT = {"static_lights": ("static", 0), "dynamic_lights": ("dynamic", 0)}
_STRUCTURAL_TEXT = re.compile(r">|@|\+0x|ACL1|quit:|hit|chance|^\s*\[|^[0-9a-fA-F]{8}")


def slots_overlapping(lo: int, hi: int) -> set[tuple[str, int]]:
    """The world_lights slots that the bytes [lo, hi) touch."""
    out = set()
    for list_name, base in LIST_BASE.items():
        for i in range(CAPACITY[list_name]):
            start = base + i * SLOT
            if lo < start + SLOT and start < hi:
                out.add((list_name, i))
    return out


def _address(token: str) -> int | None:
    if not _HEX.match(token):
        return None
    return int(token.replace("`", "").removeprefix("0x"), 16)


@dataclass(frozen=True)
class DumpLines:
    """Which lights each line of a capture carries.

    ``owners[k]`` is the set of (frame line, list, slot) of line k + 1, where the frame line
    is the line of the breakpoint (or resume) that started the frame, as Frame.line gives it.
    ``structural`` lines are left out of the property, ``counts`` are the count lines.
    """

    lines: tuple[str, ...]
    tail: str
    owners: tuple[frozenset, ...]
    structural: frozenset[int]
    counts: frozenset[int]


@cache
def dump_lines(name: str) -> DumpLines:
    """A light's dump lines, worked out from the text alone.

    * A *unit* starts at a prompt line or at a `dt -a` element line (`[i] @ addr`) and runs
      to the next such line: the command's output, noise in it included.
    * `dt <type> <addr>` (RenderLight, LIGHTINFO at slot+0x70, _D3DLIGHT9): every line of its
      unit belongs to the slot that holds <addr>; an element unit to the slot of its @ addr.
    * The world dump (`dt ...world_lights` / `dt ...LightParms 008672a0`): a line belongs to
      static slot 0 or dynamic slot 0 when it sits in the `static_lights` / `dynamic_lights`
      subtree (-r1 prints the first element's d3dLightIndex, cellID, distancesq); other lines
      of it (ambient, counts, m_Sunlight, sorted pointers) belong to no light.
    * A memory row (`dd`/`dq`/`df`, with or without backticks) and an `ACL1 mem` record
      belong to every slot their bytes overlap (`dq` L1c reads 4 bytes into the next slot).
    * A prompt line belongs to every light of the unit before it and of every line up to the
      next prompt (without it, its output runs on into the previous dump, and the previous
      command's options apply); an element line to the unit before it and its own.
    * Structural lines are not corrupted: breakpoint/exception/`quit:`/`ACL1 begin` lines
      and resume commands (`g`, `p`, ...; an empty prompt repeating one) end frames, so they
      decide which frame a light is in; a command that a later empty prompt repeats decides
      what that repeat dumps (and may make it a `g`).
    * Count lines (`num_static_lights`, `num_dynamic_lights` in a dt, or a row or record that
      covers +0x104 / +0x35A8) are corrupted like any other line, and still no intact light
      may go: garbage is no number and a deleted line is no count, so the count can only
      become unknown, never smaller, and with the count unknown every dumped slot is a light.
    """
    lines, tail = split(text_of(name))
    n = len(lines)
    own: list[set] = [set() for _ in range(n)]
    structural: set[int] = set()
    counts: set[int] = set()
    region = 1  # the line that started the current frame
    unit_start = [0] * n  # index of the line that started each line's unit
    headers: set[int] = set()  # indices of prompt and element lines
    prompt_of = [0] * n  # index of the prompt whose span holds each line (-1: none yet)
    last_command: str | None = None
    last_prompt = -1
    last_nonempty_prompt = -1
    unit_kind, unit_slot, start = "other", None, 0
    top_indent, subtree = None, None
    for k, text in enumerate(lines):
        lineno = k + 1
        head = not text[:1] in (" ", "\t", "+")
        m = _PROMPT.match(text) if head and not _ROW.match(text) else None
        element = _ELEMENT.match(text) if head and text.startswith("[") and not m else None
        if m is not None:
            cmd = (m.group(1) or "").strip()
            if cmd:
                last_command, last_nonempty_prompt = cmd, k
                effective = cmd
            else:
                effective = last_command
                if last_nonempty_prompt >= 0:
                    structural.add(last_nonempty_prompt + 1)  # its command is repeated
            first = effective.split()[0].lower() if effective and effective.split() else ""
            if first in _RESUME:
                region = lineno
                structural.add(lineno)
            start, unit_kind, unit_slot, top_indent, subtree = k, "other", None, None, None
            last_prompt = k
            headers.add(k)
            if effective and ";" in effective:
                # `cmd1; cmd2`: only `*` comments hold one in these captures
                assert first.startswith("*"), effective
            if first == "dt":
                args = [a for a in effective.split()[1:] if not a.startswith("-")]
                type_name = next((a for a in args if _address(a) is None), "")
                address = next((_address(a) for a in args if _address(a) is not None), None)
                if type_name.endswith(("LightParms", "world_lights")):
                    unit_kind = "world"
                elif address is not None:
                    unit_kind = "slot"
                    unit_slot = next(iter(slots_overlapping(address, address + 1)), None)
        elif element is not None:
            address = _address(element.group(2))
            start, unit_kind, top_indent, subtree = k, "slot", None, None
            headers.add(k)
            unit_slot = next(iter(slots_overlapping(address, address + 1)), None)
        elif head and _BOUNDARY.match(text):
            region = lineno
            structural.add(lineno)
        unit_start[k] = start
        prompt_of[k] = last_prompt
        keys: set = set()
        if unit_kind == "slot" and unit_slot is not None:
            keys.add(unit_slot)
        elif unit_kind == "world":
            member = _MEMBER.match(text)
            if member:
                indent = len(member.group(1))
                if top_indent is None:
                    top_indent = indent
                if indent <= top_indent:
                    field = member.group(2)
                    subtree = _FIRST_ELEMENT.get(field)
                    if field in ("num_static_lights", "num_dynamic_lights"):
                        counts.add(lineno)
            if subtree:
                keys.add(subtree)
        row = _ROW.match(text) if head else None
        mem = _MEM.match(text) if head else None
        if row or mem:
            at = int((row or mem).group(1).replace("`", ""), 16)
            tokens = (row or mem).group(2).split()
            unit = 8 if any("`" in t for t in tokens) else 4
            lo, hi = at, at + unit * len(tokens)
            keys |= slots_overlapping(lo, hi)
            if any(lo <= c < hi for c in COUNT_ADDRESSES):
                counts.add(lineno)
        own[k] = {(region, *key) for key in keys}
    owners = [set(s) for s in own]
    # prompt and element lines: the unit before and their own span
    for k in sorted(headers):
        if k > 0:
            for j in range(unit_start[k - 1], k):
                owners[k] |= own[j]
        is_prompt = prompt_of[k] == k
        j = k
        while j < n and (unit_start[j] == k or (is_prompt and prompt_of[j] == k)):
            owners[k] |= own[j]
            j += 1
    return DumpLines(
        lines=tuple(lines),
        tail=tail,
        owners=tuple(frozenset(s) for s in owners),
        structural=frozenset(structural),
        counts=frozenset(counts),
    )


INTACT_FIXTURES = [
    "dt-lightparms-r1.log",
    "dt-renderlight-r2.log",
    "dt-lightinfo.log",
    "dt-array-a.log",
    "dd-rows.log",
    "dd-columns-c8.log",
    "dq-rows.log",
    "df-rows.log",
    "cdb64-backtick.log",
    "mixed-forms.log",
    "prompts-x86.log",
    "prompts-kd.log",
    "prompts-remote.log",
    "repeat-enter.log",
    "multi-break.log",
    "noise-everywhere.log",
    "utf16.log",
    "crlf-ansi.log",
    "printf-records.log",
    "holtburg-meeting-hall.log",
]
"""Captures whose every light comes from dumps the notion in `dump_lines` understands."""


def light_table(capture: Capture) -> dict[tuple[int, str, int], tuple[str, int]]:
    """(frame line, list, slot) -> (the light without its line, as JSON; its line)."""
    return {
        (frame.line, light.list, light.index): (light.model_dump_json(exclude={"line"}), light.line)
        for frame in capture.frames
        for light in frame.lights
    }


@pytest.mark.parametrize("name", INTACT_FIXTURES)
def test_dump_line_notion_covers_every_light(name):
    """The notion is sane on the intact capture: each light has dump lines, its first line is
    one of them, and every line the notion gives to a light is in the parsed frames."""
    dl = dump_lines(name)
    table = light_table(parsed_utf8(name))
    assert table
    claimed = set().union(*dl.owners)
    for key, (_, line) in table.items():
        assert key in claimed, key
        assert key in dl.owners[line - 1], (key, line)
    assert dl.counts


def _mapped(line: int, deleted: int | None) -> int:
    return line - 1 if deleted is not None and line > deleted and line != 1 else line


def check_intact_lights_survive(name: str, k: int, replacement: str | None) -> None:
    """Line k (0-based) replaced by `replacement`, or deleted when it is None."""
    dl = dump_lines(name)
    lines = list(dl.lines)
    if replacement is None:
        del lines[k]
        deleted = k + 1
    else:
        lines[k] = replacement
        deleted = None
    after = light_table(read_text(join(lines, dl.tail).encode("utf-8"), name))
    for (frame_line, list_name, slot), (value, line) in light_table(parsed_utf8(name)).items():
        if (frame_line, list_name, slot) in dl.owners[k]:
            continue  # one of its own dump lines was hit
        key = (_mapped(frame_line, deleted), list_name, slot)
        assert key in after, f"line {k + 1} {dl.lines[k]!r}: lost {list_name} light {slot}"
        assert after[key] == (value, _mapped(line, deleted)), f"line {k + 1}: {key} changed"


GARBAGE = st.one_of(
    st.text(TEXT_CHARS, max_size=60),
    st.binary(max_size=60).map(lambda b: b.decode("latin-1").replace("\n", "\x00")),
    st.text("0123456789abcdef?`.:+-# ", max_size=40),
).filter(lambda s: not _STRUCTURAL_TEXT.search(s))
"""Garbage for a line: any text (control characters, U+FFFD ...) that is not itself a
prompt, row, record, dt member, breakpoint or element line."""


@fast(300)
@given(name=st.sampled_from(INTACT_FIXTURES), data=st.data())
def test_an_intact_light_is_never_lost(name, data):
    """Overwrite one line with garbage, or delete it: every light none of whose dump lines
    (see `dump_lines`) is that line is still in its frame with the same values."""
    dl = dump_lines(name)
    candidates = [k for k in range(len(dl.lines)) if k + 1 not in dl.structural]
    k = data.draw(st.sampled_from(candidates), label="line")
    replacement = data.draw(st.one_of(st.none(), GARBAGE), label="replacement")
    check_intact_lights_survive(name, k, replacement)


@pytest.mark.parametrize("name", INTACT_FIXTURES)
def test_an_intact_light_survives_each_broken_count_or_dt_line(name):
    """Every count line and every dt prompt, deleted or garbled, one at a time."""
    dl = dump_lines(name)
    targets = set(dl.counts)
    for k, text in enumerate(dl.lines):
        m = _PROMPT.match(text)
        if m and m.group(1) and m.group(1).split()[0] == "dt" and k + 1 not in dl.structural:
            targets.add(k + 1)
    for line in sorted(targets):
        for replacement in (None, "\x01garbage\x7f", ""):
            check_intact_lights_survive(name, line - 1, replacement)
