"""The fast part of one wheel's diagnosis: phase minimum, grades, adhesion, theta1, W_y."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import numpy as np

from backend import __version__
from backend.diagnostics import grading
from backend.diagnostics.calibration_cache import curves_for, matched_test
from backend.diagnostics.curves import SweepCurves, eusama_adhesion
from backend.diagnostics.lateral import lateral_result
from backend.diagnostics.prepared import PreparedRecording
from backend.diagnostics.quality import plausibility
from backend.diagnostics.quality.findings import Finding, data_quality, warnings_of
from backend.diagnostics.result import (
    PHASE_FIELDS,
    AnalysisResult,
    Curves,
    EgeaResult,
    LateralResult,
    ModelRef,
    Notice,
    Theta1Estimate,
)
from backend.diagnostics.signals import AnalysisError
from backend.diagnostics.verdict import judged
from backend.i18n import Msg
from models.calibration import REFINE_HALFWIDTH_HZ
from models.phase import DEFAULT_BAND_HZ, PhaseMinimum, find_phi_min
from models.vehicle import Vehicle, VehicleModel
from models.vehicle_kind import kind_of

RIGIDITY_RANGE_N_PER_MM = (160.0, 400.0)


def rundown_slope_hz_per_s(curves: SweepCurves, band_hz: tuple[float, float]) -> float:
    """The run-down's frequency slope in the band, Hz/s (positive while running down)."""
    m = curves.in_band(band_hz)
    if m.sum() < 3:
        m = np.ones_like(curves.f_hz, dtype=bool)
    return float(-np.polyfit(curves.t_s[m], curves.f_hz[m], 1)[0])


def _minimum(curves: SweepCurves, phi: np.ndarray, band: tuple[float, float]) -> PhaseMinimum:
    m = find_phi_min(curves.f_hz, phi, band, REFINE_HALFWIDTH_HZ)
    if m is None:
        raise AnalysisError(
            "band_not_covered",
            Msg(
                "no plate cycle in the band {value:g}-{value2:g} Hz", value=band[0], value2=band[1]
            ),
        )
    return m


def _widened(minimum: PhaseMinimum, findings: Iterable[Finding]) -> PhaseMinimum:
    """The minimum with what unsettled checks add to its uncertainty, in quadrature: its own
    (the cycles' scatter) says nothing of a lag the checks could not confirm."""
    extra = [f.extra_phi_min_uncertainty_deg for f in findings]
    if not any(extra):
        return minimum
    own = minimum.uncertainty_deg or 0.0
    total = float(np.sqrt(own**2 + sum(e**2 for e in extra)))
    return dataclasses.replace(minimum, uncertainty_deg=total)


def _finite_or_none(values: np.ndarray) -> list[float | None]:
    out: list[float | None] = np.asarray(values, dtype=float).tolist()
    for i in np.flatnonzero(~np.isfinite(values)).tolist():
        out[i] = None
    return out


def _curves_model(c: SweepCurves) -> Curves:
    return Curves(
        f_hz=c.f_hz.tolist(),
        phi_deg=c.phi_deg.tolist(),
        phi_uncorrected_deg=c.phi_uncorrected_deg.tolist(),
        dyn_stiffness_n_per_m=c.dyn_stiffness_n_per_m.tolist(),
        f_dz_amplitude_n=c.f_dz_amplitude_n.tolist(),
        harmonic2_rel=c.harmonic2_rel.tolist(),
        harmonic3_rel=c.harmonic3_rel.tolist(),
        f_op_min_n=_finite_or_none(c.f_op_min_n),
        contact_loss_fraction=_finite_or_none(c.contact_loss_fraction),
    )


def theta1_estimates(
    vehicle: VehicleModel,
    prep: PreparedRecording,
    band_hz: tuple[float, float],
    minimum: PhaseMinimum,
) -> Theta1Estimate:
    """theta1 from Phi_min on the vehicle's linear and non-linear curves for this sweep."""
    curves = prep.phase_curves
    test = matched_test(rundown_slope_hz_per_s(curves, band_hz), curves.hold_zeta_amplitude_m)
    lin, nonlin = curves_for(vehicle, band_hz, test)
    tol = 2.0 * (minimum.uncertainty_deg or 0.0)
    phi = minimum.phi_min_deg
    return Theta1Estimate(linear=lin.theta1_at(phi, tol), nonlinear=nonlin.theta1_at(phi, tol))


