"""Simulated tests of a MacPherson corner on the multi-purpose platform (domain.md section 9).

The platform moves vertically, laterally or both at once (mixed: in phase), each motion
with the standard test's run-down profile: zeta = A (1 - cos theta) and, sideways,
+/- A_y (1 - cos theta), inward or outward as the platform rises. Lateral displacements
and forces are positive outward (away from the car's centre plane); the recorded lateral
force is the tyre's force on the platform. The lateral load cell is taken to measure
that force directly: no lateral plate mass is published, so none is corrected for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from models import macpherson_kernel as mk
from models.excitation import PlateMotion, StandardTest
from models.macpherson import MacPhersonCorner
from models.recording import Recording, RecordingMeta
from models.simulate import (
    Excitation,
    LateralSignals,
    SensorOptions,
    sensor_channels,
    standard_excitation,
)
from models.vehicle import G, LateralDirection, PlatformMode, PlatformParams

# Integration step limit; a corner may need a shorter one (MacPhersonCorner.max_step_s).
# For the shipped corner both are 0.25 ms at 1 kHz output; a 0.05 ms step changes W_y by
# less than 0.002 % (tests/test_lateral_engine.py).
MAX_STEP_S = 0.25e-3


@dataclass(frozen=True)
class PlatformTest:
    """The platform's motions: mode, lateral amplitude and direction (the sweep: StandardTest)."""

    mode: PlatformMode = "mixed"
    lateral_amplitude_m: float = 0.003
    lateral_direction: LateralDirection = "inward"

    @classmethod
    def of(cls, params: PlatformParams, mode: PlatformMode | None = None) -> PlatformTest:
        """The vehicle file's platform settings, optionally in another mode."""
        return cls(
            mode=params.mode if mode is None else mode,
            lateral_amplitude_m=params.lateral_amplitude_m,
            lateral_direction=params.lateral_direction,
        )


def pivot_test(
    pivot_y_m: float, pivot_z_m: float, travel_m: float
) -> tuple[PlatformTest, StandardTest]:
    """The test of a plate rocking about a pivot: the motion of the tyre's contact point.

    Front view, y outward, z up, origin at the contact point (as the corner's geometry).
    For the small rotations of the test the contact point moves along the tangent of its
    circle about the pivot, (-(z_c - z_p), y_c - y_p) / r per unit of travel, both
    components in phase: a pivot level with the wheel and to its side gives the vertical
    mode (the study's pivot I), one straight below it the lateral mode (pivot V), those
    between the mixed modes (II-IV). The plate's tilt (travel / r, a few milliradians)
    is not modelled: the contact is a point.

    Parameters
    ----------
    pivot_y_m, pivot_z_m : float
        The pivot's position relative to the contact point, m.
    travel_m : float
        Amplitude of the contact point's motion along the tangent, m (half peak-to-peak).

    Returns
    -------
    (PlatformTest, StandardTest)
        The mode, lateral amplitude and direction; the sweep with the vertical amplitude.
    """
    dy, dz = -pivot_y_m, -pivot_z_m
    r = math.hypot(dy, dz)
    if r <= 0 or travel_m <= 0:
        raise ValueError("the pivot must be away from the contact point and the travel positive")
    a_z, a_y = travel_m * abs(dy) / r, travel_m * abs(dz) / r
    # Rising means rotating by sign(dy); the lateral motion is then -sign(dy) dz.
    outward = -math.copysign(1.0, dy) * dz > 0 if dy else dz < 0
    mode: PlatformMode = (
        "vertical" if a_y < 1e-3 * travel_m else "lateral" if a_z < 1e-3 * travel_m else "mixed"
    )
    platform = PlatformTest(
        mode, a_y if mode != "vertical" else travel_m, "outward" if outward else "inward"
    )
    return platform, StandardTest(amplitude_m=a_z if mode != "lateral" else travel_m)


@dataclass(frozen=True)
class PlatformExcitation:
    """Vertical and lateral platform motion on one half-step grid, prepared once per test."""

    platform: PlatformTest
    vertical: Excitation
    lateral: PlateMotion  # on the same half-step grid, + outward

    @property
    def mode(self) -> PlatformMode:
        return self.platform.mode

    @property
    def vertical_amplitude_m(self) -> float:
        return float(np.max(self.vertical.motion.zeta_m)) / 2.0

    @property
    def lateral_amplitude_m(self) -> float:
        return float(np.max(np.abs(self.lateral.zeta_m))) / 2.0


