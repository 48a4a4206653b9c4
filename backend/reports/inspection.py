"""The PDF inspection report of one test session (a vehicle's visit to the stand)."""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from datetime import datetime

from reportlab.lib import colors
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import ParagraphStyle, getSampleStyleSheet
from reportlab.lib.units import mm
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
from backend.diagnostics.lateral import condition_words
from backend.diagnostics.result import AnalysisResult, FrictionResult, Severity
from backend.diagnostics.verdict import AxleVerdict, VehicleVerdict
from backend.reports.figures import lateral_plot_png, phase_plot_png

GRADE_COLOURS = {
    "fail": colors.HexColor("#c0392b"),
    "acceptable": colors.HexColor("#b9770e"),
    "strong": colors.HexColor("#1e8449"),
    "very_good": colors.HexColor("#145a32"),
}
SEVERITY_COLOURS: dict[Severity, colors.Color] = {
    "ok": colors.HexColor("#1e8449"),
    "advisory": colors.HexColor("#b9770e"),
    "retest": colors.HexColor("#2e5c8a"),
    "fail": colors.HexColor("#c0392b"),
}
AXLES = (("Front axle", "front", "FL", "FR"), ("Rear axle", "rear", "RL", "RR"))
JOINT_PLAY_NO_GRADE = "joint-play test (lateral mode): no phase-angle grade"


@dataclass(frozen=True)
class WheelEntry:
    """One wheel's measurement as the report shows it."""

    wheel: str
    result: AnalysisResult


@dataclass(frozen=True)
class ReportData:
    """Everything an inspection report prints, gathered by the caller from storage."""

    workshop: str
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


def friction_sentence(fr: FrictionResult | None) -> str:
    """The friction part of a wheel's diagnosis, in one plain sentence."""
    if fr is None or fr.status == "unavailable":
        return "Friction separation: not performed."
    if fr.status == "pending":
        return "Friction separation: still being computed."
    if fr.status == "failed":
        return f"Friction separation: could not be computed ({fr.message or 'fit failed'})."
    if fr.warning:
        return fr.warning
    return (
        f"Suspension friction about {fr.estimate_n:.0f} N (+/- {fr.uncertainty_n:.0f} N) adds "
        f"{fr.phi_min_contribution_deg:.1f} deg to the phase angle; it does not mask the damper."
    )


def _fmt(x: float | None, spec: str, unit: str = "") -> str:
    return "n/a" if x is None else f"{x:{spec}}{unit}"


def _wheel_table(entries: list[WheelEntry], styles: dict[str, ParagraphStyle]) -> Table:
    head = ["", *[e.wheel + (" (simulated)" if e.result.simulated else "") for e in entries]]
    rows: list[list[object]] = [head]

    def row(label: str, values: list[object]) -> None:
        rows.append([label, *values])

    row(
        "Verdict",
        [
            Paragraph(
                f'<font color="{_severity_hex(e.result)}"><b>'
                f"{e.result.verdict.headline if e.result.verdict else ''}</b></font>",
                styles["cell"],
            )
            for e in entries
        ],
    )
    row("Phi_min (corrected)", [f"{e.result.phi_min_deg:.1f} deg" for e in entries])
    row("at frequency", [f"{e.result.f_at_phi_min_hz:.1f} Hz" for e in entries])
    row(
        "Grade of the measured Phi_min",
        [
            Paragraph(
                f'<font color="{GRADE_COLOURS[e.result.grade].hexval()}"><b>'
                f"{e.result.grade_words}</b></font>",
                styles["cell"],
            )
            for e in entries
        ],
    )
    row(
        "Phi_min uncorrected (reference)",
        [f"{e.result.phi_min_uncorrected_deg:.1f} deg" for e in entries],
    )
    row(
        "EGEA (Phi_min >= 35 deg, 6-18 Hz)",
        ["PASS" if e.result.egea_pass else "FAIL" for e in entries],
    )
    row("EUSAMA adhesion", [f"{e.result.eusama_adhesion_pct:.0f} %" for e in entries])
    row("RFAmax", [f"{e.result.rfa_max_pct:.0f} %" for e in entries])
    row(
        "Tyre rigidity",
        [
            f"{e.result.tyre_rigidity_n_per_mm:.0f} N/mm"
            + (f" ({e.result.tyre_rigidity_flag})" if e.result.tyre_rigidity_flag else "")
            for e in entries
        ],
    )
    row(
        "theta1 (non-linear model)",
        [_fmt(e.result.theta1_estimate.nonlinear, ".3f") for e in entries],
    )
    row("theta1 (linear model)", [_fmt(e.result.theta1_estimate.linear, ".3f") for e in entries])
    row(
        "Vehicle model",
        [
            (e.result.model.name or "none") + (" (identified)" if e.result.model.identified else "")
            for e in entries
        ],
    )
    row(
        "Friction",
        [Paragraph(friction_sentence(e.result.friction), styles["cell"]) for e in entries],
    )
    return _grid(
        rows,
        len(entries),
        [("FONTSIZE", (1, 2), (-1, 2), 14), ("FONTNAME", (1, 2), (-1, 2), "Helvetica-Bold")],
    )


