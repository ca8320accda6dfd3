"""Ways to evaluate any engine's vertex result over a whole scene, in one registry.

    from aclight.methods import get_method
    color = get_method("culled")(scene, options)                    # retail, (V, 3)
    result = get_method("culled").evaluate(scene, options, "acdream-fixd")

An engine is a model (``aclight.engines.model``: which lights, in which form, which cap,
which final clamp); a method is a way to evaluate that model at every vertex of a
``SceneArrays``. ``evaluate`` returns a :class:`SceneResult`: each light-set member's
``total`` (before the engine's final clamp; acdream's ``lit``) and ``color`` (its clamp),
so a method's result keeps its engine's invariants (color = the final clamp of total).

``exact`` evaluates every entry of the model against every vertex, cell by cell in tiles;
``culled`` skips the pairs that cannot reach (per cell, then per block of 32 vertices in
the compiled kernel) and, where a clamp at 1 follows the light sum and no term is negative,
the rest of a vertex's light sum once every channel has reached 1: both give ``exact``'s
bits. ``float32``, ``float32-checked`` and ``select8`` serve the ``retail`` engine only
(``Method.engines``); ``wall-centre`` serves every engine. A vertex whose position or normal
is not finite gets a NaN row in every method (as every engine).

Summation order (a model choice, stated because every exact method must reproduce it bit
for bit): per vertex, the model's entries in order (retail: the static point lights in
capture order, then the static directional lights; the hardware slots likewise), each
member's sum starting from +0.0. A light that cannot reach a vertex adds exactly +0.0, so
skipping it changes no bit.

Section numbers (§n) refer to ``docs/lighting-models.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aclight.engines import ENGINES, get_engine
from aclight.engines import model as mo
from aclight import physics
from aclight.engines.base import DEFAULT_OPTIONS, LightArrays, Options, quaternion_matrix
from aclight.engines.terms import bounding_sphere, select_for_object
from aclight.errors import AclightError, ChoiceError
from aclight.evaluate import clipped_linear_mean, group_triangles, sampled_triangle_mean
from aclight.scenegen import SceneArrays

from .float32 import (
    F32_BAKE_ERROR,
    F32_CHECKED_STEPS,
    F32_EDGE_REL,
    F32_ELEMENTS,
    F32_INTENSITY_LIMIT,
    F32_LIGHT_TILE,
    F32_NEAR_M,
    F32_NEAR_PER_ROOT_I,
    MethodError,
    f32_near_radius,
    float32_checked_color,
    float32_color,
)
from .frames import (
    CULL_MARGIN,
    CellLights,
    LightSplit,
    SceneFrames,
    box_distance2,
    cell_lights,
    cull_radius,
    morton_order,
    scene_frames,
    split_lights,
    subset_lights,
    vertex_subset,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

EXACT_VERTEX_TILE = 512
EXACT_ENTRY_TILE = 256
"""``exact``'s tile: 256 entries × 512 vertices, so a tile's (3, k, n) terms and the dozen
temporaries of a form (~1 MB each) stay near L2 whatever the light count."""

CULL_BLOCK = 64
"""Vertices per culling block of the compiled kernel: a run of a cell's vertices in their
own order (generated and captured meshes list them row by row, so a run is compact enough).
Measured against the C reference, interleaved, medians of 5 (town / dungeon): blocks of 8:
1.05 / 0.78, 32: 0.88 / 0.58, 64: 0.96 / 0.54, 128: 0.96 / 0.66; the pair counts differ
less than the per-block overhead does."""


from aclight.auto import MethodUnavailable  # noqa: E402  (auto imports the methods lazily)


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class SceneResult:
    """An engine's vertex result over a scene, as a method computed it.

    engine, method : registry names.
    members        : (M,) the light-set scenarios (acdream's D-2 family; one otherwise).
    total          : (M, V, 3) before the engine's final clamp (acdream: ``lit``).
    color          : (M, V, 3) the final clamp of ``total`` (NaN rows where undefined).
    """

    engine: str
    method: str
    members: tuple[str, ...]
    total: FloatArray
    color: FloatArray

    def __post_init__(self) -> None:
        for arr in (self.total, self.color):
            arr.setflags(write=False)


def cell_model(engine: str, scene: SceneArrays, c: int, options: Options,
               lights: LightArrays | None = None) -> mo.Model:
    """Engine ``engine``'s model for cell c of the scene (acdream's sets depend on the cell)."""
    s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
    return get_engine(engine).model(scene.positions[s:e], scene.lights if lights is None else lights,
                                    scene.env, options)


def _evaluate(scene: SceneArrays, options: Options, engine: str, method: str, cell_sums, *,
              lights_of=None, fr: SceneFrames | None = None) -> SceneResult:
    """The driver every method shares: per cell, the engine's model, then
    ``cell_sums(model, lights, frames, rotation, origin, rows)`` -> (sums (M, 3, n),
    outside (3, n)) for the cell's finite vertices, then the model's cap and clamps
    (``engines.model.finish``). ``lights_of(c)`` may give a cell its own pool (select8)."""
    get_engine(engine)
    fr = scene_frames(scene) if fr is None else fr
    members: tuple[str, ...] | None = None
    per_cell = []
    for c in range(scene.n_cells):
        s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
        rows = s + np.flatnonzero(fr.finite[s:e])
        lights = scene.lights if lights_of is None else lights_of(c, fr)
        model = cell_model(engine, scene, c, options, lights)
        if members is None and rows.size:
            members = model.members
        per_cell.append((rows, model, lights))
    if members is None:
        members = per_cell[0][1].members if per_cell else (engine,)
    total = np.full((len(members), scene.n_vertices, 3), np.nan)
    color = np.full_like(total, np.nan)
    for c, (rows, model, lights) in enumerate(per_cell):
        if rows.size == 0:
            continue
        cf = fr.cell(rows)
        sums, outside = cell_sums(model, lights, cf, fr.rotations[c], scene.origins[c], rows)
        _, _, t, k = mo.finish(model, np.transpose(sums, (0, 2, 1)), outside.T, cf.finite, cf.zero, cf.un)
        for m, name in enumerate(model.members):
            if name in members:
                j = members.index(name)
                total[j, rows] = t[m]
                color[j, rows] = k[m]
    return SceneResult(engine, method, members, total, color)


def _dense_sums(model: mo.Model, lights: LightArrays, cf: mo.Frames, rotation, origin, entries=None,
                vertex_tile: int = EXACT_VERTEX_TILE, entry_tile: int = EXACT_ENTRY_TILE):
    """Every entry (or those of ``entries``, increasing) against every vertex of cf, in
    tiles, summed in entry order."""
    p = mo.params(model, lights, rotation, origin)
    n = cf.lp.shape[1]
    idx = np.arange(model.rows.size) if entries is None else np.asarray(entries, np.int64)
    sums = np.zeros((model.n_members, 3, n))
    outside = np.zeros((3, n))
    vertex_tile, entry_tile = max(1, int(vertex_tile)), max(1, int(entry_tile))
    for v0 in range(0, n, vertex_tile):
        cols = slice(v0, min(n, v0 + vertex_tile))
        s_view, o_view = sums[:, :, cols], outside[:, cols]
        s_tile, o_tile = np.ascontiguousarray(s_view), np.ascontiguousarray(o_view)
        for e0 in range(0, idx.size, entry_tile):
            part = idx[e0:e0 + entry_tile]
            mo.accumulate(model, mo.terms(model, p, cf, part, cols), part, s_tile, o_tile)
        sums[:, :, cols], outside[:, cols] = s_tile, o_tile
    return sums, outside


# ----------------------------------------------------------------------------- exact


def exact(scene: SceneArrays, options: Options = DEFAULT_OPTIONS, engine: str = "retail", *,
          vertex_tile: int = EXACT_VERTEX_TILE, entry_tile: int = EXACT_ENTRY_TILE) -> SceneResult:
    """The engine's model, every entry against every vertex, cell by cell in tiles of
    ``entry_tile`` × ``vertex_tile`` (never V × L × 3): the engine itself, bit for bit."""
    return _evaluate(scene, options, engine, "exact", lambda model, lights, cf, rot, org, rows: _dense_sums(
        model, lights, cf, rot, org, vertex_tile=vertex_tile, entry_tile=entry_tile))


def exact_color(scene: SceneArrays, options: Options = DEFAULT_OPTIONS, engine: str = "retail", **kw) -> FloatArray:
    """``exact``'s colour of the first member, (V, 3)."""
    return np.array(exact(scene, options, engine, **kw).color[0])


