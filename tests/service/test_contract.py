"""The API's typed contract: the grading scheme it serves and the schema of every JSON answer."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import httpx
import pytest
from pydantic import ValidationError

from backend.diagnostics.grading import grade_phi_min
from backend.services.view_models import JobOut, OtherJob, ReanalysisJob
from tests.service.conftest import LiveServer, Tenant, random_vin
from tests.service.recordings import recording_csv

pytestmark = pytest.mark.xdist_group("contract")


@pytest.fixture(scope="module")
def settings_overrides() -> dict[str, Any]:
    """No worker: these tests read what an upload stores, not what its job adds."""
    return {"worker_threads": 0}


FIXTURE = Path(__file__).parents[2] / "frontend" / "tests" / "fixtures" / "grading.json"


def test_grading_scheme_is_public_and_is_the_phase_angle_scheme(client: httpx.Client) -> None:
    r = client.get("/api/v1/grading")
    assert r.status_code == 200, r.text
    scheme = r.json()
    # domain.md section 6: Phi_min < 30 fail, 30-60 acceptable, 60-90 strong, >= 90 very good.
    assert [(b["grade"], b["from_deg"], b["to_deg"]) for b in scheme["grades"]] == [
        ("fail", None, 30.0),
        ("acceptable", 30.0, 60.0),
        ("strong", 60.0, 90.0),
        ("very_good", 90.0, None),
    ]
    assert scheme["grades"][0]["words"] == "Fail: damping insufficient"
    # EGEA SPECSUS2018 for phase-shift testers: Phi_min >= 35 deg in 6-18 Hz, D <= 30/30/35 %.
    egea = scheme["egea"]
    assert egea["phi_min_threshold_deg"] == 35.0 and egea["band_hz"] == [6.0, 18.0]
    assert (
        egea["max_relative_phi_min_pct"],
        egea["max_relative_rfa_max_pct"],
        egea["max_relative_rigidity_pct"],
    ) == (30.0, 30.0, 35.0)


def test_bands_grade_as_the_results_do(client: httpx.Client) -> None:
    """A value on a boundary belongs to the band above, as in every stored result."""
    for band in client.get("/api/v1/grading").json()["grades"]:
        if band["from_deg"] is not None:
            assert grade_phi_min(band["from_deg"]) == band["grade"]
            assert grade_phi_min(band["from_deg"] - 1e-9) != band["grade"]


def test_the_dashboards_test_fixture_is_the_served_scheme(client: httpx.Client) -> None:
    assert json.loads(FIXTURE.read_text(encoding="utf-8")) == client.get("/api/v1/grading").json()


def _loose(schema: Any, path: str = "") -> list[str]:
    """Places in a JSON schema that allow any object (an untyped dict)."""
    found: list[str] = []
    if isinstance(schema, dict):
        untyped_object = schema.get("type") == "object" and not (
            "properties" in schema or "additionalProperties" in schema
        )
        if schema.get("additionalProperties") is True or untyped_object:
            found.append(path)
        for key, value in schema.items():
            found += _loose(value, f"{path}/{key}")
    elif isinstance(schema, list):
        for i, value in enumerate(schema):
            found += _loose(value, f"{path}[{i}]")
    return found


def test_every_json_answer_has_a_typed_schema(server: LiveServer) -> None:
    doc = server.app.openapi()
    untyped = []
    for path, operations in doc["paths"].items():
        for method, op in operations.items():
            for status, answer in op["responses"].items():
                if not status.startswith("2") or status == "204":
                    continue
                content = answer.get("content", {})
                if "application/json" not in content:
                    continue  # files, PDFs and pages
                if not content["application/json"].get("schema"):
                    untyped.append(f"{method.upper()} {path} {status}")
    assert untyped == []
    # Error bodies may carry extra fields (ErrorDetail); every other schema is typed throughout.
    schemas = {k: v for k, v in doc["components"]["schemas"].items() if k != "ErrorDetail"}
    assert _loose(schemas) == []


def test_operation_ids_are_the_endpoint_names(server: LiveServer) -> None:
    """Stable ids for the generated client: the route functions' names, unique."""
    ids = [
        op["operationId"] for ops in server.app.openapi()["paths"].values() for op in ops.values()
    ]
    assert len(ids) == len(set(ids))
    assert {"get_test_session", "get_measurement", "get_job", "get_grading", "simulate"} <= set(ids)


def test_session_view_names_the_newest_measurement_of_each_wheel(
    client: httpx.Client, tenant: Tenant
) -> None:
    vin = random_vin()

    def upload(wheel: str, seed: int, **form: Any) -> dict[str, Any]:
        r = client.post(
            "/api/v1/measurements",
            files={"file": (f"{wheel}.csv", recording_csv(wheel=wheel, seed=seed), "text/csv")},
            data={"vin": vin, **{k: str(v) for k, v in form.items()}},
            headers=tenant.technician,
        )
        assert r.status_code == 201, r.text
        body: dict[str, Any] = r.json()
        return body

    first = upload("RL", 1)
    session_id = first["test_session_id"]
    retest = upload("RL", 2, test_session_id=session_id)
    right = upload("RR", 3, test_session_id=session_id)
    view = client.get(f"/api/v1/test-sessions/{session_id}", headers=tenant.technician).json()
    assert len(view["measurements"]) == 3
    assert view["latest_per_wheel"] == {"RL": retest["id"], "RR": right["id"]}
    (rear,) = view["axles"]
    assert (rear["left_measurement_id"], rear["right_measurement_id"]) == (
        retest["id"],
        right["id"],
    )


def _job(kind: str, result: dict[str, Any] | None) -> dict[str, Any]:
    return {
        "id": 1,
        "kind": kind,
        "status": "done",
        "progress": 1.0,
        "message": None,
        "error": None,
        "result": result,
        "attempts": 1,
        "created_at": "2026-12-17T05:00:00Z",
        "started_at": None,
        "finished_at": None,
    }


def test_a_jobs_result_is_typed_by_its_kind() -> None:
    job = JobOut.model_validate(_job("reanalysis", {"measurement_id": 3, "analysis_id": 9}))
    assert isinstance(job.root, ReanalysisJob) and job.root.result is not None
    assert job.root.result.analysis_id == 9
    with pytest.raises(ValidationError):
        JobOut.model_validate(_job("reanalysis", {"run_id": 3}))
    # Kinds outside the contract (tests, extensions) still answer, their result as JSON.
    other = JobOut.model_validate(_job("test.echo", {"echo": [1, "a"]}))
    assert isinstance(other.root, OtherJob) and other.root.result == {"echo": [1, "a"]}
