"""Engine ``acdream``: acdream's EnvCell shell before Fix D, with bugs D-1 to D-4 each
switchable (§6), on acdream's shader as shipped (§5).

The shared core, ``acdream_lighting``, also serves ``acdream-fixd`` (§6): the two engines
differ only in their defaults for ``Options.fix_d1`` .. ``fix_d4``.

Pieces, each a pure function:

- ``acdream_pool``: acdream's light pool rebuilt from a retail capture (§5).
- ``d2_family``: every scenario of the light set D-2 leaks into the shell (§6).
- ``own_set``: the set the shell binds itself under Fix D (whole pool, or sphere8).
- ``acdream_lighting``: per-light terms once, then lit for every set at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aclight.schemas import slot_label

from aclight import physics as ph

from . import model as mo
from .base import (
    DEFAULT_OPTIONS,
    LIGHT_DIRECTIONAL,
    LIGHT_SPOT,
    MAX_LIGHTS,
    VIEWER_LIGHT_COLOR,
    VIEWER_LIGHT_INTENSITY,
    VIEWER_MATCH_TOLERANCE,
    EngineInputError,
    EngineResult,
    Environment,
    FloatArray,
    IntArray,
    LightArrays,
    LightSetFamily,
    Options,
    VertexArrays,
    VertexDiagnostics,
)
from .terms import bounding_sphere, light_reach, select_nearest

NAME = "acdream"

POOL_OTHER_DYNAMIC = 7
"""§5: after the viewer light, at most 7 other dynamic lights enter the pool."""

POOL_STATIC = 40
"""§5: at most 40 static lights enter the pool."""

OWN_SET_LIMIT = 47
"""§6: `SelectForCell` binds every pool index, at most 47 (the shell buffer's stride)."""

DYNAMIC_MIN_DISTANCE = ph.DYNAMIC_MIN_DISTANCE

OBJECT_RADIUS_STATIC = 0.4
OBJECT_RADIUS_DYNAMIC = 1.5
"""§6, D-2's ``object`` member: the radius acdream gives an object that bears a static
light (0.4 m) or a dynamic one other than the viewer light (1.5 m)."""

PLAYER_BELOW_VIEWER = 1.1
PLAYER_RADIUS = 1.0
"""§6, D-2's ``player`` member: the player's sphere, centred 1.1 m below the viewer light
(which sits 2 m above the player's feet), radius 1 m."""

EMPTY = -1
"""An empty light-set entry (§5: skipped)."""

FIXED_MEMBERS = ("empty", "viewer-x8", "player", "cell")
"""D-2's members that exist in every scene (``object:…`` and ``point`` come on top)."""


def find_viewer_light(lights: LightArrays, rule: str) -> int | None:
    """The row of the viewer light (the dynamic light 2 m above the player, §5, §9), or None.

    "white-2.25": the first dynamic light in capture order with colour (1, 1, 1) and
    intensity 2.25, each within ``VIEWER_MATCH_TOLERANCE`` (the player's own light in §9;
    the portal and spells are coloured or far brighter). "first-dynamic": dynamic row 0.
    """
    dynamic = np.flatnonzero(lights.is_dynamic & (lights.type != LIGHT_DIRECTIONAL))
    if rule == "first-dynamic":
        return int(dynamic[0]) if dynamic.size else None
    match = (
        (np.abs(lights.color[dynamic] - np.asarray(VIEWER_LIGHT_COLOR)) <= VIEWER_MATCH_TOLERANCE).all(axis=1)
        & (np.abs(lights.intensity[dynamic] - VIEWER_LIGHT_INTENSITY) <= VIEWER_MATCH_TOLERANCE)
    )
    return int(dynamic[match][0]) if match.any() else None


@dataclass(frozen=True, eq=False)
class Pool:
    """acdream's light pool, rebuilt from a capture (§5, `BuildPointLightSnapshot`).

    rows   : (P,) light rows in pool order: the viewer light (when recognised), the other
             dynamic lights in capture order (≤ 7), the static lights in capture order (≤ 40);
             directional lights are not in it. **Model choice** (§5): capture order stands
             for acdream's nearest-the-player order (retail's static list is already sorted so).
    viewer : True when pool index 0 is the viewer light.
    left_out : rows of point/spot lights past the pool's caps.
    """

    rows: IntArray
    viewer: bool
    left_out: IntArray


def acdream_pool(lights: LightArrays, viewer_rule: str = "white-2.25") -> Pool:
    viewer = find_viewer_light(lights, viewer_rule)
    usable = lights.type != LIGHT_DIRECTIONAL
    dynamic = [int(r) for r in np.flatnonzero(lights.is_dynamic & usable) if r != viewer]
    static = [int(r) for r in np.flatnonzero(~lights.is_dynamic & usable)]
    rows = ([viewer] if viewer is not None else []) + dynamic[:POOL_OTHER_DYNAMIC] + static[:POOL_STATIC]
    left = dynamic[POOL_OTHER_DYNAMIC:] + static[POOL_STATIC:]
    return Pool(np.array(rows, dtype=np.int64), viewer is not None, np.array(left, dtype=np.int64))


@dataclass(frozen=True)
class LightSet:
    """One light set a shell may read: ``entries`` are light rows (−1 empty), in the order
    the shader sums them; ``source`` says where it comes from."""

    name: str
    entries: tuple[int, ...]
    source: str


def _select(pool: Pool, lights: LightArrays, centre: np.ndarray, radius: float) -> tuple[int, ...]:
    picked = select_nearest(lights.position[pool.rows], light_reach(lights)[pool.rows], centre, radius, MAX_LIGHTS)
    return tuple(int(pool.rows[i]) for i in picked)


def _where(p: np.ndarray) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f})"


