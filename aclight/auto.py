"""``auto``: the cheapest evaluation method that is still right for a scene.

    from aclight.auto import choose
    choice = choose(scene, options, tolerance_steps=0.5)
    color = choice.run(scene, options)

A method is *eligible* when its error bound against ``exact`` (in 8-bit steps of a colour
channel, per vertex) is within the tolerance; among the eligible ones ``auto`` takes the one
its cost model says is fastest. Every fact it uses is cheap to check, far cheaper than the
evaluation itself:

- how many lights can reach each cell (a light's range sphere against the cell's box), and
  so how many light-vertex pairs ``culled`` has to evaluate at most;
- how many lights acdream's selection would see around each cell (its bounding sphere):
  where no cell has more than 8, ``select8`` keeps every light that reaches and so equals
  ``exact`` (unless a cell's sphere misses a directional light, which retail adds to every
  vertex, or holds a dynamic light past the 8th, which retail gives no slot);
- nothing about plain ``float32``, which promises no bound (``aclight stability``: a vertex
  exactly on a light, or one ulp inside a hardware light's range, is off by a whole term,
  and a byte boundary flips a step); ``float32-checked`` recomputes exactly those vertices,
  so its bound is float32's rounding of the rest, ``F32_CHECKED_STEPS`` = 0.1 of a step.

``wall-centre`` is never eligible: one sample a wall has no error bound that a cheap check
could give (a torch 0.3 m from a 6 m wall lights one corner and not the other).

Pure: no I/O, no printing. The choice and its reasons are data (``Choice``).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from aclight.engines.base import (
    BAKE_RANGE_PER_FALLOFF,
    DEFAULT_OPTIONS,
    HARDWARE_RANGE_PER_FALLOFF,
    LIGHT_DIRECTIONAL,
    MAX_LIGHTS,
    LightArrays,
    Options,
)
from aclight.errors import AclightError, EngineStageError, UsageError

if TYPE_CHECKING:
    from aclight.scenegen import SceneArrays

# aclight.methods and aclight.scenegen are imported where they are used: eval and diff on a
# scene of a few thousand pairs take exact without them, and start-up is most of their time.

DEFAULT_TOLERANCE_STEPS = 0.5
"""Half an 8-bit step: no stored or displayed byte can differ from exact's."""

REDO_SHARE = 0.15
"""The share of vertices ``float32-checked`` recomputes in float64, for its cost estimate
(about 10% on the spread scene, 25% on the town, whose walls sit at many byte boundaries)."""

SMALL_SCENE_PAIRS = 200_000
"""Below this many light-vertex pairs, every method takes milliseconds: choose without
computing any fact. ``exact``, unless ``culled``'s compiled kernel is already loaded in the
process (then it costs less whatever the count); loading it (numba's import) would cost
more than the whole evaluation (``aclight diff`` on the hall starts in well under 0.5 s)."""

# Cost model, seconds = overhead + per_unit · units, fitted to `aclight bench` on the
# generated scenes (see COST_UNITS for the units). Only the ratios between methods matter
# for the choice; a faster or slower machine scales them alike.
COSTS = {
    "exact": (0.002, 6.5e-8),
    "float32": (0.004, 1.6e-8),
    "float32-checked": (0.006, 1.6e-8 + REDO_SHARE * 6.5e-8),
    "culled": (0.015, 1.6e-7),
    "select8": (0.006, 2.0e-8),
}
COMPILED_CULLED_COST = (0.001, 1.5e-8)
"""``culled`` with its compiled kernel (numba): per pair within range of its cell, measured
on the town and dungeon with ``aclight bench`` (13 ms for 7e5 such pairs on the town).
Used in place of ``COSTS["culled"]`` (the numpy path) when numba is there."""
COST_UNITS = {
    "exact": "every light-vertex pair",
    "float32": "every light-vertex pair",
    "float32-checked": "every light-vertex pair (float32) + a share of them again (float64)",
    "culled": "pairs whose light reaches the cell's box",
    "select8": "vertex × min(8, lights in the cell's sphere)",
}


class AutoError(EngineStageError):
    """A tolerance that no method can meet or that is not a number."""


class MethodUnavailable(UsageError):
    """A method asked for an engine it does not serve (``Method.engines``): a choice the
    user made (exit 2)."""


