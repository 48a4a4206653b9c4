"""How the platform's pivot and the joints' restitution change W_y (the README's numbers).

Run directly (`python benchmarks/restitution_study.py`); prints JSON lines:

- `pivot`: the sound corner's W_y level and each defect's signature (level change and
  shape change, the RMS of W_y_defect / W_y_good after removing its mean) for a plate
  rocking about a pivot, the contact point's motion turned from vertical (pivot I,
  0 deg) to lateral (pivot V, 90 deg) at 4.24 mm travel (45 deg: 3 mm + 3 mm);
- `restitution`: per joint with play, the change of W_y between e = 0.15 and e = 0.95
  (largest and RMS over 4-24 Hz), one configuration changed at a time from the mixed
  mode, 3 mm, 1 mm play and the file's contact stiffness: platform mode, amplitude,
  play, contact stiffness, and the impact model (the effective mass the restitution is
  defined for: the light part's reduced mass, as the engine, or the heavy side's).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script: make the repository root importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from backend.diagnostics.lateral import LATERAL_BAND_HZ, WyCurve, simulated_curves
from benchmarks.joint_play_study import JOINT_OF, VEHICLE
from models import macpherson_kernel as mk
from models.contact import contact_damping_n_s_per_m
from models.excitation import StandardTest
from models.macpherson import MacPhersonCorner
from models.platform import PlatformTest, pivot_test
from models.vehicle import CONDITION_NAMES, MacPhersonVehicle, load_macpherson

# Damping parameters of each joint's gap direction, and the heavy side's mass for the
# alternative impact model (hub against the arm held by the body; hub or rod on the body).
GAP_DAMPING = {"ball_joint": mk.P_BJ_CY, "bush": mk.P_BU_CY, "top_mount": mk.P_TM_CA}
GAP_STIFFNESS = {"ball_joint": mk.P_BJ_KY, "bush": mk.P_BU_KY, "top_mount": mk.P_TM_KA}
E_LOW, E_HIGH = 0.15, 0.95
PIVOT_ANGLES_DEG = (0, 15, 30, 45, 60, 75, 90)
PIVOT_DISTANCE_M = 0.5
TRAVEL_M = 0.003 * math.sqrt(2.0)


@dataclass(frozen=True)
class HeavyImpact(MacPhersonCorner):
    """A corner whose gap damping follows the restitution for another effective mass."""

    joint_name: str = "ball_joint"
    heavy_mass_kg: float = 1.0

    def kernel_params(self) -> np.ndarray:
        p = super().kernel_params()
        k = p[GAP_STIFFNESS[self.joint_name]]
        p[GAP_DAMPING[self.joint_name]] = contact_damping_n_s_per_m(
            k, self.heavy_mass_kg, self.joint(self.joint_name).restitution
        )
        return p


def _band(curve: WyCurve, ref: WyCurve) -> tuple[np.ndarray, np.ndarray]:
    m = ref.in_band(LATERAL_BAND_HZ)
    f = ref.f_hz[m]
    return curve.at(f), ref.w_y[m]


def pivot_sweep(vehicle: MacPhersonVehicle) -> list[dict]:
    """W_y level and defect signatures against the pivot's position."""
    out = []
    corners = [MacPhersonCorner.from_vehicle(vehicle, c) for c in CONDITION_NAMES]
    for angle in PIVOT_ANGLES_DEG:
        a = math.radians(angle)
        platform, test = pivot_test(
            -PIVOT_DISTANCE_M * math.cos(a), -PIVOT_DISTANCE_M * math.sin(a), TRAVEL_M
        )
        curves = simulated_curves(corners, platform, test)
        good = curves[0]
        row: dict = {
            "angle_deg": angle,
            "mode": platform.mode,
            "vertical_mm": round(test.amplitude_m * 1e3, 3) if platform.mode != "lateral" else 0,
            "lateral_mm": round(platform.lateral_amplitude_m * 1e3, 3)
            if platform.mode != "vertical"
            else 0,
            "good_w_y_mean": float(np.mean(_band(good, good)[1])),
        }
        for c, curve in zip(CONDITION_NAMES[1:], curves[1:], strict=True):
            w, g = _band(curve, good)
            ratio = w / g
            row[c] = {
                "level_pct": round(100 * (ratio.mean() - 1), 2),
                "shape_pct": round(100 * float(np.std(ratio / ratio.mean())), 3),
            }
        out.append(row)
    return out


def _change(corners: list[MacPhersonCorner], platform: PlatformTest, test: StandardTest) -> dict:
    """Largest and RMS relative W_y change between the two corners (e low, e high), %."""
    low, high = simulated_curves(corners, platform, test)
    w_high, w_low = _band(high, low)
    r = w_high / w_low - 1
    return {
        "max_pct": round(100 * float(np.abs(r).max()), 3),
        "rms_pct": round(100 * float(np.sqrt(np.mean(r**2))), 3),
    }


def restitution_sweep(vehicle: MacPhersonVehicle) -> list[dict]:
    """W_y change between e = 0.15 and 0.95, one configuration changed at a time."""
    configs = {
        "base (mixed, 3 mm, 1 mm play)": {},
        "vertical mode": {"mode": "vertical"},
        "lateral mode": {"mode": "lateral"},
        "amplitude 1.5 mm": {"amplitude": 0.0015},
        "amplitude 6 mm": {"amplitude": 0.006},
        "play 0.5 mm": {"play": 0.0005},
        "play 2 mm": {"play": 0.002},
        "contact stiffness x0.1": {"stiffness": 0.1},
        "contact stiffness x10": {"stiffness": 10.0},
        "impact on the heavy side's mass": {"heavy": True},
    }
    m = vehicle.masses
    heavy = {"ball_joint": m.unsprung_kg, "bush": m.body_kg, "top_mount": m.body_kg}
    out = []
    for label, cfg in configs.items():
        amplitude = cfg.get("amplitude", 0.003)
        platform = PlatformTest(cfg.get("mode", "mixed"), amplitude, "inward")
        test = StandardTest(amplitude_m=amplitude)
        row: dict = {"configuration": label}
        for condition, joint in JOINT_OF.items():
            corners = []
            for e in (E_LOW, E_HIGH):
                c = MacPhersonCorner.from_vehicle(vehicle, condition)
                scale = c.joint(joint).stiffness_scale * cfg.get("stiffness", 1.0)
                c = c.with_joint(
                    joint, gap_m=cfg.get("play", 0.001), restitution=e, stiffness_scale=scale
                )
                if cfg.get("heavy"):
                    c = HeavyImpact(
                        **{
                            f: getattr(c, f)
                            for f in ("vehicle", "condition_name", "condition", "damper_scale")
                        },
                        joint_name=joint,
                        heavy_mass_kg=heavy[joint],
                    )
                corners.append(c)
            row[joint] = _change(corners, platform, test)
        out.append(row)
    return out


def main() -> None:
    vehicle = load_macpherson(VEHICLE)
    for row in pivot_sweep(vehicle):
        print(json.dumps({"pivot": row}), flush=True)
    for row in restitution_sweep(vehicle):
        print(json.dumps({"restitution": row}), flush=True)


if __name__ == "__main__":
    main()
