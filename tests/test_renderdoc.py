"""RenderDoc exports: the Mesh Viewer CSV, buffer CSV and raw bytes, and matching an
export's vertices to a captured cell. The literal texts below are written in the layout
RenderDoc's BufferViewer export writes (", " between cells, a space before non-negative
numbers, 5 decimals trimmed to 2, exponent form outside 1e-5..1e7)."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

from aclight.errors import InputError
from aclight.imports.renderdoc import (
    GlobalLights,
    RenderDocError,
    attribute,
    export_geometry,
    match_to_cell,
    normal_attribute,
    parse_mesh_csv,
    position_attribute,
    read_global_lights,
    read_light_set,
    read_mesh_csv,
    write_global_lights_bytes,
    write_global_lights_csv,
    write_light_set_bytes,
    write_light_set_csv,
    write_mesh_csv,
)
from aclight.schemas import Diagnostic

VS_OUT = (
    "VTX, IDX, gl_Position.x, gl_Position.y, gl_Position.z, gl_Position.w, vNormal.x, vNormal.y,"
    " vNormal.z, vWorldPos.x, vWorldPos.y, vWorldPos.z, vLit.x, vLit.y, vLit.z, vTextureIndex\n"
    "0, 0,  0.12346, -0.50,  0.99,  2.00,  0.00,  1.00,  0.00,  118.30,  93.20,  60.00,  0.20,  0.20,  0.20, 3\n"
    "1, 1, -0.25,  1.00000E-06,  0.98,  2.00,  0.00,  1.00,  0.00,  120.30,  93.20,  60.00,  1.26418,  0.84291,  0.56633, 3\n"
    "2, 2,  0.00, -3.00000E+08,  0.97,  2.00,  0.00,  1.00,  0.00,  120.30,  93.20,  62.50,  0.20,  0.20,  0.20, 3\n"
)

VS_IN = (
    "VTX, IDX, aPosition.x, aPosition.y, aPosition.z, aNormal.x, aNormal.y, aNormal.z,"
    " aTexCoord.x, aTexCoord.y\n"
)


def codes(diagnostics, severity=None):
    return [d.code for d in diagnostics if severity is None or d.severity == severity]


def rd(x: float) -> str:
    """A number as RenderDoc's table writes it by default."""
    if x != x:
        return " NaN"
    if x == 0:
        return " 0.00"
    lead = "" if x < 0 else " "
    if abs(x) < 1e-5 or abs(x) > 1e7:
        return f"{lead}{x:.5E}"
    whole, _, dec = f"{x:.5f}".rstrip("0").partition(".")
    return f"{lead}{whole}.{dec.ljust(2, '0')}"


def vs_in_text(rows) -> str:
    """rows: (vtx, idx, position, normal)."""
    out = [VS_IN]
    for vtx, idx, p, n in rows:
        cells = [str(vtx), str(idx), *(rd(c) for c in p), *(rd(c) for c in n), " 0.00", " 0.00"]
        out.append(", ".join(cells) + "\n")
    return "".join(out)


def vs_out_text(rows) -> str:
    """rows: (vtx, idx, lit)."""
    out = ["VTX, IDX, gl_Position.x, gl_Position.y, gl_Position.z, gl_Position.w, vLit.x, vLit.y, vLit.z\n"]
    for vtx, idx, lit in rows:
        cells = [str(vtx), str(idx), " 0.00", " 0.00", " 0.50", " 1.00", *(rd(c) for c in lit)]
        out.append(", ".join(cells) + "\n")
    return "".join(out)


# --- Mesh Viewer CSV ---------------------------------------------------------------------


def test_literal_vs_out_reads_to_known_values():
    m = parse_mesh_csv(VS_OUT, "out.csv")
    assert m.names == ("gl_Position", "vNormal", "vWorldPos", "vLit", "vTextureIndex")
    assert m.vtx.tolist() == [0, 1, 2] and m.idx.tolist() == [0, 1, 2]
    assert m.lines.tolist() == [2, 3, 4] and m.header_line == 1
    assert m.attributes["gl_Position"].shape == (3, 4)
    assert m.attributes["gl_Position"][1, 1] == 1e-6
    assert m.attributes["gl_Position"][2, 1] == -3e8
    assert m.attributes["gl_Position"][0, 0] == 0.12346
    np.testing.assert_array_equal(attribute(m, "VLIT")[1], [1.26418, 0.84291, 0.56633])
    assert attribute(m, ["nope", "vtextureindex"]).tolist() == [[3.0], [3.0], [3.0]]
    assert attribute(m, "missing") is None
    assert position_attribute(m)[2].tolist() == [120.30, 93.20, 62.50]  # vWorldPos, not gl_Position
    assert normal_attribute(m)[0].tolist() == [0.0, 1.0, 0.0]
    assert m.diagnostics == ()