# ----------------------------------------------------------------------------- culled


def reaching_entries(model: mo.Model, p: mo.Params, cf: mo.Frames) -> IntArray:
    """Entries that may reach some vertex of cf: point forms whose range sphere (with
    ``cull_radius``'s margin) meets the vertices' box in the entry's frame, and every
    directional entry. The others add exactly +0.0 to every vertex."""
    keep = ~np.isin(model.form, mo.POINT_FORMS)
    point = np.flatnonzero(~keep)
    if point.size and cf.lp.shape[1]:
        r2 = cull_radius(p.reach[point]) ** 2
        for local in (True, False):
            pick = point[model.cell_frame[point] == local]
            if pick.size == 0:
                continue
            pts = cf.lp if local else cf.pos
            lo, hi = pts.min(axis=1), pts.max(axis=1)
            near = box_distance2(p.position[pick], lo, hi) < r2[np.searchsorted(point, pick)]
            keep[pick[near]] = True
    return np.flatnonzero(keep)


def _culled_numpy(model, lights, cf, rotation, origin, rows):
    p = mo.params(model, lights, rotation, origin)
    return _dense_sums(model, lights, cf, rotation, origin, reaching_entries(model, p, cf))


def use_compiled() -> bool:
    """The compiled kernel is used when numba imports (``ACLIGHT_NO_NUMBA=1`` turns it off,
    to measure or test the numpy path)."""
    from aclight import kernels

    return kernels.available()


