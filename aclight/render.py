"""Pictures of the lit walls as each engine puts them on screen, before texture. Never prints.

``render(evaluation, engines, out)`` draws one panel per engine side by side, and a ΔY map
(the first engine other than the reference, minus the reference, per pixel, in 8-bit steps),
into a PNG or an SVG chosen by the file's suffix.

The pictures come from a small numpy rasteriser (``rasterize`` + ``shade``), not from
matplotlib, because the two engines put a triangle on screen differently (§8,
docs/lighting-models.md):

- retail (``fragment_clamp`` False): each vertex colour is saturated, then interpolated
  linearly across the triangle (Gouraud, per channel);
- acdream (``fragment_clamp`` True): ``lit`` is interpolated and each pixel shows
  min(·, 1), so a vertex with lit 3 pulls much of its triangle to white (D-1).

matplotlib only lays out the panels, titles, legend and colorbar and writes the file; it
is imported inside ``render``, with the non-interactive Agg backend.

Two views:

- ``plan``: the room unfolded. Seen from above, walls are lines, so each cell's floor is
  drawn top-down and each of its vertical walls is folded out flat about the line where it
  meets the floor, like the net of a box; ceilings are left out. Cells are pulled apart
  from the largest one until no two nets overlap. Lights that reach a drawn cell are drawn
  in that cell's net with their range circle.
- ``eye``: a perspective camera at the player's eye (see ``render``).

Section numbers (§n) refer to ``docs/lighting-models.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aclight.engines import ENGINES
from aclight.engines.acdream import find_viewer_light
from aclight.engines.base import BAKE_RANGE_PER_FALLOFF, HARDWARE_RANGE_PER_FALLOFF, LIGHT_DIRECTIONAL
from aclight.errors import ReportStageError, UsageError
from aclight.evaluate import LUMINANCE_WEIGHTS, FrameEvaluation, Wall

View = Literal["eye", "plan"]
FORMATS = (".png", ".svg")
VIEWS = ("eye", "plan")

VIEWER_LIGHT_ABOVE_FEET_M = 2.0
"""§5/§9: acdream's viewer light sits 2 m above the player's feet."""

EYE_HEIGHT_M = 1.7
"""**Model choice**: the eye 1.7 m above the feet (a standing person); no capture records it."""

HORIZONTAL_FOV_DEG = 100.0
"""**Model choice**: the eye view's horizontal field of view."""

NEAR_M = 0.05
"""The eye view's near plane: triangles are clipped 5 cm in front of the eye."""

BACK_FACE_DEPTH_BIAS = 1e-6
"""A back-facing triangle's 1/z is scaled by 1 − 1e-6 in the depth test: it loses a tie
with a front face in the same plane, and nothing else (1e-6 of 10 m is 10 µm)."""

EYE_ASPECT = 0.75
"""The eye view's height / width."""

HORIZONTAL_TOLERANCE_DEG = 5.0
"""A wall whose landblock normal is within 5° of ±z is a floor (+z) or ceiling (−z); within
5° of horizontal, a vertical wall; anything between is tilted and cannot be folded flat."""

OVERLAP_TOLERANCE_M = 1e-3
"""Two surfaces of a net may overlap by 1 mm (float noise on shared edges) before the
unfolding counts as unreliable."""

PANEL_INCHES = 4.0
"""Each panel is 4 in wide; the dpi makes that ``size`` pixels."""

# A neutral grey frame: the panels sit on #404040 with white text, and where no surface
# was drawn the raster shows mid-grey diagonal stripes. Both matter: the darkest walls are
# the 0.2 ambient (#333333), the brightest saturated white, and a plain dark or a plain
# light background would swallow one of them; the stripes (and a dark outline around each
# wall) keep a mid-grey wall from reading as "nothing here".
FIGURE_FACE = "#404040"
TEXT_COLOUR = "white"
STRIPES = ((0.47, 0.47, 0.47), (0.53, 0.53, 0.53))
OUTLINE = (0.06, 0.06, 0.06)
UNDEFINED = ((0.55, 1.0, 0.0), (0.0, 0.0, 0.0))
"""Undefined (NaN) pixels: a lime and black checker (not magenta: the portal light is magenta)."""
STATIC_LIGHT = "#ff9a1f"
DYNAMIC_LIGHT = "#00e5ff"
DELTA_CMAP = "RdBu_r"

MEANING = {
    "retail": ("retail", "reference: saturated per vertex, interpolated"),
    "acdream": ("acdream (before Fix D)", "lit interpolated, min(lit, 1) per pixel"),
    "acdream-fixd": ("acdream-fixd (Fix D)", "whole pool; min(lit, 1) per pixel"),
    "d3d-naive": ("d3d-naive (wrong oracle)", "every light as a D3D 1/d light"),
}
"""Panel titles: the engine's name and what it means, in a few words."""


class RenderError(ReportStageError):
    """A picture that cannot be drawn or written (bad suffix, no viewer light for the eye
    view, an engine that was not evaluated, a file that cannot be written)."""


class RenderChoiceError(RenderError, UsageError):
    """A picture asked for in a way that cannot be drawn: a view, engine or file type the
    caller chose (a usage error, where RenderError itself is the input's)."""


# ----------------------------------------------------------------------------- rasteriser


@dataclass(frozen=True, eq=False)
class Fragments:
    """What a rasteriser pass left in each pixel (row 0 at the top).

    triangle : (H, W) the source triangle drawn there, −1 where nothing was drawn.
    weights  : (H, W, 3) that triangle's barycentric weights of its 3 vertices at the
               pixel's centre (perspective-correct when the pass had depths): interpolate a
               per-vertex value v (T, 3, C) as Σ_k weights[..., k] · v[triangle, k].
    depth    : (H, W) 1/z of the drawn point (eye view; larger is nearer), else 0.
    """

    triangle: NDArray[np.int64]
    weights: NDArray[np.float64]
    depth: NDArray[np.float64]

    @property
    def drawn(self) -> NDArray[np.bool_]:
        return self.triangle >= 0

    @property
    def shape(self) -> tuple[int, int]:
        return self.triangle.shape  # type: ignore[return-value]


