"""The one bridge between captured models and the engines' arrays: walls in, per-wall
results out. No I/O, no printing.

- ``light_arrays``, ``environment``, ``cell_arrays``: schema models -> engine inputs, with the
  lights that cannot be used skipped and reported as ``Diagnostic``.
- ``group_walls``: a cell's triangles -> walls (coplanar, edge-connected), named stably.
- ``wall_brightness`` (exact, §8) and ``wall_brightness_sampled`` (k samples a triangle).
- ``compare``: two engines' walls -> Δ luminance, Δ channels, hue shift, a verdict.
- ``explain``: one wall's vertices -> each light's term, the running sum, where clamps cut.
- ``ground_truth``: the retail engine's bake bytes against the captured `Vertex.diffuse`.
- ``evaluate_frame``: all of the above for one ``Frame``.

Section numbers (§n) refer to ``docs/lighting-models.md``.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aclight.colour import colour_difference
from aclight.engines import ENGINES, get_engine
from aclight.engines.base import (
    DEFAULT_OPTIONS,
    LIGHT_TYPE_CODES,
    EngineResult,
    Environment,
    LightArrays,
    Options,
    RigidTransform,
    VertexArrays,
    quaternion_matrix,
)
from aclight.errors import AclightError, SceneStageError, UsageError
from aclight.parse import to_model
from aclight.parse.stream import CellData, FrameData
from aclight.schemas import (
    Capture, Cell, Diagnostic, Frame, Light, LightRef, Model, Placement, slot_label,
)

RGB = tuple[float, float, float]
Verdict = str
"""One of "blown out", "too dark", "hue shifted", "matches", "undefined", "undetermined", or
a brightness verdict and "hue shifted" joined by ", " ("too dark, hue shifted")."""

# ----------------------------------------------------------------------------- tolerances

STEP = 1 / 255
"""One 8-bit step of a channel or of luminance: the retail pipeline's resolution, and the
unit of every tolerance the user gives."""

COPLANAR_ANGLE_DEG = 0.5
"""Two triangles are one wall only if their normals differ by at most this: float32 noise
tilts a 10 cm triangle by < 0.01°, while authored faceted surfaces turn by degrees."""

PLANE_OFFSET_M = 1e-3
"""...and every vertex of the joining triangle lies within 1 mm of the seed's plane: far
above float32 position noise at cell scale (~4e-6 m at 50 m), far below any real step."""

WELD_M = 1e-4
"""Vertices closer than 0.1 mm count as one for edge connectivity: meshes duplicate a
corner per face or UV seam at exactly (or float32-nearly) the same point."""

DEGENERATE_AREA_M2 = 1e-9
"""A triangle below 1e-9 m² (a sliver under ~30 µm a side) has no reliable normal: it joins
no wall and adds nothing to any mean (it would weigh nothing anyway)."""

SATURATED = 1.0 - 1e-6
"""§8: a channel at or above 1 − 1e-6 counts as saturated (float rounding of a clamp)."""

DARK_FOR_CHROMA = 1 / 255
"""Below one 8-bit step of luminance a colour has no chromaticity to compare after
brightness is matched: its channels are compared as they are."""

QUATERNION_NORM_TOLERANCE = 1e-3
"""A placement quaternion further than this from unit length is normalised and reported:
float32 storage keeps |q| within ~1e-7 of 1, so a larger error means a bad capture."""

LUMINANCE_WEIGHTS = (0.2126, 0.7152, 0.0722)
"""§8: Y = 0.2126 R + 0.7152 G + 0.0722 B."""


class EvaluateError(SceneStageError):
    """A model or result that cannot be evaluated (bad triangle index, missing placement,
    unknown wall, an engine result that lacks what was asked)."""


class FrameChoiceError(EvaluateError, UsageError):
    """A frame asked for by number that the capture does not have (a usage error)."""


class WallChoiceError(EvaluateError, UsageError):
    """A wall asked for by name that the scene does not have, or more than one has."""


# ----------------------------------------------------------------------------- models -> arrays


@dataclass(frozen=True, eq=False)
class LightConversion:
    """A frame's lights as engine arrays. ``refs[row]`` names the captured light of each
    row; ``skipped`` reports each light left out and why."""

    lights: LightArrays
    refs: tuple[LightRef, ...]
    skipped: tuple[Diagnostic, ...]


def light_heading(orientation: Sequence[float]) -> tuple[float, float, float]:
    """A light frame's heading: its +y axis turned by its quaternion (w, x, y, z) (§2)."""
    rot = quaternion_matrix(*orientation)
    return tuple(float(x) for x in rot[:, 1])  # type: ignore[return-value]


def light_arrays(lights: Iterable[Light]) -> LightConversion:
    """The captured lights as ``LightArrays``, in capture order.

    A light is skipped, and reported, when a field an engine needs is missing (type,
    position, colour, intensity, falloff; and the orientation of a directional light) or
    not finite. ``is_dynamic`` comes from the list the light was captured in (§1).
    """
    rows: list[tuple] = []
    refs: list[LightRef] = []
    skipped: list[Diagnostic] = []
    for light in lights:
        ref = LightRef.model_construct(list=light.list, index=light.index)
        label = f"{light.list} light #{light.index}"
        needed = {
            "type": light.type,
            "position": light.position,
            "color": light.color,
            "intensity": light.intensity,
            "falloff": light.falloff,
        }
        if light.type == "directional":
            needed["orientation"] = light.orientation
        missing = [name for name, value in needed.items() if value is None]
        if missing:
            skipped.append(Diagnostic.model_construct(
                line=light.line, severity="warning", code="light-missing-field", light=ref,
                message=f"{label} skipped: {', '.join(missing)} not captured",
            ))
            continue
        numbers = {k: np.asarray(v, dtype=np.float64) for k, v in needed.items() if k != "type"}
        bad = [name for name, value in numbers.items() if not np.isfinite(value).all()]
        if bad:
            shown = ", ".join(f"{name} = {needed[name]!r}" for name in bad)
            skipped.append(Diagnostic.model_construct(
                line=light.line, severity="warning", code="light-non-finite", light=ref,
                message=f"{label} skipped: {shown} is not finite",
            ))
            continue
        usable_frame = (light.orientation is not None and np.isfinite(light.orientation).all()
                        and any(light.orientation))
        if light.type == "directional" and not usable_frame:
            skipped.append(Diagnostic.model_construct(
                line=light.line, severity="warning", code="light-bad-orientation", light=ref,
                message=f"{label} skipped: a directional light needs a rotation; orientation = "
                        f"{light.orientation!r}",
            ))
            continue
        # only a directional light reads its heading (§2); the others may lack a frame
        heading = light_heading(light.orientation) if usable_frame else (math.nan,) * 3
        rows.append((light.position, light.color, light.intensity, light.falloff,
                     LIGHT_TYPE_CODES[light.type], heading, light.list == "dynamic", light.index))
        refs.append(ref)
    if not rows:
        return LightConversion(LightArrays.empty(), (), tuple(skipped))
    cols = list(zip(*rows))
    arrays = LightArrays(
        position=np.array(cols[0], dtype=np.float64),
        color=np.array(cols[1], dtype=np.float64),
        intensity=np.array(cols[2], dtype=np.float64),
        falloff=np.array(cols[3], dtype=np.float64),
        type=np.array(cols[4], dtype=np.int64),
        heading=np.array(cols[5], dtype=np.float64),
        is_dynamic=np.array(cols[6], dtype=bool),
        index=np.array(cols[7], dtype=np.int64),
    )
    return LightConversion(arrays, tuple(refs), tuple(skipped))


def environment(frame: Frame) -> tuple[Environment, tuple[Diagnostic, ...]]:
    """A frame's ambient and sun as an ``Environment``, and what had to be assumed.

    Missing ambient: black (reported). Missing or non-finite sun while the capture marks
    it valid: no sun (reported). ``sunlight_valid`` missing: not valid.
    """
    notes: list[Diagnostic] = []
    ambient = frame.ambient_color
    if ambient is None or not np.isfinite(ambient).all():
        notes.append(Diagnostic.model_construct(
            line=frame.line, severity="warning", code="ambient-missing",
            message=f"frame {frame.index}: ambient_color is {ambient!r}: black used",
        ))
        ambient = (0.0, 0.0, 0.0)
    valid = bool(frame.sunlight_valid)
    color, vector = frame.sunlight_color, frame.sunlight
    if valid and (color is None or vector is None or not np.isfinite([*color, *vector]).all()):
        notes.append(Diagnostic.model_construct(
            line=frame.line, severity="warning", code="sun-missing",
            message=f"frame {frame.index}: the sun is marked valid but sunlight_color = {color!r}, "
                    f"sunlight = {vector!r}: no sun used",
        ))
        valid = False
    if not valid:
        color = vector = (0.0, 0.0, 0.0)
    return Environment(np.array(ambient), np.array(color), np.array(vector), valid), tuple(notes)


