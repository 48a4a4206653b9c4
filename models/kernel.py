"""Compiled time-domain kernel of the quarter car on the stand (domain.md section 4).

Fixed-step classical Runge-Kutta on absolute coordinates (zeta1, zeta1', zeta2, zeta2').
The plate's displacement and velocity are given on the half-step grid, so every
Runge-Kutta stage sees the exact excitation.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

# Layout of the parameter vector passed to the kernel.
P_M1, P_M2, P_G = 0, 1, 2
P_SPRING_PROGRESSIVE, P_K1, P_U1_STATIC, P_A1S1, P_A2S1, P_B2S1, P_C2S1, P_D2S1 = range(3, 11)
P_U1GR, P_OM0 = 11, 12
P_ATS1, P_U1GR_DOT = 13, 14
P_DAMPER_POWER, P_C1, P_CU, P_CO, P_WU, P_WO, P_IZ = range(15, 22)
P_TYRE_NONLINEAR, P_K2, P_AS2, P_BS2, P_CS2, P_C2, P_R, P_WHEEL_HOP = range(22, 30)
N_PARAMS = 30


@nb.njit(cache=True, inline="always")
def spring_force(p: NDArray, u1: float) -> float:
    """Suspension spring force F_s1 at deflection u1 (compression positive), N."""
    if p[P_SPRING_PROGRESSIVE] == 0.0:
        return p[P_M1] * p[P_G] + p[P_K1] * (u1 - p[P_U1_STATIC])
    if u1 <= p[P_U1GR]:
        return p[P_A1S1] * u1
    return ((p[P_A2S1] * u1 + p[P_B2S1]) * u1 + p[P_C2S1]) * u1 + p[P_D2S1]


@nb.njit(cache=True, inline="always")
def tyre_spring_force(p: NDArray, u2: float) -> float:
    """Tyre radial spring force F_s2 at deflection u2, N."""
    if p[P_TYRE_NONLINEAR] == 0.0:
        return p[P_K2] * u2
    return ((p[P_AS2] * u2 + p[P_BS2]) * u2 + p[P_CS2]) * u2


@nb.njit(cache=True, inline="always")
def _forces(p: NDArray, y: NDArray, z: float, zd: float) -> tuple[float, float]:
    """Suspension force (spring + friction + damper) and contact force N, N."""
    u1 = y[2] - y[0] + p[P_OM0]
    v1 = y[3] - y[1]
    f_susp = spring_force(p, u1)
    ats = p[P_ATS1]
    if ats > 0.0:
        vg = p[P_U1GR_DOT]
        if v1 > vg:
            f_susp += ats
        elif v1 < -vg:
            f_susp -= ats
        else:
            f_susp += ats * v1 / vg
    if p[P_DAMPER_POWER] == 0.0:
        f_susp += p[P_C1] * v1
    else:
        iz = p[P_IZ]
        if v1 < 0.0:
            f_susp -= iz * p[P_CO] * (-v1 * iz) ** p[P_WO]
        elif v1 > 0.0:
            f_susp += iz * p[P_CU] * (v1 * iz) ** p[P_WU]
    d = z - y[2] + p[P_R]
    dd = zd - y[3]
    if p[P_WHEEL_HOP] != 0.0:
        if d < 0.0:
            return f_susp, 0.0
        n = tyre_spring_force(p, d) + p[P_C2] * dd
        return f_susp, max(n, 0.0)
    return f_susp, tyre_spring_force(p, d) + p[P_C2] * dd


@nb.njit(cache=True, inline="always")
def _deriv(p: NDArray, y: NDArray, z: float, zd: float, out: NDArray) -> None:
    f_susp, n = _forces(p, y, z, zd)
    out[0] = y[1]
    out[1] = f_susp / p[P_M1] - p[P_G]
    out[2] = y[3]
    out[3] = (n - f_susp) / p[P_M2] - p[P_G]


@nb.njit(cache=True)
def integrate(
    p: NDArray, zeta_half: NDArray, zeta_dot_half: NDArray, h: float, y0: NDArray, every: int
) -> tuple[NDArray, NDArray]:
    """Integrate from y0 over the half-step excitation grid; sample every `every` steps.

    Returns the states (n_out, 4) and the contact force N (n_out) at steps 0, every, 2 every...
    """
    n_steps = (zeta_half.shape[0] - 1) // 2
    n_out = n_steps // every + 1
    states = np.empty((n_out, 4))
    contact = np.empty(n_out)
    y = y0.copy()
    k1 = np.empty(4)
    k2 = np.empty(4)
    k3 = np.empty(4)
    k4 = np.empty(4)
    tmp = np.empty(4)
    j = 0
    for i in range(n_steps + 1):
        if i % every == 0:
            states[j, :] = y
            contact[j] = _forces(p, y, zeta_half[2 * i], zeta_dot_half[2 * i])[1]
            j += 1
        if i == n_steps:
            break
        z0, zd0 = zeta_half[2 * i], zeta_dot_half[2 * i]
        zm, zdm = zeta_half[2 * i + 1], zeta_dot_half[2 * i + 1]
        z1, zd1 = zeta_half[2 * i + 2], zeta_dot_half[2 * i + 2]
        _deriv(p, y, z0, zd0, k1)
        for a in range(4):
            tmp[a] = y[a] + 0.5 * h * k1[a]
        _deriv(p, tmp, zm, zdm, k2)
        for a in range(4):
            tmp[a] = y[a] + 0.5 * h * k2[a]
        _deriv(p, tmp, zm, zdm, k3)
        for a in range(4):
            tmp[a] = y[a] + h * k3[a]
        _deriv(p, tmp, z1, zd1, k4)
        for a in range(4):
            y[a] += h / 6.0 * (k1[a] + 2.0 * k2[a] + 2.0 * k3[a] + k4[a])
    return states, contact


@nb.njit(cache=True, parallel=True)
def integrate_many(
    params: NDArray, zeta_half: NDArray, zeta_dot_half: NDArray, h: float, y0s: NDArray, every: int
) -> tuple[NDArray, NDArray]:
    """`integrate` for several parameter sets on one excitation, in parallel."""
    n_sets = params.shape[0]
    n_steps = (zeta_half.shape[0] - 1) // 2
    n_out = n_steps // every + 1
    states = np.empty((n_sets, n_out, 4))
    contact = np.empty((n_sets, n_out))
    for s in nb.prange(n_sets):
        st, c = integrate(params[s], zeta_half, zeta_dot_half, h, y0s[s], every)
        states[s] = st
        contact[s] = c
    return states, contact


def rhs_python(p: NDArray, y: NDArray, z: float, zd: float) -> NDArray:
    """The same right-hand side as the kernel, callable from Python (reference solvers)."""
    out = np.empty(4)
    _deriv(p, np.asarray(y, dtype=np.float64), z, zd, out)
    return out
