"""Vehicles: search, read, create, edit, delete (admin) and export."""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from typing import IO, Annotated

from fastapi import APIRouter, Depends, Query, Response
from fastapi.responses import StreamingResponse

from backend.api.deps import (
    Models,
    SessionDep,
    UserPrincipal,
    Vehicles,
    require_admin,
    require_user,
)
from backend.api.errors import ApiError
from backend.api.headers import content_disposition
from backend.api.language import LanguageDep
from backend.api.schemas import (
    ERROR_RESPONSES,
    MAX_DB_INT,
    DbId,
    Page,
    VehicleCreate,
    VehicleDetail,
    VehicleListItem,
    VehicleOut,
    VehicleUpdate,
)
from backend.services.view_models import SessionRef
from backend.services.views import last_visits, vehicle_history
from backend.storage.export import write_vehicle_archive
from backend.storage.repositories import TestSessionRepository
from models.vehicle import ModelLibrary, VehicleModelError

router = APIRouter(
    prefix="/api/v1/vehicles",
    tags=["vehicles"],
    dependencies=[Depends(require_user)],
    responses=ERROR_RESPONSES,
)

# Archives up to this size are built in memory, larger ones spill to a temporary file.
_SPOOL_BYTES = 16 * 1024 * 1024
_CHUNK_BYTES = 256 * 1024


def _check_vehicle_model(models: ModelLibrary, name: str | None) -> None:
    """A model to assign must be one the workshop's library holds and that loads."""
    if name is None:
        return
    try:
        models.load(name)
    except VehicleModelError as exc:
        raise ApiError(422, "unknown_vehicle_model", exc.reason) from None


@router.get("")
def list_vehicles(
    vehicles: Vehicles,
    language: LanguageDep,
    q: Annotated[
        str | None,
        Query(
            max_length=64,
            pattern=r"^[^\x00]*$",  # PostgreSQL text cannot hold NUL
            description="part of the VIN or registration",
        ),
    ] = None,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    offset: Annotated[int, Query(ge=0, le=MAX_DB_INT)] = 0,
) -> Page[VehicleListItem]:
    """Vehicles whose VIN or registration contains q, a page at a time."""
    items, total = vehicles.search(q.strip() if q else None, limit, offset)
    last = last_visits(vehicles.session, vehicles.workshop_id, [v.id for v in items], language)
    return Page(
        items=[
            VehicleListItem(**VehicleOut.model_validate(v).model_dump(), last_test=last[v.id])
            for v in items
        ],
        total=total,
        limit=limit,
        offset=offset,
    )


@router.post("", status_code=201)
def create_vehicle(
    body: VehicleCreate, vehicles: Vehicles, session: SessionDep, models: Models
) -> VehicleOut:
    """Register a vehicle; its VIN must be new in the workshop."""
    _check_vehicle_model(models, body.vehicle_model_name)
    vehicle = vehicles.add(**body.model_dump())
    session.commit()
    return VehicleOut.model_validate(vehicle)


@router.get("/{vehicle_id}")
def get_vehicle(
    vehicle_id: DbId,
    vehicles: Vehicles,
    principal: UserPrincipal,
    session: SessionDep,
    language: LanguageDep,
) -> VehicleDetail:
    """One vehicle with its test sessions and the history of Phi_min per wheel."""
    vehicle = vehicles.get(vehicle_id)
    sessions = TestSessionRepository(session, principal.workshop_id).for_vehicle(vehicle_id)
    return VehicleDetail(
        **VehicleOut.model_validate(vehicle).model_dump(),
        test_sessions=[
            SessionRef(id=s.id, started_at=s.started_at, odometer_km=s.odometer_km)
            for s in sessions
        ],
        history=vehicle_history(session, principal.workshop_id, vehicle_id, language),
    )


@router.patch("/{vehicle_id}")
def update_vehicle(
    vehicle_id: DbId, body: VehicleUpdate, vehicles: Vehicles, session: SessionDep, models: Models
) -> VehicleOut:
    """Edit a vehicle's details or assign its vehicle model."""
    changes = body.model_dump(exclude_unset=True)
    _check_vehicle_model(models, changes.get("vehicle_model_name"))
    vehicle = vehicles.update(vehicle_id, **changes)
    session.commit()
    return VehicleOut.model_validate(vehicle)


@router.delete(
    "/{vehicle_id}",
    status_code=204,
    response_class=Response,
    dependencies=[Depends(require_admin)],
)
def delete_vehicle(vehicle_id: DbId, vehicles: Vehicles, session: SessionDep) -> None:
    """Delete a vehicle with all its sessions, measurements and analyses (admin only)."""
    vehicles.delete(vehicle_id)
    session.commit()


def _chunks(archive: IO[bytes]) -> Iterator[bytes]:
    try:
        while chunk := archive.read(_CHUNK_BYTES):
            yield chunk
    finally:
        archive.close()


@router.get(
    "/{vehicle_id}/export",
    response_class=StreamingResponse,
    responses={200: {"content": {"application/zip": {}}, "description": "A zip archive"}},
)
def export_vehicle(
    vehicle_id: DbId, principal: UserPrincipal, session: SessionDep
) -> StreamingResponse:
    """Everything about a vehicle as a zip: vehicle.json and the raw recordings."""
    # Built before the response starts, so that an unknown vehicle is still a 404; the
    # file outlives this function and is closed by _chunks once streamed.
    archive = tempfile.SpooledTemporaryFile(max_size=_SPOOL_BYTES)  # noqa: SIM115
    try:
        write_vehicle_archive(session, principal.workshop_id, vehicle_id, archive)
    except BaseException:
        archive.close()
        raise
    archive.seek(0)
    return StreamingResponse(
        _chunks(archive),
        media_type="application/zip",
        headers={
            "Content-Disposition": content_disposition("attachment", f"vehicle-{vehicle_id}.zip")
        },
    )
