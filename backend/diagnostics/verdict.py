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
from backend.diagnostics.grading import EGEA, GRADE_SHORT, PHASE_GRADES, grade_words
from backend.diagnostics.lateral import condition_words, retest_words
from backend.diagnostics.result import SEVERITY_ORDER, AnalysisResult, Severity, Verdict
from backend.i18n import DEFAULT_LANGUAGE, N_, Language, Msg, gettext, text

AxleName = Literal["front", "rear"]
AXLE_OF_WHEEL: dict[str, AxleName] = {"FL": "front", "FR": "front", "RL": "rear", "RR": "rear"}
AXLE_WHEELS: dict[AxleName, tuple[str, str]] = {"front": ("FL", "FR"), "rear": ("RL", "RR")}
FAIL_BELOW_DEG = PHASE_GRADES[-1][0]
JOINT_ACTIONS = {
    "ball_joint_backlash": N_(
        "inspect the {wheel} ball joint for play and replace it if confirmed"
    ),
    "bush_damage": N_("inspect the {wheel} arm bushes and replace the damaged ones"),
    "strut_mount_backlash": N_("inspect the {wheel} strut top mount bearing for play"),
}
AXLE_WORDS: dict[str, str] = {"front": N_("Front axle"), "rear": N_("Rear axle")}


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


def _deg(x: float, language: Language = DEFAULT_LANGUAGE) -> str:
    return Msg("{x:.1f}°", x=x).render(language)


def _short(grade: str, language: Language) -> str:
    return gettext(language, GRADE_SHORT[grade])  # type: ignore[index]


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


def wheel_findings(r: AnalysisResult, language: Language = DEFAULT_LANGUAGE) -> list[Finding]:
    """Everything found on one wheel, in the order of the rules (at least one finding).

    The words are in `language`; codes and severities are the same in every language.
    """
    lang = language
    wheel = r.wheel or gettext(lang, "the wheel")
    axle = AXLE_OF_WHEEL.get(r.wheel or "", "")
    dq = r.data_quality
    failed = [text(c.words, lang) for c in dq.checks if not c.passed]
    why = "; ".join(failed) or gettext(lang, "the recording does not support a diagnosis")
    if dq.status == "unusable":
        return [
            Finding(
                "retest_data_quality",
                "retest",
                Msg("Re-test: the recording is unusable ({why})", why=why).render(lang),
                Msg("re-test {wheel}: {why}", wheel=wheel, why=why).render(lang),
                gettext(lang, "re-test, recording unusable"),
                wheel,
            )
        ]
    out = _joint_play_findings(r, wheel, lang) if r.test_kind == "joint_play" else []
    if r.test_kind == "phase":
        out += _phase_findings(r, wheel, axle, lang)
    if dq.status == "doubtful":
        out.append(
            Finding(
                "retest_data_quality",
                "advisory",
                Msg("Recording doubtful: {why}", why=why).render(lang),
                Msg("re-test {wheel} to confirm the result: {why}", wheel=wheel, why=why).render(
                    lang
                ),
                gettext(lang, "recording doubtful"),
                wheel,
                headlines=False,
            )
        )
    return out


def _replace_both(axle: str, lang: Language) -> str:
    if axle == "front":
        return gettext(lang, "replace both front dampers (dampers are replaced in pairs)")
    if axle == "rear":
        return gettext(lang, "replace both rear dampers (dampers are replaced in pairs)")
    return gettext(lang, "replace both dampers (dampers are replaced in pairs)")


def _contact_words(r: AnalysisResult, lang: Language) -> str | None:
    contact = next((w for w in r.warnings if w.code == "contact_loss"), None)
    return None if contact is None else text(contact.words, lang)


