"""Hostile and unlucky requests: bounded memory, no lock held by readers, clear refusals."""

from __future__ import annotations

import gzip
from typing import Any

import httpx
import pytest

from backend.services import recordings
from tests.recording_factory import json_bomb_gz
from tests.service.conftest import LiveServer, Tenant, random_vin
from tests.service.recordings import recording_csv
from tests.service.stalled import stalled_download, vehicle_with_large_export

pytestmark = pytest.mark.xdist_group("hardening")

# The default body limit (32 MB) is also the decompressed file's limit.
LIMIT = 32 * 1024 * 1024


@pytest.fixture(scope="module")
def settings_overrides() -> dict[str, Any]:
    """No job worker: these tests look at the requests only."""
    return {"worker_threads": 0}


def _upload(
    client: httpx.Client, headers: dict[str, str], data: bytes, name: str = "rl.json.gz"
) -> httpx.Response:
    return client.post(
        "/api/v1/measurements",
        files={"file": (name, data, "application/gzip")},
        data={"vin": random_vin()},
        headers=headers,
    )


def test_gzip_bomb_of_empty_objects_is_refused_by_structure(
    client: httpx.Client, tenant: Tenant
) -> None:
    r = _upload(client, tenant.stand, json_bomb_gz())
    assert r.status_code == 422, r.text
    error = r.json()["error"]
    assert error["code"] == "invalid_recording"
    assert error["detail"]["code"] == "json_too_complex"


def test_decompressed_size_is_capped_by_the_upload_limit(
    client: httpx.Client, tenant: Tenant
) -> None:
    unpacked_over_limit = gzip.compress(b"0" * (LIMIT + 1), mtime=0)
    r = _upload(client, tenant.technician, unpacked_over_limit, name="rl.csv.gz")
    assert r.status_code == 422, r.text
    assert r.json()["error"]["detail"]["code"] == "too_large"
    r = client.post(
        "/api/v1/stands/stand-1/self-test",
        files={"file": ("empty.csv.gz", unpacked_over_limit, "application/gzip")},
        headers=tenant.technician,
    )
    assert r.status_code == 422, r.text
    assert r.json()["error"]["detail"]["code"] == "too_large"


def test_parsing_is_bounded_in_concurrency(
    client: httpx.Client, tenant: Tenant, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(recordings, "PARSE_WAIT_S", 0.2)
    data = recording_csv()
    held = 0
    try:
        # The server runs in this process: take every parse slot as other uploads would.
        while recordings._slots.acquire(blocking=False):
            held += 1
        assert held == recordings.PARSE_SLOTS
        r = _upload(client, tenant.stand, data, name="rl.csv")
        assert r.status_code == 503, r.text
        assert r.json()["error"]["code"] == "busy"
        assert int(r.headers["Retry-After"]) > 0
    finally:
        for _ in range(held):
            recordings._slots.release()
    assert _upload(client, tenant.stand, data, name="rl.csv").status_code == 201


def test_a_stalled_export_holds_up_no_other_workshop(
    server: LiveServer, client: httpx.Client, tenant: Tenant, other_tenant: Tenant
) -> None:
    vehicle_id = vehicle_with_large_export(server.database, tenant.workshop_id)
    with stalled_download(server.url, f"/api/v1/vehicles/{vehicle_id}/export", tenant.admin):
        # Each would wait for SQLite's lock (30 s, then 500) if the export still held it.
        assert client.get("/api/v1/vehicles", headers=other_tenant.technician).status_code == 200
        body = {"vin": random_vin()}
        assert client.post("/api/v1/vehicles", json=body, headers=other_tenant.admin).is_success
        r = _upload(client, other_tenant.stand, recording_csv(seed=2), name="rl.csv")
        assert r.status_code == 201, r.text
        # The same workshop's own requests go on too.
        assert client.get(f"/api/v1/vehicles/{vehicle_id}", headers=tenant.admin).is_success
