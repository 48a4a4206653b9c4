"""`shocklab agent` against a real `shocklab serve`: foreign layouts, an outage, kill -9.

Every export is simulated by the engine and written in a stand's own layout; what the
server stores must be, byte for byte, the export converted, once, in arrival order.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import os
import signal
import subprocess
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from sqlalchemy import select
from typer.testing import CliRunner

from backend.agent.convert import convert
from backend.agent.mapping import parse_mapping
from backend.cli.main import app as cli
from backend.settings import Settings
from backend.storage.database import Database
from backend.storage.models import Measurement
from tests.agent.exports import LAYOUTS, SEMICOLON_KN, Layout, simulated
from tests.live_service import (
    SHOCKLAB,
    STOP_TIMEOUT_S,
    ServeProcess,
    free_port,
    hermetic_env,
    log_tail,
    shocklab_json,
    start_serve,
)
from tests.service.conftest import random_vin, wait_for
from tests.service.fronts import Holding

pytestmark = pytest.mark.xdist_group("agent_service")

# Generous: two loaded cores analyse every upload and start every process.
TIMEOUT_S = 300.0
AGENT_OPTIONS = ("--settle-s", "0.5", "--poll-s", "0.2", "--max-backoff-s", "1")


@dataclass
class Service:
    """A `shocklab serve` that a test can stop and start again on its port."""

    settings: Settings
    log: Path
    port: int = field(default_factory=free_port)
    key: str = ""
    _serve: ServeProcess | None = None

    @property
    def env(self) -> dict[str, str]:
        return hermetic_env(self.settings.data_dir, self.settings.as_environment())

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self) -> None:
        self._serve = start_serve(self.env, self.log, self.port)
        self._serve.wait_ready(TIMEOUT_S)

    def stop(self) -> None:
        if self._serve is not None:
            self._serve.stop()

    def stored(self) -> list[Measurement]:
        """Every measurement stored, in the order it was stored, recording loaded."""
        database = Database(self.settings.database_url)
        try:
            with database.session() as session:
                rows = session.scalars(select(Measurement).order_by(Measurement.id)).all()
                for m in rows:
                    _ = m.recording_gz
                return list(rows)
        finally:
            database.dispose()


@pytest.fixture(scope="module")
def service(
    make_settings: Callable[..., Settings], tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Service]:
    """A running server with a workshop and a stand key (made by `shocklab admin`)."""
    svc = Service(make_settings(worker_threads=0), tmp_path_factory.mktemp("serve") / "serve.log")
    svc.start()
    try:
        shocklab_json(svc.env, "admin", "create-workshop", "Agent garage")
        key = shocklab_json(
            svc.env, "admin", "create-stand-key", "--workshop", "Agent garage", "--stand-id", "s-1"
        )
        svc.key = key["key"]
        yield svc
    finally:
        svc.stop()


@dataclass
class Stand:
    """A stand PC: its export folder, the agent's spool, mapping and log."""

    base: Path
    layout: Layout
    vin: str
    selftest: Path = field(init=False)

    def __post_init__(self) -> None:
        self.watch.mkdir(parents=True)
        self.selftest = self.base / "selftest.json"
        rec = simulated()
        self.selftest.write_text(json.dumps({"plate_mass_kg": rec.meta.plate_mass_kg}))
        self.mapping_file.write_text(self.mapping_text)

    @property
    def watch(self) -> Path:
        return self.base / "exports"

    @property
    def spool(self) -> Path:
        return self.base / "spool"

    @property
    def mapping_file(self) -> Path:
        return self.base / "stand.toml"

    @property
    def log(self) -> Path:
        return self.base / "agent.log"

    @property
    def mapping_text(self) -> str:
        toml = self.layout.mapping_toml.replace("PLATE_MASS", "14.5")
        return toml.replace("SELF_TEST", str(self.selftest))

    def export(self, wheel: str, seed: int = 1, vin: str | None = None) -> tuple[str, bytes]:
        """Write one export the way the stand does (a temporary name, then renamed)."""
        vin = vin or self.vin
        name = self.layout.file_name(vin, wheel)
        data = self.layout.export(simulated(wheel, seed), vin)
        part = self.watch / (name + ".part")
        part.write_bytes(data)
        os.replace(part, self.watch / name)
        return name, data

    def converted(self, name: str, data: bytes) -> bytes:
        """What the stand's export must be on the server: the export converted."""
        mapping = parse_mapping(self.mapping_text)
        return convert(data, name, mapping, {"vin": self.vin}).data

    def agent(self, url: str, key: str, stack: ExitStack, env: dict[str, str]) -> subprocess.Popen:
        """Start `shocklab agent` for this stand; stopped (SIGTERM) when the stack closes."""
        args = ["agent", "--watch", str(self.watch), "--url", url, "--key", key]
        args += ["--mapping", str(self.mapping_file), "--spool", str(self.spool)]
        args += ["--set", f"vin={self.vin}", *AGENT_OPTIONS]
        started = self.log.read_text().count(" watching ") if self.log.exists() else 0
        with self.log.open("ab") as log:
            proc = subprocess.Popen([SHOCKLAB, *args], env=env, stderr=log)
        stack.callback(_stop, proc)

        def ready() -> bool:
            assert proc.poll() is None, log_tail(self.log)
            return self.log.read_text().count(" watching ") > started

        wait_for(ready, timeout=TIMEOUT_S, interval=0.2)
        return proc

    def status(self) -> str:
        result = CliRunner().invoke(cli, ["agent", "status", "--spool", str(self.spool)])
        assert result.exit_code == 0, result.output
        return result.stdout

    def counts(self) -> tuple[int, int, int]:
        first = self.status().splitlines()[0].replace(",", "").split()
        return int(first[0]), int(first[2]), int(first[4])


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _sent(m: Measurement) -> bytes:
    """The converted recording in what the service stored: the agent sent it gzipped."""
    sent = gzip.decompress(m.recording_gz)
    assert sent[:2] == b"\x1f\x8b", "the agent sends its recordings gzip-compressed"
    assert m.filename.endswith(".gz") and m.content_type == "application/gzip"
    return gzip.decompress(sent)


