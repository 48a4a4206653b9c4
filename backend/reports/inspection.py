"""The customer's PDF inspection report of one visit: the verdict first, one A4 page.

Layout: the workshop's letterhead, the vehicle, the visit's verdict and actions in large
type, then per axle its verdict, a table of its wheels beside its Phi(f) plot, the previous
visit for comparison, and a footer with the page number on every page. Text is set in
DejaVu Sans (shipped with matplotlib) so that Φ, θ, ° and Polish letters print.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, field
from datetime import datetime
from functools import partial
from zoneinfo import ZoneInfo

import matplotlib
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

from backend.diagnostics.axle import axle_criteria, skipped_note
from backend.diagnostics.lateral import condition_words, retest_words
from backend.diagnostics.result import AnalysisResult, DataQuality, FrictionResult, Severity
from backend.diagnostics.verdict import AxleVerdict, VehicleVerdict
from backend.reports.figures import lateral_plot_png, phase_plot_png

FONT, FONT_BOLD = "DejaVuSans", "DejaVuSans-Bold"
_FONT_DIR = os.path.join(matplotlib.get_data_path(), "fonts", "ttf")
pdfmetrics.registerFont(TTFont(FONT, os.path.join(_FONT_DIR, "DejaVuSans.ttf")))
pdfmetrics.registerFont(TTFont(FONT_BOLD, os.path.join(_FONT_DIR, "DejaVuSans-Bold.ttf")))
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
DASH = "–"  # what the dashboard shows for a missing value

SEVERITY_COLOURS: dict[Severity, str] = {
    "ok": "#1e8449",
    "advisory": "#8a5a00",
    "retest": "#1f4e79",
    "fail": "#b23000",
}
AXLES = (("Front axle", "front", "FL", "FR"), ("Rear axle", "rear", "RL", "RR"))
JOINT_PLAY_NO_GRADE = "joint-play test (lateral mode): no phase-angle grade"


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
    headline: str | None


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


def local_time(at: datetime, tz: str) -> datetime:
    """A stored UTC time in the workshop's time zone."""
    return at.astimezone(ZoneInfo(tz))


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


def _coloured(text: str, severity: Severity) -> str:
    return f'<font color="{SEVERITY_COLOURS[severity]}">{_esc(text)}</font>'


