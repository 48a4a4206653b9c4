"""The 3D replay page, opened by a short-lived signed URL (an iframe cannot send a header)."""

from __future__ import annotations

import jwt
from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse
from sqlalchemy.orm import Session

from backend.api.deps import SessionDep, SettingsDep
from backend.api.errors import ApiError
from backend.api.schemas import JSON_ERROR_RESPONSES
from backend.api.tokens import ReplayClaims, read_replay_token
from backend.i18n import Msg
from backend.services.replays import measurement_replay_html
from backend.storage.errors import NotFoundError
from backend.storage.models import StandKey
from backend.storage.repositories import UserRepository

router = APIRouter(tags=["3D replay"], responses=JSON_ERROR_RESPONSES)

# The viser client is one page with inline scripts and WebAssembly; nothing is fetched
# from elsewhere, and only the dashboard itself may frame it.
_CSP = (
    "default-src 'self'; script-src 'self' 'unsafe-inline' 'wasm-unsafe-eval'; "
    "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
    "connect-src 'self' data: blob:; worker-src 'self' blob:; frame-ancestors 'self'"
)


def _issuer_active(session: Session, claims: ReplayClaims) -> bool:
    """Whether the user (with the tokens of the link's time) or stand key the link was
    issued to still has access."""
    if claims.user_id is not None:
        try:
            user = UserRepository(session, claims.workshop_id).active(claims.user_id)
        except NotFoundError:
            return False
        return user.token_generation == claims.generation
    if claims.stand_key_id is not None:
        key = session.get(StandKey, claims.stand_key_id)
        return key is not None and key.workshop_id == claims.workshop_id and key.revoked_at is None
    return False


@router.get("/replay/{token}", response_class=HTMLResponse)
def replay_page(
    token: str, request: Request, session: SessionDep, settings: SettingsDep
) -> HTMLResponse:
    """The replay of the measurement the token names, while the token is valid."""
    try:
        claims = read_replay_token(request.app.state.signing_key, token)
    except jwt.ExpiredSignatureError:
        raise ApiError(401, "replay_link_expired", Msg("this replay link has expired")) from None
    except jwt.InvalidTokenError:
        raise ApiError(401, "invalid_replay_link", Msg("this replay link is not valid")) from None
    if not _issuer_active(session, claims):
        raise ApiError(
            401, "replay_link_revoked", Msg("the user or stand key of this replay link lost access")
        )
    models = settings.model_library(claims.workshop_id)
    html = measurement_replay_html(session, models, claims.workshop_id, claims.measurement_id)
    return HTMLResponse(
        html,
        headers={
            "Content-Security-Policy": _CSP,
            "Cache-Control": "private, no-store",
            "Referrer-Policy": "no-referrer",
        },
    )
