"""aclight.capdiff: two captures of one place, light by light.

Every frame here is written out by hand; the expected results follow from the matching rules
in the module notes (position within POSITION_TOLERANCE_M, fewest differing fields first, then
slot), not from running the code.
"""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from aclight.capdiff import (
    COMPARED_FIELDS,
    FLOAT_REL_TOLERANCE,
    FRAME_FIELDS,
    POSITION_TOLERANCE_M,
    DiffError,
    LightDiff,
    diff_captures,
    diff_lights,
    select_frame,
)
from aclight.cli import _dumps
from aclight.errors import AclightError
from aclight.parse import read_capture
from aclight.schemas import Capture, D3DLight, Frame, Light

from conftest import CAPTURES, ROOT

NAN = math.nan
TORCH = (1.0, 0.588, 0.314)  # orange wall torch
FLAME = (0.98, 0.843, 0.612)  # cream flame light
WHITE = (1.0, 1.0, 1.0)


# ----------------------------------------------------------------------------- builders


def light(
    list: str,
    index: int,
    position: tuple[float, float, float] | None,
    color: tuple[float, float, float] | None = TORCH,
    intensity: float | None = 100.0,
    falloff: float | None = 4.0,
    *,
    type: str | None = "point",
    cone_angle: float | None = 0.0,
    cell_id: int | None = 0xA9B40100,
    d3d: D3DLight | None = None,
    line: int | None = None,
    address: int | None = None,
    distance_sq: float | None = 9.0,
) -> Light:
    """One Light with every required field; line and address follow the slot by default."""
    base = 0x008673A8 if list == "static" else 0x0086A84C
    return Light(
        list=list,
        index=index,
        address=base + 0xDC * index if address is None else address,
        type=type,
        position=position,
        orientation=(1.0, 0.0, 0.0, 0.0),
        color=color,
        intensity=intensity,
        falloff=falloff,
        cone_angle=cone_angle,
        cell_id=cell_id,
        distance_sq=distance_sq,
        d3d_light_index=-1 if list == "static" else index,
        d3d=d3d,
        exact=False,
        line=(100 + index if list == "static" else 200 + index) if line is None else line,
    )


def frame(
    lights: list[Light],
    *,
    index: int = 0,
    line: int = 1,
    ambient: tuple[float, float, float] | None = (0.2, 0.2, 0.2),
    num_static: int | None | str = "count",
    num_dynamic: int | None | str = "count",
    trigger: str | None = "DrawEnvCell (Breakpoint 74 hit)",
) -> Frame:
    """A DrawEnvCell frame; the header counts default to the lights given."""
    n_static = sum(l.list == "static" for l in lights)
    n_dynamic = sum(l.list == "dynamic" for l in lights)
    return Frame(
        index=index,
        line=line,
        trigger=trigger,
        ambient_color=ambient,
        sunlight_color=(0.0, 0.0, 0.0),
        sunlight=(0.0, 0.0, 0.0),
        sunlight_valid=False,
        num_static_lights=n_static if num_static == "count" else num_static,
        num_dynamic_lights=n_dynamic if num_dynamic == "count" else num_dynamic,
        lights=lights,
    )


def capture(frames: list[Frame], source: str = "a.log") -> Capture:
    return Capture(source=source, encoding="utf-8", lines=1000, frames=frames, diagnostics=[])


def viewer(index: int = 0, position=(12.0, 20.0, 4.0)) -> Light:
    """The viewer light: dynamic, white, 2 m above the player."""
    return light("dynamic", index, position, WHITE, 2.25, 10.0)


def hall_lights() -> list[Light]:
    """Three static lights metres apart and two dynamic ones."""
    return [
        light("static", 0, (10.0, 20.0, 2.2), TORCH, 100.0, 4.0),
        light("static", 1, (14.0, 20.0, 2.2), FLAME, 100.0, 3.5),
        light("static", 2, (10.0, 28.0, 2.2), TORCH, 100.0, 5.0),
        viewer(0),
        light("dynamic", 1, (11.0, 25.0, 1.1), (0.784, 0.0, 0.784), 100.0, 6.0),
    ]


def only(changes):
    assert len(changes) == 1, changes
    return changes[0]


def same_nan_aware(x: Any, y: Any) -> bool:
    """Structural equality in which NaN equals NaN and a float never equals a string."""
    if isinstance(x, float) and isinstance(y, float):
        return (math.isnan(x) and math.isnan(y)) or x == y
    if type(x) is not type(y):
        return False
    if isinstance(x, dict):
        return x.keys() == y.keys() and all(same_nan_aware(x[k], y[k]) for k in x)
    if isinstance(x, (list, tuple)):
        return len(x) == len(y) and all(same_nan_aware(p, q) for p, q in zip(x, y))
    return x == y


