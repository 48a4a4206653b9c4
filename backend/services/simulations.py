"""Simulated tests on request: run the engine, analyse like a stand test, optionally store."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy.orm import Session

from backend.diagnostics.analysis import analyze_recording
from backend.diagnostics.recording_io import read_recording
from backend.services.uploads import Caller, Upload, ingest
from models.effects import Effect
from models.quarter_car import QuarterCar, car_for_choice
from models.recording import to_csv
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import load_quarter_car


class StoreAs(BaseModel):
    """Store the simulated test as a measurement of this vehicle (created if new)."""

    model_config = ConfigDict(extra="forbid")

    vin: str = Field(pattern=r"^[A-HJ-NPR-Z0-9]{17}$")
    odometer_km: int | None = Field(None, ge=0, le=5_000_000)
    test_session_id: int | None = Field(None, ge=1)


class SimulationRequest(BaseModel):
    """A simulated standard test of one wheel."""

    model_config = ConfigDict(extra="forbid")

    vehicle_model: str = Field(max_length=64)
    model: Literal["linear", "nonlinear"] = "nonlinear"
    setting: int | None = None
    damper_scale: float | None = Field(None, gt=0, le=10)
    theta1: float | None = Field(None, gt=0, lt=3)
    without: list[Effect] = Field(default_factory=list)
    friction_n: float | None = Field(None, ge=0, le=2000)
    noise: bool = True
    seed: int | None = Field(None, ge=0, le=2**32 - 1)
    wheel: Literal["FL", "FR", "RL", "RR"] = "RL"
    store: StoreAs | None = None


def simulate_request(req: SimulationRequest) -> tuple[bytes, QuarterCar]:
    """The simulated recording (CSV bytes) and the car it came from; ValueError if invalid."""
    vehicle = load_quarter_car(req.vehicle_model)
    qc = car_for_choice(
        vehicle,
        req.model,
        req.setting,
        req.damper_scale,
        req.theta1,
        frozenset(req.without),
        req.friction_n,
    )
    vin = req.store.vin if req.store else None
    rec, _ = simulate_standard_test(
        qc, SensorOptions(noise=req.noise, seed=req.seed, wheel=req.wheel, vehicle_vin=vin)
    )
    return to_csv(rec).encode(), qc


def describe(qc: QuarterCar) -> dict[str, Any]:
    """What was simulated, for the answer."""
    return {
        "vehicle_model": qc.vehicle.name,
        "damper_scale": qc.damper_scale,
        "theta1": qc.theta1,
        "theta1_source": qc.theta1_source,
        "effects": sorted(e.value for e in qc.effects),
        "ats1_n": qc.ats1_n if Effect.SLIDING_FRICTION in qc.effects else 0.0,
    }


def run_simulation(session: Session, caller: Caller, req: SimulationRequest) -> dict[str, Any]:
    """Simulate and analyse; stored tests go through the upload path, marked simulated."""
    data, qc = simulate_request(req)
    if req.store is None:
        rec, _ = read_recording(data)
        result = analyze_recording(rec, qc.vehicle, friction=True)
        return {
            "simulation": describe(qc),
            "stored": None,
            "result": result.model_dump(mode="json"),
        }
    outcome = ingest(
        session,
        caller,
        Upload(
            data=data,
            filename=f"simulated-{req.wheel}.csv",
            content_type="text/csv",
            vin=req.store.vin,
            wheel=req.wheel,
            odometer_km=req.store.odometer_km,
            test_session_id=req.store.test_session_id,
            simulated=True,
        ),
    )
    body = outcome.body
    return {
        "simulation": describe(qc),
        "stored": {k: body[k] for k in ("id", "test_session_id", "vehicle_id")},
        "result": body["result"],
    }
