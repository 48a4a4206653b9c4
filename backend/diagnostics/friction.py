"""Friction separation: how much of Phi_min the suspension's sliding friction explains.

Phase-angle testers cannot tell sliding (dry) friction in the suspension from damping:
both dissipate energy and both raise Phi_min, so a worn damper on a car with stiff
bushes or seals can pass (domain.md section 6). The separation fits the vehicle's
non-linear model (domain.md section 4) to the recording with the damper scale and the
friction amplitude Ats1 free, then reports how much Phi_min the fitted friction adds.

Method
------
- The model is driven by the recording's own plate motion (`replay_excitation`, built
  once per call), integrated over the run-down cycles of the fit band and of the band
  Phi_min is read in only (from a warm-up before them, the car at rest), and its
  simulated stand recording goes through the same extraction as the measurement (the plate-inertia
  correction and the per-cycle fit, as the fixed linear map the replayed plate
  motion's cycles make of it: replay_fit), so the systematic effects of the extraction
  (cycle edges, trend terms, the sweep's transient) appear in both and cancel.
- The model car is the vehicle's full non-linear model with its unsprung mass and the
  sprung mass that carries the measured static load (a loaded car keeps its model
  otherwise). On an identified model the damper scale is relative to the class
  template's reference damper.
- Residuals, per run-down cycle in `FIT_BAND_HZ`: Phi(f) in degrees and ln|F_dz/zeta|,
  each divided by the measured per-cycle scatter of that curve (robust local estimate
  around a smooth local fit). The same plate motion gives the same cycles; when the
  counts differ the model curves are interpolated on f.
- Bounded least squares (`scipy.optimize.least_squares`, trust-region reflective) on
  (damper scale, Ats1) within `SCALE_BOUNDS` and `ATS1_BOUNDS_N`; the finite-difference
  Jacobian columns are simulated together with `run_many` (in parallel), and updated
  by secant steps between them (replay_fit). Starts: two (scale, Ats1) points
  simulated in one parallel batch along the friction-damping valley through the scale
  that the fast part's theta1 estimate implies; the better one starts the fit.
- Model-mismatch fallback: when the residuals stay well above the scatter (variance
  per degree of freedom > `POOR_FIT_VARIANCE`) on a table model, the car differs from
  its model where the stand sees it most: the tyre (inflation pressure) or the
  unsprung mass (rims, tyres). The fit is repeated with a tyre-stiffness scale and an
  unsprung-mass scale free too (the sprung mass keeps the measured static load),
  within `K2_SCALE_BOUNDS` and `M2_SCALE_BOUNDS` and with Gaussian priors centred on
  the vehicle model (`K2_PRIOR_SD`, `M2_PRIOR_SD`); the better fit is kept and the
  message says what differs. Identified models have their masses and tyre identified
  already and skip this.
- Uncertainty (1 sigma): covariance (J^T J)^-1 of the normalised residuals at the
  solution, multiplied by the residual variance per degree of freedom (never less
  than 1) and by the residuals' integrated autocorrelation time (neighbouring cycles
  share model error, so they are not independent).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.grading import GRADE_SHORT, grade_phi_min
from backend.diagnostics.prepared import PreparedRecording, ProgressFn
from backend.diagnostics.replay_fit import (
    ATS1_BOUNDS_N,
    ATS1_STEP_N,
    FIT_BAND_HZ,
    SCALE_BOUNDS,
    SCALE_REL_STEP,
    Prior,
    ReplayModel,
    fit_on_replay,
)
from backend.diagnostics.result import AnalysisResult, FrictionResult
from backend.i18n import Msg
from models.calibration import REFINE_HALFWIDTH_HZ
from models.damping import scale_for_theta1
from models.phase import find_phi_min
from models.quarter_car import QuarterCar
from models.vehicle import G, VehicleModel

# Friction that shifts Phi_min by this much (or changes the grade) is reported to the user.
WARN_CONTRIBUTION_DEG = 5.0
# Starts: (damper-scale factor on the fast part's estimate, friction N) along the valley
# where friction and damping trade Phi_min (the fast estimate holds both): little
# friction on the estimated damper, much friction on a weaker one.
START_POINTS = ((1.0, 10.0), (0.75, 60.0))
# A fit whose residual variance (in units of the per-cycle scatter) exceeds this is
# poor: the fit is repeated with the tyre stiffness and the unsprung mass free.
POOR_FIT_VARIANCE = 10.0
# Beyond this residual variance per degree of freedom (30 x the scatter) the model
# explains something else than damping and friction: no friction estimate.
UNDETERMINED_VARIANCE = 900.0
BOUND_MARGIN = 0.01  # a parameter within 1 % of its range from a bound sits on it
NEGATIVE_CONTRIBUTION_DEG = 0.5
K2_SCALE_BOUNDS = (0.6, 1.5)
K2_SCALE_STEP = 0.005
# The unsprung mass as a multiple of the model's: heavier rims and tyres, within bounds
# beyond which the fit says the friction is undetermined rather than follow further.
M2_SCALE_BOUNDS = (0.7, 1.8)
M2_SCALE_STEP = 0.01
# What a table model says of a real car's tyre and unsprung mass (1 sigma, relative).
K2_PRIOR_SD = 0.2
M2_PRIOR_SD = 0.35
# Start grid of the mismatch fit: (k2 scale, m2 scale).
START_MISMATCH = ((1.0, 1.0), (0.85, 1.0), (1.15, 1.0), (1.0, 1.4), (1.15, 1.4), (0.85, 1.4))
# A fitted tyre or unsprung mass this far from the model's is said in the message.
MISMATCH_NOTE = 0.03
# The fits' coarse search settles at 1 % (xtol, ftol); the full-step step finishes it. On
# 12 recordings (Astra Van, Agila, 20-250 N, theta1 0.05-0.5) 1e-2 instead of 1e-3 saved
# 8 % of the runs and moved no estimate by more than 0.02 N (0.1 sigma).
SEARCH_TOL = 1e-2


def _base_car(prep: PreparedRecording, vehicle: VehicleModel) -> QuarterCar:
    """The vehicle's full non-linear model, with the sprung mass carrying the measured load."""
    m2 = vehicle.linear.m2_kg
    m1 = prep.signals.static_load_n / G - m2
    if not 0.5 * vehicle.linear.m1_kg <= m1 <= 2.0 * vehicle.linear.m1_kg:
        m1 = vehicle.linear.m1_kg  # a load far from the model's: keep the model's masses
    return QuarterCar.from_vehicle(vehicle, 1.0, m1_kg=m1, plate_mass_kg=prep.signals.plate_mass_kg)


