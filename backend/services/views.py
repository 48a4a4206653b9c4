"""Read models of the API and the reports: test sessions with axles, vehicle history.

They build the typed views of view_models.py from what storage holds.
"""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy.orm import Session

from backend.diagnostics.axle import axle_criteria, skipped_note
from backend.diagnostics.grading import (
    EGEA,
    GRADE_WORDS,
    PHASE_GRADES,
    PHASE_SCHEME_SOURCE,
    Grade,
)
from backend.diagnostics.result import AnalysisResult
from backend.services.view_models import (
    AnalysisRef,
    AxleName,
    AxleView,
    EgeaScheme,
    GradeBand,
    GradingScheme,
    HistoryPoint,
    LastTest,
    MeasurementDetail,
    MeasurementSummary,
    SessionView,
    VehicleRef,
)
from backend.storage.models import Analysis, Measurement, Stand, TestSession, User, Wheel
from backend.storage.repositories import (
    AnalysisRepository,
    MeasurementRepository,
    TestSessionRepository,
    VehicleRepository,
)

AXLES: tuple[tuple[AxleName, Wheel, Wheel], ...] = (
    ("front", Wheel.FL, Wheel.FR),
    ("rear", Wheel.RL, Wheel.RR),
)


def _current(analyses: Sequence[Analysis]) -> dict[int, Analysis]:
    return {a.measurement_id: a for a in analyses if a.is_current}


def measurement_summary(m: Measurement, analysis: Analysis | None) -> MeasurementSummary:
    """A measurement with its current result, as sessions and listings show it."""
    return MeasurementSummary(
        id=m.id,
        test_session_id=m.test_session_id,
        wheel=m.wheel,
        simulated=m.simulated,
        filename=m.filename,
        sha256=m.sha256,
        sample_rate_hz=m.sample_rate_hz,
        duration_s=m.duration_s,
        created_at=m.created_at,
        code_version=None if analysis is None else analysis.code_version,
        result=None if analysis is None else AnalysisResult.model_validate(analysis.result),
    )


def measurement_detail(m: Measurement, history: Sequence[Analysis]) -> MeasurementDetail:
    """A measurement with its current result and every analysis it has had."""
    current = next((a for a in history if a.is_current), None)
    return MeasurementDetail(
        **dict(measurement_summary(m, current)),
        analyses=[
            AnalysisRef(
                id=a.id,
                code_version=a.code_version,
                created_at=a.created_at,
                is_current=a.is_current,
            )
            for a in history
        ],
    )


def latest_per_wheel(items: Sequence[MeasurementSummary]) -> dict[Wheel, MeasurementSummary]:
    """The newest measurement of each wheel (a wheel tested twice in a visit counts once)."""
    out: dict[Wheel, MeasurementSummary] = {}
    for item in sorted(items, key=lambda x: x.id):
        out[item.wheel] = item
    return out


def axles_of(items: Sequence[MeasurementSummary]) -> list[AxleView]:
    """Per axle: its wheels' measurements and the EGEA relative criteria when both exist."""
    wheels = latest_per_wheel(items)
    out = []
    for name, left, right in AXLES:
        lm, rm = wheels.get(left), wheels.get(right)
        if lm is None and rm is None:
            continue
        relative = note = None
        if lm is not None and rm is not None and lm.result and rm.result:
            relative = axle_criteria(lm.result, rm.result)
            note = skipped_note(lm.result, rm.result)
        out.append(
            AxleView(
                axle=name,
                left_measurement_id=None if lm is None else lm.id,
                right_measurement_id=None if rm is None else rm.id,
                relative=relative,
                relative_note=note,
            )
        )
    return out


def session_view(session: Session, workshop_id: int, test_session_id: int) -> SessionView:
    """A test session with its vehicle, every wheel's current result and the axle criteria."""
    ts = TestSessionRepository(session, workshop_id).get(test_session_id)
    vehicle = VehicleRepository(session, workshop_id).get(ts.vehicle_id)
    ms = MeasurementRepository(session, workshop_id).for_sessions([ts.id])
    current = _current(
        AnalysisRepository(session, workshop_id).for_measurements([m.id for m in ms])
    )
    items = [measurement_summary(m, current.get(m.id)) for m in ms]
    technician = session.get(User, ts.technician_id) if ts.technician_id else None
    stand = session.get(Stand, ts.stand_id) if ts.stand_id else None
    return SessionView(
        id=ts.id,
        vehicle_id=vehicle.id,
        vehicle=VehicleRef(
            id=vehicle.id,
            vin=vehicle.vin,
            registration=vehicle.registration,
            make=vehicle.make,
            model=vehicle.model,
            year=vehicle.year,
            vehicle_model_name=vehicle.vehicle_model_name,
        ),
        started_at=ts.started_at,
        odometer_km=ts.odometer_km,
        technician=None if technician is None else technician.email,
        stand=None if stand is None else stand.name,
        tyre_pressures_bar=ts.tyre_pressures or {},
        simulated=any(i.simulated for i in items),
        measurements=items,
        latest_per_wheel={w: m.id for w, m in latest_per_wheel(items).items()},
        axles=axles_of(items),
    )


