"""Residual statistics shared by the model fits: per-cycle scatter, autocorrelation, sigma."""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cache

import numpy as np
from numpy.typing import NDArray
from scipy.signal import savgol_filter

# Per-cycle scatter: local cubic fit over this many cycles, robust sigma over a window.
SCATTER_FIT_CYCLES = 11
SCATTER_WINDOW_CYCLES = 31


@cache
def _self_weight(w: int) -> float:
    """The weight of a point on its own value in a cubic Savitzky-Golay fit over w points."""
    return float(savgol_filter(np.eye(w)[w // 2], w, 3)[w // 2])


def robust_scatter(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per-cycle standard deviation of a noisy smooth curve (same length as `x`).

    The curve is fitted locally by a cubic (Savitzky-Golay over `SCATTER_FIT_CYCLES`
    cycles); the residuals' local robust spread (1.4826 x running median of |r| over
    `SCATTER_WINDOW_CYCLES` cycles) is corrected for the fit's own share of each point.
    """
    n = x.size
    w = min(SCATTER_FIT_CYCLES, n - 1 if n % 2 == 0 else n)
    if w < 5:
        s = float(np.std(x)) if n > 1 else 0.0
        return np.full(n, s)
    r = x - savgol_filter(x, w, 3, mode="interp")
    a = np.abs(r) / math.sqrt(max(1.0 - _self_weight(w), 1e-3))
    half = SCATTER_WINDOW_CYCLES // 2
    # Every window's median at once: the shortened windows at the ends are padded with
    # nan, which sorts last, and each takes the middle of its own count of values.
    padded = np.pad(a, half, constant_values=np.nan)
    windows = np.sort(np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1), axis=1)
    i = np.arange(n)
    count = np.minimum(i, half) + np.minimum(n - 1 - i, half) + 1
    return 1.4826 * 0.5 * (windows[i, (count - 1) // 2] + windows[i, count // 2])


def integrated_autocorrelation(r: NDArray[np.float64], max_lag: int = 50) -> float:
    """tau = 1 + 2 sum rho_k of a residual sequence (Sokal window), at least 1."""
    r = r - r.mean()
    n = r.size
    var = float(r @ r) / n
    if n < 4 or var <= 0:
        return 1.0
    tau = 1.0
    for k in range(1, min(max_lag, n // 2)):
        rho = float(r[:-k] @ r[k:]) / ((n - k) * var)
        tau += 2.0 * rho
        if k >= 5 * tau:
            break
    return max(tau, 1.0)


def pooled_autocorrelation(
    residuals: Sequence[NDArray[np.float64]], taus: Sequence[float]
) -> float:
    """One autocorrelation time for several recordings' residuals: each one's `taus`,
    weighted by its share of the cost (1 when there is no cost)."""
    weights = [float(r @ r) for r in residuals]
    return float(np.average(taus, weights=weights)) if sum(weights) > 0 else 1.0


def inflated_sigma(
    jacobian: NDArray[np.float64],
    residuals: NDArray[np.float64],
    tau: float,
    prior_precision: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], float]:
    """1-sigma parameter uncertainties of a least-squares fit of normalised residuals.

    Covariance (J^T J)^-1 (pseudo-inverse), multiplied by the residual variance per
    degree of freedom s^2 (never less than 1: residuals at the noise level have s^2 = 1,
    a model that misses widens its uncertainties) and by the residuals' integrated
    autocorrelation time `tau` (n / tau independent residuals). With a Gaussian prior on
    some parameters, its precision (1 / sigma_prior^2 on the diagonal, 0 elsewhere) is
    added to the data's information J^T J / (s^2 tau) before inverting.

    Returns
    -------
    sigma : ndarray
        Per parameter, in the parameters' units (inf when J^T J cannot be inverted).
    s2 : float
        The residual variance per degree of freedom, dimensionless.
    """
    n, p = residuals.size, jacobian.shape[1]
    s2 = float(residuals @ residuals) / max(n - p, 1)
    try:
        info = jacobian.T @ jacobian / (max(s2, 1.0) * tau)
        if prior_precision is not None:
            info = info + prior_precision
        sigma = np.sqrt(np.clip(np.diag(np.linalg.pinv(info)), 0.0, None))
    except np.linalg.LinAlgError:
        sigma = np.full(p, np.inf)
    return sigma, s2
