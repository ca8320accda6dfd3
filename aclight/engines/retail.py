"""Engine ``retail``: the retail client's EnvCell shell, bake + hardware lights + final
colour (§2, §3, §4)."""

from __future__ import annotations

import numpy as np

from aclight import physics as ph

from . import model as mo
from .base import (
    DEFAULT_OPTIONS,
    LIGHT_SPOT,
    MAX_LIGHTS,
    EngineResult,
    Environment,
    FloatArray,
    LightArrays,
    Options,
    VertexArrays,
    VertexDiagnostics,
)

NAME = "retail"


def retail_model(positions: FloatArray, lights: LightArrays, env: Environment,
                 options: Options = DEFAULT_OPTIONS, name: str = NAME) -> mo.Model:
    """Retail's model (the same for every cell: no per-cell light filter).

    1. Bake (§2), in the cell's frame with the raw authored normal: every light of the
       static list (retail's pool), point lights by `calc_point_light`, then directional
       lights by I·(N·dir)⁺·c; spots add nothing. E = clamp(ΣE, 0, 1), stored as the byte
       trunc(255·E) with ``options.quantize``.
    2. Hardware (§3), landblock space with N̂: the first 8 dynamic lights in capture order,
       points then directional, each times m; a dynamic spot adds 0 (``ignored``).
    3. Final (§4): C = saturate((E + m·A) + m·Σ hardware), A rounded to a byte unless
       ``options.ambient_byte`` is False, m = ``options.diffuse_val``."""
    m = options.diffuse_val
    static = np.flatnonzero(~lights.is_dynamic)
    slots = np.flatnonzero(lights.is_dynamic)[:MAX_LIGHTS]
    bake_rows, bake_forms = mo.entries(static, lights, cell_frame=True, point_form=mo.FORM_BAKE_POINT,
                                       directional=True)
    hw_rows, hw_forms = mo.entries(slots, lights, cell_frame=False, point_form=mo.FORM_HARDWARE_POINT,
                                   directional=True)
    ambient = ph.ambient_byte(env.ambient) if options.ambient_byte in (None, True) else env.ambient
    return mo.build(
        name, [(bake_rows, bake_forms, True, True, 1.0), (hw_rows, hw_forms, False, False, m)], lights=lights,
        members=("retail",), sources=("the static list (bake) and the first 8 dynamic lights (hardware)",),
        cap=mo.CAP_CLAMP, quantize=options.quantize, ambient=m * ambient, sun=None, ambient_first=False,
        final=mo.FINAL_SATURATE, ignored=slots[lights.type[slots] == LIGHT_SPOT],
    )


def contributions_of(model: mo.Model, d: mo.Dense, n_lights: int, member: int = 0) -> FloatArray:
    """(n, L, 3) each light's term as member ``member`` sums it (times its weight), outside
    entries times their scale; 0 for lights the model does not hold."""
    n = d.terms.shape[2]
    out = np.zeros((n, n_lights, 3))
    factor = np.where(model.in_sum, model.weights[member], model.scale)
    out[:, model.rows] = np.transpose(d.terms * factor[None, :, None], (2, 1, 0))
    return out


def retail(
    vertices: VertexArrays, lights: LightArrays, env: Environment, options: Options = DEFAULT_OPTIONS
) -> EngineResult:
    """The retail client's indoor vertex colour (before texture): ``retail_model`` evaluated
    at every vertex against every light. Retail saturates per vertex; the wall mean
    interpolates C linearly (§8).

    Departures from the reference, each a choice where it is silent: arithmetic is float64
    (the client's is float32/x87, so a byte at a truncation boundary may differ by one
    step; ``aclight.evaluate.ground_truth`` measures it); a dynamic directional light takes
    D3D's directional form and a dynamic spot light adds 0 (listed in ``ignored_lights``),
    since §3 describes the point light only; the bake sums its point lights, then its
    directional lights, each in capture order.
    """
    model = retail_model(vertices.positions, lights, env, options)
    t = vertices.transform
    fr = mo.frames_of(vertices.positions, vertices.normals, t.rotation, t.origin)
    d = mo.dense(model, lights, fr, t.rotation, t.origin)
    finite = fr.finite
    light_sum = d.sums[0].T.copy()
    stored = d.used[0].copy()
    bake_bytes = d.byte[0].copy()
    if (~finite).any():
        light_sum[~finite] = np.nan
        stored[~finite] = np.nan
        bake_bytes[~finite] = np.nan
    color = d.color[0]
    slot_rows = model.rows[~model.in_sum]
    cap = "clamp to [0, 1], then the byte trunc(255·E)/255" if options.quantize else "clamp to [0, 1]"
    return EngineResult(
        engine=NAME,
        color=color,
        total=d.total[0],
        lit=None,
        fragment_clamp=False,
        contributions=contributions_of(model, d, len(lights)),
        in_light_sum=~lights.is_dynamic.copy(),
        light_sum=light_sum,
        light_sum_used=stored,
        light_sum_cap=cap,
        ambient_term=model.ambient,
        sun_term=np.zeros_like(color),
        light_set=np.concatenate([np.flatnonzero(~lights.is_dynamic), slot_rows]).astype(np.int64),
        diagnostics=VertexDiagnostics(fr.zero, d.d_zero, ~finite, np.isnan(color).any(axis=1)),
        ignored_lights=model.ignored,
        bake=stored,
        bake_bytes=bake_bytes,
    )
