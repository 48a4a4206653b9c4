"""Where a fitted model misses the measurement: residuals localised by feature and band.

Curve features: the normalised residuals of all recordings are pooled on frequency and
binned (`BIN_HZ`); a bin is off when its chi^2 exceeds the noise's by `Z_BIN` standard
deviations ((chi^2 - E) / sqrt(2 E), E its value at the noise level). Each cycle's chi^2
is capped at `CYCLE_CHI2_CAP` per residual: a model that misses shows it over several
cycles, while one cycle's outlier must not make a region. Neighbouring off
bins with the same sign of difference form a region, reported when the region's own
excess is at least `Z_REGION` standard deviations. Scalar features are off when one
recording's normalised residual exceeds `Z_SCALAR`. The lateral workflow localises its
one curve, the lateral index W_y, with the same bins and thresholds (`curve_regions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.curves import SweepCurves
from backend.diagnostics.discrepancy.features import (
    CURVE_FEATURES,
    FEATURE_BY_NAME,
    FIT_BAND_HZ,
    HARMONIC_FEATURES,
    SCALAR_FEATURES,
    SEARCH_BAND_HZ,
    FeatureTarget,
    display_values,
    scalar_values,
)
from backend.i18n import N_, Msg

BIN_HZ = 1.0
Z_BIN = 4.0
Z_REGION = 10.0
Z_SCALAR = 4.0
CYCLE_CHI2_CAP = 9.0  # (3 sigma)^2
# Difference units: stiffness in percent of the measured, fractions in percentage points.
DIFFERENCE_UNITS = {
    "phi": "deg",
    "phi_m": "deg",
    "dyn_stiffness": "%",
    "harmonic2": "points",
    "harmonic3": "points",
    "contact_loss": "points",
    "eusama": "points",
    "phi_min": "deg",
    "w_y": "%",
}
# Curves that are not features of the vertical workflow (features.FEATURES).
OTHER_LABELS = {"w_y": "lateral index W_y"}


@dataclass(frozen=True)
class Region:
    """A feature's significant residual in a frequency band, in numbers and in words."""

    feature: str
    f_lo_hz: float
    f_hi_hz: float
    difference: float  # model - measured, in DIFFERENCE_UNITS
    unit: str
    significance: float  # excess chi^2 in its standard deviations
    measured: float  # mean displayed value in the band
    model: float
    message: Msg


@dataclass(frozen=True)
class Pooled:
    """One curve's residuals of all recordings, sorted by frequency."""

    f: NDArray[np.float64]
    chi2: NDArray[np.float64]  # per cycle
    expected: NDArray[np.float64]
    measured: NDArray[np.float64]
    model: NDArray[np.float64]


def _pool(name: str, targets: list[FeatureTarget], curves: list[SweepCurves | None]) -> Pooled:
    parts = []
    for t, c in zip(targets, curves, strict=True):
        if c is None:
            continue
        r = t.normalised(c)[name]
        if name in HARMONIC_FEATURES:
            re, im = np.split(r, 2)
            chi2 = np.minimum(re**2, CYCLE_CHI2_CAP) + np.minimum(im**2, CYCLE_CHI2_CAP)
            e = np.full(re.size, 2.0)
        else:
            chi2 = np.minimum(r**2, CYCLE_CHI2_CAP)
            e = (t.values[name] > 0).astype(float) if name == "contact_loss" else np.ones(r.size)
        meas = display_values(t.values)[name]
        model = display_values(t.on_target(c))[name]
        parts.append((t.f_hz, chi2, e, meas, model))
    if not parts:
        empty = np.empty(0)
        return Pooled(empty, empty, empty, empty, empty)
    cols = [np.concatenate(p) for p in zip(*parts, strict=True)]
    order = np.argsort(cols[0])
    return Pooled(*(col[order] for col in cols))


def _z(chi2: float, expected: float) -> float:
    return (chi2 - expected) / math.sqrt(2.0 * max(expected, 1.0))


def _difference(name: str, meas: NDArray, model: NDArray) -> float:
    if name in ("dyn_stiffness", "w_y"):
        return float(100.0 * (np.mean(model / meas) - 1.0))
    if name in (*HARMONIC_FEATURES, "contact_loss"):
        return float(100.0 * (np.mean(model) - np.mean(meas)))
    return float(np.mean(model - meas))


# The features' names in the residuals' sentences (the engineers' symbols kept).
LABEL_WORDS = {
    "phi": N_("Phi"),
    "phi_m": N_("Phi_m (uncorrected)"),
    "dyn_stiffness": N_("dynamic stiffness |F_dz/zeta|"),
    "harmonic2": N_("2nd harmonic of the contact force"),
    "harmonic3": N_("3rd harmonic of the contact force"),
    "contact_loss": N_("contact-loss fraction"),
    "eusama": N_("EUSAMA adhesion"),
    "phi_min": N_("Phi_min"),
    "w_y": N_("lateral index W_y"),
}


def _label(name: str) -> Msg:
    label = FEATURE_BY_NAME[name].label if name in FEATURE_BY_NAME else OTHER_LABELS[name]
    return Msg(LABEL_WORDS.get(name, label))


