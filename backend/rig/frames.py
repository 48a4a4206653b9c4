"""A stand test as rig frames: the channels drawn, stroboscopic sampling, Phi per frame."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.curves import CONTACT_LOST_FRACTION_OF_LOAD
from backend.diagnostics.lateral import condition_words
from backend.diagnostics.result import AnalysisResult
from backend.diagnostics.signals import stand_signals
from backend.rig.geometry import RigGeometry
from backend.rig.pose import FrameState
from models.harmonics import cycle_edges_s
from models.recording import Recording
from models.simulate import Truth

MAX_FPS = 30.0
# The plate runs at up to 25 Hz, far above what a browser frame rate can show: frames are
# phase-locked to the plate so that its oscillation appears slowed to at most this rate.
APPARENT_HZ = 1.0
DEFAULT_TYRE_STIFFNESS_N_PER_M = 180e3  # when a measured test comes without its analysis


@dataclass(frozen=True)
class DrawnChannels:
    """Per-sample signals a track is drawn from; displacements from the static position."""

    t_s: NDArray[np.float64]
    plate_m: NDArray[np.float64]
    wheel_m: NDArray[np.float64]
    body_m: NDArray[np.float64] | None  # None: not measured
    contact_force_n: NDArray[np.float64]
    in_contact: NDArray[np.bool_]
    tyre_static_deflection_m: float
    shown: str  # what the drawing shows, for the caption


@dataclass(frozen=True)
class FrameTrack:
    """A test as frames at a fixed interval of test time, with the geometry to draw them."""

    interval_s: float
    sample_times_s: NDArray[np.float64]  # the test time each frame shows
    states: tuple[FrameState, ...]
    geometry: RigGeometry
    caption: str


def truth_channels(truth: Truth) -> DrawnChannels:
    """A simulated test's channels: plate, wheel, body and contact force of the model."""
    plate = truth.zeta_m - truth.zeta_m[0]
    return DrawnChannels(
        t_s=truth.t_s,
        plate_m=plate,
        wheel_m=truth.wheel_m,
        body_m=truth.body_m,
        contact_force_n=truth.contact_force_n,
        in_contact=truth.in_contact,
        tyre_static_deflection_m=static_deflection_m(
            plate - truth.wheel_m, truth.contact_force_n, truth.in_contact
        ),
        shown="Simulated test: plate, wheel and body motion and contact force of the model.",
    )


def static_deflection_m(
    deflection_change_m: NDArray, force_n: NDArray, in_contact: NDArray
) -> float:
    """The tyre's static deflection: where its force, extrapolated from the test, reaches zero."""
    x = deflection_change_m[in_contact]
    n = force_n[in_contact]
    a2, a1, a0 = np.polyfit(x, n, 2)
    roots = np.roots([a2, a1, a0])
    below = [-r.real for r in roots if abs(r.imag) < 1e-12 and r.real < 0]
    # No real root below the static point: the linear estimate N_st / k2 instead.
    return float(min(below)) if below else float(a0 / a1)


def measured_channels(recording: Recording, result: AnalysisResult | None) -> DrawnChannels:
    """A measured test's channels: plate and contact force; the wheel from force / stiffness."""
    sig = stand_signals(
        recording,
        plate_mass_kg=result.plate_mass_kg if result else None,
        force_delay_s=result.force_delay_s if result else None,
    )
    # A joint-play test (lateral mode) has no tyre rigidity: a typical stiffness instead.
    rigidity = None if result is None else result.tyre_rigidity_n_per_mm
    k2 = (
        rigidity * 1000.0
        if rigidity is not None and rigidity > 0
        else DEFAULT_TYRE_STIFFNESS_N_PER_M
    )
    n_st = sig.static_load_n
    force = np.maximum(sig.f_dz_n + n_st, 0.0)
    plate = sig.zeta_m - sig.zeta_m[0]
    return DrawnChannels(
        t_s=sig.t_s,
        plate_m=plate,
        wheel_m=plate + (n_st - force) / k2,
        body_m=None,
        contact_force_n=force,
        in_contact=force > CONTACT_LOST_FRACTION_OF_LOAD * n_st,
        tyre_static_deflection_m=n_st / k2,
        shown=(
            "Measured test: plate motion and contact force as recorded; wheel from "
            f"force / tyre stiffness ({k2 / 1000.0:.0f} N/mm); body not measured (hidden)."
        ),
    )


def strobe_times(
    edges_s: NDArray, frame_times_s: NDArray, apparent_hz: float = APPARENT_HZ
) -> NDArray[np.float64]:
    """Per frame, a nearby test time whose plate phase advances <= `apparent_hz` cycles/s."""
    if edges_s.size < 2:
        return frame_times_s.copy()
    edge_phase = 2 * math.pi * np.arange(edges_s.size)
    phase = np.interp(frame_times_s, edges_s, edge_phase)
    dt = np.diff(frame_times_s, prepend=frame_times_s[0])
    step = np.minimum(np.diff(phase, prepend=phase[0]), 2 * math.pi * apparent_hz * dt)
    shown = phase[0] + np.cumsum(step)
    # The nearest time (within half a cycle) at which the plate has the phase to show.
    offset = np.mod(shown - phase + math.pi, 2 * math.pi) - math.pi
    out = np.interp(phase + offset, edge_phase, edges_s)
    oscillating = (frame_times_s > edges_s[0]) & (frame_times_s < edges_s[-1])
    return np.where(oscillating, out, frame_times_s)


