"""Physical plausibility of the phase curve and of the test: passivity, contact, run-down."""

from __future__ import annotations

import numpy as np

from backend.diagnostics.curves import SweepCurves
from backend.diagnostics.quality.findings import Finding, plain
from backend.i18n import Msg
from models.phase import PhaseMinimum
from models.vehicle import VehicleModel

# A passive wheel on a plate absorbs energy: 0 <= Phi <= 180 deg. The per-cycle curve is
# smoothed over this many cycles first, and allowed this much beyond for the noise.
SMOOTH_CYCLES = 5
PASSIVITY_MARGIN_DEG = 3.0
# The tyre off the plate for this share of a cycle in the band, with a minimum that the
# cycles no longer define (scattered or below zero): the phase angle has no meaning.
CONTACT_LOSS_FRACTION = 0.15
CONTACT_LOSS_UNCERTAINTY_DEG = 1.5
MAX_RUNDOWN_HZ_PER_S = 3.0  # EGEA SPECSUS2018: at most 3 Hz/s
# A theta1 beyond the settings table by more than this share is an extrapolation.
THETA1_TABLE_TOLERANCE = 0.02


def _smoothed(x: np.ndarray) -> np.ndarray:
    if x.size < SMOOTH_CYCLES:
        return x
    return np.convolve(x, np.ones(SMOOTH_CYCLES) / SMOOTH_CYCLES, mode="valid")


def contact_loss(c: SweepCurves, band_hz: tuple[float, float], minimum: PhaseMinimum) -> Finding:
    """Whether the tyre left the plate so far that Phi_min is not defined."""
    band = c.in_band(band_hz)
    loss = np.where(band, c.contact_loss_fraction, np.nan)
    worst = float(np.nanmax(loss)) if np.isfinite(loss).any() else 0.0
    limit = Msg("{fraction:.0%} of a cycle", fraction=CONTACT_LOSS_FRACTION)
    unc = minimum.uncertainty_deg
    undefined = minimum.phi_min_deg < 0 or unc is None or unc > CONTACT_LOSS_UNCERTAINTY_DEG
    if worst < CONTACT_LOSS_FRACTION or not undefined:
        return Finding.ok(
            "contact",
            plain(worst, 3),
            limit,
            Msg("the tyre stayed on the plate where the phase angle is measured"),
        )
    f_worst = float(c.f_hz[int(np.nanargmax(loss))])
    return Finding.fail(
        "contact_loss",
        plain(worst, 3),
        limit,
        Msg(
            "the tyre left the plate for up to {worst:.0%} of a cycle around {f_hz:.1f} Hz: "
            "the phase angle is not defined there, so no Phi_min is given; damping "
            "insufficient (grade fail) - check the shock absorber",
            worst=worst,
            f_hz=f_worst,
        ),
    )


def passivity(c: SweepCurves, band_hz: tuple[float, float], displacement_ok: bool) -> Finding:
    """Phi(f) from the band's low edge to the top of the sweep within what a passive wheel
    can produce (0 to 180 deg)."""
    phi = _smoothed(c.phi_deg[c.f_hz >= band_hz[0]])
    lo, hi = float(np.min(phi)), float(np.max(phi))
    limit = Msg("0 to 180 deg (+/- {margin:g} deg)", margin=PASSIVITY_MARGIN_DEG)
    out = max(-lo, hi - 180.0)
    if out <= PASSIVITY_MARGIN_DEG:
        return Finding.ok(
            "phase_plausible",
            plain(out, 2),
            limit,
            Msg(
                "the phase angle stays within what a passive wheel produces ({lo:.1f} to "
                "{hi:.1f} deg)",
                lo=lo,
                hi=hi,
            ),
        )
    shifted = np.mod(phi + 180.0, 360.0)
    if displacement_ok and shifted.min() >= -PASSIVITY_MARGIN_DEG and shifted.max() <= 183.0:
        return Finding.fail(
            "force_inverted",
            plain(out, 2),
            limit,
            Msg(
                "re-test: the phase angle runs from {lo:.1f} to {hi:.1f} deg, half a turn from "
                "what a wheel can produce - the force signal looks inverted; check the force "
                "sensor's sign; no grade from this recording",
                lo=lo,
                hi=hi,
            ),
            "unusable",
        )
    return Finding.fail(
        "phase_implausible",
        plain(out, 2),
        limit,
        Msg(
            "re-test: the phase angle runs from {lo:.1f} to {hi:.1f} deg, outside the 0 to 180 "
            "deg a passive wheel on a plate can produce - check the sensors' signs, units and "
            "the stand's force_delay_s; no grade from this recording",
            lo=lo,
            hi=hi,
        ),
        "unusable",
    )


def rundown_slope(slope_hz_per_s: float) -> Finding:
    """The run-down no steeper than EGEA allows (inclusive)."""
    if slope_hz_per_s <= MAX_RUNDOWN_HZ_PER_S:
        return Finding.ok(
            "rundown_slope",
            plain(slope_hz_per_s, 2),
            MAX_RUNDOWN_HZ_PER_S,
            Msg("run-down {slope:.2f} Hz/s (EGEA allows at most 3 Hz/s)", slope=slope_hz_per_s),
        )
    return Finding.fail(
        "rundown_too_steep",
        plain(slope_hz_per_s, 2),
        MAX_RUNDOWN_HZ_PER_S,
        Msg(
            "the run-down falls {slope:.2f} Hz/s, steeper than the 3 Hz/s EGEA allows: the "
            "cycles near the minimum are few and not steady - re-test with a slower run-down",
            slope=slope_hz_per_s,
        ),
    )


def theta1_in_table(vehicle: VehicleModel, theta1: float | None) -> Finding | None:
    """A non-linear theta1 outside the vehicle's settings table is an extrapolation."""
    if theta1 is None:
        return None
    table = [s.theta1 for s in vehicle.damper.settings]
    lo, hi = min(table), max(table)
    limit = Msg("{lo:.3f} to {hi:.3f}", lo=lo, hi=hi)
    if lo * (1 - THETA1_TABLE_TOLERANCE) <= theta1 <= hi * (1 + THETA1_TABLE_TOLERANCE):
        return Finding.ok(
            "theta1_in_table",
            plain(theta1, 3),
            limit,
            Msg("theta1 lies within the settings table"),
        )
    message = (
        Msg(
            "theta1 {theta1:.3f} (non-linear model) lies below the settings table of "
            "{vehicle} ({lo:.3f} to {hi:.3f}): it is extrapolated, treat it as approximate",
            theta1=theta1,
            vehicle=vehicle.name,
            lo=lo,
            hi=hi,
        )
        if theta1 < lo
        else Msg(
            "theta1 {theta1:.3f} (non-linear model) lies above the settings table of "
            "{vehicle} ({lo:.3f} to {hi:.3f}): it is extrapolated, treat it as approximate",
            theta1=theta1,
            vehicle=vehicle.name,
            lo=lo,
            hi=hi,
        )
    )
    return Finding.fail(
        "theta1_extrapolated",
        plain(theta1, 3),
        limit,
        message,
        "note",
    )
