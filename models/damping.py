"""Relative damping theta1 of a damper scale: the settings table and its energy linearisation."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import gammaln

from models.linear import critical_damping_n_s_per_m
from models.vehicle import VehicleModel


@dataclass(frozen=True)
class Theta1:
    """theta1 of a damper scale and where it came from (`table` or `linearisation`)."""

    theta1: float
    source: str


def _half_cycle_integral(w: float) -> float:
    """Integral of sin(x)^(w+1) over (0, pi)."""
    return float(np.sqrt(np.pi) * np.exp(gammaln((w + 2) / 2) - gammaln((w + 3) / 2)))


def equivalent_c1_n_s_per_m(
    vehicle: VehicleModel, damper_scale: float, v_amp_m_s: float | NDArray[np.float64]
) -> Any:
    """Linear damping that dissipates the power-law damper's energy per cycle.

    Parameters
    ----------
    vehicle : VehicleModel
        Vehicle whose damper law (c_u, c_o, W_u, W_o, i_z) is used.
    damper_scale : float
        Multiplier of the reference damper force.
    v_amp_m_s : float or ndarray
        Amplitude of the sinusoidal suspension velocity u1', m/s.

    Returns
    -------
    float or ndarray
        The equivalent damping c1, N s/m, of the shape of `v_amp_m_s`.
    """
    nl = vehicle.nonlinear
    comp = (
        nl.c_u * nl.i_z ** (nl.w_u + 1) * v_amp_m_s ** (nl.w_u - 1) * _half_cycle_integral(nl.w_u)
    )
    reb = nl.c_o * nl.i_z ** (nl.w_o + 1) * v_amp_m_s ** (nl.w_o - 1) * _half_cycle_integral(nl.w_o)
    return damper_scale * (comp + reb) / np.pi


@dataclass(frozen=True)
class Linearisation:
    """Energy-equivalent linearisation fitted to a settings table: theta1 ~ slope * scale."""

    v_amp_m_s: float
    slope_per_scale: float


@cache
def _fit(vehicle: VehicleModel) -> Linearisation:
    s = np.array([r.multiplier for r in vehicle.damper.settings])
    th = np.array([r.theta1 for r in vehicle.damper.settings])
    slope = float(s @ th / (s @ s))
    ckr = critical_damping_n_s_per_m(vehicle.linear)
    # The velocity amplitude at which the power-law damper has that slope, for the report.
    grid = np.geomspace(1e-3, 5.0, 4000)
    per_scale = equivalent_c1_n_s_per_m(vehicle, 1.0, grid) / ckr
    v = float(grid[np.argmin(np.abs(per_scale - slope))])
    return Linearisation(v_amp_m_s=v, slope_per_scale=slope)


def linearisation(vehicle: VehicleModel) -> Linearisation:
    """The energy-equivalent linearisation fitted (least squares) to the vehicle's table."""
    return _fit(vehicle)


def theta1_for_scale(vehicle: VehicleModel, damper_scale: float) -> Theta1:
    """theta1 of a damper scale: interpolated in the table; outside it, linearised.

    Outside the table the slope of the fitted linearisation continues from the nearest
    table end, so theta1 stays continuous and monotonic in the damper scale.
    """
    rows = vehicle.damper.settings
    s = np.array([r.multiplier for r in rows])
    th = np.array([r.theta1 for r in rows])
    if s[0] <= damper_scale <= s[-1]:
        return Theta1(float(np.interp(damper_scale, s, th)), "table")
    k = linearisation(vehicle).slope_per_scale
    end = 0 if damper_scale < s[0] else -1
    theta = th[end] + k * (damper_scale - s[end])
    return Theta1(float(max(theta, 1e-4)), "linearisation")


def scale_for_theta1(vehicle: VehicleModel, theta1: float) -> Theta1:
    """Damper scale for a theta1 (inverse of `theta1_for_scale`); `.theta1` holds the scale."""
    if theta1 <= 0:
        raise ValueError(f"theta1 must be positive, got {theta1}")
    rows = vehicle.damper.settings
    s = np.array([r.multiplier for r in rows])
    th = np.array([r.theta1 for r in rows])
    if th[0] <= theta1 <= th[-1]:
        return Theta1(float(np.interp(theta1, th, s)), "table")
    k = linearisation(vehicle).slope_per_scale
    end = 0 if theta1 < th[0] else -1
    scale = s[end] + (theta1 - th[end]) / k
    if scale <= 0:
        raise ValueError(f"theta1 {theta1} is below what any damper scale of this vehicle gives")
    return Theta1(float(scale), "linearisation")


def choose_damper_scale(
    vehicle: VehicleModel,
    setting: int | None = None,
    damper_scale: float | None = None,
    theta1: float | None = None,
) -> float:
    """Damper scale from at most one of: a table setting, a scale, a theta1 (default: reference)."""
    given = [x is not None for x in (setting, damper_scale, theta1)]
    if sum(given) > 1:
        raise ValueError("give only one of setting, damper scale and theta1")
    if setting is not None:
        rows = {r.setting: r for r in vehicle.damper.settings}
        if setting not in rows:
            known = ", ".join(str(s) for s in rows)
            raise ValueError(f"{vehicle.name} has no damper setting {setting} (settings: {known})")
        return rows[setting].multiplier
    if damper_scale is not None:
        if not 0 < damper_scale <= 10:
            raise ValueError(f"damper scale must be in (0, 10], got {damper_scale}")
        return damper_scale
    if theta1 is not None:
        return scale_for_theta1(vehicle, theta1).theta1
    return 1.0
