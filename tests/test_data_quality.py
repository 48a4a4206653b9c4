"""Data quality on real-stand faults: a corpus of perturbed engine recordings.

Every perturbed recording is either diagnosed right (Phi_min within 1.5 deg of the
unperturbed truth, the right grade) or flagged with a specific code; clean recordings of
the accuracy matrix stay `ok` without new warnings.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from backend.diagnostics.grading import grade_phi_min
from backend.diagnostics.phase import analyze_prepared
from backend.diagnostics.pipeline import analyze_recording
from backend.diagnostics.prepared import prepare
from backend.diagnostics.quality.delay import DelayEstimate
from backend.diagnostics.recording import RecordingError, read_recording
from backend.diagnostics.result import AnalysisResult
from models.calibration import truth_phase_minimum
from models.quarter_car import QuarterCar
from models.recording import Recording, to_csv
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import load_vehicle
from tests.perturbations import AGILA, ASTRA, CORPUS, Case, force_lag, simulated
from tests.recording_factory import good_meta, make_recording
from tests.test_analysis import ACCURACY_CASES, _sim

# What each kind of case must be flagged with when it is not right.
EXPECTED_CODE = {
    "lag": "channel_delay_suspected",
    "slipped": "channel_delay_suspected",
    "acc-": "accelerometer_disagrees",
    "displacement-inverted": "displacement_inverted",
    "force-inverted": "force_inverted",
    "hum": "mains_interference_removed",
    "plate18kg": "plate_mass_suspect",
    "-m3-": "plate_mass_inconsistent",
    "contact-loss": "contact_loss",
}


def _analyse(case: Case, rec: Recording) -> AnalysisResult:
    v = load_vehicle(case.vehicle) if case.with_model else None
    return analyze_prepared(prepare(rec, case.stand_plate_mass_kg, None, (), v), v)


def _failed(res: AnalysisResult) -> list[str]:
    return [c.code for c in res.data_quality.checks if not c.passed]


@pytest.mark.parametrize(
    "case",
    [
        pytest.param(c, marks=pytest.mark.xfail(reason=c.known_limit, strict=True))
        if c.known_limit
        else c
        for c in CORPUS
    ],
    ids=[c.name for c in CORPUS],
)
def test_each_perturbed_recording_is_right_or_flagged(case: Case) -> None:
    rec, truth, _ = simulated(case)
    res = _analyse(case, case.perturb(rec))
    true_phi = truth_phase_minimum(truth).phi_min_deg
    failed = _failed(res)
    right = (
        res.phi_min_deg is not None
        and abs(res.phi_min_deg - true_phi) <= 1.5
        and res.grade == grade_phi_min(true_phi)
    )
    expected = [code for key, code in EXPECTED_CODE.items() if key in case.name]
    if expected and not (right and ("lag" in case.name or "slipped" in case.name)):
        # A fault is named, whether or not the result is right; a lag small enough to
        # leave the result right need not be.
        assert expected[0] in failed, (case.name, failed)
    assert right or failed, f"{case.name}: graded silently wrong ({res.phi_min_deg}, {true_phi})"
    if not right:
        assert res.data_quality.status != "ok" or res.grade is None or res.phi_min_deg is None
    for c in res.data_quality.checks:
        assert "np." not in c.message and "float64" not in c.message


@pytest.mark.parametrize(("vehicle", "scale", "seed"), ACCURACY_CASES)
def test_clean_recordings_stay_ok_without_new_warnings(
    vehicle: str, scale: float, seed: int
) -> None:
    rec, _, _ = _sim(vehicle, scale, seed)
    v = load_vehicle(vehicle)
    res = analyze_prepared(prepare(rec, vehicle=v), v)
    assert res.data_quality.status == "ok"
    assert _failed(res) == []
    assert [w.code for w in res.warnings] == []
    assert {c.code for c in res.data_quality.checks} >= {
        "accelerometer_agrees",
        "mains_interference",
        "channel_delay",
        "phase_plausible",
        "contact",
        "rundown_slope",
        "plate_mass_consistent",
    }


@pytest.mark.parametrize(("vehicle", "scale", "seed"), ACCURACY_CASES)
def test_clean_recordings_without_a_model_raise_no_lag(
    vehicle: str, scale: float, seed: int
) -> None:
    rec, _, _ = _sim(vehicle, scale, seed)
    res = analyze_prepared(prepare(rec), None)
    assert res.data_quality.status == "ok"
    assert _failed(res) == []
    delay = next(c for c in res.data_quality.checks if c.code == "channel_delay")
    assert delay.value is not None  # judged against the class template


def test_a_lag_without_a_model_is_flagged_not_corrected() -> None:
    case = next(c for c in CORPUS if c.name == "agila-0.63-lag2ms-no-model")
    rec, _, _ = simulated(case)
    res = _analyse(case, case.perturb(rec))
    check = next(c for c in res.data_quality.checks if c.code == "channel_delay_suspected")
    assert check.value is not None and 1.5 <= check.value <= 2.5
    assert "no vehicle model" in check.message and "removed" not in check.message
    assert res.force_delay_s == 0.0
    assert res.data_quality.status == "doubtful" and res.grade is not None


def test_a_lag_with_a_model_is_corrected_and_said() -> None:
    case = next(c for c in CORPUS if c.name == f"{AGILA}-0.24-lag2.0ms")
    rec, truth, _ = simulated(case)
    res = _analyse(case, case.perturb(rec))
    check = next(c for c in res.data_quality.checks if c.code == "channel_delay_suspected")
    assert check.value is not None and 1.75 <= check.value <= 2.25  # the estimate, ms
    assert "removed the estimated lag" in check.message
    assert res.force_delay_s == pytest.approx(check.value * 1e-3, abs=6e-6)  # value: 0.01 ms
    assert abs(res.phi_min_deg - truth_phase_minimum(truth).phi_min_deg) < 1.5
    assert res.data_quality.status == "doubtful"


@pytest.mark.parametrize(
    "case",
    [c for c in CORPUS if c.with_model and ("-m2x" in c.name or "-k2x" in c.name)],
    ids=lambda c: c.name,
)
def test_a_car_unlike_its_model_raises_no_stand_fault(case: Case) -> None:
    # Unsprung mass +25..50 %, tyre +-30 %: the stand is right, no fault to claim. A tyre
    # 30 % stiffer looks like a small lag (up to 0.45 ms): at most an unconfirmed one that
    # names the tyre, never corrected, its Phi_min shift within the stated uncertainty.
    rec, truth, _ = simulated(case)
    res = _analyse(case, rec)
    failed = _failed(res)
    assert failed in ([], ["channel_delay_suspected"]), case.name
    delay = next(c for c in res.data_quality.checks if c.code.startswith("channel_delay"))
    assert delay.value is not None and abs(delay.value) <= 0.5  # the estimate, ms
    if failed:
        assert "k2x1.3" in case.name and "tyre differs" in delay.message
        assert res.force_delay_s == 0.0 and res.data_quality.status == "doubtful"
        error = abs(res.phi_min_deg - truth_phase_minimum(truth).phi_min_deg)
        assert error <= 2.0 * (res.phi_min_uncertainty_deg or 0.0)


@pytest.mark.parametrize("name", [f"{ASTRA}-0.3-lag0.5ms", f"{AGILA}-0.24-lag0.5ms"])
def test_an_unconfirmed_lag_widens_the_uncertainty_and_is_not_corrected(name: str) -> None:
    case = next(c for c in CORPUS if c.name == name)
    rec, truth, _ = simulated(case)
    lagged = case.perturb(rec)
    true_phi = truth_phase_minimum(truth).phi_min_deg
    res = _analyse(case, lagged)
    check = next(c for c in res.data_quality.checks if c.code == "channel_delay_suspected")
    assert check.value is not None and 0.3 < check.value < 0.7  # the estimate, ms
    assert "may lag" in check.message and "too high" in check.message
    assert "removed" not in check.message
    assert res.force_delay_s == 0.0  # not corrected: it may be the tyre
    assert res.data_quality.status == "doubtful" and res.grade is not None
    error = abs(res.phi_min_deg - true_phi)
    assert error > 1.0  # the lag is still in Phi_min ...
    assert res.phi_min_uncertainty_deg is not None
    assert error <= 2.0 * res.phi_min_uncertainty_deg  # ... and the result says how far
    # The stand's self-test as the delay's source is trusted within 3 sigma.
    v = load_vehicle(case.vehicle)
    trusted = analyze_prepared(prepare(lagged, None, 0.0, (), v), v)
    assert _failed(trusted) == [] and trusted.data_quality.status == "ok"
    assert trusted.phi_min_uncertainty_deg is not None and trusted.phi_min_uncertainty_deg < 0.5


def test_only_a_model_based_lag_between_2_and_3_sigma_beyond_0_3_ms_is_unconfirmed() -> None:
    assert DelayEstimate(0.5e-3, 0.2e-3, "model").unconfirmed
    assert DelayEstimate(-0.45e-3, 0.2e-3, "model").unconfirmed
    assert not DelayEstimate(0.35e-3, 0.2e-3, "model").unconfirmed  # below 2 sigma
    assert not DelayEstimate(0.25e-3, 0.1e-3, "model").unconfirmed  # below 0.3 ms
    assert not DelayEstimate(0.7e-3, 0.2e-3, "model").unconfirmed  # beyond 3 sigma: suspected
    assert not DelayEstimate(0.5e-3, 0.2e-3, "template").unconfirmed


@pytest.mark.parametrize(
    "case",
    [c for c in CORPUS if c.with_model and ("lag" in c.name or "slipped" in c.name)],
    ids=lambda c: c.name,
)
def test_a_lag_is_not_taken_for_a_wrong_plate_mass(case: Case) -> None:
    rec, _, _ = simulated(case)
    res = _analyse(case, case.perturb(rec))
    assert "plate_mass_inconsistent" not in _failed(res)
    assert res.plate_mass_kg == 14.5


def test_mains_hum_is_removed_with_an_uncertainty() -> None:
    case = next(c for c in CORPUS if c.name == f"{ASTRA}-0.41-hum100N-60Hz")
    rec, truth, _ = simulated(case)
    res = _analyse(case, case.perturb(rec))
    check = next(c for c in res.data_quality.checks if c.code == "mains_interference_removed")
    assert check.value == pytest.approx(100.0, rel=0.1)
    assert "at 60." in check.message or "at 59.9 Hz" in check.message
    assert res.phi_min_uncertainty_deg is not None and res.phi_min_uncertainty_deg < 1.0
    assert abs(res.phi_min_deg - truth_phase_minimum(truth).phi_min_deg) < 1.5
    assert res.data_quality.status == "ok"  # removed: the result stands


def test_unusable_data_get_no_grade_and_say_why() -> None:
    case = next(c for c in CORPUS if c.name == "astra-0.49-displacement-inverted")
    rec, _, _ = simulated(case)
    res = _analyse(case, case.perturb(rec))
    assert res.data_quality.status == "unusable"
    assert res.grade is None and res.egea_pass is None and res.theta1_estimate is None
    assert any(w.code == "displacement_inverted" for w in res.warnings)
    # The stored JSON reads back (the validator allows a grade-less phase result).
    again = AnalysisResult.model_validate(res.model_dump(mode="json"))
    assert again.data_quality.status == "unusable"


def test_contact_loss_fails_without_a_phase_minimum() -> None:
    case = next(c for c in CORPUS if c.name == "astra-0.05-contact-loss")
    rec, _, _ = simulated(case)
    res = _analyse(case, rec)
    assert res.grade == "fail" and res.phi_min_deg is None and res.egea_pass is False
    check = next(c for c in res.data_quality.checks if c.code == "contact_loss")
    assert check.value is not None and check.value > 0.15
    assert "left the plate" in check.message
    AnalysisResult.model_validate(res.model_dump(mode="json"))


def test_a_lag_without_a_model_that_breaks_passivity_is_unusable() -> None:
    # A force 6 ms early pushes Phi beyond 180 deg at the top of the sweep.
    v = load_vehicle(AGILA)
    rec, _ = simulate_standard_test(QuarterCar.from_vehicle(v, 0.3), SensorOptions(seed=5))
    res = analyze_prepared(prepare(force_lag(-6e-3)(rec)), None)
    assert res.data_quality.status == "unusable", _failed(res)
    assert res.grade is None
    assert set(_failed(res)) & {"channel_delay_suspected", "phase_implausible"}


def test_plate_mass_against_the_stand_self_test() -> None:
    case = next(c for c in CORPUS if c.name == "astra-0.49-plate18kg-file14.5")
    rec, _, _ = simulated(case)
    res = _analyse(case, rec)
    check = next(c for c in res.data_quality.checks if c.code == "plate_mass_suspect")
    assert check.value == pytest.approx(-3.5, abs=0.01)
    assert "18.00 kg" in check.message and res.data_quality.status == "doubtful"


def test_a_wrong_plate_mass_in_the_file_is_estimated_from_the_loaded_recording() -> None:
    # Plate really 18 kg, the file says 14.5, the stand has no self-test.
    case = next(c for c in CORPUS if c.name == f"{ASTRA}-0.49-m3-18kg-file14.5")
    rec, truth, _ = simulated(case)
    res = _analyse(case, rec)
    check = next(c for c in res.data_quality.checks if c.code == "plate_mass_inconsistent")
    assert check.value is not None and 2.0 <= check.value <= 3.5  # estimate - file, kg
    assert "corrected the plate inertia" in check.message and "14.50 kg" in check.message
    assert res.plate_mass_kg == pytest.approx(14.5 + check.value, abs=0.01)
    assert res.data_quality.status == "doubtful"
    assert abs(res.phi_min_deg - truth_phase_minimum(truth).phi_min_deg) < 1.5


def test_a_plate_mass_from_the_stand_is_reported_not_replaced() -> None:
    # The stand's self-test says 14.5 kg, the recording states none, the plate is 18 kg.
    case = next(c for c in CORPUS if c.name == f"{ASTRA}-0.49-m3-18kg-file14.5")
    rec, _, _ = simulated(case)
    rec = dataclasses.replace(rec, meta=dataclasses.replace(rec.meta, plate_mass_kg=None))
    v = load_vehicle(ASTRA)
    res = analyze_prepared(prepare(rec, 14.5, None, (), v), v)
    check = next(c for c in res.data_quality.checks if c.code == "plate_mass_inconsistent")
    assert "run the stand self-test" in check.message and "stand's self-test" in check.message
    assert res.plate_mass_kg == 14.5
    assert res.data_quality.status == "doubtful"


def test_no_plate_mass_claim_without_a_vehicle_model() -> None:
    case = next(c for c in CORPUS if c.name == f"{ASTRA}-0.49-m3-18kg-file14.5")
    rec, _, _ = simulated(case)
    res = analyze_prepared(prepare(rec), None)
    assert not any(c.code.startswith("plate_mass") for c in res.data_quality.checks)
    assert res.plate_mass_kg == 14.5


def test_steep_rundown_is_noted_and_3_hz_per_s_is_not() -> None:
    steep = analyze_prepared(prepare(make_recording(rundown_hz_per_s=3.5)), None)
    assert "rundown_too_steep" in _failed(steep)
    assert "3.50 Hz/s" in next(w.message for w in steep.warnings if w.code == "rundown_too_steep")
    at_limit = analyze_prepared(prepare(make_recording(rundown_hz_per_s=2.9)), None)
    assert "rundown_too_steep" not in _failed(at_limit)


def _csv(meta_overrides: dict, **signal: float) -> bytes:
    return to_csv(make_recording(good_meta(**meta_overrides), **signal)).encode()


def test_amplitude_limit_is_inclusive() -> None:
    # 3.30 mm is within the spec's 3 +/- 0.3 mm; 3.33 mm is not.
    read_recording(_csv({}, amplitude_m=0.0033, noise=False))
    with pytest.raises(RecordingError) as err:
        read_recording(_csv({}, amplitude_m=0.00333, noise=False))
    assert err.value.code == "amplitude_out_of_range"


def test_theta1_outside_the_settings_table_is_flagged_as_extrapolated() -> None:
    v = load_vehicle(AGILA)
    rec, _ = simulate_standard_test(QuarterCar.from_vehicle(v, 0.08), SensorOptions(seed=3))
    res = analyze_prepared(prepare(rec, vehicle=v), v)
    assert res.theta1_estimate is not None and res.theta1_estimate.nonlinear is not None
    assert res.theta1_estimate.nonlinear < 0.055  # the table's lowest setting
    assert "theta1_extrapolated" in _failed(res)
    assert res.data_quality.status == "ok"  # a note: the grade stands


def test_two_dips_refine_the_lower_one_never_below_the_measured_cycles() -> None:
    v = load_vehicle(AGILA)
    qc = QuarterCar.from_vehicle(v, 0.3, ats1_n=150.0)
    rec, _ = simulate_standard_test(qc, SensorOptions(seed=2))
    res = analyze_prepared(prepare(rec, vehicle=v), v)
    c = res.curve
    assert c is not None and res.phi_min_deg is not None
    band = [p for f, p in zip(c.f_hz, c.phi_deg, strict=True) if 4.0 <= f <= 18.0]
    unc = res.phi_min_uncertainty_deg or 0.0
    assert res.phi_min_deg >= min(band) - unc - 1e-9


def test_data_quality_survives_the_reader_round_trip() -> None:
    rec, _, _ = _sim(ASTRA, 0.49, 5)
    bad = dataclasses.replace(
        rec, channels={**rec.channels, "plate_acceleration_m_s2": -rec.plate_acceleration_m_s2}
    )
    read, _ = read_recording(to_csv(bad).encode())
    res = analyze_prepared(prepare(read), None)
    assert "accelerometer_disagrees" in _failed(res)
    assert res.acceleration_source == "derived"
    assert np.isfinite(res.phi_min_deg)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("vehicle", "scale", "m2_factor", "k2_scale"),
    [
        (ASTRA, 0.49, 2.0, 1.0),
        (ASTRA, 0.49, 1.0, 0.7),
        (ASTRA, 0.49, 1.5, 1.0),
        (ASTRA, 0.49, 1.5, 0.7),
        (ASTRA, 0.3, 1.5, 1.3),
        (ASTRA, 0.49, 1.25, 1.3),
        (AGILA, 0.3, 1.5, 1.0),
        (AGILA, 1.39, 1.5, 0.7),
    ],
)
def test_friction_is_right_or_says_it_is_undetermined(
    vehicle: str, scale: float, m2_factor: float, k2_scale: float
) -> None:
    v = load_vehicle(vehicle)
    qc = QuarterCar.from_vehicle(v, scale, m2_kg=v.linear.m2_kg * m2_factor, k2_scale=k2_scale)
    rec, _ = simulate_standard_test(qc, SensorOptions(seed=4))
    res = analyze_recording(rec, v)
    fr = res.friction
    assert fr is not None
    if m2_factor >= 2.0:
        # Twice the unsprung mass: never a confident number from a parameter at its bound.
        assert fr.status == "undetermined"
        assert fr.estimate_n is None and fr.damper_scale is None
        assert any(w.code == "friction_undetermined" for w in res.warnings)
        assert fr.message and "not determined" in fr.message
    else:
        # Up to +50 % unsprung mass and +-30 % tyre the fit frees both and finds the friction.
        assert fr.status == "done" and fr.estimate_n is not None, fr.message
        assert abs(fr.estimate_n - qc.ats1_n) <= 10.0
        assert fr.message is not None
        if m2_factor != 1.0:
            assert "unsprung mass fitted" in fr.message
        if k2_scale != 1.0:
            assert "tyre fitted" in fr.message


def test_a_grade_less_result_gets_no_friction_fit() -> None:
    case = next(c for c in CORPUS if c.name == "astra-0.05-contact-loss")
    rec, _, _ = simulated(case)
    res = analyze_recording(rec, load_vehicle(ASTRA))
    assert res.friction is not None and res.friction.status == "unavailable"
    assert "left the plate" in (res.friction.message or "")


def test_the_stand_self_test_is_recommended_when_missing_or_old() -> None:
    from datetime import UTC, datetime, timedelta

    from backend.services.analysis_jobs import SELFTEST_MAX_AGE_DAYS, selftest_notices
    from backend.storage.models import Stand

    now = datetime(2026, 12, 17, tzinfo=UTC)
    never = Stand(name="TUZ-1", calibrated_at=None)
    fresh = Stand(name="TUZ-2", calibrated_at=now - timedelta(days=10))
    old = Stand(name="TUZ-3", calibrated_at=now - timedelta(days=SELFTEST_MAX_AGE_DAYS + 5))
    assert [n.code for n in selftest_notices(never, now)] == ["stand_selftest_recommended"]
    assert "no self-test" in selftest_notices(never, now)[0].message
    assert selftest_notices(fresh, now) == []
    assert f"{SELFTEST_MAX_AGE_DAYS + 5} days old" in selftest_notices(old, now)[0].message
    assert selftest_notices(None, now) == []
