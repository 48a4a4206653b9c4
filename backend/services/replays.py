"""The 3D replay of a stored measurement (viser scene exported as one HTML page)."""

from __future__ import annotations

from sqlalchemy.orm import Session

from backend.diagnostics.recording_io import read_recording
from backend.diagnostics.result import AnalysisResult
from backend.rig.replay import replay_html
from backend.storage.repositories import AnalysisRepository, MeasurementRepository
from models.effects import parse_effects
from models.quarter_car import QuarterCar
from models.recording import Recording
from models.simulate import SensorOptions, Truth, simulate_standard_test
from models.vehicle import VehicleModelError, load_quarter_car


def simulated_truth(rec: Recording) -> Truth | None:
    """The model's own motion for a recording the engine made (its metadata names the car).

    The engine is deterministic, so the noise-free run with the same car reproduces what
    the simulated stand recorded; None for measured recordings or unknown models.
    """
    extra = rec.meta.extra
    if not rec.meta.simulated or "vehicle_model" not in extra:
        return None
    try:
        vehicle = load_quarter_car(extra["vehicle_model"])
        effects = (
            parse_effects(extra.get("effects", "").split())
            if extra.get("effects") != "none"
            else frozenset()
        )
        qc = QuarterCar.from_vehicle(
            vehicle,
            float(extra.get("damper_scale", "1.0")),
            effects,
            ats1_n=float(extra["ats1_n"]) if "ats1_n" in extra else None,
        )
    except (VehicleModelError, ValueError, KeyError):
        return None
    _, truth = simulate_standard_test(qc, SensorOptions(noise=False))
    if truth.t_s.shape != rec.time_s.shape:
        return None  # a different sweep: the truth would not line up with the recording
    return truth


def measurement_replay_html(session: Session, workshop_id: int, measurement_id: int) -> str:
    """The replay page of one measurement of this workshop."""
    measurements = MeasurementRepository(session, workshop_id)
    m = measurements.get(measurement_id)
    rec, _ = read_recording(measurements.recording(m))
    result = AnalysisRepository(session, workshop_id).current(m.id).result
    return replay_html(rec, simulated_truth(rec), AnalysisResult.model_validate(result))
