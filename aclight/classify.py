"""Which retail light system each captured light goes down, and whether its D3D state agrees.

The retail client keeps two lists in `Render::world_lights`: static lights (torches,
braziers) are baked into EnvCell vertex colours by `SetStaticLightingVertexColors`; dynamic
lights (the viewer light, portals, spells) are configured as Direct3D 9 hardware lights by
`config_hardware_light`. The list decides the path; the D3DLIGHT9 dumped with a light is
checked against what `config_hardware_light` would have written (lighting-models.md §1):
Range = 1.5·falloff, Diffuse = colour·intensity, attenuation 0/1/0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .schemas import Diagnostic, HardwareSlot, Light, LightRef, build

EXACT_RTOL = 2e-6
"""Relative tolerance for values from raw dwords: float32 products differ by an ulp or two."""
PRINTED_RTOL = 2e-5
"""Relative tolerance for values printed with 6 significant digits (`dt`, `df`)."""
ABS_TOL = 1e-6
"""Absolute floor for comparisons with zero."""

# LIGHTINFO.type -> the D3DLIGHTTYPE config_hardware_light gives it.
D3D_TYPE_FOR = {"point": 1, "spot": 2, "directional": 3}

BAKE_REASON = (
    "static list: baked into the cell's vertex colours by SetStaticLightingVertexColors"
)
HARDWARE_REASON = "dynamic list: a Direct3D 9 hardware light set by config_hardware_light"


def path_for(list_name: str) -> tuple[str, str]:
    """(path, reason) for a light of `list_name`: the list alone decides."""
    return ("bake", BAKE_REASON) if list_name == "static" else ("hardware", HARDWARE_REASON)


def classify_light(light: Light) -> tuple[Light, list[Diagnostic]]:
    """The light with its path and reason, and any contradiction in its D3D state."""
    path, reason = path_for(light.list)
    classified = build(Light, **(light.__dict__ | {"path": path, "path_reason": reason}))
    return classified, check_d3d(classified)


def check_hardware_slots(slots: list[HardwareSlot]) -> list[Diagnostic]:
    found = []
    for slot in slots:
        if slot.light is not None and slot.light.list == "static":
            found.append(
                _warn(
                    slot.line,
                    f"hardware slot {slot.slot} was given static light {slot.light.index},"
                    " which the client bakes instead",
                    slot.light,
                    "path-contradiction",
                )
            )
    return found


@dataclass(frozen=True)
class D3DState:
    """What the D3D check reads, one row per light; NaN where a value was not captured."""

    list_name: str
    index: np.ndarray  # slot
    line: np.ndarray
    exact: np.ndarray  # bool: values from raw dwords
    light_type: np.ndarray  # LIGHTINFO.type code, -1 unknown
    falloff: np.ndarray
    intensity: np.ndarray
    color: np.ndarray  # (n, 3)
    d3d_type: np.ndarray
    range: np.ndarray
    diffuse: np.ndarray  # (n, 3)
    attenuation: np.ndarray  # (n, 3)


_TYPE_CODE = {"point": 0, "directional": 1, "spot": 2}
_D3D_FOR_CODE = np.array([D3D_TYPE_FOR["point"], D3D_TYPE_FOR["directional"], D3D_TYPE_FOR["spot"]])


def _agree(a: np.ndarray, b: np.ndarray, rtol: np.ndarray) -> np.ndarray:
    """True where the two agree or either was not captured (reported where it is missing)."""
    with np.errstate(invalid="ignore"):
        close = np.abs(a - b) <= np.maximum(ABS_TOL, rtol * np.maximum(np.abs(a), np.abs(b)))
    return close | np.isnan(a) | np.isnan(b)


def check_d3d_state(st: D3DState) -> list[Diagnostic]:
    """Each light whose D3DLIGHT9 contradicts the path its list gives it."""
    have = ~np.isnan(st.d3d_type)
    if not have.any():
        return []
    found = []
    if st.list_name == "static":
        for row in np.flatnonzero(have & (st.d3d_type != 0)).tolist():
            msg = (
                f"static light {int(st.index[row])}: its D3DLIGHT9 is configured (Type"
                f" {int(st.d3d_type[row])}) though the client bakes static lights and never"
                " hands them to Direct3D"
            )
            found.append(_warn(int(st.line[row]), msg, _ref(st, row)))
        return found
    for row in np.flatnonzero(have & (st.d3d_type == 0)).tolist():
        msg = f"dynamic light {int(st.index[row])}: a hardware light whose D3DLIGHT9 was never configured (Type 0)"
        found.append(_warn(int(st.line[row]), msg, _ref(st, row), "unconfigured"))
    configured = have & (st.d3d_type != 0)
    rtol = np.where(st.exact, EXACT_RTOL, PRINTED_RTOL)
    known = (st.light_type >= 0) & (st.light_type <= 2)
    want_type = np.where(known, _D3D_FOR_CODE[np.clip(st.light_type, 0, 2)], -1)
    type_bad = configured & known & (st.d3d_type != want_type)
    range_bad = configured & ~_agree(st.range, 1.5 * st.falloff, rtol)
    want_diffuse = st.color * st.intensity[:, None]
    diffuse_bad = configured & ~_agree(st.diffuse, want_diffuse, rtol[:, None]).all(axis=1)
    att_bad = configured & ~_agree(st.attenuation, np.array([0.0, 1.0, 0.0]), rtol[:, None]).all(
        axis=1
    )
    names = {v: k for k, v in _TYPE_CODE.items()}
    for row in np.flatnonzero(type_bad | range_bad | diffuse_bad | att_bad).tolist():
        problems = []
        if type_bad[row]:
            kind = names[int(st.light_type[row])]
            problems.append(f"Type is {int(st.d3d_type[row])}, a {kind} light gets {want_type[row]}")
        if range_bad[row]:
            problems.append(f"Range {st.range[row]:g} != 1.5 x falloff {st.falloff[row]:g}")
        if diffuse_bad[row]:
            got = ", ".join(f"{d:g}" for d in st.diffuse[row])
            problems.append(f"Diffuse ({got}) != colour x intensity {st.intensity[row]:g}")
        if att_bad[row]:
            got = "/".join("?" if math.isnan(a) else f"{a:g}" for a in st.attenuation[row])
            problems.append(f"attenuation {got} != 0/1/0")
        msg = f"dynamic light {int(st.index[row])}: D3D state contradicts its list: {'; '.join(problems)}"
        found.append(_warn(int(st.line[row]), msg, _ref(st, row)))
    return found


def _ref(st: D3DState, row: int) -> LightRef:
    return LightRef(list=st.list_name, index=int(st.index[row]))


def _f(value) -> float:
    return math.nan if value is None else float(value)


def _fs(values, n: int) -> list[float]:
    return [math.nan] * n if values is None else [_f(v) for v in values[:n]]


def check_d3d(light: Light) -> list[Diagnostic]:
    """The D3D check of one light model (the same rule as for arrays)."""
    d3d = light.d3d
    if d3d is None or d3d.type is None:
        return []
    st = D3DState(
        list_name=light.list,
        index=np.array([light.index]),
        line=np.array([light.line]),
        exact=np.array([light.exact]),
        light_type=np.array([_TYPE_CODE.get(light.type or "", -1)]),
        falloff=np.array([_f(light.falloff)]),
        intensity=np.array([_f(light.intensity)]),
        color=np.array([_fs(light.color, 3)]),
        d3d_type=np.array([float(d3d.type)]),
        range=np.array([_f(d3d.range)]),
        diffuse=np.array([_fs(d3d.diffuse, 3)]),
        attenuation=np.array([_fs(d3d.attenuation, 3)]),
    )
    return check_d3d_state(st)


def _warn(line: int | None, message: str, ref: LightRef, code: str = "d3d-mismatch") -> Diagnostic:
    return Diagnostic(line=line or None, severity="warning", code=code, message=message, light=ref)
