"""API keys of the workshop's stands (admin only)."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from backend.api.deps import SessionDep, StandKeys, require_admin
from backend.api.schemas import ERROR_RESPONSES, DbId, StandKeyCreate, StandKeyIssued, StandKeyOut
from backend.storage.models import Stand, StandKey

router = APIRouter(
    prefix="/api/v1/stand-keys",
    tags=["stand keys"],
    dependencies=[Depends(require_admin)],
    responses=ERROR_RESPONSES,
)


def _out(key: StandKey, stand: Stand) -> StandKeyOut:
    return StandKeyOut(
        id=key.id,
        stand=stand.name,
        prefix=key.prefix,
        created_at=key.created_at,
        revoked_at=key.revoked_at,
        last_used_at=key.last_used_at,
    )


@router.get("")
def list_stand_keys(keys: StandKeys) -> list[StandKeyOut]:
    """Every stand key, revoked ones included, by prefix."""
    return [_out(key, stand) for key, stand in keys.list()]


@router.post("", status_code=201)
def create_stand_key(body: StandKeyCreate, keys: StandKeys, session: SessionDep) -> StandKeyIssued:
    """Issue a key for a stand; the key is in this response only."""
    key, stand, plaintext = keys.issue(body.stand)
    session.commit()
    return StandKeyIssued(**_out(key, stand).model_dump(), key=plaintext)


@router.post("/{key_id}/revoke")
def revoke_stand_key(key_id: DbId, keys: StandKeys, session: SessionDep) -> StandKeyOut:
    """Revoke a key: the stand is refused with it from now on."""
    key, stand = keys.revoke(key_id)
    session.commit()
    return _out(key, stand)
