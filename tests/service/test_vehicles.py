"""Vehicles over HTTP: search, create, edit, assign a model, delete, export."""

from __future__ import annotations

import io
import json
import zipfile
from datetime import UTC, datetime
from typing import Any

import httpx
import pytest
from sqlalchemy import func, select

from backend.storage.models import Analysis, Measurement, TestSession, Wheel
from backend.storage.repositories import (
    AnalysisRepository,
    MeasurementRepository,
    TestSessionRepository,
)
from models.vehicle import list_vehicles
from tests.service.conftest import LiveServer, Tenant, random_vin

pytestmark = pytest.mark.xdist_group("vehicles")

RECORDING = b"# stand-recording/1\ntime_s,plate_displacement_m,plate_force_N\n0,0,4000\n"


def _create(client: httpx.Client, tenant: Tenant, **fields: Any) -> dict[str, Any]:
    r = client.post("/api/v1/vehicles", json={"vin": random_vin(), **fields}, headers=tenant.admin)
    assert r.status_code == 201, r.text
    body: dict[str, Any] = r.json()
    return body


def _add_history(server: LiveServer, tenant: Tenant, vehicle_id: int) -> int:
    """A session with a measurement analysed twice; the measurement's id."""
    with server.database.session() as session:
        visit = TestSessionRepository(session, tenant.workshop_id).add(
            vehicle_id,
            datetime(2026, 3, 1, 9, 30, tzinfo=UTC),
            odometer_km=120_500,
            tyre_pressures={"RL": 2.1, "RR": 2.2},
        )
        measurement = MeasurementRepository(session, tenant.workshop_id).add(
            visit.id,
            Wheel.RL,
            RECORDING,
            filename="../../rl.csv",
            content_type="text/csv",
            sample_rate_hz=1000.0,
            duration_s=12.5,
            simulated=True,
        )
        analyses = AnalysisRepository(session, tenant.workshop_id)
        analyses.add_current(measurement.id, {"phi_min_deg": 41.0}, "0.1.0")
        analyses.add_current(measurement.id, {"phi_min_deg": 40.5}, "0.2.0")
        session.commit()
        return measurement.id


def test_create_read_edit(client: httpx.Client, tenant: Tenant) -> None:
    created = _create(client, tenant, registration=" ab 123 ", make="Opel", year=2004)
    assert created["registration"] == "AB 123" and created["vehicle_model_name"] is None
    path = f"/api/v1/vehicles/{created['id']}"
    detail = client.get(path, headers=tenant.technician).json()
    assert {k: detail[k] for k in created} == created
    assert detail["history"] == [] and detail["test_sessions"] == []

    r = client.patch(
        path,
        json={"vehicle_model_name": "opel-agila-rear", "year": None},
        headers=tenant.technician,
    )
    assert r.status_code == 200
    assert r.json()["vehicle_model_name"] == "opel-agila-rear" and r.json()["year"] is None
    assert r.json()["make"] == "Opel"  # untouched

    r = client.patch(path, json={"vehicle_model_name": "no-such-model"}, headers=tenant.admin)
    assert r.status_code == 422
    assert r.json()["error"]["code"] == "unknown_vehicle_model"
    r = client.patch(path, json={"vin": None}, headers=tenant.admin)
    assert r.status_code == 422


def test_search_and_pages(client: httpx.Client, tenant: Tenant) -> None:
    marker = random_vin()[:6]
    made = [_create(client, tenant, registration=f"{marker}{i}") for i in range(5)]
    first = client.get(
        "/api/v1/vehicles", params={"q": marker.lower(), "limit": 2}, headers=tenant.technician
    ).json()
    assert first["total"] == 5 and first["limit"] == 2 and first["offset"] == 0
    assert [v["id"] for v in first["items"]] == [v["id"] for v in made[:2]]
    last = client.get(
        "/api/v1/vehicles", params={"q": marker, "limit": 2, "offset": 4}, headers=tenant.admin
    ).json()
    assert [v["id"] for v in last["items"]] == [made[4]["id"]]
    by_vin = client.get(
        "/api/v1/vehicles", params={"q": made[3]["vin"][5:12]}, headers=tenant.admin
    ).json()
    assert made[3]["id"] in [v["id"] for v in by_vin["items"]]
    # LIKE wildcards in q are literal.
    assert client.get("/api/v1/vehicles", params={"q": "%"}, headers=tenant.admin).json() == {
        "items": [],
        "total": 0,
        "limit": 50,
        "offset": 0,
    }
    r = client.get("/api/v1/vehicles", params={"limit": 0}, headers=tenant.admin)
    assert r.status_code == 422


