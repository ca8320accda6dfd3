"""Generated scenes: deterministic per seed, the sizes asked for, placements about z, torches
where the design puts them, and lights reaching cells as designed (the ladder exactly).

Sections (§n) refer to docs/lighting-models.md.
"""

from __future__ import annotations


import numpy as np
import pytest

from aclight import scenegen as sg
from aclight.engines import LightArrays, VertexArrays
from aclight.engines.base import BAKE_RANGE_PER_FALLOFF, HARDWARE_RANGE_PER_FALLOFF
from aclight.errors import ChoiceError
from aclight.scenegen import SceneArrays, SceneArraysError

SMALL_TOWN = dict(rooms=6, vertices=6000, lights=40, dynamic=3)
SMALL_DUNGEON = dict(grid=(5, 5), vertices=20_000, lights=225, dynamic=2)
"""The dungeon's own density (9 torches a cell) on a 5 × 5 grid."""


def arrays_of(scene: SceneArrays) -> dict[str, np.ndarray]:
    names = ("positions", "normals", "cell_of_vertex", "cell_ids", "origins", "rotations", "vertex_start",
             "triangles", "cell_of_triangle")
    out = {n: getattr(scene, n) for n in names}
    out.update({f"light.{n}": getattr(scene.lights, n) for n in ("position", "color", "intensity", "falloff",
                                                                  "is_dynamic", "index")})
    return out


def reach_counts(scene: SceneArrays) -> np.ndarray:
    """(C, L) True where light l passes its own range gate at some vertex of cell c: the
    bake's d < 1.3·F for a static light (§2), the hardware d < 1.5·F for a dynamic one
    (§3). Brute force over every vertex (small scenes only)."""
    lights = scene.lights
    reach = np.where(lights.is_dynamic, HARDWARE_RANGE_PER_FALLOFF, BAKE_RANGE_PER_FALLOFF) * lights.falloff
    out = np.zeros((scene.n_cells, len(lights)), bool)
    for c in range(scene.n_cells):
        p = scene.positions[scene.vertex_start[c]:scene.vertex_start[c + 1]]
        d2 = ((p[:, None, :] - lights.position[None, :, :]) ** 2).sum(axis=2)
        out[c] = (np.sqrt(d2) < reach[None, :]).any(axis=0)
    return out


# ----------------------------------------------------------------------------- determinism, sizes


@pytest.mark.parametrize("name, sizes", [("town", SMALL_TOWN), ("dungeon", SMALL_DUNGEON), ("ladder", {"cells": 10})])
def test_generators_are_deterministic_per_seed(name, sizes):
    a, b = sg.generate(name, 7, **sizes), sg.generate(name, 7, **sizes)
    for key, value in arrays_of(a).items():
        np.testing.assert_array_equal(value, arrays_of(b)[key], err_msg=key)
    other = sg.generate(name, 8, **sizes)
    assert not np.array_equal(a.lights.position, other.lights.position)


def test_town_sizes_and_placement():
    s = sg.town(3, **SMALL_TOWN)
    assert s.n_cells == 6
    assert 0.8 * 6000 <= s.n_vertices <= 1.25 * 6000
    assert int((~s.lights.is_dynamic).sum()) == 40 and int(s.lights.is_dynamic.sum()) == 3
    # a 192 m landblock far from the origin (float32 steps there are ~0.2-0.5 mm)
    lo, hi = s.positions.min(axis=0), s.positions.max(axis=0)
    assert (lo[:2] >= np.array([3072.0, 2304.0]) - 1e-9).all() and (hi[:2] <= np.array([3072.0, 2304.0]) + 192.0).all()
    assert lo[:2].min() > 1000.0
    # static torches as §9 describes them
    static = ~s.lights.is_dynamic
    np.testing.assert_array_equal(s.lights.intensity[static], 100.0)
    assert (s.lights.falloff[static] >= 3.0).all() and (s.lights.falloff[static] <= 5.0).all()
    colours = {tuple(c) for c in s.lights.color[static]}
    assert colours <= {sg.ORANGE, sg.CREAM}
    np.testing.assert_allclose(s.env.ambient, 0.2)


def test_default_town_is_about_1e5_vertices_and_a_few_hundred_lights():
    s = sg.town(0)
    assert 30 <= s.n_cells <= 50
    assert 0.8e5 <= s.n_vertices <= 1.25e5
    assert 200 <= len(s.lights) <= 500


def test_default_dungeon_is_1e6_vertices_and_thousands_of_lights():
    # how long it takes to generate is a bench figure (aclight bench), not a unit test's
    s = sg.dungeon(0)
    assert 0.8e6 <= s.n_vertices <= 1.25e6
    assert 2000 <= len(s.lights) <= 10_000


def test_placements_turn_about_z_only():
    for s in (sg.town(1, **SMALL_TOWN), sg.dungeon(1, **SMALL_DUNGEON), sg.ladder(1, cells=5)):
        np.testing.assert_array_equal(s.rotations[:, 1:3], 0.0)
        np.testing.assert_allclose(np.linalg.norm(s.rotations, axis=1), 1.0, atol=1e-15)


