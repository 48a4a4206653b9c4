"""The technician's decision: a verdict and an action per wheel, axle and vehicle.

The one place of the rules; the CLI, the service views, the reports and (through the API)
the dashboard show what these functions return, never a verdict of their own. Friction
masking (domain.md section 6) is why the damper-only grade outranks the measured one: a
damper whose damper-only Phi_min fails is worn, whatever the measured Phi_min says.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from backend.diagnostics.axle import AxleCriteria
from backend.diagnostics.grading import EGEA, PHASE_GRADES
from backend.diagnostics.lateral import condition_words, retest_words
from backend.diagnostics.result import SEVERITY_ORDER, AnalysisResult, Severity, Verdict

AxleName = Literal["front", "rear"]
AXLE_OF_WHEEL: dict[str, AxleName] = {"FL": "front", "FR": "front", "RL": "rear", "RR": "rear"}
AXLE_WHEELS: dict[AxleName, tuple[str, str]] = {"front": ("FL", "FR"), "rear": ("RL", "RR")}
FAIL_BELOW_DEG = PHASE_GRADES[-1][0]
GRADE_SHORT = {
    "fail": "fail",
    "acceptable": "acceptable",
    "strong": "strong",
    "very_good": "very good",
}
JOINT_ACTIONS = {
    "ball_joint_backlash": "inspect the {wheel} ball joint for play and replace it if confirmed",
    "bush_damage": "inspect the {wheel} arm bushes and replace the damaged ones",
    "strut_mount_backlash": "inspect the {wheel} strut top mount bearing for play",
}


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class AxleVerdict(_Model):
    """One axle's decision: both wheels' findings and the EGEA left/right criteria together."""

    axle: AxleName
    code: str
    severity: Severity
    headline: str
    actions: list[str]


class VehicleVerdict(_Model):
    """The visit's decision: the worst axle's, with every axle's actions, worst first."""

    code: str
    severity: Severity
    headline: str
    actions: list[str] = Field(description="what to do, the most serious first")


@dataclass(frozen=True)
class Finding:
    """One thing found on a wheel or an axle.

    `short` and `detail` name it in an axle's headline ("damper worn", "RL 24.4°");
    `headlines` is False for a finding that only adds an action (a doubtful recording
    keeps its damper verdict).
    """

    code: str
    severity: Severity
    headline: str
    action: str | None
    short: str
    detail: str
    headlines: bool = True


def _rank(severity: Severity) -> int:
    return SEVERITY_ORDER.index(severity)


def _deg(x: float) -> str:
    return f"{x:.1f}°"


def _worst(findings: Sequence[Finding]) -> Finding:
    """The most serious finding that may headline; the first of equals (rule order)."""
    eligible = [f for f in findings if f.headlines]
    return max(eligible, key=lambda f: _rank(f.severity))  # max keeps the first of equals


def _ordered_actions(findings: Iterable[Finding]) -> list[str]:
    """Distinct actions, the most serious finding's first."""
    out: list[str] = []
    for f in sorted(findings, key=lambda f: -_rank(f.severity)):
        if f.action and f.action not in out:
            out.append(f.action)
    return out


def wheel_findings(r: AnalysisResult) -> list[Finding]:
    """Everything found on one wheel, in the order of the rules (at least one finding)."""
    wheel = r.wheel or "the wheel"
    axle = AXLE_OF_WHEEL.get(r.wheel or "", "")
    axle_words = f"{axle} " if axle else ""
    dq = r.data_quality
    failed = [c.message for c in dq.checks if not c.passed]
    why = "; ".join(failed) or "the recording does not support a diagnosis"
    if dq.status == "unusable":
        return [
            Finding(
                "retest_data_quality",
                "retest",
                f"Re-test: the recording is unusable ({why})",
                f"re-test {wheel}: {why}",
                "re-test, recording unusable",
                wheel,
            )
        ]
    out = _joint_play_findings(r, wheel) if r.test_kind == "joint_play" else []
    if r.test_kind == "phase":
        out += _phase_findings(r, wheel, axle_words)
    if dq.status == "doubtful":
        out.append(
            Finding(
                "retest_data_quality",
                "advisory",
                f"Recording doubtful: {why}",
                f"re-test {wheel} to confirm the result: {why}",
                "recording doubtful",
                wheel,
                headlines=False,
            )
        )
    return out


