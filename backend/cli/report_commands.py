"""The report command: a visit's PDF inspection report from the database, in a language."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from backend.cli.output import LangOpt, cli_language, print_json
from backend.cli.output import settings as _settings


def register(app: typer.Typer) -> None:
    """Add the report command to the CLI."""
    app.command("report")(report)


def report(
    test_session_id: Annotated[int, typer.Argument(help="the visit (test session) id")],
    workshop: Annotated[str, typer.Option("--workshop", help="workshop name")],
    output: Annotated[
        Path | None,
        typer.Option(
            "--output", "-o", help="PDF file (default: the report's own name, here)", dir_okay=False
        ),
    ] = None,
    lang: LangOpt = None,
) -> None:
    """Write the PDF inspection report of a visit."""
    from backend.cli.service_commands import _ready_database, _service_errors
    from backend.services.reports import session_report
    from backend.storage.repositories import WorkshopRepository

    language = cli_language(lang)
    settings = _settings()
    with _service_errors(), _ready_database(settings).session() as session:
        workshop_id = WorkshopRepository(session).by_name(workshop).id
        made = session_report(session, workshop_id, test_session_id, language)
        path = output or Path(made.filename)
        path.write_bytes(made.pdf)
    print_json({"file": str(path), "language": language, "bytes": len(made.pdf)})