def vehicle_history(session: Session, workshop_id: int, vehicle_id: int) -> list[HistoryPoint]:
    """Phi_min per wheel over time: one point per measurement, oldest first."""
    return vehicle_histories(session, workshop_id, [vehicle_id])[vehicle_id]


def vehicle_histories(
    session: Session, workshop_id: int, vehicle_ids: Sequence[int]
) -> dict[int, list[HistoryPoint]]:
    """`vehicle_history` of each of the vehicles, in three queries for all of them."""
    sessions = TestSessionRepository(session, workshop_id).for_vehicles(vehicle_ids)
    by_id: dict[int, TestSession] = {s.id: s for s in sessions}
    ms = MeasurementRepository(session, workshop_id).for_sessions(list(by_id))
    current = _current(
        AnalysisRepository(session, workshop_id).for_measurements([m.id for m in ms])
    )
    histories: dict[int, list[HistoryPoint]] = {v: [] for v in vehicle_ids}
    for m in ms:
        a = current.get(m.id)
        if a is None:
            continue
        r = a.result
        fr = r.get("friction") or {}
        # A joint-play test (lateral mode) has no Phi_min: its point carries the condition.
        lat = r.get("lateral") or {}
        joint_play = r.get("test_kind", "phase") == "joint_play"
        histories[by_id[m.test_session_id].vehicle_id].append(
            HistoryPoint(
                measurement_id=m.id,
                test_session_id=m.test_session_id,
                tested_at=by_id[m.test_session_id].started_at,
                wheel=m.wheel,
                test_kind=r.get("test_kind", "phase"),
                phi_min_deg=r["phi_min_deg"],
                grade=r["grade"],
                egea_pass=r["egea_pass"],
                simulated=m.simulated,
                friction_warning=fr.get("warning"),
                joint_play_condition=lat.get("condition") if joint_play else None,
                joint_play_warning=lat.get("warning") if joint_play else None,
            )
        )
    for points in histories.values():
        points.sort(key=lambda p: (p.tested_at, p.measurement_id))
    return histories


def last_grades(
    session: Session, workshop_id: int, vehicle_ids: Sequence[int]
) -> dict[int, LastTest | None]:
    """The last test session's grade per axle (worst wheel) of each vehicle, for listings."""
    return {
        v: _last_grades(history)
        for v, history in vehicle_histories(session, workshop_id, vehicle_ids).items()
    }


def _last_grades(history: list[HistoryPoint]) -> LastTest | None:
    if not history:
        return None
    last = history[-1].test_session_id
    rank = {"fail": 0, "acceptable": 1, "strong": 2, "very_good": 3}
    axles: dict[AxleName, Grade] = {}
    for p in history:
        if p.test_session_id != last or p.grade is None:
            continue  # a joint-play test has no phase-angle grade
        axle: AxleName = "front" if p.wheel in (Wheel.FL, Wheel.FR) else "rear"
        if axle not in axles or rank[p.grade] < rank[axles[axle]]:
            axles[axle] = p.grade
    return LastTest(
        test_session_id=last,
        tested_at=history[-1].tested_at,
        axles=axles,
        simulated=any(p.simulated for p in history if p.test_session_id == last),
    )


def grading_scheme() -> GradingScheme:
    """The grading rules of diagnostics/grading.py as the dashboard draws and words them."""
    bounds = sorted(PHASE_GRADES)  # ascending: the band of each grade ends at the next bound
    lows: list[tuple[float | None, Grade]] = [(None, "fail"), *bounds]
    grades = [
        GradeBand(
            grade=grade,
            words=GRADE_WORDS[grade],
            from_deg=low,
            to_deg=lows[i + 1][0] if i + 1 < len(lows) else None,
        )
        for i, (low, grade) in enumerate(lows)
    ]
    egea = EgeaScheme(
        source=EGEA.source,
        band_hz=EGEA.band_hz,
        phi_min_threshold_deg=EGEA.phi_min_threshold_deg,
        max_relative_phi_min_pct=EGEA.max_relative_phi_min_pct,
        max_relative_rfa_max_pct=EGEA.max_relative_rfa_max_pct,
        max_relative_rigidity_pct=EGEA.max_relative_rigidity_pct,
    )
    return GradingScheme(source=PHASE_SCHEME_SOURCE, grades=grades, egea=egea)
