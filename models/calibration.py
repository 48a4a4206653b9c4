"""Calibration curves Phi_min(theta1) of a vehicle and their inversion (domain.md section 7)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from models.damping import theta1_for_scale
from models.effects import Effect
from models.excitation import StandardTest
from models.harmonics import fundamental_projector, rundown_fit
from models.linear import critical_damping_n_s_per_m, phase_curve
from models.phase import DEFAULT_BAND_HZ, PhaseMinimum, find_phi_min, phase_angle_deg
from models.quarter_car import ModelKind, QuarterCar, effects_for
from models.simulate import Truth, run_many, standard_excitation
from models.vehicle import VehicleModel

EXTENSION_MIN_SCALE = 0.05
EXTENSION_MAX_SCALE = 2.0
EXTENSION_POINTS_BELOW = 4
EXTENSION_POINTS_ABOVE = 3
REFINE_HALFWIDTH_HZ = 0.6


@dataclass(frozen=True)
class CalibrationPoint:
    """One point of a calibration curve."""

    theta1: float
    damper_scale: float
    in_table: bool
    phi_min_deg: float | None
    f_at_phi_min_hz: float | None
    band_edge: bool


@dataclass(frozen=True)
class CalibrationCurve:
    """Phi_min against theta1 for one vehicle and model, ordered by theta1."""

    vehicle: str
    model: ModelKind
    points: tuple[CalibrationPoint, ...]

    def theta1_at(self, phi_min_deg: float, top_tolerance_deg: float = 0.0) -> float | None:
        """theta1 for a Phi_min, interpolated on the curve; None outside it, never extrapolated.

        A Phi_min above the curve's highest point by at most `top_tolerance_deg` (its own
        measurement uncertainty) maps to that point: no damping gives a higher Phi_min,
        so the top is the closest the model comes to the measurement.
        """
        th, phi = self.invertible_part()
        if phi.size < 2:
            return None
        if phi[-1] < phi_min_deg <= phi[-1] + top_tolerance_deg:
            return float(th[-1])
        if not phi[0] <= phi_min_deg <= phi[-1]:
            return None
        return float(np.interp(phi_min_deg, phi, th))

    def to_dict(self) -> dict[str, object]:
        """The curve as JSON: points, and theta1 at the 30/60/90 deg grade boundaries."""

        def rounded(x: float | None, digits: int) -> float | None:
            return None if x is None else round(x, digits)

        return {
            "vehicle": self.vehicle,
            "model": self.model,
            "points": [
                {
                    "theta1": round(p.theta1, 4),
                    "damper_scale": round(p.damper_scale, 4),
                    "in_table": p.in_table,
                    "phi_min_deg": rounded(p.phi_min_deg, 3),
                    "f_at_phi_min_hz": rounded(p.f_at_phi_min_hz, 3),
                    "band_edge": p.band_edge,
                }
                for p in self.points
            ],
            "theta1_at_phi_min_deg": {
                str(k): rounded(self.theta1_at(float(k)), 4) for k in (30, 60, 90)
            },
        }

    def invertible_part(self) -> tuple[NDArray, NDArray]:
        """(theta1, Phi_min) of the curve's rising branch of interior minima.

        Past the damping that maximises Phi_min the minimum moves to the body
        resonance and falls again (or sits on the band edge); such points cannot
        be inverted uniquely and are left out.
        """
        pts = [p for p in self.points if p.phi_min_deg is not None and not p.band_edge]
        th = np.array([p.theta1 for p in pts])
        phi = np.array([p.phi_min_deg for p in pts])
        if phi.size == 0:
            return th, phi
        stop = int(np.argmax(phi)) + 1
        th, phi = th[:stop], phi[:stop]
        keep = np.r_[True, np.diff(phi) > 0]
        while not keep.all():
            th, phi = th[keep], phi[keep]
            keep = np.r_[True, np.diff(phi) > 0]
        return th, phi


def calibration_scales(vehicle: VehicleModel) -> list[tuple[float, bool]]:
    """Damper scales of a curve: the table's settings plus extensions down to 0.05 and up to 2."""
    table = [r.multiplier for r in vehicle.damper.settings]
    lo, hi = table[0], table[-1]
    below = np.geomspace(EXTENSION_MIN_SCALE, lo, EXTENSION_POINTS_BELOW + 1)[:-1]
    above = np.geomspace(hi, EXTENSION_MAX_SCALE, EXTENSION_POINTS_ABOVE + 1)[1:]
    out = [(float(s), False) for s in below if s < lo]
    out += [(s, True) for s in table]
    out += [(float(s), False) for s in above if s > hi]
    return out