def culled(scene: SceneArrays, options: Options = DEFAULT_OPTIONS, engine: str = "retail", *,
           compiled: bool | None = None, block: int = CULL_BLOCK, stats: NDArray[np.int64] | None = None
           ) -> SceneResult:
    """``exact``'s bits, with only the pairs that can reach: per cell, the entries whose
    range meets the cell's box; compiled (``aclight.kernels``), then per block of ``block``
    consecutive vertices: retail's blocks take each light over the whole block with no
    branch (vector instructions), the others screen each pair by distance and stop a
    vertex's light sum once every channel reached 1 where a clamp at 1 follows and no term
    is negative. ``compiled`` None: the compiled kernel
    when numba is there, else numpy (the same bits). ``stats`` (2,) int64: the compiled
    kernel adds the pairs it evaluated (whose gate passed) and the others it visited."""
    if compiled is None:
        compiled = use_compiled()
    if not compiled:
        return _evaluate(scene, options, engine, "culled", _culled_numpy)
    from aclight import kernels

    eng = get_engine(engine)
    starts = scene.vertex_start
    rotations = np.stack([quaternion_matrix(*q) for q in scene.rotations]) if scene.n_cells else np.zeros((0, 3, 3))

    def run(model: mo.Model, lo: int, hi: int, cells: slice):
        p = mo.params(model, scene.lights, None, None)
        n_cells = cells.stop - cells.start
        e = model.rows.size
        return kernels.scene_results(
            model, p, scene.positions[lo:hi], scene.normals[lo:hi], starts[cells.start:cells.stop + 1] - lo,
            rotations[cells], scene.origins[cells], np.arange(e), np.zeros(n_cells, np.int64),
            np.full(n_cells, e, np.int64), block=block, stats=stats,
            saturating=model.saturating and mo.light_terms_nonneg(model, scene.lights))

    if not eng.per_cell:
        model = eng.model(scene.positions[:0], scene.lights, scene.env, options)
        total, color = run(model, 0, scene.n_vertices, slice(0, scene.n_cells))
        return SceneResult(engine, "culled", model.members, total, color)
    members: tuple[str, ...] | None = None
    parts = []
    for c in range(scene.n_cells):
        lo, hi = int(starts[c]), int(starts[c + 1])
        if lo == hi:
            continue
        model = cell_model(engine, scene, c, options)
        t, k = run(model, lo, hi, slice(c, c + 1))
        members = members or model.members
        parts.append((lo, hi, model.members, t, k))
    members = members or (engine,)
    total = np.full((len(members), scene.n_vertices, 3), np.nan)
    color = np.full_like(total, np.nan)
    for lo, hi, names, t, k in parts:
        for m, name in enumerate(names):
            if name in members:
                total[members.index(name), lo:hi] = t[m]
                color[members.index(name), lo:hi] = k[m]
    return SceneResult(engine, "culled", members, total, color)


