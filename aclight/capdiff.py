"""Two captures of the same place, light by light. No I/O, no printing.

- ``diff_lights``: two ``Frame`` s -> a ``LightDiff`` (added, removed, changed lights).
- ``diff_captures``: the same for two ``Capture`` s, picking a frame of each (``select_frame``).

Lights are matched by position and slot, never by row order. The retail client keeps its static
pool sorted nearest-the-player first, so one torch can sit in a different slot in each capture;
a dynamic light (the viewer light, 2 m above the player) keeps its slot but moves.

Matching, within each list (static with static, dynamic with dynamic):

1. **Position.** Every pair whose positions are both finite and at most ``position_tolerance``
   apart is a candidate. Candidates are taken greedily, best first, each light used once. "Best"
   is, in order: fewest other fields that differ, same slot, shorter distance, then slot
   numbers. Inside the tolerance, distance is only print noise, so it is a poor tie-break; what
   tells two co-located lights apart (a torch and a flame light in one sconce) is what they are.
   Greedy rather than an optimal assignment: distinct lights sit metres apart, so candidates
   form clusters only where lights really share a position, and there an assignment that
   minimised a total would be no more right, only harder to predict.
2. **Slot.** Lights left over on both sides with the same slot index are one light that moved
   (or whose position cannot be read). In the static list this happens only when a position is
   missing or not finite, unless ``pair_static_by_slot``: static lights are fixed objects, and
   the sorted pool hands a slot to another torch as the player walks, so two different known
   positions in one static slot are two torches, not one that moved.
3. The rest are **added** (only in b) or **removed** (only in a).

Each matched pair reports every field that differs (``COMPARED_FIELDS``). Floats compare with
a relative tolerance, because dt prints 6 significant digits; NaN equals NaN, NaN never equals a
number; a missing value (None) equals only a missing value. ``distance_sq``, ``address`` and
``line`` are not compared: they follow the player, the slot and the file.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field

from aclight.errors import AclightError, UsageError
from aclight.schemas import RGB, Capture, Frame, Light, LightList, LightType, Model, Vec3

__all__ = [
    "COMPARED_FIELDS",
    "FLOAT_REL_TOLERANCE",
    "FRAME_FIELDS",
    "POSITION_TOLERANCE_M",
    "DiffError",
    "DiffFrameError",
    "FrameSelector",
    "LightDiffSummary",
    "FieldChange",
    "LightChange",
    "LightDiff",
    "diff_captures",
    "diff_lights",
    "select_frame",
]

# ----------------------------------------------------------------------------- tolerances

POSITION_TOLERANCE_M = 1e-2
"""Two positions within 1 cm are one place: dt's 6 significant digits round a coordinate below
10 000 m by at most 5e-3 m (5e-4 m at landblock coordinates 100-999), so ≤ 8.7e-3 m in 3D,
while distinct lights stand tens of centimetres apart at the least."""

FLOAT_REL_TOLERANCE = 1e-5
"""Two floats within 1e-5 relative are equal: %g with 6 significant digits rounds by at most
5e-6 relative, so a printed and an exact (raw dword) value of one float32 always agree."""

LIST_ORDER: tuple[LightList, ...] = ("static", "dynamic")

COMPARED_FIELDS: tuple[str, ...] = (
    "type", "color", "intensity", "falloff", "cone_angle", "cell_id", "position",
    "d3d.type", "d3d.diffuse", "d3d.range", "d3d.attenuation",
)
"""The fields a matched pair is compared on, in the order changes are reported."""

FRAME_FIELDS: tuple[str, ...] = (
    "ambient_color", "sunlight_color", "sunlight", "sunlight_valid",
    "num_static_lights", "num_dynamic_lights",
)
"""The world_lights header fields compared between the two frames."""


class DiffError(AclightError, ValueError):
    """Two captures that cannot be compared: no frame with lights, a frame out of range."""


class DiffFrameError(DiffError, UsageError):
    """A frame asked for by number that a capture does not have (a usage error)."""


# ----------------------------------------------------------------------------- models

_NON_FINITE = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}


def _read_non_finite(value: Any) -> Any:
    """JSON carries non-finite floats as strings; read them back as floats (no light type or
    other string value is spelt like one)."""
    if isinstance(value, str) and value in _NON_FINITE:
        return _NON_FINITE[value]
    return value


FieldValue = Annotated[
    bool | int | float | str | tuple[float | None, ...] | None,
    BeforeValidator(_read_non_finite),
]
"""A compared value: a float, an int (cell_id, d3d.type), a light type, a vector or colour,
or None when it was not captured."""


class FieldChange(Model):
    """One field that differs between the two sides."""

    name: str = Field(description="a name of COMPARED_FIELDS or FRAME_FIELDS, e.g. d3d.range")
    a: FieldValue = Field(description="value in capture a; null when not captured")
    b: FieldValue = Field(description="value in capture b; null when not captured")


class LightChange(Model):
    """One light that was added, removed, or matched with a difference."""

    change: Literal["added", "removed", "changed"]
    list: LightList
    index_a: int | None = Field(description="slot in a; null when added")
    index_b: int | None = Field(description="slot in b; null when removed")
    line_a: int | None = Field(description="line of capture a that carries the light")
    line_b: int | None = Field(description="line of capture b that carries the light")
    position_a: Vec3 | None
    position_b: Vec3 | None
    matched_by: Literal["position", "slot"] | None = Field(
        description="how the pair was found; null when added or removed"
    )
    slot_changed: bool = Field(description="matched with a different slot index in b")
    moved: bool = Field(description="the position field changed")
    moved_m: float | None = Field(
        description="distance between the two positions, m; null when either is missing or "
        "not finite, or the light is added or removed"
    )
    fields: list[FieldChange] = Field(description="each compared field that differs")
    type: LightType | None = Field(description="the light as in b (in a when removed)")
    color: RGB | None
    intensity: float | None
    falloff: float | None

    def field(self, name: str) -> FieldChange | None:
        """The change of one field, or None when it did not change."""
        return next((f for f in self.fields if f.name == name), None)

    @property
    def field_names(self) -> list[str]:
        return [f.name for f in self.fields]


class LightDiffSummary(Model):
    """Counts of a ``LightDiff``."""

    lights_a: int
    lights_b: int
    added: int
    removed: int
    changed: int = Field(description="matched lights with any difference, a slot change included")
    slot_changed: int = Field(description="matched lights in another slot")
    moved: int = Field(description="matched lights whose position changed")
    field_changed: int = Field(description="matched lights with at least one field changed")
    unchanged: int
    fields: dict[str, int] = Field(description="how many matched lights changed each field")
    frame_fields: int = Field(description="world_lights header fields that changed")


class LightDiff(Model):
    """The lights of frame ``b_frame`` of b against those of frame ``a_frame`` of a."""

    a_source: str | None
    b_source: str | None
    a_frame: int = Field(description="Frame.index of the frame of a")
    b_frame: int = Field(description="Frame.index of the frame of b")
    position_tolerance: float = Field(description="m")
    float_rel_tolerance: float
    pair_static_by_slot: bool
    frame_fields: list[FieldChange] = Field(description="world_lights header fields that differ")
    added: list[LightChange] = Field(description="only in b, by list then slot")
    removed: list[LightChange] = Field(description="only in a, by list then slot")
    changed: list[LightChange] = Field(description="in both and different, by list then slot in b")
    unchanged: int = Field(description="lights in both, same slot, no field changed")

    @property
    def summary(self) -> LightDiffSummary:
        fields = {
            name: n
            for name in COMPARED_FIELDS
            if (n := sum(1 for c in self.changed if c.field(name) is not None))
        }
        matched = len(self.changed) + self.unchanged
        return LightDiffSummary(
            lights_a=matched + len(self.removed),
            lights_b=matched + len(self.added),
            added=len(self.added),
            removed=len(self.removed),
            changed=len(self.changed),
            slot_changed=sum(c.slot_changed for c in self.changed),
            moved=sum(c.moved for c in self.changed),
            field_changed=sum(bool(c.fields) for c in self.changed),
            unchanged=self.unchanged,
            fields=fields,
            frame_fields=len(self.frame_fields),
        )

    @property
    def identical(self) -> bool:
        """Nothing added, removed or changed, header included (slot changes count)."""
        return not (self.added or self.removed or self.changed or self.frame_fields)


# ----------------------------------------------------------------------------- comparing


def _same_float(x: float | None, y: float | None, rel: float) -> bool:
    if x is None or y is None:
        return x is y
    if math.isnan(x) or math.isnan(y):
        return math.isnan(x) and math.isnan(y)
    return math.isclose(x, y, rel_tol=rel, abs_tol=0.0)


def _same_floats(x: Sequence[float | None] | None, y: Sequence[float | None] | None, rel: float) -> bool:
    if x is None or y is None:
        return x is y
    return len(x) == len(y) and all(_same_float(p, q, rel) for p, q in zip(x, y))


def _finite(p: Vec3 | None) -> bool:
    return p is not None and all(math.isfinite(c) for c in p)


def _distance(p: Vec3 | None, q: Vec3 | None) -> float | None:
    """|p − q|, or None when either position is missing or not finite."""
    if not (_finite(p) and _finite(q)):
        return None
    return math.dist(p, q)  # type: ignore[arg-type]


def _same_position(p: Vec3 | None, q: Vec3 | None, tolerance: float) -> bool:
    if p is None or q is None:
        return p is q
    d = _distance(p, q)
    if d is not None:
        return d <= tolerance
    # Not finite somewhere: coordinate by coordinate, NaN only equal to NaN, inf to itself.
    for x, y in zip(p, q):
        if math.isnan(x) or math.isnan(y):
            if not (math.isnan(x) and math.isnan(y)):
                return False
        elif not (x == y or abs(x - y) <= tolerance):
            return False
    return True


def _getter(name: str) -> Callable[[Light], Any]:
    if name.startswith("d3d."):
        attr = name[4:]
        return lambda light: None if light.d3d is None else getattr(light.d3d, attr)
    return lambda light: getattr(light, name)


_GETTERS = {name: _getter(name) for name in COMPARED_FIELDS}
_FLOAT_FIELDS = {"intensity", "falloff", "cone_angle", "d3d.range"}
_VECTOR_FIELDS = {"color", "d3d.diffuse", "d3d.attenuation"}


def _same(name: str, x: Any, y: Any, rel: float, tolerance: float) -> bool:
    if name == "position":
        return _same_position(x, y, tolerance)
    if name in _FLOAT_FIELDS:
        return _same_float(x, y, rel)
    if name in _VECTOR_FIELDS:
        return _same_floats(x, y, rel)
    return x == y  # type, cell_id, d3d.type: exact


def _field_changes(a: Light, b: Light, rel: float, tolerance: float, position: bool = True) -> list[FieldChange]:
    changes = []
    for name in COMPARED_FIELDS:
        if name == "position" and not position:
            continue
        get = _GETTERS[name]
        x, y = get(a), get(b)
        if not _same(name, x, y, rel, tolerance):
            changes.append(FieldChange(name=name, a=x, b=y))
    return changes


def _frame_changes(a: Frame, b: Frame, rel: float) -> list[FieldChange]:
    changes = []
    for name in FRAME_FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        same = _same_floats(x, y, rel) if isinstance(x, tuple) or isinstance(y, tuple) else x == y
        if not same:
            changes.append(FieldChange(name=name, a=x, b=y))
    return changes


# ----------------------------------------------------------------------------- matching


def _match_list(
    la: list[Light], lb: list[Light], rel: float, tolerance: float, static_by_slot: bool
) -> tuple[list[tuple[Light, Light, str]], list[Light], list[Light]]:
    """(pairs with how each was found, removed, added)."""
    candidates = []
    for i, a in enumerate(la):
        if not _finite(a.position):
            continue
        for j, b in enumerate(lb):
            d = _distance(a.position, b.position)
            if d is None or d > tolerance:
                continue
            others = len(_field_changes(a, b, rel, tolerance, position=False))
            candidates.append((others, a.index != b.index, d, a.index, b.index, i, j))
    candidates.sort()

    pairs: list[tuple[Light, Light, str]] = []
    used_a: set[int] = set()
    used_b: set[int] = set()
    for *_, i, j in candidates:
        if i in used_a or j in used_b:
            continue
        used_a.add(i)
        used_b.add(j)
        pairs.append((la[i], lb[j], "position"))

    free_b: dict[int, list[int]] = {}
    for j, b in enumerate(lb):
        if j not in used_b:
            free_b.setdefault(b.index, []).append(j)
    for i, a in enumerate(la):
        if i in used_a or not free_b.get(a.index):
            continue
        j = free_b[a.index][0]
        b = lb[j]
        fixed = a.list == "static" and not static_by_slot
        if fixed and _finite(a.position) and _finite(b.position):
            continue  # two torches in one slot of the sorted pool, not one that moved
        free_b[a.index].pop(0)
        used_a.add(i)
        used_b.add(j)
        pairs.append((a, b, "slot"))

    removed = [a for i, a in enumerate(la) if i not in used_a]
    added = [b for j, b in enumerate(lb) if j not in used_b]
    return pairs, removed, added


def _entry(
    change: str, a: Light | None, b: Light | None, matched_by: str | None,
    fields: list[FieldChange],
) -> LightChange:
    shown = b if b is not None else a
    assert shown is not None
    moved_m = _distance(a.position, b.position) if a is not None and b is not None else None
    return LightChange(
        change=change,
        list=shown.list,
        index_a=None if a is None else a.index,
        index_b=None if b is None else b.index,
        line_a=None if a is None else a.line,
        line_b=None if b is None else b.line,
        position_a=None if a is None else a.position,
        position_b=None if b is None else b.position,
        matched_by=matched_by,
        slot_changed=a is not None and b is not None and a.index != b.index,
        moved=any(f.name == "position" for f in fields),
        moved_m=moved_m,
        fields=fields,
        type=shown.type,
        color=shown.color,
        intensity=shown.intensity,
        falloff=shown.falloff,
    )


def diff_lights(
    a: Frame,
    b: Frame,
    position_tolerance: float = POSITION_TOLERANCE_M,
    *,
    float_rel_tolerance: float = FLOAT_REL_TOLERANCE,
    pair_static_by_slot: bool = False,
    a_source: str | None = None,
    b_source: str | None = None,
) -> LightDiff:
    """The lights of frame b against those of frame a (see the module notes for the matching)."""
    if not position_tolerance >= 0 or not float_rel_tolerance >= 0:
        raise DiffError(
            f"tolerances must be ≥ 0 (position {position_tolerance!r}, relative {float_rel_tolerance!r})"
        )
    added: list[LightChange] = []
    removed: list[LightChange] = []
    changed: list[LightChange] = []
    unchanged = 0
    for name in LIST_ORDER:
        la = [light for light in a.lights if light.list == name]
        lb = [light for light in b.lights if light.list == name]
        pairs, gone, new = _match_list(la, lb, float_rel_tolerance, position_tolerance, pair_static_by_slot)
        for x, y, how in pairs:
            fields = _field_changes(x, y, float_rel_tolerance, position_tolerance)
            if not fields and x.index == y.index:
                unchanged += 1
            else:
                changed.append(_entry("changed", x, y, how, fields))
        removed += [_entry("removed", x, None, None, []) for x in gone]
        added += [_entry("added", None, y, None, []) for y in new]

    def order(c: LightChange, slot: int | None) -> tuple[int, int]:
        return (LIST_ORDER.index(c.list), -1 if slot is None else slot)

    return LightDiff(
        a_source=a_source,
        b_source=b_source,
        a_frame=a.index,
        b_frame=b.index,
        position_tolerance=position_tolerance,
        float_rel_tolerance=float_rel_tolerance,
        pair_static_by_slot=pair_static_by_slot,
        frame_fields=_frame_changes(a, b, float_rel_tolerance),
        added=sorted(added, key=lambda c: order(c, c.index_b)),
        removed=sorted(removed, key=lambda c: order(c, c.index_a)),
        changed=sorted(changed, key=lambda c: order(c, c.index_b)),
        unchanged=unchanged,
    )


# ----------------------------------------------------------------------------- captures


class FrameSelector:
    """``select_frame`` one frame at a time, so a capture of any length is read in the memory
    of a few frames: frame ``index`` (a position in the capture; negative counts from the
    end), or by default the last frame with lights whose world_lights header was dumped
    (``num_static_lights`` known), else the last frame with lights."""

    def __init__(self, source: str, index: int | None = None) -> None:
        self.source = source
        self.index = index
        self.frames = 0
        self._chosen: Frame | None = None
        self._world: Frame | None = None
        self._lit: Frame | None = None
        self._tail: deque[Frame] = deque(maxlen=-index if index is not None and index < 0 else 1)

    def add(self, frame: Frame) -> None:
        if self.index is None:
            if frame.lights:
                self._lit = frame
                if frame.num_static_lights is not None:
                    self._world = frame
        elif self.index >= 0:
            if self.frames == self.index:
                self._chosen = frame
        else:
            self._tail.append(frame)
        self.frames += 1

    def chosen(self) -> Frame:
        if self.index is None:
            chosen = self._world or self._lit
            if chosen is None:
                raise DiffError(
                    f"{self.source}: no frame holds a light ({self.frames} frames): nothing to compare"
                )
            return chosen
        frame = self._chosen
        if self.index < 0 and len(self._tail) == -self.index:
            frame = self._tail[0]
        if frame is None:
            have = f"frames 0..{self.frames - 1}" if self.frames else "no frames"
            raise DiffFrameError(f"{self.source}: no frame {self.index} (the capture has {have})")
        return frame


def select_frame(capture: Capture, index: int | None = None) -> Frame:
    """``FrameSelector`` over a capture already read whole."""
    selector = FrameSelector(capture.source, index)
    for frame in capture.frames:
        selector.add(frame)
    return selector.chosen()


def diff_captures(
    a: Capture,
    b: Capture,
    frame_a: int | None = None,
    frame_b: int | None = None,
    position_tolerance: float = POSITION_TOLERANCE_M,
    *,
    float_rel_tolerance: float = FLOAT_REL_TOLERANCE,
    pair_static_by_slot: bool = False,
) -> LightDiff:
    """``diff_lights`` of one frame of each capture (``select_frame`` picks the defaults)."""
    return diff_lights(
        select_frame(a, frame_a),
        select_frame(b, frame_b),
        position_tolerance,
        float_rel_tolerance=float_rel_tolerance,
        pair_static_by_slot=pair_static_by_slot,
        a_source=a.source,
        b_source=b.source,
    )
