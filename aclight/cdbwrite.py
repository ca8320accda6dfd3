"""Render text the way cdb prints it, for test fixtures and benchmark captures.

Library code: nothing here prints or touches files. Every function returns a string or
yields lines without their line ends; the caller joins them (cdb writes CRLF).

The conventions followed, as cdb (dbgeng) prints them:

- `dt`: one member a line, ``   +0x000 name             : value``: three spaces a level,
  the offset as ``+0x%03x`` (wider when needed), the name left-aligned to 16 columns (a
  longer name pushes the colon). A nested struct prints its type name and, when `-rN`
  expands it, its own members 3 spaces deeper with offsets from +0x000. An array prints
  ``[60] RenderLight`` or ``[9] 1`` (the first element's value), and expands only its first
  element. Signed ints ``0n38``; unsigned hex, with no ``0x`` below 10 (``0``, ``8``,
  ``0x1a``); a C++ bool as ``0``/``1``; enums ``1 ( D3DLIGHT_POINT )`` or
  ``0 (No matching name)``; pointers ``0x008673a8 RenderLight``, null as ``(null) `` (with
  its trailing space). A type named without its module gets a first line naming it
  (``acclient!RenderLight``). `dt -aN` prints ``[0] @ 008673a8``, 45 dashes, the element,
  a blank line.
- floats: %g with 6 significant digits and a 3-digit exponent (``6.36908e-022``), NaN and
  infinity spelt by the old MSVC runtime (``1.#QNAN``, ``-1.#IND``, ``1.#INF``) or the new
  UCRT (``nan``, ``-nan(ind)``, ``inf``): `nan="old"` or `nan="new"`.
- `dd`/`dq`/`df`: the address of the row's first unit, two spaces, the units; rows start
  at the given address. `dd` 4 dwords a row, `dq` 2 qwords (``hi`lo``), `df` 4 floats
  right-aligned in 16 columns; unreadable memory ``????????``; 64-bit cdb addresses
  ``00000000`008672a0``.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator, Mapping, Sequence

from aclight.layouts import SCALARS, SIZES, STRUCTS, Member

# --------------------------------------------------------------------------- memory


class Memory:
    """A memory image: dwords by address. An address it lacks is unreadable."""

    __slots__ = ("_dwords", "_data", "_base")

    def __init__(
        self,
        dwords: Mapping[int, int] | None = None,
        *,
        data: bytes | None = None,
        base: int = 0,
    ) -> None:
        self._dwords = dwords if dwords is not None else {}
        self._data = data
        self._base = base

    def dword(self, address: int) -> int | None:
        if self._data is not None:
            rel = address - self._base
            if 0 <= rel and rel + 4 <= len(self._data):
                return int.from_bytes(self._data[rel : rel + 4], "little")
            return None
        value = self._dwords.get(address)
        return None if value is None else value & 0xFFFFFFFF


MemoryLike = Memory | Mapping[int, int]


def as_memory(mem: MemoryLike | tuple[bytes, int]) -> Memory:
    """A :class:`Memory` from a Memory, a mapping address -> dword, or (bytes, base)."""
    if isinstance(mem, Memory):
        return mem
    if isinstance(mem, tuple):
        data, base = mem
        return Memory(data=data, base=base)
    return Memory(mem)


def _read(mem: Memory, address: int) -> int:
    value = mem.dword(address)
    if value is None:
        raise ValueError(f"dt: memory at {address:08x} is unreadable")
    return value


# --------------------------------------------------------------------------- values


def f32_dword(value: float) -> int:
    """The dword holding `value` as a float32."""
    return struct.unpack("<I", struct.pack("<f", value))[0]


def dword_f32(dword: int) -> float:
    return struct.unpack("<f", struct.pack("<I", dword & 0xFFFFFFFF))[0]


def fmt_float(dword: int, nan: str = "old") -> str:
    """A float32 (its dword) as cdb prints it: %g, 6 digits, 3-digit exponent."""
    dword &= 0xFFFFFFFF
    sign = "-" if dword >> 31 else ""
    if (dword >> 23) & 0xFF == 0xFF:
        mantissa = dword & 0x7FFFFF
        new = nan == "new"
        if nan not in ("old", "new"):
            raise ValueError(f"nan style {nan!r}: 'old' or 'new'")
        if mantissa == 0:
            return sign + ("inf" if new else "1.#INF")
        if sign and mantissa == 0x400000:  # the x86 "indefinite" NaN
            return "-nan(ind)" if new else "-1.#IND"
        if mantissa & 0x400000:
            return sign + ("nan" if new else "1.#QNAN")
        return sign + ("nan(snan)" if new else "1.#SNAN")
    text = "%.6g" % dword_f32(dword)
    if "e" in text:
        mant, exp = text.split("e")
        text = f"{mant}e{exp[0]}{int(exp[1:]):03d}"
    return text


def fmt_signed(value: int) -> str:
    """A signed 32-bit int: ``0n38``, ``0n-1``."""
    value &= 0xFFFFFFFF
    if value >= 0x80000000:
        value -= 0x100000000
    return f"0n{value}"


def fmt_unsigned(value: int) -> str:
    """An unsigned int: hex, no prefix below 10 (``0``, ``8``, ``0x1f``)."""
    return str(value) if value < 10 else f"0x{value:x}"


def fmt_address(address: int, addr64: bool = False) -> str:
    """A row address: ``008672a0``, or ``00000000`008672a0`` from a 64-bit cdb."""
    if addr64:
        return f"{address >> 32:08x}`{address & 0xFFFFFFFF:08x}"
    return f"{address:08x}"


