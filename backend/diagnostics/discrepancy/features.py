"""The features compared between measurement and model, their noise and residuals.

Per run-down cycle in `FIT_BAND_HZ`: Phi(f), Phi_m(f), ln|F_dz/zeta|(f), the 2nd and 3rd
harmonics of F_dz relative to its fundamental (complex: real and imaginary part, so the
sensor noise, which only adds to a magnitude, cancels on average) and the contact-loss
fraction; per recording: Phi_min and the EUSAMA adhesion in `SEARCH_BAND_HZ`.

Noise: the scatter of a per-cycle estimate from white force noise is proportional to
sqrt(f) / |F| (fewer samples per cycle at higher f; relative to the force amplitude |F|,
|F_dz| or |F_md|). The measured curve's robust local scatter (stats.robust_scatter)
divided by that shape gives one noise level per group of features sharing a noise
source, pooled over all cycles (median): the fundamental (Phi in rad and ln|F_dz/zeta|),
the harmonics (both parts of both), and Phi_m. A sharp feature of the curve inflates the
local scatter only where it is; the pooled median ignores it. The harmonics also keep
their local scatter where it is larger, and a relative precision (`HARMONIC_PRECISION`);
the contact-loss fraction its local scatter, at least one sample per cycle; Phi_min the
larger of its refined standard error and one cycle's scatter; the EUSAMA adhesion the
local scatter of the per-cycle contact-force minimum there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.curves import SweepCurves, eusama_adhesion
from backend.diagnostics.prepared import PreparedRecording
from backend.diagnostics.signals import AnalysisError
from backend.diagnostics.stats import integrated_autocorrelation, robust_scatter
from backend.i18n import Msg
from models.calibration import REFINE_HALFWIDTH_HZ
from models.phase import DEFAULT_BAND_HZ, find_phi_min

FIT_BAND_HZ = (3.0, 20.0)
SEARCH_BAND_HZ = DEFAULT_BAND_HZ
# Residual of a model that could not be simulated, in units of the scatter.
FAILED_RESIDUAL = 1e3
MIN_SIGMA_FUNDAMENTAL = 3e-4  # rad (phase) or neper (ln of the stiffness)
MIN_SIGMA_HARMONIC = 1e-4
HARMONIC_PRECISION = 0.05  # of a harmonic's magnitude: the replayed model's precision
MIN_SIGMA_PHI_MIN_DEG = 0.05
MIN_SIGMA_EUSAMA_PCT = 0.1


@dataclass(frozen=True)
class Feature:
    """One compared feature: its name, words for messages, unit and weight."""

    name: str
    label: str
    unit: str  # of the displayed values
    weight: float  # of its normalised residuals in the fit, the criterion and the gap
    scalar: bool = False


# Phi and Phi_m carry the same force noise and nearly the same information (they differ
# by the plate's inertia), so they share one weight.
FEATURES: tuple[Feature, ...] = (
    Feature("phi", "Phi", "deg", 0.5),
    Feature("phi_m", "Phi_m (uncorrected)", "deg", 0.5),
    Feature("dyn_stiffness", "dynamic stiffness |F_dz/zeta|", "N/m", 1.0),
    Feature("harmonic2", "2nd harmonic of the contact force", "fraction", 1.0),
    Feature("harmonic3", "3rd harmonic of the contact force", "fraction", 1.0),
    Feature("contact_loss", "contact-loss fraction", "fraction", 1.0),
    Feature("eusama", "EUSAMA adhesion", "%", 1.0, scalar=True),
    Feature("phi_min", "Phi_min", "deg", 1.0, scalar=True),
)
FEATURE_BY_NAME = {f.name: f for f in FEATURES}
CURVE_FEATURES = tuple(f.name for f in FEATURES if not f.scalar)
SCALAR_FEATURES = tuple(f.name for f in FEATURES if f.scalar)
HARMONIC_FEATURES = ("harmonic2", "harmonic3")


def fit_values(c: SweepCurves) -> dict[str, NDArray]:
    """Per-cycle values the residuals compare (harmonics complex, stiffness as a log)."""
    return {
        "phi": np.radians(c.phi_deg),
        "phi_m": np.radians(c.phi_uncorrected_deg),
        "dyn_stiffness": np.log(c.dyn_stiffness_n_per_m),
        "harmonic2": c.harmonics_dz[:, 0],
        "harmonic3": c.harmonics_dz[:, 1],
        "contact_loss": np.nan_to_num(c.contact_loss_fraction),
    }


def display_values(values: dict[str, NDArray]) -> dict[str, NDArray[np.float64]]:
    """The fit values in the features' display units (deg, N/m, magnitudes, fractions)."""
    return {
        "phi": np.degrees(values["phi"]),
        "phi_m": np.degrees(values["phi_m"]),
        "dyn_stiffness": np.exp(values["dyn_stiffness"]),
        "harmonic2": np.abs(values["harmonic2"]),
        "harmonic3": np.abs(values["harmonic3"]),
        "contact_loss": np.asarray(values["contact_loss"], float),
    }


