"""The technician's decision per wheel, axle and vehicle (backend.diagnostics.verdict).

The physical cases are simulated cars whose damper and friction are known (domain.md
section 5 settings); the rule cases change one field of a real result at a time.
"""

from __future__ import annotations

from functools import cache

import pytest

from backend.diagnostics.axle import axle_criteria
from backend.diagnostics.phase import analyze_prepared
from backend.diagnostics.pipeline import analyze_recording, awaiting_friction
from backend.diagnostics.prepared import prepare
from backend.diagnostics.result import (
    SEVERITY_ORDER,
    AnalysisResult,
    DataCheck,
    DataQuality,
    FrictionResult,
    LateralCurve,
    LateralResult,
    Notice,
)
from backend.diagnostics.verdict import (
    axle_of_pair,
    axle_verdict,
    judged,
    vehicle_verdict,
    wheel_verdict,
)
from models.quarter_car import QuarterCar
from models.recording import Recording
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import load_vehicle

ASTRA, AGILA = "opel-astra-van-rear", "opel-agila-rear"


@cache
def _recording(
    vehicle: str, setting: int, ats1_n: float | None, wheel: str, seed: int
) -> Recording:
    v = load_vehicle(vehicle)
    scale = {r.setting: r.multiplier for r in v.damper.settings}[setting]
    qc = QuarterCar.from_vehicle(v, scale, **({} if ats1_n is None else {"ats1_n": ats1_n}))
    rec, _ = simulate_standard_test(qc, SensorOptions(seed=seed, wheel=wheel))
    return rec


@cache
def _fast(vehicle: str, setting: int, wheel: str = "RL", seed: int = 1) -> AnalysisResult:
    """The fast part (no friction) of a simulated test with the model's own friction."""
    return analyze_prepared(
        prepare(_recording(vehicle, setting, None, wheel, seed)), load_vehicle(vehicle)
    )


def _good() -> AnalysisResult:
    # Agila reference damper (setting 18, theta1 0.396): a sound damper.
    r = _fast(AGILA, 18)
    assert r.grade in ("strong", "very_good", "acceptable") and r.egea_pass
    return r


def _done(r: AnalysisResult, **fields: object) -> AnalysisResult:
    """The result with a finished friction separation of the given fields."""
    base = {
        "status": "done",
        "estimate_n": 20.0,
        "uncertainty_n": 3.0,
        "damper_scale": 1.0,
        "phi_min_contribution_deg": 1.0,
        "damper_only_phi_min_deg": r.phi_min_deg,
        "damper_only_grade": r.grade,
    }
    return judged(r.model_copy(update={"friction": FrictionResult(**{**base, **fields})}))


def test_severities_are_ordered_ok_advisory_retest_fail() -> None:
    assert SEVERITY_ORDER == ("ok", "advisory", "retest", "fail")


def test_a_worn_damper_hidden_by_friction_is_headlined_as_worn() -> None:
    # The case: Astra setting 13 (theta1 0.155) with 70 N of suspension friction.
    # Its measured Phi_min grades acceptable; without friction the damper fails.
    res = analyze_recording(_recording(ASTRA, 13, 70.0, "RL", 13), load_vehicle(ASTRA))
    assert res.grade == "acceptable"
    assert res.friction is not None and res.friction.damper_only_grade == "fail"
    v = res.verdict
    assert v is not None
    assert v.code == "damper_worn_masked_by_friction" and v.severity == "fail"
    assert "worn" in v.headline and "friction" in v.headline
    assert "acceptable" not in v.headline.lower()
    assert v.action is not None and "friction" in v.action and "replace" in v.action


def test_a_failing_grade_is_a_worn_damper_even_while_friction_is_pending() -> None:
    # Agila setting 5 (theta1 0.078): Phi_min far below 30 deg.
    fast = _fast(AGILA, 5)
    assert fast.grade == "fail"
    pending = awaiting_friction(fast, job_id=7)
    assert pending.verdict is not None
    assert pending.verdict.code == "damper_worn" and pending.verdict.severity == "fail"


def test_a_passing_grade_waits_for_friction_instead_of_a_final_verdict() -> None:
    pending = awaiting_friction(_good(), job_id=7)
    assert pending.verdict is not None
    assert pending.verdict.code == "friction_pending"
    assert "friction still being computed" in pending.verdict.headline
    assert pending.verdict.severity != "ok"


def test_a_sound_damper_is_ok_once_friction_is_known() -> None:
    v = _done(_good()).verdict
    assert v is not None and v.code == "damper_ok" and v.severity == "ok"
    assert v.action is None


def test_high_friction_on_a_sound_damper_is_an_advisory_with_its_action() -> None:
    r = _good()
    assert r.phi_min_deg is not None
    res = _done(r, phi_min_contribution_deg=12.0, warning="Suspension friction (about 70 N) adds")
    v = res.verdict
    assert v is not None and v.code == "friction_high" and v.severity == "advisory"
    assert v.action is not None and "friction" in v.action


def test_a_damper_below_the_egea_threshold_is_weak() -> None:
    r = _good()
    res = _done(r, damper_only_phi_min_deg=33.0, damper_only_grade="acceptable")
    v = res.verdict
    assert v is not None and v.code == "damper_weak" and "35" in v.headline


def test_an_unusable_recording_asks_for_a_retest() -> None:
    dq = DataQuality(
        status="unusable",
        checks=[DataCheck(code="too_short", passed=False, value=0.02, limit=8.0,
                          message="the recording lasts 0.02 s, a test needs 8 s")],
    )  # fmt: skip
    v = wheel_verdict(_good().model_copy(update={"data_quality": dq}))
    assert v.code == "retest_data_quality" and v.severity == "retest"
    assert v.action is not None and "0.02 s" in v.action