def test_liberal_forms_bom_crlf_quotes_no_spaces_trailing_comma():
    text = ("\ufeffVTX,IDX,vLit.x,vLit.y,vLit.z,\r\n"
            '0,0,"1.5",2,3e-1,\r\n'
            "\r\n"
            "1 , 1 ,  nan , INF , -INF\r\n"
            "2,2,1.#INF,-1.#IND,Infinity,\r\n")
    m = parse_mesh_csv(text, "x.csv")
    lit = m.attributes["vLit"]
    assert lit[0].tolist() == [1.5, 2.0, 0.3]
    assert math.isnan(lit[1, 0]) and lit[1, 1] == math.inf and lit[1, 2] == -math.inf
    assert lit[2, 0] == math.inf and math.isnan(lit[2, 1]) and lit[2, 2] == math.inf
    assert m.lines.tolist() == [2, 4, 5]
    (note,) = m.diagnostics
    assert (note.code, note.severity, note.line) == ("nonfinite", "warning", 4)
    assert "2 rows" in note.message and "4, 5" in note.message


def test_renderdoc_nan_and_inf_spellings():
    m = parse_mesh_csv(vs_out_text([(0, 0, (0.2, 0.2, 0.2))]).replace(" 0.20,", " NaN,", 1)
                       .replace(" 0.20,", " INF,", 1).replace(" 0.20\n", "-INF\n", 1), "x.csv")
    lit = m.attributes["vLit"][0]
    assert math.isnan(lit[0]) and lit[1] == math.inf and lit[2] == -math.inf


def test_bad_number_and_short_row_are_reported_and_skipped():
    long_junk = "x" * 100
    text = vs_out_text([(0, 0, (0.1, 0.2, 0.3)), (1, 1, (0.4, 0.5, 0.6)), (2, 2, (0.7, 0.8, 0.9)),
                        (3, 3, (1.0, 1.1, 1.2))])
    lines = text.split("\n")
    lines[2] = lines[2].replace(" 0.50,", " 0.5q,", 1)      # row VTX 1: gl_Position.z
    lines[3] = lines[3].rsplit(",", 1)[0]                  # row VTX 2: one field short
    lines[4] = lines[4].replace(" 1.10", long_junk)        # row VTX 3: vLit.y
    m = parse_mesh_csv("\n".join(lines), "out.csv")
    assert m.vtx.tolist() == [0]
    assert m.attributes["vLit"].tolist() == [[0.1, 0.2, 0.3]]
    assert m.rows_in_file == 4
    by_line = {d.line: d for d in m.diagnostics}
    assert by_line[3].code == "bad-number" and "'gl_Position.z'" in by_line[3].message
    assert "'0.5q'" in by_line[3].message and by_line[3].severity == "error"
    assert by_line[4].code == "row-length" and "8 fields" in by_line[4].message
    assert "'vLit.y'" in by_line[5].message and "x" * 37 + "..." in by_line[5].message
    assert "x" * 41 not in by_line[5].message


def test_placeholders_truncated_and_restart_rows():
    text = vs_out_text([(0, 0, (0.1, 0.1, 0.1)), (1, 1, (0.1, 0.1, 0.1))])
    text += "..., ..., ..., ..., ..., ..., ..., ..., ...\n"
    text += "3, --,  Restart,  Restart,  Restart,  Restart,  Restart,  Restart,  Restart\n"
    m = parse_mesh_csv(text, "x.csv")
    assert len(m) == 2
    assert [(d.line, d.code, d.severity) for d in m.diagnostics] == [
        (4, "truncated", "error"), (5, "restart", "warning")]


def test_header_problems_raise_with_file_and_line():
    with pytest.raises(RenderDocError) as e:
        parse_mesh_csv("\n\n0, 0, 1.0\n", "a.csv")
    assert str(e.value).startswith("a.csv:3: no header row")
    with pytest.raises(RenderDocError) as e:
        parse_mesh_csv("Element, idx[0], idx[1]\n0, 1, 2\n", "b.csv")
    assert str(e.value).startswith("b.csv:1: no VTX and IDX columns") and "buffer viewer" in str(e.value)
    with pytest.raises(RenderDocError, match=r"^c\.csv:1: no data rows"):
        parse_mesh_csv("VTX, IDX, vLit.x\n\n", "c.csv")
    with pytest.raises(RenderDocError, match=r"^d\.csv:1: no usable data row.*line 2"):
        parse_mesh_csv("VTX, IDX, vLit.x\n0, 0, oops\n", "d.csv")
    with pytest.raises(RenderDocError, match=r"^e\.csv:1: empty file"):
        parse_mesh_csv("", "e.csv")