def scalar_values(c: SweepCurves) -> dict[str, float]:
    """Phi_min (deg) and EUSAMA adhesion (%) in `SEARCH_BAND_HZ`; nan when not found."""
    m = find_phi_min(c.f_hz, c.phi_deg, SEARCH_BAND_HZ, REFINE_HALFWIDTH_HZ)
    return {
        "eusama": eusama_adhesion(c, SEARCH_BAND_HZ)[0],
        "phi_min": np.nan if m is None else m.phi_min_deg,
    }


def _noise_level(series: list[NDArray], shape: NDArray) -> float:
    """Median over cycles and series of the local scatter divided by the noise shape."""
    return float(np.median(np.concatenate([robust_scatter(s) / shape for s in series])))


@dataclass(frozen=True)
class FeatureTarget:
    """One recording's measured features in the fit band, with their noise.

    Implements replay_fit.Target: residuals are (model - measurement) / sigma times
    sqrt(weight), in the order of `blocks`.
    """

    f_hz: NDArray[np.float64]
    mask: NDArray[np.bool_]  # fit-band cycles of the full run-down
    n_cycles: int
    values: dict[str, NDArray]  # fit values at the band's cycles
    sigma: dict[str, NDArray[np.float64]]
    scalars: dict[str, float]
    scalar_sigma: dict[str, float]
    blocks: dict[str, slice]  # each feature's part of the residual vector

    def on_target(self, c: SweepCurves) -> dict[str, NDArray]:
        """The model's fit values at the measured cycles (interpolated on f if they differ)."""
        values = fit_values(c)
        if c.f_hz.size == self.n_cycles and np.allclose(
            c.f_hz[self.mask], self.f_hz, rtol=2e-3, atol=0.0
        ):
            return {k: v[self.mask] for k, v in values.items()}
        order = np.argsort(c.f_hz)
        f = c.f_hz[order]

        def interp(v: NDArray) -> NDArray:
            if np.iscomplexobj(v):
                return np.interp(self.f_hz, f, v.real[order]) + 1j * np.interp(
                    self.f_hz, f, v.imag[order]
                )
            return np.interp(self.f_hz, f, v[order])

        return {k: interp(v) for k, v in values.items()}

    def normalised(self, c: SweepCurves) -> dict[str, NDArray[np.float64]]:
        """Unweighted normalised residuals per feature (harmonics: real parts, then imaginary)."""
        model = self.on_target(c)
        out: dict[str, NDArray[np.float64]] = {}
        for name in CURVE_FEATURES:
            d = (model[name] - self.values[name]) / self.sigma[name]
            out[name] = np.concatenate([d.real, d.imag]) if np.iscomplexobj(d) else d
        sc = scalar_values(c)
        for name in SCALAR_FEATURES:
            out[name] = np.array([(sc[name] - self.scalars[name]) / self.scalar_sigma[name]])
        return out

    def residuals(self, c: SweepCurves | None) -> NDArray[np.float64]:
        """Weighted normalised residuals of simulated curves `c` (large when `c` is None)."""
        size = max(s.stop for s in self.blocks.values())
        if c is None:
            return np.full(size, FAILED_RESIDUAL)
        norm = self.normalised(c)
        r = np.concatenate([norm[f.name] * np.sqrt(f.weight) for f in FEATURES])
        return np.where(np.isfinite(r), r, FAILED_RESIDUAL)

    def block_chi2(self, r: NDArray[np.float64]) -> dict[str, float]:
        """Each feature's weighted sum of squared residuals."""
        return {name: float(r[s] @ r[s]) for name, s in self.blocks.items()}

    def expected_chi2(self) -> dict[str, float]:
        """Each feature's weighted chi^2 at the noise level.

        One per residual, except for the contact-loss fraction, which is exactly 0 in
        both wherever the tyre keeps contact: one per cycle in which the measured tyre
        left the plate.
        """
        out = {}
        for f in FEATURES:
            s = self.blocks[f.name]
            n = s.stop - s.start
            if f.name == "contact_loss":
                n = int(np.count_nonzero(self.values["contact_loss"] > 0))
            out[f.name] = f.weight * n
        return out

    def residual_counts(self) -> dict[str, float]:
        """Each feature's weighted number of residuals."""
        return {
            f.name: f.weight * (self.blocks[f.name].stop - self.blocks[f.name].start)
            for f in FEATURES
        }

    def autocorrelation_time(self, r: NDArray[np.float64]) -> float:
        """The curve features' autocorrelation times, weighted by their share of chi^2."""
        taus, weights = [], []
        for name in CURVE_FEATURES:
            part = r[self.blocks[name]]
            # A harmonic's block is its real parts, then its imaginary parts.
            for h in np.split(part, 2) if name in HARMONIC_FEATURES else [part]:
                taus.append(integrated_autocorrelation(h))
                weights.append(float(h @ h))
        total = sum(weights)
        return float(np.average(taus, weights=weights)) if total > 0 else 1.0