def placement_transform(placement: Placement) -> RigidTransform:
    """A cell's placement as a rigid transform (local -> landblock): the quaternion
    (w, x, y, z), normalised, then the origin."""
    return RigidTransform.from_quaternion(placement.rotation, placement.origin)


def cell_arrays(cell: Cell) -> VertexArrays:
    """A cell's vertices moved into landblock space by its placement, with the placement
    kept so the retail bake can run in the cell's own frame (§2)."""
    if cell.placement is None:
        raise EvaluateError(f"cell 0x{cell.cell_id:08x} (line {cell.line}) has no placement: "
                            "its vertices cannot be put in landblock space")
    positions = np.array([v.position for v in cell.vertices], dtype=np.float64).reshape(-1, 3)
    normals = np.array([v.normal for v in cell.vertices], dtype=np.float64).reshape(-1, 3)
    return VertexArrays.from_local(positions, normals, placement_transform(cell.placement))


# ----------------------------------------------------------------------------- walls


def cell_label(cell_id: int, full: bool = False) -> str:
    """``c0105`` (the cell's low 16 bits: unique within one landblock) or, with ``full``,
    ``ca9b40105``."""
    return f"c{cell_id:08x}" if full else f"c{cell_id & 0xFFFF:04x}"


@dataclass(frozen=True, eq=False)
class Wall:
    """One wall: coplanar, edge-connected triangles of one cell (§8).

    name           : ``<cell label>/w<n>``, n counting walls in the order of their first
                     triangle: stable for the same mesh.
    triangles      : (T, 3) vertex indices into the cell's vertices.
    triangle_rows  : (T,) rows of those triangles in ``Cell.triangles``.
    triangle_areas : (T,) m².
    normal, offset : the plane n·x = offset of the wall's first triangle (cell-local, m).
    """

    name: str
    cell_id: int
    number: int
    triangles: NDArray[np.int64]
    triangle_rows: NDArray[np.int64]
    triangle_areas: NDArray[np.float64]
    normal: NDArray[np.float64]
    offset: float

    @property
    def area(self) -> float:
        return float(self.triangle_areas.sum())

    @property
    def vertex_indices(self) -> NDArray[np.int64]:
        # indices are small and ≥ 0: a bincount sorts and dedups them, and unlike np.unique
        # does not pull in numpy.ma (a sixth of `aclight diff`'s start-up)
        if self.triangles.size == 0:
            return np.zeros(0, dtype=np.int64)
        return np.flatnonzero(np.bincount(self.triangles.ravel())).astype(np.int64)


@dataclass(frozen=True, eq=False)
class CellGeometry:
    """A cell's walls and the triangles that joined none (degenerate ones)."""

    cell_id: int
    label: str
    walls: tuple[Wall, ...]
    degenerate_triangles: NDArray[np.int64]


def group_triangles(
    positions: ArrayLike, triangles: ArrayLike, cell_id: int = 0, label: str | None = None
) -> CellGeometry:
    """Group triangles into walls: a wall grows from its lowest-numbered free triangle
    across shared edges (vertices welded within ``WELD_M``) to triangles whose normal is
    within ``COPLANAR_ANGLE_DEG`` of the seed's and whose vertices lie within
    ``PLANE_OFFSET_M`` of the seed's plane. Comparing with the seed, not the neighbour,
    keeps a slowly bending surface from drifting into one wall.

    positions : (V, 3) m (any one frame: cell-local in practice).
    triangles : (T, 3) vertex indices.
    """
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    tri = np.asarray(triangles).reshape(-1, 3)
    if tri.size and (not np.issubdtype(tri.dtype, np.integer)):
        raise EvaluateError(f"triangle indices must be integers; got dtype {tri.dtype}")
    tri = tri.astype(np.int64)
    label = cell_label(cell_id) if label is None else label
    if tri.size:
        bad = (tri < 0) | (tri >= pos.shape[0])
        if bad.any():
            row = int(np.flatnonzero(bad.any(axis=1))[0])
            raise EvaluateError(
                f"{label}: triangle {row} = {tuple(tri[row].tolist())} indexes past the "
                f"{pos.shape[0]} vertices (valid: 0..{pos.shape[0] - 1})"
            )
    a, b, c = pos[tri[:, 0]], pos[tri[:, 1]], pos[tri[:, 2]]
    cross = np.cross(b - a, c - a)
    length = np.linalg.norm(cross, axis=1)
    area = length / 2.0
    usable = np.isfinite(area) & (area > DEGENERATE_AREA_M2)
    with np.errstate(divide="ignore", invalid="ignore"):
        normal = cross / length[:, None]

    finite_v = np.isfinite(pos).all(axis=1)
    keys = np.where(finite_v[:, None], np.round(np.nan_to_num(pos) / WELD_M), 0).astype(np.int64)
    # a non-finite vertex welds with nothing: give it a key no finite vertex can have
    keys = np.concatenate([keys, np.where(finite_v, -1, np.arange(pos.shape[0]))[:, None]], axis=1)
    _, weld = np.unique(keys, axis=0, return_inverse=True) if pos.shape[0] else (None, np.zeros(0, np.int64))
    weld = np.asarray(weld).reshape(-1)
    welded = weld[tri] if tri.size else tri

    neighbours, start = _edge_neighbours(welded, usable)
    cos_tol = math.cos(math.radians(COPLANAR_ANGLE_DEG))
    owner = np.full(tri.shape[0], -1, dtype=np.int64)
    walls: list[Wall] = []
    corners = pos[tri] if tri.size else np.zeros((0, 3, 3))
    # a wall is the seed's edge-connected component among the free triangles that pass the
    # seed's tests; the tests compare with the seed only, so the set does not depend on the
    # order the component is walked in: a whole frontier is taken at once
    for seed in np.flatnonzero(usable):
        if owner[seed] >= 0:
            continue
        number = len(walls)
        n0 = normal[seed]
        offset0 = float(n0 @ a[seed])
        owner[seed] = number
        members = [np.array([seed], dtype=np.int64)]
        frontier = members[0]
        while frontier.size:
            lo, hi = start[frontier], start[frontier + 1]
            counts = hi - lo
            if not counts.sum():
                break
            index = np.repeat(lo - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts) + np.arange(counts.sum())
            other = np.sort(neighbours[index])  # sorted, each once (np.unique imports numpy.ma)
            other = other[np.concatenate(([True], other[1:] != other[:-1]))] if other.size else other
            other = other[owner[other] < 0]
            if other.size == 0:
                break
            facing = normal[other] @ n0
            c = corners[other]
            off = np.abs(c[:, :, 0] * n0[0] + c[:, :, 1] * n0[1] + c[:, :, 2] * n0[2] - offset0).max(axis=1)
            # written as "not rejected", as a NaN passes the walk's tests
            take = other[~(facing < cos_tol) & ~(off > PLANE_OFFSET_M)]
            owner[take] = number
            members.append(take)
            frontier = take
        rows = np.sort(np.concatenate(members))
        walls.append(Wall(
            name=f"{label}/w{number}", cell_id=cell_id, number=number,
            triangles=tri[rows], triangle_rows=rows, triangle_areas=area[rows],
            normal=n0.copy(), offset=offset0,
        ))
    return CellGeometry(cell_id, label, tuple(walls), np.flatnonzero(~usable).astype(np.int64))


