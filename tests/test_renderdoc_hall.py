"""`aclight diff --b renderdoc:…` on the bundled hall, against numbers computed apart from
aclight: the exports are read with the csv module, walls are the cell's triangles grouped by
their plane, and each wall's mean of min(interpolated lit, 1) is a dense quadrature (§8),
not aclight's closed form."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from aclight.cli import app

ROOT = Path(__file__).resolve().parents[1]
HALL = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")
FOLDER = ROOT / "captures" / "renderdoc"
SPEC = (f"renderdoc:{FOLDER / 'vs-out.csv'},vsin={FOLDER / 'vs-in.csv'},"
        f"lightset={FOLDER / 'light-set.bin'},lights={FOLDER / 'global-lights.bin'}")
QUADRATURE = 400
"""Subdivisions a triangle edge: 160,000 samples a triangle. min(linear, 1) has a kink, so a
midpoint rule errs by O(1/n²) where the kink crosses: ~1e-5 at n = 400."""
AGREE = 1e-4
"""Quadrature error plus RenderDoc's 5 decimals (5e-6), with room."""

runner = CliRunner()


def run(*args):
    return runner.invoke(app, list(args), catch_exceptions=False)


def read_csv(path: Path) -> tuple[list[str], list[list[float]]]:
    with open(path, newline="") as f:
        rows = [[x.strip() for x in r] for r in csv.reader(f)]
    return rows[0], [[float(x) for x in r] for r in rows[1:]]


def independent_walls() -> list[tuple[float, float, float]]:
    """Each wall's mean on-screen colour of acdream's exported lit, in the order aclight
    names walls (by their first triangle)."""
    head_in, rows_in = read_csv(FOLDER / "vs-in.csv")
    head_out, rows_out = read_csv(FOLDER / "vs-out.csv")
    px = head_in.index("POSITION.x")
    lx = head_out.index("vLit.x")
    pos = np.array([r[px:px + 3] for r in rows_in])
    lit = np.array([r[lx:lx + 3] for r in rows_out])
    walls: dict[tuple, list[int]] = {}
    for t in range(len(rows_in) // 3):
        a, b, c = pos[3 * t:3 * t + 3]
        n = np.cross(b - a, c - a)
        n = n / np.linalg.norm(n)
        key = (*np.round(n, 3), round(float(n @ a), 3))
        walls.setdefault(key, []).append(t)
    k = QUADRATURE
    i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    up = (i + j) < k  # centroids of the k² sub-triangles of a barycentric grid
    u = np.concatenate([((i + 1 / 3) / k)[up], ((i + 2 / 3) / k)[(i + j) < k - 1]])
    v = np.concatenate([((j + 1 / 3) / k)[up], ((j + 2 / 3) / k)[(i + j) < k - 1]])
    w = 1.0 - u - v
    out = []
    for tris in walls.values():
        total, area = np.zeros(3), 0.0
        for t in tris:
            a, b, c = pos[3 * t:3 * t + 3]
            ar = np.linalg.norm(np.cross(b - a, c - a)) / 2
            la, lb, lc = lit[3 * t:3 * t + 3]
            samples = np.minimum(np.outer(w, la) + np.outer(u, lb) + np.outer(v, lc), 1.0)
            total += ar * samples.mean(axis=0)
            area += ar
        out.append(tuple(total / area))
    return out


def test_fixtures_regenerate_byte_for_byte(tmp_path):
    subprocess.run([sys.executable, str(ROOT / "captures" / "make_renderdoc.py"), str(tmp_path)],
                   check=True, capture_output=True)
    for name in ("vs-in.csv", "vs-out.csv", "light-set.bin", "global-lights.bin"):
        assert (tmp_path / name).read_bytes() == (FOLDER / name).read_bytes(), name


def test_diff_against_renderdoc_reproduces_an_independent_computation():
    result = run("diff", "--json", HALL, "--b", SPEC)
    doc = json.loads(result.stdout)
    expected = independent_walls()
    assert [w["wall"] for w in doc["walls"]] == [f"c0100/w{i}" for i in range(6)]
    assert len(expected) == 6
    for w, rgb in zip(doc["walls"], expected):
        np.testing.assert_allclose(w["b_rgb"], rgb, atol=AGREE, err_msg=w["wall"])
        y = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]
        assert w["b_luminance"] == pytest.approx(y, abs=AGREE)
    assert doc["b"] == "renderdoc" and "range" not in doc["walls"][0]
    assert result.exit_code == 1  # retail's walls differ from this acdream draw