def _phase_findings(r: AnalysisResult, wheel: str, axle_words: str) -> list[Finding]:
    """The damper, friction, tyre and contact rules of a phase-angle test."""
    replace = f"replace both {axle_words}dampers (dampers are replaced in pairs)"
    contact = next((w for w in r.warnings if w.code == "contact_loss"), None)
    if r.phi_min_deg is None:
        # The tyre left the plate in the band: no phase minimum to judge, the wheel fails.
        why = f" ({contact.message})" if contact is not None else ""
        return [
            Finding(
                "contact_loss",
                "fail",
                f"Wheel fails: the tyre lost contact with the plate{why}",
                f"check the {wheel} tyre pressure and wheel load; if both are right, {replace}",
                "tyre lost contact",
                wheel,
            )
        ]
    assert r.grade is not None  # a usable phase test with a phase minimum has a grade
    phi = r.phi_min_deg
    fr = r.friction
    friction_check = f"check the {wheel} suspension for friction (bushes, joints, top mount)"
    out: list[Finding] = []
    if r.grade == "fail":
        # Final even while friction is pending: friction only raises Phi_min, so the damper
        # alone is no better than the measured value.
        out.append(
            Finding(
                "damper_worn",
                "fail",
                f"Damper worn: Φmin {_deg(phi)} (fail below {FAIL_BELOW_DEG:.0f}°)",
                replace,
                "damper worn",
                f"{wheel} {_deg(phi)}",
            )
        )
    elif fr is not None and fr.status == "done" and fr.damper_only_grade == "fail":
        alone = fr.damper_only_phi_min_deg
        assert alone is not None
        out.append(
            Finding(
                "damper_worn_masked_by_friction",
                "fail",
                f"Damper worn, friction hides it: Φmin {_deg(phi)} measured, the damper alone "
                f"{_deg(alone)} (fail below {FAIL_BELOW_DEG:.0f}°)",
                f"{friction_check} before replacing the damper; then {replace}",
                "damper worn, hidden by friction",
                f"{wheel} {_deg(phi)} measured, {_deg(alone)} alone",
            )
        )
    elif fr is not None and fr.status == "pending":
        out.append(
            Finding(
                "friction_pending",
                "advisory",
                f"Φmin {_deg(phi)} ({GRADE_SHORT[r.grade]} so far): friction still being "
                "computed, the verdict follows",
                "wait for the friction result before deciding",
                "friction still being computed",
                wheel,
            )
        )
    elif fr is not None and fr.status == "failed":
        out.append(
            Finding(
                "friction_unknown",
                "advisory",
                f"Φmin {_deg(phi)} ({GRADE_SHORT[r.grade]}), but friction could not be "
                "separated: a worn damper may be hidden",
                f"analyse {wheel} again; if friction still cannot be separated, {friction_check}",
                "friction not separated",
                wheel,
            )
        )
    else:
        out += _damper_findings(r, wheel, axle_words, replace, friction_check)
    out += _tyre_and_contact_findings(r, wheel)
    return out


def _damper_findings(
    r: AnalysisResult, wheel: str, axle_words: str, replace: str, friction_check: str
) -> list[Finding]:
    """A damper that passes: ok, weak (below the EGEA threshold), or passing with friction."""
    assert r.phi_min_deg is not None and r.grade is not None
    phi = r.phi_min_deg
    fr = r.friction
    alone = fr.damper_only_phi_min_deg if fr is not None and fr.status == "done" else None
    judged = alone if alone is not None else phi
    out: list[Finding] = []
    threshold = EGEA.phi_min_threshold_deg
    if not r.egea_pass or judged < threshold:
        which = f"the damper alone {_deg(judged)}" if alone is not None else f"Φmin {_deg(phi)}"
        out.append(
            Finding(
                "damper_weak",
                "advisory",
                f"Damper weak: {which}, below the EGEA {threshold:.0f}°",
                f"plan to replace both {axle_words}dampers; re-test at the next service",
                "damper weak",
                f"{wheel} {_deg(judged)}",
            )
        )
    else:
        grade = fr.damper_only_grade if alone is not None and fr is not None else r.grade
        assert grade is not None
        out.append(
            Finding(
                "damper_ok",
                "ok",
                f"Damper OK: Φmin {_deg(phi)} ({GRADE_SHORT[grade]})",
                None,
                "dampers OK",
                f"{wheel} {_deg(phi)}",
            )
        )
    if fr is not None and fr.status == "done" and fr.warning:
        assert fr.phi_min_contribution_deg is not None and alone is not None
        out.append(
            Finding(
                "friction_high",
                "advisory",
                f"Suspension friction high: it adds {fr.phi_min_contribution_deg:.0f}° to Φmin "
                f"(the damper alone {_deg(alone)})",
                friction_check,
                "suspension friction high",
                wheel,
            )
        )
    return out