def _phase_findings(r: AnalysisResult, wheel: str, axle: str, lang: Language) -> list[Finding]:
    """The damper, friction, tyre and contact rules of a phase-angle test."""
    replace = _replace_both(axle, lang)
    if r.phi_min_deg is None:
        # The tyre left the plate in the band: no phase minimum to judge, the wheel fails.
        contact = _contact_words(r, lang)
        headline = (
            Msg("Wheel fails: the tyre lost contact with the plate ({why})", why=contact)
            if contact is not None
            else Msg("Wheel fails: the tyre lost contact with the plate")
        )
        return [
            Finding(
                "contact_loss",
                "fail",
                headline.render(lang),
                Msg(
                    "check the {wheel} tyre pressure and wheel load; if both are right, {replace}",
                    wheel=wheel,
                    replace=replace,
                ).render(lang),
                gettext(lang, "tyre lost contact"),
                wheel,
            )
        ]
    assert r.grade is not None  # a usable phase test with a phase minimum has a grade
    phi = r.phi_min_deg
    fr = r.friction
    friction_check = Msg(
        "check the {wheel} suspension for friction (bushes, joints, top mount)", wheel=wheel
    ).render(lang)
    fail_below = FAIL_BELOW_DEG
    out: list[Finding] = []
    if r.grade == "fail":
        # Final even while friction is pending: friction only raises Phi_min, so the damper
        # alone is no better than the measured value.
        out.append(
            Finding(
                "damper_worn",
                "fail",
                Msg(
                    "Damper worn: Φmin {phi:.1f}° (fail below {fail_below:.0f}°)",
                    phi=phi,
                    fail_below=fail_below,
                ).render(lang),
                replace,
                gettext(lang, "damper worn"),
                f"{wheel} {_deg(phi, lang)}",
            )
        )
    elif fr is not None and fr.status == "done" and fr.damper_only_grade == "fail":
        alone = fr.damper_only_phi_min_deg
        assert alone is not None
        out.append(
            Finding(
                "damper_worn_masked_by_friction",
                "fail",
                Msg(
                    "Damper worn, friction hides it: Φmin {phi:.1f}° measured, the damper alone "
                    "{alone:.1f}° (fail below {fail_below:.0f}°)",
                    phi=phi,
                    alone=alone,
                    fail_below=fail_below,
                ).render(lang),
                Msg(
                    "{friction_check} before replacing the damper; then {replace}",
                    friction_check=friction_check,
                    replace=replace,
                ).render(lang),
                gettext(lang, "damper worn, hidden by friction"),
                Msg(
                    "{wheel} {phi:.1f}° measured, {alone:.1f}° alone",
                    wheel=wheel,
                    phi=phi,
                    alone=alone,
                ).render(lang),
            )
        )
    elif fr is not None and fr.status == "pending":
        out.append(
            Finding(
                "friction_pending",
                "advisory",
                Msg(
                    "Φmin {phi:.1f}° ({grade} so far): friction still being computed, the "
                    "verdict follows",
                    phi=phi,
                    grade=_short(r.grade, lang),
                ).render(lang),
                gettext(lang, "wait for the friction result before deciding"),
                gettext(lang, "friction still being computed"),
                wheel,
            )
        )
    elif fr is not None and fr.status == "failed":
        out.append(
            Finding(
                "friction_unknown",
                "advisory",
                Msg(
                    "Φmin {phi:.1f}° ({grade}), but friction could not be separated: a worn "
                    "damper may be hidden",
                    phi=phi,
                    grade=_short(r.grade, lang),
                ).render(lang),
                Msg(
                    "analyse {wheel} again; if friction still cannot be separated, "
                    "{friction_check}",
                    wheel=wheel,
                    friction_check=friction_check,
                ).render(lang),
                gettext(lang, "friction not separated"),
                wheel,
            )
        )
    else:
        out += _damper_findings(r, wheel, axle, friction_check, lang)
    out += _tyre_and_contact_findings(r, wheel, lang)
    return out


