"""Sign-in: email and password for a bearer token."""

from __future__ import annotations

from datetime import timedelta
from typing import Annotated

from fastapi import APIRouter, Depends, Request
from fastapi.security import OAuth2PasswordRequestForm

from backend.api.deps import ReadSessionDep, SettingsDep
from backend.api.errors import ApiError
from backend.api.schemas import ERROR_RESPONSES, TokenResponse
from backend.api.tokens import issue_token
from backend.services.sign_in import TooManyAttemptsError, sign_in

router = APIRouter(prefix="/api/v1/auth", tags=["auth"], responses=ERROR_RESPONSES)


@router.post("/token", responses={429: {"description": "Too many failed sign-ins"}})
def issue_access_token(
    form: Annotated[OAuth2PasswordRequestForm, Depends()],
    request: Request,
    session: ReadSessionDep,
    settings: SettingsDep,
) -> TokenResponse:
    """Exchange a user's email (as username) and password for a bearer token."""
    address = request.client.host if request.client else "unknown"
    try:
        user = sign_in(
            session, request.app.state.login_throttle, form.username, form.password, address
        )
    except TooManyAttemptsError as exc:
        raise ApiError(
            429,
            "too_many_attempts",
            str(exc),
            headers={"Retry-After": str(exc.retry_after_s)},
            retry_after_s=exc.retry_after_s,
        ) from None
    if user is None:
        raise ApiError(
            401,
            "invalid_credentials",
            "wrong email or password",
            headers={"WWW-Authenticate": "Bearer"},
        )
    ttl = timedelta(minutes=settings.token_ttl_minutes)
    token = issue_token(request.app.state.signing_key, user.id, user.workshop_id, ttl)
    return TokenResponse(access_token=token, expires_in=int(ttl.total_seconds()))
