"""How this process's memory allocator treats large freed blocks.

Reading a capture allocates and frees blocks of a chunk's size (the chunk's bytes, its
text, its numpy scratch arrays) over and over. glibc's malloc hands such blocks back to the
system as they are freed, so the next chunk's blocks are fresh pages, and every fresh page
costs a fault: reading a 300 MB records capture took about 215,000 faults and a quarter of
its time. With blocks under 16 MB taken from the heap, and the heap's free top handed back
only past 32 MB, it takes about 22,000. Resident memory then stays a few MB above what it
was (108 MB against 103 at its peak on that capture) and flat: the 32 MB bound keeps the
heap from growing hit after hit, which a bound of 64 MB did not.

Only the command line calls :func:`keep_freed_memory` (it owns the process); the library
never changes process-wide settings.
"""

from __future__ import annotations

import os
import sys

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters
MMAP_THRESHOLD = 16 << 20
"""Blocks smaller than this come from the heap, whose freed memory is reused..."""
TRIM_THRESHOLD = 32 << 20
"""... and not handed back until this much of it lies free at its top."""


def keep_freed_memory() -> bool:
    """Ask glibc's malloc to keep freed blocks for reuse; True when it took the settings.
    Nothing happens off Linux, without glibc's ``mallopt`` (musl), or when the user set
    any ``MALLOC_*`` variable (theirs win)."""
    if not sys.platform.startswith("linux") or any(k.startswith("MALLOC_") for k in os.environ):
        return False
    try:
        import ctypes

        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
