"""The customer's PDF inspection report of one visit: the verdict first, one A4 page.

Layout: the workshop's letterhead, the vehicle, the visit's verdict and actions in large
type, then per axle its verdict, a table of its wheels beside its Phi(f) plot, the previous
visit for comparison, and a footer with the page number on every page.

Every word is in the reader's language (English, German, Polish: the gettext domain
`report`, see `backend.reports.words`; the terms of docs/glossary.md); the analysis' own
words (verdicts, actions, data-quality messages) come as it gives them. Text is set in
DejaVu Sans, the TrueType font matplotlib ships, embedded as a subset, so that Φ, θ, °,
the German and the Polish letters print; the figures use the same family.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from datetime import datetime
from functools import partial

from reportlab.lib import colors
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import ParagraphStyle
from reportlab.lib.units import mm
from reportlab.lib.utils import ImageReader
from reportlab.pdfbase import pdfmetrics
from reportlab.pdfbase.ttfonts import TTFont
from reportlab.pdfgen.canvas import Canvas
from reportlab.platypus import (
    Image,
    KeepTogether,
    Paragraph,
    SimpleDocTemplate,
    Spacer,
    Table,
    TableStyle,
)

from backend.diagnostics.axle import axle_criteria
from backend.diagnostics.result import AnalysisResult, DataQuality, FrictionResult, Severity
from backend.diagnostics.verdict import AxleVerdict, VehicleVerdict
from backend.i18n import DEFAULT_LANGUAGE, N_, Language
from backend.reports.figures import (
    FONT_FILES,
    GRADE_LABELS,
    condition_label,
    lateral_plot_png,
    phase_plot_png,
)
from backend.reports.words import (
    DASH,
    NBSP,
    day,
    degrees,
    gettext,
    grouped,
    in_context,
    listing,
    local_time,
    moment,
    number,
    percent,
    say,
    unit,
)

FONT, FONT_BOLD = "DejaVuSans", "DejaVuSans-Bold"
pdfmetrics.registerFont(TTFont(FONT, FONT_FILES["regular"]))
pdfmetrics.registerFont(TTFont(FONT_BOLD, FONT_FILES["bold"]))
pdfmetrics.registerFontFamily(FONT, normal=FONT, bold=FONT_BOLD, italic=FONT, boldItalic=FONT_BOLD)

PAGE_W, PAGE_H = A4
MARGIN = 14 * mm
CONTENT_W = PAGE_W - 2 * MARGIN
# The axle block: a table of the wheels (label column + one per wheel) beside the plot.
LABEL_W = 27 * mm
WHEEL_W = 34 * mm
PLOT_W = CONTENT_W - LABEL_W - 2 * WHEEL_W - 3 * mm
PLOT_H = 56 * mm
LOGO_MAX = (34 * mm, 16 * mm)

SEVERITY_COLOURS: dict[Severity, str] = {
    "ok": "#1e8449",
    "advisory": "#8a5a00",
    "retest": "#1f4e79",
    "fail": "#b23000",
}
AXLES = (
    (N_("Front axle"), "front", "FL", "FR"),
    (N_("Rear axle"), "rear", "RL", "RR"),
)
JOINT_PLAY_NO_GRADE = N_("joint-play test (lateral mode): no phase-angle grade")
# What settles an inconclusive joint-play case: a platform mode (the result's
# recommended_mode) and what that mode does to the wheel.
RETEST_WORDS = {
    "vertical": N_(
        "test the wheel again in the vertical platform mode (the wheel moved up and down only)"
    ),
    "lateral": N_(
        "test the wheel again in the lateral platform mode (the wheel moved sideways only)"
    ),
    "mixed": N_(
        "test the wheel again in the mixed platform mode (up and down and sideways at once)"
    ),
}
NO_RETEST_MODE = N_(
    "no platform mode tells the likely conditions apart: inspect the joints by hand"
)
DATA_STATUS = {
    "ok": N_("usable"),
    "doubtful": N_("doubtful"),
    "unusable": N_("unusable, no grade"),
}
RIGIDITY_FLAGS = {"low": N_("low"), "high": N_("high")}


@dataclass(frozen=True)
class WheelEntry:
    """One wheel's current measurement as the report shows it."""

    wheel: str
    result: AnalysisResult