# ----------------------------------------------------------------------------- identical


def test_identical_frames_are_identical():
    a = frame(hall_lights())
    d = diff_lights(a, frame(hall_lights()))
    assert d.identical
    assert d.added == [] and d.removed == [] and d.changed == [] and d.frame_fields == []
    assert d.unchanged == 5
    s = d.summary
    assert (s.lights_a, s.lights_b, s.added, s.removed, s.changed) == (5, 5, 0, 0, 0)
    assert (s.slot_changed, s.moved, s.field_changed, s.unchanged) == (0, 0, 0, 5)
    assert s.fields == {} and s.frame_fields == 0
    assert d.position_tolerance == POSITION_TOLERANCE_M
    assert d.float_rel_tolerance == FLOAT_REL_TOLERANCE
    assert d.pair_static_by_slot is False


def test_identical_ignores_address_line_and_distance_sq():
    # distance_sq follows the player, address the slot, line the file: none is compared.
    b = [
        l.model_copy(update={"line": l.line + 500, "address": l.address + 4, "distance_sq": 77.0})
        for l in hall_lights()
    ]
    d = diff_lights(frame(hall_lights(), index=2, line=53), frame(b, index=7, line=900))
    assert d.identical and d.unchanged == 5
    assert (d.a_frame, d.b_frame) == (2, 7)


# ----------------------------------------------------------------------------- slots


def test_static_torch_in_another_slot_matched_by_position():
    # The pool is re-sorted nearest first: the player walked toward the far torch, so it
    # moves from slot 2 to slot 0 and the others shift down; no light itself moved.
    a = frame(hall_lights())
    la = {l.index: l for l in a.lights if l.list == "static"}
    b_static = [
        la[2].model_copy(update={"index": 0}),
        la[0].model_copy(update={"index": 1}),
        la[1].model_copy(update={"index": 2}),
    ]
    b = frame(b_static + [l for l in a.lights if l.list == "dynamic"])
    d = diff_lights(a, b)

    assert d.added == [] and d.removed == []
    assert not d.identical  # slot changes count
    assert [(c.index_a, c.index_b) for c in d.changed] == [(2, 0), (0, 1), (1, 2)]  # by slot in b
    for c in d.changed:
        assert c.change == "changed" and c.list == "static"
        assert c.matched_by == "position"
        assert c.slot_changed is True
        assert c.fields == [] and c.moved is False
        assert c.moved_m == 0.0
        assert c.position_a == c.position_b
    torch = d.changed[0]
    assert torch.color == TORCH and torch.falloff == 5.0
    assert (torch.line_a, torch.line_b) == (102, 102)
    assert d.unchanged == 2  # the two dynamic lights
    s = d.summary
    assert (s.changed, s.slot_changed, s.field_changed, s.moved) == (3, 3, 0, 0)
    assert s.fields == {}


def test_two_torches_in_one_static_slot_are_not_paired_by_slot():
    # Slot 0 holds another torch in b (different position): removed + added, not moved.
    a = frame([light("static", 0, (10.0, 20.0, 2.2)), light("static", 1, (14.0, 20.0, 2.2))])
    b = frame([light("static", 0, (14.0, 20.0, 2.2)), light("static", 1, (30.0, 20.0, 2.2))])
    d = diff_lights(a, b)
    assert [(c.index_a, c.position_a) for c in d.removed] == [(0, (10.0, 20.0, 2.2))]
    assert [(c.index_b, c.position_b) for c in d.added] == [(1, (30.0, 20.0, 2.2))]
    c = only(d.changed)
    assert (c.index_a, c.index_b, c.matched_by, c.slot_changed) == (1, 0, "position", True)


# ----------------------------------------------------------------------------- fields


def test_intensity_change_reported_with_both_values():
    a = frame(hall_lights())
    b_lights = hall_lights()
    b_lights[1] = b_lights[1].model_copy(update={"intensity": 50.0})
    d = diff_lights(a, frame(b_lights))

    c = only(d.changed)
    assert (c.list, c.index_a, c.index_b) == ("static", 1, 1)
    assert c.matched_by == "position"
    assert c.slot_changed is False and c.moved is False
    assert c.field_names == ["intensity"]
    f = c.field("intensity")
    assert (f.name, f.a, f.b) == ("intensity", 100.0, 50.0)
    assert c.field("color") is None
    assert c.intensity == 50.0  # the light as in b
    assert d.unchanged == 4
    s = d.summary
    assert s.fields == {"intensity": 1}
    assert (s.changed, s.field_changed, s.slot_changed, s.moved) == (1, 1, 0, 0)


