"""The MacPherson corner fitted to W_y recordings: the lateral plug-in's estimator.

Each recording's measured W_y in the band with its per-cycle scatter and its own
platform test (`Target`); the corners of a run simulated on them, each once
(`Simulator`); the base condition with play at some joints fitted to all recordings
jointly (`LateralFit`): a strut damper multiplier per recording, the nuisance
multipliers (tyre radial and lateral stiffness, unsprung mass) shared by the car, and
gap and restitution per joint with play (lateral.py says how they are selected).

Bounds: gap 0-4 mm (the vehicle schema allows < 10 mm; the study's play is 1 mm),
restitution from models.vehicle.RESTITUTION_MIN (0.14: the contact law cannot rebound
slower than its critically damped limit) to 1. The integration step of a trial is fixed
at what its whole parameter box needs (a low restitution stiffens the joint's damping),
so the step does not change between the evaluations of one fit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from backend.diagnostics.discrepancy.estimator import bic
from backend.diagnostics.discrepancy.where import Region, curve_regions, pooled
from backend.diagnostics.lateral import (
    WyCurve,
    band_cycles,
    measured_sigma,
    on_measured,
    platform_test_of,
    simulated_curves,
    w_y_curve,
)
from backend.diagnostics.lateral_references import varied_corner
from backend.diagnostics.signals import AnalysisError, stand_signals
from backend.diagnostics.stats import (
    inflated_sigma,
    integrated_autocorrelation,
    pooled_autocorrelation,
)
from backend.i18n import Msg
from models.excitation import StandardTest
from models.macpherson import MacPhersonCorner
from models.platform import MAX_STEP_S, PlatformTest
from models.recording import Recording
from models.vehicle import RESTITUTION_MIN, MacPhersonVehicle

BASE_CONDITION = "good"
NO_LATERAL_CHANNEL = "no_lateral_channel"
DAMPER_BOUNDS = (0.2, 3.0)  # strut damper multiplier
# What a real car varies in besides the damper, fitted as multipliers of the vehicle
# file's values (one car: shared by its recordings) within the classification's range
# (lateral_references.HALF_RANGE); the static load is each recording's measured one.
NUISANCE_PARAMETERS = ("tyre_radial_scale", "tyre_lateral_scale", "unsprung_scale")
NUISANCE_BOUNDS = (0.85, 1.15)
NUISANCE_STEP = 0.01
GAP_BOUNDS_MM = (0.0, 4.0)
RESTITUTION_BOUNDS = (RESTITUTION_MIN, 1.0)
# A new joint starts from each gap (all simulated in one batch; the best starts the fit),
# its restitution from its prior: W_y is not monotonic in the gap, so one start can end
# in a side minimum.
GAP_STARTS_MM = (0.5, 1.5)
# Restitution prior: the joint's material pair (vehicle file), sigma RESTITUTION_PRIOR_SD.
# The W_y curves barely depend on it (noise-free chi^2 changes of 0-10 from e = 0.14 to
# 1 at 1 mm play, against 100-2500 for the play itself): unconstrained, the fit would
# wander to a bound. The handbooks' 0.3-0.8 for these low-speed impacts is about +/-0.25.
RESTITUTION_PRIOR_SD = 0.2
# A parameter whose posterior sigma is at least this share of its prior's is reported as
# not determined by the recordings.
UNDETERMINED_SHARE = 0.7
# Finite-difference steps: relative for the damper, absolute for gap (mm), restitution.
DAMPER_REL_STEP = 0.02
GAP_STEP_MM = 0.02
RESTITUTION_STEP = 0.02
MAX_NFEV = 30
TOLERANCE = 1e-3


def params_of(joint: str) -> tuple[str, str]:
    """The names of a joint's fitted gap (mm) and restitution."""
    return f"{joint}_gap_mm", f"{joint}_restitution"


@dataclass(frozen=True)
class LateralInput:
    """One recording for the lateral workflow: what the W_y extraction needs of it."""

    recording: Recording
    static_load_n: float  # F_z0 = N_st, N
    force_delay_s: float = 0.0


def lateral_input(
    rec: Recording, plate_mass_kg: float | None = None, force_delay_s: float | None = None
) -> LateralInput:
    """A recording's static load and force delay for the W_y extraction.

    Parameters
    ----------
    rec : Recording
        A validated stand recording.
    plate_mass_kg, force_delay_s : float, optional
        The stand's self-test values (kg, s) when the recording lacks them.

    Raises
    ------
    AnalysisError
        `no_lateral_channel` without a `lateral_force_N` channel.
    """
    if "lateral_force_N" not in rec.channels:
        raise AnalysisError(
            NO_LATERAL_CHANNEL,
            Msg(
                "the recording has no lateral_force_N channel: comparing it with a "
                "MacPherson corner model needs the lateral force of a multi-purpose "
                "platform test (mixed or lateral mode)"
            ),
        )
    sig = stand_signals(rec, plate_mass_kg, force_delay_s)
    return LateralInput(rec, sig.static_load_n, sig.force_delay_s)