def _words(name: str, d: float, lo: float, hi: float, meas: float, model: float) -> Msg:
    higher = d > 0
    values = {"label": _label(name), "size": abs(d), "lo": lo, "hi": hi}
    values |= {"measured": meas, "model": model}
    if name in ("phi", "phi_m"):
        return (
            Msg("{label} is {size:.1f} deg higher in the model at {lo:g}-{hi:g} Hz", **values)
            if higher
            else Msg("{label} is {size:.1f} deg lower in the model at {lo:g}-{hi:g} Hz", **values)
        )
    if name in ("dyn_stiffness", "w_y"):
        return (
            Msg("the {label} is {size:.1f} % higher in the model at {lo:g}-{hi:g} Hz", **values)
            if higher
            else Msg("the {label} is {size:.1f} % lower in the model at {lo:g}-{hi:g} Hz", **values)
        )
    if name in HARMONIC_FEATURES:
        if model < 0.5 * meas:
            return Msg(
                "measured {label} at {lo:g}-{hi:g} Hz ({measured:.1%} of the fundamental) that "
                "the model lacks ({model:.1%})",
                **values,
            )
        if meas < 0.5 * model:
            return Msg(
                "the model has a {label} at {lo:g}-{hi:g} Hz ({model:.1%} of the fundamental) "
                "that the measurement lacks ({measured:.1%})",
                **values,
            )
        return Msg(
            "the {label} differs in the model at {lo:g}-{hi:g} Hz ({model:.1%} of the "
            "fundamental, measured {measured:.1%})",
            **values,
        )
    if name == "contact_loss":
        return Msg(
            "the tyre leaves the plate for {measured:.0%} of each cycle at {lo:g}-{hi:g} Hz in "
            "the measurement, for {model:.0%} in the model",
            **values,
        )
    raise ValueError(f"no words for feature {name!r}")


def pooled(
    f_hz: NDArray[np.float64],
    normalised: NDArray[np.float64],
    measured: NDArray[np.float64],
    model: NDArray[np.float64],
) -> Pooled:
    """A curve's pooled residuals from its cycles' frequencies (Hz), normalised residuals
    (model - measured over the scatter) and displayed values, one residual per cycle."""
    order = np.argsort(f_hz)
    chi2 = np.minimum(normalised**2, CYCLE_CHI2_CAP)
    return Pooled(f_hz[order], chi2[order], np.ones(f_hz.size), measured[order], model[order])


def curve_regions(
    name: str, pooled: Pooled, band_hz: tuple[float, float] = FIT_BAND_HZ
) -> list[Region]:
    """A curve's significant residual regions in `band_hz` (Hz), in `BIN_HZ` bins."""
    edges = np.arange(band_hz[0], band_hz[1] + BIN_HZ, BIN_HZ)
    k = np.clip(np.searchsorted(edges, pooled.f, side="right") - 1, 0, edges.size - 2)
    sign = np.sign(pooled.model - pooled.measured)
    regions: list[tuple[float, list[int]]] = []  # (sign of the mean difference, bins)
    for b in range(edges.size - 1):
        sel = k == b
        if not sel.any() or _z(pooled.chi2[sel].sum(), pooled.expected[sel].sum()) <= Z_BIN:
            continue
        s = float(np.sign(np.mean(sign[sel])))
        if regions and regions[-1][1][-1] == b - 1 and regions[-1][0] == s:
            regions[-1][1].append(b)
        else:
            regions.append((s, [b]))
    out = []
    for _, bins in regions:
        sel = np.isin(k, bins)
        z = _z(pooled.chi2[sel].sum(), pooled.expected[sel].sum())
        if z < Z_REGION:
            continue
        lo, hi = float(edges[bins[0]]), float(edges[bins[-1] + 1])
        meas, model = pooled.measured[sel], pooled.model[sel]
        d = _difference(name, meas, model)
        mm, mo = float(np.mean(meas)), float(np.mean(model))
        out.append(
            Region(
                name, lo, hi, d, DIFFERENCE_UNITS[name], z, mm, mo, _words(name, d, lo, hi, mm, mo)
            )
        )
    return out


def _scalar_region(
    name: str, targets: list[FeatureTarget], curves: list[SweepCurves | None]
) -> Region | None:
    meas, model, z = [], [], []
    for t, c in zip(targets, curves, strict=True):
        if c is None:
            continue
        v = scalar_values(c)[name]
        meas.append(t.scalars[name])
        model.append(v)
        z.append(abs(v - t.scalars[name]) / t.scalar_sigma[name])
    if not z or max(z) <= Z_SCALAR:
        return None
    mm, mo = float(np.mean(meas)), float(np.mean(model))
    d = mo - mm
    values = {"label": _label(name), "size": abs(d), "model": mo, "measured": mm}
    if name == "eusama":
        text = (
            Msg(
                "{label} is {size:.0f} points higher in the model ({model:.0f} % vs "
                "{measured:.0f} %)",
                **values,
            )
            if d > 0
            else Msg(
                "{label} is {size:.0f} points lower in the model ({model:.0f} % vs "
                "{measured:.0f} %)",
                **values,
            )
        )
    else:
        text = (
            Msg(
                "{label} is {size:.1f} deg higher in the model ({model:.1f} vs {measured:.1f} deg)",
                **values,
            )
            if d > 0
            else Msg(
                "{label} is {size:.1f} deg lower in the model ({model:.1f} vs {measured:.1f} deg)",
                **values,
            )
        )
    lo, hi = SEARCH_BAND_HZ
    return Region(name, lo, hi, d, DIFFERENCE_UNITS[name], max(z), mm, mo, text)


def localise(targets: list[FeatureTarget], curves: list[SweepCurves | None]) -> list[Region]:
    """The significant residual regions of a model's curves, most significant first."""
    out: list[Region] = []
    for name in CURVE_FEATURES:
        out += curve_regions(name, _pool(name, targets, curves))
    for name in SCALAR_FEATURES:
        reg = _scalar_region(name, targets, curves)
        if reg is not None:
            out.append(reg)
    return sorted(out, key=lambda r: -r.significance)