@lru_cache(maxsize=8)  # about 13 MB each at the 0.25 ms step
def platform_excitation(
    static_load_n: float,
    platform: PlatformTest = PlatformTest(),
    test: StandardTest = StandardTest(),
    sample_rate_hz: float = 1000.0,
    max_step_s: float = MAX_STEP_S,
) -> PlatformExcitation:
    """The standard run-down on the platform; `test.amplitude_m` is the vertical amplitude.

    Parameters
    ----------
    static_load_n : float
        Static wheel load N_st, N (sets the hold time).
    platform : PlatformTest
        Mode, lateral amplitude (m) and direction.
    test : StandardTest
        Frequency profile and vertical amplitude, m.
    sample_rate_hz : float
        Output sample rate, Hz.
    max_step_s : float
        Integration step limit, s.
    """
    a_z = 0.0 if platform.mode == "lateral" else test.amplitude_m
    a_y = 0.0 if platform.mode == "vertical" else platform.lateral_amplitude_m
    vertical = standard_excitation(
        static_load_n, replace(test, amplitude_m=a_z), sample_rate_hz, max_step_s
    )
    lat = standard_excitation(
        static_load_n, replace(test, amplitude_m=a_y), sample_rate_hz, max_step_s
    ).motion
    if platform.lateral_direction == "inward":
        lat = PlateMotion(lat.t_s, -lat.zeta_m, -lat.zeta_dot_m_s, -lat.zeta_ddot_m_s2, lat.f_hz)
    return PlatformExcitation(platform, vertical, lat)


def corner_excitation(
    corner: MacPhersonCorner,
    platform: PlatformTest | None = None,
    test: StandardTest | None = None,
    sample_rate_hz: float = 1000.0,
) -> PlatformExcitation:
    """The platform test of a corner; what is not given comes from the vehicle's platform."""
    plat = corner.vehicle.platform
    return platform_excitation(
        corner.static_load_n,
        PlatformTest.of(plat) if platform is None else platform,
        StandardTest(amplitude_m=plat.vertical_amplitude_m) if test is None else test,
        sample_rate_hz,
        min(MAX_STEP_S, corner.max_step_s),
    )


@dataclass(frozen=True)
class CornerTruth:
    """What the corner did at the output samples: for tests, fits and the 3D view."""

    t_s: NDArray[np.float64]
    contact_force_n: NDArray[np.float64]  # tyre radial force N (static load included)
    f_dz_n: NDArray[np.float64]  # N - N_st
    lateral_force_n: NDArray[np.float64]  # tyre's lateral force on the platform, + outward
    zeta_m: NDArray[np.float64]
    zeta_ddot_m_s2: NDArray[np.float64]
    lateral_m: NDArray[np.float64]  # platform lateral displacement
    f_hz: NDArray[np.float64]
    positions: NDArray[np.float64]  # (n, N_DOF) from rest, m and rad (macpherson_kernel.Q_*)
    elements: NDArray[np.float64]  # (n, N_OUT) element outputs (macpherson_kernel.OUT_*)

    @property
    def in_contact(self) -> NDArray[np.bool_]:
        return self.contact_force_n > 0.0


def _check_step(corner: MacPhersonCorner, exc: PlatformExcitation) -> None:
    if exc.vertical.step_s > corner.max_step_s * (1 + 1e-9):
        raise ValueError(
            f"integration step {exc.vertical.step_s * 1e3:.3f} ms is too long for this corner "
            f"(at most {corner.max_step_s * 1e3:.3f} ms): prepare the excitation with it"
        )


def run(corner: MacPhersonCorner, exc: PlatformExcitation) -> CornerTruth:
    """Integrate the corner over a prepared platform excitation from rest."""
    _check_step(corner, exc)
    v, lat = exc.vertical.motion, exc.lateral
    x0 = corner.static_state()
    pos, out = mk.integrate(
        corner.kernel_params(),
        v.zeta_m,
        v.zeta_dot_m_s,
        lat.zeta_m,
        lat.zeta_dot_m_s,
        exc.vertical.step_s,
        x0,
        exc.vertical.every,
    )
    return _truth(corner, exc, pos, out, x0)