def _severity_hex(res: AnalysisResult) -> str:
    severity = res.verdict.severity if res.verdict else "advisory"
    return SEVERITY_COLOURS[severity].hexval()


def _verdict_block(
    verdict: VehicleVerdict | None, styles: dict[str, ParagraphStyle]
) -> list[object]:
    """The visit's verdict and what to do, first and in large type."""
    if verdict is None:
        return []
    colour = SEVERITY_COLOURS[verdict.severity].hexval()
    out: list[object] = [
        Paragraph(f'<font color="{colour}"><b>{verdict.headline}</b></font>', styles["verdict"])
    ]
    if verdict.actions:
        out.append(Paragraph("<b>What to do</b>", styles["body"]))
        out += [
            Paragraph(f"{i}. {a[0].upper()}{a[1:]}", styles["action"])
            for i, a in enumerate(verdict.actions, 1)
        ]
    return [*out, Spacer(1, 3 * mm)]


def _grid(rows: list[list[object]], wheels: int, extra: list[tuple]) -> Table:
    """A table of one row label and a column per wheel, in the report's grid style."""
    width = (180 * mm - 55 * mm) / max(wheels, 1)
    t = Table(rows, colWidths=[55 * mm] + [width] * wheels)
    t.setStyle(
        TableStyle(
            [
                ("FONTNAME", (0, 0), (-1, 0), "Helvetica-Bold"),
                ("FONTSIZE", (0, 0), (-1, -1), 8.5),
                ("GRID", (0, 0), (-1, -1), 0.3, colors.grey),
                ("BACKGROUND", (0, 0), (-1, 0), colors.HexColor("#eeeeee")),
                *extra,
                ("VALIGN", (0, 0), (-1, -1), "MIDDLE"),
            ]
        )
    )
    return t


def _joint_play_table(entries: list[WheelEntry], styles: dict[str, ParagraphStyle]) -> Table:
    """An axle's joint-play wheels: the condition in big words where the grade would be."""
    rows: list[list[object]] = [
        ["", *[e.wheel + (" (simulated)" if e.result.simulated else "") for e in entries]],
        ["Test", *[Paragraph(JOINT_PLAY_NO_GRADE, styles["cell"]) for e in entries]],
        [
            "Joint condition",
            *[Paragraph(joint_play_verdict(e.result), styles["big"]) for e in entries],
        ],
    ]
    return _grid(rows, len(entries), [])