def rasterize(
    xy: ArrayLike,
    width: int,
    height: int,
    inv_w: ArrayLike | None = None,
    source: ArrayLike | None = None,
    corner_weights: ArrayLike | None = None,
) -> Fragments:
    """Scan-convert triangles into a width × height pixel grid.

    xy             : (T, 3, 2) each corner in pixel coordinates: x to the right, y down;
                     pixel (row i, column j) is sampled at its centre (j + 0.5, i + 0.5).
    inv_w          : (T, 3) 1/z of each corner (z the distance in front of the eye): turns
                     on the depth test (the nearest wins) and perspective-correct weights.
                     None: no depth test, a later triangle paints over an earlier one.
    source         : (T,) the id each triangle reports in ``Fragments.triangle`` (default:
                     its row), and ``corner_weights`` (T, 3, 3): corner i of triangle t
                     sits at Σ_k corner_weights[t, i, k] · vertex k of its source triangle
                     (what near-plane clipping leaves), so ``weights`` stay over the
                     source's own vertices. Default: the identity.

    For each triangle, the pixel centres of its bounding box get barycentric weights at
    once (numpy, one triangle at a time); those with every weight ≥ −1e-9 are inside.
    """
    tri = np.asarray(xy, dtype=np.float64).reshape(-1, 3, 2)
    n = tri.shape[0]
    width, height = int(width), int(height)
    src = np.arange(n) if source is None else np.asarray(source, dtype=np.int64).reshape(n)
    corners = None if corner_weights is None else np.asarray(corner_weights, dtype=np.float64).reshape(n, 3, 3)
    iw = None if inv_w is None else np.asarray(inv_w, dtype=np.float64).reshape(n, 3)
    out_tri = np.full((height, width), -1, dtype=np.int64)
    out_w = np.zeros((height, width, 3))
    out_depth = np.zeros((height, width)) if iw is None else np.full((height, width), -np.inf)
    for t in range(n):
        p = tri[t]
        if not np.isfinite(p).all():
            continue
        (x0, y0), (x1, y1), (x2, y2) = p
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if abs(area) < 1e-12:
            continue
        c0 = max(int(math.floor(p[:, 0].min() - 0.5)), 0)
        c1 = min(int(math.ceil(p[:, 0].max() - 0.5)), width - 1)
        r0 = max(int(math.floor(p[:, 1].min() - 0.5)), 0)
        r1 = min(int(math.ceil(p[:, 1].max() - 0.5)), height - 1)
        if c1 < c0 or r1 < r0:
            continue
        px = np.arange(c0, c1 + 1) + 0.5
        py = (np.arange(r0, r1 + 1) + 0.5)[:, None]
        l0 = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) / area
        l1 = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) / area
        l2 = 1.0 - l0 - l1
        inside = (l0 >= -1e-9) & (l1 >= -1e-9) & (l2 >= -1e-9)
        if not inside.any():
            continue
        lam = np.stack([l0, l1, l2], axis=-1)
        region = (slice(r0, r1 + 1), slice(c0, c1 + 1))
        if iw is not None:
            depth = lam @ iw[t]
            inside &= depth > out_depth[region]
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = lam * iw[t] / depth[..., None]
            out_depth[region] = np.where(inside, depth, out_depth[region])
        if corners is not None:
            lam = lam @ corners[t]
        out_tri[region] = np.where(inside, src[t], out_tri[region])
        out_w[region] = np.where(inside[..., None], lam, out_w[region])
    if iw is not None:
        out_depth[out_tri < 0] = 0.0
    return Fragments(out_tri, out_w, out_depth)


def shade(fragments: Fragments, values: ArrayLike, fragment_clamp: bool) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Per-pixel colour from per-vertex values (T, 3, C) of the triangles ``fragments``
    drew: linear interpolation per channel; with ``fragment_clamp`` each pixel then takes
    min(·, 1) (acdream, §5), without it the values are used as given (retail hands in
    colours already saturated per vertex, §4).

    Returns (image (H, W, C), NaN where nothing was drawn; undefined (H, W): drawn pixels
    whose triangle has a NaN vertex value).
    """
    vals = np.asarray(values, dtype=np.float64)
    drawn = fragments.drawn
    tri = fragments.triangle[drawn]
    colour = np.einsum("pk,pkc->pc", fragments.weights[drawn], vals[tri])
    if fragment_clamp:
        colour = np.minimum(colour, 1.0)
    image = np.full(fragments.shape + (vals.shape[-1],), np.nan)
    image[drawn] = colour
    undefined = np.zeros(fragments.shape, dtype=bool)
    undefined[drawn] = np.isnan(colour).any(axis=-1)
    return image, undefined


def luma(image: ArrayLike) -> NDArray[np.float64]:
    """§8: Y = 0.2126 R + 0.7152 G + 0.0722 B over the last axis."""
    return np.asarray(image, dtype=np.float64) @ np.asarray(LUMINANCE_WEIGHTS)


# ----------------------------------------------------------------------------- scene


@dataclass(frozen=True, eq=False)
class _Surface:
    """One wall of one cell, as the views see it."""

    cell: int  # row in evaluation.cells
    wall: Wall
    kind: Literal["floor", "ceiling", "wall", "tilted"]
    normal: NDArray[np.float64]  # landblock space, unit
    positions: NDArray[np.float64]  # (T, 3, 3) landblock corners of its triangles


def _surfaces(evaluation: FrameEvaluation) -> list[_Surface]:
    cos_tol = math.cos(math.radians(HORIZONTAL_TOLERANCE_DEG))
    sin_tol = math.sin(math.radians(HORIZONTAL_TOLERANCE_DEG))
    out = []
    for c, cell in enumerate(evaluation.cells):
        pos = cell.vertices.positions
        for wall in cell.geometry.walls:
            n = cell.vertices.transform.vectors_to_landblock(wall.normal)
            n = n / np.linalg.norm(n)
            if n[2] >= cos_tol:
                kind = "floor"
            elif n[2] <= -cos_tol:
                kind = "ceiling"
            elif abs(n[2]) <= sin_tol:
                kind = "wall"
            else:
                kind = "tilted"
            out.append(_Surface(c, wall, kind, n, pos[wall.triangles]))  # type: ignore[arg-type]
    return out


def _nearest_member(luminances: Sequence[float], y: float) -> int:
    ys = np.asarray(luminances, dtype=np.float64)
    if np.isnan(ys).all() or not np.isfinite(y):
        return 0
    return int(np.nanargmin(np.abs(ys - y)))


def _values(evaluation: FrameEvaluation, surfaces: Sequence[_Surface], engine: str,
            pick: Literal["min", "max", "near"] | None, reference: str | None = None) -> tuple[NDArray[np.float64], bool]:
    """(T, 3, 3) the per-vertex values one engine interpolates over every surface's
    triangles, and whether it clamps per fragment. For a family engine, each wall takes
    the member ``pick`` names: the low or high end of its own range, or the member nearest
    ``reference``'s luminance of that wall (the rule ``compare`` uses)."""
    parts = []
    clamp = False
    for s in surfaces:
        cell = evaluation.cells[s.cell]
        result = cell.results[engine]
        clamp = result.fragment_clamp
        if result.fragment_clamp and result.lit is None:
            raise RenderError(f"engine {engine!r} clamps per fragment but gave no lit")
        per_vertex = result.lit if result.fragment_clamp else result.color
        if result.family is not None:
            wb = next(b for b in cell.brightness[engine] if b.wall == s.wall.name)
            m = 0
            if wb.range is not None:
                if pick == "min":
                    m = result.family.index(wb.range.min_member)
                elif pick == "max":
                    m = result.family.index(wb.range.max_member)
                else:
                    ref = next(b for b in cell.brightness[reference] if b.wall == s.wall.name)  # type: ignore[index]
                    m = _nearest_member(wb.range.member_luminance, ref.luminance)
            per_vertex = result.family.lit[m]
        parts.append(per_vertex[s.wall.triangles])
    if not parts:
        return np.zeros((0, 3, 3)), clamp
    return np.concatenate(parts), clamp


