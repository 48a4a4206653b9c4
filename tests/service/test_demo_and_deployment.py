"""The demo workshop of `make run`, and the deployment files."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest
import yaml

from backend.cli.main import app
from backend.services import demo
from tests.service.conftest import LiveServer

pytestmark = pytest.mark.xdist_group("demo")

ROOT = Path(__file__).resolve().parents[2]


def test_demo_is_seeded_once_and_can_sign_in(
    server: LiveServer, client: httpx.Client, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(demo, "DEMO_CARS", demo.DEMO_CARS[:1])  # one car keeps the test short
    messages: list[str] = []
    with server.database.session() as session:
        access = demo.seed_demo(session, tmp_path, messages.append)
    assert access.created and access.stand_key.startswith("slk_")
    with server.database.session() as session:
        again = demo.seed_demo(session, tmp_path, messages.append)
    assert not again.created and again.password == access.password
    token = client.post(
        "/api/v1/auth/token", data={"username": access.email, "password": access.password}
    ).json()["access_token"]
    auth = {"Authorization": f"Bearer {token}"}
    vehicles = client.get("/api/v1/vehicles", headers=auth).json()
    assert vehicles["total"] == 1
    car = client.get(f"/api/v1/vehicles/{vehicles['items'][0]['id']}", headers=auth).json()
    n_visits = len(demo.DEMO_CARS[0].settings)
    assert len(car["test_sessions"]) == n_visits
    assert len(car["history"]) == 2 * n_visits and all(p["simulated"] for p in car["history"])
    # The damper wears out over the visits: Phi_min falls from the first to the last.
    rl = [p["phi_min_deg"] for p in car["history"] if p["wheel"] == "RL"]
    assert rl[0] > rl[-1] + 20
    upload = client.post(
        "/api/v1/measurements",
        headers={"X-API-Key": access.stand_key},
        files={"file": ("x.csv", b"not a recording", "text/csv")},
        data={"vin": demo.DEMO_CARS[0].vin},
    )
    assert upload.status_code == 422  # the stand key works; the file does not


def test_compose_file_parses_and_its_commands_exist() -> None:
    doc = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    services = doc["services"]
    assert {"app", "worker", "db"} <= set(services)
    assert services["db"]["image"].startswith("postgres")
    assert "pgdata" in doc["volumes"]
    for name in ("app", "worker", "db"):
        assert "healthcheck" in services[name] or name == "worker"
    assert services["app"]["build"] == "." and (ROOT / "Dockerfile").is_file()
    url = services["app"]["environment"]["SHOCKLAB_DATABASE_URL"]
    assert url.startswith("postgresql+psycopg://")
    commands = [" ".join(services[n]["command"]) for n in ("app", "worker")]
    names = {c.name for c in app.registered_commands} | {g.name for g in app.registered_groups}
    for cmd in commands:
        for part in cmd.replace("&&", ";").split(";"):
            words = part.replace("sh -c", "").split()
            if "shocklab" in words:
                sub = words[words.index("shocklab") + 1]
                assert sub in names, f"{sub} is not a shocklab command"
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert "shocklab db upgrade" in dockerfile and "HEALTHCHECK" in dockerfile
