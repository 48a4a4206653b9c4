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
