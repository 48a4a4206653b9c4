"""Background analysis: completing an upload's diagnosis, and re-analysis with newer code."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from backend import __version__
from backend.diagnostics.phase import analyze_prepared
from backend.diagnostics.pipeline import complete_analysis
from backend.diagnostics.prepared import PreparedRecording, prepare
from backend.diagnostics.recording import read_recording
from backend.diagnostics.result import AnalysisResult, Notice
from backend.i18n import N_, Msg
from backend.jobs import JobContext, job_kind
from backend.services.view_models import (
    COMPLETE_ANALYSIS,
    REANALYSIS,
    CompleteAnalysisOutcome,
    ReanalysisOutcome,
)
from backend.storage.models import Stand
from backend.storage.repositories import (
    AnalysisRepository,
    MeasurementRepository,
    TestSessionRepository,
    VehicleRepository,
)
from models.vehicle import Vehicle

SELFTEST_MAX_AGE_DAYS = 90

# Rough shares of a job's time, for the progress bar: identification, then friction; and
# the stage in the technician's words (the optimiser's own lines stay out of the page).
_STEPS = {
    "identifying": (0.1, N_("Identifying a model of the car from the recording")),
    "separating": (0.5, N_("Separating suspension friction from damping")),
}


def stand_defaults(stand: Stand | None) -> tuple[float | None, float | None]:
    """(plate mass, force delay) from a stand's self-test, for recordings that lack them."""
    if stand is None:
        return None, None
    return stand.plate_mass_kg, stand.force_delay_s


def selftest_notices(stand: Stand | None, now: datetime | None = None) -> list[Notice]:
    """A recommendation to run the stand self-test when the stand has none or it is old.

    The self-test (an empty-plate run) measures the plate mass and the force delay the
    analysis checks every recording against.
    """
    if stand is None:
        return []
    if stand.calibrated_at is None:
        return [
            Notice(
                code="stand_selftest_recommended",
                message=Msg(
                    "stand {stand} has no self-test: run one (an empty-plate run) so its plate "
                    "mass and force delay are measured and every test is checked against them",
                    stand=stand.name,
                ),
            )
        ]
    done = stand.calibrated_at
    if done.tzinfo is None:
        done = done.replace(tzinfo=UTC)
    age_days = ((now or datetime.now(UTC)) - done).days
    if age_days <= SELFTEST_MAX_AGE_DAYS:
        return []
    return [
        Notice(
            code="stand_selftest_recommended",
            message=Msg(
                "stand {stand}'s last self-test is {age_days} days old: run it again "
                "(recommended at least every {max_days} days)",
                stand=stand.name,
                age_days=age_days,
                max_days=SELFTEST_MAX_AGE_DAYS,
            ),
        )
    ]


def _progress(ctx: JobContext) -> Any:
    state: dict[str, Any] = {"fraction": 0.05, "stage": N_("Analysing the recording")}

    def report(message: str) -> None:
        for word, (fraction, stage) in _STEPS.items():
            if message.startswith(word):
                state["fraction"], state["stage"] = fraction, stage
        state["fraction"] = min(state["fraction"] + 0.01, 0.95)
        ctx.progress(state["fraction"], state["stage"])

    return report


def _load(ctx: JobContext, measurement_id: int) -> tuple[bytes, str | None, Stand | None]:
    with ctx.session() as s:
        measurements = MeasurementRepository(s, ctx.workshop_id)
        m = measurements.get(measurement_id)
        ts = TestSessionRepository(s, ctx.workshop_id).get(m.test_session_id)
        vehicle = VehicleRepository(s, ctx.workshop_id).get(ts.vehicle_id)
        stand = s.get(Stand, ts.stand_id) if ts.stand_id is not None else None
        if stand is not None:
            s.expunge(stand)
        return measurements.recording(m), vehicle.vehicle_model_name, stand


def _prepared(ctx: JobContext, measurement_id: int) -> tuple[PreparedRecording, Vehicle | None]:
    """The stored recording read and prepared as at upload; its vehicle's model."""
    raw, model_name, stand = _load(ctx, measurement_id)
    rec, issues = read_recording(raw)
    plate_mass, delay = stand_defaults(stand)
    notices = [*Notice.of_issues(issues), *selftest_notices(stand)]
    model = ctx.models.load(model_name) if model_name else None
    return prepare(rec, plate_mass, delay, notices, model), model


# A fresh upload's friction result is what a technician waits for: taken before
# re-analyses and discrepancy runs, whichever workshop queued those.
UPLOAD_COMPLETION_PRIORITY = 10


@job_kind(COMPLETE_ANALYSIS, priority=UPLOAD_COMPLETION_PRIORITY)
def run_complete_analysis(ctx: JobContext, payload: dict[str, Any]) -> dict[str, Any]:
    """Model identification (no vehicle model) and friction separation of one upload."""
    measurement_id = int(payload["measurement_id"])
    prep, model = _prepared(ctx, measurement_id)
    with ctx.session() as s:
        fast = AnalysisResult.model_validate(
            AnalysisRepository(s, ctx.workshop_id).current(measurement_id).result
        )
    band = fast.band_hz
    full = complete_analysis(prep, fast, model, band, friction=True, progress=_progress(ctx))
    with ctx.session() as s:
        analysis = AnalysisRepository(s, ctx.workshop_id).current(measurement_id)
        analysis.result = full.model_dump(mode="json")
        s.commit()
    fr = full.friction
    return CompleteAnalysisOutcome(
        measurement_id=measurement_id,
        friction_status=None if fr is None else fr.status,
        model=full.model.name,
    ).model_dump(mode="json")


@job_kind(REANALYSIS)
def run_reanalysis(ctx: JobContext, payload: dict[str, Any]) -> dict[str, Any]:
    """Analyse a stored recording again with this code version; the old result is kept."""
    measurement_id = int(payload["measurement_id"])
    prep, vehicle = _prepared(ctx, measurement_id)
    ctx.progress(0.05, N_("fast analysis"))
    fast = analyze_prepared(prep, vehicle)
    full = complete_analysis(prep, fast, vehicle, friction=True, progress=_progress(ctx))
    with ctx.session() as s:
        analysis = AnalysisRepository(s, ctx.workshop_id).add_current(
            measurement_id, full.model_dump(mode="json"), __version__
        )
        s.commit()
        analysis_id = analysis.id
    return ReanalysisOutcome(measurement_id=measurement_id, analysis_id=analysis_id).model_dump(
        mode="json"
    )
