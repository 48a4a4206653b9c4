"""Shared CLI plumbing: JSON output, progress on stderr, one-line errors."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Annotated, Any, NoReturn

import typer

if TYPE_CHECKING:  # imported inside the functions: `shocklab --help` stays fast
    from backend.i18n import Language
    from backend.settings import Settings
    from models.vehicle import ModelLibrary


LangOpt = Annotated[
    str | None,
    typer.Option(
        "--lang",
        help="language of the words for people: en, de or pl (default: LC_ALL, LC_MESSAGES "
        "or LANG, else en); codes stay the same",
    ),
]


def cli_language(option: str | None) -> Language:
    """The language of the output: --lang, else the environment's (LC_ALL, LC_MESSAGES,
    LANG, as gettext reads them), else English. An unsupported --lang exits 1."""
    from backend.i18n import DEFAULT_LANGUAGE, LANGUAGES, parse_language

    if option is not None:
        language = parse_language(option)
        if language is None or option.strip().lower() != language:
            fail(f"--lang must be one of {', '.join(LANGUAGES)}, got {option!r}")
        return language
    for name in ("LC_ALL", "LC_MESSAGES", "LANG"):
        value = os.environ.get(name)
        if value:  # the first one set decides, as in gettext
            return parse_language(value) or DEFAULT_LANGUAGE
    return DEFAULT_LANGUAGE


def print_json(obj: Any) -> None:
    """Print one JSON document on stdout."""
    sys.stdout.write(json.dumps(obj, indent=2, allow_nan=False) + "\n")


def progress(message: str) -> None:
    """A progress line on stderr (stdout stays machine-readable)."""
    sys.stderr.write(f"[shocklab] {message}\n")
    sys.stderr.flush()


def fail(message: str, code: int = 1) -> NoReturn:
    """One clear error line on stderr and a non-zero exit, never a traceback."""
    sys.stderr.write(f"error: {message}\n")
    raise typer.Exit(code)


@contextmanager
def clear_errors(*kinds: type[Exception]) -> Iterator[None]:
    """Turn the expected errors of a command into one line and exit status 1."""
    try:
        yield
    except kinds as exc:
        fail(str(exc))


ProgressFn = Callable[[str], None]

INVALID_RECORDING_EXIT = 2


def invalid_input(err: dict[str, Any], path: object, json_out: bool) -> NoReturn:
    """Report a structured input error (exit 2): JSON on stdout, or one line on stderr."""
    if json_out:
        print_json({"error": {**err, "file": str(path)}})
        raise typer.Exit(INVALID_RECORDING_EXIT)
    where = f" (line {err['line']})" if err.get("line") else ""
    where += f" (column {err['column']})" if err.get("column") else ""
    sys.stderr.write(f"error: {path}: {err['message']}{where} [{err['code']}]\n")
    raise typer.Exit(INVALID_RECORDING_EXIT)


def settings() -> Settings:
    """The settings from the environment, or one line naming what is wrong."""
    from pydantic import ValidationError

    from backend.settings import Settings

    try:
        return Settings()
    except ValidationError as exc:
        problems = "; ".join(
            f"SHOCKLAB_{'_'.join(str(p) for p in e['loc']).upper()}: {e['msg']}"
            for e in exc.errors()
        )
        fail(f"invalid settings: {problems}")


def model_library() -> ModelLibrary:
    """The vehicle models the CLI sees: shipped, then SHOCKLAB_MODELS_DIR's (via Settings)."""
    return settings().model_library()
