"""acdream's shader as shipped (§5) under both acdream engines (§6): hand cases for every
switch (D-1 .. D-4, Fix D's own set), the light pool and SelectForObject, and a property
test against the scalar reference in ``scalar_acdream`` (plain ``math``, written from the
spec, nothing imported from the engines).

Expected values are derived by hand in the comments (7 significant digits) and written as
literals. Sections (§n) refer to docs/lighting-models.md. Unless a case says
otherwise: vertex P0 at the origin with N = +z, ambient A = 0.2, sun invalid, and
c = C = (1, 0.5, 0.25).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import scalar_acdream as ref
from aclight.engines import Environment, LightArrays, Options, VertexArrays, get_engine
from scalar_acdream import Light

C = (1.0, 0.5, 0.25)
WHITE = (1.0, 1.0, 1.0)
TIGHT = 1e-6  # hand arithmetic carried to 7 significant digits
EXACT = 1e-12
GREY = Environment(ambient=[0.2, 0.2, 0.2])
KIND = {"point": 0, "directional": 1, "spot": 2}
UP = (0.0, 0.0, 1.0)


def S(pos, color=C, intensity=1.0, falloff=1.0, **kw) -> Light:
    return Light(tuple(pos), tuple(color), intensity, falloff, False, **kw)


def Dy(pos, color=WHITE, intensity=1.0, falloff=1.0, **kw) -> Light:
    return Light(tuple(pos), tuple(color), intensity, falloff, True, **kw)


def viewer(pos) -> Light:
    """§5/§9: white, I = 2.25, F = 10 (range 15 m)."""
    return Dy(pos, WHITE, 2.25, 10.0)


def numbered(lights: list[Light]) -> list[Light]:
    """Slot indices as a capture gives them: the row's rank within its own list."""
    seen = {False: 0, True: 0}
    out = []
    for light in lights:
        out.append(replace(light, index=seen[light.dynamic]))
        seen[light.dynamic] += 1
    return out


def arrays(lights: list[Light]) -> LightArrays:
    if not lights:
        return LightArrays.empty()
    return LightArrays(
        position=[l.pos for l in lights], color=[l.color for l in lights],
        intensity=[l.intensity for l in lights], falloff=[l.falloff for l in lights],
        type=[KIND[l.kind] for l in lights], heading=[l.heading for l in lights],
        is_dynamic=[l.dynamic for l in lights], index=[l.index for l in lights],
        cone=[l.cone for l in lights],
    )


def run(name, lights, vertices=(((0.0, 0.0, 0.0), UP),), env=GREY, **options):
    verts = VertexArrays([p for p, _ in vertices], [n for _, n in vertices])
    return get_engine(name)(verts, arrays(numbered(list(lights))), env, Options(**options))


def close(got, want, tol=TIGHT):
    np.testing.assert_allclose(np.asarray(got), np.asarray(want, dtype=float), atol=tol, rtol=0)


# ----------------------------------------------------------------------------- D-1


# Two torches, C, I = 100, F = 4 (R = 5.2), straight above P0:
#   (0,0,1): d = 1, g = (1 + 0.5)/1.5 = 1, a = g/d = 1, s = (1 − 1/5.2)·100 = 80.77 -> c
#   (0,0,2): d = 2, g = (2 + 1)/1.5 = 2, a = 2/8 = 0.25, s = (1 − 2/5.2)·100·0.25 = 15.38 -> c
# Σp = 2c = (2, 1, 0.5).
TORCHES = [S((0, 0, 1), C, 100.0, 4.0), S((0, 0, 2), C, 100.0, 4.0)]