def light_name(lights: LightArrays, row: int) -> str:
    """S3 / D1: the light's list and slot."""
    return slot_label("dynamic" if lights.is_dynamic[row] else "static", int(lights.index[row]))


def d2_family(
    pool: Pool, lights: LightArrays, positions: FloatArray, leak_point: tuple[float, ...] | None = None
) -> tuple[tuple[LightSet, ...], tuple[str, ...]]:
    """Every set D-2 can leak into the shell (§6), and the members that could not be built.

    empty      8 × −1 (an outdoor object's set): ambient only.
    viewer-x8  a read past the buffer's end under robust access returns zeros: pool light 0,
               the viewer light, eight times.
    player     ``SelectForObject`` at 1.1 m below the viewer light, radius 1 m.
    cell       ``SelectForObject`` at the cell's bounding sphere (the design note's set).
    object:X   ``SelectForObject`` at each light-bearing object: centred on light X of the
               pool other than the viewer light, radius 0.4 m (static) or 1.5 m (dynamic).
    point      ``SelectForObject`` at the caller's (x, y, z, r), when given.
    """
    members: list[LightSet] = [LightSet("empty", (EMPTY,) * MAX_LIGHTS, "an outdoor object's set (8 × −1): ambient only")]
    notes: list[str] = []
    if pool.viewer:
        v = int(pool.rows[0])
        at = lights.position[v]
        members.append(LightSet(
            "viewer-x8", (v,) * MAX_LIGHTS,
            f"a read past the light-set buffer's end (zeros): the viewer light {light_name(lights, v)} eight times",
        ))
        centre = at - np.array([0.0, 0.0, PLAYER_BELOW_VIEWER])
        members.append(LightSet(
            "player", _select(pool, lights, centre, PLAYER_RADIUS),
            f"the player's set: centre {_where(centre)} (1.1 m below the viewer light), radius 1 m",
        ))
    else:
        notes.append("viewer-x8 and player left out: no dynamic light is recognised as the viewer light")
    centre, radius = bounding_sphere(positions)
    if np.isfinite(centre).all():
        members.append(LightSet(
            "cell", _select(pool, lights, centre, radius),
            f"the cell's bounding sphere: centre {_where(centre)}, radius {radius:.3f} m",
        ))
    else:
        notes.append("cell left out: no vertex with a finite position")
    for i, row in enumerate(int(r) for r in pool.rows):
        if pool.viewer and i == 0:
            continue
        r = OBJECT_RADIUS_DYNAMIC if lights.is_dynamic[row] else OBJECT_RADIUS_STATIC
        name = light_name(lights, row)
        members.append(LightSet(
            f"object:{name}", _select(pool, lights, lights.position[row], r),
            f"the object bearing {name}: centre {_where(lights.position[row])}, radius {r:g} m",
        ))
    if leak_point is not None:
        centre = np.asarray(leak_point[:3], dtype=np.float64)
        members.append(LightSet(
            "point", _select(pool, lights, centre, leak_point[3]),
            f"the caller's point {_where(centre)}, radius {leak_point[3]:g} m",
        ))
    return tuple(members), tuple(notes)