def _edge_neighbours(welded: NDArray[np.int64], usable: NDArray[np.bool_]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """For each triangle, the usable triangles that share one of its (welded) edges, as a
    CSR list: neighbours[start[t]:start[t+1]] (a usable triangle only; an edge whose two
    ends weld together joins nothing)."""
    n = welded.shape[0]
    rows = np.flatnonzero(usable)
    if rows.size == 0:
        return np.zeros(0, np.int64), np.zeros(n + 1, np.int64)
    w = welded[rows]
    p = w[:, [0, 1, 2]].reshape(-1)
    q = w[:, [1, 2, 0]].reshape(-1)
    owner = np.repeat(rows, 3)
    keep = p != q
    p, q, owner = p[keep], q[keep], owner[keep]
    key = np.minimum(p, q) * (int(welded.max()) + 1 if welded.size else 1) + np.maximum(p, q)
    order = np.argsort(key, kind="stable")
    key, owner = key[order], owner[order]
    src, dst = [], []
    for off in range(1, key.size):
        same = key[off:] == key[:-off]
        if not same.any():
            break
        a, b = owner[:-off][same], owner[off:][same]
        src += [a, b]
        dst += [b, a]
    if not src:
        return np.zeros(0, np.int64), np.zeros(n + 1, np.int64)
    src_a, dst_a = np.concatenate(src), np.concatenate(dst)
    ok = src_a != dst_a
    src_a, dst_a = src_a[ok], dst_a[ok]
    by = np.argsort(src_a, kind="stable")
    start = np.concatenate([[0], np.cumsum(np.bincount(src_a, minlength=n))]).astype(np.int64)
    return dst_a[by].astype(np.int64), start


def group_walls(cell: Cell, label: str | None = None) -> CellGeometry:
    """A captured cell's walls (see ``group_triangles``), from its cell-local vertices."""
    positions = np.array([v.position for v in cell.vertices], dtype=np.float64).reshape(-1, 3)
    return group_triangles(positions, cell.triangles, cell.cell_id, label)


# ----------------------------------------------------------------------------- §8 brightness


def clipped_linear_mean(values: ArrayLike, ceiling: float = 1.0) -> NDArray[np.float64]:
    """The exact mean over a triangle of min(f, ceiling), f linear with vertex values
    f₀, f₁, f₂ on the last axis (§8: acdream's fragment clamp). Vectorised over the other
    axes; NaN wherever a vertex value is NaN.

    With h = f − ceiling and its vertex values sorted a ≤ b ≤ c,

        mean min(f, ceiling) = ceiling + mean(h) − mean(h⁺),   mean(h) = (a + b + c)/3

        mean(h⁺) = 0                                       c ≤ 0   (never reaches the ceiling)
                 = (a + b + c)/3                           a ≥ 0   (clamped everywhere)
                 = c³ / (3 (c − a)(c − b))                 b ≤ 0 < c
                 = (a + b + c)/3 − a³ / (3 (b − a)(c − a))   a < 0 ≤ b

    One vertex above: the part where h > 0 is the corner triangle at c, cut where h = 0 on
    its two edges at fractions c/(c−a) and c/(c−b): its share of the area is their
    product and h's mean on it is c/3. Two above: the same argument for (−h)⁺, whose only
    positive corner is a, and h⁺ = h + (−h)⁺. (Both agree at b = 0; the whole is the
    divided difference 2·[a, b, c] of x⁺³/6, by Hermite-Genocchi.) Each case is evaluated
    as (c/3)·(c/(c−a))·(c/(c−b)) — ratios in (0, 1] — so close vertex values lose nothing.
    """
    f = np.asarray(values, dtype=np.float64)
    if f.shape[-1:] != (3,):
        raise EvaluateError(f"clipped_linear_mean needs the 3 vertex values on the last axis; got shape {f.shape}")
    h = np.sort(f - ceiling, axis=-1)
    a, b, c = h[..., 0], h[..., 1], h[..., 2]
    mean_h = (a + b + c) / 3.0
    with np.errstate(divide="ignore", invalid="ignore"):
        one_above = (c / 3.0) * (c / (c - a)) * (c / (c - b))
        two_above = mean_h + (-a / 3.0) * (a / (b - a)) * (a / (c - a))
    excess = np.where(c <= 0.0, 0.0, np.where(a >= 0.0, mean_h, np.where(b <= 0.0, one_above, two_above)))
    out = ceiling + mean_h - excess
    return np.where(np.isnan(f).any(axis=-1), np.nan, out)


def triangle_samples(k: int) -> NDArray[np.float64]:
    """(k, 3) barycentric weights of k = n² samples: the centroids of the n² congruent
    triangles of an n-fold subdivision (a barycentric grid). Each sample stands for the same
    area, so their plain mean is a quadrature (exact for a linear function). k = 1 is the
    centroid: the clamp of the mean."""
    n = math.isqrt(k) if isinstance(k, int) and k > 0 else 0
    if n == 0 or n * n != k:
        lower = max(1, math.isqrt(max(int(k), 1)))
        raise EvaluateError(
            f"samples per triangle must be a perfect square n² (a barycentric grid); got {k!r} "
            f"(nearest: {lower * lower}, {(lower + 1) ** 2})"
        )
    pts = []
    for i in range(n):
        for j in range(n - i):
            pts.append(((i + 1 / 3) / n, (j + 1 / 3) / n))
            if i + j <= n - 2:
                pts.append(((i + 2 / 3) / n, (j + 2 / 3) / n))
    uv = np.array(pts)
    return np.column_stack([1.0 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]])


def sampled_triangle_mean(values: ArrayLike, k: int, ceiling: float | None = 1.0) -> NDArray[np.float64]:
    """The mean over k grid samples (``triangle_samples``) of min(f, ceiling) (or of f with
    ``ceiling`` None): the approximation of ``clipped_linear_mean``."""
    f = np.asarray(values, dtype=np.float64)
    samples = f @ triangle_samples(k).T
    if ceiling is not None:
        samples = np.minimum(samples, ceiling)
    return samples.mean(axis=-1)


class WallRange(Model):
    """A wall's brightness over every member of a light-set family (D-2, §6): the range
    of its luminance Y, which member gives each end, and every member's mean colour."""

    family: str
    members: tuple[str, ...]
    member_rgb: tuple[RGB, ...]
    member_luminance: tuple[float, ...]
    min: float
    max: float
    min_member: str
    max_member: str
    min_rgb: RGB
    max_rgb: RGB


class WallBrightness(Model):
    """One engine's brightness of one wall (§8), before texture. For an engine whose light
    set is a family (``range`` set), the single-valued fields hold the member at the
    range's lower end."""

    wall: str
    cell_id: int
    engine: str
    method: Literal["exact", "sampled"]
    samples_per_triangle: int | None
    mean_rgb: RGB
    luminance: float
    max_channel: float
    saturated_share: float
    vertices: int
    undefined_vertices: int
    area: float
    range: WallRange | None = None


def _triangle_means(wall: Wall, lit_or_color: NDArray[np.float64], fragment_clamp: bool,
                    k: int | None) -> NDArray[np.float64]:
    """(..., T, 3) each triangle's mean on-screen colour per channel, from per-vertex
    values (..., V, 3): acdream's lit (``fragment_clamp``) or a saturated colour."""
    f = np.swapaxes(lit_or_color[..., wall.triangles, :], -1, -2)  # (..., T, 3 channels, 3 vertices)
    if fragment_clamp:
        return clipped_linear_mean(f) if k is None else sampled_triangle_mean(f, k, 1.0)
    # per-vertex saturated colours interpolated linearly: the centroid is the exact mean
    return f.mean(axis=-1) if k is None else sampled_triangle_mean(f, k, None)


def _wall_means(wall: Wall, values: NDArray[np.float64], fragment_clamp: bool, k: int | None):
    """Area-weighted mean colour (..., 3), and the share of the wall's defined vertices with
    a saturated channel (...,), with the count of undefined vertices (...,)."""
    means = _triangle_means(wall, values, fragment_clamp, k)
    weights = wall.triangle_areas
    mean = (weights[:, None] * means).sum(axis=-2) / weights.sum()
    colors = np.minimum(values[..., wall.vertex_indices, :], 1.0) if fragment_clamp else values[..., wall.vertex_indices, :]
    defined = ~np.isnan(colors).any(axis=-1)
    saturated = ((colors >= SATURATED).any(axis=-1) & defined).sum(axis=-1)
    n_defined = defined.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(n_defined > 0, saturated / np.maximum(n_defined, 1), np.nan)
    return mean, share, (~defined).sum(axis=-1)


def _brightness(wall: Wall, result: EngineResult, k: int | None) -> WallBrightness:
    if wall.triangles.size and int(wall.triangles.max()) >= result.color.shape[0]:
        raise EvaluateError(
            f"{wall.name} indexes vertex {int(wall.triangles.max())} but the {result.engine!r} "
            f"result has {result.color.shape[0]} vertices"
        )
    if result.fragment_clamp and result.lit is None:
        raise EvaluateError(f"engine {result.engine!r} clamps per fragment but gave no lit")
    family = result.family
    values = result.lit if result.fragment_clamp else result.color
    if family is not None:
        values = family.lit
    mean, share, undefined = _wall_means(wall, values, result.fragment_clamp, k)
    wall_range = None
    if family is not None:
        ys = mean @ np.asarray(LUMINANCE_WEIGHTS)
        rgbs = tuple(_rgb(m) for m in mean)
        if np.isnan(ys).all():
            lo = hi = 0
        else:
            lo, hi = int(np.nanargmin(ys)), int(np.nanargmax(ys))
        wall_range = WallRange.model_construct(
            family=family.bug, members=family.members, member_rgb=rgbs,
            member_luminance=tuple(float(y) for y in ys),
            min=float(ys[lo]), max=float(ys[hi]), min_member=family.members[lo], max_member=family.members[hi],
            min_rgb=rgbs[lo], max_rgb=rgbs[hi],
        )
        mean, share, undefined = mean[lo], share[lo], undefined[lo]
    return WallBrightness.model_construct(
        wall=wall.name, cell_id=wall.cell_id, engine=result.engine,
        method="exact" if k is None else "sampled", samples_per_triangle=k,
        mean_rgb=_rgb(mean),
        luminance=luminance(mean),
        max_channel=float(np.max(mean)),
        saturated_share=float(share),
        vertices=int(wall.vertex_indices.size),
        undefined_vertices=int(undefined),
        area=wall.area,
        range=wall_range,
    )