def test_six_significant_digit_print_difference_is_not_a_change():
    # 0.588 printed by dt against the exact float32 0.58800006 (raw dword 0x3f1687e6).
    a = frame([light("static", 0, (10.0, 20.0, 2.2), (1.0, 0.588, 0.314), 0.588, 4.0)])
    b = frame([light("static", 0, (10.0, 20.0, 2.2), (1.0, 0.58800006, 0.31400001), 0.58800006, 4.0000001)])
    d = diff_lights(a, b)
    assert d.identical and d.unchanged == 1


def test_difference_beyond_float_tolerance_is_a_change():
    # 1e-4 relative: twenty times the tolerance, a real difference.
    a = frame([light("static", 0, (10.0, 20.0, 2.2), (1.0, 0.588, 0.314), 100.0, 4.0)])
    b = frame([light("static", 0, (10.0, 20.0, 2.2), (1.0, 0.58806, 0.314), 100.0, 4.0)])
    c = only(diff_lights(a, b).changed)
    assert c.field_names == ["color"]
    assert c.field("color").a == (1.0, 0.588, 0.314)
    assert c.field("color").b == (1.0, 0.58806, 0.314)


def test_fields_reported_in_compared_fields_order():
    d3d_a = D3DLight(
        type=1, diffuse=(2.25, 2.25, 2.25, 1.0), specular=None, ambient=None, position=None,
        direction=None, range=15.0, falloff=None, attenuation=(0.0, 1.0, 0.0), theta=None, phi=None,
    )
    d3d_b = d3d_a.model_copy(update={"range": 10.0, "attenuation": (0.0, 0.5, 0.0)})
    a = frame([light("dynamic", 0, (1.0, 2.0, 3.0), WHITE, 2.25, 10.0, d3d=d3d_a)])
    b = frame([
        light("dynamic", 0, (1.0, 2.0, 3.0), (1.0, 0.5, 0.5), 2.25, 10.0, type="spot",
              cell_id=0xA9B40101, d3d=d3d_b)
    ])
    c = only(diff_lights(a, b).changed)
    assert c.field_names == ["type", "color", "cell_id", "d3d.range", "d3d.attenuation"]
    assert c.field_names == [n for n in COMPARED_FIELDS if n in c.field_names]
    assert (c.field("type").a, c.field("type").b) == ("point", "spot")
    assert (c.field("cell_id").a, c.field("cell_id").b) == (0xA9B40100, 0xA9B40101)
    assert (c.field("d3d.range").a, c.field("d3d.range").b) == (15.0, 10.0)


# ----------------------------------------------------------------------------- positions


def test_static_position_within_one_centimetre_is_the_same_light():
    a = frame([light("static", 0, (10.0, 20.0, 2.2))])
    b = frame([light("static", 0, (10.005, 20.004, 2.2))])  # 6.4 mm
    d = diff_lights(a, b)
    assert d.identical and d.unchanged == 1


def test_tolerance_is_a_3d_distance_not_per_coordinate():
    # 6 mm on each axis is 10.4 mm in 3D: beyond 1 cm although every coordinate is within.
    a = frame([light("static", 0, (10.0, 20.0, 2.0))])
    b = frame([light("static", 0, (10.006, 20.006, 2.006))])
    d = diff_lights(a, b)
    assert len(d.removed) == 1 and len(d.added) == 1 and d.changed == []


def test_static_light_5cm_away_is_removed_and_added():
    a = frame([light("static", 0, (10.0, 20.0, 2.2))])
    b = frame([light("static", 0, (10.05, 20.0, 2.2))])
    d = diff_lights(a, b)
    assert d.changed == [] and d.unchanged == 0
    r, n = only(d.removed), only(d.added)
    assert (r.change, r.index_a, r.index_b, r.position_a, r.position_b) == (
        "removed", 0, None, (10.0, 20.0, 2.2), None
    )
    assert (n.change, n.index_a, n.index_b, n.position_a, n.position_b) == (
        "added", None, 0, None, (10.05, 20.0, 2.2)
    )
    for c in (r, n):
        assert c.matched_by is None and c.moved_m is None and c.fields == []
        assert c.slot_changed is False and c.moved is False
    s = d.summary
    assert (s.lights_a, s.lights_b, s.added, s.removed) == (1, 1, 1, 1)


def test_static_light_5cm_away_paired_by_slot_when_asked():
    a = frame([light("static", 0, (10.0, 20.0, 2.2))])
    b = frame([light("static", 0, (10.05, 20.0, 2.2))])
    d = diff_lights(a, b, pair_static_by_slot=True)
    assert d.added == [] and d.removed == [] and d.pair_static_by_slot is True
    c = only(d.changed)
    assert c.matched_by == "slot" and c.slot_changed is False
    assert c.moved is True
    assert c.moved_m == pytest.approx(0.05)
    assert c.field_names == ["position"]
    assert c.field("position").a == (10.0, 20.0, 2.2)
    assert c.field("position").b == (10.05, 20.0, 2.2)
    assert d.summary.moved == 1 and d.summary.fields == {"position": 1}


