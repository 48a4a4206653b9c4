"""Model-discrepancy runs: which physical effect a vehicle's model misses, as a job."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query
from pydantic import BaseModel, ConfigDict, Field

from backend.api.deps import Models, SessionDep, UserPrincipal, repository
from backend.api.errors import ApiError
from backend.api.language import LanguageDep
from backend.api.schemas import ERROR_RESPONSES, MAX_DB_INT, DbId
from backend.diagnostics.discrepancy.result import DiscrepancyResult
from backend.i18n import DEFAULT_LANGUAGE, Language, Msg, gettext
from backend.jobs import enqueue
from backend.services.discrepancy_jobs import DISCREPANCY_RUN, request_problem
from backend.storage.models import DiscrepancyRun, JobStatus
from backend.storage.repositories import (
    AnalysisRepository,
    DiscrepancyRunRepository,
    JobRepository,
    MeasurementRepository,
    TestSessionRepository,
    VehicleRepository,
)
from models.vehicle import VehicleModelError
from models.vehicle_kind import kind_of

router = APIRouter(
    prefix="/api/v1/discrepancy-runs", tags=["discrepancy runs"], responses=ERROR_RESPONSES
)

Runs = Annotated[DiscrepancyRunRepository, Depends(repository(DiscrepancyRunRepository))]
MAX_MEASUREMENTS = 12


class BaseIn(BaseModel):
    """The base model: its kind and the structural effects switched off."""

    model_config = ConfigDict(extra="forbid")

    model: Literal["linear", "nonlinear"] = "nonlinear"
    without: list[str] = Field(default_factory=list, max_length=5)


class DiscrepancyRunCreate(BaseModel):
    """Which recordings to compare with which base model."""

    model_config = ConfigDict(extra="forbid")

    measurement_ids: list[Annotated[int, Field(ge=1, le=MAX_DB_INT)]] = Field(
        min_length=1, max_length=MAX_MEASUREMENTS
    )
    base: BaseIn = Field(default_factory=BaseIn)


class DiscrepancyRunOut(BaseModel):
    """A run: what was asked, how far its job is, and the result once done."""

    id: int
    vehicle_id: int
    job_id: int | None
    request: DiscrepancyRunCreate = Field(description="as asked, duplicate ids dropped")
    status: JobStatus | Literal["unknown"] = Field(description="its job's; unknown without one")
    progress: float
    message: str | None
    error: str | None
    result: DiscrepancyResult | None = Field(description="null until the job is done")
    created_at: datetime


def _out(
    run: DiscrepancyRun, jobs: JobRepository, language: Language = DEFAULT_LANGUAGE
) -> DiscrepancyRunOut:
    """A stored run as the API shows it: its result's sentences and a progress stage the
    catalogue knows in `language`, its codes and numbers as stored."""
    job = jobs.get(run.job_id) if run.job_id is not None else None
    message = None if job is None else job.message
    result = None if run.result is None else DiscrepancyResult.model_validate(run.result)
    return DiscrepancyRunOut(
        id=run.id,
        vehicle_id=run.vehicle_id,
        job_id=run.job_id,
        request=DiscrepancyRunCreate.model_validate(run.request),
        status="unknown" if job is None else job.status,
        progress=1.0 if job is None else job.progress,
        message=gettext(language, message) if message else message,
        error=None if job is None else job.error,
        result=None if result is None else result.in_language(language),
        created_at=run.created_at,
    )


def _vehicle_of(session: SessionDep, workshop_id: int, ids: list[int]) -> int:
    """The one vehicle all measurements belong to (404 for ids not visible, else 422)."""
    measurements = MeasurementRepository(session, workshop_id)
    sessions = TestSessionRepository(session, workshop_id)
    vehicles = {sessions.get(measurements.get(i).test_session_id).vehicle_id for i in ids}
    if len(vehicles) > 1:
        raise ApiError(
            422,
            "several_vehicles",
            Msg(
                "the measurements belong to {count} vehicles; a run compares one vehicle's",
                count=len(vehicles),
            ),
        )
    return vehicles.pop()


def _require_lateral(session: SessionDep, workshop_id: int, ids: list[int], model: str) -> None:
    """A MacPherson model's workflow compares W_y: every measurement needs a lateral channel."""
    analyses = AnalysisRepository(session, workshop_id)
    without = [i for i in ids if analyses.current(i).result.get("lateral") is None]
    if without:
        raise ApiError(
            422,
            "no_lateral_channel",
            Msg(
                "measurement(s) {ids} have no lateral_force_N channel: the "
                "joint-play model {model!r} is compared with the lateral index W_y",
                ids=", ".join(map(str, without)),
                model=model,
            ),
        )


@router.post("", status_code=202)
def create_discrepancy_run(
    body: DiscrepancyRunCreate,
    principal: UserPrincipal,
    session: SessionDep,
    models: Models,
    language: LanguageDep,
) -> DiscrepancyRunOut:
    """Queue a comparison of one vehicle's recordings with its vehicle model."""
    ids = list(dict.fromkeys(body.measurement_ids))
    vehicle_id = _vehicle_of(session, principal.workshop_id, ids)
    vehicle = VehicleRepository(session, principal.workshop_id).get(vehicle_id)
    if not vehicle.vehicle_model_name:
        raise ApiError(
            422,
            "no_vehicle_model",
            Msg("vehicle {vin} has no vehicle model to compare with", vin=vehicle.vin),
        )
    try:
        model = models.load(vehicle.vehicle_model_name)
    except VehicleModelError as exc:
        raise ApiError(422, "unknown_vehicle_model", exc.reason) from None
    problem = request_problem(model, body.base.model, body.base.without)
    if problem is not None:
        raise ApiError(422, *problem)
    if kind_of(model).discrepancy_workflow == "lateral":
        _require_lateral(session, principal.workshop_id, ids, model.name)
    request = {"measurement_ids": ids, "base": body.base.model_dump()}
    run = DiscrepancyRunRepository(session, principal.workshop_id).add(vehicle_id, request)
    job = enqueue(session, principal.workshop_id, DISCREPANCY_RUN, {"run_id": run.id})
    run.job_id = job.id
    session.commit()
    return _out(run, JobRepository(session, principal.workshop_id), language)


@router.get("")
def list_discrepancy_runs(
    runs: Runs,
    principal: UserPrincipal,
    vehicle_id: Annotated[int, Query(ge=1, description="the vehicle whose runs to list")],
    language: LanguageDep,
) -> list[DiscrepancyRunOut]:
    """A vehicle's runs, oldest first, their words in the request's language."""
    jobs = JobRepository(runs.session, principal.workshop_id)
    return [_out(r, jobs, language) for r in runs.for_vehicle(vehicle_id)]


@router.get("/{run_id}")
def get_discrepancy_run(
    run_id: DbId, runs: Runs, principal: UserPrincipal, language: LanguageDep
) -> DiscrepancyRunOut:
    """A run with its job's progress and, once done, the same result as the CLI prints
    (its sentences in the request's language, its codes and effects the same)."""
    return _out(runs.get(run_id), JobRepository(runs.session, principal.workshop_id), language)