def fmt_pointer(value: int, pointee: str = "Void", ptr64: bool = False) -> str:
    if value == 0:
        return "(null) "
    return f"0x{fmt_address(value, ptr64)} {pointee}"


def fmt_enum(value: int, names: Mapping[int, str]) -> str:
    name = names.get(value)
    if name is None:
        return f"{fmt_unsigned(value)} (No matching name)"
    return f"{fmt_unsigned(value)} ( {name} )"


D3DLIGHTTYPE = {1: "D3DLIGHT_POINT", 2: "D3DLIGHT_SPOT", 3: "D3DLIGHT_DIRECTIONAL"}

# What layouts.py does not say: which int is an enum, what a pointer points to.
ENUMS: dict[tuple[str, str], Mapping[int, str]] = {("_D3DLIGHT9", "Type"): D3DLIGHTTYPE}
POINTEES: dict[tuple[str, str], str] = {
    ("LightParms", "sorted_static_lights"): "RenderLight",
    ("LightParms", "sorted_dynamic_lights"): "RenderLight",
}


# --------------------------------------------------------------------------- dt


def _scalar(struct_name: str, member: Member, dword: int, nan: str, ptr64: bool) -> str:
    kind = member.kind
    if kind == "f32":
        return fmt_float(dword, nan)
    if kind == "i32":
        names = ENUMS.get((struct_name, member.name))
        return fmt_enum(dword, names) if names is not None else fmt_signed(dword)
    if kind == "u32":
        return fmt_unsigned(dword)
    if kind == "bool":
        return fmt_unsigned(dword & 0xFF)
    if kind == "ptr":
        return fmt_pointer(dword, POINTEES.get((struct_name, member.name), "Void"), ptr64)
    raise ValueError(f"unknown scalar kind {kind!r}")


def _walk(
    struct_name: str,
    depth: int,
    structs: Mapping[str, Sequence[Member]],
    only: frozenset[str] | None = None,
    level: int = 0,
    offset: int = 0,
    path: tuple[str, ...] = (),
) -> Iterator[tuple[int, str, Member, int, tuple[str, ...]]]:
    """(level, owning struct, member, offset from the dump's base, path) a dt line."""
    for member in structs[struct_name]:
        if only is not None and member.name not in only:
            continue
        here = (*path, member.name)
        yield level, struct_name, member, offset + member.offset, here
        if member.kind not in SCALARS and level < depth:
            yield from _walk(
                member.kind, depth, structs, None, level + 1, offset + member.offset, here
            )


