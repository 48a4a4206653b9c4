"""Compiled time-domain kernel of a planar MacPherson front corner on the platform.

Front view, y outward from the wheel's centre plane, z up. Eight degrees of freedom,
measured from the design (rest) configuration:

    0 z_b        body (sprung share), vertical only: the rest of the car holds it laterally
    1-3 y_h, z_h, phi_h   hub: wheel, knuckle and strut tube, a rigid body; phi_h is camber
    4-6 y_a, z_a, th_a    lower arm, a rigid body between the bushes and the ball joint
    7 s_r        damper rod, along the strut axis (it follows the tube sideways)

Displacements are small (millimetres, milliradians), so the kinematics are linearised
about the design configuration: a point P of a body with centre of gravity G moves by
(y - phi (P_z - G_z), z + phi (P_y - G_y)), element directions are those at rest, and
the mass matrix is diagonal. The elements (each force acts on both parts it joins):

- tyre: radial spring-dashpot with lift-off (no force once the tyre leaves the plate,
  never pulling) and a lateral spring-dashpot at the contact point, limited by friction;
- strut: coil spring (preloaded) hub to body, damper hub to rod, both along the axis;
- top mount: rod to body along the axis (gap element, the damper's path), hub to body
  across the axis at the mount (radial rubber);
- bushes: arm to body, gap element laterally, spring-dashpot vertically, torsion;
- ball joint: hub to arm, gap element laterally, spring-dashpot vertically;
- steering: spring-dashpot along the tie rod, hub to body;
- gravity on every mass.

Fixed-step classical Runge-Kutta; the platform's vertical and lateral displacement and
velocity are given on the half-step grid, so every stage sees the exact excitation.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from models.contact import gap_force

N_DOF = 8
N_STATE = 2 * N_DOF
Q_BODY_Z, Q_HUB_Y, Q_HUB_Z, Q_HUB_PHI, Q_ARM_Y, Q_ARM_Z, Q_ARM_TH, Q_ROD_S = range(N_DOF)

# Layout of the parameter vector. Point offsets (DY, DZ) are from the body's CoG, m.
P_G, P_M_BODY, P_M_HUB, P_I_HUB, P_M_ARM, P_I_ARM, P_M_ROD = range(7)
P_C_DY, P_C_DZ, P_S_DY, P_S_DZ, P_U_DY, P_U_DZ, P_T_DY, P_T_DZ, P_BH_DY, P_BH_DZ = range(7, 17)
P_A_DY, P_A_DZ, P_BA_DY, P_BA_DZ = range(17, 21)
P_ES_Y, P_ES_Z, P_NS_Y, P_NS_Z, P_ET_Y, P_ET_Z = range(21, 27)  # strut axis, across, tie rod
P_TYRE_D0, P_KZ, P_CZ, P_KY, P_CY, P_MU, P_Y_REF = range(27, 34)
P_SPRING_F0, P_KS, P_CD = range(34, 37)
P_TM_GAP, P_TM_KA, P_TM_CA, P_TM_KR, P_TM_CR = range(37, 42)
P_BU_GAP, P_BU_KY, P_BU_CY, P_BU_KZ, P_BU_CZ, P_BU_KT, P_BU_CT = range(42, 49)
P_BJ_GAP, P_BJ_KY, P_BJ_CY, P_BJ_KZ, P_BJ_CZ = range(49, 54)
P_ST_K, P_ST_C = range(54, 56)
N_PARAMS = 56

# Element outputs at every output sample (forces in N, relative displacements in m).
OUT_CONTACT_N, OUT_LATERAL_N = 0, 1  # tyre radial force; lateral force on the platform (+y)
OUT_BJ_D, OUT_BJ_F, OUT_BU_D, OUT_BU_F, OUT_TM_D, OUT_TM_F = range(2, 8)  # gap elements
OUT_SPRING_N, OUT_DAMPER_N = 8, 9
N_OUT = 10


@nb.njit(cache=True)
def rates(
    p: NDArray,
    x: NDArray,
    zeta: float,
    zeta_dot: float,
    lat: float,
    lat_dot: float,
    dx: NDArray,
    out: NDArray,
) -> None:
    """State derivative of x (positions, then velocities) into dx; element outputs into out."""
    zb, yh, zh, ph, ya, za, ta, sr = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    vzb, vyh, vzh, vph, vya, vza, vta, vsr = x[8], x[9], x[10], x[11], x[12], x[13], x[14], x[15]
    g = p[P_G]
    esy, esz, nsy, nsz = p[P_ES_Y], p[P_ES_Z], p[P_NS_Y], p[P_NS_Z]
    ety, etz = p[P_ET_Y], p[P_ET_Z]
    # Generalised forces: body z; hub y, z, moment; arm y, z, moment; rod along the axis.
    fb = -p[P_M_BODY] * g
    fhy, fhz, mh = 0.0, -p[P_M_HUB] * g, 0.0
    fay, faz, ma = 0.0, -p[P_M_ARM] * g, 0.0
    fr = -p[P_M_ROD] * g * esz

    # Tyre at the contact point C of the hub.
    dy, dz = p[P_C_DY], p[P_C_DZ]
    cy, cz = yh - ph * dz, zh + ph * dy
    vcy, vcz = vyh - vph * dz, vzh + vph * dy
    d = p[P_TYRE_D0] + zeta - cz
    n = 0.0
    fty = 0.0
    if d > 0.0:
        n = max(p[P_KZ] * d + p[P_CZ] * (zeta_dot - vcz), 0.0)
        fty = -(p[P_KY] * (cy - lat - p[P_Y_REF]) + p[P_CY] * (vcy - lat_dot))
        lim = p[P_MU] * n
        fty = min(max(fty, -lim), lim)
    fhy += fty
    fhz += n
    mh += dy * n - dz * fty

    # Strut at the spring seat S: spring hub-body, damper hub-rod, along the axis.
    dy, dz = p[P_S_DY], p[P_S_DZ]
    comp = (yh - ph * dz) * esy + (zh + ph * dy) * esz - zb * esz
    v_axial = (vyh - vph * dz) * esy + (vzh + vph * dy) * esz
    fs = p[P_SPRING_F0] + p[P_KS] * comp
    fd = p[P_CD] * (v_axial - vsr)
    # The rod's weight across the axis rests on the tube.
    wr = p[P_M_ROD] * g
    fy_s = -(fs + fd) * esy + wr * esz * esy
    fz_s = -(fs + fd) * esz + wr * (esz * esz - 1.0)
    fhy += fy_s
    fhz += fz_s
    mh += dy * fz_s - dz * fy_s
    fb += fs * esz
    fr += fd

    # Top mount: rod to body along the axis (gap element).
    d_tm = sr - zb * esz
    f_tm = gap_force(d_tm, vsr - vzb * esz, p[P_TM_GAP], p[P_TM_KA], p[P_TM_CA])
    fr -= f_tm
    fb += f_tm * esz
    # Top mount: hub (strut tube) to body across the axis at the mount point U.
    dy, dz = p[P_U_DY], p[P_U_DZ]
    d_r = (yh - ph * dz) * nsy + (zh + ph * dy) * nsz - zb * nsz
    v_r = (vyh - vph * dz) * nsy + (vzh + vph * dy) * nsz - vzb * nsz
    f_r = p[P_TM_KR] * d_r + p[P_TM_CR] * v_r
    fhy -= f_r * nsy
    fhz -= f_r * nsz
    mh -= dy * f_r * nsz - dz * f_r * nsy
    fb += f_r * nsz

    # Steering: hub point T to body along the tie rod.
    dy, dz = p[P_T_DY], p[P_T_DZ]
    d_t = (yh - ph * dz) * ety + (zh + ph * dy) * etz - zb * etz
    v_t = (vyh - vph * dz) * ety + (vzh + vph * dy) * etz - vzb * etz
    f_t = p[P_ST_K] * d_t + p[P_ST_C] * v_t
    fhy -= f_t * ety
    fhz -= f_t * etz
    mh -= dy * f_t * etz - dz * f_t * ety
    fb += f_t * etz

    # Bushes: arm point A to body (lateral gap element, vertical spring, torsion).
    dy, dz = p[P_A_DY], p[P_A_DZ]
    d_bu = ya - ta * dz
    f_bu = gap_force(d_bu, vya - vta * dz, p[P_BU_GAP], p[P_BU_KY], p[P_BU_CY])
    f_bz = p[P_BU_KZ] * (za + ta * dy - zb) + p[P_BU_CZ] * (vza + vta * dy - vzb)
    fay -= f_bu
    faz -= f_bz
    ma -= dy * f_bz - dz * f_bu + p[P_BU_KT] * ta + p[P_BU_CT] * vta
    fb += f_bz

    # Ball joint: hub point B to arm point B (lateral gap element, vertical spring).
    hdy, hdz, ady, adz = p[P_BH_DY], p[P_BH_DZ], p[P_BA_DY], p[P_BA_DZ]
    d_bj = (yh - ph * hdz) - (ya - ta * adz)
    v_bj = (vyh - vph * hdz) - (vya - vta * adz)
    f_bj = gap_force(d_bj, v_bj, p[P_BJ_GAP], p[P_BJ_KY], p[P_BJ_CY])
    f_jz = p[P_BJ_KZ] * ((zh + ph * hdy) - (za + ta * ady)) + p[P_BJ_CZ] * (
        (vzh + vph * hdy) - (vza + vta * ady)
    )
    fhy -= f_bj
    fhz -= f_jz
    mh -= hdy * f_jz - hdz * f_bj
    fay += f_bj
    faz += f_jz
    ma += ady * f_jz - adz * f_bj

    for i in range(N_DOF):
        dx[i] = x[N_DOF + i]
    dx[8] = fb / p[P_M_BODY]
    dx[9] = fhy / p[P_M_HUB]
    dx[10] = fhz / p[P_M_HUB]
    dx[11] = mh / p[P_I_HUB]
    dx[12] = fay / p[P_M_ARM]
    dx[13] = faz / p[P_M_ARM]
    dx[14] = ma / p[P_I_ARM]
    dx[15] = fr / p[P_M_ROD]
    out[OUT_CONTACT_N] = n
    out[OUT_LATERAL_N] = -fty
    out[OUT_BJ_D], out[OUT_BJ_F] = d_bj, f_bj
    out[OUT_BU_D], out[OUT_BU_F] = d_bu, f_bu
    out[OUT_TM_D], out[OUT_TM_F] = d_tm, f_tm
    out[OUT_SPRING_N], out[OUT_DAMPER_N] = fs, fd


@nb.njit(cache=True)
def integrate(
    p: NDArray,
    zeta_half: NDArray,
    zeta_dot_half: NDArray,
    lat_half: NDArray,
    lat_dot_half: NDArray,
    h: float,
    x0: NDArray,
    every: int,
) -> tuple[NDArray, NDArray]:
    """Integrate from x0 over the half-step excitation grid; sample every `every` steps.

    Returns the positions (n_out, N_DOF) and the element outputs (n_out, N_OUT) at steps
    0, every, 2 every...
    """
    n_steps = (zeta_half.shape[0] - 1) // 2
    n_out = n_steps // every + 1
    positions = np.empty((n_out, N_DOF))
    outputs = np.empty((n_out, N_OUT))
    x = x0.copy()
    xs = np.empty(N_STATE)
    k1 = np.empty(N_STATE)
    k2 = np.empty(N_STATE)
    k3 = np.empty(N_STATE)
    k4 = np.empty(N_STATE)
    scratch = np.empty(N_OUT)
    hh = 0.5 * h
    j = 0
    for i in range(n_steps + 1):
        i0, im, i1 = 2 * i, 2 * i + 1, 2 * i + 2
        sample = i % every == 0
        # On output steps the first stage's element outputs are the sample's.
        sink = outputs[j] if sample else scratch
        rates(p, x, zeta_half[i0], zeta_dot_half[i0], lat_half[i0], lat_dot_half[i0], k1, sink)
        if sample:
            positions[j] = x[:N_DOF]
            j += 1
        if i == n_steps:
            break
        zm, zdm, lm, ldm = zeta_half[im], zeta_dot_half[im], lat_half[im], lat_dot_half[im]
        for s in range(N_STATE):
            xs[s] = x[s] + hh * k1[s]
        rates(p, xs, zm, zdm, lm, ldm, k2, scratch)
        for s in range(N_STATE):
            xs[s] = x[s] + hh * k2[s]
        rates(p, xs, zm, zdm, lm, ldm, k3, scratch)
        for s in range(N_STATE):
            xs[s] = x[s] + h * k3[s]
        rates(p, xs, zeta_half[i1], zeta_dot_half[i1], lat_half[i1], lat_dot_half[i1], k4, scratch)
        for s in range(N_STATE):
            x[s] += h / 6.0 * (k1[s] + 2.0 * k2[s] + 2.0 * k3[s] + k4[s])
    return positions, outputs


@nb.njit(cache=True, parallel=True)
def integrate_many(
    params: NDArray,
    zeta_half: NDArray,
    zeta_dot_half: NDArray,
    lat_half: NDArray,
    lat_dot_half: NDArray,
    h: float,
    x0s: NDArray,
    every: int,
) -> tuple[NDArray, NDArray]:
    """`integrate` for several parameter sets on one excitation, in parallel."""
    n_sets = params.shape[0]
    n_steps = (zeta_half.shape[0] - 1) // 2
    n_out = n_steps // every + 1
    positions = np.empty((n_sets, n_out, N_DOF))
    outputs = np.empty((n_sets, n_out, N_OUT))
    for s in nb.prange(n_sets):
        pos, o = integrate(
            params[s], zeta_half, zeta_dot_half, lat_half, lat_dot_half, h, x0s[s], every
        )
        positions[s] = pos
        outputs[s] = o
    return positions, outputs