def analyze_prepared(
    prep: PreparedRecording,
    vehicle: Vehicle | None,
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ,
) -> AnalysisResult:
    """The fast part of the diagnosis: phase minimum, grades, adhesion, rigidity, theta1, W_y.

    A joint-play test (lateral mode) gets W_y and the joint-play classification only.
    """
    sig, rec = prep.signals, prep.recording
    notices = list(prep.notices)
    lateral, lateral_notices = lateral_result(rec, sig.static_load_n, vehicle, sig.force_delay_s)
    if prep.curves is None:
        return _joint_play_result(prep, vehicle, lateral, [*notices, *lateral_notices])
    c = prep.curves
    kind = kind_of(vehicle)
    if kind.corner is not None:
        notices.append(
            Notice(
                code="vertical_model_unavailable",
                message=Msg(
                    "vehicle model {name!r} is a MacPherson front corner: theta1 and the "
                    "friction separation need a quarter-car model",
                    name=kind.corner.name,
                ),
            )
        )
    notices += lateral_notices
    corr = _minimum(c, c.phi_deg, band_hz)
    unc = _minimum(c, c.phi_uncorrected_deg, band_hz)
    if corr.band_edge:
        notices.append(
            Notice(
                code="band_edge_minimum",
                message=Msg(
                    "the smallest phase angle lies on the edge of the search band "
                    "({f_hz:.1f} Hz): the true minimum may be outside {low_hz:g}-{high_hz:g} Hz",
                    f_hz=corr.f_hz,
                    low_hz=band_hz[0],
                    high_hz=band_hz[1],
                ),
            )
        )
    egea_min = find_phi_min(c.f_hz, c.phi_deg, grading.EGEA.band_hz, REFINE_HALFWIDTH_HZ)
    egea_phi = None if egea_min is None else egea_min.phi_min_deg
    egea = EgeaResult(
        source=grading.EGEA.source,
        band_hz=grading.EGEA.band_hz,
        threshold_deg=grading.EGEA.phi_min_threshold_deg,
        phi_min_deg=egea_phi,
        f_hz=None if egea_min is None else egea_min.f_hz,
        passed=egea_phi is not None and grading.EGEA.passes(egea_phi),
    )
    band = c.in_band(band_hz)
    adhesion, k_adh = eusama_adhesion(c, band_hz)
    rfa = float(np.max(c.f_dz_amplitude_n[band]) / sig.static_load_n * 100.0)
    ep_mm = c.hold_zeta_amplitude_m * 1000.0
    rigidity = 0.571 * c.hold_f_dz_amplitude_n / ep_mm + 46.0
    flag = None
    if rigidity < RIGIDITY_RANGE_N_PER_MM[0]:
        flag = "low"
        notices.append(
            Notice(
                code="tyre_rigidity_low",
                message=Msg(
                    "tyre rigidity {rigidity:.0f} N/mm is below 160 N/mm: check for "
                    "under-inflation",
                    rigidity=rigidity,
                ),
            )
        )
    elif rigidity > RIGIDITY_RANGE_N_PER_MM[1]:
        flag = "high"
        notices.append(
            Notice(
                code="tyre_rigidity_high",
                message=Msg(
                    "tyre rigidity {rigidity:.0f} N/mm is above 400 N/mm: check for over-inflation",
                    rigidity=rigidity,
                ),
            )
        )
    grade: grading.Grade | None = grading.grade_phi_min(corr.phi_min_deg)
    quarter_car = kind.quarter_car
    # The channel checks' extra uncertainty is known before theta1, whose tolerance at the
    # curve's top is Phi_min's uncertainty (a Phi_min a lag may have raised is within it).
    # The curve checks come after theta1 and add none; contact loss judges the cycles'
    # own scatter, so it gets the unwidened minimum.
    reported = _widened(corr, prep.findings)
    theta: Theta1Estimate | None = (
        theta1_estimates(quarter_car, prep, band_hz, reported)
        if quarter_car is not None
        else Theta1Estimate(linear=None, nonlinear=None)
    )
    slope = rundown_slope_hz_per_s(c, band_hz)
    findings = [*prep.findings, *_curve_findings(prep, quarter_car, band_hz, corr, slope, theta)]
    quality = data_quality(findings)
    notices += warnings_of(findings)
    phi_min: PhaseMinimum | None = reported
    phi_min_m: PhaseMinimum | None = unc
    egea_out: EgeaResult | None = egea
    if quality.status == "unusable":
        grade, theta, egea_out = None, None, None
    elif any(f.code == "contact_loss" for f in findings):
        # No phase minimum where the tyre leaves the plate; the wheel fails all the same.
        grade, theta, phi_min, phi_min_m = "fail", None, None, None
        egea_out = egea.model_copy(update={"phi_min_deg": None, "f_hz": None, "passed": False})
    result = AnalysisResult(
        wheel=rec.meta.wheel,
        simulated=rec.meta.simulated,
        phi_min_deg=None if phi_min is None else phi_min.phi_min_deg,
        phi_min_uncertainty_deg=None if phi_min is None else phi_min.uncertainty_deg,
        f_at_phi_min_hz=None if phi_min is None else phi_min.f_hz,
        phi_min_uncorrected_deg=None if phi_min_m is None else phi_min_m.phi_min_deg,
        f_at_phi_min_uncorrected_hz=None if phi_min_m is None else phi_min_m.f_hz,
        band_hz=band_hz,
        band_edge_minimum=None if phi_min is None else phi_min.band_edge,
        grade=grade,
        grade_words=None if grade is None else grading.GRADE_WORDS[grade],
        grade_scheme=grading.PHASE_SCHEME_SOURCE,
        egea_pass=None if egea_out is None else egea_out.passed,
        egea=egea_out,
        eusama_adhesion_pct=adhesion,
        f_at_eusama_min_hz=float(c.f_hz[k_adh]),
        rfa_max_pct=rfa,
        tyre_rigidity_n_per_mm=float(rigidity),
        tyre_rigidity_flag=flag,
        model=ModelRef(name=None if vehicle is None else vehicle.name, identified=False),
        theta1_estimate=theta,
        friction=None,
        lateral=lateral,
        warnings=notices,
        data_quality=quality,
        curve=_curves_model(c),
        static_load_n=sig.static_load_n,
        plate_mass_kg=sig.plate_mass_kg,
        acceleration_source=sig.acceleration_source,  # type: ignore[arg-type]
        static_load_source=sig.static_source,  # type: ignore[arg-type]
        force_delay_s=sig.force_delay_s,
        rundown_slope_hz_per_s=slope,
        sample_rate_hz=sig.sample_rate_hz,
        duration_s=rec.duration_s,
        code_version=__version__,
    )
    return judged(result)


