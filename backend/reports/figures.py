"""Matplotlib figures for the reports: Phi(f) of an axle's wheels with the grade bands."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")  # no display: figures are rendered to PNG bytes only

import matplotlib.pyplot as plt

from backend.diagnostics.lateral import condition_words
from backend.diagnostics.result import AnalysisResult

# Grade bands of Phi_min; hatches as well as colours so the plot reads without colour.
GRADE_BANDS = (
    (0.0, 30.0, "#f4c7c3", "xx", "fail"),
    (30.0, 60.0, "#fce8b2", "..", "acceptable"),
    (60.0, 90.0, "#b7e1cd", "", "strong"),
    (90.0, 180.0, "#a8d5ba", "//", "very good"),
)
WHEEL_STYLES = {"FL": "#1f4e99", "RL": "#1f4e99", "FR": "#b35900", "RR": "#b35900"}


def phase_plot_png(wheels: list[tuple[str, AnalysisResult]], title: str) -> bytes:
    """PNG of Phi(f) for the wheels of one axle, corrected (solid) and uncorrected (dashed)."""
    fig, ax = plt.subplots(figsize=(4.4, 3.1), dpi=200)
    for lo, hi, colour, hatch, label in GRADE_BANDS:
        ax.axhspan(lo, hi, facecolor=colour, hatch=hatch, edgecolor="#ffffff", lw=0, zorder=0)
        # Below the body resonance (not diagnostic), on a light box: readable over a curve.
        ax.text(
            2.3, lo + 2, label, ha="left", va="bottom", fontsize=6.5, color="#333", zorder=6,
            bbox={"facecolor": "white", "alpha": 0.75, "linewidth": 0, "pad": 1},
        )  # fmt: skip
    for wheel, res in wheels:
        c = res.curve
        colour = WHEEL_STYLES.get(wheel, "#333333")
        ax.plot(c.f_hz, c.phi_deg, color=colour, lw=1.6, label=f"{wheel} corrected")
        ax.plot(
            c.f_hz,
            c.phi_uncorrected_deg,
            color=colour,
            lw=1.0,
            ls="--",
            label=f"{wheel} uncorrected",
        )
        if res.phi_min_deg is not None:
            ax.plot(
                [res.f_at_phi_min_hz], [res.phi_min_deg], marker="o", color=colour, ms=5, zorder=5
            )
    ax.set_xlim(2.0, 25.0)
    ax.set_ylim(0.0, 180.0)
    ax.set_yticks([0, 30, 60, 90, 120, 150, 180])
    ax.set_xlabel("excitation frequency f [Hz]", fontsize=7)
    ax.set_ylabel("phase angle Φ [°]", fontsize=7)
    ax.tick_params(labelsize=6.5)
    ax.set_title(title, fontsize=8)
    ax.grid(True, color="#888", lw=0.3, alpha=0.6)
    # Below the axes: a legend inside would cover a curve or a band label.
    fig.legend(fontsize=6, loc="lower center", ncol=4, frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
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


def lateral_plot_png(wheel: str, res: AnalysisResult) -> bytes:
    """PNG of the measured W_y(f) with the simulated reference of each suspension condition."""
    lat = res.lateral
    assert lat is not None
    fig, ax = plt.subplots(figsize=(7.2, 3.0), dpi=150)
    f = lat.w_y_curve.f_hz
    for ref in lat.references or []:
        colour, style = CONDITION_STYLES.get(ref.condition, ("#555555", "-"))
        label = f"{condition_words(ref.condition)} (reference, {ref.probability:.0%})"
        ax.plot(ref.f_hz, ref.w_y, color=colour, ls=style, lw=1.0, label=label)
    ax.plot(f, lat.w_y_curve.w_y, color="#1f4e99", lw=1.8, marker=".", ms=3, label="measured")
    ax.set_xlim(2.0, 25.0)
    ax.set_xlabel("excitation frequency f [Hz]")
    ax.set_ylabel("W_y = mean |F_y| / F_z0 [–]")
    ax.set_title(f"{wheel}: lateral stiffness index W_y(f)", fontsize=10)
    ax.grid(True, color="#888", lw=0.3, alpha=0.6)
    # Beside the axes: inside, the legend would cover a curve.
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
    fig.tight_layout(rect=(0, 0, 0.66, 1))
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
