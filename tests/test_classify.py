"""classify's path rule and its D3D9 consistency checks, on hand-built lights: a configured
hardware light must have Range = 1.5·F, Diffuse = c·I, attenuation 0/1/0 and the D3D type of
its LIGHTINFO type (lighting-models.md §1, §3); a static light is never configured."""

from __future__ import annotations

import pytest

from aclight.classify import (
    BAKE_REASON, EXACT_RTOL, HARDWARE_REASON, PRINTED_RTOL, check_d3d, check_hardware_slots, classify_light,
)
from aclight.schemas import D3DLight, HardwareSlot, Light, LightRef


def d3d(type_=1, diffuse=(1.0, 0.5, 0.25, 0.0), range_=6.0, attenuation=(0.0, 1.0, 0.0)) -> D3DLight:
    return D3DLight(type=type_, diffuse=diffuse, specular=None, ambient=None, position=None, direction=None,
                    range=range_, falloff=None, attenuation=attenuation, theta=None, phi=None)


def light(list_="dynamic", state=None, exact=False, **over) -> Light:
    # c = (1, 0.5, 0.25), I = 1, F = 4: D3D's state is Range 6, Diffuse (1, 0.5, 0.25)
    base = dict(list=list_, index=2, address=0x1000, type="point", position=(0.0, 0.0, 0.0),
                orientation=(1.0, 0.0, 0.0, 0.0), color=(1.0, 0.5, 0.25), intensity=1.0, falloff=4.0,
                cone_angle=None, cell_id=None, distance_sq=None, d3d_light_index=None, d3d=state,
                exact=exact, line=7)
    base.update(over)
    return Light(**base)


def codes(found) -> list[str]:
    return [d.code for d in found]


def test_the_list_alone_decides_the_path():
    assert classify_light(light("static"))[0].path == "bake"
    assert classify_light(light("static"))[0].path_reason == BAKE_REASON
    assert classify_light(light("dynamic"))[0].path == "hardware"
    assert classify_light(light("dynamic"))[0].path_reason == HARDWARE_REASON


def test_a_hardware_light_configured_as_config_hardware_light_does_is_quiet():
    assert check_d3d(light(state=d3d())) == []
    assert check_d3d(light(state=None)) == []  # nothing dumped: nothing to check


@pytest.mark.parametrize("state, words", [
    (d3d(range_=5.2), "Range 5.2 != 1.5 x falloff 4"),  # the bake's 1.3·F, not D3D's 1.5·F
    (d3d(diffuse=(100.0, 50.0, 25.0, 0.0)), "Diffuse (100, 50, 25) != colour x intensity 1"),  # alpha is not compared
    (d3d(attenuation=(1.0, 0.0, 0.0)), "attenuation 1/0/0 != 0/1/0"),
    (d3d(type_=3), "Type is 3, a point light gets 1"),  # 3 is D3D's directional
])
def test_each_contradiction_is_named(state, words):
    found = check_d3d(light(state=state))
    assert codes(found) == ["d3d-mismatch"] and words in found[0].message
    assert found[0].line == 7 and found[0].light == LightRef(list="dynamic", index=2)


def test_an_unconfigured_hardware_light_and_a_configured_static_one():
    assert codes(check_d3d(light(state=d3d(type_=0)))) == ["unconfigured"]
    found = check_d3d(light("static", state=d3d()))
    assert codes(found) == ["d3d-mismatch"] and "bakes static lights" in found[0].message
    assert check_d3d(light("static", state=d3d(type_=0))) == []  # the normal baked light


def test_printed_values_get_printed_tolerance_raw_ones_do_not():
    # a printed 6-digit Range may be off by 5e-6 relative; a raw dword by an ulp or two
    off = 6.0 * (1 + 1e-5)
    assert PRINTED_RTOL > 1e-5 > EXACT_RTOL
    assert check_d3d(light(state=d3d(range_=off), exact=False)) == []
    assert codes(check_d3d(light(state=d3d(range_=off), exact=True))) == ["d3d-mismatch"]


def test_a_value_not_captured_is_not_a_contradiction():
    assert check_d3d(light(state=d3d(range_=None, attenuation=(None, None, None)))) == []


def test_a_static_light_in_a_hardware_slot_is_a_path_contradiction():
    slots = [HardwareSlot(slot=0, light=LightRef(list="dynamic", index=0), address=1, line=3),
             HardwareSlot(slot=1, light=LightRef(list="static", index=4), address=2, line=4)]
    found = check_hardware_slots(slots)
    assert codes(found) == ["path-contradiction"] and found[0].line == 4
    assert "static light 4" in found[0].message