@dataclass(frozen=True)
class WorkshopInfo:
    """The letterhead: the workshop's name, address and logo, and its time zone."""

    name: str
    address: str | None = None
    logo_png: bytes | None = None
    time_zone: str = "UTC"


@dataclass(frozen=True)
class PreviousVisit:
    """The vehicle's visit before this one: when, each wheel's Phi_min, its verdict."""

    tested_at: datetime
    phi_min_deg: dict[str, float | None]
    headline: object | None  # the verdict's headline: text, or a Msg of the analysis


@dataclass(frozen=True)
class ReportData:
    """Everything an inspection report prints, gathered by the caller from storage."""

    workshop: WorkshopInfo
    vin: str
    registration: str | None
    make: str | None
    model: str | None
    odometer_km: float | None
    tested_at: datetime
    stand_id: str | None
    technician: str | None
    code_version: str
    tyre_pressures_bar: dict[str, float] = field(default_factory=dict)
    wheels: list[WheelEntry] = field(default_factory=list)
    axle_verdicts: list[AxleVerdict] = field(default_factory=list)
    vehicle_verdict: VehicleVerdict | None = None
    previous: PreviousVisit | None = None


def report_filename(registration: str | None, vin: str, tested_at: datetime, tz: str) -> str:
    """`inspection-<registration or VIN>-<local date>.pdf`, safe in a header."""
    who = "".join(ch for ch in (registration or vin) if ch.isalnum() or ch == "-") or vin
    return f"inspection-{who}-{local_time(tested_at, tz):%Y-%m-%d}.pdf"


def _styles() -> dict[str, ParagraphStyle]:
    base = ParagraphStyle("base", fontName=FONT, fontSize=8.5, leading=10.5)

    def style(name: str, **kw: object) -> ParagraphStyle:
        return ParagraphStyle(name, parent=base, **kw)  # type: ignore[arg-type]

    return {
        "body": base,
        "cell": style("cell", fontSize=7.5, leading=9),
        "small": style("small", fontSize=7, leading=8.5, textColor=colors.HexColor("#444444")),
        "title": style("title", fontName=FONT_BOLD, fontSize=13, leading=16, alignment=2),
        "when": style("when", fontSize=9, leading=11, alignment=2),
        "shop": style("shop", fontName=FONT_BOLD, fontSize=11, leading=13),
        "verdict": style("verdict", fontName=FONT_BOLD, fontSize=14, leading=17.5),
        "action": style("action", fontSize=10.5, leading=13, leftIndent=5 * mm),
        "h2": style("h2", fontName=FONT_BOLD, fontSize=11, leading=13, spaceBefore=2 * mm),
        "axle": style("axle", fontName=FONT_BOLD, fontSize=9, leading=11),
        "big": style("big", fontName=FONT_BOLD, fontSize=12, leading=14),
        "sim": style("sim", fontName=FONT_BOLD, textColor=colors.HexColor("#6c3483")),
    }


def _table_style(commands: list[tuple]) -> TableStyle:
    """A table's style; its plain-string cells (the empty ones) set in DejaVu Sans too."""
    return TableStyle([("FONTNAME", (0, 0), (-1, -1), FONT), *commands])


def _coloured(text: str, severity: Severity) -> str:
    return f'<font color="{SEVERITY_COLOURS[severity]}">{_esc(text)}</font>'


