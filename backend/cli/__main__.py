"""`python -m backend.cli`: the `shocklab` command without its console script."""

from backend.cli.main import app

app(prog_name="shocklab")