def test_torches_hang_near_a_wall_inside_their_room():
    s = sg.town(2, **SMALL_TOWN)
    static = np.flatnonzero(~s.lights.is_dynamic)
    for row in static:
        found = False
        for c in range(s.n_cells):
            va, _ = s.cell(c)
            local = va.transform.points_to_local(s.lights.position[row:row + 1])[0]
            box = va.transform.points_to_local(va.positions)
            lo, hi = box.min(axis=0), box.max(axis=0)
            if not ((local >= lo - 1e-9) & (local <= hi + 1e-9)).all():
                continue
            found = True
            wall_gap = min(local[0] - lo[0], hi[0] - local[0], local[1] - lo[1], hi[1] - local[1])
            assert 0.1 - 1e-9 <= wall_gap <= 0.5 + 1e-9, (row, wall_gap)
            assert sg.TORCH_HEIGHT[0] - 1e-9 <= local[2] - lo[2] <= hi[2] - lo[2]
        assert found, f"torch {row} is in no room"


# ----------------------------------------------------------------------------- reach


def test_ladder_cell_k_is_reached_by_exactly_its_k_lights():
    s = sg.ladder(4, cells=14)
    reached = reach_counts(s)
    owner = np.repeat(np.arange(14), np.arange(1, 15))  # room k holds lights of rows owner == k - 1
    for c in range(14):
        np.testing.assert_array_equal(np.flatnonzero(reached[c]), np.flatnonzero(owner == c))
    assert not s.lights.is_dynamic.any()


def test_dungeon_cells_are_reached_by_their_neighbours_up_to_about_60():
    s = sg.dungeon(5, **SMALL_DUNGEON)
    counts = reach_counts(s).sum(axis=1)
    # an inner cell of the 5 × 5 grid sees its own ~9 torches and its 8 neighbours' near ones
    inner = np.array([c for c in range(25) if 0 < c // 5 < 4 and 0 < c % 5 < 4])
    assert counts[inner].min() >= 15
    assert 25 <= counts.max() <= 80


def test_town_every_cell_gets_light():
    s = sg.town(0, **SMALL_TOWN)
    counts = reach_counts(s).sum(axis=1)
    assert counts.min() >= 1


# ----------------------------------------------------------------------------- SceneArrays


def test_cell_gives_engine_arrays_and_local_triangles():
    s = sg.town(1, **SMALL_TOWN)
    for c in (0, s.n_cells - 1):
        va, tri = s.cell(c)
        start, stop = s.vertex_start[c], s.vertex_start[c + 1]
        assert isinstance(va, VertexArrays) and len(va) == stop - start
        np.testing.assert_array_equal(va.positions, s.positions[start:stop])
        assert tri.min() >= 0 and tri.max() < len(va)
        # the transform takes the box back to its own frame: corner at 0, axis-aligned
        local = va.transform.points_to_local(va.positions)
        np.testing.assert_allclose(local.min(axis=0), 0.0, atol=1e-9)


def test_subset_keeps_lights_and_renumbers():
    s = sg.town(1, **SMALL_TOWN)
    sub = s.subset([4, 1])
    assert sub.n_cells == 2 and sub.lights is s.lights
    np.testing.assert_array_equal(sub.cell_ids, s.cell_ids[[4, 1]])
    va, tri = sub.cell(1)
    va1, tri1 = s.cell(1)
    np.testing.assert_array_equal(va.positions, va1.positions)
    np.testing.assert_array_equal(tri, tri1)


def test_scene_arrays_refuse_inconsistent_layouts():
    s = sg.ladder(0, cells=2)
    fields = {n: getattr(s, n) for n in ("name", "description", "positions", "normals", "cell_of_vertex", "cell_ids",
                                         "origins", "rotations", "vertex_start", "triangles", "cell_of_triangle",
                                         "lights", "env")}
    bad_start = fields["vertex_start"].copy()
    bad_start[1] += 1
    with pytest.raises(SceneArraysError, match="cell_of_vertex disagrees"):
        SceneArrays(**{**fields, "vertex_start": bad_start})
    bad_tri = fields["triangles"].copy()
    bad_tri[0, 0] = s.n_vertices - 1  # a vertex of the other cell
    with pytest.raises(SceneArraysError, match="leaves its cell"):
        SceneArrays(**{**fields, "triangles": bad_tri})
    with pytest.raises(SceneArraysError, match="must have shape"):
        SceneArrays(**{**fields, "positions": fields["positions"][:, :2]})
    assert not s.positions.flags.writeable


def test_generate_names_and_unknown_generator():
    assert set(sg.GENERATORS) == {"hall", "town", "dungeon", "ladder"}
    with pytest.raises(ChoiceError, match="did you mean 'town'"):
        sg.generate("twon")
    assert sg.generate("ladder", 0, cells=3).n_cells == 3


def test_hall_is_read_through_the_capture_path():
    if not sg.HALL_CAPTURE.is_file():
        pytest.skip("the meeting-hall capture is not in this checkout")
    from aclight import evaluate as ev
    from aclight.parse import read_capture

    s = sg.hall()
    frame, _ = ev.assemble_scene(read_capture(sg.HALL_CAPTURE))
    assert s.n_cells == len(frame.cells) == 4
    assert int((~s.lights.is_dynamic).sum()) == 38 and int(s.lights.is_dynamic.sum()) == 2  # §9
    assert isinstance(s.lights, LightArrays)
    np.testing.assert_allclose(s.env.ambient, 0.2, atol=1e-6)
    for c, cell in enumerate(frame.cells):
        va, tri = s.cell(c)
        np.testing.assert_array_equal(va.positions, ev.cell_arrays(cell).positions)
        np.testing.assert_array_equal(tri, np.asarray(cell.triangles))
