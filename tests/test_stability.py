"""The stability map (aclight.stability): every (method, condition) cell pinned to the band
the math gives, and the decimal reference against §2-§4 worked by hand.

Steps are 8-bit steps (1/255 of a channel); the map's default options leave the bake
unquantised, ambient rounded to a byte (51/255 = 0.2) and m = 1. Section numbers (§n)
refer to docs/lighting-models.md.
"""

from __future__ import annotations

import json
import functools
from decimal import Decimal, localcontext
from fractions import Fraction

import numpy as np
import pytest
from rich.table import Table

from aclight import report
from aclight import stability as st
from aclight.engines import ENGINES, Environment, LightArrays, Options, retail
from aclight.errors import ChoiceError
from aclight.methods import METHODS
from aclight.scenegen import ladder

ORANGE = (1.0, 0.588, 0.314)
C = [Decimal(x) for x in ORANGE]  # the float colour, taken exactly
A = 51 / 255  # §4: trunc(255·0.2 + 0.5)/255

# ----------------------------------------------------------------------------- bands


def ZERO(s):  # identical colours
    return s == 0.0


def TINY(s):  # float64 rounding of O(1) quantities: ~1e-16 relative, ~1e-13 steps
    return s < 1e-6


def F32(s):  # single-precision rounding (2⁻²⁴ ≈ 6e-8 a value ≤ 1, ~1.5e-5 steps), a few
    # roundings and the expanded d²'s cancellation over a chunk a few m across: auto's
    # unquantised float32 bound, 0.01 steps
    return 0.0 <= s <= 0.01


def WITHIN_TOLERANCE(s):  # auto's contract: its default tolerance, half a step
    return s <= 0.5


def ABOUT_ONE(s):  # an order of magnitude around one step
    return 0.1 < s < 10.0


def OVER(s):  # more than a step
    return s > 1.0


POINT_EDGES = ["d→0", "d=R±1ulp", "d²=1±ε", "N·L̂=−0.5", "grazing+zero normals"]
OTHERS = ["intensity 0..1e6", ">8 lights", "light near a large wall", "far from origin (float32)"]
NAN_VERTEX, NAN_LIGHT = "NaN/inf vertex", "NaN light"

# (method, condition) -> (band, extra checks). Extra: "vs_exact" the error against exact
# (where the reference is the decimal one), "value" the worst error (approx), "vertex" its
# row, "nonfinite" / "both" vertex counts; status is "ok" unless "refused"/"non-finite".
EXPECT: dict[tuple[str, str], tuple] = {}


def expect(methods, conditions, band, **extra):
    for m in methods:
        for c in conditions:
            EXPECT[(m, c)] = (band, extra)


EXACTLIKE = ["exact", "culled"]
# Point edges against the 50-digit reference: exact's own rounding (TINY); culled is exact
# bit for bit; select8 sees ≤ 8 lights a cell (one or two; the others are ≥ 20 m away,
# outside R + radius) and wall-centre has no triangles here (each vertex is lit on its
# own), so both run exact's kernel on the same lights in the same order: vs_exact 0.
# auto: every point-edge scene has ≤ 200k pairs, so it is exact.
expect(["exact", "culled", "select8", "wall-centre", "auto"], POINT_EDGES, TINY, vs_exact=0.0)
# Where exact is the reference: exact itself and culled (bit for bit) are 0.
expect(EXACTLIKE, OTHERS, ZERO)
# The NaN wall: the NaN-position and infinite-normal vertices are NaN rows in every
# method and in retail (both = 2); the others match as elsewhere.
expect(EXACTLIKE + ["select8", "auto"], [NAN_VERTEX], ZERO, nonfinite=0, both=2)
expect(["float32", "float32-checked"], [NAN_VERTEX], F32, nonfinite=0, both=2)
expect(st.method_names(), [NAN_LIGHT], "refused")

