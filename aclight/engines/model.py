"""Engines as models: which lights each engine sums, in which form, and which clamp where.

An engine's vertex colour is always the same shape of computation (§2-§6):

    sum_m   = Σ_e weights[m, e] · term_e            over the light-sum entries, in entry order
    outside = Σ_e scale_e · term_e                  over the other entries (retail's hardware)
    used_m  = cap(sum_m)                            clamp + byte (retail), min(·, 1) (Fix D-1), none
    total_m = (used_m + A) + outside                retail, d3d-naive
            = (A + sun) + used_m                    acdream (its ``lit``)
    color_m = final clamp of total_m                saturate (retail, d3d) or min(·, 1) (acdream)

where term_e is one light's per-pair term (``aclight.physics``) in the form the engine gives
it, and m runs over the light-set scenarios the engine cannot tell apart (acdream's D-2
family, §6; one member for every other engine). A :class:`Model` holds those choices for
one cell; the engines (``retail``, ``d3d_naive``, ``acdream``) build it, and the methods
(``aclight.methods``) evaluate any model over a whole scene by the same terms, dense or
culled, so each keeps its engine's invariants whatever computed it.

A light that cannot reach a vertex adds exactly +0.0, so a method may skip it without
changing a bit; the entry order is the summation order every method keeps.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aclight import physics as ph

from .base import (
    LIGHT_DIRECTIONAL,
    LIGHT_POINT,
    BoolArray,
    FloatArray,
    IntArray,
    LightArrays,
)

FORM_BAKE_POINT = 0
"""§2's point light (``physics.bake_point_scale``): retail's bake, acdream's static light."""
FORM_BAKE_DIRECTIONAL = 1
"""§2's directional light in the static list."""
FORM_HARDWARE_POINT = 2
"""§3's D3D point light (``physics.hardware_point_scale``): retail's slots, d3d-naive,
acdream's dynamic light (with its 10⁻³ m floor)."""
FORM_HARDWARE_DIRECTIONAL = 3
"""D3D's directional light."""
POINT_FORMS = (FORM_BAKE_POINT, FORM_HARDWARE_POINT)

CAP_CLAMP = "clamp"
"""Retail's bake: clamp to [0, 1], then the byte trunc(255·E)/255 when quantising (§2)."""
CAP_MIN1 = "min1"
"""acdream's Fix D-1: min(Σp, 1) per vertex."""

FINAL_SATURATE = "saturate"
FINAL_MIN1 = "min1"


@dataclass(frozen=True, eq=False)
class Model:
    """One cell's lighting model, as an engine decides it (see the module docstring).

    Entries (E,), in summation order:
    rows         : light rows.
    form         : FORM_* of each entry.
    cell_frame   : True: evaluated in the cell's frame with the raw authored normal (retail's
                   bake, §2); False: landblock space with N̂.
    wrap         : bake point form: the wrap term (False: acdream's OBJECT mode, D-3).
    min_distance : hardware point form: the floor under d (acdream's 10⁻³ m; retail 0).
    cone         : the entry also passes acdream's spot cone test (§5).
    in_sum       : the entry is part of the light sum (else it is added outside any cap).
    scale        : factor of an outside entry (retail's m); 1 for light-sum entries.
    weights      : (M, E) how many times member m sums entry e (0 for outside entries and for
                   entries outside its set; acdream's viewer-x8 sums one light 8 times).

    members      : (M,) scenario names (acdream's D-2 family, or the one set's name).
    sources      : (M,) a sentence each: where that member's set comes from.
    cap          : CAP_CLAMP, CAP_MIN1 or None: the light sum's own cap.
    quantize     : with CAP_CLAMP, store the bake as a byte.
    ambient      : (3,) the ambient as added (retail: m·A rounded to a byte).
    sun          : (3,) the sun's vector and (3,) colour when the engine adds it, else None.
    ambient_first: total = (A + sun) + used (acdream, d3d-naive) instead of (used + A).
    final        : FINAL_SATURATE or FINAL_MIN1.
    zero_normal_nan : a zero normal makes the vertex undefined (acdream's N̂, §5).
    """

    engine: str
    rows: IntArray
    form: IntArray
    cell_frame: BoolArray
    wrap: BoolArray
    min_distance: FloatArray
    cone: BoolArray
    in_sum: BoolArray
    scale: FloatArray
    weights: FloatArray
    members: tuple[str, ...]
    sources: tuple[str, ...]
    cap: str | None
    quantize: bool
    ambient: FloatArray
    sun: tuple[FloatArray, FloatArray] | None
    ambient_first: bool
    final: str
    zero_normal_nan: bool = False
    ignored: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))

    @property
    def n_members(self) -> int:
        return len(self.members)

    @property
    def saturating(self) -> bool:
        """True when once every channel of the light sum reaches 1 the rest of the light-sum
        entries cannot change the result: one member, a cap that clamps at 1, and no light-sum
        term below 0 (checked per scene by the caller, which knows the lights)."""
        return self.n_members == 1 and self.cap in (CAP_CLAMP, CAP_MIN1)


