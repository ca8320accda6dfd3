"""Write a long capture for memory measurements: the bundled hall's breakpoint hits repeated
until the file reaches a size, between the hall's own banner and its `q`.

    python captures/make_long_hall.py OUT.log SIZE_MB

Every repetition is the hall's sequence of hits (hardware lights, DrawEnvCell, the slot
table, each cell's vertex buffer), so the log stays a valid capture whose scene is the
hall's: `aclight eval OUT.log` reports the hall's walls whatever the size, and only the
reading has more to do. Measure with, e.g.::

    /usr/bin/time -v .venv/bin/aclight diff OUT.log 2>&1 | grep 'Maximum resident'
"""

from __future__ import annotations

import sys
from pathlib import Path

HALL = Path(__file__).resolve().parent.parent / "aclight" / "data" / "holtburg-meeting-hall.log"
FIRST_HIT = "Breakpoint "
"""The banner ends where the first breakpoint hit starts."""
QUIT = "> q\r\n"


def write_long_hall(out: Path, size_mb: float) -> int:
    """Write the log; returns its size in bytes."""
    lines = HALL.read_bytes().decode("cp1252").splitlines(keepends=True)
    start = next(i for i, line in enumerate(lines) if line.startswith(FIRST_HIT))
    end = max(i for i, line in enumerate(lines) if line.endswith(QUIT))
    head, body, tail = (("".join(part)).encode("cp1252") for part in (lines[:start], lines[start:end], lines[end:]))
    target = int(size_mb * 1e6)
    written = len(head)
    with out.open("wb") as f:
        f.write(head)
        while written < target:
            f.write(body)
            written += len(body)
        f.write(tail)
    return written + len(tail)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__.split("\n\n")[1])
    size = write_long_hall(Path(sys.argv[1]), float(sys.argv[2]))
    print(f"wrote {sys.argv[1]} ({size / 1e6:.1f} MB)")