def _tyre_and_contact_findings(r: AnalysisResult, wheel: str) -> list[Finding]:
    out: list[Finding] = []
    if r.tyre_rigidity_flag is not None and r.tyre_rigidity_n_per_mm is not None:
        inflation = "under" if r.tyre_rigidity_flag == "low" else "over"
        out.append(
            Finding(
                "tyre_pressure_check",
                "advisory",
                f"Check tyre pressure: tyre rigidity {r.tyre_rigidity_n_per_mm:.0f} N/mm "
                f"({r.tyre_rigidity_flag}, normal 160–400 N/mm)",
                f"check the {wheel} tyre pressure ({inflation}-inflated?) and re-test",
                "check tyre pressure",
                wheel,
            )
        )
    contact = next((w for w in r.warnings if w.code == "contact_loss"), None)
    if contact is not None:
        out.append(
            Finding(
                "contact_loss",
                "retest",
                f"Re-test: the tyre lost contact with the plate ({contact.message})",
                f"check the {wheel} tyre pressure and wheel load, then re-test",
                "tyre lost contact",
                wheel,
            )
        )
    return out


def _joint_play_findings(r: AnalysisResult, wheel: str) -> list[Finding]:
    """A lateral-mode test: joint play suspected, none found, or no model to name one."""
    lat = r.lateral
    assert lat is not None
    if lat.condition is None:
        return [
            Finding(
                "joint_play_not_classified",
                "advisory",
                "Joint-play test: no condition named (the vehicle has no MacPherson model)",
                "assign the vehicle's MacPherson model and analyse the test again",
                "joint play not classified",
                wheel,
            )
        ]
    if lat.condition == "inconclusive":
        # The car's ordinary variation and play fit alike: say what settles it.
        settle = retest_words(lat.recommended_mode)
        suspected = lat.warning is not None
        return [
            Finding(
                "joint_play_inconclusive",
                "fail" if suspected else "retest",
                f"Joint play {'suspected, joint ' if suspected else ''}inconclusive: {settle}",
                f"{settle} ({wheel})",
                "joint play inconclusive",
                wheel,
            )
        ]
    if lat.warning is not None and lat.condition != "good":
        words = condition_words(lat.condition)
        confidence = f" ({lat.confidence:.0%})" if lat.confidence is not None else ""
        return [
            Finding(
                "joint_play_suspected",
                "fail",
                f"Joint play suspected: {words}{confidence}",
                JOINT_ACTIONS.get(lat.condition, "inspect the {wheel} suspension joints").format(
                    wheel=wheel
                ),
                f"joint play suspected, {words}",
                wheel,
            )
        ]
    return [
        Finding(
            "joint_play_ok",
            "ok",
            "No joint play found: W_y within this measurement's scatter of the sound corner",
            None,
            "no joint play",
            wheel,
        )
    ]


def axle_of_pair(left: str | None, right: str | None) -> AxleName:
    """The axle two recordings are the left and right wheels of; ValueError if they are not.

    Two recordings of one wheel are a re-test, never an axle.
    """
    if left is not None and left == right:
        raise ValueError(
            f"both recordings are of wheel {left}: an axle needs its left and its right "
            "wheel (a second recording of a wheel is a re-test, analyse it on its own)"
        )
    for axle, pair in AXLE_WHEELS.items():
        if (left, right) == pair:
            return axle
    raise ValueError(
        f"the recordings are of wheels {left} and {right}: give the left wheel's recording "
        "first and the right wheel's second, of one axle (FL FR or RL RR)"
    )


