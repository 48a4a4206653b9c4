"""Body size limit: 413 without reading an oversized body in full."""

from __future__ import annotations

import json
import socket
from typing import Any
from urllib.parse import urlsplit

import httpx
import pytest

from tests.service.conftest import LiveServer, Tenant, random_vin

pytestmark = pytest.mark.xdist_group("limits")

LIMIT = 1024 * 1024


@pytest.fixture(scope="module")
def settings_overrides() -> dict[str, Any]:
    """A 1 MB limit and a 2 s body pause limit for this module's server."""
    return {"max_upload_mb": 1, "body_timeout_s": 2.0, "worker_threads": 0}


def _exchange(server: LiveServer, head: str, chunks: list[bytes]) -> tuple[int, bytes]:
    """Send a raw request (headers, then body pieces) and read the response to EOF."""
    address = urlsplit(server.url)
    with socket.create_connection((address.hostname, address.port), timeout=10) as sock:
        sock.sendall(head.encode("latin-1"))
        for chunk in chunks:
            sock.sendall(chunk)
        response = b""
        # The server answers and closes although the body was never finished: a server
        # waiting for the rest would make this recv time out instead.
        while data := sock.recv(65536):
            response += data
    status_line, _, rest = response.partition(b"\r\n")
    return int(status_line.split()[1]), rest.partition(b"\r\n\r\n")[2]


def _head(tenant: Tenant, framing: str) -> str:
    auth = tenant.admin["Authorization"]
    return (
        "POST /api/v1/vehicles HTTP/1.1\r\nHost: test\r\nContent-Type: application/json\r\n"
        f"Authorization: {auth}\r\n{framing}\r\n"
    )


def test_declared_length_over_the_limit(server: LiveServer, tenant: Tenant) -> None:
    # Headers only: the 100 MB body is never sent.
    status, body = _exchange(server, _head(tenant, f"Content-Length: {100 * LIMIT}\r\n"), [])
    assert status == 413
    assert json.loads(body) == {
        "error": {"code": "payload_too_large", "message": "request body exceeds 1 MB"}
    }


def test_streamed_body_cut_off_at_the_limit(server: LiveServer, tenant: Tenant) -> None:
    piece = 16 * 1024
    total, chunks = 0, []
    while total <= LIMIT:  # one byte over is enough; no final zero-length chunk is sent
        size = min(piece, LIMIT + 1 - total)
        chunks.append(f"{size:x}\r\n".encode() + b"x" * size + b"\r\n")
        total += size
    status, body = _exchange(server, _head(tenant, "Transfer-Encoding: chunked\r\n"), chunks)
    assert status == 413
    assert json.loads(body)["error"]["code"] == "payload_too_large"


def test_bodies_under_the_limit_pass(client: httpx.Client, tenant: Tenant) -> None:
    body = {"vin": random_vin(), "make": "x" * 64}
    assert client.post("/api/v1/vehicles", json=body, headers=tenant.admin).status_code == 201


def test_a_stalled_body_is_408(server: LiveServer, tenant: Tenant) -> None:
    # Half the declared body, then silence: the server answers instead of waiting forever.
    status, body = _exchange(server, _head(tenant, "Content-Length: 100\r\n"), [b'{"vin": '])
    assert status == 408
    assert json.loads(body)["error"]["code"] == "request_timeout"


@pytest.mark.parametrize(
    ("credentials", "code"),
    [("", "not_authenticated"), ("Authorization: Bearer forged\r\n", "invalid_token")],
)
def test_credentials_are_checked_before_the_body_is_read(
    server: LiveServer, credentials: str, code: str
) -> None:
    # A declared body that never comes: the answer cannot have waited for it.
    head = (
        "POST /api/v1/measurements HTTP/1.1\r\nHost: test\r\n"
        "Content-Type: multipart/form-data; boundary=x\r\n"
        f"Content-Length: {LIMIT // 2}\r\n{credentials}\r\n"
    )
    status, body = _exchange(server, head, [])
    assert status == 401
    assert json.loads(body)["error"]["code"] == code
