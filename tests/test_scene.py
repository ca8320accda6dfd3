"""Hand-written scene files (aclight.scene): boxes, explicit meshes, and one-line errors."""

from __future__ import annotations

import json

import pytest
from conftest import ROOT
from typer.testing import CliRunner

from aclight.cli import EXIT_FINDINGS, EXIT_INPUT, EXIT_OK, app
from aclight.errors import AclightError, InputError
from aclight.evaluate import group_walls
from aclight.scene import SceneError, load_scene, parse_scene
from aclight.schemas import Cell, Placement

EXAMPLE = ROOT / "captures" / "scenes" / "meeting-hall-annex.toml"
HALL = ROOT / "aclight" / "data" / "holtburg-meeting-hall.log"

BOX_CELL = """\
version = 1

[[cells]]
cell_id = "0xA9B40130"
origin = [10.0, 20.0, 60.0]

[[cells.boxes]]
min = [0.0, 0.0, 0.0]
max = [4.0, 3.0, 2.5]
subdivide = 2
"""

QUAD_CELL = """\
version = 1
description = "one wall quad"

[[cells]]
cell_id = 0xA9B40131
rotation = [0.7071068, 0.0, 0.0, 0.7071068]
vertices = [
    { position = [0.0, 0.0, 0.0], normal = [0.0, 1.0, 0.0] },
    { position = [2.0, 0.0, 0.0], normal = [0.0, 1.0, 0.0] },
    { position = [2.0, 0.0, 2.0], normal = [0.0, 1.0, 0.0] },
    { position = [0.0, 0.0, 2.0], normal = [0.0, 1.0, 0.0] },
]
triangles = [[0, 2, 1], [0, 3, 2]]
"""


def error_of(text: str) -> str:
    with pytest.raises(SceneError) as info:
        parse_scene(text, "scene.toml")
    message = str(info.value)
    assert "\n" not in message
    assert isinstance(info.value, AclightError) and isinstance(info.value, ValueError)
    return message


# ----------------------------------------------------------------------------- geometry


@pytest.mark.parametrize("subdivide", [1, 2, 3])
def test_a_box_is_six_faces_of_subdivide_squared_quads(subdivide):
    text = BOX_CELL.replace("subdivide = 2", f"subdivide = {subdivide}")
    (cell,) = parse_scene(text, "scene.toml")
    assert isinstance(cell, Cell)
    assert len(cell.triangles) == 6 * subdivide**2 * 2
    # each face has its own (s + 1)² grid of vertices
    assert len(cell.vertices) == 6 * (subdivide + 1) ** 2
    assert all(v.diffuse is None for v in cell.vertices)


def test_box_normals_point_into_the_room():
    (cell,) = parse_scene(BOX_CELL, "scene.toml")
    floor = [v for v in cell.vertices if v.normal == (0.0, 0.0, 1.0)]
    assert len(floor) == 9
    assert all(v.position[2] == 0.0 for v in floor)
    ceiling = [v for v in cell.vertices if v.normal == (0.0, 0.0, -1.0)]
    assert {v.position[2] for v in ceiling} == {2.5}
    west = [v for v in cell.vertices if v.normal == (1.0, 0.0, 0.0)]
    assert {v.position[0] for v in west} == {0.0}
    assert {v.position[1] for v in west} == {0.0, 1.5, 3.0}
    centre = (2.0, 1.5, 1.25)
    for v in cell.vertices:
        towards_centre = [c - p for c, p in zip(centre, v.position)]
        assert sum(n * d for n, d in zip(v.normal, towards_centre)) > 0


def test_outward_box_normals_point_out_and_the_winding_follows():
    (cell,) = parse_scene(BOX_CELL.replace("subdivide = 2", "inward = false"), "scene.toml")
    floor = [v for v in cell.vertices if v.position[2] == 0.0 and v.normal[2] != 0.0]
    assert {v.normal for v in floor} == {(0.0, 0.0, -1.0)}
    geometry = group_walls(cell)
    assert len(geometry.walls) == 6
    for wall in geometry.walls:
        authored = cell.vertices[int(wall.triangles[0][0])].normal
        assert wall.normal.tolist() == pytest.approx(list(authored))