# float32 at d = 0: the chunk of probes is centred on the light, so p = l exactly, d² = 0
# is floored (d = 1e-15 m) and 3w = d + 2N·D = d > 0: s = (3w/d)·(I/3)(1 − d/R) ≈ 33 ≥ 1,
# the vertex takes the torch's whole colour. Retail: w = 0, no light. R channel:
# min(1 + 0.2, 1) − 0.2 = 0.8 → 204 steps, at row 0 (the vertex on the torch).
expect(["float32"], ["d→0"], OVER, value=204.0, vertex=0)
# float32-checked recomputes every vertex with a light within 1 cm in float64: exact's.
expect(["float32-checked"], ["d→0"], TINY, vs_exact=0.0)
# d = 15 − 1 ulp from the viewer light (hardware Range = 1.5·10 = 15 exactly): retail adds
# c·I·cosθ/d = 2.25/15 = 0.15 (38.25 steps); in float32, 15 − 2⁻⁴⁹ rounds to 15, d² = 225 is
# not < 225 and the light is dropped. The viewer cell is the fifth (rows 24..29), its first
# vertex at −(15 − ulp). float32-checked recomputes every vertex whose d² is within 1e-4
# of a hardware slot's R² in float64: what is left is float32's rounding of the others.
expect(["float32"], ["d=R±1ulp"], OVER, value=38.25, vertex=24)
expect(["float32-checked"], ["d=R±1ulp"], F32)
# Elsewhere on the point edges float32 is plain single-precision rounding: the bake's
# gates are continuous (s → 0 as d → R and as w → 0), the d² switch is continuous
# (w/d = w/d³ at d = 1), zero and grazing normals have w = d/3, far from 0.
expect(["float32", "float32-checked"], ["d²=1±ε", "N·L̂=−0.5", "grazing+zero normals"], F32)
# Intensity: the room and the probes near R. At I = 1e6 the probes at d = R(1 − k·1e-5)
# have s = (3w/d³)·(I/3)(1 − d/R) = 3u/d² < 1 for k ≤ 2 (not capped), and u = I/3 − d·I/(3R)
# is formed in float32 from numbers ~3.3e5 whose ulp is 1/32: |δu| ~ 0.01-0.05, so
# |δs| = 3|δu|/d² ~ 1e-3-6e-3, × 255 × c_R = 0.3-1.5 steps: about one step (neither ≪ 1
# nor ≫ 1). float32-checked hands a scene with a light above 1000 to exact whole.
expect(["float32"], ["intensity 0..1e6"], ABOUT_ONE)
expect(["float32-checked"], ["intensity 0..1e6"], ZERO)
expect(["float32", "float32-checked"], [">8 lights", "light near a large wall"], F32)
# Far from the origin float32 works in cell-local, chunk-centred coordinates (the
# placement is undone in float64, ~1e5·2⁻⁵³ ≈ 1e-11 m): the same as at the origin.
expect(["float32", "float32-checked"], ["far from origin (float32)"], F32)
# select8: ≤ 8 lights in every selection sphere of these scenes (one torch a room; the far
# rooms hold 4 torches + 1 viewer light) → exact's lights in exact's order: identical.
expect(["select8"], ["intensity 0..1e6", "light near a large wall", "far from origin (float32)"], ZERO)
# The corridor: 20 torches at x = 1, 3, ..., 39; the 8 nearest its middle (x = 13..27) are
# kept; the end wall x = 0 is > 5.2 m from every kept torch, and 0.3 m behind the torch at
# x = 1 (saturated): R channel 1 in retail, 0.2 (ambient) in select8 → 204 steps.
expect(["select8"], [">8 lights"], OVER, value=204.0)
# wall-centre: a 20 m × 5 m wall of 4 corners, torch 0.1 m in front of its middle. Retail:
# the corners are 10.3 m away (> R = 5.2): ambient only. wall-centre lights the centroid,
# (10, 2.5) on the wall, at d = 0.1: s = (1 − 0.1/5.2)·100 ≫ 1, so R = min(1 + 0.2, 1):
# 0.8 → 204 steps on every corner.
expect(["wall-centre"], ["light near a large wall"], OVER, value=204.0)
# Every other room has a torch 0.1-0.5 m from a wall: its corners and middle differ by far
# more than a step (at I = 1 the wall behind the torch: s = 0.94 at its middle, 0.05 at a
# corner), and one colour a wall cannot show both. At I = 0 the room is ambient only, but
# the worst over the condition is taken.
expect(["wall-centre"], ["intensity 0..1e6", ">8 lights", "far from origin (float32)"], OVER)
# wall-centre with the NaN wall: the middle vertex (NaN position) makes 6 of its 8
# triangles unusable; the two left, [1, 5, 2] and [3, 6, 7], share no edge (two walls).
# Wall [1, 5, 2] holds vertex 2's infinite normal, so its only triangle is dropped from
# the mean normal: with no normal to sample that wall with, vertices 1 and 5 take their own
# exact colours; vertices 2 and 4 are NaN in both.
expect(["wall-centre"], [NAN_VERTEX], ZERO, nonfinite=0, both=2)
# auto: the room scenes have ≤ 200k pairs (exact); the corridor has 11526 × 20 = 230k, so
# auto checks the facts: 20 lights in the selection sphere rule select8 out, and whatever
# it takes is within its tolerance of half a step.
expect(["auto"], ["intensity 0..1e6", "light near a large wall", "far from origin (float32)"], ZERO)
expect(["auto"], [">8 lights"], WITHIN_TOLERANCE)


