"""Stand self-test command: plate moving mass and force-channel delay from an empty-plate run."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from backend.cli.output import fail, invalid_input, print_json

if TYPE_CHECKING:  # the numerics are imported by the command itself, not at CLI start-up
    from backend.diagnostics.stand_selftest import StandCalibration


def register(app: typer.Typer) -> None:
    """Add the stand self-test command to the CLI."""
    app.command("stand-calibrate")(stand_calibrate)


def stand_calibrate(
    file: Annotated[
        Path, typer.Argument(help="empty-plate recording, .csv or .json (.gz allowed)")
    ],
    json_out: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
) -> None:
    """Measure the plate's moving mass and the force channel's delay from an empty-plate run."""
    from backend.diagnostics.recording_io import RecordingError, read_recording_file
    from backend.diagnostics.signals import AnalysisError
    from backend.diagnostics.stand_selftest import calibrate_stand

    try:
        rec, issues = read_recording_file(file, self_test=True)
        cal = calibrate_stand(rec)
    except (RecordingError, AnalysisError) as exc:
        invalid_input(exc.to_dict(), file, json_out)
    except OSError as exc:
        fail(f"{file}: {exc.strerror or exc}")
    cal = replace(cal, warnings=[i.message for i in issues] + cal.warnings)
    if json_out:
        print_json(cal.to_dict())
    else:
        typer.echo(_summary(file, cal))


def _summary(file: Path, cal: StandCalibration) -> str:
    """The result for a person: the two numbers first, in the units a workshop reads."""
    source = {
        "accelerometer": "the plate accelerometer",
        "derived": "the displacement (no accelerometer channel)",
    }.get(cal.acceleration_source, cal.acceleration_source)
    lines = [
        f"Stand self-test: {file}",
        f"  PLATE MASS    {cal.plate_mass_kg:7.2f} kg  +/- {cal.plate_mass_uncertainty_kg:.3f} kg",
        f"  FORCE DELAY   {cal.force_delay_s * 1e3:7.3f} ms  "
        f"+/- {cal.force_delay_uncertainty_s * 1e3:.3f} ms",
        f"  static mass   {cal.static_mass_kg:7.2f} kg  (rest-period force / g)",
        f"  {cal.n_cycles} plate cycles; plate acceleration from {source}",
    ]
    lines += [f"  ! {w}" for w in cal.warnings]
    return "\n".join(lines)
