"""Compiled time-domain kernel of the quarter car on the stand (domain.md section 4).

Fixed-step classical Runge-Kutta on absolute coordinates (zeta1, zeta1', zeta2, zeta2').
The plate's displacement and velocity are given on the half-step grid, so every
Runge-Kutta stage sees the exact excitation. Compiled with numpy's error model: a
division by zero gives inf or nan (which the callers check) instead of a test and a
branch at every division; the results are otherwise the same to the bit.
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


@nb.njit(cache=True, error_model="numpy", inline="always")
def spring_force(p: NDArray, u1: float) -> float:
    """Suspension spring force F_s1 at deflection u1 (compression positive), N."""
    if p[P_SPRING_PROGRESSIVE] == 0.0:
        return p[P_M1] * p[P_G] + p[P_K1] * (u1 - p[P_U1_STATIC])
    if u1 <= p[P_U1GR]:
        return p[P_A1S1] * u1
    return ((p[P_A2S1] * u1 + p[P_B2S1]) * u1 + p[P_C2S1]) * u1 + p[P_D2S1]


@nb.njit(cache=True, error_model="numpy", inline="always")
def tyre_spring_force(p: NDArray, u2: float) -> float:
    """Tyre radial spring force F_s2 at deflection u2, N."""
    if p[P_TYRE_NONLINEAR] == 0.0:
        return p[P_K2] * u2
    return ((p[P_AS2] * u2 + p[P_BS2]) * u2 + p[P_CS2]) * u2


@nb.njit(cache=True, error_model="numpy", inline="always")
def _forces(
    p: NDArray, z1: float, v1: float, z2: float, v2: float, z: float, zd: float
) -> tuple[float, float]:
    """Suspension force (spring + friction + damper) and contact force N, N."""
    u1 = z2 - z1 + p[P_OM0]
    du1 = v2 - v1
    f_susp = spring_force(p, u1)
    ats = p[P_ATS1]
    if ats > 0.0:
        vg = p[P_U1GR_DOT]
        if du1 > vg:
            f_susp += ats
        elif du1 < -vg:
            f_susp -= ats
        else:
            f_susp += ats * du1 / vg
    if p[P_DAMPER_POWER] == 0.0:
        f_susp += p[P_C1] * du1
    else:
        iz = p[P_IZ]
        if du1 < 0.0:
            f_susp -= iz * p[P_CO] * (-du1 * iz) ** p[P_WO]
        elif du1 > 0.0:
            f_susp += iz * p[P_CU] * (du1 * iz) ** p[P_WU]
    return f_susp, _contact(p, z2, v2, z, zd)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _contact(p: NDArray, z2: float, v2: float, z: float, zd: float) -> float:
    """Tyre contact force N (zero when the wheel lifts off, if wheel hop is modelled), N."""
    d = z - z2 + p[P_R]
    dd = zd - v2
    if p[P_WHEEL_HOP] != 0.0:
        if d < 0.0:
            return 0.0
        return max(tyre_spring_force(p, d) + p[P_C2] * dd, 0.0)
    return tyre_spring_force(p, d) + p[P_C2] * dd


@nb.njit(cache=True, error_model="numpy", inline="always")
def _accel(
    p: NDArray, z1: float, v1: float, z2: float, v2: float, z: float, zd: float
) -> tuple[float, float]:
    """Body and wheel accelerations, m/s^2."""
    f_susp, n = _forces(p, z1, v1, z2, v2, z, zd)
    return f_susp / p[P_M1] - p[P_G], (n - f_susp) / p[P_M2] - p[P_G]


# nogil: fits evaluate several recordings' cars in threads at once.
@nb.njit(cache=True, error_model="numpy", nogil=True)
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
    # Scalars rather than small arrays: the stages then live in registers.
    z1, v1, z2, v2 = y0[0], y0[1], y0[2], y0[3]
    hh = 0.5 * h
    j = 0
    for i in range(n_steps + 1):
        if i % every == 0:
            states[j, 0], states[j, 1], states[j, 2], states[j, 3] = z1, v1, z2, v2
            # Only the contact force: the suspension force (a power law) is not needed here.
            contact[j] = _contact(p, z2, v2, zeta_half[2 * i], zeta_dot_half[2 * i])
            j += 1
        if i == n_steps:
            break
        zm, zdm = zeta_half[2 * i + 1], zeta_dot_half[2 * i + 1]
        a1, b1 = _accel(p, z1, v1, z2, v2, zeta_half[2 * i], zeta_dot_half[2 * i])
        a2, b2 = _accel(p, z1 + hh * v1, v1 + hh * a1, z2 + hh * v2, v2 + hh * b1, zm, zdm)
        v1_2, v2_2 = v1 + hh * a1, v2 + hh * b1
        a3, b3 = _accel(p, z1 + hh * v1_2, v1 + hh * a2, z2 + hh * v2_2, v2 + hh * b2, zm, zdm)
        v1_3, v2_3 = v1 + hh * a2, v2 + hh * b2
        v1_4, v2_4 = v1 + h * a3, v2 + h * b3
        a4, b4 = _accel(
            p,
            z1 + h * v1_3,
            v1_4,
            z2 + h * v2_3,
            v2_4,
            zeta_half[2 * i + 2],
            zeta_dot_half[2 * i + 2],
        )
        z1 += h / 6.0 * (v1 + 2.0 * v1_2 + 2.0 * v1_3 + v1_4)
        z2 += h / 6.0 * (v2 + 2.0 * v2_2 + 2.0 * v2_3 + v2_4)
        v1 += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        v2 += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    return states, contact


# nogil: a server hosting its job worker as threads keeps answering requests meanwhile.
@nb.njit(cache=True, error_model="numpy", parallel=True, nogil=True)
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


def use_threads(n: int) -> None:
    """Run the calling thread's parallel kernels (several cars at once) on `n` threads.

    numba's setting belongs to the calling thread: a job thread sets its own.
    """
    nb.set_num_threads(max(1, min(n, nb.config.NUMBA_NUM_THREADS)))


@nb.njit(cache=True, error_model="numpy")
def _rhs(p: NDArray, y: NDArray, z: float, zd: float) -> NDArray:
    a1, a2 = _accel(p, y[0], y[1], y[2], y[3], z, zd)
    out = np.empty(4)
    out[0], out[1], out[2], out[3] = y[1], a1, y[3], a2
    return out


def rhs_python(p: NDArray, y: NDArray, z: float, zd: float) -> NDArray:
    """The same right-hand side as the kernel, callable from Python (reference solvers)."""
    return _rhs(p, np.asarray(y, dtype=np.float64), float(z), float(zd))
