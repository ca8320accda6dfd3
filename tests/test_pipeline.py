"""The pipeline: one route from a capture to each command's typed result, reading a capture
as a stream so that only the frames a command needs are kept."""

from __future__ import annotations

import gc
import sys
import weakref

import pytest
from conftest import CAPTURES, FIXTURES, ROOT

from aclight import pipeline
from aclight.capdiff import diff_captures
from aclight.engines import Options
from aclight.errors import CaptureError, ChoiceError, OnError, UsageError
from aclight.evaluate import FrameChoiceError, SceneAssembler
from aclight.parse import read_capture

sys.path.insert(0, str(CAPTURES))
from make_long_hall import write_long_hall  # noqa: E402

HALL = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")


def test_on_error_takes_the_enum_and_its_old_strings_and_refuses_a_misspelling():
    assert OnError.of(OnError.RAISE) is OnError.RAISE
    assert OnError.of("collect") is OnError.COLLECT and OnError.of("raise") is OnError.RAISE
    # "Raise" used to be read as collect without a word
    with pytest.raises(ValueError, match="did you mean 'raise'"):
        OnError.of("Raise")
    with pytest.raises(ValueError):
        pipeline.read_capture(HALL, on_error="stop")


def test_a_raised_capture_error_carries_its_diagnostics():
    bad = str(FIXTURES / "bad-nan-old.log")
    with pytest.raises(CaptureError) as info:
        pipeline.read_capture(bad, on_error=OnError.RAISE)
    assert info.value.line is not None and info.value.source == bad
    # the parser passes them on once it is updated; until then the attribute exists, empty
    assert isinstance(info.value.diagnostics, tuple)
    err = CaptureError("a.log", 3, "bad value", diagnostics=read_capture(bad).diagnostics[:2])
    assert len(err.diagnostics) == 2 and str(err) == "a.log:3: bad value"


def test_the_assembler_keeps_only_the_frames_it_needs():
    # every frame handed to it is dropped unless it is the lights' frame or holds a cell
    frames = read_capture(HALL).frames
    refs: list[weakref.ref] = []

    def copies(n):
        for k in range(n):
            for f in frames:
                copy = f.model_copy(update={"index": k * len(frames) + f.index})
                refs.append(weakref.ref(copy))
                yield copy

    assembler = SceneAssembler("hall", None)
    for f in copies(30):
        assembler.add(f)
    gc.collect()
    alive = [r for r in refs if r() is not None]
    cell_frames = sum(1 for f in frames if f.cells)
    # the last world frame, the last lit one, and the frames whose cells are the latest dumps
    assert len(alive) <= 2 + cell_frames < 30
    assert assembler.frames == 30 * len(frames)


def test_a_long_log_of_the_hall_repeated_is_the_hall(tmp_path):
    long = tmp_path / "long.log"
    write_long_hall(long, 0.3)  # five times the hall's hits
    options = Options()
    short = pipeline.eval_capture(HALL, ["retail", "acdream"], options).document()
    repeated = pipeline.eval_capture(str(long), ["retail", "acdream"], options).document()
    assert repeated.frame > short.frame  # the last world frame of the long log
    assert repeated.walls == short.walls and repeated.ground_truth == short.ground_truth


def test_a_streamed_scene_models_only_the_frame_and_cells_it_keeps(tmp_path, monkeypatch):
    # a long log re-dumps the lights and every cell hit after hit: only the lights' frame
    # and the latest dump of each cell become models
    from aclight import evaluate
    from aclight.parse import stream as stream_module

    long = tmp_path / "long.log"
    write_long_hall(long, 0.3)
    hall = read_capture(HALL).frames
    hall_cells = {c.cell_id for f in hall for c in f.cells}
    made = {"frames": 0, "cells": 0}
    real_frame, real_cell = evaluate.to_model, stream_module._cell_model

    def frame_model(frame):
        made["frames"] += 1
        return real_frame(frame)

    def cell_model(*parts):
        made["cells"] += 1
        return real_cell(*parts)

    monkeypatch.setattr(evaluate, "to_model", frame_model)
    monkeypatch.setattr(stream_module, "_cell_model", cell_model)
    info, assembler = pipeline.stream_scene(str(long), None)
    frame, _ = assembler.scene()
    assert info.frames > 4 * len(hall)
    assert made == {"frames": 1, "cells": len(hall_cells)}
    assert {c.cell_id for c in frame.cells} == hall_cells


