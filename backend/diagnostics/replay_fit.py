"""The replay fit: a model of the measured wheel on the recording's own plate motion.

The generic engine behind the friction separation, the model identification and the
discrepancy workflow: the model is driven by the recording's plate displacement, its
simulated stand recording goes through the same extraction as the measurement, and
bounded least squares fits its parameters to the measured per-cycle curves.
"""

from __future__ import annotations

import os
import threading
import weakref
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from backend.diagnostics.curves import PhaseCurves, RundownProjector, SweepCurves, sweep_curves
from backend.diagnostics.prepared import PreparedRecording, ProgressFn
from backend.diagnostics.signals import AnalysisError, derived_acceleration_m_s2, stand_signals
from backend.diagnostics.stats import (
    inflated_sigma,
    integrated_autocorrelation,
    pooled_autocorrelation,
    robust_scatter,
)
from models.quarter_car import QuarterCar
from models.simulate import (
    Excitation,
    SensorOptions,
    Truth,
    contact_forces_n,
    replay_excitation,
    run,
    run_many,
    to_recording,
)
from models.vehicle import G

FIT_BAND_HZ = (3.0, 20.0)
# Bounds of the parameters every quarter-car replay fit frees: damper scale and friction.
SCALE_BOUNDS = (0.02, 3.0)
ATS1_BOUNDS_N = (0.0, 300.0)
# Finite-difference steps of the Jacobian: relative for the scale, absolute for Ats1.
SCALE_REL_STEP = 0.02
ATS1_STEP_N = 3.0
MAX_NFEV = 30
MIN_SIGMA_PHI_DEG = 0.02
MIN_SIGMA_LOG_MAG = 2e-4
# Fits that ask for it search on the model at twice the integration step (1 ms at 1 kHz),
# at half the cost a run, then take one Gauss-Newton step on the model at the full step
# from there. Against a 0.125 ms reference on the Astra Van's replay, Phi per cycle at
# 1 ms is off by at most 0.03-0.05 deg with 40 N friction and 0.2-0.4 deg with 300 N
# (0.01-0.08 deg at 0.5 ms): a smooth bias that moves the fitted parameters slightly,
# and which the step on the full-step model removes.
# A model fitted to the measured phase curves integrates, at either step, only the
# run-down cycles of its span (the fit band, and what else its caller reads of the
# curves): from `WINDOW_WARMUP_S` (models.simulate) before the first of them (the hold at
# the top and the run-down above the span are of no interest to it) to the end of the last.

# The coarse search's tolerance (xtol, ftol): 1e-3 instead of 1e-4 saved one evaluation
# of 4-10 and moved no friction estimate by 0.01 N (Astra Van, Agila, 20-120 N).
COARSE_SEARCH_TOL = 1e-3

K = TypeVar("K")
V = TypeVar("V")

# Simulated curves: the full extraction's, or the phase curves alone (measured targets).
Curves = SweepCurves | PhaseCurves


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

    def on_target(self, c: Curves) -> tuple[NDArray, NDArray]:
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

    def residuals(self, c: Curves | None) -> NDArray[np.float64]:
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


