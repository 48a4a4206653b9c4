"""Measurements: upload by a stand or a technician, read, the raw recording, re-analysis."""

from __future__ import annotations

from datetime import timedelta
from typing import Annotated

from fastapi import APIRouter, Depends, File, Form, Header, Request, Response, UploadFile
from fastapi.responses import JSONResponse

from backend.api.deps import (
    AdminPrincipal,
    CurrentPrincipal,
    Models,
    SessionDep,
    SettingsDep,
    UserPrincipal,
    repository,
    require_user,
)
from backend.api.errors import ApiError, words
from backend.api.headers import content_disposition
from backend.api.language import LanguageDep
from backend.api.schemas import (
    ERROR_RESPONSES,
    MAX_DB_INT,
    DbId,
    JobOut,
    MeasurementNote,
    MeasurementVoid,
    ReplayLink,
    job_out,
)
from backend.api.tokens import issue_replay_token
from backend.diagnostics.verdict import in_language
from backend.i18n import DEFAULT_LANGUAGE
from backend.services.reanalysis import TooManyReanalysesError, request_reanalysis
from backend.services.test_records import set_note, void_measurement
from backend.services.uploads import Caller, Upload, ingest, stored_content_type
from backend.services.view_models import MeasurementDetail, UploadAnswer
from backend.services.views import measurement_detail
from backend.storage.models import Wheel
from backend.storage.repositories import MeasurementRepository

router = APIRouter(prefix="/api/v1/measurements", tags=["measurements"], responses=ERROR_RESPONSES)

# Long enough to load the page; a leaked link is useless soon after.
REPLAY_TOKEN_TTL = timedelta(minutes=5)

Measurements = Annotated[MeasurementRepository, Depends(repository(MeasurementRepository))]


@router.post(
    "",
    status_code=201,
    response_model=UploadAnswer,
    responses={
        200: {
            "model": UploadAnswer,
            "description": "A repeated upload: the first answer, nothing stored",
        }
    },
)
def upload_measurement(
    principal: CurrentPrincipal,
    session: SessionDep,
    settings: SettingsDep,
    models: Models,
    language: LanguageDep,
    file: Annotated[UploadFile, File(description="stand-recording/1, CSV or JSON, maybe gzip")],
    vin: Annotated[
        str, Form(min_length=17, max_length=17, pattern=r"^[A-HJ-NPR-Za-hj-npr-z0-9]+$")
    ],
    wheel: Annotated[Wheel | None, Form()] = None,
    odometer_km: Annotated[int | None, Form(ge=0, le=5_000_000)] = None,
    test_session_id: Annotated[int | None, Form(ge=1, le=MAX_DB_INT)] = None,
    tyre_pressure_bar: Annotated[float | None, Form(gt=0, le=10)] = None,
    idempotency_key: Annotated[
        str | None, Header(alias="Idempotency-Key", min_length=1, max_length=200)
    ] = None,
) -> JSONResponse:
    """Upload one wheel's recording: the fast diagnosis now, friction separation queued."""
    up = Upload(
        data=file.file.read(),
        filename=file.filename or "recording",
        content_type=file.content_type or "application/octet-stream",
        vin=vin.upper(),
        wheel=None if wheel is None else wheel.value,
        odometer_km=odometer_km,
        test_session_id=test_session_id,
        idempotency_key=idempotency_key,
        tyre_pressure_bar=tyre_pressure_bar,
        max_bytes=settings.max_upload_bytes,
    )
    caller = Caller(principal.workshop_id, principal.user_id, principal.stand_id, models)
    outcome = ingest(session, caller, up)
    update: dict[str, object] = {"already_stored": not outcome.created}
    if language != DEFAULT_LANGUAGE:  # stored and judged in English: worded for the reader
        update["result"] = in_language(outcome.body.result, language)
    body = outcome.body.model_copy(update=update)
    return JSONResponse(body.model_dump(mode="json"), status_code=201 if outcome.created else 200)


@router.get("/{measurement_id}")
def get_measurement(
    measurement_id: DbId,
    measurements: Measurements,
    principal: CurrentPrincipal,
    language: LanguageDep,
) -> MeasurementDetail:
    """A measurement with its current result and curves, its status and its analyses."""
    # Visible to the caller (a stand sees its own uploads), so its analyses are too.
    m = measurements.get(measurement_id)
    return measurement_detail(measurements.session, principal.workshop_id, m, language)


@router.put("/{measurement_id}/note")
def put_note(
    measurement_id: DbId,
    body: MeasurementNote,
    principal: UserPrincipal,
    session: SessionDep,
    language: LanguageDep,
) -> MeasurementDetail:
    """The technician's note on a test (an empty note removes it)."""
    return set_note(session, principal.workshop_id, measurement_id, body.note, language)


@router.post("/{measurement_id}/void")
def post_void(
    measurement_id: DbId,
    body: MeasurementVoid,
    principal: AdminPrincipal,
    session: SessionDep,
    language: LanguageDep,
) -> MeasurementDetail:
    """Declare a wrong test void (admin): kept and shown, excluded from every verdict."""
    return void_measurement(
        session, principal.workshop_id, measurement_id, body.reason, principal.user_id, language
    )


@router.get(
    "/{measurement_id}/recording",
    response_class=Response,
    responses={200: {"description": "The raw file exactly as uploaded"}},
)
def get_recording(measurement_id: DbId, measurements: Measurements) -> Response:
    """The recording as uploaded (byte for byte)."""
    m = measurements.get(measurement_id)
    return Response(
        measurements.recording(m),
        media_type=stored_content_type(m.content_type),
        headers={
            "Content-Disposition": content_disposition("attachment", m.filename),
            "X-Content-SHA256": m.sha256,
        },
    )


@router.post("/{measurement_id}/replay-token")
def replay_token(
    measurement_id: DbId, principal: CurrentPrincipal, measurements: Measurements, request: Request
) -> ReplayLink:
    """A short-lived signed URL of the measurement's 3D replay, for an iframe."""
    m = measurements.get(measurement_id)
    token = issue_replay_token(
        request.app.state.signing_key,
        principal.workshop_id,
        m.id,
        REPLAY_TOKEN_TTL,
        user_id=principal.user_id,
        stand_key_id=principal.stand_key_id,
        generation=principal.token_generation,
    )
    return ReplayLink(url=f"/replay/{token}", expires_in=int(REPLAY_TOKEN_TTL.total_seconds()))


@router.post(
    "/{measurement_id}/reanalyze",
    status_code=202,
    dependencies=[Depends(require_user)],
    responses={429: {"description": "The workshop has too many re-analyses pending"}},
)
def reanalyze_measurement(
    measurement_id: DbId, principal: CurrentPrincipal, session: SessionDep, language: LanguageDep
) -> JobOut:
    """Analyse the stored recording again with this code; the old result is kept. While an
    analysis of the measurement is queued or running, the answer is that job."""
    try:
        job = request_reanalysis(session, principal.workshop_id, measurement_id)
    except TooManyReanalysesError as exc:
        raise ApiError(
            429,
            "too_many_reanalyses",
            words(exc),
            headers={"Retry-After": str(exc.retry_after_s)},
            retry_after_s=exc.retry_after_s,
        ) from None
    return job_out(job, language)
