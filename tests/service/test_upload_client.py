"""The stand-PC client against a real server, through a front that fails at first."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import httpx
import pytest
from sqlalchemy import func, select
from typer.testing import CliRunner

from backend.cli.main import app
from backend.storage.models import Measurement
from tests.service.conftest import LiveServer, Tenant, random_vin
from tests.service.recordings import recording_csv

pytestmark = pytest.mark.xdist_group("upload_client")


class _Flaky:
    """A front that answers 503 to the first `failures` requests, then forwards them."""

    def __init__(self, target: str, failures: int) -> None:
        self.target, self.failures, self.seen = target, failures, 0
        front = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:
                front.seen += 1
                body = self.rfile.read(int(self.headers["Content-Length"]))
                if front.seen <= front.failures:
                    self.send_response(503)
                    self.send_header("Content-Length", "0")
                    self.end_headers()
                    return
                headers = {k: v for k, v in self.headers.items() if k.lower() != "host"}
                r = httpx.post(front.target + self.path, content=body, headers=headers)
                self.send_response(r.status_code)
                self.send_header("Content-Type", r.headers["content-type"])
                self.send_header("Content-Length", str(len(r.content)))
                self.end_headers()
                self.wfile.write(r.content)

            def log_message(self, *args: object) -> None:
                pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"


@pytest.fixture
def flaky(server: LiveServer) -> Iterator[_Flaky]:
    front = _Flaky(server.url, failures=2)
    thread = threading.Thread(target=front.httpd.serve_forever, daemon=True)
    thread.start()
    yield front
    front.httpd.shutdown()


def _key(tenant: Tenant) -> str:
    return tenant.stand["X-API-Key"]


def test_uploads_both_wheels_into_one_session_retrying_5xx(
    tmp_path: Path, server: LiveServer, tenant: Tenant, flaky: _Flaky
) -> None:
    left, right = tmp_path / "rl.csv", tmp_path / "rr.csv"
    left.write_bytes(recording_csv(wheel="RL", seed=21))
    right.write_bytes(recording_csv(wheel="RR", seed=22))
    vin = random_vin()
    args = ["upload", str(left), str(right), "--url", flaky.url, "--key", _key(tenant)]
    r = CliRunner().invoke(app, [*args, "--vin", vin])
    assert r.exit_code == 0, r.output
    lines = [x for x in r.output.splitlines() if x.startswith(("RL", "RR"))]
    assert len(lines) == 2 and all("Phi_min" in x for x in lines)
    sessions = {x.split("test session ")[1].rstrip("]") for x in lines}
    assert len(sessions) == 1
    assert flaky.seen == 4  # two refused, then the two uploads
    # Running the same command again stores nothing new.
    with server.database.session() as s:
        before = s.scalar(select(func.count()).select_from(Measurement))
    again = CliRunner().invoke(app, [*args, "--vin", vin])
    assert again.exit_code == 0 and "already uploaded" in again.output
    with server.database.session() as s:
        assert s.scalar(select(func.count()).select_from(Measurement)) == before


def test_server_message_and_non_zero_exit_on_a_bad_file(
    tmp_path: Path, server: LiveServer, tenant: Tenant
) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text(
        "# format: stand-recording/1\n# wheel: RL\n# plate_mass_kg: 14.5\n"
        "time_s,plate_displacement_mm,plate_force_N\n0,0,4000\n"
    )
    r = CliRunner().invoke(
        app, ["upload", str(bad), "--url", server.url, "--key", _key(tenant), "--vin", random_vin()]
    )
    assert r.exit_code == 1
    assert "plate_displacement_mm" in r.output and "[unknown_column]" in r.output
    wrong_key = CliRunner().invoke(
        app, ["upload", str(bad), "--url", server.url, "--key", "slk_nope", "--vin", random_vin()]
    )
    assert wrong_key.exit_code == 1 and "X-API-Key" in wrong_key.output
