"""Users of the caller's workshop (admin only)."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from backend.api.deps import AdminPrincipal, SessionDep, Users, require_admin
from backend.api.errors import ApiError
from backend.api.schemas import ERROR_RESPONSES, DbId, PasswordReset, UserCreate, UserOut
from backend.i18n import Msg
from backend.services.accounts import reset_password

router = APIRouter(
    prefix="/api/v1/users",
    tags=["users"],
    dependencies=[Depends(require_admin)],
    responses=ERROR_RESPONSES,
)


@router.get("")
def list_users(users: Users) -> list[UserOut]:
    """Every user of the workshop, disabled ones included."""
    return [UserOut.model_validate(u) for u in users.list()]


@router.post("", status_code=201)
def create_user(body: UserCreate, users: Users, session: SessionDep) -> UserOut:
    """Add a technician or admin; the email must be new in this workshop."""
    user = users.create(body.email, body.password, body.role)
    session.commit()
    return UserOut.model_validate(user)


@router.post("/{user_id}/revoke")
def revoke_user(
    user_id: DbId, users: Users, session: SessionDep, principal: AdminPrincipal
) -> UserOut:
    """Disable a user: their tokens stop working at once. The row is kept."""
    if user_id == principal.user_id:
        raise ApiError(409, "cannot_revoke_self", Msg("an admin cannot revoke their own access"))
    user = users.disable(user_id)
    session.commit()
    return UserOut.model_validate(user)


@router.post("/{user_id}/enable")
def enable_user(user_id: DbId, users: Users, session: SessionDep) -> UserOut:
    """Give a disabled user access again; they sign in anew (old tokens stay revoked)."""
    user = users.enable(user_id)
    session.commit()
    return UserOut.model_validate(user)


@router.post("/{user_id}/revoke-tokens")
def revoke_user_tokens(user_id: DbId, users: Users, session: SessionDep) -> UserOut:
    """End every token the user holds (e.g. a lost tablet); the account stays active."""
    user = users.revoke_tokens(user_id)
    session.commit()
    return UserOut.model_validate(user)


@router.post("/{user_id}/password")
def reset_user_password(
    user_id: DbId, body: PasswordReset, session: SessionDep, principal: AdminPrincipal
) -> UserOut:
    """Set a user's password (e.g. a forgotten one); the user's tokens stop working."""
    return UserOut.model_validate(
        reset_password(session, principal.workshop_id, user_id, body.password)
    )