def _resolve(
    struct_name: str, fields: Sequence[str] | None, structs: Mapping[str, Sequence[Member]]
) -> tuple[int, frozenset[str] | None]:
    if struct_name not in structs:
        raise KeyError(struct_name)
    if fields is None:
        return 16, None
    known = {m.name for m in structs[struct_name]}
    missing = [f for f in fields if f not in known]
    if missing:
        raise KeyError(", ".join(missing))
    return max(len(f) for f in fields), frozenset(fields)


def dt(
    struct_name: str,
    mem: MemoryLike | tuple[bytes, int],
    address: int,
    depth: int = 0,
    *,
    fields: Sequence[str] | None = None,
    header: str | None = None,
    nan: str = "old",
    ptr64: bool = False,
    structs: Mapping[str, Sequence[Member]] | None = None,
) -> Iterator[str]:
    """What ``dt [-rN] Type [fields] address`` prints.

    `depth` is N of `-rN` (0: top-level members only). `fields` selects top-level
    members, as ``dt Type a b address`` does; cdb then pads names to the longest selected
    one, not to 16 (selected fields are not expanded here). `header` is the first line
    cdb prints when the type was named without its module (``acclient!RenderLight``).
    `structs` replaces layouts.STRUCTS, for types that are not the client's. Raises
    ValueError on unreadable memory.
    """
    mem = as_memory(mem)
    structs = STRUCTS if structs is None else structs
    width, only = _resolve(struct_name, fields, structs)
    if only is not None:
        depth = 0
    if header is not None:
        yield header
    for level, owner, member, offset, _ in _walk(struct_name, depth, structs, only):
        name_width = width if level == 0 else 16
        head = f"{'   ' * (level + 1)}+0x{member.offset:03x} {member.name:<{name_width}} : "
        prefix = f"[{member.count}] " if member.count > 1 else ""
        if member.kind in SCALARS:
            dword = _read(mem, address + offset)
            yield head + prefix + _scalar(owner, member, dword, nan, ptr64)
        else:
            yield head + prefix + member.kind


def dt_paths(
    struct_name: str,
    depth: int = 0,
    *,
    fields: Sequence[str] | None = None,
    structs: Mapping[str, Sequence[Member]] | None = None,
) -> list[tuple[str, ...]]:
    """The member path of each line :func:`dt` prints (header excluded), in order;
    an array's nested members are under the array's name (its first element)."""
    structs = STRUCTS if structs is None else structs
    _, only = _resolve(struct_name, fields, structs)
    depth = 0 if only is not None else depth
    return [path for *_, path in _walk(struct_name, depth, structs, only)]


DT_ARRAY_RULE = "-" * 45


def dt_array(
    struct_name: str,
    mem: MemoryLike | tuple[bytes, int],
    address: int,
    count: int,
    depth: int = 0,
    *,
    element_size: int | None = None,
    nan: str = "old",
    ptr64: bool = False,
    structs: Mapping[str, Sequence[Member]] | None = None,
) -> Iterator[str]:
    """What ``dt -a<count> [-rN] Type address`` prints: per element ``[i] @ address``,
    a dashed rule, the element's members, a blank line."""
    mem = as_memory(mem)
    size = SIZES[struct_name] if element_size is None else element_size
    for i in range(count):
        element = address + i * size
        yield f"[{i}] @ {fmt_address(element, ptr64)}"
        yield DT_ARRAY_RULE
        yield from dt(struct_name, mem, element, depth, nan=nan, ptr64=ptr64, structs=structs)
        yield ""


def symbol_not_found(name: str) -> str:
    """What `dt` prints for a type or symbol it does not know."""
    return f"Symbol {name} not found."


# --------------------------------------------------------------------------- memory rows


