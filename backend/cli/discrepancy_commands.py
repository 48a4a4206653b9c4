"""Model-discrepancy command: which physical effect the vehicle model misses on recordings.

A quarter-car model is compared with the phase-angle curves (workflow.py); a MacPherson
corner model with the lateral index W_y of multi-purpose platform recordings
(discrepancy/lateral.py), which therefore need a lateral force channel.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from backend.cli.output import (
    LangOpt,
    clear_errors,
    cli_language,
    fail,
    invalid_input,
    print_json,
    progress,
)
from backend.cli.output import settings as cli_settings

if TYPE_CHECKING:
    from backend.diagnostics.discrepancy.result import DiscrepancyResult
    from backend.i18n import Language
    from backend.services.discrepancy_jobs import StoredRecording


def N_(msgid: str) -> str:  # noqa: N802 - the gettext marker `make messages` extracts
    """Mark a msgid here without importing backend.i18n (`shocklab --help` stays fast)."""
    return msgid


NAME_PATTERN = r"^[a-z0-9][a-z0-9._-]{0,63}$"


def register(app: typer.Typer) -> None:
    """Add the discrepancy command to the CLI."""
    app.command("discrepancy")(discrepancy)


def _stored(path: Path, json_out: bool) -> StoredRecording:
    """Read and validate one file (invalid input exits 2 with the structured error)."""
    from backend.diagnostics.recording import RecordingError, read_recording_file
    from backend.diagnostics.result import Notice
    from backend.services.discrepancy_jobs import StoredRecording

    try:
        rec, issues = read_recording_file(path)
    except RecordingError as exc:
        invalid_input(exc.to_dict(), path, json_out)
    except OSError as exc:
        fail(f"{path}: {exc.strerror or exc}")
    return StoredRecording(str(path), rec, None, None, tuple(Notice.of_issues(issues)))


# A joint named by the lateral workflow, in the summary's words.
AT_JOINT = {
    "ball_joint": N_("at the ball joint"),
    "bush": N_("at the bush"),
    "top_mount": N_("at the top mount"),
}


def _summary(res: DiscrepancyResult, language: Language = "en") -> str:
    """The result for a person in `language` (its sentences already worded in it)."""
    from backend.i18n import Msg, gettext

    def say(template: str, **params: object) -> str:
        return Msg(template, **params).render(language)

    if res.workflow == "lateral":
        base = say(
            N_("MacPherson corner, {condition} condition as the base (W_y)"),
            condition=res.base.condition,
        )
    elif res.base.effects:
        base = say(N_("{model} base ({effects:,})"), model=res.base.model, effects=res.base.effects)
    else:
        base = say(N_("{model} base (no effects)"), model=res.base.model)
    before, after, pct = res.gap_before, res.gap_after, res.gap_reduction_pct
    lines = [
        say(
            N_("{vehicle}: {base}, {count} recording(s)"),
            vehicle=res.vehicle,
            base=base,
            count=len(res.recordings),
        ),
        "  "
        + (
            say(N_("gap before {before:.2f}, after {after:.2f}"), before=before, after=after)
            if pct is None
            else say(
                N_("gap before {before:.2f}, after {after:.2f} ({pct:.0f} % smaller)"),
                before=before,
                after=after,
                pct=pct,
            )
        ),
    ]
    lines += ["  " + say(N_("where: {message}"), message=w.message) for w in res.where[:8]]
    for s in res.steps:
        units = {
            k: f" {p.unit}" if p.unit not in ("1", "-") else "" for k, p in res.parameters.items()
        }
        params = ", ".join(
            say(
                N_("{name} {value:.4g} +/- {sigma:.2g}{unit}"),
                name=k,
                value=v,
                sigma=s.uncertainty.get(k, float("nan")),
                unit=units.get(k, ""),
            )
            for k, v in s.params.items()
        )
        what = s.effect
        if s.joint:
            joint = AT_JOINT.get(s.joint)
            what += " " + (
                gettext(language, joint) if joint else f"at the {s.joint.replace('_', ' ')}"
            )
        what += f" ({params})" if params else ""
        if s.kind == "sensor":
            what += " - " + gettext(language, "a sensor fault, not the car")
        # The change of BIC the effect brings (negative: better), as the dashboard shows it.
        lines.append(
            "  "
            + say(
                N_("named {what}: BIC change {bic:+.0f}, gap {gap:.2f}"),
                what=what,
                bic=-s.score_delta,
                gap=s.gap_after,
            )
        )
    if res.removed_effects:
        lines.append(
            "  " + say(N_("dropped again as redundant: {effects:,}"), effects=res.removed_effects)
        )
    lines.append(f"  {res.message}")
    if res.saved_model:
        lines.append(
            "  "
            + say(N_("saved as {name} ({path})"), name=res.saved_model, path=res.saved_model_path)
        )
    elif res.saved_model_reason:
        lines.append("  " + say(N_("not saved: {reason}"), reason=res.saved_model_reason))
    return "\n".join(lines)


def discrepancy(
    files: Annotated[list[Path], typer.Argument(help="stand recordings of the vehicle")],
    vehicle: Annotated[
        str,
        typer.Option(
            "--vehicle",
            help="vehicle model name: a quarter-car model, or a MacPherson corner model "
            "(recordings with a lateral force channel; its good condition is the base)",
        ),
    ],
    base: Annotated[
        str, typer.Option("--base", help="quarter-car base model: linear or nonlinear")
    ] = "nonlinear",
    without: Annotated[
        list[str] | None,
        typer.Option("--without", help="structural effect off in the base (repeatable)"),
    ] = None,
    save_as: Annotated[
        str | None,
        typer.Option("--save-as", help="save the enlarged model in SHOCKLAB_MODELS_DIR as NAME"),
    ] = None,
    json_out: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
    lang: LangOpt = None,
) -> None:
    """Compare recordings with a base model and name the physical effects it misses."""
    from backend.services.discrepancy_jobs import (
        UnusableRecordingError,
        request_problem,
        run_for_vehicle,
    )
    from models.vehicle import VehicleModelError

    language = cli_language(lang)
    if base not in ("linear", "nonlinear"):
        fail(f"--base must be linear or nonlinear, got {base!r}")
    settings = cli_settings()
    models = settings.model_library()
    with clear_errors(VehicleModelError):
        v = models.load(vehicle)
    problem = request_problem(v, base, without or [])
    if problem is not None:
        fail(problem[1])
    models_dir = settings.models_dir
    if save_as is not None:
        if not re.fullmatch(NAME_PATTERN, save_as):
            fail(f"--save-as must be lower-case letters, digits, '.', '_' or '-', got {save_as!r}")
        if models_dir is None:
            fail("--save-as needs SHOCKLAB_MODELS_DIR set to an existing directory")
        if save_as in models.files():
            fail(f"a vehicle model named {save_as!r} exists already")

    from backend.i18n import gettext

    def report(fraction: float, message: str) -> None:
        # A stage the catalogue knows in the language; a stage naming a candidate stays as is.
        progress(f"{fraction:4.0%} {gettext(language, message)}")

    recordings = [_stored(f, json_out) for f in files]
    try:
        res = run_for_vehicle(
            v, recordings, {"model": base, "without": without or []}, save_as, models_dir, report
        )
    except UnusableRecordingError as exc:
        invalid_input(exc.cause.to_dict(), exc.label, json_out)
    except ValueError as exc:
        fail(str(exc))
    res = res.in_language(language)
    if json_out:
        print_json(res.model_dump(mode="json"))
    else:
        typer.echo(_summary(res, language))
