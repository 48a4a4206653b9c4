"""`shocklab agent check-mapping`, `agent status` and the agent's start-up checks."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from backend.cli.main import app
from tests.agent.exports import HEADER_BLOCK, SEMICOLON_KN, simulated

VIN = "WVWZZZ1JZXW000001"


def _files(tmp_path: Path, layout=SEMICOLON_KN, vin: str = VIN) -> tuple[Path, Path]:
    mapping = tmp_path / "stand.toml"
    mapping.write_text(layout.mapping_toml.replace("PLATE_MASS", "14.5"))
    export = tmp_path / layout.file_name(vin, "RL")
    export.write_bytes(layout.export(simulated("RL"), vin))
    return mapping, export


def test_check_mapping_shows_converted_rows_and_the_readers_verdict(tmp_path: Path) -> None:
    mapping, export = _files(tmp_path, HEADER_BLOCK)
    r = CliRunner().invoke(app, ["agent", "check-mapping", str(mapping), str(export)])
    assert r.exit_code == 0, r.output
    rec = simulated("RL")
    assert "Fahrgestellnummer = WVWZZZ1JZXW000001" in r.stdout
    assert f"vehicle_vin = {VIN}" in r.stdout and "wheel = RL" in r.stdout
    lines = r.stdout.splitlines()
    header = lines.index(next(x for x in lines if x.strip().startswith("time_s")))
    first = [float(x) for x in lines[header + 1].split()]
    assert first[0] == 0.0
    assert abs(first[1] - rec.plate_displacement_m[0]) < 1e-9
    assert abs(first[2] - rec.plate_force_n[0]) < 1e-4
    assert "the service would accept it: wheel RL, 15.0 s at 1000 Hz" in r.stdout


def test_check_mapping_says_what_the_reader_refuses(tmp_path: Path) -> None:
    mapping, export = _files(tmp_path)
    mapping.write_text(mapping.read_text().replace('unit = "mm"', 'unit = "m"'))
    r = CliRunner().invoke(app, ["agent", "check-mapping", str(mapping), str(export)])
    assert r.exit_code == 2
    assert "the service would refuse it:" in r.stderr and "displacement" in r.stderr
    mapping.write_text(mapping.read_text().replace('"z_mm"', '"z"'))
    r = CliRunner().invoke(app, ["agent", "check-mapping", str(mapping), str(export)])
    assert r.exit_code == 2 and "[missing_column]" in r.stderr and "t_ms, z_mm" in r.stderr


def test_the_agent_refuses_to_start_with_a_setup_that_cannot_send(tmp_path: Path) -> None:
    mapping, _ = _files(tmp_path)
    base = ["agent", "--watch", str(tmp_path), "--url", "http://127.0.0.1:9", "--key", "k"]
    no_vin = tmp_path / "no-vin.toml"
    no_vin.write_text("\n".join(x for x in mapping.read_text().splitlines() if "vin" not in x))
    r = CliRunner().invoke(app, [*base, "--mapping", str(no_vin)])
    assert r.exit_code == 1 and "names no source of the VIN" in r.stderr
    r = CliRunner().invoke(app, [*base, "--mapping", str(mapping), "--vin-from", "command_line"])
    assert r.exit_code == 1 and "--set KEY=VALUE" in r.stderr
    r = CliRunner().invoke(app, [*base[:1], "--url", "http://x", "--key", "k"])
    assert r.exit_code == 1 and "--watch DIR" in r.stderr
    r = CliRunner().invoke(app, ["agent", "status", "--spool", str(tmp_path / "none")])
    assert r.exit_code == 1 and "holds no agent spool" in r.stderr
