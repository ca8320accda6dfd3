#!/usr/bin/env python3
"""Write aclight/data/holtburg-meeting-hall.log: a SYNTHETIC cdb session log of the meeting hall in
Holtburg, as the four scripts in aclight/data/scripts/ would print it.

    python captures/make_hall.py [OUTPUT]        (default: aclight/data/holtburg-meeting-hall.log)

Standalone and deterministic: standard library only, and it does NOT import aclight, so that
the values in the log are independent of the code they are used to test. The log is never
edited by hand: tests/test_make_hall.py regenerates it and compares byte for byte.

Nothing here was read from a live client. The scene is built from the published facts of
docs/lighting-models.md section 9 (38 static + 2 dynamic lights, their kinds,
colours, intensities and falloffs) and the layouts of capture-formats.md. Where a value is a
choice of ours it says so below.

Scene (metres, landblock space of Holtburg, landblock 0xA9B4, z up)
--------------------------------------------------------------------
The meeting hall is one building placed at BUILDING_ORIGIN, turned by BUILDING_YAW (37.5
degrees) about z. Four EnvCells, each a box in its own local frame (x, y centred on the cell
origin, floor at z = 0), every surface a rectangle split into a few quads (2 triangles each),
normals as authored: unit, pointing into the room. Doorways (portal polygons) are left out:
every wall is solid. Vertices are in the cell's local frame.

  0xA9B40100  main hall   12 x 16 x 5   long walls 3x2 quads, end walls 2x2, floor 2x2, ceiling 1x1
  0xA9B40101  entry        4 x 3 x 3.5  south of the hall, every surface 1x1
  0xA9B40102  west room    5 x 6 x 4    west of the hall, long walls 2x1, the rest 1x1
  0xA9B40103  east room    5 x 6 x 4    east of the hall, its frame turned a further 90 degrees

Lights: 38 static points (intensity 100, falloff 3 to 5, orange or cream): six wall torches
in the hall, 0.3 m off the long and north walls at 2.2 m, and 32 lights in other cells seen
from the hall, 10 to 60 m from the player (one of them just outside the east room's outer
wall, close enough to bleed through it: retail's bake has no per-cell filter). All sorted by
distance to the player, static slot 0 the nearest. 2 dynamic points: the viewer light and a
portal in the hall.

Assumptions stated (choices of this synthetic capture, not facts read from a client)
--------------------------------------------------------------------------------------
- static lights: D3DLIGHT9 all zero and d3dLightIndex -1 (the public decompilation suggests
  insert_light numbers them and configures them too: we follow our reference instead);
- dynamic lights: d3dLightIndex 0 and 1, D3DLIGHT9 Type 1, Diffuse = colour x intensity with
  a = 1, Range = 1.5 x falloff, Attenuation 0/1/0, Falloff 1.0 (the decompiled
  config_hardware_light writes 1.0 there for point lights), Position = the light's landblock
  position with y and z swapped (in the client UpdateLightsInternal later rewrites it in
  viewer space), Specular, Ambient, Direction, Theta, Phi zero;
- LIGHTINFO.offset: quaternion (1, 0, 0, 0), m_fl2gv the identity, m_fOrigin the landblock
  position; viewerspace_location from a camera 1.7 m above the player looking along the
  hall's +y; cone_angle the fixed garbage dword 0xcdcdcdcd;
- colours are the published decimals rounded to float32 (the client may round colours
  through 8-bit ARGB first: not modelled);
- header: ambient 0.2 grey, sun colour and vector plausible, m_bSunlightValid 0 (indoors);
- the hardware slots (slot j -> dynamic light j, the table at 0x00846058, the address
  envcell_lighting.cdb defaults to), and the vertex and index buffer addresses the user
  types for bake_vertices.cdb, the process and thread ids: made up.

The bake (why float32)
----------------------
Each vertex's diffuse is computed here by a plain scalar implementation of lighting-models.md
section 2 (calc_point_light summed by SetStaticLightingVertexColors), written for this file
alone. The client does this arithmetic in single-precision floats (its vertex, light and
accumulator values are floats), so every intermediate is rounded to float32 (f32 below: a
struct round trip; rounding a double result of one +, -, *, / or sqrt to float32 gives the
correctly rounded float32 result, double being wide enough). Evaluating in doubles instead
can move a byte by one where 255*E lands near an integer (in this scene, as it
happens, none moves: the fixture does not tell a float32 bake from a double one). The byte is trunc(255*E) of
the clamped float32 sum, the product taken exactly (the client multiplies by the double
constant 255.0). The light's position is moved into the cell's frame with the inverse of the
cell's rigid transform (rotation matrix from the float32 quaternion), its own rotation dropped.
"""