class _SimulatedStand:
    """The phase curves of model runs on one replayed excitation, as the stand reports them.

    What `to_recording` and `stand_signals` do to a simulated run (the plate-inertia
    correction with the recording's plate mass and acceleration channel, or the derived
    acceleration) done on its contact force, then `RundownProjector`: the same curves as
    the full extraction, at a fraction of its cost. `projector` is None when the plate
    motion has no run-down or hold (the full extraction would fail for every car).
    """

    def __init__(self, exc: Excitation, sensors: SensorOptions):
        m = exc.motion
        sl = slice(None, None, 2 * exc.every)
        t = m.t_s[sl] - m.t_s[0]
        self.zeta_ddot_m_s2 = m.zeta_ddot_m_s2[sl]
        # The acceleration the simulated stand's signals are corrected with.
        self.acc_m_s2 = (
            self.zeta_ddot_m_s2
            if sensors.accelerometer
            else derived_acceleration_m_s2(t, m.zeta_m[sl])
        )
        self.meta_plate_mass_kg = sensors.plate_mass_meta_kg
        try:
            self.projector: RundownProjector | None = RundownProjector(t, m.zeta_m[sl])
        except AnalysisError:
            self.projector = None

    def curves(
        self, qc: QuarterCar, contact_n: NDArray[np.float64], from_sample: int = 0
    ) -> PhaseCurves | None:
        """The phase curves of a run whose contact force `contact_n` (N) starts at output
        sample `from_sample`, None where the full extraction finds none.

        F_dz as the simulated stand reports it, up to a constant (the static force's
        rounding in the metadata), which the per-cycle fit's constant term absorbs.
        """
        m3 = qc.measured_plate_mass_kg
        m3_meta = m3 if self.meta_plate_mass_kg is None else self.meta_plate_mass_kg
        if self.projector is None or qc.static_load_n + (m3 - m3_meta) * G <= 0:
            return None
        to_sample = from_sample + contact_n.size
        sl = slice(from_sample, to_sample)
        f_opm = contact_n + m3 * (self.zeta_ddot_m_s2[sl] + G)
        f_dz_n = np.zeros(self.acc_m_s2.size)
        f_dz_n[sl] = f_opm - (qc.static_load_n + m3 * G) - m3_meta * self.acc_m_s2[sl]
        return self.projector.curves(f_dz_n, from_sample, to_sample)


@dataclass(frozen=True)
class _Replay:
    """What every replay fit of one prepared recording over one span and at one step
    shares: its replayed excitation and the simulated curves per car (they do not depend
    on the fit's target): the full extraction's, and the phase curves of the fast one.
    """

    exc: Excitation
    curves: dict[QuarterCar, SweepCurves | None]
    phase: dict[QuarterCar, PhaseCurves | None]


# Key of a replay: id of the PreparedRecording, the span of run-down cycles it integrates
# (None: the whole run) and whether it steps twice as far; dropped with the recording.
_Key = tuple[int, tuple[float, float] | None, bool]
_REPLAYS: dict[_Key, _Replay] = {}
# The fast extraction of each recording's runs, per sensor set (by id of the recording).
_STANDS: dict[tuple[int, SensorOptions], _SimulatedStand] = {}
_REPLAYS_LOCK = threading.Lock()


def _replay_of(prep: PreparedRecording) -> _Replay:
    """The recording's whole replay at the full step."""
    return _kept(
        prep,
        _REPLAYS,
        (id(prep), None, False),
        lambda: _Replay(replay_excitation(prep.recording), {}, {}),
    )


def _stand_of(prep: PreparedRecording, sensors: SensorOptions) -> _SimulatedStand:
    """The fast extraction of runs on `prep`'s replays as `sensors` report them: on the
    whole run's output samples, which every replay of `prep` reports."""
    whole = _replay_of(prep)
    return _kept(prep, _STANDS, (id(prep), sensors), lambda: _SimulatedStand(whole.exc, sensors))


def _windowed_replay_of(
    prep: PreparedRecording,
    exc: Excitation,
    coarse: bool,
    span_hz: tuple[float, float],
    cycles: RundownProjector | None,
) -> _Replay:
    """`prep`'s replay `exc` (the whole one, or it at twice the step: `coarse`) over the
    run-down `cycles` in `span_hz` (the whole run when `cycles` is None)."""
    key = (id(prep), None if cycles is None else span_hz, coarse)
    return _kept(
        prep,
        _REPLAYS,
        key,
        lambda: _Replay(exc if cycles is None else _window(exc, cycles, span_hz), {}, {}),
    )


def _kept(prep: PreparedRecording, cache: dict[K, V], key: K, build: Callable[[], V]) -> V:
    """`cache[key]`, built on first use and kept until `prep` is dropped."""
    with _REPLAYS_LOCK:
        value = cache.get(key)
        if value is None:
            value = build()
            cache[key] = value
            weakref.finalize(prep, cache.pop, key, None)
        return value


def _window(exc: Excitation, cycles: RundownProjector, span_hz: tuple[float, float]) -> Excitation:
    """`exc` integrated over the run-down `cycles` in `span_hz` only."""
    first, end = cycles.projector.cycle_samples
    f = cycles.f_hz
    inside = np.nonzero((f >= span_hz[0]) & (f <= span_hz[1]))[0]
    if inside.size == 0:
        return exc
    return exc.windowed(int(first[inside[0]]), int(end[inside[-1]]))


