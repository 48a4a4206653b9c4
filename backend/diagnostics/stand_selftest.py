"""Stand self-test: plate moving mass m3 and force-channel delay from an empty-plate run.

With no wheel on the plate the stand measures only the plate itself, F_opm = m3 (zeta'' + g)
(domain.md section 2), with the force sampled `delay` later than the displacement. Per
plate cycle of the hold and the run-down the fundamentals then obey

    F_md,1 = m3 * zeta''_1 * exp(-i omega delay),

so the amplitude ratio gives m3 and the phase slope against omega gives the delay, as the
EGEA specification's dynamic calibration does. The rest-period force gives m3 a second
time (statically), which catches anything else lying on the plate.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.recording import (
    RecordingError,
    static_reaction_n,
)
from backend.diagnostics.signals import AnalysisError
from backend.i18n import DEFAULT_LANGUAGE, Language, Msg, text
from models.harmonics import cycle_edges_s, fit_cycles, rundown_mask
from models.recording import Recording
from models.vehicle import G

# Cycles used for the fit: below 8 Hz the plate force m3 omega^2 A (110 N for 14.5 kg at
# 8 Hz) is no longer large against the 10 N force noise; 26 Hz keeps the 25 Hz hold.
FIT_BAND_HZ = (8.0, 26.0)
# Cycles within this fraction of the top frequency are the hold (as in `rundown_mask`).
HOLD_TOLERANCE = 0.03
MIN_CYCLES = 10
# A plate moving less than this (half peak-to-peak) is not excited: its "cycles" would be
# sensor noise. The test's amplitude is 3 mm.
MIN_EXCITATION_AMPLITUDE_M = 0.5e-3
# A static reaction above this mass times g is a wheel (100 daN and up), not a bare plate.
MAX_EMPTY_PLATE_MASS_KG = 100.0
# Static and dynamic mass further apart than this: something else lies on the plate.
MASS_AGREEMENT_KG = 0.5
# The accelerometer's per-cycle amplitude against omega^2 times the displacement's: off
# by more than the first, m3 is off as much (warning); by the second, the channel is dead
# or in another unit (refused).
ACCELEROMETER_SCALE_WARN = 0.02
ACCELEROMETER_SCALE_REFUSE = 0.5
# The free-intercept check of the phase fit warns only beyond 3 sigma and this many
# radians (0.3 deg): a pure delay extrapolates to zero phase at 0 Hz.
PHASE_INTERCEPT_TOLERANCE_RAD = 5e-3


@dataclass(frozen=True)
class StandCalibration:
    """The self-test result: plate moving mass and force-channel delay with 1-sigma errors."""

    plate_mass_kg: float
    plate_mass_uncertainty_kg: float
    force_delay_s: float
    force_delay_uncertainty_s: float
    static_mass_kg: float  # rest-period force / g
    acceleration_source: str  # "accelerometer" or "derived" (from the displacement)
    n_cycles: int
    warnings: list[str] = field(default_factory=list)
    # The warnings as messages, to word them in another language (`to_dict(language)`).
    words: list[Msg | str] = field(default_factory=list, repr=False, compare=False)

    def to_dict(self, language: Language = DEFAULT_LANGUAGE) -> dict[str, Any]:
        """The result as a JSON-ready dict (keys as the fields), the warnings in `language`."""
        out = asdict(self)
        del out["words"]
        if language != DEFAULT_LANGUAGE and len(self.words) == len(self.warnings):
            out["warnings"] = [text(w, language) for w in self.words]
        return out

    def with_warnings_first(self, words: list[Msg | str]) -> StandCalibration:
        """The result with the reader's warnings before its own."""
        return replace(
            self,
            warnings=[text(w) for w in words] + self.warnings,
            words=[*words, *self.words],
        )


@dataclass(frozen=True)
class _WeightedFit:
    """A weighted least-squares line y = intercept + slope * x with 1-sigma errors."""

    slope: float
    slope_sigma: float
    intercept: float
    intercept_sigma: float


