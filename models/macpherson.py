"""Resolved parameters of one MacPherson corner simulation: vehicle, condition, damper scale."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from models import macpherson_kernel as mk
from models.contact import contact_damping_n_s_per_m, reduced_mass_kg
from models.vehicle import Condition, G, JointCondition, MacPhersonVehicle

STATIC_TOLERANCE_N = 1e-7  # residual force of the static equilibrium, N (or N m)
# Runge-Kutta step limit: |lambda| h of the fastest mode at most this. RK4 is stable to
# 2.8; at 1.2 an undamped mode loses 1.7 % of its amplitude per step (the fastest modes,
# the arm on its joints, are damped by 30 % or more anyway).
MAX_LAMBDA_STEP = 1.2
# The mass (or inertia) parameter of each degree of freedom, in macpherson_kernel.Q_* order.
_MASS_OF_DOF = [
    mk.P_M_BODY,
    mk.P_M_HUB,
    mk.P_M_HUB,
    mk.P_I_HUB,
    mk.P_M_ARM,
    mk.P_M_ARM,
    mk.P_I_ARM,
    mk.P_M_ROD,
]
_GAPS = [mk.P_TM_GAP, mk.P_BU_GAP, mk.P_BJ_GAP]


def _unit(v: NDArray) -> NDArray:
    return v / np.hypot(v[0], v[1])


@dataclass(frozen=True)
class Joint:
    """One joint's resolved state: clearance, stiffnesses after the condition, restitution."""

    gap_m: float
    stiffness_scale: float
    restitution: float


