"""What every lighting engine takes and gives: frozen containers of numpy arrays.

An engine is a pure function with one signature::

    engine(vertices: VertexArrays, lights: LightArrays, env: Environment,
           options: Options = DEFAULT_OPTIONS) -> EngineResult

The containers validate at construction (shapes, dtypes, finiteness where an engine needs
it) and every error names the field, the row and the value. Arrays are copied to float64
(or the stated integer / bool dtype) and made read-only, so a result can never be changed
behind an engine's back.

Units: metres in landblock space (z up); colours as floats per channel, nominally [0, 1].
Section numbers (§n) refer to ``docs/lighting-models.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aclight.errors import AclightError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

LIGHT_POINT = 0
LIGHT_DIRECTIONAL = 1
LIGHT_SPOT = 2
LIGHT_TYPE_CODES = {"point": LIGHT_POINT, "directional": LIGHT_DIRECTIONAL, "spot": LIGHT_SPOT}
"""LIGHTINFO.type as the client numbers it (§2)."""

from aclight.physics import BAKE_RANGE_PER_FALLOFF, HARDWARE_RANGE_PER_FALLOFF  # noqa: E402

MAX_LIGHTS = 8
"""§3/§5: D3D9 fixed-function slots, and acdream's per-object light set."""

ROTATION_TOLERANCE = 1e-6
"""|RᵀR − I| and |det R − 1| allowed: a quaternion normalised in float64 gives ~1e-15;
anything past 1e-6 is not a rotation, not rounding."""

ViewerLightRule = Literal["white-2.25", "first-dynamic"]
FixDSet = Literal["pool", "sphere8"]
FIXD_SETS: tuple[str, ...] = ("pool", "sphere8")


class EngineInputError(AclightError, ValueError):
    """An engine's input that breaks its preconditions (shape, dtype, a non-finite value)."""


# --------------------------------------------------------------------------- validation


def _float_array(owner: str, name: str, value: ArrayLike, shape: tuple[int | None, ...]) -> FloatArray:
    try:
        arr = np.array(value, copy=True)
    except Exception as exc:  # ragged lists and the like
        raise EngineInputError(f"{owner}.{name} is not an array: {exc}") from None
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise EngineInputError(
            f"{owner}.{name} must hold real numbers (float or int); got dtype {arr.dtype}"
        )
    _check_shape(owner, name, arr, shape)
    arr = arr.astype(np.float64)
    arr.setflags(write=False)
    return arr


def _int_array(owner: str, name: str, value: ArrayLike, shape: tuple[int | None, ...]) -> IntArray:
    arr = np.array(value, copy=True)
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer):
        if np.issubdtype(arr.dtype, np.floating) and arr.size and np.all(arr == np.round(arr)):
            pass  # whole floats are accepted as integers (JSON round trips give them)
        elif arr.size:
            raise EngineInputError(f"{owner}.{name} must hold integers; got dtype {arr.dtype}")
    _check_shape(owner, name, arr, shape)
    arr = arr.astype(np.int64)
    arr.setflags(write=False)
    return arr


def _bool_array(owner: str, name: str, value: ArrayLike, shape: tuple[int | None, ...]) -> BoolArray:
    arr = np.array(value, copy=True)
    if arr.size and arr.dtype != bool:
        raise EngineInputError(f"{owner}.{name} must hold booleans; got dtype {arr.dtype}")
    _check_shape(owner, name, arr, shape)
    arr = arr.astype(bool)
    arr.setflags(write=False)
    return arr


def _check_shape(owner: str, name: str, arr: np.ndarray, shape: tuple[int | None, ...]) -> None:
    ok = arr.ndim == len(shape) and all(want is None or want == got for want, got in zip(shape, arr.shape))
    if not ok:
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
        raise EngineInputError(f"{owner}.{name} must have shape {want}; got {arr.shape}")


def _require_finite(owner: str, name: str, arr: np.ndarray, rows: np.ndarray | None = None) -> None:
    bad = ~np.isfinite(arr)
    if rows is not None:
        bad &= rows.reshape(rows.shape + (1,) * (arr.ndim - 1))
    if bad.any():
        where = np.argwhere(bad)[0]
        row = int(where[0]) if where.size else 0
        raise EngineInputError(
            f"{owner}.{name}[{row}] is not finite: {arr[row]!r}" if arr.ndim else f"{owner}.{name} is not finite: {arr!r}"
        )