# ----------------------------------------------------------------------------- 2-D geometry


def _separation(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """(n, m) for triangles a (n, 3, 2) and b (m, 3, 2): the largest gap between the two
    along any edge normal of either (separating axis theorem). Positive: apart by at least
    that much; ≤ 0: they overlap (or touch)."""
    def axes(t):
        e = np.roll(t, -1, axis=1) - t
        nrm = np.stack([-e[..., 1], e[..., 0]], axis=-1)
        length = np.linalg.norm(nrm, axis=-1, keepdims=True)
        return nrm / np.where(length > 0, length, 1.0)

    ax = np.concatenate([np.broadcast_to(axes(a)[:, None], (a.shape[0], b.shape[0], 3, 2)),
                         np.broadcast_to(axes(b)[None, :], (a.shape[0], b.shape[0], 3, 2))], axis=2)  # (n, m, 6, 2)
    pa = np.einsum("nmak,nvk->nmav", ax, a)  # (n, m, 6, 3)
    pb = np.einsum("nmak,mvk->nmav", ax, b)
    gap = np.maximum(pb.min(-1) - pa.max(-1), pa.min(-1) - pb.max(-1))
    return gap.max(-1)


def _apart(a: NDArray[np.float64], b: NDArray[np.float64], gap: float) -> bool:
    if a.size == 0 or b.size == 0:
        return True
    return bool((_separation(a, b) >= gap).all())


def _point_in_triangles(p: NDArray[np.float64], tris: NDArray[np.float64]) -> bool:
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]

    def side(u, v):
        return (v[:, 0] - u[:, 0]) * (p[1] - u[:, 1]) - (v[:, 1] - u[:, 1]) * (p[0] - u[:, 0])

    s0, s1, s2 = side(a, b), side(b, c), side(c, a)
    return bool((((s0 >= 0) & (s1 >= 0) & (s2 >= 0)) | ((s0 <= 0) & (s1 <= 0) & (s2 <= 0))).any())


def _distance_to_triangles(p: NDArray[np.float64], tris: NDArray[np.float64]) -> float:
    if tris.size == 0:
        return math.inf
    if _point_in_triangles(p, tris):
        return 0.0
    a = tris.reshape(-1, 2)
    b = np.roll(tris, -1, axis=1).reshape(-1, 2)
    e = b - a
    t = np.clip(((p - a) * e).sum(-1) / np.maximum((e * e).sum(-1), 1e-30), 0.0, 1.0)
    return float(np.linalg.norm(a + t[:, None] * e - p, axis=-1).min())


# ----------------------------------------------------------------------------- plan view


@dataclass(frozen=True, eq=False)
class _Layout:
    """Where the views put each drawn surface's triangles, in pixels."""

    surfaces: tuple[_Surface, ...]  # drawn surfaces, in triangle order
    fragments: Fragments
    labels: tuple[tuple[str, float, float, float], ...]  # (text, x px, y px, rotation °)
    lights: tuple[tuple[float, float, float, bool], ...]  # (x px, y px, ring radius px, dynamic)
    scale_bar: tuple[float, str] | None  # (px, "5 m")
    caption: str
    notes: tuple[str, ...]


def _fold_cell(surfaces: Sequence[_Surface], label: str) -> tuple[list[tuple[_Surface, NDArray[np.float64]]], str | None]:
    """One cell's net: its floors top-down and each vertical wall folded out about the
    floor line. Returns ([(surface, (T, 3, 2) metres)], None) or, when the net is not
    reliable (a tilted wall, a wall below the floor, surfaces that overlap once folded),
    its floors alone top-down and the reason."""
    floors = [s for s in surfaces if s.kind == "floor"]
    walls = [s for s in surfaces if s.kind in ("wall", "tilted")]
    all_pos = np.concatenate([s.positions.reshape(-1, 3) for s in surfaces])
    floor_tris = [s.positions[..., :2] for s in floors]
    z_floor = float(min(s.positions[..., 2].min() for s in floors)) if floors else float(all_pos[:, 2].min())
    flat_floor = [(s, s.positions[..., :2].copy()) for s in floors]

    def floors_only(reason: str):
        return flat_floor, f"{label}: walls not unfolded ({reason}); floor drawn top-down alone"

    tilted = [s.wall.name for s in walls if s.kind == "tilted"]
    if tilted:
        return floors_only(f"{', '.join(tilted)} neither vertical nor horizontal")
    centre = 0.5 * (all_pos[:, :2].min(0) + all_pos[:, :2].max(0))
    floor_all = np.concatenate(floor_tris) if floor_tris else np.zeros((0, 3, 2))
    net = list(flat_floor)
    for s in walls:
        nh = s.normal[:2] / np.linalg.norm(s.normal[:2])
        mid = s.positions.reshape(-1, 3)[:, :2].mean(0)
        # outward is the side away from the floor; without a floor probe, away from the centre
        inward_hit = floor_all.size and _point_in_triangles(mid + 0.05 * nh, floor_all)
        outward_hit = floor_all.size and _point_in_triangles(mid - 0.05 * nh, floor_all)
        if inward_hit != outward_hit:
            outward = -nh if inward_hit else nh
        else:
            outward = nh if float(nh @ (mid - centre)) > 0 else -nh
        height = s.positions[..., 2] - z_floor
        if height.min() < -OVERLAP_TOLERANCE_M:
            return floors_only(f"{s.wall.name} reaches below the floor")
        net.append((s, s.positions[..., :2] + height[..., None] * outward))
    for i in range(len(net)):
        for j in range(i + 1, len(net)):
            if not _apart(net[i][1], net[j][1], -OVERLAP_TOLERANCE_M):
                return floors_only(f"{net[i][0].wall.name} and {net[j][0].wall.name} overlap once folded")
    return net, None


