"""The lateral discrepancy workflow: a MacPherson corner model against W_y recordings.

A plug-in of the discrepancy engine (selection.py, engine.py): the selection's rules,
the verdict and the result are the engine's; the corner model is fitted by corner_fit.py.

For a MacPherson vehicle (models/macpherson.py) and multi-purpose platform recordings
with a lateral force channel (domain.md section 9), the workflow asks the same three
questions as the vertical one (workflow.py), on the lateral index W_y(f):

1. Where. Each recording's W_y per run-down cycle (lateral.w_y_curve) is compared in
   `LATERAL_BAND_HZ` with the base model, the vehicle's `good` condition, simulated on
   the recording's own platform test (lateral.platform_test_of: mode, amplitudes,
   lateral direction, run-down slope) and taken through the same recording and
   extraction. The strut damper multiplier is free per recording (a nuisance parameter,
   as in lateral.py: the damper's condition is not known). Residuals (model - measured)
   are divided by the measured per-cycle scatter (lateral.measured_sigma). Regions where
   they exceed the noise are found with the vertical workflow's bins and thresholds
   (where.curve_regions).
2. Name. The candidate `joint_backlash` is a clearance at one joint, with its gap (mm)
   and the coefficient of restitution of the impact of its mating parts fitted. Each of
   the three joints of the model is one trial: the ball joint (lateral play, arm to
   knuckle), the arm bushes (lateral play, arm to body) and the top mount (vertical play
   of the damper rod). Every trial is fitted to convergence (bounded least squares,
   scipy.optimize.least_squares; all recordings jointly, a damper multiplier per
   recording; the simulations of one recording in one parallel batch, platform.run_many)
   and scored by BIC against the current model with the current model's residual
   autocorrelation time (estimator.bic); the best trial is named when it improves BIC by
   more than selection.MARGIN (selection.forward_selection). Rounds repeat on the
   remaining joints until the residuals are at the noise level
   (selection.NOISE_VARIANCE_MAX and no residual region) or no trial passes. Two
   things W_y cannot resolve are said, not hidden:
   - play at the ball joint and at the arm bushes act in series along the light arm and
     give nearly the same curves; trials within `ALIAS_MARGIN` of the best are aliases,
     the first in inspection order (`JOINTS`) is named and the others are listed with it
     ("check both");
   - the restitution barely changes W_y; it has a weak Gaussian prior at the joint's
     material pair's value (`RESTITUTION_PRIOR_SD`), so that an undetermined value stays
     at the vehicle file's instead of a bound, and is reported as undetermined when its
     posterior sigma is near the prior's. The prior is not part of chi^2, the gap or BIC.
3. Add and show. Gap before and after (the vertical workflow's definition, on W_y), the
   fitted gap and restitution with 1-sigma uncertainties (Jacobian at the solution,
   inflated by the residual variance and the autocorrelation time:
   stats.inflated_sigma), the curves of measurement, base and enlarged model, and the
   enlarged model saved as a macpherson-front vehicle file whose `good` condition carries
   the fitted play (model_file.enlarged_macpherson).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from backend.diagnostics.discrepancy.corner_fit import (
    BASE_CONDITION,
    NUISANCE_PARAMETERS,
    LateralFit,
    LateralInput,
    Simulator,
    Target,
    params_of,
)
from backend.diagnostics.discrepancy.engine import Named, Wording, round_sig, rounded_list, run
from backend.diagnostics.discrepancy.model_file import enlarged_macpherson
from backend.diagnostics.discrepancy.result import (
    BaseRef,
    Criterion,
    CurveSet,
    DiscrepancyResult,
    FeatureGap,
)
from backend.diagnostics.discrepancy.selection import (
    MARGIN,
    NOISE_VARIANCE_MAX,
    FractionFn,
    MessageFn,
    Selection,
)
from backend.diagnostics.discrepancy.where import Region
from backend.diagnostics.lateral import LATERAL_BAND_HZ
from backend.i18n import N_, Msg
from models.recording import recording_sha256
from models.vehicle import MacPhersonVehicle

CANDIDATE = "joint_backlash"
JOINTS = ("ball_joint", "bush", "top_mount")
JOINT_NAMES = {"ball_joint": "ball joint", "bush": "arm bushes", "top_mount": "strut top mount"}
# Play at a joint (at two, of aliases) in the verdict's sentence.
PLAY_AT = {
    "ball_joint": N_("play at the ball joint"),
    "bush": N_("play at the arm bushes"),
    "top_mount": N_("play at the strut top mount"),
}
PLAY_AT_EITHER = {
    ("ball_joint", "bush"): N_("play at the ball joint or the arm bushes"),
    ("ball_joint", "top_mount"): N_("play at the ball joint or the strut top mount"),
    ("bush", "ball_joint"): N_("play at the arm bushes or the ball joint"),
    ("bush", "top_mount"): N_("play at the arm bushes or the strut top mount"),
    ("top_mount", "ball_joint"): N_("play at the strut top mount or the ball joint"),
    ("top_mount", "bush"): N_("play at the strut top mount or the arm bushes"),
}
START_DAMPER_SCALES = (0.7, 1.0, 1.4)  # the base fit's first batch, per recording
# Trials within this BIC of the best are aliases: "positive" but not "strong" evidence
# between them (Kass and Raftery 1995). Lateral play at the ball joint and at the arm
# bushes act in series along the light arm (2.5 kg against the 27 kg hub): their W_y
# curves differ by a noise-free chi^2 of 1-8 in every platform mode. Of aliases, the
# joint first in `JOINTS` is named (the inspection order: ball joint, bushes, top mount)
# and the others are listed with it.
ALIAS_MARGIN = 6.0
GAP_DEFINITION = (
    "sqrt(max(chi2 - chi2_noise, 0) / n): the RMS of the normalised residuals (model - "
    "measured lateral index W_y, over the measured per-cycle scatter) beyond the noise, "
    "over the run-down cycles in {lo:g}-{hi:g} Hz of all recordings; chi2_noise = n is its "
    "value at the noise level (one per residual). 0 means at the noise level. Same cycles "
    "and scatter before and after, so the two are comparable."
)
CRITERION_DEFINITION = (
    "BIC = chi2 / tau + k ln(n / tau): chi2 the sum of squared normalised W_y residuals, n "
    "their number, k the free parameters (a strut damper multiplier per recording, gap and "
    "restitution per joint with play), tau the integrated autocorrelation time of the "
    "current model's residuals, shared by the trials of a round. joint_backlash is tried at "
    "each joint; the best trial is named when BIC drops by more than {margin:g} (very "
    "strong evidence); selection stops when no trial does or when the residuals are at the "
    "noise level (normalised variance at most {var:g} and no residual region)."
)

UNDETERMINED_NOTE = N_(
    "the W_y curves barely depend on it: the value is its prior's (the joint's material "
    "pair) within the prior's spread"
)
PARAMETER_UNITS = {
    **{name: "1" for name in NUISANCE_PARAMETERS},
    **{key: unit for j in JOINTS for key, unit in zip(params_of(j), ("mm", "1"), strict=True)},
}


class LateralWorkflow:
    """The engine's plug-in for a MacPherson corner: play at one more joint per round."""

    alias_margin = ALIAS_MARGIN
    drop_redundant = False  # contributions only: a joint named stays named
    units = PARAMETER_UNITS
    base_label = "good condition, damper multipliers"

    def __init__(self, vehicle: MacPhersonVehicle, sim: Simulator, band_hz: tuple[float, float]):
        self.vehicle, self.sim, self.band_hz = vehicle, sim, band_hz

    def base(self, say: MessageFn) -> LateralFit:
        """The good condition fitted from each of `START_DAMPER_SCALES`' start vectors."""
        n = len(self.sim.targets)
        ones = np.ones(len(NUISANCE_PARAMETERS))
        starts = [np.r_[np.full(n, s), ones] for s in START_DAMPER_SCALES]
        return LateralFit(self.sim).fit(starts, say, "base model")

    def added(self, fit: LateralFit) -> tuple[str, ...]:
        """The joints with play, in the order named."""
        return fit.joints

    def remaining(self, fit: LateralFit) -> list[str]:
        """The joints without play, in inspection order (`JOINTS`)."""
        return [j for j in JOINTS if j not in fit.joints]

    def label(self, candidate: str) -> str:
        """joint_backlash at the joint, in words."""
        return f"{CANDIDATE} at the {JOINT_NAMES[candidate]}"

    def trial(self, current: LateralFit, candidate: str, say: MessageFn, label: str) -> LateralFit:
        """Play at one more joint, fitted from the current values and each gap start."""
        return LateralFit(self.sim, (*current.joints, candidate)).fit(
            current.starts_with(candidate), say, label
        )

    def refine(self, screened: LateralFit, candidate: str, say: MessageFn) -> LateralFit:
        """The trial itself: every trial is fitted to convergence, none is only screened."""
        return screened

    def without(self, current: LateralFit, candidate: str, say: MessageFn) -> LateralFit:
        """The current model refitted without the play at one joint."""
        keep = [k for k, j in enumerate(current.joints) if j != candidate]
        n = current.n_fixed
        x = np.r_[current.x_[:n], *[current.x_[n + 2 * k :][:2] for k in keep]]
        rest = tuple(current.joints[k] for k in keep)
        return LateralFit(self.sim, rest).fit([x], say, f"without {candidate}")

    def refit(self, fit: LateralFit, say: MessageFn) -> LateralFit:
        """The fit itself: it ran to convergence (and no backward pass drops a joint)."""
        return fit

    def regions(self, fit: LateralFit) -> list[Region]:
        """The fit's W_y residual regions in the band."""
        return fit.regions(self.band_hz)

    def named(self, candidate: str) -> Named:
        """joint_backlash with its joint."""
        return Named(CANDIDATE, "structural", candidate)

    def own(self, candidate: str, values: dict[str, float]) -> dict[str, float]:
        """The joint's gap (mm) and restitution."""
        return {k: round_sig(values[k]) for k in params_of(candidate)}

    def words(self, selection: Selection[str, LateralFit]) -> Wording:
        """Each joint named, with its aliases (`ALIAS_MARGIN`): "check both"."""
        words: list[Msg | str] = []
        for s in selection.steps:
            values = {"play": Msg(PLAY_AT[s.chosen.candidate]), "effect": CANDIDATE}
            if not s.aliases:
                words.append(Msg("{play} ({effect})", **values))
                continue
            also = Msg(PLAY_AT[s.aliases[0]])
            if len(s.aliases) > 1:
                also = Msg(PLAY_AT_EITHER[tuple(s.aliases[:2])])
            words.append(
                Msg(
                    "{play} ({effect}; {also} fits about as well: W_y cannot tell them apart, "
                    "check both)",
                    also=also,
                    **values,
                )
            )
        return Wording(missing=words)

    def notes(self, fit: LateralFit) -> dict[str, str]:
        """The restitutions the recordings barely determine (their prior's value)."""
        return {k: UNDETERMINED_NOTE for k in fit.undetermined()}

    def enlarged(self, fit: LateralFit, name: str, sources: list[str]) -> MacPhersonVehicle:
        """The vehicle file whose good condition carries the fitted play."""
        p = fit.params_
        play = {j: (p[params_of(j)[0]] * 1e-3, p[params_of(j)[1]]) for j in fit.joints}
        joints = ", ".join(f"{CANDIDATE} at the {JOINT_NAMES[j]}" for j in fit.joints)
        desc = f"{self.vehicle.name} (good condition) with {joints} added by the discrepancy "
        desc += "workflow"
        return enlarged_macpherson(self.vehicle, name, play, sources, desc)

    def details(self, selection: Selection[str, LateralFit]) -> dict[str, Any]:
        """The W_y gap and curves, the band, the base condition and the criterion."""
        base, final = selection.base, selection.final
        lo, hi = self.band_hz
        return {
            "workflow": "lateral",
            "band_hz": self.band_hz,
            "base": BaseRef(model="macpherson", effects=[], without=[], condition=BASE_CONDITION),
            "gap_definition": GAP_DEFINITION.format(lo=lo, hi=hi),
            "named_joints": list(final.joints),
            "features": [
                FeatureGap(
                    feature="w_y",
                    label="lateral index W_y",
                    gap_before=round_sig(base.gap()),
                    gap_after=round_sig(final.gap()),
                    variance_before=round_sig(base.variance_),
                    variance_after=round_sig(final.variance_),
                )
            ],
            "theta1": {},
            "curves": {
                "w_y": [
                    CurveSet(
                        recording=t.label,
                        f_hz=rounded_list(t.f_hz),
                        measured=rounded_list(t.w_y),
                        base=rounded_list(t.model(cb)),
                        enlarged=rounded_list(t.model(ce)),
                    )
                    for t, cb, ce in zip(self.sim.targets, base.curves_, final.curves_, strict=True)
                ]
            },
            "scalars": {},
            "criterion": Criterion(
                margin=MARGIN,
                definition=CRITERION_DEFINITION.format(margin=MARGIN, var=NOISE_VARIANCE_MAX),
            ),
            "evaluations": self.sim.n_evaluations,
        }