def culled_color(scene: SceneArrays, options: Options = DEFAULT_OPTIONS, engine: str = "retail", **kw) -> FloatArray:
    return np.array(culled(scene, options, engine, **kw).color[0])


# ----------------------------------------------------------------------------- select8, wall-centre


def select8(scene: SceneArrays, options: Options = DEFAULT_OPTIONS, engine: str = "retail") -> SceneResult:
    """acdream's stand-in for retail: per cell, only the ≤ 8 lights ``select_for_object``
    picks for the cell's bounding sphere (§5, §6: centre of the landblock box of its
    vertices, radius half the diagonal), then retail's model with that subset, in capture
    order (its dynamic lights take the hardware slots). Not exact by design: a cell reached
    by more than 8 lights loses the ones farthest from its centre."""
    def lights_of(c: int, fr: SceneFrames) -> LightArrays:
        s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
        centre, radius = bounding_sphere(scene.positions[s:e])
        return subset_lights(scene.lights, np.sort(select_for_object(scene.lights, centre, radius)))

    return _evaluate(scene, options, engine, "select8", lambda model, lights, cf, rot, org, rows: _dense_sums(
        model, lights, cf, rot, org), lights_of=lights_of)


def select8_color(scene: SceneArrays, options: Options = DEFAULT_OPTIONS) -> FloatArray:
    return np.array(select8(scene, options).color[0])


def wall_centre(scene: SceneArrays, options: Options = DEFAULT_OPTIONS, engine: str = "retail") -> SceneResult:
    """One sample a wall: each wall of a cell (``aclight.evaluate.group_triangles``: the
    coplanar, edge-connected triangles of one cell, §8) is lit once by the engine's model,
    at its area-weighted centroid Σ aᵢ·centroidᵢ / Σ aᵢ with its area-weighted mean authored
    normal Σ aᵢ·mean(Nᵢ) / Σ aᵢ (not renormalised: a flat wall of unit normals keeps a unit
    normal, and retail's bake reads the raw length); that result goes to every vertex of the
    wall. A vertex in two walls takes the first wall's; a vertex in no wall (only in
    degenerate triangles, or in none) its own. The model is the cell's own (acdream's sets
    come from the cell's vertices). Not exact: a per-wall flat colour, no gradient."""
    fr = scene_frames(scene)
    ts = scene.triangle_start
    members: tuple[str, ...] | None = None
    results = []
    for c in range(scene.n_cells):
        s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
        if s == e:
            continue
        model = cell_model(engine, scene, c, options)
        if members is None:
            members = model.members
        rot, origin = fr.rotations[c], scene.origins[c]
        tri = scene.triangles[ts[c]:ts[c + 1]] - s
        geometry = group_triangles(fr.lp[:, s:e].T, tri, int(scene.cell_ids[c]))
        owner = np.full(e - s, -1, np.int64)
        centres, normals = [], []
        for w, wall in enumerate(geometry.walls):
            corners = scene.positions[s:e][wall.triangles]  # (T, 3 corners, 3)
            nrm = scene.normals[s:e][wall.triangles]
            area = wall.triangle_areas
            ok = np.isfinite(nrm).all(axis=(1, 2))
            wa = np.where(ok, area, 0.0)
            if wa.sum() <= 0:
                # every triangle touches a non-finite normal: no wall normal to sample with,
                # so the wall's finite vertices take their own results (below), not NaN
                continue
            centres.append((area[:, None] * corners.mean(axis=1)).sum(axis=0) / area.sum())
            tri_n = np.where(ok[:, None], np.nan_to_num(nrm).mean(axis=1), 0.0)
            normals.append((wa[:, None] * tri_n).sum(axis=0) / wa.sum())
            vs = wall.vertex_indices
            owner[vs[owner[vs] < 0]] = len(centres) - 1
        rows = s + np.arange(e - s)
        walled = owner >= 0
        alone = rows[~walled & fr.finite[s:e]]
        k_total = np.full((model.n_members, e - s, 3), np.nan)
        k_color = np.full_like(k_total, np.nan)
        if centres:
            cf = mo.frames_of(np.array(centres), np.array(normals), rot, origin)
            d = mo.dense(model, scene.lights, cf, rot, origin)
            k_total[:, walled] = d.total[:, owner[walled]]
            k_color[:, walled] = d.color[:, owner[walled]]
        if alone.size:
            cf = fr.cell(alone)
            d = mo.dense(model, scene.lights, cf, rot, origin)
            k_total[:, alone - s] = d.total
            k_color[:, alone - s] = d.color
        bad = ~fr.finite[s:e]
        k_total[:, bad] = np.nan
        k_color[:, bad] = np.nan
        results.append((rows, model.members, k_total, k_color))
    members = members or (engine,)
    total = np.full((len(members), scene.n_vertices, 3), np.nan)
    color = np.full_like(total, np.nan)
    for rows, names, t, k in results:
        for m, name in enumerate(names):
            if name in members:
                total[members.index(name), rows] = t[m]
                color[members.index(name), rows] = k[m]
    return SceneResult(engine, "wall-centre", members, total, color)


