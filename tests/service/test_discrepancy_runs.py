"""Discrepancy runs over HTTP: a background job per run, results stored per vehicle."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import httpx
import pytest

from models.macpherson import MacPhersonCorner
from models.platform import simulate_platform_test
from models.recording import to_csv
from models.simulate import SensorOptions
from models.vehicle import MacPhersonVehicle, VehicleModel, load_macpherson, load_vehicle_file
from tests.service.conftest import (
    LiveServer,
    Tenant,
    random_vin,
    wait_for,
)
from tests.service.recordings import recording_csv, without_vehicle_model

pytestmark = pytest.mark.xdist_group("discrepancy")

ASTRA = "opel-astra-van-rear"
# The base lacks the friction the simulated car has (the Astra's table 40 N).
BASE = {"model": "nonlinear", "without": ["sliding_friction"]}


def _own_models(server: LiveServer, tenant: Tenant) -> Path:
    """Where the server saves the enlarged models of this tenant's workshop."""
    own = server.app.state.settings.model_library(tenant.workshop_id).own
    assert own is not None
    return own


def _vehicle(client: httpx.Client, tenant: Tenant, model: str | None = ASTRA) -> str:
    vin = random_vin()
    r = client.post(
        "/api/v1/vehicles",
        json={"vin": vin, "vehicle_model_name": model},
        headers=tenant.technician,
    )
    assert r.status_code == 201, r.text
    return vin


def _upload_file(client: httpx.Client, tenant: Tenant, vin: str, data: bytes) -> int:
    r = client.post(
        "/api/v1/measurements",
        files={"file": ("wheel.csv", data, "text/csv")},
        data={"vin": vin},
        headers=tenant.technician,
    )
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def _upload(client: httpx.Client, tenant: Tenant, vin: str, scale: float, seed: int) -> int:
    return _upload_file(client, tenant, vin, recording_csv(vehicle=ASTRA, scale=scale, seed=seed))


def _start_run(
    client: httpx.Client, tenant: Tenant, ids: list[int], base: dict[str, Any] = BASE
) -> httpx.Response:
    return client.post(
        "/api/v1/discrepancy-runs",
        json={"measurement_ids": ids, "base": base},
        headers=tenant.technician,
    )


def _finished(client: httpx.Client, tenant: Tenant, run_id: int) -> dict[str, Any]:
    def check() -> dict[str, Any] | None:
        run = client.get(f"/api/v1/discrepancy-runs/{run_id}", headers=tenant.technician).json()
        return run if run["status"] in ("done", "failed") else None

    run: dict[str, Any] = wait_for(check, timeout=240, interval=0.2)
    return run


