"""Measurements: upload by a stand or a technician, read, the raw recording, re-analysis."""

from __future__ import annotations

from datetime import timedelta
from typing import Annotated

from fastapi import APIRouter, Depends, File, Form, Header, Request, Response, UploadFile
from fastapi.responses import JSONResponse

from backend.api.deps import CurrentPrincipal, SessionDep, repository, require_user
from backend.api.errors import ApiError
from backend.api.schemas import ERROR_RESPONSES, JobOut, ReplayLink, job_out
from backend.api.tokens import issue_replay_token
from backend.jobs import enqueue
from backend.services.analysis_jobs import REANALYSIS
from backend.services.uploads import Caller, Upload, UploadError, ingest
from backend.services.view_models import MeasurementDetail, UploadAnswer
from backend.services.views import measurement_detail
from backend.storage.models import Wheel
from backend.storage.repositories import AnalysisRepository, MeasurementRepository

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
    file: Annotated[UploadFile, File(description="stand-recording/1, CSV or JSON, maybe gzip")],
    vin: Annotated[
        str, Form(min_length=17, max_length=17, pattern=r"^[A-HJ-NPR-Za-hj-npr-z0-9]+$")
    ],
    wheel: Annotated[Wheel | None, Form()] = None,
    odometer_km: Annotated[int | None, Form(ge=0, le=5_000_000)] = None,
    test_session_id: Annotated[int | None, Form(ge=1)] = None,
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
    )
    caller = Caller(principal.workshop_id, principal.user_id, principal.stand_id)
    try:
        outcome = ingest(session, caller, up)
    except UploadError as exc:
        raise ApiError(exc.status, exc.code, exc.message, **exc.extra) from None
    return JSONResponse(
        outcome.body.model_dump(mode="json"), status_code=201 if outcome.created else 200
    )


@router.get("/{measurement_id}")
def get_measurement(
    measurement_id: int, measurements: Measurements, principal: CurrentPrincipal
) -> MeasurementDetail:
    """A measurement with its current result and curves, and its earlier analyses."""
    m = measurements.get(measurement_id)
    # Visible to the caller (a stand sees its own uploads), so its analyses are too.
    analyses = AnalysisRepository(measurements.session, principal.workshop_id)
    return measurement_detail(m, analyses.for_measurements([m.id]))


@router.get(
    "/{measurement_id}/recording",
    response_class=Response,
    responses={200: {"description": "The raw file exactly as uploaded"}},
)
def get_recording(measurement_id: int, measurements: Measurements) -> Response:
    """The recording as uploaded (byte for byte)."""
    m = measurements.get(measurement_id)
    name = m.filename.replace('"', "")
    return Response(
        measurements.recording(m),
        media_type=m.content_type,
        headers={
            "Content-Disposition": f'attachment; filename="{name}"',
            "X-Content-SHA256": m.sha256,
        },
    )


@router.post("/{measurement_id}/replay-token")
def replay_token(
    measurement_id: int, principal: CurrentPrincipal, measurements: Measurements, request: Request
) -> ReplayLink:
    """A short-lived signed URL of the measurement's 3D replay, for an iframe."""
    m = measurements.get(measurement_id)
    token = issue_replay_token(
        request.app.state.signing_key, principal.workshop_id, m.id, REPLAY_TOKEN_TTL
    )
    return ReplayLink(url=f"/replay/{token}", expires_in=int(REPLAY_TOKEN_TTL.total_seconds()))


@router.post("/{measurement_id}/reanalyze", status_code=202, dependencies=[Depends(require_user)])
def reanalyze_measurement(
    measurement_id: int,
    principal: CurrentPrincipal,
    measurements: Measurements,
    session: SessionDep,
) -> JobOut:
    """Analyse the stored recording again with this code; the old result is kept."""
    m = measurements.get(measurement_id)
    job = enqueue(session, principal.workshop_id, REANALYSIS, {"measurement_id": m.id})
    session.commit()
    return job_out(job)
