"""Stands: their self-test (plate moving mass and force delay), used for their uploads."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, File, UploadFile

from backend.api.deps import SessionDep, UserPrincipal, require_user
from backend.api.errors import ApiError
from backend.api.schemas import ERROR_RESPONSES, StandCalibrationOut, StandOut, StandSelfTest
from backend.diagnostics.recording_io import RecordingError, read_recording
from backend.diagnostics.signals import AnalysisError
from backend.diagnostics.stand_selftest import calibrate_stand
from backend.storage.repositories import StandRepository
from backend.storage.types import utcnow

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
    principal: UserPrincipal,
    session: SessionDep,
    file: Annotated[UploadFile, File(description="an empty-plate run of the stand")],
) -> StandSelfTest:
    """Measure a stand's plate mass and force delay from an empty-plate run, and keep them."""
    try:
        rec, issues = read_recording(file.file.read(), file.filename, self_test=True)
        cal = calibrate_stand(rec)
    except (RecordingError, AnalysisError) as exc:
        raise ApiError(422, "invalid_recording", exc.message, detail=exc.to_dict()) from None
    try:
        stand = StandRepository(session, principal.workshop_id).get_or_create(name)
    except ValueError as exc:
        raise ApiError(422, "bad_stand_id", str(exc)) from None
    stand.plate_mass_kg = cal.plate_mass_kg
    stand.force_delay_s = cal.force_delay_s
    stand.calibrated_at = utcnow()
    session.commit()
    calibration = StandCalibrationOut.model_validate(cal.to_dict())
    calibration.warnings = [i.message for i in issues] + calibration.warnings
    return StandSelfTest(stand=StandOut.model_validate(stand), calibration=calibration)