def test_a_run_names_the_hidden_effect_and_saves_the_enlarged_model_for_its_workshop(
    server: LiveServer, client: httpx.Client, tenant: Tenant, other_tenant: Tenant
) -> None:
    vin = _vehicle(client, tenant)
    ids = [_upload(client, tenant, vin, 0.3, 31), _upload(client, tenant, vin, 0.5, 32)]
    r = client.post(
        "/api/v1/discrepancy-runs",
        json={"measurement_ids": ids, "base": BASE},
        headers=tenant.technician,
    )
    assert r.status_code == 202, r.text
    created = r.json()
    assert created["status"] in ("queued", "running") and created["job_id"]
    assert created["request"] == {"measurement_ids": ids, "base": BASE}
    seen: list[float] = []

    def progressed() -> bool:
        run = client.get(f"/api/v1/discrepancy-runs/{created['id']}", headers=tenant.technician)
        seen.append(run.json()["progress"])
        return run.json()["status"] in ("done", "failed")

    wait_for(progressed, timeout=240, interval=0.1)
    run = _finished(client, tenant, created["id"])
    assert run["status"] == "done", run["error"]
    assert seen == sorted(seen) and run["progress"] == 1.0
    res = run["result"]
    assert res["named_effects"] == ["sliding_friction"]
    assert res["steps"][0]["effect"] == "sliding_friction"
    assert abs(res["parameters"]["ats1_n"]["value"] - 40.0) < 8.0
    assert res["gap_reduction_pct"] >= 70
    assert res["recordings"] == [f"measurement {i} (RL)" for i in ids]
    name = f"{ASTRA}-discrepancy-{created['id']}"
    assert res["saved_model"] == name
    assert res["saved_model_path"] is None  # the workshop sees the name, never a server path
    # No SHOCKLAB_MODELS_DIR needed: the model is saved among the workshop's own.
    assert server.app.state.settings.models_dir is None
    saved = load_vehicle_file(_own_models(server, tenant) / f"{name}.toml")
    assert isinstance(saved, VehicleModel) and saved.lineage is not None
    assert saved.lineage.base == ASTRA and saved.lineage.effects_added == ("sliding_friction",)
    assert saved.nonlinear.ats1_n == pytest.approx(res["parameters"]["ats1_n"]["value"], rel=1e-4)
    # Stored with the vehicle: listed under it.
    vehicle_id = run["vehicle_id"]
    listed = client.get(
        "/api/v1/discrepancy-runs", params={"vehicle_id": vehicle_id}, headers=tenant.technician
    )
    assert [x["id"] for x in listed.json()] == [created["id"]]

    # The workshop's own model: it lists and assigns it, another workshop does neither.
    def names(t: Tenant) -> list[str]:
        return [
            m["name"] for m in client.get("/api/v1/vehicle-models", headers=t.technician).json()
        ]

    assert name in names(tenant) and name not in names(other_tenant)
    for t, status in ((tenant, 201), (other_tenant, 422)):
        r = client.post(
            "/api/v1/vehicles",
            json={"vin": random_vin(), "vehicle_model_name": name},
            headers=t.technician,
        )
        assert r.status_code == status, r.text


def test_runs_are_refused_unless_the_measurements_are_of_one_modelled_vehicle(
    client: httpx.Client, tenant: Tenant, other_tenant: Tenant
) -> None:
    a = _upload(client, tenant, _vehicle(client, tenant), 0.3, 33)
    b = _upload(client, tenant, _vehicle(client, tenant), 0.3, 34)
    # A car without a model, whose file does not name one either (else it would take it).
    bare = _upload_file(
        client,
        tenant,
        _vehicle(client, tenant, None),
        without_vehicle_model(recording_csv(vehicle=ASTRA, scale=0.3, seed=35)),
    )

    def post(
        headers: dict[str, str], ids: list[int], base: dict[str, Any] = BASE
    ) -> httpx.Response:
        return client.post(
            "/api/v1/discrepancy-runs", json={"measurement_ids": ids, "base": base}, headers=headers
        )

    r = post(tenant.technician, [a, b])
    assert r.status_code == 422 and r.json()["error"]["code"] == "several_vehicles"
    r = post(tenant.technician, [bare])
    assert r.status_code == 422 and r.json()["error"]["code"] == "no_vehicle_model"
    r = post(tenant.technician, [a], {"model": "nonlinear", "without": ["plate_inertia"]})
    assert r.status_code == 422 and r.json()["error"]["code"] == "invalid_base"
    r = post(tenant.technician, [a], {"model": "quadratic"})
    assert r.status_code == 422
    # Another workshop's measurements do not exist for this caller; stands may not start runs.
    assert post(other_tenant.technician, [a]).status_code == 404
    assert post(tenant.stand, [a]).status_code == 403
    run = post(tenant.technician, [a]).json()
    assert (
        client.get(f"/api/v1/discrepancy-runs/{run['id']}", headers=other_tenant.technician)
    ).status_code == 404


AX = "citroen-ax-front"
LATERAL_BASE = {"model": "nonlinear"}  # a MacPherson model's base is its good condition


def _lateral_csv(condition: str, seed: int) -> bytes:
    """A mixed-mode platform test of the AX front-left corner in a named condition."""
    corner = MacPhersonCorner.from_vehicle(load_macpherson(AX), condition)
    rec, _ = simulate_platform_test(corner, SensorOptions(seed=seed, wheel="FL"))
    return to_csv(rec).encode()