from __future__ import annotations

import math
import struct
import sys
from pathlib import Path

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "aclight" / "data" / "holtburg-meeting-hall.log"

# --------------------------------------------------------------------------------------
# float32 helpers
# --------------------------------------------------------------------------------------


def f32(x: float) -> float:
    """x rounded to the nearest float32 (as a Python float)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def fbits(x: float) -> int:
    """The raw dword of float32(x)."""
    return struct.unpack("<I", struct.pack("<f", x))[0]


def add(a: float, b: float) -> float:
    return f32(a + b)


def sub(a: float, b: float) -> float:
    return f32(a - b)


def mul(a: float, b: float) -> float:
    return f32(a * b)


def div(a: float, b: float) -> float:
    return f32(a / b)


def fsqrt(a: float) -> float:
    return f32(math.sqrt(a))


def dot3(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    return add(add(mul(a[0], b[0]), mul(a[1], b[1])), mul(a[2], b[2]))


# --------------------------------------------------------------------------------------
# the published values (lighting-models.md section 9)
# --------------------------------------------------------------------------------------

ORANGE = (1.0, 0.588, 0.314)
CREAM = (0.980, 0.843, 0.612)
WHITE = (1.0, 1.0, 1.0)
MAGENTA = (0.784, 0.0, 0.784)
TORCH_INTENSITY = 100.0
VIEWER_INTENSITY, VIEWER_FALLOFF = 2.25, 10.0
PORTAL_INTENSITY, PORTAL_FALLOFF = 100.0, 6.0

# --------------------------------------------------------------------------------------
# addresses (capture-formats.md)
# --------------------------------------------------------------------------------------

WORLD_LIGHTS = 0x008672A0
NUM_STATIC = WORLD_LIGHTS + 0x104
STATIC_BASE = WORLD_LIGHTS + 0x108
SORTED_STATIC = WORLD_LIGHTS + 0x34B8
NUM_DYNAMIC = WORLD_LIGHTS + 0x35A8
DYNAMIC_BASE = WORLD_LIGHTS + 0x35AC
SORTED_DYNAMIC = WORLD_LIGHTS + 0x3E44
RENDERLIGHT_SIZE = 0xDC
CONE_GARBAGE = 0xCDCDCDCD

# --------------------------------------------------------------------------------------
# the building and its cells
# --------------------------------------------------------------------------------------

BUILDING_ORIGIN = (113.5, 84.25, 60.0)
BUILDING_YAW = math.radians(37.5)


def rot_z(yaw: float, v: tuple[float, float, float]) -> tuple[float, float, float]:
    """Authoring only (doubles): turn v by yaw about z."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def hall_to_landblock(p: tuple[float, float, float]) -> tuple[float, float, float]:
    """Authoring only: a point given in the hall's frame, in landblock space (float32)."""
    r = rot_z(BUILDING_YAW, p)
    return tuple(f32(BUILDING_ORIGIN[k] + r[k]) for k in range(3))