def test_a_box_groups_into_six_walls_whose_winding_matches_the_normals():
    (cell,) = parse_scene(BOX_CELL, "scene.toml")
    geometry = group_walls(cell)
    assert len(geometry.walls) == 6
    assert len(geometry.degenerate_triangles) == 0
    assert sorted(len(w.triangles) for w in geometry.walls) == [8] * 6
    assert sorted(round(w.area, 9) for w in geometry.walls) == [7.5, 7.5, 10.0, 10.0, 12.0, 12.0]
    for wall in geometry.walls:
        authored = cell.vertices[int(wall.triangles[0][0])].normal
        assert wall.normal.tolist() == pytest.approx(list(authored))


def test_box_cell_placement_line_and_hex_id():
    (cell,) = parse_scene(BOX_CELL, "scene.toml")
    assert cell.cell_id == 0xA9B40130
    assert cell.placement == Placement(origin=(10.0, 20.0, 60.0), rotation=(1.0, 0.0, 0.0, 0.0))
    assert cell.line == 3


def test_explicit_vertices_round_trip():
    (cell,) = parse_scene(QUAD_CELL, "scene.toml")
    assert cell.cell_id == 0xA9B40131
    assert cell.line == 4
    assert cell.placement == Placement(origin=(0.0, 0.0, 0.0),
                                       rotation=(0.7071068, 0.0, 0.0, 0.7071068))
    assert [v.position for v in cell.vertices] == [
        (0.0, 0.0, 0.0), (2.0, 0.0, 0.0), (2.0, 0.0, 2.0), (0.0, 0.0, 2.0)]
    assert {v.normal for v in cell.vertices} == {(0.0, 1.0, 0.0)}
    assert all(v.diffuse is None for v in cell.vertices)
    assert cell.triangles == [(0, 2, 1), (0, 3, 2)]
    assert Cell.model_validate(cell.model_dump()) == cell
    (wall,) = group_walls(cell).walls
    assert wall.normal.tolist() == pytest.approx([0.0, 1.0, 0.0])


@pytest.mark.parametrize("written, value", [
    ('"0xA9B40130"', 0xA9B40130),
    ('"0xa9b40130"', 0xA9B40130),
    ("0xA9B40130", 0xA9B40130),
    ("2847146288", 0xA9B40130),
    ('"0xFFFFFFFF"', 0xFFFFFFFF),
    ("0", 0),
])
def test_cell_id_as_integer_or_hex_string(written, value):
    text = BOX_CELL.replace('cell_id = "0xA9B40130"', f"cell_id = {written}")
    assert parse_scene(text, "scene.toml")[0].cell_id == value


def test_cells_keep_file_order_and_their_lines():
    text = BOX_CELL + "\n" + QUAD_CELL.split("\n", 2)[2]
    cells = parse_scene(text, "scene.toml")
    assert [c.cell_id for c in cells] == [0xA9B40130, 0xA9B40131]
    assert [c.line for c in cells] == [3, 13]


def test_a_bracket_in_a_string_is_not_a_cells_header():
    text = BOX_CELL.replace("version = 1\n", 'version = 1\ndescription = """\n[[cells]]\n"""\n')
    (cell,) = parse_scene(text, "scene.toml")
    assert cell.line == 6


# ----------------------------------------------------------------------------- errors


def test_toml_syntax_error_names_its_line():
    message = error_of("version = 1\n\n[[cells]]\ncell_id = 1 2\n")
    assert message.startswith("scene.toml:4: not valid TOML")
    assert "(at line" not in message


def test_missing_version():
    message = error_of(BOX_CELL.replace("version = 1\n", ""))
    assert message.startswith("scene.toml: version: required")
    assert "version = 1" in message


