"""Resolved quarter-car parameters of one simulation: vehicle, damper scale, effects, overrides."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from functools import cached_property, lru_cache
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from models import kernel
from models.damping import choose_damper_scale, theta1_for_scale
from models.effects import ALL_EFFECTS, Effect
from models.linear import critical_damping_n_s_per_m
from models.vehicle import G, LinearParams, VehicleModel

ModelKind = Literal["linear", "nonlinear"]


def effects_for(model: ModelKind, without: frozenset[Effect] = frozenset()) -> frozenset[Effect]:
    """Effects switched on for a model kind: all for non-linear; plate inertia only for linear."""
    base = ALL_EFFECTS if model == "nonlinear" else frozenset({Effect.PLATE_INERTIA})
    return base - without


@dataclass(frozen=True)
class QuarterCar:
    """Everything one simulation needs, in SI units; build with `QuarterCar.from_vehicle`."""

    vehicle: VehicleModel
    damper_scale: float
    effects: frozenset[Effect]
    ats1_n: float
    m1_kg: float
    m2_kg: float
    k2_scale: float = 1.0
    plate_mass_kg: float = 14.5
    theta1: float = field(default=0.0)
    theta1_source: str = "table"

    @classmethod
    def from_vehicle(
        cls,
        vehicle: VehicleModel,
        damper_scale: float = 1.0,
        effects: frozenset[Effect] = ALL_EFFECTS,
        ats1_n: float | None = None,
        m1_kg: float | None = None,
        m2_kg: float | None = None,
        k2_scale: float = 1.0,
        plate_mass_kg: float | None = None,
    ) -> QuarterCar:
        """Resolve a vehicle model with a damper scale, the effects on, and optional overrides."""
        if damper_scale <= 0:
            raise ValueError(f"damper scale must be positive, got {damper_scale}")
        theta = theta1_for_scale(vehicle, damper_scale)
        return cls(
            vehicle=vehicle,
            damper_scale=damper_scale,
            effects=frozenset(effects),
            ats1_n=vehicle.nonlinear.ats1_n if ats1_n is None else float(ats1_n),
            m1_kg=vehicle.linear.m1_kg if m1_kg is None else float(m1_kg),
            m2_kg=vehicle.linear.m2_kg if m2_kg is None else float(m2_kg),
            k2_scale=k2_scale,
            plate_mass_kg=vehicle.stand.plate_mass_kg if plate_mass_kg is None else plate_mass_kg,
            theta1=theta.theta1,
            theta1_source=theta.source,
        )

    @cached_property
    def _hash(self) -> int:
        return hash(tuple(getattr(self, f.name) for f in fields(self)))

    def __hash__(self) -> int:
        # Cars key the replay fits' caches, each looked up many times; the generated hash
        # would hash the whole vehicle model (nested pydantic models) at every lookup.
        return self._hash

    def with_(self, **changes: object) -> QuarterCar:
        """A copy with some fields changed (theta1 follows the damper scale)."""
        qc = replace(self, **changes)  # type: ignore[arg-type]
        if "damper_scale" in changes:
            t = theta1_for_scale(self.vehicle, qc.damper_scale)
            qc = replace(qc, theta1=t.theta1, theta1_source=t.source)
        return qc

    def has(self, effect: Effect) -> bool:
        return effect in self.effects

    @property
    def static_load_n(self) -> float:
        """N_st = (m1 + m2) g, N."""
        return (self.m1_kg + self.m2_kg) * G

    @property
    def linear_params(self) -> LinearParams:
        """The linear table with this simulation's masses and tyre stiffness."""
        lin = self.vehicle.linear
        return lin.model_copy(
            update={
                "m1_kg": self.m1_kg,
                "m2_kg": self.m2_kg,
                "k2_n_per_m": lin.k2_n_per_m * self.k2_scale,
            }
        )

    @property
    def c1_n_s_per_m(self) -> float:
        """Equivalent linear damping c1 = theta1 * c_kr1 (approximate form, as the tables)."""
        return self.theta1 * critical_damping_n_s_per_m(self.vehicle.linear)

    @property
    def measured_plate_mass_kg(self) -> float:
        """The plate mass whose inertia the force sensor sees (0 with plate_inertia off)."""
        return self.plate_mass_kg if self.has(Effect.PLATE_INERTIA) else 0.0

    def kernel_params(self) -> NDArray[np.float64]:
        """The parameter vector of the compiled kernel."""
        nl = self.vehicle.nonlinear
        lin = self.vehicle.linear
        p = np.zeros(kernel.N_PARAMS)
        p[kernel.P_M1], p[kernel.P_M2], p[kernel.P_G] = self.m1_kg, self.m2_kg, G
        p[kernel.P_SPRING_PROGRESSIVE] = float(self.has(Effect.PROGRESSIVE_SPRING))
        p[kernel.P_K1] = lin.k1_n_per_m
        p[kernel.P_A1S1], p[kernel.P_A2S1], p[kernel.P_B2S1] = (
            nl.a1s1_n_per_m,
            nl.a2s1_n_per_m3,
            nl.b2s1_n_per_m2,
        )
        p[kernel.P_C2S1], p[kernel.P_D2S1], p[kernel.P_U1GR] = nl.c2s1_n_per_m, nl.d2s1_n, nl.u1gr_m
        p[kernel.P_OM0] = nl.om0_m
        p[kernel.P_U1_STATIC] = progressive_spring_static_deflection_m(self)
        p[kernel.P_ATS1] = self.ats1_n if self.has(Effect.SLIDING_FRICTION) else 0.0
        p[kernel.P_U1GR_DOT] = nl.u1gr_dot_m_per_s
        p[kernel.P_DAMPER_POWER] = float(self.has(Effect.DAMPER_POWER_LAW))
        p[kernel.P_C1] = self.c1_n_s_per_m
        p[kernel.P_CU] = nl.c_u * self.damper_scale
        p[kernel.P_CO] = nl.c_o * self.damper_scale
        p[kernel.P_WU], p[kernel.P_WO], p[kernel.P_IZ] = nl.w_u, nl.w_o, nl.i_z
        p[kernel.P_TYRE_NONLINEAR] = float(self.has(Effect.TYRE_NONLINEARITY))
        p[kernel.P_K2] = lin.k2_n_per_m * self.k2_scale
        p[kernel.P_AS2] = nl.as2_n_per_m3 * self.k2_scale
        p[kernel.P_BS2] = nl.bs2_n_per_m2 * self.k2_scale
        p[kernel.P_CS2] = nl.cs2_n_per_m * self.k2_scale
        p[kernel.P_C2] = lin.c2_n_s_per_m
        p[kernel.P_R] = nl.r_m
        p[kernel.P_WHEEL_HOP] = float(self.has(Effect.WHEEL_HOP))
        return p

    def static_state(self, zeta0_m: float = 0.0) -> NDArray[np.float64]:
        """Static equilibrium state (zeta1, zeta1', zeta2, zeta2') with the plate at zeta0_m."""
        p = self.kernel_params()
        u2 = _deflection_m(p, _TYRE, self.static_load_n)
        u1 = _deflection_m(p, _SPRING, self.m1_kg * G)
        zeta2 = zeta0_m + self.vehicle.nonlinear.r_m - u2
        zeta1 = zeta2 + self.vehicle.nonlinear.om0_m - u1
        return np.array([zeta1, 0.0, zeta2, 0.0])


