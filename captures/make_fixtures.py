"""Write the parser's fixture captures into captures/fixtures/, and their README.

Run: ``.venv/bin/python captures/make_fixtures.py``. Deterministic: the same files every
run. Each fixture is a cdb session as cdb prints it (aclight.cdbwrite), built from one
small world-lights memory image laid out by aclight.layouts: ambient 0.2 grey, three static
torches and two dynamic lights (the viewer light and a portal). Good fixtures carry one
text form each; bad ones carry one defect each, and the README says which diagnostic the
parser must give for it (line number and light).
"""

from __future__ import annotations

import math
import random
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from aclight import cdbwrite as w  # noqa: E402
from aclight.layouts import (  # noqa: E402
    DYNAMIC_BASE,
    FUNCTIONS,
    RENDER_LIGHT_SIZE,
    STATIC_BASE,
    STRUCTS,
    WORLD_LIGHTS_ADDRESS,
    WORLD_LIGHTS_SIZE,
    Member,
    leaves,
    scalar_at,
    slot_address,
)

OUT = Path(__file__).resolve().parent / "fixtures"
WORLD = WORLD_LIGHTS_ADDRESS
SLOT_DWORDS = RENDER_LIGHT_SIZE // 4  # 0x37
CLIENT = "C:\\Turbine\\Asheron's Call\\acclient.exe"
NEW_CDB = ("10.0.22621.2428", "new")  # UCRT: nan, -nan(ind), inf
OLD_CDB = ("6.12.0002.633", "old")  # msvcrt: 1.#QNAN, -1.#IND, 1.#INF

# --------------------------------------------------------------------------- the scene

ORANGE = (1.0, 0.588, 0.314)
CREAM = (0.980, 0.843, 0.612)
WHITE = (1.0, 1.0, 1.0)
MAGENTA = (0.784, 0.0, 0.784)
IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
GARBAGE = 0xCDCDCDCD  # a point light's cone_angle is often left-over memory


@dataclass(frozen=True)
class Light:
    cell: int
    pos: tuple[float, float, float]
    color: tuple[float, float, float]
    intensity: float
    falloff: float
    hardware: bool = False  # configured as a D3D light (dynamic lights are)
    index: int = -1  # d3dLightIndex
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    l2g: tuple[float, ...] = IDENTITY
    cone: int = 0  # cone_angle, as its dword


R = math.sqrt(0.5)
TORCHES = (
    Light(0xA9B40105, (108.5, 131.25, 96.2), ORANGE, 100.0, 4.0, cone=GARBAGE),
    Light(0xA9B40106, (114.75, 128.0, 96.2), CREAM, 100.0, 4.0),
    Light(0xA9B40107, (111.0, 138.4, 97.0), ORANGE, 100.0, 4.0),
)
PORTAL = Light(
    0xA9B40106, (116.0, 126.5, 95.0), MAGENTA, 100.0, 6.0, True, 1,
    quat=(R, 0.0, 0.0, R), l2g=(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0),
    cone=w.f32_dword(math.pi / 4),
)


def viewer_at(frame: int) -> tuple[float, float, float]:
    """The player, walking a little between breakpoint hits."""
    return (110.0 + 1.5 * frame, 133.0 - 0.75 * frame, 94.5)


def viewer_light(frame: int) -> Light:
    x, y, z = viewer_at(frame)
    return Light(0xA9B40105, (x, y, z + 1.5), WHITE, 2.25, 10.0, True, 0)


@dataclass
class Scene:
    statics: list[Light]
    dynamics: list[Light]
    viewer: tuple[float, float, float]
    stale: list[Light] = field(default_factory=list)  # dynamic slots past the count


def scene(frame: int = 0) -> Scene:
    return Scene(list(TORCHES), [viewer_light(frame), PORTAL], viewer_at(frame))


# --------------------------------------------------------------------------- memory image


def f32(x: float) -> float:
    return w.dword_f32(w.f32_dword(x))


def _encode(kind: str, value: float | int) -> int:
    if kind == "f32":
        return w.f32_dword(value)
    return int(value) & 0xFFFFFFFF


def put(mem: dict[int, int], base: int, struct: str, path: tuple[str, ...], value) -> int:
    """Write a scalar by its dt path (layouts.leaves); returns its address."""
    offset, kind = leaves(struct)[path]
    mem[base + offset] = _encode(kind, value)
    return base + offset


RL_OFFSETS = {path: off for off, (path, _) in scalar_at("RenderLight").items()}


def member_offset(struct: str, name: str) -> int:
    return next(m.offset for m in STRUCTS[struct] if m.name == name)


def write_light(mem: dict[int, int], base: int, light: Light, viewer) -> None:
    def p(path: str, value) -> None:
        put(mem, base, "RenderLight", tuple(path.split(".")), value)

    if light.hardware:
        p("light.Type", 1)  # D3DLIGHT_POINT
        for ch, v in zip("rgb", light.color):  # colour * intensity, in float32
            p(f"light.Diffuse.{ch}", f32(v) * f32(light.intensity))
        p("light.Diffuse.a", 1.0)
        x, y, z = light.pos
        for ch, v in zip("xyz", (x, z, y)):  # D3D swaps Y and Z
            p(f"light.Position.{ch}", v)
        p("light.Range", f32(1.5) * f32(light.falloff))
        p("light.Attenuation1", 1.0)
    p("d3dLightIndex", light.index)
    p("cellID", light.cell)
    p("info.type", 0)  # point
    for ch, v in zip(("qw", "qx", "qy", "qz"), light.quat):
        p(f"info.offset.{ch}", v)
    for k, v in enumerate(light.l2g):
        mem[base + RL_OFFSETS[("info", "offset", f"m_fl2gv[{k}]")]] = w.f32_dword(v)
    rel = [f32(a) - f32(b) for a, b in zip(light.pos, viewer)]
    for ch, v, r in zip("xyz", light.pos, rel):
        p(f"info.offset.m_fOrigin.{ch}", v)
        p(f"info.viewerspace_location.{ch}", r)
    for ch, v in zip("rgb", light.color):
        p(f"info.color.{ch}", v)
    p("info.intensity", light.intensity)
    p("info.falloff", light.falloff)
    mem[base + leaves("RenderLight")[("info", "cone_angle")][0]] = light.cone
    p("distancesq", sum(r * r for r in rel))


