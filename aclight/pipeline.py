"""capture → scene → evaluation → method: the one route every command that reads a capture
and evaluates it takes (``eval``, ``diff``, ``explain``, ``render``, the two-capture
``diff A B``). No printing: each step returns typed results, and raises the project's
errors (``aclight.errors``) for the CLI to turn into a message and an exit code.

1. **Capture.** ``read_capture`` reads a whole capture (``parse``); the evaluating commands
   stream instead (``open_frames``): frames are parsed one at a time and only what the
   command needs is kept (``SceneAssembler``: the frame whose lights are used and the latest
   dump of each cell; ``capdiff.FrameSelector``: one frame), so memory does not grow with
   the log's length.
2. **Scene.** The lights' frame with every captured cell, the ``--scene`` file's cells and,
   for a RenderDoc export with no captured geometry, the export's own cell.
3. **Evaluation.** ``evaluate.evaluate_frame`` runs the engines on every cell; a
   ``renderdoc:`` engine is acdream's own output joined to the cell it draws (§10).
4. **Method.** ``auto.apply_method`` computes retail's colours by the chosen method.

Then ``eval_capture``, ``diff_capture``, ``explain_capture`` and ``diff_two_captures`` shape
the evaluation into what each command reports, and ``*.document()`` into its JSON contract
(``aclight.contracts``).
"""

from __future__ import annotations

import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from .auto import Choice, apply_method
from .bundled import resolve_capture
from .engines import Options
from .errors import InputError, OnError, SceneStageError, UsageError
from .evaluate import (
    CAUSES, STEP, Cause, FrameEvaluation, GroundTruth, SceneAssembler, WallBrightness, WallComparison,
    WallExplanation, WallPlace, compare, difference_causes, evaluate_frame, group_causes,
)
from .parse import FrameStream, open_capture, to_model
from .parse.stream import FrameData
from .parse import read_capture as _read_whole
from .schemas import Capture, Cell, Diagnostic, Frame

if TYPE_CHECKING:
    from .capdiff import LightDiff
    from .contracts import CaptureDiffDocument, DiffDocument, EvalDocument, ExplainDocument, MethodDoc


def _contracts():
    """The JSON documents' models, loaded when a document is asked for: building them
    (pydantic's RootModel and its plugin machinery) costs tens of milliseconds of a cold
    start that only --json needs."""
    from . import contracts

    return contracts

RENDERDOC_PREFIX = "renderdoc:"
"""An engine named so is acdream's own output (``imports.acdream_output``)."""


class NothingToLight(SceneStageError):
    """A scene with no wall to light; ``diagnostics`` say why (cells skipped, no triangles)."""

    def __init__(self, message: str, source: str, diagnostics: Sequence[Diagnostic]) -> None:
        super().__init__(message)
        self.source = source
        self.diagnostics = tuple(diagnostics)


# ----------------------------------------------------------------------------- 1. capture


@dataclass(frozen=True)
class CaptureInfo:
    """What a streamed read says about the capture as a whole, without its frames."""

    source: str
    encoding: str
    lines: int
    frames: int
    diagnostics: tuple[Diagnostic, ...]


def read_capture(path: str, on_error: OnError | str = OnError.COLLECT) -> Capture:
    """The whole capture (``hall`` names the bundled one): every frame, every diagnostic."""
    return _read_whole(resolve_capture(path), on_error=OnError.of(on_error))


@contextmanager
def open_frames(path: str, on_error: OnError | str = OnError.COLLECT) -> Iterator[tuple[FrameStream, Iterator[Frame]]]:
    """The capture's frames one at a time (``hall`` names the bundled one), closed after."""
    stream = open_capture(resolve_capture(path), on_error=OnError.of(on_error))
    try:
        yield stream, _frames(stream, path)
    finally:
        if stream.stream is not sys.stdin.buffer:
            stream.stream.close()


def _frames(stream: FrameStream, path: str) -> Iterator[Frame]:
    return map(to_model, _frame_data(stream, path))


def _frame_data(stream: FrameStream, path: str) -> Iterator[FrameData]:
    """The capture's decoded frames; a failed read is an InputError naming the file."""
    try:
        yield from stream.iter_data()
    except OSError as exc:
        raise InputError(f"{path}: read failed ({exc.strerror or exc})") from None


