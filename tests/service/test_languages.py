"""The language of the answers: the workshop's default, a user's choice, Accept-Language."""

from __future__ import annotations

import httpx

from tests.service.conftest import Tenant, make_tenant


def test_a_new_workshop_speaks_english_until_its_admin_chooses_another_language(
    client: httpx.Client, server
) -> None:
    tenant = make_tenant(server)
    got = client.get("/api/v1/workshop", headers=tenant.technician)
    assert got.json()["language"] == "en" and got.headers["content-language"] == "en"
    refused = client.patch("/api/v1/workshop", json={"language": "de"}, headers=tenant.technician)
    assert refused.status_code == 403
    changed = client.patch("/api/v1/workshop", json={"language": "de"}, headers=tenant.admin)
    assert changed.status_code == 200 and changed.json()["language"] == "de"
    # The workshop's default speaks for every user without a choice of their own.
    again = client.get("/api/v1/account", headers=tenant.technician)
    assert again.json()["language"] is None and again.headers["content-language"] == "de"


def test_a_language_the_product_does_not_speak_is_refused_and_changes_nothing(
    client: httpx.Client, tenant: Tenant
) -> None:
    before = client.get("/api/v1/workshop", headers=tenant.admin).json()["language"]
    for body in ({"language": "fr"}, {"language": "DE"}, {"language": ""}):
        answer = client.patch("/api/v1/workshop", json=body, headers=tenant.admin)
        assert answer.status_code == 422, body
        assert client.patch("/api/v1/account", json=body, headers=tenant.admin).status_code == 422
    assert client.get("/api/v1/workshop", headers=tenant.admin).json()["language"] == before


def test_the_users_choice_beats_the_workshops_and_an_explicit_header_beats_both(
    client: httpx.Client, server
) -> None:
    tenant = make_tenant(server)
    client.patch("/api/v1/workshop", json={"language": "de"}, headers=tenant.admin)
    mine = client.patch("/api/v1/account", json={"language": "pl"}, headers=tenant.technician)
    assert mine.status_code == 200 and mine.json()["language"] == "pl"
    assert (
        client.get("/api/v1/vehicles", headers=tenant.technician).headers["content-language"]
        == "pl"
    )
    assert client.get("/api/v1/vehicles", headers=tenant.admin).headers["content-language"] == "de"
    header = {**tenant.technician, "Accept-Language": "en-GB,en;q=0.9"}
    answer = client.get("/api/v1/vehicles", headers=header)
    assert answer.headers["content-language"] == "en"
    assert "Accept-Language" in answer.headers["vary"]
    # A header naming only languages the product does not speak leaves the user's choice.
    french = {**tenant.technician, "Accept-Language": "fr-FR,fr;q=0.9"}
    assert client.get("/api/v1/vehicles", headers=french).headers["content-language"] == "pl"
    # Back to the workshop's: null.
    reset = client.patch("/api/v1/account", json={"language": None}, headers=tenant.technician)
    assert reset.json()["language"] is None
    assert (
        client.get("/api/v1/vehicles", headers=tenant.technician).headers["content-language"]
        == "de"
    )


def test_stands_answer_in_the_workshops_language_and_anonymous_requests_in_the_headers(
    client: httpx.Client, server
) -> None:
    tenant = make_tenant(server)
    client.patch("/api/v1/workshop", json={"language": "pl"}, headers=tenant.admin)
    unknown = client.get("/api/v1/measurements/999999", headers=tenant.stand)
    assert unknown.status_code == 404 and unknown.headers["content-language"] == "pl"
    assert client.get("/healthz").headers["content-language"] == "en"
    assert (
        client.get("/healthz", headers={"Accept-Language": "de"}).headers["content-language"]
        == "de"
    )