# --------------------------------------------------------------------------- geometry


def quaternion_matrix(w: float, x: float, y: float, z: float) -> FloatArray:
    """The rotation matrix of the quaternion (w, x, y, z), normalised first.

    Hamilton convention, active rotation (v' = R v), the usual matrix::

        [[1-2(y²+z²), 2(xy-wz),   2(xz+wy)  ],
         [2(xy+wz),   1-2(x²+z²), 2(yz-wx)  ],
         [2(xz-wy),   2(yz+wx),   1-2(x²+y²)]]

    The client stores float32 quaternions whose norm is 1 to ~1e-7; normalising removes
    that so the matrix is orthonormal to float64 rounding.
    """
    q = np.array([w, x, y, z], dtype=np.float64)
    n = float(np.sqrt(np.dot(q, q)))
    if not np.isfinite(n) or n == 0.0:
        raise EngineInputError(f"quaternion (w, x, y, z) = {tuple(q.tolist())} has no rotation (norm {n})")
    w, x, y, z = q / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True, eq=False)
class RigidTransform:
    """A cell's placement: p_landblock = rotation @ p_local + origin (metres)."""

    rotation: FloatArray = field(default_factory=lambda: np.eye(3))
    origin: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        rot = _float_array("RigidTransform", "rotation", self.rotation, (3, 3))
        org = _float_array("RigidTransform", "origin", self.origin, (3,))
        _require_finite("RigidTransform", "rotation", rot)
        _require_finite("RigidTransform", "origin", org)
        off = np.abs(rot.T @ rot - np.eye(3)).max()
        det = float(np.linalg.det(rot))
        if off > ROTATION_TOLERANCE or abs(det - 1.0) > ROTATION_TOLERANCE:
            raise EngineInputError(
                f"RigidTransform.rotation is not a rotation (|RᵀR − I| = {off:.3g}, det = {det:.6g})"
            )
        object.__setattr__(self, "rotation", rot)
        object.__setattr__(self, "origin", org)

    @classmethod
    def from_quaternion(cls, rotation: ArrayLike, origin: ArrayLike) -> RigidTransform:
        """From the client's (w, x, y, z) quaternion and origin (§2: the cell's frame)."""
        q = np.asarray(rotation, dtype=np.float64).reshape(-1)
        if q.shape != (4,):
            raise EngineInputError(f"quaternion must be (w, x, y, z); got {q.shape[0]} values")
        return cls(quaternion_matrix(*q), np.asarray(origin, dtype=np.float64))

    def points_to_landblock(self, local: ArrayLike) -> FloatArray:
        return np.asarray(local, dtype=np.float64) @ self.rotation.T + self.origin

    def vectors_to_landblock(self, local: ArrayLike) -> FloatArray:
        return np.asarray(local, dtype=np.float64) @ self.rotation.T

    def points_to_local(self, landblock: ArrayLike) -> FloatArray:
        """Inverse placement: p_local = Rᵀ (p − origin)."""
        return (np.asarray(landblock, dtype=np.float64) - self.origin) @ self.rotation

    def vectors_to_local(self, landblock: ArrayLike) -> FloatArray:
        return np.asarray(landblock, dtype=np.float64) @ self.rotation


IDENTITY = RigidTransform()


# --------------------------------------------------------------------------- inputs


@dataclass(frozen=True, eq=False)
class VertexArrays:
    """One cell's vertices, in landblock space, and the cell's placement.

    positions : (V, 3) m, landblock space.
    normals   : (V, 3) landblock space, as authored (NOT renormalised; §2 uses the raw N).
    transform : the cell's placement (local -> landblock); the retail bake moves everything
                back into the cell's frame with its inverse (§2).

    Non-finite positions or normals are accepted (captures keep what they read): every
    engine gives NaN for such a vertex and flags it in ``diagnostics.nonfinite_input``.
    """

    positions: FloatArray
    normals: FloatArray
    transform: RigidTransform = IDENTITY

    def __post_init__(self) -> None:
        pos = _float_array("VertexArrays", "positions", self.positions, (None, 3))
        nrm = _float_array("VertexArrays", "normals", self.normals, (pos.shape[0], 3))
        if not isinstance(self.transform, RigidTransform):
            raise EngineInputError(
                f"VertexArrays.transform must be a RigidTransform; got {type(self.transform).__name__}"
            )
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "normals", nrm)

    @classmethod
    def from_local(cls, positions: ArrayLike, normals: ArrayLike, transform: RigidTransform = IDENTITY) -> VertexArrays:
        """From cell-local positions and normals, as a capture holds them."""
        local = cls(positions, normals)  # validates
        return cls(
            transform.points_to_landblock(local.positions),
            transform.vectors_to_landblock(local.normals),
            transform,
        )

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    @property
    def finite(self) -> BoolArray:
        """(V,) True where position and normal are finite."""
        return np.isfinite(self.positions).all(axis=1) & np.isfinite(self.normals).all(axis=1)


