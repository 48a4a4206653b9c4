"""Sensor faults as candidates: the simulated stand's channels made to err like the measured.

A gap between simulation and measurement need not be a missing physical effect: the
stand's force channel may lag its displacement channel, or carry mains hum. A sensor
candidate puts the fault into the simulated stand recording before the measurement's
own curve extraction, so it is fitted and scored like any effect:

- `channel_delay`: the simulated force channel is sampled `force_delay_s` late (a cubic
  spline, as the engine's own delayed sensor), beyond the delay the analysis already
  removed from the measurement. One lag for all recordings of the run (one stand).
- `mains_interference`: mains lines on the force channel. Their amplitudes and phases
  enter the force linearly, so they are solved in closed form at every evaluation
  (least squares of the measured minus the simulated dynamic force on the line and its
  2nd and 3rd harmonics) from the end of the rest period on (where the plate moves:
  hum that only the running motor brings is there, and the rest period's check in
  quality.mains cannot see it); the line's frequency is found once per recording (at
  the candidate's first evaluation, against that model), in the spectrum of that
  difference, within `SEARCH_HALFWIDTH_HZ` of 50 and of 60 Hz. Where the analysis
  already notched the measurement's hum (quality.mains), the same solution takes the
  model's steady content at the lines out, much as the notch did.

The physics does not depend on the sensors, so a car's simulation is kept
(`TRUTHS_KEPT`) and a sensor parameter's Jacobian column costs only an extraction.
"""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from backend.diagnostics.curves import SweepCurves, sweep_curves
from backend.diagnostics.prepared import PreparedRecording
from backend.diagnostics.quality.mains import HARMONICS, MAINS_HZ, SEARCH_HALFWIDTH_HZ
from backend.diagnostics.recording import rest_end_index
from backend.diagnostics.replay_fit import FIT_BAND_HZ, ReplayModel, Target
from backend.diagnostics.signals import AnalysisError, StandSignals, stand_signals
from models.quarter_car import QuarterCar
from models.simulate import Truth, run, run_many, to_recording

TRUTHS_KEPT = 8  # simulations kept per recording: a Jacobian's base point and its trials
SEARCH_STEP_HZ = 0.01  # the zero-padded spectrum's bin for the line's frequency
# Parameters each recording's mains lines add to the model: amplitude and phase of each
# harmonic, and the line's frequency.
MAINS_PARAMETERS = 2 * len(HARMONICS) + 1


@dataclass(frozen=True)
class SensedCar:
    """A car on a simulated stand with sensor faults: force lag (s), mains lines or not."""

    car: QuarterCar
    force_delay_s: float = 0.0
    mains: bool = False

    @property
    def theta1(self) -> float:
        """The car's relative damping (the sensors do not change it)."""
        return self.car.theta1


@dataclass(frozen=True)
class MainsFit:
    """The mains lines solved on one recording: frequency and each harmonic's amplitude."""

    f_hz: float
    amplitudes_n: tuple[float, ...]  # of HARMONICS, N
    sigma_n: float  # 1 sigma of each amplitude, N

    @property
    def amplitude_n(self) -> float:
        """The fundamental's amplitude, N."""
        return self.amplitudes_n[0]


def _design(t: NDArray[np.float64], f_hz: float) -> NDArray[np.float64]:
    """Columns of the least-squares fit: a constant, then cos and sin of each harmonic."""
    cols = [np.ones_like(t)]
    for k in HARMONICS:
        w = 2.0 * np.pi * k * f_hz * t
        cols += [np.cos(w), np.sin(w)]
    return np.column_stack(cols)


def mains_frequency(t: NDArray[np.float64], x: NDArray[np.float64], fs_hz: float) -> float:
    """The strongest line within `SEARCH_HALFWIDTH_HZ` of 50 or 60 Hz in `x`, Hz."""
    n = x.size
    nfft = 1 << int(np.ceil(np.log2(max(n, fs_hz / SEARCH_STEP_HZ))))
    amp = np.abs(np.fft.rfft(x - np.mean(x), nfft))
    f = np.fft.rfftfreq(nfft, 1.0 / fs_hz)
    best, best_amp = MAINS_HZ[0], -1.0
    for base in MAINS_HZ:
        window = np.nonzero(np.abs(f - base) <= SEARCH_HALFWIDTH_HZ)[0]
        if window.size and amp[window].max() > best_amp:
            i = int(window[np.argmax(amp[window])])
            # The peak between bins: a parabola through the log amplitudes around it.
            y = np.log(amp[i - 1 : i + 2] + 1e-300)
            curv = y[0] - 2.0 * y[1] + y[2]
            shift = 0.5 * (y[0] - y[2]) / curv if curv < 0 else 0.0
            best, best_amp = float(f[i] + shift * (f[1] - f[0])), float(amp[i])
    return best


