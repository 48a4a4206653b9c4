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
- References: each condition simulated on the recording's own platform test (mode,
  amplitudes to 0.01 mm, lateral direction, run-down slope), at strut damper multipliers
  0.7, 1.0 and 1.3 (the damper is not known: +/-30 % is a nuisance parameter), and taken
  through the same recording and extraction as the measurement, without noise. Cached
  per vehicle file, platform test and sweep. A reference is scaled by the ratio of the
  measured to its own amplitude (W_y is nearly proportional to it).
- Comparison over the band: the measured curve's per-cycle scatter sigma (robust local
  estimate, at least `MODEL_SIGMA_REL` of W_y for the references' own accuracy); per
  condition the chi^2 minimised over the damper multiplier (references interpolated
  quadratically in it); neighbouring cycles' residuals are correlated (integrated
  autocorrelation time tau of the best fit), so the log-likelihood is -chi^2 / (2 tau);
  probabilities by Bayes with prior `PRIOR_GOOD` for the sound corner and the rest
  shared by the defects (most corners on a test lane are sound; where a mode cannot
  tell two conditions apart, e.g. ball-joint play in the vertical mode, the sound
  corner is named).
- Joint play suspected when the curve departs from the best sound-corner reference by
  more than the measurement's own scatter explains, by `WARN_SIGMA` or more. The
  departure is the larger of two significances (Gaussian sigmas): any departure, and one
  in the direction of a modelled defect. Any: a departure is smooth in f, the scatter is
  not, so the residuals are averaged in `DEPARTURE_BIN_HZ` bands; each band mean over
  its standard error sigma sqrt(tau / n_b) is N(0, 1) for a curve that only scatters,
  their sum of squares chi^2 with (bands - 1) degrees of freedom (one for the fitted
  damper multiplier), its tail probability taken as a one-sided Gaussian significance.
  Defect: the signed root of the likelihood ratio of the best defect against the sound
  corner, sqrt((chi^2_good - chi^2_defect) / tau).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.signal import sosfiltfilt
from scipy.stats import chi2 as chi2_dist
from scipy.stats import norm

from backend.diagnostics.calibration_cache import matched_test
from backend.diagnostics.result import LateralCurve, LateralReference, LateralResult, Notice
from backend.diagnostics.signals import AnalysisError, lowpass_sos
from backend.diagnostics.stats import integrated_autocorrelation, robust_scatter
from models.excitation import StandardTest
from models.harmonics import rundown_fit
from models.macpherson import MacPhersonCorner
from models.platform import MAX_STEP_S, PlatformTest, platform_excitation, run_many, to_recording
from models.recording import Recording
from models.simulate import SensorOptions
from models.vehicle import (
    CONDITION_NAMES,
    LateralDirection,
    MacPhersonVehicle,
    PlatformMode,
    Vehicle,
)

LATERAL_BAND_HZ = (4.0, 24.0)
REFERENCE_DAMPER_SCALES = (0.7, 1.0, 1.3)
_SCALE_GRID = np.linspace(REFERENCE_DAMPER_SCALES[0], REFERENCE_DAMPER_SCALES[-1], 61)
MODEL_SIGMA_REL = 1e-3  # references reproduce a noise-free curve to 0.055 % (tests)
WARN_SIGMA = 3.0
PRIOR_GOOD = 0.5
DEPARTURE_BIN_HZ = 2.0
AMPLITUDE_DIGITS = 5  # references at the measured amplitudes rounded to 0.01 mm
MIN_CYCLES = 10
LOWPASS_HZ = 60.0  # 4th order, zero phase: passes the 25 Hz fundamental within 0.1 %
# A condition in the technician's words (the dashboard's grades.ts uses the same).
CONDITION_WORDS = {
    "good": "no joint play",
    "ball_joint_backlash": "play at the ball joint",
    "bush_damage": "damaged arm bushes",
    "strut_mount_backlash": "play at the strut top mount",
}


def condition_words(condition: str) -> str:
    """A condition name in words ("bush_damage" -> "damaged arm bushes")."""
    return CONDITION_WORDS.get(condition, condition.replace("_", " "))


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
            f"found {down.f_hz.size} platform cycles after the hold: the recording has no "
            "run-down for the lateral index",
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
            f"only {int(m.sum())} platform cycles in the band {band_hz[0]:g}-{band_hz[1]:g} Hz",
        )
    return m


def _slope_hz_per_s(curve: WyCurve, band_hz: tuple[float, float]) -> float:
    m = curve.in_band(band_hz)
    return float(-np.polyfit(curve.t_s[m], curve.f_hz[m], 1)[0])


@dataclass(frozen=True)
class ReferenceCurves:
    """Simulated W_y curves per condition, one per damper multiplier."""

    model: str
    curves: dict[str, tuple[WyCurve, ...]]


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


def reference_curves(
    vehicle: MacPhersonVehicle, measured: WyCurve, band_hz: tuple[float, float] = LATERAL_BAND_HZ
) -> ReferenceCurves:
    """The vehicle's conditions simulated on the measured curve's platform test (cached)."""
    platform, test = platform_test_of(measured, band_hz)
    return _references(vehicle.model_dump_json(), platform, test)