@dataclass(frozen=True, eq=False)
class LightArrays:
    """Per-light arrays, one row a light, in capture order (the order matters: §3).

    position   : (L, 3) m, landblock space (LIGHTINFO frame origin).
    color      : (L, 3) c, per channel.
    intensity  : (L,) I, dimensionless.
    falloff    : (L,) F, m; bake range 1.3·F (§2), hardware range 1.5·F (§3).
    type       : (L,) LIGHTINFO.type: 0 point, 1 directional, 2 spot.
    heading    : (L, 3) the light frame's +y axis turned by its quaternion, landblock space;
                 read only for directional lights (other rows may hold anything, NaN too).
    is_dynamic : (L,) True for `dynamic_lights` (hardware), False for `static_lights` (bake).
    index      : (L,) slot index in its list.
    cone       : (L,) LIGHTINFO.cone_angle, radians: read only for spot lights (acdream's
                 cone test, §5); points often carry garbage there, NaN included. Default 0.

    Every light an engine reads must be finite: a non-finite light would taint every
    vertex, so it is refused here, by row, field and value (the caller skips and reports
    it; see ``aclight.evaluate.light_arrays``). The reference says nothing of non-finite
    lights: refusing them is our choice (the client's x87 comparisons with NaN would
    silently drop such a light, which we would rather report).
    """

    position: FloatArray
    color: FloatArray
    intensity: FloatArray
    falloff: FloatArray
    type: IntArray
    heading: FloatArray
    is_dynamic: BoolArray
    index: IntArray
    cone: FloatArray | None = None

    def __post_init__(self) -> None:
        own = "LightArrays"
        pos = _float_array(own, "position", self.position, (None, 3))
        n = pos.shape[0]
        col = _float_array(own, "color", self.color, (n, 3))
        inten = _float_array(own, "intensity", self.intensity, (n,))
        fall = _float_array(own, "falloff", self.falloff, (n,))
        typ = _int_array(own, "type", self.type, (n,))
        head = _float_array(own, "heading", self.heading, (n, 3))
        dyn = _bool_array(own, "is_dynamic", self.is_dynamic, (n,))
        idx = _int_array(own, "index", self.index, (n,))
        cone = _float_array(own, "cone", np.zeros(n) if self.cone is None else self.cone, (n,))
        bad = ~np.isin(typ, list(LIGHT_TYPE_CODES.values()))
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise EngineInputError(
                f"{own}.type[{row}] = {int(typ[row])} is not a light type (valid: 0 point, 1 directional, 2 spot)"
            )
        for name, arr in (("position", pos), ("color", col), ("intensity", inten), ("falloff", fall)):
            _require_finite(own, name, arr)
        _require_finite(own, "heading", head, rows=typ == LIGHT_DIRECTIONAL)
        for name, arr in (("position", pos), ("color", col), ("intensity", inten), ("falloff", fall),
                          ("type", typ), ("heading", head), ("is_dynamic", dyn), ("index", idx),
                          ("cone", cone)):
            object.__setattr__(self, name, arr)

    @classmethod
    def of(
        cls,
        position: ArrayLike,
        color: ArrayLike,
        intensity: ArrayLike,
        falloff: ArrayLike,
        *,
        type: ArrayLike = LIGHT_POINT,
        heading: ArrayLike | None = None,
        is_dynamic: ArrayLike = False,
        index: ArrayLike | None = None,
        cone: ArrayLike = 0.0,
    ) -> LightArrays:
        """Convenience: scalars broadcast over the lights; ``index`` defaults to the row
        number within each list; ``heading`` to +y."""
        pos = np.atleast_2d(np.asarray(position, dtype=np.float64))
        if pos.size == 0:
            pos = pos.reshape(0, 3)
        n = pos.shape[0]
        col = np.broadcast_to(np.asarray(color, dtype=np.float64), (n, 3)) if n else np.zeros((0, 3))
        dyn = np.broadcast_to(np.asarray(is_dynamic, dtype=bool), (n,))
        if index is None:
            idx = np.zeros(n, dtype=np.int64)
            for flag in (False, True):
                rows = np.flatnonzero(dyn == flag)
                idx[rows] = np.arange(rows.size)
        else:
            idx = np.broadcast_to(np.asarray(index), (n,))
        head = np.broadcast_to(np.asarray([0.0, 1.0, 0.0] if heading is None else heading, dtype=np.float64), (n, 3))
        return cls(
            position=pos,
            color=col,
            intensity=np.broadcast_to(np.asarray(intensity, dtype=np.float64), (n,)),
            falloff=np.broadcast_to(np.asarray(falloff, dtype=np.float64), (n,)),
            type=np.broadcast_to(np.asarray(type), (n,)),
            heading=head,
            is_dynamic=dyn,
            index=idx,
            cone=np.broadcast_to(np.asarray(cone, dtype=np.float64), (n,)),
        )

    @classmethod
    def empty(cls) -> LightArrays:
        return cls.of(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0))

    def __len__(self) -> int:
        return int(self.position.shape[0])

    def concat(self, other: LightArrays) -> LightArrays:
        """These lights followed by ``other``'s (capture order kept)."""
        return LightArrays(
            *(np.concatenate([getattr(self, f), getattr(other, f)]) for f in
              ("position", "color", "intensity", "falloff", "type", "heading", "is_dynamic", "index", "cone"))
        )

    def moved(self, rotation: ArrayLike, translation: ArrayLike) -> LightArrays:
        """The same lights after the rigid motion p -> rotation @ p + translation."""
        rot = np.asarray(rotation, dtype=np.float64)
        return LightArrays(
            self.position @ rot.T + np.asarray(translation, dtype=np.float64),
            self.color, self.intensity, self.falloff, self.type,
            self.heading @ rot.T, self.is_dynamic, self.index, self.cone,
        )