def test_unopenable_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_mesh_csv(tmp_path / "missing.csv")
    with pytest.raises(InputError, match="is a directory"):
        read_mesh_csv(tmp_path)


def test_writer_default_figures_is_renderdocs_exact_text():
    out = io.StringIO()
    write_mesh_csv(out, {
        "gl_Position": np.array([[0.123456, -0.5, 1e-6, 2.0]], dtype=np.float32),
        "vLit": np.array([[-0.0, 12345.678, -3e8]]),
        "vTextureIndex": np.array([7], dtype=np.uint32),
        "vSigned": np.array([[5, -1]], dtype=np.int32),
    }, [0], [4], figures=5)
    assert out.getvalue() == (
        "VTX, IDX, gl_Position.x, gl_Position.y, gl_Position.z, gl_Position.w, vLit.x, vLit.y,"
        " vLit.z, vTextureIndex, vSigned.x, vSigned.y\n"
        "0, 4,  0.12346, -0.50,  1.00000E-06,  2.00,  0.00,  12345.67773, -3.00000E+08, 7,  5, -1\n")


def test_mesh_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(5)
    n = 60
    pos = (rng.normal(size=(n, 3)) * 50).astype(np.float32)
    pos[0] = [1e-7, -2.5e-6, 3e9]
    pos[1] = [0.0, -0.0, 1e7]
    lit = rng.uniform(0, 3, size=(n, 3)).astype(np.float32)
    lit[2] = [np.nan, np.inf, -np.inf]
    uv = rng.uniform(-1, 1, size=(n, 2)).astype(np.float32)
    ids = rng.integers(0, 1000, size=n).astype(np.uint32)
    path = tmp_path / "m.csv"
    write_mesh_csv(path, {"aPosition": pos, "vLit": lit, "aTexCoord": uv, "vId": ids},
                   np.arange(n), rng.integers(0, 40, size=n), newline="\r\n")
    assert path.read_bytes().count(b"\r\n") == n + 1
    m = read_mesh_csv(path)
    assert m.names == ("aPosition", "vLit", "aTexCoord", "vId")
    for name, a in (("aPosition", pos), ("vLit", lit), ("aTexCoord", uv)):
        back = m.attributes[name]
        assert back.dtype == np.float64
        np.testing.assert_array_equal(back, a.astype(np.float64))
        bits = np.isfinite(a) & (a.view(np.uint32) != 0x8000_0000)  # RenderDoc writes -0 as 0
        assert np.array_equal(back.astype(np.float32).view(np.uint32)[bits], a.view(np.uint32)[bits])
    assert m.attributes["aPosition"][1, 1] == 0.0 and not math.copysign(1, m.attributes["aPosition"][1, 1]) < 0
    assert m.attributes["vId"][:, 0].tolist() == ids.tolist()
    assert codes(m.diagnostics) == ["nonfinite"]


# --- matching ----------------------------------------------------------------------------

# a room corner: three faces meet at the origin, one vertex per face, plus far corners
CORNER_P = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0], [2, 0, 0], [0, 3, 0], [0, 0, 2.5]], float)
CORNER_N = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 1, 0], [1, 0, 0], [1, 0, 0]], float)


def test_corner_vertex_shared_by_three_faces_is_matched_by_normal():
    # rows in draw order: the three corner copies in a shuffled order, slightly off (0.2 mm)
    order = [2, 0, 1, 3, 4, 5]
    rows_in, rows_out = [], []
    for r, v in enumerate(order):
        p = CORNER_P[v] + 0.0002
        n = CORNER_N[v] * 0.9 + 0.05  # not unit, a little turned
        rows_in.append((r, r, p, n))
        rows_out.append((r, r, (0.1 * v, 0.2, 0.3)))
    vs_in = parse_mesh_csv(vs_in_text(rows_in), "in.csv")
    vs_out = parse_mesh_csv(vs_out_text(rows_out), "out.csv")
    m = match_to_cell(vs_out, CORNER_P, CORNER_N, vs_in=vs_in)
    assert m.row_to_vertex.tolist() == order
    assert m.matched.all()
    np.testing.assert_allclose(m.lit[:, 0], 0.1 * np.arange(6))
    assert m.triangles.tolist() == [[2, 0, 1], [3, 4, 5]]
    assert codes(m.diagnostics, "error") == [] and codes(m.diagnostics, "warning") == []


