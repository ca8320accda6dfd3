"""The `aclight` command. The only module that prints; commands hold no logic of their own:
each parses its options, calls ``aclight.pipeline`` (or the producer it needs), prints the
report layer's renderables of the typed result and sets the exit code.

Exit codes: 0 fine; 1 findings (diagnostics under --strict, walls that differ in `diff`);
2 usage (``errors.UsageError``); 3 unreadable input (any other ``AclightError``); 4 an
internal error (a bug).
"""

from __future__ import annotations

import contextlib
import copy
import enum
import functools
import inspect
import json
import math
import os
import re
import sys
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text
from typer import exceptions as typer_errors
from typer._click import exceptions as click_errors

from . import __version__
from .allocator import keep_freed_memory
from .bundled import resolve_capture
from .errors import AclightError, ChoiceError, InputError, UsageError, input_error
from .names import ENGINE_NAMES, METHOD_NAMES
from .schemas import Capture, Diagnostic

# The commands import the rest of aclight (the engines, numpy, the pipeline, the report
# layer) when they run, so that --version, --help and `scripts` start without them and
# `aclight diff hall` stays under half a second cold (`aclight bench diff`).

EXIT_OK, EXIT_FINDINGS, EXIT_USAGE, EXIT_INPUT = 0, 1, 2, 3

app = typer.Typer(
    name="aclight",
    help="Read cdb captures of the Asheron's Call retail client's lights; compare its "
    "lighting with acdream's.",
    no_args_is_help=True,
    add_completion=True,
    rich_markup_mode="rich",
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)
bench_app = typer.Typer(
    help="Speed against accuracy of the evaluation methods (and `bench parse`, `bench diff`).",
    invoke_without_command=True,
    context_settings={"help_option_names": ["-h", "--help"]},
)
app.add_typer(bench_app, name="bench")

class _TrimmedLines:
    """A text stream that drops the spaces rich pads each line with, for output that is
    piped or captured (a file or a diff should not carry trailing blanks). It writes to
    whatever ``sys.stdout`` / ``sys.stderr`` is at the time, as rich itself does."""

    def __init__(self, stderr: bool) -> None:
        self._stderr = stderr
        self._pending = ""

    @property
    def _stream(self):
        return sys.stderr if self._stderr else sys.stdout

    def write(self, text: str) -> int:
        *lines, self._pending = (self._pending + text).split("\n")
        for line in lines:
            self._stream.write(line.rstrip(" ") + "\n")
        return len(text)

    def flush(self) -> None:
        if self._pending:
            self._stream.write(self._pending.rstrip(" "))
            self._pending = ""
        self._stream.flush()

    def isatty(self) -> bool:
        return False


def _console(stderr: bool = False) -> Console:
    """A terminal console as wide as the terminal; piped output 120 columns unless COLUMNS
    says otherwise (rich would wrap tables at 80), without trailing spaces."""
    # markup and emoji off: captured text ("[/x]" in a trigger, ":100:" in "file:100:")
    # is shown as it is, never read as styling; the project styles with Text objects
    probe = Console(stderr=stderr)
    if probe.is_terminal:
        return Console(stderr=stderr, highlight=False, markup=False, emoji=False)
    width = None if os.environ.get("COLUMNS") else 120
    return Console(file=_TrimmedLines(stderr), highlight=False, markup=False, emoji=False, width=width)


out = _console()
err = _console(stderr=True)


def fail(message: str, code: int) -> typer.Exit:
    err.print(f"aclight: error: {message}", markup=False, highlight=False, soft_wrap=True)
    return typer.Exit(code)


def _version(value: bool) -> None:
    if value:
        out.print(f"aclight {__version__}")
        raise typer.Exit(EXIT_OK)