@dataclass(frozen=True, eq=False)
class Environment:
    """`Render::world_lights`' global terms.

    ambient        : (3,) A, `ambient_color` (0.2 grey in a sealed interior).
    sunlight_color : (3,) colour of the sun.
    sunlight       : (3,) vector toward the sun, landblock space; its length is the sun's
                     strength (not normalised anywhere).
    sunlight_valid : `m_bSunlightValid`; acdream adds the sun only when True (§5), retail
                     never indoors (§3).
    """

    ambient: FloatArray = field(default_factory=lambda: np.zeros(3))
    sunlight_color: FloatArray = field(default_factory=lambda: np.zeros(3))
    sunlight: FloatArray = field(default_factory=lambda: np.zeros(3))
    sunlight_valid: bool = False

    def __post_init__(self) -> None:
        for name in ("ambient", "sunlight_color", "sunlight"):
            arr = _float_array("Environment", name, getattr(self, name), (3,))
            if name == "ambient" or self.sunlight_valid:
                _require_finite("Environment", name, arr)
            object.__setattr__(self, name, arr)
        if not isinstance(self.sunlight_valid, (bool, np.bool_)):
            raise EngineInputError(f"Environment.sunlight_valid must be a bool; got {self.sunlight_valid!r}")
        object.__setattr__(self, "sunlight_valid", bool(self.sunlight_valid))

    def moved(self, rotation: ArrayLike) -> Environment:
        """The same environment seen after a rotation of the scene (the sun turns with it)."""
        rot = np.asarray(rotation, dtype=np.float64)
        return Environment(self.ambient, self.sunlight_color, rot @ self.sunlight, self.sunlight_valid)