def luminance(rgb: ArrayLike) -> float:
    """§8: Y = 0.2126 R + 0.7152 G + 0.0722 B."""
    return float(np.dot(np.asarray(rgb, dtype=np.float64), LUMINANCE_WEIGHTS))


def wall_brightness(wall: Wall, result: EngineResult) -> WallBrightness:
    """The exact §8 brightness of a wall under one engine (under each member of its
    light-set family, when it has one: ``WallBrightness.range``).

    retail / d3d-naive (``fragment_clamp`` False): colours are saturated per vertex and
    interpolated linearly, so a triangle's mean is the mean of its 3 vertex colours.
    acdream (``fragment_clamp`` True): `lit` is interpolated and each fragment takes
    min(·, 1): a triangle's mean is ``clipped_linear_mean`` of its vertices' lit, per
    channel (not the clamp of the mean). The wall's mean weights triangles by area.
    Also: Y of the mean, its largest channel, the share of the wall's (defined) vertices
    with a channel ≥ 1 − 1e-6.
    """
    return _brightness(wall, result, None)


def wall_brightness_sampled(wall: Wall, result: EngineResult, k: int) -> WallBrightness:
    """As ``wall_brightness``, but each triangle's mean taken over k = n² barycentric grid
    samples (``triangle_samples``): the approximation to chart against the exact form."""
    triangle_samples(k)  # validates k
    return _brightness(wall, result, k)


def cell_brightness(geometry: CellGeometry, result: EngineResult, k: int | None = None) -> tuple[WallBrightness, ...]:
    """Every wall of a cell under one engine (exact, or sampled with k)."""
    return tuple(_brightness(w, result, k) for w in geometry.walls)


# ----------------------------------------------------------------------------- compare


class WallComparison(Model):
    """Engine ``engine`` against ``reference`` on one wall; every Δ is engine − reference.

    delta_max_channel     : Δ of the wall's largest channel (§8's "largest channel").
    largest_channel_delta : the signed per-channel Δ of largest magnitude, and its channel.
    hue_shift_deg         : b's CIELAB hue angle minus a's, degrees in (−180, 180] (§8);
                            NaN when either is a near-grey (chroma below 2).
    delta_rgb_steps       : (ΔR, ΔG, ΔB) in 8-bit steps.
    colour_offset_steps   : the largest channel Δ once a is scaled to b's luminance, in
                            steps: what no change of brightness explains.
    delta_e2000           : CIEDE2000 of the two colours read as sRGB (1 ≈ just noticeable).
    hue_a_deg, hue_b_deg, chroma_a, chroma_b : CIELAB (D65) hue angle and chroma C*ab.
    verdicts              : the verdict's parts ("too dark", "hue shifted").
    """

    wall: str
    reference: str
    engine: str
    reference_luminance: float
    luminance: float
    delta_luminance: float
    delta_max_channel: float
    largest_channel_delta: float
    largest_delta_channel: Literal["R", "G", "B"]
    hue_shift_deg: float
    verdict: Verdict
    reference_rgb: RGB | None = None
    rgb: RGB | None = None
    reference_member: str | None = None
    member: str | None = None
    delta_luminance_range: tuple[float, float] | None = None
    undetermined_by: str | None = None
    verdicts: tuple[str, ...] = ()
    delta_rgb_steps: RGB | None = None
    colour_offset_steps: float | None = None
    delta_e2000: float | None = None
    hue_a_deg: float | None = None
    hue_b_deg: float | None = None
    chroma_a: float | None = None
    chroma_b: float | None = None


def colour_offset(a: ArrayLike, b: ArrayLike) -> float:
    """The largest |b_k − a_k·(Y_b/Y_a)|: how far b's colour is from a's once a is scaled
    to b's luminance (a change of brightness alone gives 0). With a darker than
    ``DARK_FOR_CHROMA``, max |b_k − a_k|. Same units as the inputs."""
    u, v = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    ya, yb = luminance(u), luminance(v)
    scaled = u * (yb / ya) if ya >= DARK_FOR_CHROMA else u
    return float(np.abs(v - scaled).max())


def _by_wall(results: Sequence[WallBrightness] | Mapping[str, WallBrightness]) -> dict[str, WallBrightness]:
    if isinstance(results, Mapping):
        return dict(results)
    return {r.wall: r for r in results}


def compare(
    a_results: Sequence[WallBrightness] | Mapping[str, WallBrightness],
    b_results: Sequence[WallBrightness] | Mapping[str, WallBrightness],
    tolerance_steps: float = 1.0,
) -> tuple[WallComparison, ...]:
    """Walls of engine b against the same walls of reference a, in a's order, within
    ``tolerance_steps`` 8-bit steps (of Y and of each channel; the unit of every tolerance
    aclight takes, ``auto``'s and the bench's included).

    Verdict, first that applies:
      "undefined"   either mean is NaN (a zero normal under acdream);
    where either side's light set is a family (``WallBrightness.range``, D-2, §6), over
    ΔY's range [min, max] across its members:
      "blown out"   min ΔY > tolerance (brighter under every member);
      "too dark"    max ΔY < −tolerance (darker under every member);
      "undetermined" otherwise: some member lands within the tolerance, or the range
                    straddles it, so the capture cannot tell;
    else:
      "blown out"   ΔY > tolerance;
      "too dark"    ΔY < −tolerance;
    and, with either of those or alone (§8: verdicts judge colour):
      "hue shifted" the colours differ by more than ``tolerance`` in some channel once
                    brightness is matched (``colour_offset``), or, with ΔY in tolerance, in
                    some channel at all: a Y that matches with a colour that does not is
                    never "matches";
      "matches"     none of these (the default, one step: the retail pipeline's resolution).
    CIEDE2000 and the CIELAB hue angles are reported beside (``aclight.colour``).
    """
    tolerance = tolerance_steps * STEP
    a, b = _by_wall(a_results), _by_wall(b_results)
    missing_b = [w for w in a if w not in b]
    missing_a = [w for w in b if w not in a]
    if missing_a or missing_b:
        raise EvaluateError(
            "compare needs the same walls on both sides; "
            + "; ".join(p for p in (
                f"missing from b: {', '.join(missing_b)}" if missing_b else "",
                f"missing from a: {', '.join(missing_a)}" if missing_a else "",
            ) if p)
        )
    out = []
    for name, ra in a.items():
        rb = b[name]
        rgb_a, y_a, member_a = _side(ra)
        rgb_b, y_b, member_b = _side(rb)
        spread = None
        if ra.range is not None or rb.range is not None:
            # each side's ends: a family spans [min, max], a single result is one point;
            # the nearest members are the ones the single-valued fields report
            lo_a, hi_a = (ra.range.min, ra.range.max) if ra.range else (ra.luminance,) * 2
            lo_b, hi_b = (rb.range.min, rb.range.max) if rb.range else (rb.luminance,) * 2
            spread = (lo_b - hi_a, hi_b - lo_a)
            if ra.range is not None:
                rgb_a, y_a, member_a = _nearest(ra.range, rb.luminance)
            if rb.range is not None:
                rgb_b, y_b, member_b = _nearest(rb.range, y_a)
        delta = np.subtract(rgb_b, rgb_a)
        big = int(np.nanargmax(np.abs(delta))) if not np.isnan(delta).all() else 0
        d_y = y_b - y_a
        verdicts: list[str] = []
        undetermined_by = None
        offset = colour_offset(rgb_a, rgb_b) if not np.isnan(delta).any() else math.nan
        if np.isnan(delta).any() or (spread is not None and np.isnan(spread).any()):
            verdicts.append("undefined")
        else:
            low, high = spread if spread is not None else (d_y, d_y)
            if low > tolerance:
                verdicts.append("blown out")
            elif high < -tolerance:
                verdicts.append("too dark")
            elif spread is not None:  # some member lands within the tolerance of the other side
                verdicts.append("undetermined")
                undetermined_by = (ra.range or rb.range).family  # type: ignore[union-attr]
            brightness_explains = bool(verdicts)  # blown out / too dark already say it differs
            if undetermined_by is None and (
                offset > tolerance or (not brightness_explains and np.abs(delta).max() > tolerance)
            ):
                verdicts.append("hue shifted")
            if not verdicts:
                verdicts.append("matches")
        verdict = ", ".join(verdicts)
        shown_a = np.clip(np.asarray(rgb_a, dtype=np.float64), 0.0, 1.0)
        shown_b = np.clip(np.asarray(rgb_b, dtype=np.float64), 0.0, 1.0)
        cd = colour_difference(tuple(shown_a), tuple(shown_b))
        hue = cd.hue_shift_deg
        out.append(WallComparison.model_construct(
            wall=name, reference=ra.engine, engine=rb.engine,
            reference_luminance=y_a, luminance=y_b, delta_luminance=d_y,
            delta_max_channel=float(np.max(rgb_b) - np.max(rgb_a)),
            largest_channel_delta=float(delta[big]), largest_delta_channel="RGB"[big],  # type: ignore[arg-type]
            hue_shift_deg=hue, verdict=verdict,
            reference_rgb=_rgb(rgb_a), rgb=_rgb(rgb_b), reference_member=member_a, member=member_b,
            delta_luminance_range=None if spread is None else (float(spread[0]), float(spread[1])),
            undetermined_by=undetermined_by, verdicts=tuple(verdicts),
            delta_rgb_steps=_rgb(delta * 255.0), colour_offset_steps=offset * 255.0,
            delta_e2000=cd.delta_e2000, hue_a_deg=cd.hue_a_deg, hue_b_deg=cd.hue_b_deg,
            chroma_a=cd.chroma_a, chroma_b=cd.chroma_b,
        ))
    return tuple(out)