@app.callback()
def main_callback(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    """aclight: what the retail client lights, and how acdream differs."""
    global out, err
    # the terminal (or COLUMNS) as it is for this run, not as it was at import
    out, err = _console(), _console(stderr=True)


def _is_finding(d: Diagnostic) -> bool:
    return d.severity in ("error", "warning")


def _load(path: str) -> Capture:
    from .pipeline import read_capture

    with _exit_codes():
        return read_capture(path)


def _print_diagnostics(capture: Capture) -> None:
    from . import report

    if not capture.diagnostics:
        return
    if err.is_terminal:
        err.print(report.diagnostics_table(capture.source, capture.diagnostics))
    else:
        for d in capture.diagnostics:
            err.print(report.diagnostic_line(capture.source, d), markup=False, soft_wrap=True)


def _nothing_read(capture) -> bool:
    if isinstance(capture, Capture):
        return not capture.frames
    return not capture.frame_count


def _json_dump(document) -> None:
    sys.stdout.write(document)
    sys.stdout.write("\n")
    sys.stdout.flush()


@app.command()
def parse(
    files: Annotated[list[str], typer.Argument(help="cdb logs; - reads standard input.")],
    as_json: Annotated[bool, typer.Option("--json", help="One JSON document on stdout.")] = False,
    strict: Annotated[
        bool, typer.Option("--strict", help="Exit 1 when any error or warning is found.")
    ] = False,
    frame: Annotated[
        Optional[int], typer.Option("--frame", "-f", help="Show only this frame (0-based; negative counts from the end).")
    ] = None,
) -> None:
    """Every light of every breakpoint hit: its values and the path the client sends it down."""
    from . import report

    if as_json:
        captures: list = _stream_json(files, frame)
    else:
        captures = [_load(f) for f in files]
    unreadable = [c for c in captures if _nothing_read(c)]
    for capture in captures:
        if isinstance(capture, Capture):
            frames = capture.frames
            if frame is not None:
                if not -len(frames) <= frame < len(frames):
                    raise fail(
                        f"{capture.source}: no frame {frame} (it has {len(frames)}; -1 is the last)", EXIT_USAGE
                    )
                frames = [frames[frame]]
            out.print(report.capture_view(capture, frames))
        _print_diagnostics(capture)
    for capture in unreadable:
        err.print(
            f"aclight: error: {capture.source}: no cdb dump aclight can read (world_lights,"
            " cells or hardware slots)",
            markup=False,
            soft_wrap=True,
        )
    if unreadable:
        raise typer.Exit(EXIT_INPUT)
    if as_json and frame is not None:
        for capture in captures:
            if not -capture.frame_count <= frame < capture.frame_count:
                msg = f"{capture.source}: no frame {frame} (it has {capture.frame_count}; -1 is the last)"
                raise fail(msg, EXIT_USAGE)
    if strict and any(_is_finding(d) for c in captures for d in c.diagnostics):
        raise typer.Exit(EXIT_FINDINGS)


@dataclass(frozen=True)
class _Streamed:
    """What is left of a capture `parse --json` wrote while reading it."""

    source: str
    diagnostics: list[Diagnostic]
    frame_count: int


def _stream_json(files: list[str], frame: int | None) -> list[_Streamed]:
    """`parse --json`: each capture written to stdout while it is read, so memory stays
    that of a batch of frames whatever the log's size."""
    from .bundled import resolve_capture
    from .parse import open_capture, write_json

    stdout = sys.stdout
    many = len(files) > 1
    done = []
    if many:
        stdout.write('{"captures":[')
    for k, path in enumerate(files):
        try:
            fs = open_capture(resolve_capture(path))
        except InputError as exc:
            raise fail(str(exc), EXIT_INPUT) from None
        if k:
            stdout.write(",")
        try:
            writer = write_json(fs, stdout, frame)
        except OSError as exc:
            raise fail(f"{path}: read failed ({exc.strerror})", EXIT_INPUT) from None
        finally:
            if fs.stream is not sys.stdin.buffer:
                fs.stream.close()
        done.append(_Streamed(fs.source, fs.diagnostics, writer.frames_seen))
    if many:
        stdout.write("]}")
    stdout.write("\n")
    stdout.flush()
    return done


def _engine_names() -> list[str]:
    from .engines import ENGINES

    return list(ENGINES)


def _method_choice(name: str) -> str:
    if name == "auto":  # the default: no need to load the methods to accept it
        return name
    from .methods import METHODS

    valid = ["auto", *METHODS]
    if name not in valid:
        raise typer.BadParameter(str(ChoiceError("method", name, valid)).removeprefix("unknown method "))
    return name


MethodOpt = Annotated[
    str,
    typer.Option("--method", "-m", callback=_method_choice,
                 help="How every engine's vertex colours are computed (auto: the cheapest within half a step)."),
]


class _Choices:
    """Engine names for typer, from the one registry."""

    @staticmethod
    def engine_or_import(value: str) -> str:
        """An engine, or acdream's own output as ``renderdoc:VSOUT.csv[,key=value...]``."""
        if value.startswith("renderdoc:"):
            return value
        return _Choices.engine(value)

    @staticmethod
    def engine(value: str) -> str:
        from .engines import get_engine

        try:
            return get_engine(value).name
        except AclightError as exc:
            raise typer.BadParameter(str(exc)) from None


def _options(diffuse_val, quantize, fixes, fixd_set="pool", leak=None, leak_point=None):
    """The engines' ``Options`` from the command line; ``fixes`` is (fix_d1, .., fix_d4)."""
    from .engines import Options

    point = None
    if leak_point:
        try:
            point = tuple(float(x) for x in leak_point.split(","))
            if len(point) not in (3, 4):
                raise ValueError
        except ValueError:
            raise fail(f"--leak-point takes x,y,z[,r] in metres, not {leak_point!r}", EXIT_USAGE) from None
    if leak == "point" and point is None:
        raise fail("--leak point needs --leak-point x,y,z[,r]", EXIT_USAGE)
    try:
        return Options(
            diffuse_val=diffuse_val, quantize=quantize,
            fix_d1=fixes[0], fix_d2=fixes[1], fix_d3=fixes[2], fix_d4=fixes[3],
            fixd_set=getattr(fixd_set, "value", fixd_set), leak=leak, leak_point=point,
        )
    except AclightError as exc:
        raise fail(str(exc), EXIT_USAGE) from None


def _placement(origin: str | None, rotation: str):
    """(origin, rotation) from --cell-origin / --cell-rotation, or None without an origin."""
    if origin is None:
        return None
    try:
        o = tuple(float(x) for x in origin.split(","))
        q = tuple(float(x) for x in rotation.split(","))
        if len(o) != 3 or len(q) != 4 or not all(math.isfinite(x) for x in (*o, *q)) or not any(q):
            raise ValueError
    except ValueError:
        raise fail(f"--cell-origin takes x,y,z and --cell-rotation w,x,y,z (finite, not all zero);"
                   f" got {origin!r}, {rotation!r}", EXIT_USAGE) from None
    return o, q


def _leak_choice(value: str | None) -> str | None:
    from .engines.acdream import FIXED_MEMBERS

    if value is None:
        return None
    valid = [*FIXED_MEMBERS, "point"]
    if value in valid or re.fullmatch(r"object:[SD]\d+", value):
        return value
    raise typer.BadParameter(str(ChoiceError("D-2 member", value, [*valid, "object:S<n>", "object:D<n>"])))


def _non_negative(name: str, upper: float | None = None):
    """A callback that takes only a finite number ≥ 0 (and ≤ ``upper``)."""
    def check(value):
        if value is None:
            return value
        if not math.isfinite(value) or value < 0 or (upper is not None and value > upper):
            top = f" and ≤ {upper:g}" if upper is not None else ""
            raise typer.BadParameter(f"{value!r}: {name} is a finite number ≥ 0{top}")
        return value

    return check


def _positive(name: str):
    def check(value):
        if value is None:
            return value
        if not math.isfinite(value) or value <= 0:
            raise typer.BadParameter(f"{value!r}: {name} is a finite number > 0")
        return value

    return check


DiffuseOpt = Annotated[
    float, typer.Option("--diffuse-val", callback=_non_negative("m"),
                        help="m, the material's ambient/diffuse value (retail), ≥ 0.")
]
QuantizeOpt = Annotated[
    bool, typer.Option("--quantize/--no-quantize", help="Store the retail bake as bytes.")
]
FixD1Opt = Annotated[
    Optional[bool],
    typer.Option("--fix-d1/--no-fix-d1", help="D-1 fixed: clamp acdream's light sum alone (default: per engine)."),
]
FixD2Opt = Annotated[
    Optional[bool],
    typer.Option("--fix-d2/--no-fix-d2", help="D-2 fixed: the shell binds its own light set (default: per engine)."),
]
FixD3Opt = Annotated[
    Optional[bool],
    typer.Option("--fix-d3/--no-fix-d3", help="D-3 fixed: static lights take the wrap, not OBJECT mode (default: fixed)."),
]
FixD4Opt = Annotated[
    Optional[bool],
    typer.Option("--fix-d4/--no-fix-d4", help="D-4 fixed: no sun on the shell (default: per engine)."),
]


class FixDSet(str, enum.Enum):
    """The shell's own set under Fix D-2 (``aclight.engines.base.FIXD_SETS``)."""

    pool = "pool"
    sphere8 = "sphere8"


FixDSetOpt = Annotated[
    FixDSet,
    typer.Option("--fixd-set",
                 help="The shell's own set under Fix D-2: the whole pool (as shipped) or the design note's 8."),
]
LeakOpt = Annotated[
    Optional[str],
    typer.Option("--leak", callback=_leak_choice,
                 help="Pin D-2 to one light set: empty, viewer-x8, player, cell, object:S3, point (default: all)."),
]
LeakPointOpt = Annotated[
    Optional[str],
    typer.Option("--leak-point", help="x,y,z[,r] (m): add the set selected there to D-2's family."),
]


RENDERDOC_HELP = ("acdream's own output: renderdoc:VSOUT.csv[,vsin=VSIN.csv][,lightset=FILE][,lights=FILE]"
                  "[,stride=8][,instance=0][,cell=ID] (see README, Comparing with acdream itself)")
CellOriginOpt = Annotated[
    Optional[str], typer.Option("--cell-origin", help="x,y,z (m): where a RenderDoc export's cell stands, for a capture with no geometry.")
]
CellRotationOpt = Annotated[str, typer.Option("--cell-rotation", help="w,x,y,z: that cell's rotation.")]
LitVaryingOpt = Annotated[
    str, typer.Option("--lit-varying", help="The vertex output that holds acdream's lit, in a RenderDoc export.")
]
MODEL_OPTIONS = (
    ("diffuse_val", DiffuseOpt, 1.0),
    ("quantize", QuantizeOpt, True),
    ("fix_d1", FixD1Opt, None),
    ("fix_d2", FixD2Opt, None),
    ("fix_d3", FixD3Opt, None),
    ("fix_d4", FixD4Opt, None),
    ("fixd_set", FixDSetOpt, FixDSet.pool),
    ("leak", LeakOpt, None),
    ("leak_point", LeakPointOpt, None),
)
"""The engines' model options, the same on every command that runs the engines."""


def _model_options(command):
    """Give a command the engines' model options (``MODEL_OPTIONS``, after its own) and hand
    them to it as one ``Options`` in its ``options`` parameter: declared once, not per command."""
    hints = typing.get_type_hints(command, include_extras=True)
    own = [p.replace(annotation=hints.get(p.name, p.annotation))
           for p in inspect.signature(command).parameters.values() if p.name != "options"]
    added = [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, annotation=annotation, default=default)
             for name, annotation, default in MODEL_OPTIONS]

    @functools.wraps(command)
    def with_options(**values):
        v = {name: values.pop(name) for name, _, _ in MODEL_OPTIONS}
        options = _options(v["diffuse_val"], v["quantize"], (v["fix_d1"], v["fix_d2"], v["fix_d3"], v["fix_d4"]),
                           v["fixd_set"], v["leak"], v["leak_point"])
        return command(options=options, **values)

    parameters = own + added
    with_options.__signature__ = inspect.Signature(parameters, return_annotation=None)  # type: ignore[attr-defined]
    with_options.__annotations__ = {p.name: p.annotation for p in parameters}
    return with_options


