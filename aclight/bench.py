"""Speed figures as data: generated captures, timed in a child process of their own.

Each figure comes from a fresh interpreter (`python -m aclight.bench child ...`) so its peak
memory is the parse's own and not the generator's, and import time is left out of the
clock. Generated captures repeat a few distinct breakpoint hits, each the meeting hall's
pool (38 static torches, 2 dynamic lights) with the viewer light moved.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy is imported where it is used: the parse bench's child must start lean
    import numpy as np
from pathlib import Path

from . import cdbwrite as w
from . import layouts

PARSE_TARGETS_MB_S = {"dt": 100.0, "printf": 200.0}
"""The speed `parse --json` must reach on each text form, on one core."""

PARSE_TARGET_FLOORS_MB_S = {"dt": 359.0, "printf": 543.0}
"""The floor (reading, decoding and splitting the file in Python alone) on the machine and
day each target was set: the target asked for that share of it (dt 28%, records 37%). The
machine's pace drifts from day to day; a share of the floor carries over, MB/s do not."""

PARSE_SMALL_MB = 10.0
"""The small capture of the memory comparison: peak memory on the large one may be at most
PARSE_MEMORY_GROWTH times this one's."""
PARSE_MEMORY_GROWTH = 1.2

PARSE_MODES = ("json", "data")
"""json: `parse --json` to a null device, as a user's pipe gets it; data: the library's
decoded, checked light arrays, as the engines read them."""

VARIANTS = 8
"""Distinct breakpoint hits a generated capture cycles through."""


# -- generated world_lights images -----------------------------------------------------


def _put(mem: dict[int, int], base: int, struct: str, path: str, value: float | int) -> None:
    offset, kind = layouts.leaves(struct)[tuple(path.split("."))]
    mem[base + offset] = w.f32_dword(value) if kind == "f32" else int(value) & 0xFFFFFFFF


def _light(mem, base, pos, color, intensity, falloff, cell, dynamic, index) -> None:
    for k, v in zip("xyz", pos):
        _put(mem, base, "RenderLight", f"info.offset.m_fOrigin.{k}", v)
    for k, v in zip("rgb", color):
        _put(mem, base, "RenderLight", f"info.color.{k}", v)
    _put(mem, base, "RenderLight", "info.offset.qw", 1.0)
    _put(mem, base, "RenderLight", "info.intensity", intensity)
    _put(mem, base, "RenderLight", "info.falloff", falloff)
    _put(mem, base, "RenderLight", "cellID", cell)
    _put(mem, base, "RenderLight", "d3dLightIndex", index)
    _put(mem, base, "RenderLight", "distancesq", sum(c * c for c in pos) % 900.0)
    if dynamic:
        _put(mem, base, "RenderLight", "light.Type", 1)
        for k, v in zip("rgba", (*(c * intensity for c in color), 1.0)):
            _put(mem, base, "RenderLight", f"light.Diffuse.{k}", v)
        for k, v in zip("xyz", (pos[0], pos[2], pos[1])):
            _put(mem, base, "RenderLight", f"light.Position.{k}", v)
        _put(mem, base, "RenderLight", "light.Range", 1.5 * falloff)
        _put(mem, base, "RenderLight", "light.Attenuation1", 1.0)


