"""The force channel's lag against the displacement: the estimate, the check's finding.

With a vehicle model the lag is fitted together with the car's tyre, unsprung mass and
damping (`stand_fit.estimate_stand`). Without a model only a lag that pushes Phi out of
0-180 deg (a wheel that gives energy to the plate) is identifiable: at the top of the
sweep the plate's inertia nearly cancels the tyre force in the measured force, so a lag
there moves the corrected Phi far.

With a model, a lag beyond max(0.3 ms, 2 sigma) but within 3 sigma is unconfirmed: a
tyre stiffer than the model's moves the estimate as far (up to 0.45 ms on the corpus), so
it is neither corrected nor said to agree; its effect on Phi_min widens the stated
uncertainty instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.curves import SweepCurves
from backend.diagnostics.quality.findings import Finding, Severity, plain
from backend.i18n import Msg
from models.phase import DEFAULT_BAND_HZ

LOW_HZ = 4.0
# Candidate lags of the passivity check (every COARSE_EVERY-th is tried).
LAG_GRID_S = np.arange(-4.0e-3, 4.0001e-3, 0.1e-3)
COARSE_EVERY = 4
DELAY_FLAG_MIN_S = 0.3e-3  # the max(0.3 ms, 3 sigma)
DELAY_CORRECT_MAX_SIGMA_S = 0.25e-3  # good enough to correct: 1 sigma at most 0.25 ms
# Below 3 sigma a lag is unconfirmed from 2 sigma on: clean recordings of cars like their
# model gave estimates up to 0.27 ms at 1 sigma 0.18-0.22 ms, 0.5 ms lags 0.51-0.52 ms.
UNCONFIRMED_SIGMAS = 2.0
PASSIVE_MARGIN_DEG = 3.0
SMOOTH_CYCLES = 5


# What a lag estimate was judged against: the car's vehicle model, the class template
# (no model: flagged, never corrected) or passivity alone (Phi beyond 0-180 deg).
Basis = Literal["model", "template", "passivity"]


@dataclass(frozen=True)
class DelayEstimate:
    """A residual force-channel lag, s, beyond the delay already removed, with 1 sigma."""

    lag_s: float
    sigma_s: float
    basis: Basis

    @property
    def suspected(self) -> bool:
        return abs(self.lag_s) > max(DELAY_FLAG_MIN_S, 3.0 * self.sigma_s)

    @property
    def unconfirmed(self) -> bool:
        """A model-based lag beyond max(DELAY_FLAG_MIN_S, 2 sigma) yet within 3 sigma: a lag
        or a car unlike its model (a stiffer tyre), which this estimate cannot tell apart."""
        beyond = abs(self.lag_s) > max(DELAY_FLAG_MIN_S, UNCONFIRMED_SIGMAS * self.sigma_s)
        return self.basis == "model" and beyond and not self.suspected

    @property
    def correctable(self) -> bool:
        return (
            self.basis == "model" and self.suspected and self.sigma_s <= DELAY_CORRECT_MAX_SIGMA_S
        )


def _phi_rows(ratio: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Phi (deg) of each row of F_dz/zeta ratios ordered by falling frequency."""
    phi = np.unwrap(np.angle(ratio), axis=-1)
    phi -= 2 * np.pi * np.round(phi[..., :1] / (2 * np.pi))
    return 180.0 - np.degrees(phi)


