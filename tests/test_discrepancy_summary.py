"""`shocklab discrepancy`'s summary: the BIC change with the dashboard's sign, "not saved" once."""

from __future__ import annotations

from backend.cli.discrepancy_commands import _summary
from backend.diagnostics.discrepancy.result import BaseRef, DiscrepancyResult, Step


def _result(score_delta: float, effect: str = "sliding_friction") -> DiscrepancyResult:
    step = Step.model_construct(
        effect=effect,
        kind="sensor" if effect == "channel_delay" else "structural",
        joint=None,
        params={},
        uncertainty={},
        score_delta=score_delta,
        gap_after=1.1,
    )
    return DiscrepancyResult.model_construct(
        vehicle="opel-agila-rear",
        recordings=["a.csv"],
        workflow="vertical",
        base=BaseRef(model="nonlinear", effects=["wheel_hop"], without=["sliding_friction"]),
        where=[],
        gap_before=3.2,
        gap_after=1.1,
        gap_reduction_pct=66.0,
        steps=[step],
        parameters={},
        removed_effects=[],
        message="missing: sliding_friction; with it the model matches to the noise level",
        saved_model=None,
        saved_model_reason="no models directory configured",  # the engine's own reason
    )


def test_a_named_effect_prints_the_bic_change_it_brings_negative_when_it_helps() -> None:
    assert "named sliding_friction: BIC change -118, gap 1.10" in _summary(_result(118.4))
    # An effect kept although it made BIC worse (never named so, but the sign must hold).
    assert "BIC change +3," in _summary(_result(-3.0))


def test_a_model_not_saved_is_said_once_with_the_reason() -> None:
    text = _summary(_result(118.4))
    assert text.lower().count("not saved") == 1
    assert "not saved: no models directory configured" in text


def test_a_sensor_fault_is_said_to_be_one() -> None:
    text = _summary(_result(5000.0, "channel_delay"))
    assert "named channel_delay - a sensor fault, not the car: BIC change -5000" in text
    assert "sensor fault" not in _summary(_result(118.4))
