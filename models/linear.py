"""Linear 2-DOF quarter-car on the stand: transfer functions and damping (domain.md section 3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from models.phase import (
    DEFAULT_BAND_HZ,
    PhaseMinimum,
    find_phi_min,
    phase_angle_deg,
    uncorrected_phase_angle_deg,
)
from models.vehicle import LinearParams


def natural_frequencies_hz(p: LinearParams) -> tuple[float, float]:
    """Undamped natural frequencies (f01 body, f02 wheel hop), Hz."""
    m1, m2, k1, k2 = p.m1_kg, p.m2_kg, p.k1_n_per_m, p.k2_n_per_m
    a = (k1 * m2 + (k1 + k2) * m1) / (2 * m1 * m2)
    root = np.sqrt(a * a - k1 * k2 / (m1 * m2))
    return float(np.sqrt(a - root) / (2 * np.pi)), float(np.sqrt(a + root) / (2 * np.pi))


def critical_damping_n_s_per_m(p: LinearParams, exact: bool = False) -> float:
    """Critical suspension damping c_kr1, N s/m; the vehicle tables use the approximate form."""
    m1, m2, k1, k2 = p.m1_kg, p.m2_kg, p.k1_n_per_m, p.k2_n_per_m
    denom = k2 + k1 * (1 + m2 / m1) if exact else k2 + k1
    return float(2 * np.sqrt(k1 * k2 * m1 / denom))


def c1_from_theta1(p: LinearParams, theta1: ArrayLike, exact: bool = False) -> NDArray[np.float64]:
    """Suspension damping c1 = theta1 * c_kr1, N s/m."""
    return np.asarray(theta1, dtype=float) * critical_damping_n_s_per_m(p, exact)


def theta1_from_c1(p: LinearParams, c1_n_s_per_m: ArrayLike, exact: bool = False) -> NDArray:
    """Relative damping theta1 = c1 / c_kr1."""
    return np.asarray(c1_n_s_per_m, dtype=float) / critical_damping_n_s_per_m(p, exact)


def _hq2(p: LinearParams, s: NDArray, c1: NDArray) -> NDArray:
    """Wheel displacement per plate displacement, H_q2(s), by Cramer's rule on the 2x2 system."""
    m1, m2, k1, k2, c2 = p.m1_kg, p.m2_kg, p.k1_n_per_m, p.k2_n_per_m, p.c2_n_s_per_m
    a11 = m1 * s**2 + c1 * s + k1
    a12 = -(c1 * s + k1)
    a22 = m2 * s**2 + (c1 + c2) * s + k1 + k2
    det = a11 * a22 - a12 * a12
    return a11 * (c2 * s + k2) / det


def h_fdz(p: LinearParams, f_hz: ArrayLike, c1_n_s_per_m: ArrayLike) -> NDArray[np.complex128]:
    """Tyre contact force per plate displacement, H_Fdz(i omega), N/m.

    Parameters
    ----------
    p : LinearParams
        Vehicle linear parameters.
    f_hz : array_like
        Frequencies, Hz.
    c1_n_s_per_m : array_like
        Suspension damping, N s/m; broadcast against `f_hz`.
    """
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    c1 = np.asarray(c1_n_s_per_m, dtype=float)
    return (p.c2_n_s_per_m * s + p.k2_n_per_m) * (1 - _hq2(p, s, c1))


def h_fmd(
    p: LinearParams, f_hz: ArrayLike, c1_n_s_per_m: ArrayLike, plate_mass_kg: float
) -> NDArray[np.complex128]:
    """Measured dynamic force per plate displacement, H_Fmd = H_Fdz + m3 s^2, N/m."""
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    return h_fdz(p, f_hz, c1_n_s_per_m) + plate_mass_kg * s**2


@dataclass(frozen=True)
class LinearPhaseCurve:
    """Phase curves of the linear model at one damping."""

    f_hz: NDArray[np.float64]
    phi_deg: NDArray[np.float64]
    phi_uncorrected_deg: NDArray[np.float64]
    dyn_stiffness_n_per_m: NDArray[np.float64]
    minimum: PhaseMinimum | None
    minimum_uncorrected: PhaseMinimum | None


def default_frequencies_hz() -> NDArray[np.float64]:
    """Frequency grid of analytic curves: 2-25 Hz, the stand's sweep range."""
    return np.linspace(2.0, 25.0, 2301)


def phase_curve(
    p: LinearParams,
    c1_n_s_per_m: float,
    plate_mass_kg: float,
    f_hz: ArrayLike | None = None,
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ,
) -> LinearPhaseCurve:
    """Phi(f), Phi_m(f), |F_dz/zeta|(f) and their minima for one damping c1, N s/m."""
    f = default_frequencies_hz() if f_hz is None else np.asarray(f_hz, dtype=float)
    hdz = h_fdz(p, f, c1_n_s_per_m)
    hmd = hdz + plate_mass_kg * (2j * np.pi * f) ** 2
    phi = phase_angle_deg(f, hdz)
    phi_m = uncorrected_phase_angle_deg(phi, hdz, hmd)
    return LinearPhaseCurve(
        f_hz=f,
        phi_deg=phi,
        phi_uncorrected_deg=phi_m,
        dyn_stiffness_n_per_m=np.abs(hdz),
        minimum=find_phi_min(f, phi, band_hz),
        minimum_uncorrected=find_phi_min(f, phi_m, band_hz),
    )