def _start_scale(vehicle: VehicleModel, result: AnalysisResult) -> float:
    """The damper scale the fast part's theta1 estimate implies (non-linear, else linear)."""
    est = result.theta1_estimate
    theta = est.nonlinear if est.nonlinear is not None else est.linear
    if theta is None:
        return 1.0
    try:
        s = scale_for_theta1(vehicle, theta).theta1
    except ValueError:
        return 1.0
    return float(np.clip(s, SCALE_BOUNDS[0], SCALE_BOUNDS[1]))


def warning_text(
    ats1_n: float, contribution_deg: float, damper_only_deg: float, grade: str, measured: str
) -> str | None:
    """One plain sentence for the technician when friction matters, else None."""
    words = warning_words(ats1_n, contribution_deg, damper_only_deg, grade, measured)
    return None if words is None else str(words)


def warning_words(
    ats1_n: float, contribution_deg: float, damper_only_deg: float, grade: str, measured: str
) -> Msg | None:
    """`warning_text` as a message for any language."""
    if contribution_deg < WARN_CONTRIBUTION_DEG and grade == measured:
        return None
    words = Msg(GRADE_SHORT.get(grade, grade))  # type: ignore[call-overload]
    params = {"ats1_n": ats1_n, "deg": contribution_deg, "alone_deg": damper_only_deg}
    if grade == measured:
        return Msg(
            "Suspension friction (about {ats1_n:.0f} N) adds {deg:.0f} deg to the phase angle: "
            "the shock absorber alone would still grade {grade} ({alone_deg:.0f} deg)",
            grade=words,
            **params,
        )
    return Msg(
        "Suspension friction (about {ats1_n:.0f} N) adds {deg:.0f} deg to the phase angle: "
        "the shock absorber alone would grade {grade} ({alone_deg:.0f} deg)",
        grade=words,
        **params,
    )


def _undetermined(
    x: NDArray, residual_variance: float, contribution_deg: float, result: AnalysisResult
) -> Msg | None:
    """Why the fit does not separate friction from damping, or None when it does.

    A parameter at its bound is no estimate (the car differs from the model in a way the
    fit cannot follow); friction that would lower Phi_min is not friction; a model that
    misses the curves by far explains something else (unsprung mass, tyre, sensors).
    """
    bounds = [SCALE_BOUNDS, ATS1_BOUNDS_N, K2_SCALE_BOUNDS, M2_SCALE_BOUNDS]
    names = [
        Msg("the damper scale"),
        Msg("the friction"),
        Msg("the tyre stiffness"),
        Msg("the unsprung mass"),
    ]
    for value, (lo, hi), name in zip(x, bounds, names, strict=False):
        margin = BOUND_MARGIN * (hi - lo)
        if (value <= lo + margin and lo > 0) or value >= hi - margin:
            return Msg(
                "{name} ends at its bound ({value:.3g}): the car differs from its vehicle "
                "model (unsprung mass, tyre) more than the fit can follow",
                name=name,
                value=float(value),
            )
    tol = result.phi_min_uncertainty_deg or 0.0
    if contribution_deg < -max(tol, NEGATIVE_CONTRIBUTION_DEG):
        return Msg(
            "the fit would have friction lower Phi_min by {deg:.1f} deg, which friction "
            "cannot do: the car differs from its vehicle model",
            deg=-contribution_deg,
        )
    if residual_variance > UNDETERMINED_VARIANCE:
        return Msg(
            "the vehicle model misses the measured curves by {times:.0f} times their scatter",
            times=float(np.sqrt(residual_variance)),
        )
    return None


