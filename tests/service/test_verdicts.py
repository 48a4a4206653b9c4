"""Verdicts over HTTP: per wheel, axle and vehicle; re-tests, void tests, notes, models."""

from __future__ import annotations

from typing import Any

import httpx
import pytest

from tests.service.conftest import LiveServer, Tenant, random_vin, wait_for
from tests.service.recordings import platform_csv, recording_csv

pytestmark = pytest.mark.xdist_group("verdicts")

WORN = 0.12  # Agila damper multiplier 0.12 (setting 1, theta1 0.055): Phi_min below 30 deg


def _upload(client: httpx.Client, tenant: Tenant, data: bytes, vin: str, **form: Any) -> Any:
    r = client.post(
        "/api/v1/measurements",
        files={"file": ("rec.csv", data, "text/csv")},
        data={"vin": vin, **{k: str(v) for k, v in form.items()}},
        headers=tenant.technician,
    )
    assert r.status_code == 201, r.text
    return r.json()


def _session(client: httpx.Client, tenant: Tenant, sid: int) -> Any:
    r = client.get(f"/api/v1/test-sessions/{sid}", headers=tenant.technician)
    assert r.status_code == 200, r.text
    return r.json()


def _wait_for_friction(client: httpx.Client, tenant: Tenant, answer: Any) -> None:
    job_id = answer["result"]["friction"]["job_id"]
    job = wait_for(
        lambda: (
            (j := client.get(f"/api/v1/jobs/{job_id}", headers=tenant.technician).json())["status"]
            in ("done", "failed")
            and j
        ),
        timeout=600,
        interval=0.5,
    )
    assert job["status"] == "done", job


def test_verdicts_are_in_every_result_and_the_same_words_everywhere(
    client: httpx.Client, tenant: Tenant
) -> None:
    vin = random_vin()
    rl = _upload(client, tenant, recording_csv(wheel="RL", seed=1), vin)
    sid = rl["test_session_id"]
    rr = _upload(client, tenant, recording_csv(wheel="RR", seed=2), vin, test_session_id=sid)
    # A sound damper is not declared final before its friction is known.
    for answer in (rl, rr):
        assert answer["result"]["verdict"]["code"] == "friction_pending"
        assert "friction still being computed" in answer["result"]["verdict"]["headline"]
    early = _session(client, tenant, sid)
    assert early["vehicle_verdict"]["code"] == "friction_pending"
    _wait_for_friction(client, tenant, rl)
    _wait_for_friction(client, tenant, rr)
    view = _session(client, tenant, sid)
    wheels = {m["wheel"]: m["result"]["verdict"] for m in view["measurements"]}
    assert {v["code"] for v in wheels.values()} <= {"damper_ok", "friction_high"}
    [axle] = view["axle_verdicts"]
    assert axle["axle"] == "rear" and axle["severity"] in ("ok", "advisory")
    assert view["vehicle_verdict"]["headline"] == axle["headline"]
    # The vehicle list, the vehicle's history and the session show the same sentences.
    listing = client.get("/api/v1/vehicles", params={"q": vin}, headers=tenant.technician)
    [item] = listing.json()["items"]
    assert item["last_test"]["axle_verdicts"] == view["axle_verdicts"]
    assert item["last_test"]["vehicle_verdict"] == view["vehicle_verdict"]
    detail = client.get(f"/api/v1/vehicles/{view['vehicle_id']}", headers=tenant.technician)
    points = {p["wheel"]: p["verdict_headline"] for p in detail.json()["history"]}
    assert points == {w: v["headline"] for w, v in wheels.items()}


def test_two_worn_dampers_fail_the_axle_however_balanced(
    client: httpx.Client, tenant: Tenant
) -> None:
    vin = random_vin()
    rl = _upload(client, tenant, recording_csv(scale=WORN, wheel="RL", seed=4), vin)
    sid = rl["test_session_id"]
    _upload(client, tenant, recording_csv(scale=WORN, wheel="RR", seed=5), vin, test_session_id=sid)
    view = _session(client, tenant, sid)
    assert view["axles"][0]["relative"] is not None
    [axle] = view["axle_verdicts"]
    assert axle["severity"] == "fail" and axle["code"] == "damper_worn"
    assert "RL" in axle["headline"] and "RR" in axle["headline"]
    assert view["vehicle_verdict"]["actions"][0].startswith("replace both rear dampers")


def test_a_second_recording_of_a_wheel_is_a_retest_and_an_admin_can_void_one(
    client: httpx.Client, tenant: Tenant
) -> None:
    vin = random_vin()
    first = _upload(client, tenant, recording_csv(scale=WORN, wheel="RL", seed=6), vin)
    sid = first["test_session_id"]
    second = _upload(client, tenant, recording_csv(wheel="RL", seed=7), vin, test_session_id=sid)
    view = _session(client, tenant, sid)
    status = {m["id"]: (m["status"], m["superseded_by"]) for m in view["measurements"]}
    assert status == {first["id"]: ("superseded", second["id"]), second["id"]: ("current", None)}
    assert view["axles"][0]["left_measurement_id"] == second["id"]
    assert view["axle_verdicts"][0]["code"] != "damper_worn"  # the re-test is judged

    url = f"/api/v1/measurements/{second['id']}/void"
    denied = client.post(url, json={"reason": "wrong car"}, headers=tenant.technician)
    assert denied.status_code == 403
    voided = client.post(
        url, json={"reason": "wheel not centred on the plate"}, headers=tenant.admin
    )
    assert voided.status_code == 200, voided.text
    assert voided.json()["status"] == "void"
    assert voided.json()["void_reason"] == "wheel not centred on the plate"
    again = client.post(url, json={"reason": "twice"}, headers=tenant.admin)
    assert again.status_code == 409 and again.json()["error"]["code"] == "already_void"
    view = _session(client, tenant, sid)
    status = {m["id"]: m["status"] for m in view["measurements"]}
    assert status == {first["id"]: "current", second["id"]: "void"}  # kept, not judged
    assert view["axle_verdicts"][0]["code"] == "damper_worn"