def test_d1_alone_the_light_sum_is_not_clamped():
    bug = run("acdream", TORCHES, fix_d2=True)  # own pool, wrap, no sun: only D-1 present
    close(bug.lit[0], [2.2, 1.2, 0.7])  # A + Σp
    close(bug.color[0], [1.0, 1.0, 0.7])  # the fragment clamp only
    fixed = run("acdream", TORCHES, fix_d2=True, fix_d1=True)
    close(fixed.lit[0], [1.2, 1.2, 0.7])  # A + min(Σp, 1) = 0.2 + (1, 1, 0.5)
    close(run("acdream-fixd", TORCHES).lit[0], [1.2, 1.2, 0.7])
    close(run("acdream-fixd", TORCHES, fix_d1=False).lit[0], [2.2, 1.2, 0.7])


# ----------------------------------------------------------------------------- D-2 family

# Capture order: row 0 torch T = S0, static at (−1,0,0), C, I = 1, F = 1 (R = 1.3);
# row 1 portal Q = D0, dynamic at (1.6,0,1.2), colour (1,0,0.5), I = 1, F = 1.5 (R = 2.25);
# row 2 viewer V = D1 at (10,0,7.5). Pool = [V, Q, T] (viewer first though captured last).
# Terms at P0:
#   V: d = √156.25 = 12.5 < 15, N̂·L̂ = 7.5/12.5 = 0.6 -> 2.25·0.6/12.5 = 0.108 (white)
#   Q: d = √(2.56 + 1.44) = 2 < 2.25, N̂·L̂ = 0.6 -> 0.6/2 = 0.3 -> (0.3, 0, 0.15)
#   T: d = 1 < 1.3, N̂·D = 0, wrap g = 0.5/1.5 = 1/3, a = 1/3, s = (0.3/1.3)/3 = 1/13
#      -> (1/13, 1/26, 1/52) = (0.0769231, 0.0384615, 0.0192308)
# Members (candidate when |L − centre|² < (R + r)²):
#   empty      : A
#   viewer-x8  : 8·V: A + 0.864 (8× the term, still < 1)
#   player     : centre (10,0,6.4), r 1: V 1.21 < 256; Q 70.56+27.04 = 97.6 ≥ 3.25² = 10.5625;
#                T 121+40.96 = 161.96 ≥ 2.3² -> [V]
#   cell       : one vertex: centre P0, r 0: T 1 < 1.69, Q 4 < 5.0625, V 156.25 < 225 -> [T, Q, V]
#   object:D0  : centre Q, r 1.5: V 70.56+39.69 = 110.25 < 16.5²; T 6.76+1.44 = 8.2 ≥ 2.8² = 7.84
#                -> [Q, V]
#   object:S0  : centre T, r 0.4: V 121+56.25 = 177.25 < 15.4² = 237.16; Q 8.2 ≥ 2.65² = 7.0225
#                -> [T, V]
#   point      : (0,0,−3), r 0: T 1+9 = 10 ≥ 1.69; Q 2.56+17.64 = 20.2 ≥ 5.0625; V 100+110.25 = 210.25
#                < 225 -> [V];  with r = 2: T 10 < 3.3² = 10.89, Q 20.2 ≥ 4.25² = 18.0625 -> [T, V]
FAMILY_LIGHTS = [S((-1, 0, 0)), Dy((1.6, 0, 1.2), (1.0, 0.0, 0.5), 1.0, 1.5), viewer((10, 0, 7.5))]
FAMILY = {  # name: (lit at P0, light_set in summation order)
    "empty": ([0.2, 0.2, 0.2], []),
    "viewer-x8": ([1.064, 1.064, 1.064], [2]),
    "player": ([0.308, 0.308, 0.308], [2]),
    # A + T + Q + V = (0.2 + 0.0769231 + 0.3 + 0.108, 0.2 + 0.0384615 + 0.108, 0.2 + 0.0192308 + 0.15 + 0.108)
    "cell": ([0.6849231, 0.3464615, 0.4772308], [0, 1, 2]),
    "object:D0": ([0.608, 0.308, 0.458], [1, 2]),  # A + Q + V
    "object:S0": ([0.3849231, 0.3464615, 0.3272308], [0, 2]),  # A + T + V
    "point": ([0.308, 0.308, 0.308], [2]),
}


