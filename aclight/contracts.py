"""The JSON documents other tools read (`parse --json`, `eval --json`, `diff --json` for one
capture and for two, `explain --json`), as models: the CLI builds them, their JSON Schemas are committed under schemas/ and a test
catches drift. Field names are a contract: add fields, never rename them.

Floats that are NaN or infinite are written as the strings "NaN", "Infinity", "-Infinity".
Optional fields are left out of a document when they do not apply (a wall's ``range``
appears only for an engine whose light set is a family).
"""

from __future__ import annotations

from pydantic import Field, RootModel

from .capdiff import FieldChange, LightChange, LightDiff, LightDiffSummary
from .evaluate import Cause, GroundTruth, WallBrightness, WallComparison, WallExplanation, WallPlace, WallRange
from .schemas import RGB, Capture, Diagnostic, Model, Vec3


class MethodDoc(Model):
    """How retail's vertex colours were computed."""

    chosen: str
    tolerance_steps: float
    reasons: list[str]


class RangeDoc(Model):
    """A wall's luminance over every member of a light-set family (D-2)."""

    family: str
    min: float
    max: float
    min_member: str
    max_member: str
    min_rgb: RGB
    max_rgb: RGB
    members: int = Field(description="how many light sets the family holds")

    @classmethod
    def of(cls, r: WallRange) -> RangeDoc:
        return cls(family=r.family, min=r.min, max=r.max, min_member=r.min_member, max_member=r.max_member,
                   min_rgb=r.min_rgb, max_rgb=r.max_rgb, members=len(r.members))


class WallWhere(Model):
    """Where a wall is: its label (floor, ceiling, north/east/south/west: the way its face
    looks), centroid in landblock and cell-local metres, unit normal, area in m²."""

    label: str
    centroid: Vec3
    centroid_local: Vec3
    normal: Vec3
    area: float


def _where(place: WallPlace) -> dict:
    return {"label": place.label, "centroid": place.centroid, "centroid_local": place.centroid_local,
            "normal": place.normal, "area": place.area}


class EvalWall(WallWhere):
    cell_id: int
    wall: str
    engine: str
    rgb: RGB
    luminance: float
    max_channel: float
    saturated_fraction: float
    range: RangeDoc | None = None


class EvalDocument(Model):
    """`aclight eval --json`."""

    source: str
    frame: int
    engines: list[str]
    method: MethodDoc
    walls: list[EvalWall]
    ground_truth: list[GroundTruth]
    diagnostics: list[Diagnostic]


def eval_wall(b: WallBrightness, place: WallPlace) -> EvalWall:
    extra = {"range": RangeDoc.of(b.range)} if b.range is not None else {}
    return EvalWall(cell_id=b.cell_id, wall=b.wall, engine=b.engine, rgb=b.mean_rgb, luminance=b.luminance,
                    max_channel=b.max_channel, saturated_fraction=b.saturated_share, **_where(place), **extra)


class DiffWall(WallWhere):
    cell_id: int
    wall: str
    a_rgb: RGB
    b_rgb: RGB
    a_luminance: float
    b_luminance: float
    delta_luminance: float
    delta_max_channel: float
    hue_shift_deg: float
    verdict: str
    why: list[str]
    verdicts: list[str]
    delta_rgb_steps: RGB
    colour_offset_steps: float
    delta_e2000: float
    a_hue_deg: float
    b_hue_deg: float
    a_chroma: float
    b_chroma: float
    causes: list[Cause]
    range: RangeDoc | None = None
    b_member: str | None = None
    a_range: RangeDoc | None = None
    a_member: str | None = None
    delta_luminance_range: tuple[float, float] | None = None
    undetermined_by: str | None = None


def diff_wall(c: WallComparison, a: WallBrightness, b: WallBrightness, place: WallPlace,
              causes: tuple[Cause, ...]) -> DiffWall:
    extra: dict = {}
    if b.range is not None:
        extra.update(range=RangeDoc.of(b.range), b_member=c.member)
    if a.range is not None:
        extra.update(a_range=RangeDoc.of(a.range), a_member=c.reference_member)
    if c.delta_luminance_range is not None:
        extra.update(delta_luminance_range=c.delta_luminance_range, undetermined_by=c.undetermined_by)
    return DiffWall(
        cell_id=a.cell_id, wall=c.wall, a_rgb=c.reference_rgb, b_rgb=c.rgb,
        a_luminance=c.reference_luminance, b_luminance=c.luminance, delta_luminance=c.delta_luminance,
        delta_max_channel=c.delta_max_channel, hue_shift_deg=c.hue_shift_deg, verdict=c.verdict,
        why=[x.text for x in causes], verdicts=list(c.verdicts), delta_rgb_steps=c.delta_rgb_steps,
        colour_offset_steps=c.colour_offset_steps, delta_e2000=c.delta_e2000, a_hue_deg=c.hue_a_deg,
        b_hue_deg=c.hue_b_deg, a_chroma=c.chroma_a, b_chroma=c.chroma_b, causes=list(causes),
        **_where(place), **extra,
    )


class ByCause(Model):
    cause: str
    walls: list[str]
    what: str = Field(description="what in acdream produces the cause")
    fix: str = Field(description="what fixes it")


class DiffSummary(Model):
    walls: int
    differ: int = Field(description="walls that differ under every scenario (the gate)")
    undetermined: int = Field(description="walls a light-set family leaves open")
    by_cause: list[ByCause]


class SourcedDiagnostic(Diagnostic):
    """A diagnostic about another file than the capture (a RenderDoc export)."""

    source: str | None = None


class DiffDocument(Model):
    """`aclight diff CAPTURE --json` (engines on one capture's walls)."""

    source: str
    frame: int
    a: str
    b: str
    tolerance: float = Field(description="the tolerance in luminance (tolerance_steps / 255)")
    tolerance_steps: float
    method: MethodDoc
    walls: list[DiffWall]
    summary: DiffSummary
    leaked_set: str | None
    diagnostics: list[SourcedDiagnostic]


ExplainDocument = WallExplanation
"""`aclight explain --json`."""


class CaptureList(Model):
    """`aclight parse --json` of several files: one capture document each, in order."""

    captures: list[Capture]


class ParseDocument(RootModel[Capture | CaptureList]):
    """`aclight parse --json`: one capture document (``Capture``) for one file, ``{"captures":
    [...]}`` for several."""


class CaptureDiffDocument(Model):
    """`aclight diff A B --json` (two captures' lights): ``capdiff.LightDiff`` with its summary."""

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
    summary: LightDiffSummary

    @classmethod
    def of(cls, diff: LightDiff) -> CaptureDiffDocument:
        return cls(**{name: getattr(diff, name) for name in LightDiff.model_fields}, summary=diff.summary)


CONTRACTS: dict[str, type[Model] | type[RootModel]] = {
    "parse": ParseDocument, "eval": EvalDocument, "diff": DiffDocument, "explain": ExplainDocument,
    "capture-diff": CaptureDiffDocument,
}
"""Each document whose JSON Schema is committed under schemas/ (``parse`` beside
``capture``, the schema of one capture document, kept for the tools that read it)."""
