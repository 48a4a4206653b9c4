"""The replay of a simulated test shows the model's own motion, rebuilt from the metadata."""

from __future__ import annotations

import dataclasses

import numpy as np

from backend.services.replays import simulated_truth
from models.quarter_car import QuarterCar
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import load_vehicle


def test_truth_is_rebuilt_from_a_simulated_recordings_metadata() -> None:
    qc = QuarterCar.from_vehicle(load_vehicle("opel-astra-van-rear"), 0.41, ats1_n=55.0)
    rec, truth = simulate_standard_test(qc, SensorOptions(seed=4))
    rebuilt = simulated_truth(rec)
    assert rebuilt is not None
    np.testing.assert_allclose(rebuilt.body_m, truth.body_m, atol=1e-12)
    np.testing.assert_allclose(rebuilt.contact_force_n, truth.contact_force_n, atol=1e-9)


def test_measured_recordings_have_no_truth() -> None:
    qc = QuarterCar.from_vehicle(load_vehicle("opel-agila-rear"), 1.0)
    rec, _ = simulate_standard_test(qc, SensorOptions(seed=5))
    measured = dataclasses.replace(
        rec, meta=dataclasses.replace(rec.meta, simulated=False, extra={})
    )
    assert simulated_truth(measured) is None