def truth_phase_minimum(
    truth: Truth, band_hz: tuple[float, float] = DEFAULT_BAND_HZ
) -> PhaseMinimum | None:
    """Phi_min of a simulated test from its true contact force, over the run-down."""
    _, down = rundown_fit(truth.t_s, truth.zeta_m, np.vstack([truth.zeta_m, truth.f_dz_n]))
    ratio = down.fundamental(1) / down.fundamental(0)
    phi = phase_angle_deg(down.f_hz, ratio)
    return find_phi_min(down.f_hz, phi, band_hz, REFINE_HALFWIDTH_HZ)


def truth_phase_minima(
    truths: Sequence[Truth], band_hz: tuple[float, float] = DEFAULT_BAND_HZ
) -> list[PhaseMinimum | None]:
    """`truth_phase_minimum` of simulated tests on one excitation, sharing its cycles.

    The runs' plate motion is the same, so are its cycles: each run's per-cycle
    fundamental is a weighted sum of its samples (`fundamental_projector`).
    """
    if not truths:
        return []
    t, zeta = truths[0].t_s, truths[0].zeta_m
    _, down = rundown_fit(t, zeta, zeta[None, :])
    if down.f_hz.size == 0:
        return [truth_phase_minimum(tr, band_hz) for tr in truths]
    proj = fundamental_projector(t, down.t_start_s, down.t_end_s)
    ratios = proj.fundamentals(np.stack([tr.f_dz_n for tr in truths])) / proj.fundamentals(zeta)
    return [
        find_phi_min(proj.f_hz, phase_angle_deg(proj.f_hz, r), band_hz, REFINE_HALFWIDTH_HZ)
        for r in ratios
    ]


def nonlinear_curve(
    vehicle: VehicleModel,
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ,
    effects: frozenset[Effect] | None = None,
    progress: Callable[[str], None] | None = None,
    test: StandardTest | None = None,
) -> CalibrationCurve:
    """Simulated standard tests over the damper scales, Phi_min from each run-down."""
    eff = effects_for("nonlinear") if effects is None else effects
    scales = calibration_scales(vehicle)
    cars = [QuarterCar.from_vehicle(vehicle, s, eff) for s, _ in scales]
    if test is None:
        test = StandardTest(amplitude_m=vehicle.stand.amplitude_m)
    exc = standard_excitation(cars[0].static_load_n, test)
    if progress:
        progress(f"simulating {len(cars)} standard tests of {vehicle.name}")
    truths = run_many(cars, exc)
    points = []
    for (s, in_table), qc, m in zip(scales, cars, truth_phase_minima(truths, band_hz), strict=True):
        points.append(_point(qc.theta1, s, in_table, m))
    return CalibrationCurve(vehicle.name, "nonlinear", tuple(points))


def linear_curve(
    vehicle: VehicleModel, band_hz: tuple[float, float] = DEFAULT_BAND_HZ
) -> CalibrationCurve:
    """Analytic Phi_min of the linear model at the same theta1 values as the non-linear curve."""
    ckr = critical_damping_n_s_per_m(vehicle.linear)
    points = []
    for s, in_table in calibration_scales(vehicle):
        th = theta1_for_scale(vehicle, s).theta1
        c = phase_curve(vehicle.linear, th * ckr, vehicle.stand.plate_mass_kg, band_hz=band_hz)
        points.append(_point(th, s, in_table, c.minimum))
    return CalibrationCurve(vehicle.name, "linear", tuple(points))


def calibration_curve(
    vehicle: VehicleModel,
    model: ModelKind,
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ,
    progress: Callable[[str], None] | None = None,
) -> CalibrationCurve:
    """The calibration curve of a vehicle for the linear or the non-linear model."""
    if model == "linear":
        return linear_curve(vehicle, band_hz)
    return nonlinear_curve(vehicle, band_hz, progress=progress)


def _point(theta1: float, scale: float, in_table: bool, m: PhaseMinimum | None) -> CalibrationPoint:
    return CalibrationPoint(
        theta1=theta1,
        damper_scale=scale,
        in_table=in_table,
        phi_min_deg=None if m is None else m.phi_min_deg,
        f_at_phi_min_hz=None if m is None else m.f_hz,
        band_edge=False if m is None else m.band_edge,
    )
