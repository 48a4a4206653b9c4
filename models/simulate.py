"""Simulated stand tests: excitation, compiled integration, sensor model and recording output."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from datetime import UTC, datetime
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from models import kernel
from models.effects import parse_effects
from models.excitation import (
    PlateMotion,
    StandardTest,
    replay_motion,
    standard_test_motion,
    stepped_sine_motion,
)
from models.quarter_car import QuarterCar
from models.recording import Recording, RecordingMeta
from models.vehicle import G, load_quarter_car

MAX_STEP_S = 0.5e-3  # internal step limit; halving it changes Phi_min by < 0.01 deg (tests)

# Sensor noise: accuracy (3 sigma) x full range of the reference stand (domain.md section 1).
NOISE_SIGMA_DISPLACEMENT_M = 0.001 * 0.01 / 3
NOISE_SIGMA_FORCE_N = 0.001 * 30_000 / 3
NOISE_SIGMA_ACCELERATION_M_S2 = 0.005 * 10 * G / 3
# The multi-purpose platform's lateral load cell and lateral laser: no data published;
# assumed of the vertical sensors' type, range and accuracy class.
NOISE_SIGMA_LATERAL_FORCE_N = NOISE_SIGMA_FORCE_N
NOISE_SIGMA_LATERAL_DISPLACEMENT_M = NOISE_SIGMA_DISPLACEMENT_M


# A replayed plate counts as moving once it is this share of its amplitude away from its
# start; the integration starts `STILL_MARGIN_S` earlier (the car rests before).
STILL_FRACTION = 0.02
STILL_MARGIN_S = 0.2
# A run of interest only from some cycle of a sweep on starts this long before it, the car
# at rest: the body's start transient (time constant about 0.4 s at theta1 0.3 and 1.2 Hz,
# 1.3 s at theta1 0.1) must have died down by then. Against the whole run, Phi of the first
# cycles was off by up to 0.32 of the measured per-cycle scatter at theta1 0.07-0.2 after
# 1.5 s, and by at most 0.13 after 2.5 s (Astra Van, Agila).
WINDOW_WARMUP_S = 2.5


@dataclass(frozen=True)
class Excitation:
    """Plate motion on the integrator's half-step grid, prepared once and reused per run."""

    motion: PlateMotion  # on the half-step grid
    step_s: float
    every: int  # integrator steps per output sample
    sample_rate_hz: float
    # Steps not integrated (a multiple of `every`): before the plate moves, or before the
    # part of the run a fit looks at (`started_at`). The car rests in static equilibrium
    # there, and the integration starts at this step.
    still_steps: int = 0

    @property
    def output_times_s(self) -> NDArray[np.float64]:
        return self.motion.t_s[:: 2 * self.every]

    @property
    def n_steps(self) -> int:
        return (self.motion.t_s.shape[0] - 1) // 2

    def started_at(self, step: int) -> Excitation:
        """The excitation integrated from the plate's first turn at or after `step` on.

        The car starts there in static equilibrium on the plate at rest for an instant
        (the start least abrupt); what comes before is of no interest to the caller.
        """
        first = max(step, self.still_steps) // self.every * self.every
        zd = self.motion.zeta_dot_m_s[2 * first :: 2 * self.every]
        turns = np.nonzero(np.signbit(zd[1:]) != np.signbit(zd[:-1]))[0]
        if turns.size == 0:
            return self
        start = first + int(turns[0] + 1) * self.every
        return dataclasses.replace(self, still_steps=start)

    def windowed(self, first_sample: int, end_sample: int) -> Excitation:
        """The excitation integrated for output samples `first_sample` up to `end_sample`
        (exclusive) only: from `WINDOW_WARMUP_S` before the first, and no further than the
        last (the integration is causal)."""
        exc = self.ended_at(end_sample * self.every)
        start = first_sample - math.ceil(WINDOW_WARMUP_S * self.sample_rate_hz)
        return exc.started_at(max(start, 0) * self.every)

    def ended_at(self, step: int) -> Excitation:
        """The excitation integrated up to `step` (rounded up to an output sample) only:
        what comes after is of no interest to the caller (the integration is causal)."""
        last = -(-step // self.every) * self.every
        if last >= self.n_steps:
            return self
        return dataclasses.replace(self, motion=self.motion[: 2 * last + 1])

    def coarsened(self) -> Excitation | None:
        """The same plate motion at twice the step: every other point of the half-step grid.

        The output samples stay the same; None when they would fall between steps (one
        step per sample already).
        """
        if self.every % 2:
            return None
        return Excitation(
            self.motion[::2],
            2.0 * self.step_s,
            self.every // 2,
            self.sample_rate_hz,
            self.still_steps // 2,
        )


def _grid(
    duration_s: float, sample_rate_hz: float, max_step_s: float
) -> tuple[NDArray, float, int]:
    # A rate computed from time stamps (999.9999999999999 Hz) must not buy a third step
    # per sample: the step may exceed `max_step_s` by a relative 1e-9.
    every = max(1, math.ceil(1.0 / (sample_rate_hz * max_step_s) - 1e-9))
    h = 1.0 / (sample_rate_hz * every)
    n_out = math.floor(duration_s * sample_rate_hz + 1e-9) + 1
    n_steps = (n_out - 1) * every
    return np.arange(2 * n_steps + 1) * (0.5 * h), h, every


@lru_cache(maxsize=32)
def standard_excitation(
    static_load_n: float,
    test: StandardTest = StandardTest(),
    sample_rate_hz: float = 1000.0,
    max_step_s: float = MAX_STEP_S,
) -> Excitation:
    """The standard run-down test for a wheel of static load `static_load_n`, N.

    Cached: fits and calibrations simulate many cars on the same excitation; its arrays
    are read-only so that no caller can change a shared one.
    """
    t, h, every = _grid(test.duration_s(static_load_n), sample_rate_hz, max_step_s)
    motion = standard_test_motion(test, static_load_n, t)
    for a in (motion.t_s, motion.zeta_m, motion.zeta_dot_m_s, motion.zeta_ddot_m_s2, motion.f_hz):
        a.flags.writeable = False
    return Excitation(motion, h, every, sample_rate_hz)


def stepped_sine_excitation(
    f_hz: float,
    duration_s: float,
    amplitude_m: float = 0.003,
    sample_rate_hz: float = 1000.0,
    max_step_s: float = MAX_STEP_S,
) -> Excitation:
    """A constant-frequency excitation of `duration_s`, for steady-state checks."""
    t, h, every = _grid(duration_s, sample_rate_hz, max_step_s)
    return Excitation(stepped_sine_motion(f_hz, amplitude_m, t), h, every, sample_rate_hz)


def _still_steps(zeta_half: NDArray, h: float, every: int) -> int:
    """Steps (a multiple of `every`) before the plate starts to move, less a margin."""
    lo, hi = np.percentile(zeta_half[:: 2 * every], [0.5, 99.5])  # amplitude at the samples
    moving = np.abs(zeta_half - zeta_half[0]) > STILL_FRACTION * 0.5 * (hi - lo)
    if not moving.any():
        return 0
    steps = int(np.argmax(moving)) // 2 - math.ceil(STILL_MARGIN_S / h)
    return max(0, steps // every * every)


def replay_excitation(rec: Recording, max_step_s: float = MAX_STEP_S) -> Excitation:
    """The recording's own plate displacement as the excitation, output on its time base.

    The model car rests in static equilibrium while the recorded plate stands still (the
    rest period at the start, up to `STILL_MARGIN_S` before the plate moves): its
    response to the sensor noise there is far below the noise, and it is not integrated.
    """
    t_rec = rec.time_s - rec.time_s[0]
    fs = rec.sample_rate_hz
    t, h, every = _grid(float(t_rec[-1]), fs, max_step_s)
    motion = replay_motion(t_rec, rec.plate_displacement_m, t)
    return Excitation(motion, h, every, fs, _still_steps(motion.zeta_m, h, every))


@dataclass(frozen=True)
class Truth:
    """What the model did, at the output samples: for tests, fits and the 3D view."""

    t_s: NDArray[np.float64]
    f_dz_n: NDArray[np.float64]  # dynamic tyre contact force N - N_st
    contact_force_n: NDArray[np.float64]  # N
    body_m: NDArray[np.float64]  # zeta1 from its static position
    wheel_m: NDArray[np.float64]  # zeta2 from its static position
    in_contact: NDArray[np.bool_]
    zeta_m: NDArray[np.float64]  # true plate displacement
    zeta_ddot_m_s2: NDArray[np.float64]  # true plate acceleration
    f_hz: NDArray[np.float64]  # excitation frequency (nan for replay)


def run(qc: QuarterCar, exc: Excitation) -> Truth:
    """Integrate the quarter car over a prepared excitation from static equilibrium."""
    states, contact, y0 = _integrate(qc, exc)
    return _truth(qc, exc, *_at_rest_before(qc, exc, states, contact, y0), y0)


def run_many(cars: list[QuarterCar], exc: Excitation) -> list[Truth]:
    """`run` for several cars on one excitation, in parallel on the machine's cores."""
    states, contact, y0s = _integrate_many(cars, exc)
    return [
        _truth(qc, exc, *_at_rest_before(qc, exc, states[i], contact[i], y0s[i]), y0s[i])
        for i, qc in enumerate(cars)
    ]


def contact_forces_n(cars: list[QuarterCar], exc: Excitation) -> list[NDArray[np.float64]]:
    """Each car's contact force N (N) at the output samples it is integrated for, from
    output sample `still_steps // every` on: what a fit's extraction needs of a run,
    without the rest of `Truth`. Several cars run in parallel."""
    if len(cars) == 1:
        return [_integrate(cars[0], exc)[1]]
    return list(_integrate_many(cars, exc)[1])


def _integrate(qc: QuarterCar, exc: Excitation) -> tuple[NDArray, NDArray, NDArray]:
    """States and contact force from step `still_steps` on, and the static state there."""
    m, i0 = exc.motion, 2 * exc.still_steps
    y0 = qc.static_state(float(m.zeta_m[i0]))
    states, contact = kernel.integrate(
        qc.kernel_params(), m.zeta_m[i0:], m.zeta_dot_m_s[i0:], exc.step_s, y0, exc.every
    )
    return states, contact, y0


def _integrate_many(cars: list[QuarterCar], exc: Excitation) -> tuple[NDArray, NDArray, NDArray]:
    """`_integrate` for several cars, in parallel: arrays with a leading axis per car."""
    m, i0 = exc.motion, 2 * exc.still_steps
    params = np.stack([qc.kernel_params() for qc in cars])
    y0s = np.stack([qc.static_state(float(m.zeta_m[i0])) for qc in cars])
    states, contact = kernel.integrate_many(
        params, m.zeta_m[i0:], m.zeta_dot_m_s[i0:], exc.step_s, y0s, exc.every
    )
    return states, contact, y0s


def _at_rest_before(
    qc: QuarterCar, exc: Excitation, states: NDArray, contact: NDArray, y0: NDArray
) -> tuple[NDArray, NDArray]:
    """The outputs of the still steps (the car at rest: state y0, contact N_st) first."""
    n = exc.still_steps // exc.every
    if n == 0:
        return states, contact
    return (
        np.concatenate([np.broadcast_to(y0, (n, 4)), states]),
        np.concatenate([np.full(n, qc.static_load_n), contact]),
    )


def _truth(
    qc: QuarterCar, exc: Excitation, states: NDArray, contact: NDArray, y0: NDArray
) -> Truth:
    m = exc.motion
    sl = slice(None, None, 2 * exc.every)
    return Truth(
        t_s=m.t_s[sl],
        f_dz_n=contact - qc.static_load_n,
        contact_force_n=contact,
        body_m=states[:, 0] - y0[0],
        wheel_m=states[:, 2] - y0[2],
        in_contact=contact > 0.0,
        zeta_m=m.zeta_m[sl],
        zeta_ddot_m_s2=m.zeta_ddot_m_s2[sl],
        f_hz=m.f_hz[sl],
    )


@dataclass(frozen=True)
class LateralSignals:
    """The true lateral platform motion and force, for the multi-purpose platform's sensors."""

    force_n: NDArray[np.float64]  # lateral force on the platform
    displacement_m: NDArray[np.float64] | None  # None when the platform does not move sideways


def sensor_channels(
    t: NDArray,
    zeta: NDArray,
    f_opm: NDArray,
    zeta_ddot: NDArray,
    sensors: SensorOptions,
    lateral: LateralSignals | None = None,
) -> dict[str, NDArray[np.float64]]:
    """What the stand's sensors report of the true plate motion and forces."""
    f_y = None if lateral is None else lateral.force_n
    if sensors.force_delay_s:
        # The force channels are sampled later than the displacement: they show F(t - delay).
        # A cubic spline, since linear interpolation would attenuate the 25 Hz force by 0.2 %.
        from scipy.interpolate import CubicSpline

        t_late = np.clip(t - sensors.force_delay_s, t[0], t[-1])
        f_opm = CubicSpline(t, f_opm)(t_late)
        if f_y is not None:
            f_y = CubicSpline(t, f_y)(t_late)
    zeta = zeta.copy()
    acc = zeta_ddot.copy()
    y = None if lateral is None else lateral.displacement_m
    if sensors.noise:
        rng = np.random.default_rng(sensors.seed)
        zeta += rng.normal(0.0, NOISE_SIGMA_DISPLACEMENT_M, zeta.shape)
        f_opm = f_opm + rng.normal(0.0, NOISE_SIGMA_FORCE_N, f_opm.shape)
        acc += rng.normal(0.0, NOISE_SIGMA_ACCELERATION_M_S2, acc.shape)
        # Drawn after the vertical channels: a seed gives the same vertical noise as before.
        if f_y is not None:
            f_y = f_y + rng.normal(0.0, NOISE_SIGMA_LATERAL_FORCE_N, f_y.shape)
        if y is not None:
            y = y + rng.normal(0.0, NOISE_SIGMA_LATERAL_DISPLACEMENT_M, y.shape)
    channels = {"time_s": t, "plate_displacement_m": zeta, "plate_force_N": f_opm}
    if sensors.accelerometer:
        channels["plate_acceleration_m_s2"] = acc
    if f_y is not None:
        channels["lateral_force_N"] = f_y
    if y is not None:
        channels["plate_lateral_displacement_m"] = y
    return channels


@dataclass(frozen=True)
class SensorOptions:
    """How the simulated stand's sensors report: noise, force delay, metadata."""

    noise: bool = True
    seed: int | None = None
    force_delay_s: float = 0.0
    accelerometer: bool = True
    plate_mass_meta_kg: float | None = None  # what the stand believes m3 is; default the true one
    wheel: str = "RL"
    stand_id: str = "SIM-1"
    vehicle_vin: str | None = None


def to_recording(
    qc: QuarterCar, truth: Truth, sensors: SensorOptions = SensorOptions()
) -> Recording:
    """The stand's view of a simulated test: F_opm, zeta and zeta'' as a stand-recording/1."""
    m3 = qc.measured_plate_mass_kg
    t = truth.t_s
    f_opm = truth.contact_force_n + m3 * (truth.zeta_ddot_m_s2 + G)
    channels = sensor_channels(t, truth.zeta_m, f_opm, truth.zeta_ddot_m_s2, sensors)
    meta_m3 = m3 if sensors.plate_mass_meta_kg is None else sensors.plate_mass_meta_kg
    meta = RecordingMeta(
        wheel=sensors.wheel,
        plate_mass_kg=float(meta_m3),
        static_force_n=round(qc.static_load_n + m3 * G, 3),
        stand_id=sensors.stand_id,
        recorded_at=datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z"),
        vehicle_vin=sensors.vehicle_vin,
        excitation_amplitude_m=qc.vehicle.stand.amplitude_m,
        force_delay_s=sensors.force_delay_s or None,
        simulated=True,
        extra={
            "vehicle_model": qc.vehicle.name,
            "damper_scale": repr(qc.damper_scale),
            "effects": " ".join(sorted(e.value for e in qc.effects)) or "none",
            "ats1_n": repr(qc.ats1_n),
        },
    )
    return Recording(meta=meta, channels=channels)


def car_from_metadata(meta: RecordingMeta) -> QuarterCar | None:
    """The car a simulated recording came from (the inverse of `to_recording`'s extras).

    None for a measured recording, or one whose car this engine cannot rebuild.
    """
    extra = meta.extra
    if not meta.simulated or "vehicle_model" not in extra:
        return None
    names = extra.get("effects", "none")
    try:
        return QuarterCar.from_vehicle(
            load_quarter_car(extra["vehicle_model"]),
            float(extra.get("damper_scale", "1.0")),
            frozenset() if names == "none" else parse_effects(names.split()),
            ats1_n=float(extra["ats1_n"]) if "ats1_n" in extra else None,
        )
    except ValueError:  # includes VehicleModelError: an unknown or changed model
        return None


def simulate_standard_test(
    qc: QuarterCar,
    sensors: SensorOptions = SensorOptions(),
    test: StandardTest | None = None,
    sample_rate_hz: float = 1000.0,
    max_step_s: float = MAX_STEP_S,
) -> tuple[Recording, Truth]:
    """One simulated standard test of a wheel: the stand recording and the truth."""
    if test is None:
        test = StandardTest(amplitude_m=qc.vehicle.stand.amplitude_m)
    exc = standard_excitation(qc.static_load_n, test, sample_rate_hz, max_step_s)
    truth = run(qc, exc)
    return to_recording(qc, truth, sensors), truth


def empty_plate_recording(
    plate_mass_kg: float,
    sensors: SensorOptions = SensorOptions(),
    test: StandardTest = StandardTest(),
    sample_rate_hz: float = 1000.0,
) -> Recording:
    """A stand self-test run with no wheel on the plate: F_opm = m3 (zeta'' + g)."""
    exc = standard_excitation(0.0, test, sample_rate_hz)
    m = exc.motion
    sl = slice(None, None, 2 * exc.every)
    t = m.t_s[sl]
    f = plate_mass_kg * (m.zeta_ddot_m_s2[sl] + G)
    channels = sensor_channels(t, m.zeta_m[sl], f, m.zeta_ddot_m_s2[sl], sensors)
    meta = RecordingMeta(
        wheel=None,
        plate_mass_kg=None,
        stand_id=sensors.stand_id,
        excitation_amplitude_m=test.amplitude_m,
        simulated=True,
        extra={"self_test": "empty_plate"},
    )
    return Recording(meta=meta, channels=channels)