def _damper_findings(
    r: AnalysisResult, wheel: str, axle: str, friction_check: str, lang: Language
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
        which = (
            Msg("the damper alone {deg:.1f}°", deg=judged)
            if alone is not None
            else Msg("Φmin {deg:.1f}°", deg=phi)
        )
        plan = {
            "front": N_("plan to replace both front dampers; re-test at the next service"),
            "rear": N_("plan to replace both rear dampers; re-test at the next service"),
        }.get(axle, N_("plan to replace both dampers; re-test at the next service"))
        out.append(
            Finding(
                "damper_weak",
                "advisory",
                Msg(
                    "Damper weak: {which}, below the EGEA {threshold:.0f}°",
                    which=which,
                    threshold=threshold,
                ).render(lang),
                gettext(lang, plan),
                gettext(lang, "damper weak"),
                f"{wheel} {_deg(judged, lang)}",
            )
        )
    else:
        grade = fr.damper_only_grade if alone is not None and fr is not None else r.grade
        assert grade is not None
        out.append(
            Finding(
                "damper_ok",
                "ok",
                Msg(
                    "Damper OK: Φmin {phi:.1f}° ({grade})", phi=phi, grade=_short(grade, lang)
                ).render(lang),
                None,
                gettext(lang, "dampers OK"),
                f"{wheel} {_deg(phi, lang)}",
            )
        )
    if fr is not None and fr.status == "done" and fr.warning:
        assert fr.phi_min_contribution_deg is not None and alone is not None
        out.append(
            Finding(
                "friction_high",
                "advisory",
                Msg(
                    "Suspension friction high: it adds {adds:.0f}° to Φmin (the damper alone "
                    "{alone:.1f}°)",
                    adds=fr.phi_min_contribution_deg,
                    alone=alone,
                ).render(lang),
                friction_check,
                gettext(lang, "suspension friction high"),
                wheel,
            )
        )
    return out


def _tyre_and_contact_findings(r: AnalysisResult, wheel: str, lang: Language) -> list[Finding]:
    out: list[Finding] = []
    if r.tyre_rigidity_flag is not None and r.tyre_rigidity_n_per_mm is not None:
        low = r.tyre_rigidity_flag == "low"
        out.append(
            Finding(
                "tyre_pressure_check",
                "advisory",
                (
                    Msg(
                        "Check tyre pressure: tyre rigidity {rigidity:.0f} N/mm (low, normal "
                        "160–400 N/mm)",
                        rigidity=r.tyre_rigidity_n_per_mm,
                    )
                    if low
                    else Msg(
                        "Check tyre pressure: tyre rigidity {rigidity:.0f} N/mm (high, normal "
                        "160–400 N/mm)",
                        rigidity=r.tyre_rigidity_n_per_mm,
                    )
                ).render(lang),
                (
                    Msg(
                        "check the {wheel} tyre pressure (under-inflated?) and re-test", wheel=wheel
                    )
                    if low
                    else Msg(
                        "check the {wheel} tyre pressure (over-inflated?) and re-test", wheel=wheel
                    )
                ).render(lang),
                gettext(lang, "check tyre pressure"),
                wheel,
            )
        )
    contact = _contact_words(r, lang)
    if contact is not None:
        out.append(
            Finding(
                "contact_loss",
                "retest",
                Msg("Re-test: the tyre lost contact with the plate ({why})", why=contact).render(
                    lang
                ),
                Msg(
                    "check the {wheel} tyre pressure and wheel load, then re-test", wheel=wheel
                ).render(lang),
                gettext(lang, "tyre lost contact"),
                wheel,
            )
        )
    return out


def _joint_play_findings(r: AnalysisResult, wheel: str, lang: Language) -> list[Finding]:
    """A lateral-mode test: joint play suspected, none found, or no model to name one."""
    lat = r.lateral
    assert lat is not None
    if lat.condition is None:
        return [
            Finding(
                "joint_play_not_classified",
                "advisory",
                gettext(
                    lang,
                    "Joint-play test: no condition named (the vehicle has no MacPherson model)",
                ),
                gettext(lang, "assign the vehicle's MacPherson model and analyse the test again"),
                gettext(lang, "joint play not classified"),
                wheel,
            )
        ]
    if lat.condition == "inconclusive":
        # The car's ordinary variation and play fit alike: say what settles it.
        settle = retest_words(lat.recommended_mode, lang)
        suspected = lat.warning is not None
        headline = (
            Msg("Joint play suspected, joint inconclusive: {settle}", settle=settle)
            if suspected
            else Msg("Joint play inconclusive: {settle}", settle=settle)
        )
        return [
            Finding(
                "joint_play_inconclusive",
                "fail" if suspected else "retest",
                headline.render(lang),
                Msg("{settle} ({wheel})", settle=settle, wheel=wheel).render(lang),
                gettext(lang, "joint play inconclusive"),
                wheel,
            )
        ]
    if lat.warning is not None and lat.condition != "good":
        words = condition_words(lat.condition, lang)
        headline = (
            Msg(
                "Joint play suspected: {words} ({confidence:.0%})",
                words=words,
                confidence=lat.confidence,
            )
            if lat.confidence is not None
            else Msg("Joint play suspected: {words}", words=words)
        )
        action = Msg(
            JOINT_ACTIONS.get(lat.condition, N_("inspect the {wheel} suspension joints")),
            wheel=wheel,
        )
        return [
            Finding(
                "joint_play_suspected",
                "fail",
                headline.render(lang),
                action.render(lang),
                Msg("joint play suspected, {words}", words=words).render(lang),
                wheel,
            )
        ]
    return [
        Finding(
            "joint_play_ok",
            "ok",
            gettext(
                lang,
                "No joint play found: W_y within this measurement's scatter of the sound corner",
            ),
            None,
            gettext(lang, "no joint play"),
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


def wheel_verdict(r: AnalysisResult, language: Language = DEFAULT_LANGUAGE) -> Verdict:
    """One wheel's verdict: the worst finding's headline and every finding's action."""
    findings = wheel_findings(r, language)
    top = _worst(findings)
    actions = _ordered_actions(findings)
    return Verdict(
        code=top.code,
        severity=top.severity,
        headline=top.headline,
        action="; ".join(actions) or None,
    )


def judged(r: AnalysisResult, language: Language = DEFAULT_LANGUAGE) -> AnalysisResult:
    """The result with its verdict (re)computed from what it holds now, in `language`."""
    return r.model_copy(update={"verdict": wheel_verdict(r, language)})


def in_language(r: AnalysisResult, language: Language = DEFAULT_LANGUAGE) -> AnalysisResult:
    """The result judged now, its words for people in `language`; codes unchanged.

    Warnings, data-quality checks, friction and joint-play words are worded again from
    their stored templates (a result stored before languages keeps its English); the
    grade words and the verdict come from their codes and rules. English: `judged(r)`.
    """
    if language == DEFAULT_LANGUAGE:
        return judged(r)
    dq = r.data_quality
    update: dict[str, object] = {
        "warnings": [w.in_language(language) for w in r.warnings],
        "data_quality": dq.model_copy(
            update={"checks": [c.in_language(language) for c in dq.checks]}
        ),
        "verdict": wheel_verdict(r, language),
    }
    if r.grade is not None:
        update["grade_words"] = grade_words(r.grade, language)
    if r.friction is not None:
        update["friction"] = r.friction.in_language(language)
    if r.lateral is not None:
        update["lateral"] = r.lateral.in_language(language)
    return r.model_copy(update=update)


def _imbalance(crit: AxleCriteria, axle: AxleName, lang: Language) -> Finding:
    parts = [
        (crit.phi_min_pct, crit.phi_min_limit_pct, "Φmin"),
        (crit.rfa_max_pct, crit.rfa_max_limit_pct, "RFAmax"),
        (crit.rigidity_pct, crit.rigidity_limit_pct, gettext(lang, "tyre rigidity")),
    ]
    over = [
        Msg("{name} {pct:.0f} % (limit {limit:.0f} %)", name=name, pct=d, limit=lim).render(lang)
        for d, lim, name in parts
        if d > lim
    ]
    tyres_only = crit.phi_min_pct <= crit.phi_min_limit_pct and (
        crit.rfa_max_pct <= crit.rfa_max_limit_pct
    )
    if axle == "front":
        action = (
            N_("check both front tyres (pressure, size, wear) and re-test")
            if tyres_only
            else N_("replace both front dampers (left and right differ beyond the EGEA limit)")
        )
    else:
        action = (
            N_("check both rear tyres (pressure, size, wear) and re-test")
            if tyres_only
            else N_("replace both rear dampers (left and right differ beyond the EGEA limit)")
        )
    return Finding(
        "left_right_imbalance",
        "fail",
        Msg("Left/right imbalance: {over}", over=", ".join(over)).render(lang),
        gettext(lang, action),
        gettext(lang, "left/right imbalance"),
        ", ".join(over),
    )


SEVERITY_WORDS: dict[Severity, str] = {
    "ok": N_("OK"),
    "advisory": N_("needs attention"),
    "retest": N_("needs a re-test"),
    "fail": N_("fails"),
}


def axle_verdict(
    axle: AxleName,
    left: AnalysisResult | None,
    right: AnalysisResult | None,
    criteria: AxleCriteria | None,
    language: Language = DEFAULT_LANGUAGE,
) -> AxleVerdict:
    """One axle's verdict from its wheels' results (None: not tested) and the EGEA criteria.

    A failing damper fails the axle whatever the balance; the criteria add an imbalance.
    """
    lang = language
    findings: list[Finding] = []
    for wheel, r in zip(AXLE_WHEELS[axle], (left, right), strict=True):
        if r is None:
            findings.append(
                Finding(
                    "wheel_not_tested",
                    "advisory",
                    Msg("{wheel} not tested", wheel=wheel).render(lang),
                    Msg(
                        "test {wheel} too: the left/right comparison needs both wheels",
                        wheel=wheel,
                    ).render(lang),
                    gettext(lang, "not tested"),
                    wheel,
                )
            )
        else:
            findings += wheel_findings(r, lang)
    if criteria is not None and not criteria.passed:
        findings.append(_imbalance(criteria, axle, lang))
    top = _worst(findings)
    same = [f for f in findings if f.headlines and f.severity == top.severity]
    parts: list[str] = []
    for code in dict.fromkeys(f.code for f in same):
        of_code = [f for f in same if f.code == code]
        parts.append(f"{of_code[0].short} ({', '.join(f.detail for f in of_code)})")
    return AxleVerdict(
        axle=axle,
        code=top.code,
        severity=top.severity,
        headline=Msg(
            "{axle} {state}: {parts}",
            axle=Msg(AXLE_WORDS[axle]),
            state=Msg(SEVERITY_WORDS[top.severity]),
            parts="; ".join(parts),
        ).render(lang),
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