def test_wrong_version():
    message = error_of(BOX_CELL.replace("version = 1", "version = 2"))
    assert message == "scene.toml:1: version: must be 1 (the only scene file version); got 2"


@pytest.mark.parametrize("written", ["true", "1.0", '"1"'])
def test_version_must_be_the_integer_1(written):
    message = error_of(BOX_CELL.replace("version = 1", f"version = {written}"))
    assert message == f"scene.toml:1: version: must be 1 (the only scene file version); got {written}"


def test_both_geometries():
    text = QUAD_CELL + "\n[[cells.boxes]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n"
    message = error_of(text)
    assert message.startswith("scene.toml:4: cells[0]: gives both boxes and vertices")


def test_no_geometry():
    message = error_of("version = 1\n\n[[cells]]\ncell_id = 7\n")
    assert message.startswith("scene.toml:3: cells[0]: has no geometry")
    assert "boxes" in message and "vertices with triangles" in message


def test_vertices_without_triangles():
    lines = QUAD_CELL.splitlines()
    text = "\n".join(line for line in lines if not line.startswith("triangles")) + "\n"
    message = error_of(text)
    assert message.startswith("scene.toml:4: cells[0].triangles: missing")


def test_triangle_index_out_of_range():
    message = error_of(QUAD_CELL.replace("[0, 3, 2]]", "[0, 4, 2]]"))
    assert message.startswith("scene.toml:13: cells[0].triangles[1]: index 4 of [0, 4, 2] is out of range")
    assert "valid: 0 to 3" in message


def test_negative_triangle_index():
    message = error_of(QUAD_CELL.replace("[[0, 2, 1]", "[[0, -1, 1]"))
    assert message.startswith("scene.toml:13: cells[0].triangles[0]: index -1")


def test_degenerate_triangle():
    message = error_of(QUAD_CELL.replace("[0, 3, 2]]", "[0, 3, 3]]"))
    assert message.startswith("scene.toml:13: cells[0].triangles[1]: [0, 3, 3] repeats a vertex")


def test_box_min_not_below_max_names_the_box_line():
    text = BOX_CELL + "\n[[cells]]\ncell_id = 5\n\n[[cells.boxes]]\nmin = [0, 0, 0]\nmax = [4, 0, 3]\n"
    message = error_of(text)
    assert message == ("scene.toml:17: cells[1].boxes[0].max: must be larger than min on every"
                       " axis (min [0, 0, 0], max [4, 0, 3])")


def test_nan_is_refused_with_its_field():
    message = error_of(BOX_CELL.replace("origin = [10.0, 20.0, 60.0]", "origin = [10.0, nan, 60.0]"))
    assert message == "scene.toml:5: cells[0].origin[1]: must be a finite number; got nan"


def test_inf_in_a_vertex_is_refused():
    message = error_of(QUAD_CELL.replace("position = [2.0, 0.0, 2.0]", "position = [2.0, inf, 2.0]"))
    assert message.startswith("scene.toml:7: cells[0].vertices[2].position[1]: must be a finite number")


def test_non_unit_quaternion():
    message = error_of(QUAD_CELL.replace("rotation = [0.7071068, 0.0, 0.0, 0.7071068]",
                                         "rotation = [1.0, 0.0, 0.0, 1.0]"))
    assert message.startswith("scene.toml:6: cells[0].rotation: must be a unit quaternion")
    assert "norm 1.41421" in message and "ROTATION_NORM_TOLERANCE = 0.001" in message


def test_duplicate_cell_id_names_both_lines():
    text = BOX_CELL + "\n[[cells]]\ncell_id = 0xA9B40130\n\n[[cells.boxes]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n"
    message = error_of(text)
    assert message.startswith("scene.toml:13: cells[1].cell_id: 0xA9B40130")
    assert "cells[0] (line 3)" in message