@dataclass(frozen=True)
class Target:
    """One recording's measured W_y in the band, its scatter and its platform test."""

    label: str
    curve: WyCurve
    f_hz: NDArray[np.float64]
    w_y: NDArray[np.float64]
    sigma: NDArray[np.float64]
    platform: PlatformTest
    test: StandardTest

    @classmethod
    def of(cls, label: str, inp: LateralInput, band_hz: tuple[float, float]) -> Target:
        """The measured target of a recording (AnalysisError when it cannot be compared)."""
        curve = w_y_curve(inp.recording, inp.static_load_n, inp.force_delay_s)
        if curve is None:
            raise AnalysisError(NO_LATERAL_CHANNEL, Msg("the recording has no lateral_force_N"))
        m = band_cycles(curve, band_hz)
        platform, test = platform_test_of(curve, band_hz)
        return cls(
            label,
            curve,
            curve.f_hz[m],
            curve.w_y[m],
            measured_sigma(curve, m),
            platform,
            test,
        )

    def model(self, curve: WyCurve) -> NDArray[np.float64]:
        """A model's W_y on the measured cycles (dimensionless)."""
        return on_measured(curve, self.curve, self.f_hz)

    def residuals(self, curve: WyCurve) -> NDArray[np.float64]:
        """Normalised residuals (model - measured) / sigma of a model's curve."""
        return (self.model(curve) - self.w_y) / self.sigma


# A corner's key: damper multiplier, load multiplier, (tyre radial, tyre lateral,
# unsprung) multipliers and ((joint, gap m, restitution), ...).
CornerKey = tuple[float, float, tuple[float, ...], tuple[tuple[str, float, float], ...]]


class Simulator:
    """The corners of a run simulated on each recording's platform test, each once."""

    def __init__(self, vehicle: MacPhersonVehicle, targets: Sequence[Target]):
        self.vehicle = vehicle
        self.targets = list(targets)
        # The measured static load of each recording sets its corner's body share.
        self.load_scales = [t.curve.f_z0_n / vehicle.static_load_n for t in self.targets]
        self._cache: dict[tuple[int, float, CornerKey], WyCurve] = {}
        self.n_evaluations = 0

    def corner(self, key: CornerKey) -> MacPhersonCorner:
        """The base condition with the key's nuisance multipliers and joint play."""
        scale, load, (radial, lateral, unsprung), joints = key
        c = varied_corner(self.vehicle, BASE_CONDITION, (load, radial, lateral, unsprung, scale))
        for joint, gap_m, e in joints:
            c = c.with_joint(joint, gap_m=gap_m, restitution=e)
        return c

    def curves(self, i: int, keys: Sequence[CornerKey], step_s: float) -> list[WyCurve]:
        """Recording i's model curves of the corners `keys`, new ones in one batch."""
        missing = list(dict.fromkeys(k for k in keys if (i, step_s, k) not in self._cache))
        if missing:
            t = self.targets[i]
            sims = simulated_curves([self.corner(k) for k in missing], t.platform, t.test, step_s)
            self.n_evaluations += len(missing)
            for k, c in zip(missing, sims, strict=True):
                self._cache[(i, step_s, k)] = c
        return [self._cache[(i, step_s, k)] for k in keys]


