"""The discrepancy workflow: where the base model misses, what is missing, the enlarged model."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from backend.diagnostics.discrepancy.candidates import (
    STRUCTURAL_EFFECTS,
    Candidate,
    Structure,
)
from backend.diagnostics.discrepancy.estimator import JointFit, RunData
from backend.diagnostics.discrepancy.features import (
    CURVE_FEATURES,
    FEATURES,
    SCALAR_FEATURES,
    display_values,
    scalar_values,
)
from backend.diagnostics.discrepancy.model_file import (
    ModelFileError,
    enlarged_vehicle,
    save_vehicle,
)
from backend.diagnostics.discrepancy.result import (
    BaseRef,
    CandidateTrial,
    Contribution,
    Criterion,
    CurveSet,
    DiscrepancyResult,
    FeatureGap,
    FittedParameter,
    ScalarSet,
    Step,
    WhereItem,
)
from backend.diagnostics.discrepancy.selection import (
    MARGIN,
    Trial,
    forward_selection,
)
from backend.diagnostics.discrepancy.where import Region, localise
from backend.diagnostics.prepared import PreparedRecording
from models.effects import Effect
from models.quarter_car import ModelKind, effects_for
from models.recording import recording_sha256
from models.vehicle import VehicleModel

FractionFn = Callable[[float, str], None]

GAP_DEFINITION = (
    "sqrt(max(chi2 - chi2_noise, 0) / n): the RMS of the weighted normalised residuals "
    "(model - measured, over the measured scatter) beyond the noise, over all features, "
    "cycles in 3-20 Hz and recordings; chi2_noise is its value at the noise level (one per "
    "residual; for the contact-loss fraction one per cycle in which the measured tyre left "
    "the plate). 0 means at the noise level. Same features, scatter and weights before and "
    "after, so the two are comparable."
)
CRITERION_DEFINITION = (
    "BIC = chi2 / tau + k ln(n / tau): chi2 the weighted sum of squared normalised "
    "residuals, n their weighted number, k the free parameters (a damper scale per "
    "recording and the named effects' parameters), tau the integrated autocorrelation time "
    "of the current model's residuals, shared by all candidates of a round (n / tau "
    f"independent residuals). A candidate is named when BIC drops by more than {MARGIN:g} "
    "(very strong evidence); selection stops when none does or when the residuals are at "
    "the noise level (normalised variance at most 1.5 and no residual region); a backward "
    f"pass then drops a named effect whose removal raises BIC by no more than {MARGIN:g}."
)
PARAMETER_UNITS = {"ats1_n": "N", "k2_scale": "-", "m1_kg": "kg", "m2_kg": "kg", "m3_kg": "kg"}


def base_structure(
    vehicle: VehicleModel, model: ModelKind, without: Sequence[str] = ()
) -> Structure:
    """The base model: a model kind's effects less `without` (structural effects only)."""
    unknown = [w for w in without if w not in {e.value for e in STRUCTURAL_EFFECTS}]
    if unknown:
        known = ", ".join(sorted(e.value for e in STRUCTURAL_EFFECTS))
        raise ValueError(f"cannot switch off {', '.join(unknown)}: --without takes {known}")
    return Structure(vehicle, effects_for(model, frozenset(Effect(w) for w in without)))


def round_sig(x: float) -> float:
    """x to 6 significant digits (the result's JSON precision)."""
    return float(f"{x:.6g}")


def _finite(x: float) -> float | None:
    return round_sig(x) if math.isfinite(x) else None


def rounded_list(values: np.ndarray) -> list[float]:
    """Each value to 6 significant digits."""
    return [round_sig(v) for v in values]


def where_items(regions: list[Region]) -> list[WhereItem]:
    """Residual regions as result items (rounded)."""
    return [
        WhereItem(
            feature=r.feature,
            f_lo_hz=r.f_lo_hz,
            f_hi_hz=r.f_hi_hz,
            difference=round_sig(r.difference),
            unit=r.unit,
            significance=round_sig(r.significance),
            measured=round_sig(r.measured),
            model=round_sig(r.model),
            message=r.message,
        )
        for r in regions
    ]