@pytest.fixture(scope="module")
def smap() -> st.StabilityMap:
    return st.stability_map()


@functools.lru_cache(maxsize=None)
def vertex_count(condition: str) -> int:
    return st.CONDITIONS[condition].build().vertices


def test_every_cell_is_pinned():
    """A new method or condition needs its expectation here."""
    cells = {(m, c) for m in st.method_names() for c in st.CONDITIONS}
    assert cells == set(EXPECT)


@pytest.mark.parametrize("method,condition", sorted(EXPECT), ids=lambda x: str(x))
def test_cell(smap, method, condition):
    band, extra = EXPECT[(method, condition)]
    cell = smap.cell(method, condition)
    assert cell.vertices == vertex_count(condition) > 0
    if band == "refused":
        assert cell.status == "refused" and cell.steps is None
        assert "EngineInputError" in cell.message and "intensity" in cell.message
        return
    if band == "non-finite":
        assert cell.status == "non-finite"
        # the vertices finite in both agree: the whole 2 m × 2 m wall is within 1.5 m of the
        # §9 torch (s ≥ 1 everywhere, E = c), so one sample a wall is right there
        assert cell.steps is not None and cell.steps == 0.0
    else:
        assert cell.status == "ok", cell
        assert band(cell.steps), f"{method} × {condition}: {cell.steps} steps"
    if "vs_exact" in extra:
        assert cell.steps_vs_exact == extra["vs_exact"]
    if "value" in extra:
        assert cell.steps == pytest.approx(extra["value"], abs=1e-3)
    if "vertex" in extra:
        assert cell.worst_vertex == extra["vertex"]
    assert cell.nonfinite == extra.get("nonfinite", 0)
    assert cell.both_nonfinite == extra.get("both", 0)


@pytest.mark.parametrize("engine", ["acdream", "acdream-fixd", "d3d-naive"])
def test_the_exact_methods_are_every_engine_itself(smap, engine):
    # every condition, against the engine run cell by cell: exact and culled give its bits
    for method in ("exact", "culled"):
        for condition in smap.conditions:
            cell = smap.cell(st.row_label(method, engine), condition)
            if condition == "NaN light":
                assert cell.status == "refused"
                continue
            assert cell.status == "ok" and cell.steps in (0.0, None), (method, engine, condition, cell)
    assert st.row_label("float32", engine) not in smap.methods  # retail only


def test_map_shape_and_references(smap):
    assert smap.methods == tuple(st.method_names(list(ENGINES)))
    assert smap.methods[:7] == tuple(st.method_names())  # retail's rows first, as before
    assert smap.methods[6] == "auto" and smap.methods[-1] == "auto@d3d-naive"
    assert smap.conditions == tuple(st.CONDITIONS)
    assert len(smap.cells) == len(smap.methods) * len(smap.conditions)
    assert [c for c in smap.conditions if smap.references[c] == "decimal"] == POINT_EDGES
    assert smap.quantize is False
    assert st.StabilityMap.model_validate(smap.model_dump()) == smap


def test_the_brief_conditions_are_all_there():
    assert list(st.CONDITIONS)[:9] == [*POINT_EDGES, *OTHERS]
    assert list(st.CONDITIONS)[9:] == [NAN_VERTEX, NAN_LIGHT]
    for c in st.CONDITIONS.values():
        assert c.summary and c.reference in ("decimal", "exact")