def world_image(sc: Scene) -> dict[int, int]:
    """The whole of `Render::world_lights`, every dword readable."""
    mem = {WORLD + 4 * i: 0 for i in range(WORLD_LIGHTS_SIZE // 4)}
    for ch in "rgb":
        put(mem, WORLD, "LightParms", ("ambient_color", ch), 0.2)
    for ch, v in zip("rgb", (1.0, 0.9, 0.75)):
        put(mem, WORLD, "LightParms", ("sunlight_color", ch), v)
    for ch, v in zip("xyz", (0.25, 0.3, -0.92)):
        put(mem, WORLD, "LightParms", ("sunlight", ch), v)
    put(mem, WORLD, "LightParms", ("m_bSunlightValid",), 0)  # an interior: no sun
    put(mem, WORLD, "LightParms", ("num_static_lights",), len(sc.statics))
    put(mem, WORLD, "LightParms", ("num_dynamic_lights",), len(sc.dynamics))
    for name, lights in (("static", sc.statics), ("dynamic", sc.dynamics + sc.stale)):
        for i, light in enumerate(lights):
            write_light(mem, slot_address(name, i), light, sc.viewer)
    for name, lights, array in (
        ("static", sc.statics, "sorted_static_lights"),
        ("dynamic", sc.dynamics, "sorted_dynamic_lights"),
    ):
        order = sorted(range(len(lights)), key=lambda i: dist2(lights[i], sc.viewer))
        base = WORLD + member_offset("LightParms", array)
        for k, i in enumerate(order):
            mem[base + 4 * k] = slot_address(name, i)
    return mem


def dist2(light: Light, viewer) -> float:
    return sum((f32(a) - f32(b)) ** 2 for a, b in zip(light.pos, viewer))


def field_address(list_name: str, slot: int, path: str) -> int:
    return slot_address(list_name, slot) + leaves("RenderLight")[tuple(path.split("."))][0]


def dt_line(command_line: int, path: str, depth: int = 3, struct: str = "RenderLight") -> int:
    """The line number of `path` in the dt output that follows the command at
    `command_line` (no noise in between)."""
    return command_line + 1 + w.dt_paths(struct, depth).index(tuple(path.split(".")))


# --------------------------------------------------------------------------- a session


@dataclass
class Session:
    """The lines of one capture, and what its README line says."""

    form: str = "user"
    nan: str = "new"
    addr64: bool = False
    thread: int = 0
    process: int = 0
    lines: list[str | bytes] = field(default_factory=list)
    diagnostics: list[str] = field(default_factory=list)

    @property
    def next_line(self) -> int:
        return len(self.lines) + 1

    def add(self, *lines: str | bytes) -> int:
        first = self.next_line
        self.lines.extend(lines)
        return first

    def extend(self, lines: Iterable[str]) -> int:
        first = self.next_line
        self.lines.extend(lines)
        return first

    def cmd(self, command: str = "", form: str | None = None) -> int:
        return self.add(
            w.prompt(command, form or self.form, process=self.process, thread=self.thread)
        )

    def find(self, text: str, start: int) -> int:
        """The number of the first line from `start` on that contains `text`."""
        for n in range(start, len(self.lines) + 1):
            line = self.lines[n - 1]
            if isinstance(line, str) and text in line:
                return n
        raise LookupError(text)

    def diag(self, text: str) -> None:
        self.diagnostics.append(text)


def light_name(list_name: str, slot: int) -> str:
    return f"{list_name} slot {slot} (0x{slot_address(list_name, slot):08x})"


# ----- the usual parts of a session


def attach(s: Session, version: str = NEW_CDB[0], arch: str = "X86", pid=0x1A2C, tid=0x1F30):
    a64 = arch == "AMD64"
    s.add(*w.banner(version, arch))
    mods = [
        (0x00400000, 0x00C3E000, CLIENT),
        (0x77E00000, 0x77F9C000, "C:\\Windows\\SYSTEM32\\ntdll.dll"),
        (0x76A50000, 0x76B40000, "C:\\Windows\\System32\\KERNEL32.DLL"),
        (0x76C80000, 0x76EE4000, "C:\\Windows\\System32\\KERNELBASE.dll"),
        (0x73E90000, 0x74062000, "C:\\Windows\\SYSTEM32\\d3d9.dll"),
    ]
    if a64:  # 64-bit cdb sees the WOW64 side as it is, in SysWOW64
        mods = [(a, b, p.replace("SYSTEM32", "SysWOW64").replace("System32", "SysWOW64"))
                for a, b, p in mods]
        mods = [(0x7FFE5FE10000, 0x7FFE60008000, "C:\\Windows\\SYSTEM32\\ntdll.dll")] + [
            (0x7FFE5E310000, 0x7FFE5E369000, "C:\\Windows\\System32\\wow64.dll")
        ] + mods
    for start, end, path in mods:
        s.add(w.modload(start, end, path, a64))
    s.add(w.break_exception(pid, tid))
    if a64:
        s.add(w.symbol_line("ntdll!LdrpDoDebuggerBreak+0x30"))
        s.add(w.disasm(0x7FFE5FEE0950, b"\xcc", "int", "3", addr64=True))
        return
    s.add(*w.registers(eax=0x00347000, ecx=0x77E65D20, eip=0x77E34D40, esp=0x0653FB9C,
                       ebp=0x0653FBC8, efl=0x246))
    s.add(w.symbol_line("ntdll!DbgBreakPoint"))
    s.add(w.disasm(0x77E34D40, b"\xcc", "int", "3"))


def hit(s: Session, number: int = 0, esp: int = 0x0019F5C0) -> None:
    s.add(w.breakpoint_hit(number))
    eip = FUNCTIONS["DrawEnvCell"]
    s.add(*w.registers("nv up ei pl nz na po nc", eax=0x0D3E5A10, ebx=0x0A2B1C00,
                       ecx=0x0D3E5A10, esi=0x008672A0, edi=0x00000003, eip=eip,
                       esp=esp, ebp=esp + 0x28, efl=0x202))
    s.add(w.symbol_line("acclient!DrawEnvCell"))
    s.add(w.disasm(eip, b"\x55", "push", "ebp"))


def go_to_breakpoint(s: Session) -> None:
    s.cmd(f"bp {FUNCTIONS['DrawEnvCell']:08x}")
    s.cmd("g")
    s.add(w.symbol_error("C:\\Windows\\SYSTEM32\\d3d9.dll"))
    hit(s)


def finish(s: Session) -> None:
    s.cmd("q")
    s.add(w.quit_line())


def dt_world(s: Session, mem, depth: int = 1, symbol: bool = True) -> int:
    if symbol:
        first = s.cmd(f"dt acclient!Render::world_lights -r{depth}")
    else:
        first = s.cmd(f"dt -r{depth} acclient!LightParms {WORLD:08x}")
    s.extend(w.dt("LightParms", mem, WORLD, depth, nan=s.nan))
    return first


def dt_counts(s: Session, mem) -> int:
    fields = ["num_static_lights", "num_dynamic_lights"]
    first = s.cmd(f"dt acclient!LightParms {' '.join(fields)} {WORLD:08x}")
    s.extend(w.dt("LightParms", mem, WORLD, fields=fields, nan=s.nan))
    return first


def dt_slot(s: Session, mem, list_name: str, slot: int, depth: int = 3,
            style: int = 0, mutate: Callable[[list[str]], None] | None = None) -> int:
    """`dt` of one RenderLight; returns the command's line number."""
    address = slot_address(list_name, slot)
    command = (
        f"dt acclient!RenderLight {address:08x} -r{depth}",
        f"dt -r{depth} acclient!RenderLight 0x{address:08x}",
    )[style]
    first = s.cmd(command)
    lines = list(w.dt("RenderLight", mem, address, depth, nan=s.nan))
    if mutate is not None:
        mutate(lines)
    s.extend(lines)
    return first


def dt_slots(s: Session, mem, sc: Scene, depth: int = 3, style: int = 0) -> None:
    for name, lights in (("static", sc.statics), ("dynamic", sc.dynamics)):
        for i in range(len(lights)):
            dt_slot(s, mem, name, i, depth, style)


def memory_dump(s: Session, mem, sc: Scene, unit: str = "dd", columns: int | None = None):
    """The header of world_lights, the dynamic count and every live slot, as rows."""
    a = lambda x: w.fmt_address(x, s.addr64)  # noqa: E731
    col = f" /c{columns}" if columns else ""
    if unit == "dq":
        ranges = [(WORLD, 0x108 // 8), (WORLD + 0x35A8, 1)]
        slot_count = (RENDER_LIGHT_SIZE + 7) // 8
    else:
        ranges = [(WORLD, 0x108 // 4), (WORLD + 0x35A8, 1)]
        slot_count = SLOT_DWORDS
    for name, lights in (("static", sc.statics), ("dynamic", sc.dynamics)):
        ranges += [(slot_address(name, i), slot_count) for i in range(len(lights))]
    for address, count in ranges:
        s.cmd(f"{unit}{col} {a(address)} L{count:x}")
        kw = {"addr64": s.addr64}
        if columns:
            kw["columns"] = columns
        if unit == "dd":
            s.extend(w.dd(mem, address, count, **kw))
        elif unit == "dq":
            s.extend(w.dq(mem, address, count, **kw))
        else:
            s.extend(w.df(mem, address, count, nan=s.nan, **kw))


def standard(s: Session, version: str = NEW_CDB[0], arch: str = "X86") -> None:
    attach(s, version, arch)
    go_to_breakpoint(s)


# --------------------------------------------------------------------------- fixtures


@dataclass
class Fixture:
    name: str
    about: str
    session: Session
    encoding: str = "ascii"
    bom: bool = False
    cut: bool = False  # the file ends in the middle of its last line


FIXTURES: list[Callable[[], Fixture]] = []


def fixture(fn: Callable[[], Fixture]) -> Callable[[], Fixture]:
    FIXTURES.append(fn)
    return fn


@fixture
def dt_lightparms_r1() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    dt_world(s, mem, 1)
    dt_slots(s, mem, sc, 3)
    finish(s)
    return Fixture(
        "dt-lightparms-r1.log",
        "`dt acclient!Render::world_lights -r1` (counts, ambient, first elements only) then "
        "`dt acclient!RenderLight <addr> -r3` for each of 3 static and 2 dynamic slots; "
        "everything decodes, no diagnostics",
        s,
    )


@fixture
def dt_renderlight_r2() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    dt_counts(s, mem)
    first = s.next_line
    dt_slots(s, mem, sc, 2, style=1)
    commands = [n for n in range(first, s.next_line) if "> dt -r2" in str(s.lines[n - 1])]
    s.diag(
        "info.offset.m_fOrigin missing for all five lights, each at its dt command (lines "
        f"{', '.join(map(str, commands))}): `-r2` prints `m_fOrigin : AC1Legacy::Vector3` "
        "unexpanded, depth too shallow; the dynamic lights' light.Position (Y and Z "
        "swapped) is there"
    )
    finish(s)
    return Fixture(
        "dt-renderlight-r2.log",
        "counts by field-selected `dt acclient!LightParms num_static_lights "
        "num_dynamic_lights 008672a0` (names padded to the longest), slots by `dt -r2 "
        "acclient!RenderLight 0x<addr>`: one level too shallow for info.offset.m_fOrigin",
        s,
    )


@fixture
def dt_lightinfo() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    dt_counts(s, mem)
    for name, lights in (("static", sc.statics), ("dynamic", sc.dynamics)):
        for i in range(len(lights)):
            address = slot_address(name, i)
            s.cmd(f"dt LIGHTINFO {address + 0x70:08x} -r2")
            s.extend(w.dt("LIGHTINFO", mem, address + 0x70, 2, header="acclient!LIGHTINFO"))
            if name == "dynamic":
                s.cmd(f"dt -r1 acclient!_D3DLIGHT9 {address:08x}")
                s.extend(w.dt("_D3DLIGHT9", mem, address, 1))
    finish(s)
    s.diag(
        "cellID, d3dLightIndex and distancesq of every light are not in this form (they "
        "sit outside LIGHTINFO and _D3DLIGHT9): reported missing, the rest decodes"
    )
    return Fixture(
        "dt-lightinfo.log",
        "`dt LIGHTINFO <slot+0x70> -r2` per slot (type named without its module: cdb "
        "first prints `acclient!LIGHTINFO`), plus `dt -r1 acclient!_D3DLIGHT9 <slot>` for "
        "the dynamic ones; the address is only in the command line",
        s,
    )


@fixture
def dt_array_a() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    dt_counts(s, mem)
    s.cmd(f"dt -a3 -r3 acclient!RenderLight {STATIC_BASE:08x}")
    s.extend(w.dt_array("RenderLight", mem, STATIC_BASE, 3, 3))
    s.cmd(f"dt -a2 -r3 acclient!RenderLight {DYNAMIC_BASE:08x}")
    s.extend(w.dt_array("RenderLight", mem, DYNAMIC_BASE, 2, 3))
    finish(s)
    return Fixture(
        "dt-array-a.log",
        "`dt -aN -r3 acclient!RenderLight <base>`: `[i] @ <addr>`, a 45-dash rule, the "
        "element, a blank line; the element addresses name the slots",
        s,
    )


@fixture
def dd_rows() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    memory_dump(s, mem, sc, "dd")
    finish(s)
    return Fixture(
        "dd-rows.log",
        "`dd <addr> L<n>`: 4 dwords a row, exact; the header (L42 to num_static_lights), "
        "`dd 0086a848 L1` for num_dynamic_lights, each live slot L37",
        s,
    )


@fixture
def dd_columns_c8() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    memory_dump(s, mem, sc, "dd", columns=8)
    finish(s)
    return Fixture("dd-columns-c8.log", "as dd-rows.log with `dd /c8`: 8 dwords a row", s)


@fixture
def dq_rows() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    memory_dump(s, mem, sc, "dq")
    finish(s)
    return Fixture(
        "dq-rows.log",
        "`dq`: 2 qwords a row as hi`lo (the dword at addr+4 first); slots L1c read 4 "
        "bytes into the next slot, which the parser must ignore",
        s,
    )


@fixture
def df_rows() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    memory_dump(s, mem, sc, "df")
    row = s.find(f"{STATIC_BASE + 0x60:08x}  ", 1)  # the row holding +0x068
    s.diag(
        f"info: floats are lossy (6 digits); int fields come out as floats: "
        f"num_static_lights 3 as `4.2039e-045`, d3dLightIndex -1 as `-nan` (line {row}, "
        "static slot 0 +0x068): not a NaN light field; cellID cannot be recovered exactly"
    )
    finish(s)
    return Fixture(
        "df-rows.log",
        "`df`: 4 floats a row right-aligned in 16 columns, %g 6 digits (lossy); ints "
        "shown as floats",
        s,
    )


def _world_records(mem, sc: Scene) -> list[str]:
    """What aclight/data/scripts/world_lights.cdb prints at one DrawEnvCell hit."""
    ns, nd = len(sc.statics), len(sc.dynamics)
    out = [w.record_begin("DrawEnvCell"), *w.records_mem(mem, WORLD, 10)]
    out += [*w.records_mem(mem, WORLD + 0x104, 1), *w.records_mem(mem, WORLD + 0x35A8, 1)]
    for name, n in (("static", ns), ("dynamic", nd)):
        for i in range(n):
            out += w.records_mem(mem, slot_address(name, i), SLOT_DWORDS, per_record=SLOT_DWORDS)
    for array, n in (("sorted_static_lights", ns), ("sorted_dynamic_lights", nd)):
        if n:
            out += w.records_mem(mem, WORLD + member_offset("LightParms", array), n)
    return out + [w.record_end("DrawEnvCell")]


def _cell_records() -> list[str]:
    """What bake_vertices.cdb prints for one small cell."""
    cell = 0xA9B40105
    verts = [
        ((-2.0, -2.0, 0.0), 0xFF8A6A4F),
        ((2.0, -2.0, 0.0), 0xFF9C7858),
        ((2.0, 2.0, 0.0), 0xFF7F6349),
        ((-2.0, 2.0, 0.0), 0xFF6E5840),
    ]
    out = [w.record_begin("SetStaticLightingVertexColors")]
    out.append(w.record_cell(cell, len(verts), 2, (1.0, 0.0, 0.0, 0.0), (110.0, 130.0, 94.0)))
    for i, (pos, diffuse) in enumerate(verts):
        out.append(w.record_vtx(cell, i, pos, (0.0, 0.0, 1.0), diffuse))
    out.append(w.record_tri(cell, 0, 0, 1, 2))
    out.append(w.record_tri(cell, 1, 0, 2, 3))
    out.append(w.record_end("SetStaticLightingVertexColors"))
    return out


@fixture
def printf_records() -> Fixture:
    s = Session()
    log = "C:\\aclight\\capture.log"
    s.add(w.log_opened(log))  # the log starts after its `.logopen` command
    s.cmd("$$><C:\\aclight\\world_lights.cdb")
    s.add("aclight world_lights.cdb armed: bp74 at 0059f170 DrawEnvCell, 2 dumps left")
    s.cmd("$$><C:\\aclight\\envcell_lighting.cdb")
    s.add("aclight envcell_lighting.cdb armed: bp72 at 0054c170 minimize_envcell_lighting, "
          "slot table 00870f40, 2 dumps left")
    s.cmd("$$><C:\\aclight\\bake_vertices.cdb")
    s.add("aclight bake_vertices.cdb armed: bp73 at 0059cfe0 SetStaticLightingVertexColors, "
          "cell a9b40105, vertices 0d3e6000 x 4, triangles 0d3e7000 x 2, 1 dumps left")
    s.cmd("g")
    for frame in range(2):
        sc = scene(frame)
        s.extend(_world_records(world_image(sc), sc))
        s.add(w.record_begin("minimize_envcell_lighting"))
        s.add(w.record_hwslot(0, slot_address("dynamic", 0)))
        s.add(w.record_hwslot(1, slot_address("dynamic", 1)))
        s.add(w.record_end("minimize_envcell_lighting"))
        if frame == 0:
            s.extend(_cell_records())
    s.add(w.break_exception(0x1A2C, 0x2210))
    s.add(*w.registers(eip=0x77E34D40, esp=0x0A7FF9CC, ebp=0x0A7FF9F8))
    s.add(w.symbol_line("ntdll!DbgBreakPoint"))
    s.add(w.disasm(0x77E34D40, b"\xcc", "int", "3"))
    s.cmd(".logclose")
    s.add(w.log_closed(log))
    return Fixture(
        "printf-records.log",
        "the project's own `.printf` records (aclight/data/scripts/RECORDS.md) as the scripts "
        "print them: two DrawEnvCell frames from world_lights.cdb (header 10 dwords, the "
        "two counts, 55 dwords a live slot, the sorted pointers), a minimize_envcell_lighting "
        "frame with hwslot records after each, one bake frame with cell/vtx/tri from "
        "bake_vertices.cdb; exact floats; the viewer light moves between the frames",
        s,
    )


def _prompts(form: str, about: str, name: str, arch: str = "X86") -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session(form=form, process=1 if form == "x86" else 0, thread=1 if form == "x86" else 0)
    if form == "kd":
        s.add(*w.banner(NEW_CDB[0], "AMD64", attach=False))
        s.add("Kernel Debugger connection established.")
        s.cmd(".process /r /p ffffa50c3e2d7080")
        s.add("Implicit process is now ffffa50c`3e2d7080")
    else:
        attach(s, NEW_CDB[0], arch)
        # the server's own commands; 64-bit cdb is in native mode at its attach break
        server = "user" if form in ("remote", "x86") else form
        s.cmd(f"bp {FUNCTIONS['DrawEnvCell']:08x}", form=server)
        s.cmd("g", form=server)
        hit(s)
    dt_world(s, mem, 1)
    dt_slots(s, mem, sc, 3)
    if form == "remote":
        s.cmd("g", form="user")
    return Fixture(name, about, s)


@fixture
def prompts_x86() -> Fixture:
    return _prompts(
        "x86",
        "64-bit cdb (AMD64 banner, 64-bit ModLoad addresses) on the 32-bit client: the dumps "
        "are echoed after `1:001:x86> `",
        "prompts-x86.log",
        arch="AMD64",
    )


@fixture
def prompts_kd() -> Fixture:
    return _prompts("kd", "kernel debugger prompt `0: kd> ` before each command",
                    "prompts-kd.log")


@fixture
def prompts_remote() -> Fixture:
    return _prompts(
        "remote",
        "a remote session: the dumps were asked for by a client, so their echoes carry "
        "`[HOST\\user (tcp 10.0.0.5:50000)] 0:000> `; the server's own commands do not",
        "prompts-remote.log",
    )


@fixture
def cdb64_backtick() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session(addr64=True)
    attach(s, NEW_CDB[0], "AMD64")
    for unit in ("dd", "dq", "df"):
        memory_dump(s, mem, sc, unit)
    finish(s)
    return Fixture(
        "cdb64-backtick.log",
        "64-bit cdb at its attach break: `dd`/`dq`/`df` of the 32-bit client with "
        "addresses as 00000000`008672a0 (commands too)",
        s,
    )


@fixture
def repeat_enter() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    dt_world(s, mem, 1)
    s.cmd("")  # ENTER repeats the last command
    s.extend(w.dt("LightParms", mem, WORLD, 1, nan=s.nan))
    for name, lights in (("static", sc.statics), ("dynamic", sc.dynamics)):
        for i in range(len(lights)):
            dt_slot(s, mem, name, i)
            if (name, i) == ("static", 1):
                s.cmd("")
                s.extend(w.dt("RenderLight", mem, slot_address(name, i), 3, nan=s.nan))
    finish(s)
    return Fixture(
        "repeat-enter.log",
        "an empty command (`0:000> `, ENTER) repeats the last dt: the world dump and "
        "static slot 1 each appear twice in a row; one dump each, 3 static + 2 dynamic",
        s,
    )


@fixture
def multi_break() -> Fixture:
    s = Session()
    attach(s)
    s.cmd(f"bp {FUNCTIONS['DrawEnvCell']:08x}")
    for frame in range(3):
        sc = scene(frame)
        if frame == 2:  # the portal dropped out of range: its slot keeps stale data
            sc.stale = [sc.dynamics.pop()]
        mem = world_image(sc)
        s.cmd("g")
        if frame == 0:
            s.add(w.symbol_error("C:\\Windows\\SYSTEM32\\d3d9.dll"))
        hit(s, esp=0x0019F5C0 - 0x10 * frame)
        dt_world(s, mem, 1)
        dt_slots(s, mem, sc, 3)
    finish(s)
    return Fixture(
        "multi-break.log",
        "three hits of breakpoint 0, one frame each: the viewer light moves and distances "
        "change; in the third, num_dynamic_lights is 1 and dynamic slot 1 (not dumped) "
        "still holds the portal",
        s,
    )


DLLS = ("dinput8", "nvd3dum", "uxtheme", "dsound", "MMDevAPI", "winmm", "AudioSes",
        "dwmapi", "wintrust", "imm32", "msctf", "hid", "setupapi", "cfgmgr32")


def noise(k: int) -> list[str]:
    """The k-th symbol-load message: what cdb can print in the middle of any command's
    output, when the command makes it load symbols."""
    dll = f"C:\\Windows\\SYSTEM32\\{DLLS[k % len(DLLS)]}.dll"
    base = 0x6F000000 + 0x40000 * k
    return [
        [w.modload(base, base + 0x32000, dll)],
        [w.checksum_warning(dll)],
        [w.symbol_error(dll)],
    ][k % 3]


def _noisy(lines: Iterable[str], every: int, counter: list[int]) -> list[str]:
    out: list[str] = []
    for i, line in enumerate(lines):
        out.append(line)
        if i % every == every - 1:
            out.extend(noise(counter[0]))
            counter[0] += 1
    return out


@fixture
def noise_everywhere() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    attach(s)
    k = [0]

    def more() -> list[str]:
        k[0] += 1
        return noise(k[0] - 1)

    s.cmd(f"bp {FUNCTIONS['DrawEnvCell']:08x}")
    s.cmd(f"bp {FUNCTIONS['calc_point_light']:08x}")
    s.cmd("g")
    s.add(*more(), "(1a2c.1f30): C++ EH exception - code e06d7363 (first chance)", *more())
    s.add(w.breakpoint_hit(1))
    s.add(*w.registers("nv up ei pl nz na pe nc", eax=0x008673A8, ecx=0x0019F4E0,
                       eip=FUNCTIONS["calc_point_light"], esp=0x0019F4C4, ebp=0x0019F5B8))
    s.add(w.symbol_line("acclient!calc_point_light"))
    s.add(w.disasm(FUNCTIONS["calc_point_light"], b"\x83\xec\x10", "sub", "esp,10h"))
    s.cmd("bd 1")
    s.cmd("g")
    s.add(*more())
    hit(s)
    s.cmd("dt acclient!Render::world_lights -r1")
    s.add(*more(), *more())  # between the command and its output
    s.extend(_noisy(w.dt("LightParms", mem, WORLD, 1), 7, k))
    for name, lights in (("static", sc.statics), ("dynamic", sc.dynamics)):
        for i in range(len(lights)):
            address = slot_address(name, i)
            s.cmd(f"dt acclient!RenderLight {address:08x} -r3")
            s.add(*more())
            s.extend(_noisy(w.dt("RenderLight", mem, address, 3), 11 + i, k))
            s.cmd(f"dd {address:08x} L37")
            s.add(w.checksum_warning(CLIENT))
            s.extend(_noisy(w.dd(mem, address, SLOT_DWORDS), 5, k))
    finish(s)
    return Fixture(
        "noise-everywhere.log",
        "before the dumps a C++ exception, breakpoint 1 (calc_point_light) hit with its "
        "registers and disassembly, then breakpoint 0; symbol-load messages (ModLoad, "
        "WARNING, ERROR) between each command and its output and every few fields and "
        "rows inside the dumps (where cdb prints them when a command loads symbols); one "
        "frame with dumps, decoding as dt-lightparms-r1.log; the hit of breakpoint 1 has "
        "no dumps",
        s,
    )


def _logged(path: str, body: Callable[[Session], None]) -> Session:
    s = Session()
    s.add(w.log_opened(path))
    body(s)
    s.cmd(".logclose")
    s.add(w.log_closed(path))
    return s


@fixture
def utf16() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    path = "C:\\Users\\acl\\captures\\utf16.log"

    def body(s: Session) -> None:
        dt_world(s, mem, 1)
        dt_slots(s, mem, sc, 3)

    return Fixture(
        "utf16.log",
        "a `.logopen /u` log: UTF-16LE with a BOM, CRLF, starting at `Opened log file` "
        "(no banner) and ending at `Closing open log file`",
        _logged(path, body),
        encoding="utf-16-le",
        bom=True,
    )


@fixture
def crlf_ansi() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    path = "C:\\Users\\Ren\u00e9e\\Asheron\u2019s Call\\crlf-ansi.log"

    def body(s: Session) -> None:
        s.add(w.checksum_warning("C:\\Users\\Ren\u00e9e\\Asheron\u2019s Call\\acclient.exe"))
        dt_world(s, mem, 1)
        memory_dump(s, mem, sc, "dd")

    return Fixture(
        "crlf-ansi.log",
        "a `.logopen` log in cp1252 with CRLF: the path has non-ASCII bytes (0xe9, 0x92) "
        "that are not UTF-8",
        _logged(path, body),
        encoding="cp1252",
    )


@fixture
def cut_off() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    dt_world(s, mem, 1)
    for name, lights in (("static", sc.statics), ("dynamic", sc.dynamics)):
        for i in range(len(lights)):
            dt_slot(s, mem, name, i)
    command = s.find(f"RenderLight {slot_address('dynamic', 1):08x}", 1)
    keep = dt_line(command, "info.offset")
    del s.lines[keep:]  # stop in the middle of `+0x004 offset : Frame`
    s.lines[-1] = s.lines[-1][:-3]
    s.diag(
        f"warning: the file ends mid-line (line {len(s.lines)}): {light_name('dynamic', 1)} "
        "is incomplete (no info.offset.m_fOrigin, color, intensity, falloff, distancesq); "
        "the lights before it decode"
    )
    return Fixture(
        "cut-off.log",
        "a live log read while cdb was still writing: it ends in the middle of a line, "
        "with no line end, in the dump of the last dynamic slot",
        s,
        cut=True,
    )


@fixture
def mixed_forms() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    dt_world(s, mem, 1, symbol=False)
    memory_dump(s, mem, sc, "dd")
    dt_slot(s, mem, "static", 0)
    dt_slot(s, mem, "dynamic", 0, style=1)
    s.cmd(f"df {slot_address('dynamic', 1):08x} L37")
    s.extend(w.df(mem, slot_address("dynamic", 1), SLOT_DWORDS))
    finish(s)
    return Fixture(
        "mixed-forms.log",
        "the same memory as dt and dd (and a df): `dt -r1 acclient!LightParms 008672a0`, "
        "dd of every slot, dt -r3 of static 0 and dynamic 0, df of dynamic 1; the forms "
        "agree, so no conflict diagnostics",
        s,
    )


# ----- bad input


NAN_CASES = [  # (list, slot, path, dword)
    ("static", 0, "info.intensity", 0x7FC00000),  # 1.#QNAN / nan
    ("static", 1, "info.falloff", 0xFFC00000),  # -1.#IND / -nan(ind)
    ("static", 2, "info.color.g", 0x7F800000),  # 1.#INF / inf
    ("dynamic", 0, "info.viewerspace_location.x", 0xFF800000),  # -1.#INF / -inf
]


def _bad_nan(style: str) -> Fixture:
    sc = scene()
    mem = world_image(sc)
    for list_name, slot, path, dword in NAN_CASES:
        mem[field_address(list_name, slot, path)] = dword
    version = OLD_CDB[0] if style == "old" else NEW_CDB[0]
    s = Session(nan=style)
    standard(s, version)
    dt_world(s, mem, 1)
    dt_slots(s, mem, sc, 3)
    color = field_address("static", 0, "info.color.r")  # color r g b, then intensity
    s.cmd(f"df {color:08x} L4")
    row = s.extend(w.df(mem, color, 4, nan=style))
    finish(s)
    for list_name, slot, path, dword in NAN_CASES:
        command = s.find(f"RenderLight {slot_address(list_name, slot):08x}", 1)
        s.diag(
            f"error: line {dt_line(command, path)}: {light_name(list_name, slot)} {path} "
            f"is `{w.fmt_float(dword, style)}`"
        )
    s.diag(f"error: line {row}: the same static slot 0 info.intensity in a df row")
    spelling = ", ".join(w.fmt_float(d, style) for *_, d in NAN_CASES)
    return Fixture(
        f"bad-nan-{style}.log",
        f"NaN and infinity as the {'old MSVC' if style == 'old' else 'new UCRT'} runtime "
        f"spells them ({spelling}), one in each of four lights, in dt fields and a df row; "
        f"cdb {version}",
        s,
    )


@fixture
def bad_nan_old() -> Fixture:
    return _bad_nan("old")


@fixture
def bad_nan_new() -> Fixture:
    return _bad_nan("new")


@fixture
def bad_unreadable() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    base = slot_address("static", 1)
    for off in range(0x70, 0x84, 4):  # info.type .. info.offset.qz
        del mem[base + off]
    s = Session()
    standard(s)
    memory_dump(s, mem, sc, "dd")
    finish(s)
    first = s.find("????????", 1)
    s.diag(
        f"error: lines {first}-{first + 1}: {light_name('static', 1)} is unreadable at "
        f"+0x070..+0x080 (info.type, info.offset.qw..qz): missing, not zero"
    )
    return Fixture(
        "bad-unreadable.log",
        "`????????` for five dwords in the middle of one light's dd rows",
        s,
    )


@fixture
def bad_missing_slot() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    dt_world(s, mem, 1)
    for name, count in (("static", 2), ("dynamic", 2)):
        for i in range(count):
            dt_slot(s, mem, name, i)
    finish(s)
    line = s.find("num_static_lights", 1)
    s.diag(
        f"error: line {line} says num_static_lights 3, but {light_name('static', 2)} "
        "is never dumped"
    )
    return Fixture(
        "bad-missing-slot.log",
        "num_static_lights is 3 and only static slots 0 and 1 are dumped",
        s,
    )


@fixture
def bad_missing_field() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    dt_world(s, mem, 1)
    def drop(lines: list[str]) -> None:
        lines.remove(next(line for line in lines if "+0x05c intensity" in line))

    command = 0
    for name, lights in (("static", sc.statics), ("dynamic", sc.dynamics)):
        for i in range(len(lights)):
            target = (name, i) == ("static", 1)
            first = dt_slot(s, mem, name, i, mutate=drop if target else None)
            command = first if target else command
    finish(s)
    after = s.find("+0x060 falloff", command)
    s.diag(
        f"error: {light_name('static', 1)} (dt at line {command}) has no info.intensity: "
        f"it would sit between lines {after - 1} and {after}"
    )
    return Fixture(
        "bad-missing-field.log",
        "one dt of a RenderLight lacks its `+0x05c intensity` line",
        s,
    )


@fixture
def bad_not_a_number() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    dt_world(s, mem, 1)
    bad_dt = "4.0e+"

    def garble(lines: list[str]) -> None:
        i = next(k for k, l in enumerate(lines) if "+0x060 falloff" in l)
        lines[i] = lines[i].rsplit(" : ", 1)[0] + " : " + bad_dt

    for name, lights in (("static", sc.statics), ("dynamic", sc.dynamics)):
        for i in range(len(lights)):
            dt_slot(s, mem, name, i, mutate=garble if (name, i) == ("static", 0) else None)
    address = slot_address("static", 1)
    s.cmd(f"dd {address:08x} L37")
    first = s.extend(w.dd(mem, address, SLOT_DWORDS))
    row = first + 0x70 // 16  # the row holding +0x070 info.type .. +0x07c
    target = field_address("static", 1, "info.offset.qw")  # +0x074, 1.0 is 3f800000
    s.lines[row - 1] = s.lines[row - 1].replace("3f800000", "3f8O0000", 1)
    finish(s)
    dt_line = s.find(" : " + bad_dt, 1)
    s.diag(f"error: line {dt_line}: {light_name('static', 0)} info.falloff is `{bad_dt}`")
    s.diag(
        f"error: line {row}: dd row dword `3f8O0000` (letter O) at 0x{target:08x}, "
        f"{light_name('static', 1)} info.offset.qw"
    )
    return Fixture(
        "bad-not-a-number.log",
        "garbage value text in a dt field (`4.0e+`) and in a dd row (`3f8O0000`)",
        s,
    )


FOREIGN = {
    "CPhysicsObj": (
        Member(0x00, "m_position", "AC1Legacy::Vector3"),
        Member(0x0C, "m_velocity", "AC1Legacy::Vector3"),
        Member(0x18, "m_state", "u32"),
        Member(0x1C, "m_owner", "ptr"),
        Member(0x20, "m_elasticity", "f32"),
    ),
    "AC1Legacy::Vector3": STRUCTS["AC1Legacy::Vector3"],
}


@fixture
def bad_unknown_struct() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    unknown = s.cmd(f"dt acclient!CFooBar {STATIC_BASE:08x}")
    s.add(w.symbol_not_found("acclient!CFooBar"))
    foreign = s.cmd(f"dt acclient!CPhysicsObj {STATIC_BASE:08x}")
    s.extend(w.dt("CPhysicsObj", mem, STATIC_BASE, structs=FOREIGN))
    dt_world(s, mem, 1)
    dt_slots(s, mem, sc, 3)
    finish(s)
    s.diag(f"warning: line {unknown}: cdb knows no `acclient!CFooBar` (line {unknown + 1})")
    s.diag(
        f"warning: line {foreign}: `dt acclient!CPhysicsObj` at {light_name('static', 0)}: "
        "a type we do not decode, fields match nothing; ignored, the real dumps decode"
    )
    return Fixture(
        "bad-unknown-struct.log",
        "`dt acclient!CFooBar` (cdb: `Symbol acclient!CFooBar not found.`) and a dt of a "
        "type whose field names match nothing, both at static slot 0",
        s,
    )


@fixture
def bad_garbage_bytes() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    s = Session()
    standard(s)
    rng = random.Random(0xAC1)
    alphabet = [b for b in range(256) if b not in (0x0A, 0x0D)]
    junk_lines: list[tuple[int, int]] = []

    def junk(n: int) -> None:
        first = s.next_line
        for _ in range(n):
            s.add(bytes(rng.choice(alphabet) for _ in range(rng.randint(20, 90))))
        junk_lines.append((first, s.next_line - 1))

    dt_world(s, mem, 1)
    junk(3)
    for name, lights in (("static", sc.statics), ("dynamic", sc.dynamics)):
        for i in range(len(lights)):
            dt_slot(s, mem, name, i)
            if (name, i) in (("static", 1), ("dynamic", 0)):
                junk(2 if name == "static" else 1)
    finish(s)
    spans = ", ".join(f"{a}-{b}" if a != b else f"{a}" for a, b in junk_lines)
    s.diag(f"warning: lines {spans} are not cdb text; every light still decodes")
    return Fixture(
        "bad-garbage-bytes.log",
        "random binary junk lines (any byte but CR/LF, NULs and invalid UTF-8 included) "
        "between valid dumps",
        s,
    )


@fixture
def bad_d3d_contradiction() -> Fixture:
    sc = scene()
    mem = world_image(sc)
    mem[field_address("dynamic", 1, "light.Range")] = w.f32_dword(12.0)  # not 1.5 * 6
    s = Session()
    standard(s)
    dt_world(s, mem, 1)
    dt_slots(s, mem, sc, 3)
    finish(s)
    start = s.find(f"RenderLight {slot_address('dynamic', 1):08x}", 1)
    line = s.find("+0x04c Range", start)
    s.diag(
        f"warning: line {line}: {light_name('dynamic', 1)} D3D Range is 12, "
        "not 1.5 * falloff (6) = 9"
    )
    return Fixture(
        "bad-d3d-contradiction.log",
        "the portal's configured D3DLIGHT9 Range (12) contradicts its falloff (6 -> 9)",
        s,
    )


# --------------------------------------------------------------------------- writing


def render(f: Fixture) -> bytes:
    nl = "\r\n"
    parts: list[bytes] = []
    for line in f.session.lines:
        parts.append(line if isinstance(line, bytes) else line.encode(f.encoding))
    body = nl.encode(f.encoding).join(parts)
    if not f.cut:
        body += nl.encode(f.encoding)
    if f.bom:
        body = "\ufeff".encode(f.encoding) + body
    return body


README_HEAD = """\
# Parser fixtures

Written by `captures/make_fixtures.py` (deterministic; run it again after changing it, do
not edit these files by hand). Each is a cdb session as cdb prints it, with CRLF line ends,
built with `aclight.cdbwrite` from one world-lights image: ambient 0.2 grey; static slots
0-2 torches (point, intensity 100, falloff 4; orange (1, 0.588, 0.314) or cream
(0.98, 0.843, 0.612); cells 0xA9B40105-07); dynamic slot 0 the viewer light (white, 2.25,
falloff 10, D3D Type 1, Range 15, Attenuation 0/1/0, Position Y/Z swapped), dynamic slot 1
the portal (magenta (0.784, 0, 0.784), 100, falloff 6, Range 9). Slot addresses: static
0x008673a8 + i*0xdc, dynamic 0x0086a84c + j*0xdc. Line numbers count from 1.
"""


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    good, bad = [], []
    for build in FIXTURES:
        f = build()
        (OUT / f.name).write_bytes(render(f))
        entry = f"- `{f.name}`: {f.about}."
        for d in f.session.diagnostics:
            entry += f"\n  - expect: {d}."
        (bad if f.name.startswith("bad-") else good).append(entry)
    readme = README_HEAD + "\n## Good input\n\n" + "\n".join(good)
    readme += "\n\n## Bad input (one defect each)\n\n" + "\n".join(bad) + "\n"
    (OUT / "README.md").write_text(readme, encoding="utf-8", newline="\n")
    print(f"wrote {len(FIXTURES)} fixtures to {OUT}")


if __name__ == "__main__":
    main()
