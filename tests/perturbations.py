"""Perturbed engine recordings for the data-quality corpus: the faults of real stand data.

Each perturbation takes a clean simulated recording (and its car) and returns what a
faulty stand would have delivered; `CORPUS` names the cases the corpus test runs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np

from models.quarter_car import QuarterCar
from models.recording import Recording
from models.simulate import SensorOptions, Truth, simulate_standard_test
from models.vehicle import G, load_vehicle

Perturb = Callable[[Recording], Recording]


def _with(rec: Recording, **channels: np.ndarray) -> Recording:
    return dataclasses.replace(rec, channels={**rec.channels, **channels})


def force_lag(seconds: float) -> Perturb:
    """The force channel sampled `seconds` late (negative: early), nothing said."""

    def apply(rec: Recording) -> Recording:
        t = rec.time_s
        return _with(rec, plate_force_N=np.interp(t - seconds, t, rec.plate_force_n))

    return apply


def slipped_samples(n: int) -> Perturb:
    """The force channel slipped `n` samples ahead of the displacement."""

    def apply(rec: Recording) -> Recording:
        f = rec.plate_force_n
        return _with(rec, plate_force_N=np.concatenate([f[n:], np.full(n, f[-1])]))

    return apply


def accelerometer(kind: str) -> Perturb:
    """The accelerometer inverted, reading in g, or dead (noise only)."""

    def apply(rec: Recording) -> Recording:
        a = rec.channels["plate_acceleration_m_s2"]
        out = {
            "inverted": -a,
            "in_g": a / G,
            "dead": np.random.default_rng(7).normal(0.0, 0.16, a.size),
        }[kind]
        return _with(rec, plate_acceleration_m_s2=out)

    return apply


def inverted_displacement(rec: Recording) -> Recording:
    """The displacement sensor's sign inverted."""
    return _with(rec, plate_displacement_m=-rec.plate_displacement_m)


def inverted_force(rec: Recording) -> Recording:
    """The dynamic force inverted around the static reaction (a sign error after tare)."""
    n_stm = rec.meta.static_force_n
    assert n_stm is not None
    return _with(rec, plate_force_N=2 * n_stm - rec.plate_force_n)


def hum(amplitude_n: float, f_hz: float, third_n: float = 0.0) -> Perturb:
    """Mains hum on the force: `amplitude_n` at `f_hz`, `third_n` at its third harmonic."""

    def apply(rec: Recording) -> Recording:
        t = rec.time_s
        x = amplitude_n * np.sin(2 * np.pi * f_hz * t + 0.3)
        x = x + third_n * np.sin(2 * np.pi * 3 * f_hz * t + 1.1)
        return _with(rec, plate_force_N=rec.plate_force_n + x)

    return apply


def clean(rec: Recording) -> Recording:
    return rec


@dataclass(frozen=True)
class Case:
    """One corpus recording: the car, what the stand did to it, and what must follow."""

    name: str
    vehicle: str
    scale: float
    perturb: Perturb = clean
    m2_factor: float = 1.0
    k2_scale: float = 1.0
    plate_mass_kg: float = 14.5  # the real plate
    plate_mass_meta_kg: float | None = None  # what the file says (None: the real one)
    with_model: bool = True
    stand_plate_mass_kg: float | None = None  # the stand's self-test, when it has one
    seed: int = 11
    known_limit: str | None = None  # why the checks cannot see this one (an xfail)


@cache
def simulated(case: Case) -> tuple[Recording, Truth, QuarterCar]:
    """The case's clean simulated recording (before the perturbation), its truth and car."""
    v = load_vehicle(case.vehicle)
    qc = QuarterCar.from_vehicle(
        v,
        case.scale,
        m2_kg=v.linear.m2_kg * case.m2_factor,
        k2_scale=case.k2_scale,
        plate_mass_kg=case.plate_mass_kg,
    )
    rec, truth = simulate_standard_test(
        qc, SensorOptions(seed=case.seed, plate_mass_meta_kg=case.plate_mass_meta_kg)
    )
    return rec, truth, qc