def _weighted_line(
    x: NDArray[np.float64], y: NDArray[np.float64], w: NDArray[np.float64], intercept: bool
) -> _WeightedFit:
    """Weighted least squares of y on x (through 0 unless `intercept`), sigma from residuals."""
    a = np.column_stack([np.ones_like(x), x]) if intercept else x[:, None]
    sw = np.sqrt(w)
    coef, *_ = np.linalg.lstsq(a * sw[:, None], y * sw, rcond=None)
    resid = y - a @ coef
    dof = max(x.size - a.shape[1], 1)
    s2 = float(np.sum(w * resid**2)) / dof
    cov = s2 * np.linalg.inv(a.T @ (a * w[:, None]))
    sig = np.sqrt(np.diag(cov))
    if intercept:
        return _WeightedFit(float(coef[1]), float(sig[1]), float(coef[0]), float(sig[0]))
    return _WeightedFit(float(coef[0]), float(sig[0]), 0.0, 0.0)


def _static_reaction_n(rec: Recording) -> float:
    """N_stm measured in the rest period; the metadata's static_force_N only when there is none."""
    try:
        # The rest period is what the self-test checks, so it wins over the metadata.
        n_stm, _ = static_reaction_n(replace(rec.meta, static_force_n=None), rec.channels)
    except RecordingError:
        if rec.meta.static_force_n is None:
            raise
        n_stm = rec.meta.static_force_n
    return float(n_stm)


