"""The discrepancy workflow names sensor faults as sensor faults and re-fits base effects.

Recordings are simulated with the engine (sensor noise, a damper scale the workflow is
not told), then given the stand fault (tests/perturbations.py): the reference values
are the fault's own size (the lag, the hum's amplitude and frequency) and the
simulation's parameters (the friction amplitude), none from the code under test.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from backend.diagnostics.discrepancy.candidates import CANDIDATE_BY_NAME, Structure
from backend.diagnostics.discrepancy.result import DiscrepancyResult
from backend.diagnostics.discrepancy.sensors import SensedCar, fit_mains, mains_frequency
from backend.diagnostics.discrepancy.workflow import run_discrepancy
from backend.diagnostics.prepared import PreparedRecording, prepare
from backend.diagnostics.recording import rest_end_index
from models.effects import ALL_EFFECTS, Effect
from models.quarter_car import QuarterCar, effects_for
from models.recording import Recording
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import PACKAGE_DATA_DIR, ModelLibrary, VehicleModel, load_vehicle
from tests.perturbations import ASTRA, Case, _with, force_lag, simulated

SENSOR_CANDIDATES = {"channel_delay", "mains_interference"}


def _astra() -> VehicleModel:
    v = load_vehicle(ASTRA)
    assert isinstance(v, VehicleModel)
    return v


def _sensor_steps(res: DiscrepancyResult) -> list[str]:
    return [s.effect for s in res.steps if s.kind == "sensor"]


def hum_while_running(amplitude_n: float, f_hz: float) -> object:
    """Mains hum on the force channel only while the motor runs (from the rest's end on):
    the rest period, where the analysis looks for mains lines, is clean."""

    def apply(rec: Recording) -> Recording:
        t = rec.time_s
        on = t >= t[rest_end_index(rec.channels)]
        hum = amplitude_n * np.sin(2 * np.pi * f_hz * t + 0.3) * on
        return _with(rec, plate_force_N=rec.plate_force_n + hum)

    return apply


def test_a_hidden_force_lag_is_named_as_a_channel_delay(tmp_path: Path) -> None:
    # The model is exact (the full non-linear base of the simulated car); only the
    # force channel is 2 ms late and the file does not say so.
    rec, _, _ = simulated(Case("lag", ASTRA, 0.3))
    prep = prepare(force_lag(2e-3)(rec))
    res = run_discrepancy([("lag", prep)], _astra(), save_as="x", models_dir=tmp_path)
    assert res.named_effects == ["channel_delay"], res.message
    step = res.steps[0]
    assert step.kind == "sensor"
    assert abs(step.params["force_delay_s"] - 2e-3) <= 0.3e-3, step.params
    assert 0 < step.uncertainty["force_delay_s"] < 0.3e-3
    # No physical effect stood in for it (it had been plate and unsprung mass).
    assert not {"plate_mass", "unsprung_mass", "tyre_stiffness"} & set(res.named_effects)
    assert res.gap_after < 0.2 * res.gap_before, (res.gap_before, res.gap_after)
    assert "sensor problem" in res.message and "lags the displacement by 2.0" in res.message
    assert "_" not in res.message.replace("channel_delay", ""), res.message
    # A stand fault changes nothing in the car's model: none is saved.
    assert res.saved_model is None and "sensor fault" in (res.saved_model_reason or "")


def test_mains_hum_the_rest_period_cannot_see_is_named_as_mains_interference() -> None:
    rec, _, _ = simulated(Case("hum", ASTRA, 0.41))
    prep = prepare(hum_while_running(100.0, 50.0)(rec))
    # The analysis's own check finds no line in the (clean) rest period: nothing notched.
    assert any(f.code == "mains_interference" and f.passed for f in prep.findings)
    res = run_discrepancy([("hum", prep)], _astra())
    assert res.named_effects == ["mains_interference"], res.message
    step = res.steps[0]
    assert step.kind == "sensor"
    assert step.params["mains_amplitude_n"] == pytest.approx(100.0, rel=0.05)
    assert step.params["mains_hz"] == pytest.approx(50.0, abs=0.05)
    # The hum inflated the measured scatter: the gap was at the noise level, but the
    # residual variance falls to a fraction of it.
    assert res.variance_after < 0.3 * res.variance_before
    assert "sensor problem" in res.message and "mains hum of" in res.message
    assert "_" not in res.message.replace("mains_interference", ""), res.message


@pytest.mark.parametrize("seed", [1, 2])
def test_a_genuine_missing_effect_is_not_taken_for_a_sensor_fault(seed: int) -> None:
    # Clean stand, the base model without friction: friction is named, no sensor fault.
    v = _astra()
    qc = QuarterCar.from_vehicle(v, 0.3, ALL_EFFECTS)
    rec, _ = simulate_standard_test(qc, SensorOptions(seed=100 + seed))
    res = run_discrepancy([("f", prepare(rec))], v, "nonlinear", ["sliding_friction"])
    assert res.named_effects == ["sliding_friction"], res.message
    assert _sensor_steps(res) == []
    assert abs(res.parameters["ats1_n"].value - v.nonlinear.ats1_n) <= 0.1 * v.nonlinear.ats1_n
    # Both sensor candidates were tried in the first round and lost.
    tried = {t.effect for t in res.steps[0].trials}
    assert tried >= SENSOR_CANDIDATES
    assert "sensor" not in res.message


def test_a_clean_recording_on_the_exact_model_names_no_sensor_fault() -> None:
    rec, _, _ = simulated(Case("clean", ASTRA, 0.3))
    res = run_discrepancy([("clean", prepare(rec))], _astra())
    assert res.named_effects == [] and res.verdict == "nothing_missing", res.message
    assert {t.effect for t in res.last_trials} >= SENSOR_CANDIDATES


def _friction_recording(ats1_n: float, seed: int) -> PreparedRecording:
    qc = QuarterCar.from_vehicle(_astra(), 0.3, ALL_EFFECTS, ats1_n=ats1_n)
    return prepare(simulate_standard_test(qc, SensorOptions(seed=seed))[0])


def test_an_effect_of_the_base_set_to_the_wrong_value_is_refitted(tmp_path: Path) -> None:
    # The case: the full base of the Astra (friction 40 N in the file) on data
    # with 60 N (it had named plate mass +0.15 kg, gap -1.2 %).
    v = _astra()
    assert v.nonlinear.ats1_n == 40.0
    res = run_discrepancy(
        [("f60", _friction_recording(60.0, 5))], v, save_as="astra-60", models_dir=tmp_path
    )
    assert res.named_effects == ["sliding_friction"], res.message
    step = res.steps[0]
    assert step.kind == "parametric" and set(step.params) == {"ats1_n"}
    assert abs(step.params["ats1_n"] - 60.0) <= 3.0
    assert res.gap_reduction_pct is not None and res.gap_reduction_pct >= 90
    # The sentence says which parameter moved, from what to what.
    assert "re-fitted: sliding_friction (Ats1 40 -> 60" in res.message, res.message
    # No id but the effect's own in the sentence (the dashboard puts words for those).
    assert "_" not in res.message.replace("sliding_friction", ""), res.message
    assert res.saved_model == "astra-60"
    saved = ModelLibrary((PACKAGE_DATA_DIR, tmp_path)).load("astra-60")
    assert isinstance(saved, VehicleModel)
    assert saved.lineage is not None and saved.lineage.effects_added == ("sliding_friction",)
    assert "sliding_friction re-fitted" in saved.description
    assert abs(saved.nonlinear.ats1_n - 60.0) <= 3.0


def test_a_base_effect_is_offered_again_with_its_parameter_free() -> None:
    v = _astra()
    full = Structure(v, effects_for("nonlinear"))
    offered = {c.name: c for c in full.remaining()}
    refit = offered["sliding_friction"]
    assert refit.kind == "parametric" and refit.refits is Effect.SLIDING_FRICTION
    assert refit.effect is None and refit.parameter_name == "ats1_n"
    plus = full.with_candidate(refit)
    assert plus.effects == full.effects  # nothing switched on
    assert [p.name for p in plus.parameters(14.5)] == ["ats1_n"]
    assert plus.car(0.3, {"ats1_n": 60.0}, 14.5).ats1_n == 60.0  # type: ignore[union-attr]
    # Without friction in the base it is the structural candidate, as before.
    without = Structure(v, effects_for("nonlinear", frozenset({Effect.SLIDING_FRICTION})))
    assert next(c for c in without.remaining() if c.name == "sliding_friction").kind == (
        "structural"
    )
    delay = CANDIDATE_BY_NAME["channel_delay"]
    sensed = full.with_candidate(delay).car(0.3, {"force_delay_s": 1e-3}, 14.5)
    assert isinstance(sensed, SensedCar) and sensed.force_delay_s == 1e-3
    assert sensed.car == full.car(0.3, {}, 14.5)  # the same car on a faulty stand


def test_mains_lines_are_solved_in_closed_form() -> None:
    # An independent reference: a synthetic line of known amplitude and frequency in noise.
    fs = 1000.0
    t = np.arange(0.0, 15.0, 1.0 / fs)
    rng = np.random.default_rng(3)
    x = 40.0 * np.sin(2 * np.pi * 59.93 * t + 1.0) + 7.0 * np.cos(2 * np.pi * 179.79 * t)
    x = x + rng.normal(0.0, 20.0, t.size)
    f = mains_frequency(t, x, fs)
    assert f == pytest.approx(59.93, abs=0.005)
    fit, hum = fit_mains(t, x, f)
    assert fit.amplitudes_n[0] == pytest.approx(40.0, abs=4 * fit.sigma_n + 0.5)
    assert fit.amplitudes_n[2] == pytest.approx(7.0, abs=4 * fit.sigma_n + 0.5)
    assert fit.sigma_n == pytest.approx(20.0 * np.sqrt(2.0 / t.size), rel=0.05)
    assert np.std(x - hum) == pytest.approx(20.0, rel=0.03)


def test_a_lag_and_a_missing_effect_are_both_named() -> None:
    # A 2 ms lag on a car whose base model lacks friction: the fault and the effect, each
    # at its own size (the Astra's table friction is 40 N).
    v = _astra()
    rec, _, _ = simulated(Case("both", ASTRA, 0.3, seed=12))
    prep = prepare(force_lag(2e-3)(rec))
    res = run_discrepancy([("both", prep)], v, "nonlinear", ["sliding_friction"])
    assert set(res.named_effects) == {"channel_delay", "sliding_friction"}, res.message
    assert abs(res.parameters["force_delay_s"].value - 2e-3) <= 0.3e-3
    assert abs(res.parameters["ats1_n"].value - v.nonlinear.ats1_n) <= 0.1 * v.nonlinear.ats1_n
    assert "sensor problem" in res.message and "missing: sliding_friction" in res.message
