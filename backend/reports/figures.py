"""Matplotlib figures for the reports: Phi(f) of an axle's wheels with the grade bands.

Every word in the reader's language (domain `report`), tick labels with its decimal sign
(a FuncFormatter, not the process locale), set in DejaVu Sans like the PDF's text.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")  # no display: figures are rendered to PNG bytes only

import matplotlib.pyplot as plt
from matplotlib.axis import Axis
from matplotlib.ticker import FuncFormatter

from backend.diagnostics.result import AnalysisResult
from backend.i18n import DEFAULT_LANGUAGE, N_, Language
from backend.reports.words import gettext, number, percent

# The TrueType font of the report and its figures: DejaVu Sans as matplotlib ships it
# (Latin Extended-A for Polish and German, Greek for Φ and θ), no font file of our own.
_FONT_DIR = os.path.join(matplotlib.get_data_path(), "fonts", "ttf")
FONT_FILES = {
    "regular": os.path.join(_FONT_DIR, "DejaVuSans.ttf"),
    "bold": os.path.join(_FONT_DIR, "DejaVuSans-Bold.ttf"),
}
FONT_FAMILY = "DejaVu Sans"
_STYLE = {"font.family": [FONT_FAMILY], "axes.unicode_minus": True}

# A grade as a label (sentence case; docs/glossary.md "Grades"), by the grade's code.
GRADE_LABELS = {
    "fail": N_("Fail: damping insufficient"),
    "acceptable": N_("Acceptable"),
    "strong": N_("Strong (good)"),
    "very_good": N_("Very good"),
}
# The same grades inside a sentence or on the plot's bands (lower case in EN and PL).
GRADE_INLINE = {
    "fail": N_("fail"),
    "acceptable": N_("acceptable"),
    "strong": N_("strong"),
    "very_good": N_("very good"),
}
# A joint-play condition as a label, by its code (the lateral result's condition).
CONDITION_LABELS = {
    "good": N_("No joint play"),
    "ball_joint_backlash": N_("Play at the ball joint"),
    "bush_damage": N_("Damaged arm bushes"),
    "strut_mount_backlash": N_("Play at the strut top mount"),
    "inconclusive": N_("Inconclusive: joint play neither confirmed nor ruled out"),
}

# Grade bands of Phi_min; hatches as well as colours so the plot reads without colour.
GRADE_BANDS = (
    (0.0, 30.0, "#f4c7c3", "xx", "fail"),
    (30.0, 60.0, "#fce8b2", "..", "acceptable"),
    (60.0, 90.0, "#b7e1cd", "", "strong"),
    (90.0, 180.0, "#a8d5ba", "//", "very_good"),
)
WHEEL_STYLES = {"FL": "#1f4e99", "RL": "#1f4e99", "FR": "#b35900", "RR": "#b35900"}


def _decimals(locs: Sequence[float]) -> int:
    """The fewest decimals (up to 4) that write every tick location exactly."""
    for digits in range(5):
        if all(abs(round(x, digits) - x) < 1e-9 * max(1.0, abs(x)) for x in locs):
            return digits
    return 4


def localise_ticks(axis: Axis, language: Language) -> None:
    """Tick labels of `axis` with the language's decimal sign, as many decimals as the
    ticks need ("0,05  0,10  0,15"), the true minus sign."""

    def label(x: float, _pos: int | None) -> str:
        return number(x, language, _decimals(list(axis.get_majorticklocs())))

    axis.set_major_formatter(FuncFormatter(label))


def phase_plot_png(
    wheels: list[tuple[str, AnalysisResult]], title: str, language: Language = DEFAULT_LANGUAGE
) -> bytes:
    """PNG of Phi(f) for the wheels of one axle, corrected (solid) and uncorrected (dashed)."""
    with plt.rc_context(_STYLE):
        fig, ax = plt.subplots(figsize=(4.4, 3.1), dpi=200)
        for lo, hi, colour, hatch, grade in GRADE_BANDS:
            ax.axhspan(lo, hi, facecolor=colour, hatch=hatch, edgecolor="#ffffff", lw=0, zorder=0)
            # Below the body resonance (not diagnostic), on a light box: readable over a curve.
            ax.text(
                2.3, lo + 2, gettext(language, GRADE_INLINE[grade]), ha="left", va="bottom",
                fontsize=6.5, color="#333", zorder=6,
                bbox={"facecolor": "white", "alpha": 0.75, "linewidth": 0, "pad": 1},
            )  # fmt: skip
        for wheel, res in wheels:
            c = res.curve
            colour = WHEEL_STYLES.get(wheel, "#333333")
            corrected = gettext(language, "{wheel} corrected").format(wheel=wheel)
            ax.plot(c.f_hz, c.phi_deg, color=colour, lw=1.6, label=corrected)
            ax.plot(
                c.f_hz,
                c.phi_uncorrected_deg,
                color=colour,
                lw=1.0,
                ls="--",
                label=gettext(language, "{wheel} uncorrected").format(wheel=wheel),
            )
            if res.phi_min_deg is not None:
                ax.plot(
                    [res.f_at_phi_min_hz],
                    [res.phi_min_deg],
                    marker="o",
                    color=colour,
                    ms=5,
                    zorder=5,
                )
        ax.set_xlim(2.0, 25.0)
        ax.set_ylim(0.0, 180.0)
        ax.set_yticks([0, 30, 60, 90, 120, 150, 180])
        localise_ticks(ax.xaxis, language)
        localise_ticks(ax.yaxis, language)
        ax.set_xlabel(gettext(language, "excitation frequency f [Hz]"), fontsize=7)
        ax.set_ylabel(gettext(language, "phase angle Φ [°]"), fontsize=7)
        ax.tick_params(labelsize=6.5)
        ax.set_title(title, fontsize=8)
        ax.grid(True, color="#888", lw=0.3, alpha=0.6)
        # Below the axes: a legend inside would cover a curve or a band label. Four
        # columns in one row where the labels are short (English), else two rows.
        labels = ax.get_legend_handles_labels()[1]
        one_row = sum(len(x) for x in labels) <= 60
        fig.legend(fontsize=6, loc="lower center", ncol=4 if one_row else 2, frameon=False)
        fig.tight_layout(rect=(0, 0.07 if one_row else 0.12, 1, 1))
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        plt.close(fig)
    return buf.getvalue()


CONDITION_STYLES = {
    "good": ("#1e8449", "-"),
    "ball_joint_backlash": ("#b35900", "--"),
    "bush_damage": ("#8e44ad", "-."),
    "strut_mount_backlash": ("#c0392b", ":"),
}


def condition_label(condition: str, language: Language) -> str:
    """A joint-play condition's label in `language` (its code where it has none)."""
    known = CONDITION_LABELS.get(condition)
    return gettext(language, known) if known else condition.replace("_", " ")