def test_d2_family_members_order_and_lit():
    out = run("acdream", FAMILY_LIGHTS, leak_point=(0.0, 0.0, -3.0))
    fam = out.family
    # the order the engine documents (§6 lists the members but fixes no order); no object
    # member for the viewer light
    assert fam.members == ("empty", "viewer-x8", "player", "cell", "object:D0", "object:S0", "point")
    for m, name in enumerate(fam.members):
        close(fam.lit[m, 0], FAMILY[name][0])
    assert fam.counts[1, 2] == 8 and fam.counts[1].sum() == 8  # viewer-x8: the viewer, 8 times
    assert fam.counts[0].sum() == 0  # empty: 8 × −1


@pytest.mark.parametrize("name", list(FAMILY))
def test_d2_each_member_pinned_by_leak(name):
    out = run("acdream", FAMILY_LIGHTS, leak=name, leak_point=(0.0, 0.0, -3.0))
    assert out.family is None and out.light_set_name == name
    close(out.lit[0], FAMILY[name][0])
    assert list(out.light_set) == FAMILY[name][1]


def test_d2_point_member_radius_matters():
    # r = 2 (see above): [T, V], the lit of object:S0
    out = run("acdream", FAMILY_LIGHTS, leak="point", leak_point=(0.0, 0.0, -3.0, 2.0))
    close(out.lit[0], [0.3849231, 0.3464615, 0.3272308])
    assert list(out.light_set) == [0, 2]


def test_d2_player_is_1_1_m_below_the_viewer_radius_1():
    # rows: 0 S at (0,0,0.2) = S0; 1 S3 at (0,0,5) = S1 (C, I 1, F 1: reach 1.3); 2 V at (0,0,3.1).
    # centre (0,0,2.0), r 1: V 1.21; S 1.8² = 3.24 < 2.3² = 5.29 (r 0.4 would give 2.89: out);
    # S3 3² = 9 ≥ 5.29 (centred at V it would be in: 1.9² = 3.61). Set [V, S].
    # V: d = 3.1, 2.25/3.1 = 0.7258065.  S: d = 0.2, g = (0.2 + 0.1)/1.5 = 0.2, a = g/d = 1,
    # s = 1 − 0.2/1.3 = 0.8461538 -> (0.8461538, 0.4230769, 0.2115385).
    out = run("acdream", [S((0, 0, 0.2)), S((0, 0, 5)), viewer((0, 0, 3.1))], leak="player")
    assert list(out.light_set) == [2, 0]
    close(out.lit[0], [1.7719603, 1.3488834, 1.1373450])  # 0.2 + 0.7258065 + tS


def test_d2_cell_is_the_bounding_sphere_of_the_vertex_aabb():
    # P0 (0,0,0), P1 (2,0,0): centre (1,0,0), radius 1. Static F 1 (reach 1.3):
    # row 0 A (1,0,2.2): 4.84 < 2.3² = 5.29 -> in (from P0 with r 0: 5.84 ≥ 1.69: out);
    # row 1 B (1,0,2.4): 5.76 ≥ 5.29 -> out; row 2 K (0,0,1): 1 + 1 = 2 -> in. Order [K, A].
    # lit: K at P0 (d 1, g 1, s 0.3/1.3 = 0.2307692) -> A + 0.2307692·c; at P1 d = √5 > 1.3.
    # A is 2.417 m from both vertices: 0.
    verts = (((0.0, 0.0, 0.0), UP), ((2.0, 0.0, 0.0), UP))
    lights = [S((1, 0, 2.2)), S((1, 0, 2.4)), S((0, 0, 1))]
    out = run("acdream", lights, verts)
    assert out.family.members == ("empty", "cell", "object:S0", "object:S1", "object:S2")
    pinned = run("acdream", lights, verts, leak="cell")
    assert list(pinned.light_set) == [2, 0]
    close(pinned.lit, [[0.4307692, 0.3153846, 0.2576923], [0.2, 0.2, 0.2]])
    close(out.family.lit[out.family.index("cell")], pinned.lit, EXACT)


