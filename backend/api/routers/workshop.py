"""The caller's workshop: its report settings (name, address, logo, time zone)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, File, Response, UploadFile

from backend.api.deps import (
    AdminPrincipal,
    SessionDep,
    SettingsDep,
    UserPrincipal,
    require_user,
)
from backend.api.errors import ApiError
from backend.api.principal import Principal
from backend.api.schemas import ERROR_RESPONSES, LiveRigOut, WorkshopOut, WorkshopUpdate
from backend.i18n import DEFAULT_LANGUAGE, parse_language
from backend.services import workshop_settings
from backend.services.workshop_settings import SettingsError
from backend.settings import Settings
from backend.storage.models import Workshop

router = APIRouter(
    prefix="/api/v1/workshop",
    tags=["workshop"],
    dependencies=[Depends(require_user)],
    responses=ERROR_RESPONSES,
)


def _out(w: Workshop, principal: Principal, settings: Settings) -> WorkshopOut:
    rig = LiveRigOut(host=settings.rig_host, port=settings.rig_port) if settings.rig_port else None
    return WorkshopOut(
        id=w.id,
        name=w.name,
        display_name=w.display_name,
        address=w.address,
        time_zone=w.time_zone,
        language=parse_language(w.language) or DEFAULT_LANGUAGE,
        has_logo=w.has_logo,
        editable=principal.is_admin,
        live_rig=rig,
    )


@router.get("")
def get_workshop(
    principal: UserPrincipal, session: SessionDep, settings: SettingsDep
) -> WorkshopOut:
    """The workshop's report settings, and where the live rig is."""
    return _out(workshop_settings.workshop(session, principal.workshop_id), principal, settings)


@router.patch("")
def update_workshop(
    body: WorkshopUpdate, principal: AdminPrincipal, session: SessionDep, settings: SettingsDep
) -> WorkshopOut:
    """Change what the reports print (admin)."""
    try:
        w = workshop_settings.update(
            session, principal.workshop_id, **body.model_dump(exclude_unset=True)
        )
    except SettingsError as exc:
        raise ApiError(422, exc.code, str(exc)) from None
    return _out(w, principal, settings)


@router.get(
    "/logo",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}, "description": "the logo (PNG)"}},
)
def get_logo(principal: UserPrincipal, session: SessionDep) -> Response:
    """The logo the reports print (404 logo_not_set when there is none)."""
    logo = workshop_settings.workshop(session, principal.workshop_id).logo_png
    if logo is None:
        raise ApiError(404, "logo_not_set", "the workshop has no logo")
    return Response(logo, media_type="image/png", headers={"Cache-Control": "no-store"})


@router.put("/logo")
def put_logo(
    file: Annotated[UploadFile, File(description="the logo, PNG, at most 512 KB")],
    principal: AdminPrincipal,
    session: SessionDep,
    settings: SettingsDep,
) -> WorkshopOut:
    """Replace the logo the reports print (admin)."""
    try:
        w = workshop_settings.set_logo(session, principal.workshop_id, file.file.read())
    except SettingsError as exc:
        raise ApiError(422, exc.code, str(exc)) from None
    return _out(w, principal, settings)


@router.delete("/logo", status_code=204, response_class=Response)
def delete_logo(principal: AdminPrincipal, session: SessionDep) -> Response:
    """Print no logo (admin)."""
    workshop_settings.set_logo(session, principal.workshop_id, None)
    return Response(status_code=204)
