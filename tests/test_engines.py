"""The lighting engines: §9's golden values, hand-computed cases per engine, the edges the
reference names, and invariants over every registered engine.

Expected values are computed by hand in the comments (never with the code under test).
Sections (§n) refer to docs/lighting-models.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aclight.engines import (
    ENGINES,
    EngineInputError,
    Environment,
    LightArrays,
    Options,
    RigidTransform,
    VertexArrays,
    get_engine,
    quaternion_matrix,
)
from aclight.engines.acdream import find_viewer_light
from aclight.engines.terms import bounding_sphere, select_for_object
from aclight.errors import AclightError, ChoiceError

ORANGE = (1.0, 0.588, 0.314)
CREAM = (0.980, 0.843, 0.612)
C = (1.0, 0.5, 0.25)
TIGHT = 1e-6  # hand arithmetic in the comments is carried to 7 significant digits
EXACT = 1e-12  # float64 rounding of a few operations

ALL = list(ENGINES)
BAKE_ENGINES = [  # engines whose static lights go through the capped bake (§2)
    ("retail", Options()),
    ("acdream", Options(fix_d2=True)),  # D-2's leaked set holds no torch without a viewer light
    ("acdream-fixd", Options()),
]
NO_AMBIENT = Environment()
GREY = Environment(ambient=[0.2, 0.2, 0.2])


def one_vertex(normal=(0.0, 0.0, 1.0), position=(0.0, 0.0, 0.0)) -> VertexArrays:
    return VertexArrays([position], [normal])


def static(position, color=C, intensity=1.0, falloff=2.0, **kw) -> LightArrays:
    return LightArrays.of([position], color, intensity, falloff, **kw)


def dynamic(position, color=(1.0, 1.0, 1.0), intensity=0.3, falloff=10.0, **kw) -> LightArrays:
    return LightArrays.of([position], color, intensity, falloff, is_dynamic=True, **kw)


def run(name, vertices, lights, env=NO_AMBIENT, options=Options()):
    return get_engine(name)(vertices, lights, env, options)


# ----------------------------------------------------------------------------- §9 golden values


@pytest.mark.parametrize("name,options", BAKE_ENGINES, ids=[n for n, _ in BAKE_ENGINES])
@pytest.mark.parametrize("d", [1.0, 2.0, 3.0, 4.0, 5.0])
def test_golden_orange_torch_keeps_hue_within_range(name, options, d):
    # Orange torch, I = 100, F = 4 (R = 5.2 m), straight in front of the vertex (N·D = d):
    # every channel <= 1 and R >= G >= B (hue kept), and something lit.
    out = run(name, one_vertex((1.0, 0.0, 0.0)), static((d, 0.0, 0.0), ORANGE, 100.0, 4.0), options=options)
    r, g, b = out.color[0]
    assert np.all(out.color <= 1.0)
    assert r >= g >= b > 0.0


@pytest.mark.parametrize("name,options", BAKE_ENGINES, ids=[n for n, _ in BAKE_ENGINES])
@pytest.mark.parametrize("d", [5.2, 5.5, 8.0])
def test_golden_orange_torch_is_zero_from_5_2_m(name, options, d):
    out = run(name, one_vertex((1.0, 0.0, 0.0)), static((d, 0.0, 0.0), ORANGE, 100.0, 4.0), options=options)
    np.testing.assert_array_equal(out.color, 0.0)


@pytest.mark.parametrize(
    "d,expected",
    [
        # w = (0.5d + d)/1.5 = d.  d=1: a = w/d = 1, s = (1 - 1/5.2)·100 = 80.8 -> min(s c, c) = c
        (1.0, ORANGE),
        # d=2: a = 2/8 = 0.25, s = 0.25·(1 - 2/5.2)·100 = 15.4 -> c
        (2.0, ORANGE),
        # d=4: a = 4/64, s = 0.0625·(1 - 4/5.2)·100 = 1.442 -> c
        (4.0, ORANGE),
        # d=5: a = 5/125 = 0.04, s = 0.04·(1 - 5/5.2)·100 = 0.04·0.0384615·100 = 0.1538462
        (5.0, (0.1538462, 0.1538462 * 0.588, 0.1538462 * 0.314)),
    ],
)
def test_golden_orange_torch_values_unquantised(d, expected):
    out = run("retail", one_vertex((1.0, 0.0, 0.0)), static((d, 0.0, 0.0), ORANGE, 100.0, 4.0),
              options=Options(quantize=False))
    np.testing.assert_allclose(out.color[0], expected, atol=TIGHT)


def test_golden_orange_torch_quantised_bytes():
    # c stored as bytes: 255·1 = 255, trunc(255·0.588 = 149.94) = 149, trunc(255·0.314 = 80.07) = 80
    out = run("retail", one_vertex((1.0, 0.0, 0.0)), static((2.0, 0.0, 0.0), ORANGE, 100.0, 4.0))
    np.testing.assert_array_equal(out.bake_bytes[0], [255, 149, 80])
    np.testing.assert_allclose(out.color[0], np.array([255, 149, 80]) / 255, atol=EXACT)


def test_golden_orange_torch_whitens_under_the_wrong_oracle():
    # §7: the hardware form has no per-light cap: 100·1/5 = 20 per unit colour -> white.
    out = run("d3d-naive", one_vertex((1.0, 0.0, 0.0)), static((5.0, 0.0, 0.0), ORANGE, 100.0, 4.0))
    np.testing.assert_array_equal(out.color[0], [1.0, 1.0, 1.0])


EIGHT_TORCHES = LightArrays.of(np.tile([0.0, 0.0, 1.0], (8, 1)), CREAM, 100.0, 4.0)


@pytest.mark.parametrize("name", ALL)
def test_golden_eight_stacked_torches_clamp(name):
    # Each torch alone gives its colour (s = 80.8 at d = 1); eight of them sum to 8c.
    options = Options(fix_d2=True) if name == "acdream" else Options()
    out = run(name, one_vertex(), EIGHT_TORCHES, GREY, options)
    assert np.all(out.color <= 1.0)
    # bake engines cap each torch at its colour (§2); the wrong oracle has no per-light cap:
    # 100·1/1 per unit colour each (§7)
    per_torch = 100.0 if name == "d3d-naive" else 1.0
    np.testing.assert_allclose(out.light_sum[0], 8 * per_torch * np.array(CREAM), atol=1e-9)


def test_golden_eight_torches_light_sum_clamped_only_where_fixed():
    fixd = run("acdream-fixd", one_vertex(), EIGHT_TORCHES, GREY)
    np.testing.assert_array_equal(fixd.light_sum_used[0], [1.0, 1.0, 1.0])
    np.testing.assert_allclose(fixd.lit[0], [1.2, 1.2, 1.2], atol=EXACT)
    bug = run("acdream", one_vertex(), EIGHT_TORCHES, GREY, Options(fix_d2=True))
    np.testing.assert_allclose(bug.lit[0], 0.2 + 8 * np.array(CREAM), atol=1e-9)  # D-1: unclamped
    retail = run("retail", one_vertex(), EIGHT_TORCHES, GREY)
    np.testing.assert_array_equal(retail.bake_bytes[0], [255, 255, 255])


# ----------------------------------------------------------------------------- hand cases: retail

# R1: vertex at the origin, N = +z. Static light at (0, 0, 2), c = (1, 0.5, 0.25), I = 1, F = 2:
#   D = (0, 0, 2), d = 2, R = 2.6, N·D = 2, w = (1 + 2)/1.5 = 2, d² = 4 > 1 -> a = 2/8 = 0.25
#   s = 0.25·(1 - 2/2.6) = 0.25·0.2307692 = 0.0576923 -> term = (0.0576923, 0.0288462, 0.0144231)
#   bytes: trunc(14.7115) = 14, trunc(7.3558) = 7, trunc(3.6779) = 3
# Dynamic light at (0, 0, 3), white, I = 0.3, F = 10: d = 3 < 15, N̂·L̂ = 1 -> 0.3/3 = 0.1
# A = 0.2 -> trunc(51 + 0.5) = 51 -> 0.2
R1_LIGHTS = static((0.0, 0.0, 2.0)).concat(dynamic((0.0, 0.0, 3.0)))


def test_retail_bake_plus_hardware_plus_ambient():
    out = run("retail", one_vertex(), R1_LIGHTS, GREY)
    np.testing.assert_array_equal(out.bake_bytes[0], [14, 7, 3])
    # C = (14/255 + 0.2 + 0.1, 7/255 + 0.3, 3/255 + 0.3)
    np.testing.assert_allclose(out.color[0], [0.3549020, 0.3274510, 0.3117647], atol=TIGHT)


def test_retail_unquantised_bake():
    out = run("retail", one_vertex(), R1_LIGHTS, GREY, Options(quantize=False))
    np.testing.assert_allclose(out.color[0], [0.3576923, 0.3288462, 0.3144231], atol=TIGHT)


def test_retail_diffuse_val_scales_ambient_and_hardware_not_the_bake():
    # m = 0.5: C = 14/255 + 0.5·0.2 + 0.5·0.1 = 0.0549020 + 0.15
    out = run("retail", one_vertex(), R1_LIGHTS, GREY, Options(diffuse_val=0.5))
    np.testing.assert_allclose(out.color[0], [0.2049020, 0.1774510, 0.1617647], atol=TIGHT)


def test_retail_ambient_rounds_to_a_byte():
    # A = 0.25: trunc(255·0.25 + 0.5) = trunc(64.25) = 64 -> 64/255 = 0.2509804
    env = Environment(ambient=[0.25, 0.25, 0.25])
    out = run("retail", one_vertex(), LightArrays.empty(), env)
    np.testing.assert_allclose(out.color[0], [0.2509804] * 3, atol=TIGHT)
    plain = run("retail", one_vertex(), LightArrays.empty(), env, Options(ambient_byte=False))
    np.testing.assert_allclose(plain.color[0], [0.25] * 3, atol=EXACT)


def test_retail_bake_uses_the_raw_normal():
    # N = (0, 0, 2): N·D = 4, w = (1 + 4)/1.5 = 3.333333, a = 3.333333/8 = 0.4166667
    # s = 0.4166667·0.2307692 = 0.0961538 -> (0.0961538, 0.0480769, 0.0240385)
    out = run("retail", one_vertex((0.0, 0.0, 2.0)), static((0.0, 0.0, 2.0)), options=Options(quantize=False))
    np.testing.assert_allclose(out.color[0], [0.0961538, 0.0480769, 0.0240385], atol=TIGHT)


def test_retail_hardware_renormalises_the_normal():
    # N = (0, 0, 2) -> N̂ = +z: 0.3·1/3 = 0.1, not 0.2
    out = run("retail", one_vertex((0.0, 0.0, 2.0)), dynamic((0.0, 0.0, 3.0)))
    np.testing.assert_allclose(out.color[0], [0.1, 0.1, 0.1], atol=EXACT)


def test_retail_wrap_term_lights_a_grazing_light():
    # Light at (2, 0, 0), N = +z: N·D = 0, w = (0.5·2)/1.5 = 0.6666667 > 0
    # a = 0.6666667/8 = 0.0833333, s = 0.0833333·0.2307692 = 0.0192308
    out = run("retail", one_vertex(), static((2.0, 0.0, 0.0)), options=Options(quantize=False))
    np.testing.assert_allclose(out.color[0], [0.0192308, 0.0096154, 0.0048077], atol=TIGHT)


def test_retail_light_behind_adds_nothing():
    # Light at (0, 0, -2): N·D = -2, w = (1 - 2)/1.5 < 0
    out = run("retail", one_vertex(), static((0.0, 0.0, -2.0)), options=Options(quantize=False))
    np.testing.assert_array_equal(out.color[0], 0.0)


def test_retail_directional_static_light():
    # Heading +z, c = 0.5 grey, I = 0.5, N = +z: c·I·(N·dir) = 0.25; no range (1 km away).
    light = static((0.0, 0.0, 1000.0), (0.5, 0.5, 0.5), 0.5, 1.0, type=1, heading=(0.0, 0.0, 1.0))
    out = run("retail", one_vertex(), light, options=Options(quantize=False))
    np.testing.assert_allclose(out.color[0], [0.25] * 3, atol=EXACT)
    away = run("retail", one_vertex((0.0, 0.0, -1.0)), light, options=Options(quantize=False))
    np.testing.assert_array_equal(away.color[0], 0.0)


def test_retail_spot_light_adds_nothing_to_the_bake():
    out = run("retail", one_vertex(), static((0.0, 0.0, 1.0), type=2), options=Options(quantize=False))
    np.testing.assert_array_equal(out.color[0], 0.0)


def test_retail_directional_heading_turns_into_the_cell_frame():
    # The cell is turned 90° about x (local +y -> landblock +z). A vertex with landblock
    # normal +z and a light heading +z: N·dir = 1 in either frame -> 0.25.
    q = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)
    cell = VertexArrays.from_local([[0.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]], RigidTransform.from_quaternion(q, (5, 5, 5)))
    np.testing.assert_allclose(cell.normals[0], [0.0, 0.0, 1.0], atol=EXACT)
    light = static((0.0, 0.0, 1000.0), (0.5, 0.5, 0.5), 0.5, 1.0, type=1, heading=(0.0, 0.0, 1.0))
    out = run("retail", cell, light, options=Options(quantize=False))
    np.testing.assert_allclose(out.color[0], [0.25] * 3, atol=EXACT)


def test_retail_has_no_sun_indoors():
    env = Environment(ambient=[0.0] * 3, sunlight_color=[1.0, 1.0, 1.0], sunlight=[0.0, 0.0, 1.0], sunlight_valid=True)
    out = run("retail", one_vertex(), LightArrays.empty(), env)
    np.testing.assert_array_equal(out.color[0], 0.0)


def test_retail_hardware_takes_the_first_eight_dynamic_lights_in_capture_order():
    # Eight dynamic lights far out of range, then a ninth at d = 3 (0.1 each channel): no slot.
    far = LightArrays.of(np.tile([100.0, 0.0, 0.0], (8, 1)), (1, 1, 1), 0.3, 10.0, is_dynamic=True)
    lights = far.concat(dynamic((0.0, 0.0, 3.0)))
    out = run("retail", one_vertex(), lights)
    np.testing.assert_array_equal(out.color[0], 0.0)
    np.testing.assert_array_equal(out.light_set, np.arange(8))
    naive = run("d3d-naive", one_vertex(), lights)  # §7: every light, no slot limit
    np.testing.assert_allclose(naive.color[0], [0.1] * 3, atol=EXACT)


def test_retail_bake_sums_the_whole_static_pool():
    # Three torches each giving their colour (d = 1, s >= 1): sum 3·(1, 0.5, 0.25) -> clamp
    lights = LightArrays.of([[0, 0, 1], [0.6, 0, 0.8], [0, 0.6, 0.8]], C, 100.0, 4.0)
    out = run("retail", one_vertex(), lights, options=Options(quantize=False))
    np.testing.assert_allclose(out.light_sum[0], [3.0, 1.5, 0.75], atol=1e-9)
    np.testing.assert_allclose(out.color[0], [1.0, 1.0, 0.75], atol=1e-9)


# ----------------------------------------------------------------------------- hand cases: acdream


def test_acdream_fixd_static_and_dynamic_terms_use_the_unit_normal():
    # R1 with N = (0, 0, 2): N̂ = +z, so the bake term is R1's 0.0576923·c (not 0.0961538·c).
    # lit = 0.2 + (0.0576923, 0.0288462, 0.0144231) + 0.1 -- A is not rounded, nothing quantised.
    out = run("acdream-fixd", one_vertex((0.0, 0.0, 2.0)), R1_LIGHTS, GREY)
    np.testing.assert_allclose(out.lit[0], [0.3576923, 0.3288462, 0.3144231], atol=TIGHT)
    np.testing.assert_allclose(out.color[0], out.lit[0], atol=EXACT)


def test_acdream_ignores_diffuse_val_and_quantize():
    a = run("acdream-fixd", one_vertex(), R1_LIGHTS, GREY)
    b = run("acdream-fixd", one_vertex(), R1_LIGHTS, GREY, Options(diffuse_val=0.5, quantize=False))
    np.testing.assert_array_equal(a.lit, b.lit)


def test_acdream_ambient_byte_option():
    env = Environment(ambient=[0.25] * 3)
    plain = run("acdream-fixd", one_vertex(), LightArrays.empty(), env)
    np.testing.assert_allclose(plain.lit[0], [0.25] * 3, atol=EXACT)
    rounded = run("acdream-fixd", one_vertex(), LightArrays.empty(), env, Options(ambient_byte=True))
    np.testing.assert_allclose(rounded.lit[0], [0.2509804] * 3, atol=TIGHT)


# Two torches at d = 1 in front of the vertex (N = +z), orange, I = 100, F = 4:
#   (0, 0, 1): w = 1, a = 1, s = (1 - 1/5.2)·100 = 80.8 -> c
#   (0.6, 0, 0.8): d = 1, N·D = 0.8, w = 1.3/1.5 = 0.8667, s = 0.8667·0.8077·100 = 70 -> c
# Σp = 2c = (2, 1.176, 0.628).
TWO_TORCHES = LightArrays.of([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8]], ORANGE, 100.0, 4.0)


def test_acdream_d1_light_sum_is_not_clamped():
    out = run("acdream", one_vertex(), TWO_TORCHES, GREY, Options(fix_d2=True))
    np.testing.assert_allclose(out.lit[0], [2.2, 1.376, 0.828], atol=1e-9)  # 0.2 + 2c
    np.testing.assert_allclose(out.color[0], [1.0, 1.0, 0.828], atol=1e-9)
    assert out.light_sum_cap is None


def test_acdream_fixd_clamps_the_light_sum():
    out = run("acdream-fixd", one_vertex(), TWO_TORCHES, GREY)
    np.testing.assert_allclose(out.lit[0], [1.2, 1.2, 0.828], atol=1e-9)  # 0.2 + min(2c, 1)
    np.testing.assert_allclose(out.color[0], [1.0, 1.0, 0.828], atol=1e-9)


def test_acdream_fixd_with_d1_switched_off_is_acdream_with_d2_fixed():
    a = run("acdream-fixd", one_vertex(), TWO_TORCHES, GREY, Options(fix_d1=False))
    b = run("acdream", one_vertex(), TWO_TORCHES, GREY, Options(fix_d2=True))
    np.testing.assert_array_equal(a.lit, b.lit)


# D-2: the viewer light (dynamic, white, 2.25, F = 10) is at (100, 0, 0); a torch at (0, 0, 2)
# (R1's light). The pool is [viewer, torch]. The torch's term at the vertex (N = +z, d = 2,
# w = (1 + 2)/1.5 = 2, a = 2/8, s = 0.25·(1 − 2/2.6)·I(1) = 0.0576923): lit = 0.2 + 0.0576923·c.
# The viewer light is 100 m from the vertex (> 15 m): it adds 0 wherever it is summed.
VIEWER = LightArrays.of([[100.0, 0.0, 0.0]], (1.0, 1.0, 1.0), 2.25, 10.0, is_dynamic=True)
D2_LIGHTS = static((0.0, 0.0, 2.0)).concat(VIEWER)
R1_LIT = [0.2576923, 0.2288462, 0.2144231]


def test_acdream_d2_is_a_family_of_light_sets():
    out = run("acdream", one_vertex(), D2_LIGHTS, GREY)
    family = out.family
    # the cell (one vertex: centre 0, radius 0) and the torch's object (centre (0,0,2),
    # radius 0.4) select the torch; empty, viewer-x8 and the player (at (100,0,-1.1)) do not
    assert family.members == ("empty", "viewer-x8", "player", "cell", "object:S0")
    lit = {m: family.lit[i, 0] for i, m in enumerate(family.members)}
    for m in ("empty", "viewer-x8", "player"):
        np.testing.assert_allclose(lit[m], [0.2] * 3, atol=EXACT)
    for m in ("cell", "object:S0"):
        np.testing.assert_allclose(lit[m], R1_LIT, atol=TIGHT)
    # viewer-x8 holds the viewer light (row 1) eight times
    assert family.counts[1, 1] == 8 and family.counts[1, 0] == 0
    # the arrays of the result show the first member
    np.testing.assert_allclose(out.lit[0], [0.2] * 3, atol=EXACT)
    assert out.light_set_name == "empty"


def test_acdream_fixd_binds_the_whole_pool():
    out = run("acdream-fixd", one_vertex(), D2_LIGHTS, GREY)
    np.testing.assert_allclose(out.lit[0], R1_LIT, atol=TIGHT)
    np.testing.assert_array_equal(out.light_set, [1, 0])  # pool order: viewer first
    assert out.family is None and out.light_set_name == "own:pool"


def test_acdream_d2_fix_alone_and_d2_bug_alone():
    fixed = run("acdream", one_vertex(), D2_LIGHTS, GREY, Options(fix_d2=True))
    np.testing.assert_allclose(fixed.lit[0], R1_LIT, atol=TIGHT)
    assert fixed.family is None
    leaked = run("acdream-fixd", one_vertex(), D2_LIGHTS, GREY, Options(fix_d2=False))
    assert leaked.family is not None and "empty" in leaked.family.members


def test_acdream_leak_point_adds_a_member_and_leak_pins_one():
    # From (0, 0, 1), radius 0: the torch is 1 m away (< 2.6), the viewer light 100 m (> 15).
    out = run("acdream", one_vertex(), D2_LIGHTS, GREY, Options(leak_point=(0.0, 0.0, 1.0)))
    assert out.family.members[-1] == "point"
    np.testing.assert_allclose(out.family.lit[-1, 0], R1_LIT, atol=TIGHT)
    pinned = run("acdream", one_vertex(), D2_LIGHTS, GREY, Options(leak_point=(0.0, 0.0, 1.0), leak="point"))
    assert pinned.family is None and pinned.light_set_name == "point"
    np.testing.assert_allclose(pinned.lit[0], R1_LIT, atol=TIGHT)
    assert "caller" in pinned.leak_source


def test_acdream_without_a_viewer_light_viewer_members_are_left_out():
    out = run("acdream", one_vertex(), static((0.0, 0.0, 2.0)), GREY)
    assert out.family.members == ("empty", "cell", "object:S0")
    assert any("viewer" in n for n in out.family.notes)


def test_viewer_light_is_the_white_2_25_dynamic_light_not_the_portal():
    portal = LightArrays.of([[5.0, 0.0, 0.0]], (0.784, 0.0, 0.784), 100.0, 6.0, is_dynamic=True)
    lights = static((0.0, 0.0, 2.0)).concat(portal).concat(VIEWER)
    assert find_viewer_light(lights, "white-2.25") == 2
    assert find_viewer_light(lights, "first-dynamic") == 1
    out = run("acdream", one_vertex(), lights, GREY, Options(viewer_light="first-dynamic", leak="viewer-x8"))
    np.testing.assert_array_equal(out.light_set, [1])  # the portal stands for the viewer light


def test_acdream_d4_adds_the_sun_when_valid():
    # sunlight (0, 0, 0.5): strength 0.5; colour (1, 0.8, 0.6); N = +z -> (0.5, 0.4, 0.3); A = 0.2
    env = Environment(ambient=[0.2] * 3, sunlight_color=[1.0, 0.8, 0.6], sunlight=[0.0, 0.0, 0.5], sunlight_valid=True)
    out = run("acdream", one_vertex(), LightArrays.empty(), env, Options(leak="empty"))
    np.testing.assert_allclose(out.lit[0], [0.7, 0.6, 0.5], atol=EXACT)
    invalid = Environment(ambient=[0.2] * 3, sunlight_color=[1.0, 0.8, 0.6], sunlight=[0.0, 0.0, 0.5])
    np.testing.assert_allclose(run("acdream", one_vertex(), LightArrays.empty(), invalid, Options(leak="empty")).lit[0], [0.2] * 3)
    # Fix D (ENVCELL mode) takes no sun, valid or not; --no-fix-d4 puts it back
    np.testing.assert_allclose(run("acdream-fixd", one_vertex(), LightArrays.empty(), env).lit[0], [0.2] * 3)
    np.testing.assert_allclose(
        run("acdream-fixd", one_vertex(), LightArrays.empty(), env, Options(fix_d4=False)).lit[0], [0.7, 0.6, 0.5],
        atol=EXACT)


# ----------------------------------------------------------------------------- hand cases: d3d-naive


def test_d3d_naive_every_light_through_the_hardware_form():
    # Static (0,0,2), c = (1, 0.5, 0.25), I = 1, F = 2 (Range 3): c·1·1/2 = (0.5, 0.25, 0.125)
    # dynamic (0,0,3), white, I = 0.3: 0.1; A = 0.2 -> (0.8, 0.55, 0.425)
    out = run("d3d-naive", one_vertex(), R1_LIGHTS, GREY)
    np.testing.assert_allclose(out.color[0], [0.8, 0.55, 0.425], atol=EXACT)


def test_d3d_naive_has_no_m():
    out = run("d3d-naive", one_vertex(), R1_LIGHTS, GREY, Options(diffuse_val=0.5))
    np.testing.assert_allclose(out.color[0], [0.8, 0.55, 0.425], atol=EXACT)


# ----------------------------------------------------------------------------- selection


def test_selection_keeps_the_eight_nearest_candidates():
    # Ten static lights at 0.1..1.0 m, reach 1.3·4 = 5.2: all candidates; the nearest 8 kept.
    pos = np.column_stack([np.linspace(1.0, 0.1, 10), np.zeros(10), np.zeros(10)])
    lights = LightArrays.of(pos, C, 1.0, 4.0)
    np.testing.assert_array_equal(select_for_object(lights, np.zeros(3), 0.0), np.arange(9, 1, -1))


def test_selection_ties_keep_pool_order():
    # §5: ties in pool order (the order given): a later light replaces the 8th only when
    # strictly nearer. Ten lights at the same distance: the first 8 given are kept.
    pos = np.tile([1.0, 0.0, 0.0], (10, 1))
    lights = LightArrays.of(pos, C, 1.0, 4.0, is_dynamic=[True, False] * 5)
    np.testing.assert_array_equal(select_for_object(lights, np.zeros(3), 0.0), np.arange(8))


def test_selection_candidate_gate_is_strict_and_uses_each_lists_reach():
    # Static F = 2: reach 2.6; dynamic F = 2: reach 3.0. Centre 0, radius 0.4.
    lights = LightArrays.of([[3.0, 0, 0], [2.9, 0, 0], [3.4, 0, 0], [3.5, 0, 0]], C, 1.0, 2.0,
                            is_dynamic=[False, False, True, True])
    # static at 3.0 = 2.6 + 0.4: not < -> out; 2.9 < 3.0 -> in; dynamic 3.4 = 3.4 -> out; 3.5 out
    np.testing.assert_array_equal(select_for_object(lights, np.zeros(3), 0.4), [1])


def test_bounding_sphere_is_the_aabb_centre_and_half_diagonal():
    centre, radius = bounding_sphere(np.array([[0.0, 0, 0], [2, 0, 0], [0, 4, 4], [1, 1, 1]]))
    np.testing.assert_allclose(centre, [1.0, 2.0, 2.0])
    assert radius == pytest.approx(math.sqrt(4 + 16 + 16) / 2)  # = 3


# ----------------------------------------------------------------------------- edges


@pytest.mark.parametrize("name", ["retail", "acdream-fixd"])
def test_edge_bake_light_on_the_vertex_adds_nothing(name):
    # d = 0 -> w = 0 -> strict back-face gate: no term, no NaN
    out = run(name, one_vertex(), static((0.0, 0.0, 0.0)), options=Options(quantize=False))
    np.testing.assert_array_equal(out.color[0], 0.0)


@pytest.mark.parametrize("name", ALL)
def test_edge_hardware_light_on_the_vertex_adds_nothing_and_is_counted(name):
    options = Options(fix_d2=True) if name == "acdream" else Options()
    out = run(name, one_vertex(), dynamic((0.0, 0.0, 0.0)), options=options)
    np.testing.assert_array_equal(out.color[0], 0.0)
    assert out.diagnostics.hardware_d_zero.tolist() == [1]


def test_edge_d3d_naive_static_light_on_the_vertex_is_counted():
    out = run("d3d-naive", one_vertex(), static((0.0, 0.0, 0.0)))
    assert out.diagnostics.counts["hardware_d_zero"] == 1
    np.testing.assert_array_equal(out.color[0], 0.0)


def test_edge_bake_range_is_strict():
    # F = 2 -> R = 1.3·2 = 2.6 exactly (doubling is exact): a light at d = 2.6 adds nothing,
    # at d = 2.59 a little: w = 2.59, a = 2.59/2.59³, s = (1/2.59²)(1 - 2.59/2.6) = 5.736e-4
    at = run("retail", one_vertex(), static((0.0, 0.0, 2.6)), options=Options(quantize=False))
    np.testing.assert_array_equal(at.color[0], 0.0)
    inside = run("retail", one_vertex(), static((0.0, 0.0, 2.59)), options=Options(quantize=False))
    np.testing.assert_allclose(inside.color[0, 0], 5.736e-4, rtol=1e-3)


def test_edge_hardware_range_is_strict():
    # F = 2 -> Range 3.0: d = 3 adds nothing; d = 2.5 adds 0.3/2.5 = 0.12
    at = run("retail", one_vertex(), dynamic((0.0, 0.0, 3.0), falloff=2.0))
    np.testing.assert_array_equal(at.color[0], 0.0)
    inside = run("retail", one_vertex(), dynamic((0.0, 0.0, 2.5), falloff=2.0))
    np.testing.assert_allclose(inside.color[0], [0.12] * 3, atol=EXACT)


@pytest.mark.parametrize(
    "d,expected_s",
    [
        # d = 0.5: w = (0.25 + 0.5)/1.5 = 0.5, flat branch a = w/d = 1; s = 1 - 0.5/2.6 = 0.8076923
        # (the 1/d² branch would give a = 4 and s >= 1)
        (0.5, 0.8076923),
        # d² = 1: w = 1.5/1.5 = 1, a = w/d = 1 (both branches agree); s = 1 - 1/2.6 = 0.6153846
        (1.0, 0.6153846),
        # d = 1.5: w = 2.25/1.5 = 1.5, a = 1.5/3.375 = 0.4444444, s = 0.4444444·0.4230769 = 0.1880342
        (1.5, 0.1880342),
    ],
)
def test_edge_distance_term_branches(d, expected_s):
    out = run("retail", one_vertex(), static((0.0, 0.0, d)), options=Options(quantize=False))
    np.testing.assert_allclose(out.color[0], expected_s * np.array(C), atol=TIGHT)


def test_edge_w_exactly_zero_adds_nothing():
    # D = (3, 0, 4), d = 5; raw N = (0, 0, -0.625): N·D = -2.5 = -0.5·d -> w = 0 exactly.
    # F = 5 (R = 6.5 > 5). Strict gate w > 0: nothing.
    light = static((3.0, 0.0, 4.0), falloff=5.0)
    out = run("retail", one_vertex((0.0, 0.0, -0.625)), light, options=Options(quantize=False))
    np.testing.assert_array_equal(out.color[0], 0.0)
    # N = (0, 0, -0.624): N·D = -2.496, w = 0.004/1.5 = 0.0026667, a = w/125 = 2.13333e-5,
    # s = 2.13333e-5·(1 - 5/6.5) = 4.9231e-6
    just = run("retail", one_vertex((0.0, 0.0, -0.624)), light, options=Options(quantize=False))
    np.testing.assert_allclose(just.color[0, 0], 4.9231e-6, rtol=1e-4)


def test_edge_zero_normal_glows_under_retail():
    # N = 0: w = (0.5·2 + 0)/1.5 = d/3 = 0.6666667 > 0: a = 0.6666667/8, s = 0.0192308
    lights = static((0.0, 0.0, 2.0)).concat(dynamic((0.0, 0.0, 3.0)))
    out = run("retail", one_vertex((0.0, 0.0, 0.0)), lights, options=Options(quantize=False))
    # the hardware light adds 0 at a zero normal (§3 model choice)
    np.testing.assert_allclose(out.color[0], [0.0192308, 0.0096154, 0.0048077], atol=TIGHT)
    assert out.diagnostics.zero_normal.tolist() == [True]
    assert not out.diagnostics.undefined.any()


@pytest.mark.parametrize("name", ["acdream", "acdream-fixd"])
def test_edge_zero_normal_is_nan_under_acdream(name):
    vertices = VertexArrays([[0.0, 0, 0], [1.0, 0, 0]], [[0.0, 0, 0], [0.0, 0, 1]])
    out = run(name, vertices, static((0.0, 0.0, 2.0)), GREY, Options(fix_d2=True))
    assert np.isnan(out.lit[0]).all() and np.isnan(out.color[0]).all()
    assert np.isfinite(out.color[1]).all()
    assert out.diagnostics.zero_normal.tolist() == [True, False]
    assert out.diagnostics.undefined.tolist() == [True, False]


@pytest.mark.parametrize("name", ALL)
def test_edge_nonfinite_vertex_is_nan_and_flagged(name):
    vertices = VertexArrays([[np.nan, 0, 0], [0.0, 0, 0]], [[0.0, 0, 1], [0.0, 0, 1]])
    out = run(name, vertices, static((0.0, 0.0, 2.0)), GREY, Options(fix_d2=True))
    assert np.isnan(out.color[0]).all()
    assert np.isfinite(out.color[1]).all()
    assert out.diagnostics.nonfinite_input.tolist() == [True, False]


@pytest.mark.parametrize("field,value", [("intensity", np.nan), ("falloff", np.inf), ("color", (np.nan, 0, 0))])
def test_edge_nonfinite_light_is_refused_by_name(field, value):
    kwargs = dict(position=[[0.0, 0, 2]], color=C, intensity=1.0, falloff=2.0)
    kwargs[field] = value
    with pytest.raises(EngineInputError, match=rf"LightArrays\.{field}\[0\] is not finite"):
        LightArrays.of(**kwargs)


def test_edge_directional_light_needs_a_finite_heading_others_do_not():
    LightArrays.of([[0.0, 0, 2]], C, 1.0, 2.0, heading=(np.nan, np.nan, np.nan))  # point: fine
    with pytest.raises(EngineInputError, match=r"heading\[0\]"):
        LightArrays.of([[0.0, 0, 2]], C, 1.0, 2.0, type=1, heading=(np.nan, 0, 0))


# ----------------------------------------------------------------------------- front door


def test_vertex_arrays_name_the_bad_shape():
    with pytest.raises(EngineInputError, match=r"VertexArrays\.normals must have shape \(2, 3\); got \(1, 3\)"):
        VertexArrays([[0, 0, 0], [1, 1, 1]], [[0, 0, 1]])
    with pytest.raises(EngineInputError, match=r"positions must hold real numbers"):
        VertexArrays([["a", "b", "c"]], [[0, 0, 1]])


def test_light_arrays_name_a_bad_type_code():
    with pytest.raises(EngineInputError, match=r"type\[0\] = 7 is not a light type"):
        LightArrays.of([[0.0, 0, 2]], C, 1.0, 2.0, type=7)


def test_rigid_transform_refuses_a_non_rotation():
    with pytest.raises(EngineInputError, match="not a rotation"):
        RigidTransform(np.diag([1.0, 1.0, -1.0]), np.zeros(3))
    with pytest.raises(EngineInputError, match="has no rotation"):
        RigidTransform.from_quaternion((0, 0, 0, 0), (0, 0, 0))


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"diffuse_val": math.nan}, "diffuse_val"),
        ({"quantize": None}, "quantize"),
        ({"fix_d1": "yes"}, "fix_d1"),
        ({"leak_point": (0.0, 1.0)}, "leak_point"),
        ({"viewer_light": "brightest"}, "viewer_light"),
    ],
)
def test_options_name_the_bad_value(kwargs, match):
    with pytest.raises(EngineInputError, match=match):
        Options(**kwargs)


def test_quaternion_matrix_turns_y_into_z_about_x():
    rot = quaternion_matrix(math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)
    np.testing.assert_allclose(rot @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], atol=EXACT)


# ----------------------------------------------------------------------------- registry


def test_registry_names_match_engines():
    assert ALL == ["retail", "acdream", "acdream-fixd", "d3d-naive"]
    for name, engine in ENGINES.items():
        assert engine.name == name
        assert run(name, one_vertex(), LightArrays.empty()).engine == name


def test_unknown_engine_names_the_valid_ones_and_the_nearest():
    with pytest.raises(ChoiceError) as info:
        get_engine("acdream-fixed")
    message = str(info.value)
    assert "did you mean 'acdream-fixd'" in message
    for name in ALL:
        assert name in message
    assert isinstance(info.value, AclightError)


def test_only_fragment_clamp_engines_give_lit():
    for name in ALL:
        out = run(name, one_vertex(), R1_LIGHTS, GREY)
        assert (out.lit is not None) == out.fragment_clamp == name.startswith("acdream")


@pytest.mark.parametrize("name", ALL)
def test_results_are_read_only(name):
    out = run(name, one_vertex(), R1_LIGHTS, GREY)
    with pytest.raises(ValueError):
        out.color[0, 0] = 0.5


@pytest.mark.parametrize("name", ALL)
def test_decomposition_adds_up(name):
    lights = TWO_TORCHES.concat(R1_LIGHTS).concat(VIEWER)
    env = Environment(ambient=[0.2] * 3, sunlight_color=[1, 1, 1], sunlight=[0, 0.3, 0.3], sunlight_valid=True)
    vertices = VertexArrays([[0.0, 0, 0], [0.5, 0.2, 0.0]], [[0.0, 0, 1], [0.3, 0, 1]])
    out = run(name, vertices, lights, env)
    outside = ~out.in_light_sum
    rebuilt = out.light_sum_used + out.ambient_term + out.sun_term + out.contributions[:, outside].sum(axis=1)
    np.testing.assert_allclose(out.total, rebuilt, atol=1e-12)
    np.testing.assert_allclose(out.light_sum, out.contributions[:, out.in_light_sum].sum(axis=1), atol=1e-12)


# ----------------------------------------------------------------------------- invariants


unit = st.floats(0.0, 1.0)
coord = st.floats(-3.0, 3.0)


@st.composite
def scenes(draw, max_lights=7, types=(0, 0, 0, 1, 2)):
    v = draw(st.integers(1, 5))
    pos = np.array(draw(st.lists(st.tuples(coord, coord, coord), min_size=v, max_size=v)))
    nrm = np.array(draw(st.lists(st.tuples(coord, coord, coord), min_size=v, max_size=v)))
    nrm[np.linalg.norm(nrm, axis=1) < 0.1] = (0.0, 0.0, 1.0)
    n = draw(st.integers(0, max_lights))
    rows = draw(st.lists(
        st.tuples(st.tuples(coord, coord, coord), st.tuples(unit, unit, unit), st.floats(0.0, 100.0),
                  st.floats(0.5, 6.0), st.sampled_from(types), st.booleans()),
        min_size=n, max_size=n,
    ))
    if rows:
        p, c, i, f, t, dyn = (list(x) for x in zip(*rows))
        lights = LightArrays.of(np.array(p), np.array(c), i, f, type=t, is_dynamic=dyn,
                                heading=(0.0, 0.6, 0.8))
    else:
        lights = LightArrays.empty()
    if draw(st.booleans()) and n < max_lights:  # the viewer light, so D-2 has a set to leak
        lights = lights.concat(LightArrays.of([draw(st.tuples(coord, coord, coord))], (1, 1, 1), 2.25, 10.0,
                                              is_dynamic=True))
    sun = draw(st.booleans())
    env = Environment(ambient=[draw(unit)] * 3, sunlight_color=[draw(unit)] * 3,
                      sunlight=np.array(draw(st.tuples(coord, coord, coord))) / 3.0, sunlight_valid=sun)
    return VertexArrays(pos, nrm), lights, env


SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.parametrize("name", ALL)
@SETTINGS
@given(scene=scenes())
def test_invariant_on_screen_colour_in_unit_range(name, scene):
    vertices, lights, env = scene
    out = run(name, vertices, lights, env)
    assert np.isfinite(out.color).all()
    assert (out.color >= 0.0).all() and (out.color <= 1.0).all()


@pytest.mark.parametrize("name", ALL)
@SETTINGS
@given(scene=scenes(), which=st.integers(0, 100), extra=st.floats(0.0, 50.0))
def test_invariant_monotone_in_intensity(name, scene, which, extra):
    vertices, lights, env = scene
    if len(lights) == 0:
        return
    row = which % len(lights)
    brighter = np.array(lights.intensity)
    brighter[row] += extra
    more = LightArrays(lights.position, lights.color, brighter, lights.falloff, lights.type, lights.heading,
                       lights.is_dynamic, lights.index)
    # "white-2.25" recognises the viewer light by its intensity, so brightening it would
    # change which set leaks (see the regression test below); pin the leak source instead.
    options = Options(viewer_light="first-dynamic")
    a, b = run(name, vertices, lights, env, options), run(name, vertices, more, env, options)
    assert (b.color >= a.color - 1e-12).all()
    if a.family is not None:  # every member of D-2's family, not only the one shown
        assert a.family.members == b.family.members
        assert (np.nan_to_num(b.family.lit) >= np.nan_to_num(a.family.lit) - 1e-12).all()


def test_brightening_the_viewer_light_hides_it_from_the_white_2_25_rule():
    # Found by the monotonicity invariant: at I = 3.25 the viewer light is no longer
    # recognised, so the family loses the members built on it (viewer-x8, player) and the
    # light becomes an ordinary dynamic light of the pool. The rule's documented behaviour.
    vertices = one_vertex(position=(0.0, 0.0, -1.0))
    viewer = LightArrays.of([[0.0, 0.0, 0.0]], (1, 1, 1), 2.25, 10.0, is_dynamic=True)
    brighter = LightArrays.of([[0.0, 0.0, 0.0]], (1, 1, 1), 3.25, 10.0, is_dynamic=True)
    # d = 1, N̂·L̂ = 1: 8 × 2.25/1 -> saturated
    np.testing.assert_array_equal(run("acdream", vertices, viewer, options=Options(leak="viewer-x8")).color[0], 1.0)
    hidden = run("acdream", vertices, brighter)
    assert "viewer-x8" not in hidden.family.members and "object:D0" in hidden.family.members
    assert any("viewer" in n for n in hidden.family.notes)


@pytest.mark.parametrize("name", ALL)
@SETTINGS
@given(scene=scenes(max_lights=6), dyn=st.booleans(), f=st.floats(0.5, 6.0), c=st.tuples(unit, unit, unit))
def test_invariant_a_light_beyond_its_range_changes_nothing(name, scene, dyn, f, c):
    vertices, lights, env = scene
    # 50 m out: beyond 1.5·F <= 9 m (and 1.3·F) of every vertex (all within 3·√3 m of 0)
    far = LightArrays.of([[50.0, 0.0, 0.0]], c, 100.0, f, is_dynamic=dyn, index=[99])
    a, b = run(name, vertices, lights, env), run(name, vertices, lights.concat(far), env)
    np.testing.assert_array_equal(a.color, b.color)


rotations = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
    lambda q: sum(x * x for x in q) > 0.01)


@pytest.mark.parametrize("name", ALL)
@SETTINGS
@given(scene=scenes(), point_scene=scenes(types=(0, 2)), q=rotations, t=st.tuples(coord, coord, coord), q0=rotations)
def test_invariant_rigid_motion_of_cell_and_lights(name, scene, point_scene, q, t, q0):
    # §6's bounding sphere comes from an axis-aligned box, which turns with no rotation:
    # with <= 8 lights a light it leaves out cannot reach any vertex -- unless it has no
    # range (a directional light; see the regression test below). So the engine that
    # selects for the cell's sphere is held to this only with point and spot lights.
    vertices, lights, env = point_scene if name == "acdream-fixd" else scene
    # the cell has its own placement, then the whole scene moves by (rot, t)
    start = RigidTransform.from_quaternion(q0, (1.0, 2.0, 3.0))
    cell = VertexArrays.from_local(vertices.positions, vertices.normals, start)
    rot = quaternion_matrix(*q)
    moved = VertexArrays(cell.positions @ rot.T + t, cell.normals @ rot.T,
                         RigidTransform(rot @ start.rotation, rot @ start.origin + t))
    options = Options(quantize=False)  # a byte may flip at a truncation boundary by rounding
    a = run(name, cell, lights, env, options)
    b = run(name, moved, lights.moved(rot, t), env.moved(rot), options)
    np.testing.assert_allclose(a.color, b.color, atol=1e-9)


def test_directional_lights_are_not_in_acdreams_pool():
    # §5: the pool holds the viewer light, other dynamic lights and static lights;
    # directional lights are not in it, so neither acdream engine sums one (retail's bake
    # does: c·I·(N·dir)⁺).
    verts = VertexArrays([[0.0, 0, 0], [1.0, 0, 0], [0.0, 1, 0]], [[0.0, 0, 1]] * 3)
    light = LightArrays.of([[-2.0, -2.0, 0.0]], (1, 1, 1), 1.0, 2.0, type=1, heading=(0.0, 0.0, 1.0))
    np.testing.assert_array_equal(run("acdream-fixd", verts, light).color, 0.0)
    np.testing.assert_array_equal(run("acdream", verts, light).family.lit, 0.0)
    np.testing.assert_allclose(run("retail", verts, light, options=Options(quantize=False)).color, 1.0)