def _side(b: WallBrightness) -> tuple[RGB, float, str | None]:
    return b.mean_rgb, b.luminance, None


def _nearest(r: WallRange, y: float) -> tuple[RGB, float, str]:
    """The family member whose Y is nearest ``y`` (the first of equals, in member order)."""
    ys = np.asarray(r.member_luminance, dtype=np.float64)
    if np.isnan(ys).all():
        return r.min_rgb, r.min, r.min_member
    m = int(np.nanargmin(np.abs(ys - y))) if np.isfinite(y) else 0
    return r.member_rgb[m], float(ys[m]), r.members[m]


# ----------------------------------------------------------------------------- explain


class LightStep(Model):
    """One light's term at a vertex, after its own cap, and the running sum after it."""

    light: LightRef | None
    row: int
    term: RGB
    running: RGB


class VertexExplanation(Model):
    vertex: int
    light_sum_steps: tuple[LightStep, ...] = ()
    """Lights of the light sum that add something, in the engine's summation order."""
    light_sum: RGB
    light_sum_cap: str | None
    light_sum_after_cap: RGB
    light_sum_cut: tuple[bool, bool, bool]
    """Channels where the light sum alone passes 1 and a cap cuts it (retail's bake clamp,
    Fix D-1's min(Σp, 1))."""
    ambient: RGB
    sun: RGB
    other_steps: tuple[LightStep, ...] = ()
    """Lights outside the light sum (retail's hardware lights, m·term), running from
    light sum + ambient + sun."""
    total: RGB
    final_clamp: str
    color: RGB
    final_cut: tuple[bool, bool, bool]
    """Channels where ambient + sun + lights passes 1 and the final clamp cuts it."""


class FamilyMember(Model):
    """One member of a light-set family (D-2) on one wall: its set and the wall under it."""

    member: str
    source: str
    lights: tuple[LightRef, ...]
    """The lights of its set, in summation order (a light entered twice listed once)."""
    rgb: RGB
    luminance: float


class WallExplanation(Model):
    wall: str
    engine: str
    leak_source: str | None
    vertices: tuple[VertexExplanation, ...]
    vertices_light_sum_cut: int
    vertices_final_cut: int
    light_set: str | None = None
    """The set the vertices are explained under (acdream: "own:pool", a D-2 member, …)."""
    family: tuple[FamilyMember, ...] = ()
    """Every member of the light-set family on this wall (D-2 unpinned), else empty."""
    place: WallPlace | None = None
    """Where the wall is (label, centroid, normal, area)."""


def _rgb(x: ArrayLike) -> RGB:
    return tuple(float(v) for v in np.asarray(x, dtype=np.float64))  # type: ignore[return-value]


def _flags(x: ArrayLike) -> tuple[bool, bool, bool]:
    return tuple(bool(v) for v in np.asarray(x))  # type: ignore[return-value]


def explain(wall: Wall, result: EngineResult, refs: Sequence[LightRef] | None = None) -> WallExplanation:
    """How one engine reaches each vertex colour of a wall: every light that adds something,
    the running sum, and where the clamps cut in (the light sum alone vs ambient + sun +
    lights). ``refs[row]`` names each light row (``LightConversion.refs``)."""
    n_lights = result.contributions.shape[1]
    if refs is not None and len(refs) != n_lights:
        raise EvaluateError(f"explain got {len(refs)} light refs for {n_lights} lights of {result.engine!r}")
    order = [int(r) for r in result.light_set]
    inside = [r for r in order if result.in_light_sum[r]]
    outside = [r for r in order if not result.in_light_sum[r]]
    final = "min(lit, 1) per fragment, after interpolation" if result.fragment_clamp else "saturate per vertex"
    vertices = []
    for v in (int(x) for x in wall.vertex_indices):
        terms = result.contributions[v]
        steps, running = [], np.zeros(3)
        for r in inside:
            running = running + terms[r]
            if np.any(terms[r] != 0):
                steps.append(LightStep(light=refs[r] if refs else None, row=r, term=_rgb(terms[r]), running=_rgb(running)))
        raw = result.light_sum[v]
        after = result.light_sum_used[v]
        running = after + result.ambient_term + result.sun_term[v]
        others = []
        for r in outside:
            running = running + terms[r]
            if np.any(terms[r] != 0):
                others.append(LightStep(light=refs[r] if refs else None, row=r, term=_rgb(terms[r]), running=_rgb(running)))
        total = result.total[v]
        vertices.append(VertexExplanation(
            vertex=v, light_sum_steps=tuple(steps), light_sum=_rgb(raw), light_sum_cap=result.light_sum_cap,
            light_sum_after_cap=_rgb(after),
            light_sum_cut=_flags((raw > 1.0) & (result.light_sum_cap is not None)),
            ambient=_rgb(result.ambient_term), sun=_rgb(result.sun_term[v]), other_steps=tuple(others),
            total=_rgb(total), final_clamp=final, color=_rgb(result.color[v]), final_cut=_flags(total > 1.0),
        ))
    return WallExplanation(
        wall=wall.name, engine=result.engine, leak_source=result.leak_source, vertices=tuple(vertices),
        light_set=result.light_set_name,
        vertices_light_sum_cut=sum(any(x.light_sum_cut) for x in vertices),
        vertices_final_cut=sum(any(x.final_cut) for x in vertices),
    )


# ----------------------------------------------------------------------------- ground truth


class GroundTruth(Model):
    """The ``retail`` engine's baked bytes against the captured `Vertex.diffuse` of a cell.

    Differences are model − captured, in byte steps, over R, G and B (alpha is ignored).
    """

    cell_id: int
    engine: str
    vertices_compared: int
    vertices_without_diffuse: int
    vertices_undefined: int
    channels_compared: int
    channels_equal: int
    fraction_equal: float
    max_step_difference: int
    mean_step_difference: float
    worst_vertex: int | None


def diffuse_bytes(diffuse: int) -> tuple[int, int, int]:
    """(R, G, B) of a D3DCOLOR 0xAARRGGBB."""
    return (diffuse >> 16) & 0xFF, (diffuse >> 8) & 0xFF, diffuse & 0xFF


