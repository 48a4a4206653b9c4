"""Per-cycle curves of the run-down: Phi(f), Phi_m(f), dynamic stiffness, harmonics, adhesion."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.signal import sosfiltfilt

from backend.diagnostics.signals import AnalysisError, StandSignals, lowpass_sos
from backend.i18n import Msg
from models.harmonics import CycleFit, FundamentalProjector, fundamental_projector, rundown_fit
from models.phase import phase_angle_deg, uncorrected_phase_angle_deg

ADHESION_LOWPASS_HZ = 30.0  # domain.md section 8: per-cycle minimum of F_op low-passed at 30 Hz
CONTACT_LOST_FRACTION_OF_LOAD = 0.02  # F_op below 2 % of N_st counts as the tyre off the plate
N_HARMONICS = 3
MIN_RUNDOWN_CYCLES = 10


@dataclass(frozen=True)
class SweepCurves:
    """Everything the diagnosis reads from the run-down, one value per plate cycle."""

    f_hz: NDArray[np.float64]
    t_s: NDArray[np.float64]  # cycle centre times
    ratio_dz: NDArray[np.complex128]  # F_dz / zeta fundamental, N/m
    ratio_md: NDArray[np.complex128]  # F_md / zeta fundamental, N/m
    phi_deg: NDArray[np.float64]
    phi_uncorrected_deg: NDArray[np.float64]
    f_dz_amplitude_n: NDArray[np.float64]
    zeta_amplitude_m: NDArray[np.float64]
    harmonic2_rel: NDArray[np.float64]  # |2nd| / |1st| of F_dz
    harmonic3_rel: NDArray[np.float64]
    # (cycle, harmonic 2..N): c_n of F_dz relative to its fundamental, phase taken from the
    # fundamental's (so the value describes the waveform, not where the cycle starts).
    harmonics_dz: NDArray[np.complex128]
    f_op_min_n: NDArray[np.float64]  # per-cycle minimum of the low-passed contact force
    contact_loss_fraction: NDArray[np.float64]
    hold_f_dz_amplitude_n: float  # H25: F_dz fundamental amplitude in the 25 Hz hold
    hold_zeta_amplitude_m: float
    hold_frequency_hz: float
    static_load_n: float

    @property
    def dyn_stiffness_n_per_m(self) -> NDArray[np.float64]:
        return np.abs(self.ratio_dz)

    def in_band(self, band_hz: tuple[float, float]) -> NDArray[np.bool_]:
        return (self.f_hz >= band_hz[0]) & (self.f_hz <= band_hz[1])


def _per_cycle_min(x: NDArray, t: NDArray, t0: NDArray, t1: NDArray) -> NDArray:
    i0 = np.searchsorted(t, t0)
    i1 = np.searchsorted(t, t1)
    out = np.minimum.reduceat(x, i0)
    # reduceat runs to the next start; cycles are contiguous so that is the cycle's end.
    out[i1 <= i0] = np.nan
    return out


def _per_cycle_mean(x: NDArray, t: NDArray, t0: NDArray, t1: NDArray) -> NDArray:
    i0 = np.searchsorted(t, t0)
    i1 = np.searchsorted(t, t1)
    sums = np.add.reduceat(x, i0)
    n = np.diff(np.r_[i0, x.size])
    return np.where(i1 > i0, sums / np.maximum(n, 1), np.nan)


def _check_rundown(down: CycleFit) -> None:
    if down.f_hz.size < MIN_RUNDOWN_CYCLES:
        raise AnalysisError(
            "no_rundown",
            Msg(
                "found {size} plate cycles after the hold: the recording has no run-down",
                size=down.f_hz.size,
            ),
        )


def sweep_curves(sig: StandSignals) -> SweepCurves:
    """Fit every plate cycle and derive the curves of the run-down."""
    full, down = rundown_fit(
        sig.t_s, sig.zeta_m, np.vstack([sig.zeta_m, sig.f_dz_n, sig.f_md_n]), N_HARMONICS
    )
    _check_rundown(down)
    z1 = down.fundamental(0)
    ratio_dz = down.fundamental(1) / z1
    ratio_md = down.fundamental(2) / z1
    phi = phase_angle_deg(down.f_hz, ratio_dz)
    phi_m = uncorrected_phase_angle_deg(phi, ratio_dz, ratio_md)
    f_dz_h = down.coef[1]
    a1 = np.abs(f_dz_h[:, 0])
    turn = np.conj(f_dz_h[:, :1]) / a1[:, None]
    n = np.arange(2, N_HARMONICS + 1)
    harmonics = f_dz_h[:, 1:] * turn**n / a1[:, None]
    f_op = _lowpass(sig.f_dz_n, sig.sample_rate_hz) + sig.static_load_n
    f_op_min = _per_cycle_min(f_op, sig.t_s, down.t_start_s, down.t_end_s)
    lost = (f_op < CONTACT_LOST_FRACTION_OF_LOAD * sig.static_load_n).astype(float)
    loss = _per_cycle_mean(lost, sig.t_s, down.t_start_s, down.t_end_s)
    h_amp, h_zeta, h_f = _hold(full, down)
    return SweepCurves(
        f_hz=down.f_hz,
        t_s=0.5 * (down.t_start_s + down.t_end_s),
        ratio_dz=ratio_dz,
        ratio_md=ratio_md,
        phi_deg=phi,
        phi_uncorrected_deg=phi_m,
        f_dz_amplitude_n=a1,
        zeta_amplitude_m=np.abs(z1),
        harmonic2_rel=np.abs(f_dz_h[:, 1]) / a1,
        harmonic3_rel=np.abs(f_dz_h[:, 2]) / a1,
        harmonics_dz=harmonics,
        f_op_min_n=f_op_min,
        contact_loss_fraction=loss,
        hold_f_dz_amplitude_n=h_amp,
        hold_zeta_amplitude_m=h_zeta,
        hold_frequency_hz=h_f,
        static_load_n=sig.static_load_n,
    )


def _lowpass(x: NDArray, fs: float) -> NDArray:
    return sosfiltfilt(lowpass_sos(ADHESION_LOWPASS_HZ, fs), x)


def _hold_cycles(full: CycleFit, down: CycleFit) -> NDArray[np.int64]:
    """Indices in `full` of the steady top-frequency hold's cycles (after it settled)."""
    top = full.f_hz.max()
    hold = (full.f_hz >= 0.97 * top) & (full.t_end_s <= down.t_start_s[0] + 1e-9)
    if hold.sum() < 3:
        raise AnalysisError("no_hold", Msg("the recording has no steady hold at the top frequency"))
    # Skip the first cycles of the hold: the car is still settling from the spin-up.
    idx = np.nonzero(hold)[0]
    return idx[len(idx) // 3 :]


def _hold(full: CycleFit, down: CycleFit) -> tuple[float, float, float]:
    """F_dz and zeta fundamental amplitudes over the steady top-frequency hold (median)."""
    idx = _hold_cycles(full, down)
    return (
        float(np.median(np.abs(full.coef[1, idx, 0]))),
        float(np.median(np.abs(full.coef[0, idx, 0]))),
        float(np.median(full.f_hz[idx])),
    )


@dataclass(frozen=True)
class PhaseCurves:
    """The run-down's per-cycle F_dz/zeta and Phi(f): what a model fit compares."""

    f_hz: NDArray[np.float64]
    ratio_dz: NDArray[np.complex128]  # F_dz / zeta fundamental, N/m
    phi_deg: NDArray[np.float64]


class RundownProjector:
    """`sweep_curves`' F_dz/zeta and Phi for F_dz signals on one plate motion, fast.

    Model runs on one replayed plate motion share its cycles: the per-cycle fit of
    F_dz is then a fixed linear map (`models.harmonics.FundamentalProjector`), and the
    curves of a run cost a weighted sum of its samples instead of a fit per cycle. The
    same cycles, fit and conventions as `sweep_curves` (to rounding).

    Raises
    ------
    AnalysisError
        As `sweep_curves` would for any signal on this plate motion: "no_rundown" or
        "no_hold".
    """

    def __init__(self, t_s: NDArray[np.float64], zeta_m: NDArray[np.float64]):
        full, down = rundown_fit(t_s, zeta_m, zeta_m[None, :], N_HARMONICS)
        _check_rundown(down)
        _hold_cycles(full, down)
        self.projector: FundamentalProjector = fundamental_projector(
            t_s, down.t_start_s, down.t_end_s, N_HARMONICS
        )
        self.f_hz = self.projector.f_hz
        self.zeta_fundamental_m = self.projector.fundamentals(zeta_m)

    def ratio_dz(self, f_dz_n: NDArray[np.float64]) -> NDArray[np.complex128]:
        """F_dz/zeta fundamental per cycle of one signal or of rows (..., n_samples), N/m."""
        return self.projector.fundamentals(f_dz_n) / self.zeta_fundamental_m

    def curves(
        self, f_dz_n: NDArray[np.float64], from_sample: int = 0, to_sample: int | None = None
    ) -> PhaseCurves:
        """The phase curves of one F_dz signal (N) on this plate motion.

        A signal simulated only from sample `from_sample` on (up to `to_sample`) gives the
        cycles before it the first simulated cycle's ratio, so that Phi unwraps from
        there (and the cycles after it the last one's).
        """
        ratio = self.ratio_dz(f_dz_n)
        first, end = self.projector.cycle_samples
        if from_sample > 0:
            k = min(int(np.searchsorted(first, from_sample)), ratio.size - 1)
            ratio[:k] = ratio[k]
        if to_sample is not None:
            k = max(int(np.searchsorted(end, to_sample, side="right")), 1)
            ratio[k:] = ratio[k - 1]
        return PhaseCurves(self.f_hz, ratio, phase_angle_deg(self.f_hz, ratio))


def eusama_adhesion(curves: SweepCurves, band_hz: tuple[float, float]) -> tuple[float, int]:
    """EUSAMA adhesion (domain.md section 8) and the cycle where it occurs.

    Returns
    -------
    tuple of (float, int)
        The smallest per-cycle minimum of F_op in `band_hz` over N_st, %, never below 0;
        and the index of that cycle in the curves.
    """
    fop = np.where(curves.in_band(band_hz), curves.f_op_min_n, np.nan)
    k = int(np.nanargmin(fop))
    return max(0.0, float(fop[k] / curves.static_load_n * 100.0)), k