def _curve_findings(
    prep: PreparedRecording,
    quarter_car: VehicleModel | None,
    band_hz: tuple[float, float],
    minimum: PhaseMinimum,
    slope_hz_per_s: float,
    theta: Theta1Estimate | None,
) -> list[Finding]:
    """The checks on the run-down curves: contact, passivity, run-down rate, theta1."""
    c = prep.phase_curves
    contact = plausibility.contact_loss(c, band_hz, minimum)
    out = [contact, plausibility.rundown_slope(slope_hz_per_s)]
    if contact.passed:
        # Where the tyre leaves the plate the phase has no meaning to judge.
        displacement_ok = all(f.passed for f in prep.findings if f.code.startswith("displ"))
        out.append(plausibility.passivity(c, band_hz, displacement_ok))
    if quarter_car is not None and theta is not None:
        table = plausibility.theta1_in_table(quarter_car, theta.nonlinear)
        if table is not None:
            out.append(table)
    return out


def _joint_play_result(
    prep: PreparedRecording,
    vehicle: Vehicle | None,
    lateral: LateralResult | None,
    notices: list[Notice],
) -> AnalysisResult:
    """A lateral-mode recording's diagnosis: W_y and joint play; no phase-angle part."""
    sig, rec = prep.signals, prep.recording
    if lateral is None:
        raise AnalysisError(
            "no_lateral_channel",
            Msg(
                "a lateral-mode recording needs the lateral_force_N channel: the "
                "joint-play test divides the lateral force by the static load"
            ),
        )
    result = AnalysisResult(
        test_kind="joint_play",
        **dict.fromkeys(PHASE_FIELDS),  # the phase-angle diagnosis does not apply: null
        wheel=rec.meta.wheel,
        simulated=rec.meta.simulated,
        model=ModelRef(name=None if vehicle is None else vehicle.name, identified=False),
        lateral=lateral,
        warnings=notices,
        static_load_n=sig.static_load_n,
        plate_mass_kg=sig.plate_mass_kg,
        static_load_source=sig.static_source,  # type: ignore[arg-type]
        force_delay_s=sig.force_delay_s,
        sample_rate_hz=sig.sample_rate_hz,
        duration_s=rec.duration_s,
        code_version=__version__,
    )
    return judged(result)
