"""Perceptual colour differences of two on-screen colours (§8): CIEDE2000 and the CIELAB
hue angle, with the values read as sRGB (D65). From ColorAide, a maintained colour-science
library, imported on first use so a command that judges no colour does not pay for it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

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


@lru_cache(maxsize=1)
def _color_class():
    # only the spaces this needs: the full default set costs ~0.1 s more to import
    from coloraide.color import Color
    from coloraide.distance.delta_e_2000 import DE2000
    from coloraide.spaces.lab_d65 import LabD65
    from coloraide.spaces.lch_d65 import LChD65
    from coloraide.spaces.srgb import sRGB
    from coloraide.spaces.srgb_linear import sRGBLinear
    from coloraide.spaces.xyz_d65 import XYZD65

    class Colour(Color):
        pass

    Colour.deregister("*")
    Colour.register([XYZD65(), sRGBLinear(), sRGB(), LabD65(), LChD65(), DE2000()])
    return Colour


def colour_difference(a: Sequence[float], b: Sequence[float]) -> ColourDifference:
    """CIEDE2000 and the CIELAB hue angles of two colours given as sRGB in [0, 1]
    (on-screen values: already clamped). A NaN channel gives NaN everywhere."""
    if any(not math.isfinite(x) for x in (*a[:3], *b[:3])):
        nan = math.nan
        return ColourDifference(nan, nan, nan, nan, nan, nan)
    colour = _color_class()
    ca, cb = colour("srgb", list(a[:3])), colour("srgb", list(b[:3]))
    de = float(ca.delta_e(cb, method="2000", space="lab-d65"))
    la, lb = ca.convert("lch-d65"), cb.convert("lch-d65")
    chroma_a, chroma_b = float(la["chroma"]), float(lb["chroma"])
    hue_a = float(la["hue"]) if chroma_a >= CHROMA_FLOOR else math.nan
    hue_b = float(lb["hue"]) if chroma_b >= CHROMA_FLOOR else math.nan
    shift = (hue_b - hue_a + 180.0) % 360.0 - 180.0 if math.isfinite(hue_a) and math.isfinite(hue_b) else math.nan
    if shift == -180.0:
        shift = 180.0
    return ColourDifference(de, hue_a, hue_b, shift, chroma_a, chroma_b)