def test_d2_object_radius_0_4_static_1_5_dynamic_ties_in_pool_order():
    # rows 0 T0 (0,0,1) = S0, 1 T1 (1.6,0,1) = S1, 2 T2 (1.75,0,1) = S2 (static F 1: reach 1.3),
    # 3 Dq (0,0,1) = D0 (dynamic, (1,0,0.5), I 1, F 1: reach 1.5). No viewer: pool [Dq, T0, T1, T2].
    # object:S0, centre (0,0,1), r 0.4: Dq 0, T0 0 (tie: pool order, Dq first), T1 2.56 < 1.7² = 2.89,
    #   T2 3.0625 ≥ 2.89 -> [3, 0, 1]
    # object:D0, same centre, r 1.5: T2 3.0625 < 2.8² = 7.84 -> [3, 0, 1, 2]
    # object:S1, centre (1.6,0,1): T1 0, T2 0.0225, Dq 2.56 < 1.9² = 3.61, T0 2.56 < 2.89 (tie) -> [1, 2, 3, 0]
    # object:S2, centre (1.75,0,1): T2, T1 0.0225, Dq 3.0625 < 3.61, T0 3.0625 ≥ 2.89 -> [2, 1, 3]
    # lit at P0: T0 d 1 -> 0.2307692·c; Dq d 1 < 1.5 -> (1, 0, 0.5); T1, T2 d > 1.3 -> 0.
    lights = [S((0, 0, 1)), S((1.6, 0, 1)), S((1.75, 0, 1)), Dy((0, 0, 1), (1.0, 0.0, 0.5), 1.0, 1.0)]
    want = {
        "object:S0": ([3, 0, 1], [1.4307692, 0.3153846, 0.7576923]),
        "object:D0": ([3, 0, 1, 2], [1.4307692, 0.3153846, 0.7576923]),
        "object:S1": ([1, 2, 3, 0], [1.4307692, 0.3153846, 0.7576923]),
        "object:S2": ([2, 1, 3], [1.2, 0.2, 0.7]),
    }
    for name, (rows, lit) in want.items():
        out = run("acdream", lights, leak=name)
        assert list(out.light_set) == rows, name
        close(out.lit[0], lit)


# ----------------------------------------------------------------------------- SelectForObject


def test_select_keeps_the_8_nearest_of_10_candidates():
    # row i at x = 1.0 − 0.1·i (static F 4, reach 5.2): all 10 are candidates at (0,0,0), r 0;
    # the 8 nearest are rows 9 (0.1 m) .. 2 (0.8 m), nearest first.
    lights = [S((1.0 - 0.1 * i, 0, 0), C, 1.0, 4.0) for i in range(10)]
    out = run("acdream", lights, leak="point", leak_point=(0.0, 0.0, 0.0))
    assert list(out.light_set) == [9, 8, 7, 6, 5, 4, 3, 2]


def test_select_ties_keep_pool_order_viewer_dynamic_static():
    # Ten lights all 1 m from the centre (d² = 1 exactly). Capture order: statics 0, 1, 2,
    # portal 3, viewer 4, statics 5..8, portal 9. Pool = [4, 3, 9, 0, 1, 2, 5, 6, 7, 8];
    # all tie, so the first 8 of the pool are kept (a later one is never strictly nearer).
    p = lambda *x: tuple(float(v) for v in x)  # noqa: E731
    portal = lambda at: Dy(at, (1.0, 0.0, 1.0), 1.0, 2.0)  # noqa: E731
    lights = [S(p(1, 0, 0), C, 1.0, 4.0), S(p(0, 1, 0), C, 1.0, 4.0), S(p(0, -1, 0), C, 1.0, 4.0),
              portal(p(-1, 0, 0)), viewer(p(0, 0, 1)),
              S(p(0, 0, -1), C, 1.0, 4.0), S(p(1, 0, 0), C, 1.0, 4.0), S(p(0, 1, 0), C, 1.0, 4.0),
              S(p(-1, 0, 0), C, 1.0, 4.0), portal(p(0, 1, 0))]
    out = run("acdream", lights, leak="point", leak_point=(0.0, 0.0, 0.0))
    assert list(out.light_set) == [4, 3, 9, 0, 1, 2, 5, 6]


