"""A data-quality finding and how findings become the result's verdict and warnings."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal

from backend.diagnostics.result import DataCheck, DataQuality, Notice
from backend.i18n import Msg

# note: said in the warnings, the result stays trustworthy (e.g. hum removed);
# doubtful: graded, but the technician should check what the message says;
# unusable: no grade.
Severity = Literal["note", "doubtful", "unusable"]
_RANK: dict[str, int] = {"note": 0, "doubtful": 1, "unusable": 2}


@dataclass(frozen=True)
class Finding:
    """One check's outcome; a failed one also becomes a warning with the same code."""

    code: str
    passed: bool
    value: float | None
    limit: Msg | str | float | None
    message: Msg  # the words for people (the catalogue's template and its parameters)
    severity: Severity = "doubtful"
    # What a check that cannot be settled adds to Phi_min's uncertainty, deg (1 sigma,
    # added in quadrature): the result then states how far Phi_min may really be off.
    extra_phi_min_uncertainty_deg: float = 0.0

    @classmethod
    def ok(
        cls, code: str, value: float | None, limit: Msg | str | float | None, message: Msg
    ) -> Finding:
        """A passed check."""
        return cls(code, True, value, limit, message)

    @classmethod
    def fail(
        cls,
        code: str,
        value: float | None,
        limit: Msg | str | float | None,
        message: Msg,
        severity: Severity = "doubtful",
        extra_phi_min_uncertainty_deg: float = 0.0,
    ) -> Finding:
        """A failed check: said in the warnings; `severity` sets what it does to the status."""
        return cls(code, False, value, limit, message, severity, extra_phi_min_uncertainty_deg)


def plain(x: float | None, digits: int = 2) -> float | None:
    """A finite number as a plain rounded float (no numpy scalar in the JSON)."""
    return None if x is None else round(float(x), digits)


def data_quality(findings: Iterable[Finding]) -> DataQuality:
    """The verdict: the worst severity among the failed checks ("note" counts as ok)."""
    items = list(findings)
    worst = max((_RANK[f.severity] for f in items if not f.passed), default=0)
    status = {0: "ok", 1: "doubtful", 2: "unusable"}[worst]
    checks = [
        DataCheck(
            code=f.code,
            passed=f.passed,
            value=f.value,
            limit=f.limit,
            message=f.message,  # type: ignore[arg-type]  # a Msg: worded, template kept
        )
        for f in items
    ]
    return DataQuality(status=status, checks=checks)  # type: ignore[arg-type]


def warnings_of(findings: Iterable[Finding]) -> list[Notice]:
    """Every failed check as a warning with its own code."""
    return [
        Notice(code=f.code, message=f.message)  # type: ignore[arg-type]
        for f in findings
        if not f.passed
    ]