def car_for_choice(
    vehicle: VehicleModel,
    model: ModelKind,
    setting: int | None = None,
    damper_scale: float | None = None,
    theta1: float | None = None,
    without: frozenset[Effect] = frozenset(),
    ats1_n: float | None = None,
) -> QuarterCar:
    """The car a user asks for: model kind, one damper choice, effects removed, friction."""
    scale = choose_damper_scale(vehicle, setting, damper_scale, theta1)
    return QuarterCar.from_vehicle(vehicle, scale, effects_for(model, without), ats1_n=ats1_n)


def progressive_spring_static_deflection_m(qc: QuarterCar) -> float:
    """Static deflection of the progressive spring under m1 g: the linear spring's preload."""
    nl = qc.vehicle.nonlinear
    p = np.zeros(kernel.N_PARAMS)
    p[kernel.P_SPRING_PROGRESSIVE] = 1.0
    p[kernel.P_A1S1], p[kernel.P_A2S1], p[kernel.P_B2S1] = (
        nl.a1s1_n_per_m,
        nl.a2s1_n_per_m3,
        nl.b2s1_n_per_m2,
    )
    p[kernel.P_C2S1], p[kernel.P_D2S1], p[kernel.P_U1GR] = nl.c2s1_n_per_m, nl.d2s1_n, nl.u1gr_m
    return _deflection_m(p, _SPRING, qc.m1_kg * G)


# The kernel parameters the suspension spring's and the tyre's force laws read.
_SPRING = (
    kernel.P_M1,
    kernel.P_G,
    kernel.P_SPRING_PROGRESSIVE,
    kernel.P_K1,
    kernel.P_U1_STATIC,
    kernel.P_A1S1,
    kernel.P_A2S1,
    kernel.P_B2S1,
    kernel.P_C2S1,
    kernel.P_D2S1,
    kernel.P_U1GR,
)
_TYRE = (kernel.P_TYRE_NONLINEAR, kernel.P_K2, kernel.P_AS2, kernel.P_BS2, kernel.P_CS2)


def _deflection_m(p: NDArray[np.float64], law: tuple[int, ...], force_n: float) -> float:
    """Static deflection of the spring (`_SPRING`) or the tyre (`_TYRE`) of kernel
    parameters `p` under `force_n`, m."""
    return _cached_deflection_m(law, tuple(p[list(law)].tolist()), force_n)


# Cached: a fit's cars differ in their damper and friction, rarely in spring or load.
@lru_cache(maxsize=1024)
def _cached_deflection_m(law: tuple[int, ...], values: tuple[float, ...], force_n: float) -> float:
    p = np.zeros(kernel.N_PARAMS)
    p[list(law)] = values
    if law == _SPRING:
        return _solve_monotone(lambda u: kernel.spring_force(p, u) - force_n, 2.0)
    return _solve_monotone(lambda u: kernel.tyre_spring_force(p, u) - force_n, 0.5)


def _solve_monotone(fn: Callable[[float], float], limit_m: float) -> float:
    """Smallest positive root of a force-deflection residual, searched up to `limit_m`."""
    # Imported here: scipy.optimize costs a quarter second of every engine start.
    from scipy.optimize import brentq

    if fn(0.0) >= 0:
        raise ValueError("the static load is carried at zero deflection: check the model data")
    lo, hi = 0.0, 1e-4
    while fn(hi) <= 0:
        lo, hi = hi, hi * 1.5
        if hi > limit_m:
            raise ValueError("the spring cannot carry the static load within its travel")
    return float(brentq(fn, lo, hi, xtol=1e-13))
