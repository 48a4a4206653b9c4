"""The 3D replay page, opened by a short-lived signed URL (an iframe cannot send a header)."""

from __future__ import annotations

import jwt
from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse

from backend.api.deps import SessionDep
from backend.api.errors import ApiError
from backend.api.schemas import ERROR_RESPONSES
from backend.api.tokens import read_replay_token
from backend.services.replays import measurement_replay_html

router = APIRouter(tags=["3D replay"], responses=ERROR_RESPONSES)

# The viser client is one page with inline scripts and WebAssembly; nothing is fetched
# from elsewhere, and only the dashboard itself may frame it.
_CSP = (
    "default-src 'self'; script-src 'self' 'unsafe-inline' 'wasm-unsafe-eval'; "
    "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
    "connect-src 'self' data: blob:; worker-src 'self' blob:; frame-ancestors 'self'"
)


@router.get("/replay/{token}", response_class=HTMLResponse)
def replay_page(token: str, request: Request, session: SessionDep) -> HTMLResponse:
    """The replay of the measurement the token names, while the token is valid."""
    try:
        workshop_id, measurement_id = read_replay_token(request.app.state.signing_key, token)
    except jwt.ExpiredSignatureError:
        raise ApiError(401, "replay_link_expired", "this replay link has expired") from None
    except jwt.InvalidTokenError:
        raise ApiError(401, "invalid_replay_link", "this replay link is not valid") from None
    html = measurement_replay_html(session, workshop_id, measurement_id)
    return HTMLResponse(
        html,
        headers={
            "Content-Security-Policy": _CSP,
            "Cache-Control": "private, no-store",
            "Referrer-Policy": "no-referrer",
        },
    )
