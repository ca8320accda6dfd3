"""The cdb capture scripts shipped in the package (aclight/data/scripts/), found and
described, and written out in a form cdb reads."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .errors import ChoiceError

from .bundled import scripts_dir

SCRIPT_DIR = scripts_dir()

# name -> (function it breaks at, what it captures)
SCRIPTS = {
    "world_lights": (
        "DrawEnvCell",
        "the counts, ambient, sun and every static and dynamic RenderLight",
    ),
    "hardware_lights": (
        "config_hardware_light",
        "the light passed in and the D3DLIGHT9 it produces",
    ),
    "bake_vertices": (
        "SetStaticLightingVertexColors",
        "the cell's id, placement, vertex buffer (position, normal, baked diffuse), triangles",
    ),
    "envcell_lighting": (
        "minimize_envcell_lighting",
        "which lights get hardware slots",
    ),
}


@dataclass(frozen=True)
class Script:
    name: str
    breaks_at: str
    summary: str
    path: Path


def all_scripts() -> list[Script]:
    return [Script(n, b, s, SCRIPT_DIR / f"{n}.cdb") for n, (b, s) in SCRIPTS.items()]


def script_bytes(script: Script) -> bytes:
    """The script as cdb reads it from a file: ASCII, CRLF line ends (what Windows tools
    write; cdb takes LF too). A non-ASCII character would reach cdb as the code page's
    guess, so it is refused rather than written."""
    text = script.path.read_text(encoding="utf-8")
    try:
        data = text.encode("ascii")
    except UnicodeEncodeError as exc:
        raise ValueError(f"{script.path.name}: character {text[exc.start]!r} is not ASCII") from None
    return data.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n")


def get_script(name: str) -> Script:
    key = name.removesuffix(".cdb")
    for script in all_scripts():
        if script.name == key:
            return script
    raise ChoiceError("script", name, list(SCRIPTS))