class ReplayModel:
    """A model of the measured wheel on the recording's own plate motion.

    The replayed excitation and the simulated curves per car are shared by every
    replay model of one prepared recording over the same span, so a car met again (a
    start point, a Jacobian column) is not simulated twice; each model keeps its own
    target's residuals.

    A model fitted to the measured phase curves (the default target) compares them
    with the fast extraction of the simulated phase curves (`_SimulatedStand`) and
    integrates only the run-down cycles in `span_hz` (the fit band unless the caller
    reads more of the curves; `Excitation.windowed`); a model with another target gets
    the full extraction (`sweep_curves`) of each whole run.

    The cars' `plate_mass_kg` is the plate's true moving mass; the simulated stand
    corrects its force with the recording's plate mass, as the measuring stand did.
    """

    def __init__(
        self,
        prep: PreparedRecording,
        band_hz: tuple[float, float] = FIT_BAND_HZ,
        target: Target | None = None,
        span_hz: tuple[float, float] | None = None,
        replay: _Replay | None = None,
    ):
        self.prep = prep
        self.band_hz = band_hz
        self.span_hz = band_hz if span_hz is None else span_hz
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
        self.phase_only = isinstance(self.target, MeasuredCurves)
        self._stand = _stand_of(prep, self.sensors) if self.phase_only else None
        if replay is None:
            whole = _replay_of(prep).exc
            replay = _windowed_replay_of(prep, whole, False, self.span_hz, self._cycles)
        self.exc = replay.exc
        self._simulated: dict[QuarterCar, Curves | None] = (
            replay.phase if self.phase_only else replay.curves  # type: ignore[assignment]
        )
        self.n_evaluations = 0
        self._seen: dict[QuarterCar, tuple[Curves | None, NDArray[np.float64]]] = {}
        self._count_lock = threading.Lock()  # threads may simulate cars of one model
        self._coarse: ReplayModel | None = None

    @property
    def _cycles(self) -> RundownProjector | None:
        """The run-down cycles the model's runs are windowed on (None: whole runs)."""
        return None if self._stand is None else self._stand.projector

    def coarse(self) -> ReplayModel:
        """This model at twice the integration step (same target and span): itself where
        the recording has one step a sample already."""
        if self._coarse is None:
            twice = _replay_of(self.prep).exc.coarsened()
            self._coarse = (
                self
                if twice is None
                else ReplayModel(
                    self.prep,
                    self.band_hz,
                    self.target,
                    self.span_hz,
                    _windowed_replay_of(self.prep, twice, True, self.span_hz, self._cycles),
                )
            )
        return self._coarse

    def pending(self, cars: Sequence[QuarterCar]) -> list[QuarterCar]:
        """The cars (once each) whose curves are not known yet."""
        return list(dict.fromkeys(qc for qc in cars if qc not in self._seen))

    def simulate(self, cars: Sequence[QuarterCar], parallel: bool = True) -> None:
        """Simulate the cars not seen yet, in parallel unless the caller runs several models.

        With `parallel` False each car runs on the calling thread (the caller spreads
        several models over threads instead).
        """
        for qc in self.pending(cars):
            if qc in self._simulated:  # simulated for another fit of this recording
                self._seen[qc] = (self._simulated[qc], self.target.residuals(self._simulated[qc]))
        todo = self.pending(cars)
        if not todo:
            return
        curves = self._run(todo, parallel)
        with self._count_lock:
            self.n_evaluations += len(todo)
        for qc, c in zip(todo, curves, strict=True):
            self._simulated[qc] = c
            self._seen[qc] = (c, self.target.residuals(c))

    def _run(self, cars: list[QuarterCar], parallel: bool) -> list[Curves | None]:
        """The cars' runs through the measurement's extraction (None: a run diverged, or
        the extraction finds no curves in it); several in parallel if `parallel`."""
        if self._stand is not None:
            stand, first = self._stand, self.exc.still_steps // self.exc.every
            forces = (
                contact_forces_n(cars, self.exc)
                if parallel
                else [contact_forces_n([qc], self.exc)[0] for qc in cars]
            )
            return [
                stand.curves(qc, f, first) if np.all(np.isfinite(f)) else None
                for qc, f in zip(cars, forces, strict=True)
            ]
        truths = (
            run_many(cars, self.exc)
            if parallel and len(cars) > 1
            else [run(qc, self.exc) for qc in cars]
        )
        return [_full_extraction(qc, tr, self.sensors) for qc, tr in zip(cars, truths, strict=True)]

    def curves(self, cars: Sequence[QuarterCar]) -> list[Curves | None]:
        """Simulated per-cycle curves of each car through the measurement's extraction:
        the phase curves for a model fitted to them, else the full `SweepCurves`."""
        self.simulate(cars)
        return [self._seen[qc][0] for qc in cars]

    def residuals(self, cars: Sequence[QuarterCar]) -> list[NDArray[np.float64]]:
        """The target's normalised residuals of each car's simulated curves."""
        self.simulate(cars)
        return [self._seen[qc][1] for qc in cars]