def entries(
    rows: IntArray, lights: LightArrays, *, cell_frame: bool, point_form: int, directional: bool,
    wrap: bool = True, min_distance: float = 0.0, cone: bool = False,
) -> tuple[IntArray, IntArray]:
    """(rows, forms) of one class of entries: the point lights of ``rows`` in ``point_form``,
    then (with ``directional``) their directional lights; spots take the point form only with
    ``cone`` (acdream), else they are left out (returned apart by the caller). Row order
    within each form."""
    kinds = lights.type[rows]
    point = rows[(kinds == LIGHT_POINT) | ((kinds != LIGHT_DIRECTIONAL) & cone)]
    out = [point]
    forms = [np.full(point.size, point_form)]
    if directional:
        d = rows[kinds == LIGHT_DIRECTIONAL]
        out.append(d)
        forms.append(np.full(d.size, FORM_BAKE_DIRECTIONAL if point_form == FORM_BAKE_POINT
                             else FORM_HARDWARE_DIRECTIONAL))
    return np.concatenate(out).astype(np.int64), np.concatenate(forms).astype(np.int64)


# --------------------------------------------------------------------------- frames


@dataclass(frozen=True, eq=False)
class Frames:
    """Per-vertex quantities every evaluation needs, as (3, n) component rows.

    lp, ln : position (m) and raw normal in the cell's frame, Rᵀ (P − o) and Rᵀ N (§2).
    pos    : landblock positions (m).
    un     : landblock N̂ = N/|N| (§3), 0 where |N| = 0 or N is not finite (so no NaN enters
             a term; the model says what a zero normal means).
    zero   : (n,) |N| = 0.
    finite : (n,) position and normal finite.
    """

    lp: FloatArray
    ln: FloatArray
    pos: FloatArray
    un: FloatArray
    zero: BoolArray
    finite: BoolArray

    def take(self, cols) -> Frames:
        return Frames(*(np.ascontiguousarray(a[:, cols]) for a in (self.lp, self.ln, self.pos, self.un)),
                      self.zero[cols], self.finite[cols])


def frames_into(pos: FloatArray, nrm: FloatArray, rotation: FloatArray, origin: FloatArray,
                lp: FloatArray, ln: FloatArray, un: FloatArray) -> BoolArray:
    """Fill lp, ln, un (3, n) from landblock pos, nrm (3, n); returns the zero-normal mask."""
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        for dst, src, o in ((lp, pos, origin), (ln, nrm, None)):
            x, y, z = ph.to_local(src[0], src[1], src[2], rotation, o)
            dst[0], dst[1], dst[2] = x, y, z
        ux, uy, uz, zero = ph.unit_vectors(nrm[0], nrm[1], nrm[2])
        un[0], un[1], un[2] = ux, uy, uz
    return zero