def _local_scatter(v: NDArray) -> NDArray[np.float64]:
    """robust_scatter of a real curve; of a complex one, the mean of both parts'."""
    if np.iscomplexobj(v):
        return np.hypot(robust_scatter(v.real), robust_scatter(v.imag)) / np.sqrt(2.0)
    return robust_scatter(v)


def measured_features(prep: PreparedRecording) -> FeatureTarget:
    """The fit target of a prepared recording: its features in the band and their noise."""
    c = prep.phase_curves
    values = fit_values(c)
    mask = c.in_band(FIT_BAND_HZ)
    for v in values.values():
        mask &= np.isfinite(v)
    band = {k: v[mask] for k, v in values.items()}
    f_hz = c.f_hz[mask]
    # Noise shapes: per-cycle scatter from white force noise, up to one level per group.
    shape_dz = np.sqrt(f_hz) / c.f_dz_amplitude_n[mask]
    shape_md = np.sqrt(f_hz) / (np.abs(c.ratio_md) * c.zeta_amplitude_m)[mask]
    k_fund = _noise_level([band["phi"], band["dyn_stiffness"]], shape_dz)
    parts = [p for h in HARMONIC_FEATURES for p in (band[h].real, band[h].imag)]
    k_harm = _noise_level(parts, shape_dz)
    k_md = _noise_level([band["phi_m"]], shape_md)
    sigma = {
        "phi": np.maximum(k_fund * shape_dz, MIN_SIGMA_FUNDAMENTAL),
        "phi_m": np.maximum(k_md * shape_md, MIN_SIGMA_FUNDAMENTAL),
        "dyn_stiffness": np.maximum(k_fund * shape_dz, MIN_SIGMA_FUNDAMENTAL),
        # At least one sample of the cycle: the fraction's resolution.
        "contact_loss": np.maximum(
            robust_scatter(band["contact_loss"]), f_hz / prep.signals.sample_rate_hz
        ),
    }
    for h in HARMONIC_FEATURES:
        # Where the contact force is dominated by its harmonics (stick-slip, lift-off at
        # low damping, a harmonic near the wheel-hop resonance) the waveform varies from
        # cycle to cycle more than the force noise explains, and the replayed model follows
        # it only that well: the local scatter there, and a relative precision.
        noise = np.hypot(k_harm * shape_dz, HARMONIC_PRECISION * np.abs(band[h]))
        sigma[h] = np.maximum(np.maximum(noise, _local_scatter(band[h])), MIN_SIGMA_HARMONIC)
    pm = find_phi_min(c.f_hz, c.phi_deg, SEARCH_BAND_HZ, REFINE_HALFWIDTH_HZ)
    if pm is None:
        raise AnalysisError(
            "band_not_covered",
            Msg(
                "no plate cycle in the band {value:g}-{value2:g} Hz",
                value=SEARCH_BAND_HZ[0],
                value2=SEARCH_BAND_HZ[1],
            ),
        )
    # The minimum of a noisy curve is biased by about one cycle's scatter, which the
    # refined parabola's standard error leaves out (and an edge minimum has none).
    k_min = int(np.argmin(np.abs(f_hz - pm.f_hz)))
    sigma_phi_min = max(pm.uncertainty_deg or 0.0, float(np.degrees(sigma["phi"][k_min])))
    _, k_adh = eusama_adhesion(c, SEARCH_BAND_HZ)
    scalar_sigma = {
        "phi_min": max(sigma_phi_min, MIN_SIGMA_PHI_MIN_DEG),
        "eusama": max(
            float(robust_scatter(c.f_op_min_n)[k_adh] / c.static_load_n * 100.0),
            MIN_SIGMA_EUSAMA_PCT,
        ),
    }
    n = int(mask.sum())
    sizes = {
        name: 1 if FEATURE_BY_NAME[name].scalar else 2 * n if name in HARMONIC_FEATURES else n
        for name in FEATURE_BY_NAME
    }
    blocks, start = {}, 0
    for f in FEATURES:
        blocks[f.name] = slice(start, start + sizes[f.name])
        start += sizes[f.name]
    return FeatureTarget(
        f_hz=f_hz,
        mask=mask,
        n_cycles=int(c.f_hz.size),
        values=band,
        sigma=sigma,
        scalars=scalar_values(c),
        scalar_sigma=scalar_sigma,
        blocks=blocks,
    )