def _info(stream: FrameStream, frames: int) -> CaptureInfo:
    partial = 1 if stream.decoder.partial.strip() else 0
    return CaptureInfo(stream.source, stream.encoding, stream.parser.lines + partial, frames,
                       tuple(stream.diagnostics))


def _nothing_read(info: CaptureInfo) -> InputError:
    return InputError(f"{info.source}: no cdb dump aclight can read (world_lights, cells or hardware slots)")


def stream_scene(path: str, frame: int | None,
                 on_error: OnError | str = OnError.COLLECT) -> tuple[CaptureInfo, SceneAssembler]:
    """Read the capture once, keeping what its scene needs (``SceneAssembler``)."""
    with open_frames(path, on_error) as (stream, _):
        assembler = SceneAssembler(stream.source, frame)
        for f in _frame_data(stream, path):  # decoded only: the kept frame is modelled at the end
            assembler.add(f)
        info = _info(stream, assembler.frames)
    return info, assembler


# ----------------------------------------------------------------------------- 2-4. scene, evaluation, method


@dataclass(frozen=True)
class Evaluated:
    """A capture evaluated: what every evaluating command starts from.

    diagnostics : the capture's, the scene's and the evaluation's, in that order.
    imported    : (file, diagnostic) about a RenderDoc export's own files.
    unreadable  : the lights that could not be used (a damaged capture).
    """

    capture: CaptureInfo
    evaluation: FrameEvaluation
    diagnostics: tuple[Diagnostic, ...]
    choice: Choice
    imported: tuple[tuple[str, Diagnostic], ...]

    @property
    def source(self) -> str:
        return self.capture.source

    @property
    def unreadable(self) -> tuple[Diagnostic, ...]:
        return tuple(self.evaluation.lights.skipped)


def evaluate_capture(
    path: str,
    engines: Sequence[str],
    options: Options,
    *,
    frame: int | None = None,
    scene: Path | None = None,
    method: str = "exact",
    placement: tuple[tuple[float, float, float], tuple[float, float, float, float]] | None = None,
    lit_varying: str = "vLit",
    on_error: OnError | str = OnError.COLLECT,
) -> Evaluated:
    """capture → scene → evaluation → method for ``engines`` on frame ``frame``'s lights.

    An engine given as ``renderdoc:VSOUT.csv[,...]`` is acdream's own output (§10), joined to
    the cell it draws; ``placement`` (origin, rotation) places that cell when the capture
    holds no geometry. ``method`` computes retail's colours (``auto``: the cheapest within
    half a step). Raises ``UsageError`` for a frame, spec or light set the inputs do not
    have, ``NothingToLight`` when no wall can be lit, other ``AclightError`` s for
    unreadable inputs.
    """
    specs = [e for e in engines if e.startswith(RENDERDOC_PREFIX)]
    ado = None
    spec = None
    if specs:
        # the RenderDoc reader costs 40 ms of start-up: loaded only when an export is given
        from .imports import acdream_output as ado

        spec = ado.parse_spec(specs[0])
    extra: list[Cell] = []
    if scene is not None:
        from .scene import load_scene  # tomllib and the scene models: only with --scene

        extra = list(load_scene(scene))
    info, assembler = stream_scene(path, frame, on_error)
    if not info.frames:
        raise _nothing_read(info)
    imported: tuple = ()
    exports = None
    if spec is not None:
        geometry_from_export = not extra and not assembler.cells
        if geometry_from_export and placement is None:
            raise UsageError(f"{info.source} holds no cell geometry: give --cell-origin x,y,z (and"
                             " --cell-rotation w,x,y,z) to place the walls of the RenderDoc export")
        exports = ado.read_exports(spec)
        if geometry_from_export:
            cell, imported = ado.renderdoc_cell(spec, exports, *placement)
            extra = [cell]
    lit, notes = assembler.scene(extra)
    modelled = [e for e in engines if not e.startswith(RENDERDOC_PREFIX)]
    evaluation = evaluate_frame(lit, modelled, options)
    if spec is not None:
        evaluation, joined = ado.attach_renderdoc(evaluation, spec, exports, lit_varying=lit_varying)
        imported = (*imported, *joined)
    diagnostics = (*info.diagnostics, *notes, *evaluation.diagnostics)
    if not any(c.geometry.walls for c in evaluation.cells):
        raise NothingToLight(
            f"{info.source}: no cell with a wall to light ({len(evaluation.cells)} usable cells;"
            " bake_vertices.cdb needs $t13/$t14 for the triangles)", info.source, diagnostics)
    evaluation, choice = apply_method(evaluation, method)  # only once there is a wall to show
    return Evaluated(info, evaluation, diagnostics, choice, tuple(imported))


