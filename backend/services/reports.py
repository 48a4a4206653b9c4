"""The inspection report of a test session, from what storage holds."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

from sqlalchemy.orm import Session

from backend import __version__
from backend.i18n import DEFAULT_LANGUAGE, Language
from backend.reports.inspection import (
    PreviousVisit,
    ReportData,
    WheelEntry,
    WorkshopInfo,
    render_inspection_report,
    report_filename,
)
from backend.services.views import SessionView, session_view, vehicle_history
from backend.storage.models import Workshop


@dataclass(frozen=True)
class Report:
    """A rendered report and the name it is saved under."""

    pdf: bytes
    filename: str


def workshop_info(workshop: Workshop) -> WorkshopInfo:
    """The letterhead of a workshop's reports, from its settings."""
    return WorkshopInfo(
        name=workshop.display_name or workshop.name,
        address=workshop.address,
        logo_png=workshop.logo_png,
        time_zone=workshop.time_zone,
    )


def _previous(
    session: Session, workshop_id: int, view: SessionView, language: Language
) -> PreviousVisit | None:
    """The vehicle's last visit before this one that has a result, for comparison."""
    earlier = [
        p
        for p in vehicle_history(session, workshop_id, view.vehicle_id)
        if p.test_session_id != view.id and p.tested_at < view.started_at
    ]
    if not earlier:
        return None
    last = earlier[-1].test_session_id
    points = [p for p in earlier if p.test_session_id == last]
    verdict = session_view(session, workshop_id, last, language).vehicle_verdict
    return PreviousVisit(
        tested_at=datetime.fromisoformat(points[0].tested_at),
        phi_min_deg={p.wheel: p.phi_min_deg for p in points},
        headline=None if verdict is None else verdict.headline,
    )


def session_report(
    session: Session,
    workshop_id: int,
    test_session_id: int,
    language: Language = DEFAULT_LANGUAGE,
) -> Report:
    """The PDF inspection report of one visit (each wheel's current measurement), in
    `language` (the API passes the request's, the CLI its --lang)."""
    view = session_view(session, workshop_id, test_session_id, language)
    workshop = session.get(Workshop, workshop_id)
    assert workshop is not None  # the caller's own workshop
    v = view.vehicle
    current = view.current()
    wheels = [
        WheelEntry(wheel, item.result) for wheel, item in sorted(current.items()) if item.result
    ]
    versions = sorted({i.code_version for i in current.values() if i.code_version})
    tested_at = datetime.fromisoformat(view.started_at)
    info = workshop_info(workshop)
    data = ReportData(
        workshop=info,
        vin=v.vin,
        registration=v.registration,
        make=v.make,
        model=v.model,
        odometer_km=view.odometer_km,
        tested_at=tested_at,
        stand_id=view.stand,
        technician=view.technician,
        code_version=", ".join(versions) or __version__,
        tyre_pressures_bar=view.tyre_pressures_bar,
        wheels=wheels,
        axle_verdicts=view.axle_verdicts,
        vehicle_verdict=view.vehicle_verdict,
        previous=_previous(session, workshop_id, view, language),
    )
    return Report(
        render_inspection_report(data, language),
        report_filename(v.registration, v.vin, tested_at, info.time_zone),
    )
