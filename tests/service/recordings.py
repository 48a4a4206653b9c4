"""Stand recordings for the service tests, simulated once per process."""

from __future__ import annotations

from functools import cache

from models.quarter_car import QuarterCar
from models.recording import to_csv
from models.simulate import SensorOptions, empty_plate_recording, simulate_standard_test
from models.vehicle import load_vehicle


@cache
def recording_csv(
    vehicle: str = "opel-agila-rear", scale: float = 1.0, wheel: str = "RL", seed: int = 1
) -> bytes:
    """A simulated standard test of one wheel, as stand-recording/1 CSV."""
    qc = QuarterCar.from_vehicle(load_vehicle(vehicle), scale)
    rec, _ = simulate_standard_test(qc, SensorOptions(seed=seed, wheel=wheel, stand_id="stand-1"))
    return to_csv(rec).encode()


@cache
def empty_plate_csv(plate_mass_kg: float = 16.0, delay_s: float = 0.001) -> bytes:
    """A simulated empty-plate self-test run."""
    rec = empty_plate_recording(plate_mass_kg, SensorOptions(seed=3, force_delay_s=delay_s))
    return to_csv(rec).encode()


@cache
def platform_csv(condition: str, mode: str = "lateral", wheel: str = "FL", seed: int = 1) -> bytes:
    """A simulated multi-purpose platform test of the Citroen AX front corner."""
    from models.macpherson import MacPhersonCorner
    from models.platform import PlatformTest, simulate_platform_test
    from models.vehicle import load_macpherson

    corner = MacPhersonCorner.from_vehicle(load_macpherson("citroen-ax-front"), condition)
    rec, _ = simulate_platform_test(
        corner,
        SensorOptions(seed=seed, wheel=wheel, stand_id="stand-1"),
        PlatformTest(mode),  # type: ignore[arg-type]
    )
    return to_csv(rec).encode()


def without_vehicle_model(csv: bytes) -> bytes:
    """The recording without its `vehicle_model` metadata line (a car the service must identify)."""
    return b"".join(
        line for line in csv.splitlines(keepends=True) if not line.startswith(b"# vehicle_model:")
    )
