"""Typed request dependencies: settings, session, the calling principal, repositories."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Annotated, Any, TypeVar

import jwt
from fastapi import Depends, Request, Security
from fastapi.security import APIKeyHeader, OAuth2PasswordBearer
from sqlalchemy.orm import Session

from backend.api.errors import ApiError
from backend.api.principal import Principal
from backend.api.tokens import read_token
from backend.i18n import DEFAULT_LANGUAGE, Language, parse_language
from backend.settings import Settings
from backend.storage.credentials import looks_like_stand_key
from backend.storage.database import Database
from backend.storage.errors import NotFoundError
from backend.storage.models import StandKey, Workshop
from backend.storage.repositories import (
    JobRepository,
    Scoped,
    StandKeyRepository,
    UserRepository,
    VehicleRepository,
    stand_key_for_request,
)
from models.vehicle import ModelLibrary

TOKEN_URL = "/api/v1/auth/token"
# Where CredentialsFirst leaves the principal it authenticated (request.state).
PRINCIPAL_STATE = "principal"
_BEARER = {"WWW-Authenticate": "Bearer"}

_bearer = OAuth2PasswordBearer(tokenUrl=TOKEN_URL, auto_error=False)
_api_key = APIKeyHeader(name="X-API-Key", auto_error=False, description="a stand key")


def get_settings(request: Request) -> Settings:
    """The settings the app was created with."""
    settings: Settings = request.app.state.settings
    return settings


# Methods that only read: their session cannot write and, on SQLite, takes no lock.
_READ_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


def get_database(request: Request) -> Database:
    """The database the app was created with."""
    database: Database = request.app.state.database
    return database


def get_session(request: Request) -> Iterator[Session]:
    """A session for this request, closed (and rolled back unless committed) at its end.

    It ends when the endpoint returns, not after the response is sent: a client that
    reads slowly holds no transaction.
    """
    database = get_database(request)
    is_read = request.method in _READ_METHODS
    with database.read_session() if is_read else database.session() as session:
        yield session


def get_read_session(request: Request) -> Iterator[Session]:
    """A read-only session for an endpoint that only reads whatever its method."""
    with get_database(request).read_session() as session:
        yield session


SettingsDep = Annotated[Settings, Depends(get_settings)]
SessionDep = Annotated[Session, Depends(get_session, scope="function")]
ReadSessionDep = Annotated[Session, Depends(get_read_session, scope="function")]


def _unauthorized(code: str, message: str) -> ApiError:
    return ApiError(401, code, message, headers=_BEARER)


def _workshop_language(session: Session, workshop_id: int) -> Language:
    language = session.get(Workshop, workshop_id)
    return parse_language(language.language if language else None) or DEFAULT_LANGUAGE


def _stand_principal(database: Database, key: str) -> Principal:
    with database.read_session() as session:
        stand_key = stand_key_for_request(session, key) if looks_like_stand_key(key) else None
        if stand_key is None:
            raise _unauthorized("invalid_api_key", "the X-API-Key is unknown or revoked")
        principal = Principal(
            stand_key.workshop_id,
            None,
            stand_key.stand_id,
            "stand",
            stand_key_id=stand_key.id,
            workshop_language=_workshop_language(session, stand_key.workshop_id),
        )
        due = StandKeyRepository.touch_due(stand_key)
    if due:
        # A write transaction of its own, as short as the one UPDATE.
        with database.session() as session:
            written = session.get(StandKey, stand_key.id)
            if written is not None:
                StandKeyRepository(session, principal.workshop_id).touch(written)
                session.commit()
    return principal


def _user_principal(database: Database, signing_key: str, token: str) -> Principal:
    try:
        claims = read_token(signing_key, token)
    except jwt.ExpiredSignatureError:
        raise _unauthorized("token_expired", "the access token has expired") from None
    except jwt.InvalidTokenError:
        raise _unauthorized("invalid_token", "the access token is not valid") from None
    try:
        # Read on every request: a disabled user or a changed role takes effect at once.
        with database.read_session() as session:
            user = UserRepository(session, claims.workshop_id).active(claims.user_id)
            if user.token_generation != claims.generation:
                raise _unauthorized("token_revoked", "this access token was revoked: sign in again")
            return Principal(
                user.workshop_id,
                user.id,
                None,
                user.role.value,
                token_generation=user.token_generation,
                language=parse_language(user.language),
                workshop_language=_workshop_language(session, user.workshop_id),
            )
    except NotFoundError:
        raise _unauthorized("invalid_token", "the user of this token is disabled") from None


def authenticate(
    database: Database, signing_key: str, token: str | None, api_key: str | None
) -> Principal:
    """The caller, from a bearer token or an X-API-Key; 401 ApiError without valid ones.

    Looked up in a read session of its own, ended before the endpoint runs.
    """
    if api_key is not None:
        return _stand_principal(database, api_key)
    if token is not None:
        return _user_principal(database, signing_key, token)
    raise _unauthorized("not_authenticated", "a bearer token or an X-API-Key is required")


def get_principal(
    request: Request,
    token: Annotated[str | None, Security(_bearer)],
    api_key: Annotated[str | None, Security(_api_key)],
) -> Principal:
    """The caller: as authenticated before the body was read, or from the headers now."""
    known = getattr(request.state, PRINCIPAL_STATE, None)
    if isinstance(known, Principal):
        return known
    principal = authenticate(get_database(request), request.app.state.signing_key, token, api_key)
    setattr(request.state, PRINCIPAL_STATE, principal)
    return principal


CurrentPrincipal = Annotated[Principal, Depends(get_principal)]


def require_user(principal: CurrentPrincipal) -> Principal:
    """The caller, who must be a signed-in user (stand keys only upload and read uploads)."""
    if not principal.is_user:
        raise ApiError(403, "user_required", "this needs a user token, not a stand key")
    return principal


UserPrincipal = Annotated[Principal, Depends(require_user)]


def require_admin(principal: UserPrincipal) -> Principal:
    """The caller, who must be an admin of the workshop."""
    if not principal.is_admin:
        raise ApiError(403, "admin_required", "this needs the admin role")
    return principal


AdminPrincipal = Annotated[Principal, Depends(require_admin)]

R = TypeVar("R", bound=Scoped[Any])


def repository(cls: type[R]) -> Callable[[Session, Principal], R]:
    """A dependency giving the repository opened for the caller's workshop (and stand)."""

    def open_repository(session: SessionDep, principal: CurrentPrincipal) -> R:
        return cls(session, principal.workshop_id, stand_id=principal.stand_id)

    return open_repository


Vehicles = Annotated[VehicleRepository, Depends(repository(VehicleRepository))]
Jobs = Annotated[JobRepository, Depends(repository(JobRepository))]
Users = Annotated[UserRepository, Depends(repository(UserRepository))]
StandKeys = Annotated[StandKeyRepository, Depends(repository(StandKeyRepository))]


def get_models(settings: SettingsDep, principal: CurrentPrincipal) -> ModelLibrary:
    """The vehicle models the caller's workshop sees: shipped, configured and its own."""
    return settings.model_library(principal.workshop_id)


Models = Annotated[ModelLibrary, Depends(get_models)]