def _full_extraction(qc: QuarterCar, tr: Truth, sensors: SensorOptions) -> SweepCurves | None:
    """A run's curves through the measurement's full extraction (None: a diverged run, or
    no curves)."""
    if not np.all(np.isfinite(tr.contact_force_n)):
        return None
    try:
        # A simulated stand has no sensor faults: the curves without the checks.
        return sweep_curves(stand_signals(to_recording(qc, tr, sensors)))
    except AnalysisError:
        return None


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
class Prior:
    """Independent Gaussian priors on some parameters: mean and 1 sigma (inf: no prior).

    A prior adds (x - mean) / sigma to the least-squares residuals and its precision to
    the information the uncertainties come from; the fit's cost and residual variance
    stay those of the data.
    """

    mean: NDArray[np.float64]
    sigma: NDArray[np.float64]

    def residuals(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """(x - mean) / sigma, 0 where there is no prior."""
        return (x - self.mean) / self.sigma

    @property
    def precision(self) -> NDArray[np.float64]:
        """The diagonal precision matrix 1 / sigma^2."""
        return np.diag(1.0 / self.sigma**2)


def _with_prior(
    r: NDArray[np.float64], x: NDArray[np.float64], prior: Prior | None
) -> NDArray[np.float64]:
    """The data's residuals at `x` with the prior's appended (the least-squares vector)."""
    return r if prior is None else np.r_[r, prior.residuals(x)]


def _jacobian_with_prior(J: NDArray[np.float64], prior: Prior | None) -> NDArray[np.float64]:
    """The data's Jacobian with the prior's rows appended."""
    return J if prior is None else np.vstack([J, np.diag(1.0 / prior.sigma)])


@dataclass(frozen=True)
class FitOutcome:
    """A bounded least-squares fit on the replayed excitation of one or more recordings."""

    x: NDArray[np.float64]
    sigma: NDArray[np.float64]
    cost: float
    residual_variance: float  # per degree of freedom
    autocorrelation_time: float
    curves: tuple[Curves | None, ...]  # per model, at the solution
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
    prior: Prior | None = None,
) -> FitOutcome:
    """The fit's outcome at `x`: residuals, curves, autocorrelation and 1-sigma uncertainty.

    Uncertainty: covariance (J^T J)^-1 of the normalised residuals, multiplied by the
    residual variance per degree of freedom (never less than 1) and by the residuals'
    integrated autocorrelation time (each model's, weighted by its share of the cost);
    a `prior`'s precision is added to that information. `jacobian` is the data's.
    """
    cars = make_cars(x)
    per_model = [m.residuals([qc])[0] for m, qc in zip(models, cars, strict=True)]
    r = np.concatenate(per_model)
    taus = [m.target.autocorrelation_time(rm) for m, rm in zip(models, per_model, strict=True)]
    tau = pooled_autocorrelation(per_model, taus)
    sigma, s2 = inflated_sigma(jacobian, r, tau, None if prior is None else prior.precision)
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


