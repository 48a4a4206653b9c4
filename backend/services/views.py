"""Read models of the API and the reports: test sessions with axles and verdicts, history.

Every verdict comes from `backend.diagnostics.verdict`, judged again on read so that a
stored result (even one from before verdicts) shows the current rules' decision. A void
measurement is shown but judged nowhere; of a wheel's other measurements in a visit the
newest is current and the earlier are superseded re-tests.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.diagnostics.axle import axle_criteria, skipped_note
from backend.diagnostics.grading import (
    EGEA,
    PHASE_GRADES,
    PHASE_SCHEME_SOURCE,
    Grade,
    grade_words,
)
from backend.diagnostics.result import AnalysisResult
from backend.diagnostics.verdict import (
    AXLE_WHEELS,
    AxleVerdict,
    VehicleVerdict,
    axle_verdict,
    in_language,
    vehicle_verdict,
)
from backend.i18n import DEFAULT_LANGUAGE, N_, Language, text
from backend.services.view_models import (
    AnalysisInfo,
    AxleView,
    EgeaScheme,
    GradeBand,
    GradingScheme,
    HistoryPoint,
    LastVisit,
    MeasurementDetail,
    MeasurementStatus,
    MeasurementView,
    SessionView,
    VehicleSummary,
)
from backend.storage.models import (
    Analysis,
    Job,
    JobStatus,
    Measurement,
    Stand,
    TestSession,
    User,
)
from backend.storage.repositories import (
    AnalysisRepository,
    MeasurementRepository,
    TestSessionRepository,
    VehicleRepository,
)


def _iso(value: object) -> str | None:
    return None if value is None else value.isoformat()  # type: ignore[attr-defined]


def _result(
    analysis: Analysis | None, failed_jobs: dict[int, str], language: Language = DEFAULT_LANGUAGE
) -> AnalysisResult | None:
    """The stored result judged now, worded in `language`; a friction job that failed is no
    longer "pending"."""
    if analysis is None:
        return None
    r = AnalysisResult.model_validate(analysis.result)
    fr = r.friction
    if fr is not None and fr.status == "pending" and fr.job_id in failed_jobs:
        why = text(failed_jobs[fr.job_id], language)  # "the friction job failed" is a msgid
        failed = fr.model_copy(
            update={"status": "failed", "message": why, "message_template": None}
        )
        r = r.model_copy(update={"friction": failed})
    return in_language(r, language)


def failed_friction_jobs(
    session: Session, workshop_id: int, analyses: Iterable[Analysis]
) -> dict[int, str]:
    """Error of each failed job that the results' pending friction waits for."""
    waiting = [
        fr["job_id"]
        for a in analyses
        if (fr := a.result.get("friction") or {}).get("status") == "pending" and fr.get("job_id")
    ]
    if not waiting:
        return {}
    rows = session.execute(
        select(Job.id, Job.error).where(
            Job.workshop_id == workshop_id, Job.id.in_(waiting), Job.status == JobStatus.failed
        )
    )
    return {job_id: error or N_("the friction job failed") for job_id, error in rows}


def measurement_views(
    ms: Sequence[Measurement],
    current: dict[int, Analysis],
    failed_jobs: dict[int, str] | None = None,
    language: Language = DEFAULT_LANGUAGE,
) -> list[MeasurementView]:
    """The measurements of visits, each with its status (current, superseded, void)."""
    newest: dict[tuple[int, str], int] = {}
    for m in sorted(ms, key=lambda m: (m.created_at, m.id)):
        if m.voided_at is None:
            newest[(m.test_session_id, m.wheel.value)] = m.id
    out = []
    for m in ms:
        latest = newest.get((m.test_session_id, m.wheel.value))
        status: MeasurementStatus = (
            "void" if m.voided_at is not None else "current" if latest == m.id else "superseded"
        )
        analysis = current.get(m.id)
        out.append(
            MeasurementView(
                id=m.id,
                test_session_id=m.test_session_id,
                wheel=m.wheel.value,
                simulated=m.simulated,
                filename=m.filename,
                sha256=m.sha256,
                sample_rate_hz=m.sample_rate_hz,
                duration_s=m.duration_s,
                created_at=m.created_at.isoformat(),
                code_version=None if analysis is None else analysis.code_version,
                result=_result(analysis, failed_jobs or {}, language),
                status=status,
                superseded_by=latest if status == "superseded" else None,
                note=m.note,
                void_reason=m.void_reason,
                voided_at=_iso(m.voided_at),
            )
        )
    return out