@dataclass(frozen=True)
class MacPhersonCorner:
    """Everything one simulation needs; build with `MacPhersonCorner.from_vehicle`."""

    vehicle: MacPhersonVehicle
    condition_name: str
    condition: Condition
    damper_scale: float = 1.0

    @classmethod
    def from_vehicle(
        cls,
        vehicle: MacPhersonVehicle,
        condition: str | Condition = "good",
        damper_scale: float = 1.0,
    ) -> MacPhersonCorner:
        """Resolve a vehicle with a named (or explicit) condition and a damper multiplier."""
        if damper_scale <= 0:
            raise ValueError(f"damper scale must be positive, got {damper_scale}")
        if isinstance(condition, str):
            if condition not in vehicle.conditions:
                known = ", ".join(vehicle.conditions)
                raise ValueError(f"unknown condition {condition!r} (known: {known})")
            name, cond = condition, vehicle.conditions[condition]
        else:
            name, cond = "custom", condition
        return cls(vehicle, name, cond, damper_scale)

    def with_joint(self, joint: str, **changes: float | None) -> MacPhersonCorner:
        """A copy with one joint's condition changed (gap_m, stiffness_scale, restitution)."""
        jc: JointCondition = getattr(self.condition, joint)
        cond = self.condition.model_copy(update={joint: jc.model_copy(update=changes)})
        return replace(self, condition_name="custom", condition=cond)

    def joint(self, name: str) -> Joint:
        """The resolved state of `ball_joint`, `bush` or `top_mount`."""
        jc: JointCondition = getattr(self.condition, name)
        material = getattr(self.vehicle, name).material
        e = (
            self.vehicle.materials[material].restitution
            if jc.restitution is None
            else jc.restitution
        )
        return Joint(jc.gap_m, jc.stiffness_scale, e)

    @property
    def plate_mass_kg(self) -> float:
        """The platform's vertical moving mass m3, kg."""
        return self.vehicle.platform.plate_mass_kg

    def _design_params(self) -> NDArray[np.float64]:
        """Kernel parameters with the lateral tyre reference at the design position."""
        v = self.vehicle
        geo, m = v.geometry, v.masses
        pt = {k: np.asarray(getattr(geo, k), dtype=float) for k in type(geo).model_fields}
        g_hub, g_arm = pt["unsprung_cog_m"], pt["arm_cog_m"]
        contact = np.array([pt["wheel_centre_m"][0], 0.0])
        es = _unit(pt["top_mount_m"] - pt["spring_seat_m"])
        ns = np.array([es[1], -es[0]])  # across the strut axis, pointing outward
        et = _unit(pt["tie_rod_outer_m"] - pt["tie_rod_inner_m"])
        p = np.zeros(mk.N_PARAMS)
        p[mk.P_G] = G
        p[mk.P_M_BODY], p[mk.P_M_HUB], p[mk.P_I_HUB] = (
            m.body_kg,
            m.unsprung_kg,
            m.unsprung_inertia_kg_m2,
        )
        p[mk.P_M_ARM], p[mk.P_I_ARM], p[mk.P_M_ROD] = m.arm_kg, m.arm_inertia_kg_m2, m.rod_kg
        for (iy, iz), point, cog in (
            ((mk.P_C_DY, mk.P_C_DZ), contact, g_hub),
            ((mk.P_S_DY, mk.P_S_DZ), pt["spring_seat_m"], g_hub),
            ((mk.P_U_DY, mk.P_U_DZ), pt["top_mount_m"], g_hub),
            ((mk.P_T_DY, mk.P_T_DZ), pt["tie_rod_outer_m"], g_hub),
            ((mk.P_BH_DY, mk.P_BH_DZ), pt["ball_joint_m"], g_hub),
            ((mk.P_A_DY, mk.P_A_DZ), pt["arm_pivot_m"], g_arm),
            ((mk.P_BA_DY, mk.P_BA_DZ), pt["ball_joint_m"], g_arm),
        ):
            p[iy], p[iz] = point - cog
        p[mk.P_ES_Y], p[mk.P_ES_Z] = es
        p[mk.P_NS_Y], p[mk.P_NS_Z] = ns
        p[mk.P_ET_Y], p[mk.P_ET_Z] = et
        t = v.tyre
        p[mk.P_TYRE_D0] = t.free_radius_m - geo.wheel_centre_m[1]
        p[mk.P_KZ], p[mk.P_CZ] = t.radial_stiffness_n_per_m, t.radial_damping_n_s_per_m
        p[mk.P_KY], p[mk.P_CY] = t.lateral_stiffness_n_per_m, t.lateral_damping_n_s_per_m
        p[mk.P_MU] = t.friction_coefficient
        # Spring preload at rest: it carries the body and the rod along the strut axis.
        p[mk.P_SPRING_F0] = (m.body_kg + m.rod_kg) * G / es[1]
        p[mk.P_KS] = v.strut.spring_n_per_m
        p[mk.P_CD] = v.strut.damper_n_s_per_m * self.damper_scale
        tm, bu, bj = self.joint("top_mount"), self.joint("bush"), self.joint("ball_joint")
        m_rod_body = reduced_mass_kg(m.rod_kg, m.body_kg)
        m_hub_body = reduced_mass_kg(m.unsprung_kg, m.body_kg)
        m_arm_body = reduced_mass_kg(m.arm_kg, m.body_kg)
        m_arm_hub = reduced_mass_kg(m.arm_kg, m.unsprung_kg)
        for (ig, ik, ic, ik2, ic2), joint, k1, k2, m1, m2 in (
            (
                (mk.P_TM_GAP, mk.P_TM_KA, mk.P_TM_CA, mk.P_TM_KR, mk.P_TM_CR),
                tm,
                v.top_mount.axial_stiffness_n_per_m,
                v.top_mount.radial_stiffness_n_per_m,
                m_rod_body,
                m_hub_body,
            ),
            (
                (mk.P_BU_GAP, mk.P_BU_KY, mk.P_BU_CY, mk.P_BU_KZ, mk.P_BU_CZ),
                bu,
                v.bush.lateral_stiffness_n_per_m,
                v.bush.vertical_stiffness_n_per_m,
                m_arm_body,
                m_arm_body,
            ),
            (
                (mk.P_BJ_GAP, mk.P_BJ_KY, mk.P_BJ_CY, mk.P_BJ_KZ, mk.P_BJ_CZ),
                bj,
                v.ball_joint.lateral_stiffness_n_per_m,
                v.ball_joint.vertical_stiffness_n_per_m,
                m_arm_hub,
                m_arm_hub,
            ),
        ):
            # Every direction of a joint damps by the restitution of its material pair.
            k1, k2 = k1 * joint.stiffness_scale, k2 * joint.stiffness_scale
            p[ig] = joint.gap_m
            p[ik], p[ic] = k1, contact_damping_n_s_per_m(k1, m1, joint.restitution)
            p[ik2], p[ic2] = k2, contact_damping_n_s_per_m(k2, m2, joint.restitution)
        kt = v.bush.torsional_stiffness_n_m_per_rad * bu.stiffness_scale
        p[mk.P_BU_KT] = kt
        p[mk.P_BU_CT] = contact_damping_n_s_per_m(kt, m.arm_inertia_kg_m2, bu.restitution)
        p[mk.P_ST_K] = v.steering.stiffness_n_per_m
        p[mk.P_ST_C] = v.steering.damping_n_s_per_m
        return p

    @cached_property
    def _static(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return static_equilibrium(self._design_params())

    def kernel_params(self) -> NDArray[np.float64]:
        """The kernel's parameter vector (a fresh copy)."""
        return self._static[0].copy()

    def static_state(self) -> NDArray[np.float64]:
        """The state at rest on the still platform: positions at equilibrium, velocities zero."""
        return self._static[1].copy()

    @cached_property
    def max_step_s(self) -> float:
        """Largest integration step for the corner's fastest mode, s.

        From the eigenvalues of the linearised equations with every clearance closed (the
        contacts engaged: the stiffest and most damped state). The joints' damping follows
        their restitution, so a low restitution can call for a much shorter step.
        """
        p = self._static[0].copy()
        p[_GAPS] = 0.0
        x0 = self._static[1]
        dx, out = np.empty(mk.N_STATE), np.empty(mk.N_OUT)
        jac = np.empty((mk.N_STATE, mk.N_STATE))
        for i in range(mk.N_STATE):
            # The engaged system is linear: one-sided differences are exact to rounding.
            x = x0.copy()
            x[i] += 1e-6
            mk.rates(p, x, 0.0, 0.0, 0.0, 0.0, dx, out)
            jac[:, i] = dx
        mk.rates(p, x0, 0.0, 0.0, 0.0, 0.0, dx, out)
        jac -= dx[:, None]
        jac /= 1e-6
        return MAX_LAMBDA_STEP / float(np.abs(np.linalg.eigvals(jac)).max())

    @cached_property
    def static_load_n(self) -> float:
        """N_st: the tyre's contact force at rest, N (equals the vehicle's static load)."""
        return float(_element_outputs(self._static[0], self._static[1])[mk.OUT_CONTACT_N])


def _element_outputs(p: NDArray, x: NDArray) -> NDArray:
    dx = np.empty(mk.N_STATE)
    out = np.empty(mk.N_OUT)
    mk.rates(p, x, 0.0, 0.0, 0.0, 0.0, dx, out)
    return out


def _residual(p: NDArray, q: NDArray) -> NDArray:
    """Generalised forces at rest (positions q, velocities zero), N or N m."""
    x = np.concatenate([q, np.zeros(mk.N_DOF)])
    dx = np.empty(mk.N_STATE)
    mk.rates(p, x, 0.0, 0.0, 0.0, 0.0, dx, np.empty(mk.N_OUT))
    return dx[mk.N_DOF :] * p[_MASS_OF_DOF]


def static_equilibrium(p_design: NDArray) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Kernel parameters and state of the corner at rest on the still platform.

    The tyre's lateral reference is where the contact point comes to rest: the wheel is
    lowered onto the plate, so at rest the tyre carries no lateral force. The clearances
    are opened after a first solution without them: the damper rod, held along the axis
    by its top-mount gap alone, starts on the side its load pushes it to (inside the gap
    nothing locates it); the other joints are located by their neighbours.
    """
    p = p_design.copy()
    p[mk.P_KY] = 0.0
    p[mk.P_CY] = 0.0
    gaps = p[_GAPS].copy()
    p[_GAPS] = 0.0
    q = _solve_static(p, np.zeros(mk.N_DOF))
    if gaps.any():
        f_tm = _element_outputs(p, np.concatenate([q, np.zeros(mk.N_DOF)]))[mk.OUT_TM_F]
        p[_GAPS] = gaps
        q[mk.Q_ROD_S] += np.sign(f_tm) * 0.5 * p[mk.P_TM_GAP]
        q = _solve_static(p, q)
    p = p_design.copy()
    p[mk.P_Y_REF] = q[mk.Q_HUB_Y] - q[mk.Q_HUB_PHI] * p[mk.P_C_DZ]
    return p, np.concatenate([q, np.zeros(mk.N_DOF)])


def _solve_static(p: NDArray, q0: NDArray) -> NDArray:
    """Positions at which the generalised forces vanish, from the start q0 (m, rad)."""
    # Imported here: scipy.optimize costs a quarter second of every engine start.
    from scipy.optimize import least_squares

    scale = 1e-3  # unknowns in millimetres and milliradians: well conditioned
    sol = least_squares(
        lambda s: _residual(p, s * scale),
        q0 / scale,
        method="lm",
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
    )
    q = sol.x * scale
    res = float(np.abs(_residual(p, q)).max())
    if res > STATIC_TOLERANCE_N:
        raise ValueError(f"no static equilibrium found (residual {res:.3g} N)")
    return q