ASTRA, AGILA = "opel-astra-van-rear", "opel-agila-rear"
CORPUS: list[Case] = [
    # A 0.5 ms lag on the softer settings is estimated right (0.51-0.52 ms) but within 3
    # sigma (a tyre 30 % stiffer than the model's moves the estimate by up to 0.45 ms): an
    # unconfirmed lag, flagged for a check with a widened Phi_min uncertainty.
    *(
        Case(f"{v}-{s}-lag{ms}ms", v, s, force_lag(ms * 1e-3))
        for v, s in ((ASTRA, 0.3), (AGILA, 0.24), (AGILA, 0.63))
        for ms in (0.5, 1.0, 2.0, 3.0)
    ),
    # Without a model the lag is judged against the class template: flagged, not corrected.
    Case("astra-0.3-lag3ms-no-model", ASTRA, 0.3, force_lag(3e-3), with_model=False),
    Case("agila-0.63-lag2ms-no-model", AGILA, 0.63, force_lag(2e-3), with_model=False),
    Case("agila-0.3-lag1ms-no-model", AGILA, 0.3, force_lag(1e-3), with_model=False),
    *(
        Case(f"{v}-{s}-slipped3", v, s, slipped_samples(3))
        for v, s in ((ASTRA, 0.49), (AGILA, 0.3))
    ),
    *(
        Case(f"{v}-{s}-acc-{k}", v, s, accelerometer(k))
        for v, s in ((ASTRA, 0.41), (AGILA, 0.3))
        for k in ("inverted", "in_g", "dead")
    ),
    Case("astra-0.49-displacement-inverted", ASTRA, 0.49, inverted_displacement),
    Case("agila-0.3-displacement-inverted", AGILA, 0.3, inverted_displacement, with_model=False),
    Case("astra-0.49-force-inverted", ASTRA, 0.49, inverted_force),
    Case("agila-1.39-force-inverted", AGILA, 1.39, inverted_force, with_model=False),
    *(
        Case(f"{v}-{s}-hum{a:g}N-{f:g}Hz", v, s, hum(a, f))
        for v, s in ((ASTRA, 0.41), (AGILA, 0.24))
        for a, f in ((20.0, 50.0), (100.0, 50.0), (100.0, 60.0))
    ),
    Case("astra-0.41-hum50N+20N150Hz", ASTRA, 0.41, hum(50.0, 50.0, 20.0)),
    Case("agila-0.63-hum100N-60Hz-no-model", AGILA, 0.63, hum(100.0, 60.0), with_model=False),
    Case(
        "astra-0.49-plate18kg-file14.5",
        ASTRA,
        0.49,
        plate_mass_kg=18.0,
        plate_mass_meta_kg=14.5,
        stand_plate_mass_kg=18.0,
    ),
    *(
        # No stand self-test to compare with: only the recording tells the plate mass.
        Case(f"{v}-{s}-m3-{m3:g}kg-file14.5", v, s, plate_mass_kg=m3, plate_mass_meta_kg=14.5)
        for v, s, m3 in ((ASTRA, 0.49, 18.0), (AGILA, 0.3, 18.0), (AGILA, 0.63, 11.0))
    ),
    *(
        Case(f"{v}-{s}-m2x{m:g}", v, s, m2_factor=m)
        for v, s in ((ASTRA, 0.49), (AGILA, 0.3), (AGILA, 1.39))
        for m in (1.25, 1.5)
    ),
    *(
        Case(f"{v}-{s}-k2x{k:g}", v, s, k2_scale=k)
        for v, s in ((ASTRA, 0.49), (AGILA, 0.3), (AGILA, 1.39))
        for k in (0.7, 1.3)
    ),
    Case("astra-0.05-contact-loss", ASTRA, 0.05),
    Case("agila-0.05-contact-loss", AGILA, 0.05),
]
