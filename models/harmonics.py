"""Per-cycle harmonic analysis of swept stand signals: the one curve-extraction path.

The plate displacement defines the cycles (upward crossings of its midline); in each
cycle every channel is fitted by least squares with a constant, a linear trend and
the first harmonics of that cycle's frequency. The fitted complex amplitude c_n of
harmonic n means x(t) ~ Re(c_n exp(i n omega (t - t_start))).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import NDArray


# nogil: model fits extract several simulated recordings' curves in threads at once.
@nb.njit(cache=True, nogil=True)
def _crossings(t: NDArray, x: NDArray, level: float, hyst: float) -> NDArray:
    """Times of upward crossings of `level`, armed only after x fell below level - hyst."""
    n = x.shape[0]
    out = np.empty(n // 2 + 1)
    k = 0
    armed = False
    for i in range(1, n):
        if x[i - 1] < level - hyst:
            armed = True
        if armed and x[i - 1] < level <= x[i]:
            frac = (level - x[i - 1]) / (x[i] - x[i - 1])
            out[k] = t[i - 1] + frac * (t[i] - t[i - 1])
            k += 1
            armed = False
    return out[:k]


@nb.njit(cache=True, nogil=True)
def _fit_cycles(
    t: NDArray, y: NDArray, edges: NDArray, n_harm: int
) -> tuple[NDArray, NDArray, NDArray]:
    """Least-squares harmonic fit of each channel of `y` (n_ch, n) on each cycle of `edges`."""
    n_ch = y.shape[0]
    n_cyc = edges.shape[0] - 1
    p = 2 + 2 * n_harm
    coef = np.zeros((n_ch, n_cyc, n_harm), dtype=np.complex128)
    mean = np.zeros((n_ch, n_cyc))
    counts = np.zeros(n_cyc, dtype=np.int64)
    i = 0
    n = t.shape[0]
    basis = np.empty(p)
    for k in range(n_cyc):
        t0 = edges[k]
        t1 = edges[k + 1]
        w = 2.0 * np.pi / (t1 - t0)
        tc = 0.5 * (t0 + t1)
        while i < n and t[i] < t0:
            i += 1
        g = np.zeros((p, p))
        r = np.zeros((p, n_ch))
        j = i
        while j < n and t[j] < t1:
            tau = t[j] - t0
            basis[0] = 1.0
            basis[1] = t[j] - tc
            # Higher harmonics by angle addition: one cos and sin per sample, not n_harm.
            c1 = np.cos(w * tau)
            s1 = np.sin(w * tau)
            ch, sh = c1, s1
            for h in range(n_harm):
                basis[2 + 2 * h] = ch
                basis[3 + 2 * h] = sh
                ch, sh = ch * c1 - sh * s1, sh * c1 + ch * s1
            # The normal matrix is symmetric: its upper triangle here, mirrored below.
            for a in range(p):
                ba = basis[a]
                for b in range(a, p):
                    g[a, b] += ba * basis[b]
                for c in range(n_ch):
                    r[a, c] += ba * y[c, j]
            j += 1
        counts[k] = j - i
        if j - i < p + 2:
            continue
        for a in range(p):
            for b in range(a):
                g[a, b] = g[b, a]
        sol = np.linalg.solve(g, r)
        for c in range(n_ch):
            mean[c, k] = sol[0, c]
            for h in range(n_harm):
                coef[c, k, h] = sol[2 + 2 * h, c] - 1j * sol[3 + 2 * h, c]
    return coef, mean, counts


@nb.njit(cache=True, nogil=True, inline="always")
def _basis(t: float, t0: float, tc: float, w: float, n_harm: int, basis: NDArray) -> None:
    """The basis of `_fit_cycles` at time t (constant, trend, harmonics), computed alike."""
    tau = t - t0
    basis[0] = 1.0
    basis[1] = t - tc
    c1 = np.cos(w * tau)
    s1 = np.sin(w * tau)
    ch, sh = c1, s1
    for h in range(n_harm):
        basis[2 + 2 * h] = ch
        basis[3 + 2 * h] = sh
        ch, sh = ch * c1 - sh * s1, sh * c1 + ch * s1


@nb.njit(cache=True, nogil=True)
def _fundamental_weights(
    t: NDArray, t_start: NDArray, t_end: NDArray, n_harm: int
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Per-sample weights w with c_1 = sum w y of each cycle's `_fit_cycles` fundamental.

    The least-squares fit of a cycle is linear in the signal: its fundamental is
    (G^-1 B)_cos - i (G^-1 B)_sin applied to the samples, with B the basis and G = B B^T.
    Returns the real and imaginary weights per sample (zero outside the cycles) and the
    first and one-past-last sample index of each cycle.
    """
    n = t.shape[0]
    n_cyc = t_start.shape[0]
    p = 2 + 2 * n_harm
    wr = np.zeros(n)
    wi = np.zeros(n)
    first = np.zeros(n_cyc, dtype=np.int64)
    stop = np.zeros(n_cyc, dtype=np.int64)
    basis = np.empty(p)
    i = 0
    for k in range(n_cyc):
        t0 = t_start[k]
        t1 = t_end[k]
        w = 2.0 * np.pi / (t1 - t0)
        tc = 0.5 * (t0 + t1)
        while i < n and t[i] < t0:
            i += 1
        j = i
        while j < n and t[j] < t1:
            j += 1
        first[k] = i
        stop[k] = j
        if j - i < p + 2:
            continue
        g = np.zeros((p, p))
        for m in range(i, j):
            _basis(t[m], t0, tc, w, n_harm, basis)
            for a in range(p):
                for b in range(a, p):
                    g[a, b] += basis[a] * basis[b]
        for a in range(p):
            for b in range(a):
                g[a, b] = g[b, a]
        g_inv = np.linalg.inv(g)
        for m in range(i, j):
            _basis(t[m], t0, tc, w, n_harm, basis)
            re = 0.0
            im = 0.0
            for a in range(p):
                re += g_inv[2, a] * basis[a]
                im -= g_inv[3, a] * basis[a]
            wr[m] = re
            wi[m] = im
    return wr, wi, first, stop