def _assert_stored_in_order(stored: list[Measurement], expected: list[bytes]) -> None:
    got = [_sent(m) for m in stored]
    assert len(got) == len(expected)
    for i, (g, e) in enumerate(zip(got, expected, strict=True)):
        assert g == e, f"measurement {i} is not the export converted"


def test_three_layouts_stored_as_converted_and_bad_exports_set_aside_with_reason(
    service: Service, tmp_path: Path
) -> None:
    stands = [Stand(tmp_path / x.name, x, random_vin()) for x in LAYOUTS]
    semicolon, dan, header = stands
    with ExitStack() as stack:
        for stand in stands:
            stand.agent(service.url, service.key, stack, service.env)
        good = {stand.layout.name: stand.export("FL") for stand in stands}
        # A row the stand wrote half: the mapping cannot convert it.
        name, data = header.export("RL")
        lines = data.split(b"\r\n")
        lines[20] = b"0,019\tn/a\t2055,1\t0,1"
        (header.watch / "broken rl.csv").write_bytes(b"\r\n".join(lines))
        (header.watch / name).unlink()
        # Converts and reads fine, but the server refuses the VIN (an I is not allowed).
        refused, _ = header.export("RR", vin="WVWZZZ1JZXW00000I")
        for stand, counts in ((semicolon, (0, 1, 0)), (dan, (0, 1, 0)), (header, (0, 1, 2))):
            wait_for(lambda s=stand, c=counts: s.counts() == c, timeout=TIMEOUT_S, interval=0.3)
    stored = {hashlib.sha256(c).hexdigest(): c for c in map(_sent, service.stored())}
    for stand in stands:
        name, data = good[stand.layout.name]
        converted = stand.converted(name, data)
        assert hashlib.sha256(converted).hexdigest() in stored, stand.layout.name
        assert stored[hashlib.sha256(converted).hexdigest()] == converted
        assert (stand.spool / "sent" / name).read_bytes() == data
        assert not (stand.watch / name).exists()
    rejected = header.spool / "rejected"
    reason = (rejected / "broken rl.csv.reason.txt").read_text()
    assert "'Weg': 'n/a' is not a number (line 21) [bad_number]" in reason
    assert (rejected / "broken rl.csv").read_bytes() == b"\r\n".join(lines)
    refusal = (rejected / f"{refused}.reason.txt").read_text()
    assert refusal.startswith("the service refused it:") and "vin" in refusal.lower()
    status = header.status()
    assert status.startswith("0 waiting, 1 sent, 2 rejected")
    assert "rejected  broken rl.csv" in status and "bad_number" in status


def test_outage_and_kill_9_mid_upload_store_every_export_once_in_arrival_order(
    service: Service, tmp_path: Path
) -> None:
    stand = Stand(tmp_path, SEMICOLON_KN, random_vin())
    before = len(service.stored())
    arrived: list[tuple[str, bytes]] = []
    wheels = iter([("FL", 1), ("FR", 2), ("RL", 3), ("RR", 4)])

    def arrive() -> None:
        wheel, seed = next(wheels)
        arrived.append(stand.export(wheel, seed))
        n = len(arrived)
        wait_for(lambda: sum(stand.counts()) == n, timeout=TIMEOUT_S, interval=0.2)

    front = Holding(service.url)
    front.start()
    try:
        with ExitStack() as stack:
            agent = stand.agent(front.url, service.key, stack, service.env)
            arrive()
            wait_for(lambda: stand.counts()[1] == 1, timeout=TIMEOUT_S, interval=0.3)
            # The server goes away while two exports arrive: they wait, in order.
            service.stop()
            arrive()
            arrive()
            wait_for(lambda: "network error" in stand.status(), timeout=TIMEOUT_S, interval=0.3)
            assert stand.counts() == (2, 1, 0)
            service.start()
            wait_for(lambda: stand.counts() == (0, 3, 0), timeout=TIMEOUT_S, interval=0.3)
            # kill -9 after the server stored an export, before the agent heard of it.
            front.armed = True
            arrive()
            assert front.answered.wait(TIMEOUT_S)
            agent.send_signal(signal.SIGKILL)
            agent.wait(60)
        assert len(service.stored()) == before + 4
        assert stand.counts() == (1, 3, 0)  # the spool still has it to send
        arrived.append(stand.export("FL", 5))  # and one more arrives meanwhile
    finally:
        front.stop()
    with ExitStack() as stack:
        stand.agent(service.url, service.key, stack, service.env)
        wait_for(lambda: stand.counts() == (0, 5, 0), timeout=TIMEOUT_S, interval=0.3)
    _assert_stored_in_order(service.stored()[before:], [stand.converted(n, d) for n, d in arrived])
    log = stand.log.read_text()
    assert "the service had it already" in log and "network error" in log
    # The wheel tested again: its file name is taken in sent/, so it gets its spool number.
    again = f"{stand.vin}_FL (5).csv"
    expected = sorted([n for n, _ in arrived[:4]] + [again])
    assert sorted(p.name for p in (stand.spool / "sent").iterdir()) == expected
    assert (stand.spool / "sent" / again).read_bytes() == arrived[4][1]