def frames_of(positions: FloatArray, normals: FloatArray, rotation: FloatArray, origin: FloatArray) -> Frames:
    """One cell's vertices (landblock (n, 3) positions and normals) as ``Frames``."""
    pos = np.ascontiguousarray(np.asarray(positions, dtype=np.float64).T)
    nrm = np.ascontiguousarray(np.asarray(normals, dtype=np.float64).T)
    lp, ln, un = (np.empty_like(pos) for _ in range(3))
    zero = frames_into(pos, nrm, rotation, origin, lp, ln, un)
    finite = np.isfinite(pos).all(axis=0) & np.isfinite(nrm).all(axis=0)
    bad = ~finite | zero
    if bad.any():
        un[:, bad] = 0.0
    return Frames(lp, ln, pos, un, zero, finite)


# --------------------------------------------------------------------------- entry parameters


@dataclass(frozen=True, eq=False)
class Params:
    """Each entry's light, in the frame its form is evaluated in: position (E, 3) m,
    reach (E,) m, intensity, colour (E, 3), heading (E, 3) (bake directional: the raw heading
    in the cell frame; hardware directional and cones: unit, landblock), heading_ok (E,),
    half_angle (E,) (cone / 2, radians)."""

    position: FloatArray
    reach: FloatArray
    intensity: FloatArray
    color: FloatArray
    heading: FloatArray
    heading_ok: BoolArray
    half_angle: FloatArray
    spot_position: FloatArray

    def packed(self) -> FloatArray:
        """(E, 16) float64 rows for the compiled kernels: position 3, reach, intensity,
        colour 3, heading 3, heading_ok, half_angle, spot position 3."""
        return np.ascontiguousarray(np.column_stack([
            self.position, self.reach, self.intensity, self.color, self.heading,
            self.heading_ok.astype(np.float64), self.half_angle, self.spot_position]))


def params(model: Model, lights: LightArrays, rotation: FloatArray | None, origin: FloatArray | None) -> Params:
    """The model's entries' light parameters for a cell placed at (rotation, origin); with
    ``rotation`` None, in landblock space (the cell-frame entries' positions and the bake's
    directional headings not yet turned: the compiled kernel turns them per cell with the
    same ``physics.to_local``)."""
    rows = model.rows
    lp = lights.position[rows]
    position = lp.copy()
    local = model.cell_frame if rotation is not None else np.zeros(rows.size, bool)
    if local.any():
        x, y, z = ph.to_local(lp[local, 0], lp[local, 1], lp[local, 2], rotation, origin)
        position[local] = np.column_stack([x, y, z])
    factor = np.where(np.isin(model.form, (FORM_BAKE_POINT, FORM_BAKE_DIRECTIONAL)),
                      ph.BAKE_RANGE_PER_FALLOFF, ph.HARDWARE_RANGE_PER_FALLOFF)
    head = np.nan_to_num(lights.heading[rows])
    heading = np.zeros_like(head)
    ok = np.zeros(rows.size, bool)
    bake_dir = model.form == FORM_BAKE_DIRECTIONAL
    if bake_dir.any():
        if rotation is None:
            heading[bake_dir] = head[bake_dir]
        else:
            x, y, z = ph.to_local(head[bake_dir, 0], head[bake_dir, 1], head[bake_dir, 2], rotation)
            heading[bake_dir] = np.column_stack([x, y, z])
        ok[bake_dir] = True
    unit = ~bake_dir
    if unit.any():
        raw = lights.heading[rows][unit]
        with np.errstate(invalid="ignore", divide="ignore"):
            ux, uy, uz, zero = ph.unit_vectors(raw[:, 0], raw[:, 1], raw[:, 2])
        good = ~zero & np.isfinite(ux) & np.isfinite(uy) & np.isfinite(uz)
        h = np.column_stack([ux, uy, uz])
        h[~good] = 0.0
        # a cone with no usable heading passes nothing: NaN compares False in cone_passes
        h[~good & model.cone[unit]] = np.nan
        heading[unit] = h
        ok[unit] = good
    return Params(position, factor * lights.falloff[rows], lights.intensity[rows].copy(),
                  lights.color[rows].copy(), heading, ok, lights.cone[rows] / 2.0, lp)


# --------------------------------------------------------------------------- terms


