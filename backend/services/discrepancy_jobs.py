"""Background model-discrepancy runs: a vehicle's recordings against its vehicle model.

A quarter-car model runs the vertical workflow, a MacPherson corner model the lateral
one (W_y; its recordings need a lateral force channel). `run_for_vehicle` picks it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from backend.diagnostics.discrepancy.corner_fit import lateral_input
from backend.diagnostics.discrepancy.features import measured_features
from backend.diagnostics.discrepancy.lateral import run_lateral_discrepancy
from backend.diagnostics.discrepancy.model_file import free_name
from backend.diagnostics.discrepancy.result import DiscrepancyResult
from backend.diagnostics.discrepancy.workflow import base_structure, run_discrepancy
from backend.diagnostics.prepared import PreparedRecording, prepare
from backend.diagnostics.recording import read_recording
from backend.diagnostics.result import Notice
from backend.diagnostics.signals import AnalysisError
from backend.i18n import N_
from backend.jobs import JobContext, job_kind
from backend.services.analysis_jobs import stand_defaults
from backend.services.view_models import DISCREPANCY_RUN, DiscrepancyRunOutcome
from backend.storage.models import Stand
from backend.storage.repositories import (
    DiscrepancyRunRepository,
    MeasurementRepository,
    TestSessionRepository,
    VehicleRepository,
)
from models.recording import Recording
from models.vehicle import ModelLibrary, Vehicle
from models.vehicle_kind import kind_of

T = TypeVar("T")


def saved_model_name(vehicle_model: str, run_id: int, models: ModelLibrary) -> str:
    """The enlarged model's name: the vehicle model's and the run's, unique in the library.

    Run ids are unique per database only; a models directory may serve several.
    """
    return free_name(f"{vehicle_model}-discrepancy-{run_id}", models)


@dataclass(frozen=True)
class StoredRecording:
    """A stored measurement's recording with its stand's self-test values."""

    label: str
    recording: Recording
    plate_mass_kg: float | None
    force_delay_s: float | None
    notices: tuple[Notice, ...] = ()


class UnusableRecordingError(AnalysisError):
    """A recording the workflow cannot use: its label and the structured error it gave."""

    def __init__(self, label: str, cause: AnalysisError) -> None:
        super().__init__(cause.code, f"{label}: {cause.message} [{cause.code}]")
        self.label, self.cause = label, cause


def _checked(label: str, check: Callable[[], T]) -> T:
    try:
        return check()
    except AnalysisError as exc:
        raise UnusableRecordingError(label, exc) from None


def _vertical_input(r: StoredRecording) -> PreparedRecording:
    prep = prepare(r.recording, r.plate_mass_kg, r.force_delay_s, list(r.notices))
    measured_features(prep)  # the features the comparison needs exist
    return prep


def run_for_vehicle(
    vehicle: Vehicle,
    recordings: Sequence[StoredRecording],
    base: dict[str, Any],
    save_as: str | None,
    models_dir: Path | None,
    progress: Callable[[float, str], None],
) -> DiscrepancyResult:
    """The workflow of the vehicle model's kind on the recordings (the CLI's and the job's).

    Every recording is checked before anything is fitted or saved.

    Raises
    ------
    UnusableRecordingError
        A recording the workflow cannot use; for a MacPherson model, one without a
        lateral force channel (`no_lateral_channel`).
    ValueError
        A base the vehicle model cannot have (`request_problem`).
    """
    problem = request_problem(vehicle, base["model"], base.get("without", []))
    if problem is not None:
        raise ValueError(problem[1])
    kind = kind_of(vehicle)
    if kind.discrepancy_workflow == "lateral":
        inputs = [
            (
                r.label,
                _checked(
                    r.label,
                    lambda r=r: lateral_input(r.recording, r.plate_mass_kg, r.force_delay_s),
                ),
            )
            for r in recordings
        ]
        return run_lateral_discrepancy(inputs, kind.vehicle, save_as, models_dir, progress)
    preps = [(r.label, _checked(r.label, lambda r=r: _vertical_input(r))) for r in recordings]
    return run_discrepancy(
        preps,
        kind.vehicle,
        base["model"],
        base.get("without", []),
        save_as=save_as,
        models_dir=models_dir,
        progress=progress,
    )


MACPHERSON_WITHOUT = N_(
    "base.without switches off quarter-car effects: a MacPherson model's base is its good condition"
)


def request_problem(
    vehicle: Vehicle, base_model: str, without: Sequence[str]
) -> tuple[str, str] | None:
    """Why a run of `vehicle` with this base cannot be queued, as (code, message), or None.

    For the API's run creation: a quarter-car model checks its base (`invalid_base`); a
    MacPherson model takes no quarter-car effects (`invalid_base`); whether its
    recordings have a lateral channel is checked by the job, before anything is fitted.
    """
    kind = kind_of(vehicle)
    if kind.discrepancy_workflow == "lateral":
        return ("invalid_base", MACPHERSON_WITHOUT) if without else None
    try:
        base_structure(kind.vehicle, base_model, without)  # type: ignore[arg-type]
    except ValueError as exc:
        return "invalid_base", str(exc)
    return None


def _recordings(ctx: JobContext, measurement_ids: list[int]) -> tuple[list[StoredRecording], str]:
    """Each measurement's recording with its stand's self-test values; the vehicle's model name."""
    out, model_name = [], ""
    with ctx.session() as s:
        measurements = MeasurementRepository(s, ctx.workshop_id)
        for mid in measurement_ids:
            m = measurements.get(mid)
            ts = TestSessionRepository(s, ctx.workshop_id).get(m.test_session_id)
            model_name = VehicleRepository(s, ctx.workshop_id).get(ts.vehicle_id).vehicle_model_name
            stand = s.get(Stand, ts.stand_id) if ts.stand_id is not None else None
            plate_mass, delay = stand_defaults(stand)
            rec, issues = read_recording(measurements.recording(m))
            notices = Notice.of_issues(issues)
            label = f"measurement {mid} ({m.wheel.value})"
            out.append(StoredRecording(label, rec, plate_mass, delay, tuple(notices)))
    if not model_name:
        raise ValueError("the vehicle has no vehicle model")
    return out, model_name


