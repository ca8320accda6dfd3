"""The README's layout (Development) names every module and package of aclight/ and nothing
that is not there."""

from __future__ import annotations

import re

from conftest import ROOT


def test_the_layout_section_matches_the_tree():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text.split("## Development", 1)[1].split("```", 2)[1]
    inside = block.split("\ncaptures/", 1)[0]
    named = set(re.findall(r"^  (\w+(?:\.py|/))", inside, flags=re.M))
    package = ROOT / "aclight"
    present = {p.name for p in package.glob("*.py") if p.name not in ("__init__.py", "__main__.py")}
    present |= {p.name + "/" for p in package.iterdir() if p.is_dir() and not p.name.startswith("__")}
    assert named == present, f"README only: {sorted(named - present)}; tree only: {sorted(present - named)}"
