"""Stand keys: issued once, stored as digests, usable by their stand only, revocable."""

from __future__ import annotations

import hashlib

import httpx
import pytest
from sqlalchemy import select

from backend.jobs import enqueue, job_kind
from backend.jobs.registry import JobContext
from backend.storage.models import StandKey
from tests.service.conftest import LiveServer, Tenant

pytestmark = pytest.mark.xdist_group("stand_keys")


@job_kind("test.stand_echo")
def stand_echo(ctx: JobContext, payload: dict[str, object]) -> dict[str, object]:
    """Return the payload."""
    return payload


def test_create_use_revoke(client: httpx.Client, server: LiveServer, tenant: Tenant) -> None:
    r = client.post("/api/v1/stand-keys", json={"stand": "bay-2"}, headers=tenant.admin)
    assert r.status_code == 201
    issued = r.json()
    key = issued["key"]
    assert key.startswith("slk_") and len(key) > 40 and key.startswith(issued["prefix"])
    with server.database.session() as session:
        stored = session.scalar(select(StandKey).where(StandKey.id == issued["id"]))
        assert stored is not None
        assert stored.digest == hashlib.sha256(key.encode()).hexdigest()
        own = enqueue(session, tenant.workshop_id, "test.stand_echo", {}, stand_id=stored.stand_id)
        foreign = enqueue(session, tenant.workshop_id, "test.stand_echo", {})
        session.commit()

    headers = {"X-API-Key": key}
    assert client.get(f"/api/v1/jobs/{own.id}", headers=headers).status_code == 200
    # Another stand's (or a user's) job is as invisible as another workshop's.
    assert client.get(f"/api/v1/jobs/{foreign.id}", headers=headers).status_code == 404
    assert client.get(f"/api/v1/jobs/{foreign.id}", headers=tenant.stand).status_code == 404

    listed = client.get("/api/v1/stand-keys", headers=tenant.admin).json()
    mine = next(k for k in listed if k["id"] == issued["id"])
    assert mine["stand"] == "bay-2" and mine["last_used_at"] is not None
    assert "key" not in mine

    r = client.post(f"/api/v1/stand-keys/{issued['id']}/revoke", headers=tenant.admin)
    assert r.status_code == 200 and r.json()["revoked_at"] is not None
    r = client.get(f"/api/v1/jobs/{own.id}", headers=headers)
    assert r.status_code == 401
    assert r.json()["error"]["code"] == "invalid_api_key"


def test_stand_name_is_validated(client: httpx.Client, tenant: Tenant) -> None:
    r = client.post("/api/v1/stand-keys", json={"stand": "../etc"}, headers=tenant.admin)
    assert r.status_code == 422