def own_set(pool: Pool, lights: LightArrays, positions: FloatArray, which: str) -> LightSet:
    """The set the shell binds itself under Fix D-2 (§6): "pool", every pool light (≤ 47);
    "sphere8", ``SelectForObject`` at the cell's bounding sphere (≤ 8)."""
    if which == "pool":
        rows = tuple(int(r) for r in pool.rows[:OWN_SET_LIMIT])
        return LightSet("own:pool", rows, f"the cell's own set: the whole pool ({len(rows)} lights)")
    centre, radius = bounding_sphere(positions)
    return LightSet(
        "own:sphere8", _select(pool, lights, centre, radius) if np.isfinite(centre).all() else (),
        f"the cell's own set: its bounding sphere, centre {_where(centre)}, radius {radius:.3f} m (≤ 8)",
    )


def _fix(options: Options, n: int, default: bool) -> bool:
    value = getattr(options, f"fix_d{n}")
    return default if value is None else bool(value)


def acdream_sets(
    positions: FloatArray, lights: LightArrays, options: Options, defaults: tuple[bool, bool, bool, bool],
) -> tuple[tuple[LightSet, ...], tuple[str, ...], tuple[bool, bool, bool, bool]]:
    """The light sets the shell may read (§6), the members that could not be built, and the
    four Fix D switches resolved: ``options.bound_set`` when imported (§10); else with D-2
    fixed the shell's own set (``own_set``); else the D-2 family (``d2_family``), or the one
    member ``options.leak`` pins."""
    fixes = tuple(_fix(options, n, d) for n, d in zip((1, 2, 3, 4), defaults))
    pool = acdream_pool(lights, options.viewer_light)
    notes: tuple[str, ...] = ()
    if options.bound_set is not None:
        bad = [r for r in options.bound_set if r >= len(lights)]
        if bad:
            raise EngineInputError(f"Options.bound_set names light row {bad[0]}, past the {len(lights)} lights")
        sets: tuple[LightSet, ...] = (LightSet("imported", options.bound_set, "the set acdream bound (imported)"),)
    elif fixes[1]:
        sets = (own_set(pool, lights, positions, options.fixd_set),)
    else:
        sets, notes = d2_family(pool, lights, positions, options.leak_point)
        if options.leak is not None:
            names = [s.name for s in sets]
            if options.leak not in names:
                from aclight.errors import ChoiceError

                raise ChoiceError("D-2 member", options.leak, names)
            sets = (sets[names.index(options.leak)],)
    return sets, notes, fixes  # type: ignore[return-value]


def set_counts(sets: tuple[LightSet, ...], n_lights: int) -> FloatArray:
    """(M, L) how many entries of each set hold light row l."""
    counts = np.zeros((len(sets), n_lights))
    for m, s in enumerate(sets):
        for r in s.entries:
            if r != EMPTY:
                counts[m, r] += 1.0
    return counts


def acdream_model(
    positions: FloatArray, lights: LightArrays, env: Environment, options: Options = DEFAULT_OPTIONS,
    *, name: str = NAME, defaults: tuple[bool, bool, bool, bool] = (False, False, True, False),
    sets: tuple[LightSet, ...] | None = None, fixes: tuple[bool, bool, bool, bool] | None = None,
) -> mo.Model:
    """acdream's shader on the EnvCell shell (§5) as a model: every light of any member's set
    in row order (static: the bake's term with N̂, the wrap in ENVCELL mode, max(0, N̂·D)
    with D-3; dynamic: the hardware term over max(d, 10⁻³); a spot of either kind also passes
    the cone test), each member's light sum weighted by its counts, min(Σ, 1) with Fix D-1,
    the sun with D-4 (when the capture marks it valid), then min(lit, 1)."""
    if sets is None or fixes is None:
        sets, _, fixes = acdream_sets(positions, lights, options, defaults)
    fix_d1, _, fix_d3, fix_d4 = fixes
    counts = set_counts(sets, len(lights))
    used_rows = np.flatnonzero(counts.any(axis=0))
    rows = used_rows[lights.type[used_rows] != LIGHT_DIRECTIONAL].astype(np.int64)
    dynamic = lights.is_dynamic[rows]
    form = np.where(dynamic, mo.FORM_HARDWARE_POINT, mo.FORM_BAKE_POINT)
    ambient = ph.ambient_byte(env.ambient) if options.ambient_byte else env.ambient
    sun = (env.sunlight, env.sunlight_color) if (not fix_d4 and env.sunlight_valid) else None
    return mo.build(
        name, [(rows, form, False, True, 1.0)], lights=lights, weights_of=lambda r: counts[:, r],
        cone=lights.type[rows] == LIGHT_SPOT, wrap=np.full(rows.size, fix_d3),
        min_distance=np.where(dynamic, ph.DYNAMIC_MIN_DISTANCE, 0.0),
        members=tuple(s.name for s in sets), sources=tuple(s.source for s in sets),
        cap=mo.CAP_MIN1 if fix_d1 else None, quantize=False, ambient=np.asarray(ambient, np.float64),
        sun=sun, ambient_first=True, final=mo.FINAL_MIN1, zero_normal_nan=True,
    )


