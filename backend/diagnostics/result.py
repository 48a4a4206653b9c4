"""The analysis result: the one JSON shape the CLI, the service and the reports share."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from backend.diagnostics.grading import Grade


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Notice(_Model):
    """A warning about the recording or the diagnosis, with a stable code."""

    code: str
    message: str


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

    status: Literal["done", "pending", "failed", "unavailable"] = "done"
    estimate_n: float | None = None
    uncertainty_n: float | None = None
    damper_scale: float | None = None
    phi_min_contribution_deg: float | None = None
    damper_only_phi_min_deg: float | None = None
    damper_only_grade: Grade | None = None
    warning: str | None = None
    message: str | None = None
    job_id: int | None = None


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
    damper_scale: float = Field(description="best-fitting strut damper multiplier (0.7-1.3)")
    rms_departure_sigma: float = Field(
        description="RMS of (measured - reference) in units of the per-cycle scatter"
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
    condition: str | None = Field(description="most likely condition, or null without a model")
    confidence: float | None = Field(description="its probability, 0..1")
    departure_from_good_sigma: float | None = Field(
        description="how far the curve is from the sound corner, in standard deviations of "
        "a curve that scatters only as this measurement does"
    )
    warning: str | None
    references: list[LateralReference] | None = None


class AnalysisResult(_Model):
    """One wheel's diagnosis."""

    wheel: str | None
    simulated: bool
    phi_min_deg: float
    phi_min_uncertainty_deg: float | None = Field(
        description="standard error of Phi_min from the per-cycle scatter around the minimum"
    )
    f_at_phi_min_hz: float
    phi_min_uncorrected_deg: float
    f_at_phi_min_uncorrected_hz: float
    band_hz: tuple[float, float]
    band_edge_minimum: bool
    grade: Grade
    grade_words: str
    grade_scheme: str
    egea_pass: bool
    egea: EgeaResult
    eusama_adhesion_pct: float
    f_at_eusama_min_hz: float
    rfa_max_pct: float
    tyre_rigidity_n_per_mm: float
    tyre_rigidity_flag: Literal["low", "high"] | None
    model: ModelRef
    theta1_estimate: Theta1Estimate
    friction: FrictionResult | None
    lateral: LateralResult | None = None
    warnings: list[Notice]
    curve: Curves
    static_load_n: float
    plate_mass_kg: float
    acceleration_source: Literal["accelerometer", "derived"]
    static_load_source: Literal["metadata", "rest_period"]
    force_delay_s: float
    rundown_slope_hz_per_s: float
    sample_rate_hz: float
    duration_s: float
    code_version: str