def terms(model: Model, p: Params, fr: Frames, idx: IntArray | slice, cols: slice | None = None) -> FloatArray:
    """(3, k, n) the per-pair terms of entries ``idx`` at the vertices ``cols`` of ``fr``
    (every channel; 0 where a light does not reach). Broadcast (k, 1) × (1, n); the same
    ``physics`` functions whatever k and n, so the bits of a pair do not depend on the batch."""
    cols = slice(None) if cols is None else cols
    sel = np.arange(model.rows.size)[idx]
    n = fr.lp[:, cols].shape[1]
    out = np.zeros((3, sel.size, n))
    if sel.size == 0 or n == 0:
        return out
    form = model.form[sel]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for f in sorted(set(form.tolist())):  # not np.unique: it imports numpy.ma, a tenth of a cold start
            for local in (True, False):
                for wrap in (True, False):
                    pick = np.flatnonzero((form == f) & (model.cell_frame[sel] == local) & (model.wrap[sel] == wrap))
                    if pick.size:
                        out[:, pick] = _form_terms(int(f), local, wrap, model, p, fr, sel[pick], cols)
    return out


def _col(a: FloatArray, e: IntArray) -> FloatArray:
    return a[e][:, None]


def _form_terms(form: int, local: bool, wrap: bool, model: Model, p: Params, fr: Frames,
                e: IntArray, cols: slice) -> FloatArray:
    pts, nrm = (fr.lp, fr.ln) if local else (fr.pos, fr.un)
    px, py, pz = (pts[k, cols][None, :] for k in range(3))
    nx, ny, nz = (nrm[k, cols][None, :] for k in range(3))
    c = [_col(p.color[:, k], e) for k in range(3)]
    if form in POINT_FORMS:
        lx, ly, lz = (_col(p.position[:, k], e) for k in range(3))
        n_dot_d, d2, d = ph.point_geometry(px, py, pz, nx, ny, nz, lx, ly, lz)
        if form == FORM_BAKE_POINT:
            s, gate = ph.bake_point_scale(n_dot_d, d2, d, _col(p.reach, e), _col(p.intensity, e), wrap)
            out = np.stack([ph.bake_point_channel(s, gate, ck) for ck in c])
        else:
            ok = ~fr.zero[cols][None, :]
            scale = ph.hardware_point_scale(n_dot_d, d, _col(p.reach, e), _col(p.intensity, e),
                                            _col(model.min_distance, e), ok)
            out = np.stack([scale * ck for ck in c])
        coned = model.cone[e]
        if coned.any():
            sp = p.spot_position
            passes = ph.cone_passes(*(fr.pos[k, cols][None, :] - _col(sp[:, k], e) for k in range(3)),
                                    *(_col(p.heading[:, k], e) for k in range(3)), _col(p.half_angle, e))
            passes = passes | ~coned[:, None]
            out = ph.select(passes[None], out, 0.0)
        return out
    hx, hy, hz = (_col(p.heading[:, k], e) for k in range(3))
    n_dot_h = nx * hx + ny * hy + nz * hz
    if form == FORM_BAKE_DIRECTIONAL:
        scale = ph.bake_directional_scale(n_dot_h, _col(p.intensity, e))
    else:
        ok = ~fr.zero[cols][None, :] & _col(p.heading_ok, e)
        scale = ph.hardware_directional_scale(n_dot_h, _col(p.intensity, e), ok)
    return np.stack([scale * ck for ck in c])


def accumulate(model: Model, t: FloatArray, idx: IntArray, sums: FloatArray, outside: FloatArray) -> None:
    """Add the terms t (3, k, n) of entries ``idx`` (increasing) into sums (M, 3, n) and
    outside (3, n), entry after entry: a buffer whose row 0 is the running sum and whose
    rows after it are the weighted terms, reduced down its outer axis (numpy adds the rows
    of a C-contiguous array in order; it sums pairwise only along the inner axis)."""
    idx = np.asarray(idx)
    if idx.size == 0:
        return
    n = t.shape[2]
    inside = model.in_sum[idx]
    groups = [(m, model.weights[m, idx], sums[m]) for m in range(model.n_members)] if inside.any() else []
    if (~inside).any():
        groups.append((-1, np.where(inside, 0.0, model.scale[idx]), outside))
    buf = np.empty((idx.size + 1, n))
    for m, w, acc in groups:
        keep = np.flatnonzero(w != 0.0)
        if keep.size == 0:
            continue
        b = buf[:keep.size + 1]
        for k in range(3):
            b[0] = acc[k]
            np.multiply(w[keep][:, None], t[k, keep], out=b[1:])
            np.add.reduce(b, axis=0, out=acc[k])


