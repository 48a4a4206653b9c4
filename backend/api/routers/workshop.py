"""The caller's workshop: its report settings (name, address, logo, time zone)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, File, Response, UploadFile

from backend.api.deps import AdminPrincipal, SessionDep, UserPrincipal, require_user
from backend.api.errors import ApiError
from backend.api.schemas import ERROR_RESPONSES, WorkshopOut, WorkshopUpdate
from backend.services import workshop_settings
from backend.services.workshop_settings import SettingsError
from backend.storage.models import Workshop

router = APIRouter(
    prefix="/api/v1/workshop",
    tags=["workshop"],
    dependencies=[Depends(require_user)],
    responses=ERROR_RESPONSES,
)


def _out(w: Workshop) -> WorkshopOut:
    return WorkshopOut.model_validate(w)


@router.get("")
def get_workshop(principal: UserPrincipal, session: SessionDep) -> WorkshopOut:
    """The workshop's report settings."""
    return _out(workshop_settings.workshop(session, principal.workshop_id))


@router.patch("")
def update_workshop(
    body: WorkshopUpdate, principal: AdminPrincipal, session: SessionDep
) -> WorkshopOut:
    """Change what the reports print (admin)."""
    try:
        w = workshop_settings.update(
            session, principal.workshop_id, **body.model_dump(exclude_unset=True)
        )
    except SettingsError as exc:
        raise ApiError(422, exc.code, str(exc)) from None
    return _out(w)


@router.put("/logo")
def put_logo(
    file: Annotated[UploadFile, File(description="the logo, PNG, at most 512 KB")],
    principal: AdminPrincipal,
    session: SessionDep,
) -> WorkshopOut:
    """Replace the logo the reports print (admin)."""
    try:
        w = workshop_settings.set_logo(session, principal.workshop_id, file.file.read())
    except SettingsError as exc:
        raise ApiError(422, exc.code, str(exc)) from None
    return _out(w)


@router.delete("/logo", status_code=204, response_class=Response)
def delete_logo(principal: AdminPrincipal, session: SessionDep) -> Response:
    """Print no logo (admin)."""
    workshop_settings.set_logo(session, principal.workshop_id, None)
    return Response(status_code=204)