SceneOpt = Annotated[
    Optional[Path], typer.Option("--scene", help="A TOML file of hand-written cells to add.")
]
ExplainMethodOpt = Annotated[
    bool, typer.Option("--explain", help="Say which method auto chose and why.")
]
FrameOpt = Annotated[
    Optional[int], typer.Option("--frame", "-f", help="The frame whose lights are used (negative counts from the end;"
                                " default: the last that dumped world_lights).")
]


@contextlib.contextmanager
def _exit_codes():
    """The project's errors as one line and an exit code, chosen by the error's class: a
    ``UsageError`` (a frame, name or option the inputs do not have) 2, any other 3."""
    from .pipeline import NothingToLight

    try:
        yield
    except NothingToLight as exc:  # say what was skipped, then why nothing is left
        _print_found(exc.source, exc.diagnostics)
        raise fail(str(exc), EXIT_INPUT) from None
    except UsageError as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    except AclightError as exc:
        raise fail(str(exc), EXIT_INPUT) from None


def _print_found(source: str, diagnostics) -> None:
    from . import report

    for d in diagnostics:
        if d.severity != "info":
            err.print(report.diagnostic_line(source, d), markup=False, soft_wrap=True)


def _finish_imported(imported) -> None:
    """The export's own problems on stderr, with their files; exit 3 when any is an error
    (what could be matched has been shown by then)."""
    from . import report

    for src, d in imported:
        if d.severity != "info":
            err.print(report.diagnostic_line(src, d), markup=False, soft_wrap=True)
    if any(d.severity == "error" for _, d in imported):
        raise fail("acdream's RenderDoc export could not all be used: see the errors above", EXIT_INPUT)


@app.command("eval")
@_model_options
def eval_command(
    capture_file: Annotated[str, typer.Argument(metavar="CAPTURE", help="A cdb log.")],
    engine: Annotated[
        Optional[list[str]],
        typer.Option("--engine", "-e", callback=lambda v: [_Choices.engine(x) for x in v or []],
                     help="Engines to run (repeat; default: all)."),
    ] = None,
    scene: SceneOpt = None,
    frame: FrameOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON document on stdout.")] = False,
    method: MethodOpt = "auto",
    explain_method: ExplainMethodOpt = False,
    options=None,
) -> None:
    """Each wall's brightness under each engine, and the retail bake against the capture."""
    from . import pipeline, report

    with _exit_codes():
        result = pipeline.eval_capture(capture_file, engine or _engine_names(), options,
                                       scene=scene, frame=frame, method=method)
    if as_json:
        _json_dump(result.document().model_dump_json(exclude_unset=True))
        return
    out.print(report.eval_view(result, explain_method))
    _print_found(result.evaluated.source, result.evaluated.diagnostics)


def _steps_tolerance(value: float) -> float:
    """--tolerance in 8-bit steps; finite, ≥ 0; a luminance fraction (the old unit) is
    refused with the conversion."""
    if not math.isfinite(value) or value < 0:
        raise typer.BadParameter(f"{value!r}: the tolerance is a finite number of 8-bit steps, ≥ 0")
    if 0 < value < 0.05:
        raise typer.BadParameter(
            f"{value!r} looks like a luminance fraction: the tolerance is in 8-bit steps now"
            f" ({value!r} of luminance is --tolerance {value * 255:.3g})")
    return value