def test_vertex_2mm_off_is_unmatched_and_reported_with_its_line():
    rows_in = [(r, r, CORNER_P[v] + ([0.002, 0, 0] if v == 4 else 0.0), CORNER_N[v])
               for r, v in enumerate([0, 3, 4, 1, 3, 5])]
    rows_out = [(r, r, (0.5, 0.5, 0.5)) for r in range(6)]
    vs_in = parse_mesh_csv(vs_in_text(rows_in), "in.csv")
    vs_out = parse_mesh_csv(vs_out_text(rows_out), "out.csv")
    m = match_to_cell(vs_out, CORNER_P, CORNER_N, vs_in=vs_in, cell_label="cell 0xA9B40105")
    assert m.row_to_vertex.tolist() == [0, 3, -1, 1, 3, 5]
    assert not m.matched[4] and m.matched[[0, 1, 3, 5]].all() and not m.matched[2]
    assert np.isnan(m.lit[4]).all() and np.isnan(m.lit[2]).all()
    (err,) = [d for d in m.diagnostics if d.severity == "error"]
    assert (err.code, err.line) == ("unmatched", 4)
    assert "IDX 2" in err.message and "2 mm" in err.message and "vertex 4" in err.message
    assert m.triangles.tolist() == [[1, 3, 5]]
    assert "triangles-dropped" in codes(m.diagnostics, "warning")
    drop = next(d for d in m.diagnostics if d.code == "triangles-dropped")
    assert drop.message.startswith("1 triangles dropped")


def test_no_vertex_matching_is_an_error_diagnostic():
    vs_in = parse_mesh_csv(vs_in_text([(r, r, (50.0 + r, 0.0, 0.0), (1.0, 0.0, 0.0)) for r in range(3)]),
                           "in.csv")
    vs_out = parse_mesh_csv(vs_out_text([(r, r, (0.2, 0.2, 0.2)) for r in range(3)]), "out.csv")
    m = match_to_cell(vs_out, CORNER_P, CORNER_N, vs_in=vs_in, cell_label="cell 0xA9B40105")
    assert not m.matched.any() and (m.row_to_vertex == -1).all() and len(m.triangles) == 0
    assert any(d.code == "no-match" and "out.csv" in d.message and "cell 0xA9B40105" in d.message
               for d in m.diagnostics)


def test_unmatched_messages_are_capped():
    n = 30
    rows_in = [(r, r, (100.0 + r, 0.0, 0.0), (1.0, 0.0, 0.0)) for r in range(n)]
    vs_in = parse_mesh_csv(vs_in_text(rows_in), "in.csv")
    vs_out = parse_mesh_csv(vs_out_text([(r, r, (0.2, 0.2, 0.2)) for r in range(n)]), "out.csv")
    m = match_to_cell(vs_out, CORNER_P, CORNER_N, vs_in=vs_in)
    unmatched = [d for d in m.diagnostics if d.code == "unmatched"]
    assert len(unmatched) == 11 and unmatched[-1].message.startswith("20 more export vertices")


def test_missing_lit_varying_names_the_columns():
    vs_out = parse_mesh_csv(VS_OUT, "out.csv")
    with pytest.raises(RenderDocError) as e:
        match_to_cell(vs_out, CORNER_P, CORNER_N, lit_varying="vLight")
    text = str(e.value)
    assert text.startswith("out.csv:1: no varying 'vLight'; did you mean 'vLit'?")
    for name in ("gl_Position", "vNormal", "vWorldPos", "vLit", "vTextureIndex"):
        assert repr(name) in text


def test_nan_lit_is_reported_not_zeroed():
    rows_in = [(r, r, CORNER_P[v], CORNER_N[v]) for r, v in enumerate([0, 3, 4])]
    vs_in = parse_mesh_csv(vs_in_text(rows_in), "in.csv")
    vs_out = parse_mesh_csv(vs_out_text([(0, 0, (0.2, 0.2, 0.2)), (1, 1, (math.nan, 0.5, 0.5)),
                                         (2, 2, (0.3, 0.3, 0.3))]), "out.csv")
    m = match_to_cell(vs_out, CORNER_P, CORNER_N, vs_in=vs_in)
    assert m.matched[3] and math.isnan(m.lit[3, 0]) and m.lit[3, 1] == 0.5
    note = next(d for d in m.diagnostics if d.code == "nonfinite-lit")
    assert note.line == 3 and note.severity == "warning" and "(3)" in note.message
    assert any(d.code == "nonfinite" and d.line == 3 for d in vs_out.diagnostics)


