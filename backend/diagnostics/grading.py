"""Grades of Phi_min: the phase-angle scheme and the EGEA profile (domain.md section 6)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from backend.i18n import DEFAULT_LANGUAGE, N_, Language, gettext

Grade = Literal["fail", "acceptable", "strong", "very_good"]

# Lower bounds, highest first; a value on a boundary belongs to the higher grade.
PHASE_GRADES: tuple[tuple[float, Grade], ...] = (
    (90.0, "very_good"),
    (60.0, "strong"),
    (30.0, "acceptable"),
)

# The English words (msgids): a headline or label, and inside a sentence.
GRADE_WORDS: dict[Grade, str] = {
    "fail": N_("Fail: damping insufficient"),
    "acceptable": N_("Acceptable"),
    "strong": N_("Strong (good)"),
    "very_good": N_("Very good"),
}
GRADE_SHORT: dict[Grade, str] = {
    "fail": N_("fail"),
    "acceptable": N_("acceptable"),
    "strong": N_("strong"),
    "very_good": N_("very good"),
}


def grade_words(grade: Grade, language: Language = DEFAULT_LANGUAGE) -> str:
    """A grade's headline words in `language`."""
    return gettext(language, GRADE_WORDS[grade])


def grade_short(grade: Grade, language: Language = DEFAULT_LANGUAGE) -> str:
    """A grade's word inside a sentence in `language` ("very good")."""
    return gettext(language, GRADE_SHORT[grade])


PHASE_SCHEME_SOURCE = "phase-angle method, grading of its proposers (30/60/90 deg)"


def grade_phi_min(phi_min_deg: float) -> Grade:
    """Grade of a corrected Phi_min in degrees."""
    for bound, grade in PHASE_GRADES:
        if phi_min_deg >= bound:
            return grade
    return "fail"


@dataclass(frozen=True)
class EgeaProfile:
    """The EGEA SPECSUS2018 profile for phase-shift testers."""

    source: str = "EGEA SPECSUS2018, phase-shift testers"
    band_hz: tuple[float, float] = (6.0, 18.0)
    phi_min_threshold_deg: float = 35.0
    max_relative_phi_min_pct: float = 30.0
    max_relative_rfa_max_pct: float = 30.0
    max_relative_rigidity_pct: float = 35.0

    def passes(self, phi_min_deg: float) -> bool:
        return phi_min_deg >= self.phi_min_threshold_deg


EGEA = EgeaProfile()


def relative_difference_pct(v1: float, v2: float) -> float:
    """D = |V1 - V2| / max(V1, V2) * 100 (EGEA left/right criterion)."""
    top = max(v1, v2)
    if top <= 0:
        return 0.0 if v1 == v2 else 100.0
    return abs(v1 - v2) / top * 100.0