def joint_play_verdict(res: AnalysisResult) -> str:
    """A joint-play test's finding in a few big words: the condition and its confidence."""
    lat = res.lateral
    assert lat is not None
    if lat.condition is None:
        return "no vehicle model: no condition named"
    words = condition_words(lat.condition)
    return f"{words[0].upper()}{words[1:]} ({lat.confidence:.0%} confidence)"


def lateral_sentence(res: AnalysisResult) -> str:
    """The joint-play finding of a wheel tested on the multi-purpose platform, in words."""
    lat = res.lateral
    assert lat is not None
    level = f"W_y level {lat.w_y_mean:.3f} (max {lat.w_y_max:.3f} at {lat.f_at_w_y_max_hz:.1f} Hz)"
    if lat.condition is None:
        return f"{level}; no vehicle model to compare with, so no condition is named."
    named = lat.condition.replace("_", " ")
    verdict = lat.warning or "no joint play detected"
    return f"{level}; most likely condition: {named} (confidence {lat.confidence:.2f}). {verdict}."


def _lateral_blocks(wheels: list[WheelEntry], styles: dict[str, ParagraphStyle]) -> list[object]:
    """Per wheel with a lateral channel: the joint-play verdict and the W_y plot."""
    out: list[object] = []
    for entry in wheels:
        if entry.result.lateral is None:
            continue
        png = lateral_plot_png(entry.wheel, entry.result)
        head: list[object] = [Paragraph(f"Joint play ({entry.wheel})", styles["h2"])]
        if entry.result.test_kind == "joint_play":
            head += [
                Paragraph(
                    f"<b>{JOINT_PLAY_NO_GRADE[0].upper()}{JOINT_PLAY_NO_GRADE[1:]}.</b>",
                    styles["body"],
                ),
                Paragraph(joint_play_verdict(entry.result), styles["big"]),
            ]
        out.append(
            KeepTogether(
                [
                    *head,
                    Paragraph(lateral_sentence(entry.result), styles["body"]),
                    Image(io.BytesIO(png), width=180 * mm, height=75 * mm),
                ]
            )
        )
    return out