# Each cell: id, name, offset of its origin in the hall's frame, extra yaw over the building,
# box size (x, y, z), quads per surface: (u, v) for west, east, south, north, floor, ceiling.
CELLS = [
    (0xA9B40100, "main hall", (0.0, 0.0, 0.0), 0.0, (12.0, 16.0, 5.0),
     [(3, 2), (3, 2), (2, 2), (2, 2), (2, 2), (1, 1)]),
    (0xA9B40101, "entry", (0.0, -9.5, 0.0), 0.0, (4.0, 3.0, 3.5),
     [(1, 1)] * 6),
    (0xA9B40102, "west room", (-8.5, 2.0, 0.0), 0.0, (5.0, 6.0, 4.0),
     [(2, 1), (2, 1), (1, 1), (1, 1), (1, 1), (1, 1)]),
    (0xA9B40103, "east room", (9.0, -2.0, 0.0), math.radians(90.0), (5.0, 6.0, 4.0),
     [(2, 1), (2, 1), (1, 1), (1, 1), (1, 1), (1, 1)]),
]

# made-up addresses the user "found" and typed for each cell's buffers (bake_vertices.cdb)
BUFFER_ADDRESSES = {
    0xA9B40100: (0x1F6A0020, 0x1F6A2840),
    0xA9B40101: (0x1F6B2040, 0x1F6B3A80),
    0xA9B40102: (0x1F6C0060, 0x1F6C1900),
    0xA9B40103: (0x1F6D0080, 0x1F6D1920),
}


class Cell:
    def __init__(self, cell_id, name, offset, extra_yaw, size, quads):
        self.cell_id = cell_id
        self.name = name
        yaw = BUILDING_YAW + extra_yaw
        self.origin = hall_to_landblock(offset)
        # the placement quaternion (w, x, y, z) of a turn about z, stored as float32
        self.quat = (f32(math.cos(yaw / 2)), 0.0, 0.0, f32(math.sin(yaw / 2)))
        # (position, normal), float32. The two uv pairs of FVF 0x252 are left out: no
        # record carries them.
        self.vertices: list[tuple] = []
        self.triangles: list[tuple[int, int, int]] = []
        sx, sy, sz = size
        hx, hy = sx / 2, sy / 2
        # (corner, edge u, edge v, inward normal): u x v points along the normal
        surfaces = [
            ((-hx, -hy, 0.0), (0.0, sy, 0.0), (0.0, 0.0, sz), (1.0, 0.0, 0.0)),     # west
            ((hx, hy, 0.0), (0.0, -sy, 0.0), (0.0, 0.0, sz), (-1.0, 0.0, 0.0)),     # east
            ((hx, -hy, 0.0), (-sx, 0.0, 0.0), (0.0, 0.0, sz), (0.0, 1.0, 0.0)),     # south
            ((-hx, hy, 0.0), (sx, 0.0, 0.0), (0.0, 0.0, sz), (0.0, -1.0, 0.0)),     # north
            ((-hx, -hy, 0.0), (sx, 0.0, 0.0), (0.0, sy, 0.0), (0.0, 0.0, 1.0)),     # floor
            ((-hx, hy, sz), (sx, 0.0, 0.0), (0.0, -sy, 0.0), (0.0, 0.0, -1.0)),     # ceiling
        ]
        for (corner, eu, ev, normal), (nu, nv) in zip(surfaces, quads):
            self._add_surface(corner, eu, ev, normal, nu, nv)

    def _add_surface(self, corner, eu, ev, normal, nu, nv):
        base = len(self.vertices)
        for j in range(nv + 1):
            for i in range(nu + 1):
                fu, fv = i / nu, j / nv
                pos = tuple(f32(corner[k] + fu * eu[k] + fv * ev[k]) for k in range(3))
                self.vertices.append((pos, normal))
        row = nu + 1
        for j in range(nv):
            for i in range(nu):
                a = base + j * row + i
                b, c, d = a + 1, a + row + 1, a + row
                # counter-clockwise seen from inside the room (from the normal's side)
                self.triangles.append((a, b, c))
                self.triangles.append((a, c, d))

    def to_local(self, p: tuple[float, float, float]) -> tuple[float, float, float]:
        """Landblock point -> this cell's frame, in float32: the inverse rigid transform,
        R^T (p - origin), R built from the float32 quaternion (a turn about z)."""
        qw, _, _, qz = self.quat
        c = sub(1.0, mul(2.0, mul(qz, qz)))        # R[0][0] = R[1][1]
        s = mul(2.0, mul(qw, qz))                   # R[1][0] = -R[0][1]
        dx, dy, dz = (sub(p[k], self.origin[k]) for k in range(3))
        return (add(mul(c, dx), mul(s, dy)), sub(mul(c, dy), mul(s, dx)), dz)


