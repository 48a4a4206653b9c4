"""Tenant isolation: every object endpoint, called by another workshop, answers 404."""

from __future__ import annotations

import httpx
import pytest

from backend.jobs import enqueue, job_kind
from backend.jobs.registry import JobContext
from tests.service.conftest import LiveServer, Tenant, random_vin

pytestmark = pytest.mark.xdist_group("isolation")


@job_kind("test.always_fails")
def always_fails(ctx: JobContext, payload: dict[str, object]) -> dict[str, object]:
    """Fail, so that the job can be retried."""
    raise RuntimeError("deliberate failure")


def test_other_workshops_objects_are_not_found(
    client: httpx.Client, server: LiveServer, tenant: Tenant, other_tenant: Tenant
) -> None:
    vin = random_vin()
    r = client.post("/api/v1/vehicles", json={"vin": vin}, headers=tenant.admin)
    vehicle_id = r.json()["id"]
    with server.database.session() as session:
        job = enqueue(session, tenant.workshop_id, "test.always_fails", {})
        session.commit()
    key_id = client.get("/api/v1/stand-keys", headers=tenant.admin).json()[0]["id"]

    intruder = other_tenant.admin
    calls = [
        ("GET", f"/api/v1/vehicles/{vehicle_id}", None),
        ("PATCH", f"/api/v1/vehicles/{vehicle_id}", {"make": "Opel"}),
        ("GET", f"/api/v1/vehicles/{vehicle_id}/export", None),
        ("DELETE", f"/api/v1/vehicles/{vehicle_id}", None),
        ("GET", f"/api/v1/jobs/{job.id}", None),
        ("POST", f"/api/v1/jobs/{job.id}/retry", None),
        ("POST", f"/api/v1/users/{tenant.technician_id}/revoke", None),
        ("POST", f"/api/v1/stand-keys/{key_id}/revoke", None),
    ]
    for method, path, body in calls:
        r = client.request(method, path, json=body, headers=intruder)
        assert r.status_code == 404, (method, path, r.text)
        assert r.json()["error"]["code"] == "not_found"
    r = client.get(f"/api/v1/jobs/{job.id}", headers=other_tenant.stand)
    assert r.status_code == 404

    # Listings and searches do not show them either.
    page = client.get("/api/v1/vehicles", params={"q": vin}, headers=intruder).json()
    assert page["total"] == 0 and page["items"] == []
    users = client.get("/api/v1/users", headers=intruder).json()
    assert tenant.technician_id not in {u["id"] for u in users}
    keys = client.get("/api/v1/stand-keys", headers=intruder).json()
    assert key_id not in {k["id"] for k in keys}

    # The owner still has everything, unchanged.
    assert client.get(f"/api/v1/vehicles/{vehicle_id}", headers=tenant.admin).json()["make"] is None
    assert client.get("/api/v1/vehicles", headers=tenant.technician).status_code == 200
    assert client.get(f"/api/v1/jobs/{job.id}", headers=tenant.admin).status_code == 200


def test_the_same_vin_in_two_workshops(
    client: httpx.Client, tenant: Tenant, other_tenant: Tenant
) -> None:
    vin = random_vin()
    assert client.post("/api/v1/vehicles", json={"vin": vin}, headers=tenant.admin).is_success
    r = client.post("/api/v1/vehicles", json={"vin": vin}, headers=other_tenant.admin)
    assert r.status_code == 201
