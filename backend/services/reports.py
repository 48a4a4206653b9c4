"""The inspection report of a test session, from what storage holds."""

from __future__ import annotations

from sqlalchemy.orm import Session

from backend import __version__
from backend.reports.inspection import ReportData, WheelEntry, render_inspection_report
from backend.services.views import latest_per_wheel, session_view
from backend.storage.models import Workshop


def session_report_pdf(session: Session, workshop_id: int, test_session_id: int) -> bytes:
    """The PDF inspection report of one visit (each wheel's newest measurement)."""
    view = session_view(session, workshop_id, test_session_id)
    workshop = session.get(Workshop, workshop_id)
    v = view.vehicle
    wheels = [
        WheelEntry(wheel.value, item.result)
        for wheel, item in sorted(latest_per_wheel(view.measurements).items())
        if item.result is not None
    ]
    versions = sorted({i.code_version for i in view.measurements if i.code_version})
    data = ReportData(
        workshop=workshop.name if workshop else "",
        vin=v.vin,
        registration=v.registration,
        make=v.make,
        model=v.model,
        odometer_km=view.odometer_km,
        tested_at=view.started_at,
        stand_id=view.stand,
        technician=view.technician,
        code_version=", ".join(versions) or __version__,
        tyre_pressures_bar=view.tyre_pressures_bar,
        wheels=wheels,
    )
    return render_inspection_report(data)