# --------------------------------------------------------------------------------------
# the lights
# --------------------------------------------------------------------------------------

PLAYER = hall_to_landblock((0.5, 0.0, 0.0))
PLAYER_CELL = 0xA9B40100
CAMERA = hall_to_landblock((0.5, 0.0, 1.7))

# the six wall torches of the hall (hall frame), 0.3 m off the walls at 2.2 m
TORCHES = [
    ((5.7, -4.0, 2.2), ORANGE, 4.0),
    ((5.7, 4.0, 2.2), CREAM, 4.5),
    ((-5.7, -4.0, 2.2), CREAM, 3.5),
    ((-5.7, 4.0, 2.2), ORANGE, 5.0),
    ((-3.0, 7.7, 2.2), ORANGE, 4.0),
    ((3.0, 7.7, 2.2), CREAM, 3.0),
]

# the light just outside the east room's outer wall (hall x = 12), in a neighbour's cell
BLEEDER = ((13.0, -2.0, 2.4), ORANGE, 5.0, 0xA9B40104)


class Lcg:
    """A tiny fixed generator (Numerical Recipes constants), so the scene never depends on
    the platform's random module."""

    def __init__(self, seed: int):
        self.state = seed & 0xFFFFFFFF

    def next(self) -> float:
        self.state = (1664525 * self.state + 1013904223) & 0xFFFFFFFF
        return self.state / 2**32


def near_building(hall_p: tuple[float, float, float]) -> bool:
    """Within about 3 m of the building's footprint (hall x -11 .. 12, y -11 .. 8): the far
    lights keep out of it, so that only BLEEDER shines through a wall of ours."""
    x, y, _ = hall_p
    return -14.0 <= x <= 15.0 and -14.0 <= y <= 11.0


def far_lights() -> list[tuple]:
    """31 lights in 10 other cells of Holtburg (3 or 4 each), 10 to 60 m from the player:
    (hall-frame position, colour, falloff, cell id)."""
    rng = Lcg(0xA9B4)
    out = []
    counts = [3, 3, 4, 3, 3, 3, 3, 3, 3, 3]           # 31
    for n, count in enumerate(counts):
        cell_id = 0xA9B40105 + n * 3
        while True:                                   # a room centre outside the hall
            dist = 13.0 + rng.next() * 42.0
            ang = rng.next() * 2 * math.pi
            centre = (0.5 + dist * math.cos(ang), dist * math.sin(ang), 0.0)
            if not near_building(centre):
                break
        floor = 0.0 if rng.next() < 0.7 else 4.0      # some upper floors
        for _ in range(count):
            while True:
                p = (centre[0] + (rng.next() - 0.5) * 5.0,
                     centre[1] + (rng.next() - 0.5) * 5.0,
                     floor + 2.0 + rng.next() * 0.6)
                r = math.dist((p[0], p[1]), (0.5, 0.0))
                if 10.5 <= r <= 59.5 and not near_building(p):
                    break
            colour = ORANGE if rng.next() < 0.5 else CREAM
            falloff = 3.0 + 0.5 * int(rng.next() * 5)   # 3.0 .. 5.0
            out.append((p, colour, falloff, cell_id))
    return out


def distancesq(p: tuple[float, float, float]) -> float:
    d = tuple(sub(p[k], PLAYER[k]) for k in range(3))
    return dot3(d, d)