def test_unknown_key_lists_the_valid_ones():
    message = error_of(BOX_CELL.replace("subdivide = 2", "subdivide = 2\ncolour = 3"))
    assert message == ("scene.toml:11: cells[0].boxes[0].colour: unknown key"
                       " (valid here: min, max, subdivide, inward)")
    message = error_of(BOX_CELL.replace('cell_id = "0xA9B40130"', 'cell_id = 1\nname = "x"'))
    assert message.startswith("scene.toml:5: cells[0].name: unknown key (valid here: cell_id, origin,")


@pytest.mark.parametrize("written, says", [
    ('"12"', 'must be hex like "0xA9B40130"'),
    ("0x1FFFFFFFF", "must fit in 32 bits unsigned"),
    ("-1", "must fit in 32 bits unsigned"),
    ("1.5", "must be an integer"),
    ("true", "must be an integer or a hex string"),
])
def test_bad_cell_ids(written, says):
    message = error_of(BOX_CELL.replace('cell_id = "0xA9B40130"', f"cell_id = {written}"))
    assert message.startswith("scene.toml:4: cells[0].cell_id: ") and says in message


@pytest.mark.parametrize("old, new, expected", [
    ("subdivide = 2", "subdivide = 0", "scene.toml:10: cells[0].boxes[0].subdivide: must be at least 1; got 0"),
    ("subdivide = 2", "subdivide = 2.0", "scene.toml:10: cells[0].boxes[0].subdivide: must be an integer; got 2.0"),
    ("origin = [10.0, 20.0, 60.0]", "origin = [10.0, 20.0]",
     "scene.toml:5: cells[0].origin: must be [x, y, z] (3 numbers); got [10.0, 20.0]"),
    ("origin = [10.0, 20.0, 60.0]", 'origin = [10.0, "20", 60.0]',
     'scene.toml:5: cells[0].origin[1]: must be a number; got "20"'),
])
def test_bad_values(old, new, expected):
    assert error_of(BOX_CELL.replace(old, new)) == expected


def test_no_cells():
    assert error_of("version = 1\n").startswith("scene.toml: cells: required")


# ----------------------------------------------------------------------------- files


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no such file") as info:
        load_scene(tmp_path / "absent.toml")
    assert "absent.toml" in str(info.value) and "\n" not in str(info.value)


def test_a_directory_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="is a directory"):
        load_scene(tmp_path)


def test_non_utf8_is_an_input_error(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'version = 1\ndescription = "caf\xe9"\n')
    with pytest.raises(InputError, match=r"latin1\.toml:2: not UTF-8"):
        load_scene(path)


def test_load_scene_names_the_file_in_errors(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BOX_CELL.replace("version = 1", "version = 3"), encoding="utf-8")
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert str(info.value).startswith(f"{path}:1: version:")


def test_the_example_scene_loads_and_makes_walls():
    cells = load_scene(EXAMPLE)
    by_id = {c.cell_id: c for c in cells}
    assert set(by_id) == {0xA9B40130, 0xA9B40131}
    annex, screen = by_id[0xA9B40130], by_id[0xA9B40131]
    assert len(group_walls(annex).walls) == 6
    assert len(annex.triangles) == 6 * 2**2 * 2
    assert len(group_walls(screen).walls) == 1
    # not one of the cells the hall capture dumps
    captured = HALL.read_text(encoding="utf-8").lower()
    assert "a9b40130" not in captured and "a9b40131" not in captured


def test_eval_with_the_example_scene_lights_the_annex():
    result = CliRunner().invoke(app, ["eval", "--json", str(HALL), "--scene", str(EXAMPLE)])
    assert result.exit_code in (EXIT_OK, EXIT_FINDINGS), result.output
    doc = json.loads(result.stdout)
    assert "c0130/w" in result.stdout and "c0131/w0" in result.stdout
    annex = [w for w in doc["walls"] if w["cell_id"] == 0xA9B40130]
    assert len({w["wall"] for w in annex}) == 6
    assert "c0130/w0" in {w["wall"] for w in annex}
    # the two north torches of the hall reach the annex
    assert max(w["luminance"] for w in annex if w["engine"] == "retail") > 0.5


