"""Uploads of stand recordings over HTTP, and everything read from them afterwards."""

from __future__ import annotations

import gzip
import io
import logging
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import httpx
import pytest
from pypdf import PdfReader
from sqlalchemy import func, select

from backend.storage.models import Analysis, Measurement, TestSession, Vehicle
from backend.storage.repositories import StandKeyRepository
from tests.service.conftest import LiveServer, Tenant, random_vin, wait_for
from tests.service.recordings import empty_plate_csv, recording_csv, without_vehicle_model

pytestmark = pytest.mark.xdist_group("measurements")


def _upload(
    client: httpx.Client,
    headers: dict[str, str],
    data: bytes,
    vin: str,
    name: str = "rl.csv",
    key: str | None = None,
    **form: Any,
) -> httpx.Response:
    h = dict(headers)
    if key:
        h["Idempotency-Key"] = key
    return client.post(
        "/api/v1/measurements",
        files={"file": (name, data, "text/csv")},
        data={"vin": vin, **{k: str(v) for k, v in form.items()}},
        headers=h,
    )


def _count(server: LiveServer, model: type) -> int:
    with server.database.session() as s:
        return int(s.scalar(select(func.count()).select_from(model)) or 0)


def test_stand_upload_is_analysed_and_completed_in_the_background(
    client: httpx.Client, tenant: Tenant
) -> None:
    vin = random_vin()
    csv = without_vehicle_model(recording_csv())
    r = _upload(client, tenant.stand, csv, vin, wheel="RL", odometer_km=81234)
    assert r.status_code == 201, r.text
    body = r.json()
    res = body["result"]
    assert set(body) == {"id", "test_session_id", "vehicle_id", "result", "already_stored"}
    assert body["already_stored"] is False
    assert 60 < res["phi_min_deg"] < 100 and res["grade"] in ("strong", "very_good")
    assert res["simulated"] and res["wheel"] == "RL"
    assert res["friction"]["status"] == "pending"
    job_id = res["friction"]["job_id"]
    job = wait_for(
        lambda: (
            (j := client.get(f"/api/v1/jobs/{job_id}", headers=tenant.stand).json())["status"]
            in ("done", "failed")
            and j
        ),
        timeout=120,
    )
    assert job["status"] == "done", job
    m = client.get(f"/api/v1/measurements/{body['id']}", headers=tenant.stand).json()
    fr = m["result"]["friction"]
    assert fr["status"] == "done" and fr["estimate_n"] is not None
    # The vehicle was created by its first upload; it has no model, so one was identified.
    assert m["result"]["model"]["identified"]
    v = client.get(f"/api/v1/vehicles/{body['vehicle_id']}", headers=tenant.technician).json()
    assert v["vin"] == vin and [p["wheel"] for p in v["history"]] == ["RL"]


def test_retries_store_nothing_twice(
    client: httpx.Client, server: LiveServer, tenant: Tenant
) -> None:
    vin = random_vin()
    data = recording_csv(seed=2)
    first = _upload(client, tenant.technician, data, vin, key="k-1")
    assert first.status_code == 201
    n = _count(server, Measurement)
    again = _upload(client, tenant.technician, data, vin, key="k-1")
    assert again.status_code == 200
    assert again.json()["id"] == first.json()["id"]
    assert again.json()["already_stored"] and not first.json()["already_stored"]
    # The same content for the same vehicle and wheel, without a key, is also a retry.
    same = _upload(client, tenant.technician, data, vin)
    assert same.status_code == 200 and same.json()["id"] == first.json()["id"]
    assert _count(server, Measurement) == n
    other = _upload(client, tenant.technician, recording_csv(seed=3), vin, key="k-1")
    assert other.status_code == 422
    assert other.json()["error"]["code"] == "idempotency_key_reused"
    assert _count(server, Measurement) == n