def engine_name(engine: str) -> str:
    """The name an engine's results go by: a ``renderdoc:…`` spec's is ``renderdoc``."""
    return "renderdoc" if engine.startswith(RENDERDOC_PREFIX) else engine


def _method_doc(choice: Choice) -> MethodDoc:
    return _contracts().MethodDoc(chosen=choice.method, tolerance_steps=choice.tolerance, reasons=list(choice.reasons))


# ----------------------------------------------------------------------------- eval


@dataclass(frozen=True)
class EvalResult:
    """Each wall's brightness under each engine (``aclight eval``)."""

    evaluated: Evaluated
    engines: tuple[str, ...]
    ground_truth: tuple[GroundTruth, ...]

    def document(self) -> EvalDocument:
        c = _contracts()
        ev = self.evaluated.evaluation
        places = ev.places()
        return c.EvalDocument(
            source=self.evaluated.source, frame=ev.frame.index, engines=list(self.engines),
            method=_method_doc(self.evaluated.choice),
            walls=[c.eval_wall(b, places[b.wall]) for name in self.engines for b in ev.brightness(name)],
            ground_truth=list(self.ground_truth), diagnostics=list(self.evaluated.diagnostics),
        )


def eval_capture(path: str, engines: Sequence[str], options: Options, **route) -> EvalResult:
    """``evaluate_capture`` and, with retail among the engines, its bake against the
    captured vertex colours."""
    evaluated = evaluate_capture(path, engines, options, **route)
    truths = evaluated.evaluation.ground_truth() if "retail" in engines else ()
    return EvalResult(evaluated, tuple(engines), tuple(truths))


# ----------------------------------------------------------------------------- diff


@dataclass(frozen=True)
class DiffResult:
    """Engine b against engine a, wall by wall (``aclight diff CAPTURE``).

    tolerance_steps : the tolerance in 8-bit steps (of Y and of each channel).
    rows            : each wall's comparison with both engines' brightness, in wall order.
    causes          : why each wall that does not match differs.
    groups          : (cause, walls) most walls first.
    """

    evaluated: Evaluated
    a: str
    b: str
    tolerance_steps: float
    rows: tuple[tuple[WallComparison, WallBrightness, WallBrightness], ...]
    causes: dict[str, tuple[Cause, ...]]
    groups: list[tuple[str, list[str]]]

    @property
    def comparisons(self) -> tuple[WallComparison, ...]:
        return tuple(c for c, _, _ in self.rows)

    @property
    def differ(self) -> tuple[WallComparison, ...]:
        """Walls that differ under every scenario the models allow: the gate."""
        return tuple(c for c in self.comparisons if c.verdict not in ("matches", "undetermined"))

    @property
    def undetermined(self) -> tuple[WallComparison, ...]:
        return tuple(c for c in self.comparisons if c.verdict == "undetermined")

    @property
    def places(self) -> dict[str, WallPlace]:
        return self.evaluated.evaluation.places()

    @property
    def leaked_sets(self) -> tuple[str, ...]:
        return tuple(d.message for d in self.evaluated.evaluation.diagnostics if d.code == "d2-leaked-set")

    @property
    def has_range(self) -> bool:
        return any(x.range is not None for _, ba, bb in self.rows for x in (ba, bb))

    def document(self) -> DiffDocument:
        c = _contracts()
        places = self.places
        return c.DiffDocument(
            source=self.evaluated.source, frame=self.evaluated.evaluation.frame.index, a=self.a, b=self.b,
            tolerance=self.tolerance_steps * STEP, tolerance_steps=self.tolerance_steps,
            method=_method_doc(self.evaluated.choice),
            walls=[c.diff_wall(w, ba, bb, places[w.wall], self.causes.get(w.wall, ())) for w, ba, bb in self.rows],
            summary=c.DiffSummary(
                walls=len(self.rows), differ=len(self.differ), undetermined=len(self.undetermined),
                by_cause=[c.ByCause(cause=code, walls=walls, what=CAUSES[code][0], fix=CAUSES[code][1])
                          for code, walls in self.groups],
            ),
            leaked_set="; ".join(self.leaked_sets) or None,
            diagnostics=[c.SourcedDiagnostic(**d.model_dump()) for d in self.evaluated.diagnostics]
            + [c.SourcedDiagnostic(**d.model_dump(), source=src) for src, d in self.evaluated.imported],
        )


