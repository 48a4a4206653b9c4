"""The vertical discrepancy workflow: the engine's plug-in for a quarter-car model.

Where the base model misses the phase-angle features, which candidate effect is missing
(candidates.py, fitted by estimator.py), the enlarged model; the selection and the
result are the engine's (engine.py, selection.py).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from backend.diagnostics.discrepancy.candidates import (
    STRUCTURAL_EFFECTS,
    Candidate,
    Structure,
)
from backend.diagnostics.discrepancy.engine import (
    Named,
    Wording,
    finite,
    round_sig,
    rounded_list,
    run,
)
from backend.diagnostics.discrepancy.estimator import JointFit, RunData
from backend.diagnostics.discrepancy.features import (
    CURVE_FEATURES,
    FEATURES,
    SCALAR_FEATURES,
    display_values,
    scalar_values,
)
from backend.diagnostics.discrepancy.model_file import enlarged_vehicle
from backend.diagnostics.discrepancy.result import (
    BaseRef,
    Criterion,
    CurveSet,
    DiscrepancyResult,
    FeatureGap,
    ScalarSet,
)
from backend.diagnostics.discrepancy.selection import MARGIN, FractionFn, MessageFn, Selection
from backend.diagnostics.discrepancy.where import Region, localise
from backend.diagnostics.prepared import PreparedRecording
from backend.i18n import N_, Msg
from models.effects import Effect
from models.quarter_car import ModelKind, effects_for
from models.recording import recording_sha256
from models.vehicle import VehicleModel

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
PARAMETER_UNITS = {
    "ats1_n": "N",
    "k2_scale": "-",
    "m1_kg": "kg",
    "m2_kg": "kg",
    "m3_kg": "kg",
    "force_delay_s": "s",
    "mains_hz": "Hz",
    "mains_amplitude_n": "N",
}
MAINS_KEYS = ("mains_hz", "mains_amplitude_n")
# A parameter in a sentence (the domain's symbols; the result's keys stay the ids).
PARAMETER_WORDS = {
    "ats1_n": "Ats1",
    "k2_scale": N_("tyre stiffness scale"),
    "m1_kg": "m1",
    "m2_kg": "m2",
    "m3_kg": "m3",
}
# The backward pass's refits without an effect.
DROP_MAX_NFEV = 8
DROP_TOLERANCE = 1e-2


def base_structure(
    vehicle: VehicleModel, model: ModelKind, without: Sequence[str] = ()
) -> Structure:
    """The base model: a model kind's effects less `without` (structural effects only)."""
    unknown = [w for w in without if w not in {e.value for e in STRUCTURAL_EFFECTS}]
    if unknown:
        known = ", ".join(sorted(e.value for e in STRUCTURAL_EFFECTS))
        raise ValueError(f"cannot switch off {', '.join(unknown)}: --without takes {known}")
    return Structure(vehicle, effects_for(model, frozenset(Effect(w) for w in without)))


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
                    base=finite(sb.get(name, math.nan)),
                    enlarged=finite(se.get(name, math.nan)),
                )
            )
    return curves, scalars


