#!/usr/bin/env python3
"""Write captures/renderdoc/: RenderDoc-format exports of acdream's EnvCell shell draw of
the meeting hall's main cell (0xA9B40100), as acdream before Fix D would produce them.

    python captures/make_renderdoc.py [FOLDER]        (default: captures/renderdoc)

SYNTHETIC: computed by aclight's own ``acdream`` engine (D-2 pinned to the ``player``
light set: the dispatcher's last draw was the player), not exported from a live acdream.
They stand in for what a user saves from RenderDoc, in RenderDoc's own layout
(``aclight.imports.renderdoc``'s writers), so the import path can be tested end to end:

  vs-in.csv         Mesh Viewer, VS In: POSITION (cell-local), NORMAL (cell-local)
  vs-out.csv        Mesh Viewer, VS Out: gl_Position (a stand-in clip position), vLit
  light-set.bin     binding 5, Export to Bytes: the dispatcher's buffer, 8 int32 an
                    instance; instance 0 holds the player's set as pool indices, −1 empty
  global-lights.bin binding 4, Export to Bytes: acdream's pool, 16 float32 a light

Floats are written as RenderDoc does by default (5 decimals), so `lit` reads back to within
5e-6 of what the engine computed. Never edited by hand: tests/test_renderdoc_hall.py
regenerates the folder and compares byte for byte.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from aclight.engines import LIGHT_DIRECTIONAL, LIGHT_SPOT, get_engine  # noqa: E402
from aclight.engines.acdream import EMPTY, acdream_pool  # noqa: E402
from aclight.engines.terms import light_reach  # noqa: E402
from aclight.evaluate import evaluate_frame, scene_frame  # noqa: E402
from aclight.imports import renderdoc as rd  # noqa: E402
from aclight.parse import read_capture  # noqa: E402

HALL = HERE.parent / "aclight" / "data" / "holtburg-meeting-hall.log"
CELL = 0xA9B40100
MEMBER = "player"
FIGURES = 5
"""RenderDoc's default: 5 decimals."""


def build(folder: Path) -> list[Path]:
    capture = read_capture(str(HALL))
    frame, _ = scene_frame(capture)
    evaluation = evaluate_frame(frame, ["acdream"])
    cell = next(c for c in evaluation.cells if c.cell.cell_id == CELL)
    lights, env = evaluation.lights.lights, evaluation.environment
    options = dataclasses.replace(evaluation.options, leak=MEMBER)
    result = get_engine("acdream")(cell.vertices, lights, env, options)

    pool = acdream_pool(lights, options.viewer_light).rows
    index_of = {int(r): i for i, r in enumerate(pool)}
    entries = [index_of[int(r)] for r in result.light_set] + [EMPTY] * (8 - len(result.light_set))

    rows = np.array(cell.cell.triangles, dtype=np.int64).reshape(-1)  # one row an index, draw order
    local = np.array([v.position for v in cell.cell.vertices], dtype=np.float64)
    normals = np.array([v.normal for v in cell.cell.vertices], dtype=np.float64)
    vtx = np.arange(rows.size)
    clip = np.column_stack([local[rows] / 20.0, np.ones(rows.size)])  # not read: a stand-in
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / n for n in ("vs-in.csv", "vs-out.csv", "light-set.bin", "global-lights.bin")]
    rd.write_mesh_csv(written[0], {"POSITION": local[rows], "NORMAL": normals[rows]}, vtx, rows, figures=FIGURES)
    rd.write_mesh_csv(written[1], {"gl_Position": clip, "vLit": result.lit[rows]}, vtx, rows, figures=FIGURES)
    rd.write_light_set_bytes(written[2], np.array([entries], dtype=np.int64))
    kinds = np.where(lights.type[pool] == LIGHT_SPOT, 2, np.where(lights.type[pool] == LIGHT_DIRECTIONAL, 0, 1))
    rd.write_global_lights_bytes(written[3], rd.GlobalLights(
        position=lights.position[pool], kind=kinds, direction=lights.heading[pool] * 0.0,
        range=light_reach(lights)[pool], color=lights.color[pool], intensity=lights.intensity[pool],
        cone=np.zeros(len(pool)), dynamic=lights.is_dynamic[pool],
    ))
    return written


if __name__ == "__main__":
    for path in build(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "renderdoc"):
        print(path)
