"""Friction separation: how much of Phi_min the suspension's sliding friction explains.

Phase-angle testers cannot tell sliding (dry) friction in the suspension from damping:
both dissipate energy and both raise Phi_min, so a worn damper on a car with stiff
bushes or seals can pass (domain.md section 6). The separation fits the vehicle's
non-linear model (domain.md section 4) to the recording with the damper scale and the
friction amplitude Ats1 free, then reports how much Phi_min the fitted friction adds.

Method
------
- The model is driven by the recording's own plate motion (`replay_excitation`, built
  once per call), and its simulated stand recording goes through the same extraction
  as the measurement (`to_recording` without noise -> `prepare` -> per-cycle curves),
  so the systematic effects of the extraction (cycle edges, trend terms, the sweep's
  transient) appear in both and cancel.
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
  Jacobian columns are simulated together with `run_many` (in parallel). Starts: a
  small grid of (scale, Ats1) simulated in one parallel batch around the scale that
  the fast part's theta1 estimate implies; the best grid point starts the fit.
- Tyre fallback: when the residuals stay well above the scatter (variance per degree
  of freedom > `POOR_FIT_VARIANCE`) on a table model, the tyre most likely differs from
  the model's (inflation pressure); the fit is repeated with a tyre-stiffness scale
  free too, the better fit is kept and the message says so. Identified models have
  their tyre stiffness identified already and skip this.
- Uncertainty (1 sigma): covariance (J^T J)^-1 of the normalised residuals at the
  solution, multiplied by the residual variance per degree of freedom (never less
  than 1) and by the residuals' integrated autocorrelation time (neighbouring cycles
  share model error, so they are not independent).
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.signal import savgol_filter

from backend.diagnostics.analysis import PreparedRecording, prepare
from backend.diagnostics.curves import SweepCurves
from backend.diagnostics.grading import grade_phi_min
from backend.diagnostics.result import AnalysisResult, FrictionResult
from backend.diagnostics.signals import AnalysisError
from models.calibration import REFINE_HALFWIDTH_HZ
from models.damping import scale_for_theta1
from models.phase import find_phi_min
from models.quarter_car import QuarterCar
from models.simulate import SensorOptions, Truth, replay_excitation, run, run_many, to_recording
from models.vehicle import G, VehicleModel

ProgressFn = Callable[[str], None]

FIT_BAND_HZ = (3.0, 20.0)
SCALE_BOUNDS = (0.02, 3.0)
ATS1_BOUNDS_N = (0.0, 300.0)
# Finite-difference steps of the Jacobian: relative for the scale, absolute for Ats1.
SCALE_REL_STEP = 0.02
ATS1_STEP_N = 3.0
# Friction that shifts Phi_min by this much (or changes the grade) is reported to the user.
WARN_CONTRIBUTION_DEG = 5.0
# Start grid: damper-scale factors around the fast part's estimate, and friction values.
START_SCALE_FACTORS = (0.75, 1.0)
START_ATS1_N = (10.0, 60.0)
MAX_NFEV = 30
# A fit whose residual variance (in units of the per-cycle scatter) exceeds this is
# poor: the fit is repeated with the tyre stiffness free (k2 scale within the bounds).
POOR_FIT_VARIANCE = 10.0
K2_SCALE_BOUNDS = (0.6, 1.5)
K2_SCALE_STEP = 0.005
START_K2_SCALES = (0.85, 1.15)
# Per-cycle scatter: local cubic fit over this many cycles, robust sigma over a window.
SCATTER_FIT_CYCLES = 11
SCATTER_WINDOW_CYCLES = 31
MIN_SIGMA_PHI_DEG = 0.02
MIN_SIGMA_LOG_MAG = 2e-4


def robust_scatter(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per-cycle standard deviation of a noisy smooth curve (same length as `x`).

    The curve is fitted locally by a cubic (Savitzky-Golay over `SCATTER_FIT_CYCLES`
    cycles); the residuals' local robust spread (1.4826 x running median of |r| over
    `SCATTER_WINDOW_CYCLES` cycles) is corrected for the fit's own share of each point.
    """
    n = x.size
    w = min(SCATTER_FIT_CYCLES, n - 1 if n % 2 == 0 else n)
    if w < 5:
        s = float(np.std(x)) if n > 1 else 0.0
        return np.full(n, s)
    r = x - savgol_filter(x, w, 3, mode="interp")
    h = savgol_filter(np.eye(w)[w // 2], w, 3)[w // 2]  # the fit's weight on its own point
    a = np.abs(r) / math.sqrt(max(1.0 - h, 1e-3))
    half = SCATTER_WINDOW_CYCLES // 2
    out = np.empty(n)
    for i in range(n):
        out[i] = np.median(a[max(0, i - half) : i + half + 1])
    return 1.4826 * out


def integrated_autocorrelation(r: NDArray[np.float64], max_lag: int = 50) -> float:
    """tau = 1 + 2 sum rho_k of a residual sequence (Sokal window), at least 1."""
    r = r - r.mean()
    n = r.size
    var = float(r @ r) / n
    if n < 4 or var <= 0:
        return 1.0
    tau = 1.0
    for k in range(1, min(max_lag, n // 2)):
        rho = float(r[:-k] @ r[k:]) / ((n - k) * var)
        tau += 2.0 * rho
        if k >= 5 * tau:
            break
    return max(tau, 1.0)


class Target(Protocol):
    """Measured curves a model is fitted to: what the replay fit needs of them."""

    def residuals(self, c: SweepCurves | None) -> NDArray[np.float64]:
        """Normalised residuals (model - measurement) / scatter of simulated curves `c`."""
        ...

    def autocorrelation_time(self, r: NDArray[np.float64]) -> float:
        """Integrated autocorrelation time of a residual vector from `residuals`."""
        ...


@dataclass(frozen=True)
class MeasuredCurves:
    """The measured per-cycle curves the model is fitted to, with their scatter."""

    f_hz: NDArray[np.float64]
    phi_deg: NDArray[np.float64]
    log_mag: NDArray[np.float64]  # ln |F_dz / zeta| (N/m)
    sigma_phi_deg: NDArray[np.float64]
    sigma_log_mag: NDArray[np.float64]
    mask: NDArray[np.bool_]  # which cycles of the full run-down are in the fit band
    n_cycles: int  # run-down cycles of the measurement

    def on_target(self, c: SweepCurves) -> tuple[NDArray, NDArray]:
        """Model Phi and ln|F_dz/zeta| at the measured cycles of the fit band."""
        phi, lm = c.phi_deg, np.log(np.abs(c.ratio_dz))
        if c.f_hz.size == self.n_cycles and np.allclose(
            c.f_hz[self.mask], self.f_hz, rtol=2e-3, atol=0.0
        ):
            return phi[self.mask], lm[self.mask]
        # Different cycle counts: interpolate the model on f (run-down: f falls with time).
        order = np.argsort(c.f_hz)
        return (
            np.interp(self.f_hz, c.f_hz[order], phi[order]),
            np.interp(self.f_hz, c.f_hz[order], lm[order]),
        )

    def residuals(self, c: SweepCurves | None) -> NDArray[np.float64]:
        """Normalised residuals (model - measurement) / scatter, Phi then ln|F_dz/zeta|."""
        if c is None:
            return np.full(2 * self.f_hz.size, 1e3)
        phi, lm = self.on_target(c)
        r = np.concatenate(
            [(phi - self.phi_deg) / self.sigma_phi_deg, (lm - self.log_mag) / self.sigma_log_mag]
        )
        return np.where(np.isfinite(r), r, 1e3)

    def autocorrelation_time(self, r: NDArray[np.float64]) -> float:
        """The larger of the Phi and the ln|F_dz/zeta| residuals' autocorrelation times."""
        half = r.size // 2
        return max(integrated_autocorrelation(r[:half]), integrated_autocorrelation(r[half:]))


def measured_curves(curves: SweepCurves, band_hz: tuple[float, float]) -> MeasuredCurves:
    """The fit targets: Phi and ln|F_dz/zeta| per cycle in `band_hz`, with their scatter."""
    phi = curves.phi_deg
    lm = np.log(np.abs(curves.ratio_dz))
    s_phi = np.maximum(robust_scatter(phi), MIN_SIGMA_PHI_DEG)
    s_lm = np.maximum(robust_scatter(lm), MIN_SIGMA_LOG_MAG)
    m = curves.in_band(band_hz) & np.isfinite(phi) & np.isfinite(lm)
    return MeasuredCurves(
        f_hz=curves.f_hz[m],
        phi_deg=phi[m],
        log_mag=lm[m],
        sigma_phi_deg=s_phi[m],
        sigma_log_mag=s_lm[m],
        mask=m,
        n_cycles=int(curves.f_hz.size),
    )


class ReplayModel:
    """A model of the measured wheel on the recording's own plate motion.

    Built once per analysis: the replayed excitation and the measured targets are
    prepared here and reused by every model evaluation. Simulated curves are kept per
    car for the model's lifetime, so a car met again (a start point, a Jacobian column
    of another recording's parameter) is not simulated twice.

    The cars' `plate_mass_kg` is the plate's true moving mass; the simulated stand
    corrects its force with the recording's plate mass, as the measuring stand did.
    """

    def __init__(
        self,
        prep: PreparedRecording,
        band_hz: tuple[float, float] = FIT_BAND_HZ,
        target: Target | None = None,
    ):
        self.prep = prep
        self.band_hz = band_hz
        self.exc = replay_excitation(prep.recording)
        self.plate_mass_kg = prep.signals.plate_mass_kg
        # The simulated stand reports like the measuring one: with an accelerometer
        # channel only if the recording had one (else zeta'' is derived in both).
        self.sensors = SensorOptions(
            noise=False,
            plate_mass_meta_kg=self.plate_mass_kg,
            accelerometer=prep.signals.acceleration_source == "accelerometer",
        )
        self.target: Target = (
            measured_curves(prep.phase_curves, band_hz) if target is None else target
        )
        self.n_evaluations = 0
        self._seen: dict[QuarterCar, tuple[SweepCurves | None, NDArray[np.float64]]] = {}
        self._count_lock = threading.Lock()  # threads may simulate cars of one model

    def pending(self, cars: Sequence[QuarterCar]) -> list[QuarterCar]:
        """The cars (once each) whose curves are not known yet."""
        return list(dict.fromkeys(qc for qc in cars if qc not in self._seen))

    def simulate(self, cars: Sequence[QuarterCar], parallel: bool = True) -> None:
        """Simulate the cars not seen yet, in parallel unless the caller runs several models.

        With `parallel` False each car runs on the calling thread (the caller spreads
        several models over threads instead).
        """
        todo = self.pending(cars)
        if not todo:
            return
        if parallel and len(todo) > 1:
            truths: list[Truth] = run_many(todo, self.exc)
        else:
            truths = [run(qc, self.exc) for qc in todo]
        with self._count_lock:
            self.n_evaluations += len(todo)
        for qc, tr in zip(todo, truths, strict=True):
            c: SweepCurves | None = None
            if np.all(np.isfinite(tr.contact_force_n)):
                try:
                    c = prepare(to_recording(qc, tr, self.sensors)).phase_curves
                except AnalysisError:
                    c = None
            self._seen[qc] = (c, self.target.residuals(c))

    def curves(self, cars: Sequence[QuarterCar]) -> list[SweepCurves | None]:
        """Simulated per-cycle curves of each car through the measurement's extraction."""
        self.simulate(cars)
        return [self._seen[qc][0] for qc in cars]

    def residuals(self, cars: Sequence[QuarterCar]) -> list[NDArray[np.float64]]:
        """The target's normalised residuals of each car's simulated curves."""
        self.simulate(cars)
        return [self._seen[qc][1] for qc in cars]


def simulate_models(models: Sequence[ReplayModel], cars: Sequence[Sequence[QuarterCar]]) -> None:
    """Simulate each model's new cars; several models with work run on parallel threads."""
    busy = [(m, c) for m, c in zip(models, cars, strict=True) if m.pending(c)]
    if len(busy) == 1:
        busy[0][0].simulate(busy[0][1])
    elif busy:
        # One thread per core, each taking one (model, car) at a time and simulating and
        # extracting it serially (the kernel and the curve extraction release the GIL).
        tasks = [(m, qc) for m, c in busy for qc in m.pending(c)]
        with ThreadPoolExecutor(max_workers=min(len(tasks), os.cpu_count() or 1)) as pool:
            list(pool.map(lambda t: t[0].simulate([t[1]], parallel=False), tasks))


@dataclass(frozen=True)
class FitOutcome:
    """A bounded least-squares fit on the replayed excitation of one or more recordings."""

    x: NDArray[np.float64]
    sigma: NDArray[np.float64]
    cost: float
    residual_variance: float  # per degree of freedom
    autocorrelation_time: float
    curves: tuple[SweepCurves | None, ...]  # per model, at the solution
    residuals: tuple[NDArray[np.float64], ...]  # per model, at the solution
    jacobian: NDArray[np.float64]  # of the concatenated residuals, at the solution
    nfev: int
    success: bool
    message: str


CarsFn = Callable[[NDArray[np.float64]], Sequence[QuarterCar]]


def evaluate_on_replay(
    models: Sequence[ReplayModel], make_cars: CarsFn, xs: Sequence[NDArray[np.float64]]
) -> list[NDArray[np.float64]]:
    """The concatenated residuals of all models at each parameter vector of `xs`."""
    cars = [make_cars(x) for x in xs]
    simulate_models(models, [[c[i] for c in cars] for i in range(len(models))])
    per_model = [m.residuals([c[i] for c in cars]) for i, m in enumerate(models)]
    return [np.concatenate([r[k] for r in per_model]) for k in range(len(xs))]


def forward_jacobian(
    models: Sequence[ReplayModel],
    make_cars: CarsFn,
    x: NDArray[np.float64],
    h: NDArray[np.float64],
    upper: NDArray[np.float64],
    columns: Sequence[int] | None = None,
) -> NDArray[np.float64]:
    """Finite-difference Jacobian columns at `x` (all, or `columns`), simulated together.

    Each parameter steps forward by `h` unless that leaves the upper bound.
    """
    cols = range(x.size) if columns is None else columns
    shifted = []
    for j in cols:
        xj = x.copy()
        xj[j] = x[j] + h[j] if x[j] + h[j] <= upper[j] else x[j] - h[j]
        shifted.append(xj)
    r0, *rs = evaluate_on_replay(models, make_cars, [x, *shifted])
    return np.column_stack(
        [(rj - r0) / (xj[j] - x[j]) for j, rj, xj in zip(cols, rs, shifted, strict=True)]
    )


def outcome_at(
    models: Sequence[ReplayModel],
    make_cars: CarsFn,
    x: NDArray[np.float64],
    jacobian: NDArray[np.float64],
    nfev: int,
    success: bool,
    message: str,
) -> FitOutcome:
    """The fit's outcome at `x`: residuals, curves, autocorrelation and 1-sigma uncertainty.

    Uncertainty: covariance (J^T J)^-1 of the normalised residuals, multiplied by the
    residual variance per degree of freedom (never less than 1) and by the residuals'
    integrated autocorrelation time (each model's, weighted by its share of the cost).
    """
    cars = make_cars(x)
    per_model = [m.residuals([qc])[0] for m, qc in zip(models, cars, strict=True)]
    r = np.concatenate(per_model)
    taus = [m.target.autocorrelation_time(rm) for m, rm in zip(models, per_model, strict=True)]
    tau = pooled_autocorrelation(per_model, taus)
    sigma, s2 = inflated_sigma(jacobian, r, tau)
    return FitOutcome(
        x=x,
        sigma=sigma,
        cost=0.5 * float(r @ r),
        residual_variance=s2,
        autocorrelation_time=tau,
        curves=tuple(m.curves([qc])[0] for m, qc in zip(models, cars, strict=True)),
        residuals=tuple(per_model),
        jacobian=jacobian,
        nfev=nfev,
        success=success,
        message=message,
    )


def pooled_autocorrelation(
    residuals: Sequence[NDArray[np.float64]], taus: Sequence[float]
) -> float:
    """One autocorrelation time for several recordings' residuals: each one's `taus`,
    weighted by its share of the cost (1 when there is no cost)."""
    weights = [float(r @ r) for r in residuals]
    return float(np.average(taus, weights=weights)) if sum(weights) > 0 else 1.0


def inflated_sigma(
    jacobian: NDArray[np.float64],
    residuals: NDArray[np.float64],
    tau: float,
    prior_precision: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], float]:
    """1-sigma parameter uncertainties of a least-squares fit of normalised residuals.

    Covariance (J^T J)^-1 (pseudo-inverse), multiplied by the residual variance per
    degree of freedom s^2 (never less than 1: residuals at the noise level have s^2 = 1,
    a model that misses widens its uncertainties) and by the residuals' integrated
    autocorrelation time `tau` (n / tau independent residuals). With a Gaussian prior on
    some parameters, its precision (1 / sigma_prior^2 on the diagonal, 0 elsewhere) is
    added to the data's information J^T J / (s^2 tau) before inverting.

    Returns
    -------
    sigma : ndarray
        Per parameter, in the parameters' units (inf when J^T J cannot be inverted).
    s2 : float
        The residual variance per degree of freedom, dimensionless.
    """
    n, p = residuals.size, jacobian.shape[1]
    s2 = float(residuals @ residuals) / max(n - p, 1)
    try:
        info = jacobian.T @ jacobian / (max(s2, 1.0) * tau)
        if prior_precision is not None:
            info = info + prior_precision
        sigma = np.sqrt(np.clip(np.diag(np.linalg.pinv(info)), 0.0, None))
    except np.linalg.LinAlgError:
        sigma = np.full(p, np.inf)
    return sigma, s2


def fit_on_replay(
    models: Sequence[ReplayModel],
    make_cars: CarsFn,
    starts: Sequence[NDArray[np.float64]],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    steps: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    x_scale: NDArray[np.float64],
    progress: ProgressFn | None = None,
    label: str = "fit",
    max_nfev: int = MAX_NFEV,
    tol: float = 1e-4,
) -> FitOutcome:
    """Bounded least squares of the models' curves to the measured ones, jointly.

    Parameters
    ----------
    models : sequence of ReplayModel
        The measured wheels (recordings) and their replayed excitations; their
        residuals are concatenated.
    make_cars : callable
        Parameter vector -> one QuarterCar per model. A parameter that leaves a model's
        car unchanged costs that model no simulation (its curves are kept per car).
    starts : sequence of ndarray
        Start vectors; all are simulated in one parallel batch and the best one starts
        the fit.
    lower, upper : ndarray
        Bounds of the parameters.
    steps : callable
        Parameter vector -> finite-difference steps (positive), per parameter.
    x_scale : ndarray
        Characteristic scale of each parameter for the trust region.
    tol : float
        Relative tolerance on the parameters and on the cost (`xtol`, `ftol`).
    """
    x_starts = [np.clip(np.asarray(s, float), lower, upper) for s in starts]
    r_starts = evaluate_on_replay(models, make_cars, x_starts)
    x0 = x_starts[int(np.argmin([float(r @ r) for r in r_starts]))]
    iteration = [0]

    def fun(x: NDArray) -> NDArray:
        return evaluate_on_replay(models, make_cars, [np.asarray(x, float)])[0]

    def jac(x: NDArray) -> NDArray:
        x = np.asarray(x, float)
        J = forward_jacobian(models, make_cars, x, steps(x), upper)
        iteration[0] += 1
        if progress:
            r0 = fun(x)
            progress(f"{label}: iteration {iteration[0]}, cost {0.5 * float(r0 @ r0):.1f}")
        return J

    sol = least_squares(
        fun,
        x0,
        jac=jac,
        bounds=(lower, upper),
        method="trf",
        x_scale=x_scale,
        xtol=tol,
        ftol=tol,
        gtol=1e-8,
        max_nfev=max_nfev,
    )
    x = np.asarray(sol.x, float)
    return outcome_at(
        models, make_cars, x, jac(x), int(sol.nfev), bool(sol.status > 0), str(sol.message)
    )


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
    if contribution_deg < WARN_CONTRIBUTION_DEG and grade == measured:
        return None
    words = grade.replace("_", " ")
    still = "still " if grade == measured else ""
    return (
        f"Suspension friction (about {ats1_n:.0f} N) adds {contribution_deg:.0f} deg to the "
        f"phase angle: the shock absorber alone would {still}grade {words} "
        f"({damper_only_deg:.0f} deg)"
    )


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
        return FrictionResult(status="failed", message=f"friction fit failed: {exc}")


def _separate(
    prep: PreparedRecording,
    vehicle: VehicleModel,
    result: AnalysisResult,
    progress: ProgressFn | None,
) -> FrictionResult:
    model = ReplayModel(prep)
    if model.target.f_hz.size < 20:
        return FrictionResult(
            status="failed",
            message=f"only {model.target.f_hz.size} run-down cycles in "
            f"{FIT_BAND_HZ[0]:g}-{FIT_BAND_HZ[1]:g} Hz: too few to fit friction",
        )
    base = _base_car(prep, vehicle)

    def make_car(x: NDArray) -> QuarterCar:
        k2 = float(x[2]) if x.size > 2 else 1.0
        return base.with_(damper_scale=float(x[0]), ats1_n=float(x[1]), k2_scale=k2)

    s0 = _start_scale(vehicle, result)
    starts = [np.array([s0 * k, a]) for k in START_SCALE_FACTORS for a in START_ATS1_N]
    ident = result.model.parameters if result.model.identified else None
    if ident and "damper_scale" in ident and "ats1_n" in ident:
        # The identification fitted both already (with the rest of the model): start there.
        s0 = ident["damper_scale"]
        starts = [np.array([s0, ident["ats1_n"]])]
    lower = np.array([SCALE_BOUNDS[0], ATS1_BOUNDS_N[0]])
    upper = np.array([SCALE_BOUNDS[1], ATS1_BOUNDS_N[1]])

    def steps(x: NDArray) -> NDArray:
        h = [max(SCALE_REL_STEP * x[0], 1e-3), ATS1_STEP_N]
        return np.array(h + [K2_SCALE_STEP] * (x.size - 2))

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
    )
    notes = []
    if fit.residual_variance > POOR_FIT_VARIANCE and not result.model.identified:
        # The model misses the recording by more than the noise: most often the tyre
        # (inflation pressure) differs from the model's. Refit with its stiffness free.
        if progress:
            progress("friction fit: poor fit, refitting with the tyre stiffness free")
        starts3 = [np.r_[fit.x, 1.0]] + [np.r_[fit.x, k] for k in START_K2_SCALES]
        fit3 = fit_on_replay(
            [model],
            lambda x: [make_car(x)],
            starts3,
            np.r_[lower, K2_SCALE_BOUNDS[0]],
            np.r_[upper, K2_SCALE_BOUNDS[1]],
            steps,
            np.r_[x_scale, 0.05],
            progress,
            "friction fit with tyre stiffness",
        )
        if fit3.curves[0] is not None and fit3.cost < fit.cost:
            fit = fit3
        if fit.x.size > 2 and abs(fit.x[2] - 1.0) >= 0.03:
            notes.append(
                f"the tyre fitted {abs(fit.x[2] - 1) * 100:.0f} % "
                f"{'softer' if fit.x[2] < 1 else 'stiffer'} than the vehicle model's "
                "(check the inflation pressure)"
            )
    if fit.residual_variance > POOR_FIT_VARIANCE:
        notes.append(
            f"the vehicle model misses the measured curves by {np.sqrt(fit.residual_variance):.0f}"
            " times their scatter: treat the friction estimate with care"
        )
    if not fit.success:
        notes.append(f"fit stopped early: {fit.message}")
    fitted = fit.curves[0]
    if fitted is None:
        return FrictionResult(status="failed", message="the fitted model could not be simulated")
    scale, ats1 = float(fit.x[0]), float(fit.x[1])
    band = result.band_hz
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
            message="the fitted model has no phase minimum in the search band",
            estimate_n=ats1,
            damper_scale=scale,
        )
    uncertainty = float(fit.sigma[1])
    if result.model.identified and result.model.uncertainties:
        # On an identified model the friction is only as certain as the identification,
        # whose fit also left the masses, stiffnesses and damper exponents free.
        uncertainty = max(uncertainty, result.model.uncertainties.get("ats1_n", 0.0))
    contribution = m_fit.phi_min_deg - m_zero.phi_min_deg
    damper_only = result.phi_min_deg - contribution
    grade = grade_phi_min(damper_only)
    return FrictionResult(
        status="done",
        estimate_n=ats1,
        uncertainty_n=uncertainty,
        damper_scale=scale,
        phi_min_contribution_deg=contribution,
        damper_only_phi_min_deg=damper_only,
        damper_only_grade=grade,
        warning=warning_text(ats1, contribution, damper_only, grade, result.grade),
        message="; ".join(notes) or None,
    )
