"""What ships inside the package: the cdb capture scripts and the sample meeting-hall
capture, found with importlib.resources so a wheel installed anywhere finds them."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

DATA = files("aclight") / "data"
"""The package's data folder (a real folder: aclight installs unzipped)."""

CAPTURES = {"hall": "holtburg-meeting-hall.log", "holtburg-meeting-hall": "holtburg-meeting-hall.log"}
"""Names that stand for a bundled capture where a capture's path is asked for."""


def data_path(*parts: str) -> Path:
    return Path(str(DATA.joinpath(*parts)))


def scripts_dir() -> Path:
    return data_path("scripts")


def hall_capture() -> Path:
    return data_path(CAPTURES["hall"])


def resolve_capture(name: str) -> str:
    """``name`` itself when it is a file (or ``-``); the bundled capture it names when no
    such file exists (``hall``); else ``name`` unchanged, for the reader to report."""
    import os

    if name == "-" or Path(name).exists() or name not in CAPTURES:
        return name
    path = data_path(CAPTURES[name])
    try:  # as short as it can be said from here: it titles the tables
        relative = os.path.relpath(path)
    except ValueError:  # another drive on Windows
        return str(path)
    return relative if not relative.startswith("..") else str(path)