def test_a_doubtful_recording_keeps_the_damper_verdict_and_adds_a_retest() -> None:
    dq = DataQuality(
        status="doubtful",
        checks=[DataCheck(code="noise", passed=False, value=3.0, limit=2.0,
                          message="force noise 3 times the sensor's")],
    )  # fmt: skip
    r = _done(_good())
    v = wheel_verdict(r.model_copy(update={"data_quality": dq}))
    assert v.code == "damper_ok"
    assert v.action is not None and "re-test" in v.action and "noise" in v.action


def test_contact_loss_and_tyre_pressure_have_their_codes() -> None:
    r = _done(_good())
    lost = r.model_copy(
        update={"warnings": [Notice(code="contact_loss", message="the tyre left the plate")]}
    )
    assert wheel_verdict(lost).code == "contact_loss"
    assert wheel_verdict(lost).severity == "retest"
    soft = r.model_copy(update={"tyre_rigidity_flag": "low", "tyre_rigidity_n_per_mm": 140.0})
    v = wheel_verdict(soft)
    assert v.code == "tyre_pressure_check" and "140 N/mm" in v.headline
    assert v.action is not None and "tyre pressure" in v.action


def test_an_axle_with_two_failing_dampers_fails_though_they_are_balanced() -> None:
    # The SL-202-AG: both rear dampers fail with nearly equal Phi_min.
    left, right = _fast(AGILA, 5, "RL", 1), _fast(AGILA, 5, "RR", 2)
    crit = axle_criteria(left, right)
    assert crit is not None and crit.passed  # the balance alone would pass
    av = axle_verdict("rear", left, right, crit)
    assert av.severity == "fail" and av.code == "damper_worn"
    assert "RL" in av.headline and "RR" in av.headline and "worn" in av.headline
    assert any("replace both rear dampers" in a for a in av.actions)
    assert len(av.actions) == 1  # the pair is replaced once, not once per wheel


def test_left_right_imbalance_fails_an_axle_of_passing_dampers() -> None:
    # Agila setting 18 (theta1 0.396) against setting 12 (0.15): both pass, unevenly.
    left = _done(_fast(AGILA, 18, "RL", 1))
    right = _done(_fast(AGILA, 12, "RR", 2))
    crit = axle_criteria(left, right)
    assert crit is not None and not crit.passed and crit.phi_min_pct > 30
    av = axle_verdict("rear", left, right, crit)
    assert av.severity == "fail" and av.code == "left_right_imbalance"
    assert "Φmin" in av.headline and "limit 30 %" in av.headline


def test_an_axle_with_one_wheel_asks_for_the_other() -> None:
    av = axle_verdict("rear", _done(_good()), None, None)
    assert av.severity == "advisory"
    assert any("test RR" in a for a in av.actions)


def _joint_play(condition: str | None, warning: str | None) -> AnalysisResult:
    lateral = LateralResult(
        mode="lateral", band_hz=(4.0, 18.0), f_z0_n=3000.0, vertical_amplitude_m=0.0,
        lateral_amplitude_m=0.003, w_y_curve=LateralCurve(f_hz=[10.0], w_y=[0.1]),
        w_y_mean=0.1, w_y_max=0.1, f_at_w_y_max_hz=10.0, model="citroen-ax-front",
        condition=condition, confidence=None if condition is None else 0.9,
        departure_from_good_sigma=None, warning=warning,
    )  # fmt: skip
    base = _good().model_dump()
    from backend.diagnostics.result import PHASE_FIELDS

    return AnalysisResult.model_validate(
        {**base, **dict.fromkeys(PHASE_FIELDS), "test_kind": "joint_play", "wheel": "FL",
         "lateral": lateral.model_dump(), "verdict": None}
    )  # fmt: skip


def test_joint_play_suspected_fails_and_names_the_joint() -> None:
    v = wheel_verdict(_joint_play("ball_joint_backlash", "joint play suspected: ..."))
    assert v.code == "joint_play_suspected" and v.severity == "fail"
    assert "ball joint" in v.headline and "ball_joint" not in v.headline
    assert v.action is not None and "ball joint" in v.action
    assert wheel_verdict(_joint_play("good", None)).severity == "ok"


def test_the_vehicle_verdict_is_the_worst_axle_with_every_action_worst_first() -> None:
    front = axle_verdict("front", _joint_play("ball_joint_backlash", "suspected"), None, None)
    rear = axle_verdict(
        "rear", _done(_fast(AGILA, 18, "RL")), _done(_fast(AGILA, 18, "RR", 2)), None
    )
    assert rear.severity == "ok"
    vv = vehicle_verdict([front, rear])
    assert vv is not None
    assert vv.severity == "fail" and vv.code == "joint_play_suspected"
    assert vv.headline == front.headline
    assert vv.actions[0] == front.actions[0]
    assert vehicle_verdict([]) is None


def test_axle_of_pair_refuses_two_recordings_of_one_wheel() -> None:
    assert axle_of_pair("RL", "RR") == "rear"
    assert axle_of_pair("FL", "FR") == "front"
    with pytest.raises(ValueError, match="both recordings are of wheel RL"):
        axle_of_pair("RL", "RL")
    with pytest.raises(ValueError, match="left wheel's recording first"):
        axle_of_pair("RR", "RL")
