"""Sign-in and authorisation: tokens, roles, stand keys on user endpoints."""

from __future__ import annotations

from datetime import timedelta

import httpx
import jwt
import pytest

from backend.api.tokens import issue_token
from tests.service.conftest import PASSWORD, LiveServer, Tenant, make_tenant

pytestmark = pytest.mark.xdist_group("auth")


def _error(r: httpx.Response, status: int) -> str:
    assert r.status_code == status, r.text
    code: str = r.json()["error"]["code"]
    return code


def test_password_sign_in_gives_a_working_token(client: httpx.Client, tenant: Tenant) -> None:
    r = client.post(
        "/api/v1/auth/token", data={"username": tenant.technician_email, "password": PASSWORD}
    )
    assert r.status_code == 200
    body = r.json()
    assert body["token_type"] == "bearer" and body["expires_in"] > 0
    headers = {"Authorization": f"Bearer {body['access_token']}"}
    assert client.get("/api/v1/vehicles", headers=headers).status_code == 200


@pytest.mark.parametrize(
    ("username", "password"),
    [("tech@nowhere.test", PASSWORD), (None, "wrong password")],
)
def test_bad_credentials_are_401(
    client: httpx.Client, tenant: Tenant, username: str | None, password: str
) -> None:
    form = {"username": username or tenant.technician_email, "password": password}
    r = client.post("/api/v1/auth/token", data=form)
    assert _error(r, 401) == "invalid_credentials"
    assert r.headers["WWW-Authenticate"] == "Bearer"


def test_missing_expired_forged_tokens_are_401(
    client: httpx.Client, server: LiveServer, tenant: Tenant
) -> None:
    assert _error(client.get("/api/v1/vehicles"), 401) == "not_authenticated"
    key = server.app.state.signing_key
    expired = issue_token(key, tenant.technician_id, tenant.workshop_id, timedelta(seconds=-1))
    r = client.get("/api/v1/vehicles", headers={"Authorization": f"Bearer {expired}"})
    assert _error(r, 401) == "token_expired"
    forged = issue_token(
        "not-the-signing-key-of-this-server-0123",
        tenant.technician_id,
        tenant.workshop_id,
        timedelta(1),
    )
    r = client.get("/api/v1/vehicles", headers={"Authorization": f"Bearer {forged}"})
    assert _error(r, 401) == "invalid_token"
    unsigned = jwt.encode({"sub": str(tenant.admin_id), "wid": tenant.workshop_id}, key)
    r = client.get("/api/v1/vehicles", headers={"Authorization": f"Bearer {unsigned}"})
    assert _error(r, 401) == "invalid_token"  # no expiry: refused
    r = client.get("/api/v1/vehicles", headers={"X-API-Key": "slk_not-a-real-key-at-all"})
    assert _error(r, 401) == "invalid_api_key"


def test_a_token_for_another_workshop_finds_no_user(
    client: httpx.Client, server: LiveServer, tenant: Tenant, other_tenant: Tenant
) -> None:
    key = server.app.state.signing_key
    crossed = issue_token(key, tenant.admin_id, other_tenant.workshop_id, timedelta(minutes=5))
    r = client.get("/api/v1/users", headers={"Authorization": f"Bearer {crossed}"})
    assert _error(r, 401) == "invalid_token"


def test_wrong_role_is_403(client: httpx.Client, tenant: Tenant) -> None:
    assert _error(client.get("/api/v1/users", headers=tenant.technician), 403) == "admin_required"
    r = client.post("/api/v1/stand-keys", json={"stand": "s2"}, headers=tenant.technician)
    assert _error(r, 403) == "admin_required"
    r = client.delete("/api/v1/vehicles/1", headers=tenant.technician)
    assert _error(r, 403) == "admin_required"
    # A stand key only uploads and reads its uploads: user endpoints are closed to it.
    assert _error(client.get("/api/v1/vehicles", headers=tenant.stand), 403) == "user_required"
    assert _error(client.get("/api/v1/users", headers=tenant.stand), 403) == "user_required"


def test_revoked_user_is_locked_out_at_once(client: httpx.Client, server: LiveServer) -> None:
    shop = make_tenant(server)
    assert client.get("/api/v1/vehicles", headers=shop.technician).status_code == 200
    r = client.post(f"/api/v1/users/{shop.technician_id}/revoke", headers=shop.admin)
    assert r.status_code == 200 and r.json()["disabled_at"] is not None
    assert _error(client.get("/api/v1/vehicles", headers=shop.technician), 401) == "invalid_token"
    form = {"username": shop.technician_email, "password": PASSWORD}
    assert _error(client.post("/api/v1/auth/token", data=form), 401) == "invalid_credentials"
    r = client.post(f"/api/v1/users/{shop.admin_id}/revoke", headers=shop.admin)
    assert _error(r, 409) == "cannot_revoke_self"


def test_admin_manages_users(client: httpx.Client, tenant: Tenant) -> None:
    new = {"email": "New.Person@Example.test", "password": "long enough pw", "role": "admin"}
    r = client.post("/api/v1/users", json=new, headers=tenant.admin)
    assert r.status_code == 201
    created = r.json()
    assert created["email"] == "new.person@example.test" and created["role"] == "admin"
    assert "password" not in r.text and "hash" not in r.text
    assert _error(client.post("/api/v1/users", json=new, headers=tenant.admin), 409) == (
        "duplicate_email"
    )
    short = {**new, "email": "x@example.test", "password": "short"}
    assert _error(client.post("/api/v1/users", json=short, headers=tenant.admin), 422) == (
        "validation_error"
    )
    listed = client.get("/api/v1/users", headers=tenant.admin).json()
    assert created["id"] in {u["id"] for u in listed}
    form = {"username": new["email"], "password": new["password"]}
    assert client.post("/api/v1/auth/token", data=form).status_code == 200
