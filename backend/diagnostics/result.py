"""The analysis result: the one JSON shape the CLI, the service and the reports share."""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, Literal, Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

from backend.diagnostics.grading import Grade
from backend.diagnostics.recording import RecordingIssue
from backend.i18n import DEFAULT_LANGUAGE, Language, Msg, text

TestKind = Literal["phase", "joint_play"]
Severity = Literal["ok", "advisory", "retest", "fail"]
# Severities from the least to the most serious: the worst finding headlines a verdict.
SEVERITY_ORDER: tuple[Severity, ...] = ("ok", "advisory", "retest", "fail")


class _Model(BaseModel):
    # Every field is in the JSON, defaults included: the schema of what is sent says so.
    model_config = ConfigDict(extra="forbid", json_schema_serialization_defaults_required=True)


def _template_field(of: str = "message") -> Any:
    return Field(
        None,
        description=f"the {of}'s English template (the catalogue's msgid), so a stored result "
        "can be worded in any language later; null in results stored before languages",
    )


def _params_field() -> Any:
    return Field(None, description="the template's parameters")


class NestedMessage(_Model):
    """A message inside a message's parameters: its template and its own parameters."""

    template: str
    params: dict[str, Param]


# A message parameter: a number or a text, a message inside it, or a list of those.
Param = (
    bool | int | float | str | NestedMessage | list[bool | int | float | str | NestedMessage] | None
)
NestedMessage.model_rebuild()
Params = dict[str, Param]


def _plain(value: Any) -> Any:
    """A stored parameter as `Msg` renders it (a nested message as a Msg)."""
    if isinstance(value, NestedMessage):
        return Msg(value.template, **{k: _plain(v) for k, v in value.params.items()})
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def words_of(template: str | None, params: Params | None, english: str | None) -> Msg | str:
    """A stored message: its template and parameters, or (stored before) the English text."""
    if template is None:
        return english or ""
    return Msg(template, **{k: _plain(v) for k, v in (params or {}).items()})


def split_words(data: Any, field: str, prefix: str) -> Any:
    """`field` given as a Msg: the English text there, its template and parameters beside."""
    if isinstance(data, dict) and isinstance(data.get(field), Msg):
        m: Msg = data[field]
        data = {
            **data,
            field: m.render(DEFAULT_LANGUAGE),
            f"{prefix}template": m.template,
            f"{prefix}params": m.params_json(),
        }
    return data


class _Worded:
    """A model with a `message` for a person, kept with its template and parameters."""

    if TYPE_CHECKING:
        message: str
        template: str | None
        params: Params | None

        def model_copy(self, *, update: dict[str, Any] | None = None) -> Self: ...

    @model_validator(mode="before")
    @classmethod
    def _message_of_msg(cls, data: Any) -> Any:
        # Built with message=Msg(...): the English text, and the template to word it later.
        return split_words(data, "message", "")

    @property
    def words(self) -> Msg | str:
        """The message to render: its template and parameters, else the stored text."""
        return words_of(self.template, self.params, self.message)

    def in_language(self, language: Language) -> Self:
        """The same with `message` in `language` (English, or stored without one: unchanged)."""
        if language == DEFAULT_LANGUAGE or self.template is None:
            return self
        return self.model_copy(update={"message": text(self.words, language)})


class Notice(_Worded, _Model):
    """A warning about the recording or the diagnosis, with a stable code."""

    code: str
    message: str
    template: str | None = _template_field()
    params: Params | None = _params_field()

    @classmethod
    def of_issues(cls, issues: Iterable[RecordingIssue]) -> list[Notice]:
        """The reader's warnings about a recording as notices of its diagnosis."""
        return [cls(code=i.code, message=i.message) for i in issues]  # type: ignore[arg-type]