@dataclass(frozen=True)
class SceneFacts:
    """What ``auto`` checks about a scene before choosing.

    vertices, lights, cells : sizes (lights: the static pool and the first 8 dynamic).
    dense_pairs             : vertices × lights.
    reachable_pairs         : Σ over cells of vertices × lights whose range sphere meets the
                              cell's box (None when not computed: a small scene).
    max_reaching            : the most lights reaching one cell.
    max_selected            : the most lights in one cell's selection sphere (§5; the whole
                              pool, as selection sees it).
    cells_checked           : the cells the per-cell facts were taken on (all, or a sample of
                              ``FACT_SAMPLE_CELLS`` that already rules select8 out: then the
                              pairs are scaled up from it and the maxima are the sample's).
    select_misses           : cells whose selection differs from retail's lights whatever
                              the count: the sphere misses a directional light (retail adds
                              it everywhere) or holds a dynamic light past the 8th (no slot
                              in retail, one in the selection).
    quantize                : the bake is stored as bytes.
    """

    vertices: int
    lights: int
    cells: int
    dense_pairs: int
    reachable_pairs: int | None = None
    max_reaching: int | None = None
    max_selected: int | None = None
    select_misses: int | None = None
    quantize: bool = True
    cells_checked: int | None = None


@dataclass(frozen=True)
class Choice:
    """What ``auto`` chose, for which scene, and why.

    method     : the registered method it runs.
    tolerance  : the tolerance it met, 8-bit steps.
    bounds     : each method's error bound, steps (inf: no bound it can promise).
    estimates  : each eligible method's estimated seconds.
    reasons    : one line a method: why it was or was not taken.
    engine     : the engine it was chosen for.
    """

    method: str
    tolerance: float
    facts: SceneFacts
    bounds: dict[str, float] = field(default_factory=dict)
    estimates: dict[str, float] = field(default_factory=dict)
    reasons: tuple[str, ...] = ()

    engine: str = "retail"

    def run(self, scene: SceneArrays, options: Options = DEFAULT_OPTIONS) -> np.ndarray:
        """The chosen method's colours (V, 3) for the engine it was chosen for."""
        from aclight.methods import METHODS

        return METHODS[self.method](scene, options, self.engine)

    def evaluate(self, scene: SceneArrays, options: Options = DEFAULT_OPTIONS):
        """The chosen method's ``SceneResult`` for the engine it was chosen for."""
        from aclight.methods import METHODS

        return METHODS[self.method].evaluate(scene, options, self.engine)


def _reach(lights: LightArrays) -> tuple[np.ndarray, np.ndarray]:
    """Rows and ranges (m) of the lights retail evaluates: every static light (bake, 1.3·F)
    and the first 8 dynamic lights in capture order (hardware, 1.5·F)."""
    dynamic = np.flatnonzero(lights.is_dynamic)[:MAX_LIGHTS]
    rows = np.concatenate([np.flatnonzero(~lights.is_dynamic), dynamic])
    factor = np.where(lights.is_dynamic[rows], HARDWARE_RANGE_PER_FALLOFF, BAKE_RANGE_PER_FALLOFF)
    return rows, factor * lights.falloff[rows]