def test_dynamic_light_same_slot_moved_2m_matched_by_slot():
    a = frame([light("static", 0, (10.0, 20.0, 2.2)), viewer(0, (12.0, 20.0, 4.0))])
    b = frame([light("static", 0, (10.0, 20.0, 2.2)), viewer(0, (12.0, 22.0, 4.0))])
    d = diff_lights(a, b)
    assert d.added == [] and d.removed == []
    c = only(d.changed)
    assert (c.list, c.index_a, c.index_b) == ("dynamic", 0, 0)
    assert c.matched_by == "slot"
    assert c.slot_changed is False
    assert c.moved is True
    assert c.moved_m == pytest.approx(2.0)
    assert c.field_names == ["position"]
    assert (c.position_a, c.position_b) == ((12.0, 20.0, 4.0), (12.0, 22.0, 4.0))
    assert d.unchanged == 1


def test_dynamic_light_in_another_slot_at_the_same_place_matched_by_position():
    a = frame([viewer(0, (12.0, 20.0, 4.0)), light("dynamic", 1, (3.0, 3.0, 1.0))])
    b = frame([light("dynamic", 0, (3.0, 3.0, 1.0)), viewer(1, (12.0, 20.0, 4.0))])
    d = diff_lights(a, b)
    assert [(c.index_a, c.index_b, c.matched_by, c.fields) for c in d.changed] == [
        (1, 0, "position", []),
        (0, 1, "position", []),
    ]


# ----------------------------------------------------------------------------- added / removed


def test_added_and_removed_sorted_by_list_then_slot_with_lines():
    # Lights listed out of order on purpose: the report must sort them itself.
    a = frame([
        light("dynamic", 1, (50.0, 50.0, 1.0), line=31),
        light("static", 3, (40.0, 0.0, 2.0), line=14),
        viewer(0),
        light("static", 0, (10.0, 20.0, 2.2), line=11),
        light("static", 1, (0.0, 40.0, 2.0), line=12),
    ])
    b = frame([
        light("dynamic", 2, (60.0, 60.0, 1.0), line=93),
        light("static", 4, (-40.0, 0.0, 2.0), line=75),
        viewer(0),
        light("static", 0, (10.0, 20.0, 2.2), line=71),
        light("static", 2, (0.0, -40.0, 2.0), line=73),
    ])
    d = diff_lights(a, b)
    assert [(c.list, c.index_a, c.line_a, c.index_b, c.line_b) for c in d.removed] == [
        ("static", 1, 12, None, None),
        ("static", 3, 14, None, None),
        ("dynamic", 1, 31, None, None),
    ]
    assert [(c.list, c.index_b, c.line_b, c.index_a, c.line_a) for c in d.added] == [
        ("static", 2, 73, None, None),
        ("static", 4, 75, None, None),
        ("dynamic", 2, 93, None, None),
    ]
    assert all(c.change == "removed" for c in d.removed)
    assert all(c.change == "added" for c in d.added)
    assert d.changed == [] and d.unchanged == 2  # static 0 and the viewer light
    s = d.summary
    assert (s.lights_a, s.lights_b, s.added, s.removed, s.unchanged) == (5, 5, 3, 3, 2)


def test_removed_light_is_shown_as_in_a():
    a = frame([light("static", 0, (10.0, 20.0, 2.2), FLAME, 80.0, 3.5)])
    r = only(diff_lights(a, frame([])).removed)
    assert (r.type, r.color, r.intensity, r.falloff) == ("point", FLAME, 80.0, 3.5)


# ----------------------------------------------------------------------------- co-located


def test_torch_and_flame_in_one_sconce_swapped_between_slots():
    # One sconce holds a torch and a flame light at one place (4 mm apart, print noise). In b
    # they swap slots, and each now prints exactly where the other one did in a: pairing by
    # slot or by distance first would pair the torch with the flame (a colour change).
    p, q = (10.0, 20.0, 2.2), (10.004, 20.0, 2.2)
    a = frame([
        light("static", 2, p, TORCH, 100.0, 4.0),
        light("static", 3, q, FLAME, 100.0, 3.0),
    ])
    b = frame([
        light("static", 2, p, FLAME, 100.0, 3.0),
        light("static", 3, q, TORCH, 100.0, 4.0),
    ])
    d = diff_lights(a, b)
    assert d.added == [] and d.removed == []
    assert [(c.index_a, c.index_b) for c in d.changed] == [(3, 2), (2, 3)]
    flame, torch = d.changed
    assert flame.color == FLAME and flame.falloff == 3.0
    assert torch.color == TORCH and torch.falloff == 4.0
    for c in d.changed:
        assert c.matched_by == "position" and c.slot_changed is True
        assert c.fields == [] and c.moved is False
    assert "color" not in d.summary.fields and d.summary.field_changed == 0


