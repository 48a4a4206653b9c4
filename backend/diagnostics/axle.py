"""Left and right wheels of an axle combined, with the EGEA relative criteria."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

from backend.diagnostics.grading import EGEA, relative_difference_pct
from backend.diagnostics.result import AnalysisResult


class AxleCriteria(BaseModel):
    """EGEA left/right differences D = |V1 - V2| / max(V1, V2) * 100, and their verdict."""

    model_config = ConfigDict(extra="forbid")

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


def axle_criteria(left: AnalysisResult, right: AnalysisResult) -> AxleCriteria:
    """Relative criteria of two wheels of one axle (corrected Phi_min, RFAmax, rigidity)."""
    d_phi = relative_difference_pct(left.phi_min_deg, right.phi_min_deg)
    d_rfa = relative_difference_pct(left.rfa_max_pct, right.rfa_max_pct)
    d_rig = relative_difference_pct(left.tyre_rigidity_n_per_mm, right.tyre_rigidity_n_per_mm)
    passed = (
        d_phi <= EGEA.max_relative_phi_min_pct
        and d_rfa <= EGEA.max_relative_rfa_max_pct
        and d_rig <= EGEA.max_relative_rigidity_pct
    )
    return AxleCriteria(phi_min_pct=d_phi, rfa_max_pct=d_rfa, rigidity_pct=d_rig, passed=passed)
