"""Numbers as cdb prints them.

`dt` and `df` print floats %g-style (6 significant digits, 3-digit exponent on the old MSVC
runtime); NaN and infinity are spelt by whichever C runtime cdb was built with. Integers are
`0n38` (signed), `0x1f` (unsigned, zero as `0`), `0y101` (bitfields), enums as
`1 ( D3DLIGHT_POINT )`. Each parser returns None for text that is not a number of its kind;
callers turn that into a diagnostic.
"""

from __future__ import annotations

import math
import re
import struct
from decimal import Decimal, DecimalException
from functools import lru_cache

NAN = math.nan
INF = math.inf

# Old MSVC: 1.#QNAN, -1.#IND, 1.#INF, -1.#INF, with precision digits or rounding garbage
# after them (1.#QNAN0, -1.#IND00, 1.#J is 1.#INF rounded at precision 1).
_MSVC_SPECIAL = re.compile(r"([+-]?)1\.#([A-Za-z]+)([0-9]*)\Z")
# New UCRT and C99 spellings: nan, -nan(ind), nan(snan), inf, -inf, infinity.
_C99_SPECIAL = re.compile(
    r"([+-]?)(nan|inf|infinity)(\([a-z0-9_]*\))?\Z", re.IGNORECASE | re.ASCII  # not "ınf"
)
# ASCII digits only (Python's \d and float() take any script's digits: cdb prints none), and
# possessive so a long run of digits that is not a number fails in one pass, not n passes.
FLOAT_GRAMMAR = r"[+-]?+(?:[0-9]++(?:\.[0-9]*+)?+|\.[0-9]++)(?:[eE][+-]?+[0-9]++)?+"
"""A finite float as cdb prints one, the one grammar every reader uses (the dt bulk path
embeds it in its block patterns; a text outside it takes the careful path)."""
_FLOAT = re.compile(FLOAT_GRAMMAR + r"\Z")

FLT_MAX = 3.4028234663852886e38
"""The largest finite float32, (2 - 2^-23) * 2^127: the client's floats are float32."""


def spell_nonfinite(v: float) -> str:
    """How the documents and messages spell a float that is not finite (as the schemas'
    ``ser_json_inf_nan="strings"`` does)."""
    if math.isnan(v):
        return "NaN"
    return "Infinity" if v > 0 else "-Infinity"


def parse_float(text: str) -> float | None:
    """A float as `dt`/`df`/`.printf %g` print it, every NaN/Inf spelling included."""
    if _FLOAT.match(text):
        return float(text)
    m = _MSVC_SPECIAL.match(text)
    if m:
        sign, word = m.group(1), m.group(2).upper()
        if word.startswith("IND") or not (word.startswith("INF") or word in ("I", "J", "IN")):
            return NAN
        return -INF if sign == "-" else INF
    m = _C99_SPECIAL.match(text)
    if m:
        if m.group(2).lower() == "nan":
            return NAN
        return -INF if m.group(1) == "-" else INF
    return None


def is_special_spelling(text: str) -> bool:
    return bool(_MSVC_SPECIAL.match(text) or _C99_SPECIAL.match(text))


def fits_f32(text: str, value: float) -> bool:
    """Whether `text`, read as `value`, can be a float32 printed to as many digits as it has.

    A NaN or infinity spelling fits (it is reported as non-finite, not out of range). A
    number beyond FLT_MAX fits only when it is FLT_MAX rounded up at its own precision:
    cdb's %g prints FLT_MAX as 3.40282e+038 (rounded down), %.8g as 3.4028235e+38 (up),
    and a number %g shortened (3.403e+038 is 3.40300e+038) is given the benefit of the doubt.
    """
    if abs(value) <= FLT_MAX or math.isnan(value) or is_special_spelling(text):
        return True
    mantissa = text.lower().lstrip("+-").split("e", 1)[0].replace(".", "")
    digits = min(max(1, len(mantissa.strip("0"))), 40)  # FLT_MAX has 39 digits exactly
    try:
        return Decimal(text).copy_abs() <= Decimal(f"{FLT_MAX:.{digits - 1}e}")
    except DecimalException:  # an exponent past even Decimal's: far beyond FLT_MAX
        return False