# ----------------------------------------------------------------------------- NaN / None


def test_nan_intensity_on_both_sides_is_not_a_change():
    a = frame([light("static", 0, (10.0, 20.0, 2.2), intensity=NAN)])
    b = frame([light("static", 0, (10.0, 20.0, 2.2), intensity=float("nan"))])
    d = diff_lights(a, b)
    assert d.identical and d.unchanged == 1


def test_nan_intensity_against_a_number_is_a_change():
    a = frame([light("static", 0, (10.0, 20.0, 2.2), intensity=NAN)])
    b = frame([light("static", 0, (10.0, 20.0, 2.2), intensity=100.0)])
    c = only(diff_lights(a, b).changed)
    assert c.matched_by == "position"
    assert c.field_names == ["intensity"]
    f = c.field("intensity")
    assert math.isnan(f.a) and f.b == 100.0
    # and the other way round
    c = only(diff_lights(b, a).changed)
    assert c.field("intensity").a == 100.0 and math.isnan(c.field("intensity").b)


def test_nan_colour_channel_is_a_change_only_against_a_number():
    a = frame([light("static", 0, (10.0, 20.0, 2.2), (NAN, 0.5, 0.5))])
    same = frame([light("static", 0, (10.0, 20.0, 2.2), (NAN, 0.5, 0.5))])
    other = frame([light("static", 0, (10.0, 20.0, 2.2), (1.0, 0.5, 0.5))])
    assert diff_lights(a, same).identical
    assert only(diff_lights(a, other).changed).field_names == ["color"]


def test_nan_position_falls_back_to_slot_matching():
    # A static light whose position cannot be read: paired by slot (not removed + added),
    # although static lights are otherwise never paired by slot.
    a = frame([light("static", 0, (NAN, 20.0, 2.2)), light("static", 1, (14.0, 20.0, 2.2))])
    b = frame([light("static", 0, (10.0, 20.0, 2.2)), light("static", 1, (14.0, 20.0, 2.2))])
    d = diff_lights(a, b)
    assert d.added == [] and d.removed == []
    c = only(d.changed)
    assert (c.index_a, c.index_b, c.matched_by) == (0, 0, "slot")
    assert c.moved is True and c.moved_m is None
    assert c.field_names == ["position"]
    assert math.isnan(c.field("position").a[0])
    assert d.unchanged == 1


def test_nan_position_on_both_sides_in_one_slot_is_unchanged():
    a = frame([light("static", 0, (NAN, 20.0, 2.2))])
    b = frame([light("static", 0, (NAN, 20.0, 2.2))])
    d = diff_lights(a, b)
    assert d.identical and d.unchanged == 1


def test_nan_position_on_both_sides_other_coordinates_compared():
    # Not finite somewhere: compared coordinate by coordinate, NaN equal only to NaN.
    a = frame([light("static", 0, (NAN, 20.0, 2.2)), light("static", 1, (math.inf, 5.0, 1.0))])
    b = frame([light("static", 0, (NAN, 25.0, 2.2)), light("static", 1, (math.inf, 5.0, 1.0))])
    d = diff_lights(a, b)
    c = only(d.changed)
    assert (c.index_a, c.index_b, c.matched_by) == (0, 0, "slot")
    assert c.moved is True and c.moved_m is None and c.field_names == ["position"]
    assert d.unchanged == 1  # the infinite coordinate equals itself


def test_missing_position_falls_back_to_slot_matching():
    a = frame([light("static", 0, None)])
    b = frame([light("static", 0, (10.0, 20.0, 2.2))])
    c = only(diff_lights(a, b).changed)
    assert c.matched_by == "slot" and c.moved is True and c.moved_m is None
    assert (c.field("position").a, c.field("position").b) == (None, (10.0, 20.0, 2.2))


def test_missing_values_equal_only_missing_values():
    p = (10.0, 20.0, 2.2)
    a = frame([light("static", 0, p, None, None, None, type=None, cell_id=None)])
    # None against None: nothing changed.
    assert diff_lights(a, frame([light("static", 0, p, None, None, None, type=None, cell_id=None)])).identical
    # None against a value, zero included: every such field changed.
    b = frame([light("static", 0, p, (0.0, 0.0, 0.0), 0.0, 0.0, type="point", cell_id=0)])
    c = only(diff_lights(a, b).changed)
    assert c.field_names == ["type", "color", "intensity", "falloff", "cell_id"]
    assert [(f.a, f.b) for f in c.fields] == [
        (None, "point"), (None, (0.0, 0.0, 0.0)), (None, 0.0), (None, 0.0), (None, 0),
    ]


