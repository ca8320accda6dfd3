"""The project's exceptions, grouped by the stage that raises them: one root, narrow
subclasses.

::

    AclightError
    ├── UsageError          a name, number or frame the command line gave is not valid  (exit 2)
    │   └── ChoiceError     ... a name that is not one of the valid choices, with "did you mean"
    ├── InputError          a file that cannot be opened or read at all                   (exit 3)
    ├── LocatedError        a problem at a place in an input file: ``source:line: message``
    │   └── CaptureError    capture/parse: the parser asked to stop on the first error
    ├── SceneStageError     scene: no lights or no cells to light, an unusable cell
    ├── EngineStageError    engine/method: inputs an engine or a method refuses
    ├── ImportStageError    import: data from elsewhere (RenderDoc exports) that cannot be used
    └── ReportStageError    report/render: a picture or report that cannot be made

Library code raises these; only the CLI turns them into messages and exit codes: a
``UsageError`` (whatever its stage, e.g. ``evaluate.FrameChoiceError``) exits 2, every other
``AclightError`` 3. The stage classes are bases for the modules' own errors
(``evaluate.EvaluateError``, ``render.RenderError``, ``imports.renderdoc.RenderDocError``, ...)
so a caller can catch one stage without knowing its modules.
"""

from __future__ import annotations

import difflib
import enum
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # schemas imports pydantic; errors stays importable without it
    from .schemas import Diagnostic


class AclightError(Exception):
    """Root of every error aclight raises on purpose."""


class UsageError(AclightError, ValueError):
    """A value the user chose that is not valid: an option, a name, a frame number."""


class InputError(AclightError):
    """An input that cannot be read at all (missing file, a directory, no permission)."""


class LocatedError(AclightError):
    """A problem at a place in an input file: ``str()`` is ``source:line: message``."""

    def __init__(self, source: str, line: int | None, message: str) -> None:
        self.source = source
        self.line = line
        self.message = message
        where = f"{source}:{line}" if line is not None else source
        super().__init__(f"{where}: {message}")


class CaptureError(LocatedError):
    """A problem inside a capture, raised when the caller asked to stop on the first one
    (``OnError.RAISE``). ``diagnostics`` holds what was found up to then, the one that
    stopped the parse last, so nothing the collecting parse would have said is lost."""

    def __init__(self, source: str, line: int | None, message: str,
                 diagnostics: Sequence[Diagnostic] = ()) -> None:
        super().__init__(source, line, message)
        self.diagnostics: tuple[Diagnostic, ...] = tuple(diagnostics)


class SceneStageError(AclightError, ValueError):
    """A scene that cannot be assembled from a capture: no lights, no cells, a cell that
    cannot be placed."""


class EngineStageError(AclightError, ValueError):
    """Inputs an engine or an evaluation method refuses."""


class ImportStageError(AclightError, ValueError):
    """Data from another tool (a RenderDoc export of acdream) that cannot be used."""


class ReportStageError(AclightError, ValueError):
    """A report or picture that cannot be made (an unwritable file, an unknown format)."""


class ChoiceError(UsageError):
    """A name that is not one of the valid choices (an engine, a method, a script)."""

    def __init__(self, what: str, name: str, valid: Sequence[str]) -> None:
        self.name = name
        self.valid = list(valid)
        close = difflib.get_close_matches(name, self.valid, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        super().__init__(f"unknown {what} {name!r}{hint} (valid: {', '.join(self.valid)})")


class OnError(str, enum.Enum):
    """What a reader does with an error in its input: collect it as a diagnostic and go
    on (the default: a broken capture still shows every light that could be read), or
    raise a ``CaptureError`` at the first one."""

    COLLECT = "collect"
    RAISE = "raise"

    @classmethod
    def of(cls, value: OnError | str) -> OnError:
        """The member for ``value``: a member, or its exact value as a string (the spelling
        readers took before this Enum). Anything else is a ``ValueError`` naming the valid
        ones, so that a misspelling ("Raise") is not silently read as collect."""
        if isinstance(value, cls):
            return value
        try:
            return cls(value)
        except ValueError:
            raise ChoiceError("on_error", str(value), [m.value for m in cls]) from None


def input_error(path: object, exc: OSError, kind: str, hint: str = "") -> InputError:
    """The one-line ``InputError`` for an input file that could not be opened or read.

    kind : what the file should have been ("capture", "scene file"), for a directory.
    hint : what such a file holds, said when the file is missing.
    """
    if isinstance(exc, FileNotFoundError):
        return InputError(f"{path}: no such file" + (f" ({hint})" if hint else ""))
    if isinstance(exc, IsADirectoryError):
        return InputError(f"{path}: is a directory, not a {kind}")
    if isinstance(exc, PermissionError):
        return InputError(f"{path}: permission denied")
    return InputError(f"{path}: cannot be read ({exc.strerror or exc})")