def test_an_idempotency_key_belongs_to_the_stand_or_user_that_sent_it(
    client: httpx.Client, server: LiveServer, tenant: Tenant
) -> None:
    with server.database.session() as s:
        _, _, key = StandKeyRepository(s, tenant.workshop_id).issue("stand-2")
        s.commit()
    stand_2 = {"X-API-Key": key}
    vin, data = random_vin(), recording_csv(seed=21)
    first = _upload(client, tenant.stand, data, vin, key="k-shared")
    assert first.status_code == 201, first.text
    # Stand 2 sends stand 1's key with stand 1's file: its own upload, not stand 1's answer.
    copied = _upload(client, stand_2, data, vin, key="k-shared")
    assert copied.status_code == 201, copied.text
    assert copied.json()["id"] != first.json()["id"] and not copied.json()["already_stored"]
    mid = copied.json()["id"]
    assert client.get(f"/api/v1/measurements/{mid}", headers=stand_2).status_code == 200
    # Each stand's retry still finds its own upload.
    for headers, answer in ((tenant.stand, first), (stand_2, copied)):
        again = _upload(client, headers, data, vin, key="k-shared")
        assert again.status_code == 200 and again.json()["id"] == answer.json()["id"]
    # A user's key of the same text is the user's: another file is no conflict.
    mine = _upload(client, tenant.technician, recording_csv(seed=22), vin, key="k-shared")
    assert mine.status_code == 201, mine.text


def test_simultaneous_retries_of_a_new_vehicle_store_one_measurement(
    server: LiveServer, tenant: Tenant
) -> None:
    # A stand that times out and retries at once: the same file for a VIN the workshop
    # does not know yet, six times in parallel, with and without an idempotency key.
    vin = random_vin()
    data = recording_csv(seed=5)
    before = _count(server, Measurement)

    def send(n: int) -> httpx.Response:
        with httpx.Client(base_url=server.url, timeout=60) as c:
            return _upload(c, tenant.stand, data, vin, key="k-sim" if n % 2 else None)

    with ThreadPoolExecutor(6) as pool:
        answers = list(pool.map(send, range(6)))
    assert sorted(r.status_code for r in answers) == [200] * 5 + [201], [a.text for a in answers]
    assert len({r.json()["id"] for r in answers}) == 1
    assert _count(server, Measurement) == before + 1
    with server.database.session() as s:
        vehicles = s.scalar(select(func.count()).select_from(Vehicle).where(Vehicle.vin == vin))
    assert vehicles == 1


def test_bad_recordings_are_rejected_with_the_structured_error_and_store_nothing(
    client: httpx.Client, server: LiveServer, tenant: Tenant
) -> None:
    before = (_count(server, Measurement), _count(server, TestSession))
    lines = recording_csv().decode().split("\n")
    header = next(i for i, line in enumerate(lines) if line.startswith("time_s"))
    lines[header + 5] = lines[header + 5].replace(",", ",abc", 1)
    r = _upload(client, tenant.stand, "\n".join(lines).encode(), random_vin())
    assert r.status_code == 422
    err = r.json()["error"]
    assert err["code"] == "invalid_recording"
    assert err["detail"]["code"] == "non_numeric" and err["detail"]["line"] == header + 6
    r = _upload(client, tenant.stand, recording_csv(), random_vin(), wheel="FR")
    assert r.status_code == 422 and r.json()["error"]["code"] == "wheel_mismatch"
    r = _upload(client, tenant.stand, b"\x00\xff garbage", random_vin())
    assert r.status_code == 422 and r.json()["error"]["detail"]["code"] == "not_text"
    assert (_count(server, Measurement), _count(server, TestSession)) == before


def test_wheels_of_one_visit_form_one_session_with_axle_criteria(
    client: httpx.Client, tenant: Tenant
) -> None:
    vin = random_vin()
    left = _upload(client, tenant.technician, recording_csv(wheel="RL", seed=4), vin)
    right = _upload(client, tenant.technician, recording_csv(scale=0.12, wheel="RR", seed=5), vin)
    assert left.status_code == right.status_code == 201
    sid = left.json()["test_session_id"]
    assert right.json()["test_session_id"] == sid
    view = client.get(f"/api/v1/test-sessions/{sid}", headers=tenant.technician).json()
    assert sorted(m["wheel"] for m in view["measurements"]) == ["RL", "RR"]
    (rear,) = view["axles"]
    assert rear["axle"] == "rear" and rear["relative"]["passed"] is False
    assert rear["relative"]["phi_min_pct"] > 30  # a worn right damper
    assert view["simulated"] is True
    pdf = client.get(f"/api/v1/test-sessions/{sid}/report.pdf", headers=tenant.technician)
    assert pdf.status_code == 200 and pdf.headers["content-type"] == "application/pdf"
    text = "\n".join(p.extract_text() for p in PdfReader(io.BytesIO(pdf.content)).pages)
    assert vin in text and f"{left.json()['result']['phi_min_deg']:.1f}°" in text
    assert "SIMULATED TEST" in text


