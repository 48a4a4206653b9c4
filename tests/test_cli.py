"""The engine and diagnostics commands as a user runs them: real processes, JSON shapes."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

SHOCKLAB = str(Path(sys.executable).parent / "shocklab")
SEVERITIES = ("ok", "advisory", "retest", "fail")


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([SHOCKLAB, *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("cli")
    left, right = d / "rl.csv", d / "rr.json"
    for path, wheel, setting in ((left, "RL", "19"), (right, "RR", "13")):
        r = _run(
            "simulate", "--vehicle", "opel-astra-van-rear", "--setting", setting,
            "--wheel", wheel, "--seed", "3", "--out", str(path),
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        assert "theta1" in r.stderr and "from the table" in r.stderr
    return left, right


def _spec_grade(phi_min_deg: float) -> str:
    """The grade of a Phi_min by the table of domain.md section 6 (30/60/90 deg)."""
    if phi_min_deg < 30:
        return "fail"
    if phi_min_deg < 60:
        return "acceptable"
    return "strong" if phi_min_deg < 90 else "very_good"


def test_analyze_prints_the_documented_json(recordings: tuple[Path, Path]) -> None:
    r = _run("analyze", str(recordings[0]), "--vehicle", "opel-astra-van-rear", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    for key in (
        "phi_min_deg", "f_at_phi_min_hz", "phi_min_uncorrected_deg",
        "f_at_phi_min_uncorrected_hz", "band_edge_minimum", "grade", "egea_pass",
        "eusama_adhesion_pct", "rfa_max_pct", "tyre_rigidity_n_per_mm", "model",
        "theta1_estimate", "friction", "warnings", "curve",
    ):  # fmt: skip
        assert key in doc, key
    assert doc["grade"] == _spec_grade(doc["phi_min_deg"])
    assert doc["model"] == {"name": "opel-astra-van-rear", "identified": False,
                            "parameters": None, "uncertainties": None}  # fmt: skip
    # domain.md section 5 (damper settings): Astra Van reference setting 19, theta1 = 0.496.
    assert doc["theta1_estimate"]["nonlinear"] == pytest.approx(0.496, abs=0.03)
    fr = doc["friction"]
    assert abs(fr["estimate_n"] - 40.0) < 10
    assert fr["damper_only_grade"] == _spec_grade(fr["damper_only_phi_min_deg"])
    assert set(doc["curve"]) >= {"f_hz", "phi_deg", "phi_uncorrected_deg", "dyn_stiffness_n_per_m"}
    quick = _run("analyze", str(recordings[0]), "--no-friction", "--json",
                 "--vehicle", "opel-astra-van-rear")  # fmt: skip
    assert json.loads(quick.stdout)["friction"] is None


def test_analyze_axle_applies_the_relative_criteria(recordings: tuple[Path, Path]) -> None:
    left, right = recordings
    r = _run("analyze-axle", str(left), str(right), "--vehicle", "opel-astra-van-rear",
             "--no-friction", "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert set(doc) == {"left", "right", "relative", "verdict"}
    assert doc["verdict"]["axle"] == "rear" and doc["verdict"]["severity"] in SEVERITIES
    assert set(doc["relative"]) == {"phi_min_pct", "rfa_max_pct", "rigidity_pct", "pass"}
    lp, rp = doc["left"]["phi_min_deg"], doc["right"]["phi_min_deg"]
    assert doc["relative"]["phi_min_pct"] == pytest.approx(abs(lp - rp) / max(lp, rp) * 100)


def test_analyze_axle_refuses_two_recordings_of_one_wheel(recordings: tuple[Path, Path]) -> None:
    left, _ = recordings
    r = _run("analyze-axle", str(left), str(left), "--no-friction", "--json")
    assert r.returncode == 2
    err = json.loads(r.stdout)["error"]
    assert err["code"] == "not_an_axle" and "both recordings are of wheel RL" in err["message"]


def test_invalid_recording_exits_2_with_the_structured_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("# format: stand-recording/1\n# wheel: RL\n# plate_mass_kg: 14.5\n"
                   "time_s,plate_displacement_mm,plate_force_N\n0,0,2000\n")  # fmt: skip
    r = _run("analyze", str(bad), "--json")
    assert r.returncode == 2
    err = json.loads(r.stdout)["error"]
    assert err["code"] == "unknown_column" and "plate_displacement_m" in err["message"]
    plain = _run("analyze", str(bad))
    assert plain.returncode == 2 and "Traceback" not in plain.stderr
    assert plain.stderr.count("\n") == 1


def test_calibration_json_and_clear_errors() -> None:
    r = _run("calibration", "--vehicle", "opel-agila-rear", "--model", "linear", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert set(doc) == {"vehicle", "model", "points", "theta1_at_phi_min_deg"}
    assert set(doc["points"][0]) >= {"theta1", "damper_scale", "in_table", "phi_min_deg",
                                     "f_at_phi_min_hz"}  # fmt: skip
    assert set(doc["theta1_at_phi_min_deg"]) == {"30", "60", "90"}
    bad = _run("simulate", "--vehicle", "no-such-car", "--out", "/tmp/x.csv")
    assert bad.returncode == 1 and "Traceback" not in bad.stderr
    assert "unknown vehicle model" in bad.stderr
    wrong = _run("simulate", "--vehicle", "opel-agila-rear", "--setting", "99", "--out", "x.csv")
    assert wrong.returncode == 1 and "no damper setting 99" in wrong.stderr


def test_analyze_says_plainly_why_a_recording_gets_no_grade(
    recordings: tuple[Path, Path], tmp_path: Path
) -> None:
    from backend.diagnostics.recording import read_recording_file
    from models.recording import to_csv

    rec, _ = read_recording_file(recordings[0])
    flipped = dataclasses.replace(
        rec, channels={**rec.channels, "plate_displacement_m": -rec.plate_displacement_m}
    )
    path = tmp_path / "inverted.csv"
    path.write_text(to_csv(flipped))
    text = _run("analyze", str(path), "--no-friction")
    assert text.returncode == 0, text.stderr
    assert "NO GRADE" in text.stdout and "data quality: unusable" in text.stdout
    assert "displacement signal is inverted" in text.stdout
    doc = json.loads(_run("analyze", str(path), "--no-friction", "--json").stdout)
    assert doc["grade"] is None and doc["egea_pass"] is None
    assert doc["data_quality"]["status"] == "unusable"
    check = doc["data_quality"]["checks"][0]
    # The message with its template and parameters (worded again in any language on read),
    # and a worded limit's (null for a number).
    assert {
        "code",
        "passed",
        "value",
        "limit",
        "message",
        "template",
        "params",
        "limit_template",
        "limit_params",
    } == set(check)
