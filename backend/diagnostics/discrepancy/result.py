"""The discrepancy run's result: the one JSON shape the CLI and the service share.

Two workflows fill it: the vertical one (a quarter-car model, the phase-angle curves)
and the lateral one (a MacPherson corner model, the lateral index W_y of multi-purpose
platform recordings, `workflow == "lateral"`). Fields only the lateral one sets are
optional, so a vertical run's JSON is what it always was plus `workflow`.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from backend.diagnostics.result import (
    Params,
    _params_field,
    _template_field,
    _Worded,
    split_words,
    words_of,
)
from backend.i18n import DEFAULT_LANGUAGE, Language, text


class _Model(BaseModel):
    # Every field is in the JSON, defaults included: the schema of what is sent says so.
    model_config = ConfigDict(extra="forbid", json_schema_serialization_defaults_required=True)


class BaseRef(_Model):
    """The base model the recordings were compared with."""

    model: Literal["linear", "nonlinear", "macpherson"] = Field(
        description="quarter-car model kind, or the MacPherson corner model (lateral)"
    )
    effects: list[str] = Field(description="engine effects switched on")
    without: list[str] = Field(default_factory=list, description="effects switched off")
    condition: str | None = Field(
        None, description="MacPherson corner: the vehicle file's condition taken as the base"
    )


class WhereItem(_Worded, _Model):
    """A feature's significant residual in a band, in numbers and words."""

    feature: str
    f_lo_hz: float
    f_hi_hz: float
    difference: float = Field(description="model - measured, in `unit`")
    unit: str = Field(description="deg; % of the measured (stiffness); points (fractions, %)")
    significance: float = Field(description="excess chi^2 in its standard deviations")
    measured: float
    model: float
    message: str
    template: str | None = _template_field()
    params: Params | None = _params_field()


class CandidateTrial(_Model):
    """A candidate scored against the model of its round."""

    effect: str
    score_delta: float = Field(description="BIC(current) - BIC(with the candidate)")
    params: dict[str, float]
    gap_after: float
    screened: bool = Field(description="only one Gauss-Newton step, not fitted to convergence")
    joint: str | None = Field(
        None, description="joint_backlash: the joint tried (ball_joint, bush, top_mount)"
    )


class Step(_Model):
    """An effect named by forward selection, with the round's trials."""

    effect: str
    kind: Literal["structural", "parametric", "sensor"] = Field(
        description="structural: an effect switched on; parametric: a parameter freed (or an "
        "effect of the base re-fitted); sensor: a fault of the stand's channels, not the car"
    )
    joint: str | None = Field(None, description="joint_backlash: the joint named")
    params: dict[str, float] = Field(description="the effect's own fitted parameter")
    uncertainty: dict[str, float] = Field(description="1 sigma, same keys as params")
    score_delta: float
    gap_after: float
    variance_after: float
    trials: list[CandidateTrial]
    alternatives: list[str] = Field(
        default_factory=list,
        description="joint_backlash: other joints that explain the curves about as well",
    )


class Contribution(_Model):
    """How much a named effect closes: the enlarged model refitted without it."""

    effect: str
    gap_without: float
    score_delta: float = Field(description="BIC(without it) - BIC(enlarged)")


class FeatureGap(_Model):
    """One feature's gap before and after, and its normalised residual variance."""

    feature: str
    label: str
    gap_before: float
    gap_after: float
    variance_before: float
    variance_after: float


class FittedParameter(_Model):
    """A fitted parameter of the enlarged model."""

    value: float
    uncertainty: float
    unit: str
    note: str | None = Field(
        None, description="when the recordings barely determine it (its prior's value)"
    )


class CurveSet(_Model):
    """One feature of one recording: measured, base and enlarged model on f (null: failed)."""

    recording: str
    f_hz: list[float]
    measured: list[float]
    base: list[float] | None
    enlarged: list[float] | None


class ScalarSet(_Model):
    """One scalar feature of one recording: measured, base and enlarged model."""

    recording: str
    measured: float
    base: float | None
    enlarged: float | None


class Criterion(_Model):
    """How candidates are scored and when one is named."""

    name: Literal["BIC"] = "BIC"
    margin: float
    definition: str


class DiscrepancyResult(_Model):
    """Which physical effects the base model misses on a vehicle's recordings."""

    vehicle: str
    recordings: list[str]
    workflow: Literal["vertical", "lateral"] = Field(
        "vertical",
        description="vertical: phase-angle curves, quarter-car model; lateral: W_y curves, "
        "MacPherson corner model",
    )
    band_hz: tuple[float, float] | None = Field(
        None, description="lateral: the frequency band compared, Hz"
    )
    base: BaseRef
    where: list[WhereItem] = Field(description="residual regions of the base model")
    gap_definition: str
    gap_before: float
    steps: list[Step]
    named_effects: list[str] = Field(description="effects of the enlarged model, as added")
    named_joints: list[str] = Field(
        default_factory=list, description="lateral: the joints with play named, as added"
    )
    removed_effects: list[str] = Field(
        description="named by a step, then dropped as redundant by the backward pass"
    )
    gap_after: float
    gap_reduction_pct: float | None = Field(description="null when there was no gap")
    variance_before: float = Field(description="normalised residual variance (1 = noise)")
    variance_after: float
    verdict: Literal["nothing_missing", "explained", "partly_explained", "unexplained"]
    message: str
    message_template: str | None = _template_field()
    message_params: Params | None = _params_field()
    stop_reason: Literal["noise_level", "no_candidate_passes", "no_candidates_left"]
    last_trials: list[CandidateTrial] = Field(description="the round that named nothing, if any")
    where_after: list[WhereItem] = Field(description="residual regions of the enlarged model")
    features: list[FeatureGap]
    contributions: list[Contribution]
    parameters: dict[str, FittedParameter] = Field(description="of the enlarged model")
    damper_scales: dict[str, list[float]] = Field(description="per recording: base, enlarged")
    damper_scale_uncertainty: list[float] = Field(description="enlarged model, 1 sigma")
    theta1: dict[str, list[float]] = Field(
        description="relative damping of the fitted damper scales, per recording"
    )
    curves: dict[str, list[CurveSet]] = Field(description="per curve feature, per recording")
    scalars: dict[str, list[ScalarSet]] = Field(description="per scalar feature, per recording")
    criterion: Criterion
    saved_model: str | None = None
    saved_model_path: str | None = None
    saved_model_reason: str | None = None
    evaluations: int = Field(description="model simulations run")
    elapsed_s: float

    @model_validator(mode="before")
    @classmethod
    def _message_of_msg(cls, data: Any) -> Any:
        # Built with message=Msg(...): the English text, and the template to word it later.
        return split_words(data, "message", "message_")

    def in_language(self, language: Language) -> DiscrepancyResult:
        """The same with its sentences in `language`: the verdict's, the residual regions',
        the parameters' notes; codes, effects and numbers unchanged (English: unchanged)."""
        if language == DEFAULT_LANGUAGE:
            return self
        update: dict[str, Any] = {
            "where": [w.in_language(language) for w in self.where],
            "where_after": [w.in_language(language) for w in self.where_after],
            "parameters": {
                k: p.model_copy(update={"note": text(p.note, language)})
                if p.note is not None
                else p
                for k, p in self.parameters.items()
            },
        }
        if self.saved_model_reason is not None:
            update["saved_model_reason"] = text(self.saved_model_reason, language)
        if self.message_template is not None:
            words = words_of(self.message_template, self.message_params, self.message)
            update["message"] = text(words, language)
        return self.model_copy(update=update)