def ground_truth(cell: Cell, result: EngineResult) -> GroundTruth:
    """Compare an engine's bake bytes with the cell's captured vertex colours."""
    if result.bake_bytes is None:
        raise EvaluateError(
            f"engine {result.engine!r} has no bake: ground truth compares the 'retail' engine's bake bytes"
        )
    if len(cell.vertices) != result.bake_bytes.shape[0]:
        raise EvaluateError(
            f"cell 0x{cell.cell_id:08x} has {len(cell.vertices)} vertices but the result has "
            f"{result.bake_bytes.shape[0]}"
        )
    has = np.array([v.diffuse is not None for v in cell.vertices], dtype=bool)
    captured = np.array([diffuse_bytes(v.diffuse) if v.diffuse is not None else (0, 0, 0)
                         for v in cell.vertices], dtype=np.float64).reshape(-1, 3)
    model = result.bake_bytes
    defined = ~np.isnan(model).any(axis=1)
    use = has & defined
    diff = model[use] - captured[use]
    compared = int(diff.size)
    equal = int((diff == 0).sum())
    worst = None
    if compared:
        worst = int(np.flatnonzero(use)[int(np.abs(diff).max(axis=1).argmax())])
    return GroundTruth(
        cell_id=cell.cell_id, engine=result.engine,
        vertices_compared=int(use.sum()), vertices_without_diffuse=int((~has).sum()),
        vertices_undefined=int((has & ~defined).sum()),
        channels_compared=compared, channels_equal=equal,
        fraction_equal=equal / compared if compared else math.nan,
        max_step_difference=int(np.abs(diff).max()) if compared else 0,
        mean_step_difference=float(diff.mean()) if compared else math.nan,
        worst_vertex=worst,
    )


# ----------------------------------------------------------------------------- one frame


FLOOR_COSINE = math.cos(math.radians(45.0))
"""A wall whose normal is within 45° of +z is a floor (of −z, a ceiling); the rest face a
compass direction: authored surfaces are level or upright, so 45° splits them unambiguously."""

COMPASS = ("north", "east", "south", "west")
"""§8: landblock +y is north, +x east."""


class WallPlace(Model):
    """Where a wall is, so a person can find it in a renderer (§8).

    label          : "floor", "ceiling", or the compass direction its face looks toward
                     ("north": the normal points +y, so it is the room's south wall, seen
                     facing north).
    centroid       : area-weighted centroid, landblock space (m).
    centroid_local : the same in the cell's frame (m).
    normal         : unit normal, landblock space (the authored side: into the room).
    area           : m².
    """

    wall: str
    cell_id: int
    label: str
    centroid: RGB
    centroid_local: RGB
    normal: RGB
    area: float