def test_triangles_from_index_order_with_repeated_vertices():
    # a quad (cell vertices 0..3) drawn as two triangles through an index buffer; IDX values
    # carry a base vertex of 100, so they are not cell indices
    quad_p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    quad_n = np.tile([0.0, 0.0, 1.0], (4, 1))
    index = [0, 1, 2, 0, 2, 3]
    rows_in = [(r, 100 + i, quad_p[i], quad_n[i]) for r, i in enumerate(index)]
    rows_out = [(r, 100 + i, (0.1 * i, 0.2, 0.3)) for r, i in enumerate(index)]
    vs_in = parse_mesh_csv(vs_in_text(rows_in), "in.csv")
    vs_out = parse_mesh_csv(vs_out_text(rows_out), "out.csv")
    m = match_to_cell(vs_out, quad_p, quad_n, vs_in=vs_in)
    assert m.triangles.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert m.row_to_vertex.tolist() == index
    np.testing.assert_allclose(m.lit[:, 0], [0.0, 0.1, 0.2, 0.3])
    assert codes(m.diagnostics, "warning") == []

    # a skipped row loses only its own triangle: VTX, not the row count, places each corner
    lines = vs_out_text(rows_out).split("\n")
    lines[2] = lines[2].replace(" 0.50", " junk", 1)  # VTX 1
    broken = parse_mesh_csv("\n".join(lines), "out.csv")
    m2 = match_to_cell(broken, quad_p, quad_n, vs_in=vs_in)
    assert m2.triangles.tolist() == [[0, 2, 3]]
    assert m2.row_to_vertex.tolist() == [0, 2, 0, 2, 3]


def test_rows_of_one_vertex_that_disagree_are_reported():
    quad_p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0]], float)
    quad_n = np.tile([0.0, 0.0, 1.0], (3, 1))
    index = [0, 1, 2, 2, 1, 0]
    rows_in = [(r, i, quad_p[i], quad_n[i]) for r, i in enumerate(index)]
    lits = [(0.5, 0.5, 0.5)] * 5 + [(0.6, 0.5, 0.5)]
    vs_in = parse_mesh_csv(vs_in_text(rows_in), "in.csv")
    vs_out = parse_mesh_csv(vs_out_text([(r, i, lits[r]) for r, i in enumerate(index)]), "out.csv")
    m = match_to_cell(vs_out, quad_p, quad_n, vs_in=vs_in)
    (w,) = [d for d in m.diagnostics if d.code == "lit-disagree"]
    assert w.line == 7 and "cell vertex 0" in w.message and "2, 7" in w.message
    assert m.lit[0].tolist() == [0.5, 0.5, 0.5]


def test_vs_in_and_vs_out_of_different_draws_raise():
    rows_in = [(r, r, CORNER_P[v], CORNER_N[v]) for r, v in enumerate([0, 3, 4])]
    vs_in = parse_mesh_csv(vs_in_text(rows_in), "in.csv")
    short = parse_mesh_csv(vs_out_text([(0, 0, (0.2,) * 3), (1, 1, (0.2,) * 3)]), "out.csv")
    with pytest.raises(RenderDocError, match=r"^out\.csv:1: 2 rows, but in\.csv has 3"):
        match_to_cell(short, CORNER_P, CORNER_N, vs_in=vs_in)
    other = parse_mesh_csv(vs_out_text([(0, 0, (0.2,) * 3), (1, 7, (0.2,) * 3), (2, 2, (0.2,) * 3)]),
                           "out.csv")
    with pytest.raises(RenderDocError, match=r"^out\.csv:3: VTX 1 has IDX 7 here but 1 in in\.csv:3"):
        match_to_cell(other, CORNER_P, CORNER_N, vs_in=vs_in)


def test_without_positions_idx_is_the_vertex_index_with_a_warning():
    vs_out = parse_mesh_csv(vs_out_text([(r, 10 + i, (0.1 * i, 0, 0)) for r, i in enumerate([0, 1, 2])]),
                            "out.csv")
    m = match_to_cell(vs_out, CORNER_P[:3], CORNER_N[:3])
    assert m.row_to_vertex.tolist() == [0, 1, 2] and m.triangles.tolist() == [[0, 1, 2]]
    (w,) = [d for d in m.diagnostics if d.code == "index-fallback"]
    assert w.severity == "warning" and "minus 10" in w.message