def test_the_frame_is_chosen_as_parse_numbers_them_negative_from_the_end():
    n = len(read_capture(HALL).frames)
    options = Options()
    with pytest.raises(FrameChoiceError):
        pipeline.evaluate_capture(HALL, ["retail"], options, frame=n)
    assert isinstance(FrameChoiceError("x"), UsageError)
    world = [f.index for f in read_capture(HALL).frames if f.lights and f.num_static_lights is not None]
    last = pipeline.evaluate_capture(HALL, ["retail"], options, frame=world[-1] - n)
    assert last.evaluation.frame.index == world[-1]


def test_an_unknown_wall_or_light_set_is_a_usage_error():
    with pytest.raises(UsageError, match="no wall 'c0100/w99'"):
        pipeline.explain_capture(HALL, "c0100/w99", "retail", Options())
    with pytest.raises(ChoiceError):
        pipeline.evaluate_capture(HALL, ["acdream"], Options(leak="object:S99"))


def test_two_captures_streamed_are_diffed_as_when_read_whole(tmp_path):
    other = FIXTURES / "dt-renderlight-r2.log"
    streamed = pipeline.diff_two_captures(HALL, str(other))
    whole = diff_captures(read_capture(HALL), read_capture(other))
    assert streamed.diff == whole
    assert not streamed.identical and pipeline.diff_two_captures(HALL, HALL).identical
    doc = streamed.document()
    assert doc.summary == whole.summary and doc.added == whole.added


def test_diff_result_counts_the_gate_and_keeps_the_tolerance_in_steps():
    result = pipeline.diff_capture(HALL, "retail", "acdream-fixd", Options(), tolerance_steps=1.0)
    doc = result.document()
    assert doc.tolerance_steps == 1.0 and doc.tolerance == pytest.approx(1 / 255)
    assert doc.summary.differ == len(result.differ) == sum(
        1 for w in doc.walls if w.verdict not in ("matches", "undetermined"))
    wider = pipeline.diff_capture(HALL, "retail", "acdream-fixd", Options(), tolerance_steps=255.0)
    assert wider.differ == ()  # nothing differs by more than full scale


def test_diff_of_two_captures_on_the_command_line_reports_what_changed():
    # multi-break.log's last world frame has 1 dynamic light (the viewer light); the records
    # capture's has 2: the viewer light, moved, and the portal. The moved distance is worked
    # out here from the two captured positions, not taken from capdiff.
    import json
    import math

    from typer.testing import CliRunner

    from aclight.cli import app

    a_path, b_path = FIXTURES / "multi-break.log", FIXTURES / "printf-records.log"

    def world(path):
        return [f for f in read_capture(path).frames if f.lights and f.num_static_lights is not None][-1]

    a, b = world(a_path), world(b_path)
    viewer_a = next(l for l in a.lights if l.list == "dynamic" and l.index == 0)
    viewer_b = next(l for l in b.lights if l.list == "dynamic" and l.index == 0)
    moved = math.dist(viewer_a.position, viewer_b.position)
    assert moved > 0.01  # beyond the 1 cm within which two positions are one place

    result = CliRunner().invoke(app, ["diff", str(a_path), str(b_path), "--json"])
    assert result.exit_code == 1
    doc = json.loads(result.stdout)
    assert (doc["a_frame"], doc["b_frame"]) == (a.index, b.index)
    assert [(c["list"], c["index_b"]) for c in doc["added"]] == [("dynamic", 1)]
    (changed,) = doc["changed"]
    assert (changed["list"], changed["index_a"], changed["index_b"]) == ("dynamic", 0, 0)
    assert changed["moved_m"] == pytest.approx(moved, rel=1e-9)
    header = {f["name"]: (f["a"], f["b"]) for f in doc["frame_fields"]}
    assert header["num_dynamic_lights"] == (a.num_dynamic_lights, b.num_dynamic_lights) == (1, 2)
    assert doc["summary"]["lights_a"] == len(a.lights) and doc["summary"]["lights_b"] == len(b.lights)


def test_a_read_that_fails_midway_is_an_input_error_naming_the_file(monkeypatch):
    # decoded frames (eval's stream) and model frames (diff A B's) alike
    import io

    from aclight.errors import InputError
    from aclight.parse import FrameStream

    class Failing(io.RawIOBase):
        def readable(self):
            return True

        def readinto(self, b):
            raise OSError(5, "Input/output error")

    monkeypatch.setattr(pipeline, "open_capture", lambda path, on_error=None: FrameStream(Failing(), path))
    with pytest.raises(InputError, match="bad.log: read failed"):
        pipeline.stream_scene("bad.log", None)
    with pytest.raises(InputError, match="bad.log: read failed"):
        with pipeline.open_frames("bad.log") as (_, frames):
            list(frames)