def test_the_export_matches_the_model_of_the_set_it_bound():
    # the fixtures are acdream before Fix D with D-2 pinned to the player's set: importing
    # them must give that engine's walls (to RenderDoc's 5 decimals) and name those lights
    imported = json.loads(run("diff", "--json", HALL, "--b", SPEC).stdout)
    model = json.loads(run("diff", "--json", HALL, "--leak", "player").stdout)
    by_wall = {w["wall"]: w for w in model["walls"]}
    for w in imported["walls"]:
        np.testing.assert_allclose(w["b_rgb"], by_wall[w["wall"]]["b_rgb"], atol=1e-5)
    notes = {d["code"]: d["message"] for d in imported["diagnostics"]}
    # the player's set, in SelectForObject's order (nearest first): §5
    assert "bound D0, S0, D1, S2" in notes["renderdoc-light-set"]
    gap = float(notes["renderdoc-model-gap"].split("within ")[1].split(" ")[0])
    assert gap < 1e-5


def test_without_the_light_set_the_causes_say_so():
    doc = json.loads(run("diff", "--json", HALL, "--b", f"renderdoc:{FOLDER / 'vs-out.csv'},vsin={FOLDER / 'vs-in.csv'}").stdout)
    assert all("light set not exported" in " ".join(w["why"]) for w in doc["walls"] if w["verdict"] != "matches")
    assert not any("misses" in " ".join(w["why"]) for w in doc["walls"])


def test_a_vertex_off_by_3_mm_is_reported_and_the_rest_still_used(tmp_path):
    text = (FOLDER / "vs-in.csv").read_text().splitlines()
    text[1] = text[1].replace("-8.00", "-8.003", 1)
    bad = tmp_path / "vs-in.csv"
    bad.write_text("\n".join(text) + "\n")
    result = run("diff", HALL, "--b", f"renderdoc:{FOLDER / 'vs-out.csv'},vsin={bad}")
    assert result.exit_code == 3
    assert "vs-out.csv:2: error:" in result.stderr and "3 mm" in result.stderr
    assert "c0100/w1" in result.stdout  # walls the bad vertex is not on are still compared
    assert "Traceback" not in result.output


def test_a_bad_number_names_file_and_line(tmp_path):
    text = (FOLDER / "vs-out.csv").read_text().splitlines()
    cells = text[4].split(", ")
    cells[-1] = "0.4x"
    text[4] = ", ".join(cells)
    bad = tmp_path / "vs-out.csv"
    bad.write_text("\n".join(text) + "\n")
    result = run("diff", HALL, "--b", f"renderdoc:{bad},vsin={FOLDER / 'vs-in.csv'}")
    assert result.exit_code == 3
    assert f"{bad}:5: error:" in result.stderr and "'0.4x' is not a number" in result.stderr


@pytest.mark.parametrize("spec,code,words", [
    ("renderdoc:", 2, "give the vertex output's CSV first"),
    ("renderdoc:x.csv,bogus=1", 2, "is not key=value"),
    ("renderdoc:missing.csv", 3, "no such file"),
])
def test_bad_specs_are_one_line_errors(spec, code, words):
    result = run("diff", HALL, "--b", spec)
    assert result.exit_code == code and words in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_missing_varying_lists_the_columns():
    result = run("diff", HALL, "--b", f"renderdoc:{FOLDER / 'vs-out.csv'}", "--lit-varying", "vColour")
    assert result.exit_code == 3 and "'vLit'" in result.stderr and "vColour" in result.stderr


