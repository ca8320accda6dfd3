"""Rewrite every capture's `*.expected.json` from what the parser reads now.

Run it (`make expected`) only after checking that a change in the parser's output is right:
the expected files are the record the tests hold the parser to.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from aclight.parse import read_capture  # noqa: E402


def expected_document(log: Path) -> str:
    capture = read_capture(log.relative_to(ROOT).as_posix())
    return json.dumps(json.loads(capture.model_dump_json()), indent=1, sort_keys=True) + "\n"


BUNDLED = [ROOT / "aclight" / "data" / "holtburg-meeting-hall.log"]
"""Captures that ship inside the package; their expected files stay here in captures/."""


def all_logs() -> list[Path]:
    return sorted((ROOT / "captures").glob("*.log")) + BUNDLED + sorted(
        (ROOT / "captures" / "fixtures").glob("*.log")
    )


def expected_path(log: Path) -> Path:
    if log in BUNDLED:
        return ROOT / "captures" / f"{log.stem}.expected.json"
    return log.with_suffix(".expected.json")


def main() -> None:
    import os

    os.chdir(ROOT)
    for log in all_logs():
        expected_path(log).write_text(expected_document(log), encoding="utf-8")
        print(f"wrote {expected_path(log).relative_to(ROOT)}")


if __name__ == "__main__":
    main()
