"""The discrepancy engine: a plug-in's forward selection run and reported as one result.

The vertical (workflow.py) and lateral (lateral.py) workflows are plug-ins (`Workflow`):
they fit their own models and say what their candidates, parameters and curves are;
the selection (selection.py), the verdict, the steps, trials and contributions, the
saved enlarged model and the result's shape are here once.
"""

from __future__ import annotations

import math
import time
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol, TypeVar

import numpy as np

from backend.diagnostics.discrepancy.model_file import ModelFileError, save_vehicle
from backend.diagnostics.discrepancy.result import (
    CandidateTrial,
    Contribution,
    DiscrepancyResult,
    FittedParameter,
    Step,
    WhereItem,
)
from backend.diagnostics.discrepancy.selection import (
    Fit,
    FractionFn,
    Problem,
    Selection,
    Trial,
    forward_selection,
)
from backend.diagnostics.discrepancy.where import Region
from backend.i18n import N_, Msg
from models.vehicle import Vehicle


def round_sig(x: float) -> float:
    """x to 6 significant digits (the result's JSON precision)."""
    return float(f"{x:.6g}")


def finite(x: float) -> float | None:
    """x rounded, None when it is not finite (a model that could not be simulated)."""
    return round_sig(x) if math.isfinite(x) else None


def rounded_list(values: Sequence[float] | np.ndarray) -> list[float]:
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


@dataclass(frozen=True)
class Wording:
    """What a selection named, as the verdict's sentence says it.

    `missing`: effects the base model lacks; `refitted`: effects the base has, with the
    value that moved ("sliding_friction (Ats1 40 -> 60 N)"); `sensor`: faults of the
    stand's channels, not of the car.
    """

    missing: list[Msg | str] = field(default_factory=list)
    refitted: list[Msg | str] = field(default_factory=list)
    sensor: list[Msg | str] = field(default_factory=list)

    def __bool__(self) -> bool:
        return bool(self.missing or self.refitted or self.sensor)


def verdict(gap: float, at_noise_level: bool, named: Wording) -> tuple[str, Msg]:
    """The verdict and its sentence from the final gap, the noise check and what was named."""
    if not named:
        if at_noise_level:
            return "nothing_missing", Msg(
                "the base model matches the recordings to the noise level: nothing missing"
            )
        if gap < 0.005:
            return "unexplained", Msg(
                "the base model misses the recordings in the regions listed, though not over "
                "all features (gap 0.00), and no candidate effect or sensor fault explains it "
                "by the margin"
            )
        return "unexplained", Msg(
            "the base model misses the recordings (gap {gap:.2f}) and no candidate effect "
            "or sensor fault explains it by the margin",
            gap=gap,
        )
    parts = []
    if named.sensor:
        parts.append(
            Msg(
                "a sensor problem, not the car: {faults:,} - run the stand self-test and test "
                "again",
                faults=named.sensor,
            )
        )
    if named.missing:
        parts.append(Msg("missing: {effects:,}", effects=named.missing))
    if named.refitted:
        parts.append(Msg("re-fitted: {effects:,}", effects=named.refitted))
    if at_noise_level:
        count = len(named.missing) + len(named.refitted) + len(named.sensor)
        if count == 1:
            return "explained", Msg(
                "{what}; with it the model matches to the noise level", what=parts
            )
        return "explained", Msg(
            "{what}; with them the model matches to the noise level", what=parts
        )
    return "partly_explained", Msg(
        "{what}; a gap of {gap:.2f} remains that no candidate explains", what=parts, gap=gap
    )


class ReportedFit(Fit, Protocol):
    """What the result reports of a fitted model (besides what the selection needs)."""

    @property
    def params_(self) -> dict[str, float]:
        """The fitted parameters by name (units in the plug-in's `units`)."""
        ...

    @property
    def uncertainty_(self) -> dict[str, float]:
        """1 sigma of `params_`, same keys and units."""
        ...

    @property
    def damper_scales_(self) -> list[float]:
        """The fitted damper scale (multiplier) of each recording."""
        ...

    @property
    def damper_scale_sigma_(self) -> list[float]:
        """1 sigma of `damper_scales_`."""
        ...

    def gap(self) -> float:
        """The RMS normalised residual beyond the noise (0 at the noise level)."""
        ...


C = TypeVar("C", bound=Hashable)
F = TypeVar("F", bound=ReportedFit)


@dataclass(frozen=True)
class Named:
    """How a candidate stands in the result: its effect, kind and joint (lateral)."""

    effect: str
    kind: Literal["structural", "parametric", "sensor"]
    joint: str | None = None

    @property
    def qualified(self) -> str:
        """effect:joint, or the effect alone (its name among the contributions)."""
        return self.effect if self.joint is None else f"{self.effect}:{self.joint}"