def _plan(evaluation: FrameEvaluation, surfaces: list[_Surface], size: int) -> _Layout:
    notes: list[str] = []
    by_cell: dict[int, list[_Surface]] = {}
    for s in surfaces:
        by_cell.setdefault(s.cell, []).append(s)
    nets: dict[int, list[tuple[_Surface, NDArray[np.float64]]]] = {}
    ceilings = [s.wall.name for s in surfaces if s.kind == "ceiling"]
    for c, group in by_cell.items():
        net, why = _fold_cell(group, evaluation.cells[c].geometry.label)
        if why:
            notes.append(why)
        if net:
            nets[c] = net
    if ceilings:
        notes.append(f"plan view leaves the ceilings out: {', '.join(ceilings)}")
    if not nets:
        raise RenderChoiceError("nothing to draw in the plan view: no cell has a floor or a wall that can be folded flat")

    # pull the cells apart from the largest, along the line between their centres, until
    # no two nets come within `gap` of each other
    cells = list(nets)
    tris = {c: np.concatenate([t for _, t in nets[c]]) for c in cells}
    area = {c: float(sum(s.wall.area for s, _ in nets[c])) for c in cells}
    centre = {c: tris[c].reshape(-1, 2).mean(0) for c in cells}
    lo = np.min([tris[c].reshape(-1, 2).min(0) for c in cells], axis=0)
    hi = np.max([tris[c].reshape(-1, 2).max(0) for c in cells], axis=0)
    gap = max(0.5, 0.02 * float(np.max(hi - lo)))
    anchor = centre[max(cells, key=lambda c: area[c])]
    offsets = None
    for k in np.arange(0.0, 4.0001, 0.05):
        trial = {c: k * (centre[c] - anchor) for c in cells}
        if all(_apart(tris[a] + trial[a], tris[b] + trial[b], gap)
               for i, a in enumerate(cells) for b in cells[i + 1:]):
            offsets = trial
            break
    if offsets is None:  # the cells sit on top of one another (storeys): lay them in a row
        offsets, x = {}, 0.0
        for c in cells:
            pts = tris[c].reshape(-1, 2)
            offsets[c] = np.array([x - pts[:, 0].min(), -pts[:, 1].min()])
            x += float(np.ptp(pts[:, 0])) + gap
        notes.append("the cells overlap wherever they are pulled apart: drawn side by side in a row, "
                     "not in place")
    elif k > 0:
        notes.append("cells pulled apart from the largest so their nets do not overlap: "
                     "distances between cells are not to scale")

    # lights: each joins the cell it is nearest (3-D distance to its floor footprint and
    # height span) and is drawn there when its range reaches that cell
    L = evaluation.lights.lights
    marks: list[tuple[NDArray[np.float64], float, bool]] = []
    skipped_dir = 0
    for row in range(len(L)):
        if L.type[row] == LIGHT_DIRECTIONAL:
            skipped_dir += 1
            continue
        p = L.position[row]
        best, best_d = None, math.inf
        for c in cells:
            pos = np.concatenate([s.positions.reshape(-1, 3) for s in by_cell[c]])
            floor = [t for s, t in nets[c] if s.kind == "floor"]
            foot = np.concatenate(floor) if floor else _box(pos[:, :2].min(0), pos[:, :2].max(0))
            dxy = _distance_to_triangles(p[:2], foot)
            dz = max(0.0, pos[:, 2].min() - p[2], p[2] - pos[:, 2].max())
            d = math.hypot(dxy, dz)
            if d < best_d:
                best, best_d = c, d
        reach = L.falloff[row] * (HARDWARE_RANGE_PER_FALLOFF if L.is_dynamic[row] else BAKE_RANGE_PER_FALLOFF)
        if best is not None and best_d < reach:
            marks.append((p[:2] + offsets[best], float(reach), bool(L.is_dynamic[row])))
    left_out = len(L) - skipped_dir - len(marks)
    if left_out:
        notes.append(f"{len(marks)} of {len(L)} lights drawn; {left_out} reach no drawn cell")
    if skipped_dir:
        notes.append(f"{skipped_dir} directional light(s) have no place in the plan")

    drawn = [(s, t + offsets[c]) for c in cells for s, t in nets[c]]
    pts = np.concatenate([t.reshape(-1, 2) for _, t in drawn])
    lo, hi = pts.min(0), pts.max(0)
    margin = 0.04 * float(np.max(hi - lo)) + 0.2
    lo, hi = lo - margin, hi + margin
    ext = hi - lo
    scale = min(size / ext[0], 1.5 * size / ext[1])
    width, height = size, int(math.ceil(ext[1] * scale))
    pad_x = 0.5 * (width - ext[0] * scale)

    def to_px(xy):
        xy = np.asarray(xy, dtype=np.float64)
        return np.stack([(xy[..., 0] - lo[0]) * scale + pad_x, (hi[1] - xy[..., 1]) * scale], axis=-1)

    xy = np.concatenate([to_px(t) for _, t in drawn])
    fragments = rasterize(xy, width, height)
    drawn_surfaces = tuple(s for s, _ in drawn)
    labels = []
    for s, t in drawn:
        centroid = to_px((s.wall.triangle_areas[:, None] * t.mean(1)).sum(0) / s.wall.area)
        angle = 0.0
        if s.kind != "floor":  # along the wall's bottom edge, kept upright
            along = np.array([-s.normal[1], s.normal[0]])
            angle = math.degrees(math.atan2(along[1], along[0]))
            angle = (angle + 90.0) % 180.0 - 90.0
        text = s.wall.name + (" floor" if s.kind == "floor" else "")
        labels.append((text, float(centroid[0]), float(centroid[1]), angle))
    lights = tuple((float(q[0]), float(q[1]), r * scale, dyn) for q, r, dyn in
                   ((to_px(p), r, dyn) for p, r, dyn in marks))
    bar = _nice_length(0.2 * ext[0])
    caption = ("plan: each cell's floor seen from above, its walls folded out flat about the floor "
               "line (ceilings left out); x east →, y north ↑")
    return _Layout(drawn_surfaces, fragments, tuple(labels), lights, (bar * scale, f"{bar:g} m"), caption, tuple(notes))