@dataclass(frozen=True)
class Options:
    """Every model choice an engine makes, explicit and overridable.

    diffuse_val    : m, the material's ambient/diffuse value that scales ambient and the
                     hardware lights in retail's final colour (§4). Default 1.0: its
                     retail value is not pinned yet. Read by ``retail`` only (§7 names no m).
    quantize       : store the bake as a byte, trunc(255·E) (§2). Default True. ``retail``.
    ambient_byte   : round A to a byte, trunc(255·A + 0.5)/255, as D3D's ambient is a
                     D3DCOLOR (§4). None: the engine's own default (True for ``retail``
                     and ``d3d-naive``, False for the acdream engines, whose A is a float
                     uniform).
    fix_d1         : D-1 fixed: clamp acdream's light sum on its own, min(Σp, 1) (§6).
    fix_d2         : D-2 fixed: the EnvCell shell binds its own light set (``fixd_set``)
                     instead of reading another draw's (the D-2 family, §6).
    fix_d3         : D-3 fixed: static lights take the ENVCELL wrap term, not OBJECT mode's
                     max(0, N̂·D) (§6).
    fix_d4         : D-4 fixed: no sun on the shell (ENVCELL mode); with D-4 the captured sun
                     is added when the capture marks it valid (§6).
                     For each fix, None is the engine's default: ``acdream-fixd`` has all four;
                     ``acdream`` has D-1, D-2 and D-4 and not D-3 (§6 model choice: the wrap
                     was ported before Fix D).
    fixd_set       : the shell's own set under Fix D-2: "pool" (as shipped: every pool light,
                     at most 47) or "sphere8" (the design note's plan: ``SelectForObject`` at
                     the cell's bounding sphere, at most 8) (§6).
    leak           : pin D-2 to one member of its family ("empty", "viewer-x8", "player",
                     "cell", "object:S3", "object:D1", "point"); None evaluates the whole
                     family and reports each wall's range (§6).
    leak_point     : (x, y, z, r) m, landblock space: the family's "point" member, the set
                     ``SelectForObject`` picks at that centre and radius (r 0 when given as 3
                     numbers). None: no such member.
    viewer_light   : how the viewer light (acdream's pool light 0: the dynamic light 2 m
                     above the player, §5/§9) is recognised in a capture:
                     "white-2.25" (default): the first dynamic light, in capture order, whose
                     colour is (1, 1, 1) and intensity 2.25 (§9's viewer light), each within
                     ``VIEWER_MATCH_TOLERANCE``; "first-dynamic": the first dynamic light in
                     capture order. With no match the pool has no viewer light, and the
                     family members that need it (viewer-x8, player) are left out and said.
    bound_set      : rows of the lights acdream really bound on the shell (imported from
                     RenderDoc, §10), −1 for an empty entry: replaces the D-2 family and the
                     own set alike. None: not imported.
    """

    diffuse_val: float = 1.0
    quantize: bool = True
    ambient_byte: bool | None = None
    fix_d1: bool | None = None
    fix_d2: bool | None = None
    fix_d3: bool | None = None
    fix_d4: bool | None = None
    fixd_set: FixDSet = "pool"
    leak: str | None = None
    leak_point: tuple[float, float, float, float] | None = None
    viewer_light: ViewerLightRule = "white-2.25"
    bound_set: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        m = self.diffuse_val
        if isinstance(m, bool) or not isinstance(m, (int, float, np.floating, np.integer)) or not np.isfinite(m):
            raise EngineInputError(f"Options.diffuse_val must be a finite number; got {m!r}")
        object.__setattr__(self, "diffuse_val", float(m))
        for name in ("quantize", "ambient_byte", "fix_d1", "fix_d2", "fix_d3", "fix_d4"):
            v = getattr(self, name)
            if not (isinstance(v, bool) or (v is None and name != "quantize")):
                allowed = "True or False" if name == "quantize" else "True, False or None"
                raise EngineInputError(f"Options.{name} must be {allowed}; got {v!r}")
        if self.leak_point is not None:
            try:
                p = np.asarray(self.leak_point, dtype=np.float64).reshape(-1)
            except (TypeError, ValueError):
                p = np.zeros(0)
            if p.shape not in ((3,), (4,)) or not np.isfinite(p).all() or (p.size == 4 and p[3] < 0):
                raise EngineInputError(
                    f"Options.leak_point must be x, y, z[, r]: finite metres, r ≥ 0; got {self.leak_point!r}"
                )
            object.__setattr__(self, "leak_point", tuple(float(x) for x in (*p, 0.0)[:4]))
        if self.fixd_set not in FIXD_SETS:
            raise EngineInputError(f"Options.fixd_set {self.fixd_set!r} is not a set (valid: {', '.join(FIXD_SETS)})")
        if self.leak is not None and not isinstance(self.leak, str):
            raise EngineInputError(f"Options.leak must be a member name or None; got {self.leak!r}")
        if self.bound_set is not None:
            rows = tuple(self.bound_set)
            if not all(isinstance(r, (int, np.integer)) and not isinstance(r, bool) and r >= -1 for r in rows):
                raise EngineInputError(f"Options.bound_set must hold light rows (≥ 0) or −1; got {self.bound_set!r}")
            object.__setattr__(self, "bound_set", tuple(int(r) for r in rows))
        if self.viewer_light not in ("white-2.25", "first-dynamic"):
            raise EngineInputError(
                f"Options.viewer_light {self.viewer_light!r} is not a rule (valid: 'white-2.25', 'first-dynamic')"
            )