def test_a_note_on_a_test_is_kept_and_an_empty_one_removes_it(
    client: httpx.Client, tenant: Tenant
) -> None:
    answer = _upload(client, tenant, recording_csv(scale=WORN, wheel="RR", seed=8), random_vin())
    url = f"/api/v1/measurements/{answer['id']}/note"
    r = client.put(url, json={"note": "customer reports knocking"}, headers=tenant.technician)
    assert r.status_code == 200 and r.json()["note"] == "customer reports knocking"
    view = _session(client, tenant, answer["test_session_id"])
    assert view["measurements"][0]["note"] == "customer reports knocking"
    assert client.put(url, json={"note": "  "}, headers=tenant.technician).json()["note"] is None


def test_the_recordings_vehicle_model_is_taken_by_a_vehicle_without_one(
    client: httpx.Client, tenant: Tenant
) -> None:
    vin = random_vin()
    answer = _upload(client, tenant, recording_csv(scale=WORN, seed=9), vin)
    assert answer["result"]["model"] == {
        "name": "opel-agila-rear", "identified": False, "parameters": None, "uncertainties": None
    }  # fmt: skip
    v = client.get(f"/api/v1/vehicles/{answer['vehicle_id']}", headers=tenant.technician).json()
    assert v["vehicle_model_name"] == "opel-agila-rear"
    bad = recording_csv(seed=9).replace(b"vehicle_model: opel-agila-rear", b"vehicle_model: nope")
    r = client.post(
        "/api/v1/measurements",
        files={"file": ("bad.csv", bad, "text/csv")},
        data={"vin": random_vin()},
        headers=tenant.technician,
    )
    assert r.status_code == 422 and r.json()["error"]["code"] == "unknown_vehicle_model"


def test_a_stored_joint_play_test_keeps_its_diagnosis(
    client: httpx.Client, tenant: Tenant, server: LiveServer
) -> None:
    # The MacPherson ball-joint case of the issue, uploaded as the engine writes it.
    answer = _upload(client, tenant, platform_csv("ball_joint_backlash"), random_vin())
    lat = answer["result"]["lateral"]
    assert lat["model"] == "citroen-ax-front" and lat["condition"] is not None
    # Diagnosed with the vehicle model (which verdict depends on the nuisance marginalisation).
    assert answer["result"]["verdict"]["code"] in (
        "joint_play_suspected",
        "joint_play_inconclusive",
        "joint_play_ok",
    )


def test_an_admin_sets_the_letterhead_that_the_pdf_prints(
    client: httpx.Client, tenant: Tenant
) -> None:
    import io

    from PIL import Image
    from pypdf import PdfReader

    change = {"display_name": "Serwis Łódź", "address": "ul. Długa 1\n90-001 Łódź"}
    denied = client.patch("/api/v1/workshop", json=change, headers=tenant.technician)
    assert denied.status_code == 403
    bad = client.patch("/api/v1/workshop", json={"time_zone": "Mars/Olympus"}, headers=tenant.admin)
    assert bad.status_code == 422 and bad.json()["error"]["code"] == "unknown_time_zone"
    ok = client.patch(
        "/api/v1/workshop", json={**change, "time_zone": "Europe/Warsaw"}, headers=tenant.admin
    )
    assert ok.status_code == 200 and ok.json()["time_zone"] == "Europe/Warsaw"
    png = io.BytesIO()
    Image.new("RGB", (120, 40), "#1f4e79").save(png, format="PNG")
    logo = client.put(
        "/api/v1/workshop/logo",
        files={"file": ("logo.png", png.getvalue(), "image/png")},
        headers=tenant.admin,
    )
    assert logo.status_code == 200 and logo.json()["has_logo"]
    not_png = client.put(
        "/api/v1/workshop/logo",
        files={"file": ("logo.png", b"GIF89a not a png", "image/png")},
        headers=tenant.admin,
    )
    assert not_png.status_code == 422 and not_png.json()["error"]["code"] == "logo_not_png"

    vin = random_vin()
    answer = _upload(client, tenant, recording_csv(scale=WORN, seed=10), vin)
    r = client.get(
        f"/api/v1/test-sessions/{answer['test_session_id']}/report.pdf", headers=tenant.technician
    )
    assert r.status_code == 200
    assert f'filename="inspection-{vin}-' in r.headers["content-disposition"]
    reader = PdfReader(io.BytesIO(r.content))
    text = " ".join(" ".join(p.extract_text() for p in reader.pages).split())
    assert "Serwis Łódź" in text and "ul. Długa 1" in text and "(Europe/Warsaw)" in text
    assert "Damper worn" in text and "1 / 1" in text
    assert any("/XObject" in p["/Resources"] for p in reader.pages)  # the logo and the plot