def calibrate_stand(rec: Recording) -> StandCalibration:
    """Plate moving mass m3 and force-channel delay from an empty-plate recording.

    Parameters
    ----------
    rec : Recording
        A stand run with no wheel on the plate: rest, spin-up, hold and run-down, with
        the plate displacement, m, the plate force, N, and optionally the plate
        acceleration, m/s^2.

    Returns
    -------
    StandCalibration
        m3, kg, and the delay, s (positive: the force is sampled later than the
        displacement), with 1-sigma uncertainties from the fit residuals, and the
        static mass, kg. Raises `AnalysisError` (code ``wheel_on_plate``,
        ``no_excitation``, ``accelerometer_mismatch`` or ``force_inverted``) or
        `RecordingError` (``no_rest_period``).
    """
    t = rec.time_s - rec.time_s[0]
    zeta = rec.plate_displacement_m
    static_mass_kg = _static_reaction_n(rec) / G
    if static_mass_kg > MAX_EMPTY_PLATE_MASS_KG:
        raise AnalysisError(
            "wheel_on_plate",
            Msg(
                "the plate carries {static_mass_kg:.0f} kg at rest (more than "
                "{MAX_EMPTY_PLATE_MASS_KG:.0f} kg): a wheel is on it; the self-test "
                "needs an empty plate",
                static_mass_kg=static_mass_kg,
                MAX_EMPTY_PLATE_MASS_KG=MAX_EMPTY_PLATE_MASS_KG,
            ),
        )
    lo, hi = np.percentile(zeta, [0.5, 99.5])
    if 0.5 * (hi - lo) < MIN_EXCITATION_AMPLITUDE_M:
        raise AnalysisError(
            "no_excitation",
            Msg(
                "the plate moves only {value:.2f} mm (half peak-to-peak): no "
                "excitation to measure the plate mass from",
                value=0.5e3 * (hi - lo),
            ),
        )

    acc = rec.plate_acceleration_m_s2
    # The per-cycle fit has its own constant term, so the fundamental of F_opm is that of
    # F_md = F_opm - N_stm: no need to subtract the static reaction first.
    chans = [zeta, rec.plate_force_n] + ([] if acc is None else [acc])
    fit = fit_cycles(t, np.vstack(chans), cycle_edges_s(t, zeta))
    omega = 2 * np.pi * fit.f_hz
    use = (fit.f_hz >= FIT_BAND_HZ[0]) & (fit.f_hz <= FIT_BAND_HZ[1])
    if fit.f_hz.size:
        # Hold and run-down only: the spin-up is a fast, uneven chirp.
        hold = fit.f_hz >= (1 - HOLD_TOLERANCE) * fit.f_hz.max()
        use &= hold | rundown_mask(fit, HOLD_TOLERANCE)
    n = int(use.sum())
    if n < MIN_CYCLES:
        raise AnalysisError(
            "no_excitation",
            Msg(
                "only {n} plate cycles of the hold and run-down lie in "
                "{value:g}-{value2:g} Hz (at least {MIN_CYCLES} needed)",
                n=n,
                value=FIT_BAND_HZ[0],
                value2=FIT_BAND_HZ[1],
                MIN_CYCLES=MIN_CYCLES,
            ),
        )
    # zeta''_1 = -omega^2 zeta_1 holds for a steady sine. In a sweep the cycle's amplitude
    # omega^2 grows or shrinks across the cycle and zeta'' has an omega_dot term; each
    # shifts the fitted fundamental by i omega_dot zeta_1 (checked on simulated run-downs:
    # the phase error drops from 2 omega_dot/omega^2, 2 mrad at 17 Hz, to 0.03 mrad).
    # Fitting the displacement avoids differentiating its noise.
    t_mid = 0.5 * (fit.t_start_s + fit.t_end_s)
    omega_dot = np.gradient(omega, t_mid) if omega.size > 1 else np.zeros_like(omega)
    derived_1 = ((-(omega**2) + 2j * omega_dot) * fit.fundamental(0))[use]
    f_1, w = fit.fundamental(1)[use], omega[use]
    warnings: list[Msg | str] = []
    if acc is None:
        acc_1, source = derived_1, "derived"
    else:
        acc_1, source = fit.fundamental(2)[use], "accelerometer"
        scale = float(np.median(np.abs(acc_1) / np.abs(derived_1)))
        if abs(scale - 1) > ACCELEROMETER_SCALE_REFUSE:
            raise AnalysisError(
                "accelerometer_mismatch",
                Msg(
                    "the plate accelerometer reads {scale:.2f} times the acceleration of "
                    "the plate displacement: the channel is dead, clipped or not in m/s^2",
                    scale=scale,
                ),
            )
        if abs(scale - 1) > ACCELEROMETER_SCALE_WARN:
            warnings.append(
                Msg(
                    "the plate accelerometer reads {pct:+.1f} % against the plate "
                    "displacement: the plate mass is off by as much if the accelerometer is wrong",
                    pct=100 * (scale - 1),
                )
            )

    mass = _weighted_line(np.abs(acc_1), np.abs(f_1), np.ones(n), intercept=False)
    phase = np.angle(f_1 / acc_1)
    amp2 = np.abs(f_1) ** 2
    if np.sum(amp2 * np.cos(phase)) <= 0:
        raise AnalysisError(
            "force_inverted",
            Msg(
                "the plate force is in anti-phase with the plate acceleration: the "
                "force channel's sign (or the displacement's) is inverted"
            ),
        )
    # Unwrap along frequency from the lowest one, whose phase -omega delay is the smallest.
    order = np.argsort(w)
    phase[order] = np.unwrap(phase[order])
    # Phase noise is sigma_F / |F_1| per cycle: weight by the amplitude squared.
    delay = _weighted_line(w, -phase, amp2, intercept=False)
    free = _weighted_line(w, -phase, amp2, intercept=True)

    if abs(static_mass_kg - mass.slope) > MASS_AGREEMENT_KG:
        warnings.append(
            Msg(
                "static mass {static_kg:.2f} kg (rest-period force / g) and dynamic mass "
                "{dynamic_kg:.2f} kg differ by more than {limit_kg} kg: is something else on "
                "the plate, or does the force channel have a zero offset?",
                static_kg=static_mass_kg,
                dynamic_kg=mass.slope,
                limit_kg=MASS_AGREEMENT_KG,
            )
        )
    if abs(free.intercept) > max(3 * free.intercept_sigma, PHASE_INTERCEPT_TOLERANCE_RAD):
        warnings.append(
            Msg(
                "the force phase extrapolates to {deg:+.2f} deg (+/- {sigma:.2f}) at 0 Hz "
                "instead of 0: the force channel's lag is not a pure delay (a filter?), the "
                "delay is its best fit",
                deg=float(np.degrees(-free.intercept)),
                sigma=float(np.degrees(free.intercept_sigma)),
            )
        )
    return StandCalibration(
        plate_mass_kg=mass.slope,
        plate_mass_uncertainty_kg=mass.slope_sigma,
        force_delay_s=delay.slope,
        force_delay_uncertainty_s=delay.slope_sigma,
        static_mass_kg=float(static_mass_kg),
        acceleration_source=source,
        n_cycles=n,
        warnings=[text(w) for w in warnings],
        words=warnings,
    )