def acdream_lighting(
    vertices: VertexArrays,
    lights: LightArrays,
    env: Environment,
    options: Options,
    *,
    name: str,
    defaults: tuple[bool, bool, bool, bool],
) -> EngineResult:
    """acdream's vertex shader on the EnvCell shell (§5), Fix D's four parts switchable (§6).

    Per vertex, with N̂ = normalize(N), A the ambient, S the light set (entries −1 skipped,
    a light entered twice summed twice):

        lit = A + sun + Σ_{k∈S} p_k              (D-1: the sum is not clamped)
        lit = A + sun + min(Σ_{k∈S} p_k, 1)       (D-1 fixed)
        on screen: min(interpolated lit, 1) per fragment (§8)

    p_k: see ``acdream_model``. S: see ``acdream_sets``; with the D-2 family every member is
    evaluated.

    A zero normal makes N̂ undefined: that vertex's lit and colour are NaN (reported in
    the diagnostics, never replaced). Choices where §5 is silent: terms are taken in
    landblock space (they are rigid-invariant, so this changes only rounding) and summed in
    row order, each times its count; a dynamic light exactly on a vertex adds 0 (its
    direction is undefined) and is counted; A is the captured ambient as a float uniform
    (``options.ambient_byte`` rounds it).
    """
    positions = vertices.positions
    sets, notes, fixes = acdream_sets(positions, lights, options, defaults)
    fix_d1, fix_d2 = fixes[0], fixes[1]
    model = acdream_model(positions, lights, env, options, name=name, sets=sets, fixes=fixes)
    t = vertices.transform
    fr = mo.frames_of(positions, vertices.normals, t.rotation, t.origin)
    d = mo.dense(model, lights, fr, t.rotation, t.origin)
    undefined = fr.zero | ~fr.finite
    counts = set_counts(sets, len(lights))

    n = len(positions)
    terms = np.zeros((n, len(lights), 3))
    terms[:, model.rows] = np.transpose(d.terms, (2, 1, 0))
    with np.errstate(invalid="ignore"):
        terms[undefined] = np.nan
    light_sums = np.transpose(d.sums, (0, 2, 1)).copy()
    used = d.used.copy()
    lits = d.total
    sun = mo.sun_of(model, fr)
    sun[undefined] = np.nan

    first = sets[0]
    lit = lits[0].copy()
    color = np.minimum(lit, 1.0)
    order = [r for r in dict.fromkeys(first.entries) if r != EMPTY]
    family = None
    if not fix_d2 and options.bound_set is None and options.leak is None:
        family = LightSetFamily(
            bug="D-2", members=tuple(s.name for s in sets), sources=tuple(s.source for s in sets),
            counts=counts, lit=np.array(lits), terms=terms, notes=notes,
        )
    leak_point = None
    if first.name == "point" and options.leak_point is not None:
        leak_point = np.asarray(options.leak_point[:3])
    return EngineResult(
        engine=name,
        color=color,
        total=lit,
        lit=lit,
        fragment_clamp=True,
        contributions=counts[0][None, :, None] * terms,
        in_light_sum=counts[0] > 0,
        light_sum=light_sums[0],
        light_sum_used=used[0].copy(),
        light_sum_cap="min(Σp, 1) per vertex (Fix D-1)" if fix_d1 else None,
        ambient_term=model.ambient,
        sun_term=sun,
        light_set=np.array(order, dtype=np.int64),
        diagnostics=VertexDiagnostics(fr.zero, d.d_zero, ~fr.finite, np.isnan(color).any(axis=1)),
        ignored_lights=np.zeros(0, dtype=np.int64),
        leak_point=leak_point,
        leak_source=None if fix_d2 and options.bound_set is None else first.source,
        light_set_name=first.name,
        family=family,
    )


def acdream(
    vertices: VertexArrays, lights: LightArrays, env: Environment, options: Options = DEFAULT_OPTIONS
) -> EngineResult:
    """acdream before Fix D (§6): D-1 (the light sum is not clamped on its own; only the
    fragment clamp runs, after interpolation), D-2 (the shell reads another draw's light
    set: the whole family, or ``options.leak``) and D-4 (the shell takes the sun when the
    capture marks it valid); D-3 off by default (§6 model choice: the wrap was ported
    before Fix D). ``options.fix_d1`` .. ``fix_d4`` switch each part on or off."""
    return acdream_lighting(vertices, lights, env, options, name=NAME, defaults=(False, False, True, False))