class DataCheck(_Worded, _Model):
    """One data-quality check of a recording: what was measured against which limit."""

    code: str
    passed: bool
    value: float | None = Field(description="the measured quantity, in the unit the message says")
    limit: str | float | None = Field(description="the limit it was held against")
    message: str
    template: str | None = _template_field()
    params: Params | None = _params_field()
    limit_template: str | None = Field(
        None,
        description="a worded limit's English template (the catalogue's msgid), so it can be "
        "worded in any language later; null for a number and in results stored before",
    )
    limit_params: Params | None = _params_field()

    @model_validator(mode="before")
    @classmethod
    def _limit_of_msg(cls, data: Any) -> Any:
        # A worded limit given as a Msg: the English text, its template and parameters beside.
        return split_words(data, "limit", "limit_")

    def in_language(self, language: Language) -> Self:
        """The same with `message` and a worded `limit` in `language` (English: unchanged)."""
        worded = super().in_language(language)
        if language == DEFAULT_LANGUAGE or self.limit_template is None:
            return worded
        words = words_of(self.limit_template, self.limit_params, str(self.limit))
        return worded.model_copy(update={"limit": text(words, language)})


DataStatus = Literal["ok", "doubtful", "unusable"]


class DataQuality(_Model):
    """Whether the recording can be trusted: ok; doubtful (graded, but check what the failed
    checks say); unusable (no grade: the failed checks say why)."""

    status: DataStatus
    checks: list[DataCheck]

    @property
    def failed(self) -> list[DataCheck]:
        """The checks that did not pass."""
        return [c for c in self.checks if not c.passed]


# A result stored before the data-quality checks existed: nothing was checked.
UNCHECKED = DataQuality(status="ok", checks=[])


class Curves(_Model):
    """Per-cycle curves of the run-down, ordered by falling frequency."""

    f_hz: list[float]
    phi_deg: list[float]
    phi_uncorrected_deg: list[float]
    dyn_stiffness_n_per_m: list[float]
    f_dz_amplitude_n: list[float] = Field(description="fundamental amplitude of F_dz, N")
    harmonic2_rel: list[float] = Field(description="|2nd harmonic| / |fundamental| of F_dz")
    harmonic3_rel: list[float] = Field(description="|3rd harmonic| / |fundamental| of F_dz")
    f_op_min_n: list[float | None] = Field(description="per-cycle minimum contact force, N")
    contact_loss_fraction: list[float | None]


class ModelRef(_Model):
    """Which vehicle model the model-based parts of the diagnosis used."""

    name: str | None
    identified: bool
    parameters: dict[str, float] | None = None
    uncertainties: dict[str, float] | None = None


class Theta1Estimate(_Model):
    """theta1 from Phi_min through the model's calibration curves (labelled by model)."""

    linear: float | None
    nonlinear: float | None


class FrictionResult(_Model):
    """Friction separation: how much of Phi_min suspension friction explains."""

    status: Literal["done", "pending", "failed", "unavailable", "undetermined"] = Field(
        "done",
        description="undetermined: the data do not separate friction from damping (the "
        "message says why; estimate_n is null)",
    )
    estimate_n: float | None = None
    uncertainty_n: float | None = None
    damper_scale: float | None = None
    phi_min_contribution_deg: float | None = None
    damper_only_phi_min_deg: float | None = None
    damper_only_grade: Grade | None = None
    warning: str | None = None
    message: str | None = None
    job_id: int | None = None
    warning_template: str | None = _template_field("warning")
    warning_params: Params | None = _params_field()
    message_template: str | None = _template_field()
    message_params: Params | None = _params_field()

    @model_validator(mode="before")
    @classmethod
    def _words_of_msg(cls, data: Any) -> Any:
        return split_words(split_words(data, "warning", "warning_"), "message", "message_")

    def in_language(self, language: Language) -> FrictionResult:
        """The same with `warning` and `message` in `language` (English: unchanged)."""
        update: dict[str, Any] = {}
        if self.warning_template is not None:
            update["warning"] = text(
                words_of(self.warning_template, self.warning_params, self.warning), language
            )
        if self.message_template is not None:
            update["message"] = text(
                words_of(self.message_template, self.message_params, self.message), language
            )
        return (
            self if language == DEFAULT_LANGUAGE or not update else self.model_copy(update=update)
        )


class EgeaResult(_Model):
    """The EGEA profile's verdict on the corrected Phi_min in 6-18 Hz."""

    source: str
    band_hz: tuple[float, float]
    threshold_deg: float
    phi_min_deg: float | None
    f_hz: float | None
    passed: bool


class LateralCurve(_Model):
    """W_y(f): per-cycle mean |F_y| over F_z0 in the run-down, ordered by falling frequency."""

    f_hz: list[float]
    w_y: list[float]


