"""From a stand recording to the corrected force signals the phase analysis works on."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt

from backend.diagnostics.errors import CodedError
from backend.diagnostics.recording import static_reaction_n
from backend.i18n import Msg
from models.recording import Recording
from models.vehicle import G

# Derived plate acceleration: the displacement is low-passed (zero phase) first so that
# sensor noise is not amplified; 60 Hz leaves the 25 Hz fundamental within 0.1 %.
DERIVED_ACCELERATION_CUTOFF_HZ = 60.0


class AnalysisError(CodedError, ValueError):
    """A recording that passed the format checks but cannot be analysed, with a code.

    It has the fields of a RecordingError (no line, column or finding), so the edges show
    both alike.
    """

    def __init__(self, code: str, message: str) -> None:
        super().__init__(code, message, line=None, column=None, found=None)


@dataclass(frozen=True)
class StandSignals:
    """A recording's signals with the static load removed and the plate inertia corrected."""

    t_s: NDArray[np.float64]
    zeta_m: NDArray[np.float64]
    f_md_n: NDArray[np.float64]  # measured dynamic force F_opm - N_stm
    f_dz_n: NDArray[np.float64]  # corrected dynamic tyre force F_md - m3 zeta''
    zeta_ddot_m_s2: NDArray[np.float64]
    static_reaction_n: float  # N_stm
    static_load_n: float  # N_st = N_stm - m3 g
    plate_mass_kg: float
    acceleration_source: str  # "accelerometer" or "derived"
    static_source: str  # "metadata" or "rest_period"
    force_delay_s: float
    sample_rate_hz: float


@cache
def lowpass_sos(cutoff_hz: float, fs: float) -> NDArray[np.float64]:
    """4th-order Butterworth low-pass as second-order sections, designed once per (cutoff,
    rate): the design costs as much as filtering a recording."""
    return butter(4, cutoff_hz, fs=fs, output="sos")


def derived_acceleration_m_s2(t_s: NDArray[np.float64], zeta_m: NDArray[np.float64]) -> NDArray:
    """zeta'' from the displacement: zero-phase low-pass, then the central second difference."""
    dt = float((t_s[-1] - t_s[0]) / (t_s.size - 1))
    fs = 1.0 / dt
    z = zeta_m
    if 0.45 * fs > DERIVED_ACCELERATION_CUTOFF_HZ:
        sos = lowpass_sos(DERIVED_ACCELERATION_CUTOFF_HZ, fs)
        z = sosfiltfilt(sos, zeta_m - zeta_m[0]) + zeta_m[0]
    acc = np.empty_like(z)
    acc[1:-1] = (z[2:] - 2 * z[1:-1] + z[:-2]) / (dt * dt)
    acc[0], acc[-1] = acc[1], acc[-2]
    return acc


def stand_signals(
    rec: Recording, plate_mass_kg: float | None = None, force_delay_s: float | None = None
) -> StandSignals:
    """Static load, F_md, delay removal and the plate-inertia correction (domain.md section 2).

    Parameters
    ----------
    rec : Recording
        A validated stand recording.
    plate_mass_kg : float, optional
        Plate moving mass m3, kg, when the recording lacks it (the stand's self-test).
    force_delay_s : float, optional
        Force-channel delay, s, when the recording lacks it (the stand's self-test).
    """
    m3 = rec.meta.plate_mass_kg if rec.meta.plate_mass_kg is not None else plate_mass_kg
    if m3 is None:
        raise AnalysisError(
            "missing_plate_mass",
            Msg(
                "the recording has no plate_mass_kg and the stand has no self-test "
                "result: the plate-inertia correction needs the plate's moving mass"
            ),
        )
    delay = rec.meta.force_delay_s if rec.meta.force_delay_s is not None else force_delay_s
    delay = float(delay or 0.0)
    t = rec.time_s - rec.time_s[0]
    zeta = rec.plate_displacement_m
    n_stm, static_source = static_reaction_n(rec.meta, rec.channels)
    force = rec.plate_force_n
    if delay:
        # The force channel lags the displacement by `delay`: read it `delay` later.
        force = np.interp(t + delay, t, force)
    f_md = force - n_stm
    acc = rec.plate_acceleration_m_s2
    source = "accelerometer"
    if acc is None:
        acc = derived_acceleration_m_s2(t, zeta)
        source = "derived"
    n_st = n_stm - m3 * G
    if n_st <= 0:
        raise AnalysisError(
            "no_wheel_load",
            Msg(
                "static reaction {n_stm:.0f} N is not more than the plate's weight "
                "{value:.0f} N: no wheel on the plate (an empty-plate run is a stand "
                "self-test)",
                n_stm=n_stm,
                value=m3 * G,
            ),
        )
    return StandSignals(
        t_s=t,
        zeta_m=zeta,
        f_md_n=f_md,
        f_dz_n=f_md - m3 * acc,
        zeta_ddot_m_s2=acc,
        static_reaction_n=n_stm,
        static_load_n=n_st,
        plate_mass_kg=float(m3),
        acceleration_source=source,
        static_source=static_source,
        force_delay_s=delay,
        sample_rate_hz=rec.sample_rate_hz,
    )
