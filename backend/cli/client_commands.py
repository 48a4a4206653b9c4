"""The stand-PC client: upload a test's recordings to the service, one session per run."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Any

import typer

from backend.cli.output import LangOpt, cli_language, fail, progress

MAX_ATTEMPTS = 6
FIRST_BACKOFF_S = 0.5
MAX_BACKOFF_S = 30.0


def register(app: typer.Typer) -> None:
    """Add the client commands to the CLI."""
    app.command("upload")(upload)


def _post_with_retries(
    client: Any, form: dict[str, str], path: Path, data: bytes, key: str
) -> dict[str, Any]:
    """POST one recording; retry with back-off on network errors, 5xx and 429 answers."""
    from backend.agent.uploader import backoff_s, send

    for attempt in range(1, MAX_ATTEMPTS + 1):
        answer = send(client, path.name, data, form, key)
        if answer.kind == "stored":
            assert answer.body is not None
            return {**answer.body, "replayed": answer.status == 200}
        if answer.kind != "retry":
            fail(f"{path}: {answer.why}")
        if attempt == MAX_ATTEMPTS:
            fail(f"{path}: giving up after {attempt} attempts ({answer.why})")
        delay = backoff_s(attempt, FIRST_BACKOFF_S, MAX_BACKOFF_S, answer.retry_after_s)
        progress(f"{path.name}: {answer.why}; retrying in {delay:.1f} s")
        time.sleep(delay)
    raise AssertionError("unreachable")


def _verdict(res: dict[str, Any], language: str = "en") -> str:
    """A stored result in a few words: Phi_min or the joint condition, and the verdict (the
    service words the verdict in the language the upload asked for)."""
    from backend.i18n import Msg, gettext, parse_language

    lang = parse_language(language) or "en"
    verdict = res.get("verdict") or {}
    headline = f"  {verdict['headline']}" if verdict else ""
    if res.get("test_kind") == "joint_play":
        return gettext(lang, "joint-play test (lateral mode)") + headline
    phi = Msg("Phi_min {phi:.1f}°", phi=res["phi_min_deg"]).render(lang)
    return f"{phi}{headline or '  ' + res['grade_words']}"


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
    lang: LangOpt = None,
) -> None:
    """Upload each wheel's recording into one test session and print its grade."""
    from backend.agent.uploader import idempotency_key, make_client
    from backend.i18n import Msg, gettext

    language = cli_language(lang)

    if wheel is not None and len(files) > 1:
        fail("--wheel names the wheel of one file; with several files each file's metadata does")
    payloads = []
    for path in files:
        try:
            payloads.append((path, path.read_bytes()))
        except OSError as exc:
            fail(f"{path}: {exc.strerror or exc}")
    session_id = test_session_id
    with make_client(url, key) as client:
        client.headers["Accept-Language"] = language  # the service words the verdicts
        for path, data in payloads:
            form = {"vin": vin.upper()}
            if wheel:
                form["wheel"] = wheel
            if session_id is not None:
                form["test_session_id"] = str(session_id)
            body = _post_with_retries(
                client, form, path, data, idempotency_key(data, vin.upper(), wheel)
            )
            session_id = body["test_session_id"]
            res = body["result"]
            again = gettext(language, " (already uploaded)") if body["replayed"] else ""
            where = Msg(
                "[measurement {id}, test session {session}]", id=body["id"], session=session_id
            ).render(language)
            typer.echo(f"{res['wheel']}  {_verdict(res, language)}  {where}{again}")
