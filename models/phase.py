"""Phase-angle conventions of the method (domain.md section 6), shared by model and analysis."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

DEFAULT_BAND_HZ = (4.0, 18.0)
EGEA_BAND_HZ = (6.0, 18.0)
REFINE_DEPTH_DEG = 1.5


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
    uncertainty_deg: float | None = None  # standard error of a refined minimum


def _dip_halfwidth_hz(f: NDArray, p: NDArray, k: int, depth_deg: float) -> float:
    """Half-width, Hz, of the contiguous run of points within `depth_deg` of point k."""
    order = np.argsort(f)
    pos = int(np.nonzero(order == k)[0][0])
    ps = p[order]
    lo = hi = pos
    while lo > 0 and ps[lo - 1] <= p[k] + depth_deg:
        lo -= 1
    while hi < ps.size - 1 and ps[hi + 1] <= p[k] + depth_deg:
        hi += 1
    fs = f[order]
    return float(max(fs[pos] - fs[lo], fs[hi] - fs[pos]))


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
    # On the edge: the lowest point is the band's first or last one (or next to it on a
    # sparse per-cycle curve), so the curve may still be falling beyond the band.
    rank = np.argsort(np.argsort(fi))[k]
    band_edge = bool(rank <= 1 or rank >= fi.size - 2) if fi.size > 4 else True
    uncertainty = None
    if refine_halfwidth_hz > 0 and not band_edge:
        # A broad minimum gets a wider window: all points within REFINE_DEPTH_DEG of the
        # lowest one, so a flat bottom is averaged over more cycles.
        # Only the dip around the lowest point: with two dips (strong friction) a window
        # spanning both would fit one parabola through two minima.
        halfwidth = max(refine_halfwidth_hz, _dip_halfwidth_hz(fi, pi, k, REFINE_DEPTH_DEG))
        near = np.abs(fi - f_min) <= halfwidth
        if near.sum() >= 5:
            x = fi[near] - f_min
            coef, cov = np.polyfit(x, pi[near], 2, cov="unscaled")
            a, b = coef[0], coef[1]
            if a > 0:
                x0 = float(np.clip(-b / (2 * a), x.min(), x.max()))
                f_min, p_min = f_min + x0, float(np.polyval(coef, x0))
                resid = pi[near] - np.polyval(coef, x)
                dof = max(int(near.sum()) - 3, 1)
                s2 = float(resid @ resid) / dof
                g = np.array([x0 * x0, x0, 1.0])
                uncertainty = float(np.sqrt(max(s2 * (g @ cov @ g), 0.0)))
                # Never below the lowest measured cycle by more than its own uncertainty.
                p_min = max(p_min, float(pi[k]) - uncertainty)
    return PhaseMinimum(
        phi_min_deg=p_min,
        f_hz=f_min,
        band_edge=band_edge,
        band_hz=(lo, hi),
        uncertainty_deg=uncertainty,
    )