def _curves(
    data: RunData, labels: list[str], base: JointFit, final: JointFit
) -> tuple[dict[str, list[CurveSet]], dict[str, list[ScalarSet]]]:
    curves: dict[str, list[CurveSet]] = {name: [] for name in CURVE_FEATURES}
    scalars: dict[str, list[ScalarSet]] = {name: [] for name in SCALAR_FEATURES}
    for label, t, cb, ce in zip(
        labels, data.targets, base.predict(data), final.predict(data), strict=True
    ):
        meas = display_values(t.values)
        base_v = None if cb is None else display_values(t.on_target(cb))
        final_v = None if ce is None else display_values(t.on_target(ce))
        for name in CURVE_FEATURES:
            curves[name].append(
                CurveSet(
                    recording=label,
                    f_hz=rounded_list(t.f_hz),
                    measured=rounded_list(meas[name]),
                    base=None if base_v is None else rounded_list(base_v[name]),
                    enlarged=None if final_v is None else rounded_list(final_v[name]),
                )
            )
        sb = scalar_values(cb) if cb is not None else {}
        se = scalar_values(ce) if ce is not None else {}
        for name in SCALAR_FEATURES:
            scalars[name].append(
                ScalarSet(
                    recording=label,
                    measured=round_sig(t.scalars[name]),
                    base=_finite(sb.get(name, math.nan)),
                    enlarged=_finite(se.get(name, math.nan)),
                )
            )
    return curves, scalars


def _own(candidate: Candidate, values: dict[str, float]) -> dict[str, float]:
    """The candidate's own parameter of a fit's values (empty for parameter-free ones)."""
    name = candidate.parameter_name
    return {} if name is None else {name: round_sig(values[name])}


def verdict(gap: float, at_noise_level: bool, named: list[str]) -> tuple[str, str]:
    """The verdict and its sentence from the final gap, the noise check and what was named."""
    if not named:
        if at_noise_level:
            return "nothing_missing", (
                "the base model matches the recordings to the noise level: nothing missing"
            )
        return "unexplained", (
            f"the base model misses the recordings (gap {gap:.2f}) but no candidate effect "
            "explains it by the margin"
        )
    what = ", ".join(named)
    if at_noise_level:
        them = "it" if len(named) == 1 else "them"
        return "explained", f"missing: {what}; with {them} the model matches to the noise level"
    return "partly_explained", (
        f"missing: {what}; a gap of {gap:.2f} remains that no candidate explains"
    )


