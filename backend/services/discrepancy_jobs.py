"""Background model-discrepancy runs: a vehicle's recordings against its vehicle model."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from backend.diagnostics.analysis import PreparedRecording, prepare
from backend.diagnostics.discrepancy.model_file import free_name
from backend.diagnostics.discrepancy.workflow import run_discrepancy
from backend.diagnostics.recording_io import read_recording
from backend.diagnostics.result import Notice
from backend.jobs import JobContext, job_kind
from backend.services.analysis_jobs import stand_defaults
from backend.storage.models import Stand
from backend.storage.repositories import (
    DiscrepancyRunRepository,
    MeasurementRepository,
    TestSessionRepository,
    VehicleRepository,
)
from models.vehicle import VehicleModel, load_vehicle

DISCREPANCY_RUN = "discrepancy_run"
NO_MODELS_DIR = "no models directory configured (SHOCKLAB_MODELS_DIR): the model was not saved"


def saved_model_name(vehicle_model: str, run_id: int, models_dir: Path) -> str:
    """The enlarged model's name: the vehicle model's and the run's, made unique in the dir.

    Run ids are unique per database only; a models directory may serve several.
    """
    return free_name(f"{vehicle_model}-discrepancy-{run_id}", models_dir)


def _recordings(
    ctx: JobContext, measurement_ids: list[int]
) -> tuple[list[tuple[str, PreparedRecording]], str]:
    """Each measurement prepared with its stand's self-test values; the vehicle's model name."""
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
            notices = [Notice(code=i.code, message=i.message) for i in issues]
            out.append(
                (f"measurement {mid} ({m.wheel.value})", prepare(rec, plate_mass, delay, notices))
            )
    if not model_name:
        raise ValueError("the vehicle has no vehicle model")
    return out, model_name


@job_kind(DISCREPANCY_RUN)
def run_discrepancy_job(ctx: JobContext, payload: dict[str, Any]) -> dict[str, Any]:
    """Run the discrepancy workflow of a stored run and store its result with the run."""
    run_id = int(payload["run_id"])
    with ctx.session() as s:
        request = dict(DiscrepancyRunRepository(s, ctx.workshop_id).get(run_id).request)
    ctx.progress(0.01, "loading the recordings")
    recordings, model_name = _recordings(ctx, [int(i) for i in request["measurement_ids"]])
    vehicle = load_vehicle(model_name)
    if not isinstance(vehicle, VehicleModel):
        raise ValueError(f"vehicle model {model_name!r} is not a quarter-car model")
    models_dir = Path(payload["models_dir"]) if payload.get("models_dir") else None
    result = run_discrepancy(
        recordings,
        vehicle,
        request["base"]["model"],
        request["base"].get("without", []),
        save_as=saved_model_name(model_name, run_id, models_dir) if models_dir else None,
        models_dir=models_dir,
        progress=lambda f, m: ctx.progress(0.02 + 0.97 * f, m),
    )
    if not models_dir and result.named_effects:
        result = result.model_copy(update={"saved_model_reason": NO_MODELS_DIR})
    with ctx.session() as s:
        run = DiscrepancyRunRepository(s, ctx.workshop_id).get(run_id)
        run.result = result.model_dump(mode="json")
        s.commit()
    return {
        "run_id": run_id,
        "named_effects": result.named_effects,
        "saved_model": result.saved_model,
    }