class LateralReference(_Model):
    """The measured W_y curve against one condition's simulated reference."""

    condition: str
    probability: float = Field(description="posterior probability among the conditions, 0..1")
    damper_scale: float = Field(description="best-fitting strut damper multiplier (0.5-1.5)")
    nuisance: dict[str, float] = Field(
        default_factory=dict,
        description="best-fitting multipliers of what a real car varies in: load (measured), "
        "tyre_radial, tyre_lateral, unsprung (0.85-1.15), damper (0.5-1.5)",
    )
    rms_departure_sigma: float = Field(
        description="RMS of (measured - reference), averaged in 2 Hz bands, in units of the "
        "band's standard deviation (scatter and the references' own accuracy)"
    )
    mean_difference_pct: float = Field(description="mean of measured / reference - 1, %")
    f_hz: list[float] = Field(description="the measured cycles in the band, Hz")
    w_y: list[float] = Field(description="the reference at those cycles' frequencies")


class LateralResult(_Model):
    """Lateral stiffness index W_y and joint play (multi-purpose platform, domain.md section 9)."""

    mode: Literal["vertical", "lateral", "mixed"]
    band_hz: tuple[float, float]
    f_z0_n: float = Field(description="static wheel load N_st the index is divided by, N")
    vertical_amplitude_m: float
    lateral_amplitude_m: float
    w_y_curve: LateralCurve
    w_y_mean: float = Field(description="mean W_y over the band: the curve's level")
    w_y_max: float
    f_at_w_y_max_hz: float
    model: str | None = Field(description="the MacPherson model of the references, or null")
    condition: (
        Literal[
            "good", "ball_joint_backlash", "bush_damage", "strut_mount_backlash", "inconclusive"
        ]
        | None
    ) = Field(
        description="the condition named at 90 % probability or more; inconclusive when none "
        "reaches it; null without a corner model"
    )
    confidence: float | None = Field(
        description="the named condition's probability (inconclusive: the most likely one's), 0..1"
    )
    play_probability: float | None = Field(
        None, description="probability of play at any joint (1 - P(good)), 0..1"
    )
    recommended_mode: Literal["vertical", "lateral", "mixed"] | None = Field(
        None,
        description="for an inconclusive case, the platform mode that would tell the likely "
        "conditions apart; null when none would or the case is settled",
    )
    departure_from_good_sigma: float | None = Field(
        description="how far the curve is from the sound corner, in standard deviations of "
        "a curve that scatters only as this measurement does"
    )
    warning: str | None
    references: list[LateralReference] | None = None
    warning_template: str | None = _template_field("warning")
    warning_params: Params | None = _params_field()

    @model_validator(mode="before")
    @classmethod
    def _words_of_msg(cls, data: Any) -> Any:
        return split_words(data, "warning", "warning_")

    def in_language(self, language: Language) -> LateralResult:
        """The same with `warning` in `language` (English: unchanged)."""
        if language == DEFAULT_LANGUAGE or self.warning_template is None:
            return self
        words = words_of(self.warning_template, self.warning_params, self.warning)
        return self.model_copy(update={"warning": text(words, language)})


class Verdict(_Model):
    """The technician's decision for one wheel: what was found and what to do."""

    code: str = Field(description="stable code of the finding, e.g. damper_worn")
    severity: Severity = Field(description="ok < advisory < retest < fail")
    headline: str = Field(description="the sentence every page and report shows")
    action: str | None = Field(description="what to do next, or null when nothing is needed")


