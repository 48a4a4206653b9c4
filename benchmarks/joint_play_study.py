"""Joint-play diagnosis over a population of cars: false alarms, sensitivity, calibration.

Run directly (`python benchmarks/joint_play_study.py [mode ...] [--sound N] [--per-cell N]`);
prints one JSON line per platform mode (the README's "Joint play" numbers come from it).
Sound corners and defects are drawn with the nuisance parameters a real car varies in:
static load, tyre radial and lateral stiffness, unsprung mass (each +-15 %), damper
0.5-1.5 x, with sensor noise; each defect's play is set to a list of sizes.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script: make the repository root importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from backend.diagnostics.lateral import lateral_result
from backend.diagnostics.lateral_references import HALF_RANGE, LOAD, varied_corner
from models.excitation import StandardTest
from models.macpherson import MacPhersonCorner
from models.platform import PlatformTest, platform_excitation, run_many, to_recording
from models.simulate import SensorOptions
from models.vehicle import MacPhersonVehicle, PlatformMode, load_macpherson

VEHICLE = "citroen-ax-front"
JOINT_OF = {
    "ball_joint_backlash": "ball_joint",
    "bush_damage": "bush",
    "strut_mount_backlash": "top_mount",
}
PLAY_MM = (0.25, 0.5, 1.0, 2.0)
BATCH = 16


@dataclass(frozen=True)
class Case:
    """One simulated car: its true condition, play (mm) and corner."""

    condition: str
    play_mm: float
    corner: MacPhersonCorner


def drawn_corner(
    vehicle: MacPhersonVehicle, condition: str, rng: np.random.Generator, play_mm: float | None
) -> MacPhersonCorner:
    """A corner with load, tyre and unsprung mass +-15 % and damper 0.5-1.5 x, drawn."""
    k = (*rng.uniform(0.85, 1.15, 4), rng.uniform(0.5, 1.5))
    corner = varied_corner(vehicle, condition, [float(x) for x in k])
    if play_mm is not None and condition in JOINT_OF:
        corner = corner.with_joint(JOINT_OF[condition], gap_m=play_mm * 1e-3)
    return corner


def analysed(cases: list[Case], mode: PlatformMode, seed: int) -> list[dict]:
    """Each case simulated on the platform (parallel batches), noisy, and diagnosed."""
    vehicle = cases[0].corner.vehicle
    platform = PlatformTest(mode, vehicle.platform.lateral_amplitude_m, "inward")
    test = StandardTest(amplitude_m=vehicle.platform.vertical_amplitude_m)
    base = load_macpherson(VEHICLE)
    out = []
    for k in range(0, len(cases), BATCH):
        batch = cases[k : k + BATCH]
        step = min(c.corner.max_step_s for c in batch)
        exc = platform_excitation(base.static_load_n, platform, test, max_step_s=min(step, 0.25e-3))
        truths = run_many([c.corner for c in batch], exc)
        for i, (case, truth) in enumerate(zip(batch, truths, strict=True)):
            sensors = SensorOptions(seed=seed + k + i, wheel="FL")
            rec = to_recording(case.corner, truth, exc, sensors)
            lat, _ = lateral_result(rec, case.corner.static_load_n, base)
            assert lat is not None
            out.append(
                {
                    "truth": case.condition,
                    "play_mm": case.play_mm,
                    "condition": lat.condition,
                    "confidence": lat.confidence,
                    "play_probability": lat.play_probability,
                    "warning": lat.warning is not None,
                    "recommended_mode": lat.recommended_mode,
                }
            )
    return out


def study(mode: PlatformMode, n_sound: int, per_cell: int, seed: int = 2026) -> dict:
    """False alarms on sound corners, detection per joint and play size, calibration."""
    vehicle = load_macpherson(VEHICLE)
    rng = np.random.default_rng(seed)
    cases = [Case("good", 0.0, drawn_corner(vehicle, "good", rng, None)) for _ in range(n_sound)]
    for condition in JOINT_OF:
        for play in PLAY_MM:
            cases += [
                Case(condition, play, drawn_corner(vehicle, condition, rng, play))
                for _ in range(per_cell)
            ]
    rows = analysed(cases, mode, seed)
    sound = [r for r in rows if r["truth"] == "good"]
    detection = {
        c: {
            str(p): float(
                np.mean([r["warning"] for r in rows if r["truth"] == c and r["play_mm"] == p])
            )
            for p in PLAY_MM
        }
        for c in JOINT_OF
    }
    smallest = {
        c: next((p for p in PLAY_MM if detection[c][str(p)] >= 0.9), None) for c in JOINT_OF
    }
    # Calibration on the prior's population: sound corners and 1 mm defects.
    called = [
        r
        for r in rows
        if r["condition"] != "inconclusive" and (r["truth"] == "good" or r["play_mm"] == 1.0)
    ]
    bins = {}
    for lo, hi in ((0.9, 0.99), (0.99, 1.01)):
        inside = [r for r in called if lo <= r["confidence"] < hi]
        if inside:
            bins[f"{lo:g}-{min(hi, 1):g}"] = {
                "n": len(inside),
                "right": float(np.mean([r["condition"] == r["truth"] for r in inside])),
                "mean_confidence": float(np.mean([r["confidence"] for r in inside])),
            }
    return {
        "mode": mode,
        "sound": len(sound),
        "false_alarm_rate": float(np.mean([r["warning"] for r in sound])),
        "sound_named_good": float(np.mean([r["condition"] == "good" for r in sound])),
        "sound_inconclusive": float(np.mean([r["condition"] == "inconclusive" for r in sound])),
        "detection": detection,
        "smallest_play_detected_90pct_mm": smallest,
        "calibration": bins,
        "recommended": sorted({str(r["recommended_mode"]) for r in rows}),
        "load_half_range": float(HALF_RANGE[LOAD]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("modes", nargs="*", default=["mixed", "lateral", "vertical"])
    parser.add_argument("--sound", type=int, default=200)
    parser.add_argument("--per-cell", type=int, default=30)
    args = parser.parse_args()
    for mode in args.modes:
        print(json.dumps(study(mode, args.sound, args.per_cell)), flush=True)


if __name__ == "__main__":
    main()
