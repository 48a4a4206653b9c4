"""Users of the caller's workshop (admin only)."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from backend.api.deps import AdminPrincipal, SessionDep, Users, require_admin
from backend.api.errors import ApiError
from backend.api.schemas import ERROR_RESPONSES, DbId, UserCreate, UserOut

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
    """Add a technician or admin; the email must be new."""
    user = users.create(body.email, body.password, body.role)
    session.commit()
    return UserOut.model_validate(user)


@router.post("/{user_id}/revoke")
def revoke_user(
    user_id: DbId, users: Users, session: SessionDep, principal: AdminPrincipal
) -> UserOut:
    """Disable a user: their tokens stop working at once. The row is kept."""
    if user_id == principal.user_id:
        raise ApiError(409, "cannot_revoke_self", "an admin cannot revoke their own access")
    user = users.disable(user_id)
    session.commit()
    return UserOut.model_validate(user)