class Workflow(Problem[C, F], Protocol):
    """A plug-in of the engine: the selection's problem and what its result says."""

    units: dict[str, str]  # of each fitted parameter

    def regions(self, fit: F) -> list[Region]:
        """Where a fitted model's residuals exceed the noise."""
        ...

    def named(self, candidate: C) -> Named:
        """How a candidate is named in the result."""
        ...

    def own(self, candidate: C, values: dict[str, float]) -> dict[str, float]:
        """The candidate's own parameters of a fit's values (rounded)."""
        ...

    def words(self, selection: Selection[C, F]) -> Wording:
        """What was named, as the verdict's sentence says it."""
        ...

    def notes(self, fit: F) -> dict[str, str]:
        """Notes on parameters the recordings barely determine."""
        ...

    def enlarged(self, fit: F, name: str, sources: list[str]) -> Vehicle:
        """The enlarged model as a vehicle file named `name` (ModelFileError, ValueError)."""
        ...

    def details(self, selection: Selection[C, F]) -> dict[str, Any]:
        """The result's fields of this workflow's own: base, curves, features, criterion..."""
        ...


def _trials(workflow: Workflow[C, F], ts: Sequence[Trial[C, F]]) -> list[CandidateTrial]:
    out = []
    for t in sorted(ts, key=lambda t: -t.score_delta):
        n = workflow.named(t.candidate)
        out.append(
            CandidateTrial(
                effect=n.effect,
                joint=n.joint,
                score_delta=round_sig(t.score_delta),
                params=workflow.own(t.candidate, t.fit.params_),
                gap_after=round_sig(t.fit.gap()),
                screened=t.screened,
            )
        )
    return out


def _saved(
    workflow: Workflow[C, F],
    final: F,
    save_as: str | None,
    models_dir: Path | None,
    sources: list[str],
    say: FractionFn,
) -> tuple[str | None, str | None, str | None]:
    """The saved model's name and path, or why there is none."""
    if not workflow.added(final):
        return None, None, N_("nothing was added to the base model")
    if save_as is None or models_dir is None:
        return (
            None,
            None,
            N_("not requested") if save_as is None else N_("no models directory configured"),
        )
    say(0.97, f"saving the enlarged model as {save_as}")
    try:
        path = save_vehicle(workflow.enlarged(final, save_as, sources), models_dir)
    except (ModelFileError, ValueError) as exc:
        return None, None, str(exc)
    return save_as, str(path), None


def run(
    workflow: Workflow[C, F],
    vehicle_name: str,
    labels: list[str],
    sources: list[str],
    save_as: str | None,
    models_dir: Path | None,
    say: FractionFn,
    started_s: float,
) -> DiscrepancyResult:
    """Select what the workflow's base model misses and report it.

    `sources` are the recordings' digests (the enlarged model's lineage), `started_s` the
    `time.perf_counter()` at which the run started.
    """
    sel = forward_selection(workflow, lambda f, m: say(0.9 * f, m))
    base, final = sel.base, sel.final
    gap_before, gap_after = base.gap(), final.gap()
    steps = []
    for s in sel.steps:
        c, fit = s.chosen.candidate, s.chosen.fit
        n = workflow.named(c)
        steps.append(
            Step(
                effect=n.effect,
                kind=n.kind,
                joint=n.joint,
                params=workflow.own(c, fit.params_),
                uncertainty=workflow.own(c, fit.uncertainty_),
                score_delta=round_sig(s.chosen.score_delta),
                gap_after=round_sig(fit.gap()),
                variance_after=round_sig(fit.variance_),
                trials=_trials(workflow, s.trials),
                alternatives=[
                    workflow.named(a).joint or workflow.named(a).effect for a in s.aliases
                ],
            )
        )
    kind, message = verdict(gap_after, sel.at_noise_level, workflow.words(sel))
    saved, path, reason = _saved(workflow, final, save_as, models_dir, sources, say)
    say(1.0, N_("done"))
    notes = workflow.notes(final)
    return DiscrepancyResult(
        vehicle=vehicle_name,
        recordings=labels,
        where=where_items(workflow.regions(base)),
        gap_before=round_sig(gap_before),
        steps=steps,
        named_effects=[workflow.named(c).effect for c in workflow.added(final)],
        removed_effects=[workflow.named(c).effect for c in sel.removed],
        gap_after=round_sig(gap_after),
        gap_reduction_pct=(
            round_sig(100.0 * (gap_before - gap_after) / gap_before) if gap_before > 0 else None
        ),
        variance_before=round_sig(base.variance_),
        variance_after=round_sig(final.variance_),
        verdict=kind,  # type: ignore[arg-type]
        message=message,
        stop_reason=sel.stop,
        last_trials=_trials(workflow, sel.last_trials),
        where_after=where_items(workflow.regions(final)),
        contributions=[
            Contribution(
                effect=workflow.named(t.candidate).qualified,
                gap_without=round_sig(t.fit.gap()),
                score_delta=round_sig(t.score_delta),
            )
            for t in sel.contributions
        ],
        parameters={
            k: FittedParameter(
                value=round_sig(v),
                uncertainty=round_sig(final.uncertainty_[k]),
                unit=workflow.units[k],
                note=notes.get(k),
            )
            for k, v in final.params_.items()
        },
        damper_scales={
            "base": rounded_list(base.damper_scales_),
            "enlarged": rounded_list(final.damper_scales_),
        },
        damper_scale_uncertainty=rounded_list(final.damper_scale_sigma_),
        saved_model=saved,
        saved_model_path=path,
        saved_model_reason=reason,
        elapsed_s=round(time.perf_counter() - started_s, 3),
        **workflow.details(sel),
    )