def viewer_space(p: tuple[float, float, float]) -> tuple[float, float, float]:
    """Plausible only: the light seen from a camera above the player, looking along the
    hall's +y (x right, y forward, z up)."""
    c, s = math.cos(BUILDING_YAW), math.sin(BUILDING_YAW)
    d = [p[k] - CAMERA[k] for k in range(3)]
    return (f32(c * d[0] + s * d[1]), f32(-s * d[0] + c * d[1]), f32(d[2]))


class Light:
    def __init__(self, pos, colour, intensity, falloff, cell_id):
        self.pos = pos                                  # landblock, float32
        self.colour = tuple(f32(c) for c in colour)
        self.intensity = f32(intensity)
        self.falloff = f32(falloff)
        self.cell_id = cell_id
        self.dsq = distancesq(pos)
        self.d3d_index = 0xFFFFFFFF
        self.d3d = [0] * 26                             # D3DLIGHT9 dwords, static: zero

    def configure_hardware(self, index: int):
        """The D3DLIGHT9 of a configured point light (see the module docstring)."""
        self.d3d_index = index
        d = [0] * 26
        d[0] = 1                                        # D3DLIGHT_POINT
        for k in range(3):
            d[1 + k] = fbits(mul(self.colour[k], self.intensity))
        d[4] = fbits(1.0)                               # Diffuse.a
        x, y, z = self.pos
        d[13], d[14], d[15] = fbits(x), fbits(z), fbits(y)
        d[19] = fbits(mul(f32(1.5), self.falloff))      # Range
        d[20] = fbits(1.0)                              # Falloff
        d[22] = fbits(1.0)                              # Attenuation1
        self.d3d = d

    def dwords(self) -> list[int]:
        out = list(self.d3d)
        out.append(self.d3d_index)
        out.append(self.cell_id)
        out.append(0)                                   # LIGHTINFO.type: point
        out += [fbits(1.0), 0, 0, 0]                    # offset quaternion
        out += [fbits(v) for v in (1, 0, 0, 0, 1, 0, 0, 0, 1)]   # m_fl2gv
        out += [fbits(v) for v in self.pos]             # m_fOrigin
        out += [fbits(v) for v in viewer_space(self.pos)]
        out += [fbits(v) for v in self.colour]
        out += [fbits(self.intensity), fbits(self.falloff), CONE_GARBAGE]
        out.append(fbits(self.dsq))
        assert len(out) == RENDERLIGHT_SIZE // 4
        return out


def build_lights() -> tuple[list[Light], list[Light]]:
    statics = [Light(hall_to_landblock(p), c, TORCH_INTENSITY, f, PLAYER_CELL)
               for p, c, f in TORCHES]
    p, c, f, cell = BLEEDER
    statics.append(Light(hall_to_landblock(p), c, TORCH_INTENSITY, f, cell))
    for p, c, f, cell in far_lights():
        statics.append(Light(hall_to_landblock(p), c, TORCH_INTENSITY, f, cell))
    statics.sort(key=lambda l: l.dsq)                   # nearest the player first
    assert len(statics) == 38
    viewer = Light(tuple(f32(PLAYER[k] + (2.0 if k == 2 else 0.0)) for k in range(3)),
                   WHITE, VIEWER_INTENSITY, VIEWER_FALLOFF, PLAYER_CELL)
    portal = Light(hall_to_landblock((-2.0, 6.2, 1.1)), MAGENTA, PORTAL_INTENSITY,
                   PORTAL_FALLOFF, PLAYER_CELL)
    dynamics = sorted([viewer, portal], key=lambda l: l.dsq)
    for j, light in enumerate(dynamics):
        light.configure_hardware(j)
    return statics, dynamics


# --------------------------------------------------------------------------------------
# the bake: lighting-models.md section 2, float32 throughout
# --------------------------------------------------------------------------------------

K_HALF, K_RANGE, K_WRAP = f32(0.5), f32(1.3), f32(1.5)