def _box(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """(2, 3, 2) the rectangle lo..hi as two triangles."""
    a, b, c, d = lo, np.array([hi[0], lo[1]]), hi, np.array([lo[0], hi[1]])
    return np.array([[a, b, c], [a, c, d]])


def _nice_length(x: float) -> float:
    if not x > 0:
        return 1.0
    e = 10.0 ** math.floor(math.log10(x))
    return max(m * e for m in (1, 2, 5) if m * e <= x) if x >= e else e


# ----------------------------------------------------------------------------- eye view


def _clip_near(cam: NDArray[np.float64], near: float):
    """Clip one triangle (3, 3) camera coordinates against z = near: a list of
    (corners (3, 3), weights over the source's vertices (3, 3)) triangles."""
    poly = [(cam[i], np.eye(3)[i]) for i in range(3)]
    out = []
    for i in range(3):
        (p, wp), (q, wq) = poly[i], poly[(i + 1) % 3]
        if p[2] > near:
            out.append((p, wp))
        if (p[2] > near) != (q[2] > near):
            t = (near - p[2]) / (q[2] - p[2])
            out.append((p + t * (q - p), wp + t * (wq - wp)))
    return [(np.array([out[0][0], out[i][0], out[i + 1][0]]), np.array([out[0][1], out[i][1], out[i + 1][1]]))
            for i in range(1, len(out) - 1)]


def eye_position(evaluation: FrameEvaluation) -> NDArray[np.float64]:
    """The eye view's camera: the viewer light − 2 m (the player's feet, §5) + 1.7 m (the eye,
    model choice). ``RenderError`` when the capture has no viewer light."""
    L = evaluation.lights.lights
    row = find_viewer_light(L, evaluation.options.viewer_light) if len(L) else None
    if row is None:
        raise RenderChoiceError("the eye view needs the viewer light (a white dynamic light of intensity 2.25, "
                          "2 m above the player) and this capture has none: use --view plan")
    return L.position[row] + np.array([0.0, 0.0, EYE_HEIGHT_M - VIEWER_LIGHT_ABOVE_FEET_M])


def default_look_at(surfaces: Sequence[_Surface], eye: ArrayLike) -> NDArray[np.float64]:
    """The eye view's default target: the area-weighted centroid of every wall's triangles
    (landblock, m), brought to the eye's height. **Model choice**: standing in the middle
    of a room, the centroid is about a metre away and above the eye, and a camera aimed at
    it stares at the ceiling; a level camera turned toward it shows floor, walls and
    ceiling. Where the centroid is straight above or below the eye, the camera looks north."""
    weights = np.concatenate([s.wall.triangle_areas for s in surfaces])
    centres = np.concatenate([s.positions.mean(1) for s in surfaces])
    ok = np.isfinite(centres).all(1)
    centroid = (weights[ok, None] * centres[ok]).sum(0) / weights[ok].sum()
    eye = np.asarray(eye, dtype=np.float64)
    if np.hypot(*(centroid[:2] - eye[:2])) < 0.05:
        return eye + np.array([0.0, 1.0, 0.0])
    return np.array([centroid[0], centroid[1], eye[2]])


def _eye(evaluation: FrameEvaluation, surfaces: list[_Surface], size: int, look_at) -> _Layout:
    eye = eye_position(evaluation)
    target = default_look_at(surfaces, eye) if look_at is None else np.asarray(look_at, dtype=np.float64).reshape(3)
    forward = target - eye
    if not np.linalg.norm(forward) > 1e-6:
        raise RenderError(f"look_at {tuple(np.round(target, 3))} is the eye itself: give another point")
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-6:  # looking straight up or down
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    basis = np.stack([right, up, forward])
    width, height = size, int(round(size * EYE_ASPECT))
    focal = 0.5 * width / math.tan(math.radians(HORIZONTAL_FOV_DEG) / 2)

    corners = np.concatenate([s.positions for s in surfaces])
    cam = (corners - eye) @ basis.T  # (T, 3, 3)
    # every triangle is drawn; where two cells share a wall (the same plane, facing
    # opposite ways) the side facing the eye must win the depth test, so a back face is
    # pushed a hair further away (BACK_FACE_DEPTH_BIAS)
    facing = np.concatenate([np.full(s.positions.shape[0], float(s.normal @ (eye - s.positions.reshape(-1, 3).mean(0))) >= 0)
                             for s in surfaces])
    bias = np.where(facing, 1.0, 1.0 - BACK_FACE_DEPTH_BIAS)
    xy, inv_w, source, weights = [], [], [], []
    for t in range(cam.shape[0]):
        if not np.isfinite(cam[t]).all() or (cam[t, :, 2] <= NEAR_M).all():
            continue
        pieces = [(cam[t], np.eye(3))] if (cam[t, :, 2] > NEAR_M).all() else _clip_near(cam[t], NEAR_M)
        for c, w in pieces:
            xy.append(np.stack([0.5 * width + focal * c[:, 0] / c[:, 2], 0.5 * height - focal * c[:, 1] / c[:, 2]], -1))
            inv_w.append(bias[t] / c[:, 2])
            source.append(t)
            weights.append(w)
    if xy:
        fragments = rasterize(np.array(xy), width, height, np.array(inv_w), np.array(source), np.array(weights))
    else:
        fragments = rasterize(np.zeros((0, 3, 2)), width, height)

    owner = np.concatenate([np.full(s.positions.shape[0], i) for i, s in enumerate(surfaces)])
    labels = _pixel_labels(fragments, owner, [s.wall.name + ("" if s.kind == "wall" else f" {s.kind}") for s in surfaces])
    # the lights in front of the surfaces they light (nearer than the depth buffer there)
    L = evaluation.lights.lights
    marks = []
    for row in range(len(L)):
        if L.type[row] == LIGHT_DIRECTIONAL:
            continue
        c = (L.position[row] - eye) @ basis.T
        if c[2] <= NEAR_M:
            continue
        x, y = 0.5 * width + focal * c[0] / c[2], 0.5 * height - focal * c[1] / c[2]
        j, i = int(x), int(y)
        if 0 <= i < height and 0 <= j < width and (not fragments.drawn[i, j] or 1.0 / c[2] >= fragments.depth[i, j] * 0.98):
            marks.append((x, y, 0.0, bool(L.is_dynamic[row])))
    caption = (f"eye: from ({eye[0]:.1f}, {eye[1]:.1f}, {eye[2]:.1f}) looking at ({target[0]:.1f}, {target[1]:.1f}, "
               f"{target[2]:.1f}), {HORIZONTAL_FOV_DEG:g}° wide; eye = viewer light − {VIEWER_LIGHT_ABOVE_FEET_M:g} m"
               f" + {EYE_HEIGHT_M:g} m (model choice)")
    return _Layout(tuple(surfaces), fragments, labels, tuple(marks), None, caption, ())


def _pixel_labels(fragments: Fragments, owner: NDArray[np.int64], names: Sequence[str],
                  min_pixels: int = 150) -> tuple[tuple[str, float, float, float], ...]:
    """A label for each surface that shows at least ``min_pixels``: at its drawn pixel
    nearest the mean of its drawn pixels (so the label sits on the surface)."""
    drawn = fragments.drawn
    which = np.full(fragments.shape, -1)
    which[drawn] = owner[fragments.triangle[drawn]]
    out = []
    for i, name in enumerate(names):
        rows, cols = np.nonzero(which == i)
        if rows.size < min_pixels:
            continue
        r, c = rows.mean(), cols.mean()
        k = int(np.argmin((rows - r) ** 2 + (cols - c) ** 2))
        out.append((name, float(cols[k] + 0.5), float(rows[k] + 0.5), 0.0))
    return tuple(out)


# ----------------------------------------------------------------------------- panels


@dataclass(frozen=True, eq=False)
class Panel:
    """One picture: an engine's on-screen colour, or the ΔY map.

    title     : as drawn (two lines).
    rgb       : (H, W, 3) the colour per pixel (NaN where nothing was drawn); for the ΔY
                map, the colormap's colours.
    undefined : (H, W) drawn pixels whose value is NaN.
    delta     : the ΔY map only: (H, W) ΔY in 8-bit steps (b − reference), NaN where not drawn.
    """

    title: str
    rgb: NDArray[np.float64]
    undefined: NDArray[np.bool_]
    delta: NDArray[np.float64] | None = None


@dataclass(frozen=True, eq=False)
class Picture:
    """Everything ``render`` draws, before matplotlib: the panels, the layout they share
    (labels, lights), and what had to be said."""

    view: View
    panels: tuple[Panel, ...]
    layout: _Layout
    delta_engine: str
    reference: str
    delta_limit: float
    notes: tuple[str, ...]


def picture(
    evaluation: FrameEvaluation,
    engines: Sequence[str],
    *,
    view: View = "plan",
    reference: str = "retail",
    size: int = 480,
    look_at: ArrayLike | None = None,
) -> Picture:
    """The panels ``render`` draws, as arrays (see ``render`` for the arguments)."""
    if view not in VIEWS:
        raise RenderChoiceError(f"unknown view {view!r} (valid: {', '.join(VIEWS)})")
    if not isinstance(size, (int, np.integer)) or isinstance(size, bool) or size < 64:
        raise RenderError(f"size must be a whole number of pixels ≥ 64; got {size!r}")
    names = list(dict.fromkeys(engines))
    if not names:
        raise RenderError("no engine to draw: name at least one")
    missing = [e for e in [*names, reference] if e not in evaluation.engines]
    if missing:
        raise RenderChoiceError(f"engine {missing[0]!r} was not evaluated (evaluated: {', '.join(evaluation.engines)})")
    if look_at is not None:
        target = np.asarray(look_at, dtype=np.float64).reshape(-1)
        if target.shape != (3,) or not np.isfinite(target).all():
            raise RenderError(f"look_at must be 3 finite numbers (x, y, z in metres); got {look_at!r}")
    surfaces = _surfaces(evaluation)
    if not surfaces:
        raise RenderError("nothing to draw: the evaluation has no cell with walls")
    bad = [s.wall.name for s in surfaces if not np.isfinite(s.positions).all()]
    notes: list[str] = []
    if bad:
        notes.append(f"walls with non-finite vertex positions cannot be placed and are left out: {', '.join(bad)}")
        surfaces = [s for s in surfaces if s.wall.name not in bad]
    layout = _eye(evaluation, surfaces, size, look_at) if view == "eye" else _plan(evaluation, surfaces, size)
    notes.extend(layout.notes)
    shown = list(layout.surfaces)
    frags = layout.fragments

    panels: list[Panel] = []
    for engine in names:
        has_family = any(c.results[engine].family is not None for c in evaluation.cells)
        head, meaning = MEANING.get(engine, (engine, ENGINES[engine].summary.split(":")[0][:48]))
        set_names = {c.results[engine].light_set_name for c in evaluation.cells} - {None, "own:pool"}
        if not has_family and set_names:  # a pinned D-2 member, sphere8, an imported set
            meaning = f"set {', '.join(sorted(set_names))}; {meaning}"
        picks: list[tuple[str | None, str]]
        if has_family:
            picks = [("min", "darkest D-2 set per wall (range low end)"),
                     ("max", "brightest D-2 set per wall (range high end)")]
        else:
            picks = [(None, meaning)]
        for pick, what in picks:
            values, clamp = _values(evaluation, shown, engine, pick)  # type: ignore[arg-type]
            rgb, undefined = shade(frags, values, clamp)
            panels.append(Panel(f"{head}\n{what}".rstrip("\n"), rgb, undefined))

    others = [e for e in names if e != reference]
    b = others[0] if others else reference
    ref_values, ref_clamp = _values(evaluation, shown, reference, "near", reference)
    b_values, b_clamp = _values(evaluation, shown, b, "near", reference)
    ref_rgb, ref_undef = shade(frags, ref_values, ref_clamp)
    b_rgb, b_undef = shade(frags, b_values, b_clamp)
    delta = (luma(b_rgb) - luma(ref_rgb)) * 255.0
    undefined = (ref_undef | b_undef) & frags.drawn
    delta[undefined] = np.nan
    finite = np.isfinite(delta)
    limit = max(1.0, float(np.abs(delta[finite]).max())) if finite.any() else 1.0
    import matplotlib  # colormaps only: no backend is chosen or used here

    cmap = matplotlib.colormaps[DELTA_CMAP]
    colours = np.full(delta.shape + (3,), np.nan)
    colours[finite] = cmap((delta[finite] / limit + 1.0) / 2.0)[:, :3]
    b_family = any(c.results[b].family is not None for c in evaluation.cells)
    how = f"per wall: the D-2 set nearest {reference}" if b_family else "per pixel, on-screen colours"
    if b == reference:
        how = f"{reference} against itself: 0 everywhere"
    panels.append(Panel(f"ΔY {b} − {reference}\n{how}", colours, undefined, delta))
    return Picture(view, tuple(panels), layout, b, reference, limit, tuple(notes))


# ----------------------------------------------------------------------------- render


@dataclass(frozen=True)
class RenderInfo:
    """What ``render`` wrote.

    path        : the file.
    view        : "plan" or "eye".
    panels      : each panel's title, in order (its two lines joined by ": ").
    pixels      : pixels drawn per panel (surfaces, not background).
    undefined   : pixels per panel painted "undefined" (a NaN vertex value).
    notes       : what the picture had to leave out or assume.
    delta_range : (min, max) ΔY over the ΔY map's drawn pixels, in 8-bit steps.
    """

    path: Path
    view: str
    panels: tuple[str, ...]
    pixels: tuple[int, ...]
    undefined: tuple[int, ...]
    notes: tuple[str, ...]
    delta_range: tuple[float, float] | None = None


def _raster(panel: Panel, fragments: Fragments, outline: NDArray[np.bool_]) -> NDArray[np.float64]:
    """The panel as an (H, W, 3) image: stripes where nothing was drawn, the checker where
    undefined, a dark outline around each wall."""
    h, w = fragments.shape
    i, j = np.mgrid[0:h, 0:w]
    img = np.where((((i + j) // 6) % 2 == 0)[..., None], np.array(STRIPES[0]), np.array(STRIPES[1]))
    drawn = fragments.drawn & ~panel.undefined
    img[drawn] = np.clip(panel.rgb[drawn], 0.0, 1.0)
    checker = (((i // 4) + (j // 4)) % 2 == 0)[..., None]
    und = np.where(checker, np.array(UNDEFINED[0]), np.array(UNDEFINED[1]))
    img[panel.undefined] = und[panel.undefined]
    img[outline] = OUTLINE
    return img


def _outline(fragments: Fragments, owner: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Pixels on the border between two surfaces, or between a surface and nothing."""
    which = np.full(fragments.shape, -1)
    drawn = fragments.drawn
    which[drawn] = owner[fragments.triangle[drawn]]
    edge = np.zeros(fragments.shape, dtype=bool)
    edge[:, :-1] |= which[:, :-1] != which[:, 1:]
    edge[:-1, :] |= which[:-1, :] != which[1:, :]
    return edge & drawn


def render(
    evaluation: FrameEvaluation,
    engines: Sequence[str],
    out: Path | str,
    *,
    view: View = "plan",
    reference: str = "retail",
    size: int = 480,
    look_at: ArrayLike | None = None,
) -> RenderInfo:
    """Draw the lit walls (before texture) as each engine puts them on screen, one panel
    per engine and a ΔY map, into ``out`` (.png or .svg, by its suffix).

    engines   : evaluated engines, one panel each. An engine whose light set is a D-2
                family (acdream before Fix D) gets two: each wall under the member at the
                low end of its own range, and at the high end: the capture cannot tell which
                set was read, so these bound the answer and are not one.
    view      : "plan" — the room unfolded: each cell's floor from above with its walls
                folded out flat about the floor line, ceilings left out, the lights that
                reach a cell drawn in its net with their range circles (static 1.3·F,
                dynamic 1.5·F); a cell whose net would not come out flat (tilted walls,
                overlaps) shows its floor alone, said in ``RenderInfo.notes``.
                "eye" — a perspective camera at the player's eye, 100° wide. **Model
                choice**: acdream's viewer light is 2 m above the player's feet (§5), so
                the eye is the viewer light − 2 m + 1.7 m (eye height); every triangle is
                drawn (the camera is inside the room) with a depth buffer. No viewer light
                in the capture: ``RenderError``.
    reference : the ΔY map shows the first engine of ``engines`` other than this one
                minus this one, per pixel, Y = 0.2126 R + 0.7152 G + 0.0722 B of the
                on-screen colours, × 255; for a family engine each wall uses the member
                nearest the reference's wall luminance (the rule of ``compare``).
    size      : each panel's width in pixels (the PNG's dpi is set so).
    look_at   : the eye view's target (landblock x, y, z m); default: the area-weighted
                centroid of every wall, at the eye's height (``default_look_at``).

    Pixels whose triangle has a NaN vertex value are painted as a magenta checker and
    counted in ``RenderInfo.undefined``.
    """
    path = Path(out)
    if path.suffix.lower() not in FORMATS:
        raise RenderChoiceError(f"{path}: a picture is written as {' or '.join(FORMATS)}; got "
                          f"{path.suffix or 'no suffix'!r}")
    pic = picture(evaluation, engines, view=view, reference=reference, size=size, look_at=look_at)
    layout = pic.layout
    frags = layout.fragments
    owner = np.concatenate([np.full(s.positions.shape[0], i) for i, s in enumerate(layout.surfaces)]) \
        if layout.surfaces else np.zeros(0, dtype=np.int64)
    outline = _outline(frags, owner)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.patheffects as effects
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch

    h, w = frags.shape
    n = len(pic.panels)
    panel_w = PANEL_INCHES
    panel_h = PANEL_INCHES * h / w
    gap, side, top, bottom = 0.15, 0.15, 0.95, 1.25
    fig_w = side * 2 + n * panel_w + (n - 1) * gap
    fig_h = top + panel_h + bottom
    dpi = size / PANEL_INCHES
    fig = plt.figure(figsize=(fig_w, fig_h), dpi=dpi, facecolor=FIGURE_FACE)
    halo = [effects.withStroke(linewidth=2.0, foreground="black")]
    label_size = 6.0 if view == "plan" else 7.0
    for k, panel in enumerate(pic.panels):
        x0 = side + k * (panel_w + gap)
        ax = fig.add_axes((x0 / fig_w, bottom / fig_h, panel_w / fig_w, panel_h / fig_h))
        ax.set_facecolor(FIGURE_FACE)
        ax.imshow(_raster(panel, frags, outline), interpolation="nearest", extent=(0, w, h, 0))
        ax.set_xlim(0, w)
        ax.set_ylim(h, 0)
        ax.set_xticks([])
        ax.set_yticks([])
        for spine in ax.spines.values():
            spine.set_edgecolor("#808080")
        ax.set_title(panel.title, color=TEXT_COLOUR, fontsize=9, pad=4)
        for text, x, y, angle in layout.labels:
            if any(math.hypot(x - lx, y - ly) < 10.0 * dpi / 120 for lx, ly, _, _ in layout.lights):
                y += 12.0 * dpi / 120  # off the light dot it would hide
            ax.text(x, y, text, color="white", fontsize=label_size, ha="center", va="center",
                    rotation=angle, path_effects=halo, clip_on=True, zorder=3)
        for x, y, ring, dynamic in layout.lights:
            colour = DYNAMIC_LIGHT if dynamic else STATIC_LIGHT
            if ring > 0:
                ax.add_patch(Circle((x, y), ring, fill=False, edgecolor=colour, linewidth=0.6, alpha=0.55,
                                    linestyle="--" if dynamic else "-", clip_on=True, zorder=2))
            ax.plot([x], [y], marker="o", markersize=4, color=colour, markeredgecolor="black",
                    markeredgewidth=0.6, clip_on=True, zorder=4)
        if layout.scale_bar is not None:
            length, text = layout.scale_bar
            bx, by = 0.04 * w, 0.96 * h
            ax.plot([bx, bx + length], [by, by], color="white", linewidth=2, solid_capstyle="butt",
                    path_effects=halo)
            ax.text(bx + length / 2, by - 0.015 * h, text, color="white", fontsize=7, ha="center", va="bottom",
                    path_effects=halo)
            ax.text(0.96 * w, 0.04 * h, "N ↑", color="white", fontsize=7, ha="right", va="top", path_effects=halo)

    # the ΔY colorbar under its panel; the legend under the others
    dx0 = side + (n - 1) * (panel_w + gap)
    cax = fig.add_axes(((dx0 + 0.3) / fig_w, (bottom - 0.42) / fig_h, (panel_w - 0.6) / fig_w, 0.13 / fig_h))
    bar = fig.colorbar(ScalarMappable(Normalize(-pic.delta_limit, pic.delta_limit), DELTA_CMAP), cax=cax,
                       orientation="horizontal")
    bar.set_label(f"ΔY, 8-bit steps ({pic.delta_engine} − {pic.reference})", color=TEXT_COLOUR, fontsize=8)
    bar.ax.tick_params(colors=TEXT_COLOUR, labelsize=7)
    bar.outline.set_edgecolor("#c0c0c0")
    ring = view == "plan"
    handles = [
        Line2D([], [], marker="o", linestyle="-" if ring else "none", color=STATIC_LIGHT, markeredgecolor="black",
               linewidth=0.8, label="static light" + (" (ring: bake range 1.3·F)" if ring else "")),
        Line2D([], [], marker="o", linestyle="--" if ring else "none", color=DYNAMIC_LIGHT, markeredgecolor="black",
               linewidth=0.8, label="dynamic light" + (" (ring: 1.5·F)" if ring else "")),
        Patch(facecolor=UNDEFINED[0], edgecolor="black", hatch="xx", label="undefined (NaN)"),
        Patch(facecolor=STRIPES[0], edgecolor=STRIPES[1], hatch="///", label="no surface"),
    ]
    legend = fig.legend(handles=handles, loc="lower left", bbox_to_anchor=(side / fig_w, (bottom - 0.62) / fig_h),
                        ncol=4, frameon=False, fontsize=7.5, labelcolor=TEXT_COLOUR, handlelength=2.2)
    legend.set_in_layout(False)
    cells = ", ".join(c.geometry.label for c in evaluation.cells)
    fig.text(side / fig_w, 1 - 0.12 / fig_h,
             f"Lit walls before texture, as each engine puts them on screen — frame {evaluation.frame.index}, "
             f"cells {cells}", color=TEXT_COLOUR, fontsize=10, va="top")
    caption = [layout.caption]
    if any("darkest" in p.title for p in pic.panels):
        caption.append("acdream before Fix D read another draw's light set (D-2): the capture cannot tell which, "
                       "so its two panels bound the answer")
    fig.text(side / fig_w, 0.12 / fig_h, "\n".join(caption), color="#d0d0d0", fontsize=7, va="bottom")
    try:
        # no date in an SVG: the same evaluation writes the same file
        metadata = {"Date": None} if path.suffix.lower() == ".svg" else None
        fig.savefig(path, dpi=dpi, facecolor=FIGURE_FACE, metadata=metadata)
    except OSError as exc:
        raise RenderError(f"{path}: cannot write the picture ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)

    delta = pic.panels[-1].delta
    finite = np.isfinite(delta) if delta is not None else None
    delta_range = (float(delta[finite].min()), float(delta[finite].max())) if finite is not None and finite.any() else None
    return RenderInfo(
        path=path, view=view, panels=tuple(p.title.replace("\n", ": ") for p in pic.panels),
        pixels=tuple(int((frags.drawn).sum()) for _ in pic.panels),
        undefined=tuple(int(p.undefined.sum()) for p in pic.panels),
        notes=pic.notes, delta_range=delta_range,
    )