class _SecantJacobian:
    """Broyden rank-one updates of a finite-difference Jacobian between accepted steps.

    Each finite-difference Jacobian costs one simulation per parameter; along the
    trust-region path the secant update (scaled by `x_scale`) follows the change of the
    residuals at no simulation. A step that needed more than one trial (the model was
    poorly predicted) gets a fresh finite-difference Jacobian instead, and the
    uncertainty at the solution always comes from a finite-difference one.
    """

    def __init__(self, x_scale: NDArray[np.float64]):
        self.w = 1.0 / np.asarray(x_scale, float) ** 2
        self.x: NDArray[np.float64] | None = None
        self.r = np.empty(0)
        self.J = np.empty((0, 0))
        self.trials = 0  # residual evaluations since the last Jacobian

    def reset(self, x: NDArray, r: NDArray, J: NDArray) -> None:
        """Restart from a finite-difference Jacobian `J` at `x` (residuals `r`)."""
        self.x, self.r, self.J, self.trials = x.copy(), r, J, 0

    def update(self, x: NDArray, r: NDArray) -> NDArray[np.float64] | None:
        """The secant-updated Jacobian at `x`, or None when a fresh one is needed."""
        if self.x is None or self.trials > 1:
            return None
        dx = x - self.x
        denom = float(dx @ (self.w * dx))
        if denom == 0.0:
            return self.J
        J = self.J + np.outer(r - self.r - self.J @ dx, self.w * dx) / denom
        self.x, self.r, self.J, self.trials = x.copy(), r, J, 0
        return J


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
    prior: Prior | None = None,
    coarse: bool = False,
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
    prior : Prior, optional
        Gaussian priors on parameters (what a vehicle model says of them).
    coarse : bool
        Search on the models at twice the integration step, then take one Gauss-Newton
        step on the full-step models (the note at the constants); the uncertainty comes
        from the coarse models' finite-difference Jacobian at the search's end.
    """
    full = list(models)
    if coarse:
        models = [m.coarse() for m in full]
        # The full step finishes the search: it need not settle as finely.
        tol = max(tol, COARSE_SEARCH_TOL)
    x_starts = [np.clip(np.asarray(s, float), lower, upper) for s in starts]
    r_starts = evaluate_on_replay(models, make_cars, x_starts)
    with_prior = [_with_prior(r, x, prior) for r, x in zip(r_starts, x_starts, strict=True)]
    x0 = x_starts[int(np.argmin([float(r @ r) for r in with_prior]))]
    iteration = [0]
    secant = _SecantJacobian(x_scale)

    def data(x: NDArray) -> NDArray:
        return evaluate_on_replay(models, make_cars, [np.asarray(x, float)])[0]

    def fun(x: NDArray) -> NDArray:
        secant.trials += 1
        r = data(x)
        return _with_prior(r, np.asarray(x, float), prior)

    def data_jac(x: NDArray) -> NDArray:
        x = np.asarray(x, float)
        J = forward_jacobian(models, make_cars, x, steps(x), upper)
        secant.reset(x, data(x), J)
        return J

    def jac(x: NDArray) -> NDArray:
        x = np.asarray(x, float)
        r0 = data(x)
        J = secant.update(x, r0)
        if J is None:
            J = data_jac(x)
        iteration[0] += 1
        if progress:
            progress(f"{label}: iteration {iteration[0]}, cost {0.5 * float(r0 @ r0):.1f}")
        return _jacobian_with_prior(J, prior)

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
    J = data_jac(x)
    if coarse:
        x = _full_step(full, make_cars, x, J, lower, upper, prior)
    return outcome_at(
        full, make_cars, x, J, int(sol.nfev), bool(sol.status > 0), str(sol.message), prior
    )


def _full_step(
    models: Sequence[ReplayModel],
    make_cars: CarsFn,
    x: NDArray[np.float64],
    jacobian: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    prior: Prior | None,
) -> NDArray[np.float64]:
    """One Gauss-Newton step on the full-step models from the coarse search's solution.

    The coarse model's bias is small and smooth in the parameters, so its Jacobian
    serves; the step is kept only where it lowers the full-step cost.
    """
    (r,) = evaluate_on_replay(models, make_cars, [x])
    r = _with_prior(r, x, prior)
    step = np.linalg.lstsq(_jacobian_with_prior(jacobian, prior), -r, rcond=None)[0]
    x_new = np.clip(x + step, lower, upper)
    (r_new,) = evaluate_on_replay(models, make_cars, [x_new])
    r_new = _with_prior(r_new, x_new, prior)
    return x_new if float(r_new @ r_new) < float(r @ r) else x
