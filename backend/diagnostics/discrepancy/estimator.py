"""One model structure fitted jointly to all recordings of a run (estimator shape).

Free parameters: one damper scale per recording (each recording may be another wheel or
another damper setting, and the damper's condition is what the stand tests, so it is
never assumed known or equal), and the added candidates' parameters shared by all
recordings (one car on one stand). Bounded least squares on the weighted normalised
feature residuals (replay_fit.fit_on_replay); each recording's Jacobian column of
another recording's damper scale costs no simulation.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import lsq_linear

from backend.diagnostics.curves import SweepCurves
from backend.diagnostics.discrepancy.candidates import Parameter, Structure
from backend.diagnostics.discrepancy.features import (
    FEATURES,
    FIT_BAND_HZ,
    FeatureTarget,
    measured_features,
)
from backend.diagnostics.discrepancy.sensors import (
    MAINS_PARAMETERS,
    SEARCH_STEP_HZ,
    SensedCar,
    SensedReplayModel,
)
from backend.diagnostics.prepared import PreparedRecording, ProgressFn
from backend.diagnostics.replay_fit import (
    SCALE_BOUNDS,
    SCALE_REL_STEP,
    FitOutcome,
    evaluate_on_replay,
    fit_on_replay,
    forward_jacobian,
    outcome_at,
    simulate_models,
)
from models.quarter_car import QuarterCar

# Damper scales tried for each recording's first fit (all recordings in one batch).
START_SCALES = (0.04, 0.07, 0.12, 0.2, 0.33, 0.55, 0.9, 1.5)
MAX_NFEV = 12
TOLERANCE = 1e-3
# Largest screening step: a factor on each damper scale, a share of a parameter's range.
SCREEN_SCALE_FACTOR = 3.0
SCREEN_WEAKER_DAMPER = 0.6
SCREEN_STEP = 0.5


def bic(chi2: float, n_params: int, n_residuals: float, tau: float) -> float:
    """Bayesian information criterion of a fit of normalised residuals, lower is better.

    BIC = chi^2 / tau + k ln(n / tau): chi^2 the (weighted) sum of squared normalised
    residuals, k = `n_params` free parameters, n = `n_residuals` their (weighted)
    number, tau their integrated autocorrelation time (n / tau independent residuals).
    All dimensionless.
    """
    return chi2 / tau + n_params * math.log(n_residuals / tau)


@dataclass
class RunData:
    """The recordings of a run, prepared once: replayed excitations and measured features."""

    preps: list[PreparedRecording]
    models: list[SensedReplayModel]
    targets: list[FeatureTarget]

    @classmethod
    def from_prepared(cls, preps: Sequence[PreparedRecording]) -> RunData:
        """Targets and replay models of prepared recordings (their cars may carry sensor
        faults: sensors.py)."""
        targets = [measured_features(p) for p in preps]
        models = [SensedReplayModel(p, FIT_BAND_HZ, t) for p, t in zip(preps, targets, strict=True)]
        return cls(list(preps), models, targets)

    @property
    def plate_masses_kg(self) -> list[float]:
        """The plate mass each recording's stand corrects with, kg."""
        return [m.plate_mass_kg for m in self.models]

    @property
    def n_evaluations(self) -> int:
        """Simulations run so far for this run."""
        return sum(m.n_evaluations for m in self.models)