def _dumps(doc) -> str:
    """JSON with NaN and infinity as the strings the contracts use."""
    def fix(x):
        if isinstance(x, float) and not math.isfinite(x):
            return "NaN" if math.isnan(x) else ("Infinity" if x > 0 else "-Infinity")
        if isinstance(x, dict):
            return {k: fix(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [fix(v) for v in x]
        return x

    return json.dumps(fix(doc))


@app.command()
@_model_options
def diff(
    captures: Annotated[
        list[str], typer.Argument(metavar="CAPTURE [CAPTURE_B]", help="One capture: engine b against a on its walls. Two: their lights, added, removed and changed.")
    ],
    a: Annotated[str, typer.Option("--a", callback=_Choices.engine, help="Reference engine.")] = "retail",
    b: Annotated[str, typer.Option("--b", callback=_Choices.engine_or_import,
                                   help="Engine compared, or " + RENDERDOC_HELP + ".")] = "acdream",
    cell_origin: CellOriginOpt = None,
    cell_rotation: CellRotationOpt = "1,0,0,0",
    lit_varying: LitVaryingOpt = "vLit",
    allow_damaged: Annotated[
        bool, typer.Option("--allow-damaged", help="Compare even when some captured lights could not be read.")
    ] = False,
    render_to: Annotated[
        Optional[Path], typer.Option("--render", metavar="FILE", help="Also draw the picture of `aclight render` (.png or .svg).")
    ] = None,
    tolerance: Annotated[
        float, typer.Option(callback=lambda v: _steps_tolerance(v),
                            help="8-bit steps: the largest ΔY, and channel Δ once brightness matches, that still match.")
    ] = 1.0,
    scene: SceneOpt = None,
    frame: FrameOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON document on stdout.")] = False,
    method: MethodOpt = "auto",
    explain_method: ExplainMethodOpt = False,
    options=None,
) -> None:
    """Wall by wall, engine b against engine a; exit 1 when any wall differs."""
    from . import pipeline, report

    if len(captures) == 2:
        with _exit_codes():
            pair = pipeline.diff_two_captures(captures[0], captures[1], frame)
        if as_json:
            _json_dump(pair.document().model_dump_json())
        else:
            out.print(report.capture_diff_view(pair.diff))
        if not pair.identical:
            raise typer.Exit(EXIT_FINDINGS)
        return
    if len(captures) != 1:
        raise fail("diff takes one capture (engines) or two (their lights)", EXIT_USAGE)
    with _exit_codes():
        result = pipeline.diff_capture(
            captures[0], a, b, options, tolerance_steps=tolerance, scene=scene, frame=frame, method=method,
            placement=_placement(cell_origin, cell_rotation), lit_varying=lit_varying)
    evaluated = result.evaluated
    if as_json:
        _json_dump(result.document().model_dump_json(exclude_unset=True))
    else:
        out.print(report.diff_view(result, explain_method))
        _print_found(evaluated.source, evaluated.diagnostics)
    if render_to is not None:
        _write_picture(evaluated.evaluation, [result.a, result.b], render_to, "plan", result.a)
    _finish_imported(evaluated.imported)  # what could be matched was compared and shown
    unreadable = evaluated.unreadable
    if unreadable and not allow_damaged:
        # a gate must not read a corrupt capture as a regression (or as a pass)
        raise fail(f"{evaluated.source}: the capture is damaged: {len(unreadable)} light"
                   f"{'s' if len(unreadable) != 1 else ''} unreadable (first: {unreadable[0].message});"
                   " compare anyway with --allow-damaged", EXIT_INPUT)
    if result.differ:
        raise typer.Exit(EXIT_FINDINGS)


@app.command()
@_model_options
def explain(
    capture_file: Annotated[str, typer.Argument(metavar="CAPTURE", help="A cdb log.")],
    wall: Annotated[str, typer.Option("--wall", "-w", help="The wall, e.g. c0100/w3 (see aclight eval).")],
    engine: Annotated[str, typer.Option("--engine", "-e", callback=_Choices.engine_or_import,
                                        help="The engine, or " + RENDERDOC_HELP + ".")] = "acdream",
    scene: SceneOpt = None,
    frame: FrameOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON document on stdout.")] = False,
    cell_origin: CellOriginOpt = None,
    cell_rotation: CellRotationOpt = "1,0,0,0",
    lit_varying: LitVaryingOpt = "vLit",
    options=None,
) -> None:
    """One wall's vertices: each light's capped term, the running sum, and where clamps cut."""
    from . import pipeline, report

    with _exit_codes():
        result = pipeline.explain_capture(capture_file, wall, engine, options, scene=scene, frame=frame,
                                          placement=_placement(cell_origin, cell_rotation),
                                          lit_varying=lit_varying)
    if as_json:
        _json_dump(result.document().model_dump_json())
    else:
        out.print(report.explain_view(result.explanation, report.light_namer(result.evaluated.evaluation),
                                      out.width))
        _print_found(result.evaluated.source, result.evaluated.diagnostics)
    _finish_imported(result.evaluated.imported)


class View(str, enum.Enum):
    """How ``aclight render`` looks at the scene."""

    plan = "plan"
    eye = "eye"


def _write_picture(evaluation, engines, out_file: Path, view: str, reference: str) -> None:
    from .render import render as draw

    with _exit_codes():
        info = draw(evaluation, engines, out_file, view=view, reference=reference)
    err.print(f"picture written to {info.path} ({info.view} view; panels: {'; '.join(info.panels)})",
              markup=False, soft_wrap=True)
    for n in info.notes:
        err.print(f"  {n}", markup=False, soft_wrap=True)


@app.command()
@_model_options
def render(
    capture_file: Annotated[str, typer.Argument(metavar="CAPTURE", help="A cdb log.")],
    out_file: Annotated[Path, typer.Option("--out", "-o", metavar="FILE", help="The picture: .png or .svg.")],
    engine: Annotated[
        Optional[list[str]],
        typer.Option("--engine", "-e", callback=lambda v: [_Choices.engine(x) for x in v or []],
                     help="Engines to draw beside retail (repeat; default: acdream-fixd)."),
    ] = None,
    view: Annotated[View, typer.Option("--view", help="plan: each room unfolded from above, with the lights and"
                                       " their ranges; eye: from the player's eye.")] = View.plan,
    scene: SceneOpt = None,
    frame: FrameOpt = None,
    options=None,
) -> None:
    """A picture of the lit walls as each engine puts them on screen, and the ΔY map."""
    from . import pipeline

    engines = ["retail", *[e for e in (engine or ["acdream-fixd"]) if e != "retail"]]
    with _exit_codes():
        evaluated = pipeline.evaluate_capture(capture_file, engines, options, scene=scene, frame=frame)
    _write_picture(evaluated.evaluation, engines, out_file, view.value, "retail")


@app.command()
def stability(
    method: Annotated[
        Optional[list[str]], typer.Option("--method", "-m", help="Methods (rows; repeat; default: all and auto).")
    ] = None,
    condition: Annotated[
        Optional[list[str]], typer.Option("--condition", "-c", help="Conditions (columns; repeat; default: all).")
    ] = None,
    quantize: Annotated[
        bool, typer.Option("--quantize/--no-quantize", help="Store the bake as bytes (default off: errors show their size).")
    ] = False,
    engine: Annotated[
        Optional[list[str]],
        typer.Option("--engine", "-e", callback=lambda v: [_Choices.engine(x) for x in v or []],
                     help="Engines whose methods are mapped (repeat; default: every engine)."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="The map as JSON.")] = False,
) -> None:
    """Where each method breaks: method × condition → worst error in 8-bit steps."""
    from . import report
    from .engines import Options
    from .stability import stability_map

    try:
        smap = stability_map(method, condition, Options(quantize=quantize), engines=list(engine or []) or None)
    except ChoiceError as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    if as_json:
        _json_dump(smap.model_dump_json())
        return
    out.print(report.stability_table(smap))


@app.command()
def watch(
    log: Annotated[str, typer.Argument(help="The log cdb is writing (.logopen); - follows standard input.")],
    interval: Annotated[float, typer.Option(callback=_positive("--interval"), help="Seconds between polls.")] = 0.2,
    wait: Annotated[
        float, typer.Option(callback=_non_negative("--wait"), help="Seconds to wait for the log to appear.")
    ] = 30.0,
    timeout: Annotated[
        Optional[float], typer.Option(callback=_positive("--timeout"), help="Stop after this many seconds (default: never).")
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="One JSON document per completed frame (NDJSON) on stdout; no live view.")
    ] = False,
) -> None:
    """Follow a live log: the light table stays on screen, other hits update a status line."""
    from .live import follow
    from .report.live import WatchScreen

    try:
        result = follow(resolve_capture(log), None if as_json else WatchScreen(out), interval=interval, wait=wait,
                        timeout=timeout,
                        on_frame=(lambda frame: _json_dump(frame.model_dump_json())) if as_json else None)
    except InputError as exc:
        raise fail(str(exc), EXIT_INPUT) from None
    _print_diagnostics(result)


@app.command()
def capture(
    pid: Annotated[int, typer.Option("--pid", metavar="PID", help="Process id of the running acclient.exe.")],
    script: Annotated[
        Optional[list[str]], typer.Option("--script", metavar="NAME",
                                          help="Capture scripts to run, in order (repeat; default: world_lights).")
    ] = None,
    cdb: Annotated[str, typer.Option(help="Path of cdb.exe (default: cdb on PATH).")] = "cdb",
    out_log: Annotated[str, typer.Option("--out", help="Log to write.")] = "aclight-capture.log",
    frames: Annotated[
        Optional[int], typer.Option("--frames", metavar="N", min=1, help="Detach after N breakpoint hits were dumped.")
    ] = None,
    seconds: Annotated[
        Optional[float], typer.Option("--seconds", metavar="T", callback=_positive("--seconds"),
                                      help="Detach after T seconds.")
    ] = None,
    interval: Annotated[float, typer.Option(callback=_positive("--interval"), help="Seconds between polls.")] = 0.2,
) -> None:
    """Attach cdb to the client, run the scripts, follow the log; detach on Ctrl-C, --frames or --seconds.

    The client runs throughout: cdb resumes it (g), then breaks in, clears and detaches (qd)."""
    from . import capture as session
    from .live import follow
    from .report.live import WatchScreen
    from .scripts import get_script

    try:
        chosen = [get_script(name) for name in (script or ["world_lights"])]
    except AclightError as exc:
        raise fail(str(exc), EXIT_USAGE) from None

    def following(log, alive, stop):
        ended: list[str] = []
        wait = session.ATTACH_WAIT if seconds is None else min(seconds, session.ATTACH_WAIT)  # T bounds it all
        capture = follow(log, WatchScreen(out), interval=interval, wait=wait, alive=alive, stop=stop, ended=ended)
        return capture, (ended[0] if ended else "")

    def cdb_said(line: str) -> None:
        if line.strip():
            err.print(Text("cdb: ", style="dim") + Text(line), soft_wrap=True)

    try:
        run = session.run(cdb, pid, [s.path for s in chosen], out_log, following,
                          frames=frames, seconds=seconds, on_line=cdb_said)
    except session.CaptureSetupError as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    except session.CaptureNoLog as exc:
        raise fail(f"{exc} (cdb's words are above)", EXIT_INPUT) from None
    except InputError as exc:  # cdb is running but wrote no log in time
        raise fail(f"{exc}: cdb did not start the capture (its words are above)", EXIT_INPUT) from None
    if run.capture is not None:
        _print_diagnostics(run.capture)
    for d in run.problems:
        err.print(f"aclight: error: cdb output: {d.message} [{d.code}]", markup=False, soft_wrap=True)
    how = {"frames": f"{frames} dumps", "seconds": f"{seconds or 0:g} s", "interrupt": "Ctrl-C"}.get(run.stopped_by)
    if run.detached:
        err.print(f"aclight: stopped after {how or run.stopped_by}: cdb detached; the client keeps running",
                  markup=False, soft_wrap=True)
    if run.ended:
        raise fail("cdb did not answer the break-in and was ended; the client may have been ended with it",
                   EXIT_FINDINGS)
    if any(d.code == "attach-failed" for d in run.problems):
        raise fail(f"cdb could not attach to pid {pid} (exit code {run.exit_code})", EXIT_INPUT)
    if not run.detached and run.exit_code:
        raise fail(f"cdb exited with code {run.exit_code} (stopped by: {run.stopped_by})", EXIT_INPUT)
    if run.problems:
        raise typer.Exit(EXIT_FINDINGS)


@app.command()
def scripts(
    name: Annotated[Optional[str], typer.Argument(help="Print this script.")] = None,
    out_file: Annotated[
        Optional[Path], typer.Option("--out", "-o", metavar="FILE",
                                     help="Write the script here, as cdb reads it (ASCII, CRLF).")
    ] = None,
) -> None:
    """List the cdb capture scripts, or print one (save it with --out and run it with $$><)."""
    from .report.common import compact_table
    from .scripts import all_scripts, get_script, script_bytes

    if name is None:
        table = compact_table(title="cdb capture scripts (run in cdb with $$><path)", title_justify="left")
        table.add_column("name", no_wrap=True)
        table.add_column("breaks at", no_wrap=True)
        table.add_column("captures")  # the one column that wraps at 80
        for s in all_scripts():
            table.add_row(s.name, s.breaks_at, s.summary)
        out.print(table)
        folder = all_scripts()[0].path.parent if all_scripts() else None
        out.print("`aclight scripts NAME --out NAME.cdb` saves one for cdb; they are in", markup=False)
        out.print(f"  {folder}", markup=False, soft_wrap=True)  # a path stays whole
        return
    try:
        chosen = get_script(name)
    except AclightError as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    data = script_bytes(chosen)
    if out_file is None:
        sys.stdout.write(data.decode("ascii").replace("\r\n", "\n"))
        return
    try:
        out_file.write_bytes(data)
    except OSError as exc:
        raise fail(str(input_error(out_file, exc, "file to write")), EXIT_INPUT) from None
    err.print(f"wrote {out_file} ({len(data)} bytes); in cdb: $$><{out_file.resolve()}", markup=False,
              soft_wrap=True)


@app.command()
def schema(
    directory: Annotated[Path, typer.Option(help="Where the JSON Schemas go.")] = Path("schemas"),
    check: Annotated[
        bool, typer.Option("--check", help="Exit 1 when the files differ from the models.")
    ] = False,
) -> None:
    """Write the JSON Schema of every model into schemas/."""
    from .schemagen import schema_files

    stale = []
    for name, text in schema_files().items():
        path = directory / name
        if check:
            if not path.exists() or path.read_text(encoding="utf-8") != text:
                stale.append(str(path))
            continue
        directory.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        out.print(f"wrote {path}")
    if stale:
        err.print(f"aclight: stale schema files: {', '.join(stale)} (run aclight schema)")
        raise typer.Exit(EXIT_FINDINGS)


@app.command()
def fuzz(
    paths: Annotated[
        Optional[list[str]],
        typer.Argument(metavar="PATH", help="More captures or scene files (or folders of them) to mutate."),
    ] = None,
    mutants: Annotated[int, typer.Option("--mutants", "-n", min=1, help="How many mutants to try.")] = 2000,
    seed: Annotated[int, typer.Option("--seed", help="The campaign: the same seed makes the same mutants.")] = 0,
    timeout: Annotated[
        float, typer.Option("--timeout", callback=_positive("the time bound"), help="Seconds each mutant may take.")
    ] = 2.0,
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, help="Worker processes.")] = 2,
    save: Annotated[
        Optional[Path], typer.Option("--save", help="Write each finding's reproducer into this folder.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON document on stdout.")] = False,
) -> None:
    """Mutate every saved capture and scene file; exit 1 when a mutant crashes, hangs, breaks
    the JSON schema or --strict, or changes a light it did not touch."""
    from rich.progress import Progress

    from . import fuzz as fz

    try:
        targets = fz.find_targets(paths or ())
    except InputError as exc:
        raise fail(str(exc), EXIT_INPUT) from None
    with Progress(console=err, transient=True, disable=as_json or not err.is_terminal) as bar:
        task = bar.add_task("mutants", total=mutants)
        campaign = fz.run_campaign(targets, mutants, seed=seed, timeout=timeout, jobs=jobs,
                                   progress=lambda done, total: bar.update(task, completed=done))
    if save is not None:
        fz.save_findings(campaign, save)
    if as_json:
        _json_dump(json.dumps(campaign.as_dict()))
    else:
        out.print(_fuzz_view(campaign))
    if campaign.failures:
        raise typer.Exit(EXIT_FINDINGS)


