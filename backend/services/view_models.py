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
from backend.diagnostics.result import AnalysisResult, DataStatus, Severity, TestKind
from backend.diagnostics.verdict import AxleVerdict, VehicleVerdict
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


MeasurementStatus = Literal["current", "superseded", "void"]


class MeasurementView(_View):
    """A measurement with its current result and its place in the visit."""

    id: int
    test_session_id: int
    wheel: Wheel
    simulated: bool
    filename: str
    sha256: str
    sample_rate_hz: float
    duration_s: float
    created_at: str
    code_version: str | None
    result: AnalysisResult | None
    status: MeasurementStatus = Field(
        description="current: the wheel's result in this visit; superseded: an earlier "
        "recording of a wheel tested again; void: declared wrong by an admin (judged nowhere)"
    )
    superseded_by: int | None = Field(description="the re-test that replaced it, if any")
    note: str | None
    void_reason: str | None
    voided_at: str | None


class VehicleSummary(_View):
    """The vehicle of a visit."""

    id: int
    vin: str
    registration: str | None
    make: str | None
    model: str | None
    year: int | None
    vehicle_model_name: str | None


class AxleView(_View):
    """One axle of a visit: its current wheels, the EGEA left/right criteria, its verdict."""

    axle: AxleName
    left_measurement_id: int | None
    right_measurement_id: int | None
    relative: AxleCriteria | None
    relative_note: str | None


class SessionView(_View):
    """A visit: the vehicle, every measurement, the axles and the verdicts."""

    id: int
    vehicle_id: int
    vehicle: VehicleSummary
    started_at: str
    odometer_km: int | None
    technician: str | None
    stand: str | None
    tyre_pressures_bar: dict[str, float]
    simulated: bool
    measurements: list[MeasurementView]
    axles: list[AxleView]
    axle_verdicts: list[AxleVerdict]
    vehicle_verdict: VehicleVerdict | None
    latest_per_wheel: dict[str, int] = Field(
        description="the current measurement of each wheel (re-tests supersede, void ones "
        "are left out)"
    )

    def current(self) -> dict[str, MeasurementView]:
        """The current measurement of each wheel."""
        return {m.wheel: m for m in self.measurements if m.status == "current"}


class HistoryPoint(_View):
    """One current measurement of a vehicle's history."""

    measurement_id: int
    test_session_id: int
    tested_at: str
    wheel: Wheel
    test_kind: TestKind
    phi_min_deg: float | None
    grade: Grade | None
    egea_pass: bool | None
    data_quality: DataStatus = Field(description="the recording's data-quality status")
    simulated: bool
    friction_warning: str | None
    joint_play_condition: str | None
    joint_play_warning: str | None
    verdict_code: str
    verdict_severity: Severity
    verdict_headline: str


class LastVisit(_View):
    """A vehicle's last visit as listings show it: the verdict per axle and overall."""

    test_session_id: int
    tested_at: str
    axle_verdicts: list[AxleVerdict]
    vehicle_verdict: VehicleVerdict | None
    simulated: bool


class AnalysisInfo(_View):
    """One analysis of a measurement (older ones are kept when it is analysed again)."""

    id: int
    code_version: str
    created_at: str
    is_current: bool


class MeasurementDetail(MeasurementView):
    """A measurement with its current result and the list of its analyses."""

    analyses: list[AnalysisInfo]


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
    already_stored: bool = Field(
        False, description="the same file was stored before: this is that measurement"
    )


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
