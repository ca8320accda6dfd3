"""The dt bulk reader's one compiled step: every held block of one shape checked and read in
a single pass over its bytes (imported by ``dt.BulkReader`` only once a capture is large).

It makes exactly the checks the numpy step makes, in the same order of precedence: each
line's fixed text byte for byte, whole fixed lines, a value with at most three trailing
blanks, and every float text in ``values.FLOAT_GRAMMAR`` and within float32's range. A
float's value is computed only where the result is provably the correctly rounded one
(Clinger's fast path: at most 2^53 for the digits, a power of ten up to 10^22, one IEEE
multiply or divide); every other text is flagged for Python's ``float``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

FIXED, FLOAT, INT = 0, 1, 2
_POW10 = np.array([10.0 ** k for k in range(23)])
_EXACT = 2**53
_FLT_MAX = 3.4028234663852886e38


@nb.njit(cache=True, nogil=True)
def _float(buf, a, b, pow10):
    """(status, value) of the text buf[a:b]: 0 read, 1 outside the grammar, 2 in the
    grammar but left to Python (no exact fast path)."""
    i = a
    negative = False
    if i < b and (buf[i] == 43 or buf[i] == 45):  # + -
        negative = buf[i] == 45
        i += 1
    mantissa = np.uint64(0)
    digits = 0  # significant digits taken into the mantissa
    scale = 0  # power of ten the mantissa is off by
    seen = 0  # digits of the number part, either side of the point
    while i < b and 48 <= buf[i] <= 57:
        d = buf[i] - 48
        if digits or d:
            if digits < 19:
                mantissa = mantissa * np.uint64(10) + np.uint64(d)
            else:
                scale += 1
            digits += 1
        seen += 1
        i += 1
    if i < b and buf[i] == 46:  # .
        i += 1
        while i < b and 48 <= buf[i] <= 57:
            d = buf[i] - 48
            if digits or d:
                if digits < 19:
                    mantissa = mantissa * np.uint64(10) + np.uint64(d)
                    scale -= 1
                digits += 1
            else:
                scale -= 1
            seen += 1
            i += 1
    if seen == 0:
        return 1, 0.0
    if i < b and (buf[i] == 101 or buf[i] == 69):  # e E
        i += 1
        exp_negative = False
        if i < b and (buf[i] == 43 or buf[i] == 45):
            exp_negative = buf[i] == 45
            i += 1
        exp_digits = 0
        exponent = 0
        while i < b and 48 <= buf[i] <= 57:
            if exponent < 100000:
                exponent = exponent * 10 + (buf[i] - 48)
            exp_digits += 1
            i += 1
        if exp_digits == 0:
            return 1, 0.0
        scale += -exponent if exp_negative else exponent
    if i != b:
        return 1, 0.0
    if mantissa == 0:
        return 0, -0.0 if negative else 0.0
    if digits > 19 or mantissa > np.uint64(_EXACT):
        return 2, 0.0
    value = float(mantissa)
    if 0 <= scale <= 22:
        value = value * pow10[scale]
    elif -22 <= scale < 0:
        value = value / pow10[-scale]
    elif 22 < scale <= 22 + 15:
        spread = mantissa
        for _ in range(scale - 22):
            spread = spread * np.uint64(10)
            if spread > np.uint64(_EXACT):
                return 2, 0.0
        value = float(spread) * pow10[22]
    else:
        return 2, 0.0
    return 0, -value if negative else value


@nb.njit(cache=True, nogil=True)
def read_blocks(buf, starts, kinds, key_flat, key_off, floats, slow, fbeg, fend, ibeg, iend, ok):
    """Read each block starting at ``starts[k]`` (``len(kinds)`` lines; row r's fixed text
    is ``key_flat[key_off[r]:key_off[r + 1]]``). Fills ``floats``, ``slow`` and the texts'
    spans ``fbeg``/``fend`` (the float rows, in order), ``ibeg``/``iend`` (each int row's
    text, up to its newline) and ``ok``."""
    pow10 = _POW10
    n = starts.shape[0]
    lines = kinds.shape[0]
    size = buf.shape[0]
    for k in range(n):
        pos = starts[k]
        good = True
        f = 0
        g = 0
        for r in range(lines):
            begin = pos
            end = begin
            while end < size and buf[end] != 10:
                end += 1
            pos = end + 1
            if not good:
                continue
            k0 = key_off[r]
            width = key_off[r + 1] - k0
            if begin + width > end:
                good = False
                continue
            for j in range(width):
                if buf[begin + j] != key_flat[k0 + j]:
                    good = False
                    break
            if not good:
                continue
            kind = kinds[r]
            if kind == FIXED:
                stop = end
                if end > 0 and buf[end - 1] == 13:
                    stop = end - 1
                if stop - begin != width:
                    good = False
            elif kind == INT:
                ibeg[k, g] = begin + width
                iend[k, g] = end
                g += 1
            else:
                vs = begin + width
                ve = end
                stripped = 0
                while stripped < 4 and ve > vs and (buf[ve - 1] == 32 or buf[ve - 1] == 9 or buf[ve - 1] == 13):
                    ve -= 1
                    stripped += 1
                if stripped == 4 or ve <= vs:
                    good = False
                    continue
                status, value = _float(buf, vs, ve, pow10)
                if status == 1 or (status == 0 and not abs(value) <= _FLT_MAX):
                    good = False
                    continue
                floats[k, f] = value
                slow[k, f] = status == 2
                fbeg[k, f] = vs
                fend[k, f] = ve
                f += 1
        ok[k] = good
