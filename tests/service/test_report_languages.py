"""The PDF report over HTTP speaks the request's language: Accept-Language, else the
user's choice, else the workshop's default."""

from __future__ import annotations

import io
import json
from pathlib import Path

import httpx
import pytest
from pypdf import PdfReader
from typer.testing import CliRunner

from backend.cli.main import app as cli
from backend.cli.output import cli_language
from backend.settings import Settings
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


def _pdf_text(path: Path) -> str:
    pages = PdfReader(io.BytesIO(path.read_bytes())).pages
    return " ".join(" ".join(p.extract_text() for p in pages).split())


def test_the_cli_writes_the_report_in_its_lang_or_the_environments(
    client: httpx.Client, server: LiveServer, settings: Settings, tmp_path: Path
) -> None:
    tenant = make_tenant(server)
    sid, phi = _visit(client, tenant)
    env = {
        "SHOCKLAB_DATA_DIR": str(settings.data_dir),
        "SHOCKLAB_DATABASE_URL": settings.database_url,
        "LC_ALL": "",
        "LANG": "",
    }

    def run(*args: str, **more: str) -> dict[str, object]:
        result = CliRunner().invoke(
            cli, ["report", str(sid), "--workshop", tenant.name, *args], env={**env, **more}
        )
        assert result.exit_code == 0, result.output
        doc: dict[str, object] = json.loads(result.stdout)
        return doc

    polish = run("--lang", "pl", "-o", str(tmp_path / "pl.pdf"))
    assert polish["language"] == "pl" and polish["file"] == str(tmp_path / "pl.pdf")
    text = _pdf_text(tmp_path / "pl.pdf")
    assert _language_of(text) == "pl" and f"{phi:.1f}°".replace(".", ",") in text
    german = run("-o", str(tmp_path / "de.pdf"), LANG="de_DE.UTF-8")
    assert german["language"] == "de" and _language_of(_pdf_text(tmp_path / "de.pdf")) == "de"
    english = run("-o", str(tmp_path / "en.pdf"))
    assert english["language"] == "en" and _language_of(_pdf_text(tmp_path / "en.pdf")) == "en"

    refused = CliRunner().invoke(
        cli, ["report", str(sid), "--workshop", tenant.name, "--lang", "fr"], env=env
    )
    assert refused.exit_code == 1 and refused.stderr.startswith("error: --lang must be one of")
    missing = CliRunner().invoke(cli, ["report", "999999", "--workshop", tenant.name], env=env)
    assert missing.exit_code == 1 and missing.stderr.startswith("error: ")


@pytest.mark.parametrize(
    ("lc_all", "lang", "expected"),
    [
        ("", "", "en"),
        ("", "pl_PL.UTF-8", "pl"),
        ("de_AT.UTF-8", "pl_PL.UTF-8", "de"),  # LC_ALL overrides LANG
        ("C", "pl_PL.UTF-8", "en"),  # and a locale ShockLab does not speak means English
        ("", "fr_FR", "en"),
    ],
)
def test_the_cli_language_comes_from_lc_all_then_lang(
    monkeypatch: pytest.MonkeyPatch, lc_all: str, lang: str, expected: str
) -> None:
    monkeypatch.setenv("LC_ALL", lc_all)
    monkeypatch.delenv("LC_MESSAGES", raising=False)
    monkeypatch.setenv("LANG", lang)
    assert cli_language(None) == expected
    assert cli_language("pl") == "pl"
