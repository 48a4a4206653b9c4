"""What people add to a stored test: a technician's note, an admin's void."""

from __future__ import annotations

from sqlalchemy.orm import Session

from backend.i18n import DEFAULT_LANGUAGE, Language, Msg
from backend.services.views import MeasurementDetail, measurement_detail
from backend.storage.errors import ConflictError
from backend.storage.repositories import MeasurementRepository
from backend.storage.types import utcnow


def set_note(
    session: Session,
    workshop_id: int,
    measurement_id: int,
    note: str | None,
    language: Language = DEFAULT_LANGUAGE,
) -> MeasurementDetail:
    """Replace a test's note (None or blank clears it)."""
    m = MeasurementRepository(session, workshop_id).get(measurement_id)
    m.note = (note or "").strip() or None
    session.commit()
    return measurement_detail(session, workshop_id, m, language)


def void_measurement(
    session: Session,
    workshop_id: int,
    measurement_id: int,
    reason: str,
    user_id: int | None,
    language: Language = DEFAULT_LANGUAGE,
) -> MeasurementDetail:
    """Declare a test wrong: it is kept and shown as void, and judged in no verdict."""
    m = MeasurementRepository(session, workshop_id).get(measurement_id)
    if m.voided_at is not None:
        raise ConflictError("already_void", Msg("measurement {id} is void already", id=m.id))
    m.voided_at = utcnow()
    m.void_reason = reason.strip()
    m.voided_by_user_id = user_id
    session.commit()
    return measurement_detail(session, workshop_id, m, language)
