"""A scalar reference of acdream's per-vertex ``lit`` (lighting-models.md §5, §6).

Written from the spec text alone, in plain Python ``math``: no numpy and nothing from
``aclight.engines``, so a slip in the engines cannot hide behind itself. One light, one
vertex at a time; a light set is a list of light rows (a row entered twice is summed twice).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec = tuple[float, float, float]

VIEWER_COLOR, VIEWER_INTENSITY, VIEWER_TOL = (1.0, 1.0, 1.0), 2.25, 1e-6
OTHER_DYNAMIC, STATIC_CAP, CELL_LIMIT, SET_LIMIT = 7, 40, 47, 8
DYNAMIC_MIN_D = 1e-3


@dataclass(frozen=True)
class Light:
    pos: Vec
    color: Vec
    intensity: float
    falloff: float
    dynamic: bool = False
    kind: str = "point"  # "point" | "spot" | "directional"
    heading: Vec = (0.0, 1.0, 0.0)
    cone: float = 0.0
    index: int = 0  # slot in its own list


def sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def length(a: Vec) -> float:
    return math.sqrt(dot(a, a))


def reach(light: Light) -> float:
    """R: 1.5·F for a dynamic light, 1.3·F for a static one (§5)."""
    return (1.5 if light.dynamic else 1.3) * light.falloff


def is_viewer(light: Light) -> bool:
    return (light.dynamic and light.kind != "directional"
            and all(abs(c - 1.0) <= VIEWER_TOL for c in light.color)
            and abs(light.intensity - VIEWER_INTENSITY) <= VIEWER_TOL)


def pool(lights: list[Light]) -> tuple[list[int], bool]:
    """[viewer] + ≤ 7 other dynamic + ≤ 40 static, each in capture order; no directional."""
    viewer = next((i for i, l in enumerate(lights) if is_viewer(l)), None)
    usable = [i for i, l in enumerate(lights) if l.kind != "directional"]
    others = [i for i in usable if lights[i].dynamic and i != viewer][:OTHER_DYNAMIC]
    statics = [i for i in usable if not lights[i].dynamic][:STATIC_CAP]
    return ([] if viewer is None else [viewer]) + others + statics, viewer is not None


def select(lights: list[Light], rows: list[int], centre: Vec, radius: float) -> list[int]:
    """SelectForObject: candidate when |L − centre|² < (R + radius)²; kept nearest first, at
    most 8; walking the pool in order, a light goes after every kept light at its distance
    or nearer, and once 8 are kept it enters only when strictly nearer than the 8th."""
    kept: list[tuple[float, int]] = []
    for row in rows:
        off = sub(lights[row].pos, centre)
        d2 = dot(off, off)
        limit = reach(lights[row]) + radius
        if not d2 < limit * limit:
            continue
        if len(kept) == SET_LIMIT and not d2 < kept[-1][0]:
            continue
        at = sum(1 for k, _ in kept if k <= d2)
        kept.insert(at, (d2, row))
        del kept[SET_LIMIT:]
    return [row for _, row in kept]


def bounding_sphere(positions: list[Vec]) -> tuple[Vec, float]:
    lo = tuple(min(p[k] for p in positions) for k in range(3))
    hi = tuple(max(p[k] for p in positions) for k in range(3))
    centre = tuple((lo[k] + hi[k]) / 2 for k in range(3))
    return centre, length(sub(hi, lo)) / 2  # type: ignore[arg-type]


def d2_family(lights: list[Light], positions: list[Vec], leak_point=None) -> dict[str, list[int]]:
    """Every D-2 member (§6) by name: the light rows its set holds."""
    rows, has_viewer = pool(lights)
    out: dict[str, list[int]] = {"empty": []}
    if has_viewer:
        v = lights[rows[0]].pos
        out["viewer-x8"] = [rows[0]] * 8
        out["player"] = select(lights, rows, (v[0], v[1], v[2] - 1.1), 1.0)
    out["cell"] = select(lights, rows, *bounding_sphere(positions))
    for row in rows[1:] if has_viewer else rows:
        light = lights[row]
        name = f"object:{'D' if light.dynamic else 'S'}{light.index}"
        out[name] = select(lights, rows, light.pos, 1.5 if light.dynamic else 0.4)
    if leak_point is not None:
        r = leak_point[3] if len(leak_point) == 4 else 0.0
        out["point"] = select(lights, rows, tuple(leak_point[:3]), r)
    return out


def own_set(lights: list[Light], positions: list[Vec], which: str = "pool") -> list[int]:
    """Fix D-2: the whole pool (≤ 47) or the ≤ 8 at the cell's bounding sphere (§6)."""
    rows, _ = pool(lights)
    return rows[:CELL_LIMIT] if which == "pool" else select(lights, rows, *bounding_sphere(positions))


def cone_ok(light: Light, p: Vec) -> bool:
    """Spots only: angle(heading, P − L) strictly below half the cone."""
    if light.kind != "spot":
        return True
    to = sub(p, light.pos)
    if length(to) == 0.0:
        return False
    cos = dot(to, light.heading) / (length(to) * length(light.heading))
    return math.acos(max(-1.0, min(1.0, cos))) < light.cone / 2


def term(light: Light, p: Vec, n_hat: Vec, wrap: bool) -> Vec:
    """p_k: one light's term at one vertex (§5)."""
    if light.kind == "directional":
        return (0.0, 0.0, 0.0)
    D = sub(light.pos, p)
    d = length(D)
    if d >= reach(light) or not cone_ok(light, p):
        return (0.0, 0.0, 0.0)
    nd = dot(n_hat, D)
    if light.dynamic:  # c·I·max(0, N̂·L̂)/max(d, 1e-3), no cap; d = 0 adds 0
        f = 0.0 if d == 0.0 else light.intensity * max(0.0, nd / d) / max(d, DYNAMIC_MIN_D)
        return tuple(c * f for c in light.color)  # type: ignore[return-value]
    g = (nd + 0.5 * d) / 1.5 if wrap else max(0.0, nd)
    if g <= 0.0:
        return (0.0, 0.0, 0.0)
    a = g / d if d <= 1.0 else g / (d * d * d)
    s = (1.0 - d / reach(light)) * light.intensity * a
    return tuple(min(s * c, c) for c in light.color)  # type: ignore[return-value]


def lit(p: Vec, n: Vec, lights: list[Light], entries: list[int], ambient: Vec, *,
        clamp: bool, wrap: bool, sun: tuple[Vec, Vec] | None = None) -> Vec:
    """A + sun + (min(Σ p_k, 1) with D-1 fixed, else Σ p_k), per channel.
    ``sun``: (colour, vector toward the sun) when it is taken: colour·max(0, N̂·vector)."""
    nl = length(n)
    n_hat = (n[0] / nl, n[1] / nl, n[2] / nl)
    total = [0.0, 0.0, 0.0]
    for row in entries:
        t = term(lights[row], p, n_hat, wrap)
        total = [total[k] + t[k] for k in range(3)]
    sun_k = [0.0, 0.0, 0.0] if sun is None else [c * max(0.0, dot(n_hat, sun[1])) for c in sun[0]]
    return tuple(ambient[k] + sun_k[k] + (min(total[k], 1.0) if clamp else total[k])
                 for k in range(3))  # type: ignore[return-value]
