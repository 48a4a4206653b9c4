"""The PDF report over HTTP speaks the request's language: Accept-Language, else the
user's choice, else the workshop's default."""

from __future__ import annotations

import io

import httpx
import pytest
from pypdf import PdfReader

from tests.service.conftest import LiveServer, Tenant, make_tenant, random_vin
from tests.service.recordings import recording_csv

pytestmark = pytest.mark.xdist_group("report_languages")

TITLES = {
    "en": "Suspension inspection",
    "de": "Fahrwerkprüfung",
    "pl": "Protokół badania zawieszenia",
}


def _visit(client: httpx.Client, tenant: Tenant) -> tuple[int, float]:
    """A visit of one wheel; its session id and the wheel's Phi_min."""
    r = client.post(
        "/api/v1/measurements",
        files={"file": ("rl.csv", recording_csv(seed=21), "text/csv")},
        data={"vin": random_vin(), "wheel": "RL"},
        headers=tenant.technician,
    )
    assert r.status_code == 201, r.text
    return r.json()["test_session_id"], r.json()["result"]["phi_min_deg"]


def _report(client: httpx.Client, tenant: Tenant, sid: int, **headers: str) -> tuple[str, str]:
    """The report's text (whitespace collapsed) and the answer's Content-Language."""
    r = client.get(
        f"/api/v1/test-sessions/{sid}/report.pdf", headers={**tenant.technician, **headers}
    )
    assert r.status_code == 200 and r.headers["content-type"] == "application/pdf"
    pages = PdfReader(io.BytesIO(r.content)).pages
    return " ".join(" ".join(p.extract_text() for p in pages).split()), r.headers[
        "content-language"
    ]


def _language_of(text: str) -> str:
    (language,) = [lang for lang, title in TITLES.items() if title in text]
    return language


def test_the_report_follows_accept_language_and_without_it_the_workshop(
    client: httpx.Client, server: LiveServer
) -> None:
    tenant = make_tenant(server)
    sid, phi = _visit(client, tenant)
    text, said = _report(client, tenant, sid)
    assert _language_of(text) == said == "en" and f"{phi:.1f}°" in text

    text, said = _report(client, tenant, sid, **{"Accept-Language": "pl-PL,pl;q=0.9,en;q=0.5"})
    assert _language_of(text) == said == "pl"
    assert f"{phi:.1f}°".replace(".", ",") in text and "Oś tylna" in text

    changed = client.patch("/api/v1/workshop", json={"language": "pl"}, headers=tenant.admin)
    assert changed.status_code == 200 and changed.json()["language"] == "pl"
    text, said = _report(client, tenant, sid)
    assert _language_of(text) == said == "pl" and "Ciśnienie w oponach" in text

    # An explicit header still speaks for its request: German, then English.
    text, said = _report(client, tenant, sid, **{"Accept-Language": "de-DE"})
    assert _language_of(text) == said == "de" and "Hinterachse" in text
    text, said = _report(client, tenant, sid, **{"Accept-Language": "en"})
    assert _language_of(text) == said == "en" and "Rear axle" in text


def test_a_users_own_language_beats_the_workshops_for_the_report(
    client: httpx.Client, server: LiveServer
) -> None:
    tenant = make_tenant(server)
    sid, _ = _visit(client, tenant)
    client.patch("/api/v1/workshop", json={"language": "pl"}, headers=tenant.admin)
    mine = client.patch("/api/v1/account", json={"language": "de"}, headers=tenant.technician)
    assert mine.status_code == 200
    text, said = _report(client, tenant, sid)
    assert _language_of(text) == said == "de"