def _fuzz_view(campaign):
    """The campaign as tables: mutants per kind, then each finding with its first reproducer."""
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    from . import report
    from .fuzz import HANG_RETRY_FACTOR, MUTATIONS

    order = {kind: n for n, kind in enumerate(MUTATIONS)}
    kinds = report.compact_table()
    for name, justify in (("mutation", "left"), ("tried", "right"), ("failed", "right")):
        kinds.add_column(name, justify=justify)
    for kind, tried in sorted(campaign.tried.items(), key=lambda kv: order.get(kv[0], len(order))):
        failed = campaign.failed.get(kind, 0)
        kinds.add_row(kind, f"{tried:,}", Text(f"{failed:,}", style="red" if failed else "green"))
    parts = [Text(f"aclight fuzz: {campaign.mutants:,} mutants of {sum(campaign.targets.values())} files"
                  f" ({', '.join(f'{n} {k}' for k, n in sorted(campaign.targets.items()))}), seed {campaign.seed},"
                  f" {campaign.seconds:.1f} s on {campaign.jobs} workers", style="bold"), kinds]
    if campaign.findings:
        found = Table(show_lines=False, box=None, pad_edge=False)
        for name in ("check", "mutants", "first reproducer"):
            found.add_column(name, overflow="fold")
        for f in campaign.findings.values():
            where = f.saved or f"{f.target}, mutant {f.index} ({f.kind})"
            size = f"{len(f.reproducer):,} bytes" + (", minimized" if f.minimized else "")
            found.add_row(Text(f.check, style="red"), f"{f.count:,}", Text(f"{f.message}\n  {where}; {size}"))
        parts.append(found)
    checks = ", ".join(f"{n:,} {c}" for c, n in campaign.by_check.items()) or "none"
    parts.append(Text(
        f"{campaign.failures:,} of {sum(campaign.tried.values()):,} mutants failed (failures by check: {checks});"
        f" {campaign.deep_runs:,} also ran the commands in process, {campaign.subprocess_runs:,} as a real"
        f" aclight process; {campaign.slow} over {campaign.timeout:g} s once but within"
        f" {HANG_RETRY_FACTOR}× on the retry", style="red" if campaign.failures else "green"))
    parts.append(Text(f"rerun: aclight fuzz --mutants {campaign.mutants} --seed {campaign.seed}"
                      f" --timeout {campaign.timeout:g} --jobs {campaign.jobs}"))
    return Group(*parts)


