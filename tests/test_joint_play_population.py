"""Joint-play diagnosis over populations of cars that differ from their model by ordinary amounts.

Each case is drawn independently of the classifier: the vehicle file's corner with the
static load, tyre radial and lateral stiffness and unsprung mass each within +-15 %, the
damper 0.5-1.5 x, simulated on the platform with seeded sensor noise
(benchmarks/joint_play_study.py draws and simulates them, the tests judge the outcome).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from backend.diagnostics.phase import analyze_prepared
from backend.diagnostics.prepared import prepare
from benchmarks.joint_play_study import Case, analysed, drawn_corner
from models.macpherson import MacPhersonCorner
from models.platform import PlatformTest, simulate_platform_test
from models.simulate import SensorOptions
from models.vehicle import load_macpherson
from tests.corner_factory import changed_vehicle

AX = "citroen-ax-front"
pytestmark = pytest.mark.xdist_group("joint_play_population")


@cache
def _population(mode: str, n_sound: int, n_defect: int, seed: int) -> tuple[dict, ...]:
    """Sound corners, then 1 mm play at each joint, drawn and diagnosed."""
    vehicle = load_macpherson(AX)
    rng = np.random.default_rng(seed)
    cases = [Case("good", 0.0, drawn_corner(vehicle, "good", rng, None)) for _ in range(n_sound)]
    for condition in ("ball_joint_backlash", "bush_damage", "strut_mount_backlash"):
        cases += [
            Case(condition, 1.0, drawn_corner(vehicle, condition, rng, 1.0))
            for _ in range(n_defect)
        ]
    return tuple(analysed(cases, mode, seed))  # type: ignore[arg-type]


@pytest.mark.slow
def test_sound_corners_raise_joint_play_at_most_once_in_a_hundred() -> None:
    rows = _population("mixed", 200, 20, 13)
    sound = [r for r in rows if r["truth"] == "good"]
    assert len(sound) >= 200
    alarms = sum(r["warning"] for r in sound)
    assert alarms <= 0.01 * len(sound), f"{alarms} false alarms in {len(sound)}"
    # Never a defect named on a sound corner: good or inconclusive only.
    assert {r["condition"] for r in sound} <= {"good", "inconclusive"}
    # Inconclusive cases say what would settle them or that nothing would.
    for r in sound:
        if r["condition"] != "inconclusive":
            assert r["recommended_mode"] is None


@pytest.mark.slow
def test_confidence_holds_on_the_population() -> None:
    # Of the cases named at 90 % or more, about that share is right.
    rows = _population("mixed", 200, 20, 13)
    called = [r for r in rows if r["condition"] != "inconclusive"]
    assert len(called) >= 60
    right = np.mean([r["condition"] == r["truth"] for r in called])
    claimed = np.mean([r["confidence"] for r in called])
    assert right >= 0.9 * 0.95 and right >= claimed - 0.05, (right, claimed)


_AX = load_macpherson(AX)
_T, _M = _AX.tyre, _AX.masses
# The issue's table: sound corners that differ from the file, all named a defect before.
ISSUE_CASES = {
    "body +10 kg": {"body_kg": _M.body_kg + 10},
    "body -10 kg": {"body_kg": _M.body_kg - 10},
    "tyre stiffness -3 %": {
        "radial_stiffness_n_per_m": _T.radial_stiffness_n_per_m * 0.97,
        "lateral_stiffness_n_per_m": _T.lateral_stiffness_n_per_m * 0.97,
    },
    "unsprung +5 kg": {"unsprung_kg": _M.unsprung_kg + 5},
    "tyre stiffness -10 %": {
        "radial_stiffness_n_per_m": _T.radial_stiffness_n_per_m * 0.9,
        "lateral_stiffness_n_per_m": _T.lateral_stiffness_n_per_m * 0.9,
    },
    "body +30 kg": {"body_kg": _M.body_kg + 30},
    "damper 750 N s/m": {"damper_n_s_per_m": 750.0},
}


@pytest.mark.parametrize("case", list(ISSUE_CASES))
def test_a_sound_corner_that_differs_from_its_model_is_not_named_a_defect(case: str) -> None:
    corner = MacPhersonCorner.from_vehicle(changed_vehicle(AX, **ISSUE_CASES[case]), "good")
    rec, _ = simulate_platform_test(
        corner, SensorOptions(seed=3, wheel="FL"), PlatformTest("mixed", 0.003, "inward")
    )
    # The whole analysis, against the unchanged file; the static load is the recording's.
    lat = analyze_prepared(prepare(rec), load_macpherson(AX)).lateral
    assert lat is not None and lat.condition in ("good", "inconclusive"), lat.condition
    assert lat.warning is None and lat.play_probability is not None
    assert lat.f_z0_n == pytest.approx(corner.static_load_n, rel=0.01)
