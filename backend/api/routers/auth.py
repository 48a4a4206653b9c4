"""Sign-in: email and password for a bearer token."""

from __future__ import annotations

from datetime import timedelta
from typing import Annotated

from fastapi import APIRouter, Depends, Request
from fastapi.security import OAuth2PasswordRequestForm

from backend.api.deps import SessionDep, SettingsDep
from backend.api.errors import ApiError
from backend.api.schemas import ERROR_RESPONSES, TokenResponse
from backend.api.tokens import issue_token
from backend.storage.credentials import verify_password
from backend.storage.repositories import user_for_login

router = APIRouter(prefix="/api/v1/auth", tags=["auth"], responses=ERROR_RESPONSES)


@router.post("/token")
def issue_access_token(
    form: Annotated[OAuth2PasswordRequestForm, Depends()],
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
) -> TokenResponse:
    """Exchange a user's email (as username) and password for a bearer token."""
    user = user_for_login(session, form.username)
    # Verified even for an unknown email, so that the answer takes as long either way.
    valid = verify_password(user.password_hash if user else None, form.password)
    if user is None or not valid:
        raise ApiError(
            401,
            "invalid_credentials",
            "wrong email or password",
            headers={"WWW-Authenticate": "Bearer"},
        )
    ttl = timedelta(minutes=settings.token_ttl_minutes)
    token = issue_token(request.app.state.signing_key, user.id, user.workshop_id, ttl)
    return TokenResponse(access_token=token, expires_in=int(ttl.total_seconds()))