def test_raw_recording_comes_back_byte_for_byte(
    client: httpx.Client, server: LiveServer, tenant: Tenant
) -> None:
    data = gzip.compress(recording_csv(seed=6))
    r = _upload(client, tenant.stand, data, random_vin(), name="rl.csv.gz")
    assert r.status_code == 201, r.text
    raw = client.get(f"/api/v1/measurements/{r.json()['id']}/recording", headers=tenant.stand)
    assert raw.status_code == 200 and raw.content == data
    with server.database.session() as s:
        stored = s.get(Measurement, r.json()["id"]).recording_gz
    # Kept as it came, in gzip's stored blocks (a header, a trailer and 5 bytes a block):
    # a compressed file is not compressed again.
    assert gzip.decompress(stored) == data
    assert len(stored) - len(data) < 64 + len(data) // 1000


def test_stand_keys_read_only_what_their_stand_uploaded(
    client: httpx.Client, tenant: Tenant, other_tenant: Tenant
) -> None:
    by_user = _upload(client, tenant.technician, recording_csv(seed=7), random_vin())
    mid = by_user.json()["id"]
    assert client.get(f"/api/v1/measurements/{mid}", headers=tenant.technician).status_code == 200
    assert client.get(f"/api/v1/measurements/{mid}", headers=tenant.stand).status_code == 404
    sid = by_user.json()["test_session_id"]
    assert client.get(f"/api/v1/test-sessions/{sid}", headers=tenant.stand).status_code == 403
    for path in (
        f"/api/v1/measurements/{mid}",
        f"/api/v1/measurements/{mid}/recording",
        f"/api/v1/test-sessions/{sid}",
        f"/api/v1/test-sessions/{sid}/report.pdf",
    ):
        assert client.get(path, headers=other_tenant.technician).status_code == 404, path
    # Another workshop's session cannot be joined either.
    r = _upload(
        client, other_tenant.technician, recording_csv(seed=8), random_vin(), test_session_id=sid
    )
    assert r.status_code == 404


def test_reanalysis_keeps_the_old_result(
    client: httpx.Client, server: LiveServer, tenant: Tenant
) -> None:
    r = _upload(client, tenant.technician, recording_csv(seed=9), random_vin())
    mid = r.json()["id"]
    upload_job = r.json()["result"]["friction"]["job_id"]
    wait_for(
        lambda: (
            client.get(f"/api/v1/jobs/{upload_job}", headers=tenant.technician).json()["status"]
            == "done"
        ),
        timeout=120,
    )
    job = client.post(f"/api/v1/measurements/{mid}/reanalyze", headers=tenant.technician)
    assert job.status_code == 202
    wait_for(
        lambda: (
            client.get(f"/api/v1/jobs/{job.json()['id']}", headers=tenant.technician).json()[
                "status"
            ]
            == "done"
        ),
        timeout=120,
    )
    m = client.get(f"/api/v1/measurements/{mid}", headers=tenant.technician).json()
    assert len(m["analyses"]) == 2 and [a["is_current"] for a in m["analyses"]] == [False, True]
    with server.database.session() as s:
        n = s.scalar(
            select(func.count()).select_from(Analysis).where(Analysis.measurement_id == mid)
        )
    assert n == 2