def render_inspection_report(data: ReportData) -> bytes:
    """The inspection report as PDF bytes."""
    buf = io.BytesIO()
    doc = SimpleDocTemplate(
        buf,
        pagesize=A4,
        leftMargin=15 * mm,
        rightMargin=15 * mm,
        topMargin=15 * mm,
        bottomMargin=15 * mm,
        title=f"Suspension inspection {data.vin}",
        author=data.workshop,
    )
    base = getSampleStyleSheet()
    styles = {
        "title": base["Title"],
        "h2": base["Heading2"],
        "body": base["BodyText"],
        "cell": ParagraphStyle("cell", parent=base["BodyText"], fontSize=8, leading=10),
        "small": ParagraphStyle("small", parent=base["BodyText"], fontSize=7.5, leading=9),
        "verdict": ParagraphStyle(
            "verdict", parent=base["BodyText"], fontSize=15, leading=19, fontName="Helvetica-Bold"
        ),
        "action": ParagraphStyle("action", parent=base["BodyText"], fontSize=11, leading=14),
        "big": ParagraphStyle(
            "big", parent=base["BodyText"], fontSize=14, leading=17, fontName="Helvetica-Bold"
        ),
    }
    story: list[object] = [Paragraph("Suspension inspection report", styles["title"])]
    any_sim = any(w.result.simulated for w in data.wheels)
    if any_sim:
        story.append(
            Paragraph(
                "<b>SIMULATED TEST: contains results of the simulation engine, not of a real "
                "vehicle.</b>",
                ParagraphStyle(
                    "sim", parent=base["BodyText"], textColor=colors.HexColor("#8e44ad")
                ),
            )
        )
    pressures = ", ".join(f"{w} {p:.1f} bar" for w, p in sorted(data.tyre_pressures_bar.items()))
    info = [
        ["Workshop", data.workshop, "Date", data.tested_at.strftime("%Y-%m-%d %H:%M UTC")],
        ["VIN", data.vin, "Registration", data.registration or "-"],
        [
            "Make / model",
            f"{data.make or '-'} {data.model or ''}".strip(),
            "Odometer",
            _fmt(data.odometer_km, ".0f", " km"),
        ],
        ["Stand", data.stand_id or "-", "Technician", data.technician or "-"],
        ["Tyre pressures", pressures or "-", "", ""],
    ]
    t = Table(info, colWidths=[30 * mm, 60 * mm, 30 * mm, 60 * mm])
    t.setStyle(
        TableStyle(
            [
                ("FONTSIZE", (0, 0), (-1, -1), 9),
                ("FONTNAME", (0, 0), (0, -1), "Helvetica-Bold"),
                ("FONTNAME", (2, 0), (2, -1), "Helvetica-Bold"),
                ("LINEBELOW", (0, -1), (-1, -1), 0.5, colors.grey),
            ]
        )
    )
    story += [t, Spacer(1, 4 * mm), *_verdict_block(data.vehicle_verdict, styles)]
    by_wheel = {w.wheel: w for w in data.wheels}
    axle_verdicts = {a.axle: a for a in data.axle_verdicts}
    for name, axle, left, right in AXLES:
        entries = [by_wheel[w] for w in (left, right) if w in by_wheel]
        if not entries:
            continue
        # Joint-play tests have no phase angle: their own table, no Phi(f) curve.
        phase = [e for e in entries if e.result.test_kind == "phase"]
        joint_play = [e for e in entries if e.result.test_kind == "joint_play"]
        block: list[object] = [Paragraph(name, styles["h2"])]
        if axle in axle_verdicts:
            av = axle_verdicts[axle]
            colour = SEVERITY_COLOURS[av.severity].hexval()
            block.append(
                Paragraph(f'<font color="{colour}"><b>{av.headline}</b></font>', styles["body"])
            )
        if phase:
            block.append(_wheel_table(phase, styles))
        if joint_play:
            block += [Spacer(1, 2 * mm), _joint_play_table(joint_play, styles)]
        crit = axle_criteria(entries[0].result, entries[1].result) if len(entries) == 2 else None
        if len(entries) == 2 and crit is None:
            note = skipped_note(entries[0].result, entries[1].result)
            block.append(Paragraph(f"{note[0].upper()}{note[1:]}." if note else "", styles["body"]))
        if crit is not None:
            block.append(
                Paragraph(
                    f"Left/right differences (EGEA): Phi_min {crit.phi_min_pct:.0f} % (limit "
                    f"{crit.phi_min_limit_pct:.0f} %), RFAmax {crit.rfa_max_pct:.0f} % (limit "
                    f"{crit.rfa_max_limit_pct:.0f} %), tyre rigidity {crit.rigidity_pct:.0f} % "
                    f"(limit {crit.rigidity_limit_pct:.0f} %): "
                    f"<b>{'within' if crit.passed else 'beyond'} the limits</b>",
                    styles["body"],
                )
            )
        if phase:
            png = phase_plot_png([(e.wheel, e.result) for e in phase], f"{name}: Phi(f)")
            block.append(Image(io.BytesIO(png), width=180 * mm, height=85 * mm))
        story.append(KeepTogether(block))
    story += _lateral_blocks(data.wheels, styles)
    story += [
        Spacer(1, 6 * mm),
        Paragraph(
            "Grades of the corrected Phi_min: below 30 deg fail (damping insufficient), "
            "30-60 acceptable, 60-90 strong, 90 and above very good. Corrected values remove "
            "the plate's inertia from the measured force.",
            styles["small"],
        ),
        Paragraph(f"ShockLab {data.code_version}", styles["small"]),
        Spacer(1, 12 * mm),
        Paragraph(
            "Signature: ____________________________    Date: ______________", styles["body"]
        ),
    ]
    doc.build(story)
    return buf.getvalue()
