"""Sign-in (email and password for a bearer token) and the signed-in user's own account."""

from __future__ import annotations

from datetime import timedelta
from typing import Annotated

from fastapi import APIRouter, Depends, Form, Request
from fastapi.security import OAuth2PasswordRequestForm

from backend.api.deps import ReadSessionDep, SessionDep, SettingsDep, UserPrincipal
from backend.api.errors import ApiError
from backend.api.schemas import (
    ERROR_RESPONSES,
    AccountUpdate,
    PasswordChange,
    TokenResponse,
    UserOut,
)
from backend.api.tokens import issue_token
from backend.services.accounts import WrongPasswordError, change_password, set_language
from backend.services.sign_in import AmbiguousAccountError, TooManyAttemptsError, sign_in
from backend.settings import Settings
from backend.storage.models import User
from backend.storage.repositories import UserRepository

router = APIRouter(prefix="/api/v1/auth", tags=["auth"], responses=ERROR_RESPONSES)
account_router = APIRouter(prefix="/api/v1/account", tags=["auth"], responses=ERROR_RESPONSES)

_THROTTLED = {429: {"description": "Too many failed password checks"}}


def _address(request: Request) -> str:
    return request.client.host if request.client else "unknown"


def _too_many(exc: TooManyAttemptsError) -> ApiError:
    return ApiError(
        429,
        "too_many_attempts",
        str(exc),
        headers={"Retry-After": str(exc.retry_after_s)},
        retry_after_s=exc.retry_after_s,
    )


def _token(request: Request, settings: Settings, user: User) -> TokenResponse:
    """A bearer token for the user, of the user's current token generation."""
    ttl = timedelta(minutes=settings.token_ttl_minutes)
    token = issue_token(
        request.app.state.signing_key, user.id, user.workshop_id, ttl, user.token_generation
    )
    return TokenResponse(access_token=token, expires_in=int(ttl.total_seconds()))


@router.post("/token", responses=_THROTTLED)
def issue_access_token(
    form: Annotated[OAuth2PasswordRequestForm, Depends()],
    request: Request,
    session: ReadSessionDep,
    settings: SettingsDep,
    workshop: Annotated[
        str | None,
        Form(
            min_length=1,
            max_length=100,
            description="the workshop's name, needed only when the email and password open "
            "accounts in several workshops",
        ),
    ] = None,
) -> TokenResponse:
    """Exchange a user's email (as username) and password for a bearer token."""
    try:
        user = sign_in(
            session,
            request.app.state.login_throttle,
            form.username,
            form.password,
            _address(request),
            workshop,
        )
    except TooManyAttemptsError as exc:
        raise _too_many(exc) from None
    except AmbiguousAccountError as exc:
        raise ApiError(409, "workshop_required", str(exc)) from None
    if user is None:
        raise ApiError(
            401,
            "invalid_credentials",
            "wrong email or password",
            headers={"WWW-Authenticate": "Bearer"},
        )
    return _token(request, settings, user)


@account_router.get("")
def get_account(principal: UserPrincipal, session: ReadSessionDep) -> UserOut:
    """The signed-in user."""
    assert principal.user_id is not None  # a user principal
    return UserOut.model_validate(
        UserRepository(session, principal.workshop_id).active(principal.user_id)
    )


@account_router.patch("")
def update_account(body: AccountUpdate, principal: UserPrincipal, session: SessionDep) -> UserOut:
    """Change the signed-in user's own settings (their language; null follows the workshop)."""
    assert principal.user_id is not None  # a user principal
    return UserOut.model_validate(
        set_language(session, principal.workshop_id, principal.user_id, body.language)
    )


@account_router.post("/password", responses=_THROTTLED)
def change_own_password(
    body: PasswordChange,
    principal: UserPrincipal,
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
) -> TokenResponse:
    """Change the signed-in user's password; every token issued before (on any device) stops
    working, and the answer is a new one."""
    assert principal.user_id is not None  # a user principal
    try:
        user = change_password(
            session,
            request.app.state.login_throttle,
            principal.workshop_id,
            principal.user_id,
            body.current_password,
            body.new_password,
            _address(request),
        )
    except TooManyAttemptsError as exc:
        raise _too_many(exc) from None
    except WrongPasswordError as exc:
        raise ApiError(403, "wrong_password", str(exc)) from None
    return _token(request, settings, user)