def test_select_candidate_test_is_strict_at_exactly_r_plus_radius():
    # radius 0.75. Dynamic F 2: R = 3, limit 3.75 (exact in binary); static F 2.5: R = 3.25,
    # limit 4.0. Rows: 0 dynamic (0,3.75,0): 14.0625 = 3.75² -> out; 1 dynamic (−3.74,0,0) -> in;
    # 2 static (0,0,4): 16 = 4² -> out; 3 static (0,0,−3.9990234375) -> in. Order by d²: 1, 3.
    lights = [Dy((0, 3.75, 0), (1, 0, 1), 1.0, 2.0), Dy((-3.74, 0, 0), (1, 0, 1), 1.0, 2.0),
              S((0, 0, 4.0), C, 1.0, 2.5), S((0, 0, -3.9990234375), C, 1.0, 2.5)]
    out = run("acdream", lights, leak="point", leak_point=(0.0, 0.0, 0.0, 0.75))
    assert list(out.light_set) == [1, 3]


# ----------------------------------------------------------------------------- D-3


# N = (0,0,3): N̂ = +z. Static C, I 1, F 1 (R 1.3).
#   below the horizon, D = (0.96, 0, −0.28): d = 1, N̂·D = −0.28 < 0;
#     wrap g = (−0.28 + 0.5)/1.5 = 0.1466667 > 0, s = (0.3/1.3)·0.1466667 = 0.0338462;
#     OBJECT mode: max(0, −0.28) = 0 -> nothing.
#   oblique, D = (0.6, 0, 0.8): wrap g = 1.3/1.5, s = 0.3/1.5 = 0.2; OBJECT g = 0.8, s = 0.24/1.3 = 0.1846154.
@pytest.mark.parametrize("pos,wrap,obj", [
    ((0.96, 0.0, -0.28), [0.2338462, 0.2169231, 0.2084615], [0.2, 0.2, 0.2]),
    ((0.6, 0.0, 0.8), [0.4, 0.3, 0.25], [0.3846154, 0.2923077, 0.2461538]),
])
def test_d3_object_mode_vs_the_wrap(pos, wrap, obj):
    vertex = (((0.0, 0.0, 0.0), (0.0, 0.0, 3.0)),)
    close(run("acdream", [S(pos)], vertex, fix_d2=True).lit[0], wrap)  # default: wrap kept
    close(run("acdream", [S(pos)], vertex, fix_d2=True, fix_d3=False).lit[0], obj)
    close(run("acdream-fixd", [S(pos)], vertex).lit[0], wrap)
    close(run("acdream-fixd", [S(pos)], vertex, fix_d3=False).lit[0], obj)


# ----------------------------------------------------------------------------- D-4

SUN = dict(ambient=[0.2] * 3, sunlight_color=[1.0, 0.8, 0.6], sunlight=[0.0, 0.0, 0.5])


@pytest.mark.parametrize("normal,sun", [
    ((0.0, 0.0, 2.0), [0.5, 0.4, 0.3]),  # N̂ = +z: 0.5·(1, 0.8, 0.6)
    ((0.6, 0.0, 0.8), [0.4, 0.32, 0.24]),  # N̂·s = 0.8·0.5 = 0.4
    ((0.0, 0.0, -1.0), [0.0, 0.0, 0.0]),  # facing away: max(0, −0.5) = 0
])
def test_d4_sun_only_with_d4_and_a_valid_sun(normal, sun):
    vertex = (((0.0, 0.0, 0.0), normal),)
    valid, invalid = Environment(**SUN, sunlight_valid=True), Environment(**SUN)
    with_sun = [0.2 + s for s in sun]
    close(run("acdream", [], vertex, valid, leak="empty").lit[0], with_sun)
    close(run("acdream", [], vertex, invalid, leak="empty").lit[0], [0.2] * 3)
    close(run("acdream", [], vertex, valid, leak="empty", fix_d4=True).lit[0], [0.2] * 3)
    close(run("acdream-fixd", [], vertex, valid).lit[0], [0.2] * 3)
    close(run("acdream-fixd", [], vertex, valid, fix_d4=False).lit[0], with_sun)
    close(run("acdream-fixd", [], vertex, invalid, fix_d4=False).lit[0], [0.2] * 3)


