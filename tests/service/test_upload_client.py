"""The stand-PC client against a real server, through a front that fails at first."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import func, select
from typer.testing import CliRunner

from backend.cli.main import app
from backend.storage.models import Measurement
from tests.service.conftest import LiveServer, Tenant, random_vin
from tests.service.fronts import Flaky
from tests.service.recordings import recording_csv

pytestmark = pytest.mark.xdist_group("upload_client")


@pytest.fixture
def flaky(server: LiveServer) -> Iterator[Flaky]:
    front = Flaky(server.url, failures=2)
    front.start()
    yield front
    front.stop()


def _key(tenant: Tenant) -> str:
    return tenant.stand["X-API-Key"]


def test_uploads_both_wheels_into_one_session_retrying_5xx(
    tmp_path: Path, server: LiveServer, tenant: Tenant, flaky: Flaky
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