def test_eval_with_a_bad_scene_exits_3_with_the_one_line_message(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BOX_CELL.replace("max = [4.0, 3.0, 2.5]", "max = [4.0, 0.0, 2.5]"), encoding="utf-8")
    result = CliRunner().invoke(app, ["eval", str(HALL), "--scene", str(path)])
    assert result.exit_code == EXIT_INPUT
    assert "bad.toml:9: cells[0].boxes[0].max: must be larger than min" in " ".join(result.stderr.split())


# ----------------------------------------------------------------------------- vertex budget


def boxes_scene(count: int, subdivide: int) -> str:
    """``count`` cells of one box each, as short as TOML allows (20 at 64: about 1.6 kB)."""
    cells = "".join(f"[[cells]]\ncell_id={0xA9B40130 + i}\n[[cells.boxes]]\nmin=[0,0,0]\nmax=[4,3,2]\n"
                    f"subdivide={subdivide}\n" for i in range(count))
    return "version = 1\n" + cells


def test_budget_20_boxes_at_subdivide_64_are_refused_before_any_vertex_is_built(monkeypatch):
    """The 1.6 kB file that took 45 s and 3.8 GB: one line naming the first box's subdivide,
    and box_mesh is never reached (the count comes from the declared shapes)."""
    import aclight.scene as scene_module

    def never(box):
        raise AssertionError("a box was built before the budget was checked")

    monkeypatch.setattr(scene_module, "box_mesh", never)
    text = boxes_scene(20, 64)
    assert len(text) < 1700
    message = error_of(text)
    # one box at 64 has 6·65² vertices, already past the budget
    assert 6 * 65**2 > scene_module.SCENE_VERTEX_BUDGET
    assert message.startswith("scene.toml:7: cells[0].boxes[0].subdivide: the scene's cells would have"
                              " 25,350 vertices by here, past the budget of 10,000")
    assert "SCENE_VERTEX_BUDGET" in message


def test_budget_names_the_box_that_passes_it_among_many_small_ones():
    from aclight.scene import SCENE_VERTEX_BUDGET

    per_box = 6 * 2**2  # subdivide 1: 2 × 2 vertices on each face
    crossing = SCENE_VERTEX_BUDGET // per_box  # 0-based: the first box whose vertices do not fit
    text = boxes_scene(crossing + 3, 1)
    message = error_of(text)
    line = 2 + 6 * crossing + 2  # version, then 6 lines a cell; its [[cells.boxes]] header
    assert message.startswith(f"scene.toml:{line}: cells[{crossing}].boxes[0]: the scene's cells would"
                              f" have {(crossing + 1) * per_box:,} vertices")


def explicit_cell(count: int) -> str:
    points = ", ".join(f"{{ position = [{i}, 0, 0], normal = [0, 1, 0] }}" for i in range(count))
    return f"[[cells]]\ncell_id = 0xA9B40140\nvertices = [{points}]\ntriangles = [[0, 1, 2]]\n"


def test_budget_holds_exactly_its_count_and_explicit_vertices_count_one_each():
    from aclight.scene import SCENE_VERTEX_BUDGET

    box = boxes_scene(1, 39)  # 6 · 40² = 9,600 vertices
    rest = SCENE_VERTEX_BUDGET - 6 * 40**2
    cells = parse_scene(box + explicit_cell(rest), "scene.toml")
    assert sum(len(c.vertices) for c in cells) == SCENE_VERTEX_BUDGET
    message = error_of(box + explicit_cell(rest + 1))
    assert message.startswith(f"scene.toml:10: cells[1].vertices: the scene's cells would have"
                              f" {SCENE_VERTEX_BUDGET + 1:,} vertices")