def fit_mains(
    t: NDArray[np.float64], difference: NDArray[np.float64], f_hz: float
) -> tuple[MainsFit, NDArray[np.float64]]:
    """The lines at `f_hz` and its harmonics in `difference` (N): the fit and the hum (N)."""
    a = _design(t, f_hz)
    coef, *_ = np.linalg.lstsq(a, difference, rcond=None)
    hum = a[:, 1:] @ coef[1:]
    rest = difference - a @ coef
    sigma = float(np.std(rest)) * np.sqrt(2.0 / t.size)
    amps = tuple(float(np.hypot(c, s)) for c, s in zip(coef[1::2], coef[2::2], strict=True))
    return MainsFit(f_hz, amps, sigma), hum


def _delayed(t: NDArray[np.float64], x: NDArray[np.float64], delay_s: float) -> NDArray:
    """x sampled `delay_s` late (cubic spline; the ends held)."""
    return CubicSpline(t, x)(np.clip(t - delay_s, t[0], t[-1]))


class SensedReplayModel(ReplayModel):
    """A replay model whose cars may be `SensedCar`s (plain QuarterCars as before)."""

    def __init__(
        self,
        prep: PreparedRecording,
        band_hz: tuple[float, float] = FIT_BAND_HZ,
        target: Target | None = None,
    ):
        super().__init__(prep, band_hz, target)
        self._truths: OrderedDict[QuarterCar, Truth] = OrderedDict()
        self._truth_lock = threading.Lock()
        self._mains_hz: float | None = None
        self._moving = slice(rest_end_index(self.prep.recording.channels), None)
        self.mains_fits: dict[SensedCar, MainsFit] = {}

    def simulate(self, cars: Sequence[QuarterCar], parallel: bool = True) -> None:
        """Plain cars as the replay model does; sensed cars from their car's simulation."""
        plain = [c for c in cars if not isinstance(c, SensedCar)]
        if plain:
            super().simulate(plain, parallel)
        sensed: list[SensedCar] = [
            c
            for c in self.pending(cars)
            if isinstance(c, SensedCar)  # type: ignore[misc]
        ]
        if not sensed:
            return
        truths = self._truths_of(list(dict.fromkeys(c.car for c in sensed)), parallel)
        for c in sensed:
            curves = self._sensed_curves(c, truths[c.car])
            self._seen[c] = (curves, self.target.residuals(curves))  # type: ignore[index]

    def _truths_of(self, cars: list[QuarterCar], parallel: bool) -> dict[QuarterCar, Truth]:
        with self._truth_lock:
            known = {qc: self._truths[qc] for qc in cars if qc in self._truths}
        todo = [qc for qc in cars if qc not in known]
        if todo:
            new = (
                run_many(todo, self.exc)
                if parallel and len(todo) > 1
                else [run(qc, self.exc) for qc in todo]
            )
            with self._count_lock:
                self.n_evaluations += len(todo)
            known.update(zip(todo, new, strict=True))
        with self._truth_lock:
            for qc in cars:
                self._truths[qc] = known[qc]
                self._truths.move_to_end(qc)
            while len(self._truths) > TRUTHS_KEPT:
                self._truths.popitem(last=False)
        return known

    def _sensed_curves(self, c: SensedCar, truth: Truth) -> SweepCurves | None:
        """The sensed car's curves: its stand recording with the faults, then the extraction."""
        if not np.all(np.isfinite(truth.contact_force_n)):
            return None
        rec = to_recording(c.car, truth, self.sensors)
        if c.force_delay_s:
            t = rec.time_s
            force = _delayed(t, rec.plate_force_n, c.force_delay_s)
            rec = dataclasses.replace(rec, channels={**rec.channels, "plate_force_N": force})
        try:
            sig = stand_signals(rec)
            if c.mains:
                sig = self._with_mains(c, sig)
            return sweep_curves(sig)
        except AnalysisError:
            return None

    def _with_mains(self, c: SensedCar, sig: StandSignals) -> StandSignals:
        """The model's signals with the measured recording's mains lines added."""
        measured = self.prep.signals
        if measured.f_md_n.size != sig.f_md_n.size:
            return sig
        moving = self._moving
        t, difference = sig.t_s[moving], (measured.f_md_n - sig.f_md_n)[moving]
        if self._mains_hz is None:
            self._mains_hz = mains_frequency(t, difference, sig.sample_rate_hz)
        fit, part = fit_mains(t, difference, self._mains_hz)
        self.mains_fits[c] = fit
        hum = np.zeros_like(sig.f_md_n)
        hum[moving] = part
        return dataclasses.replace(sig, f_md_n=sig.f_md_n + hum, f_dz_n=sig.f_dz_n + hum)