class AnalysisResult(_Model):
    """One wheel's diagnosis.

    `test_kind` says which diagnosis the recording allows. A "phase" test (vertical or
    mixed platform mode) has the whole phase-angle diagnosis. A "joint_play" test (lateral
    mode: the platform moves the wheel only sideways, its vertical displacement is sensor
    noise) has no phase angle, so every field of `PHASE_FIELDS` is null and `lateral`
    carries the diagnosis; null there means "does not apply", never "unknown".
    """

    test_kind: TestKind = Field(
        "phase",
        description="phase: phase-angle test (vertical or mixed mode); joint_play: lateral-mode "
        "platform test, W_y and joint play only (the phase-angle fields are null)",
    )
    wheel: str | None
    simulated: bool
    phi_min_deg: float | None
    phi_min_uncertainty_deg: float | None = Field(
        description="standard error of Phi_min from the per-cycle scatter around the minimum, "
        "with what data-quality checks that cannot be settled add in quadrature (an "
        "unconfirmed force lag)"
    )
    f_at_phi_min_hz: float | None
    phi_min_uncorrected_deg: float | None
    f_at_phi_min_uncorrected_hz: float | None
    band_hz: tuple[float, float] | None
    band_edge_minimum: bool | None
    grade: Grade | None
    grade_words: str | None
    grade_scheme: str | None
    egea_pass: bool | None
    egea: EgeaResult | None
    eusama_adhesion_pct: float | None
    f_at_eusama_min_hz: float | None
    rfa_max_pct: float | None
    tyre_rigidity_n_per_mm: float | None
    tyre_rigidity_flag: Literal["low", "high"] | None
    model: ModelRef
    theta1_estimate: Theta1Estimate | None
    friction: FrictionResult | None
    lateral: LateralResult | None = None
    warnings: list[Notice]
    data_quality: DataQuality = Field(
        default_factory=lambda: UNCHECKED.model_copy(deep=True),
        description="the recording's data-quality checks; unusable means no grade",
    )
    verdict: Verdict | None = Field(
        None,
        description="the decision (backend.diagnostics.verdict); null only in results stored "
        "before verdicts existed, which the views judge when they read them",
    )
    curve: Curves | None
    static_load_n: float
    plate_mass_kg: float
    acceleration_source: Literal["accelerometer", "derived"] | None
    static_load_source: Literal["metadata", "rest_period"]
    force_delay_s: float
    rundown_slope_hz_per_s: float | None
    sample_rate_hz: float
    duration_s: float
    code_version: str

    @model_validator(mode="after")
    def _fields_of_the_test_kind(self) -> AnalysisResult:
        if self.test_kind == "phase":
            missing = [n for n in PHASE_REQUIRED_FIELDS if getattr(self, n) is None]
            if self.data_quality.status == "unusable":
                # No grade from untrustworthy data (the failed checks say why).
                missing = [n for n in missing if n not in UNUSABLE_NULL_FIELDS]
            elif self.grade == "fail" and self.phi_min_deg is None:
                # Contact loss: the tyre left the plate, no phase angle to grade, yet a fail.
                missing = [n for n in missing if n not in CONTACT_LOSS_NULL_FIELDS]
            if missing:
                raise ValueError(f"a phase test needs {', '.join(missing)}")
        else:
            present = [n for n in PHASE_FIELDS if getattr(self, n) is not None]
            if present:
                raise ValueError(f"a joint-play test has no phase-angle diagnosis: {present}")
            if self.lateral is None:
                raise ValueError("a joint-play test needs its lateral part")
        return self


# The phase-angle diagnosis: all null in a joint-play test. A phase test has every field
# of the required set; the others were optional before joint-play tests existed.
PHASE_REQUIRED_FIELDS = (
    "phi_min_deg",
    "f_at_phi_min_hz",
    "phi_min_uncorrected_deg",
    "f_at_phi_min_uncorrected_hz",
    "band_hz",
    "band_edge_minimum",
    "grade",
    "grade_words",
    "grade_scheme",
    "egea_pass",
    "egea",
    "eusama_adhesion_pct",
    "f_at_eusama_min_hz",
    "rfa_max_pct",
    "tyre_rigidity_n_per_mm",
    "theta1_estimate",
    "curve",
    "acceleration_source",
    "rundown_slope_hz_per_s",
)
PHASE_FIELDS = (
    *PHASE_REQUIRED_FIELDS,
    "phi_min_uncertainty_deg",
    "tyre_rigidity_flag",
    "friction",
)
# What an unusable recording leaves null: no grade, no phase-angle values to grade.
UNUSABLE_NULL_FIELDS = (
    "phi_min_deg",
    "f_at_phi_min_hz",
    "phi_min_uncorrected_deg",
    "f_at_phi_min_uncorrected_hz",
    "band_edge_minimum",
    "grade",
    "grade_words",
    "egea_pass",
    "egea",
    "theta1_estimate",
)
# What a wheel that left the plate leaves null: graded "fail", no phase minimum.
CONTACT_LOSS_NULL_FIELDS = (
    "phi_min_deg",
    "f_at_phi_min_hz",
    "phi_min_uncorrected_deg",
    "f_at_phi_min_uncorrected_hz",
    "band_edge_minimum",
    "theta1_estimate",
)
