"""Channel checks from the recording itself: accelerometer against the displacement, signs."""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.quality.findings import Finding, plain
from backend.diagnostics.recording_io import rest_end_index
from backend.diagnostics.signals import derived_acceleration_m_s2
from models.recording import Recording

# The MEMS accelerometer is good to 0.5 % of full scale; the derived acceleration to a
# fraction of a percent at the top of the sweep. Beyond these the two disagree.
ACCELEROMETER_GAIN_TOLERANCE = 0.05
ACCELEROMETER_LAG_TOLERANCE_S = 0.3e-3
# The plate rests at the bottom of its stroke (zeta from 0 to 6 mm): a rest level in the
# top quarter of the excursion is a displacement channel read with the wrong sign.
REST_LEVEL_INVERTED = 0.75
MIN_REST_SAMPLES = 50
# The recording's plate mass against the stand's self-test: the self-test's own spread
# is a few tenths of a kilogram (stand_selftest.MASS_AGREEMENT_KG).
PLATE_MASS_AGREEMENT_KG = 0.5


@dataclasses.dataclass(frozen=True)
class AccelerometerFit:
    """The accelerometer as gain x (derived acceleration delayed by lag_s)."""

    gain: float
    lag_s: float

    @property
    def agrees(self) -> bool:
        return (
            abs(self.gain - 1.0) <= ACCELEROMETER_GAIN_TOLERANCE
            and abs(self.lag_s) <= ACCELEROMETER_LAG_TOLERANCE_S
        )


def fit_accelerometer(
    t_s: NDArray[np.float64], zeta_m: NDArray[np.float64], acc_m_s2: NDArray[np.float64]
) -> AccelerometerFit:
    """Gain and lag of the accelerometer against the second derivative of the displacement.

    A small lag d turns a(t) into a(t - d) ~= a(t) - d a'(t): the least-squares fit of
    acc = g a + b a' gives the gain g and the lag d = -b / g, s.
    """
    derived = derived_acceleration_m_s2(t_s, zeta_m)
    rate = np.gradient(derived, t_s)
    x = np.vstack([derived, rate])
    (g, b), *_ = np.linalg.lstsq(x.T, acc_m_s2, rcond=None)
    return AccelerometerFit(gain=float(g), lag_s=float(-b / g) if g != 0 else float("inf"))


def check_accelerometer(rec: Recording) -> tuple[Recording, Finding | None]:
    """The accelerometer against the displacement; on disagreement it is dropped (derived used).

    Returns the recording the analysis goes on with and the finding (None: no channel).
    """
    acc = rec.plate_acceleration_m_s2
    if acc is None:
        return rec, None
    start = rest_end_index(rec.channels)
    t = rec.time_s[start:]
    fit = fit_accelerometer(t - t[0], rec.plate_displacement_m[start:], acc[start:])
    limit = (
        f"gain 1 +/- {ACCELEROMETER_GAIN_TOLERANCE:g}, lag within "
        f"{ACCELEROMETER_LAG_TOLERANCE_S * 1e3:g} ms"
    )
    if fit.agrees:
        return rec, Finding.ok(
            "accelerometer_agrees",
            plain(fit.gain, 3),
            limit,
            f"the plate accelerometer agrees with the displacement (gain {fit.gain:.3f}, "
            f"lag {fit.lag_s * 1e3:.2f} ms)",
        )
    if fit.gain < 0:
        what = "is inverted (wrong sign)"
    elif abs(fit.gain) < 0.2:
        what = "is dead or disconnected"
    elif abs(fit.gain - 1.0) > ACCELEROMETER_GAIN_TOLERANCE:
        what = "reads in the wrong unit or scale"
    else:
        what = f"lags the displacement by {fit.lag_s * 1e3:.2f} ms"
    channels = {k: v for k, v in rec.channels.items() if k != "plate_acceleration_m_s2"}
    return dataclasses.replace(rec, channels=channels), Finding(
        "accelerometer_disagrees",
        False,
        plain(fit.gain, 3),
        limit,
        f"the plate accelerometer {what}: gain {fit.gain:.3f} and lag {fit.lag_s * 1e3:.2f} ms "
        "against the second derivative of the displacement; the derived acceleration was "
        "used instead - check the accelerometer's wiring and units",
    )


def check_displacement_sign(rec: Recording) -> Finding | None:
    """The plate rests at the bottom of its stroke: resting at the top means an inverted channel.

    None when the recording has no rest period to judge by.
    """
    zeta = rec.plate_displacement_m
    rest = rest_end_index(rec.channels)
    if rest < MIN_REST_SAMPLES or rest >= zeta.size:
        return None
    lo, hi = np.percentile(zeta[rest:], (1.0, 99.0))
    level = float((np.median(zeta[:rest]) - lo) / max(hi - lo, 1e-12))
    if level < REST_LEVEL_INVERTED:
        return Finding.ok(
            "displacement_sign",
            plain(level, 3),
            REST_LEVEL_INVERTED,
            "the plate rests at the bottom of its stroke, as it should",
        )
    return Finding(
        "displacement_inverted",
        False,
        plain(level, 3),
        REST_LEVEL_INVERTED,
        "re-test: the displacement signal is inverted (the plate seems to rest at the top of "
        "its stroke) - check the displacement sensor's sign; no grade from this recording",
        "unusable",
    )


def check_plate_mass(recorded_kg: float | None, stand_kg: float | None) -> Finding | None:
    """The recording's plate_mass_kg against the stand's self-test (None: nothing to compare)."""
    if recorded_kg is None or stand_kg is None:
        return None
    diff = recorded_kg - stand_kg
    if abs(diff) <= PLATE_MASS_AGREEMENT_KG:
        return Finding.ok(
            "plate_mass",
            plain(diff, 2),
            PLATE_MASS_AGREEMENT_KG,
            f"the recording's plate mass agrees with the stand's self-test ({stand_kg:.2f} kg)",
        )
    return Finding(
        "plate_mass_suspect",
        False,
        plain(diff, 2),
        PLATE_MASS_AGREEMENT_KG,
        f"the recording says plate_mass_kg {recorded_kg:.2f} kg, the stand's self-test "
        f"measured {stand_kg:.2f} kg: the inertia correction may be off by a few degrees - "
        "check the stand's configuration and run the self-test again",
    )