def test_missing_d3d_against_a_dumped_one_is_a_change():
    d3d = D3DLight(
        type=1, diffuse=(1.0, 1.0, 1.0, 1.0), specular=None, ambient=None, position=None,
        direction=None, range=15.0, falloff=None, attenuation=(0.0, 1.0, 0.0), theta=None, phi=None,
    )
    a = frame([viewer(0)])
    b = frame([viewer(0).model_copy(update={"d3d": d3d})])
    c = only(diff_lights(a, b).changed)
    assert c.field_names == ["d3d.type", "d3d.diffuse", "d3d.range", "d3d.attenuation"]
    assert all(f.a is None for f in c.fields)


# ----------------------------------------------------------------------------- header


def test_header_field_changes_in_frame_fields():
    a = frame(hall_lights(), ambient=(0.2, 0.2, 0.2))
    b = frame(hall_lights(), ambient=(0.3, 0.2, 0.2), num_static=4)
    d = diff_lights(a, b)
    assert not d.identical
    assert d.added == [] and d.removed == [] and d.changed == [] and d.unchanged == 5
    assert [(f.name, f.a, f.b) for f in d.frame_fields] == [
        ("ambient_color", (0.2, 0.2, 0.2), (0.3, 0.2, 0.2)),
        ("num_static_lights", 3, 4),
    ]
    assert [f.name for f in d.frame_fields] == [n for n in FRAME_FIELDS if n in ("ambient_color", "num_static_lights")]
    assert d.summary.frame_fields == 2


def test_header_print_noise_and_missing_header():
    # float32 0.2 printed and exact: the same; a header not dumped against one that was: a change.
    a = frame(hall_lights(), ambient=(0.2, 0.2, 0.2))
    assert diff_lights(a, frame(hall_lights(), ambient=(0.20000000298, 0.2, 0.2))).identical
    d = diff_lights(a, frame(hall_lights(), ambient=None))
    assert [(f.name, f.a, f.b) for f in d.frame_fields] == [("ambient_color", (0.2, 0.2, 0.2), None)]


# ----------------------------------------------------------------------------- JSON


def _nan_diff() -> LightDiff:
    a = frame([
        light("static", 0, (NAN, 20.0, 2.2)),                       # slot fallback, NaN position
        light("static", 1, (14.0, 20.0, 2.2), intensity=NAN),       # NaN -> number
        light("static", 2, (10.0, 28.0, 2.2), (1.0, 0.5, 0.5)),     # colour -> NaN channel
        light("dynamic", 0, (12.0, 20.0, 4.0), WHITE, 2.25, math.inf),
    ], ambient=(NAN, 0.2, 0.2))
    b = frame([
        light("static", 0, (10.0, 20.0, 2.2)),
        light("static", 1, (14.0, 20.0, 2.2), intensity=100.0),
        light("static", 2, (10.0, 28.0, 2.2), (NAN, 0.5, 0.5), intensity=-math.inf),
        light("dynamic", 0, (12.0, 20.0, 4.0), WHITE, 2.25, 10.0),
        light("dynamic", 1, (12.0, 22.0, 4.0), WHITE, NAN, 10.0),    # added, NaN intensity
    ], ambient=(0.2, 0.2, 0.2))
    return diff_lights(a, b, a_source="a.log", b_source="b.log")


def test_json_round_trip_without_nan_is_equal():
    a = frame(hall_lights())
    b_lights = hall_lights()[1:]
    b_lights[0] = b_lights[0].model_copy(update={"index": 0, "intensity": 50.0})
    d = diff_lights(a, frame(b_lights, num_static=None))
    assert d.removed and d.changed and d.frame_fields  # something to carry
    assert LightDiff.model_validate_json(d.model_dump_json()) == d


def test_json_round_trip_keeps_nan_and_infinity():
    d = _nan_diff()
    # What the diff holds, checked by hand first: NaN and infinities in fields and positions.
    by_slot = {(c.list, c.index_b): c for c in d.changed}
    assert math.isnan(by_slot["static", 0].position_a[0])
    assert math.isnan(by_slot["static", 1].field("intensity").a)
    assert math.isnan(by_slot["static", 2].field("color").b[0])
    assert by_slot["static", 2].field("intensity").b == -math.inf
    assert by_slot["dynamic", 0].field("falloff").a == math.inf
    assert math.isnan(only(d.added).intensity)
    assert math.isnan(d.frame_fields[0].a[0])

    text = d.model_dump_json()
    # Strict JSON: non-finite floats are the strings the contracts use, never bare NaN.
    doc = json.loads(text, parse_constant=lambda c: pytest.fail(f"bare {c} in JSON"))
    assert doc["added"][0]["intensity"] == "NaN"
    fields = {f["name"]: f for f in doc["changed"][1]["fields"]}
    assert fields["intensity"]["a"] == "NaN"
    assert '"Infinity"' in text and '"-Infinity"' in text

    back = LightDiff.model_validate_json(text)
    # NaN != NaN in Python, so a model holding one never compares == to a copy (pydantic
    # compares field values); compare with NaN equal to NaN instead, and types kept.
    assert same_nan_aware(back.model_dump(), d.model_dump())
    b_slot = {(c.list, c.index_b): c for c in back.changed}
    f = b_slot["static", 1].field("intensity")
    assert isinstance(f.a, float) and math.isnan(f.a)  # a float again, not the string "NaN"
    assert b_slot["static", 2].field("intensity").b == -math.inf
    assert b_slot["dynamic", 0].field("falloff").a == math.inf
    assert isinstance(b_slot["static", 0].position_a[0], float)
    assert back.model_dump_json() == text
    assert back.summary == d.summary


