"""Quarter-car model identification from a stand recording, for cars without a model.

Method
------
1. Masses: the static load gives m1 + m2 = N_st / g (`prep.signals.static_load_n`).
2. Linear fit: the analytic H_Fdz of the linear 2-DOF model (models/linear.py) against
   the measured complex dynamic stiffness F_dz/zeta per cycle (`prep.curves.ratio_dz`)
   over `LINEAR_BAND_HZ`, least squares on ln|H| and arg H with m2, k1, k2 and an
   equivalent c1 free (c2 from the template; it hardly shows in the sweep).
3. Non-linear refinement: the class template's non-linear shapes
   (models/data/templates/, `scaled_vehicle`) scaled to the parameters, driven by the
   recording's own plate motion and passed through the measurement's own curve
   extraction (backend.diagnostics.replay_fit.ReplayModel), fitted by bounded least
   squares with m2, k1, k2, the damper scale, the friction amplitude Ats1 and an offset
   of both damper exponents free (the exponent sets how damping varies with speed,
   which friction, a zero-exponent force, would otherwise absorb: a template exponent
   0.2 off biased the friction by about 8 N on the two published cars).
   Starts: the linear fit's masses and stiffnesses, with two (damper scale, friction)
   points that share the linear fit's equivalent damping.
4. Uncertainties (1 sigma): the refinement's Jacobian covariance, inflated by the
   residual variance and the residuals' autocorrelation (see friction.py); m1 has the
   uncertainty of m2 (their sum is measured).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, least_squares

from backend.diagnostics.prepared import PreparedRecording
from backend.diagnostics.replay_fit import (
    ATS1_BOUNDS_N,
    ATS1_STEP_N,
    SCALE_BOUNDS,
    SCALE_REL_STEP,
    ReplayModel,
    fit_on_replay,
)
from backend.diagnostics.signals import AnalysisError
from backend.diagnostics.templates import load_template
from backend.i18n import Msg
from models.damping import equivalent_c1_n_s_per_m
from models.linear import critical_damping_n_s_per_m, h_fdz
from models.quarter_car import QuarterCar
from models.recording import recording_sha256
from models.vehicle import (
    DamperSetting,
    DamperTable,
    G,
    Lineage,
    LinearParams,
    NonlinearParams,
    StandParams,
    VehicleModel,
)

ProgressFn = Callable[[str], None]

# Suspension velocity amplitude at which an identified damper's theta1 is linearised
# (the template's damper table uses the same), m/s.
THETA1_REFERENCE_VELOCITY_M_S = 0.3
LINEAR_BAND_HZ = (2.5, 22.0)
REFINE_BAND_HZ = (2.5, 20.0)
# Bounds of the identified parameters, as fractions of the total mass or absolute.
M2_FRACTION_BOUNDS = (0.06, 0.35)
K1_BOUNDS_N_PER_M = (5e3, 2e5)
K2_BOUNDS_N_PER_M = (5e4, 1.5e6)
C1_BOUNDS_N_S_PER_M = (20.0, 3e4)
# Finite-difference steps of the refinement (relative) for m2, k1, k2.
MASS_STIFFNESS_REL_STEP = 0.01
REFINE_MAX_NFEV = 25
# Offset added to both damper exponents of the template (identified), and its FD step.
EXPONENT_OFFSET_BOUNDS = (-0.7, 0.5)
EXPONENT_STEP = 0.03
# Starts of the refinement: (share of the linear fit's equivalent damping left to the
# damper, friction amplitude N), along the valley where the two share that damping.
START_POINTS = ((0.9, 15.0), (0.5, 50.0))


@dataclass(frozen=True)
class IdentifiedModel:
    """A quarter-car model identified from one recording, with 1-sigma uncertainties."""

    vehicle: VehicleModel  # in-memory VehicleModel (kind quarter-car), "identified-<sha8>"
    parameters: dict[str, float]  # m1_kg, m2_kg, k1_n_per_m, k2_n_per_m, damper_scale, ats1_n
    uncertainties: dict[str, float]  # 1 sigma, same keys


def _static_point(force: Callable[[float], float], load_n: float) -> tuple[float, float]:
    """Deflection (m) at which `force` carries `load_n`, and the tangent stiffness there."""
    hi = 1e-4
    while force(hi) < load_n:
        hi *= 1.5
        if hi > 2.0:
            raise ValueError("the template's law cannot carry the load")
    u = float(brentq(lambda x: force(x) - load_n, 0.0, hi, xtol=1e-12))
    du = max(1e-7, 1e-6 * u)
    return u, (force(u + du) - force(u - du)) / (2 * du)


def _spring(nl: NonlinearParams) -> Callable[[float], float]:
    """The suspension spring law F_s1(u1) of domain.md section 4, N."""

    def f(u: float) -> float:
        if u <= nl.u1gr_m:
            return nl.a1s1_n_per_m * u
        cubic = (nl.a2s1_n_per_m3 * u + nl.b2s1_n_per_m2) * u + nl.c2s1_n_per_m
        return cubic * u + nl.d2s1_n

    return f


def _tyre(nl: NonlinearParams) -> Callable[[float], float]:
    """The tyre radial spring law F_s2(u2), N."""

    def f(u: float) -> float:
        return ((nl.as2_n_per_m3 * u + nl.bs2_n_per_m2) * u + nl.cs2_n_per_m) * u

    return f


@cache
def _template_static(template: VehicleModel) -> tuple[float, float, float, float]:
    """Template spring and tyre tangent stiffnesses at its static points, N/m."""
    lin, nl = template.linear, template.nonlinear
    u1, k1 = _static_point(_spring(nl), lin.m1_kg * G)
    u2, k2 = _static_point(_tyre(nl), (lin.m1_kg + lin.m2_kg) * G)
    return u1, k1, u2, k2


def damper_table(vehicle: VehicleModel, template: VehicleModel) -> DamperTable:
    """The template's multipliers with theta1 linearised for `vehicle`'s damper and masses."""
    ckr = critical_damping_n_s_per_m(vehicle.linear)
    per_scale = equivalent_c1_n_s_per_m(vehicle, 1.0, THETA1_REFERENCE_VELOCITY_M_S) / ckr
    rows = tuple(
        DamperSetting(setting=r.setting, multiplier=r.multiplier, theta1=r.multiplier * per_scale)
        for r in template.damper.settings
    )
    return DamperTable(reference_setting=template.damper.reference_setting, settings=rows)


def scaled_vehicle(
    template: VehicleModel,
    name: str,
    m1_kg: float,
    m2_kg: float,
    k1_n_per_m: float,
    k2_n_per_m: float,
    ats1_n: float,
    damper_exponent_offset: float = 0.0,
    source: str = "",
    recordings: tuple[str, ...] = (),
    stand: StandParams | None = None,
) -> VehicleModel:
    """The template's non-linear shapes scaled to a car's masses and stiffnesses.

    Spring and tyre laws become F(u) = a F_template(u / b), with a the ratio of the
    static loads and b such that the tangent stiffness at the new static point is the
    given k1 (spring, load m1 g) or k2 (tyre, load (m1 + m2) g): the car sits at the
    same relative point of the curve as the template. The damper laws, exponents,
    kinematic ratio, friction linear zone, tyre radius and stand are the template's;
    the friction amplitude is `ats1_n`. `damper_exponent_offset` is added to both
    damper exponents, with the coefficients changed so that the damper force at the
    reference suspension velocity (0.3 m/s) stays the template's. `stand` replaces the
    template's stand (the recording's plate mass and amplitude).
    """
    lin_t, nl = template.linear, template.nonlinear
    stand = template.stand if stand is None else stand
    _, k1_t, _, k2_t = _template_static(template)
    a1 = m1_kg / lin_t.m1_kg
    b1 = a1 * k1_t / k1_n_per_m
    a2 = (m1_kg + m2_kg) / (lin_t.m1_kg + lin_t.m2_kg)
    b2 = a2 * k2_t / k2_n_per_m
    dw = float(damper_exponent_offset)
    u_ref = THETA1_REFERENCE_VELOCITY_M_S * nl.i_z  # damper speed at the reference, m/s
    nonlinear = nl.model_copy(
        update={
            "a1s1_n_per_m": a1 * nl.a1s1_n_per_m / b1,
            "a2s1_n_per_m3": a1 * nl.a2s1_n_per_m3 / b1**3,
            "b2s1_n_per_m2": a1 * nl.b2s1_n_per_m2 / b1**2,
            "c2s1_n_per_m": a1 * nl.c2s1_n_per_m / b1,
            "d2s1_n": a1 * nl.d2s1_n,
            "u1gr_m": b1 * nl.u1gr_m,
            "ats1_n": float(ats1_n),
            "w_u": nl.w_u + dw,
            "w_o": nl.w_o + dw,
            "c_u": nl.c_u * u_ref ** (-dw),
            "c_o": nl.c_o * u_ref ** (-dw),
            "as2_n_per_m3": a2 * nl.as2_n_per_m3 / b2**3,
            "bs2_n_per_m2": a2 * nl.bs2_n_per_m2 / b2**2,
            "cs2_n_per_m": a2 * nl.cs2_n_per_m / b2,
        }
    )
    linear = LinearParams(
        m1_kg=m1_kg,
        m2_kg=m2_kg,
        k1_n_per_m=k1_n_per_m,
        k2_n_per_m=k2_n_per_m,
        c2_n_s_per_m=lin_t.c2_n_s_per_m,
    )
    draft = VehicleModel.model_construct(
        name=name,
        kind="quarter-car",
        linear=linear,
        nonlinear=nonlinear,
        damper=template.damper,
        stand=stand,
    )
    return VehicleModel(
        name=name,
        kind="quarter-car",
        description=f"quarter-car model identified from a stand recording ({template.name} shapes)",
        source=source,
        linear=linear,
        nonlinear=nonlinear,
        damper=damper_table(draft, template),
        stand=stand,
        lineage=Lineage(base=template.name, recordings=recordings) if recordings else None,
    )


@dataclass(frozen=True)
class LinearFit:
    """The linear model's parameters fitted to the measured dynamic stiffness."""

    m2_kg: float
    k1_n_per_m: float
    k2_n_per_m: float
    c1_n_s_per_m: float
    rms: float  # rms residual (ln|H| and arg H in rad together)


