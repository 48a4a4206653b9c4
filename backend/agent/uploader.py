"""Sending one recording to the service, and what its answer means for the sender.

Shared by `shocklab upload` (a few attempts, then give up) and the agent (retries for
hours from its spool): one POST, one reading of the answer.
"""

from __future__ import annotations

import gzip
import hashlib
from dataclasses import dataclass
from datetime import UTC, datetime
from email.utils import parsedate_to_datetime
from typing import Any, Literal

import httpx

from backend.diagnostics.recording import is_gzip

MEASUREMENTS_PATH = "/api/v1/measurements"
TIMEOUT_S = 60.0
# Statuses that say nothing about the file: the server is busy or a request got lost.
RETRY_STATUSES = frozenset({408, 429})
# Statuses that say the agent is set up wrongly (key, URL): every file would get the
# same answer, so the files wait for a corrected set-up instead of being refused.
SETUP_STATUSES = frozenset({401, 403, 404, 405})
# The agent sends its recordings gzipped: a 20 s, 1 kHz CSV of 812 kB goes over the
# workshop network as 319 kB (level 6; 60 ms of the stand PC), and the service stores
# the file as it came instead of compressing it itself (357 kB at its level 1).
UPLOAD_GZIP_LEVEL = 6


def idempotency_key(data: bytes, vin: str, wheel: str | None) -> str:
    """The same recording of the same wheel gets the same key, so a rerun cannot store twice."""
    h = hashlib.sha256(data)
    h.update(f"\0{vin}\0{wheel or ''}".encode())
    return f"stand-{h.hexdigest()[:40]}"


def gzipped(filename: str, data: bytes) -> tuple[str, bytes]:
    """The recording as it is sent: gzip-compressed (unless it is already), named `.gz`."""
    if is_gzip(data):
        return filename, data
    return f"{filename}.gz", gzip.compress(data, compresslevel=UPLOAD_GZIP_LEVEL, mtime=0)


@dataclass(frozen=True)
class Answer:
    """What became of one attempt.

    `stored`: 200 or 201 (`body` is the server's answer); `retry`: a network error, 5xx,
    408 or 429, try again later (`retry_after_s` if the server named a time); `setup`:
    the key or URL is wrong, try again once the set-up is fixed; `refused`: the server
    will never take this file (`why` says why).
    """

    kind: Literal["stored", "retry", "setup", "refused"]
    why: str
    status: int | None = None
    body: dict[str, Any] | None = None
    retry_after_s: float | None = None


def make_client(url: str, key: str, timeout_s: float = TIMEOUT_S) -> httpx.Client:
    """An HTTP client of the service that authenticates as the stand."""
    return httpx.Client(base_url=url, headers={"X-API-Key": key}, timeout=timeout_s)


def send(
    client: httpx.Client, filename: str, data: bytes, form: dict[str, str], key: str
) -> Answer:
    """POST one recording with its Idempotency-Key and judge the answer."""
    try:
        r = client.post(
            MEASUREMENTS_PATH,
            files={"file": (filename, data, media_type(data))},
            data=form,
            headers={"Idempotency-Key": key},
        )
    except httpx.TransportError as exc:
        return Answer("retry", f"network error: {exc or type(exc).__name__}")
    return judge(r)


def media_type(data: bytes) -> str:
    """The media type a recording is sent as."""
    return "application/gzip" if is_gzip(data) else "application/octet-stream"


def judge(r: httpx.Response) -> Answer:
    """The meaning of the server's answer for the sender."""
    if r.status_code in (200, 201):
        return Answer("stored", "stored", r.status_code, r.json())
    if r.status_code >= 500 or r.status_code in RETRY_STATUSES:
        return Answer(
            "retry",
            f"server answered {r.status_code}",
            r.status_code,
            retry_after_s=retry_after_s(r.headers.get("Retry-After")),
        )
    kind: Literal["setup", "refused"] = "setup" if r.status_code in SETUP_STATUSES else "refused"
    return Answer(kind, server_message(r), r.status_code)


def retry_after_s(value: str | None) -> float | None:
    """Seconds to wait from a Retry-After header (delta-seconds or an HTTP date)."""
    if not value:
        return None
    try:
        return max(0.0, float(value))
    except ValueError:
        pass
    try:
        when = parsedate_to_datetime(value)
    except (TypeError, ValueError):
        return None
    if when.tzinfo is None:
        when = when.replace(tzinfo=UTC)
    return max(0.0, (when - datetime.now(UTC)).total_seconds())


def backoff_s(attempt: int, first_s: float, cap_s: float, retry_after: float | None) -> float:
    """Delay before attempt `attempt + 1`: doubling from first_s up to cap_s, or Retry-After."""
    if retry_after is not None:
        return retry_after
    return min(cap_s, first_s * 2.0 ** max(0, attempt - 1))


def server_message(r: httpx.Response) -> str:
    """The server's error in one line: message, line and code."""
    try:
        err = r.json()["error"]
    except (ValueError, KeyError, TypeError):
        return f"HTTP {r.status_code}: {r.text[:200]}"
    detail = err.get("detail") or {}
    where = f" (line {detail['line']})" if detail.get("line") else ""
    return f"{err.get('message', 'error')}{where} [{detail.get('code') or err.get('code')}]"