def point_light(pos, normal, lpos, colour, intensity, falloff):
    """One point light's contribution (r, g, b) at a vertex, or None."""
    d_vec = tuple(sub(lpos[k], pos[k]) for k in range(3))   # D = L - P, not normalised
    d2 = dot3(d_vec, d_vec)
    d = fsqrt(d2)
    r = mul(K_RANGE, falloff)                                # R = 1.3 F
    if not d < r:                                            # range gate, strict
        return None
    w = div(add(mul(K_HALF, d), dot3(normal, d_vec)), K_WRAP)  # raw N
    if not w > 0.0:                                          # back-face gate, strict
        return None
    a = div(w, d) if d2 <= 1.0 else div(w, mul(d2, d))
    s = mul(mul(a, sub(1.0, div(d, r))), intensity)
    return tuple(min(mul(s, c), c) for c in colour)


def bake(cell: Cell, statics: list[Light]) -> list[int]:
    local = [cell.to_local(l.pos) for l in statics]
    out = []
    for pos, normal in cell.vertices:
        e = [0.0, 0.0, 0.0]
        for light, lpos in zip(statics, local):             # sorted order, as summed
            contrib = point_light(pos, normal, lpos, light.colour, light.intensity,
                                  light.falloff)
            if contrib is not None:
                e = [add(e[k], contrib[k]) for k in range(3)]
        rgb = [int(min(max(v, 0.0), 1.0) * 255.0) for v in e]   # trunc, exact product
        out.append(0xFF000000 | rgb[0] << 16 | rgb[1] << 8 | rgb[2])
    return out


# --------------------------------------------------------------------------------------
# the session log
# --------------------------------------------------------------------------------------

PID, TID, BREAK_TID = 0x1F3C, 0x2A08, 0x2B40
PROMPT = "0:000> "


def break_prompt(k: int) -> str:
    """cdb breaks in on a new thread of its own each time: the prompt names it."""
    return "0:%03d> " % (29 + k)

BANNER = [
    "Opened log file 'C:\\aclight\\holtburg-meeting-hall.log'",
    "",
    "Microsoft (R) Windows Debugger Version 10.0.22621.2428 X86",
    "Copyright (c) Microsoft Corporation. All rights reserved.",
    "",
    "*** wait with pending attach",
    "Symbol search path is: srv*",
    "Executable search path is: ",
    "ModLoad: 00400000 00a8a000   C:\\Turbine\\Asheron's Call\\acclient.exe",
    "ModLoad: 77d00000 77e9a000   C:\\Windows\\SYSTEM32\\ntdll.dll",
    "ModLoad: 76a10000 76b00000   C:\\Windows\\System32\\KERNEL32.DLL",
    "ModLoad: 75e40000 76082000   C:\\Windows\\System32\\KERNELBASE.dll",
    "ModLoad: 6c8d0000 6ca9e000   C:\\Windows\\SYSTEM32\\d3d9.dll",
    "ModLoad: 6ed40000 6eff4000   C:\\Windows\\SYSTEM32\\d3dx9_30.dll",
    "ModLoad: 74f20000 74fdf000   C:\\Windows\\System32\\msvcrt.dll",
]


def break_in(tid: int) -> list[str]:
    return [
        "(%x.%x): Break instruction exception - code 80000003 (first chance)" % (PID, tid),
        "eax=00000000 ebx=00000000 ecx=77d9a830 edx=77d9a830 esi=77d9a830 edi=77d9a830",
        "eip=77d63d50 esp=0b4cfaf0 ebp=0b4cfb1c iopl=0         nv up ei pl zr na pe nc",
        "cs=0023  ss=002b  ds=002b  es=002b  fs=0053  gs=002b             efl=00000246",
        "ntdll!DbgBreakPoint:",
        "77d63d50 cc              int     3",
    ]


def h(v: int) -> str:
    return "%08x" % v


def mem(addr: int, words: list[int]) -> str:
    assert 1 <= len(words) <= 64
    return "ACL1 mem " + " ".join(h(w) for w in [addr] + words)


