"""Every command's table at 80 and at 120 columns holds every figure of its result: the
numbers its --json gives, formatted as the table shows them, each appear in the text."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from aclight.cli import app

ROOT = Path(__file__).resolve().parents[1]
HALL = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")
runner = CliRunner()


def text_and_json(width: int, *args: str) -> tuple[str, dict]:
    text = runner.invoke(app, list(args), env={"COLUMNS": str(width)}).stdout
    doc = json.loads(runner.invoke(app, [*args, "--json"]).stdout)
    return text, doc


def has(text: str, figure: str) -> bool:
    return re.search(rf"(?<![\d.]){re.escape(figure)}(?![\d])", text) is not None


def steps(x: float) -> str:
    return f"{x * 255:+.1f}"


@pytest.mark.parametrize("width", [80, 120])
def test_diff_shows_every_wall_figure(width):
    for b in ("acdream", "acdream-fixd"):
        text, doc = text_and_json(width, "diff", HALL, "--b", b)
        for w in doc["walls"]:
            line = next(line for line in text.splitlines() if line.startswith(w["wall"] + " "))
            assert has(line, f"{w['a_luminance']:.3f}"), (w["wall"], line)
            assert has(line, steps(w["delta_luminance"])), (w["wall"], line)
            assert has(line, f"{w['delta_e2000']:.1f}"), (w["wall"], line)
            if "range" in w:
                assert has(line, f"{w['range']['min']:.3f}") and has(line, f"{w['range']['max']:.3f}")
            else:
                assert has(line, f"{w['b_luminance']:.3f}")
            assert w["label"] in line
            if w["verdict"] != "matches":
                detail = " ".join(text.split())
                for d in w["delta_rgb_steps"]:
                    assert f"{d:+.1f}" in detail
        assert max(len(line) for line in text.splitlines()) <= width
        assert not any(line != line.rstrip() for line in text.splitlines())


@pytest.mark.parametrize("width", [80, 120])
def test_eval_shows_every_wall_under_every_engine(width):
    text, doc = text_and_json(width, "eval", HALL)
    by_wall: dict[str, list] = {}
    for w in doc["walls"]:
        by_wall.setdefault(w["wall"], []).append(w)
    for wall, rows in by_wall.items():
        line = next(line for line in text.splitlines() if line.startswith(wall + " "))
        assert has(line, f"{rows[0]['area']:.1f}") and rows[0]["label"] in line, line
        for w in rows:
            figures = [w["range"]["min"], w["range"]["max"]] if "range" in w else [w["luminance"]]
            for y in figures:
                assert has(line, f"{y:.3f}"), (wall, w["engine"], line)
    assert max(len(line) for line in text.splitlines()) <= width


@pytest.mark.parametrize("width", [80, 120])
def test_parse_shows_every_light_figure(width):
    text, doc = text_and_json(width, "parse", HALL, "--frame", "5")
    (frame,) = doc["frames"]  # --frame keeps one frame in the JSON too
    assert frame["index"] == 5
    lines = text.splitlines()
    for light in frame["lights"]:
        slot = ("S" if light["list"] == "static" else "D") + str(light["index"])
        line = next(line for line in lines if line.split() and line.split()[0] == slot)
        for c in light["color"]:
            assert has(line, f"{c:.3f}"), (slot, line)
        for p in light["position"]:
            assert has(line, f"{p:.2f}"), (slot, line)
        assert has(line, f"{light['intensity']:g}") and has(line, f"{light['falloff']:g}")
    assert max(len(line) for line in lines) <= width


@pytest.mark.parametrize("width", [80, 120])
def test_explain_shows_every_vertex(width):
    text, doc = text_and_json(width, "explain", HALL, "--wall", "c0100/w0", "--engine", "acdream-fixd")
    for v in doc["vertices"]:
        assert f"v{v['vertex']}" in text
        assert has(text, f"{max(v['total']):.2f}")
    assert max(len(line) for line in text.splitlines()) <= width


def test_a_huge_colour_is_drawn_not_a_crash():
    # found by the fuzz campaign: a colour of 1e308 made the swatch's byte overflow
    from rich.console import Console

    from aclight.report import swatch

    console = Console(width=80, record=True, color_system="truecolor")
    for rgb in ((1e308, 0.5, -1e308), (float("inf"), float("nan"), 0.0)):
        console.print(swatch(rgb))
    text = console.export_text()
    assert "Infinity" in text and "NaN" in text  # the non-finite values are shown as such