def test_vs_out_positions_are_used_when_no_vertex_input():
    vs_out = parse_mesh_csv(VS_OUT, "out.csv")
    world = np.array([[118.3, 93.2, 60.0], [120.3, 93.2, 60.0], [120.3, 93.2, 62.5]])
    m = match_to_cell(vs_out, world, np.tile([0.0, 1.0, 0.0], (3, 1)))
    assert m.row_to_vertex.tolist() == [0, 1, 2]
    assert "positions-from-output" in codes(m.diagnostics, "info")


def test_export_geometry_dedups_by_idx_in_first_seen_order():
    quad_p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    quad_n = np.tile([0.0, 0.0, 1.0], (4, 1))
    index = [2, 1, 0, 2, 0, 3]
    rows_in = [(r, 100 + i, quad_p[i], quad_n[i]) for r, i in enumerate(index)]
    vs_in = parse_mesh_csv(vs_in_text(rows_in), "in.csv")
    vs_out = parse_mesh_csv(vs_out_text([(r, 100 + i, (0.1 * i,) * 3) for r, i in enumerate(index)]),
                            "out.csv")
    positions, normals, triangles = export_geometry(vs_in, vs_out)
    np.testing.assert_array_equal(positions, quad_p[[2, 1, 0, 3]])
    np.testing.assert_array_equal(normals, quad_n)
    assert triangles.tolist() == [[0, 1, 2], [0, 2, 3]]
    m = match_to_cell(vs_out, positions, normals, vs_in=vs_in)
    assert m.row_to_vertex.tolist() == [0, 1, 2, 0, 2, 3]
    with pytest.raises(RenderDocError, match="no position element"):
        export_geometry(vs_out_parse_without_positions())


def vs_out_parse_without_positions():
    return parse_mesh_csv(vs_out_text([(0, 0, (0.2,) * 3)]), "out.csv")


def test_a_hundred_thousand_rows_match():
    rng = np.random.default_rng(11)
    sites = rng.uniform(-50, 50, size=(10_000, 3))
    normals_of_site = np.eye(3)
    cell_p = np.repeat(sites, 3, axis=0)                      # every site a corner of 3 faces
    cell_n = np.tile(normals_of_site, (len(sites), 1))
    v = len(cell_p)
    truth = rng.integers(0, v, size=100_000)
    jitter = rng.uniform(-2e-4, 2e-4, size=(len(truth), 3))
    lit_of_vertex = rng.uniform(0, 2, size=(v, 3))
    n_rows = len(truth)
    vs_in = _mesh("in.csv", truth, {"aPosition": cell_p[truth] + jitter,
                                    "aNormal": cell_n[truth] + rng.normal(0, 0.05, (n_rows, 3))})
    vs_out = _mesh("out.csv", truth, {"vLit": lit_of_vertex[truth]})
    m = match_to_cell(vs_out, cell_p, cell_n, vs_in=vs_in)
    assert np.array_equal(m.row_to_vertex, truth)
    seen = np.unique(truth)
    np.testing.assert_array_equal(m.lit[seen], lit_of_vertex[seen])
    assert m.matched.sum() == len(seen)
    assert len(m.triangles) == n_rows // 3
    assert codes(m.diagnostics, "error") == [] and codes(m.diagnostics, "warning") == ["not-triangle-list"]


def _mesh(source, idx, attributes):
    from aclight.imports.renderdoc import MeshExport

    n = len(idx)
    return MeshExport(source=source, vtx=np.arange(n), idx=np.asarray(idx), attributes=attributes,
                      lines=np.arange(2, n + 2))


# --- buffers -----------------------------------------------------------------------------


def test_light_set_bytes_round_trip_and_instance(tmp_path):
    sets = np.full((3, 47), -1, dtype=np.int64)
    sets[0, :3] = [0, 5, 9]
    sets[2, :2] = [39, 2_000_000_000]
    path = tmp_path / "set.bin"
    write_light_set_bytes(path, sets)
    assert path.read_bytes()[:8] == b"\x00\x00\x00\x00\x05\x00\x00\x00"
    back = read_light_set(path, 47)
    assert back.dtype == np.int64 and np.array_equal(back, sets)
    assert read_light_set(path, 47, instance=2)[:3].tolist() == [39, 2_000_000_000, -1]
    with pytest.raises(RenderDocError, match=r"instance 3 is not in the buffer: it holds 3 instances"):
        read_light_set(path, 47, instance=3)


