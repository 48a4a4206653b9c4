"""Lateral stiffness index W_y and joint play from a multi-purpose platform test.

W_y(f) = mean over one cycle of |F_y| / F_z0, with F_z0 the static wheel load N_st
(domain.md section 9). With a MacPherson model of the vehicle, the measured curve is
compared with the simulated curves of the model's four conditions.

Method
------
- Cycles: upward crossings of the displacement that carries the excitation (the lateral
  one in the lateral mode, the vertical one otherwise), run-down only, through the one
  per-cycle fit (`models.harmonics.rundown_fit`): the per-cycle mean of |F_y| is the
  fit's constant term. Both platform amplitudes and the lateral direction come from the
  same fit. F_y is low-passed first (zero phase, `LOWPASS_HZ`) so that sensor noise
  does not bias the mean of |F_y| where F_y touches zero (as for EUSAMA, section 8):
  unfiltered, the 10 N noise raised W_y by 0.25 % in the mixed mode.
- References: the corner's designs (lateral_references: the sound corner and each
  defect over the nuisance parameters a real car varies in) simulated on the
  recording's own platform test (mode, amplitudes to 0.01 mm, lateral direction,
  run-down slope) and taken through the same recording and extraction as the
  measurement, without noise; cached per vehicle file, platform test and sweep. log W_y
  per condition is a response surface in the nuisances; a reference is scaled by the
  ratio of the measured to its own amplitude (W_y is nearly proportional to it).
- Comparison: on `DEPARTURE_BIN_HZ` band means (`Bands`): the measured per-cycle
  scatter (robust local estimate) with its autocorrelation time tau, plus the surface's
  accuracy `SURFACE_SIGMA_REL`, which is smooth in f and does not average out. Per
  condition the nuisances are fitted within their range (the static load is the
  measured one) and marginalised (Laplace, Gaussian prior of the range's spread);
  probabilities by Bayes with prior `PRIOR_GOOD` for the sound corner and the rest
  shared by the defects (most corners on a test lane are sound).
- Decision: a condition is named at `DECISION_PROBABILITY` or more, a defect only where
  the sound corner also departs by `WARN_SIGMA` (per mode) on its own; otherwise `inconclusive`,
  with the platform mode that would separate the two most likely conditions
  (`SEPARATING_MODES`). Joint play is suspected when the defects together reach
  `PLAY_PROBABILITY` and the departure exceeds `WARN_SIGMA`. The departure is the larger
  of two significances (Gaussian sigmas): any departure (the sound corner's band chi^2
  with bands - 4 degrees of freedom, its tail probability as a one-sided Gaussian
  significance) and one towards a modelled defect (the signed root of chi^2_good -
  chi^2_defect).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.signal import sosfiltfilt
from scipy.stats import chi2 as chi2_dist
from scipy.stats import norm

from backend.diagnostics.calibration_cache import matched_test
from backend.diagnostics.lateral_references import (
    DAMPER,
    HALF_RANGE,
    LOAD,
    N_U,
    NUISANCES,
    Point,
    ReferenceSet,
    Surfaces,
    coordinates_of_load,
    multipliers,
    simulate_designs,
)
from backend.diagnostics.result import LateralCurve, LateralReference, LateralResult, Notice
from backend.diagnostics.signals import AnalysisError, lowpass_sos
from backend.diagnostics.stats import integrated_autocorrelation, robust_scatter
from backend.i18n import DEFAULT_LANGUAGE, N_, Language, Msg
from models.excitation import StandardTest
from models.harmonics import rundown_fit
from models.macpherson import MacPhersonCorner
from models.platform import MAX_STEP_S, PlatformTest, platform_excitation, run_many, to_recording
from models.recording import Recording
from models.simulate import SensorOptions
from models.vehicle import (
    LateralDirection,
    MacPhersonVehicle,
    PlatformMode,
    Vehicle,
)
from models.vehicle_kind import kind_of

LATERAL_BAND_HZ = (4.0, 24.0)
MODEL_SIGMA_REL = 1e-3  # simulated references reproduce a noise-free curve to 0.055 %
# The response surface's accuracy, relative, per band and platform mode: in the mixed
# mode it reproduces sound corners across the nuisance range to 0.05-0.26 % RMS at the
# true parameters (0.15 % typical; tests/test_lateral_diagnostics.py), less once they are
# fitted; its error is smooth in f. In the vertical mode W_y is a seventh of the mixed
# mode's and the nuisances reshape it more: 0.65-1.55 % RMS on the same corners.
SURFACE_SIGMA_REL: dict[str, float] = {"mixed": 2.5e-3, "lateral": 2.5e-3, "vertical": 1.5e-2}
# How far (Gaussian sigmas) the sound corner must depart before a defect is named or play
# suspected, per platform mode. 3 sigma holds the false alarms of sound corners at 0 % in the
# mixed and lateral modes; in the vertical mode, where the nuisances reshape the small W_y
# most, 3 sigma raised 2.5 % and 3.5 sigma 1.5 % of 200 sound corners, 4 sigma 0.5 %
# (benchmarks/joint_play_study.py; README "Joint play").
WARN_SIGMA: dict[str, float] = {"mixed": 3.0, "lateral": 3.0, "vertical": 4.0}
PRIOR_GOOD = 0.5
PRIOR_SD = 1.0 / math.sqrt(3.0)  # a uniform prior's spread on the nuisance range [-1, 1]
# A condition is named at this probability or more, else the result is inconclusive.
DECISION_PROBABILITY = 0.9
# Joint play is suspected when the defects together reach this probability.
PLAY_PROBABILITY = 0.9
# Which platform mode tells two conditions apart best, in order of preference, from the
# defects' signatures beyond a level change (which the tyre's lateral stiffness absorbs)
# per mode (benchmarks/restitution_study.py, README "Joint play"): in the vertical mode
# bush and top-mount play change W_y's shape by 7 % and ball-joint play not at all; in
# the lateral and mixed modes ball-joint play changes it by 0.4-0.6 %, as a tyre 15 %
# softer or a wheel 15 % heavier does, and its level change is a softer tyre's: no mode
# tells it from a sound corner (benchmarks/joint_play_study.py: detected in 5 % of cases
# in the lateral mode). Bush play is warned in 55-80 % of cases in the lateral mode but
# 13-20 % in the vertical one once its false alarms are held below 1 %: lateral first.
SEPARATING_MODES: dict[frozenset[str], tuple[PlatformMode, ...]] = {
    frozenset({"good", "bush_damage"}): ("lateral", "vertical"),
    frozenset({"good", "strut_mount_backlash"}): ("vertical",),
    frozenset({"ball_joint_backlash", "bush_damage"}): ("vertical",),
    frozenset({"ball_joint_backlash", "strut_mount_backlash"}): ("vertical",),
    frozenset({"bush_damage", "strut_mount_backlash"}): ("vertical", "lateral"),
}
DEPARTURE_BIN_HZ = 2.0
AMPLITUDE_DIGITS = 5  # references at the measured amplitudes rounded to 0.01 mm
MIN_CYCLES = 10
LOWPASS_HZ = 60.0  # 4th order, zero phase: passes the 25 Hz fundamental within 0.1 %
# A condition in the technician's words (the dashboard's grades.ts uses the same).
CONDITION_WORDS = {
    "good": N_("no joint play"),
    "ball_joint_backlash": N_("play at the ball joint"),
    "bush_damage": N_("damaged arm bushes"),
    "strut_mount_backlash": N_("play at the strut top mount"),
    "inconclusive": N_("inconclusive: joint play neither confirmed nor ruled out"),
}
# What each platform mode does to the wheel, for a retest recommendation.
MODE_WORDS = {
    "vertical": N_("the vertical platform mode (the wheel moved up and down only)"),
    "lateral": N_("the lateral platform mode (the wheel moved sideways only)"),
    "mixed": N_("the mixed platform mode (up and down and sideways at once)"),
}


def condition_msg(condition: str) -> Msg:
    """A condition name as a message ("bush_damage" -> "damaged arm bushes")."""
    return Msg(CONDITION_WORDS.get(condition, condition.replace("_", " ")))


def condition_words(condition: str, language: Language = DEFAULT_LANGUAGE) -> str:
    """A condition name in words ("bush_damage" -> "damaged arm bushes")."""
    return condition_msg(condition).render(language)


def retest_msg(mode: str | None) -> Msg:
    """What settles an inconclusive case, as a message (the result's recommended_mode)."""
    if mode is None:
        return Msg("no platform mode tells the likely conditions apart: inspect the joints by hand")
    return Msg("test the wheel again in {mode}", mode=Msg(MODE_WORDS.get(mode, mode)))


def retest_words(mode: str | None, language: Language = DEFAULT_LANGUAGE) -> str:
    """What settles an inconclusive case, in words (the result's recommended_mode)."""
    return retest_msg(mode).render(language)


@dataclass(frozen=True)
class WyCurve:
    """A recording's W_y per run-down cycle, with the platform test it came from."""

    f_hz: NDArray[np.float64]
    t_s: NDArray[np.float64]  # cycle centres
    w_y: NDArray[np.float64]
    f_z0_n: float
    mode: PlatformMode
    vertical_amplitude_m: float
    lateral_amplitude_m: float
    lateral_direction: LateralDirection

    def in_band(self, band_hz: tuple[float, float]) -> NDArray[np.bool_]:
        return (self.f_hz >= band_hz[0]) & (self.f_hz <= band_hz[1])

    @property
    def drive_amplitude_m(self) -> float:
        """The amplitude the lateral force follows: the lateral one unless only vertical."""
        return self.vertical_amplitude_m if self.mode == "vertical" else self.lateral_amplitude_m

    def at(self, f_hz: NDArray[np.float64]) -> NDArray[np.float64]:
        """W_y interpolated at frequencies `f_hz`, Hz."""
        order = np.argsort(self.f_hz)
        return np.interp(f_hz, self.f_hz[order], self.w_y[order])


def w_y_curve(rec: Recording, f_z0_n: float, force_delay_s: float = 0.0) -> WyCurve | None:
    """W_y(f) of a recording with a `lateral_force_N` channel (None without one).

    Parameters
    ----------
    rec : Recording
        A validated stand recording.
    f_z0_n : float
        Static wheel load F_z0 = N_st, N.
    force_delay_s : float
        How much later the force channels are sampled than the displacements, s.
    """
    f_y = rec.channels.get("lateral_force_N")
    if f_y is None:
        return None
    t = rec.time_s - rec.time_s[0]
    if force_delay_s:
        # As for the vertical force (signals.stand_signals): read it `delay` later.
        f_y = np.interp(t + force_delay_s, t, f_y)
    fs = rec.sample_rate_hz
    if 0.45 * fs > LOWPASS_HZ:
        f_y = sosfiltfilt(lowpass_sos(LOWPASS_HZ, fs), f_y)
    zeta = rec.plate_displacement_m
    y = rec.channels.get("plate_lateral_displacement_m")
    y_rel = np.zeros_like(t) if y is None else y - y[0]
    mode: PlatformMode = rec.meta.mode  # type: ignore[assignment]
    _, down = rundown_fit(
        t, y_rel if mode == "lateral" else zeta, np.vstack([zeta, y_rel, np.abs(f_y)]), 1
    )
    if down.f_hz.size < MIN_CYCLES:
        raise AnalysisError(
            "no_rundown",
            Msg(
                "found {size} platform cycles after the hold: the recording has no "
                "run-down for the lateral index",
                size=down.f_hz.size,
            ),
        )
    return WyCurve(
        f_hz=down.f_hz,
        t_s=0.5 * (down.t_start_s + down.t_end_s),
        w_y=down.mean[2] / f_z0_n,
        f_z0_n=f_z0_n,
        mode=mode,
        vertical_amplitude_m=float(np.median(np.abs(down.fundamental(0)))),
        lateral_amplitude_m=float(np.median(np.abs(down.fundamental(1)))),
        # The lateral mean offset is +A_y outward or -A_y inward (lateral axis + outward).
        lateral_direction="inward" if np.median(down.mean[1]) < 0 else "outward",
    )


def band_cycles(curve: WyCurve, band_hz: tuple[float, float]) -> NDArray[np.bool_]:
    """The curve's cycles in the band; AnalysisError when there are too few to compare."""
    m = curve.in_band(band_hz)
    if m.sum() < MIN_CYCLES:
        raise AnalysisError(
            "band_not_covered",
            Msg(
                "only {value} platform cycles in the band {value2:g}-{value3:g} Hz",
                value=int(m.sum()),
                value2=band_hz[0],
                value3=band_hz[1],
            ),
        )
    return m


def _slope_hz_per_s(curve: WyCurve, band_hz: tuple[float, float]) -> float:
    m = curve.in_band(band_hz)
    return float(-np.polyfit(curve.t_s[m], curve.f_hz[m], 1)[0])


def platform_test_of(
    measured: WyCurve, band_hz: tuple[float, float] = LATERAL_BAND_HZ
) -> tuple[PlatformTest, StandardTest]:
    """The platform test a measured curve came from, for simulating a model on it.

    Mode, lateral direction, both amplitudes (rounded to 0.01 mm, so that recordings of
    one stand share cached excitations) and the run-down slope measured in `band_hz`.
    """
    platform = PlatformTest(
        mode=measured.mode,
        lateral_amplitude_m=round(measured.lateral_amplitude_m, AMPLITUDE_DIGITS),
        lateral_direction=measured.lateral_direction,
    )
    a_z = round(measured.vertical_amplitude_m, AMPLITUDE_DIGITS)
    test = replace(matched_test(_slope_hz_per_s(measured, band_hz), a_z), amplitude_m=a_z)
    return platform, test


def simulated_curves(
    corners: Sequence[MacPhersonCorner],
    platform: PlatformTest,
    test: StandardTest,
    max_step_s: float = MAX_STEP_S,
) -> list[WyCurve]:
    """W_y of corners simulated on one platform test, in parallel, without sensor noise.

    Each goes through the same recording and extraction as a measurement (`w_y_curve`).
    The integration step is the shortest any corner needs, at most `max_step_s` (s): a
    fit passes the step its parameter bounds need, so that the step, and with it the
    curves' last digits, does not change between its evaluations.
    """
    step = min(max_step_s, *(c.max_step_s for c in corners))
    exc = platform_excitation(corners[0].static_load_n, platform, test, max_step_s=step)
    quiet = SensorOptions(noise=False)
    curves: list[WyCurve] = []
    for c, truth in zip(corners, run_many(list(corners), exc), strict=True):
        curve = w_y_curve(to_recording(c, truth, exc, quiet), c.static_load_n)
        assert curve is not None  # a simulated platform test always records F_y
        curves.append(curve)
    return curves


def on_measured(model: WyCurve, measured: WyCurve, f_hz: NDArray[np.float64]) -> NDArray:
    """A model's W_y at the measured cycles' frequencies `f_hz` (Hz), at the measured amplitude.

    W_y is nearly proportional to the platform amplitude that drives F_y, so the model is
    scaled by the ratio of the measured to its own (they differ by the rounding only).
    """
    return model.at(f_hz) * (measured.drive_amplitude_m / model.drive_amplitude_m)


def measured_sigma(measured: WyCurve, m: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Per-cycle standard deviation of the measured W_y on the cycles `m` (dimensionless).

    The robust local scatter of the curve, at least `MODEL_SIGMA_REL` of W_y: the models'
    own accuracy on a noise-free curve.
    """
    return np.maximum(robust_scatter(measured.w_y)[m], MODEL_SIGMA_REL * measured.w_y[m])


def reference_set(
    vehicle: MacPhersonVehicle, measured: WyCurve, band_hz: tuple[float, float] = LATERAL_BAND_HZ
) -> ReferenceSet:
    """The vehicle's designs simulated on the measured curve's platform test (cached)."""
    platform, test = platform_test_of(measured, band_hz)
    return _reference_set(vehicle.model_dump_json(), platform, test)


@lru_cache(maxsize=16)
def _reference_set(vehicle_json: str, platform: PlatformTest, test: StandardTest) -> ReferenceSet:
    # Keyed on the file's content: a vehicle model holds dicts, so it is not hashable itself.
    def simulate(corners: Sequence[MacPhersonCorner], step_s: float) -> list[Point]:
        curves = simulated_curves(corners, platform, test, step_s)
        return [(c.f_hz, c.w_y, c.drive_amplitude_m) for c in curves]

    return simulate_designs(MacPhersonVehicle.model_validate_json(vehicle_json), simulate)


@dataclass(frozen=True)
class Bands:
    """The likelihood's unit: means of the measured cycles in DEPARTURE_BIN_HZ bands.

    The surface's error is smooth in f: it does not average out over a band's cycles as
    the sensor noise does, so each band's variance is the noise's over its cycles (with
    their autocorrelation time tau) plus the surface's, SURFACE_SIGMA_REL of W_y.
    """

    average: NDArray[np.float64]  # (bands, cycles): each row a band's mean
    w_y: NDArray[np.float64]
    sigma: NDArray[np.float64]

    @classmethod
    def of(
        cls,
        f_hz: NDArray[np.float64],
        w_y: NDArray[np.float64],
        noise: NDArray[np.float64],
        tau: float,
        band_hz: tuple[float, float],
        surface_sigma_rel: float,
    ) -> Bands:
        edges = np.arange(band_hz[0], band_hz[1] + DEPARTURE_BIN_HZ, DEPARTURE_BIN_HZ)
        k = np.digitize(f_hz, edges[1:-1])
        average = (k[None, :] == np.unique(k)[:, None]).astype(float)
        average /= average.sum(axis=1, keepdims=True)
        w_b = average @ w_y
        var = tau * (average**2 @ noise**2) + (surface_sigma_rel * w_b) ** 2
        return cls(average, w_b, np.sqrt(var))

    def chi2(self, model: NDArray[np.float64]) -> float:
        """chi^2 of a model's per-cycle W_y against the band means."""
        return float((((self.average @ model - self.w_y) / self.sigma) ** 2).sum())


@dataclass(frozen=True)
class Fit:
    """One condition's best fit to the measured curve, nuisance parameters fitted."""

    condition: str
    u: NDArray[np.float64]  # nuisance coordinates (lateral_references.NUISANCES)
    chi2: float  # over the bands
    log_evidence: float  # Laplace approximation
    w_y: NDArray[np.float64]  # the fitted reference on the measured cycles in the band


def _fit(
    surfaces: Surfaces, condition: str, u_load: float, bands: Bands, start: NDArray | None = None
) -> Fit:
    """Nuisances (all but the measured load) fitted on the bands, within their range.

    Objective chi^2 + |u|^2 / PRIOR_SD^2 (the prior: a Gaussian with the spread of a
    uniform one on the range); the evidence is its Laplace approximation.
    """
    a = bands.average / bands.sigma[:, None]
    target = bands.w_y / bands.sigma
    n_free = N_U - 1
    prior_rows = np.eye(n_free) / PRIOR_SD
    u = np.empty(N_U)
    u[LOAD] = u_load

    def model(v: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        u[1:] = v
        y, dy = surfaces.log_w_y(condition, u)
        w = np.exp(y)
        r = np.concatenate([a @ w - target, v / PRIOR_SD])
        return r, np.vstack([a @ (w[:, None] * dy[:, 1:]), prior_rows]), w

    x, cost, j, w = _bounded_gauss_newton(model, np.zeros(n_free) if start is None else start)
    _, log_det = np.linalg.slogdet(np.eye(n_free) + PRIOR_SD**2 * (j[:-n_free].T @ j[:-n_free]))
    u[1:] = x
    return Fit(condition, u.copy(), bands.chi2(w), float(-0.5 * cost - 0.5 * log_det), w)


def _bounded_gauss_newton(
    model: Callable[[NDArray], tuple[NDArray, NDArray, NDArray]],
    x0: NDArray[np.float64],
    max_iterations: int = 30,
) -> tuple[NDArray[np.float64], float, NDArray[np.float64], NDArray[np.float64]]:
    """Levenberg-Marquardt on [-1, 1]^n, steps projected onto the box.

    `model(x)` returns the residuals, their Jacobian and the model curve. Returns the
    minimum, its cost (sum of squared residuals), the Jacobian and the curve there. Four
    unknowns and a surrogate that costs microseconds: scipy's bounded solver spends most
    of its time on its own bookkeeping.
    """
    x = x0
    r, j, w = model(x)
    cost = float(r @ r)
    lam = 1e-3
    for _ in range(max_iterations):
        a, g = j.T @ j, j.T @ r
        new = np.clip(x - np.linalg.solve(a + lam * np.diag(np.diag(a)), g), -1.0, 1.0)
        r_new, j_new, w_new = model(new)
        c_new = float(r_new @ r_new)
        if c_new < cost:
            done = cost - c_new <= 1e-6 * cost + 1e-9
            x, r, j, w, cost, lam = new, r_new, j_new, w_new, c_new, lam * 0.3
            if done:
                break
        else:
            lam *= 10.0
            if lam > 1e6:
                break
    return x, cost, j, w


def _fits(
    surfaces: Surfaces,
    u_load: float,
    f_hz: NDArray,
    w: NDArray,
    noise: NDArray,
    band_hz: tuple[float, float],
    surface_sigma_rel: float,
) -> tuple[list[Fit], Bands]:
    """Every condition's fit, and the bands they were fitted on.

    The noise's autocorrelation time tau comes from the per-cycle residuals of the best
    fit at tau = 1; the fits are then repeated with it.
    """
    bands = Bands.of(f_hz, w, noise, 1.0, band_hz, surface_sigma_rel)
    first = [_fit(surfaces, c, u_load, bands) for c in surfaces.conditions]
    best = min(first, key=lambda f: f.chi2)
    tau = integrated_autocorrelation((w - best.w_y) / noise)
    bands = Bands.of(f_hz, w, noise, tau, band_hz, surface_sigma_rel)
    return [_fit(surfaces, f.condition, u_load, bands, f.u[1:]) for f in first], bands


@dataclass(frozen=True)
class Classification:
    """Each condition's fit and probability, and what follows from them."""

    references: list[LateralReference]
    departure_sigma: float
    play_probability: float
    condition: str  # a condition name or "inconclusive"
    confidence: float  # the named condition's probability, or the most likely one's
    recommended_mode: PlatformMode | None


def classify(
    measured: WyCurve, refs: ReferenceSet, u_load: float, band_hz: tuple[float, float]
) -> Classification:
    """The conditions' fits and probabilities, and the departure from the sound corner.

    Parameters
    ----------
    measured : WyCurve
        The measured curve.
    refs : ReferenceSet
        The vehicle's designs on the measured platform test.
    u_load : float
        The measured static load in nuisance coordinates (lateral_references).
    band_hz : (float, float)
        The band compared, Hz.
    """
    m = measured.in_band(band_hz)
    f, w = measured.f_hz[m], measured.w_y[m]
    # The scatter alone (the surface's error is in the bands): a noise-free curve has none.
    noise = np.maximum(robust_scatter(measured.w_y)[m], 1e-6 * w)
    surfaces = Surfaces.on(refs, f, measured.drive_amplitude_m)
    fits, bands = _fits(surfaces, u_load, f, w, noise, band_hz, SURFACE_SIGMA_REL[measured.mode])
    n_defects = len(fits) - 1
    prior = np.array(
        [PRIOR_GOOD if f.condition == "good" else (1 - PRIOR_GOOD) / n_defects for f in fits]
    )
    ll = np.array([fit.log_evidence for fit in fits]) + np.log(prior)
    prob = np.exp(ll - ll.max())
    prob /= prob.sum()
    good = fits[0]
    best_defect = min(fits[1:], key=lambda f: f.chi2)
    towards_defect = math.copysign(
        math.sqrt(abs(good.chi2 - best_defect.chi2)), good.chi2 - best_defect.chi2
    )
    dof = max(bands.w_y.size - (N_U - 1), 1)  # less the fitted nuisances
    departure = max(float(norm.isf(max(chi2_dist.sf(good.chi2, dof), 1e-300))), towards_defect)
    references = [
        LateralReference(
            condition=fit.condition,
            probability=float(p),
            damper_scale=float(multipliers(fit.u)[DAMPER]),
            nuisance={k: float(v) for k, v in zip(NUISANCES, multipliers(fit.u), strict=True)},
            rms_departure_sigma=math.sqrt(fit.chi2 / bands.w_y.size),
            mean_difference_pct=float(np.mean(w / fit.w_y - 1.0) * 100.0),
            f_hz=f.tolist(),
            w_y=fit.w_y.tolist(),
        )
        for fit, p in zip(fits, prob, strict=True)
    ]
    k = int(np.argmax(prob))
    # A defect is named only where the sound corner fails on its own as well.
    warn_sigma = WARN_SIGMA[measured.mode]
    named = prob[k] >= DECISION_PROBABILITY and (k == 0 or departure > warn_sigma)
    condition = fits[k].condition if named else "inconclusive"
    ranked = [fits[i].condition for i in np.argsort(-prob)]
    return Classification(
        references=references,
        departure_sigma=departure,
        play_probability=float(1.0 - prob[0]),
        condition=condition,
        confidence=float(prob[k]),
        recommended_mode=None if named else recommended_mode(measured.mode, ranked[:2]),
    )


def recommended_mode(mode: PlatformMode, candidates: Sequence[str]) -> PlatformMode | None:
    """The platform mode that best separates the two most likely conditions, if not this one."""
    for other in SEPARATING_MODES.get(frozenset(candidates), ()):
        if other != mode:
            return other
    return None


def lateral_result(
    rec: Recording,
    f_z0_n: float,
    vehicle: Vehicle | None,
    force_delay_s: float = 0.0,
    band_hz: tuple[float, float] = LATERAL_BAND_HZ,
) -> tuple[LateralResult | None, list[Notice]]:
    """The lateral part of a diagnosis (None without a lateral channel) and its notices."""
    curve = w_y_curve(rec, f_z0_n, force_delay_s)
    if curve is None:
        return None, []
    m = band_cycles(curve, band_hz)
    notices: list[Notice] = []
    c: Classification | None = None
    corner = kind_of(vehicle).corner
    if corner is not None:
        u_load = coordinates_of_load(corner, f_z0_n)
        if abs(u_load) <= 1.0:
            c = classify(curve, reference_set(corner, curve, band_hz), u_load, band_hz)
        else:
            lo, hi = (corner.static_load_n * (1 + s * HALF_RANGE[LOAD]) for s in (-1, 1))
            notices.append(
                Notice(
                    code="lateral_load_out_of_range",
                    message=Msg(
                        "the measured static load {load_n:.0f} N is outside the "
                        "{lo_n:.0f}-{hi_n:.0f} N the corner model {model!r} covers: joint play "
                        "is not assessed (is it the right vehicle model?)",
                        load_n=f_z0_n,
                        lo_n=lo,
                        hi_n=hi,
                        model=corner.name,
                    ),
                )
            )
    elif vehicle is not None:
        notices.append(
            Notice(
                code="lateral_model_unavailable",
                message=Msg(
                    "vehicle model {model!r} is a {kind} model: comparing W_y with the joint "
                    "conditions needs a MacPherson model; curve and level only",
                    model=vehicle.name,
                    kind=vehicle.kind,
                ),
            )
        )
    warning = None
    if (
        c is not None
        and c.play_probability >= PLAY_PROBABILITY
        and c.departure_sigma > WARN_SIGMA[curve.mode]
    ):
        where = (
            condition_msg(c.condition)
            if c.condition != "inconclusive"
            else _joined([condition_msg(r.condition) for r in _likely_defects(c)], "or")
        )
        warning = Msg(
            "joint play suspected ({probability:.0%}): W_y departs from the sound corner beyond "
            "this measurement's scatter and the car's ordinary variation ({sigma:.1f} sigma); "
            "most likely {where}",
            probability=c.play_probability,
            sigma=c.departure_sigma,
            where=where,
        )
        notices.append(Notice(code="joint_play_suspected", message=warning))  # type: ignore[arg-type]
    if c is not None and c.condition == "inconclusive":
        notices.append(
            Notice(code="joint_play_inconclusive", message=inconclusive_msg(c))  # type: ignore[arg-type]
        )
    w_band = curve.w_y[m]
    k = int(np.argmax(w_band))
    result = LateralResult(
        mode=curve.mode,
        band_hz=band_hz,
        f_z0_n=f_z0_n,
        vertical_amplitude_m=curve.vertical_amplitude_m,
        lateral_amplitude_m=curve.lateral_amplitude_m,
        w_y_curve=LateralCurve(f_hz=curve.f_hz.tolist(), w_y=curve.w_y.tolist()),
        w_y_mean=float(np.mean(w_band)),
        w_y_max=float(w_band[k]),
        f_at_w_y_max_hz=float(curve.f_hz[m][k]),
        model=None if corner is None else corner.name,
        condition=None if c is None else c.condition,  # type: ignore[arg-type]
        confidence=None if c is None else c.confidence,
        play_probability=None if c is None else c.play_probability,
        recommended_mode=None if c is None else c.recommended_mode,
        departure_from_good_sigma=None if c is None else c.departure_sigma,
        warning=warning,  # type: ignore[arg-type]  # a Msg: worded, template kept
        references=None if c is None else c.references,
    )
    return result, notices


def _likely_defects(c: Classification) -> list[LateralReference]:
    """The defects that together make up most of the play probability, most likely first."""
    ranked = sorted(
        (r for r in c.references if r.condition != "good"), key=lambda r: -r.probability
    )
    out, total = [], 0.0
    for r in ranked:
        out.append(r)
        total += r.probability
        if total >= DECISION_PROBABILITY * c.play_probability:
            break
    return out


def _joined(items: list[Msg], word: str) -> Msg:
    """Messages joined with "or" / "and" (one message for any language)."""
    out = items[0]
    for item in items[1:]:
        out = (
            Msg("{first} or {second}", first=out, second=item)
            if word == "or"
            else Msg("{first} and {second}", first=out, second=item)
        )
    return out


def inconclusive_msg(c: Classification) -> Msg:
    """Why an inconclusive case is one, and what would settle it, as a message."""
    top = sorted(c.references, key=lambda r: -r.probability)[:2]
    which = _joined(
        [
            Msg(
                "{condition} ({probability:.0%})",
                condition=condition_msg(r.condition),
                probability=r.probability,
            )
            for r in top
        ],
        "and",
    )
    return Msg(
        "joint play inconclusive: within this car's ordinary variation (load, tyre, unsprung "
        "mass, damper) the curve fits {which} about as well; {retest}",
        which=which,
        retest=retest_msg(c.recommended_mode),
    )


def inconclusive_words(c: Classification, language: Language = DEFAULT_LANGUAGE) -> str:
    """Why an inconclusive case is one, and what would settle it, in plain words."""
    return inconclusive_msg(c).render(language)