def _rows(
    mem: Memory,
    address: int,
    count: int,
    unit: int,
    columns: int,
    addr64: bool,
) -> Iterator[tuple[str, list[int | None]]]:
    if columns < 1:
        raise ValueError("columns must be >= 1")
    for start in range(0, count, columns):
        row_address = address + start * unit
        units: list[int | None] = []
        for i in range(start, min(count, start + columns)):
            a = address + i * unit
            if unit == 4:
                units.append(mem.dword(a))
            else:
                lo, hi = mem.dword(a), mem.dword(a + 4)
                units.append(None if lo is None or hi is None else (hi << 32) | lo)
        yield fmt_address(row_address, addr64), units


def dd(
    mem: MemoryLike | tuple[bytes, int],
    address: int,
    count: int,
    *,
    columns: int = 4,
    addr64: bool = False,
) -> Iterator[str]:
    """``dd [/cN] address L<count>``: dwords, `columns` a row (`/cN`)."""
    for addr, units in _rows(as_memory(mem), address, count, 4, columns, addr64):
        yield addr + "  " + " ".join("????????" if u is None else f"{u:08x}" for u in units)


def dq(
    mem: MemoryLike | tuple[bytes, int],
    address: int,
    count: int,
    *,
    columns: int = 2,
    addr64: bool = False,
) -> Iterator[str]:
    """``dq address L<count>``: qwords as ``hi`lo`` (little-endian: the dword at
    address+4 first), 2 a row."""
    def q(u: int | None) -> str:
        return "????????`????????" if u is None else f"{u >> 32:08x}`{u & 0xFFFFFFFF:08x}"

    for addr, units in _rows(as_memory(mem), address, count, 8, columns, addr64):
        yield addr + "  " + " ".join(q(u) for u in units)


def df(
    mem: MemoryLike | tuple[bytes, int],
    address: int,
    count: int,
    *,
    columns: int = 4,
    addr64: bool = False,
    nan: str = "old",
) -> Iterator[str]:
    """``df address L<count>``: floats %g, right-aligned in 16 columns, 4 a row."""
    for addr, units in _rows(as_memory(mem), address, count, 4, columns, addr64):
        cells = ("????????" if u is None else fmt_float(u, nan) for u in units)
        yield addr + "  " + " ".join(f"{c:>16}" for c in cells)


# --------------------------------------------------------------------------- records

RECORD_TAG = "ACL1"


def _field(value: int | str | None) -> str:
    if value is None:
        return "????????"
    if isinstance(value, str):
        return value
    return f"{value & 0xFFFFFFFF:08x}"


def record(kind: str, *fields: int | str | None) -> str:
    """One `.printf` record of aclight/data/scripts/RECORDS.md: ints as %08x, None as
    ``????????``, strings as they are."""
    return " ".join([RECORD_TAG, kind, *(_field(f) for f in fields)])


def record_begin(site: str) -> str:
    return record("begin", site)


def record_end(site: str) -> str:
    return record("end", site)


def records_mem(
    mem: MemoryLike | tuple[bytes, int],
    address: int,
    count: int,
    per_record: int = 64,
) -> Iterator[str]:
    """``ACL1 mem ADDR D0 D1 ...`` records covering `count` dwords from `address`."""
    if not 1 <= per_record <= 64:
        raise ValueError("a mem record holds 1 to 64 dwords")
    mem = as_memory(mem)
    for start in range(0, count, per_record):
        first = address + start * 4
        n = min(per_record, count - start)
        yield record("mem", first, *(mem.dword(first + 4 * i) for i in range(n)))


def record_cell(
    cell: int, nvert: int, ntri: int, quat: Sequence[float], origin: Sequence[float]
) -> str:
    floats = [f32_dword(v) for v in (*quat, *origin)]
    return record("cell", cell, nvert, ntri, *floats)


def record_vtx(
    cell: int, index: int, pos: Sequence[float], normal: Sequence[float], diffuse: int
) -> str:
    return record("vtx", cell, index, *(f32_dword(v) for v in (*pos, *normal)), diffuse)


def record_tri(cell: int, index: int, a: int, b: int, c: int) -> str:
    return record("tri", cell, index, a, b, c)


def record_hwslot(slot: int, address: int) -> str:
    return record("hwslot", slot, address)


# --------------------------------------------------------------------------- prompts