def _esc(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _cap(text: str) -> str:
    return text[:1].upper() + text[1:]


def _deg(x: float | None, digits: int = 1) -> str:
    return DASH if x is None else f"{x:.{digits}f}°"


def friction_sentence(fr: FrictionResult | None) -> str:
    """The friction finding of a wheel, in one short sentence."""
    if fr is None or fr.status == "unavailable":
        return "not separated"
    if fr.status == "pending":
        return "still being computed"
    if fr.status == "failed":
        return "could not be separated"
    if fr.status == "undetermined":
        return "not told apart from damping: the grade stands for both together"
    assert fr.estimate_n is not None and fr.phi_min_contribution_deg is not None
    alone = f"; damper alone {_deg(fr.damper_only_phi_min_deg, 0)}"
    return f"about {fr.estimate_n:.0f} N, adds {fr.phi_min_contribution_deg:.0f}° to Φmin" + (
        alone if fr.warning else ""
    )


def joint_play_verdict(res: AnalysisResult) -> str:
    """A joint-play test's finding in a few words: the condition and its confidence."""
    lat = res.lateral
    assert lat is not None
    if lat.condition is None:
        return "no vehicle model: no condition named"
    if lat.condition == "inconclusive":
        return f"Inconclusive: {retest_words(lat.recommended_mode)}"
    confidence = f" ({lat.confidence:.0%} confidence)" if lat.confidence is not None else ""
    return f"{_cap(condition_words(lat.condition))}{confidence}"


def data_quality_sentence(dq: DataQuality) -> str:
    """What the data-quality checks found, in words a technician acts on."""
    failed = dq.failed
    if not failed:
        return "all checks passed"
    head = {"ok": "usable", "doubtful": "doubtful", "unusable": "unusable, no grade"}[dq.status]
    return f"{head}: " + " ".join(c.message.rstrip(".") + "." for c in failed)


def _header(data: ReportData, styles: dict[str, ParagraphStyle]) -> Table:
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
    when = local_time(data.tested_at, data.workshop.time_zone)
    right = [
        Paragraph("Suspension inspection", styles["title"]),
        Paragraph(f"{when:%Y-%m-%d %H:%M} ({_esc(data.workshop.time_zone)})", styles["when"]),
    ]
    t = Table(
        [[logo, shop, right]],
        colWidths=[logo_w, CONTENT_W * 0.42, CONTENT_W * 0.58 - logo_w],
    )
    t.setStyle(
        TableStyle(
            [
                ("VALIGN", (0, 0), (-1, -1), "TOP"),
                ("LEFTPADDING", (0, 0), (-1, -1), 0),
                ("RIGHTPADDING", (0, 0), (-1, -1), 0),
                ("LINEBELOW", (0, 0), (-1, 0), 0.6, colors.HexColor("#888888")),
            ]
        )
    )
    return t


def _vehicle_facts(data: ReportData, styles: dict[str, ParagraphStyle]) -> Table:
    pressures = ", ".join(f"{w} {p:.1f} bar" for w, p in sorted(data.tyre_pressures_bar.items()))
    car = " ".join(x for x in (data.make, data.model) if x) or DASH
    odometer = DASH if data.odometer_km is None else f"{data.odometer_km:,.0f} km".replace(",", " ")
    pairs = [
        ("Registration", data.registration or DASH),
        ("VIN", data.vin),
        ("Vehicle", car),
        ("Odometer", odometer),
        ("Technician", data.technician or DASH),
        ("Stand", data.stand_id or DASH),
        ("Tyre pressures", pressures or DASH),
    ]
    cells = [
        Paragraph(f'<font color="#555555">{k}</font><br/><b>{_esc(v)}</b>', styles["cell"])
        for k, v in pairs
    ]
    rows = [cells[:4], [*cells[4:], ""]]
    t = Table(rows, colWidths=[CONTENT_W / 4] * 4)
    t.setStyle(
        TableStyle([("VALIGN", (0, 0), (-1, -1), "TOP"), ("LEFTPADDING", (0, 0), (-1, -1), 0)])
    )
    return t


def _verdict_block(verdict: VehicleVerdict | None, styles: dict[str, ParagraphStyle]) -> list:
    """The visit's verdict and what to do, first and in large type."""
    if verdict is None:
        return [Paragraph("No test of this visit could be judged.", styles["verdict"])]
    out: list[object] = [
        Paragraph(_coloured(verdict.headline, verdict.severity), styles["verdict"])
    ]
    out += [
        Paragraph(f"{i}. {_esc(_cap(a))}", styles["action"])
        for i, a in enumerate(verdict.actions, 1)
    ]
    return out


def _phase_rows(entries: list[WheelEntry], styles: dict[str, ParagraphStyle]) -> list[list]:
    def p(text: str, style: str = "cell") -> Paragraph:
        return Paragraph(text, styles[style])

    rows: list[list[object]] = []

    def row(label: str, values: list[object]) -> None:
        rows.append([p(label), *values])

    row(
        "Verdict",
        [
            p(_coloured(e.result.verdict.headline, e.result.verdict.severity))
            if e.result.verdict
            else p(DASH)
            for e in entries
        ],
    )
    row(
        "Φmin",
        [
            p(f"<b>{_deg(e.result.phi_min_deg)}</b> {_esc(e.result.grade_words or '')}")
            for e in entries
        ],
    )
    row("Friction", [p(_esc(friction_sentence(e.result.friction))) for e in entries])
    row(
        "EGEA Φmin ≥ 35°",
        [
            p(
                DASH
                if e.result.egea_pass is None
                else "pass"
                if e.result.egea_pass
                else "<b>fail</b>"
            )
            for e in entries
        ],
    )
    row(
        "Data quality",
        [p(_esc(data_quality_sentence(e.result.data_quality))) for e in entries],
    )
    row(
        "EUSAMA, RFAmax",
        [p(f"{e.result.eusama_adhesion_pct:.0f} %, {e.result.rfa_max_pct:.0f} %") for e in entries],
    )
    row(
        "Tyre rigidity",
        [
            p(
                f"{e.result.tyre_rigidity_n_per_mm:.0f} N/mm"
                + (f" ({e.result.tyre_rigidity_flag})" if e.result.tyre_rigidity_flag else "")
            )
            for e in entries
        ],
    )
    row(
        "θ1 (non-linear)",
        [p(_theta(e.result)) for e in entries],
    )
    return rows


def _finding(res: AnalysisResult) -> str:
    """A wheel's finding in an axle with a joint-play wheel: condition or Phi_min."""
    if res.test_kind == "joint_play":
        return _esc(joint_play_verdict(res))
    return f"Φmin {_deg(res.phi_min_deg)} {_esc(res.grade_words or '')}"


def _theta(res: AnalysisResult) -> str:
    t = res.theta1_estimate
    if t is None or t.nonlinear is None:
        return DASH
    return f"{t.nonlinear:.3f}"


def _axle_table(entries: list[WheelEntry], styles: dict[str, ParagraphStyle]) -> Table:
    head = [
        "",
        *[
            Paragraph(
                f"<b>{e.wheel}</b>" + (" (simulated)" if e.result.simulated else ""), styles["cell"]
            )
            for e in entries
        ],
    ]
    phase = [e for e in entries if e.result.test_kind == "phase"]
    rows: list[list[object]] = [head]
    if phase and len(phase) == len(entries):
        rows += _phase_rows(entries, styles)
    else:
        # A joint-play wheel has no phase angle: its verdict and condition only.
        rows.append(
            [
                Paragraph("Verdict", styles["cell"]),
                *[
                    Paragraph(
                        _coloured(e.result.verdict.headline, e.result.verdict.severity)
                        if e.result.verdict
                        else DASH,
                        styles["cell"],
                    )
                    for e in entries
                ],
            ]
        )
        rows.append(
            [
                Paragraph("Test", styles["cell"]),
                *[
                    Paragraph(
                        _cap(JOINT_PLAY_NO_GRADE)
                        if e.result.test_kind == "joint_play"
                        else "phase-angle test",
                        styles["cell"],
                    )
                    for e in entries
                ],
            ]
        )
        rows.append(
            [
                Paragraph("Finding", styles["cell"]),
                *[Paragraph(_finding(e.result), styles["cell"]) for e in entries],
            ]
        )
    t = Table(rows, colWidths=[LABEL_W] + [WHEEL_W] * len(entries))
    t.setStyle(
        TableStyle(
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


def _balance(entries: list[WheelEntry], styles: dict[str, ParagraphStyle]) -> Paragraph | None:
    """The EGEA left/right differences in one line, or why they do not apply."""
    if len(entries) != 2:
        return None
    left, right = entries[0].result, entries[1].result
    crit = axle_criteria(left, right)
    if crit is None:
        note = skipped_note(left, right)
        return Paragraph(_esc(_cap(note)) + "." if note else "", styles["small"])
    word = "within the limits" if crit.passed else "<b>beyond the limits</b>"
    return Paragraph(
        f"Left/right (EGEA): Φmin {crit.phi_min_pct:.0f} % (limit {crit.phi_min_limit_pct:.0f}), "
        f"RFAmax {crit.rfa_max_pct:.0f} % ({crit.rfa_max_limit_pct:.0f}), tyre rigidity "
        f"{crit.rigidity_pct:.0f} % ({crit.rigidity_limit_pct:.0f}): {word}",
        styles["small"],
    )


def _axle_block(
    name: str,
    entries: list[WheelEntry],
    verdict: AxleVerdict | None,
    styles: dict[str, ParagraphStyle],
) -> KeepTogether:
    left: list[object] = [_axle_table(entries, styles)]
    balance = _balance(entries, styles)
    if balance is not None:
        left += [Spacer(1, 1 * mm), balance]
    phase = [e for e in entries if e.result.test_kind == "phase"]
    plot: object = ""
    if phase:
        png = phase_plot_png([(e.wheel, e.result) for e in phase], f"{name}: Φ(f)")
        plot = Image(io.BytesIO(png), width=PLOT_W, height=PLOT_H)
    body = Table([[left, plot]], colWidths=[LABEL_W + WHEEL_W * len(entries) + 3 * mm, None])
    body.setStyle(
        TableStyle(
            [
                ("VALIGN", (0, 0), (-1, -1), "TOP"),
                ("LEFTPADDING", (0, 0), (-1, -1), 0),
                ("RIGHTPADDING", (0, 0), (-1, -1), 0),
            ]
        )
    )
    block: list[object] = [Paragraph(name, styles["h2"])]
    if verdict is not None:
        block.append(Paragraph(_coloured(verdict.headline, verdict.severity), styles["axle"]))
    return KeepTogether([*block, Spacer(1, 1 * mm), body])


def _lateral_blocks(wheels: list[WheelEntry], styles: dict[str, ParagraphStyle]) -> list:
    """Per wheel with a lateral channel: W_y against the condition references."""
    out: list[object] = []
    for entry in wheels:
        lat = entry.result.lateral
        if lat is None:
            continue
        level = (
            f"W_y level {lat.w_y_mean:.3f} (max {lat.w_y_max:.3f} at {lat.f_at_w_y_max_hz:.1f} Hz)"
        )
        finding = joint_play_verdict(entry.result)
        if lat.condition is not None:
            finding += (
                "; joint play suspected" if lat.warning else "; no joint play beyond the scatter"
            )
        png = lateral_plot_png(entry.wheel, entry.result)
        out.append(
            KeepTogether(
                [
                    Paragraph(f"Joint play ({entry.wheel})", styles["h2"]),
                    Paragraph(f"{_esc(level)}. {_esc(finding)}.", styles["body"]),
                    Image(io.BytesIO(png), width=CONTENT_W, height=62 * mm),
                ]
            )
        )
    return out


def _previous(data: ReportData, styles: dict[str, ParagraphStyle]) -> list:
    prev = data.previous
    if prev is None:
        return []
    when = local_time(prev.tested_at, data.workshop.time_zone)
    values = ", ".join(f"{w} {_deg(phi)}" for w, phi in sorted(prev.phi_min_deg.items()))
    text = f"<b>Previous visit</b> {when:%Y-%m-%d}: Φmin {values or DASH}"
    if prev.headline:
        text += f". {_esc(prev.headline)}"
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


def render_inspection_report(data: ReportData) -> bytes:
    """The inspection report as PDF bytes."""
    buf = io.BytesIO()
    doc = SimpleDocTemplate(
        buf,
        pagesize=A4,
        leftMargin=MARGIN,
        rightMargin=MARGIN,
        topMargin=12 * mm,
        bottomMargin=14 * mm,
        title=f"Suspension inspection {data.registration or data.vin}",
        author=data.workshop.name,
    )
    styles = _styles()
    story: list[object] = [_header(data, styles), Spacer(1, 2 * mm), _vehicle_facts(data, styles)]
    if any(w.result.simulated for w in data.wheels):
        story.append(
            Paragraph(
                "SIMULATED TEST: results of the simulation engine, not of a real vehicle.",
                styles["sim"],
            )
        )
    story += [Spacer(1, 3 * mm), *_verdict_block(data.vehicle_verdict, styles)]
    by_wheel = {w.wheel: w for w in data.wheels}
    axle_verdicts = {a.axle: a for a in data.axle_verdicts}
    for name, axle, left, right in AXLES:
        entries = [by_wheel[w] for w in (left, right) if w in by_wheel]
        if entries:
            story.append(_axle_block(name, entries, axle_verdicts.get(axle), styles))
    story += _lateral_blocks(data.wheels, styles)
    story += _previous(data, styles)
    if any(w.result.test_kind == "phase" for w in data.wheels):
        story.append(
            Paragraph(
                "Φmin: the smallest phase angle between plate motion and tyre force, corrected "
                "for the plate's inertia. Grades: below 30° fail (damping insufficient), 30–60° "
                "acceptable, 60–90° strong, 90° and above very good. Suspension friction raises "
                "Φmin; the verdict judges the damper without it.",
                styles["small"],
            )
        )
    story += [
        Spacer(1, 8 * mm),
        Paragraph(
            "Signature: ____________________________    Date: ______________", styles["body"]
        ),
    ]
    footer = (
        f"{data.workshop.name} · ShockLab {data.code_version} · {data.registration or data.vin}"
    )
    doc.build(story, canvasmaker=partial(_NumberedCanvas, footer_left=footer))
    return buf.getvalue()
