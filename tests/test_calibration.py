"""Calibration curves Phi_min(theta1): the physics they must show, and their inversion."""

from __future__ import annotations

import itertools
from functools import cache

import numpy as np
import pytest

from backend.diagnostics.phase import analyze_prepared
from backend.diagnostics.prepared import prepare
from models.calibration import CalibrationCurve, calibration_curve, calibration_scales
from models.damping import theta1_for_scale
from models.effects import ALL_EFFECTS, Effect
from models.quarter_car import QuarterCar
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import load_vehicle

VEHICLES = ["opel-astra-van-rear", "opel-agila-rear"]
CASES = [(v, m) for v in VEHICLES for m in ("linear", "nonlinear")]


@cache
def _curve(vehicle: str, model: str) -> CalibrationCurve:
    return calibration_curve(load_vehicle(vehicle), model)  # type: ignore[arg-type]


def _table_points(vehicle: str, model: str):
    return [p for p in _curve(vehicle, model).points if p.in_table]


@pytest.mark.parametrize(("vehicle", "model"), CASES)
def test_phi_min_rises_monotonically_with_theta1_over_the_table(vehicle: str, model: str) -> None:
    pts = _table_points(vehicle, model)
    theta = [p.theta1 for p in pts]
    phi = [p.phi_min_deg for p in pts]
    assert theta == sorted(theta)
    assert all(b > a for a, b in itertools.pairwise(phi)), phi


@pytest.mark.parametrize(("vehicle", "model"), CASES)
def test_interior_minima_lie_between_4_and_14_hz(vehicle: str, model: str) -> None:
    interior = [p for p in _table_points(vehicle, model) if not p.band_edge]
    assert len(interior) >= len(_table_points(vehicle, model)) - 1
    for p in interior:
        assert 4.0 <= p.f_at_phi_min_hz <= 14.0


@pytest.mark.parametrize(("vehicle", "model"), CASES)
def test_minimum_frequency_falls_as_damping_grows(vehicle: str, model: str) -> None:
    pts = [p for p in _table_points(vehicle, model) if p.theta1 >= 0.1 and not p.band_edge]
    f = [p.f_at_phi_min_hz for p in pts]
    for a, b in itertools.pairwise(f):
        assert b <= a + 0.2, f


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_sliding_friction_raises_phi_min_at_low_damping(vehicle: str) -> None:
    v = load_vehicle(vehicle)
    without = calibration_curve_without_friction(vehicle)
    with_friction = {round(p.damper_scale, 6): p for p in _curve(vehicle, "nonlinear").points}
    checked = 0
    for p in without.points:
        if p.in_table and p.theta1 <= 0.35:
            assert with_friction[round(p.damper_scale, 6)].phi_min_deg > p.phi_min_deg
            checked += 1
    assert checked == sum(1 for r in v.damper.settings if r.theta1 <= 0.35)


@cache
def calibration_curve_without_friction(vehicle: str) -> CalibrationCurve:
    from models.calibration import nonlinear_curve

    return nonlinear_curve(load_vehicle(vehicle), effects=ALL_EFFECTS - {Effect.SLIDING_FRICTION})


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_uncorrected_minimum_is_below_the_corrected_one(vehicle: str) -> None:
    # Through the measured-force path: F_md contains the plate's inertia.
    v = load_vehicle(vehicle)
    for r in v.damper.settings:
        if r.theta1 > 0.35:
            continue
        rec, _ = simulate_standard_test(
            QuarterCar.from_vehicle(v, r.multiplier), SensorOptions(noise=False)
        )
        res = analyze_prepared(prepare(rec), None)
        assert res.phi_min_uncorrected_deg < res.phi_min_deg


def test_curve_points_say_whether_they_are_table_settings_or_extensions() -> None:
    v = load_vehicle("opel-agila-rear")
    scales = calibration_scales(v)
    table = {r.multiplier for r in v.damper.settings}
    assert min(s for s, _ in scales) == pytest.approx(0.05)
    assert max(s for s, _ in scales) == pytest.approx(2.0)
    for s, in_table in scales:
        assert in_table == (s in table)
        src = theta1_for_scale(v, s).source
        assert src == ("table" if in_table else "linearisation")


@pytest.mark.parametrize(("vehicle", "model"), CASES)
def test_inversion_returns_the_table_theta1_and_null_outside(vehicle: str, model: str) -> None:
    curve = _curve(vehicle, model)
    th, phi = curve.invertible_part()
    for t, p in zip(th, phi, strict=True):
        assert curve.theta1_at(float(p)) == pytest.approx(t, abs=1e-9)
    assert curve.theta1_at(float(phi[0]) - 0.5) is None
    assert curve.theta1_at(float(phi[-1]) + 0.5) is None
    # Within its own uncertainty above the top, a measurement maps to the top.
    assert curve.theta1_at(float(phi[-1]) + 0.3, top_tolerance_deg=0.5) == th[-1]
    mid = 0.5 * (phi[0] + phi[-1])
    assert th[0] < curve.theta1_at(float(mid)) < th[-1]


def test_linear_model_understates_theta1_for_the_car_with_more_friction() -> None:
    # domain.md sections 7 and 10: the linear model ignores friction, which raises Phi_min,
    # so for the Astra (Ats1 40 N) it needs less damping for the same Phi_min.
    lin, nl = _curve("opel-astra-van-rear", "linear"), _curve("opel-astra-van-rear", "nonlinear")
    for phi in (30.0, 40.0, 50.0, 60.0):
        assert lin.theta1_at(phi) < nl.theta1_at(phi)


def test_theta1_linearisation_is_continuous_and_monotonic() -> None:
    for vehicle in VEHICLES:
        v = load_vehicle(vehicle)
        s = np.linspace(0.05, 2.0, 400)
        th = np.array([theta1_for_scale(v, x).theta1 for x in s])
        assert np.all(np.diff(th) > 0)
        assert np.max(np.abs(np.diff(th))) < 0.01
