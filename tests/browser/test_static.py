"""Serving the built dashboard: files, the single-page fallback, and the service's own paths."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from backend.api.app import create_app
from backend.api.static import mount_dashboard
from backend.settings import Settings

INDEX = "<!doctype html><title>ShockLab</title><div id=app></div>"


@pytest.fixture
def dist(tmp_path: Path) -> Path:
    d = tmp_path / "dist"
    (d / "assets").mkdir(parents=True)
    (d / "index.html").write_text(INDEX)
    (d / "assets" / "index-abc123.js").write_text("console.log(1)")
    (d / "favicon.svg").write_text("<svg/>")
    return d


@pytest.fixture
def client(tmp_path: Path, dist: Path) -> TestClient:
    settings = Settings(data_dir=tmp_path / "data", dashboard_dir=dist, rig_port=0)
    return TestClient(create_app(settings))


def test_index_and_deep_links_get_the_app(client: TestClient) -> None:
    for path in ("/", "/vehicles", "/vehicles/12", "/sessions/3?x=1", "/index.html"):
        r = client.get(path)
        assert r.status_code == 200, path
        assert r.text == INDEX
        assert r.headers["content-type"].startswith("text/html")
        assert r.headers["cache-control"] == "no-cache"
        assert "script-src 'self'" in r.headers["content-security-policy"]


def test_files_are_served_with_cache_headers(client: TestClient) -> None:
    r = client.get("/assets/index-abc123.js")
    assert r.status_code == 200 and r.text == "console.log(1)"
    assert "immutable" in r.headers["cache-control"]
    assert client.get("/favicon.svg").headers["cache-control"] == "no-cache"
    assert client.head("/vehicles").status_code == 200


def test_a_missing_bundle_is_a_404_not_the_app(client: TestClient) -> None:
    r = client.get("/assets/index-old.js")
    assert r.status_code == 404
    assert r.json()["error"]["code"] == "not_found"


def test_the_service_paths_are_never_shadowed(client: TestClient) -> None:
    assert client.get("/healthz").json() == {"status": "ok"}
    assert client.get("/openapi.json").json()["info"]["title"] == "ShockLab"
    assert "swagger" in client.get("/docs").text.lower()
    for path in ("/api", "/api/v1/nothing-here", "/docs/nothing", "/replay", "/readyz/x"):
        r = client.get(path)
        assert r.status_code == 404, path
        assert r.json()["error"]["code"] == "not_found", path
    # A route of the API still answers as itself (here: no token).
    r = client.get("/api/v1/vehicles")
    assert r.status_code == 401 and r.json()["error"]["code"] == "not_authenticated"


def test_only_reads_fall_back_to_the_app(client: TestClient) -> None:
    r = client.post("/vehicles")
    assert r.status_code == 404
    assert r.json()["error"]["code"] == "not_found"


def test_paths_cannot_leave_the_directory(client: TestClient, tmp_path: Path) -> None:
    (tmp_path / "secret.txt").write_text("secret")
    r = client.get("/../secret.txt")
    assert "secret" not in r.text
    r = client.get("/%2e%2e/secret.txt")
    assert "secret" not in r.text


def test_routes_added_after_the_dashboard_still_win(dist: Path) -> None:
    app = FastAPI()
    mount_dashboard(app, dist)

    @app.get("/replay/{token}")
    def replay(token: str) -> dict[str, str]:
        return {"token": token}

    c = TestClient(app)
    assert c.get("/replay/abc").json() == {"token": "abc"}
    assert c.get("/somewhere").text == INDEX


def test_no_dashboard_without_the_directory(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "data", dashboard_dir=tmp_path / "missing", rig_port=0)
    r = TestClient(create_app(settings)).get("/vehicles")
    assert r.status_code == 404
    with pytest.raises(FileNotFoundError):
        mount_dashboard(FastAPI(), tmp_path / "missing")
