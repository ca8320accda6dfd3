"""The bundled hall's headline numbers, derived here by a separate scalar computation from
the captured values and the spec (docs/lighting-models.md), never copied from aclight's
output: plain Python ``math`` over the parsed cells and lights, nothing of aclight.engines,
aclight.evaluate or aclight.methods.

- retail (§4): C = saturate(E + m·A + m·Σ dynamic), with E the vertex colour the capture
  holds (the bake's bytes, which `eval` checks byte for byte against §2), A the ambient
  rounded to a byte, m = 1, and each dynamic light a D3D point light (§3) in landblock
  space: c·I·max(0, N̂·D̂)/d while d < 1.5·F. A wall's mean is the area-weighted mean of its
  triangles' vertex means (§8). The floor and the ceiling of each of the hall's four rooms
  are one wall each (coplanar, connected), found here by their vertex normals.
- acdream before Fix D (§5, §6): the darkest member of D-2's family is the empty light set,
  which leaves ambient alone, as captured (a float32 0.2, not rounded to a byte as retail's
  is): Y = (0.2126 + 0.7152 + 0.0722)·A = A on every wall.
"""

from __future__ import annotations

import json
import math

import pytest
from conftest import ROOT
from typer.testing import CliRunner

from aclight.cli import app
from aclight.parse import read_capture

HALL = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")
Y_WEIGHTS = (0.2126, 0.7152, 0.0722)
ULP_SUMS = 1e-12
"""Both sides sum the same float64 terms in different orders: a few ulps of a value near 1."""


def rotate(q, v):
    """v turned by the unit quaternion q = (w, x, y, z): v + 2w(u×v) + 2u×(u×v)."""
    w, ux, uy, uz = q
    cx, cy, cz = uy * v[2] - uz * v[1], uz * v[0] - ux * v[2], ux * v[1] - uy * v[0]
    ccx, ccy, ccz = uy * cz - uz * cy, uz * cx - ux * cz, ux * cy - uy * cx
    return (v[0] + 2 * (w * cx + ccx), v[1] + 2 * (w * cy + ccy), v[2] + 2 * (w * cz + ccz))


def retail_vertex(vertex, placement, ambient, dynamic):
    d_word = vertex.diffuse  # D3DCOLOR: 0xAARRGGBB
    baked = ((d_word >> 16) & 0xFF, (d_word >> 8) & 0xFF, d_word & 0xFF)
    q = placement.rotation
    norm = math.sqrt(sum(x * x for x in q))
    q = tuple(x / norm for x in q)
    p = tuple(a + b for a, b in zip(rotate(q, vertex.position), placement.origin))
    n = rotate(q, vertex.normal)
    n_len = math.sqrt(sum(x * x for x in n))
    colour = []
    for k in range(3):
        total = baked[k] / 255 + math.trunc(255 * ambient[k] + 0.5) / 255
        for light in dynamic:
            dv = tuple(lp - pp for lp, pp in zip(light.position, p))
            d = math.sqrt(sum(x * x for x in dv))
            if d == 0 or n_len == 0 or not d < 1.5 * light.falloff:
                continue
            cos = sum(a * b for a, b in zip(n, dv)) / (n_len * d)
            total += light.color[k] * light.intensity * max(0.0, cos) / d
        colour.append(min(1.0, max(0.0, total)))
    return colour


def area(a, b, c):
    u = [b[i] - a[i] for i in range(3)]
    v = [c[i] - a[i] for i in range(3)]
    x = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    return 0.5 * math.sqrt(sum(t * t for t in x))


def plane_luminance(cell, normal, ambient, dynamic):
    """Y of the area-weighted mean colour of the cell's triangles whose vertices all have
    this (cell-local) normal."""
    weight, acc = 0.0, [0.0, 0.0, 0.0]
    for tri in cell.triangles:
        vs = [cell.vertices[i] for i in tri]
        if not all(tuple(v.normal) == normal for v in vs):
            continue
        a = area(*(v.position for v in vs))
        colours = [retail_vertex(v, cell.placement, ambient, dynamic) for v in vs]
        for k in range(3):
            acc[k] += a * sum(c[k] for c in colours) / 3
        weight += a
    assert weight > 0, f"no triangle with normal {normal} in cell {cell.cell_id:08x}"
    return sum(w * x / weight for w, x in zip(Y_WEIGHTS, acc))


@pytest.fixture(scope="module")
def expected():
    capture = read_capture(HALL)
    lights = [f for f in capture.frames if f.lights and f.num_static_lights is not None][-1]
    cells = {}
    for f in capture.frames:
        for c in f.cells:
            cells[c.cell_id] = c  # the latest dump of each cell
    dynamic = [light for light in lights.lights if light.list == "dynamic"]
    assert len(dynamic) == 2 and lights.ambient_color is not None
    return {
        (cid, label): plane_luminance(cell, normal, lights.ambient_color, dynamic)
        for cid, cell in cells.items()
        for label, normal in (("floor", (0.0, 0.0, 1.0)), ("ceiling", (0.0, 0.0, -1.0)))
    }


def run_json(*args):
    result = CliRunner().invoke(app, [*args, "--json"])
    return result.exit_code, json.loads(result.stdout)


def walls_labelled(doc, engine_key=None):
    out = {}
    for w in doc["walls"]:
        if w["label"] in ("floor", "ceiling") and (engine_key is None or w["engine"] == engine_key):
            assert (w["cell_id"], w["label"]) not in out, "a room's floor is one wall"
            out[(w["cell_id"], w["label"])] = w
    return out


def test_eval_retail_floors_and_ceilings_are_the_spec_computed_by_hand(expected):
    code, doc = run_json("eval", HALL, "--engine", "retail")
    assert code == 0
    walls = walls_labelled(doc, "retail")
    assert set(walls) == set(expected) and len(expected) == 8  # four rooms
    for key, y in expected.items():
        assert walls[key]["luminance"] == pytest.approx(y, abs=ULP_SUMS), key


@pytest.fixture(scope="module")
def ambient():
    capture = read_capture(HALL)
    a = [f for f in capture.frames if f.lights and f.num_static_lights is not None][-1].ambient_color
    assert a[0] == a[1] == a[2]  # a grey, so Y = A whatever the weights
    return sum(w * x for w, x in zip(Y_WEIGHTS, a))


def test_eval_acdream_before_fix_d_is_ambient_alone_at_its_darkest(ambient):
    code, doc = run_json("eval", HALL, "--engine", "acdream")
    assert code == 0 and len(doc["walls"]) == 24
    for w in doc["walls"]:
        assert w["range"]["min_member"] == "empty"
        assert w["range"]["min"] == pytest.approx(ambient, abs=ULP_SUMS)


def test_diff_each_floor_spans_from_ambient_minus_retail(expected, ambient):
    # the family's darkest end is ambient, so ΔY's low end is A − retail's Y; retail lies
    # above ambient on every floor and ceiling, so no wall is "too dark" under every set
    code, doc = run_json("diff", HALL)
    walls = walls_labelled(doc)
    for key, y in expected.items():
        low, _ = walls[key]["delta_luminance_range"]
        assert low == pytest.approx(ambient - y, abs=ULP_SUMS), key
        assert y > ambient + 1 / 255
        assert walls[key]["verdict"] != "too dark"
    assert code == 0 and doc["summary"]["differ"] == 0