CAP_CODES = {None: 0, CAP_CLAMP: 1, CAP_MIN1: 2}
FINAL_CODES = {FINAL_SATURATE: 0, FINAL_MIN1: 1}


def compose(light_sum, outside, sun, ambient, cap, quantize, ambient_first, has_outside, final):
    """One engine's vertex result from its parts, elementwise (arrays or, in the compiled
    kernel, one channel's floats): the light sum's cap (``CAP_CODES``), then

        total = (used + A) + outside          retail (``ambient_first`` False)
              = (A + sun) + used [+ outside]  acdream, d3d-naive

    and the final clamp (``FINAL_CODES``: saturate, or min(·, 1)). Returns (used, total,
    color)."""
    if cap == 1:
        used = ph.stored_bake(light_sum, quantize)[0]
    elif cap == 2:
        used = np.minimum(light_sum, 1.0)
    else:
        used = light_sum
    if ambient_first:
        total = (ambient + sun) + used
        if has_outside:
            total = total + outside
    else:
        total = (used + ambient) + outside
    color = ph.saturate(total) if final == 0 else np.minimum(total, 1.0)
    return used, total, color


def finish(model: Model, sums: FloatArray, outside: FloatArray, finite: BoolArray, zero: BoolArray,
           un: FloatArray | None = None) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(used, bytes, total, color), each (M, n, 3), from the sums (M, n, 3) and outside
    (n, 3) by ``compose``, the sun from N̂ ``un`` (3, n); NaN rows where the vertex is
    undefined (not finite; a zero normal too where the model says)."""
    with np.errstate(invalid="ignore", over="ignore"):
        byte = ph.stored_bake(sums, model.quantize)[1] if model.cap == CAP_CLAMP else np.zeros_like(sums)
        sun = 0.0
        if model.sun is not None:
            vec, colour = model.sun
            sun = (ph.sun_scale(un[0], un[1], un[2], *vec)[:, None] * colour[None, :])[None]
        used, total, color = compose(sums, outside[None], sun, model.ambient[None, None, :], CAP_CODES[model.cap],
                                     model.quantize, model.ambient_first, bool((~model.in_sum).any()),
                                     FINAL_CODES[model.final])
        bad = ~finite
        if model.zero_normal_nan:
            bad = bad | zero
        if bad.any():
            total[:, bad] = np.nan
            color[:, bad] = np.nan
    return used, byte, total, color


def sun_of(model: Model, fr: Frames) -> FloatArray:
    """(n, 3) the sun as the model adds it (0 without one)."""
    if model.sun is None:
        return np.zeros((fr.lp.shape[1], 3))
    vec, colour = model.sun
    with np.errstate(invalid="ignore"):
        return ph.sun_scale(*fr.un, *vec)[:, None] * colour[None, :]


def light_terms_nonneg(model: Model, lights: LightArrays) -> bool:
    """No light-sum entry can add a negative term (intensity and colour ≥ 0): the condition
    under which a saturated sum can stop early."""
    rows = model.rows[model.in_sum]
    return bool((lights.intensity[rows] >= 0).all() and (lights.color[rows] >= 0).all())


__all__ = [
    "CAP_CLAMP",
    "CAP_MIN1",
    "FINAL_MIN1",
    "FINAL_SATURATE",
    "FORM_BAKE_DIRECTIONAL",
    "FORM_BAKE_POINT",
    "FORM_HARDWARE_DIRECTIONAL",
    "FORM_HARDWARE_POINT",
    "Frames",
    "Model",
    "Params",
    "accumulate",
    "entries",
    "finish",
    "frames_of",
    "params",
    "terms",
]


# --------------------------------------------------------------------------- dense evaluation


@dataclass(frozen=True, eq=False)
class Dense:
    """A model evaluated at every vertex of one cell against every entry.

    terms   : (3, E, n) each entry's per-pair term, channel-major.
    sums    : (M, 3, n) each member's light sum, before its cap.
    outside : (3, n) the sum of the outside entries (already times their scale).
    used, byte, total, color : (M, n, 3) as ``finish`` gives them.
    d_zero  : (n,) hardware point lights exactly on the vertex (they add 0, §3).
    """

    terms: FloatArray
    sums: FloatArray
    outside: FloatArray
    used: FloatArray
    byte: FloatArray
    total: FloatArray
    color: FloatArray
    d_zero: IntArray


def dense(model: Model, lights: LightArrays, fr: Frames, rotation: FloatArray, origin: FloatArray) -> Dense:
    """Every entry of ``model`` at every vertex of ``fr`` (one cell), summed in entry order."""
    p = params(model, lights, rotation, origin)
    n = fr.lp.shape[1]
    everything = np.arange(model.rows.size)
    t = terms(model, p, fr, everything)
    sums = np.zeros((model.n_members, 3, n))
    outside = np.zeros((3, n))
    accumulate(model, t, everything, sums, outside)
    used, byte, total, color = finish(model, np.transpose(sums, (0, 2, 1)), outside.T, fr.finite, fr.zero, fr.un)
    return Dense(t, sums, outside, used, byte, total, color, hardware_d_zero(model, p, fr))


def hardware_d_zero(model: Model, p: Params, fr: Frames) -> IntArray:
    """(n,) how many hardware point entries sit exactly on each vertex (d = 0)."""
    out = np.zeros(fr.lp.shape[1], np.int64)
    for e in np.flatnonzero(model.form == FORM_HARDWARE_POINT):
        l = p.position[e]
        with np.errstate(invalid="ignore"):
            _, d2, _ = ph.point_geometry(fr.pos[0], fr.pos[1], fr.pos[2], 0.0, 0.0, 0.0, l[0], l[1], l[2])
        out += d2 == 0.0
    return out


def build(engine: str, rows_forms: list[tuple[IntArray, IntArray, bool, bool, float]], *,
          weights_of=None, lights: LightArrays, cone: BoolArray | None = None, **fields) -> Model:
    """A model from blocks of entries (rows, forms, cell_frame, in_sum, scale), in order;
    ``weights_of(rows)`` gives the (M, E) weights (default: 1 for every light-sum entry)."""
    rows = np.concatenate([b[0] for b in rows_forms]).astype(np.int64) if rows_forms else np.zeros(0, np.int64)
    form = np.concatenate([b[1] for b in rows_forms]).astype(np.int64) if rows_forms else np.zeros(0, np.int64)
    frame = np.concatenate([np.full(b[0].size, b[2]) for b in rows_forms]) if rows_forms else np.zeros(0, bool)
    in_sum = np.concatenate([np.full(b[0].size, b[3]) for b in rows_forms]) if rows_forms else np.zeros(0, bool)
    scale = np.concatenate([np.full(b[0].size, float(b[4])) for b in rows_forms]) if rows_forms else np.zeros(0)
    weights = in_sum[None, :].astype(np.float64) if weights_of is None else weights_of(rows) * in_sum[None, :]
    wrap = fields.pop("wrap", np.ones(rows.size, bool))
    min_distance = fields.pop("min_distance", np.zeros(rows.size))
    return Model(engine=engine, rows=rows, form=form, cell_frame=frame.astype(bool),
                 wrap=np.asarray(wrap, bool), min_distance=np.asarray(min_distance, np.float64),
                 cone=np.zeros(rows.size, bool) if cone is None else np.asarray(cone, bool),
                 in_sum=in_sum.astype(bool), scale=scale, weights=np.asarray(weights, np.float64), **fields)
