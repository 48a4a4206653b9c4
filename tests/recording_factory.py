"""Synthetic stand recordings for tests: analytic sweep signals, plainly not physics.

The plate displacement is zeta(t) = A (1 - cos(theta(t))) with theta = 2 pi * integral
of a piecewise-linear frequency profile (rest, spin-up, hold, linear run-down, optional
hold at the end frequency). The force is the static reaction plus a lagged copy of the
displacement times a stiffness; seeded Gaussian noise at the sensors' sigma is added.
"""

from __future__ import annotations

import gzip
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from models.recording import Recording, RecordingMeta

# Sensor noise sigma of the reference stand (domain spec section 1).
NOISE_DISPLACEMENT_M = 3.3e-6
NOISE_FORCE_N = 10.0
NOISE_ACCELERATION_M_S2 = 0.16
# N_stm for m1 + m2 + m3 = 160 + 35 + 14.5 kg (the Astra van rear), 9.81 m/s^2.
STATIC_FORCE_N = 2055.2


def frequency_knots(
    rest_s: float = 1.0,
    spinup_s: float = 2.0,
    f_max_hz: float = 25.0,
    hold_s: float = 1.5,
    rundown_hz_per_s: float = 2.0,
    f_end_hz: float = 2.0,
    end_hold_s: float = 0.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Knots (t_s, f_hz) of the piecewise-linear excitation frequency profile."""
    t_rundown = (f_max_hz - f_end_hz) / rundown_hz_per_s
    dur = [rest_s, spinup_s, hold_s, t_rundown, end_hold_s]
    t = np.concatenate(([0.0], np.cumsum(dur)))
    f = np.array([0.0, 0.0, f_max_hz, f_max_hz, f_end_hz, f_end_hz])
    return t, f


def sweep_channels(
    *,
    fs_hz: float = 1000.0,
    amplitude_m: float = 0.003,
    static_force_n: float = STATIC_FORCE_N,
    stiffness_n_m: float = 150e3,
    lag_deg: float = 30.0,
    noise: bool = True,
    seed: int = 0,
    acceleration: bool = True,
    lateral_force: bool = False,
    **profile: float,
) -> dict[str, NDArray[np.float64]]:
    """Channels of a synthetic sweep; `profile` goes to `frequency_knots`."""
    kt, kf = frequency_knots(**profile)
    n = int(np.floor(kt[-1] * fs_hz)) + 1
    t = np.arange(n) / fs_hz
    # theta = 2 pi * integral of the linear pieces: exact, no numerical integration.
    slope = np.diff(kf) / np.where(np.diff(kt) > 0, np.diff(kt), 1.0)
    phase_at_knot = np.concatenate(([0.0], np.cumsum(np.diff(kt) * (kf[:-1] + kf[1:]) / 2)))
    seg = np.clip(np.searchsorted(kt, t, side="right") - 1, 0, len(kt) - 2)
    tau = t - kt[seg]
    f = kf[seg] + slope[seg] * tau
    theta = 2 * np.pi * (phase_at_knot[seg] + kf[seg] * tau + 0.5 * slope[seg] * tau**2)
    zeta = amplitude_m * (1 - np.cos(theta))
    w, dw = 2 * np.pi * f, 2 * np.pi * slope[seg]
    zeta_dd = amplitude_m * (np.cos(theta) * w**2 + np.sin(theta) * dw)
    lag = np.deg2rad(lag_deg)
    force = static_force_n + stiffness_n_m * amplitude_m * (np.cos(lag) - np.cos(theta - lag))
    rng = np.random.default_rng(seed)
    if noise:
        zeta = zeta + rng.normal(0, NOISE_DISPLACEMENT_M, n)
        force = force + rng.normal(0, NOISE_FORCE_N, n)
        zeta_dd = zeta_dd + rng.normal(0, NOISE_ACCELERATION_M_S2, n)
    ch = {"time_s": t, "plate_displacement_m": zeta, "plate_force_N": force}
    if acceleration:
        ch["plate_acceleration_m_s2"] = zeta_dd
    if lateral_force:
        ch["lateral_force_N"] = np.zeros(n)
    return ch


def good_meta(**overrides: Any) -> RecordingMeta:
    """Metadata of a valid synthetic recording, with field overrides."""
    base = RecordingMeta(wheel="RL", plate_mass_kg=14.5, stand_id="TEST-STAND-1")
    return replace(base, **overrides)


def make_recording(meta: RecordingMeta | None = None, **signal: Any) -> Recording:
    """A valid synthetic recording; `signal` goes to `sweep_channels`."""
    return Recording(meta=meta or good_meta(), channels=sweep_channels(**signal))


def json_bomb_gz(inside_bytes: int = 11_000_000) -> bytes:
    """A recording-shaped JSON document of empty objects, gzip-compressed: about 10 kB that
    unpack to `inside_bytes` and would cost some 160 bytes of memory per byte if parsed."""
    head = b'{"format": "stand-recording/1", "meta": {}, "channels": {"time_s": ['
    body = b"{}," * ((inside_bytes - len(head)) // 3)
    return gzip.compress(head + body + b"{}]}}", compresslevel=9, mtime=0)