def world_image(seed: int, n_static: int = 38, n_dynamic: int = 2) -> dict[int, int]:
    """Every dword of `Render::world_lights` for one hit: all zero but what is set."""
    rng = random.Random(seed)
    base = layouts.WORLD_LIGHTS_ADDRESS
    mem = {base + 4 * i: 0 for i in range(layouts.WORLD_LIGHTS_SIZE // 4)}
    for k in "rgb":
        _put(mem, base, "LightParms", f"ambient_color.{k}", 0.2)
    _put(mem, base, "LightParms", "num_static_lights", n_static)
    _put(mem, base, "LightParms", "num_dynamic_lights", n_dynamic)
    orange, cream = (1.0, 0.588, 0.314), (0.980, 0.843, 0.612)
    torch = random.Random(7)  # the torches stay put; only the player moves between hits
    for i in range(n_static):
        pos = (torch.uniform(90, 140), torch.uniform(60, 110), 62.2)
        color = orange if i % 2 else cream
        _light(mem, layouts.slot_address("static", i), pos, color, 100.0,
               torch.choice((3.0, 3.5, 4.0, 4.5, 5.0)), 0xA9B40100 + i // 6, False, -1)
    player = (rng.uniform(100, 125), rng.uniform(75, 95), 60.0)
    for j in range(n_dynamic):
        if j == 0:
            pos, color, intensity, falloff = (*player[:2], 62.0), (1.0, 1.0, 1.0), 2.25, 10.0
        else:
            pos, color, intensity, falloff = (108.1, 87.9, 61.1), (0.784, 0.0, 0.784), 100.0, 6.0
        _light(mem, layouts.slot_address("dynamic", j), pos, color, intensity, falloff,
               0xA9B40100, True, j)
    return mem


def dt_hit(mem: dict[int, int], hit: int) -> str:
    """One breakpoint hit dumped by hand with `dt`, the way a user types it."""
    lines = [w.breakpoint_hit(0), *w.registers(eip=layouts.FUNCTIONS["DrawEnvCell"])]
    lines.append(w.symbol_line("acclient!DrawEnvCell"))
    lines.append(w.disasm(layouts.FUNCTIONS["DrawEnvCell"], b"\x55", "push", "ebp"))
    lines.append(w.prompt(f"dt -r1 acclient!LightParms {layouts.WORLD_LIGHTS_ADDRESS:08x}"))
    lines += w.dt("LightParms", mem, layouts.WORLD_LIGHTS_ADDRESS, 1)
    n_static = mem[layouts.WORLD_LIGHTS_ADDRESS + 0x104]
    n_dynamic = mem[layouts.WORLD_LIGHTS_ADDRESS + 0x35A8]
    for list_name, count in (("static", n_static), ("dynamic", n_dynamic)):
        for slot in range(count):
            address = layouts.slot_address(list_name, slot)
            lines.append(w.prompt(f"dt acclient!RenderLight {address:08x} -r3"))
            lines += w.dt("RenderLight", mem, address, 3)
    lines.append(w.prompt("g"))
    return w.join(lines)


def printf_hit(mem: dict[int, int], hit: int) -> str:
    """One breakpoint hit as world_lights.cdb prints it."""
    base = layouts.WORLD_LIGHTS_ADDRESS
    lines = [w.record_begin("DrawEnvCell")]
    lines += w.records_mem(mem, base, 10)
    lines += w.records_mem(mem, base + 0x104, 1)
    lines += w.records_mem(mem, base + 0x35A8, 1)
    for list_name, count in (("static", mem[base + 0x104]), ("dynamic", mem[base + 0x35A8])):
        for slot in range(count):
            lines += w.records_mem(mem, layouts.slot_address(list_name, slot), 0x37)
    lines.append(w.record_end("DrawEnvCell"))
    return w.join(lines)


FORMS = {"dt": dt_hit, "printf": printf_hit}


def write_capture(path: Path, form: str, size_mb: float) -> int:
    """A capture of at least `size_mb` MB in `form`; returns its size in bytes."""
    render = FORMS[form]
    hits = [render(world_image(seed), seed).encode("cp1252") for seed in range(VARIANTS)]
    header = w.join(w.banner("10.0.22621.2428", "X86") + [w.prompt("g")]).encode("cp1252")
    target = int(size_mb * 1e6)
    written = 0
    with path.open("wb") as out:
        out.write(header)
        written += len(header)
        k = 0
        while written < target:
            out.write(hits[k % VARIANTS])
            written += len(hits[k % VARIANTS])
            k += 1
        out.write(b"quit:\r\n")
    return written + 7


# -- the measured child ------------------------------------------------------------------


def _child(path: str, mode: str) -> dict:
    from .allocator import keep_freed_memory

    keep_freed_memory()  # as the command line does: the figures are what a user gets

    from .parse import open_capture, write_json

    baseline = peak_rss_mb() * 1024
    stream = open_capture(path)
    frames = lights = 0
    started = time.perf_counter()
    if mode == "json":
        with open(os.devnull, "w", encoding="utf-8", buffering=1 << 20) as sink:
            writer = write_json(stream, sink)
        frames, lights = writer.frames_written, writer.lights_written
    else:
        for frame in stream.iter_data():
            frames += 1
            lights += frame.light_count
    seconds = time.perf_counter() - started
    stream.stream.close()
    peak = peak_rss_mb() * 1024
    return {
        "seconds": seconds,
        "floor_seconds": _line_split_seconds(path),
        "frames": frames,
        "lights": lights,
        "diagnostics": len(stream.diagnostics),
        "peak_rss_mb": peak / 1024,
        "baseline_rss_mb": baseline / 1024,
    }


def _line_split_seconds(path: str) -> float:
    """Time to read the file, decode it and split it into lines with Python alone: the floor
    under any line-based parser on this machine, measured in the same process so a reader
    can tell a slow machine from a slow parser."""
    started = time.perf_counter()
    lines = 0
    with open(path, encoding="cp1252", newline="") as f:
        while chunk := f.read(1 << 20):
            lines += len(chunk.split("\n"))
    return time.perf_counter() - started


def _run_child(path: Path, mode: str) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    done = subprocess.run(
        [sys.executable, "-m", "aclight.bench", "child", str(path), mode],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return json.loads(done.stdout)


@dataclass(frozen=True)
class ParseRow:
    form: str
    mode: str  # see PARSE_MODES
    size_mb: float
    seconds: float
    mb_per_s: float
    target_mb_per_s: float
    frames: int
    lights: int
    diagnostics: int
    peak_rss_mb: float
    baseline_rss_mb: float
    floor_mb_per_s: float

    @property
    def ratio(self) -> float:
        return self.mb_per_s / self.target_mb_per_s

    @property
    def floor_share(self) -> float:
        """aclight's speed as a share of reading and splitting the same file, same run."""
        return self.mb_per_s / self.floor_mb_per_s

    @property
    def target_floor_share(self) -> float:
        """The share of the floor the target asked for when it was set."""
        return self.target_mb_per_s / PARSE_TARGET_FLOORS_MB_S[self.form]

    @property
    def paced_ratio(self) -> float:
        """``ratio`` at the machine's pace: the share of the floor reached over the share the
        target asked for. Beside the target, not instead of it."""
        return self.floor_share / self.target_floor_share

    def as_dict(self) -> dict:
        return asdict(self) | {
            "ratio_to_target": self.ratio, "share_of_floor": self.floor_share,
            "target_share_of_floor": self.target_floor_share, "ratio_at_the_floors_pace": self.paced_ratio,
        }


@dataclass(frozen=True)
class MemoryCheck:
    """Peak memory of one form and mode on the small and the large capture."""

    form: str
    mode: str
    small_mb: float
    large_mb: float
    small_peak_mb: float
    large_peak_mb: float
    limit: float = PARSE_MEMORY_GROWTH

    @property
    def growth(self) -> float:
        return self.large_peak_mb / self.small_peak_mb

    @property
    def met(self) -> bool:
        return self.growth <= self.limit

    def as_dict(self) -> dict:
        return asdict(self) | {"growth": self.growth, "met": self.met}


def parse_benchmark(
    forms: list[str], size_mb: float, progress=None, small_mb: float = PARSE_SMALL_MB
) -> list[ParseRow]:
    """MB/s and peak memory for each form and mode, at `small_mb` and at `size_mb`."""
    from .errors import ChoiceError

    for form in forms:
        if form not in FORMS:
            raise ChoiceError("text form", form, list(FORMS))
    rows = []
    sizes = sorted({min(small_mb, size_mb), size_mb})
    with tempfile.TemporaryDirectory(prefix="aclight-bench-") as tmp:
        for form in forms:
            for size in sizes:
                path = Path(tmp) / f"{form}-{size:g}.log"
                nbytes = write_capture(path, form, size)
                for mode in PARSE_MODES:
                    if progress:
                        progress(f"{form} {nbytes / 1e6:.0f} MB ({mode})")
                    got = _run_child(path, mode)
                    rows.append(
                        ParseRow(
                            form=form,
                            mode=mode,
                            size_mb=nbytes / 1e6,
                            seconds=got["seconds"],
                            mb_per_s=nbytes / 1e6 / got["seconds"],
                            target_mb_per_s=PARSE_TARGETS_MB_S[form],
                            frames=got["frames"],
                            lights=got["lights"],
                            diagnostics=got["diagnostics"],
                            peak_rss_mb=got["peak_rss_mb"],
                            baseline_rss_mb=got["baseline_rss_mb"],
                            floor_mb_per_s=nbytes / 1e6 / got["floor_seconds"],
                        )
                    )
                path.unlink()
    return rows


def memory_checks(rows: list[ParseRow]) -> list[MemoryCheck]:
    """Growth of peak memory from the smallest to the largest capture, per form and mode."""
    checks = []
    for form in dict.fromkeys(r.form for r in rows):
        for mode in PARSE_MODES:
            got = sorted((r for r in rows if r.form == form and r.mode == mode), key=lambda r: r.size_mb)
            if len(got) >= 2:
                a, b = got[0], got[-1]
                checks.append(MemoryCheck(form, mode, a.size_mb, b.size_mb, a.peak_rss_mb, b.peak_rss_mb))
    return checks


def _main(argv: list[str]) -> None:
    if len(argv) == 3 and argv[0] == "child":
        print(json.dumps(_child(argv[1], argv[2])))
        return
    raise SystemExit("usage: python -m aclight.bench child FILE json|data")



# -- cold start of a whole command ---------------------------------------------------------

DIFF_TARGET_S = 0.5
"""`aclight diff` on the bundled capture, end to end from a cold start (engines issue)."""


@dataclass(frozen=True)
class ColdStart:
    command: str
    runs: int
    median_s: float
    min_s: float
    max_s: float
    import_median_s: float
    interpreter_median_s: float
    target_s: float

    def as_dict(self) -> dict:
        return asdict(self) | {
            "ratio_to_target": self.median_s / self.target_s,
            "import_share": self.import_median_s / self.median_s,
        }


def _wall(argv: list[str]) -> float:
    # Bytecode is cached as for any installed package (the warm-up run writes it), even
    # where the environment turns caching off.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    started = time.perf_counter()
    subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False, env=env)
    return time.perf_counter() - started


def cold_start(args: list[str], runs: int = 5) -> ColdStart:
    """Median wall time of `python -m aclight ARGS` in fresh processes, of importing the
    CLI alone (the part no command can avoid), and of starting Python to do nothing (the
    machine's floor: on a loaded machine it shows how much of the time is not aclight's)."""
    import statistics

    command = [sys.executable, "-m", "aclight", *args]
    # as the entry point imports it (aclight.__main__): the cyclic collector paused, then frozen
    imports = [sys.executable, "-c", "import gc; gc.disable(); import aclight.cli; gc.freeze()"]
    bare = [sys.executable, "-c", "pass"]
    _wall(command)  # one warm-up run fills the OS file cache, as a user's second run has
    times = [_wall(command) for _ in range(runs)]
    import_times = [_wall(imports) for _ in range(runs)]
    bare_times = [_wall(bare) for _ in range(runs)]
    return ColdStart(
        command="aclight " + " ".join(args),
        runs=runs,
        median_s=statistics.median(times),
        min_s=min(times),
        max_s=max(times),
        import_median_s=statistics.median(import_times),
        interpreter_median_s=statistics.median(bare_times),
        target_s=DIFF_TARGET_S,
    )


# -- methods: speed against accuracy ---------------------------------------------------------

STEP = 1 / 255
"""One 8-bit step: errors are read in it."""

CULLED_TARGET_PAIRS_S = 2.6e8
FLOAT32_TARGET_PAIRS_S = 1.3e8
"""The targets, in pairs/s on this machine: `culled` on the town and dungeon at 2.6e8
dense-equivalent pairs/s (twice a compiled port's all-pairs rate here), `float32` dense at
1.3e8 (within 1.5× of numpy's elementwise ceiling here, about 2e8). The bench prints each as
a ratio, beside the speed-up over exact and numpy's own ceiling measured in the same run."""

AUTO_SLACK = 1.10
"""`auto` may be at most 10% slower than the fastest method within its tolerance."""


@dataclass(frozen=True)
class ErrorStats:
    """Errors against exact, 8-bit steps, largest channel: max, mean, 95th percentile, and
    how many items are non-finite where exact is finite (or the other way)."""

    max: float
    mean: float
    p95: float
    nonfinite: int

    @classmethod
    def of(cls, got: np.ndarray, ref: np.ndarray) -> ErrorStats:
        import numpy as np

        both = np.isfinite(got).all(axis=1) & np.isfinite(ref).all(axis=1)
        mismatch = int((np.isfinite(got).all(axis=1) != np.isfinite(ref).all(axis=1)).sum())
        if not both.any():
            return cls(0.0, 0.0, 0.0, mismatch)
        err = np.abs(got[both] - ref[both]).max(axis=1) / STEP
        return cls(float(err.max()), float(err.mean()), float(np.percentile(err, 95)), mismatch)


@dataclass(frozen=True)
class MethodRow:
    """One method on one scene: its time (median of ``runs``, with min and max), its speed-up
    over exact, its dense-equivalent rate, and its error per vertex and per wall."""

    scene: str
    method: str
    vertices: int
    lights: int
    runs: int
    median_s: float
    min_s: float
    max_s: float
    speedup: float
    pairs_per_s: float
    vertex_error: ErrorStats
    wall_error: ErrorStats
    chosen_by_auto: bool = False
    note: str = ""
    bound_steps: float | None = None
    """The method's error bound on this scene (``aclight.auto.bounds``); None for auto."""
    engine: str = "retail"
    """The engine the method evaluated (its errors are against that engine's exact)."""
    head_to_head: tuple[float, float] | None = None
    """The compiled reference's row: (culled's median, the reference's median), seconds, from
    runs that alternate the two (so that a change of load on the machine hits both alike);
    auto's row: (auto's, the method it should match's)."""
    head_to_head_runs: int | None = None
    """How many alternating runs `head_to_head` is the median of."""

    @property
    def pairs(self) -> int:
        return self.vertices * self.lights

    def as_dict(self) -> dict:
        return asdict(self) | {"pairs": self.pairs}


def scene_walls(scene) -> tuple[np.ndarray, np.ndarray]:
    """(wall of each triangle, triangle areas): the walls of ``evaluate.group_triangles``,
    the one wall rule (§8: one polygon of a cell, or a set of coplanar, connected triangles),
    numbered over the whole scene; −1 for a degenerate triangle (in no wall)."""
    import numpy as np

    from .evaluate import group_triangles
    from .methods import scene_frames

    fr = scene_frames(scene)
    wall = np.full(scene.n_triangles, -1, np.int64)
    area = np.zeros(scene.n_triangles)
    ts = scene.triangle_start
    number = 0
    for c in range(scene.n_cells):
        s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
        t0, t1 = int(ts[c]), int(ts[c + 1])
        if t0 == t1:
            continue
        geometry = group_triangles(fr.lp[:, s:e].T, scene.triangles[t0:t1] - s, int(scene.cell_ids[c]))
        for one in geometry.walls:  # (`w` is the cdb writer)
            wall[t0 + one.triangle_rows] = number
            area[t0 + one.triangle_rows] = one.triangle_areas
            number += 1
    return wall, area


def wall_means(scene, colors: np.ndarray, walls: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Each wall's area-weighted mean of its triangles' vertex means (retail, §8)."""
    import numpy as np

    wall, area = walls
    used = wall >= 0
    wall, area = wall[used], area[used]
    tri_mean = colors[scene.triangles[used]].mean(axis=1)
    n = int(wall.max()) + 1 if wall.size else 0
    out = np.zeros((n, 3))
    for k in range(3):
        out[:, k] = np.bincount(wall, weights=area * tri_mean[:, k], minlength=n)
    weight = np.bincount(wall, weights=area, minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        return out / weight[:, None]


def numpy_ceiling(elements: int = 1 << 22, repeats: int = 7) -> float:
    """numpy's elementwise ceiling on this machine, elements/s: the best of ``repeats`` runs
    of one float32 multiply and one add over ``elements`` values, in place: the least work a
    pair can cost in numpy (a bake term takes some twenty such operations)."""
    import numpy as np

    a = np.random.default_rng(0).random(elements, dtype=np.float32)
    b = a[::-1].copy()
    out = np.empty_like(a)
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        np.multiply(a, b, out=out)
        np.add(out, a, out=out)
        best = min(best, time.perf_counter() - started)
    return elements / best


def _timed(fn, runs: int) -> tuple[list[float], object]:
    times, result = [], None
    for _ in range(runs):
        started = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - started)
    return times, result


EXACT_FULL_PAIRS = 2e8
"""Above this many light-vertex pairs (~15 s of dense float64 here), a dense method runs on a
sample of cells and its time is scaled up by the share of pairs it ran (dense methods cost in
proportion to V·L), and the error reference is ``culled``, which the tests hold equal to
``exact`` bit for bit."""

SLOW_METHODS = ("exact", "float32", "wall-centre")
"""Methods whose cost does not shrink with culling: the ones sampled on a large scene."""

FAST_RUN_S = 0.05
FAST_RUNS = 50
"""A method faster than FAST_RUN_S is run until about ``runs`` × FAST_RUN_S have passed, at
most FAST_RUNS times, so that its median is not one noisy millisecond."""


def _sample_cells(scene, pairs: float) -> list[int]:
    """Cells spread evenly over the scene whose vertices × lights come to about ``pairs``."""
    import numpy as np

    per_cell = np.diff(scene.vertex_start) * max(1, len(scene.lights))
    want = max(1, int(np.ceil(scene.n_cells * pairs / max(1, per_cell.sum()))))
    return sorted({int(c) for c in np.linspace(0, scene.n_cells - 1, min(want, scene.n_cells)).round()})


MIN_HEAD_TO_HEAD_RUNS = 3
"""Fewer alternating runs than this say too little: the two medians are compared instead."""
HEAD_TO_HEAD_RUNS = 15
"""Alternating runs of culled and the compiled reference behind the target's ratio."""

REFERENCE = "compiled C (refbake.c)"
"""The row name of the compiled reference (``aclight.refbake``)."""


def method_benchmark(
    scenes: dict, methods: list[str] | None = None, runs: int = 5, options=None,
    tolerance_steps: float | None = None, budget_s: float = 10.0, progress=None,
    engines: list[str] | None = None, reference: bool = True, notes: list[str] | None = None,
) -> list[MethodRow]:
    """Every method on every scene (name -> SceneArrays) for every engine it serves (default:
    every engine): median time of ``runs`` (one run when a run takes more than ``budget_s`` /
    ``runs``), speed-up over exact, dense-equivalent pairs/s, and the error against the
    engine's exact result per vertex and per wall (the first light-set member: acdream's D-2
    family runs every member, the errors are the first's). ``auto`` runs as a method of its
    own and the method it picks is marked. On a scene above ``EXACT_FULL_PAIRS`` the dense
    methods run on a sample of cells (see there); their rows say so. With ``reference``,
    retail's rows on each scene the compiled reference can take are followed by its row
    (``aclight.refbake``); why it could not run goes to ``notes``."""
    import dataclasses
    import statistics

    import numpy as np

    from .auto import DEFAULT_TOLERANCE_STEPS, bounds, choose, scene_facts
    from .engines import DEFAULT_OPTIONS, ENGINES
    from .methods import METHODS

    options = DEFAULT_OPTIONS if options is None else options
    tolerance = DEFAULT_TOLERANCE_STEPS if tolerance_steps is None else tolerance_steps
    asked = list(METHODS) + ["auto"] if methods is None else list(methods)
    # exact runs first whatever the order asked: every speed-up is over its time
    asked = ["exact"] + [n for n in dict.fromkeys(asked) if n != "exact"]
    engine_names = list(ENGINES) if engines is None else list(engines)
    notes = [] if notes is None else notes
    build = None
    if reference:
        from . import refbake

        build = refbake.build()
        if build.library is None:
            notes.append(build.note)
    _warm_kernel(notes)
    rows: list[MethodRow] = []
    for scene_name, scene in scenes.items():
        walls = scene_walls(scene)
        big_pairs = scene.n_vertices * len(scene.lights) > EXACT_FULL_PAIRS
        if big_pairs:
            cells = _sample_cells(scene, EXACT_FULL_PAIRS / 8)
            sample = scene.subset(cells)
            rows_of = np.concatenate([np.arange(scene.vertex_start[c], scene.vertex_start[c + 1]) for c in cells])
            sample_walls = scene_walls(sample)
        for engine in engine_names:
            names = [n for n in asked if n == "auto" or METHODS[n].serves(engine)]
            choice = choose(scene, options, tolerance, engine)
            # choose took the full facts unless the scene was small: reuse them then
            full = choice.facts.reachable_pairs is not None
            bound = bounds(choice.facts if full else scene_facts(scene, options), engine)
            n_lights = choice.facts.lights
            big = big_pairs
            if progress:
                progress(f"{scene_name}: {engine} reference")
            full_ref = METHODS["culled" if big else "exact"](scene, options, engine)
            ref_walls = wall_means(scene, full_ref, walls)
            exact_median = None
            for name in names:
                if progress:
                    progress(f"{scene_name}: {engine} {name}")
                sampled = big and name in SLOW_METHODS
                target = sample if sampled else scene
                if name == "auto":
                    fn = lambda engine=engine: choose(scene, options, tolerance, engine).run(scene, options)  # noqa: E731
                else:
                    method = METHODS[name]
                    fn = lambda method=method, target=target, engine=engine: method(target, options, engine)  # noqa: E731
                times, result = _repeat(fn, runs, budget_s)
                scale = scene.n_vertices / sample.n_vertices if sampled else 1.0
                times = [t * scale for t in times]
                median = statistics.median(times)
                if name == "exact":
                    exact_median = median
                assert exact_median is not None
                if sampled:
                    ref = full_ref[rows_of]
                    wall_err = ErrorStats.of(wall_means(sample, result, sample_walls),
                                             wall_means(sample, ref, sample_walls))
                    note = f"{len(cells)} of {scene.n_cells} cells, time scaled ×{scale:.1f}"
                else:
                    ref = full_ref
                    wall_err = ErrorStats.of(wall_means(scene, result, walls), ref_walls)
                    note = ""
                if name == "auto":
                    note = f"chose {choice.method}"
                elif big and name == "culled":
                    note = "the error reference here"
                if engine != "retail":
                    note = f"{engine}; {note}" if note else engine
                rows.append(MethodRow(
                    scene=scene_name, method=name, vertices=scene.n_vertices, lights=n_lights,
                    runs=len(times), median_s=median, min_s=min(times), max_s=max(times),
                    speedup=exact_median / median, pairs_per_s=scene.n_vertices * n_lights / median,
                    vertex_error=ErrorStats.of(result, ref), wall_error=wall_err,
                    chosen_by_auto=name == choice.method, note=note,
                    bound_steps=None if name == "auto" else bound.get(name), engine=engine,
                ))
            # auto against the method it should match, in alternating runs: two medians of
            # runs of milliseconds taken at different moments differ by more than auto's cost
            mine = [r for r in rows if r.scene == scene_name and r.engine == engine]
            auto_row = next((r for r in mine if r.method == "auto"), None)
            best = fastest_within(mine, tolerance, bounded=True)
            # (fewer alternating runs for a slow method, as many as the budget holds, at least 3)
            n_head = 0
            if auto_row is not None and best is not None:
                n_head = max(HEAD_TO_HEAD_RUNS, runs) if best.median_s * 2 * HEAD_TO_HEAD_RUNS <= budget_s \
                    else int(budget_s // (2 * best.median_s))
            if n_head >= MIN_HEAD_TO_HEAD_RUNS:
                best_fn = lambda name=best.method, engine=engine: METHODS[name](scene, options, engine)  # noqa: E731
                auto_fn = lambda engine=engine: choose(scene, options, tolerance, engine).run(scene, options)  # noqa: E731
                head = _alternating(auto_fn, best_fn, n_head)
                rows[rows.index(auto_row)] = dataclasses.replace(auto_row, head_to_head=head, head_to_head_runs=n_head)
            if engine == "retail" and build is not None and build.library is not None:
                from . import refbake

                why = refbake.supports(scene)
                if why is not None:
                    notes.append(f"{scene_name}: {why}")
                    continue
                # like culled, each run starts from the scene's arrays (placements as quaternions)
                times, (result, pairs) = _repeat(
                    lambda: refbake.run(build.library, refbake.prepare(scene, options)), runs, budget_s)
                result = np.array(result)
                median = statistics.median(times)
                assert exact_median is not None
                culled_fn = lambda: METHODS["culled"](scene, options, "retail")  # noqa: E731
                native_fn = lambda: refbake.run(build.library, refbake.prepare(scene, options))  # noqa: E731
                n_head = max(HEAD_TO_HEAD_RUNS, runs)
                head = _alternating(culled_fn, native_fn, n_head)
                rows.append(MethodRow(
                    scene=scene_name, method=REFERENCE, vertices=scene.n_vertices, lights=n_lights,
                    runs=len(times), median_s=median, min_s=min(times), max_s=max(times),
                    speedup=exact_median / median, pairs_per_s=scene.n_vertices * n_lights / median,
                    vertex_error=ErrorStats.of(result, full_ref),
                    wall_error=ErrorStats.of(wall_means(scene, result, walls), ref_walls),
                    note=f"{build.compiler} {' '.join(refbake.CFLAGS[:2])}; {pairs / max(1, scene.n_vertices):.1f}"
                         " pairs a vertex", engine="retail", head_to_head=head, head_to_head_runs=n_head,
                ))
    return rows


def _alternating(fn_a, fn_b, runs: int) -> tuple[float, float]:
    """Median times of `fn_a` and `fn_b` run one after the other `runs` times: what the
    machine does meanwhile weighs on both alike."""
    import statistics

    pairs = [(_timed(fn_a, 1)[0][0], _timed(fn_b, 1)[0][0]) for _ in range(runs)]
    return statistics.median(a for a, _ in pairs), statistics.median(b for _, b in pairs)


def _repeat(fn, runs: int, budget_s: float) -> tuple[list[float], object]:
    """``fn`` timed ``runs`` times (one run when a run takes more than ``budget_s`` / ``runs``;
    more runs when it is faster than ``FAST_RUN_S``); the times and the last result."""
    times, result = _timed(fn, 1)
    more = max(0, runs - 1) if times[0] * runs <= budget_s else 0
    if more and times[0] < FAST_RUN_S:
        # a run of milliseconds is mostly timer and cache noise: take more of them
        more = max(more, min(FAST_RUNS, int(FAST_RUN_S * runs / max(times[0], 1e-6))))
    if more:
        extra, result = _timed(fn, more)
        times += extra
    return times, result


def _warm_kernel(notes: list[str]) -> None:
    """Build or load culled's compiled kernel before any clock starts, and say what it took."""
    from . import kernels

    seconds = kernels.warm_up()
    if seconds is None:
        notes.append("numba is not installed (or ACLIGHT_NO_NUMBA is set): culled runs its numpy path")
    else:
        notes.append(f"culled's compiled kernel: numba import and build (or cache load) took {seconds:.2f} s in this"
                     " process, before the clocks; the medians leave it out")


def pareto_front(rows: list[MethodRow]) -> list[MethodRow]:
    """The rows no other row beats on both time and worst vertex error (one scene's rows)."""
    front = []
    for r in rows:
        if not any(
            (o.median_s <= r.median_s and o.vertex_error.max <= r.vertex_error.max)
            and (o.median_s < r.median_s or o.vertex_error.max < r.vertex_error.max)
            for o in rows
        ):
            front.append(r)
    return sorted(front, key=lambda r: r.median_s)


def fastest_within(rows: list[MethodRow], tolerance_steps: float, bounded: bool = False) -> MethodRow | None:
    """The fastest row (not auto itself) whose worst vertex error on this scene is within the
    tolerance; with ``bounded``, whose error bound is too (a method that promises it, not one
    that happened to land inside it here)."""
    ok = [r for r in rows if r.method not in ("auto", REFERENCE) and not r.vertex_error.nonfinite
          and r.vertex_error.max <= tolerance_steps
          and (not bounded or (r.bound_steps is not None and r.bound_steps <= tolerance_steps))]
    return min(ok, key=lambda r: r.median_s) if ok else None


def target_checks(rows: list[MethodRow], ceiling: float, tolerance_steps: float,
                  peak_rss_mb: float | None = None) -> list[tuple[str, str, str, bool]]:
    """(target, measured, needed, met) for each target the rows can answer."""
    checks = []
    for r in rows:
        if r.method == "culled" and r.scene in ("town", "dungeon") and r.engine == "retail":
            ratio = r.pairs_per_s / CULLED_TARGET_PAIRS_S
            checks.append((f"culled on {r.scene}: dense-equivalent pairs/s ÷ 2.6e8",
                           f"{ratio:.2f}× ({r.pairs_per_s:.3g}/s; {r.speedup:.1f}× exact,"
                           f" {r.pairs_per_s / ceiling:.2f}× numpy's ceiling)",
                           "≥ 1", ratio >= 1))
            native = next((o for o in rows if o.scene == r.scene and o.method == REFERENCE), None)
            if native is not None:
                mine, theirs = native.head_to_head or (r.median_s, native.median_s)
                ratio = mine / theirs
                exact_bits = r.vertex_error.max == 0 and not r.vertex_error.nonfinite
                how = f"medians of {native.head_to_head_runs} alternating runs" if native.head_to_head \
                    else "medians"
                checks.append((f"culled on {r.scene} ÷ the compiled C reference ({how}), bytes equal to exact",
                               f"{ratio:.2f}× ({mine * 1e3:.1f} ms against {theirs * 1e3:.1f} ms);"
                               f" error {r.vertex_error.max:g} steps",
                               "≤ 1×, 0 steps", ratio <= 1 and exact_bits))
        if r.method == "float32" and r.scene == "spread":
            ratio = r.pairs_per_s / FLOAT32_TARGET_PAIRS_S
            checks.append((f"float32 dense on {r.scene}: pairs/s ÷ 1.3e8",
                           f"{ratio:.2f}× ({r.pairs_per_s:.3g}/s; {r.pairs_per_s / ceiling:.2f}× numpy's"
                           f" ceiling, {r.speedup:.1f}× exact)", "≥ 1", ratio >= 1))
    for scene, engine in dict.fromkeys((r.scene, r.engine) for r in rows):
        mine = [r for r in rows if r.scene == scene and r.engine == engine and r.method != REFERENCE]
        auto = next((r for r in mine if r.method == "auto"), None)
        best = fastest_within(mine, tolerance_steps, bounded=True)
        if auto is None or best is None:
            continue
        mine_s, best_s = auto.head_to_head or (auto.median_s, best.median_s)
        ratio = mine_s / best_s
        how = f" (medians of {auto.head_to_head_runs} alternating runs)" if auto.head_to_head else ""
        within = auto.vertex_error.max <= tolerance_steps and not auto.vertex_error.nonfinite
        measured = fastest_within(mine, tolerance_steps)
        aside = ""
        if measured is not None and measured.method != best.method:
            aside = (f"; {auto.median_s / measured.median_s:.2f}× {measured.method}, which has no"
                     " bound but landed within it here")
        on = scene if engine == "retail" else f"{scene}, {engine}"
        chose = auto.note.removeprefix(f"{engine}; ")  # (the row's note names a non-retail engine)
        checks.append((f"auto on {on} ({chose}) ÷ {best.method}, the fastest bounded within tolerance{how}",
                       f"{ratio:.2f}×, error {auto.vertex_error.max:.3g} steps{aside}",
                       f"≤ {AUTO_SLACK:.2f}×, ≤ {tolerance_steps:g} steps", ratio <= AUTO_SLACK and within))
    if peak_rss_mb is not None and any(r.scene == "dungeon" for r in rows):
        checks.append(("peak memory: a fresh process generating the dungeon and evaluating it (auto)",
                       f"{peak_rss_mb:,.0f} MB", "< 2,048 MB", peak_rss_mb < 2048))
    return checks


def peak_rss_mb() -> float:
    """This process's peak resident memory, MB: VmHWM of /proc/self/status where there is one
    (it starts afresh at exec, where getrusage's ru_maxrss can carry the parent's peak over a
    fork), else ru_maxrss."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def evaluation_peak_mb(scene_name: str, seed: int = 0, method: str = "auto") -> float:
    """Peak memory (MB) of a fresh process that generates one scene and evaluates it with one
    method: the figure the memory target asks for, apart from what the bench itself holds
    (every scene, every method's result, the references)."""
    code = (
        "from aclight.bench import bench_scene, peak_rss_mb\n"
        "from aclight.methods import METHODS\n"
        "from aclight.auto import auto_color\n"
        f"scene = bench_scene({scene_name!r}, {seed})\n"
        f"run = auto_color if {method!r} == 'auto' else METHODS[{method!r}]\n"
        "run(scene)\n"
        "print(peak_rss_mb())\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(done.stdout.strip().splitlines()[-1])


SPREAD_SIZE = (20.0, 20.0, 5.0)
SPREAD_FALLOFF = 9.0
"""The issue's reference case: 100k vertices × 40 lights, each reaching about half the box
(a 20 × 20 × 5 m room; R = 1.3 · 9 = 11.7 m from a random point inside reaches about half of
its surface: `test_bench` measures the share)."""


def spread_scene(seed: int = 0, vertices: int = 100_000, lights: int = 40):
    """One room of about ``vertices`` vertices and ``lights`` torches at random points inside,
    each reaching about half of it: the dense float32 target's scene."""
    import numpy as np

    from .engines import LightArrays
    from .scenegen import CREAM, assemble, box_cell, spacing_for

    rng = np.random.default_rng(seed)
    mesh = box_cell(SPREAD_SIZE, spacing_for([SPREAD_SIZE], vertices))
    origin = (100.0, 100.0, 0.0)
    pos = rng.random((lights, 3)) * np.array(SPREAD_SIZE) + np.array(origin)
    pool = LightArrays.of(pos, np.tile(CREAM, (lights, 1)), np.full(lights, 100.0),
                          np.full(lights, SPREAD_FALLOFF), is_dynamic=np.zeros(lights, bool))
    return assemble("spread", f"one {SPREAD_SIZE[0]:g} × {SPREAD_SIZE[1]:g} × {SPREAD_SIZE[2]:g} m room,"
                    f" {lights} lights each reaching about half of it", [mesh], [(1.0, 0.0, 0.0, 0.0)],
                    [origin], pool)


BENCH_SCENES = ("hall", "ladder", "spread", "town", "dungeon")
"""The scenes `aclight bench` runs by default, smallest first."""


def bench_scene(name: str, seed: int = 0):
    """A scene by name (a generator of aclight.scenegen, or ``spread``), or a capture file's
    cells and lights (any path that exists)."""
    import dataclasses

    from .scenegen import GENERATORS, generate, hall

    if name == "spread":
        return spread_scene(seed)
    if name in GENERATORS:
        return generate(name, seed)
    path = Path(name)
    if path.exists():
        return dataclasses.replace(hall(path=path), name=path.stem)
    from .errors import ChoiceError

    raise ChoiceError("scene (or capture file)", name, [*GENERATORS, "spread"])


# -- acdream's fragment clamp: k samples against the closed form -----------------------------

FRAGMENT_SAMPLES = (1, 4, 9, 16, 64, 256)
"""Samples per triangle (n², a barycentric grid); 1 is the centroid: the clamp of the mean."""

FRAGMENT_ENGINE = "acdream-fixd"
FRAGMENT_MAX_VERTICES = 150_000
"""The fragment bench lights each cell with the engine itself (its full decomposition), so it
runs on scenes up to this size."""


@dataclass(frozen=True)
class FragmentRow:
    """One way to take acdream's per-triangle mean of min(interpolated lit, 1) on a scene."""

    scene: str
    method: str
    triangles: int
    runs: int
    median_s: float
    speedup: float
    triangle_error: ErrorStats

    def as_dict(self) -> dict:
        return asdict(self)


def triangle_lit(scene, engine: str = FRAGMENT_ENGINE) -> np.ndarray:
    """(T, 3 vertices, 3 channels): the engine's vertex `lit` at each triangle's corners."""
    import numpy as np

    from .engines import get_engine

    lit = np.empty((scene.n_vertices, 3))
    for c in range(scene.n_cells):
        s, e = int(scene.vertex_start[c]), int(scene.vertex_start[c + 1])
        if s == e:
            continue
        vertices, _ = scene.cell(c)
        lit[s:e] = get_engine(engine)(vertices, scene.lights, scene.env).lit
    return lit[scene.triangles]


def fragment_benchmark(scenes: dict, samples=FRAGMENT_SAMPLES, runs: int = 5) -> list[FragmentRow]:
    """The closed form against k samples a triangle, on each scene small enough: median time
    and the per-triangle error against the closed form, 8-bit steps."""
    import statistics

    from .methods import fragment_mean_exact, fragment_mean_sampled

    rows = []
    for name, scene in scenes.items():
        if scene.n_vertices > FRAGMENT_MAX_VERTICES or scene.n_triangles == 0:
            continue
        values = triangle_lit(scene)
        times, ref = _timed(lambda: fragment_mean_exact(values), runs)
        exact_median = statistics.median(times)
        rows.append(FragmentRow(name, "closed form", scene.n_triangles, runs, exact_median, 1.0,
                                ErrorStats.of(ref, ref)))
        for k in samples:
            times, got = _timed(lambda k=k: fragment_mean_sampled(values, k), runs)
            median = statistics.median(times)
            rows.append(FragmentRow(name, f"{k} samples", scene.n_triangles, runs, median,
                                    exact_median / median, ErrorStats.of(got, ref)))
    return rows


if __name__ == "__main__":
    _main(sys.argv[1:])