def run_lateral_discrepancy(
    recordings: Sequence[tuple[str, LateralInput]],
    vehicle: MacPhersonVehicle,
    save_as: str | None = None,
    models_dir: Path | None = None,
    progress: FractionFn | None = None,
    band_hz: tuple[float, float] = LATERAL_BAND_HZ,
) -> DiscrepancyResult:
    """Compare W_y recordings with a MacPherson corner model; name joint play it misses.

    Parameters
    ----------
    recordings : sequence of (str, LateralInput)
        A label (file name, measurement id) and the recording with its static load, all
        of one corner of `vehicle`.
    vehicle : MacPhersonVehicle
        The corner model; its `good` condition is the base model.
    save_as, models_dir : str and Path, optional
        The enlarged model's vehicle file name and its directory (saved with both).
    progress : callable, optional
        Receives (fraction 0..1, message).
    band_hz : (float, float)
        The frequency band compared, Hz.

    Returns
    -------
    DiscrepancyResult
        `workflow == "lateral"`: W_y residual regions of the base model, gap before and
        after (dimensionless, units of the measured scatter), the named joint with its
        fitted gap (mm) and restitution (dimensionless) and their 1-sigma uncertainties,
        the W_y curves (measured, base, enlarged) and the saved model.

    Raises
    ------
    AnalysisError
        A recording without a lateral channel or without enough cycles in the band.
    """
    t0 = time.perf_counter()
    say = progress or (lambda _f, _m: None)
    labels = [label for label, _ in recordings]
    say(0.01, f"extracting W_y of {len(recordings)} recording(s)")
    targets = [Target.of(label, inp, band_hz) for label, inp in recordings]
    plugin = LateralWorkflow(vehicle, Simulator(vehicle, targets), band_hz)
    shas = [f"sha256:{recording_sha256(inp.recording)}" for _, inp in recordings]
    return run(plugin, vehicle.name, labels, shas, save_as, models_dir, say, t0)