def run_many(corners: list[MacPhersonCorner], exc: PlatformExcitation) -> list[CornerTruth]:
    """`run` for several corners on one excitation, in parallel on the machine's cores."""
    for c in corners:
        _check_step(c, exc)
    v, lat = exc.vertical.motion, exc.lateral
    params = np.stack([c.kernel_params() for c in corners])
    x0s = np.stack([c.static_state() for c in corners])
    pos, out = mk.integrate_many(
        params,
        v.zeta_m,
        v.zeta_dot_m_s,
        lat.zeta_m,
        lat.zeta_dot_m_s,
        exc.vertical.step_s,
        x0s,
        exc.vertical.every,
    )
    return [_truth(c, exc, pos[i], out[i], x0s[i]) for i, c in enumerate(corners)]


def _truth(
    corner: MacPhersonCorner, exc: PlatformExcitation, pos: NDArray, out: NDArray, x0: NDArray
) -> CornerTruth:
    v = exc.vertical.motion
    sl = slice(None, None, 2 * exc.vertical.every)
    n = out[:, mk.OUT_CONTACT_N]
    return CornerTruth(
        t_s=v.t_s[sl],
        contact_force_n=n,
        f_dz_n=n - corner.static_load_n,
        lateral_force_n=out[:, mk.OUT_LATERAL_N],
        zeta_m=v.zeta_m[sl],
        zeta_ddot_m_s2=v.zeta_ddot_m_s2[sl],
        lateral_m=exc.lateral.zeta_m[sl],
        f_hz=v.f_hz[sl],
        positions=pos - x0[: mk.N_DOF],
        elements=out,
    )


def to_recording(
    corner: MacPhersonCorner,
    truth: CornerTruth,
    exc: PlatformExcitation,
    sensors: SensorOptions = SensorOptions(wheel="FL"),
) -> Recording:
    """The platform's view of a simulated test as a stand-recording/1 (mode in the metadata)."""
    m3 = corner.plate_mass_kg
    f_opm = truth.contact_force_n + m3 * (truth.zeta_ddot_m_s2 + G)
    lateral = LateralSignals(
        force_n=truth.lateral_force_n,
        displacement_m=None if exc.mode == "vertical" else truth.lateral_m,
    )
    channels = sensor_channels(
        truth.t_s, truth.zeta_m, f_opm, truth.zeta_ddot_m_s2, sensors, lateral
    )
    meta = RecordingMeta(
        wheel=sensors.wheel,
        plate_mass_kg=float(
            m3 if sensors.plate_mass_meta_kg is None else sensors.plate_mass_meta_kg
        ),
        static_force_n=round(corner.static_load_n + m3 * G, 3),
        stand_id=sensors.stand_id,
        recorded_at=datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z"),
        vehicle_vin=sensors.vehicle_vin,
        excitation_amplitude_m=exc.lateral_amplitude_m
        if exc.mode == "lateral"
        else exc.vertical_amplitude_m,
        mode=exc.mode,
        force_delay_s=sensors.force_delay_s or None,
        simulated=True,
        extra={
            "vehicle_model": corner.vehicle.name,
            "condition": corner.condition_name,
            "damper_scale": repr(corner.damper_scale),
            "lateral_amplitude_m": repr(exc.lateral_amplitude_m),
            "lateral_direction": exc.platform.lateral_direction,
        },
    )
    return Recording(meta=meta, channels=channels)


def simulate_platform_test(
    corner: MacPhersonCorner,
    sensors: SensorOptions = SensorOptions(wheel="FL"),
    platform: PlatformTest | None = None,
    test: StandardTest | None = None,
    sample_rate_hz: float = 1000.0,
) -> tuple[Recording, CornerTruth]:
    """One simulated platform test of a corner: the recording and the truth."""
    exc = corner_excitation(corner, platform, test, sample_rate_hz)
    truth = run(corner, exc)
    return to_recording(corner, truth, exc, sensors), truth