def world_dump(statics: list[Light], dynamics: list[Light]) -> list[str]:
    header = [fbits(0.2)] * 3                                        # ambient 0.2 grey
    header += [fbits(1.0), fbits(243 / 255), fbits(217 / 255)]       # sunlight_color
    header += [fbits(0.42), fbits(-0.5), fbits(1.08)]                # sunlight (to the sun)
    header += [0]                                                    # m_bSunlightValid
    lines = ["Breakpoint 74 hit", "ACL1 begin DrawEnvCell", mem(WORLD_LIGHTS, header),
             mem(NUM_STATIC, [len(statics)]), mem(NUM_DYNAMIC, [len(dynamics)])]
    for i, light in enumerate(statics):
        lines.append(mem(STATIC_BASE + i * RENDERLIGHT_SIZE, light.dwords()))
    for j, light in enumerate(dynamics):
        lines.append(mem(DYNAMIC_BASE + j * RENDERLIGHT_SIZE, light.dwords()))
    lines.append(mem(SORTED_STATIC,
                     [STATIC_BASE + i * RENDERLIGHT_SIZE for i in range(len(statics))]))
    lines.append(mem(SORTED_DYNAMIC,
                     [DYNAMIC_BASE + j * RENDERLIGHT_SIZE for j in range(len(dynamics))]))
    lines.append("ACL1 end DrawEnvCell")
    return lines


def hardware_dump(j: int, light: Light) -> list[str]:
    return ["Breakpoint 71 hit", "Breakpoint 0 hit", "ACL1 begin config_hardware_light",
            mem(DYNAMIC_BASE + j * RENDERLIGHT_SIZE, light.dwords()),
            "ACL1 end config_hardware_light"]


def hwslot_dump(dynamics: list[Light]) -> list[str]:
    lines = ["Breakpoint 72 hit", "Breakpoint 0 hit", "ACL1 begin minimize_envcell_lighting"]
    for j in range(len(dynamics)):
        lines.append("ACL1 hwslot %s %s" % (h(j), h(DYNAMIC_BASE + j * RENDERLIGHT_SIZE)))
    lines.append("ACL1 end minimize_envcell_lighting")
    return lines


def bake_dump(cell: Cell, colours: list[int]) -> list[str]:
    cid = h(cell.cell_id)
    lines = ["Breakpoint 73 hit", "Breakpoint 0 hit", "ACL1 begin SetStaticLightingVertexColors",
             "ACL1 cell %s %s %s %s" % (cid, h(len(cell.vertices)), h(len(cell.triangles)),
                                        " ".join(h(fbits(v)) for v in cell.quat + cell.origin))]
    for i, ((pos, normal), colour) in enumerate(zip(cell.vertices, colours)):
        lines.append("ACL1 vtx %s %s %s %s" % (cid, h(i), " ".join(h(fbits(v)) for v in pos + normal),
                                               h(colour)))
    for i, tri in enumerate(cell.triangles):
        lines.append("ACL1 tri %s %s %s" % (cid, h(i), " ".join(h(v) for v in tri)))
    lines.append("ACL1 end SetStaticLightingVertexColors")
    return lines


def arm_bake(cell: Cell, prompt: str) -> list[str]:
    vaddr, iaddr = BUFFER_ADDRESSES[cell.cell_id]
    return [prompt + "r $t10 = 0x%08x" % cell.cell_id,
            prompt + "r $t11 = 0x%08x" % vaddr,
            prompt + "r $t12 = 0n%d" % len(cell.vertices),
            prompt + "r $t13 = 0x%08x" % iaddr,
            prompt + "r $t14 = 0n%d" % len(cell.triangles),
            prompt + "r $t16 = 1"]


def armed_bake_line(cell: Cell) -> str:
    vaddr, iaddr = BUFFER_ADDRESSES[cell.cell_id]
    return ("aclight bake_vertices.cdb armed: bp73 at 0059cfe0 SetStaticLightingVertexColors, "
            "cell %08x, vertices %08x x %d, triangles %08x x %d, 1 dumps left"
            % (cell.cell_id, vaddr, len(cell.vertices), iaddr, len(cell.triangles)))