INT_RANGES = {
    "i32": (-(1 << 31), (1 << 31) - 1),
    "u32": (0, (1 << 32) - 1),
    "bool": (0, 0xFF),
    "ptr": (0, (1 << 64) - 1),
}
"""The values each integer kind of the client's structs can hold."""

RANGE_NOTES = {
    "f32": "a float32 holds -3.40282e+38 to 3.40282e+38",
    "i32": "an i32 holds -2147483648 to 2147483647",
    "u32": "a u32 holds 0 to 4294967295",
    "bool": "a bool holds 0 to 255",
    "ptr": "a pointer holds 0 to 0xffffffffffffffff",
}
"""Each kind's range, as a message says it."""


def fits(kind: str, text: str, number: float | int) -> bool:
    """Whether `number`, read from `text`, is a value a field of `kind` can hold."""
    if kind == "f32":
        return fits_f32(text, number)
    lo, hi = INT_RANGES[kind]
    return lo <= number <= hi


_INT = re.compile(
    r"(?:(?P<neg>-)?0n(?P<dec>-?[0-9]+)|0x(?P<hex>[0-9a-fA-F]+)|0y(?P<bin>[01]+)"
    r"|(?P<plain>-?[0-9]+))\Z"
)
_INT_DIGITS_MAX = 4000
"""Longer decimal strings are converted in halves: int() refuses more than 4300 digits."""
_CACHED_CHARS = 64
"""Values this short are cached; longer ones (never cdb's) would only fill the cache."""


def parse_int(text: str) -> int | None:
    """An integer as `dt` prints it; an enum's or bool's leading number; true/false."""
    return _parse_int_cached(text) if len(text) <= _CACHED_CHARS else _parse_int(text)


def _parse_int(text: str) -> int | None:
    words = text.split(None, 1)
    head = words[0] if words else ""
    low = head.lower()
    if low in ("true", "false"):
        return int(low == "true")
    m = _INT.match(head)
    if not m:
        return None
    if m.group("dec") is not None:
        value = _decimal(m.group("dec"))
        return -value if m.group("neg") else value
    if m.group("hex") is not None:
        return int(m.group("hex"), 16)
    if m.group("bin") is not None:
        return int(m.group("bin"), 2)
    return _decimal(m.group("plain"))


_parse_int_cached = lru_cache(maxsize=1 << 16)(_parse_int)


def _decimal(digits: str) -> int:
    """int(digits) for any length, in about n^1.6 steps (a 64 KiB line's digits: 10 ms)."""
    if len(digits) <= _INT_DIGITS_MAX:
        return int(digits)
    if digits.startswith("-"):
        return -_decimal(digits[1:])
    low = len(digits) // 2
    return _decimal(digits[:-low]) * 10**low + _decimal(digits[-low:])


def f32_from_bits(bits: int) -> float:
    """The float a raw dword holds, exactly."""
    return struct.unpack("<f", struct.pack("<I", bits & 0xFFFFFFFF))[0]


def bits_from_f32(value: float) -> int:
    return struct.unpack("<I", struct.pack("<f", value))[0]


def int_from_float_text(value: float) -> tuple[int, bool]:
    """The dword a %g-printed float stood for, and whether 6 digits pin it down uniquely.

    `df` prints integers (counts, cell ids) as floats: small counts land among the
    denormals, where 6 significant digits still name one dword; larger values do not.
    """
    if not math.isfinite(value):
        return 0, False
    try:
        bits = bits_from_f32(value)
    except OverflowError:
        return 0, False
    text = f"{value:.6g}"
    unique = all(
        f"{f32_from_bits(neighbour):.6g}" != text
        for neighbour in (bits - 1, bits + 1)
        if 0 <= neighbour <= 0xFFFFFFFF
    )
    return bits, unique


def parse_address(text: str) -> int | None:
    """A memory address as cdb prints it: 8 hex digits, or 64-bit with a backtick."""
    t = text.replace("`", "")
    if t.lower().startswith("0x"):
        t = t[2:]
    if not t or len(t) > 16 or not _HEX.match(t):  # int() takes "1_0", " 1" and "\u0663"
        return None
    return int(t, 16)


_HEX = re.compile(r"[0-9a-fA-F]+\Z")
