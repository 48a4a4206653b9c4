"""The read models' rules on measurements: re-tests, void tests, failed friction jobs."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from backend.diagnostics.pipeline import awaiting_friction
from backend.services.views import axles_of, measurement_views
from backend.storage.models import Analysis, Measurement, Wheel
from tests.test_verdict import AGILA, _fast

T0 = datetime(2026, 12, 12, 10, 0, tzinfo=UTC)


def _m(mid: int, wheel: Wheel, minutes: int, voided: bool = False) -> Measurement:
    return Measurement(
        id=mid, test_session_id=1, wheel=wheel, simulated=True, filename=f"{mid}.csv",
        sha256="0" * 64, sample_rate_hz=1000.0, duration_s=15.0,
        created_at=T0 + timedelta(minutes=minutes),
        voided_at=T0 + timedelta(hours=1) if voided else None,
        void_reason="wrong car" if voided else None,
    )  # fmt: skip


def _a(mid: int, doc: dict) -> Analysis:
    return Analysis(measurement_id=mid, result=doc, code_version="9.9.9", is_current=True)


def test_the_newest_recording_of_a_wheel_is_current_and_a_void_one_counts_nowhere() -> None:
    worn = _fast(AGILA, 5, "RL").model_dump(mode="json")
    good = _fast(AGILA, 18, "RL").model_dump(mode="json")
    ms = [_m(1, Wheel.RL, 0), _m(2, Wheel.RL, 5), _m(3, Wheel.RL, 9, voided=True)]
    views = measurement_views(ms, {1: _a(1, worn), 2: _a(2, good), 3: _a(3, worn)})
    status = {v.id: (v.status, v.superseded_by) for v in views}
    assert status == {1: ("superseded", 2), 2: ("current", None), 3: ("void", None)}
    _, verdicts, overall = axles_of(views)
    assert [v.code for v in verdicts] != ["damper_worn"]  # only the current one is judged
    assert overall is not None and overall.severity != "fail"


def test_a_failed_friction_job_is_not_pending_for_ever() -> None:
    pending = awaiting_friction(_fast(AGILA, 18, "RL"), job_id=5).model_dump(mode="json")
    [view] = measurement_views([_m(1, Wheel.RL, 0)], {1: _a(1, pending)}, {5: "fit diverged"})
    assert view.result is not None and view.result.friction is not None
    assert view.result.friction.status == "failed"
    assert view.result.friction.message == "fit diverged"
    assert view.result.verdict is not None and view.result.verdict.code == "friction_unknown"
    [still] = measurement_views([_m(1, Wheel.RL, 0)], {1: _a(1, pending)}, {})
    assert still.result is not None and still.result.verdict is not None
    assert still.result.verdict.code == "friction_pending"
