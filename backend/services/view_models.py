"""Typed read models of the API and the reports: what views.py and the services answer.

The API's schemas re-use these; the dashboard's types are generated from them (OpenAPI).
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    JsonValue,
    PlainSerializer,
    RootModel,
    Tag,
    WithJsonSchema,
)

from backend.diagnostics.axle import AxleCriteria
from backend.diagnostics.grading import Grade
from backend.diagnostics.result import AnalysisResult, TestKind
from backend.storage.models import JobStatus, Wheel

# These views always wrote datetime.isoformat() ("+00:00"); kept so that answers do not change.
IsoDateTime = Annotated[
    datetime,
    PlainSerializer(lambda t: t.isoformat(), return_type=str),
    WithJsonSchema({"type": "string", "format": "date-time"}),
]
AxleName = Literal["front", "rear"]


class _View(BaseModel):
    # Every field is in the JSON, defaults included: the schema of what is sent says so.
    model_config = ConfigDict(json_schema_serialization_defaults_required=True)


class VehicleRef(_View):
    """The vehicle of a test session (its identity, without timestamps)."""

    id: int
    vin: str
    registration: str | None
    make: str | None
    model: str | None
    year: int | None
    vehicle_model_name: str | None


class MeasurementSummary(_View):
    """A measurement with its current result, as sessions and listings show it."""

    id: int
    test_session_id: int
    wheel: Wheel
    simulated: bool
    filename: str
    sha256: str
    sample_rate_hz: float
    duration_s: float
    created_at: IsoDateTime
    code_version: str | None = Field(description="code version of the current analysis")
    result: AnalysisResult | None = Field(description="the current analysis, null before one")


class AnalysisRef(_View):
    """One stored analysis of a measurement (the current one and those it replaced)."""

    id: int
    code_version: str
    created_at: IsoDateTime
    is_current: bool


class MeasurementDetail(MeasurementSummary):
    """A measurement with its current result and every analysis it has had."""

    analyses: list[AnalysisRef]


class AxleView(_View):
    """An axle of a test session: its wheels' measurements and the EGEA relative criteria."""

    axle: AxleName
    left_measurement_id: int | None
    right_measurement_id: int | None
    relative: AxleCriteria | None = Field(description="null unless both wheels have phase tests")
    relative_note: str | None = Field(description="why the relative criteria were not applied")


class SessionView(_View):
    """A test session with its vehicle, every wheel's current result and the axle criteria."""

    id: int
    vehicle_id: int
    vehicle: VehicleRef
    started_at: IsoDateTime
    odometer_km: int | None
    technician: str | None = Field(description="the technician's email")
    stand: str | None = Field(description="the stand's name")
    tyre_pressures_bar: dict[str, float] = Field(description="per wheel, bar")
    simulated: bool = Field(description="any of its measurements is simulated")
    measurements: list[MeasurementSummary]
    latest_per_wheel: dict[Wheel, int] = Field(
        description="the newest measurement's id of each tested wheel (a retest counts once)"
    )
    axles: list[AxleView]


class HistoryPoint(_View):
    """One measurement in a vehicle's history: Phi_min and grade, or the joint-play verdict."""

    measurement_id: int
    test_session_id: int
    tested_at: IsoDateTime
    wheel: Wheel
    test_kind: TestKind
    phi_min_deg: float | None = Field(description="null for a joint-play test")
    grade: Grade | None
    egea_pass: bool | None
    simulated: bool
    friction_warning: str | None
    joint_play_condition: str | None = Field(description="a joint-play test's condition")
    joint_play_warning: str | None


class LastTest(_View):
    """A vehicle's last test session: the worst wheel's grade per axle."""

    test_session_id: int
    tested_at: IsoDateTime
    axles: dict[AxleName, Grade] = Field(description="axles with a phase-angle test only")
    simulated: bool


class SessionRef(_View):
    """A test session in a vehicle's list of visits."""

    id: int
    started_at: IsoDateTime
    odometer_km: int | None


class StoredRef(_View):
    """Where an upload (or a stored simulation) was stored."""

    id: int = Field(description="the measurement")
    test_session_id: int
    vehicle_id: int


class UploadAnswer(StoredRef):
    """The answer to an upload: where it was stored and its diagnosis."""

    result: AnalysisResult


