"""A client that stops reading a large download: what a slow or hostile reader does."""

from __future__ import annotations

import os
import socket
from collections.abc import Iterator
from contextlib import contextmanager
from urllib.parse import urlsplit

from backend.storage.database import Database
from backend.storage.models import Wheel
from backend.storage.repositories import (
    MeasurementRepository,
    TestSessionRepository,
    VehicleRepository,
)
from backend.storage.types import utcnow
from tests.service.conftest import random_vin

RECORDING_BYTES = 4 * 1024 * 1024


def vehicle_with_large_export(database: Database, workshop_id: int) -> int:
    """A vehicle whose export is far larger than the sockets' buffers (incompressible)."""
    with database.session() as s:
        vehicle = VehicleRepository(s, workshop_id).add(vin=random_vin())
        ts = TestSessionRepository(s, workshop_id).add(vehicle.id, utcnow())
        for n in range(4):
            MeasurementRepository(s, workshop_id).add(
                ts.id,
                Wheel.RL,
                os.urandom(RECORDING_BYTES),
                filename=f"noise-{n}.bin",
                content_type="application/octet-stream",
                sample_rate_hz=1000.0,
                duration_s=20.0,
                simulated=True,
            )
        s.commit()
        return vehicle.id


@contextmanager
def stalled_download(url: str, path: str, headers: dict[str, str]) -> Iterator[None]:
    """A GET whose client reads the first bytes of the answer, then nothing more."""
    address = urlsplit(url)
    sock = socket.socket()
    # A small window: the server's send blocks long before the archive is out.
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.settimeout(60)
    sock.connect((address.hostname, address.port))
    try:
        head = "".join(f"{k}: {v}\r\n" for k, v in headers.items())
        sock.sendall(f"GET {path} HTTP/1.1\r\nHost: test\r\n{head}\r\n".encode())
        assert sock.recv(12, socket.MSG_PEEK).startswith(b"HTTP/1.1 200")
        yield
    finally:
        sock.close()
