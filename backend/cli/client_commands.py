"""The stand-PC client: upload a test's recordings to the service, one session per run."""

from __future__ import annotations

import hashlib
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from backend.cli.output import fail, progress

MAX_ATTEMPTS = 6
FIRST_BACKOFF_S = 0.5
TIMEOUT_S = 60.0


def register(app: typer.Typer) -> None:
    """Add the client commands to the CLI."""
    app.command("upload")(upload)


def idempotency_key(data: bytes, vin: str, wheel: str | None) -> str:
    """The same recording of the same wheel gets the same key, so a rerun cannot store twice."""
    h = hashlib.sha256(data)
    h.update(f"\0{vin}\0{wheel or ''}".encode())
    return f"stand-{h.hexdigest()[:40]}"


def _post_with_retries(client: Any, form: dict[str, str], path: Path, data: bytes, key: str) -> Any:
    """POST one recording; retry with back-off on network errors and 5xx answers."""
    import httpx

    delay = FIRST_BACKOFF_S
    for attempt in range(1, MAX_ATTEMPTS + 1):
        try:
            r = client.post(
                "/api/v1/measurements",
                files={"file": (path.name, data, "application/octet-stream")},
                data=form,
                headers={"Idempotency-Key": key},
            )
            if r.status_code < 500:
                return r
            why = f"server answered {r.status_code}"
        except httpx.TransportError as exc:
            why = f"network error: {exc}"
        if attempt == MAX_ATTEMPTS:
            fail(f"{path}: giving up after {attempt} attempts ({why})")
        progress(f"{path.name}: {why}; retrying in {delay:.1f} s")
        time.sleep(delay)
        delay *= 2
    raise AssertionError("unreachable")


def _server_message(r: Any) -> str:
    try:
        err = r.json()["error"]
    except (ValueError, KeyError, TypeError):
        return f"HTTP {r.status_code}: {r.text[:200]}"
    detail = err.get("detail") or {}
    where = f" (line {detail['line']})" if detail.get("line") else ""
    return f"{err.get('message', 'error')}{where} [{detail.get('code') or err.get('code')}]"


def _verdict(res: dict[str, Any]) -> str:
    """A stored result in a few words: Phi_min or the joint condition, and the verdict."""
    verdict = res.get("verdict") or {}
    headline = f"  {verdict['headline']}" if verdict else ""
    if res.get("test_kind") == "joint_play":
        return f"joint-play test (lateral mode){headline}"
    return f"Phi_min {res['phi_min_deg']:.1f}°{headline or '  ' + res['grade_words']}"


def upload(
    files: Annotated[list[Path], typer.Argument(help="recordings of the wheels tested")],
    url: Annotated[str, typer.Option("--url", help="service base URL, e.g. http://host:8000")],
    key: Annotated[str, typer.Option("--key", help="the stand's API key", envvar="SHOCKLAB_KEY")],
    vin: Annotated[str, typer.Option("--vin", help="vehicle identification number")],
    wheel: Annotated[
        str | None, typer.Option("--wheel", help="FL, FR, RL or RR (one file only)")
    ] = None,
    test_session_id: Annotated[
        int | None, typer.Option("--test-session-id", help="join this test session")
    ] = None,
) -> None:
    """Upload each wheel's recording into one test session and print its grade."""
    import httpx

    if wheel is not None and len(files) > 1:
        fail("--wheel names the wheel of one file; with several files each file's metadata does")
    payloads = []
    for path in files:
        try:
            payloads.append((path, path.read_bytes()))
        except OSError as exc:
            fail(f"{path}: {exc.strerror or exc}")
    session_id = test_session_id
    with httpx.Client(base_url=url, headers={"X-API-Key": key}, timeout=TIMEOUT_S) as client:
        for path, data in payloads:
            form = {"vin": vin.upper()}
            if wheel:
                form["wheel"] = wheel
            if session_id is not None:
                form["test_session_id"] = str(session_id)
            r = _post_with_retries(
                client, form, path, data, idempotency_key(data, vin.upper(), wheel)
            )
            if r.status_code not in (200, 201):
                fail(f"{path}: {_server_message(r)}")
            body = r.json()
            session_id = body["test_session_id"]
            res = body["result"]
            again = " (already uploaded)" if r.status_code == 200 else ""
            typer.echo(
                f"{res['wheel']}  {_verdict(res)}"
                f"  [measurement {body['id']}, test session {session_id}]{again}"
            )