def test_subset_and_determinism():
    a = st.stability_map(["float32", "auto"], ["d→0", NAN_LIGHT])
    b = st.stability_map(["float32", "auto"], ["d→0", NAN_LIGHT])
    assert a == b
    assert a.methods == ("float32", "auto", "auto@acdream", "auto@acdream-fixd", "auto@d3d-naive")
    assert a.conditions == ("d→0", NAN_LIGHT)
    only = st.stability_map(["float32", "auto"], ["d→0"], engines=["retail"])
    assert only.methods == ("float32", "auto")
    assert len(a.cells) == 10  # 5 rows × 2 conditions


def test_unknown_names_are_refused():
    with pytest.raises(ChoiceError, match="valid"):
        st.stability_map(["exactt"])
    with pytest.raises(ChoiceError, match="d→0"):
        st.stability_map(conditions=["d->0"])


def test_quantised_map_keeps_the_breaks():
    """With retail's byte, float32's rounding shows as whole steps at byte boundaries, but
    the breaks are the same: d = 0 (204) and the hardware range edge (38.25)."""
    q = st.stability_map(["exact", "float32"], ["d→0", "d=R±1ulp"], options=Options())
    assert q.quantize is True
    assert q.cell("float32", "d→0").steps == pytest.approx(204.0, abs=1e-3)
    assert q.cell("float32", "d=R±1ulp").steps == pytest.approx(38.25, abs=1e-3)
    assert q.cell("exact", "d→0").steps < 1e-6


def test_refused_condition_counts_vertices():
    case = st.CONDITIONS[NAN_LIGHT].build()
    assert case.scene is None and case.reference is None
    assert case.vertices == 9
    assert case.refused.startswith("EngineInputError")


def test_probe_geometry_holds_to_the_ulp():
    """The range-edge and switch probes are at the intended float64 distances."""
    scene = st.CONDITIONS["d=R±1ulp"].scene()
    d = np.abs(scene.positions[:, 0])  # lights at x = 0, same y and z
    assert d[24] == np.nextafter(15.0, 0.0) and d[26] == 15.0 and d[28] == np.nextafter(15.0, 16.0)
    r = 1.3 * 4.0
    assert list(d[0:6:2]) == [np.nextafter(r, 0.0), r, np.nextafter(r, 10.0)]
    sw = st.CONDITIONS["d²=1±ε"].scene()
    assert 1.0 in np.abs(sw.positions[:, 0]) and np.nextafter(1.0, 2.0) in np.abs(sw.positions[:, 0])


# ----------------------------------------------------------------------------- the table


def test_table(smap, capsys):
    table = report.stability_table(smap)
    assert isinstance(table, Table)
    assert len(table.columns) == 1 + len(smap.methods)
    assert table.row_count == len(smap.conditions)
    assert "8-bit steps" in str(table.caption) and "unquantised" in str(table.caption)
    assert capsys.readouterr().out == ""


def _cell(**kw) -> st.StabilityCell:
    base = dict(method="m", condition="c", status="ok", steps=0.0, worst_vertex=0, steps_vs_exact=None,
                vertices=3, nonfinite=0, both_nonfinite=0, message=None)
    base.update(kw)
    return st.StabilityCell(**base)


@pytest.mark.parametrize("kw,text,style", [
    (dict(steps=0.0), "0", "green"),
    (dict(steps=3e-14), "3.0e-14", "yellow"),
    (dict(steps=1.0), "1", "yellow"),
    (dict(steps=38.25), "38.2", "red"),
    (dict(status="non-finite", nonfinite=2), "non-finite ×2 (0)", "magenta"),
    (dict(status="refused", steps=None, worst_vertex=None, message="no"), "refused", "magenta"),
])
def test_cell_text(kw, text, style):
    assert report.cell_text(_cell(**kw)) == (text, style)


# ----------------------------------------------------------------------------- decimal reference


def dec_bake(d, intensity, normal=(1.0, 0.0, 0.0), color=ORANGE, falloff=4.0):
    """The bake term of a light at (d, 0, 0) on a vertex at the origin."""
    with localcontext() as ctx:
        ctx.prec = st.DECIMAL_DIGITS
        return st.bake_point_decimal((0.0, 0.0, 0.0), normal, (d, 0.0, 0.0), color, intensity, falloff)


def frac(x) -> Fraction:
    return Fraction(x)


