"""A lateral-mode platform test through the service: a joint-play test, not a refusal."""

from __future__ import annotations

import io

import httpx
import pytest
from pypdf import PdfReader
from sqlalchemy import select

from backend.diagnostics.result import PHASE_FIELDS
from backend.storage.models import Job
from tests.service.conftest import LiveServer, Tenant, random_vin
from tests.service.recordings import platform_csv

pytestmark = pytest.mark.xdist_group("joint_play")

AX = "citroen-ax-front"


def _upload(client: httpx.Client, tenant: Tenant, vin: str, data: bytes) -> httpx.Response:
    return client.post(
        "/api/v1/measurements",
        files={"file": ("platform.csv", data, "text/csv")},
        data={"vin": vin},
        headers=tenant.stand,
    )


def _jobs_of(server: LiveServer, measurement_id: int) -> list[Job]:
    with server.database.session() as s:
        jobs = s.scalars(select(Job)).all()
        return [j for j in jobs if (j.payload or {}).get("measurement_id") == measurement_id]


def test_a_lateral_mode_upload_is_a_joint_play_test_everywhere(
    client: httpx.Client, server: LiveServer, tenant: Tenant
) -> None:
    vin = random_vin()
    r = client.post(
        "/api/v1/vehicles",
        json={"vin": vin, "vehicle_model_name": AX, "make": "Citroen", "model": "AX"},
        headers=tenant.technician,
    )
    assert r.status_code == 201, r.text
    r = _upload(client, tenant, vin, platform_csv("bush_damage", "lateral", "FL", seed=3))
    assert r.status_code == 201, r.text
    body = r.json()
    res = body["result"]
    assert res["test_kind"] == "joint_play" and res["wheel"] == "FL"
    assert all(res[name] is None for name in PHASE_FIELDS)
    lat = res["lateral"]
    assert lat["mode"] == "lateral" and lat["condition"] == "bush_damage"
    assert lat["warning"].startswith("joint play suspected")
    assert len(lat["references"]) == 4 and res["static_load_n"] > 1000
    # Nothing to complete: no friction, no background job. This needs the uploads.py change
    # that queues the completion only when `needs_completion(result)`.
    assert _jobs_of(server, body["id"]) == []

    # The other front wheel in the mixed mode: a phase test; the axle criteria say why not.
    r = _upload(client, tenant, vin, platform_csv("good", "mixed", "FR", seed=4))
    assert r.status_code == 201, r.text
    assert r.json()["result"]["test_kind"] == "phase"
    sid = body["test_session_id"]
    assert r.json()["test_session_id"] == sid
    view = client.get(f"/api/v1/test-sessions/{sid}", headers=tenant.technician)
    assert view.status_code == 200, view.text
    doc = view.json()
    stored = {m["wheel"]: m["result"] for m in doc["measurements"]}
    assert stored["FL"]["test_kind"] == "joint_play" and stored["FL"]["phi_min_deg"] is None
    (front,) = doc["axles"]
    assert front["relative"] is None and "FL" in front["relative_note"]

    history = client.get(f"/api/v1/vehicles/{body['vehicle_id']}", headers=tenant.technician)
    points = {p["wheel"]: p for p in history.json()["history"]}
    assert points["FL"]["test_kind"] == "joint_play" and points["FL"]["phi_min_deg"] is None
    assert points["FL"]["grade"] is None and points["FL"]["joint_play_condition"] == "bush_damage"
    listing = client.get("/api/v1/vehicles", params={"q": vin}, headers=tenant.technician)
    assert listing.status_code == 200, listing.text

    pdf = client.get(f"/api/v1/test-sessions/{sid}/report.pdf", headers=tenant.technician)
    assert pdf.status_code == 200, pdf.text
    text = " ".join(
        " ".join(p.extract_text() for p in PdfReader(io.BytesIO(pdf.content)).pages).split()
    )
    for expected in (
        "Joint-play test (lateral mode): no phase-angle grade",
        "Damaged arm bushes (100 % confidence)",  # percent with a (no-break) space: glossary
        "Joint play (FL)",
        "joint play suspected",
        "left/right criteria not applied: FL was tested in the lateral mode",
    ):
        assert expected.lower() in text.lower(), expected

    link = client.post(f"/api/v1/measurements/{body['id']}/replay-token", headers=tenant.stand)
    assert link.status_code == 200, link.text
    page = client.get(link.json()["url"])
    assert page.status_code == 200 and "<html" in page.text.lower()


def test_the_simulation_api_runs_a_lateral_mode_platform_test(
    client: httpx.Client, tenant: Tenant
) -> None:
    r = client.post(
        "/api/v1/simulations",
        json={
            "vehicle_model": AX,
            "condition": "bush_damage",
            "mode": "lateral",
            "seed": 2,
        },
        headers=tenant.technician,
    )
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["simulation"] == {
        "vehicle_model": AX,
        "condition": "bush_damage",
        "mode": "lateral",
        "damper_scale": 1.0,
    }
    res = body["result"]
    assert res["test_kind"] == "joint_play" and res["grade"] is None and res["friction"] is None
    assert res["wheel"] == "FL" and res["lateral"]["condition"] == "bush_damage"
    bad = client.post(
        "/api/v1/simulations",
        json={"vehicle_model": AX, "setting": 3},
        headers=tenant.technician,
    )
    assert bad.status_code == 422 and "quarter-car options" in bad.json()["error"]["message"]
    bad = client.post(
        "/api/v1/simulations",
        json={"vehicle_model": "opel-agila-rear", "mode": "lateral"},
        headers=tenant.technician,
    )
    assert bad.status_code == 422 and "quarter-car model" in bad.json()["error"]["message"]