PROMPT_FORMS = ("user", "x86", "kd", "remote")
REMOTE_CLIENT = "HOST\\user (tcp 10.0.0.5:50000)"


def prompt(
    command: str = "",
    form: str = "user",
    *,
    process: int = 0,
    thread: int = 0,
    processor: int = 0,
    client: str = REMOTE_CLIENT,
) -> str:
    """A command echoed after its prompt: ``0:000> cmd``, ``1:001:x86> cmd``,
    ``0: kd> cmd``, ``[HOST\\user (tcp ...)] 0:000> cmd``. An empty command (ENTER,
    which repeats the last one) leaves the prompt with its trailing space."""
    if form == "user":
        return f"{process}:{thread:03d}> {command}"
    if form == "x86":
        return f"{process}:{thread:03d}:x86> {command}"
    if form == "kd":
        return f"{processor}: kd> {command}"
    if form == "remote":
        return f"[{client}] {process}:{thread:03d}> {command}"
    raise ValueError(f"prompt form {form!r}: one of {PROMPT_FORMS}")


# --------------------------------------------------------------------------- noise


def banner(
    version: str = "10.0.22621.2428",
    arch: str = "X86",
    *,
    attach: bool = True,
    symbol_path: str = "srv*",
) -> list[str]:
    lines = [
        f"Microsoft (R) Windows Debugger Version {version} {arch}",
        "Copyright (c) Microsoft Corporation. All rights reserved.",
        "",
    ]
    if attach:
        lines.append("*** wait with pending attach")
    lines += [f"Symbol search path is: {symbol_path}", "Executable search path is: "]
    return lines


def modload(start: int, end: int, path: str, addr64: bool = False) -> str:
    return f"ModLoad: {fmt_address(start, addr64)} {fmt_address(end, addr64)}   {path}"


def break_exception(pid: int, tid: int, chance: str = "first chance") -> str:
    return f"({pid:x}.{tid:x}): Break instruction exception - code 80000003 ({chance})"


def breakpoint_hit(number: int = 0) -> str:
    return f"Breakpoint {number} hit"


_REGS = {
    "eax": 0, "ebx": 0, "ecx": 0, "edx": 0, "esi": 0, "edi": 0,
    "eip": 0, "esp": 0, "ebp": 0, "efl": 0x246,
}


def registers(flags: str = "nv up ei pl zr na pe nc", **regs: int) -> list[str]:
    """The x86 register dump cdb prints at a break (three lines)."""
    r = {**_REGS, **regs}
    return [
        " ".join(f"{n}={r[n]:08x}" for n in ("eax", "ebx", "ecx", "edx", "esi", "edi")),
        f"eip={r['eip']:08x} esp={r['esp']:08x} ebp={r['ebp']:08x} iopl=0         {flags}",
        "cs=0023  ss=002b  ds=002b  es=002b  fs=0053  gs=002b"
        f"             efl={r['efl']:08x}",
    ]


def symbol_line(name: str) -> str:
    """``acclient!DrawEnvCell:`` (or ``module+0x1f170:``) before a disassembly line."""
    return f"{name}:"


def disasm(
    address: int, code: bytes, mnemonic: str, operands: str = "", addr64: bool = False
) -> str:
    """``0059f170 55              push    ebp``."""
    text = f"{fmt_address(address, addr64)} {code.hex():<15} {mnemonic:<7} {operands}"
    return text.rstrip()


def checksum_warning(path: str) -> str:
    return f"*** WARNING: Unable to verify checksum for {path}"


def symbol_error(path: str) -> str:
    return (
        "*** ERROR: Symbol file could not be found.  "
        f"Defaulted to export symbols for {path} - "
    )


def log_opened(path: str) -> str:
    return f"Opened log file '{path}'"


def log_closed(path: str) -> str:
    return f"Closing open log file {path}"


def quit_line() -> str:
    return "quit:"


def join(lines: Iterable[str], newline: str = "\r\n", final: bool = True) -> str:
    """Lines as cdb writes them: CRLF after each (`final=False`: none after the last)."""
    text = newline.join(lines)
    return text + newline if final else text