def session(cells: list[Cell], statics: list[Light], dynamics: list[Light]) -> list[str]:
    colours = {c.cell_id: bake(c, statics) for c in cells}
    out = list(BANNER)
    out += break_in(0x2A3C)
    out.append(PROMPT + "* synthetic capture: built by captures/make_hall.py from the documented "
               "values (lighting-models.md section 9); not a log of a live client")
    out.append(PROMPT + ".echo aclight capture: Holtburg meeting hall, landblock a9b4")
    out.append("aclight capture: Holtburg meeting hall, landblock a9b4")
    out.append(PROMPT + "$$><C:\\aclight\\world_lights.cdb")
    out.append("aclight world_lights.cdb armed: bp74 at 0059f170 DrawEnvCell, 2 dumps left")
    out.append(PROMPT + "r $t17 = 0n%d" % len(dynamics))
    out.append(PROMPT + "$$><C:\\aclight\\hardware_lights.cdb")
    out.append("aclight hardware_lights.cdb armed: bp71 at 0059ad30 config_hardware_light, "
               "%d dumps left" % len(dynamics))
    out.append(PROMPT + "$$><C:\\aclight\\envcell_lighting.cdb")
    out.append("aclight envcell_lighting.cdb armed: bp72 at 0054c170 minimize_envcell_lighting, "
               "slot table 00846058, 4 dumps left")
    first = cells[0]
    out += arm_bake(first, PROMPT)
    out.append(PROMPT + "$$><C:\\aclight\\bake_vertices.cdb")
    out.append(armed_bake_line(first))
    out.append(PROMPT + "g")
    out.append("*** WARNING: Unable to verify checksum for C:\\Turbine\\Asheron's Call\\acclient.exe")
    # frame 1: SmartBox::set_viewer rebuilds the dynamic lights, then the hall's cells are
    # drawn, each DrawEnvCell running minimize_envcell_lighting then the bake
    for j, light in enumerate(dynamics):
        out += hardware_dump(j, light)
    for n, cell in enumerate(cells):
        if n < 2:
            out += world_dump(statics, dynamics)
        else:
            out.append("Breakpoint 74 hit")                   # budget spent: resumes
        out += hwslot_dump(dynamics)
        if cell is first:
            out += bake_dump(cell, colours[cell.cell_id])
        else:
            out.append("Breakpoint 73 hit")                   # another cell: resumes
    # frame 2: every budget but the bake's spent
    out += ["Breakpoint 71 hit"] * len(dynamics)
    for _ in cells:
        out += ["Breakpoint 74 hit", "Breakpoint 72 hit", "Breakpoint 73 hit"]
    # the other cells, one at a time: break in, re-arm the bake for the next cell, go
    for k, cell in enumerate(cells[1:]):
        out += break_in(BREAK_TID + 4 * k)
        prompt = break_prompt(k)
        if k == 0:
            out.append(prompt + "bd 71 72 74")
        out += arm_bake(cell, prompt)
        out.append(prompt + "$$><C:\\aclight\\bake_vertices.cdb")
        out.append("breakpoint 73 redefined")
        out.append(armed_bake_line(cell))
        out.append(prompt + "g")
        for other in cells:
            if other is cell:
                out += bake_dump(cell, colours[cell.cell_id])
            else:
                out.append("Breakpoint 73 hit")
    out += break_in(BREAK_TID + 4 * (len(cells) - 1))
    out.append(break_prompt(len(cells) - 1) + "q")
    out.append("quit:")
    return out


def build() -> str:
    cells = [Cell(*c) for c in CELLS]
    statics, dynamics = build_lights()
    lines = session(cells, statics, dynamics)
    text = "\r\n".join(lines) + "\r\n"
    text.encode("ascii")                                  # plain ASCII or fail
    return text


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else DEFAULT_OUT
    out.write_bytes(build().encode("ascii"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