@bench_app.callback()
def bench_methods(
    ctx: typer.Context,
    scene: Annotated[
        Optional[list[str]],
        typer.Option("--scene", "-s", help="A generated scene (hall, town, dungeon, ladder, spread) or a capture; repeat. Default: all generated."),
    ] = None,
    method: Annotated[
        Optional[list[str]],
        typer.Option("--method", "-m", callback=lambda v: [_method_choice(x) for x in v or []],
                     help="Methods to run (repeat; default: all and auto)."),
    ] = None,
    engine: Annotated[
        Optional[list[str]],
        typer.Option("--engine", "-e", callback=lambda v: [_Choices.engine(x) for x in v or []],
                     help="Engines to evaluate (repeat; default: every engine; each with the methods that serve it)."),
    ] = None,
    runs: Annotated[int, typer.Option(help="Runs a method to take the median of.")] = 5,
    chart: Annotated[Optional[Path], typer.Option("--chart", help="Write the charts here (.png or .svg).")] = None,
    tolerance: Annotated[float, typer.Option(help="auto's tolerance, 8-bit steps.")] = 0.5,
    seed: Annotated[int, typer.Option(help="Seed of the generated scenes.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Figures as JSON.")] = False,
) -> None:
    """Each method on each scene: median time, speed-up over exact, errors per vertex and per
    wall; the targets as ratios measured in this run; charts with --chart."""
    if ctx.invoked_subcommand is not None:
        return
    from rich.progress import Progress

    from . import bench, report

    names = scene or list(bench.BENCH_SCENES)
    chosen = list(method) if method else None
    if runs < 1:
        raise fail(f"--runs must be at least 1; got {runs}", EXIT_USAGE)
    try:
        scenes = {name: bench.bench_scene(name, seed) for name in names}
    except InputError as exc:
        raise fail(str(exc), EXIT_INPUT) from None
    except AclightError as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    with Progress(console=err, transient=True, disable=as_json or not err.is_terminal) as bar:
        task = bar.add_task("bench", total=None)
        ceiling = bench.numpy_ceiling()
        notes: list[str] = []
        rows = bench.method_benchmark(
            scenes, chosen, runs=runs, tolerance_steps=tolerance,
            progress=lambda what: bar.update(task, description=what), engines=list(engine or []) or None, notes=notes,
        )
        bar.update(task, description="fragment clamp")
        fragments = bench.fragment_benchmark(scenes, runs=runs)
    peak = bench.evaluation_peak_mb("dungeon", seed) if "dungeon" in scenes else None
    checks = bench.target_checks(rows, ceiling, tolerance, peak)
    if chart is not None:
        from .report.charts import write_charts

        fronts = {s: bench.pareto_front([r for r in rows if r.scene == s]) for s in dict.fromkeys(r.scene for r in rows)}
        try:
            write_charts(rows, chart, fronts)
        except InputError as exc:
            raise fail(str(exc), EXIT_INPUT) from None
    if as_json:
        doc = {
            "numpy_ceiling_pairs_per_s": ceiling,
            "rows": [r.as_dict() for r in rows],
            "fragment_rows": [r.as_dict() for r in fragments],
            "targets": [dict(zip(("target", "measured", "needed", "met"), c)) for c in checks],
            "notes": notes,
        }
        _json_dump(_dumps(doc))
        return
    out.print(report.method_table(rows, ceiling))
    if fragments:
        out.print(report.fragment_table(fragments))
    if checks:
        out.print(report.targets_view(checks))
    for note in notes:
        out.print(note, markup=False)  # wrapped at words to the terminal
    if chart is not None:
        out.print(f"charts written to {chart}", markup=False, soft_wrap=True)