def test_export_zip(client: httpx.Client, server: LiveServer, tenant: Tenant) -> None:
    vehicle = _create(client, tenant, make="Opel", vehicle_model_name="opel-astra-van-rear")
    measurement_id = _add_history(server, tenant, vehicle["id"])
    r = client.get(f"/api/v1/vehicles/{vehicle['id']}/export", headers=tenant.technician)
    assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
    archive = zipfile.ZipFile(io.BytesIO(r.content))
    doc = json.loads(archive.read("vehicle.json"))
    assert doc["vehicle"]["vin"] == vehicle["vin"]
    assert doc["test_sessions"][0]["tyre_pressures"] == {"RL": 2.1, "RR": 2.2}
    (m,) = doc["measurements"]
    assert m["id"] == measurement_id and m["wheel"] == "RL" and "recording_gz" not in m
    assert m["recording_file"] == f"recordings/{measurement_id}-RL-rl.csv"
    assert archive.read(m["recording_file"]) == RECORDING  # lossless
    assert [(a["code_version"], a["is_current"]) for a in doc["analyses"]] == [
        ("0.1.0", False),
        ("0.2.0", True),
    ]


def test_delete_is_admin_only_and_cascades(
    client: httpx.Client, server: LiveServer, tenant: Tenant
) -> None:
    vehicle = _create(client, tenant)
    measurement_id = _add_history(server, tenant, vehicle["id"])
    path = f"/api/v1/vehicles/{vehicle['id']}"
    assert client.delete(path, headers=tenant.technician).status_code == 403
    r = client.delete(path, headers=tenant.admin)
    assert r.status_code == 204 and r.content == b""
    assert client.get(path, headers=tenant.admin).status_code == 404
    with server.database.session() as session:
        for model, column in (
            (Measurement, Measurement.id),
            (Analysis, Analysis.measurement_id),
            (TestSession, TestSession.vehicle_id),
        ):
            key = vehicle["id"] if model is TestSession else measurement_id
            count = session.scalar(select(func.count()).select_from(model).where(column == key))
            assert count == 0, model.__name__


def test_vehicle_models(client: httpx.Client, tenant: Tenant) -> None:
    r = client.get("/api/v1/vehicle-models", headers=tenant.technician)
    assert r.status_code == 200
    assert [(m["name"], m["kind"]) for m in r.json()] == [(v.name, v.kind) for v in list_vehicles()]


def test_openapi_has_stable_operation_ids(client: httpx.Client) -> None:
    spec = client.get("/openapi.json").json()
    ids = {op["operationId"] for path in spec["paths"].values() for op in path.values()}
    assert {"list_vehicles", "get_vehicle", "export_vehicle", "get_job", "retry_job"} <= ids
    assert client.get("/docs").status_code == 200
    # Errors are documented with the service's own shape, FastAPI's is not left over.
    assert "HTTPValidationError" not in spec["components"]["schemas"]


def test_search_ignores_spaces_and_hyphens_and_finds_make_model_and_vehicle_model(
    client: httpx.Client, tenant: Tenant
) -> None:
    agila = _create(
        client, tenant, registration="SL-202-AG", make="Opel", model="Agila",
        vehicle_model_name="opel-agila-rear",
    )  # fmt: skip

    def found(q: str) -> list[int]:
        r = client.get("/api/v1/vehicles", params={"q": q}, headers=tenant.technician)
        assert r.status_code == 200, r.text
        return [v["id"] for v in r.json()["items"]]

    for q in ("SL 202 AG", "sl202ag", "SL-202", "agila", "OPEL-AGILA"):
        assert agila["id"] in found(q), q
    assert agila["id"] not in found("SL 203")


def test_the_most_recently_tested_vehicle_comes_first(
    client: httpx.Client, server: LiveServer, tenant: Tenant
) -> None:
    tested = _create(client, tenant, registration="ORD-1")
    untested = _create(client, tenant, registration="ORD-2")
    with server.database.session() as session:
        TestSessionRepository(session, tenant.workshop_id).add(
            tested["id"], datetime(2026, 12, 1, 9, 0, tzinfo=UTC)
        )
        session.commit()
    ids = [
        v["id"]
        for v in client.get(
            "/api/v1/vehicles", params={"q": "ORD-"}, headers=tenant.technician
        ).json()["items"]
    ]
    assert ids == [tested["id"], untested["id"]]