def test_walls_from_the_export_for_a_capture_without_geometry(tmp_path):
    # the hall's log cut before its first cell dump holds its lights and no triangles; the
    # export supplies cell 0x0100's walls, placed where the capture put that cell
    lines = Path(HALL).read_text(encoding="cp1252").splitlines(keepends=True)
    cut = next(i for i, line in enumerate(lines) if "SetStaticLightingVertexColors" in line and "begin" in line)
    lights_only = tmp_path / "lights-only.log"
    lights_only.write_text("".join(lines[:cut - 2]), encoding="cp1252")
    no_place = run("diff", str(lights_only), "--b", SPEC)
    assert no_place.exit_code == 2 and "--cell-origin" in no_place.stderr
    from aclight.parse import read_capture

    cell = next(c for f in read_capture(HALL).frames for c in f.cells if c.cell_id == 0xA9B40100)
    origin = ",".join(repr(x) for x in cell.placement.origin)
    rotation = ",".join(repr(x) for x in cell.placement.rotation)
    alone = json.loads(run("diff", "--json", str(lights_only), "--b", SPEC, "--cell-origin", origin,
                           "--cell-rotation", rotation).stdout)
    full = json.loads(run("diff", "--json", HALL, "--b", SPEC).stdout)
    assert len(alone["walls"]) == len(full["walls"]) == 6
    for a, b in zip(alone["walls"], full["walls"]):
        # the export's positions carry RenderDoc's 5 decimals: retail moves by well under a step
        assert math.isclose(a["a_luminance"], b["a_luminance"], abs_tol=2e-4)
        # the same lit; only the triangles' area weights move with the 5-decimal positions
        np.testing.assert_allclose(a["b_rgb"], b["b_rgb"], atol=1e-6)


def test_explain_names_the_lights_acdream_bound():
    result = run("explain", HALL, "--wall", "c0100/w5", "--engine", SPEC)
    assert result.exit_code == 0, result.output
    text = " ".join(result.stdout.split())
    assert "acdream's exported lit" in text and "the set acdream bound" in text
    for name in ("S0", "S2", "D0", "D1"):
        assert f"{name} (F" in result.stdout
    assert "S5 (F" not in result.stdout  # in retail's sum and the cell's set, not in the player's
    doc = json.loads(run("explain", "--json", HALL, "--wall", "c0100/w5", "--engine", SPEC).stdout)
    assert doc["engine"] == "renderdoc" and doc["light_set"] == "imported"


def test_vertex_output_alone_matches_by_its_world_positions(tmp_path):
    # acdream's vertex output carries vWorldPos (landblock space for a capture): with no
    # vertex input, the cell's vertices are matched in that frame
    from aclight.evaluate import assemble_scene, evaluate_frame
    from aclight.imports import renderdoc as rd
    from aclight.parse import read_capture

    frame, _ = assemble_scene(read_capture(HALL))
    cell = next(c for c in evaluate_frame(frame, ["retail"]).cells if c.cell.cell_id == 0xA9B40100)
    head, rows = read_csv(FOLDER / "vs-out.csv")
    idx = np.array([int(r[1]) for r in rows])
    lx = head.index("vLit.x")
    lit = np.array([r[lx:lx + 3] for r in rows])
    out = tmp_path / "vs-out.csv"
    rd.write_mesh_csv(out, {"gl_Position": np.ones((len(idx), 4)), "vWorldPos": cell.vertices.positions[idx],
                            "vNormal": cell.vertices.normals[idx], "vLit": lit}, np.arange(len(idx)), idx)
    world = json.loads(run("diff", "--json", HALL, "--b", f"renderdoc:{out}").stdout)
    local = json.loads(run("diff", "--json", HALL, "--b", f"renderdoc:{FOLDER / 'vs-out.csv'},vsin={FOLDER / 'vs-in.csv'}").stdout)
    # the same lit, stored as float32 here (RenderDoc's own precision) rather than 5 decimals
    np.testing.assert_allclose([w["b_rgb"] for w in world["walls"]], [w["b_rgb"] for w in local["walls"]], atol=1e-6)
    assert any("positions landblock" in d["message"] for d in world["diagnostics"])
