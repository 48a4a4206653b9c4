"""Simulated tests on request: run the engine, analyse like a stand test, optionally store.

Quarter cars get the standard stand test; MacPherson corners the platform test in the
requested mode (lateral: a joint-play test).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy.orm import Session

from backend.diagnostics.pipeline import analyze_recording
from backend.diagnostics.recording_io import read_recording
from backend.services.uploads import Caller, Upload, ingest
from backend.services.view_models import (
    CornerSimulation,
    QuarterCarSimulation,
    SimulationAnswer,
    StoredRef,
)
from models.effects import Effect
from models.macpherson import MacPhersonCorner
from models.platform import PlatformTest, simulate_platform_test
from models.quarter_car import QuarterCar, car_for_choice
from models.recording import to_csv
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import MacPhersonVehicle, PlatformMode, Vehicle, load_vehicle


class StoreAs(BaseModel):
    """Store the simulated test as a measurement of this vehicle (created if new)."""

    model_config = ConfigDict(extra="forbid")

    vin: str = Field(pattern=r"^[A-HJ-NPR-Z0-9]{17}$")
    odometer_km: int | None = Field(None, ge=0, le=5_000_000)
    test_session_id: int | None = Field(None, ge=1)


class SimulationRequest(BaseModel):
    """A simulated test of one wheel: a quarter car's standard test or a corner's platform test.

    `setting`, `damper_scale`, `theta1`, `model`, `without` and `friction_n` choose a quarter
    car; `condition` and `mode` (and `damper_scale`) a MacPherson corner on the
    multi-purpose platform.
    """

    model_config = ConfigDict(extra="forbid")

    vehicle_model: str = Field(max_length=64)
    model: Literal["linear", "nonlinear"] | None = Field(
        None, description="quarter car: linear or nonlinear (default)"
    )
    setting: int | None = None
    damper_scale: float | None = Field(None, gt=0, le=10)
    theta1: float | None = Field(None, gt=0, lt=3)
    without: list[Effect] = Field(default_factory=list)
    friction_n: float | None = Field(None, ge=0, le=2000)
    condition: str | None = Field(
        None, max_length=64, description="MacPherson corner: joint condition (default good)"
    )
    mode: PlatformMode | None = Field(
        None,
        description="MacPherson corner: platform mode (default the vehicle file's); lateral "
        "gives a joint-play test (no phase-angle grade)",
    )
    noise: bool = True
    seed: int | None = Field(None, ge=0, le=2**32 - 1)
    wheel: Literal["FL", "FR", "RL", "RR"] | None = Field(
        None, description="default RL for a quarter car, FL for a front corner"
    )
    store: StoreAs | None = None


@dataclass(frozen=True)
class Simulated:
    """What was simulated: the vehicle model the result is analysed with, and its description."""

    vehicle: Vehicle
    wheel: str
    description: QuarterCarSimulation | CornerSimulation


def simulate_request(req: SimulationRequest) -> tuple[bytes, Simulated]:
    """The simulated recording (CSV bytes) and what it is of; ValueError if invalid."""
    vehicle = load_vehicle(req.vehicle_model)
    vin = req.store.vin if req.store else None
    if isinstance(vehicle, MacPhersonVehicle):
        return _simulate_corner(req, vehicle, vin)
    _refuse(req, ("condition", "mode"), f"{vehicle.name} is a quarter-car model")
    qc = car_for_choice(
        vehicle,
        req.model or "nonlinear",
        req.setting,
        req.damper_scale,
        req.theta1,
        frozenset(req.without),
        req.friction_n,
    )
    wheel = req.wheel or "RL"
    rec, _ = simulate_standard_test(
        qc, SensorOptions(noise=req.noise, seed=req.seed, wheel=wheel, vehicle_vin=vin)
    )
    return to_csv(rec).encode(), Simulated(qc.vehicle, wheel, describe(qc))


def _refuse(req: SimulationRequest, names: tuple[str, ...], why: str) -> None:
    given = [n for n in names if getattr(req, n) not in (None, [])]
    if given:
        raise ValueError(f"{', '.join(given)} cannot be used here: {why}")


def _simulate_corner(
    req: SimulationRequest, vehicle: MacPhersonVehicle, vin: str | None
) -> tuple[bytes, Simulated]:
    _refuse(
        req,
        ("model", "setting", "theta1", "without", "friction_n"),
        f"{vehicle.name} is a MacPherson corner model: these are quarter-car options",
    )
    condition = req.condition or "good"
    corner = MacPhersonCorner.from_vehicle(vehicle, condition, req.damper_scale or 1.0)
    wheel = req.wheel or "FL"
    rec, _ = simulate_platform_test(
        corner,
        SensorOptions(noise=req.noise, seed=req.seed, wheel=wheel, vehicle_vin=vin),
        PlatformTest.of(vehicle.platform, req.mode),
    )
    description = CornerSimulation(
        vehicle_model=vehicle.name,
        condition=condition,
        mode=rec.meta.mode,
        damper_scale=corner.damper_scale,
    )
    return to_csv(rec).encode(), Simulated(vehicle, wheel, description)


def describe(qc: QuarterCar) -> QuarterCarSimulation:
    """What was simulated, for the answer."""
    return QuarterCarSimulation(
        vehicle_model=qc.vehicle.name,
        damper_scale=qc.damper_scale,
        theta1=qc.theta1,
        theta1_source=qc.theta1_source,
        effects=sorted(e.value for e in qc.effects),
        ats1_n=qc.ats1_n if Effect.SLIDING_FRICTION in qc.effects else 0.0,
    )


def run_simulation(session: Session, caller: Caller, req: SimulationRequest) -> SimulationAnswer:
    """Simulate and analyse; stored tests go through the upload path, marked simulated."""
    data, sim = simulate_request(req)
    if req.store is None:
        rec, _ = read_recording(data)
        result = analyze_recording(rec, sim.vehicle, friction=True)
        return SimulationAnswer(simulation=sim.description, stored=None, result=result)
    outcome = ingest(
        session,
        caller,
        Upload(
            data=data,
            filename=f"simulated-{sim.wheel}.csv",
            content_type="text/csv",
            vin=req.store.vin,
            wheel=sim.wheel,
            odometer_km=req.store.odometer_km,
            test_session_id=req.store.test_session_id,
            simulated=True,
        ),
    )
    body = outcome.body
    return SimulationAnswer(
        simulation=sim.description,
        stored=StoredRef(
            id=body.id, test_session_id=body.test_session_id, vehicle_id=body.vehicle_id
        ),
        result=body.result,
    )