def test_json_round_trip_through_cli_dumps():
    # The CLI's other encoder (_dumps) spells non-finite floats the same way; capdiff reads it.
    d = _nan_diff()
    text = _dumps(d.model_dump())
    back = LightDiff.model_validate_json(text)
    assert same_nan_aware(back.model_dump(), d.model_dump())


def test_json_round_trip_keeps_ints_bools_and_tuples_apart():
    # FieldValue is a union: an int must not come back a bool or a float, a bool not an int.
    a = frame([light("dynamic", 0, (1.0, 2.0, 3.0), cell_id=0xA9B40100)])
    b = frame([light("dynamic", 0, (1.0, 2.0, 3.0), cell_id=0xA9B40101)])
    b = b.model_copy(update={"sunlight_valid": True, "num_dynamic_lights": 0})
    d = diff_lights(a, b)
    back = LightDiff.model_validate_json(d.model_dump_json())
    assert back == d
    frame_fields = {f.name: f for f in back.frame_fields}
    assert type(frame_fields["sunlight_valid"].a) is bool and frame_fields["sunlight_valid"].b is True
    assert type(frame_fields["num_dynamic_lights"].a) is int and frame_fields["num_dynamic_lights"].b == 0
    f = only(back.changed).field("cell_id")
    assert type(f.a) is int and (f.a, f.b) == (0xA9B40100, 0xA9B40101)


def test_string_values_that_are_not_non_finite_stay_strings():
    a = frame([light("static", 0, (10.0, 20.0, 2.2), type="point")])
    b = frame([light("static", 0, (10.0, 20.0, 2.2), type="spot")])
    d = diff_lights(a, b)
    back = LightDiff.model_validate_json(d.model_dump_json())
    assert back == d
    f = only(back.changed).field("type")
    assert (f.a, f.b) == ("point", "spot")


# ----------------------------------------------------------------------------- select_frame


def _frames() -> list[Frame]:
    """Frame.index deliberately differs from the position in the list."""
    return [
        frame([viewer(0)], index=10, num_static=None, num_dynamic=None, ambient=None,
              trigger="config_hardware_light"),
        frame(hall_lights(), index=11),
        frame([], index=12, trigger="minimize_envcell_lighting"),  # header, no lights
        frame([viewer(1)], index=13, num_static=None, num_dynamic=None, ambient=None,
              trigger="config_hardware_light"),
        frame([], index=14, num_static=None, num_dynamic=None, trigger="SetStaticLightingVertexColors"),
    ]


def test_select_frame_default_is_last_frame_with_lights_and_header():
    assert select_frame(capture(_frames())).index == 11


def test_select_frame_default_without_any_header_is_last_frame_with_lights():
    frames = [f for f in _frames() if f.num_static_lights is None]
    assert select_frame(capture(frames)).index == 13


def test_select_frame_by_position_negative_from_the_end():
    c = capture(_frames())
    assert select_frame(c, 0).index == 10
    assert select_frame(c, 4).index == 14
    assert select_frame(c, -1).index == 14
    assert select_frame(c, -5).index == 10


@pytest.mark.parametrize("index", [5, -6, 100])
def test_select_frame_index_out_of_range(index):
    with pytest.raises(DiffError) as exc:
        select_frame(capture(_frames(), source="hall-b.log"), index)
    message = str(exc.value)
    assert "hall-b.log" in message and f"no frame {index}" in message
    assert "0..4" in message


def test_select_frame_index_in_capture_without_frames():
    with pytest.raises(DiffError, match=r"empty\.log: no frame 0 \(the capture has no frames\)"):
        select_frame(capture([], source="empty.log"), 0)


def test_select_frame_capture_without_lights():
    frames = [frame([], index=0), frame([], index=1)]
    with pytest.raises(DiffError, match=r"dark\.log: no frame holds a light \(2 frames\)"):
        select_frame(capture(frames, source="dark.log"))
    with pytest.raises(DiffError, match="no frame holds a light"):
        diff_captures(capture(_frames()), capture(frames, source="dark.log"))


