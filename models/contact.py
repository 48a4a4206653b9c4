"""Joints with clearance: the gap element and its restitution-to-damping relation.

A gap element of clearance g transmits no force while the relative displacement d of its
two parts stays inside the gap (|d| <= g/2). Outside, the parts are in contact with a
penetration p = |d| - g/2 and the force is a linear spring-dashpot, k p + c p', pushing
the parts apart; it is clamped at zero so that a contact never pulls (the faces separate
instead). A joint without clearance (g = 0) is bonded, both faces always touching: a
plain linear spring-dashpot, k d + c d', acting both ways.

The damping follows from the coefficient of restitution e of the mating materials. A
free impact of the effective mass m on a spring-dashpot of stiffness k and damping ratio
zeta = c / (2 sqrt(k m)) is part of a damped oscillation. The classical relation

    e = exp(-zeta pi / sqrt(1 - zeta^2)),  i.e.  zeta = -ln e / sqrt(pi^2 + ln^2 e),

assumes that the contact ends when the penetration returns to zero; with the no-pull
clamp it ends earlier, when the force reaches zero, and rebounds faster (e = 0.2 would
give 0.32, e = 0.4 give 0.47). For the clamped contact Schwager and Poeschel (Granular
Matter 9, 465-469, 2007) give the exact relation, used here (inverted numerically):

    e = exp(-zeta / sqrt(1 - zeta^2) (pi - atan2(2 zeta sqrt(1 - zeta^2), 1 - 2 zeta^2)))

It is monotonic for 0 <= zeta < 1 and covers e^-2 = 0.135 < e <= 1 (more dissipative
contacts would be over-damped); c = 2 zeta sqrt(k m).
"""

from __future__ import annotations

import math

import numba as nb

from models.vehicle import RESTITUTION_MIN


def restitution_for_damping_ratio(zeta: float) -> float:
    """Coefficient of restitution of a no-pull spring-dashpot contact of damping ratio zeta."""
    w = math.sqrt(1.0 - zeta * zeta)
    return math.exp(-zeta / w * (math.pi - math.atan2(2.0 * zeta * w, 1.0 - 2.0 * zeta * zeta)))


def damping_ratio(restitution: float) -> float:
    """Damping ratio zeta of a no-pull spring-dashpot contact rebounding with restitution e.

    Parameters
    ----------
    restitution : float
        Coefficient of restitution e, RESTITUTION_MIN <= e <= 1 (dimensionless).
    """
    if not RESTITUTION_MIN <= restitution <= 1.0:
        raise ValueError(f"restitution must be in [{RESTITUTION_MIN}, 1], got {restitution}")
    if restitution == 1.0:
        return 0.0
    # Imported here: scipy.optimize costs a quarter second of every engine start.
    from scipy.optimize import brentq

    return float(
        brentq(lambda z: restitution_for_damping_ratio(z) - restitution, 0.0, 0.999, xtol=1e-14)
    )


def contact_damping_n_s_per_m(
    stiffness_n_per_m: float, effective_mass_kg: float, restitution: float
) -> float:
    """Contact damping c = 2 zeta(e) sqrt(k m) of a joint, N s/m (or N m s/rad).

    Parameters
    ----------
    stiffness_n_per_m : float
        Contact stiffness k, N/m (or N m/rad for a torsional element).
    effective_mass_kg : float
        Effective mass of the impact, kg (or inertia, kg m^2).
    restitution : float
        Coefficient of restitution e of the mating materials (dimensionless).
    """
    return 2.0 * damping_ratio(restitution) * math.sqrt(stiffness_n_per_m * effective_mass_kg)


def reduced_mass_kg(m1_kg: float, m2_kg: float) -> float:
    """Effective mass m1 m2 / (m1 + m2) of two bodies colliding, kg."""
    return m1_kg * m2_kg / (m1_kg + m2_kg)


@nb.njit(cache=True, inline="always")
def gap_force(d: float, d_dot: float, gap: float, k: float, c: float) -> float:
    """Force of a gap element at relative displacement d (m) and rate d' (m/s), N.

    Positive when it pushes d back down (d above the gap), negative below; zero inside.
    """
    if gap == 0.0:
        return k * d + c * d_dot
    half = 0.5 * gap
    if d > half:
        return max(k * (d - half) + c * d_dot, 0.0)
    if d < -half:
        return min(k * (d + half) + c * d_dot, 0.0)
    return 0.0