def lateral_plot_png(
    wheel: str, res: AnalysisResult, language: Language = DEFAULT_LANGUAGE
) -> bytes:
    """PNG of the measured W_y(f) with the simulated reference of each suspension condition."""
    lat = res.lateral
    assert lat is not None
    with plt.rc_context(_STYLE):
        fig, ax = plt.subplots(figsize=(7.2, 3.0), dpi=150)
        f = lat.w_y_curve.f_hz
        for ref in lat.references or []:
            colour, style = CONDITION_STYLES.get(ref.condition, ("#555555", "-"))
            label = gettext(language, "{condition} (reference, {probability})").format(
                condition=condition_label(ref.condition, language),
                probability=percent(ref.probability, language),
            )
            ax.plot(ref.f_hz, ref.w_y, color=colour, ls=style, lw=1.0, label=label)
        ax.plot(
            f,
            lat.w_y_curve.w_y,
            color="#1f4e99",
            lw=1.8,
            marker=".",
            ms=3,
            label=gettext(language, "measured"),
        )
        ax.set_xlim(2.0, 25.0)
        localise_ticks(ax.xaxis, language)
        localise_ticks(ax.yaxis, language)
        ax.set_xlabel(gettext(language, "excitation frequency f [Hz]"))
        ax.set_ylabel(gettext(language, "W_y = mean |F_y| / F_z0 [–]"))
        title = gettext(language, "{wheel}: lateral stiffness index W_y(f)").format(wheel=wheel)
        ax.set_title(title, fontsize=10)
        ax.grid(True, color="#888", lw=0.3, alpha=0.6)
        # Beside the axes: inside, the legend would cover a curve. Left out of the layout,
        # which would otherwise shrink the axes to make room for it a second time.
        legend = ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
        legend.set_in_layout(False)
        fig.tight_layout(rect=(0, 0, 0.6, 1))
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        plt.close(fig)
    return buf.getvalue()
