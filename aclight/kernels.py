"""The compiled kernel of ``culled``: the functions of ``aclight.physics`` themselves, compiled
by numba, over the pairs that can reach.

numba is imported here only, on the first call that needs it (``aclight diff`` on a small
capture never does). The physics functions are registered with ``register_jitable``, so the
compiled code calls the very source the engines run; ``physics.select`` becomes a scalar
if/else. No fastmath and no FMA contraction (numba's defaults: LLVM contracts a·b + c only
under fastmath), so each pair rounds as numpy rounds it, and the sums run in the model's
entry order: the kernel gives ``exact``'s bits, which the tests check on every engine.

Compiled code is cached (``cache=True``) in numba's cache directory: beside this file, or in
the user's cache directory (``NUMBA_CACHE_DIR``, else ~/.cache) when the package directory
is read-only, as in an installed wheel. ``ACLIGHT_NO_NUMBA=1`` turns the kernel off (the
numpy path gives the same bits).
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from aclight import physics as ph
from aclight.engines import model as mo

_STATE: dict = {}


def available() -> bool:
    """True when numba imports and ``ACLIGHT_NO_NUMBA`` is not set."""
    if os.environ.get("ACLIGHT_NO_NUMBA", "") not in ("", "0"):
        return False
    if "ok" not in _STATE:
        try:
            _compile()
            _STATE["ok"] = True
        except ImportError:
            _STATE["ok"] = False
    return _STATE["ok"]


def compile_seconds() -> float | None:
    """Seconds the first kernel build (import of numba, then compiling or loading the cache)
    took in this process, None before it."""
    return _STATE.get("compile_s")


def cache_dir() -> str:
    """Where numba keeps the compiled kernel: $NUMBA_CACHE_DIR when set, else aclight's cache
    directory, in a subdirectory named after the hash of the sources the kernel compiles in
    (numba's cache only notices a change of the file that holds the jitted function)."""
    import hashlib
    from pathlib import Path

    here = Path(__file__).parent
    digest = hashlib.sha256()
    for name in ("_kernel_numba.py", "physics.py", "engines/model.py"):
        digest.update((here / name).read_bytes())
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return str(Path(base) / "aclight" / f"numba-{digest.hexdigest()[:16]}")


def _compile():
    if "kernel" in _STATE:
        return _STATE["kernel"]
    started = time.perf_counter()
    if "NUMBA_CACHE_DIR" not in os.environ:
        os.environ["NUMBA_CACHE_DIR"] = cache_dir()
        if "numba" in sys.modules:  # imported before us: its config has read the variable already
            sys.modules["numba"].config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
    from aclight import _kernel_numba

    _STATE["kernel"] = _kernel_numba.kernel
    _STATE["numba_import_s"] = time.perf_counter() - started
    return _STATE["kernel"]


def _read_only(a: np.ndarray) -> np.ndarray:
    view = np.ascontiguousarray(a, np.float64).view()
    view.flags.writeable = False
    return view


def _own(a, dtype) -> np.ndarray:
    return np.array(a, dtype=dtype, order="C", copy=True)


def scene_results(model: mo.Model, p: mo.Params, positions: np.ndarray, normals: np.ndarray, cell_start: np.ndarray,
                  rotations: np.ndarray, origins: np.ndarray, cell_entries: np.ndarray, entry_lo: np.ndarray,
                  entry_hi: np.ndarray, *, block: int = 32, saturating: bool = False,
                  stats: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One model over the cells ``cell_start`` (vertex rows; positions and normals (V, 3),
    landblock), cell c evaluating the entries ``cell_entries[entry_lo[c]:entry_hi[c]]``
    (``p`` in landblock space: ``engines.model.params(model, lights, None, None)``). Every
    vertex's frames are computed here (``physics.to_local``, ``physics.unit_vectors``); each
    cell's entries are culled to the cell's box, then per block of ``block`` consecutive
    vertices. A block of retail's kind (one member, cell-frame bake points with the wrap,
    hardware points outside the sum) takes each entry over all of its vertices with no
    branch, a pair whose gate fails adding +0.0; any other block screens each pair by its
    squared distance and, with ``saturating`` (the caller checked ``Model.saturating`` and
    that no light-sum term is negative), stops a vertex's light sum once every channel
    reached 1 (every model orders its light-sum entries before the others). Each vertex is
    finished by ``engines.model.compose``. ``stats`` (2,) int64 gets the pairs evaluated
    (whose gate passed) and the others visited added to it.

    Returns (total, color), each (M, V, 3)."""
    kernel = _compile()
    n = positions.shape[0]
    total = np.empty((model.n_members, n, 3))
    color = np.empty((model.n_members, n, 3))
    if saturating:
        inside = np.flatnonzero(model.in_sum)
        other = np.flatnonzero(~model.in_sum)
        if inside.size and other.size and inside.max() > other.min():
            saturating = False
    r2 = (p.reach * (1.0 + 1e-9) + 1e-6) ** 2  # methods.frames.cull_radius, per entry
    sun = np.zeros(7)
    if model.sun is not None:
        sun[:3], sun[3:6], sun[6] = model.sun[0], model.sun[1], 1.0
    composition = np.array([mo.CAP_CODES[model.cap], model.quantize, model.ambient_first,
                            bool((~model.in_sum).any()), mo.FINAL_CODES[model.final], model.zero_normal_nan],
                           np.int64)
    stats = np.zeros(2, np.int64) if stats is None else stats
    first = "compile_s" not in _STATE
    started = time.perf_counter()
    # one signature for every call (numba compiles again for each new combination of array
    # types, read-only ones included): the big vertex arrays read-only, the rest fresh copies
    kernel(_read_only(positions), _read_only(normals), _own(cell_start, np.int64), _own(rotations, np.float64),
           _own(origins, np.float64), _own(cell_entries, np.int64), _own(entry_lo, np.int64),
           _own(entry_hi, np.int64), _own(model.form, np.int64), _own(model.cell_frame, np.bool_),
           _own(model.wrap, np.bool_), _own(model.min_distance, np.float64), _own(model.cone, np.bool_),
           _own(model.in_sum, np.bool_), _own(model.scale, np.float64), _own(model.weights, np.float64),
           _own(p.packed(), np.float64), _own(r2, np.float64), int(max(1, block)), bool(saturating),
           _own(model.ambient, np.float64), sun, composition, total, color, stats)
    if first:
        _STATE["compile_s"] = _STATE.get("numba_import_s", 0.0) + time.perf_counter() - started
    return total, color


def warm_up() -> float | None:
    """Build (or load) the kernel on a one-vertex cell; returns the seconds it took this
    process (None without numba): what a first ``culled`` call pays on top of its run."""
    if not available():
        return None
    if "compile_s" in _STATE:
        return _STATE["compile_s"]
    from aclight.engines import LightArrays

    lights = LightArrays.of(np.zeros((1, 3)) + 1.0, np.ones((1, 3)), np.ones(1), np.ones(1))
    m = mo.build("warm-up", [(np.zeros(1, np.int64), np.zeros(1, np.int64), True, True, 1.0)], lights=lights,
                 members=("x",), sources=("x",), cap=mo.CAP_CLAMP, quantize=True, ambient=np.zeros(3), sun=None,
                 ambient_first=False, final=mo.FINAL_SATURATE)
    scene_results(m, mo.params(m, lights, None, None), np.zeros((1, 3)), np.ones((1, 3)), np.array([0, 1]),
               np.eye(3)[None], np.zeros((1, 3)), np.zeros(1, np.int64), np.array([0]), np.array([1]))
    return _STATE["compile_s"]
