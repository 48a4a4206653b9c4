"""Plate excitation of the stand: the standard run-down test, stepped sine, and replay."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

HOLD_FREQUENCY_HZ = 25.0
MAX_RUNDOWN_SLOPE_HZ_PER_S = 3.0


@dataclass(frozen=True)
class StandardTest:
    """The standard test's frequency profile (rest, spin-up, 25 Hz hold, run-down)."""

    amplitude_m: float = 0.003
    rest_s: float = 1.0
    spinup_s: float = 1.0
    rundown_slope_hz_per_s: float = 2.0
    end_frequency_hz: float = 2.0
    hold_frequency_hz: float = HOLD_FREQUENCY_HZ

    def __post_init__(self) -> None:
        if not 0 < self.rundown_slope_hz_per_s <= MAX_RUNDOWN_SLOPE_HZ_PER_S:
            raise ValueError(
                f"run-down slope must be in (0, {MAX_RUNDOWN_SLOPE_HZ_PER_S}] Hz/s, "
                f"got {self.rundown_slope_hz_per_s}"
            )
        if not 0 < self.end_frequency_hz < self.hold_frequency_hz:
            raise ValueError("end frequency must lie between 0 and the hold frequency")

    @staticmethod
    def hold_s(static_load_n: float) -> float:
        """Hold time at 25 Hz: 0.16 ms per newton of static load plus 1200 ms."""
        return 0.16e-3 * static_load_n + 1.2

    def duration_s(self, static_load_n: float) -> float:
        """Total stand time of the test, s."""
        rundown = (self.hold_frequency_hz - self.end_frequency_hz) / self.rundown_slope_hz_per_s
        return self.rest_s + self.spinup_s + self.hold_s(static_load_n) + rundown


@dataclass(frozen=True)
class PlateMotion:
    """Plate displacement, velocity and acceleration sampled on a time grid."""

    t_s: NDArray[np.float64]
    zeta_m: NDArray[np.float64]
    zeta_dot_m_s: NDArray[np.float64]
    zeta_ddot_m_s2: NDArray[np.float64]
    f_hz: NDArray[np.float64]  # instantaneous excitation frequency (nan when unknown)

    def __getitem__(self, sl: slice) -> PlateMotion:
        """The motion on part of its grid (every array sliced alike)."""
        return PlateMotion(
            self.t_s[sl],
            self.zeta_m[sl],
            self.zeta_dot_m_s[sl],
            self.zeta_ddot_m_s2[sl],
            self.f_hz[sl],
        )


def _motion_from_phase(
    t: NDArray, theta: NDArray, omega: NDArray, omega_dot: NDArray, amplitude_m: float
) -> PlateMotion:
    """zeta = A (1 - cos theta): an eccentric drive, between 0 and 2A, at rest at 0."""
    a = amplitude_m
    zeta = a * (1.0 - np.cos(theta))
    zeta_dot = a * np.sin(theta) * omega
    zeta_ddot = a * (np.cos(theta) * omega**2 + np.sin(theta) * omega_dot)
    return PlateMotion(t, zeta, zeta_dot, zeta_ddot, omega / (2 * np.pi))


