"""Friction separation on simulated recordings whose friction is known.

Every reference value here is a parameter the recording was simulated with (the
friction amplitude Ats1, the damper setting) or a quantity measured on a second
simulation of the same car without friction; none comes from the code under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from backend.diagnostics import replay_fit as replay_fit_module
from backend.diagnostics.friction import separate_friction, warning_text
from backend.diagnostics.grading import grade_phi_min
from backend.diagnostics.phase import analyze_prepared
from backend.diagnostics.prepared import PreparedRecording, prepare
from backend.diagnostics.result import AnalysisResult, FrictionResult
from backend.diagnostics.stats import robust_scatter
from models.quarter_car import QuarterCar
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import load_vehicle

VEHICLES = ("opel-astra-van-rear", "opel-agila-rear")
FRICTIONS_N = (0.0, 20.0, 40.0, 80.0)
THETA1_MAX = 0.35
ACCURACY_N = 10.0  # the bound with the vehicle's own model


def _settings(vehicle: str) -> list[int]:
    """All table settings of the vehicle with theta1 up to THETA1_MAX (the issue's range)."""
    return [r.setting for r in load_vehicle(vehicle).damper.settings if r.theta1 <= THETA1_MAX]


CASES = [(v, s, a) for v in VEHICLES for s in _settings(v) for a in FRICTIONS_N]


def simulated(
    vehicle: str, setting: int, ats1_n: float, seed: int | None = None
) -> tuple[PreparedRecording, AnalysisResult]:
    """A noisy simulated standard test of the car at a setting with friction `ats1_n`."""
    v = load_vehicle(vehicle)
    scale = {r.setting: r.multiplier for r in v.damper.settings}[setting]
    qc = QuarterCar.from_vehicle(v, scale, ats1_n=ats1_n)
    if seed is None:
        seed = 1000 + 10 * setting + int(ats1_n)
    rec, _ = simulate_standard_test(qc, SensorOptions(seed=seed))
    prep = prepare(rec)
    return prep, analyze_prepared(prep, v)


@pytest.mark.slow
@pytest.mark.parametrize(("vehicle", "setting", "ats1_n"), CASES)
def test_friction_estimate_is_within_10_n_of_the_simulated_friction(
    vehicle: str, setting: int, ats1_n: float
) -> None:
    prep, fast = simulated(vehicle, setting, ats1_n)
    fr = separate_friction(prep, load_vehicle(vehicle), fast)
    assert fr.status == "done", fr.message
    assert fr.estimate_n is not None
    assert abs(fr.estimate_n - ats1_n) <= ACCURACY_N
    # The uncertainty is an honest 1 sigma: positive and finite.
    assert fr.uncertainty_n is not None and 0.0 < fr.uncertainty_n < 50.0


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_no_friction_warning_when_the_suspension_has_no_friction(vehicle: str) -> None:
    for setting in _settings(vehicle)[::3]:
        prep, fast = simulated(vehicle, setting, 0.0)
        fr = separate_friction(prep, load_vehicle(vehicle), fast)
        assert fr.status == "done", fr.message
        assert fr.warning is None, (setting, fr.warning)
        assert abs(fr.phi_min_contribution_deg) < 1.0


@pytest.mark.parametrize(
    ("vehicle", "setting"), [("opel-astra-van-rear", 12), ("opel-agila-rear", 9)]
)
def test_damper_only_phase_angle_matches_the_same_car_without_friction(
    vehicle: str, setting: int
) -> None:
    # Reference: the measured Phi_min of the same car and damper simulated with Ats1 = 0.
    _, no_friction = simulated(vehicle, setting, 0.0, seed=5)
    prep, fast = simulated(vehicle, setting, 80.0, seed=6)
    fr = separate_friction(prep, load_vehicle(vehicle), fast)
    assert fr.status == "done", fr.message
    np.testing.assert_allclose(fr.damper_only_phi_min_deg, no_friction.phi_min_deg, atol=2.0)
    assert fr.damper_only_grade == grade_phi_min(fr.damper_only_phi_min_deg)


def test_warning_tells_the_technician_the_friction_and_the_damper_only_grade() -> None:
    # Astra, setting 12 (theta1 0.131) with 80 N: Phi_min about 42 deg (acceptable); the
    # same damper without friction gives about 16 deg (fail).
    _, no_friction = simulated("opel-astra-van-rear", 12, 0.0, seed=7)
    prep, fast = simulated("opel-astra-van-rear", 12, 80.0, seed=8)
    fr = separate_friction(prep, load_vehicle("opel-astra-van-rear"), fast)
    assert fast.grade == "acceptable" and grade_phi_min(no_friction.phi_min_deg) == "fail"
    assert fr.damper_only_grade == "fail"
    assert fr.warning is not None
    assert "friction" in fr.warning and "fail" in fr.warning
    assert f"about {fr.estimate_n:.0f} N" in fr.warning


def test_warning_text_only_when_friction_matters() -> None:
    assert warning_text(10.0, 4.9, 40.0, "acceptable", "acceptable") is None
    assert warning_text(10.0, 5.0, 40.0, "acceptable", "acceptable") is not None
    # A small contribution that still moves Phi_min across a grade boundary is reported.
    text = warning_text(12.0, 2.0, 29.0, "fail", "acceptable")
    assert text is not None and "fail (29 deg)" in text


def test_replay_excitation_is_built_once_and_jacobian_columns_run_in_parallel(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls = {"replay": 0, "batches": []}
    real_replay = replay_fit_module.replay_excitation
    real_many = replay_fit_module.contact_forces_n

    def counting_replay(rec):  # type: ignore[no-untyped-def]
        calls["replay"] += 1
        return real_replay(rec)

    def counting_many(cars, exc):  # type: ignore[no-untyped-def]
        calls["batches"].append(len(cars))
        return real_many(cars, exc)

    monkeypatch.setattr(replay_fit_module, "replay_excitation", counting_replay)
    monkeypatch.setattr(replay_fit_module, "contact_forces_n", counting_many)
    prep, fast = simulated("opel-agila-rear", 10, 20.0)
    fr = separate_friction(prep, load_vehicle("opel-agila-rear"), fast)
    assert fr.status == "done"
    assert calls["replay"] == 1
    # Two free parameters: each Jacobian is one batch of two simulations.
    assert calls["batches"].count(2) >= 2


def test_a_fit_that_cannot_run_reports_failed_instead_of_raising(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def broken(cars, exc):  # type: ignore[no-untyped-def]
        raise RuntimeError("integrator exploded")

    monkeypatch.setattr(replay_fit_module, "contact_forces_n", broken)
    prep, fast = simulated("opel-agila-rear", 10, 20.0)
    fr = separate_friction(prep, load_vehicle("opel-agila-rear"), fast)
    assert isinstance(fr, FrictionResult)
    assert fr.status == "failed"
    assert fr.message and "integrator exploded" in fr.message


def test_robust_scatter_recovers_the_noise_of_a_smooth_curve() -> None:
    # A smooth curve plus Gaussian noise of known sigma (0.3): the scatter estimate is it.
    rng = np.random.default_rng(3)
    x = np.linspace(0, 6, 400)
    s = robust_scatter(40 + 10 * np.sin(x) + rng.normal(0, 0.3, x.size))
    np.testing.assert_allclose(np.median(s), 0.3, rtol=0.15)


def test_a_tyre_softer_than_the_model_is_fitted_and_named_in_the_message() -> None:
    # The car on the stand has a 15 % softer tyre (under-inflated) than its model.
    v = load_vehicle("opel-agila-rear")
    qc = QuarterCar.from_vehicle(v, 0.27, ats1_n=40.0, k2_scale=0.85)
    rec, _ = simulate_standard_test(qc, SensorOptions(seed=21))
    prep = prepare(rec)
    fr = separate_friction(prep, v, analyze_prepared(prep, v))
    assert fr.status == "done"
    assert abs(fr.estimate_n - 40.0) <= ACCURACY_N
    assert fr.message is not None and "softer" in fr.message
