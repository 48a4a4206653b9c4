"""Stand self-test command: plate moving mass and force-channel delay from an empty-plate run."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from backend.cli.output import LangOpt, cli_language, fail, invalid_input, print_json

if TYPE_CHECKING:  # the numerics are imported by the command itself, not at CLI start-up
    from backend.diagnostics.stand_selftest import StandCalibration
    from backend.i18n import Language


def register(app: typer.Typer) -> None:
    """Add the stand self-test command to the CLI."""
    app.command("stand-calibrate")(stand_calibrate)
    app.command("simulate-empty-plate")(simulate_empty_plate)


def simulate_empty_plate(
    out: Annotated[Path, typer.Option("--out", help="output file, .csv or .json (.gz allowed)")],
    plate_mass_kg: Annotated[
        float, typer.Option("--plate-mass-kg", help="the simulated plate's moving mass, kg")
    ] = 14.5,
    force_delay_s: Annotated[
        float, typer.Option("--force-delay-s", help="how much later the force is sampled, s")
    ] = 0.0,
    seed: Annotated[int | None, typer.Option("--seed", help="noise seed")] = None,
) -> None:
    """Simulate the empty-plate run that `stand-calibrate` reads (no wheel on the plate)."""
    from models.recording import write_recording
    from models.simulate import SensorOptions, empty_plate_recording

    if not 0 < plate_mass_kg <= 100:
        fail(f"--plate-mass-kg must be between 0 and 100 kg, got {plate_mass_kg}")
    if not abs(force_delay_s) <= 0.01:
        fail(f"--force-delay-s must be within +/- 0.01 s, got {force_delay_s}")
    rec = empty_plate_recording(
        plate_mass_kg, SensorOptions(seed=seed, force_delay_s=force_delay_s)
    )
    try:
        write_recording(rec, str(out))
    except OSError as exc:
        fail(f"{out}: {exc.strerror or exc}")
    typer.echo(f"empty-plate run, plate mass {plate_mass_kg:g} kg -> {out}", err=True)


def stand_calibrate(
    file: Annotated[
        Path, typer.Argument(help="empty-plate recording, .csv or .json (.gz allowed)")
    ],
    json_out: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
    lang: LangOpt = None,
) -> None:
    """Measure the plate's moving mass and the force channel's delay from an empty-plate run."""
    from backend.diagnostics.recording import RecordingError, read_recording_file
    from backend.diagnostics.signals import AnalysisError
    from backend.diagnostics.stand_selftest import calibrate_stand

    language = cli_language(lang)

    try:
        rec, issues = read_recording_file(file, self_test=True)
        cal = calibrate_stand(rec)
    except (RecordingError, AnalysisError) as exc:
        invalid_input(exc.to_dict(language), file, json_out)
    except OSError as exc:
        fail(f"{file}: {exc.strerror or exc}")
    cal = cal.with_warnings_first([i.message for i in issues])
    if json_out:
        print_json(cal.to_dict(language))
    else:
        typer.echo(_summary(file, cal, language))


def _summary(file: Path, cal: StandCalibration, lang: Language = "en") -> str:
    """The result for a person: the two numbers first, in the units a workshop reads."""
    from backend.i18n import Msg, gettext, text

    source = {
        "accelerometer": gettext(lang, "the plate accelerometer"),
        "derived": gettext(lang, "the displacement (no accelerometer channel)"),
    }.get(cal.acceleration_source, cal.acceleration_source)
    lines = [
        Msg("Stand self-test: {file}", file=str(file)).render(lang),
        "  "
        + Msg(
            "PLATE MASS    {mass:7.2f} kg  +/- {sigma:.3f} kg",
            mass=cal.plate_mass_kg,
            sigma=cal.plate_mass_uncertainty_kg,
        ).render(lang),
        "  "
        + Msg(
            "FORCE DELAY   {delay:7.3f} ms  +/- {sigma:.3f} ms",
            delay=cal.force_delay_s * 1e3,
            sigma=cal.force_delay_uncertainty_s * 1e3,
        ).render(lang),
        "  "
        + Msg(
            "static mass   {mass:7.2f} kg  (rest-period force / g)", mass=cal.static_mass_kg
        ).render(lang),
        "  "
        + Msg(
            "{cycles} plate cycles; plate acceleration from {source}",
            cycles=cal.n_cycles,
            source=source,
        ).render(lang),
    ]
    said = cal.words if len(cal.words) == len(cal.warnings) else cal.warnings
    lines += [f"  ! {text(w, lang)}" for w in said]
    return "\n".join(lines)