def run_discrepancy(
    recordings: Sequence[tuple[str, PreparedRecording]],
    vehicle: VehicleModel,
    model: ModelKind = "nonlinear",
    without: Sequence[str] = (),
    save_as: str | None = None,
    models_dir: Path | None = None,
    progress: FractionFn | None = None,
) -> DiscrepancyResult:
    """Compare recordings with a base model, name what it misses, show the enlarged model.

    Parameters
    ----------
    recordings : sequence of (str, PreparedRecording)
        A label (file name, measurement id) and the prepared recording, all of `vehicle`.
    vehicle : VehicleModel
        The quarter-car model of the car.
    model : {"linear", "nonlinear"}
        The base model kind.
    without : sequence of str
        Structural effects switched off in the base model.
    save_as : str, optional
        Name of the enlarged model's vehicle file (nothing saved without it).
    models_dir : Path, optional
        Where to save it (required with `save_as`).
    progress : callable, optional
        Receives (fraction 0..1, message).

    Returns
    -------
    DiscrepancyResult
        Base residual regions, gap before and after (dimensionless, units of the
        measured scatter), the named steps with fitted parameters and 1-sigma
        uncertainties (N, kg, or a dimensionless scale), curves and the saved model.
    """
    t0 = time.perf_counter()
    say = progress or (lambda _f, _m: None)
    base = base_structure(vehicle, model, without)
    labels = [label for label, _ in recordings]
    say(0.01, f"preparing {len(recordings)} recording(s)")
    data = RunData.from_prepared([p for _, p in recordings])
    sel = forward_selection(data, base, lambda f, m: say(0.9 * f, m))
    final = sel.final
    named = [c.name for c in final.structure.added]
    gap_before, gap_after = sel.base.gap(), final.gap()

    def trials(ts: Sequence[Trial]) -> list[CandidateTrial]:
        return [
            CandidateTrial(
                effect=t.candidate.name,
                score_delta=round_sig(t.score_delta),
                params=_own(t.candidate, t.fit.params_),
                gap_after=round_sig(t.fit.gap()),
                screened=t.screened,
            )
            for t in sorted(ts, key=lambda t: -t.score_delta)
        ]

    steps = [
        Step(
            effect=s.chosen.candidate.name,
            kind=s.chosen.candidate.kind,
            params=_own(s.chosen.candidate, s.chosen.fit.params_),
            uncertainty=_own(s.chosen.candidate, s.chosen.fit.uncertainty_),
            score_delta=round_sig(s.chosen.score_delta),
            gap_after=round_sig(s.chosen.fit.gap()),
            variance_after=round_sig(s.chosen.fit.variance_),
            trials=trials(s.trials),
        )
        for s in sel.steps
    ]
    fb, fa = sel.base.feature_gap(), final.feature_gap()

    def variance(fit: JointFit, name: str) -> float:
        return fit.block_chi2_[name] / max(fit.expected_chi2_[name], 1.0)

    features = [
        FeatureGap(
            feature=f.name,
            label=f.label,
            gap_before=round_sig(fb[f.name]),
            gap_after=round_sig(fa[f.name]),
            variance_before=round_sig(variance(sel.base, f.name)),
            variance_after=round_sig(variance(final, f.name)),
        )
        for f in FEATURES
    ]
    curves, scalars = _curves(data, labels, sel.base, final)
    kind, message = verdict(sel.final.gap(), sel.at_noise_level, named)
    saved, path, reason = None, None, None
    if not named:
        reason = "nothing was added to the base model"
    elif save_as is None or models_dir is None:
        reason = "not requested" if save_as is None else "no models directory configured"
    else:
        say(0.97, f"saving the enlarged model as {save_as}")
        desc = (
            f"{vehicle.name} ({model} model"
            + (f" without {', '.join(without)}" if without else "")
            + f") with {', '.join(named)} added by the discrepancy workflow"
        )
        shas = [f"sha256:{recording_sha256(p.recording)}" for _, p in recordings]
        try:
            enlarged = enlarged_vehicle(vehicle, save_as, final.params_, named, shas, desc)
            path = str(save_vehicle(enlarged, models_dir))
            saved = save_as
        except (ModelFileError, ValueError) as exc:
            reason = str(exc)
    say(1.0, "done")
    return DiscrepancyResult(
        vehicle=vehicle.name,
        recordings=labels,
        base=BaseRef(
            model=model,
            effects=sorted(e.value for e in base.effects),
            without=sorted(without),
        ),
        where=where_items(localise(data.targets, sel.base.predict(data))),
        gap_definition=GAP_DEFINITION,
        gap_before=round_sig(gap_before),
        steps=steps,
        named_effects=named,
        gap_after=round_sig(gap_after),
        gap_reduction_pct=(
            round_sig(100.0 * (gap_before - gap_after) / gap_before) if gap_before > 0 else None
        ),
        variance_before=round_sig(sel.base.variance_),
        variance_after=round_sig(final.variance_),
        verdict=kind,  # type: ignore[arg-type]
        message=message,
        stop_reason=sel.stop,
        last_trials=trials(sel.last_trials),
        where_after=where_items(localise(data.targets, final.predict(data))),
        features=features,
        contributions=[
            Contribution(
                effect=t.candidate.name,
                gap_without=round_sig(t.fit.gap()),
                score_delta=round_sig(t.score_delta),
            )
            for t in sel.contributions
        ],
        removed_effects=list(sel.removed),
        parameters={
            k: FittedParameter(
                value=round_sig(v),
                uncertainty=round_sig(final.uncertainty_[k]),
                unit=PARAMETER_UNITS[k],
            )
            for k, v in final.params_.items()
        },
        damper_scales={
            "base": rounded_list(np.array(sel.base.damper_scales_)),
            "enlarged": rounded_list(np.array(final.damper_scales_)),
        },
        damper_scale_uncertainty=rounded_list(np.array(final.damper_scale_sigma_)),
        theta1={
            "base": [round_sig(qc.theta1) for qc in sel.base.cars(data, sel.base.outcome_.x)],
            "enlarged": [round_sig(qc.theta1) for qc in final.cars(data, final.outcome_.x)],
        },
        curves=curves,
        scalars=scalars,
        criterion=Criterion(margin=MARGIN, definition=CRITERION_DEFINITION),
        saved_model=saved,
        saved_model_path=path,
        saved_model_reason=reason,
        evaluations=data.n_evaluations,
        elapsed_s=round(time.perf_counter() - t0, 3),
    )
