"""Left and right wheels of an axle combined, with the EGEA relative criteria."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

from backend.diagnostics.grading import EGEA, relative_difference_pct
from backend.diagnostics.result import AnalysisResult
from backend.i18n import DEFAULT_LANGUAGE, Language, Msg, gettext


class AxleCriteria(BaseModel):
    """EGEA left/right differences D = |V1 - V2| / max(V1, V2) * 100, and their verdict."""

    model_config = ConfigDict(extra="forbid", json_schema_serialization_defaults_required=True)

    phi_min_pct: float
    rfa_max_pct: float
    rigidity_pct: float
    phi_min_limit_pct: float = EGEA.max_relative_phi_min_pct
    rfa_max_limit_pct: float = EGEA.max_relative_rfa_max_pct
    rigidity_limit_pct: float = EGEA.max_relative_rigidity_pct
    source: str = EGEA.source
    passed: bool

    def as_relative(self) -> dict[str, float | bool]:
        """The `relative` object of the axle JSON."""
        return {
            "phi_min_pct": self.phi_min_pct,
            "rfa_max_pct": self.rfa_max_pct,
            "rigidity_pct": self.rigidity_pct,
            "pass": self.passed,
        }


def skipped_note(
    left: AnalysisResult, right: AnalysisResult, language: Language = DEFAULT_LANGUAGE
) -> str | None:
    """Why the relative criteria do not apply to two wheels, or None when they do.

    They compare phase-angle results; a joint-play test (lateral mode) has none.
    """
    a_wheel = gettext(language, "a wheel")
    joint_play = [r.wheel or a_wheel for r in (left, right) if r.test_kind == "joint_play"]
    if not joint_play:
        no_phi = [r.wheel or a_wheel for r in (left, right) if r.phi_min_deg is None]
        if no_phi:
            if len(no_phi) == 1:
                return Msg(
                    "left/right criteria not applied: {wheel} has no Phi_min (see data quality)",
                    wheel=no_phi[0],
                ).render(language)
            return Msg(
                "left/right criteria not applied: {wheel} and {other} have no Phi_min (see "
                "data quality)",
                wheel=no_phi[0],
                other=no_phi[1],
            ).render(language)
        return None
    if len(joint_play) == 1:
        return Msg(
            "left/right criteria not applied: {wheel} was tested in the lateral mode "
            "(joint-play test, no phase-angle grade)",
            wheel=joint_play[0],
        ).render(language)
    return Msg(
        "left/right criteria not applied: {wheel} and {other} were tested in the lateral mode "
        "(joint-play test, no phase-angle grade)",
        wheel=joint_play[0],
        other=joint_play[1],
    ).render(language)


def axle_criteria(left: AnalysisResult, right: AnalysisResult) -> AxleCriteria | None:
    """Relative criteria of two wheels of one axle (corrected Phi_min, RFAmax, rigidity).

    None when either wheel is a joint-play test (`skipped_note` says so).
    """
    if skipped_note(left, right) is not None:
        return None
    # Phase tests: the model validator guarantees these fields.
    assert left.phi_min_deg is not None and right.phi_min_deg is not None
    assert left.rfa_max_pct is not None and right.rfa_max_pct is not None
    assert left.tyre_rigidity_n_per_mm is not None and right.tyre_rigidity_n_per_mm is not None
    d_phi = relative_difference_pct(left.phi_min_deg, right.phi_min_deg)
    d_rfa = relative_difference_pct(left.rfa_max_pct, right.rfa_max_pct)
    d_rig = relative_difference_pct(left.tyre_rigidity_n_per_mm, right.tyre_rigidity_n_per_mm)
    passed = (
        d_phi <= EGEA.max_relative_phi_min_pct
        and d_rfa <= EGEA.max_relative_rfa_max_pct
        and d_rig <= EGEA.max_relative_rigidity_pct
    )
    return AxleCriteria(phi_min_pct=d_phi, rfa_max_pct=d_rfa, rigidity_pct=d_rig, passed=passed)
