"""Entry point of the `shocklab` command: one Typer app, commands registered per area."""

from __future__ import annotations

import typer

from backend.cli import (
    agent_commands,
    analysis_commands,
    client_commands,
    discrepancy_commands,
    engine_commands,
    report_commands,
    selftest_commands,
    service_commands,
)

app = typer.Typer(
    name="shocklab",
    help="ShockLab: suspension diagnostics with the phase-angle method.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)

engine_commands.register(app)
analysis_commands.register(app)
selftest_commands.register(app)
service_commands.register(app)
client_commands.register(app)
discrepancy_commands.register(app)
agent_commands.register(app)
report_commands.register(app)