@dataclass(frozen=True)
class CycleFit:
    """Per-cycle harmonic fit of several channels over a sweep."""

    t_start_s: NDArray[np.float64]
    t_end_s: NDArray[np.float64]
    f_hz: NDArray[np.float64]
    coef: NDArray[np.complex128]  # (channel, cycle, harmonic): complex amplitude, channel units
    mean: NDArray[np.float64]  # (channel, cycle): the cycle's mean value

    def fundamental(self, channel: int) -> NDArray[np.complex128]:
        """Complex fundamental amplitude of one channel per cycle."""
        return self.coef[channel, :, 0]


def cycle_edges_s(
    t_s: NDArray[np.float64], x: NDArray[np.float64], amplitude: float | None = None
) -> NDArray[np.float64]:
    """Cycle boundaries of an oscillating signal: its upward crossings of the midline, s.

    Parameters
    ----------
    t_s : ndarray
        Sample times, s.
    x : ndarray
        The reference signal (plate displacement), any unit.
    amplitude : float, optional
        Nominal oscillation amplitude in the unit of `x`; estimated from the
        signal's range when not given.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    lo, hi = np.percentile(x, [0.5, 99.5])
    if amplitude is None:
        amplitude = 0.5 * (hi - lo)
    if amplitude <= 0:
        return np.empty(0)
    level = 0.5 * (lo + hi)
    return _crossings(np.ascontiguousarray(t_s, dtype=np.float64), x, level, 0.5 * amplitude)


def fit_cycles(
    t_s: NDArray[np.float64],
    channels: NDArray[np.float64],
    edges_s: NDArray[np.float64],
    n_harmonics: int = 3,
) -> CycleFit:
    """Fit constant, trend and `n_harmonics` harmonics per cycle to each channel.

    Parameters
    ----------
    t_s : ndarray
        Sample times, s.
    channels : ndarray, shape (n_channels, n_samples)
        The signals, in their own units.
    edges_s : ndarray
        Cycle boundaries from `cycle_edges_s`, s.
    n_harmonics : int
        Harmonics fitted per cycle (the fundamental is harmonic 1).
    """
    y = np.ascontiguousarray(np.atleast_2d(channels), dtype=np.float64)
    edges = np.ascontiguousarray(edges_s, dtype=np.float64)
    if edges.shape[0] < 2:
        empty = np.empty(0)
        return CycleFit(
            empty,
            empty,
            empty,
            np.empty((y.shape[0], 0, n_harmonics), complex),
            np.empty((y.shape[0], 0)),
        )
    coef, mean, counts = _fit_cycles(
        np.ascontiguousarray(t_s, dtype=np.float64), y, edges, n_harmonics
    )
    ok = counts >= 2 * n_harmonics + 4
    t0, t1 = edges[:-1][ok], edges[1:][ok]
    return CycleFit(
        t_start_s=t0,
        t_end_s=t1,
        f_hz=1.0 / (t1 - t0),
        coef=coef[:, ok, :],
        mean=mean[:, ok],
    )


def rundown_mask(fit: CycleFit, hold_tolerance: float = 0.03) -> NDArray[np.bool_]:
    """Cycles of the run-down: those after the last cycle near the top (hold) frequency.

    The spin-up also passes through the diagnostic band, but with the car's transient
    response; only the run-down, entered from the steady 25 Hz hold, is analysed.
    """
    if fit.f_hz.size == 0:
        return np.zeros(0, dtype=bool)
    top = fit.f_hz.max()
    last_hold = np.nonzero(fit.f_hz >= (1 - hold_tolerance) * top)[0][-1]
    mask = np.zeros(fit.f_hz.shape, dtype=bool)
    mask[last_hold + 1 :] = True
    return mask


def rundown_fit(
    t_s: NDArray[np.float64],
    reference: NDArray[np.float64],
    channels: NDArray[np.float64],
    n_harmonics: int = 3,
    amplitude: float | None = None,
) -> tuple[CycleFit, CycleFit]:
    """Per-cycle fit of `channels` over the whole test, and restricted to the run-down.

    Parameters
    ----------
    t_s : ndarray
        Sample times, s.
    reference : ndarray
        The signal whose cycles define the frequency (plate displacement), m.
    channels : ndarray, shape (n_channels, n_samples)
        Channels to fit; include `reference` itself to get its own amplitude.
    n_harmonics : int
        Harmonics fitted per cycle.
    amplitude : float, optional
        Nominal amplitude of `reference`, for the crossing hysteresis.
    """
    edges = cycle_edges_s(t_s, reference, amplitude)
    full = fit_cycles(t_s, channels, edges, n_harmonics)
    m = rundown_mask(full)
    down = CycleFit(
        t_start_s=full.t_start_s[m],
        t_end_s=full.t_end_s[m],
        f_hz=full.f_hz[m],
        coef=full.coef[:, m, :],
        mean=full.mean[:, m],
    )
    return full, down


@dataclass(frozen=True)
class FundamentalProjector:
    """The per-cycle fundamental of `fit_cycles` on fixed cycles, as a linear map.

    Signals that share one reference (model runs on one plate motion) share its cycles;
    their fundamentals are then weighted sums of the samples, computed once per cycle set.
    """

    f_hz: NDArray[np.float64]  # cycle frequencies
    weights: NDArray[np.complex128]  # per sample from `start` to `stop`
    offsets: NDArray[np.int64]  # first sample of each cycle, from `start`
    start: int
    stop: int

    @property
    def cycle_samples(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Each cycle's first sample and the sample after its last (absolute indices)."""
        first = self.start + self.offsets
        return first, np.r_[first[1:], self.stop]

    def fundamentals(self, y: NDArray[np.float64]) -> NDArray[np.complex128]:
        """Complex fundamental amplitude per cycle of `y` (..., n_samples), in y's unit."""
        seg = np.asarray(y)[..., self.start : self.stop] * self.weights
        return np.add.reduceat(seg, self.offsets, axis=-1)