def test_raw_bytes_of_wrong_size_raise(tmp_path):
    path = tmp_path / "set.bin"
    path.write_bytes(np.arange(10, dtype="<i4").tobytes())
    with pytest.raises(RenderDocError) as e:
        read_light_set(path, 8)
    assert str(e.value).startswith(f"{path}: 40 bytes is not a multiple of 32")
    lights = tmp_path / "lights.bin"
    lights.write_bytes(np.zeros(20, dtype="<f4").tobytes())
    with pytest.raises(RenderDocError, match="80 bytes is not a multiple of 64"):
        read_global_lights(lights)


def test_light_set_csv_forms(tmp_path):
    sets = np.array([[3, 0, -1, -1, -1, -1, -1, -1], [7, 1, 2, -1, -1, -1, -1, -1]])
    one = tmp_path / "one.csv"
    write_light_set_csv(one, sets)
    text = one.read_text()
    assert text.startswith("Element, instanceLightIdx\n0,  3\n1,  0\n2, -1\n")
    assert np.array_equal(read_light_set(one, 8), sets)
    wide = tmp_path / "wide.csv"
    write_light_set_csv(wide, sets, name="idx", per_row=8)
    assert wide.read_text().splitlines()[1] == "0,  3,  0, -1, -1, -1, -1, -1, -1"
    assert np.array_equal(read_light_set(wide, 8), sets)
    assert read_light_set(wide, 4).shape == (4, 4)
    with pytest.raises(RenderDocError, match=r"16 values, not a multiple of the stride 47"):
        read_light_set(wide, 47)


def test_light_set_literal_csv_and_fixed_form(tmp_path):
    table = tmp_path / "t.csv"
    table.write_text("Element, instanceLightIdx\r\n0,  4\r\n1, -1\r\n2,  ---\r\n")
    with pytest.raises(RenderDocError, match=r":4: column 'instanceLightIdx': '---' is not an integer"):
        read_light_set(table, 1)
    fixed = tmp_path / "f.csv"
    fixed.write_text('Name,Value,Byte Offset,Type\nidx,,0,int[2]\nidx[0],"4",0,int\n'
                     'idx[1],"-1",4,int\n')
    assert read_light_set(fixed, 2).tolist() == [[4, -1]]


def _lights() -> GlobalLights:
    return GlobalLights(
        position=np.array([[118.3, 93.2, 62.0], [0.0, 0.0, 0.0], [120.5, 90.25, 61.5]]),
        kind=np.array([1, 0, 2]),
        direction=np.array([[0.0, 0.0, 0.0], [0.3, -0.2, -0.9], [0.0, 0.0, -1.0]]),
        range=np.array([5.2, 0.0, 7.5]),
        color=np.array([[1.0, 0.588, 0.314], [1.0, 1.0, 0.9], [0.784, 0.0, 0.784]]),
        intensity=np.array([100.0, 1.0, 2.25]),
        cone=np.array([0.0, 0.0, 1.2]),
        dynamic=np.array([False, False, True]),
    )


def _assert_lights_equal(a: GlobalLights, b: GlobalLights):
    for name in ("position", "direction", "range", "color", "intensity", "cone"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name).astype(np.float32).astype(np.float64))
    assert a.kind.tolist() == b.kind.tolist() and a.dynamic.tolist() == b.dynamic.tolist()


def test_global_lights_round_trips(tmp_path):
    lights = _lights()
    raw = tmp_path / "g.bin"
    write_global_lights_bytes(raw, lights)
    assert len(raw.read_bytes()) == 3 * 64
    back = read_global_lights(raw)
    assert len(back) == 3
    _assert_lights_equal(back, lights)
    text = tmp_path / "g.csv"
    write_global_lights_csv(text, lights)
    header = text.read_text().splitlines()[0]
    assert header.startswith("Element, posAndKind.x, posAndKind.y, posAndKind.z, posAndKind.w,")
    assert header.endswith("coneAngleEtc.z, coneAngleEtc.w")
    _assert_lights_equal(read_global_lights(text), lights)


def test_global_lights_literal_csv(tmp_path):
    path = tmp_path / "g.csv"
    names = ", ".join(f"{m}.{c}" for m in ("posAndKind", "dirAndRange", "colorAndIntensity",
                                           "coneAngleEtc") for c in "xyzw")
    path.write_text(f"Element, {names}\n"
                    "0,  118.30,  93.20,  62.00,  1.00,  0.00,  0.00,  0.00,  5.20,  1.00,  0.588,"
                    "  0.314,  100.00,  0.00,  0.00,  0.00,  0.00\n")
    g = read_global_lights(path)
    assert g.position.tolist() == [[118.3, 93.2, 62.0]] and g.kind.tolist() == [1]
    assert g.range.tolist() == [5.2] and g.intensity.tolist() == [100.0]
    assert g.color.tolist() == [[1.0, 0.588, 0.314]] and g.dynamic.tolist() == [False]