def test_diff_error_is_an_aclight_value_error():
    assert issubclass(DiffError, AclightError) and issubclass(DiffError, ValueError)


def test_diff_captures_picks_frames_and_names_sources():
    a = capture(_frames(), source="a.log")
    b_frames = _frames()
    b_frames[1] = b_frames[1].model_copy(update={"lights": hall_lights()[:2]})
    b = capture(b_frames, source="b.log")
    d = diff_captures(a, b)
    assert (d.a_source, d.b_source, d.a_frame, d.b_frame) == ("a.log", "b.log", 11, 11)
    assert [(c.list, c.index_a) for c in d.removed] == [("static", 2), ("dynamic", 0), ("dynamic", 1)]
    # frames chosen explicitly: position 0 of a (one viewer light) against position 3 of b
    d = diff_captures(a, b, 0, 3)
    assert (d.a_frame, d.b_frame) == (10, 13)
    # both viewer lights stand at one place: one light, in slot 0 of a and slot 1 of b
    assert d.added == [] and d.removed == []
    c = only(d.changed)
    assert (c.index_a, c.index_b, c.matched_by, c.slot_changed) == (0, 1, "position", True)


# ----------------------------------------------------------------------------- tolerances


@pytest.mark.parametrize(
    "kwargs",
    [
        {"position_tolerance": -0.01},
        {"float_rel_tolerance": -1e-5},
        {"position_tolerance": math.nan},
        {"float_rel_tolerance": math.nan},
    ],
)
def test_negative_or_nan_tolerance_is_an_error(kwargs):
    a = frame(hall_lights())
    with pytest.raises(DiffError, match="tolerances must be ≥ 0"):
        diff_lights(a, a, **kwargs)
    with pytest.raises(DiffError):
        diff_captures(capture([a]), capture([a]), **kwargs)


def test_zero_tolerances_are_allowed_and_exact():
    a = frame([light("static", 0, (10.0, 20.0, 2.2), intensity=0.588)])
    b = frame([light("static", 0, (10.0, 20.0, 2.2), intensity=0.58800006)])
    c = only(diff_lights(a, b, 0.0, float_rel_tolerance=0.0).changed)
    assert c.field_names == ["intensity"]


def test_wider_position_tolerance_matches_the_5cm_light():
    a = frame([light("static", 0, (10.0, 20.0, 2.2))])
    b = frame([light("static", 0, (10.05, 20.0, 2.2))])
    d = diff_lights(a, b, 0.1)
    assert d.identical and d.unchanged == 1


# ----------------------------------------------------------------------------- real capture

HALL = ROOT / "aclight" / "data" / "holtburg-meeting-hall.log"


@pytest.fixture(scope="module")
def hall() -> Capture:
    return read_capture(HALL)


def test_hall_capture_against_itself_is_identical(hall):
    other = read_capture(str(HALL))  # a second, independent parse
    d = diff_captures(hall, other)
    assert d.identical
    # The log has two DrawEnvCell dumps (frames 2 and 5) of 38 static + 2 dynamic lights;
    # the default is the last of them.
    assert (d.a_frame, d.b_frame) == (5, 5)
    assert d.unchanged == 40
    assert d.summary.lights_a == d.summary.lights_b == 40


def test_hall_capture_with_static_pool_reversed(hall):
    last = select_frame(hall)
    statics = [l for l in last.lights if l.list == "static"]
    dynamics = [l for l in last.lights if l.list == "dynamic"]
    assert len(statics) == 38 and len(dynamics) == 2
    n = len(statics)
    # The same lights, the pool sorted the other way: the light of slot i moves to n-1-i.
    reversed_statics = [
        Light.model_validate({**l.model_dump(), "index": k})
        for k, l in enumerate(reversed(statics))
    ]
    b_frame = Frame.model_validate({**last.model_dump(), "lights": []}).model_copy(
        update={"lights": reversed_statics + dynamics}
    )
    b = Capture(source="reversed.log", encoding="utf-8", lines=hall.lines, frames=[b_frame], diagnostics=[])

    d = diff_captures(hall, b)
    assert d.added == [] and d.removed == [] and d.frame_fields == []
    assert len(d.changed) == n
    assert d.unchanged == 2  # the dynamic lights
    for c in d.changed:
        assert c.list == "static"
        assert c.slot_changed is True
        assert c.index_b == n - 1 - c.index_a
        assert c.matched_by == "position"
        assert c.fields == [] and c.moved is False
    assert [c.index_b for c in d.changed] == list(range(n))
    s = d.summary
    assert (s.slot_changed, s.field_changed, s.moved, s.added, s.removed) == (n, 0, 0, 0, 0)