@lru_cache(maxsize=16)
def _references(vehicle_json: str, platform: PlatformTest, test: StandardTest) -> ReferenceCurves:
    # Keyed on the file's content: a vehicle model holds dicts, so it is not hashable itself.
    vehicle = MacPhersonVehicle.model_validate_json(vehicle_json)
    corners = [
        MacPhersonCorner.from_vehicle(vehicle, c, s)
        for c in CONDITION_NAMES
        for s in REFERENCE_DAMPER_SCALES
    ]
    curves = simulated_curves(corners, platform, test)
    n = len(REFERENCE_DAMPER_SCALES)
    return ReferenceCurves(
        model=vehicle.name,
        curves={c: tuple(curves[i * n : (i + 1) * n]) for i, c in enumerate(CONDITION_NAMES)},
    )


@dataclass(frozen=True)
class Fit:
    """One condition's best fit to the measured curve."""

    condition: str
    damper_scale: float
    chi2: float
    w_y: NDArray[np.float64]  # the fitted reference on the measured cycles in the band


def _fit(
    condition: str, curves: tuple[WyCurve, ...], measured: WyCurve, m: NDArray, sigma: NDArray
) -> Fit:
    f, w = measured.f_hz[m], measured.w_y[m]
    lo, mid, hi = (on_measured(c, measured, f) for c in curves)
    # Quadratic through the three damper multipliers, on a fine grid of multipliers.
    d = REFERENCE_DAMPER_SCALES[1] - REFERENCE_DAMPER_SCALES[0]
    x = (_SCALE_GRID - REFERENCE_DAMPER_SCALES[1])[:, None] / d
    model = mid + 0.5 * (hi - lo) * x + 0.5 * (hi - 2 * mid + lo) * x**2
    chi2 = (((w - model) / sigma) ** 2).sum(axis=1)
    k = int(np.argmin(chi2))
    return Fit(condition, float(_SCALE_GRID[k]), float(chi2[k]), model[k])


def classify(
    measured: WyCurve, refs: ReferenceCurves, band_hz: tuple[float, float] = LATERAL_BAND_HZ
) -> tuple[list[LateralReference], float]:
    """Each condition's fit and probability, and the departure from the sound corner, sigma."""
    m = measured.in_band(band_hz)
    w = measured.w_y[m]
    sigma = measured_sigma(measured, m)
    fits = [_fit(c, curves, measured, m, sigma) for c, curves in refs.curves.items()]
    best = min(fits, key=lambda fit: fit.chi2)
    tau = integrated_autocorrelation((w - best.w_y) / sigma)
    n_defects = len(fits) - 1
    prior = np.array(
        [PRIOR_GOOD if f.condition == "good" else (1 - PRIOR_GOOD) / n_defects for f in fits]
    )
    ll = np.array([-0.5 * fit.chi2 / tau for fit in fits]) + np.log(prior)
    prob = np.exp(ll - ll.max())
    prob /= prob.sum()
    n = int(m.sum())
    good = next(fit for fit in fits if fit.condition == "good")
    best_defect = min((f for f in fits if f.condition != "good"), key=lambda f: f.chi2)
    towards_defect = math.copysign(
        math.sqrt(abs(good.chi2 - best_defect.chi2) / tau), good.chi2 - best_defect.chi2
    )
    departure = max(
        _departure_sigma(measured.f_hz[m], (w - good.w_y) / sigma, tau, band_hz), towards_defect
    )
    out = [
        LateralReference(
            condition=fit.condition,
            probability=float(p),
            damper_scale=fit.damper_scale,
            rms_departure_sigma=math.sqrt(fit.chi2 / n),
            mean_difference_pct=float(np.mean(w / fit.w_y - 1.0) * 100.0),
            f_hz=measured.f_hz[m].tolist(),
            w_y=fit.w_y.tolist(),
        )
        for fit, p in zip(fits, prob, strict=True)
    ]
    return out, departure


def _departure_sigma(f_hz: NDArray, r: NDArray, tau: float, band_hz: tuple[float, float]) -> float:
    """Significance (Gaussian sigmas) of band-averaged normalised residuals `r`."""
    edges = np.arange(band_hz[0], band_hz[1] + DEPARTURE_BIN_HZ, DEPARTURE_BIN_HZ)
    k = np.digitize(f_hz, edges[1:-1])
    counts = np.bincount(k)
    sums = np.bincount(k, weights=r)
    used = counts > 0
    stat = float(np.sum(sums[used] ** 2 / (counts[used] * tau)))
    dof = max(int(used.sum()) - 1, 1)
    return float(norm.isf(max(chi2_dist.sf(stat, dof), 1e-300)))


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
    references = None
    condition = confidence = z = warning = None
    if isinstance(vehicle, MacPhersonVehicle):
        references, z = classify(curve, reference_curves(vehicle, curve, band_hz), band_hz)
        top = max(references, key=lambda r: r.probability)
        condition, confidence = top.condition, top.probability
        if z > WARN_SIGMA:
            warning = (
                f"joint play suspected: W_y departs from the sound corner beyond this "
                f"measurement's scatter ({z:.1f} sigma); most likely {condition} "
                f"({confidence:.0%})"
            )
            notices.append(Notice(code="joint_play_suspected", message=warning))
    elif vehicle is not None:
        notices.append(
            Notice(
                code="lateral_model_unavailable",
                message=f"vehicle model {vehicle.name!r} is a {vehicle.kind} model: comparing "
                "W_y with the joint conditions needs a MacPherson model; curve and level only",
            )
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
        model=vehicle.name if isinstance(vehicle, MacPhersonVehicle) else None,
        condition=condition,
        confidence=confidence,
        departure_from_good_sigma=z,
        warning=warning,
        references=references,
    )
    return result, notices
