"""Perceptual colour differences of two on-screen colours (§8): CIEDE2000 and the CIELAB hue
angle, with the values read as sRGB (D65). From basic-colormath, a small maintained library
of exactly these conversions (sRGB -> CIELAB, CIEDE2000), imported on first use so a command
that judges no colour does not pay for it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

CHROMA_FLOOR = 2.0
"""Below a CIELAB chroma of 2 a colour is a grey to the eye and its hue angle is noise:
the hue is then reported as NaN."""


@dataclass(frozen=True)
class ColourDifference:
    """a → b. delta_e2000: CIEDE2000 (1 ≈ a just-noticeable difference); hue_a_deg,
    hue_b_deg: CIELAB (D65) hue angles, NaN for a near-grey; hue_shift_deg: b's hue minus
    a's, wrapped into (−180, 180], NaN when either is near-grey; chroma_a, chroma_b: C*ab."""

    delta_e2000: float
    hue_a_deg: float
    hue_b_deg: float
    hue_shift_deg: float
    chroma_a: float
    chroma_b: float


def lab(rgb: Sequence[float]) -> tuple[float, float, float]:
    """CIELAB (D65) of an sRGB colour given in [0, 1]."""
    from basic_colormath import rgb_to_lab

    return tuple(float(x) for x in rgb_to_lab(tuple(255.0 * c for c in rgb[:3])))  # type: ignore[return-value]


def _hue_chroma(l_a_b: tuple[float, float, float]) -> tuple[float, float]:
    _, a, b = l_a_b
    chroma = math.hypot(a, b)
    hue = math.degrees(math.atan2(b, a)) % 360.0 if chroma >= CHROMA_FLOOR else math.nan
    return hue, chroma


def colour_difference(a: Sequence[float], b: Sequence[float]) -> ColourDifference:
    """CIEDE2000 and the CIELAB hue angles of two colours given as sRGB in [0, 1]
    (on-screen values: already clamped). A NaN channel gives NaN everywhere."""
    if any(not math.isfinite(x) for x in (*a[:3], *b[:3])):
        nan = math.nan
        return ColourDifference(nan, nan, nan, nan, nan, nan)
    from basic_colormath import get_delta_e_lab

    lab_a, lab_b = lab(a), lab(b)
    de = float(get_delta_e_lab(lab_a, lab_b))
    hue_a, chroma_a = _hue_chroma(lab_a)
    hue_b, chroma_b = _hue_chroma(lab_b)
    shift = (hue_b - hue_a + 180.0) % 360.0 - 180.0 if math.isfinite(hue_a) and math.isfinite(hue_b) else math.nan
    if shift == -180.0:
        shift = 180.0
    return ColourDifference(de, hue_a, hue_b, shift, chroma_a, chroma_b)
