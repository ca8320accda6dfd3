"""Engine ``d3d-naive``: the "wrong oracle" (§7). Useful in diff reports, never as truth."""

from __future__ import annotations

import numpy as np

from aclight import physics as ph

from . import model as mo
from .base import (
    DEFAULT_OPTIONS,
    LIGHT_SPOT,
    EngineResult,
    Environment,
    FloatArray,
    LightArrays,
    Options,
    VertexArrays,
    VertexDiagnostics,
)
from .retail import contributions_of

NAME = "d3d-naive"


def d3d_model(positions: FloatArray, lights: LightArrays, env: Environment,
              options: Options = DEFAULT_OPTIONS) -> mo.Model:
    """Every light, static and dynamic, through the D3D hardware form (§3), points then
    directional lights, each in capture order, plus A, saturated per vertex (§7)."""
    every = np.arange(len(lights), dtype=np.int64)
    rows, forms = mo.entries(every, lights, cell_frame=False, point_form=mo.FORM_HARDWARE_POINT, directional=True)
    ambient = ph.ambient_byte(env.ambient) if options.ambient_byte in (None, True) else env.ambient
    return mo.build(
        NAME, [(rows, forms, False, True, 1.0)], lights=lights, members=(NAME,),
        sources=("every light through the hardware form",), cap=None, quantize=False, ambient=ambient,
        sun=None, ambient_first=True, final=mo.FINAL_SATURATE, ignored=every[lights.type == LIGHT_SPOT],
    )


def d3d_naive(
    vertices: VertexArrays, lights: LightArrays, env: Environment, options: Options = DEFAULT_OPTIONS
) -> EngineResult:
    """Every light, static and dynamic, through the D3D hardware form (§3), plus A,
    saturated per vertex (§7):

        C = saturate( A + Σ_all c·I·max(0, N̂·L̂)/d  [d < 1.5·F] )

    It shows why a torch at intensity 100 would turn walls white under a D3D model.

    Model choices where §7 is silent (beyond the reference; each says so here):
    - no slot limit ("every light"), no sun, no m (``options.diffuse_val`` is not read);
    - A is rounded to a byte like retail's D3D ambient (a D3DCOLOR render state) unless
      ``options.ambient_byte`` is False;
    - a directional light takes D3D's directional form c·I·max(0, N̂·ĥ); a spot light adds 0
      and is listed in ``ignored_lights`` (§3 describes the point light only).
    """
    model = d3d_model(vertices.positions, lights, env, options)
    t = vertices.transform
    fr = mo.frames_of(vertices.positions, vertices.normals, t.rotation, t.origin)
    d = mo.dense(model, lights, fr, t.rotation, t.origin)
    light_sum = d.sums[0].T.copy()
    light_sum[~fr.finite] = np.nan
    color = d.color[0]
    return EngineResult(
        engine=NAME,
        color=color,
        total=d.total[0],
        lit=None,
        fragment_clamp=False,
        contributions=contributions_of(model, d, len(lights)),
        in_light_sum=np.ones(len(lights), dtype=bool),
        light_sum=light_sum,
        light_sum_used=light_sum.copy(),
        light_sum_cap=None,
        ambient_term=model.ambient,
        sun_term=np.zeros_like(color),
        light_set=np.arange(len(lights), dtype=np.int64),
        diagnostics=VertexDiagnostics(fr.zero, d.d_zero, ~fr.finite, np.isnan(color).any(axis=1)),
        ignored_lights=model.ignored,
    )