def wall_centre_color(scene: SceneArrays, options: Options = DEFAULT_OPTIONS) -> FloatArray:
    return np.array(wall_centre(scene, options).color[0])


def _float32_method(name: str, colour_of):
    def evaluate(scene: SceneArrays, options: Options = DEFAULT_OPTIONS, engine: str = "retail") -> SceneResult:
        total = np.full((scene.n_vertices, 3), np.nan)
        color = np.asarray(colour_of(scene, options, total_out=total))
        return SceneResult(engine, name, ("retail",), total[None], color[None])
    return evaluate


# ----------------------------------------------------------------------------- §8 fragment means


def _triangle_values(values: ArrayLike) -> FloatArray:
    f = np.asarray(values, dtype=np.float64)
    if f.ndim != 3 or f.shape[1:] != (3, 3):
        raise MethodError(f"fragment means take (T, 3 vertices, 3 channels) values; got shape {f.shape}")
    return np.swapaxes(f, 1, 2)


def fragment_mean_exact(values: ArrayLike, ceiling: float = 1.0) -> FloatArray:
    """acdream's per-fragment clamp (§8): each triangle's exact mean of min(f, ceiling)
    per channel, f interpolated linearly from its vertices. values (T, 3 vertices,
    3 channels) -> (T, 3). Wraps ``aclight.evaluate.clipped_linear_mean``."""
    return clipped_linear_mean(_triangle_values(values), ceiling)


def fragment_mean_sampled(values: ArrayLike, k: int, ceiling: float | None = 1.0) -> FloatArray:
    """As ``fragment_mean_exact`` over k = n² barycentric grid samples a triangle
    (``aclight.evaluate.sampled_triangle_mean``). values (T, 3, 3) -> (T, 3)."""
    return sampled_triangle_mean(_triangle_values(values), k, ceiling)


# ----------------------------------------------------------------------------- registry


class MethodFunction(Protocol):
    def __call__(self, scene: SceneArrays, options: Options = ..., engine: str = ...) -> SceneResult: ...