def _smoothed_rows(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Running mean over SMOOTH_CYCLES cycles along each row."""
    if x.shape[-1] < SMOOTH_CYCLES:
        return x
    c = np.cumsum(np.pad(x, ((0, 0), (1, 0))), axis=-1)
    return (c[:, SMOOTH_CYCLES:] - c[:, :-SMOOTH_CYCLES]) / SMOOTH_CYCLES


def _phi_with_lags(
    c: SweepCurves, sel: NDArray[np.bool_], lags_s: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Phi(f) of the selected cycles with each candidate lag removed from the force.

    The force sensor measures F_md (tyre force plus plate inertia): a lag d turns its
    ratio into R_md e^{-i omega d}, so the corrected ratio for a lag d is
    R_md e^{i omega d} - (R_md - R_dz), the plate-inertia term taken unchanged.
    """
    w = 2 * np.pi * c.f_hz[sel]
    r_md, inertia = c.ratio_md[sel], c.ratio_md[sel] - c.ratio_dz[sel]
    return _phi_rows(r_md[None, :] * np.exp(1j * w[None, :] * lags_s[:, None]) - inertia)


def phi_min_shift_deg(
    c: SweepCurves, lag_s: float, band_hz: tuple[float, float] = DEFAULT_BAND_HZ
) -> float:
    """How far Phi_min falls, deg, when `lag_s` is removed from the force: what an unconfirmed
    lag may add to the measured Phi_min.

    The smoothed minima in the band with the lag kept and removed: cheap (two rows of the
    band's cycles), and close to the refined minimum's change, as both rows carry the same
    smoothing.
    """
    sel = c.in_band(band_hz) & np.isfinite(c.ratio_md) & np.isfinite(c.ratio_dz)
    if sel.sum() < SMOOTH_CYCLES:
        return 0.0
    phi = _smoothed_rows(_phi_with_lags(c, sel, np.array([0.0, lag_s])))
    return float(phi[0].min() - phi[1].min())


def estimate_from_passivity(c: SweepCurves) -> DelayEstimate | None:
    """Without a model: the smallest lag that brings Phi(f) back within 0-180 deg.

    None while the curve is passive already (then no lag is identifiable), or when no
    candidate lag makes it passive (then it is no lag).
    """
    sel = c.f_hz >= LOW_HZ
    if sel.sum() < 2 * SMOOTH_CYCLES:
        return None
    phi = _smoothed_rows(_phi_with_lags(c, sel, LAG_GRID_S[::COARSE_EVERY]))
    passive = (phi.min(axis=1) >= -PASSIVE_MARGIN_DEG) & (
        phi.max(axis=1) <= 180.0 + PASSIVE_MARGIN_DEG
    )
    lags = LAG_GRID_S[::COARSE_EVERY]
    zero = int(np.argmin(np.abs(lags)))
    if passive[zero] or not passive.any():
        return None
    candidates = np.nonzero(passive)[0]
    k = int(candidates[np.argmin(np.abs(lags[candidates]))])
    lag = float(lags[k])
    return DelayEstimate(lag, abs(lag) / 3.0, basis="passivity")


def delay_finding(
    est: DelayEstimate | None,
    assumed_s: float,
    corrected: bool,
    source: Msg | str,
    curves: SweepCurves,
    from_self_test: bool,
) -> Finding:
    """The channel-delay check as a finding: passed, unconfirmed, suspected, or corrected.

    An unconfirmed lag (`DelayEstimate.unconfirmed`) against a delay from the stand's
    self-test passes: the self-test is trusted unless the recording disagrees beyond 3
    sigma. Against the file's delay or none it is a doubtful finding, not corrected, that
    adds the Phi_min shift it would make to Phi_min's uncertainty.
    """
    limit = Msg("max(0.3 ms, 3 sigma of the estimate)")
    if est is not None and est.unconfirmed and not from_self_test:
        return _unconfirmed_finding(est, assumed_s, source, curves)
    if est is None or not est.suspected:
        value = None if est is None else plain(est.lag_s * 1e3, 2)
        return Finding.ok(
            "channel_delay",
            value,
            limit,
            Msg(
                "the force channel's timing agrees with the {source} ({removed_ms:.2f} ms removed)",
                source=source,
                removed_ms=assumed_s * 1e3,
            ),
        )
    lag_ms, stated_ms = est.lag_s * 1e3, assumed_s * 1e3
    about = _about(est, assumed_s, source)
    if est.basis == "passivity":
        message = Msg(
            "re-test: the force signal lags the plate by at least {lag_ms:.1f} ms more than "
            "the {stated_ms:.2f} ms of the {source} (the phase angle leaves 0-180 deg, which "
            "no wheel can produce) - run the stand self-test; no grade from this recording",
            lag_ms=lag_ms,
            stated_ms=stated_ms,
            source=source,
        )
    elif corrected:
        message = Msg(
            "the force signal lags the plate by {about}: the analysis removed the estimated "
            "lag - run the stand self-test to confirm",
            about=about,
        )
    elif est.basis == "template":
        message = Msg(
            "re-test: the force signal lags the plate by {about} (judged against a typical "
            "car of its class: it has no vehicle model) - run the stand self-test; the phase "
            "angle may be off by several degrees",
            about=about,
        )
    else:
        message = Msg(
            "re-test: the force signal lags the plate by {about} - run the stand self-test; "
            "the phase angle may be off by several degrees",
            about=about,
        )
    severity: Severity = "unusable" if est.basis == "passivity" else "doubtful"
    return Finding.fail("channel_delay_suspected", plain(lag_ms, 2), limit, message, severity)


def _about(est: DelayEstimate, assumed_s: float, source: Msg | str) -> Msg:
    """The estimated total delay with its 1 sigma against the stated one, in words."""
    stated_ms = assumed_s * 1e3
    return Msg(
        "about {total_ms:.1f} ms (+/- {sigma_ms:.1f} ms), not the {stated_ms:.2f} ms of the "
        "{source}",
        total_ms=stated_ms + est.lag_s * 1e3,
        sigma_ms=est.sigma_s * 1e3,
        stated_ms=stated_ms,
        source=source,
    )


def _unconfirmed_finding(
    est: DelayEstimate, assumed_s: float, source: Msg | str, curves: SweepCurves
) -> Finding:
    """A lag the model-based estimate sees but cannot confirm: check, with the Phi_min shift
    it would make as the result's extra uncertainty."""
    shift_deg = phi_min_shift_deg(curves, est.lag_s)
    words: dict[str, object] = {
        "about": _about(est, assumed_s, source),
        "shift_deg": abs(shift_deg),
    }
    # The lag and a tyre unlike the model's look the same here: both are named, so the
    # technician checks the one (tyre size, pressure) while the self-test settles the other.
    if shift_deg >= 0:
        message = Msg(
            "check: the force signal may lag the plate by {about}, or the tyre differs from "
            "the vehicle model's (size, pressure) - this recording cannot tell them apart; "
            "if it is a lag, the phase angle is about {shift_deg:.1f} deg too high - run the "
            "stand self-test and re-test",
            **words,
        )
    else:
        message = Msg(
            "check: the force signal may lag the plate by {about}, or the tyre differs from "
            "the vehicle model's (size, pressure) - this recording cannot tell them apart; "
            "if it is a lag, the phase angle is about {shift_deg:.1f} deg too low - run the "
            "stand self-test and re-test",
            **words,
        )
    return Finding.fail(
        "channel_delay_suspected",
        plain(est.lag_s * 1e3, 2),
        Msg("max(0.3 ms, 2 sigma of the estimate); beyond 3 sigma a lag is confirmed"),
        message,
        "doubtful",
        extra_phi_min_uncertainty_deg=abs(shift_deg),
    )