class LateralFit:
    """The base condition with play at `joints`, fitted to all recordings of a run.

    Parameter vector: one damper multiplier per recording, the tyre's radial and lateral
    stiffness and the unsprung mass multipliers (one car: shared by the recordings), then
    gap (mm) and restitution per joint. Fitted attributes (after `fit`): `x_`, `sigma_`,
    `residuals_` (per recording), `curves_` (model W_y per recording), `chi2_`, `n_`, `tau_`.
    """

    screened_ = False  # every fit runs to convergence

    def __init__(self, sim: Simulator, joints: tuple[str, ...] = ()):
        self.sim = sim
        self.joints = joints
        n = len(sim.targets)
        self.n_scales = n
        self.n_fixed = n + len(NUISANCE_PARAMETERS)  # before the joints' parameters
        lo, hi = NUISANCE_BOUNDS
        self.lower = np.r_[
            np.full(n, DAMPER_BOUNDS[0]),
            np.full(len(NUISANCE_PARAMETERS), lo),
            [GAP_BOUNDS_MM[0], RESTITUTION_BOUNDS[0]] * len(joints),
        ]
        self.upper = np.r_[
            np.full(n, DAMPER_BOUNDS[1]),
            np.full(len(NUISANCE_PARAMETERS), hi),
            [GAP_BOUNDS_MM[1], RESTITUTION_BOUNDS[1]] * len(joints),
        ]
        self.step_s = self._step_s()
        good = self.sim.corner((1.0, 1.0, (1.0, 1.0, 1.0), ()))
        # Prior of each joint's restitution: its material pair's value (or the base
        # condition's override).
        self.prior_mean = np.array([good.joint(j).restitution for j in joints])
        self.prior_index = np.array(
            [self.n_fixed + 2 * k + 1 for k in range(len(joints))], dtype=int
        )

    def _step_s(self) -> float:
        """The integration step every corner of the parameter box can take, s."""
        steps = [MAX_STEP_S]
        # The stiffest tyre and the lightest hub of the box: the fastest modes.
        lo, hi = NUISANCE_BOUNDS
        nuisance = (hi, hi, lo)
        load = min(self.sim.load_scales)
        for scale in DAMPER_BOUNDS:
            for e in np.linspace(*RESTITUTION_BOUNDS, 5) if self.joints else (None,):
                joints = tuple((j, 0.0, float(e)) for j in self.joints) if e is not None else ()
                steps.append(self.sim.corner((scale, load, nuisance, joints)).max_step_s)
        return min(steps)

    def key(self, x: NDArray[np.float64], i: int) -> CornerKey:
        """Recording i's corner of the parameter vector x (gap in m)."""
        p = x[self.n_fixed :]
        joints = tuple(
            (j, float(p[2 * k]) * 1e-3, float(p[2 * k + 1])) for k, j in enumerate(self.joints)
        )
        nuisance = tuple(float(v) for v in x[self.n_scales : self.n_fixed])
        return float(x[i]), self.sim.load_scales[i], nuisance, joints

    def evaluate(self, xs: Sequence[NDArray[np.float64]]) -> list[NDArray[np.float64]]:
        """Concatenated normalised residuals of all recordings at each parameter vector."""
        per_target = []
        for i, t in enumerate(self.sim.targets):
            curves = self.sim.curves(i, [self.key(x, i) for x in xs], self.step_s)
            per_target.append([t.residuals(c) for c in curves])
        return [np.concatenate([r[k] for r in per_target]) for k in range(len(xs))]

    def _prior_residuals(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return (x[self.prior_index] - self.prior_mean) / RESTITUTION_PRIOR_SD

    def _prior_jacobian(self, size: int) -> NDArray[np.float64]:
        J = np.zeros((self.prior_index.size, size))
        J[np.arange(self.prior_index.size), self.prior_index] = 1.0 / RESTITUTION_PRIOR_SD
        return J

    def _steps(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        joint_steps = [GAP_STEP_MM, RESTITUTION_STEP] * len(self.joints)
        return np.r_[
            np.maximum(DAMPER_REL_STEP * x[: self.n_scales], 1e-3),
            np.full(len(NUISANCE_PARAMETERS), NUISANCE_STEP),
            joint_steps,
        ]

    def jacobian(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Forward differences (backward at an upper bound), one batch per recording.

        A recording's curves do not depend on the other recordings' damper multipliers:
        those shifted vectors have the recording's unshifted corner, simulated once.
        """
        h = self._steps(x)
        shifted = []
        for j in range(x.size):
            xj = x.copy()
            xj[j] = x[j] + h[j] if x[j] + h[j] <= self.upper[j] else x[j] - h[j]
            shifted.append(xj)
        r0, *rs = self.evaluate([x, *shifted])
        return np.column_stack(
            [(rj - r0) / (xj[j] - x[j]) for j, (rj, xj) in enumerate(zip(rs, shifted, strict=True))]
        )

    def fit(
        self, starts: Sequence[NDArray[np.float64]], say: Callable[[str], None], label: str
    ) -> LateralFit:
        """Bounded least squares from the best of `starts` (all simulated at once)."""
        xs = [np.clip(np.asarray(s, float), self.lower, self.upper) for s in starts]
        costs = [
            float(r @ r) + float(np.sum(self._prior_residuals(x) ** 2))
            for r, x in zip(self.evaluate(xs), xs, strict=True)
        ]
        x0 = xs[int(np.argmin(costs))]
        iteration = [0]

        def fun(x: NDArray[np.float64]) -> NDArray[np.float64]:
            x = np.asarray(x, float)
            return np.r_[self.evaluate([x])[0], self._prior_residuals(x)]

        def jac(x: NDArray[np.float64]) -> NDArray[np.float64]:
            iteration[0] += 1
            say(f"{label}: iteration {iteration[0]}")
            x = np.asarray(x, float)
            return np.vstack([self.jacobian(x), self._prior_jacobian(x.size)])

        sol = least_squares(
            fun,
            x0,
            jac=jac,
            bounds=(self.lower, self.upper),
            method="trf",
            x_scale=np.r_[
                np.full(self.n_scales, 0.1),
                np.full(len(NUISANCE_PARAMETERS), 0.05),
                [0.2, 0.1] * len(self.joints),
            ],
            xtol=TOLERANCE,
            ftol=TOLERANCE,
            gtol=1e-8,
            max_nfev=MAX_NFEV,
        )
        self._store(np.asarray(sol.x, float))
        return self

    def _store(self, x: NDArray[np.float64]) -> None:
        self.x_ = x
        self.curves_ = [
            self.sim.curves(i, [self.key(x, i)], self.step_s)[0]
            for i in range(len(self.sim.targets))
        ]
        self.residuals_ = [
            t.residuals(c) for t, c in zip(self.sim.targets, self.curves_, strict=True)
        ]
        r = np.concatenate(self.residuals_)
        self.chi2_ = float(r @ r)
        self.n_ = int(r.size)
        self.tau_ = pooled_autocorrelation(
            self.residuals_, [integrated_autocorrelation(ri) for ri in self.residuals_]
        )
        precision = np.zeros((x.size, x.size))
        precision[self.prior_index, self.prior_index] = RESTITUTION_PRIOR_SD**-2
        # chi^2 and the gap are the recordings' alone: the prior is the same in every
        # trial and is no residual of the measurement.
        self.sigma_, _ = inflated_sigma(self.jacobian(x), r, self.tau_, precision)

    @property
    def damper_scales_(self) -> list[float]:
        """The fitted strut damper multiplier of each recording."""
        return [float(v) for v in self.x_[: self.n_scales]]

    @property
    def damper_scale_sigma_(self) -> list[float]:
        """1 sigma of `damper_scales_`."""
        return [float(v) for v in self.sigma_[: self.n_scales]]

    @property
    def params_(self) -> dict[str, float]:
        """The nuisance multipliers, then gap (mm) and restitution of each joint with play."""
        return self._by_name(self.x_)

    @property
    def uncertainty_(self) -> dict[str, float]:
        """1 sigma of `params_`, same keys and units."""
        return self._by_name(self.sigma_)

    @property
    def param_names(self) -> list[str]:
        """The nuisances', then each joint's gap and restitution names, in vector order."""
        return [*NUISANCE_PARAMETERS, *(name for j in self.joints for name in params_of(j))]

    def _by_name(self, v: NDArray[np.float64]) -> dict[str, float]:
        return {k: float(x) for k, x in zip(self.param_names, v[self.n_scales :], strict=True)}

    def starts_with(self, joint: str) -> list[NDArray[np.float64]]:
        """Start vectors of this fit with play at one more joint: the current values, the
        new joint at each of `GAP_STARTS_MM` with its restitution prior."""
        e = self.sim.corner((1.0, 1.0, (1.0, 1.0, 1.0), ())).joint(joint).restitution
        return [np.r_[self.x_, g, e] for g in GAP_STARTS_MM]

    def undetermined(self) -> set[str]:
        """Parameters the recordings barely determine: posterior sigma near the prior's."""
        sd = self.sigma_[self.n_fixed :]
        names = self.param_names[len(NUISANCE_PARAMETERS) :]
        return {
            name
            for k, name in enumerate(names)
            if k % 2 == 1 and sd[k] >= UNDETERMINED_SHARE * RESTITUTION_PRIOR_SD
        }

    @property
    def variance_(self) -> float:
        """Normalised residual variance chi^2 / n (1 = noise)."""
        return self.chi2_ / self.n_

    def gap(self) -> float:
        """sqrt(max(chi^2 - n, 0) / n): the RMS normalised residual beyond the noise."""
        return math.sqrt(max(self.chi2_ - self.n_, 0.0) / self.n_)

    def score(self, tau: float | None = None) -> float:
        """BIC of the fit (estimator.bic), with this fit's or the given tau."""
        return bic(self.chi2_, int(self.x_.size), self.n_, self.tau_ if tau is None else tau)

    def regions(self, band_hz: tuple[float, float]) -> list[Region]:
        """The W_y residual regions of the fit, all recordings pooled."""
        t = self.sim.targets
        return curve_regions(
            "w_y",
            pooled(
                np.concatenate([ti.f_hz for ti in t]),
                np.concatenate(self.residuals_),
                np.concatenate([ti.w_y for ti in t]),
                np.concatenate([ti.model(c) for ti, c in zip(t, self.curves_, strict=True)]),
            ),
            band_hz,
        )