def linear_fit(
    prep: PreparedRecording, template: VehicleModel, band_hz: tuple[float, float] = LINEAR_BAND_HZ
) -> LinearFit:
    """Least squares of the analytic H_Fdz (linear 2-DOF) on the measured F_dz/zeta per cycle."""
    c = prep.phase_curves
    m = c.in_band(band_hz) & np.isfinite(c.ratio_dz)
    f, h_meas = c.f_hz[m], c.ratio_dz[m]
    if f.size < 10:
        raise ValueError(f"only {f.size} cycles in {band_hz[0]:g}-{band_hz[1]:g} Hz")
    m_tot = prep.signals.static_load_n / G
    lin_t = template.linear
    c2 = lin_t.c2_n_s_per_m
    ratio = m_tot / (lin_t.m1_kg + lin_t.m2_kg)

    def params(x: NDArray) -> LinearParams:
        m2 = float(np.exp(x[0]))
        return LinearParams.model_construct(
            m1_kg=m_tot - m2,
            m2_kg=m2,
            k1_n_per_m=float(np.exp(x[1])),
            k2_n_per_m=float(np.exp(x[2])),
            c2_n_s_per_m=c2,
        )

    def resid(x: NDArray) -> NDArray:
        h = h_fdz(params(x), f, float(np.exp(x[3])))
        q = h / h_meas
        return np.concatenate([np.log(np.abs(q)), np.angle(q)])

    lo = np.log(
        [
            M2_FRACTION_BOUNDS[0] * m_tot,
            K1_BOUNDS_N_PER_M[0],
            K2_BOUNDS_N_PER_M[0],
            C1_BOUNDS_N_S_PER_M[0],
        ]
    )
    hi = np.log(
        [
            M2_FRACTION_BOUNDS[1] * m_tot,
            K1_BOUNDS_N_PER_M[1],
            K2_BOUNDS_N_PER_M[1],
            C1_BOUNDS_N_S_PER_M[1],
        ]
    )
    p0 = params(
        np.log([lin_t.m2_kg * ratio, lin_t.k1_n_per_m * ratio, lin_t.k2_n_per_m * ratio, 1.0])
    )
    best = None
    # A few equivalent dampings as starts: the cost has local minima in c1.
    for theta in (0.15, 0.35, 0.7):
        c1 = theta * critical_damping_n_s_per_m(p0)
        x0 = np.clip(np.log([p0.m2_kg, p0.k1_n_per_m, p0.k2_n_per_m, c1]), lo, hi)
        sol = least_squares(resid, x0, bounds=(lo, hi), method="trf", x_scale=0.1)
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    x = np.exp(best.x)
    return LinearFit(
        m2_kg=float(x[0]),
        k1_n_per_m=float(x[1]),
        k2_n_per_m=float(x[2]),
        c1_n_s_per_m=float(x[3]),
        rms=float(np.sqrt(2 * best.cost / best.fun.size)),
    )