class VerticalWorkflow:
    """The engine's plug-in for a quarter-car model: candidate effects on the phase curves."""

    base_label = "damper scales"
    alias_margin = 0.0  # every candidate changes other features: the best one is named
    drop_redundant = True
    units = PARAMETER_UNITS

    def __init__(
        self,
        structure: Structure,
        model: ModelKind,
        without: Sequence[str],
        labels: list[str],
        data: RunData,
    ):
        self.structure, self.vehicle = structure, structure.vehicle
        self.model, self.switched_off = model, list(without)
        self.labels, self.data = labels, data

    def base(self, say: MessageFn) -> JointFit:
        """The base structure fitted (damper scales from their start grid)."""
        return JointFit(self.structure).fit(self.data, progress=say, label="base model")

    def added(self, fit: JointFit) -> tuple[Candidate, ...]:
        """The candidates of a fit's structure, in the order added."""
        return fit.structure.added

    def remaining(self, fit: JointFit) -> list[Candidate]:
        """The candidates not in a fit's structure (structural ones whose effect is off)."""
        return fit.structure.remaining()

    def label(self, candidate: Candidate) -> str:
        """The candidate's name."""
        return candidate.name

    def trial(
        self, current: JointFit, candidate: Candidate, say: MessageFn, label: str
    ) -> JointFit:
        """One more candidate, screened from the current model (one Gauss-Newton step)."""
        return JointFit(current.structure.with_candidate(candidate)).screen(self.data, current)

    def refine(self, screened: JointFit, candidate: Candidate, say: MessageFn) -> JointFit:
        """A screened trial fitted to convergence from its screened values."""
        s = screened.outcome_.x[: len(self.data.models)]
        return JointFit(screened.structure).fit(self.data, s, screened.params_, say, candidate.name)

    def without(self, current: JointFit, candidate: Candidate, say: MessageFn) -> JointFit:
        """The current model refitted loosely without a candidate (the backward pass)."""
        s = current.structure
        rest = tuple(c for c in s.added if c is not candidate)
        params = {k: v for k, v in current.params_.items() if k != candidate.parameter_name}
        # Loosely: it decides against a margin far above the last per cent of chi^2.
        fit = JointFit(Structure(s.vehicle, s.base_effects, rest), DROP_MAX_NFEV, DROP_TOLERANCE)
        return fit.fit(self.data, current.damper_scales_, params, say, f"without {candidate.name}")

    def refit(self, fit: JointFit, say: MessageFn) -> JointFit:
        """A fit to convergence from a model's own values."""
        return JointFit(fit.structure).fit(
            self.data, fit.damper_scales_, fit.params_, say, "final model"
        )

    def regions(self, fit: JointFit) -> list[Region]:
        """A fit's residual regions by feature and band."""
        return localise(self.data.targets, fit.predict(self.data))

    def named(self, candidate: Candidate) -> Named:
        """The candidate as itself."""
        return Named(candidate.name, candidate.kind)

    def own(self, candidate: Candidate, values: dict[str, float]) -> dict[str, float]:
        """The candidate's own parameter of a fit's values (empty for parameter-free ones;
        the mains lines' frequency and amplitude for mains interference)."""
        if candidate.name == "mains_interference":
            return {k: round_sig(values[k]) for k in MAINS_KEYS if k in values}
        name = candidate.parameter_name
        return {} if name is None else {name: round_sig(values[name])}

    def words(self, selection: Selection[Candidate, JointFit]) -> Wording:
        """The enlarged model's effects: missing, re-fitted (the value that moved), sensor."""
        fit = selection.final
        out = Wording()
        for c in fit.structure.added:
            if c.kind == "sensor":
                out.sensor.append(self._fault(c, fit))
            elif c.refits is not None and c.parameter_name is not None:
                name = c.parameter_name
                before = self.structure.car(1.0, {}, self.data.plate_masses_kg[0])
                was = getattr(before, name, None)
                unit = PARAMETER_UNITS[name]
                said = Msg(PARAMETER_WORDS.get(name, name.replace("_", " ")))
                values = {
                    "effect": c.name,
                    "parameter": said,
                    "value": fit.params_[name],
                    "uncertainty": fit.uncertainty_[name],
                    "unit": unit,
                }
                out.refitted.append(
                    Msg("{effect} ({parameter} {value:.3g} +/- {uncertainty:.2g} {unit})", **values)
                    if was is None
                    else Msg(
                        "{effect} ({parameter} {was:.3g} -> {value:.3g} +/- {uncertainty:.2g} "
                        "{unit})",
                        was=float(was),
                        **values,
                    )
                )
            else:
                out.missing.append(c.name)
        return out

    @staticmethod
    def _fault(c: Candidate, fit: JointFit) -> Msg | str:
        """A sensor fault in words, with its fitted size."""
        p, u = fit.params_, fit.uncertainty_
        if c.name == "channel_delay":
            d, s = p["force_delay_s"] * 1e3, u["force_delay_s"] * 1e3
            values = {"delay": abs(d), "sigma": s, "effect": c.name}
            if d >= 0:
                return Msg(
                    "the force channel lags the displacement by {delay:.2f} ms (+/- {sigma:.2g} "
                    "ms) ({effect})",
                    **values,
                )
            return Msg(
                "the force channel leads the displacement by {delay:.2f} ms (+/- {sigma:.2g} "
                "ms) ({effect})",
                **values,
            )
        if "mains_amplitude_n" in p:
            return Msg(
                "mains hum of {amplitude:.1f} N at {hz:.1f} Hz on the force channel ({effect})",
                amplitude=p["mains_amplitude_n"],
                hz=p["mains_hz"],
                effect=c.name,
            )
        return c.name

    def notes(self, fit: JointFit) -> dict[str, str]:
        """None: every parameter is determined or its uncertainty says it is not."""
        return {}

    def enlarged(self, fit: JointFit, name: str, sources: list[str]) -> VehicleModel:
        """The vehicle file with the named effects switched on and their parameters.

        Sensor faults are the stand's, not the car's: they change nothing in it.
        """
        named = [c.name for c in fit.structure.added if c.kind != "sensor"]
        if not named:
            faults = ", ".join(c.name for c in fit.structure.added)
            raise ValueError(
                f"only a sensor fault was named ({faults}): the vehicle model needs no change"
            )
        added = [c.name for c in fit.structure.added if c.kind != "sensor" and c.refits is None]
        refitted = [c.name for c in fit.structure.added if c.refits is not None]
        changes = [
            f"{', '.join(names)} {verb}"
            for names, verb in ((added, "added"), (refitted, "re-fitted"))
            if names
        ]
        desc = (
            f"{self.vehicle.name} ({self.model} model"
            + (f" without {', '.join(self.switched_off)}" if self.switched_off else "")
            + f") with {' and '.join(changes)} by the discrepancy workflow"
        )
        return enlarged_vehicle(self.vehicle, name, fit.params_, named, sources, desc)

    def details(self, selection: Selection[Candidate, JointFit]) -> dict[str, Any]:
        """Base reference, per-feature gaps, theta1, curves and scalars, the criterion."""
        base, final, data = selection.base, selection.final, self.data
        fb, fa = base.feature_gap(), final.feature_gap()

        def variance(fit: JointFit, name: str) -> float:
            return fit.block_chi2_[name] / max(fit.expected_chi2_[name], 1.0)

        curves, scalars = _curves(data, self.labels, base, final)
        return {
            "base": BaseRef(
                model=self.model,
                effects=sorted(e.value for e in self.structure.effects),
                without=sorted(self.switched_off),
            ),
            "gap_definition": GAP_DEFINITION,
            "features": [
                FeatureGap(
                    feature=f.name,
                    label=f.label,
                    gap_before=round_sig(fb[f.name]),
                    gap_after=round_sig(fa[f.name]),
                    variance_before=round_sig(variance(base, f.name)),
                    variance_after=round_sig(variance(final, f.name)),
                )
                for f in FEATURES
            ],
            "theta1": {
                "base": [round_sig(qc.theta1) for qc in base.cars(data, base.outcome_.x)],
                "enlarged": [round_sig(qc.theta1) for qc in final.cars(data, final.outcome_.x)],
            },
            "curves": curves,
            "scalars": scalars,
            "criterion": Criterion(margin=MARGIN, definition=CRITERION_DEFINITION),
            "evaluations": data.n_evaluations,
        }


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
    labels = [label for label, _ in recordings]
    base = base_structure(vehicle, model, without)
    say(0.01, f"preparing {len(recordings)} recording(s)")
    data = RunData.from_prepared([p for _, p in recordings])
    plugin = VerticalWorkflow(base, model, without, labels, data)
    shas = [f"sha256:{recording_sha256(p.recording)}" for _, p in recordings]
    return run(plugin, vehicle.name, labels, shas, save_as, models_dir, say, t0)
