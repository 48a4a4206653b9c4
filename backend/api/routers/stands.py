"""Stands: their self-test (plate moving mass and force delay), used for their uploads."""

from __future__ import annotations

import logging
from typing import Annotated

from fastapi import APIRouter, Depends, File, UploadFile

from backend.api.deps import AdminPrincipal, SessionDep, SettingsDep, UserPrincipal, require_user
from backend.api.errors import ApiError, words
from backend.api.language import LanguageDep
from backend.api.schemas import ERROR_RESPONSES, StandCalibrationOut, StandOut, StandSelfTest
from backend.diagnostics.recording import RecordingError
from backend.diagnostics.signals import AnalysisError
from backend.diagnostics.stand_selftest import calibrate_stand
from backend.services.recordings import read_upload
from backend.storage.repositories import StandRepository
from backend.storage.types import utcnow

# The trail of changes that alter later results (who changed a stand's calibration).
audit = logging.getLogger("shocklab.audit")

router = APIRouter(
    prefix="/api/v1/stands",
    tags=["stands"],
    dependencies=[Depends(require_user)],
    responses=ERROR_RESPONSES,
)


@router.get("")
def list_stands(principal: UserPrincipal, session: SessionDep) -> list[StandOut]:
    """The workshop's stands with their last self-test."""
    return [
        StandOut.model_validate(s) for s in StandRepository(session, principal.workshop_id).list()
    ]


@router.post("/{name}/self-test")
def stand_self_test(
    name: str,
    principal: AdminPrincipal,
    session: SessionDep,
    settings: SettingsDep,
    file: Annotated[UploadFile, File(description="an empty-plate run of the stand")],
    language: LanguageDep,
) -> StandSelfTest:
    """Measure a stand's plate mass and force delay from an empty-plate run, and keep them
    (admin only: every later upload of the stand is analysed with them)."""
    try:
        rec, issues = read_upload(
            file.file.read(), file.filename, settings.max_upload_bytes, self_test=True
        )
        cal = calibrate_stand(rec)
    except (RecordingError, AnalysisError) as exc:
        raise ApiError(422, "invalid_recording", exc.words, detail=exc.as_detail()) from None
    try:
        stand = StandRepository(session, principal.workshop_id).get_or_create(name)
    except ValueError as exc:
        raise ApiError(422, "bad_stand_id", words(exc)) from None
    before = (stand.plate_mass_kg, stand.force_delay_s)
    stand.plate_mass_kg = cal.plate_mass_kg
    stand.force_delay_s = cal.force_delay_s
    stand.calibrated_at = utcnow()
    session.commit()
    audit.info(
        "workshop %d: stand %r calibrated by user %d: plate mass %s -> %.3f kg, "
        "force delay %s -> %.6f s",
        principal.workshop_id,
        stand.name,
        principal.user_id,
        before[0],
        cal.plate_mass_kg,
        before[1],
        cal.force_delay_s,
    )
    cal = cal.with_warnings_first([i.message for i in issues])
    calibration = StandCalibrationOut.model_validate(cal.to_dict(language))
    return StandSelfTest(stand=StandOut.model_validate(stand), calibration=calibration)