def identify_model(prep: PreparedRecording, progress: ProgressFn | None = None) -> IdentifiedModel:
    """Identify a non-linear quarter-car model of the wheel from its recording.

    Parameters
    ----------
    prep : PreparedRecording
        The measured wheel's corrected signals and per-cycle curves.
    progress : callable, optional
        Receives short progress messages.

    Returns
    -------
    IdentifiedModel
        The model (the class template's shapes scaled to the identified masses,
        stiffnesses and friction, named "identified-<first 8 hex of the recording's
        SHA-256>"), its parameters (SI) and their 1-sigma uncertainties. `theta1` is
        the identified damper's energy-equivalent relative damping at 0.3 m/s
        suspension velocity amplitude (the template's convention).

    Raises
    ------
    AnalysisError
        Code "identification_failed" when no model can be fitted to the recording.
    """
    try:
        return _identify(prep, progress)
    except AnalysisError:
        raise
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        raise AnalysisError(
            "identification_failed", Msg("no quarter-car model could be identified: {exc}", exc=exc)
        ) from exc


def _identify(prep: PreparedRecording, progress: ProgressFn | None) -> IdentifiedModel:
    template = load_template()
    sha = recording_sha256(prep.recording)
    name = f"identified-{sha[:8]}"
    m_tot = prep.signals.static_load_n / G
    if progress:
        progress("identification: linear fit of the dynamic stiffness")
    lf = linear_fit(prep, template)

    stand = template.stand.model_copy(
        update={
            "plate_mass_kg": prep.signals.plate_mass_kg,
            "amplitude_m": round(prep.phase_curves.hold_zeta_amplitude_m, 4),
        }
    )

    def vehicle_of(x: NDArray) -> VehicleModel:
        return scaled_vehicle(
            template,
            name,
            m1_kg=m_tot - float(x[0]),
            m2_kg=float(x[0]),
            k1_n_per_m=float(x[1]),
            k2_n_per_m=float(x[2]),
            ats1_n=float(x[4]),
            damper_exponent_offset=float(x[5]),
            source=f"identified from recording sha256 {sha}",
            recordings=(sha,),
            stand=stand,
        )

    def make_car(x: NDArray) -> QuarterCar:
        v = vehicle_of(x)
        return QuarterCar.from_vehicle(v, float(x[3]), plate_mass_kg=prep.signals.plate_mass_kg)

    # Starts: the linear fit's equivalent damping shared between damper and friction.
    c_per_scale = equivalent_c1_n_s_per_m(template, 1.0, THETA1_REFERENCE_VELOCITY_M_S)
    lower = np.array(
        [
            M2_FRACTION_BOUNDS[0] * m_tot,
            K1_BOUNDS_N_PER_M[0],
            K2_BOUNDS_N_PER_M[0],
            SCALE_BOUNDS[0],
            ATS1_BOUNDS_N[0],
            EXPONENT_OFFSET_BOUNDS[0],
        ]
    )
    upper = np.array(
        [
            M2_FRACTION_BOUNDS[1] * m_tot,
            K1_BOUNDS_N_PER_M[1],
            K2_BOUNDS_N_PER_M[1],
            SCALE_BOUNDS[1],
            ATS1_BOUNDS_N[1],
            EXPONENT_OFFSET_BOUNDS[1],
        ]
    )
    starts = [
        np.array(
            [lf.m2_kg, lf.k1_n_per_m, lf.k2_n_per_m, share * lf.c1_n_s_per_m / c_per_scale, a, 0.0]
        )
        for share, a in START_POINTS
    ]

    def steps(x: NDArray) -> NDArray:
        r = MASS_STIFFNESS_REL_STEP
        return np.array(
            [
                r * x[0],
                r * x[1],
                r * x[2],
                max(SCALE_REL_STEP * x[3], 1e-3),
                ATS1_STEP_N,
                EXPONENT_STEP,
            ]
        )

    if progress:
        progress("identification: non-linear fit on the recording's plate motion")
    model = ReplayModel(prep, REFINE_BAND_HZ)
    fit = fit_on_replay(
        [model],
        lambda x: [make_car(x)],
        starts,
        lower,
        upper,
        steps,
        x_scale=np.array(
            [0.1 * lf.m2_kg, 0.1 * lf.k1_n_per_m, 0.05 * lf.k2_n_per_m, 0.05, 10.0, 0.1]
        ),
        progress=progress,
        label="identification",
        max_nfev=REFINE_MAX_NFEV,
        coarse=True,
    )
    x, s = fit.x, fit.sigma
    vehicle = vehicle_of(x)
    params = {
        "m1_kg": m_tot - float(x[0]),
        "m2_kg": float(x[0]),
        "k1_n_per_m": float(x[1]),
        "k2_n_per_m": float(x[2]),
        "damper_scale": float(x[3]),
        "ats1_n": float(x[4]),
        "theta1": QuarterCar.from_vehicle(vehicle, float(x[3])).theta1,
        "w_u": vehicle.nonlinear.w_u,
        "w_o": vehicle.nonlinear.w_o,
    }
    unc = {
        "m1_kg": float(s[0]),
        "m2_kg": float(s[0]),
        "k1_n_per_m": float(s[1]),
        "k2_n_per_m": float(s[2]),
        "damper_scale": float(s[3]),
        "ats1_n": float(s[4]),
        "theta1": float(s[3]) * params["theta1"] / float(x[3]),
        "w_u": float(s[5]),
        "w_o": float(s[5]),
    }
    return IdentifiedModel(vehicle=vehicle, parameters=params, uncertainties=unc)