@job_kind(DISCREPANCY_RUN)
def run_discrepancy_job(ctx: JobContext, payload: dict[str, Any]) -> dict[str, Any]:
    """Run the discrepancy workflow of a stored run and store its result with the run."""
    run_id = int(payload["run_id"])
    with ctx.session() as s:
        request = dict(DiscrepancyRunRepository(s, ctx.workshop_id).get(run_id).request)
    ctx.progress(0.01, N_("loading the recordings"))
    recordings, model_name = _recordings(ctx, [int(i) for i in request["measurement_ids"]])
    vehicle = ctx.models.load(model_name)
    # The enlarged model is the workshop's own: saved where only its library looks.
    own = ctx.models.own
    assert own is not None  # a job's library is its workshop's
    own.mkdir(mode=0o700, parents=True, exist_ok=True)
    result = run_for_vehicle(
        vehicle,
        recordings,
        request["base"],
        saved_model_name(model_name, run_id, ctx.models),
        own,
        lambda f, m: ctx.progress(0.02 + 0.97 * f, m),
    )
    # The workshop knows its model by name; where the server keeps the file is not its
    # business (an API client never sees a server path).
    result = result.model_copy(update={"saved_model_path": None})
    with ctx.session() as s:
        run = DiscrepancyRunRepository(s, ctx.workshop_id).get(run_id)
        run.result = result.model_dump(mode="json")
        s.commit()
    return DiscrepancyRunOutcome(
        run_id=run_id, named_effects=result.named_effects, saved_model=result.saved_model
    ).model_dump(mode="json")
