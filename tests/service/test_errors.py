"""Every error is JSON: {"error": {"code", "message", ...}}."""

from __future__ import annotations

from collections.abc import Callable

import httpx
import pytest

from backend.settings import Settings
from tests.service.conftest import Tenant, random_vin, running_server

pytestmark = pytest.mark.xdist_group("errors")


def _assert_error(r: httpx.Response, status: int, code: str) -> dict[str, object]:
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == "application/json"
    error: dict[str, object] = r.json()["error"]
    assert error["code"] == code
    assert isinstance(error["message"], str) and error["message"]
    return error


def test_error_shapes(client: httpx.Client, tenant: Tenant) -> None:
    _assert_error(client.get("/api/v1/vehicles"), 401, "not_authenticated")
    _assert_error(client.get("/api/v1/users", headers=tenant.technician), 403, "admin_required")
    _assert_error(client.get("/api/v1/vehicles/999999", headers=tenant.admin), 404, "not_found")
    _assert_error(client.get("/api/v1/nothing-here", headers=tenant.admin), 404, "not_found")
    _assert_error(client.put("/api/v1/vehicles", headers=tenant.admin), 405, "method_not_allowed")
    vin = random_vin()
    client.post("/api/v1/vehicles", json={"vin": vin}, headers=tenant.admin)
    r = client.post("/api/v1/vehicles", json={"vin": vin.lower()}, headers=tenant.admin)
    _assert_error(r, 409, "duplicate_vin")
    r = client.post("/api/v1/vehicles", json={"vin": "too short", "x": 1}, headers=tenant.admin)
    error = _assert_error(r, 422, "validation_error")
    locations = {tuple(d["loc"]) for d in error["details"]}  # type: ignore[attr-defined]
    assert locations == {("body", "vin"), ("body", "x")}
    r = client.post(
        "/api/v1/vehicles",
        content=b"{not json",
        headers={**tenant.admin, "Content-Type": "application/json"},
    )
    _assert_error(r, 422, "validation_error")
    # 413 has the same shape: see test_limits, which needs a raw socket to send it.


def test_unexpected_errors_are_500_json(make_settings: Callable[..., Settings]) -> None:
    settings = make_settings(worker_threads=0)
    with running_server(settings) as live:

        def broken() -> None:
            raise RuntimeError("a bug")

        live.app.add_api_route("/broken", broken)
        with httpx.Client(base_url=live.url) as http:
            r = http.get("/broken")
    error = _assert_error(r, 500, "internal_error")
    assert "a bug" not in str(error["message"])  # no internals leak to the caller