def test_global_lights_bad_kind_or_flag_names_the_light(tmp_path):
    floats = _lights().to_floats()
    floats[2, 3] = 3.0
    path = tmp_path / "g.bin"
    path.write_bytes(floats.tobytes())
    with pytest.raises(RenderDocError, match=r"light 2: kind \(posAndKind\.w\) 3 is not 0"):
        read_global_lights(path)
    floats = _lights().to_floats()
    floats[1, 13] = 0.5
    path.write_bytes(floats.tobytes())
    with pytest.raises(RenderDocError, match=r"light 1: dynamic flag \(coneAngleEtc\.y\) 0\.5 is not integral"):
        read_global_lights(path)
    csv_path = tmp_path / "g.csv"
    write_global_lights_csv(csv_path, _lights())
    csv_path.write_text(csv_path.read_text().replace(" 2.00,", " 2.50,", 1))  # light 2's kind
    with pytest.raises(RenderDocError, match=r"g\.csv:4: light 2: kind"):
        read_global_lights(csv_path)


def test_bytes_that_look_like_nothing_textual_are_bytes(tmp_path):
    # small positive int32 entries and float32 values hold NUL bytes: read as raw
    path = tmp_path / "set.bin"
    path.write_bytes(np.array([65, 66, 67, 10], dtype="<i4").tobytes())
    assert read_light_set(path, 4).tolist() == [[65, 66, 67, 10]]


def test_diagnostics_are_valid_models():
    vs_out = parse_mesh_csv(VS_OUT.replace(" 0.98,", " x,"), "out.csv")
    m = match_to_cell(vs_out, np.zeros((2, 3)), None)
    for d in (*vs_out.diagnostics, *m.diagnostics):
        Diagnostic.model_validate(d.model_dump())


def test_grid_search_agrees_with_brute_force_near_cell_edges():
    rng = np.random.default_rng(3)
    tol = 1e-3
    cell_p = np.round(rng.uniform(0, 0.05, size=(400, 3)) / tol) * tol  # on grid lines
    queries = cell_p[rng.integers(0, 400, 3000)] + rng.uniform(-1.2 * tol, 1.2 * tol, (3000, 3))
    n = len(queries)
    vs_in = _mesh("in.csv", np.arange(n), {"aPosition": queries})
    vs_out = _mesh("out.csv", np.arange(n), {"vLit": np.zeros((n, 3))})
    m = match_to_cell(vs_out, cell_p, None, vs_in=vs_in)
    d = np.linalg.norm(queries[:, None, :] - cell_p[None, :, :], axis=2)
    nearest = np.argmin(d, axis=1)
    within = d[np.arange(n), nearest] <= tol
    assert np.array_equal(m.row_to_vertex >= 0, within)
    got = m.row_to_vertex[within]
    assert np.allclose(d[np.flatnonzero(within), got], d[np.flatnonzero(within), nearest[within]])


def test_shared_position_without_normals_is_reported_ambiguous():
    vs_in = _mesh("in.csv", [0, 1, 2], {"aPosition": np.zeros((3, 3))})
    vs_out = _mesh("out.csv", [0, 1, 2], {"vLit": np.ones((3, 3))})
    m = match_to_cell(vs_out, CORNER_P, CORNER_N, vs_in=vs_in)
    assert codes(m.diagnostics, "warning") == ["no-normals", "ambiguous"]
    assert m.row_to_vertex.tolist() == [0, 0, 0]


def test_a_row_skipped_in_the_vertex_input_is_unmatched_by_name():
    rows_in = [(r, r, CORNER_P[v], CORNER_N[v]) for r, v in enumerate([0, 3, 4])]
    lines = vs_in_text(rows_in).split("\n")
    lines[2] = lines[2].replace(" 2.00", " bad!", 1)  # VTX 1
    vs_in = parse_mesh_csv("\n".join(lines), "in.csv")
    vs_out = parse_mesh_csv(vs_out_text([(r, r, (0.2,) * 3) for r in range(3)]), "out.csv")
    m = match_to_cell(vs_out, CORNER_P, CORNER_N, vs_in=vs_in)
    assert m.row_to_vertex.tolist() == [0, -1, 4]
    (err,) = [d for d in m.diagnostics if d.code == "unmatched"]
    assert err.line == 3 and "no vertex input row" in err.message
