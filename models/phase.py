"""Phase-angle conventions of the method (domain.md section 6), shared by model and analysis."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

DEFAULT_BAND_HZ = (4.0, 18.0)
EGEA_BAND_HZ = (6.0, 18.0)


def phase_angle_deg(f_hz: ArrayLike, ratio_dz: ArrayLike) -> NDArray[np.float64]:
    """Phi(f) = 180 deg - phi(f), phi = arg(F_dz/zeta) unwrapped from the high-frequency end.

    Parameters
    ----------
    f_hz : array_like
        Excitation frequencies, Hz (any order).
    ratio_dz : array_like
        Complex fundamental ratio F_dz/zeta at each frequency, N/m.

    Returns
    -------
    ndarray
        Phi in degrees, in the order of `f_hz`.
    """
    f = np.asarray(f_hz, dtype=float)
    h = np.asarray(ratio_dz, dtype=complex)
    order = np.argsort(-f, kind="stable")
    phi = np.unwrap(np.angle(h[order]))
    # At the top of the sweep phi is near 0: fix the 2 pi offset there.
    phi -= 2 * np.pi * np.round(phi[0] / (2 * np.pi))
    out = np.empty_like(f)
    out[order] = 180.0 - np.degrees(phi)
    return out


def uncorrected_phase_angle_deg(
    phi_deg: ArrayLike, ratio_dz: ArrayLike, ratio_md: ArrayLike
) -> NDArray[np.float64]:
    """Phi_m(f) = Phi(f) - arg(F_md/F_dz), arg in (-180, 180] deg (no separate unwrapping)."""
    d = np.degrees(np.angle(np.asarray(ratio_md) / np.asarray(ratio_dz)))
    d = np.where(d <= -180.0, d + 360.0, d)
    return np.asarray(phi_deg, dtype=float) - d


@dataclass(frozen=True)
class PhaseMinimum:
    """The minimum of a Phi(f) curve in a search band."""

    phi_min_deg: float
    f_hz: float
    band_edge: bool
    band_hz: tuple[float, float]


def find_phi_min(
    f_hz: ArrayLike,
    phi_deg: ArrayLike,
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ,
    refine_halfwidth_hz: float = 0.0,
) -> PhaseMinimum | None:
    """Minimum of Phi(f) inside `band_hz`, flagged when it sits on the band's edge.

    Parameters
    ----------
    f_hz, phi_deg : array_like
        The curve: frequency in Hz and Phi in degrees.
    band_hz : (float, float)
        Search band, Hz.
    refine_halfwidth_hz : float
        When > 0, an interior minimum is refined by a least-squares parabola through
        the points within this half-width, Hz (averages per-cycle noise).

    Returns
    -------
    PhaseMinimum or None
        None when the band holds no point of the curve.
    """
    f = np.asarray(f_hz, dtype=float)
    p = np.asarray(phi_deg, dtype=float)
    lo, hi = band_hz
    inside = (f >= lo) & (f <= hi) & np.isfinite(p)
    if not inside.any():
        return None
    fi, pi = f[inside], p[inside]
    k = int(np.argmin(pi))
    f_min, p_min = float(fi[k]), float(pi[k])
    span = fi.max() - fi.min()
    edge_tol = max(0.02 * span, 0.05)
    band_edge = bool(f_min - lo <= edge_tol or hi - f_min <= edge_tol)
    if refine_halfwidth_hz > 0 and not band_edge:
        near = np.abs(fi - f_min) <= refine_halfwidth_hz
        if near.sum() >= 5:
            x = fi[near] - f_min
            a, b, c = np.polyfit(x, pi[near], 2)
            if a > 0:
                x0 = float(np.clip(-b / (2 * a), x.min(), x.max()))
                f_min, p_min = f_min + x0, float(np.polyval([a, b, c], x0))
    return PhaseMinimum(phi_min_deg=p_min, f_hz=f_min, band_edge=band_edge, band_hz=(lo, hi))