def test_d4_sun_is_added_outside_the_d1_clamp():
    # A + sun + min(Σp, 1) = 0.2 + (0.5, 0.4, 0.3) + min((2, 1, 0.5), 1) = (1.7, 1.6, 1.0)
    out = run("acdream-fixd", TORCHES, env=Environment(**SUN, sunlight_valid=True), fix_d4=False)
    close(out.lit[0], [1.7, 1.6, 1.0])


# ----------------------------------------------------------------------------- Fix D's own set

# Capture order: row 0 static directional (S0) and row 1 dynamic directional, white, I 2.25
# (D0: directional, so neither in the pool nor the viewer); rows 2..9: 8 dynamic, white, I 0.01,
# F 10 at (0,0,2) (D1..D8): each 0.01/2 = 0.005; row 10 the viewer at (0,0,10) (D9): 2.25/10 = 0.225;
# rows 11..60: 50 static, white, I 0.01, F 1 at (0,0,1) (S1..S50): each (0.3/1.3)·0.01 = 0.002307692.
# Pool = [10] + rows 2..8 (7 others: row 9 left out) + rows 11..50 (40 static) = 48 entries.
# own:pool = its first 47: row 50 cut. lit = 0.2 + 0.225 + 7·0.005 + 39·0.002307692 = 0.55
# (40 statics would give 0.5523077, all 50 0.6153846).
# own:sphere8 (centre P0, r 0): the 40 statics tie at d² 1, the nearest -> rows 11..18:
# lit = 0.2 + 8·0.002307692 = 0.2184615.
BIG = ([Light((0.0, 0.0, 5.0), WHITE, 1.0, 1.0, False, "directional", UP),
        Light((0.0, 0.0, 5.0), WHITE, 2.25, 10.0, True, "directional", UP)]
       + [Dy((0, 0, 2), WHITE, 0.01, 10.0) for _ in range(8)] + [viewer((0, 0, 10))]
       + [S((0, 0, 1), WHITE, 0.01, 1.0) for _ in range(50)])


def test_fixd_binds_the_whole_pool_at_most_47():
    out = run("acdream-fixd", BIG)
    assert out.light_set_name == "own:pool"
    assert list(out.light_set) == [10, *range(2, 9), *range(11, 50)]
    close(out.lit[0], [0.55] * 3)


def test_fixd_sphere8_differs_from_the_pool():
    out = run("acdream-fixd", BIG, fixd_set="sphere8")
    assert out.light_set_name == "own:sphere8"
    assert list(out.light_set) == list(range(11, 19))
    close(out.lit[0], [0.2184615] * 3)


def test_pool_holds_at_most_40_static():
    # 50 statics alone: pool = rows 0..39; lit = 0.2 + 40·0.002307692 = 0.2923077
    out = run("acdream-fixd", BIG[11:])
    assert list(out.light_set) == list(range(40))
    close(out.lit[0], [0.2923077] * 3)


def test_pool_caps_dynamic_to_viewer_plus_7_and_skips_directional():
    # BIG's first 11 rows: 9 dynamic points counting the viewer -> [viewer 10, rows 2..8];
    # directional rows 0, 1 never enter (not even row 1, white 2.25 but directional).
    # lit = 0.2 + 0.225 + 7·0.005 = 0.46; the viewer-x8 member is row 10 eight times.
    out = run("acdream-fixd", BIG[:11])
    assert list(out.light_set) == [10, *range(2, 9)]
    close(out.lit[0], [0.46] * 3)
    x8 = run("acdream", BIG[:11], leak="viewer-x8")
    assert list(x8.light_set) == [10]
    close(x8.lit[0], [2.0] * 3)  # 0.2 + 8·0.225