class JointFit:
    """A model structure with its parameters fitted to a run's recordings.

    Fitted attributes (after `fit`): `damper_scales_`, `damper_scale_sigma_`, `params_`
    and `uncertainty_` (by parameter name, 1 sigma), `chi2_` (weighted sum of squared
    normalised residuals), `block_chi2_`, `expected_chi2_` and `counts_` (per feature, over
    all recordings), `tau_` (integrated autocorrelation time of the residuals),
    `residuals_` (per recording), `outcome_`. `predict` gives the fitted curves.
    """

    def __init__(self, structure: Structure, max_nfev: int = MAX_NFEV, tol: float = TOLERANCE):
        self.structure = structure
        self.max_nfev = max_nfev
        self.tol = tol

    def _parameters(self, data: RunData) -> list[Parameter]:
        # Parametric bounds follow the first recording's believed plate mass.
        return self.structure.parameters(data.plate_masses_kg[0])

    def cars(self, data: RunData, x: NDArray[np.float64]) -> list[QuarterCar | SensedCar]:
        """One car per recording for the parameter vector (damper scales, then parameters)."""
        n = len(data.models)
        values = {p.name: float(v) for p, v in zip(self._parameters(data), x[n:], strict=True)}
        return [
            self.structure.car(float(x[i]), values, m3) for i, m3 in enumerate(data.plate_masses_kg)
        ]

    def _bounds(
        self, data: RunData, scales: NDArray[np.float64]
    ) -> tuple[NDArray, NDArray, Callable[[NDArray], NDArray], NDArray]:
        """Lower and upper bounds, finite-difference steps and trust-region scales."""
        params = self._parameters(data)
        n = len(data.models)
        lower = np.r_[np.full(n, SCALE_BOUNDS[0]), [p.lower for p in params]]
        upper = np.r_[np.full(n, SCALE_BOUNDS[1]), [p.upper for p in params]]
        steps_p = np.array([p.step for p in params])

        def steps(x: NDArray) -> NDArray:
            return np.r_[np.maximum(SCALE_REL_STEP * x[:n], 1e-3), steps_p]

        x_scale = np.r_[np.maximum(0.1 * scales, 0.01), [p.scale for p in params]]
        return lower, upper, steps, x_scale

    def _starts(
        self, data: RunData, scales: NDArray[np.float64], values: dict[str, float]
    ) -> list[NDArray[np.float64]]:
        """Start vectors: the given values, each new parameter at each of its starts."""
        grids = [
            (values[p.name],) if p.name in values else p.starts for p in self._parameters(data)
        ]
        width = max((len(g) for g in grids), default=1)
        return [np.r_[scales, [g[min(k, len(g) - 1)] for g in grids]] for k in range(width)]

    def fit(
        self,
        data: RunData,
        damper_scales: Sequence[float] | None = None,
        values: dict[str, float] | None = None,
        progress: ProgressFn | None = None,
        label: str = "fit",
    ) -> JointFit:
        """Fit from the given damper scales and parameter values (or from start grids).

        Without `damper_scales`, each recording's scale starts at the best of
        `START_SCALES`; a parameter without a value starts at each of its own starts.
        """
        if damper_scales is None:
            damper_scales = self._start_scales(data)
        s0 = np.array(damper_scales, float)
        lower, upper, steps, x_scale = self._bounds(data, s0)
        out = fit_on_replay(
            data.models,
            partial(self.cars, data),
            self._starts(data, s0, values or {}),
            lower,
            upper,
            steps,
            x_scale,
            progress,
            label,
            self.max_nfev,
            self.tol,
        )
        self._store(data, out)
        self.screened_ = False
        return self

    def screen(self, data: RunData, current: JointFit) -> JointFit:
        """One Gauss-Newton step from the current model's solution (a cheap first look).

        The candidate's own Jacobian columns of the damper scales (one simulation per
        recording) and of its new parameter are simulated; the current model's columns
        stand in for the parameters both share. The damper scales step in log (a new
        effect or parameter often needs a damper some times weaker or stronger), by at
        most a factor `SCREEN_SCALE_FACTOR`, a new parameter by at most `SCREEN_STEP` of
        its range; when the step does not lower the cost, half of it is tried.
        Uncertainties are not computed (nan); `fit` from the screened values gives them.
        """
        n = len(data.models)
        x_cur = current.outcome_.x
        s0 = x_cur[:n]
        lower, upper, steps, _ = self._bounds(data, s0)
        make = partial(self.cars, data)
        starts = self._starts(data, s0, dict(current.params_))
        if self.structure.effects != current.structure.effects:
            # A switched-on effect usually takes over dissipation the current model gave
            # its damper (friction, lift-off): also start from a weaker damper.
            starts += [np.r_[SCREEN_WEAKER_DAMPER * s0, x[n:]] for x in starts]
        r_starts = evaluate_on_replay(data.models, make, starts)
        k = int(np.argmin([float(r @ r) for r in r_starts]))
        x0, r0 = starts[k], r_starts[k]
        if x0.size == x_cur.size and np.allclose(r0, np.concatenate(current.residuals_)):
            # The switch changes nothing here (no lift-off, a spring linear where it
            # works): the current fit is the candidate's.
            self._store(data, replace(current.outcome_, sigma=np.full(x0.size, np.nan)))
            self.screened_ = True
            return self
        own = [*range(n), *range(x_cur.size, x0.size)]
        J = np.empty((r0.size, x0.size))
        J[:, : x_cur.size] = current.outcome_.jacobian
        J[:, own] = forward_jacobian(data.models, make, x0, steps(x0), upper, own)
        # Log coordinates for the damper scales: d(scale) = scale d(ln scale).
        Ju = J.copy()
        Ju[:, :n] *= x0[:n]
        reach = np.r_[np.full(n, math.log(SCREEN_SCALE_FACTOR)), SCREEN_STEP * (upper - lower)[n:]]
        u_lo = np.r_[np.log(lower[:n]), lower[n:]]
        u_hi = np.r_[np.log(upper[:n]), upper[n:]]

        def point(v: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.clip(np.r_[np.exp(v[:n]), v[n:]], lower, upper)

        u = np.r_[np.log(x0[:n]), x0[n:]]
        lo = np.maximum(u_lo - u, -reach)
        hi = np.maximum(np.minimum(u_hi - u, reach), lo + 1e-12)
        du = lsq_linear(Ju, -r0, bounds=(lo, hi)).x
        x, cost, nfev = x0, float(r0 @ r0), len(starts) + 1
        for t in (1.0, 0.5):
            (r,) = evaluate_on_replay(data.models, make, [point(u + t * du)])
            nfev += 1
            if float(r @ r) < cost:
                x, cost = point(u + t * du), float(r @ r)
                break
        out = outcome_at(data.models, make, x, J, nfev, True, "screened: one step")
        self._store(data, replace(out, sigma=np.full(x.size, np.nan)))
        self.screened_ = True
        return self

    def _start_scales(self, data: RunData) -> list[float]:
        """Each recording's best damper scale of `START_SCALES` (all simulated at once)."""
        cars = [
            [self.structure.car(s, {}, m3) for s in START_SCALES] for m3 in data.plate_masses_kg
        ]
        simulate_models(data.models, cars)
        out = []
        for model, c in zip(data.models, cars, strict=True):
            costs = [float(r @ r) for r in model.residuals(c)]
            out.append(START_SCALES[int(np.argmin(costs))])
        return out

    def _store(self, data: RunData, out: FitOutcome) -> None:
        params = self._parameters(data)
        n = len(data.models)
        self.outcome_ = out
        self.damper_scales_ = [float(v) for v in out.x[:n]]
        self.damper_scale_sigma_ = [float(v) for v in out.sigma[:n]]
        self.params_ = {p.name: float(v) for p, v in zip(params, out.x[n:], strict=True)}
        self.uncertainty_ = {p.name: float(v) for p, v in zip(params, out.sigma[n:], strict=True)}
        self.residuals_ = list(out.residuals)
        self.tau_ = out.autocorrelation_time
        self.n_params_ = int(out.x.size)
        if any(c.name == "mains_interference" for c in self.structure.added):
            # The mains lines, solved in closed form per recording, count as parameters.
            self.n_params_ += MAINS_PARAMETERS * n
            self._store_mains(data, out.x)
        self.block_chi2_ = {f.name: 0.0 for f in FEATURES}
        self.expected_chi2_ = {f.name: 0.0 for f in FEATURES}
        self.counts_ = {f.name: 0.0 for f in FEATURES}
        for t, r in zip(data.targets, self.residuals_, strict=True):
            for name, v in t.block_chi2(r).items():
                self.block_chi2_[name] += v
            for name, v in t.expected_chi2().items():
                self.expected_chi2_[name] += v
            for name, v in t.residual_counts().items():
                self.counts_[name] += v
        self.chi2_ = float(sum(self.block_chi2_.values()))

    def _store_mains(self, data: RunData, x: NDArray[np.float64]) -> None:
        """The strongest recording's mains line as the fit's `mains_hz`, `mains_amplitude_n`."""
        fits = [
            m.mains_fits.get(c)
            for m, c in zip(data.models, self.cars(data, x), strict=True)
            if isinstance(c, SensedCar)
        ]
        known = [f for f in fits if f is not None]
        if not known:
            return
        top = max(known, key=lambda f: f.amplitude_n)
        self.params_.update(mains_hz=top.f_hz, mains_amplitude_n=top.amplitude_n)
        self.uncertainty_.update(mains_hz=SEARCH_STEP_HZ, mains_amplitude_n=top.sigma_n)

    def predict(self, data: RunData) -> list[SweepCurves | None]:
        """The fitted model's curves of each recording (kept from the fit, else simulated)."""
        cars = self.cars(data, self.outcome_.x)
        return [m.curves([qc])[0] for m, qc in zip(data.models, cars, strict=True)]

    @property
    def n_residuals_(self) -> float:
        """Weighted number of residuals over all features and recordings."""
        return float(sum(self.counts_.values()))

    @property
    def variance_(self) -> float:
        """Normalised residual variance: chi^2 over its value at the noise level (1 = noise)."""
        return self.chi2_ / max(sum(self.expected_chi2_.values()), 1.0)

    def score(self, tau: float | None = None) -> float:
        """Bayesian information criterion of the fit, lower is better.

        BIC = chi^2 / tau + k ln(n / tau): chi^2 the weighted sum of squared normalised
        residuals, n their weighted number, k the free parameters, tau the residuals'
        integrated autocorrelation time (n / tau independent residuals). Compare two fits
        with the same `tau` (the smaller model's).
        """
        return bic(self.chi2_, self.n_params_, self.n_residuals_, self.tau_ if tau is None else tau)

    def feature_gap(self) -> dict[str, float]:
        """Per feature: the RMS normalised residual beyond the noise (0 at the noise level)."""
        return {
            name: math.sqrt(max(self.block_chi2_[name] - self.expected_chi2_[name], 0.0) / c)
            if c > 0
            else 0.0
            for name, c in self.counts_.items()
        }

    def gap(self) -> float:
        """The gap: sqrt(max(sum chi^2 - sum chi^2 at noise, 0) / n), weighted, all features."""
        excess = self.chi2_ - sum(self.expected_chi2_.values())
        return math.sqrt(max(excess, 0.0) / self.n_residuals_)