def test_bake_by_hand_d2_saturated():
    # §9 torch, N facing, d = 2: R = 5.2, w = (1 + 2)/1.5 = 2, a = w/d³ = 0.25,
    # s = 0.25·(1 − 2/5.2)·100 = 15.3846... ≥ 1, so term = min(s·c, c) = c.
    assert dec_bake(2.0, 100.0) == tuple(C)


def test_bake_by_hand_d2_unsaturated():
    # I = 1: s = 0.25·(3.2/5.2) = 2/13 = 0.153846..., term = (2/13)·c
    got = dec_bake(2.0, 1.0)
    for g, c in zip(got, ORANGE):
        assert abs(frac(g) - Fraction(2, 13) * frac(c)) < Fraction(1, 10**45)


def test_bake_by_hand_d_half():
    # d = 0.5 (d² ≤ 1, flat): w = (0.25 + 0.5)/1.5 = 0.5, a = w/d = 1, s = (1 − 0.5/5.2)·I = 47/52·I
    assert dec_bake(0.5, 100.0) == tuple(C)  # 90.38... ≥ 1: saturated
    got = dec_bake(0.5, 1.0)
    for g, c in zip(got, ORANGE):
        assert abs(frac(g) - Fraction(47, 52) * frac(c)) < Fraction(1, 10**45)


def test_bake_by_hand_gates_and_zero_normal():
    zero = (Decimal(0),) * 3
    assert dec_bake(0.0, 100.0) == zero  # d = 0: w = 0, the strict gate drops it
    assert dec_bake(5.2, 100.0) == zero  # d = fl(5.2) > 5.2 = R: out of range
    assert dec_bake(5.199, 100.0) != zero
    # N·D = −0.5·d: w = 0 exactly, dropped; a hair less steep and it counts
    assert dec_bake(2.0, 100.0, normal=(-0.5, 0.75 ** 0.5, 0.0)) == zero
    assert dec_bake(2.0, 100.0, normal=(-0.4999, 0.75 ** 0.5, 0.0)) != zero
    # zero normal at d = 2: w = d/3 = 2/3 > 0 (it glows), a = (2/3)/8 = 1/12,
    # s = (1/12)(3.2/5.2)·1 = 2/39
    got = dec_bake(2.0, 1.0, normal=(0.0, 0.0, 0.0))
    for g, c in zip(got, ORANGE):
        assert abs(frac(g) - Fraction(2, 39) * frac(c)) < Fraction(1, 10**45)
    # d = 1: both forms of a agree (w/d = w/d³ = w); w = (0.5 + 1)/1.5 = 1, s = (1 − 1/5.2) = 21/26
    got = dec_bake(1.0, 1.0)
    assert abs(frac(got[0]) - Fraction(21, 26)) < Fraction(1, 10**45)


def test_hardware_by_hand():
    with localcontext() as ctx:
        ctx.prec = st.DECIMAL_DIGITS
        hw = lambda d, n=(1.0, 0.0, 0.0): st.hardware_point_decimal(  # noqa: E731
            (0.0, 0.0, 0.0), n, (d, 0.0, 0.0), (1.0, 1.0, 1.0), 2.25, 10.0)
        assert hw(2.0) == (Decimal("1.125"),) * 3  # c·I·cosθ/d = 2.25/2: no cap
        assert hw(2.0, (0.0, 1.0, 0.0)) == (0, 0, 0)  # grazing: cos = 0
        assert hw(2.0, (0.0, 0.0, 0.0)) == (0, 0, 0)  # zero normal: 0 (§3 model choice)
        assert hw(0.0) == (0, 0, 0)  # d = 0: 0 (§3 model choice)
        assert hw(15.0) == (0, 0, 0)  # Range = 15: strict
        assert hw(2.0, (3.0, 0.0, 0.0)) == (Decimal("1.125"),) * 3  # N renormalised


def one_vertex(d, intensity, options):
    """decimal_reference on one vertex facing a torch d m away (§2-§4)."""
    lights = LightArrays.of([[d, 0.0, 0.0]], [ORANGE], [intensity], [4.0])
    from aclight.scenegen import SceneArrays

    scene = SceneArrays(
        name="one", description="one vertex", positions=[[0.0, 0.0, 0.0]], normals=[[1.0, 0.0, 0.0]],
        cell_of_vertex=[0], cell_ids=[1], origins=[[0.0, 0.0, 0.0]], rotations=[[1.0, 0.0, 0.0, 0.0]],
        vertex_start=[0, 1], triangles=np.zeros((0, 3), np.int64), cell_of_triangle=np.zeros(0, np.int64),
        lights=lights, env=Environment(ambient=np.array([0.2, 0.2, 0.2])))
    return st.decimal_reference(scene, options)[0], METHODS["exact"](scene, options)[0]