# ----------------------------------------------------------------------------- dynamic term edges


def test_dynamic_term_divides_by_1e_3_below_1_mm():
    # white, I = 1e-4, F 1, at (0,0,5e-4): N̂·L̂ = 1. acdream: 1e-4/max(5e-4, 1e-3) = 0.1 -> lit 0.3;
    # retail's hardware form divides by d itself: 1e-4/5e-4 = 0.2 -> 0.2 + 0.2 = 0.4.
    light = [Dy((0, 0, 5e-4), WHITE, 1e-4, 1.0)]
    close(run("acdream-fixd", light).lit[0], [0.3] * 3)
    close(run("acdream", light, fix_d2=True).lit[0], [0.3] * 3)
    close(run("retail", light).color[0], [0.4] * 3)


def test_dynamic_light_on_the_vertex_adds_nothing():
    out = run("acdream-fixd", [Dy((0, 0, 0), WHITE, 1.0, 1.0)])
    close(out.lit[0], [0.2] * 3, EXACT)


# ----------------------------------------------------------------------------- spot cone

# Spot at (0,0,2), heading (0,0,−1). P0 (0,0,0), N +z: angle 0. P1 (2,0,2), N (−1,0,0):
# P1 − L = (2,0,0), angle exactly π/2. Both vertices see the light at d = 2 straight on their N̂:
#   dynamic, white, I 0.4, F 2 (R 3): 0.4/2 = 0.2
#   static, C, I 1, F 2 (R 2.6): g = (2 + 1)/1.5 = 2, a = 2/8, s = 0.25·(1 − 2/2.6) = 0.0576923
# cone π: half = π/2, P1's angle is not strictly below -> P1 gets nothing; cone π + 0.02: both lit.
SPOT_VERTS = (((0.0, 0.0, 0.0), UP), ((2.0, 0.0, 2.0), (-1.0, 0.0, 0.0)))
DOWN = (0.0, 0.0, -1.0)


@pytest.mark.parametrize("dynamic,on", [(True, [0.4] * 3), (False, [0.2576923, 0.2288462, 0.2144231])])
@pytest.mark.parametrize("cone,p1_in", [(math.pi, False), (math.pi + 0.02, True)])
def test_spot_cone_is_strict_at_half_the_angle(dynamic, on, cone, p1_in):
    spot = (Dy((0, 0, 2), WHITE, 0.4, 2.0, kind="spot", heading=DOWN, cone=cone) if dynamic
            else S((0, 0, 2), C, 1.0, 2.0, kind="spot", heading=DOWN, cone=cone))
    out = run("acdream-fixd", [spot], SPOT_VERTS)
    close(out.lit, [on, on if p1_in else [0.2] * 3])


@pytest.mark.parametrize("cone,lit", [
    # P (1,0,0): angle atan(1/2) = 0.4636476; term 0.4·(2/√5)/√5 = 0.4·0.4 = 0.16
    # P (1.2,0,0): angle atan(0.6) = 0.5404195; term 0.4·2/5.44 = 0.1470588
    (1.0, [0.36, 0.2]),  # half 0.5: first inside, second outside
    (1.1, [0.36, 0.3470588]),  # half 0.55: both inside
])
def test_spot_cone_inside_and_outside(cone, lit):
    verts = (((1.0, 0.0, 0.0), UP), ((1.2, 0.0, 0.0), UP))
    out = run("acdream-fixd", [Dy((0, 0, 2), WHITE, 0.4, 2.0, kind="spot", heading=DOWN, cone=cone)], verts)
    close(out.lit[:, 0], lit)


# ----------------------------------------------------------------------------- property test