@dataclass(frozen=True)
class Method:
    """A registered method.

    name         : registry name.
    function     : ``(SceneArrays, Options, engine) -> SceneResult``.
    summary      : one line for a report.
    exact        : True when it must equal ``exact`` bit for bit (tests hold it to that).
    approximates : what it stands for, and how far it may be from ``exact``.
    engines      : the engines it serves (None: every engine).
    why_not      : for an engine it does not serve, why (one line).
    """

    name: str
    function: MethodFunction
    summary: str
    exact: bool
    approximates: str
    engines: tuple[str, ...] | None = None
    why_not: str = ""

    def serves(self, engine: str) -> bool:
        return self.engines is None or engine in self.engines

    def check(self, engine: str) -> None:
        """A :class:`MethodUnavailable` naming the engines it serves, when not ``engine``."""
        get_engine(engine)
        if not self.serves(engine):
            raise MethodUnavailable(
                f"method {self.name} does not serve engine {engine} ({self.why_not});"
                f" it serves {', '.join(self.engines or ())}; methods for {engine}:"
                f" {', '.join(m.name for m in METHODS.values() if m.serves(engine))}")

    def evaluate(self, scene: SceneArrays, options: Options = DEFAULT_OPTIONS, engine: str = "retail") -> SceneResult:
        self.check(engine)
        return self.function(scene, options, engine)

    def __call__(self, scene: SceneArrays, options: Options = DEFAULT_OPTIONS, engine: str = "retail") -> FloatArray:
        """The first member's colour, (V, 3)."""
        return np.array(self.evaluate(scene, options, engine).color[0])


_RETAIL = ("retail",)
METHODS: dict[str, Method] = {
    "exact": Method(
        "exact", exact,
        "float64, every light against every vertex, cell by cell in tiles", True,
        "the engine's own result, bit for bit",
    ),
    "float32": Method(
        "float32", _float32_method("float32", float32_color),
        "float32, dense, chunk-centred cell-frame coordinates, BLAS distances", False,
        "exact in single precision: within a byte step or two of exact", _RETAIL,
        "its fast bake is retail's §2 rearranged for BLAS",
    ),
    "float32-checked": Method(
        "float32-checked", _float32_method("float32-checked", float32_checked_color),
        "float32, then float64 for the vertices whose byte could differ (and lights within 1 cm)", False,
        "exact's bytes; colours within F32_CHECKED_STEPS (0.1 of a step)", _RETAIL,
        "its checks bound retail's stored byte",
    ),
    "culled": Method(
        "culled", culled,
        "float64, only pairs within range (per cell, per block of 32 vertices compiled), saturated sums stop", True,
        "exact, bit for bit",
    ),
    "select8": Method(
        "select8", select8,
        "acdream's per-cell 8-light set (§5), then retail's formula", False,
        "retail with at most 8 lights a cell: equal where ≤ 8 lights reach, never brighter", _RETAIL,
        "it is itself a different light set, acdream's, for retail's formula",
    ),
    "wall-centre": Method(
        "wall-centre", wall_centre,
        "one exact sample a wall, at its centroid with its mean normal", False,
        "a per-wall flat colour: no gradient across a wall",
    ),
}
"""Every method by registry name."""


def get_method(name: str) -> Method:
    """The method registered as ``name``; a :class:`ChoiceError` naming the valid choices
    (and the closest one) otherwise."""
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        raise ChoiceError("method", str(name), list(METHODS)) from None


def methods_for(engine: str) -> list[str]:
    """The methods that serve ``engine``, in registry order."""
    return [m.name for m in METHODS.values() if m.serves(engine)]


__all__ = [
    "CULL_BLOCK",
    "CULL_MARGIN",
    "ENGINES",
    "F32_BAKE_ERROR",
    "F32_CHECKED_STEPS",
    "F32_EDGE_REL",
    "F32_ELEMENTS",
    "F32_INTENSITY_LIMIT",
    "F32_LIGHT_TILE",
    "F32_NEAR_M",
    "F32_NEAR_PER_ROOT_I",
    "METHODS",
    "CellLights",
    "LightSplit",
    "Method",
    "MethodError",
    "MethodUnavailable",
    "SceneResult",
    "cell_lights",
    "culled",
    "culled_color",
    "exact",
    "exact_color",
    "f32_near_radius",
    "float32_checked_color",
    "float32_color",
    "fragment_mean_exact",
    "fragment_mean_sampled",
    "get_method",
    "methods_for",
    "scene_frames",
    "select8",
    "select8_color",
    "split_lights",
    "vertex_subset",
    "wall_centre",
    "wall_centre_color",
]