def wall_label(normal: ArrayLike) -> str:
    """floor / ceiling / north / east / south / west from a landblock-space normal."""
    n = np.asarray(normal, dtype=np.float64)
    if not np.isfinite(n).all() or not n.any():
        return "unknown"
    n = n / np.linalg.norm(n)
    if n[2] >= FLOOR_COSINE:
        return "floor"
    if n[2] <= -FLOOR_COSINE:
        return "ceiling"
    angle = math.degrees(math.atan2(n[0], n[1])) % 360.0  # 0 north, 90 east
    return COMPASS[int(((angle + 45.0) % 360.0) // 90.0)]


def wall_place(wall: Wall, local_positions: ArrayLike, transform: RigidTransform) -> WallPlace:
    pos = np.asarray(local_positions, dtype=np.float64).reshape(-1, 3)
    centres = pos[wall.triangles].mean(axis=1)
    weights = wall.triangle_areas
    local = (weights[:, None] * centres).sum(axis=0) / weights.sum()
    normal = transform.vectors_to_landblock(wall.normal)
    return WallPlace.model_construct(
        wall=wall.name, cell_id=wall.cell_id, label=wall_label(normal),
        centroid=_rgb(transform.points_to_landblock(local)), centroid_local=_rgb(local),
        normal=_rgb(normal), area=wall.area,
    )


@dataclass(frozen=True, eq=False)
class CellEvaluation:
    cell: Cell
    geometry: CellGeometry
    vertices: VertexArrays
    results: Mapping[str, EngineResult]
    brightness: Mapping[str, tuple[WallBrightness, ...]]

    @cached_property  # find_wall, causes, tables and JSON all ask: worked out once
    def places(self) -> tuple[WallPlace, ...]:
        """Where each wall is (label, centroid, normal, area), in wall order."""
        local = np.array([v.position for v in self.cell.vertices], dtype=np.float64).reshape(-1, 3)
        return tuple(wall_place(w, local, self.vertices.transform) for w in self.geometry.walls)

    def wall(self, name: str) -> Wall:
        for w in self.geometry.walls:
            if w.name == name:
                return w
        raise EvaluateError(f"no wall {name!r} in {self.geometry.label} "
                            f"(walls: {', '.join(w.name for w in self.geometry.walls)})")

    def sampled(self, engine: str, k: int) -> tuple[WallBrightness, ...]:
        return cell_brightness(self.geometry, self._result(engine), k)

    def _result(self, engine: str) -> EngineResult:
        try:
            return self.results[engine]
        except KeyError:
            raise EvaluateError(f"engine {engine!r} was not evaluated (evaluated: {', '.join(self.results)})") from None


@dataclass(frozen=True, eq=False)
class FrameEvaluation:
    """Every requested engine on every usable cell of one frame."""

    frame: Frame
    engines: tuple[str, ...]
    options: Options
    lights: LightConversion
    environment: Environment
    cells: tuple[CellEvaluation, ...]
    diagnostics: tuple[Diagnostic, ...] = field(default=())

    def brightness(self, engine: str) -> tuple[WallBrightness, ...]:
        """Every wall of the frame under ``engine``, exact (§8)."""
        if engine not in self.engines:
            raise EvaluateError(f"engine {engine!r} was not evaluated (evaluated: {', '.join(self.engines)})")
        return tuple(b for c in self.cells for b in c.brightness[engine])

    def sampled(self, engine: str, k: int) -> tuple[WallBrightness, ...]:
        return tuple(b for c in self.cells for b in c.sampled(engine, k))

    def places(self) -> dict[str, WallPlace]:
        """Every wall's place, by wall name."""
        return {p.wall: p for c in self.cells for p in c.places}

    def find_wall(self, name: str) -> tuple[CellEvaluation, Wall]:
        """A wall by its name (``c0100/w3``), its label (``c0100/north``, ``c0100/floor``),
        with the cell as its low 16 bits or its full id (``ca9b40100/w3``,
        ``0xA9B40100/north``), in any case. An unknown or ambiguous name raises an
        ``EvaluateError`` listing the valid walls."""
        wanted = name.strip().lower()
        cell_part, _, wall_part = wanted.rpartition("/")
        cell_part = cell_part.removeprefix("0x").removeprefix("c")
        places = self.places()
        hits = []
        for c in self.cells:
            ids = {f"{c.cell.cell_id & 0xFFFF:04x}", f"{c.cell.cell_id:08x}"}
            if cell_part and cell_part not in ids:
                continue
            for w in c.geometry.walls:
                if wall_part in (f"w{w.number}", places[w.name].label) or wanted == w.name.lower():
                    hits.append((c, w))
        if len(hits) == 1:
            return hits[0]
        listing = ", ".join(f"{w.name} ({places[w.name].label})" for c in self.cells for w in c.geometry.walls)
        if hits:
            shown = ", ".join(f"{w.name}" for _, w in hits)
            raise WallChoiceError(f"wall {name!r} is ambiguous: {shown} (name one by number)")
        names = [w.name for c in self.cells for w in c.geometry.walls]
        close = difflib.get_close_matches(name, names, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise WallChoiceError(f"no wall {name!r} in frame {self.frame.index}{hint} (walls: {listing})")

    def explain(self, wall: str, engine: str, member: str | None = None) -> WallExplanation:
        """One wall under one engine. Where the engine's light set is a family (D-2), every
        member is listed with the wall's colour under it, and the vertices are explained
        under ``member`` (default: the member at the top of the wall's range)."""
        cell, w = self.find_wall(wall)
        result = cell._result(engine)
        place = next(p for p in cell.places if p.wall == w.name)
        if result.family is None:
            return explain(w, result, self.lights.refs).model_copy(update={"place": place})
        family = result.family
        brightness = next(b for b in cell.brightness[engine] if b.wall == w.name)
        chosen = member or (brightness.range.max_member if brightness.range else family.members[0])
        family.index(chosen)  # a ChoiceError naming the members
        pinned = get_engine(engine)(cell.vertices, self.lights.lights, self.environment,
                                    dataclasses.replace(self.options, leak=chosen))
        members = tuple(
            FamilyMember(
                member=name, source=family.sources[m],
                lights=tuple(self.lights.refs[r] for r in family.rows(m)),
                rgb=brightness.range.member_rgb[m] if brightness.range else (math.nan,) * 3,
                luminance=brightness.range.member_luminance[m] if brightness.range else math.nan,
            )
            for m, name in enumerate(family.members)
        )
        return explain(w, pinned, self.lights.refs).model_copy(update={"family": members, "place": place})

    def ground_truth(self) -> tuple[GroundTruth, ...]:
        """Each cell's retail bake bytes against its captured vertex colours."""
        return tuple(ground_truth(c.cell, c._result("retail")) for c in self.cells)


def evaluate_frame(
    frame: Frame, engines: Sequence[str] = tuple(ENGINES), options: Options = DEFAULT_OPTIONS
) -> FrameEvaluation:
    """Run ``engines`` on every cell of ``frame`` and take each wall's exact brightness.

    Cells without a placement or with a bad triangle are skipped and reported; lights
    that cannot be used likewise (``light_arrays``). Vertex problems an engine flags (zero
    normals, d = 0 under a hardware light, non-finite input) are summarised per cell, and
    each D-2 leaked set's source is stated (§6).
    """
    chosen = tuple(get_engine(name).name for name in engines)
    conversion = light_arrays(frame.lights)
    env, notes = environment(frame)
    diagnostics: list[Diagnostic] = [*conversion.skipped, *notes]
    shorts = [c.cell_id & 0xFFFF for c in frame.cells]
    full = len(set(shorts)) != len(shorts)
    cells: list[CellEvaluation] = []
    leak_said: set[str] = set()
    for cell in frame.cells:
        label = cell_label(cell.cell_id, full)
        if cell.placement is None:
            diagnostics.append(Diagnostic.model_construct(
                line=cell.line, severity="error", code="cell-no-placement",
                message=f"{label} skipped: no placement, so its vertices cannot be put in landblock space",
            ))
            continue
        q = np.asarray(cell.placement.rotation, dtype=np.float64)
        if abs(float(np.linalg.norm(q)) - 1.0) > QUATERNION_NORM_TOLERANCE:
            diagnostics.append(Diagnostic.model_construct(
                line=cell.line, severity="warning", code="placement-not-unit",
                message=f"{label}: placement quaternion {tuple(q.tolist())} has norm "
                        f"{np.linalg.norm(q):.6g}; normalised",
            ))
        try:
            geometry = group_walls(cell, label)
            vertices = cell_arrays(cell)
        except AclightError as exc:
            diagnostics.append(Diagnostic.model_construct(line=cell.line, severity="error", code="cell-unusable",
                                          message=f"{label} skipped: {exc}"))
            continue
        if not geometry.walls:
            diagnostics.append(Diagnostic.model_construct(
                line=cell.line, severity="warning", code="cell-no-walls",
                message=f"{label}: no walls to light ({len(cell.vertices)} vertices, {len(cell.triangles)}"
                        " usable triangles): its brightness cannot be reported",
            ))
        if geometry.degenerate_triangles.size:
            diagnostics.append(Diagnostic.model_construct(
                line=cell.line, severity="info", code="degenerate-triangles",
                message=f"{label}: {geometry.degenerate_triangles.size} degenerate triangle(s) join no wall",
            ))
        results = {name: get_engine(name)(vertices, conversion.lights, env, options) for name in chosen}
        for name, res in results.items():
            counts = res.diagnostics.counts
            parts = [f"{n} {what}" for what, n in (
                ("vertices with a zero normal", counts["zero_normal"]),
                ("hardware lights exactly on a vertex (d = 0, add 0)", counts["hardware_d_zero"]),
                ("vertices with non-finite input", counts["nonfinite_input"]),
                ("vertices undefined (NaN)", counts["undefined"]),
            ) if n]
            if parts:
                diagnostics.append(Diagnostic.model_construct(line=cell.line, severity="warning", code="vertex-diagnostics",
                                              message=f"{label} under {name}: {'; '.join(parts)}"))
            if res.ignored_lights.size:
                diagnostics.append(Diagnostic.model_construct(
                    line=cell.line, severity="info", code="light-type-not-modelled",
                    message=f"{label} under {name}: {res.ignored_lights.size} spot light(s) add 0 "
                            "(the hardware spot form is not modelled)",
                ))
            if name not in leak_said and (res.family is not None or res.light_set_name not in (None, "own:pool", "own:sphere8")):
                leak_said.add(name)
                if res.family is not None:
                    message = (f"{name}: D-2 evaluated over {len(res.family.members)} light sets"
                               f" ({', '.join(family_summary(res.family.members))}); each wall reports its range")
                    for n in res.family.notes:
                        diagnostics.append(Diagnostic.model_construct(line=frame.line, severity="info", code="d2-member-left-out",
                                                      message=f"{name}: {n}"))
                else:
                    message = f"{name}: the light set is {res.light_set_name}: {res.leak_source}"
                diagnostics.append(Diagnostic.model_construct(line=frame.line, severity="info", code="d2-leaked-set",
                                              message=message))
        brightness = {name: cell_brightness(geometry, res) for name, res in results.items()}
        cells.append(CellEvaluation(cell, geometry, vertices, results, brightness))
    return FrameEvaluation(frame, chosen, options, conversion, env, tuple(cells), tuple(diagnostics))


def family_summary(members: Sequence[str]) -> list[str]:
    """Member names with the ``object:…`` ones folded into one count."""
    objects = sum(m.startswith("object:") for m in members)
    named = [m for m in members if not m.startswith("object:")]
    return named + ([f"{objects} × object"] if objects else [])


class SceneAssembler:
    """What a scene needs from a capture, taken one frame at a time so that a log of any
    size is read in the memory of a few frames: the frame whose lights light the scene
    and the latest dump of each cell (a capture dumps the lights and each cell at
    different breakpoints, so they sit in different frames).

    The lights' frame is frame ``index`` (its ``Frame.index``; a negative one counts from
    the end, -1 the last), or by default the last that dumped the whole world state (its
    light counts), else the last with lights (``latest_world_frame``).
    """

    def __init__(self, source: str, index: int | None = None) -> None:
        self.source = source
        self.index = index
        self.frames = 0
        self.with_lights: list[int] = []
        self.cells: dict[int, Cell] = {}
        self._chosen: Frame | None = None
        self._world: Frame | None = None
        self._lit: Frame | None = None
        # a negative index needs the last -index frames, and no more
        self._tail: deque[Frame] = deque(maxlen=-index if index is not None and index < 0 else 1)

    def add(self, frame: Frame | FrameData) -> None:
        """One frame, as a model or as decoded (``FrameData``: its lights and cells are
        modelled only if they are the ones kept)."""
        self.frames += 1
        if _has_lights(frame):
            self.with_lights.append(frame.index)
            self._lit = frame
            if _num_static(frame) is not None:
                self._world = frame
        if self.index is not None:
            if self.index >= 0 and frame.index == self.index:
                self._chosen = frame
            elif self.index < 0:
                self._tail.append(frame)
        for cell in frame.cell_data if isinstance(frame, FrameData) else frame.cells:
            self.cells[cell.cell_id] = cell

    def lights_frame(self) -> Frame:
        """The frame whose lights light the scene (see the class notes)."""
        if self.index is None:
            chosen = self._world or self._lit
            if chosen is None:
                raise EvaluateError(f"{self.source}: no frame holds lights (dump world_lights first)")
            return _model(chosen)
        frame = self._chosen
        if self.index < 0 and len(self._tail) == -self.index:
            frame = self._tail[0]
        if frame is None:
            have = f"frames 0 to {self.frames - 1}, or -1 to -{self.frames}" if self.frames else "no frames"
            raise FrameChoiceError(f"{self.source}: no frame {self.index} ({have})")
        if not _has_lights(frame):
            shown = ", ".join(map(str, self.with_lights[:12])) + (", ..." if len(self.with_lights) > 12 else "")
            raise EvaluateError(
                f"{self.source}: frame {frame.index} holds no lights (frames with lights: {shown or 'none'})"
            )
        return _model(frame)

    def scene(self, extra_cells: Sequence[Cell] = ()) -> tuple[Frame, tuple[Diagnostic, ...]]:
        """The lights' frame with every captured cell and the hand-written ones (a cell the
        capture also dumped is the capture's)."""
        frame = self.lights_frame()
        cells = {k: c.model() if isinstance(c, CellData) else c for k, c in self.cells.items()}
        notes: list[Diagnostic] = []
        for cell in extra_cells:
            if cell.cell_id in cells:
                notes.append(Diagnostic.model_construct(
                    line=None, severity="warning", code="scene-cell-captured",
                    message=f"scene cell 0x{cell.cell_id:08x} was also captured; the capture's is used",
                ))
                continue
            cells[cell.cell_id] = cell
        if not cells:
            raise EvaluateError(
                f"{self.source}: no cells to light (capture them with bake_vertices.cdb, or give"
                " a --scene file)"
            )
        return frame.model_copy(update={"cells": list(cells.values())}), tuple(notes)


def _has_lights(frame: Frame | FrameData) -> bool:
    return frame.light_count > 0 if isinstance(frame, FrameData) else bool(frame.lights)


def _num_static(frame: Frame | FrameData) -> int | None:
    if isinstance(frame, FrameData):
        return frame.world.num_static_lights if frame.world is not None else None
    return frame.num_static_lights


def _model(frame: Frame | FrameData) -> Frame:
    return to_model(frame) if isinstance(frame, FrameData) else frame


def assemble_scene(
    capture: Capture, index: int | None = None, extra_cells: Sequence[Cell] = ()
) -> tuple[Frame, tuple[Diagnostic, ...]]:
    """``SceneAssembler`` over a capture already read whole."""
    assembler = SceneAssembler(capture.source, index)
    for frame in sorted(capture.frames, key=lambda f: f.index):
        assembler.add(frame)
    return assembler.scene(extra_cells)


scene_frame = assemble_scene
"""The old name of ``assemble_scene``, kept until its callers outside evaluate's owners
(scenegen, the auto tests) have moved."""


def _reaching(contributions: NDArray[np.float64], vertices: NDArray[np.int64]) -> set[int]:
    """Rows of the lights that add something at any of these vertices."""
    terms = np.nan_to_num(contributions[vertices])
    return {int(r) for r in np.flatnonzero(np.abs(terms).sum(axis=(0, 2)) > 0)}


def member_view(result: EngineResult, member: str | None) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """(contributions, lit) of one member of the result's family (the result's own arrays
    when ``member`` is None or it has no family)."""
    if member is None or result.family is None:
        return result.contributions, result.lit
    m = result.family.index(member)
    return result.family.contributions(m), result.family.lit[m]


class Cause(Model):
    """One reason a wall differs, in the models' terms: ``code`` names the mechanism
    (``CAUSES`` says what in acdream produces it and what fixes it); ``text`` is the
    wall's own detail (which lights, how many vertices)."""

    code: str
    text: str


CAUSES: dict[str, tuple[str, str]] = {
    "d2-light-set": ("the shell reads another draw's light set (D-2)", "bind the cell's own light set (Fix D-2)"),
    "sphere8-misses": ("the design note's 8 lights at the cell's sphere leave out lights that reach these walls",
                       "bind the whole pool, as Fix D shipped"),
    "pool-misses": ("acdream's light pool (viewer light, ≤ 7 dynamic, ≤ 40 static) leaves out lights retail sums",
                    "let the pool hold every light retail's lists do"),
    "bound-misses": ("the light set acdream bound (RenderDoc) lacks lights retail sums here",
                     "bind every pool light that reaches the cell"),
    "adds-lights": ("acdream sums lights that retail does not at these walls",
                    "check those lights' lists and ranges (retail: 8 hardware slots, 1.5·F; bake 1.3·F)"),
    "d1-unclamped": ("the light sum is not clamped on its own (D-1): a vertex above 1 pulls its triangles up",
                     "clamp the sum per vertex, min(Σp, 1) (Fix D-1)"),
    "fragment-clamp": ("lit passes 1 and is clamped per fragment after interpolation, where retail saturates"
                       " each vertex before (§8)", "saturate lit per vertex, before it is interpolated"),
    "d4-sun": ("the shell adds the sun (D-4)", "draw the shell in ENVCELL mode: no sun indoors"),
    "d3-object-mode": ("static lights take OBJECT mode's max(0, N̂·D), not the wrap (D-3)",
                       "use the wrap term for the EnvCell shell (ENVCELL mode)"),
    "set-not-exported": ("acdream's light set was not exported, so its lights cannot be named",
                         "add lightset=FILE (and lights=FILE) to the renderdoc: spec"),
    "terms": ("the same lights, with terms that differ (normalised normals, m, the ambient byte)",
              "compare the per-light terms: aclight explain --wall W"),
    "undetermined": ("the capture cannot tell which light set the shell read (D-2)",
                     "export the draw's light set from RenderDoc, or fix D-2"),
}
"""Each cause code: what in acdream produces it, and what fixes it (the summary's words)."""


def difference_causes(
    evaluation: FrameEvaluation, wall: str, a: str, b: str, comparison: WallComparison | None = None
) -> tuple[Cause, ...]:
    """Why engine b's wall differs from engine a's, from the engines' decomposition: the
    lights one sums and the other does not (and which set that came from), where b's lit
    passes 1 before its fragment clamp, the sun, OBJECT mode. Where a side's set is a
    family, the members the comparison reports are the ones explained, and an
    undetermined wall says what range the family spans."""
    cell, w = evaluation.find_wall(wall)
    ra, rb = cell._result(a), cell._result(b)
    member_a = comparison.reference_member if comparison else None
    member_b = comparison.member if comparison else None
    contrib_a, _ = member_view(ra, member_a)
    contrib_b, lit_b = member_view(rb, member_b)
    vertices = w.vertex_indices
    refs = evaluation.lights.refs

    def names(rows: Iterable[int]) -> str:
        shown = [slot_label(refs[r].list, refs[r].index) for r in sorted(rows)]
        return ", ".join(shown[:6]) + (f" and {len(shown) - 6} more" if len(shown) > 6 else "")

    causes: list[Cause] = []
    if comparison is not None and comparison.undetermined_by is not None:
        family = cell.brightness[b if rb.family is not None else a]
        wb = next(x for x in family if x.wall == w.name)
        if wb.range is not None:
            causes.append(Cause.model_construct(code="undetermined", text=(
                f"{wb.range.family} range: {wb.range.min_member} … {wb.range.max_member}"
                f" ({len(wb.range.members)} light sets)")))
        return tuple(causes)
    only_a = _reaching(contrib_a, vertices) - _reaching(contrib_b, vertices)
    only_b = _reaching(contrib_b, vertices) - _reaching(contrib_a, vertices)
    set_name = member_b if member_b is not None else rb.light_set_name
    if rb.light_set_name == "unknown":  # acdream's own output without its light set (§10)
        causes.append(Cause.model_construct(code="set-not-exported", text="light set not exported (add lightset=FILE)"))
    else:
        if only_a:
            code = ("d2-light-set" if set_name not in (None, "own:pool", "own:sphere8", "imported")
                    else "sphere8-misses" if set_name == "own:sphere8"
                    else "bound-misses" if set_name == "imported" else "pool-misses")
            where = f" (set {set_name})" if code == "d2-light-set" else ""
            causes.append(Cause.model_construct(code=code, text=f"misses {names(only_a)}{where}"))
        if only_b:
            causes.append(Cause.model_construct(code="adds-lights", text=f"adds {names(only_b)}"))
    # b's clamps are the ones a diff asks about: a fragment clamp that only cuts after
    # interpolation lets a vertex above 1 pull its whole triangle up (§8).
    if rb.fragment_clamp and lit_b is not None:
        over = (lit_b[vertices] > 1.0).any(axis=1)
        if over.any():
            unclamped = rb.light_sum_cap is None
            causes.append(Cause.model_construct(
                code="d1-unclamped" if unclamped else "fragment-clamp",
                text=f"lit > 1 at {int(over.sum())}/{len(vertices)} vertices, clamped after interpolation"
                     + (" (D-1: light sum unclamped)" if unclamped else ""),
            ))
    if rb.fragment_clamp and np.nan_to_num(rb.sun_term[vertices]).any():
        causes.append(Cause.model_construct(code="d4-sun", text="adds the sun (D-4)"))
    reaches_static = any(not evaluation.lights.lights.is_dynamic[r] for r in _reaching(contrib_b, vertices))
    if rb.fragment_clamp and evaluation.options.fix_d3 is False and reaches_static:
        causes.append(Cause.model_construct(code="d3-object-mode", text="static lights in OBJECT mode (D-3)"))
    if not causes:
        causes.append(Cause.model_construct(code="terms", text="same lights; terms differ (normalised normals, m, ambient byte)"))
    return tuple(causes)


def group_causes(causes: Mapping[str, Sequence[Cause]]) -> list[tuple[str, list[str]]]:
    """(cause code, walls) for every cause, the most walls first: the diff's summary."""
    walls: dict[str, list[str]] = {}
    for wall, found in causes.items():
        for c in found:
            walls.setdefault(c.code, [])
            if wall not in walls[c.code]:
                walls[c.code].append(wall)
    return sorted(walls.items(), key=lambda kv: (-len(kv[1]), list(CAUSES).index(kv[0])))