DEFAULT_OPTIONS = Options()

VIEWER_LIGHT_COLOR = (1.0, 1.0, 1.0)
VIEWER_LIGHT_INTENSITY = 2.25
VIEWER_MATCH_TOLERANCE = 1e-6
"""Captured floats are exact dwords or cdb's 6 significant digits; both print 1 and 2.25
exactly, and no other light of §9 comes within 1e-6 of them."""


# --------------------------------------------------------------------------- outputs


@dataclass(frozen=True, eq=False)
class VertexDiagnostics:
    """Per-vertex flags and counts; ``counts`` sums them for a report.

    zero_normal     : (V,) |N| = 0. Retail's bake glows (w = d/3, §2); hardware lights add
                      0 (§3 model choice); acdream gives NaN (§5).
    hardware_d_zero : (V,) how many hardware-form lights sit exactly on the vertex (d = 0):
                      they add 0 (§3 model choice: D3D's result there is undefined).
    nonfinite_input : (V,) the vertex's position or normal is not finite: result NaN.
    undefined       : (V,) the on-screen colour is NaN (zero normal under acdream, or
                      non-finite input).
    """

    zero_normal: BoolArray
    hardware_d_zero: IntArray
    nonfinite_input: BoolArray
    undefined: BoolArray

    @property
    def counts(self) -> dict[str, int]:
        return {
            "zero_normal": int(self.zero_normal.sum()),
            "hardware_d_zero": int(self.hardware_d_zero.sum()),
            "nonfinite_input": int(self.nonfinite_input.sum()),
            "undefined": int(self.undefined.sum()),
        }


@dataclass(frozen=True, eq=False)
class LightSetFamily:
    """Every scenario of a light set that no capture can pin (D-2, §6), each evaluated.

    bug      : the bug whose scenarios these are ("D-2").
    members  : (M,) member names, in the order they were built.
    sources  : (M,) a sentence each: where that member's set comes from.
    counts   : (M, L) how many entries of each member's set hold light row l (viewer-x8
               holds the viewer light 8 times: it is summed 8 times).
    lit      : (M, V, 3) the vertex shader's lit under each member, before the fragment
               clamp (what §8 interpolates).
    terms    : (V, L, 3) each light's p_k at each vertex, after its own cap (0 for a light
               in no member's set).
    notes    : members that could not be built, and why.
    """

    bug: str
    members: tuple[str, ...]
    sources: tuple[str, ...]
    counts: FloatArray
    lit: FloatArray
    terms: FloatArray
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for arr in (self.counts, self.lit, self.terms):
            arr.setflags(write=False)

    def index(self, name: str) -> int:
        try:
            return self.members.index(name)
        except ValueError:
            from aclight.errors import ChoiceError

            raise ChoiceError(f"{self.bug} member", name, list(self.members)) from None

    def rows(self, m: int) -> IntArray:
        """Rows of the lights in member m's set."""
        return np.flatnonzero(self.counts[m] > 0).astype(np.int64)

    def contributions(self, m: int) -> FloatArray:
        """(V, L, 3) each light's term as member m sums it (times its count)."""
        return self.counts[m][None, :, None] * self.terms