def standard_test_motion(test: StandardTest, static_load_n: float, t_s: NDArray) -> PlateMotion:
    """Plate motion of the standard test at times `t_s`.

    Parameters
    ----------
    test : StandardTest
        Frequency profile and amplitude.
    static_load_n : float
        Static wheel load N_st, N (sets the hold time).
    t_s : ndarray
        Times, s, from 0 (start of the rest period).
    """
    t = np.asarray(t_s, dtype=float)
    fh = test.hold_frequency_hz
    t1 = test.rest_s
    t2 = t1 + test.spinup_s
    t3 = t2 + test.hold_s(static_load_n)
    slope = test.rundown_slope_hz_per_s
    t4 = t3 + (fh - test.end_frequency_hz) / slope
    f = np.zeros_like(t)
    fdot = np.zeros_like(t)
    up = (t >= t1) & (t < t2)
    # Spin-up with a smooth (cosine) frequency ramp, so the plate's acceleration stays bounded.
    x = (t[up] - t1) / test.spinup_s
    f[up] = fh * 0.5 * (1 - np.cos(np.pi * x))
    fdot[up] = fh * 0.5 * np.pi * np.sin(np.pi * x) / test.spinup_s
    hold = (t >= t2) & (t < t3)
    f[hold] = fh
    down = (t >= t3) & (t <= t4)
    f[down] = fh - slope * (t[down] - t3)
    fdot[down] = -slope
    # Phase: closed-form integral of f over each segment.
    theta_up_end = 2 * np.pi * fh * 0.5 * test.spinup_s
    theta_hold_end = theta_up_end + 2 * np.pi * fh * (t3 - t2)
    theta = np.zeros_like(t)
    theta[up] = 2 * np.pi * fh * 0.5 * (t[up] - t1 - test.spinup_s / np.pi * np.sin(np.pi * x))
    theta[hold] = theta_up_end + 2 * np.pi * fh * (t[hold] - t2)
    td = t[down] - t3
    theta[down] = theta_hold_end + 2 * np.pi * (fh * td - 0.5 * slope * td**2)
    after = t > t4
    theta[after] = theta_hold_end + 2 * np.pi * (fh * (t4 - t3) - 0.5 * slope * (t4 - t3) ** 2)
    return _motion_from_phase(t, theta, 2 * np.pi * f, 2 * np.pi * fdot, test.amplitude_m)


def stepped_sine_motion(
    f_hz: float, amplitude_m: float, t_s: NDArray, ramp_s: float = 0.5
) -> PlateMotion:
    """Plate motion at one constant frequency after a smooth amplitude ramp (stepped sine)."""
    t = np.asarray(t_s, dtype=float)
    w = 2 * np.pi * f_hz
    theta = w * t
    # A cosine-ramped envelope avoids a velocity step at t = 0.
    x = np.clip(t / ramp_s, 0.0, 1.0)
    env = 0.5 * (1 - np.cos(np.pi * x))
    denv = np.where(t < ramp_s, 0.5 * np.pi / ramp_s * np.sin(np.pi * x), 0.0)
    ddenv = np.where(t < ramp_s, 0.5 * (np.pi / ramp_s) ** 2 * np.cos(np.pi * x), 0.0)
    c, s = np.cos(theta), np.sin(theta)
    a = amplitude_m
    zeta = a * env * (1 - c)
    zeta_dot = a * (denv * (1 - c) + env * w * s)
    zeta_ddot = a * (ddenv * (1 - c) + 2 * denv * w * s + env * w * w * c)
    return PlateMotion(t, zeta, zeta_dot, zeta_ddot, np.full_like(t, f_hz))


@lru_cache(maxsize=16)
def _lowpass_sos(cutoff_hz: float, fs: float) -> NDArray[np.float64]:
    """4th-order Butterworth low-pass sections, designed once per (cutoff, rate): the
    design costs as much as the filtering."""
    from scipy.signal import butter

    return butter(4, cutoff_hz, fs=fs, output="sos")


def replay_motion(
    t_rec_s: NDArray, zeta_rec_m: NDArray, t_s: NDArray, cutoff_hz: float = 60.0
) -> PlateMotion:
    """Plate motion from a recording's own displacement, for driving the model with it.

    The recorded displacement is low-pass filtered (zero phase, `cutoff_hz`) to keep
    sensor noise out of the derived velocity, then interpolated with a cubic spline.
    """
    from scipy.interpolate import CubicSpline
    from scipy.signal import sosfiltfilt

    t_rec = np.asarray(t_rec_s, dtype=float)
    z = np.asarray(zeta_rec_m, dtype=float)
    fs = (len(t_rec) - 1) / (t_rec[-1] - t_rec[0])
    if cutoff_hz < 0.45 * fs:
        z = sosfiltfilt(_lowpass_sos(cutoff_hz, fs), z - z[0]) + z[0]
    spline = CubicSpline(t_rec, z)
    t = np.asarray(t_s, dtype=float)
    return PlateMotion(t, spline(t), spline(t, 1), spline(t, 2), np.full_like(t, np.nan))