def diff_capture(path: str, a: str, b: str, options: Options, *, tolerance_steps: float = 1.0,
                 **route) -> DiffResult:
    """``evaluate_capture`` for engines a and b, each wall compared (``evaluate.compare``)
    within ``tolerance_steps`` 8-bit steps, and why each wall that differs does."""
    evaluated = evaluate_capture(path, [a, b], options, **route)
    b = engine_name(b)
    ev = evaluated.evaluation
    ba, bb = ev.brightness(a), ev.brightness(b)
    comparisons = compare(ba, bb, tolerance_steps=tolerance_steps)
    by_a, by_b = {x.wall: x for x in ba}, {x.wall: x for x in bb}
    causes = {c.wall: tuple(difference_causes(ev, c.wall, a, b, c)) for c in comparisons if c.verdict != "matches"}
    rows = tuple((c, by_a[c.wall], by_b[c.wall]) for c in comparisons)
    return DiffResult(evaluated, a, b, tolerance_steps, rows, causes, group_causes(causes))


# ----------------------------------------------------------------------------- explain


@dataclass(frozen=True)
class ExplainResult:
    evaluated: Evaluated
    engine: str
    explanation: WallExplanation

    def document(self) -> ExplainDocument:
        return self.explanation


def explain_capture(path: str, wall: str, engine: str, options: Options, **route) -> ExplainResult:
    """One wall's vertices under one engine: each light's term, the running sum, the cuts.
    A wall the scene does not have is a ``WallChoiceError`` (a ``UsageError``) naming the
    walls it has."""
    evaluated = evaluate_capture(path, [engine], options, method="exact", **route)
    name = engine_name(engine)
    return ExplainResult(evaluated, name, evaluated.evaluation.explain(wall, name))


# ----------------------------------------------------------------------------- two captures


@dataclass(frozen=True)
class CaptureDiffResult:
    """Two captures' lights, one frame of each (``aclight diff A B``)."""

    a: CaptureInfo
    b: CaptureInfo
    diff: LightDiff

    @property
    def identical(self) -> bool:
        return self.diff.identical

    def document(self) -> CaptureDiffDocument:
        return _contracts().CaptureDiffDocument.of(self.diff)


def _pick_frame(path: str, index: int | None, on_error: OnError | str) -> tuple[CaptureInfo, Frame]:
    from .capdiff import FrameSelector  # the two-capture diff's alone: a diff of one does without it

    with open_frames(path, on_error) as (stream, frames):
        selector = FrameSelector(stream.source, index)
        for f in frames:
            selector.add(f)
        info = _info(stream, selector.frames)
    if not info.frames:
        raise _nothing_read(info)
    return info, selector.chosen()


def diff_two_captures(path_a: str, path_b: str, frame: int | None = None,
                      on_error: OnError | str = OnError.COLLECT) -> CaptureDiffResult:
    """The lights of one frame of b against one frame of a (``capdiff``), each capture
    streamed: frame ``frame`` of each (negative counts from the end), by default the last
    whose world_lights header was dumped."""
    from .capdiff import diff_lights

    info_a, frame_a = _pick_frame(path_a, frame, on_error)
    info_b, frame_b = _pick_frame(path_b, frame, on_error)
    return CaptureDiffResult(info_a, info_b, diff_lights(frame_a, frame_b, a_source=info_a.source, b_source=info_b.source))