def _mismatch_notes(k2_scale: float, m2_scale: float) -> list[Msg]:
    """What the mismatch fit found different from the vehicle model, in words."""
    notes = []
    if abs(k2_scale - 1.0) >= MISMATCH_NOTE:
        pct = abs(k2_scale - 1) * 100
        notes.append(
            Msg(
                "the tyre fitted {pct:.0f} % softer than the vehicle model's (check the "
                "inflation pressure)",
                pct=pct,
            )
            if k2_scale < 1
            else Msg(
                "the tyre fitted {pct:.0f} % stiffer than the vehicle model's (check the "
                "inflation pressure)",
                pct=pct,
            )
        )
    if abs(m2_scale - 1.0) >= MISMATCH_NOTE:
        pct = abs(m2_scale - 1) * 100
        notes.append(
            Msg(
                "the unsprung mass fitted {pct:.0f} % lighter than the vehicle model's (other "
                "rims or tyres?)",
                pct=pct,
            )
            if m2_scale < 1
            else Msg(
                "the unsprung mass fitted {pct:.0f} % heavier than the vehicle model's (other "
                "rims or tyres?)",
                pct=pct,
            )
        )
    return notes


def separate_friction(
    prep: PreparedRecording,
    vehicle: VehicleModel,
    result: AnalysisResult,
    progress: ProgressFn | None = None,
) -> FrictionResult:
    """Fit damper scale and suspension friction Ats1 of `vehicle` to the recording.

    Parameters
    ----------
    prep : PreparedRecording
        The measured wheel's corrected signals and curves.
    vehicle : VehicleModel
        The non-linear model of the car (a table model or an identified one).
    result : AnalysisResult
        The fast part of the diagnosis (its Phi_min, grade and theta1 estimate).
    progress : callable, optional
        Receives short progress messages.

    Returns
    -------
    FrictionResult
        status "done" with the estimate (N), its 1-sigma uncertainty (N), the fitted
        damper scale and the friction's share of Phi_min (deg); status "failed" with a
        message when the fit cannot be made.
    """
    try:
        return _separate(prep, vehicle, result, progress)
    except Exception as exc:  # a valid recording must get a result, not an exception
        return FrictionResult(
            status="failed", message=Msg("friction fit failed: {error}", error=str(exc))
        )