def _esc(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _cap(text: str) -> str:
    return text[:1].upper() + text[1:]


def grade_label(res: AnalysisResult, language: Language) -> str:
    """The wheel's grade as the report prints it after Φmin ("Strong (good)")."""
    if res.grade in GRADE_LABELS:
        return gettext(language, GRADE_LABELS[res.grade])
    return say(language, res.grade_words)


def friction_sentence(fr: FrictionResult | None, language: Language = DEFAULT_LANGUAGE) -> str:
    """The friction finding of a wheel, in one short sentence."""
    if fr is None or fr.status == "unavailable":
        return gettext(language, "not separated")
    if fr.status == "pending":
        return gettext(language, "still being computed")
    if fr.status == "failed":
        return gettext(language, "could not be separated")
    if fr.status == "undetermined":
        return gettext(language, "not told apart from damping: the grade stands for both together")
    assert fr.estimate_n is not None and fr.phi_min_contribution_deg is not None
    force = unit(fr.estimate_n, "N", language, 0)
    adds = degrees(fr.phi_min_contribution_deg, language, 0)
    if fr.warning:
        return gettext(
            language, "about {force}, adds {angle} to Φmin; damper alone {alone}"
        ).format(force=force, angle=adds, alone=degrees(fr.damper_only_phi_min_deg, language, 0))
    return gettext(language, "about {force}, adds {angle} to Φmin").format(force=force, angle=adds)


def retest_sentence(mode: str | None, language: Language = DEFAULT_LANGUAGE) -> str:
    """What settles an inconclusive joint-play case, in words (the recommended mode)."""
    if mode is None:
        return gettext(language, NO_RETEST_MODE)
    known = RETEST_WORDS.get(mode)
    return gettext(language, known) if known else mode


def joint_play_verdict(res: AnalysisResult, language: Language = DEFAULT_LANGUAGE) -> str:
    """A joint-play test's finding in a few words: the condition and its confidence."""
    lat = res.lateral
    assert lat is not None
    if lat.condition is None:
        return gettext(language, "no vehicle model: no condition named")
    if lat.condition == "inconclusive":
        return gettext(language, "Inconclusive: {retest}").format(
            retest=retest_sentence(lat.recommended_mode, language)
        )
    condition = condition_label(lat.condition, language)
    if lat.confidence is None:
        return condition
    return gettext(language, "{condition} ({confidence} confidence)").format(
        condition=condition, confidence=percent(lat.confidence, language)
    )


def data_quality_sentence(dq: DataQuality, language: Language = DEFAULT_LANGUAGE) -> str:
    """What the data-quality checks found, in words a technician acts on."""
    failed = dq.failed
    if not failed:
        return gettext(language, "all checks passed")
    head = gettext(language, DATA_STATUS[dq.status])
    # A check's `words` (its message's template and parameters) where the analysis keeps
    # them, so the message is worded in the report's language; else the stored text.
    said = [say(language, getattr(c, "words", c.message)).rstrip(".") + "." for c in failed]
    return f"{head}: " + " ".join(said)


def skipped_sentence(
    entries: list[WheelEntry], language: Language = DEFAULT_LANGUAGE
) -> str | None:
    """Why the left/right criteria do not apply to an axle's two wheels, or None."""
    joint_play = [e.wheel for e in entries if e.result.test_kind == "joint_play"]
    no_phi = [e.wheel for e in entries if e.result.phi_min_deg is None]
    if len(joint_play) == 1:
        return gettext(
            language,
            "left/right criteria not applied: {wheel} was tested in the lateral mode "
            "(joint-play test, no phase-angle grade)",
        ).format(wheel=joint_play[0])
    if joint_play:
        return gettext(
            language,
            "left/right criteria not applied: {left} and {right} were tested in the lateral "
            "mode (joint-play test, no phase-angle grade)",
        ).format(left=joint_play[0], right=joint_play[1])
    if len(no_phi) == 1:
        return gettext(
            language, "left/right criteria not applied: {wheel} has no Φmin (see data quality)"
        ).format(wheel=no_phi[0])
    if no_phi:
        return gettext(
            language,
            "left/right criteria not applied: {left} and {right} have no Φmin (see data quality)",
        ).format(left=no_phi[0], right=no_phi[1])
    return None


def _header(data: ReportData, styles: dict[str, ParagraphStyle], language: Language) -> Table:
    """Letterhead: logo and workshop on the left, title and local time on the right."""
    shop: list[object] = [Paragraph(_esc(data.workshop.name), styles["shop"])]
    if data.workshop.address:
        shop += [
            Paragraph(_esc(line), styles["body"]) for line in data.workshop.address.splitlines()
        ]
    logo: object = ""
    logo_w = 0.0
    if data.workshop.logo_png:
        reader = ImageReader(io.BytesIO(data.workshop.logo_png))
        w, h = reader.getSize()
        scale = min(LOGO_MAX[0] / w, LOGO_MAX[1] / h)
        logo = Image(io.BytesIO(data.workshop.logo_png), width=w * scale, height=h * scale)
        logo_w = w * scale + 3 * mm
    tz = data.workshop.time_zone
    right = [
        Paragraph(_esc(gettext(language, "Suspension inspection")), styles["title"]),
        Paragraph(f"{_esc(moment(data.tested_at, language, tz))} ({_esc(tz)})", styles["when"]),
    ]
    t = Table(
        [[logo, shop, right]],
        colWidths=[logo_w, CONTENT_W * 0.42, CONTENT_W * 0.58 - logo_w],
    )
    t.setStyle(
        _table_style(
            [
                ("VALIGN", (0, 0), (-1, -1), "TOP"),
                ("LEFTPADDING", (0, 0), (-1, -1), 0),
                ("RIGHTPADDING", (0, 0), (-1, -1), 0),
                ("LINEBELOW", (0, 0), (-1, 0), 0.6, colors.HexColor("#888888")),
            ]
        )
    )
    return t


def _vehicle_facts(
    data: ReportData, styles: dict[str, ParagraphStyle], language: Language
) -> Table:
    pressures = listing(
        (f"{w} {unit(p, 'bar', language)}" for w, p in sorted(data.tyre_pressures_bar.items())),
        language,
    )
    car = " ".join(x for x in (data.make, data.model) if x) or DASH
    odometer = (
        DASH if data.odometer_km is None else f"{grouped(data.odometer_km, language)}{NBSP}km"
    )
    pairs = [
        (gettext(language, "Registration"), data.registration or DASH),
        (gettext(language, "VIN"), data.vin),
        (gettext(language, "Vehicle"), car),
        (gettext(language, "Odometer"), odometer),
        (gettext(language, "Technician"), data.technician or DASH),
        (gettext(language, "Stand"), data.stand_id or DASH),
        (gettext(language, "Tyre pressures"), pressures or DASH),
    ]
    cells = [
        Paragraph(f'<font color="#555555">{_esc(k)}</font><br/><b>{_esc(v)}</b>', styles["cell"])
        for k, v in pairs
    ]
    rows = [cells[:4], [*cells[4:], ""]]
    t = Table(rows, colWidths=[CONTENT_W / 4] * 4)
    t.setStyle(
        _table_style([("VALIGN", (0, 0), (-1, -1), "TOP"), ("LEFTPADDING", (0, 0), (-1, -1), 0)])
    )
    return t


def _verdict_block(
    verdict: VehicleVerdict | None, styles: dict[str, ParagraphStyle], language: Language
) -> list:
    """The visit's verdict and what to do, first and in large type."""
    if verdict is None:
        return [
            Paragraph(
                _esc(gettext(language, "No test of this visit could be judged.")),
                styles["verdict"],
            )
        ]
    out: list[object] = [
        Paragraph(_coloured(say(language, verdict.headline), verdict.severity), styles["verdict"])
    ]
    out += [
        Paragraph(f"{i}. {_esc(_cap(say(language, a)))}", styles["action"])
        for i, a in enumerate(verdict.actions, 1)
    ]
    return out


def _verdict_cell(res: AnalysisResult, language: Language) -> str:
    if res.verdict is None:
        return DASH
    return _coloured(say(language, res.verdict.headline), res.verdict.severity)


def _phase_rows(
    entries: list[WheelEntry], styles: dict[str, ParagraphStyle], language: Language
) -> list[list]:
    def p(text: str, style: str = "cell") -> Paragraph:
        return Paragraph(text, styles[style])

    rows: list[list[object]] = []

    def row(label: str, values: list[object]) -> None:
        rows.append([p(_esc(label)), *values])

    def rigidity(res: AnalysisResult) -> str:
        text = unit(res.tyre_rigidity_n_per_mm, "N/mm", language, 0)
        flag = res.tyre_rigidity_flag
        if flag:
            text += f" ({gettext(language, RIGIDITY_FLAGS[flag])})"
        return _esc(text)

    def egea(res: AnalysisResult) -> str:
        # "EGEA|" tells the translator which "pass" and "fail" these are (not the grade's).
        if res.egea_pass is None:
            return DASH
        if res.egea_pass:
            return _esc(in_context(gettext(language, "EGEA|pass")))
        fail = in_context(gettext(language, "EGEA|fail"))
        return f"<b>{_esc(fail)}</b>"

    row(gettext(language, "Verdict"), [p(_verdict_cell(e.result, language)) for e in entries])
    row(
        "Φmin",
        [
            p(
                f"<b>{degrees(e.result.phi_min_deg, language)}</b> "
                f"{_esc(grade_label(e.result, language))}"
            )
            for e in entries
        ],
    )
    row(
        gettext(language, "Friction"),
        [p(_esc(friction_sentence(e.result.friction, language))) for e in entries],
    )
    row("EGEA Φmin ≥ 35°", [p(egea(e.result)) for e in entries])
    row(
        gettext(language, "Data quality"),
        [p(_esc(data_quality_sentence(e.result.data_quality, language))) for e in entries],
    )
    row(
        "EUSAMA, RFAmax",
        [
            p(
                listing(
                    (
                        unit(e.result.eusama_adhesion_pct, "%", language, 0),
                        unit(e.result.rfa_max_pct, "%", language, 0),
                    ),
                    language,
                )
            )
            for e in entries
        ],
    )
    row(gettext(language, "Tyre rigidity"), [p(rigidity(e.result)) for e in entries])
    row(gettext(language, "θ1 (non-linear)"), [p(_theta(e.result, language)) for e in entries])
    return rows


def _finding(res: AnalysisResult, language: Language) -> str:
    """A wheel's finding in an axle with a joint-play wheel: condition or Phi_min."""
    if res.test_kind == "joint_play":
        return _esc(joint_play_verdict(res, language))
    return f"Φmin {degrees(res.phi_min_deg, language)} {_esc(grade_label(res, language))}"


def _theta(res: AnalysisResult, language: Language) -> str:
    t = res.theta1_estimate
    if t is None or t.nonlinear is None:
        return DASH
    return number(t.nonlinear, language, 3)


def _axle_table(
    entries: list[WheelEntry], styles: dict[str, ParagraphStyle], language: Language
) -> Table:
    simulated = gettext(language, "(simulated)")
    head = [
        "",
        *[
            Paragraph(
                f"<b>{e.wheel}</b>" + (f" {_esc(simulated)}" if e.result.simulated else ""),
                styles["cell"],
            )
            for e in entries
        ],
    ]
    phase = [e for e in entries if e.result.test_kind == "phase"]
    rows: list[list[object]] = [head]

    def label(text: str) -> Paragraph:
        return Paragraph(_esc(text), styles["cell"])

    if phase and len(phase) == len(entries):
        rows += _phase_rows(entries, styles, language)
    else:
        # A joint-play wheel has no phase angle: its verdict and condition only.
        rows.append(
            [
                label(gettext(language, "Verdict")),
                *[Paragraph(_verdict_cell(e.result, language), styles["cell"]) for e in entries],
            ]
        )
        rows.append(
            [
                label(gettext(language, "Test")),
                *[
                    label(
                        _cap(gettext(language, JOINT_PLAY_NO_GRADE))
                        if e.result.test_kind == "joint_play"
                        else gettext(language, "phase-angle test")
                    )
                    for e in entries
                ],
            ]
        )
        rows.append(
            [
                label(gettext(language, "Finding")),
                *[Paragraph(_finding(e.result, language), styles["cell"]) for e in entries],
            ]
        )
    t = Table(rows, colWidths=[LABEL_W] + [WHEEL_W] * len(entries))
    t.setStyle(
        _table_style(
            [
                ("GRID", (0, 0), (-1, -1), 0.3, colors.HexColor("#999999")),
                ("BACKGROUND", (0, 0), (-1, 0), colors.HexColor("#eeeeee")),
                ("VALIGN", (0, 0), (-1, -1), "MIDDLE"),
                ("LEFTPADDING", (0, 0), (-1, -1), 3),
                ("RIGHTPADDING", (0, 0), (-1, -1), 3),
                ("TOPPADDING", (0, 0), (-1, -1), 1.5),
                ("BOTTOMPADDING", (0, 0), (-1, -1), 1.5),
            ]
        )
    )
    return t


def _balance(
    entries: list[WheelEntry], styles: dict[str, ParagraphStyle], language: Language
) -> Paragraph | None:
    """The EGEA left/right differences in one line, or why they do not apply."""
    if len(entries) != 2:
        return None
    left, right = entries[0].result, entries[1].result
    crit = axle_criteria(left, right)
    if crit is None:
        note = skipped_sentence(entries, language)
        return Paragraph(_esc(_cap(note)) + "." if note else "", styles["small"])
    if crit.passed:
        word = _esc(gettext(language, "within the limits"))
    else:
        beyond = gettext(language, "beyond the limits")
        word = f"<b>{_esc(beyond)}</b>"
    line = gettext(
        language,
        "Left/right (EGEA): Φmin {phi_min} (limit {phi_min_limit}), RFAmax {rfa_max} "
        "({rfa_max_limit}), tyre rigidity {rigidity} ({rigidity_limit}): {outcome}",
    ).format(
        phi_min=unit(crit.phi_min_pct, "%", language, 0),
        phi_min_limit=number(crit.phi_min_limit_pct, language, 0),
        rfa_max=unit(crit.rfa_max_pct, "%", language, 0),
        rfa_max_limit=number(crit.rfa_max_limit_pct, language, 0),
        rigidity=unit(crit.rigidity_pct, "%", language, 0),
        rigidity_limit=number(crit.rigidity_limit_pct, language, 0),
        outcome="\x00",
    )
    return Paragraph(_esc(line).replace("\x00", word), styles["small"])


def _axle_block(
    name: str,
    entries: list[WheelEntry],
    verdict: AxleVerdict | None,
    styles: dict[str, ParagraphStyle],
    language: Language,
) -> KeepTogether:
    left: list[object] = [_axle_table(entries, styles, language)]
    balance = _balance(entries, styles, language)
    if balance is not None:
        left += [Spacer(1, 1 * mm), balance]
    phase = [e for e in entries if e.result.test_kind == "phase"]
    plot: object = ""
    if phase:
        png = phase_plot_png([(e.wheel, e.result) for e in phase], f"{name}: Φ(f)", language)
        plot = Image(io.BytesIO(png), width=PLOT_W, height=PLOT_H)
    body = Table([[left, plot]], colWidths=[LABEL_W + WHEEL_W * len(entries) + 3 * mm, None])
    body.setStyle(
        _table_style(
            [
                ("VALIGN", (0, 0), (-1, -1), "TOP"),
                ("LEFTPADDING", (0, 0), (-1, -1), 0),
                ("RIGHTPADDING", (0, 0), (-1, -1), 0),
            ]
        )
    )
    block: list[object] = [Paragraph(_esc(name), styles["h2"])]
    if verdict is not None:
        block.append(
            Paragraph(_coloured(say(language, verdict.headline), verdict.severity), styles["axle"])
        )
    return KeepTogether([*block, Spacer(1, 1 * mm), body])


def _lateral_blocks(
    wheels: list[WheelEntry], styles: dict[str, ParagraphStyle], language: Language
) -> list:
    """Per wheel with a lateral channel: W_y against the condition references."""
    out: list[object] = []
    for entry in wheels:
        lat = entry.result.lateral
        if lat is None:
            continue
        level = gettext(language, "W_y level {mean} (max {max} at {f})").format(
            mean=number(lat.w_y_mean, language, 3),
            max=number(lat.w_y_max, language, 3),
            f=unit(lat.f_at_w_y_max_hz, "Hz", language),
        )
        finding = joint_play_verdict(entry.result, language)
        if lat.condition is not None:
            play = (
                gettext(language, "joint play suspected")
                if lat.warning
                else gettext(language, "no joint play beyond the scatter")
            )
            finding += f"; {play}"
        png = lateral_plot_png(entry.wheel, entry.result, language)
        heading = gettext(language, "Joint play ({wheel})").format(wheel=entry.wheel)
        out.append(
            KeepTogether(
                [
                    Paragraph(_esc(heading), styles["h2"]),
                    Paragraph(f"{_esc(level)}. {_esc(finding)}.", styles["body"]),
                    Image(io.BytesIO(png), width=CONTENT_W, height=62 * mm),
                ]
            )
        )
    return out


def _previous(data: ReportData, styles: dict[str, ParagraphStyle], language: Language) -> list:
    prev = data.previous
    if prev is None:
        return []
    values = listing(
        (f"{w} {degrees(phi, language)}" for w, phi in sorted(prev.phi_min_deg.items())),
        language,
    )
    when = day(prev.tested_at, language, data.workshop.time_zone)
    heading = gettext(language, "Previous visit")
    text = f"<b>{_esc(heading)}</b> {_esc(when)}: Φmin {_esc(values or DASH)}"
    if prev.headline:
        text += f". {_esc(say(language, prev.headline))}"
    return [Spacer(1, 2 * mm), Paragraph(text, styles["body"])]


class _NumberedCanvas(Canvas):
    """A canvas that prints "page n / N" on every page once it knows N."""

    def __init__(self, *args: object, footer_left: str = "", **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self.footer_left = footer_left
        self._pages: list[dict] = []

    def showPage(self) -> None:  # noqa: N802 (reportlab's name)
        self._pages.append(dict(self.__dict__))
        self._startPage()

    def save(self) -> None:
        total = len(self._pages)
        for state in self._pages:
            self.__dict__.update(state)
            self.setFont(FONT, 7)
            self.setFillColor(colors.HexColor("#555555"))
            self.drawString(MARGIN, 8 * mm, self.footer_left)
            self.drawRightString(PAGE_W - MARGIN, 8 * mm, f"{self._pageNumber} / {total}")
            super().showPage()
        super().save()


def render_inspection_report(data: ReportData, language: Language = DEFAULT_LANGUAGE) -> bytes:
    """The inspection report as PDF bytes, in `language`."""
    buf = io.BytesIO()
    title = gettext(language, "Suspension inspection")
    doc = SimpleDocTemplate(
        buf,
        pagesize=A4,
        leftMargin=MARGIN,
        rightMargin=MARGIN,
        topMargin=12 * mm,
        bottomMargin=14 * mm,
        title=f"{title} {data.registration or data.vin}",
        author=data.workshop.name,
        lang=language,
        # The canvas' initial font DejaVu too: no standard-14 Helvetica in the PDF at all.
        initialFontName=FONT,
    )
    styles = _styles()
    story: list[object] = [
        _header(data, styles, language),
        Spacer(1, 2 * mm),
        _vehicle_facts(data, styles, language),
    ]
    if any(w.result.simulated for w in data.wheels):
        story.append(
            Paragraph(
                _esc(
                    gettext(
                        language,
                        "SIMULATED TEST: results of the simulation engine, not of a real vehicle.",
                    )
                ),
                styles["sim"],
            )
        )
    story += [Spacer(1, 3 * mm), *_verdict_block(data.vehicle_verdict, styles, language)]
    by_wheel = {w.wheel: w for w in data.wheels}
    axle_verdicts = {a.axle: a for a in data.axle_verdicts}
    for name, axle, left, right in AXLES:
        entries = [by_wheel[w] for w in (left, right) if w in by_wheel]
        if entries:
            story.append(
                _axle_block(
                    gettext(language, name), entries, axle_verdicts.get(axle), styles, language
                )
            )
    story += _lateral_blocks(data.wheels, styles, language)
    story += _previous(data, styles, language)
    if any(w.result.test_kind == "phase" for w in data.wheels):
        story.append(
            Paragraph(
                _esc(
                    gettext(
                        language,
                        "Φmin: the smallest phase angle between plate motion and tyre force, "
                        "corrected for the plate's inertia. Grades: below 30° fail (damping "
                        "insufficient), 30–60° acceptable, 60–90° strong, 90° and above very "
                        "good. Suspension friction raises Φmin; the verdict judges the damper "
                        "without it.",
                    )
                ),
                styles["small"],
            )
        )
    signature = gettext(language, "Signature")
    date = gettext(language, "Date")
    story += [
        Spacer(1, 8 * mm),
        Paragraph(
            f"{_esc(signature)}: ____________________________    {_esc(date)}: ______________",
            styles["body"],
        ),
    ]
    footer = (
        f"{data.workshop.name} · ShockLab {data.code_version} · {data.registration or data.vin}"
    )
    # The canvas' own initial font is DejaVu too: no standard-14 Helvetica in the PDF.
    canvas = partial(_NumberedCanvas, footer_left=footer, initialFontName=FONT, initialFontSize=8.5)
    doc.build(story, canvasmaker=canvas)
    return buf.getvalue()