def _cell_boxes(scene: SceneArrays, cells: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The landblock-space box of the finite vertices (3, n) lo and hi of each of ``cells``
    (None: every cell). Axis by axis on contiguous rows: one pass over their vertices."""
    counts = np.diff(scene.vertex_start)
    positions = scene.positions
    if cells is None:
        cells = np.arange(scene.n_cells)
    else:  # the rows of those cells alone, cell after cell
        counts = counts[cells]
        start = scene.vertex_start
        positions = np.concatenate([positions[start[c] : start[c + 1]] for c in cells.tolist()])
    nonempty = counts > 0
    starts = (np.cumsum(counts) - counts)[nonempty]
    lo = np.full((3, cells.size), np.inf)
    hi = np.full((3, cells.size), -np.inf)
    for k in range(3):
        axis = np.ascontiguousarray(positions[:, k])
        if not np.isfinite(axis).all():
            finite = np.isfinite(positions).all(axis=1)
            low, high = np.where(finite, axis, np.inf), np.where(finite, axis, -np.inf)
        else:
            low = high = axis
        if starts.size:
            lo[k, nonempty] = np.minimum.reduceat(low, starts)
            hi[k, nonempty] = np.maximum.reduceat(high, starts)
    return lo, hi


FACT_SAMPLE_CELLS = 64
"""On a scene of more cells, the per-cell facts are first taken on this many cells spread
over it: when they already show a cell that rules ``select8`` out (the one fact that must
hold for every cell), the reachable pairs are scaled up from the sample (an estimate for
the cost model only) instead of computed for every cell."""

FIRST_SAMPLE_CELLS = 4
"""A first, smaller sample, taken when the reachable pairs cannot change the choice: when
``culled`` costs no more than any dense method whatever the count (its compiled kernel:
less overhead and less a pair, over no more pairs), only ``select8`` can beat it, and one
cell that rules ``select8`` out decides. On the town this is most of what ``choose`` costs
against an 8 ms evaluation."""


def _pairs_decide_nothing() -> bool:
    """Whether ``culled``'s estimate is at most every dense method's for any scene."""
    overhead, per_unit = cost_of("culled")
    return all(overhead <= COSTS[m][0] and per_unit <= COSTS[m][1]
               for m in ("exact", "float32", "float32-checked"))


def _spread(n_cells: int, size: int) -> np.ndarray:
    return np.unique(np.linspace(0, n_cells - 1, size).round().astype(np.int64))


def _light_facts(scene: SceneArrays, rows: np.ndarray, reach: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                 cells: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each cell of ``cells`` (boxes ``lo``, ``hi``, ``_cell_boxes``): how many lights of
    ``rows`` reach its box, how many lights of the pool its selection sphere holds (§5), and
    whether that selection differs from retail's lights whatever the count. Cells × lights
    tests on (axes, cells, lights) arrays, in chunks of cells."""
    lights = scene.lights
    lp = lights.position[rows].T  # (3, L) the lights retail evaluates
    reach2 = reach * reach
    # selection spheres (§5) over the whole pool, as selection sees it
    pool_reach = np.where(lights.is_dynamic, HARDWARE_RANGE_PER_FALLOFF, BAKE_RANGE_PER_FALLOFF) * lights.falloff
    pool = lights.position.T
    slot_rank = np.cumsum(lights.is_dynamic) - 1
    past_slots = lights.is_dynamic & (slot_rank >= MAX_LIGHTS)  # in no retail slot
    # a directional light (static, or in one of the 8 slots) lights every vertex in retail
    directional = (lights.type == LIGHT_DIRECTIONAL) & ~past_slots
    any_past, any_directional = bool(past_slots.any()), bool(directional.any())
    centre = (lo + hi) / 2.0
    radius = np.sqrt(((hi - lo) ** 2).sum(axis=0)) / 2.0
    n = cells.size
    reaching = np.zeros(n, np.int64)
    selected = np.zeros(n, np.int64)
    misses = np.zeros(n, bool)
    chunk = max(1, 1_000_000 // max(1, 3 * len(lights)))  # bounds the (3, cells, lights) temporaries
    with np.errstate(invalid="ignore"):
        for s in range(0, n, chunk):
            e = min(n, s + chunk)
            # all three axes at once (a few calls, not a few a axis: a sample is a few cells)
            # the way out of the box along each axis: at most one side is positive (lo <= hi)
            gap = np.maximum(lo[:, s:e, None] - lp[:, None, :], lp[:, None, :] - hi[:, s:e, None])
            np.maximum(gap, 0.0, out=gap)
            gap *= gap
            box2 = gap[0] + gap[1] + gap[2]
            off = pool[:, None, :] - centre[:, s:e, None]
            off *= off
            ctr2 = off[0] + off[1] + off[2]
            reaching[s:e] = (box2 < reach2[None, :]).sum(axis=1)
            limit = pool_reach[None, :] + radius[s:e, None]
            inside = ctr2 < limit * limit
            selected[s:e] = inside.sum(axis=1)
            if any_past:
                misses[s:e] |= (inside & past_slots[None, :]).any(axis=1)
            if any_directional:
                misses[s:e] |= (~inside & directional[None, :]).any(axis=1)
    return reaching, selected, misses


def scene_facts(scene: SceneArrays, options: Options = DEFAULT_OPTIONS, full: bool = True) -> SceneFacts:
    """The facts ``choose`` uses; with ``full`` False only the sizes (no per-cell work)."""
    dynamic = int(np.count_nonzero(scene.lights.is_dynamic))
    n_lights = len(scene.lights.is_dynamic) - dynamic + min(dynamic, MAX_LIGHTS)  # as _reach's rows
    base = SceneFacts(
        vertices=scene.n_vertices, lights=n_lights, cells=scene.n_cells,
        dense_pairs=scene.n_vertices * n_lights, quantize=options.quantize,
    )
    if not full or n_lights == 0 or scene.n_cells == 0:
        return base
    rows, reach = _reach(scene.lights)
    counts = np.diff(scene.vertex_start)
    sizes = [n for n, wanted in ((FIRST_SAMPLE_CELLS, _pairs_decide_nothing()), (FACT_SAMPLE_CELLS, True))
             if wanted and n < scene.n_cells]
    sampled = False
    for size in sizes:
        cells = _spread(scene.n_cells, size)
        lo, hi = _cell_boxes(scene, cells)
        reaching, selected, misses = _light_facts(scene, rows, reach, lo, hi, cells)
        if selected.max() > MAX_LIGHTS or misses.any():
            sampled = True  # the sample rules select8 out: the pairs are scaled up from it
            break
    if not sampled:  # no sample could rule select8 out: every cell must be checked
        cells = np.arange(scene.n_cells)
        lo, hi = _cell_boxes(scene)
        reaching, selected, misses = _light_facts(scene, rows, reach, lo, hi, cells)
    pairs = float((counts[cells] * reaching).sum())
    if sampled:
        pairs *= counts.sum() / max(1, counts[cells].sum())
    return SceneFacts(
        vertices=base.vertices, lights=base.lights, cells=base.cells, dense_pairs=base.dense_pairs,
        reachable_pairs=int(round(pairs)), max_reaching=int(reaching.max()),
        max_selected=int(selected.max()), select_misses=int(misses.sum()), quantize=options.quantize,
        cells_checked=int(cells.size),
    )


def _units(facts: SceneFacts, method: str, scene: SceneArrays | None = None) -> float:
    if method in ("exact", "float32", "float32-checked"):
        return float(facts.dense_pairs)
    if method == "culled":
        return float(facts.reachable_pairs if facts.reachable_pairs is not None else facts.dense_pairs)
    if method == "select8":
        return float(facts.vertices * min(MAX_LIGHTS, facts.max_selected or MAX_LIGHTS))
    raise KeyError(method)


def cost_of(method: str) -> tuple[float, float]:
    """(overhead s, s per unit) of a method: ``COSTS``, with ``COMPILED_CULLED_COST`` for
    culled when its compiled kernel is there."""
    if method == "culled":
        from aclight.methods import use_compiled

        if use_compiled():
            return COMPILED_CULLED_COST
    return COSTS[method]


def estimate_seconds(facts: SceneFacts, method: str) -> float:
    """The cost model's seconds for one method on a scene with these facts."""
    overhead, per_unit = cost_of(method)
    return overhead + per_unit * _units(facts, method)


def _f32_checked_steps() -> float:
    from aclight.methods import F32_CHECKED_STEPS

    return F32_CHECKED_STEPS


def bounds(facts: SceneFacts, engine: str = "retail") -> dict[str, float]:
    """Each method's error bound against the engine's exact result, 8-bit steps per channel
    per vertex, for the methods that serve ``engine``."""
    from aclight.methods import METHODS

    select8 = (0.0 if facts.max_selected is not None and facts.max_selected <= MAX_LIGHTS
               and facts.select_misses == 0 else float("inf"))
    every = {
        "exact": 0.0,
        "culled": 0.0,
        # plain float32 promises nothing a cheap check can see: a vertex exactly on a light
        # (retail: dark) or at a hardware light's range edge (a jump) is off by a whole term
        "float32": float("inf"),
        "float32-checked": _f32_checked_steps(),
        "select8": select8,
        "wall-centre": float("inf"),
    }
    return {m: b for m, b in every.items() if METHODS[m].serves(engine)}


def _kernel_loaded() -> bool:
    """Whether ``culled``'s compiled kernel is loaded in this process already (asked without
    loading it)."""
    kernels = sys.modules.get("aclight.kernels")
    return kernels is not None and "kernel" in kernels._STATE and kernels.available()


def _small_choice(facts: SceneFacts, tolerance_steps: float, engine: str = "retail", evaluated: bool = False) -> Choice:
    """For a scene of at most ``SMALL_SCENE_PAIRS`` pairs: ``culled`` when its compiled kernel
    is loaded already and costs no more than a dense method whatever the count, else
    ``exact`` (always when the engines' own, exact, evaluation is at hand: ``evaluated``);
    and why."""
    small = f"{facts.dense_pairs:,} pairs, at most {SMALL_SCENE_PAIRS:,}"
    if not evaluated and _kernel_loaded() and _pairs_decide_nothing():
        method, why = "culled", (f"culled: {small}, and its compiled kernel is loaded in this process:"
                                 " it costs less than exact whatever the pairs")
    else:
        method, why = "exact", f"exact: {small}: no other method can save what checking the scene would cost"
    return Choice(method, tolerance_steps, facts, {method: 0.0}, {method: estimate_seconds(facts, method)},
                  (why,), engine)


def choose(
    scene: SceneArrays, options: Options = DEFAULT_OPTIONS, tolerance_steps: float = DEFAULT_TOLERANCE_STEPS,
    engine: str = "retail",
) -> Choice:
    """The cheapest method serving ``engine`` whose bound is within ``tolerance_steps``
    (8-bit steps)."""
    if not (isinstance(tolerance_steps, (int, float)) and tolerance_steps >= 0):
        raise AutoError(f"auto's tolerance must be a number of 8-bit steps ≥ 0; got {tolerance_steps!r}")
    small = scene.n_vertices * len(scene.lights) <= SMALL_SCENE_PAIRS
    facts = scene_facts(scene, options, full=not small)
    if small:
        return _small_choice(facts, tolerance_steps, engine)
    bound = bounds(facts, engine)
    estimates = {m: estimate_seconds(facts, m) for m in COSTS if m in bound and bound[m] <= tolerance_steps}
    best = min(estimates, key=estimates.__getitem__)
    reasons = []
    from aclight.methods import METHODS

    for m in (name for name in METHODS if name in bound):
        if m == best:
            why = f"chosen: bound {bound[m]:g} steps, estimated {estimates[m] * 1e3:.1f} ms"
        elif m not in estimates:  # over the tolerance, or no cost model (wall-centre)
            why = f"bound {bound[m]:g} steps > tolerance {tolerance_steps:g}"
            if m == "select8" and facts.select_misses:
                why += (f" ({facts.select_misses} cells whose light set is not retail's: a directional"
                        " light outside the sphere or a dynamic light past the 8th)")
            elif m == "select8":
                why += f" ({facts.max_selected} lights around one cell, more than {MAX_LIGHTS})"
            elif m == "float32":
                why = ("no bound: a vertex on a light or at a hardware range edge is off by a whole"
                       " term (float32-checked recomputes those)")
            elif m == "wall-centre":
                why = "no bound a cheap check can give (one sample a wall)"
        else:
            why = f"slower: estimated {estimates[m] * 1e3:.1f} ms"
        reasons.append(f"{m}: {why}")
    if facts.reachable_pairs is not None:
        reasons.append(
            f"facts: {facts.vertices:,} vertices × {facts.lights} lights = {facts.dense_pairs:,} pairs,"
            f" {facts.reachable_pairs:,} within range of their cell ({facts.reachable_pairs / max(1, facts.dense_pairs):.1%}),"
            f" up to {facts.max_reaching} lights reach one cell"
            + (f" (facts from {facts.cells_checked} of {facts.cells} cells)"
               if facts.cells_checked is not None and facts.cells_checked < facts.cells else "")
        )
    return Choice(best, tolerance_steps, facts, bound, estimates, tuple(reasons), engine)


def auto_color(scene: SceneArrays, options: Options = DEFAULT_OPTIONS, engine: str = "retail") -> np.ndarray:
    """``choose`` at the default tolerance, then run it: the ``auto`` method."""
    return choose(scene, options, engine=engine).run(scene, options)


# ----------------------------------------------------------------------------- eval and diff


def frame_scene(evaluation) -> tuple[SceneArrays, list[tuple[int, int]]]:
    """The evaluated cells of a ``FrameEvaluation`` as one scene, and each cell's vertex
    rows (start, stop) in it, in the evaluation's cell order."""
    from aclight.scenegen import from_cells

    cells = evaluation.cells
    scene = from_cells(f"frame {evaluation.frame.index}", "the evaluated cells of one frame",
                       [c.cell for c in cells], [c.vertices for c in cells],
                       evaluation.lights.lights, evaluation.environment)
    start = scene.vertex_start
    return scene, [(int(a), int(b)) for a, b in zip(start[:-1], start[1:])]


def apply_method(evaluation, method: str = "auto", tolerance_steps: float = DEFAULT_TOLERANCE_STEPS):
    """The evaluation with every engine's vertex results computed by ``method`` (``auto``:
    ``choose``, per engine), and each wall's brightness taken again from them. Each engine's
    ``color`` and ``total`` (and acdream's ``lit`` and D-2 family ``lit``) are the method's,
    so color is still the final clamp of total; the decomposition (``contributions``,
    ``light_sum``, what ``explain`` reads) stays the engine's own dense evaluation, and
    ``EngineResult.method`` names the method. An engine the method does not serve raises
    :class:`MethodUnavailable` before anything is computed. ``exact`` is the engines
    themselves: nothing is recomputed.

    Returns (evaluation, choice): the choice for the first engine the method served (retail
    when it was evaluated)."""
    import dataclasses

    from aclight.engines import ENGINES
    from aclight.evaluate import cell_brightness

    engines = [e for e in evaluation.engines if e in ENGINES]
    if method not in ("auto", "exact"):
        from aclight.methods import get_method

        chosen = get_method(method)
        refused = [e for e in engines if not chosen.serves(e)]
        if refused:
            from aclight.methods import methods_for

            raise MethodUnavailable(
                f"--method {method} cannot evaluate engine {refused[0]}: {chosen.why_not}"
                f" (it serves {', '.join(chosen.engines or ())}; for {refused[0]}: auto,"
                f" {', '.join(methods_for(refused[0]))})")
    pool = evaluation.lights.lights
    vertices = sum(len(c.vertices) for c in evaluation.cells)
    lights = int(_reach(pool)[0].size)
    facts = SceneFacts(vertices=vertices, lights=lights, cells=len(evaluation.cells),
                       dense_pairs=vertices * lights, quantize=evaluation.options.quantize)
    first = "retail" if "retail" in engines else (engines[0] if engines else "retail")
    if method in ("auto", "exact") and (method == "exact" or vertices * len(pool) <= SMALL_SCENE_PAIRS):
        # the engines themselves are exact: nothing to build or recompute (as choose would say)
        if method == "auto":
            return evaluation, _small_choice(facts, tolerance_steps, first, evaluated=True)
        return evaluation, Choice("exact", tolerance_steps, facts, reasons=("exact: asked for with --method",),
                                  engine=first)
    scene, spans = frame_scene(evaluation)
    choices = {}
    for engine in engines:
        if method == "auto":
            choices[engine] = choose(scene, evaluation.options, tolerance_steps, engine)
        else:
            choices[engine] = Choice(method, tolerance_steps, scene_facts(scene, evaluation.options, full=False),
                                     reasons=(f"{method}: asked for with --method",), engine=engine)
    choice = choices.get(first) or Choice(method, tolerance_steps, facts, engine=first)
    if not evaluation.cells:
        return evaluation, choice
    computed = {e: c.evaluate(scene, evaluation.options) for e, c in choices.items() if c.method != "exact"}
    if not computed:
        return evaluation, choice
    cells = []
    for cell, (s, e) in zip(evaluation.cells, spans):
        results, brightness = dict(cell.results), dict(cell.brightness)
        for engine, got in computed.items():
            results[engine] = with_method(results[engine], got, s, e)
            brightness[engine] = cell_brightness(cell.geometry, results[engine])
        cells.append(dataclasses.replace(cell, results=results, brightness=brightness))
    return dataclasses.replace(evaluation, cells=tuple(cells)), choice


def with_method(result, got, start: int, stop: int):
    """An ``EngineResult`` with its vertex results from a method's ``SceneResult`` (rows
    start:stop): color, total, acdream's lit and its D-2 family's lit (members matched by
    name), and ``method`` set."""
    import dataclasses

    total = np.ascontiguousarray(got.total[0, start:stop])
    color = np.ascontiguousarray(got.color[0, start:stop])
    members = got.members
    if result.light_set_name is not None and result.light_set_name in members:
        m = members.index(result.light_set_name)
        total = np.ascontiguousarray(got.total[m, start:stop])
        color = np.ascontiguousarray(got.color[m, start:stop])
    changes = {"color": color, "total": total, "method": got.method}
    if result.lit is not None:
        changes["lit"] = total
    if result.family is not None:
        lit = np.array(result.family.lit)
        for i, name in enumerate(result.family.members):
            if name in members:
                lit[i] = got.total[members.index(name), start:stop]
        changes["family"] = dataclasses.replace(result.family, lit=lit)
    return dataclasses.replace(result, **changes)