def _separate(
    prep: PreparedRecording,
    vehicle: VehicleModel,
    result: AnalysisResult,
    progress: ProgressFn | None,
) -> FrictionResult:
    # The model's runs cover the fit band and the band Phi_min is read in.
    band = result.band_hz
    span = (min(FIT_BAND_HZ[0], band[0]), max(FIT_BAND_HZ[1], band[1]))
    model = ReplayModel(prep, span_hz=span)
    if model.target.f_hz.size < 20:
        return FrictionResult(
            status="failed",
            message=Msg(
                "only {cycles} run-down cycles in {low_hz:g}-{high_hz:g} Hz: too few to fit "
                "friction",
                cycles=int(model.target.f_hz.size),
                low_hz=FIT_BAND_HZ[0],
                high_hz=FIT_BAND_HZ[1],
            ),
        )
    base = _base_car(prep, vehicle)

    total_kg = base.m1_kg + base.m2_kg  # the measured static load carries both masses

    def make_car(x: NDArray) -> QuarterCar:
        car = base.with_(damper_scale=float(x[0]), ats1_n=float(x[1]))
        if x.size == 2:
            return car
        m2 = base.m2_kg * float(x[3])
        return car.with_(k2_scale=float(x[2]), m2_kg=m2, m1_kg=total_kg - m2)

    s0 = _start_scale(vehicle, result)
    starts = [np.array([s0 * k, a]) for k, a in START_POINTS]
    ident = result.model.parameters if result.model.identified else None
    if ident and "damper_scale" in ident and "ats1_n" in ident:
        # The identification fitted both already (with the rest of the model): start there.
        s0 = ident["damper_scale"]
        starts = [np.array([s0, ident["ats1_n"]])]
    lower = np.array([SCALE_BOUNDS[0], ATS1_BOUNDS_N[0]])
    upper = np.array([SCALE_BOUNDS[1], ATS1_BOUNDS_N[1]])

    def steps(x: NDArray) -> NDArray:
        h = [max(SCALE_REL_STEP * x[0], 1e-3), ATS1_STEP_N]
        return np.array(h if x.size == 2 else [*h, K2_SCALE_STEP, M2_SCALE_STEP])

    x_scale = np.array([max(0.1 * s0, 0.02), 10.0])
    fit = fit_on_replay(
        [model],
        lambda x: [make_car(x)],
        starts,
        lower,
        upper,
        steps,
        x_scale,
        progress,
        "friction fit",
        tol=SEARCH_TOL,
        coarse=True,
    )
    notes: list[Msg] = []
    if fit.residual_variance > POOR_FIT_VARIANCE and not result.model.identified:
        # The model misses the recording by more than the noise: most often the tyre
        # (inflation pressure) or the unsprung mass (rims, tyres) differs from the
        # model's. Refit with both free, held near the model by its priors.
        if progress:
            progress("friction fit: poor fit, refitting with the tyre and unsprung mass free")
        scales = dict.fromkeys([float(fit.x[0]), s0])  # the 2-parameter fit may sit on a bound
        starts4 = [np.r_[sc, fit.x[1], k, m] for sc in scales for k, m in START_MISMATCH]
        fit4 = fit_on_replay(
            [model],
            lambda x: [make_car(x)],
            starts4,
            np.r_[lower, K2_SCALE_BOUNDS[0], M2_SCALE_BOUNDS[0]],
            np.r_[upper, K2_SCALE_BOUNDS[1], M2_SCALE_BOUNDS[1]],
            steps,
            np.r_[x_scale, 0.05, 0.1],
            progress,
            "friction fit with tyre and unsprung mass",
            prior=Prior(
                mean=np.array([0.0, 0.0, 1.0, 1.0]),
                sigma=np.array([np.inf, np.inf, K2_PRIOR_SD, M2_PRIOR_SD]),
            ),
            tol=SEARCH_TOL,
            coarse=True,
        )
        if fit4.curves[0] is not None and fit4.cost < fit.cost:
            fit = fit4
        if fit.x.size > 2:
            notes += _mismatch_notes(float(fit.x[2]), float(fit.x[3]))
    if fit.residual_variance > POOR_FIT_VARIANCE:
        notes.append(
            Msg(
                "the vehicle model misses the measured curves by {times:.0f} times their "
                "scatter: treat the friction estimate with care",
                times=float(np.sqrt(fit.residual_variance)),
            )
        )
    if not fit.success:
        notes.append(Msg("fit stopped early: {reason}", reason=str(fit.message)))
    fitted = fit.curves[0]
    if fitted is None:
        return FrictionResult(
            status="failed", message=Msg("the fitted model could not be simulated")
        )
    scale, ats1 = float(fit.x[0]), float(fit.x[1])
    x_zero = fit.x.copy()
    x_zero[1] = 0.0
    (zero_curves,) = model.curves([make_car(x_zero)])
    m_fit = find_phi_min(fitted.f_hz, fitted.phi_deg, band, REFINE_HALFWIDTH_HZ)
    m_zero = (
        None
        if zero_curves is None
        else find_phi_min(zero_curves.f_hz, zero_curves.phi_deg, band, REFINE_HALFWIDTH_HZ)
    )
    if m_fit is None or m_zero is None:
        return FrictionResult(
            status="failed",
            message=Msg("the fitted model has no phase minimum in the search band"),
            estimate_n=ats1,
            damper_scale=scale,
        )
    uncertainty = float(fit.sigma[1])
    if result.model.identified and result.model.uncertainties:
        # On an identified model the friction is only as certain as the identification,
        # whose fit also left the masses, stiffnesses and damper exponents free.
        uncertainty = max(uncertainty, result.model.uncertainties.get("ats1_n", 0.0))
    contribution = m_fit.phi_min_deg - m_zero.phi_min_deg
    assert result.phi_min_deg is not None  # the pipeline separates only a measured minimum
    damper_only = result.phi_min_deg - contribution
    why = _undetermined(fit.x, fit.residual_variance, contribution, result)
    if why is not None:
        return FrictionResult(
            status="undetermined",
            damper_scale=None,
            message=Msg("friction not determined: {why}", why=why),
            warning=None,
        )
    grade = grade_phi_min(damper_only)
    return FrictionResult(
        status="done",
        estimate_n=ats1,
        uncertainty_n=uncertainty,
        damper_scale=scale,
        phi_min_contribution_deg=contribution,
        damper_only_phi_min_deg=damper_only,
        damper_only_grade=grade,
        warning=warning_words(ats1, contribution, damper_only, grade, result.grade),
        message=Msg("{notes}", notes=notes) if notes else None,
    )
