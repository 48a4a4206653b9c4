"""The README's command-line examples run as written, in an empty directory."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.executable).parents[1]  # the venv itself, not its interpreter's target


def runnable_examples() -> list[str]:
    """The commands of the first shell block of the README's "Command line" section."""
    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("## Command line") :]
    block = re.search(r"```sh\n(.*?)```", section, re.S)
    assert block is not None
    return [line for line in block.group(1).splitlines() if line.strip()]


def test_the_examples_are_the_documented_commands() -> None:
    commands = runnable_examples()
    assert all(c.startswith(".venv/bin/shocklab ") for c in commands)
    assert any(" analyze-axle rl.csv rr.csv" in c for c in commands)
    assert any("stand-calibrate empty-plate.csv" in c for c in commands)


@pytest.mark.slow
def test_the_readme_examples_run_as_written(tmp_path: Path) -> None:
    (tmp_path / ".venv").symlink_to(VENV)  # "from the repository": its .venv is there
    for command in runnable_examples():
        r = subprocess.run(
            ["bash", "-c", command], cwd=tmp_path, capture_output=True, text=True, timeout=900
        )
        assert r.returncode == 0, (command, r.stderr[-2000:])
        if " analyze-axle " in command:
            # Both dampers at Agila setting 5 (theta1 0.078) are worn: the axle fails.
            assert "FAIL: Rear axle fails" in r.stdout, r.stdout