def test_simulation_endpoint_runs_the_engine_and_can_store(
    client: httpx.Client, tenant: Tenant
) -> None:
    r = client.post(
        "/api/v1/simulations",
        json={"vehicle_model": "opel-astra-van-rear", "setting": 16, "seed": 1},
        headers=tenant.technician,
    )
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["stored"] is None and body["simulation"]["theta1"] == pytest.approx(0.242)
    assert body["result"]["simulated"] and body["result"]["friction"]["status"] == "done"
    vin = random_vin()
    r = client.post(
        "/api/v1/simulations",
        json={"vehicle_model": "opel-agila-rear", "damper_scale": 0.3, "store": {"vin": vin}},
        headers=tenant.technician,
    )
    stored = r.json()["stored"]
    m = client.get(f"/api/v1/measurements/{stored['id']}", headers=tenant.technician).json()
    assert m["simulated"] is True
    bad = client.post(
        "/api/v1/simulations",
        json={"vehicle_model": "opel-agila-rear", "setting": 99},
        headers=tenant.technician,
    )
    assert bad.status_code == 422 and bad.json()["error"]["code"] == "invalid_simulation"
    assert (
        client.post(
            "/api/v1/simulations", json={"vehicle_model": "x"}, headers=tenant.stand
        ).status_code
        == 403
    )


def test_calibration_endpoint(client: httpx.Client, tenant: Tenant) -> None:
    r = client.get(
        "/api/v1/vehicle-models/opel-agila-rear/calibration",
        params={"model": "linear"},
        headers=tenant.technician,
    )
    assert r.status_code == 200
    doc = r.json()
    assert doc["vehicle"] == "opel-agila-rear" and doc["model"] == "linear"
    assert {"30", "60", "90"} == set(doc["theta1_at_phi_min_deg"])
    assert (
        client.get("/api/v1/vehicle-models/nope/calibration", headers=tenant.technician).status_code
        == 404
    )


def test_stand_self_test_is_stored_and_used_for_uploads_without_plate_mass(
    client: httpx.Client, tenant: Tenant, caplog: pytest.LogCaptureFixture
) -> None:
    def self_test(headers: dict[str, str]) -> httpx.Response:
        return client.post(
            "/api/v1/stands/stand-9/self-test",
            files={"file": ("empty.csv", empty_plate_csv(), "text/csv")},
            headers=headers,
        )

    # It changes every later result of the stand: admins only, with a trail.
    assert self_test(tenant.technician).status_code == 403
    with caplog.at_level(logging.INFO, logger="shocklab.audit"):
        r = self_test(tenant.admin)
    assert r.status_code == 200, r.text
    assert f"calibrated by user {tenant.admin_id}" in caplog.text
    stand = r.json()["stand"]
    assert stand["plate_mass_kg"] == pytest.approx(16.0, abs=0.3)
    assert stand["force_delay_s"] == pytest.approx(0.001, abs=1e-4)
    listed = client.get("/api/v1/stands", headers=tenant.technician).json()
    assert any(s["name"] == "stand-9" for s in listed)


def test_replay_opens_only_with_a_valid_signed_link(
    client: httpx.Client, server: LiveServer, tenant: Tenant, other_tenant: Tenant
) -> None:
    from datetime import timedelta

    from backend.api.tokens import issue_replay_token

    r = _upload(client, tenant.stand, recording_csv(seed=10), random_vin())
    mid = r.json()["id"]
    assert (
        client.post(
            f"/api/v1/measurements/{mid}/replay-token", headers=other_tenant.technician
        ).status_code
        == 404
    )
    link = client.post(f"/api/v1/measurements/{mid}/replay-token", headers=tenant.stand)
    assert link.status_code == 200
    url = link.json()["url"]
    page = client.get(url)
    assert page.status_code == 200 and "__VISER_EMBED_DATA__" in page.text
    assert "frame-ancestors 'self'" in page.headers["content-security-policy"]
    assert client.get("/replay/not-a-token").json()["error"]["code"] == "invalid_replay_link"
    expired = issue_replay_token(
        server.app.state.signing_key, tenant.workshop_id, mid, timedelta(seconds=-1)
    )
    r = client.get(f"/replay/{expired}")
    assert r.status_code == 401 and r.json()["error"]["code"] == "replay_link_expired"
    # A user token is not a replay link.
    bearer = tenant.technician["Authorization"].split()[1]
    assert client.get(f"/replay/{bearer}").status_code == 401