class QuarterCarSimulation(_View):
    """A simulated quarter car's standard test: what was simulated."""

    vehicle_model: str
    damper_scale: float
    theta1: float
    theta1_source: str
    effects: list[str]
    ats1_n: float = Field(description="sliding friction's force, N (0 without the effect)")


class CornerSimulation(_View):
    """A simulated MacPherson corner on the multi-purpose platform: what was simulated."""

    vehicle_model: str
    condition: str
    mode: Literal["vertical", "lateral", "mixed"]
    damper_scale: float


class SimulationAnswer(_View):
    """A simulated test: what was simulated, where it was stored (if asked), its diagnosis."""

    simulation: QuarterCarSimulation | CornerSimulation
    stored: StoredRef | None
    result: AnalysisResult


class CompleteAnalysisOutcome(_View):
    """What a complete_analysis job did: identification and friction of one upload."""

    measurement_id: int
    friction_status: Literal["done", "pending", "failed", "unavailable"] | None
    model: str | None = Field(description="the vehicle model used or identified")


class ReanalysisOutcome(_View):
    """What a reanalysis job did: the new current analysis of a measurement."""

    measurement_id: int
    analysis_id: int


class DiscrepancyRunOutcome(_View):
    """What a discrepancy_run job did: the effects it named, the model it saved."""

    run_id: int
    named_effects: list[str]
    saved_model: str | None


COMPLETE_ANALYSIS = "complete_analysis"
REANALYSIS = "reanalysis"
DISCREPANCY_RUN = "discrepancy_run"


class _JobBase(_View):
    """A background job and how far it is."""

    model_config = ConfigDict(
        from_attributes=True, json_schema_serialization_defaults_required=True
    )

    id: int
    status: JobStatus
    progress: float
    message: str | None
    error: str | None
    attempts: int
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None


class CompleteAnalysisJob(_JobBase):
    """A job completing an upload's diagnosis (model identification, friction separation)."""

    kind: Literal["complete_analysis"]
    result: CompleteAnalysisOutcome | None


class ReanalysisJob(_JobBase):
    """A job analysing a stored recording again with the current code."""

    kind: Literal["reanalysis"]
    result: ReanalysisOutcome | None


class DiscrepancyRunJob(_JobBase):
    """A job running a model-discrepancy run."""

    kind: Literal["discrepancy_run"]
    result: DiscrepancyRunOutcome | None


class OtherJob(_JobBase):
    """A job of a kind this contract does not describe (registered by an extension)."""

    kind: str
    result: dict[str, JsonValue] | None


_TYPED_JOB_KINDS = frozenset((COMPLETE_ANALYSIS, REANALYSIS, DISCREPANCY_RUN))


def _job_kind(job: Any) -> str:
    kind = job.get("kind") if isinstance(job, dict) else getattr(job, "kind", None)
    return kind if kind in _TYPED_JOB_KINDS else "other"


class JobOut(
    RootModel[
        Annotated[
            Annotated[CompleteAnalysisJob, Tag(COMPLETE_ANALYSIS)]
            | Annotated[ReanalysisJob, Tag(REANALYSIS)]
            | Annotated[DiscrepancyRunJob, Tag(DISCREPANCY_RUN)]
            | Annotated[OtherJob, Tag("other")],
            Discriminator(_job_kind),
        ]
    ]
):
    """A background job, its result typed by its kind."""


class GradeBand(_View):
    """One grade of the phase-angle scheme: its band of corrected Phi_min and its words."""

    grade: Grade
    words: str = Field(description="the verdict as results and reports word it")
    from_deg: float | None = Field(description="inclusive lower bound, deg; null: none")
    to_deg: float | None = Field(description="exclusive upper bound, deg; null: none")


class EgeaScheme(_View):
    """The EGEA profile's limits: the Phi_min threshold and the left/right differences."""

    source: str
    band_hz: tuple[float, float]
    phi_min_threshold_deg: float
    max_relative_phi_min_pct: float
    max_relative_rfa_max_pct: float
    max_relative_rigidity_pct: float


class GradingScheme(_View):
    """How results are graded: the phase-angle bands, worst first, and the EGEA profile."""

    source: str
    grades: list[GradeBand]
    egea: EgeaScheme