def frequency_hz(edges_s: NDArray, at_s: NDArray) -> NDArray[np.float64]:
    """Excitation frequency per plate cycle, interpolated at `at_s`; nan outside the cycles."""
    if edges_s.size < 3:
        return np.full(at_s.shape, np.nan)
    mid = 0.5 * (edges_s[1:] + edges_s[:-1])
    f = np.interp(at_s, mid, 1.0 / np.diff(edges_s))
    return np.where((at_s >= edges_s[0]) & (at_s <= edges_s[-1]), f, np.nan)


def phi_at(result: AnalysisResult, f_hz: NDArray) -> NDArray[np.float64]:
    """The analysis's Phi(f) curve at `f_hz`; nan outside the curve's frequency range."""
    if result.curve is None:  # a joint-play test: no phase curve
        return np.full(f_hz.shape, np.nan)
    f = np.asarray(result.curve.f_hz)
    phi = np.asarray(result.curve.phi_deg)
    if f.size < 2:
        return np.full(f_hz.shape, np.nan)
    order = np.argsort(f)
    f, phi = f[order], phi[order]
    inside = (f_hz >= f[0]) & (f_hz <= f[-1])
    return np.where(inside, np.interp(f_hz, f, phi), np.nan)


def lateral_channels(
    recording: Recording, at_s: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Lateral platform displacement (0 without it) and F_y (None without it) at `at_s`."""
    t = recording.time_s - recording.time_s[0]
    y = recording.channels.get("plate_lateral_displacement_m")
    f = recording.channels.get("lateral_force_N")
    y_at = np.zeros(at_s.shape) if y is None else np.interp(at_s, t, y - y[0])
    return y_at, None if f is None else np.interp(at_s, t, f)


def frame_track(
    recording: Recording,
    truth: Truth | None,
    result: AnalysisResult | None,
    geometry: RigGeometry,
    max_frames: int = 600,
    apparent_hz: float = APPARENT_HZ,
    tyre_static_deflection_m: float | None = None,
) -> FrameTrack:
    """The test as at most `max_frames` frames (at most MAX_FPS per second of test time)."""
    ch = truth_channels(truth) if truth is not None else measured_channels(recording, result)
    t = ch.t_s
    duration = float(t[-1] - t[0])
    n = max(2, min(max_frames, math.ceil(duration * MAX_FPS) + 1))
    frame_t = np.linspace(t[0], t[-1], n)
    # The cycles (strobe, frequency) follow the displacement that carries the excitation:
    # in the lateral mode the vertical one is sensor noise.
    drive = ch.plate_m
    if recording.meta.mode == "lateral":
        drive, _ = lateral_channels(recording, t)
    edges = cycle_edges_s(t, drive)
    at = strobe_times(edges, frame_t, apparent_hz)
    f = frequency_hz(edges, at)
    phi = np.full(n, np.nan)
    if result is not None and np.isfinite(f).any():
        # The curve is the run-down's: the spin-up passes the same frequencies before it.
        first_top = np.argmax(np.nan_to_num(f) >= 0.97 * np.nanmax(f))
        phi = np.where(np.arange(n) >= first_top, phi_at(result, f), np.nan)
    nearest = np.rint(np.interp(at, t, np.arange(t.size))).astype(int)
    plate, wheel, force = (
        np.interp(at, t, x) for x in (ch.plate_m, ch.wheel_m, ch.contact_force_n)
    )
    body = None if ch.body_m is None else np.interp(at, t, ch.body_m)
    lateral_y, lateral_f = lateral_channels(recording, at)
    states = tuple(
        FrameState(
            plate_m=float(plate[i]),
            wheel_m=float(wheel[i]),
            body_m=None if body is None else float(body[i]),
            contact_force_n=float(force[i]),
            in_contact=bool(ch.in_contact[nearest[i]]),
            f_hz=None if math.isnan(f[i]) else float(f[i]),
            phi_deg=None if math.isnan(phi[i]) else float(phi[i]),
            plate_lateral_m=float(lateral_y[i]),
            lateral_force_n=None if lateral_f is None else float(lateral_f[i]),
        )
        for i in range(n)
    )
    if tyre_static_deflection_m is None:
        tyre_static_deflection_m = ch.tyre_static_deflection_m
    geometry = replace(geometry, tyre_static_deflection_m=tyre_static_deflection_m)
    caption = "\n".join(
        [
            ch.shown,
            geometry.legend + f"; plate cycles slowed to ≤ {apparent_hz:g} Hz (stroboscopic).",
            *([result_line(result)] if result is not None else []),
        ]
    )
    return FrameTrack(
        interval_s=duration / (n - 1),
        sample_times_s=at,
        states=states,
        geometry=geometry,
        caption=caption,
    )


def result_line(result: AnalysisResult) -> str:
    """The diagnosis in one caption line."""
    if result.test_kind == "joint_play":
        lat = result.lateral
        assert lat is not None
        found = (
            "no vehicle model to name a condition"
            if lat.condition is None
            else condition_words(lat.condition)
            if lat.condition == "inconclusive"
            else f"most likely {condition_words(lat.condition)} ({lat.confidence:.0%})"
        )
        return (
            f"Joint-play test (lateral mode), no phase-angle grade: W_y level "
            f"{lat.w_y_mean:.3f}, {found}"
        )
    return (
        f"Φmin {result.phi_min_deg:.1f}° at {result.f_at_phi_min_hz:.2f} Hz, "
        f"grade {result.grade_words}"
    )