def fundamental_projector(
    t_s: NDArray[np.float64],
    t_start_s: NDArray[np.float64],
    t_end_s: NDArray[np.float64],
    n_harmonics: int = 3,
) -> FundamentalProjector:
    """The linear map of signals sampled at `t_s` to their fundamentals on given cycles.

    Parameters
    ----------
    t_s : ndarray
        Sample times, s.
    t_start_s, t_end_s : ndarray
        Start and end of each cycle (increasing, not overlapping, each with at least
        2 n_harmonics + 4 samples: the cycles `fit_cycles` keeps), s.
    n_harmonics : int
        Harmonics of the per-cycle fit the fundamental comes from.
    """
    t0 = np.ascontiguousarray(t_start_s, dtype=np.float64)
    if t0.size == 0:
        raise ValueError("no cycles to project on")
    wr, wi, first, stop = _fundamental_weights(
        np.ascontiguousarray(t_s, dtype=np.float64),
        t0,
        np.ascontiguousarray(t_end_s, dtype=np.float64),
        n_harmonics,
    )
    lo, hi = int(first[0]), int(stop[-1])
    return FundamentalProjector(
        f_hz=1.0 / (np.asarray(t_end_s, float) - t0),
        weights=(wr + 1j * wi)[lo:hi],
        offsets=first - lo,
        start=lo,
        stop=hi,
    )