@bench_app.command("parse")
def bench_parse(
    size_mb: Annotated[float, typer.Option(callback=_positive("--size-mb"), help="Size of the large generated capture, MB (the small one is 10 MB).")] = 300.0,
    forms: Annotated[
        str, typer.Option(help="Comma-separated text forms to measure: dt, printf.")
    ] = "dt,printf",
    as_json: Annotated[bool, typer.Option("--json", help="Figures as JSON.")] = False,
) -> None:
    """`parse --json` speed (MB/s, against its target and the machine's floor) and peak
    memory, on generated captures of 10 MB and --size-mb."""
    from . import bench, report

    chosen = [f.strip() for f in forms.split(",") if f.strip()]
    try:
        rows = bench.parse_benchmark(chosen, size_mb)
    except AclightError as exc:
        raise fail(str(exc), EXIT_USAGE) from None
    memory = bench.memory_checks(rows)
    if as_json:
        _json_dump(json.dumps({"rows": [r.as_dict() for r in rows],
                               "memory": [m.as_dict() for m in memory]}))
        return
    out.print(report.parse_table(rows, memory))


@bench_app.command("diff")
def bench_diff(
    capture_file: Annotated[
        str, typer.Argument(metavar="CAPTURE", help="The capture to diff.")
    ] = "hall",
    runs: Annotated[int, typer.Option(help="Runs to take the median of.")] = 5,
    as_json: Annotated[bool, typer.Option("--json", help="Figures as JSON.")] = False,
) -> None:
    """`aclight diff` end to end from a cold start: median wall time and its import share."""
    from . import bench, report

    rows = [bench.cold_start(["diff", capture_file], runs), bench.cold_start(["--version"], runs)]
    if as_json:
        _json_dump(json.dumps([r.as_dict() for r in rows]))
        return
    out.print(report.cold_start_table(rows))


METAVARS = {
    "engine": "ENGINE", "a": "ENGINE", "b": "ENGINE", "method": "METHOD", "wall": "WALL", "leak": "SET",
    "leak_point": "X,Y,Z[,R]", "cell_origin": "X,Y,Z", "cell_rotation": "W,X,Y,Z", "tolerance": "STEPS",
    "frame": "N", "scene": "FILE", "out_log": "FILE", "chart": "FILE", "pid": "PID", "cdb": "PATH",
    "lit_varying": "NAME", "diffuse_val": "M", "interval": "SECONDS", "wait": "SECONDS", "timeout": "SECONDS",
    "size_mb": "MB", "runs": "N", "seed": "N", "forms": "dt,printf", "directory": "DIR", "condition": "CONDITION",
    "script": "NAME", "mutants": "N", "jobs": "N", "save": "DIR",
}
"""What each option's value is, for --help (typer would print Python type names)."""


_SLOW = object()