def test_a_lateral_run_names_the_joint_with_play(
    server: LiveServer, client: httpx.Client, tenant: Tenant
) -> None:
    vin = _vehicle(client, tenant, AX)
    mid = _upload_file(client, tenant, vin, _lateral_csv("ball_joint_backlash", 41))
    r = _start_run(client, tenant, [mid], LATERAL_BASE)
    assert r.status_code == 202, r.text
    run = _finished(client, tenant, r.json()["id"])
    assert run["status"] == "done", run["error"]
    res = run["result"]
    assert res["named_effects"] == ["joint_backlash"]
    # The preset's play is 1 mm (models/data/citroen-ax-front.toml).
    assert res["parameters"]["ball_joint_gap_mm"]["value"] == pytest.approx(1.0, abs=0.1)
    saved = load_vehicle_file(_own_models(server, tenant) / f"{res['saved_model']}.toml")
    assert isinstance(saved, MacPhersonVehicle)


def test_a_joint_play_model_needs_lateral_recordings(client: httpx.Client, tenant: Tenant) -> None:
    vin = _vehicle(client, tenant, AX)
    mid = _upload_file(client, tenant, vin, recording_csv(wheel="FL", seed=42))
    r = _start_run(client, tenant, [mid], LATERAL_BASE)
    assert r.status_code == 422
    error = r.json()["error"]
    assert error["code"] == "no_lateral_channel" and "lateral_force_N" in error["message"]
    found = client.get("/api/v1/vehicles", params={"q": vin}, headers=tenant.technician).json()
    listed = client.get(
        "/api/v1/discrepancy-runs",
        params={"vehicle_id": found["items"][0]["id"]},
        headers=tenant.technician,
    )
    assert listed.json() == []


def test_a_run_fetched_in_german_has_german_sentences_and_the_same_codes(
    client: httpx.Client, tenant: Tenant
) -> None:
    vin = _vehicle(client, tenant)
    ids = [_upload(client, tenant, vin, 0.3, 41), _upload(client, tenant, vin, 0.5, 42)]
    r = _start_run(client, tenant, ids)
    assert r.status_code == 202, r.text
    run_id = r.json()["id"]
    english = _finished(client, tenant, run_id)
    assert english["status"] == "done", english["error"]
    german = client.get(
        f"/api/v1/discrepancy-runs/{run_id}",
        headers={**tenant.technician, "Accept-Language": "de"},
    )
    assert german.headers["content-language"] == "de"
    listed = client.get(
        "/api/v1/discrepancy-runs",
        params={"vehicle_id": english["vehicle_id"]},
        headers={**tenant.technician, "Accept-Language": "pl"},
    ).json()
    en, de, pl = english["result"], german.json()["result"], listed[0]["result"]

    def codes(res: dict[str, Any]) -> Any:
        return (
            res["verdict"],
            res["stop_reason"],
            res["named_effects"],
            [s["effect"] for s in res["steps"]],
            [(w["feature"], w["f_lo_hz"], w["difference"]) for w in res["where"]],
            res["message_template"],
            res["message_params"],
            res["gap_after"],
        )

    assert codes(de) == codes(en) == codes(pl)
    assert en["named_effects"] == ["sliding_friction"]
    # English is the sentence it always was; German and Polish say it in their words, the
    # effect's code kept.
    assert en["message"].startswith("missing: sliding_friction; ")
    assert de["message"].startswith("fehlt: sliding_friction; ")
    assert pl["message"].startswith("brakuje: sliding_friction; ")
    assert en["where"], "the base without friction misses the recordings somewhere"
    for e, d in zip(en["where"], de["where"], strict=True):
        assert "model" in e["message"] and "Modell" in d["message"]
        assert d["message"] != e["message"]
        assert d["template"] == e["template"] and d["params"] == e["params"]
    assert de["saved_model_reason"] is None and de["saved_model"] == en["saved_model"]