def _judged_views(
    session: Session,
    workshop_id: int,
    ms: Sequence[Measurement],
    language: Language = DEFAULT_LANGUAGE,
) -> list[MeasurementView]:
    """The views of measurements with their current results, judged (words in `language`)."""
    analyses = AnalysisRepository(session, workshop_id).for_measurements([m.id for m in ms])
    current = {a.measurement_id: a for a in analyses if a.is_current}
    failed = failed_friction_jobs(session, workshop_id, current.values())
    return measurement_views(ms, current, failed, language)


def axles_of(
    items: Sequence[MeasurementView], language: Language = DEFAULT_LANGUAGE
) -> tuple[list[AxleView], list[AxleVerdict], VehicleVerdict | None]:
    """Per tested axle: its current wheels, the EGEA criteria and the verdict; the vehicle's."""
    wheels = {m.wheel: m for m in items if m.status == "current"}
    axles: list[AxleView] = []
    verdicts: list[AxleVerdict] = []
    for name, (left, right) in AXLE_WHEELS.items():
        lm, rm = wheels.get(left), wheels.get(right)
        if lm is None and rm is None:
            continue
        lres = None if lm is None else lm.result
        rres = None if rm is None else rm.result
        crit = note = None
        if lres is not None and rres is not None:
            crit = axle_criteria(lres, rres)
            note = skipped_note(lres, rres, language)
        axles.append(
            AxleView(
                axle=name,
                left_measurement_id=None if lm is None else lm.id,
                right_measurement_id=None if rm is None else rm.id,
                relative=crit,
                relative_note=note,
            )
        )
        if lres is not None or rres is not None:
            verdicts.append(axle_verdict(name, lres, rres, crit, language))
    return axles, verdicts, vehicle_verdict(verdicts)


def session_view(
    session: Session,
    workshop_id: int,
    test_session_id: int,
    language: Language = DEFAULT_LANGUAGE,
) -> SessionView:
    """A test session with its vehicle, every measurement, the axle criteria and verdicts
    (the words in `language`)."""
    ts = TestSessionRepository(session, workshop_id).get(test_session_id)
    vehicle = VehicleRepository(session, workshop_id).get(ts.vehicle_id)
    ms = MeasurementRepository(session, workshop_id).for_sessions([ts.id])
    items = _judged_views(session, workshop_id, ms, language)
    axles, verdicts, overall = axles_of(items, language)
    technician = session.get(User, ts.technician_id) if ts.technician_id else None
    stand = session.get(Stand, ts.stand_id) if ts.stand_id else None
    return SessionView(
        id=ts.id,
        vehicle_id=vehicle.id,
        vehicle=VehicleSummary(
            id=vehicle.id,
            vin=vehicle.vin,
            registration=vehicle.registration,
            make=vehicle.make,
            model=vehicle.model,
            year=vehicle.year,
            vehicle_model_name=vehicle.vehicle_model_name,
        ),
        started_at=ts.started_at.isoformat(),
        odometer_km=ts.odometer_km,
        technician=None if technician is None else technician.email,
        stand=None if stand is None else stand.name,
        tyre_pressures_bar={k: float(p) for k, p in (ts.tyre_pressures or {}).items()},
        simulated=any(i.simulated for i in items if i.status != "void"),
        measurements=items,
        axles=axles,
        axle_verdicts=verdicts,
        vehicle_verdict=overall,
        latest_per_wheel={m.wheel: m.id for m in items if m.status == "current"},
    )


def _visits(
    session: Session,
    workshop_id: int,
    vehicle_ids: Sequence[int],
    language: Language = DEFAULT_LANGUAGE,
) -> tuple[dict[int, TestSession], list[MeasurementView]]:
    """The vehicles' visits and their measurements, in three queries for all of them."""
    sessions = TestSessionRepository(session, workshop_id).for_vehicles(vehicle_ids)
    by_id: dict[int, TestSession] = {s.id: s for s in sessions}
    ms = MeasurementRepository(session, workshop_id).for_sessions(list(by_id))
    return by_id, _judged_views(session, workshop_id, ms, language)


