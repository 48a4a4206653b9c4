"""One wheel's diagnosis from its stand recording: the single analysis path of the product.

The fast part (`phase.analyze_prepared`) answers an upload at once; the slow part
(identification of a car without a model, friction separation) completes it.
"""

from __future__ import annotations

from collections.abc import Sequence

from backend.diagnostics.friction import separate_friction
from backend.diagnostics.identification import identify_model
from backend.diagnostics.phase import analyze_prepared, theta1_estimates
from backend.diagnostics.prepared import PreparedRecording, ProgressFn, prepare
from backend.diagnostics.result import (
    AnalysisResult,
    FrictionResult,
    ModelRef,
    Notice,
    words_of,
)
from backend.diagnostics.verdict import judged
from backend.i18n import Msg
from models.calibration import REFINE_HALFWIDTH_HZ
from models.phase import DEFAULT_BAND_HZ, find_phi_min
from models.recording import Recording
from models.vehicle import Vehicle
from models.vehicle_kind import kind_of


def needs_completion(result: AnalysisResult) -> bool:
    """Whether a fast result has a slow part to queue (identification, friction).

    A joint-play test has none: no phase angle, so no friction to separate from damping.
    """
    return result.test_kind == "phase"


def awaiting_friction(fast: AnalysisResult, job_id: int | None = None) -> AnalysisResult:
    """A fast result whose friction separation is queued: its verdict says it is pending."""
    return judged(
        fast.model_copy(update={"friction": FrictionResult(status="pending", job_id=job_id)})
    )


def complete_analysis(
    prep: PreparedRecording,
    fast: AnalysisResult,
    vehicle: Vehicle | None,
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ,
    friction: bool = True,
    progress: ProgressFn | None = None,
) -> AnalysisResult:
    """The slow part: model identification (no vehicle model) and the friction separation.

    A joint-play test has no slow part: it is returned as it is (friction null).
    """
    if not needs_completion(fast):
        return fast
    kind = kind_of(vehicle)
    if kind.corner is not None:
        # No quarter car to separate friction on (the fast part's notice says so).
        unavailable = FrictionResult(
            status="unavailable",
            message=Msg(
                "{name} is a MacPherson corner model: friction separation needs a quarter-car "
                "model",
                name=kind.corner.name,
            ),
        )
        return judged(fast.model_copy(update={"friction": unavailable if friction else None}))
    if fast.phi_min_deg is None or fast.grade is None:
        # Unusable data or a tyre off the plate: no phase minimum to model or separate.
        reasons = [c.words for c in fast.data_quality.failed] or [Msg("no Phi_min")]
        unusable = FrictionResult(
            status="unavailable", message=Msg("friction not separated: {reason}", reason=reasons)
        )
        return judged(fast.model_copy(update={"friction": unusable if friction else None}))
    update: dict[str, object] = {}
    model = kind.quarter_car
    if model is None:  # a car without a model: discover one
        if progress:
            progress("identifying a quarter-car model from the recording")
        ident = identify_model(prep, progress=progress)
        model = ident.vehicle
        curves = prep.phase_curves
        minimum = find_phi_min(curves.f_hz, curves.phi_deg, band_hz, REFINE_HALFWIDTH_HZ)
        assert minimum is not None  # the fast part found it already
        update["model"] = ModelRef(
            name=ident.vehicle.name,
            identified=True,
            parameters=ident.parameters,
            uncertainties=ident.uncertainties,
        )
        update["theta1_estimate"] = theta1_estimates(model, prep, band_hz, minimum)
    if friction:
        if progress:
            progress("separating suspension friction from damping")
        fr = separate_friction(prep, model, fast.model_copy(update=update), progress=progress)
        update["friction"] = fr
        if fr.warning:
            update["warnings"] = [
                *fast.warnings,
                Notice(
                    code="friction_masks_damper",
                    message=words_of(fr.warning_template, fr.warning_params, fr.warning),  # type: ignore[arg-type]
                ),
            ]
        elif fr.status == "undetermined":
            update["warnings"] = [
                *fast.warnings,
                Notice(
                    code="friction_undetermined",
                    message=words_of(fr.message_template, fr.message_params, fr.message),  # type: ignore[arg-type]
                ),
            ]
    return judged(fast.model_copy(update=update))


def analyze_recording(
    rec: Recording,
    vehicle: Vehicle | None = None,
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ,
    friction: bool = True,
    plate_mass_kg: float | None = None,
    force_delay_s: float | None = None,
    notices: Sequence[Notice] = (),
    progress: ProgressFn | None = None,
) -> AnalysisResult:
    """The whole diagnosis of one wheel: the fast part, then identification and friction."""
    prep = prepare(rec, plate_mass_kg, force_delay_s, notices, vehicle)
    fast = analyze_prepared(prep, vehicle, band_hz)
    return complete_analysis(prep, fast, vehicle, band_hz, friction, progress)