def test_vertex_colour_by_hand():
    # d = 2, §9 torch: E = c (saturated). Quantised: bytes trunc(255·c) = (255, 149, 80)
    # (255·0.588 = 149.94, 255·0.314 = 80.07), plus ambient 51 → (306 → 255, 200, 131)/255.
    ref, exact = one_vertex(2.0, 100.0, Options())
    assert list(ref) == [1.0, 200 / 255, 131 / 255]
    assert np.abs(ref - exact).max() < 1e-15
    # unquantised: (1 + 0.2 → 1, 0.588 + 0.2, 0.314 + 0.2)
    ref, _ = one_vertex(2.0, 100.0, Options(quantize=False))
    assert ref == pytest.approx([1.0, 0.788, 0.514], abs=1e-15)
    # d = 0.5, I = 1: E = (47/52)·c = (0.903846, 0.531462, 0.283808); bytes (230, 135, 72)
    ref, exact = one_vertex(0.5, 1.0, Options())
    assert list(ref) == [1.0, 186 / 255, 123 / 255]
    ref, exact = one_vertex(0.5, 1.0, Options(quantize=False))
    assert ref == pytest.approx([1.0, 47 / 52 * 0.588 + A, 47 / 52 * 0.314 + A], abs=1e-15)
    assert np.abs(ref - exact).max() < 1e-15


def test_decimal_reference_agrees_with_the_engine():
    """The decimal reference (no numpy arithmetic) against engines.retail cell by cell on
    turned, moved rooms with several torches (both float64, so to ~1e-15)."""
    scene = ladder(0, cells=3, spacing=2.0)
    for options in (Options(quantize=False), Options(diffuse_val=0.6, ambient_byte=False, quantize=False)):
        ref = st.decimal_reference(scene, options)
        for c in range(scene.n_cells):
            va, _ = scene.cell(c)
            s, e = scene.vertex_start[c], scene.vertex_start[c + 1]
            got = retail(va, scene.lights, scene.env, options).color
            assert np.abs(got - ref[s:e]).max() < 1e-12


def test_decimal_reference_nan_rows_and_directional():
    case = st.CONDITIONS[NAN_VERTEX].build()
    ref = st.decimal_reference(case.scene)
    assert np.isnan(ref).all(axis=1).tolist() == np.isnan(case.reference).all(axis=1).tolist()
    assert np.isnan(ref).any(axis=1).sum() == 2
    scene = case.scene
    lights = LightArrays.of([[0.0, 0.0, 0.0]], [ORANGE], [1.0], [4.0], type=1)
    directional = type(scene)(**{**{k: getattr(scene, k) for k in (
        "name", "description", "positions", "normals", "cell_of_vertex", "cell_ids", "origins", "rotations",
        "vertex_start", "triangles", "cell_of_triangle", "env")}, "lights": lights})
    with pytest.raises(st.StabilityError, match="point lights only"):
        st.decimal_reference(directional)


def test_cli_prints_the_map_and_refuses_unknown_names():
    from typer.testing import CliRunner

    from aclight.cli import app

    runner = CliRunner()
    result = runner.invoke(app, ["stability", "-m", "float32", "-m", "exact", "-c", "d→0", "--json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["methods"] == ["float32", "exact", "exact@acdream", "exact@acdream-fixd", "exact@d3d-naive"]
    assert doc["conditions"] == ["d→0"]
    retail = runner.invoke(app, ["stability", "-m", "float32", "-m", "exact", "-c", "d→0", "-e", "retail", "--json"])
    assert json.loads(retail.stdout)["methods"] == ["float32", "exact"]
    cells = {(c["method"], c["condition"]): c for c in doc["cells"]}
    assert cells[("float32", "d→0")]["steps"] > 100 > cells[("exact", "d→0")]["steps"]
    table = runner.invoke(app, ["stability", "-c", "NaN light"])
    assert table.exit_code == 0 and "refused" in table.stdout
    bad = runner.invoke(app, ["stability", "-c", "d->0"])
    assert bad.exit_code == 2 and "valid:" in bad.stderr