@dataclass(frozen=True, eq=False)
class EngineResult:
    """What an engine puts on screen at each vertex (before texture), and how it got there.

    The decomposition always adds up:
        total = light_sum_used + ambient_term + sun_term + Σ_{l ∉ light sum} contributions[:, l]
        color = the engine's final clamp of total

    engine         : registry name.
    color          : (V, 3) on-screen colour at each vertex: saturate(total) for retail and
                     d3d-naive, min(total, 1) for acdream (the fragment clamp at a vertex).
    total          : (V, 3) the colour before the final clamp.
    lit            : (V, 3) acdream only (else None): the vertex shader's `lit`, before the
                     fragment clamp: what is interpolated across each triangle (§5, §8).
    fragment_clamp : True when the final clamp runs per fragment after interpolation
                     (acdream: §8 takes the mean of min(interpolated lit, 1)); False when
                     colours are saturated per vertex and then interpolated (retail, d3d).
    contributions  : (V, L, 3) each light's term as it enters its sum, after its own cap
                     (bake: min(s·c, c)); hardware terms in retail already times m; 0 for
                     lights outside the engine's set.
    in_light_sum   : (L,) lights summed into ``light_sum`` (retail: the static list;
                     acdream: the set S; d3d-naive: every light).
    light_sum      : (V, 3) Σ contributions over ``in_light_sum``, before any cap.
    light_sum_used : (V, 3) the light sum after its own cap (retail: clamp to [0, 1] and the
                     byte; acdream-fixd: min(·, 1)); equal to ``light_sum`` when uncapped.
    light_sum_cap  : how the light sum is capped, in words; None when it is not.
    ambient_term   : (3,) the ambient as added (retail: m·A rounded to a byte).
    sun_term       : (V, 3) the sun as added (0 unless acdream with a valid sun).
    light_set      : (K,) rows of the lights the engine used, in summation order.
    ignored_lights : rows whose type the engine does not model (a spot under the hardware
                     form): they add 0.
    bake, bake_bytes : retail only: E as stored (float), and the stored bytes trunc(255·E)
                     (integer values 0..255 held as float so an undefined vertex is NaN).
    leak_point, leak_source : where the light set was taken from (acdream: the member's
                     centre, or None, and a sentence; §6: the report must say), else None.
    light_set_name : acdream: the name of the set these arrays show ("own:pool",
                     "own:sphere8", "imported", or a D-2 member); else None.
    family         : acdream with D-2 and no member pinned: every member of the family,
                     evaluated (``LightSetFamily``); the arrays above show its first member.
    method         : None when the engine computed every field itself; else the method
                     (``aclight.methods``) that computed color, total, lit and the family's
                     lit, the decomposition fields staying the engine's own dense evaluation.
    """

    engine: str
    color: FloatArray
    total: FloatArray
    lit: FloatArray | None
    fragment_clamp: bool
    contributions: FloatArray
    in_light_sum: BoolArray
    light_sum: FloatArray
    light_sum_used: FloatArray
    light_sum_cap: str | None
    ambient_term: FloatArray
    sun_term: FloatArray
    light_set: IntArray
    diagnostics: VertexDiagnostics
    ignored_lights: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    bake: FloatArray | None = None
    bake_bytes: FloatArray | None = None
    leak_point: FloatArray | None = None
    leak_source: str | None = None
    light_set_name: str | None = None
    family: LightSetFamily | None = None
    method: str | None = None

    def __post_init__(self) -> None:
        for name in ("color", "total", "lit", "contributions", "light_sum", "light_sum_used",
                     "ambient_term", "sun_term", "bake", "bake_bytes", "leak_point", "light_set",
                     "in_light_sum", "ignored_lights"):
            arr = getattr(self, name)
            if isinstance(arr, np.ndarray):
                arr.setflags(write=False)


class EngineFunction(Protocol):
    def __call__(
        self, vertices: VertexArrays, lights: LightArrays, env: Environment, options: Options = ...
    ) -> EngineResult: ...


# --------------------------------------------------------------------------- helpers


def unit_normals(normals: FloatArray) -> tuple[FloatArray, BoolArray]:
    """N̂ = N/|N| and the zero-normal mask; N̂ is NaN where |N| = 0 (as in a shader)."""
    length = np.sqrt(np.einsum("vk,vk->v", normals, normals))
    zero = length == 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        unit = normals / length[:, None]
    return unit, zero


def ambient_as_byte(ambient: FloatArray) -> FloatArray:
    """§4: A rounded to a byte (``aclight.physics.ambient_byte``)."""
    from aclight.physics import ambient_byte

    return ambient_byte(ambient)


def vertex_diagnostics(
    vertices: VertexArrays, zero_normal: BoolArray, hardware_d_zero: IntArray, color: FloatArray
) -> VertexDiagnostics:
    return VertexDiagnostics(
        zero_normal=zero_normal,
        hardware_d_zero=hardware_d_zero,
        nonfinite_input=~vertices.finite,
        undefined=np.isnan(color).any(axis=1),
    )