GRID = st.integers(-12, 12).map(lambda k: k / 4)  # exact in binary: ties and bounds compare alike
UNIT = st.integers(0, 4).map(lambda k: k / 4)
AXES = st.sampled_from([(1.0, 0, 0), (-1.0, 0, 0), (0, 1.0, 0), (0, -1.0, 0), (0, 0, 1.0), (0, 0, -1.0)])
VEC = st.tuples(GRID, GRID, GRID)
NORMAL = st.tuples(*[st.integers(-2, 2).map(float)] * 3).filter(any)


@st.composite
def a_light(draw) -> Light:
    kind = draw(st.sampled_from(["point", "point", "point", "spot", "directional"]))
    dynamic = draw(st.booleans())
    if dynamic and draw(st.integers(0, 2)) == 0:  # the viewer light's signature
        color, intensity, falloff = WHITE, 2.25, 10.0
    else:
        color = draw(st.tuples(UNIT, UNIT, UNIT))
        intensity = draw(st.sampled_from([0.25, 1.0, 2.25, 6.0, 100.0]))
        falloff = draw(st.integers(1, 16)) / 4
    cone = draw(st.sampled_from([0.5, 1.0, 2.0, math.pi, 3.5])) if kind == "spot" else 0.0
    return Light(draw(VEC), color, intensity, falloff, dynamic, kind, draw(AXES), cone)


@st.composite
def a_scene(draw):
    vertices = draw(st.lists(st.tuples(VEC, NORMAL), min_size=1, max_size=4))
    lights = numbered(draw(st.lists(a_light(), max_size=10)))
    env = (draw(st.tuples(UNIT, UNIT, UNIT)), draw(st.tuples(UNIT, UNIT, UNIT)), draw(VEC), draw(st.booleans()))
    fix = st.sampled_from([None, True, False])
    leak_point = draw(st.one_of(st.none(), VEC, st.tuples(GRID, GRID, GRID, UNIT.map(lambda r: 8 * r))))
    options = dict(fix_d1=draw(fix), fix_d2=draw(fix), fix_d3=draw(fix), fix_d4=draw(fix),
                   fixd_set=draw(st.sampled_from(["pool", "sphere8"])), leak_point=leak_point)
    return vertices, lights, env, options


DEFAULTS = {"acdream": (False, False, True, False), "acdream-fixd": (True, True, True, True)}


@pytest.mark.parametrize("engine", list(DEFAULTS))
@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=a_scene())
def test_engines_match_the_scalar_reference(engine, scene):
    vertices, lights, (ambient, sun_color, sun, sun_valid), options = scene
    d1, d2, d3, d4 = (dflt if options[f"fix_d{n}"] is None else options[f"fix_d{n}"]
                      for n, dflt in zip((1, 2, 3, 4), DEFAULTS[engine]))
    env = Environment(ambient, sun_color, sun, sun_valid)
    verts = VertexArrays([p for p, _ in vertices], [n for _, n in vertices])
    out = get_engine(engine)(verts, arrays(lights), env, Options(**options))

    positions = [p for p, _ in vertices]
    if d2:
        name = f"own:{options['fixd_set']}"
        expected = {name: ref.own_set(lights, positions, options["fixd_set"])}
        assert out.family is None and out.light_set_name == name
        assert list(out.light_set) == expected[name]
        got = {name: out.lit}
    else:
        expected = ref.d2_family(lights, positions, options["leak_point"])
        fam = out.family
        assert sorted(fam.members) == sorted(expected)
        got = {m: fam.lit[i] for i, m in enumerate(fam.members)}
        for i, m in enumerate(fam.members):
            assert [int(fam.counts[i, r]) for r in range(len(lights))] == \
                [expected[m].count(r) for r in range(len(lights))], m

    take_sun = (sun_color, sun) if (not d4 and sun_valid) else None
    for name, entries in expected.items():
        for v, (p, n) in enumerate(vertices):
            want = ref.lit(p, n, lights, entries, ambient, clamp=d1, wrap=d3, sun=take_sun)
            for k in range(3):
                assert math.isclose(got[name][v, k], want[k], rel_tol=1e-9, abs_tol=1e-9), (name, v, k)