def wheel_verdict(r: AnalysisResult) -> Verdict:
    """One wheel's verdict: the worst finding's headline and every finding's action."""
    findings = wheel_findings(r)
    top = _worst(findings)
    actions = _ordered_actions(findings)
    return Verdict(
        code=top.code,
        severity=top.severity,
        headline=top.headline,
        action="; ".join(actions) or None,
    )


def judged(r: AnalysisResult) -> AnalysisResult:
    """The result with its verdict (re)computed from what it holds now."""
    return r.model_copy(update={"verdict": wheel_verdict(r)})


def _imbalance(crit: AxleCriteria, axle: AxleName) -> Finding:
    parts = [
        (crit.phi_min_pct, crit.phi_min_limit_pct, "Φmin"),
        (crit.rfa_max_pct, crit.rfa_max_limit_pct, "RFAmax"),
        (crit.rigidity_pct, crit.rigidity_limit_pct, "tyre rigidity"),
    ]
    over = [f"{name} {d:.0f} % (limit {lim:.0f} %)" for d, lim, name in parts if d > lim]
    tyres_only = crit.phi_min_pct <= crit.phi_min_limit_pct and (
        crit.rfa_max_pct <= crit.rfa_max_limit_pct
    )
    action = (
        f"check both {axle} tyres (pressure, size, wear) and re-test"
        if tyres_only
        else f"replace both {axle} dampers (left and right differ beyond the EGEA limit)"
    )
    return Finding(
        "left_right_imbalance",
        "fail",
        f"Left/right imbalance: {', '.join(over)}",
        action,
        "left/right imbalance",
        ", ".join(over),
    )


SEVERITY_WORDS: dict[Severity, str] = {
    "ok": "OK",
    "advisory": "needs attention",
    "retest": "needs a re-test",
    "fail": "fails",
}


def axle_verdict(
    axle: AxleName,
    left: AnalysisResult | None,
    right: AnalysisResult | None,
    criteria: AxleCriteria | None,
) -> AxleVerdict:
    """One axle's verdict from its wheels' results (None: not tested) and the EGEA criteria.

    A failing damper fails the axle whatever the balance; the criteria add an imbalance.
    """
    findings: list[Finding] = []
    for wheel, r in zip(AXLE_WHEELS[axle], (left, right), strict=True):
        if r is None:
            findings.append(
                Finding(
                    "wheel_not_tested",
                    "advisory",
                    f"{wheel} not tested",
                    f"test {wheel} too: the left/right comparison needs both wheels",
                    "not tested",
                    wheel,
                )
            )
        else:
            findings += wheel_findings(r)
    if criteria is not None and not criteria.passed:
        findings.append(_imbalance(criteria, axle))
    top = _worst(findings)
    same = [f for f in findings if f.headlines and f.severity == top.severity]
    parts: list[str] = []
    for code in dict.fromkeys(f.code for f in same):
        of_code = [f for f in same if f.code == code]
        parts.append(f"{of_code[0].short} ({', '.join(f.detail for f in of_code)})")
    name = axle.capitalize()
    return AxleVerdict(
        axle=axle,
        code=top.code,
        severity=top.severity,
        headline=f"{name} axle {SEVERITY_WORDS[top.severity]}: {'; '.join(parts)}",
        actions=_ordered_actions(findings),
    )


def vehicle_verdict(axles: Sequence[AxleVerdict]) -> VehicleVerdict | None:
    """The visit's verdict: the worst axle's code, every worst axle's headline, all actions.

    None when no axle was tested.
    """
    if not axles:
        return None
    worst = max(_rank(a.severity) for a in axles)
    top = [a for a in axles if _rank(a.severity) == worst]
    actions: list[str] = []
    for a in sorted(axles, key=lambda a: -_rank(a.severity)):
        actions += [x for x in a.actions if x not in actions]
    return VehicleVerdict(
        code=top[0].code,
        severity=top[0].severity,
        headline="; ".join(a.headline for a in top),
        actions=actions,
    )
