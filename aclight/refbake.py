"""The compiled reference of ``aclight bench``: ``aclight/data/refbake.c`` built with the
system C compiler and called through ctypes.

It is a yardstick, not a method: it shows what a plain native port of retail's colour
(§2-§4, per-cell AABB cull) costs on this machine, in the same run as aclight's methods.
Built once into aclight's cache directory ($XDG_CACHE_HOME/aclight, else ~/.cache/aclight,
else a temporary directory), keyed by the source's hash and the compiler; when no compiler
is found, ``build`` says so and the bench prints a note instead of the figure.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from aclight.engines.base import (
    BAKE_RANGE_PER_FALLOFF,
    DEFAULT_OPTIONS,
    HARDWARE_RANGE_PER_FALLOFF,
    LIGHT_POINT,
    MAX_LIGHTS,
    Options,
    quaternion_matrix,
)
from aclight.physics import ambient_byte

CFLAGS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")
"""No fused multiply-add (-ffp-contract=off): each operation rounds as numpy's, so the
reference's colours can be compared with exact's."""


@dataclass(frozen=True)
class Build:
    """A built reference (``library`` set) or why there is none (``note``)."""

    library: Path | None
    compiler: str | None
    command: str
    note: str = ""


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    path = Path(base) / "aclight"
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".write-test"
        probe.write_text("")
        probe.unlink()
        return path
    except OSError:
        path = Path(tempfile.gettempdir()) / f"aclight-{os.getuid() if hasattr(os, 'getuid') else 'user'}"
        path.mkdir(parents=True, exist_ok=True)
        return path


def source_text() -> str:
    return resources.files("aclight").joinpath("data/refbake.c").read_text(encoding="utf-8")


def build() -> Build:
    """Compile refbake.c (once per source and compiler) and return where the library is."""
    compiler = os.environ.get("CC") or next((c for c in ("cc", "gcc", "clang") if shutil.which(c)), None)
    if compiler is None or shutil.which(compiler) is None:
        return Build(None, None, "", "no C compiler found (cc, gcc, clang or $CC): the compiled reference is skipped")
    source = source_text()
    key = hashlib.sha256((source + compiler + " ".join(CFLAGS)).encode()).hexdigest()[:16]
    out_dir = _cache_dir()
    library = out_dir / f"refbake-{key}.so"
    command = f"{compiler} {' '.join(CFLAGS)} refbake.c -o {library.name} -lm"
    if library.is_file():
        return Build(library, compiler, command)
    src = out_dir / f"refbake-{key}.c"
    src.write_text(source, encoding="utf-8")
    tmp = library.with_suffix(f".{os.getpid()}.tmp")
    done = subprocess.run([compiler, *CFLAGS, str(src), "-o", str(tmp), "-lm"], capture_output=True, text=True)
    if done.returncode != 0:
        tmp.unlink(missing_ok=True)
        first = (done.stderr.strip().splitlines() or ["(no message)"])[0]
        return Build(None, compiler, command, f"{compiler} failed to build refbake.c: {first}")
    os.replace(tmp, library)
    return Build(library, compiler, command)


_LIBS: dict[Path, ctypes.CDLL] = {}


def _function(library: Path):
    lib = _LIBS.get(library)
    if lib is None:
        lib = _LIBS[library] = ctypes.CDLL(str(library))
        f = lib.refbake
        f.restype = ctypes.c_int64
        p = ctypes.c_void_p
        f.argtypes = [ctypes.c_int64, p, p, p, p, p, ctypes.c_int64, p, p, p, p, ctypes.c_int64, p, p, p, p,
                      ctypes.c_double, p, ctypes.c_int, p]
    return lib.refbake


def supports(scene) -> str | None:
    """None when the reference can evaluate the scene, else why not."""
    kinds = scene.lights.type[np.flatnonzero(~scene.lights.is_dynamic)]
    slots = scene.lights.type[np.flatnonzero(scene.lights.is_dynamic)[:MAX_LIGHTS]]
    if (kinds != LIGHT_POINT).any() or (slots != LIGHT_POINT).any():
        return "the compiled reference takes point lights only"
    return None


@dataclass(frozen=True)
class Prepared:
    """The scene's arrays as the C function takes them (built before the clock starts)."""

    args: tuple
    out: np.ndarray
    keep: tuple


def prepare(scene, options: Options = DEFAULT_OPTIONS) -> Prepared:
    lights = scene.lights
    static = np.flatnonzero(~lights.is_dynamic)
    slots = np.flatnonzero(lights.is_dynamic)[:MAX_LIGHTS]
    c = np.ascontiguousarray
    rot = c(np.stack([quaternion_matrix(*q) for q in scene.rotations]) if scene.n_cells else np.zeros((0, 3, 3)))
    ambient = ambient_byte(scene.env.ambient) if options.ambient_byte in (None, True) else scene.env.ambient
    arrays = [
        c(scene.vertex_start, np.int64), c(scene.positions, np.float64), c(scene.normals, np.float64), rot,
        c(scene.origins, np.float64),
        c(lights.position[static]), c(BAKE_RANGE_PER_FALLOFF * lights.falloff[static]),
        c(lights.intensity[static]), c(lights.color[static]),
        c(lights.position[slots]), c(HARDWARE_RANGE_PER_FALLOFF * lights.falloff[slots]),
        c(lights.intensity[slots]), c(lights.color[slots]),
        c(options.diffuse_val * ambient, np.float64),
    ]
    out = np.empty((scene.n_vertices, 3))
    ptr = [a.ctypes.data for a in arrays]
    args = (scene.n_cells, ptr[0], ptr[1], ptr[2], ptr[3], ptr[4], static.size, ptr[5], ptr[6], ptr[7], ptr[8],
            slots.size, ptr[9], ptr[10], ptr[11], ptr[12], float(options.diffuse_val), ptr[13],
            int(bool(options.quantize)), out.ctypes.data)
    return Prepared(args, out, tuple(arrays))


def run(library: Path, prepared: Prepared) -> tuple[np.ndarray, int]:
    """(colours (V, 3), pairs evaluated) of one call."""
    pairs = _function(library)(*prepared.args)
    if pairs < 0:
        raise MemoryError("refbake could not allocate its light table")
    return prepared.out, int(pairs)