def vehicle_history(
    session: Session, workshop_id: int, vehicle_id: int, language: Language = DEFAULT_LANGUAGE
) -> list[HistoryPoint]:
    """Phi_min per wheel over time: one point per current measurement, oldest first."""
    by_id, items = _visits(session, workshop_id, [vehicle_id], language)
    return _history(by_id, items)[vehicle_id] if by_id else []


def _history(
    by_id: dict[int, TestSession], items: Sequence[MeasurementView]
) -> dict[int, list[HistoryPoint]]:
    histories: dict[int, list[HistoryPoint]] = {s.vehicle_id: [] for s in by_id.values()}
    for m in items:
        r = m.result
        if r is None or m.status != "current":
            continue
        assert r.verdict is not None  # judged on read
        # A joint-play test (lateral mode) has no Phi_min: its point carries the condition.
        lat = r.lateral if r.test_kind == "joint_play" else None
        ts = by_id[m.test_session_id]
        histories[ts.vehicle_id].append(
            HistoryPoint(
                measurement_id=m.id,
                test_session_id=m.test_session_id,
                tested_at=ts.started_at.isoformat(),
                wheel=m.wheel,
                test_kind=r.test_kind,
                phi_min_deg=r.phi_min_deg,
                grade=r.grade,
                egea_pass=r.egea_pass,
                data_quality=r.data_quality.status,
                simulated=m.simulated,
                friction_warning=None if r.friction is None else r.friction.warning,
                joint_play_condition=None if lat is None else lat.condition,
                joint_play_warning=None if lat is None else lat.warning,
                verdict_code=r.verdict.code,
                verdict_severity=r.verdict.severity,
                verdict_headline=r.verdict.headline,
            )
        )
    for points in histories.values():
        points.sort(key=lambda p: (p.tested_at, p.measurement_id))
    return histories


def last_visits(
    session: Session,
    workshop_id: int,
    vehicle_ids: Sequence[int],
    language: Language = DEFAULT_LANGUAGE,
) -> dict[int, LastVisit | None]:
    """Each vehicle's last visit with a result, with its axle and vehicle verdicts."""
    by_id, items = _visits(session, workshop_id, vehicle_ids, language)
    out: dict[int, LastVisit | None] = dict.fromkeys(vehicle_ids)
    per_visit: dict[int, list[MeasurementView]] = {}
    for m in items:
        per_visit.setdefault(m.test_session_id, []).append(m)
    for ts in sorted(by_id.values(), key=lambda s: (s.started_at, s.id)):
        of_visit = per_visit.get(ts.id, [])
        _, verdicts, overall = axles_of(of_visit, language)
        if overall is None:
            continue  # nothing judged in this visit (all void or not analysed)
        out[ts.vehicle_id] = LastVisit(
            test_session_id=ts.id,
            tested_at=ts.started_at.isoformat(),
            axle_verdicts=verdicts,
            vehicle_verdict=overall,
            simulated=any(m.simulated for m in of_visit if m.status == "current"),
        )
    return out


def measurement_detail(
    session: Session, workshop_id: int, m: Measurement, language: Language = DEFAULT_LANGUAGE
) -> MeasurementDetail:
    """One measurement as its page shows it: status among its visit's, result, analyses."""
    history = AnalysisRepository(session, workshop_id).for_measurements([m.id])
    siblings = MeasurementRepository(session, workshop_id).for_sessions([m.test_session_id])
    current = {a.measurement_id: a for a in history if a.is_current}
    failed = failed_friction_jobs(session, workshop_id, current.values())
    view = next(v for v in measurement_views(siblings, current, failed, language) if v.id == m.id)
    return MeasurementDetail(
        **dict(view),
        analyses=[
            AnalysisInfo(
                id=a.id,
                code_version=a.code_version,
                created_at=a.created_at.isoformat(),
                is_current=a.is_current,
            )
            for a in history
        ],
    )


def grading_scheme(language: Language = DEFAULT_LANGUAGE) -> GradingScheme:
    """The grading rules of diagnostics/grading.py as the dashboard draws and words them
    (the words in `language`)."""
    bounds = sorted(PHASE_GRADES)  # ascending: the band of each grade ends at the next bound
    lows: list[tuple[float | None, Grade]] = [(None, "fail"), *bounds]
    grades = [
        GradeBand(
            grade=grade,
            words=grade_words(grade, language),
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