def _as_given(descriptor, param, value):
    """What typer's coercion makes of ``value`` where that is the value itself: no value
    (None), or a str, float, int or member given to a parameter of that type (a default,
    or a string option's text); else ``_SLOW``."""
    if value is None:  # as typer's RuntimeParam.coerce
        return () if param.multiple or param.nargs == -1 else None
    info = descriptor.parameter_info
    if (descriptor.file_annotation is not None or info.parser is not None or info.min is not None
            or info.max is not None or info.clamp):
        return _SLOW
    kind = descriptor.validation_annotation
    if param.multiple or param.nargs == -1:
        if (typing.get_origin(kind) is list and typing.get_args(kind) == (str,)
                and isinstance(value, (list, tuple)) and all(type(v) is str for v in value)):
            return list(value)
        return _SLOW
    if kind in (str, float, int) and type(value) is kind:
        return value
    if isinstance(kind, enum.EnumMeta) and type(value) is kind:
        return value
    return _SLOW


class _QuickCoercion:
    """Typer's coercion of one parameter, whose pydantic TypeAdapter is built only for a
    value that needs one (``_as_given``): building the adapters of the options a command
    line leaves at their defaults, and importing pydantic's plugin loader (importlib.metadata)
    for the first, cost a cold start some 25 ms. Same values, same errors."""

    def __init__(self, descriptor) -> None:
        self.descriptor = descriptor
        self.full = None

    def coerce(self, value, param, ctx):
        quick = _as_given(self.descriptor, param, value)
        if quick is not _SLOW:
            return quick
        if self.full is None:
            from typer._coercion import build_runtime_param

            self.full = build_runtime_param(self.descriptor)
        return self.full.coerce(value, param=param, ctx=ctx)


def _quick_coercion(param) -> None:
    """Give a typer parameter ``_QuickCoercion``, where this typer coerces through a runtime
    parameter built on first use (typer 0.2x); other typers are left as they are."""
    if getattr(param, "_runtime_param", False) is None and hasattr(param, "type_descriptor"):
        param._runtime_param = _QuickCoercion(param.type_descriptor)


def _tidy(command, choices=None) -> None:
    """--help that reads: flags without a type, values named by what they mean
    (``METAVARS``), arguments by their name alone, and the engine and method choices from
    their registries' names. Applied to the click command typer builds."""
    if choices is None:
        choices = {"ENGINE": f"Engines: {', '.join(ENGINE_NAMES)}.",
                   "METHOD": f"Methods: auto, {', '.join(METHOD_NAMES)}."}
    for param in command.params:
        _quick_coercion(param)
        if param.param_type_name == "argument":
            param.display_type_rich = lambda ctx: None  # its metavar says it
            continue
        if getattr(param, "is_flag", False) or param.secondary_opts:
            param.metavar = ""
        elif param.metavar is None and param.name in METAVARS:
            param.metavar = METAVARS[param.name]
        extra = choices.get(param.metavar or "")
        if extra and param.help and extra not in param.help:
            param.help = f"{param.help} {extra}"
    make_help = command.get_help_option

    def help_option(ctx, _make=make_help):
        option = _make(ctx)
        if option is not None:
            option.metavar = ""
            _quick_coercion(option)
        return option

    command.get_help_option = help_option
    if hasattr(command, "commands"):  # a group: its subcommands too
        for sub in command.commands.values():
            _tidy(sub, choices)


def _only(name: str | None) -> typer.Typer:
    """``app`` with the one command (or group) ``name`` names, when it names one: the others
    are left out of the click group; else ``app`` itself."""
    if name is None:
        return app
    commands = [c for c in app.registered_commands
                if (c.name or typer.main.get_command_name(c.callback.__name__)) == name]
    groups = [g for g in app.registered_groups if g.name == name]
    if len(commands) + len(groups) != 1:
        return app
    only = copy.copy(app)
    only.registered_commands, only.registered_groups = commands, groups
    return only


def cli_command(args: list[str] | None = None):
    """The click command behind ``aclight``, with the readable --help of ``_tidy``.

    Given the command line, a line that starts with a command's name gets a group that
    holds that command alone (building every command's parameters cost a cold start some
    15 ms): its usage, help and errors are the same. Without one (--help, --version, no
    command, an unknown name) or under shell completion, every command is built."""
    name = None
    if args and not args[0].startswith("-") and "_ACLIGHT_COMPLETE" not in os.environ:
        name = args[0]
    command = typer.main.get_command(_only(name))
    _tidy(command)
    return command


EXIT_INTERNAL = 4
"""An error in aclight itself (a bug), never a finding: a gate tells it apart from 1."""


def quiet_numeric_warnings() -> None:
    """Drop numpy's floating-point RuntimeWarnings (overflow, an invalid value in a cast or
    a product) raised in aclight or numpy: a hostile value (a vertex at FLT_MAX, a placement
    of infinity) printed two lines of numpy source per operation, while aclight reports the
    value itself as a diagnostic. ``--debug`` keeps them."""
    import warnings

    warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"(aclight|numpy)(\.|$)")


def main() -> None:
    """``aclight``: usage errors as one line (exit 2), an unexpected error as one line
    saying "internal error" (exit 4; ``--debug`` or ACLIGHT_DEBUG=1 shows the traceback)."""
    debug = "--debug" in sys.argv[1:] or os.environ.get("ACLIGHT_DEBUG") == "1"
    args = [a for a in sys.argv[1:] if a != "--debug"]
    if not debug:
        quiet_numeric_warnings()
    keep_freed_memory()
    command = cli_command(args)
    try:
        code = command.main(args=args, prog_name="aclight", standalone_mode=False)
    except click_errors.NoArgsIsHelpError:
        code = EXIT_USAGE  # typer has shown the help already
    except click_errors.UsageError as exc:
        where = f"aclight {exc.ctx.info_name}" if exc.ctx is not None and exc.ctx.parent is not None else "aclight"
        err.print(f"aclight: error: {' '.join(exc.format_message().split())} (see {where} -h)",
                  markup=False, soft_wrap=True)
        code = EXIT_USAGE
    except click_errors.ClickException as exc:
        err.print(f"aclight: error: {' '.join(exc.format_message().split())}", markup=False, soft_wrap=True)
        code = exc.exit_code
    except (KeyboardInterrupt, typer_errors.Abort):
        code = 130
    except Exception as exc:  # a bug: say so in one line, keep the traceback for --debug
        if debug:
            raise
        text = " ".join(str(exc).split())
        text = text if len(text) <= 200 else text[:197] + "..."
        err.print(f"aclight: internal error: {type(exc).__name__}: {text} (a bug in aclight; run again with"
                  " --debug for the traceback)", markup=False, soft_wrap=True)
        code = EXIT_INTERNAL
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
