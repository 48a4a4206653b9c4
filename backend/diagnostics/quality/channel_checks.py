"""Channel checks from the recording itself: accelerometer against the displacement, signs."""

from __future__ import annotations

import dataclasses

import numpy as np

from backend.diagnostics.curves import SweepCurves
from backend.diagnostics.quality.findings import Finding, plain
from backend.i18n import Msg
from models.recording import Recording

# The MEMS accelerometer is good to 0.5 % of full scale; the derived acceleration to a
# fraction of a percent at the top of the sweep. Beyond these the two disagree.
ACCELEROMETER_GAIN_TOLERANCE = 0.05
ACCELEROMETER_LAG_TOLERANCE_S = 0.3e-3
# Below this the plate acceleration is too small against the accelerometer's noise.
ACCELEROMETER_MIN_HZ = 8.0
MIN_REST_SAMPLES = 50
# The recording's plate mass against the stand's self-test: the self-test's own spread
# is a few tenths of a kilogram (stand_selftest.MASS_AGREEMENT_KG).
PLATE_MASS_AGREEMENT_KG = 0.5


@dataclasses.dataclass(frozen=True)
class AccelerometerFit:
    """The accelerometer as gain x (zeta'' delayed by lag_s), from the per-cycle fundamentals."""

    gain: float
    lag_s: float

    @property
    def agrees(self) -> bool:
        return (
            abs(self.gain - 1.0) <= ACCELEROMETER_GAIN_TOLERANCE
            and abs(self.lag_s) <= ACCELEROMETER_LAG_TOLERANCE_S
        )


def fit_accelerometer(c: SweepCurves, plate_mass_kg: float) -> AccelerometerFit | None:
    """Gain and lag of the accelerometer against -omega^2 x the displacement, per cycle.

    The inertia correction F_dz = F_md - m3 zeta'' makes (R_md - R_dz) / m3 the
    accelerometer's fundamental per displacement; a true zeta'' gives -omega^2. The cycles
    above ACCELEROMETER_MIN_HZ (where the plate acceleration is well above the noise) give
    the median gain and the lag from the phase (positive: the accelerometer is late).
    None without plate mass (no inertia term to read it from).
    """
    if plate_mass_kg <= 0:
        return None
    sel = c.f_hz >= ACCELEROMETER_MIN_HZ
    if sel.sum() < 5:
        return None
    w = 2 * np.pi * c.f_hz[sel]
    rel = (c.ratio_md[sel] - c.ratio_dz[sel]) / plate_mass_kg / -(w**2)
    gain = float(np.median(np.real(rel)))
    lag = float(np.median(-np.angle(rel * np.sign(gain or 1.0)) / w))
    return AccelerometerFit(gain=gain, lag_s=lag)


def check_accelerometer(
    rec: Recording, c: SweepCurves, plate_mass_kg: float
) -> tuple[Recording, Finding | None]:
    """The accelerometer against the displacement; on disagreement it is dropped (derived used).

    Returns the recording the analysis goes on with and the finding (None: no channel, or
    no plate mass to read the channel through).
    """
    if rec.plate_acceleration_m_s2 is None:
        return rec, None
    fit = fit_accelerometer(c, plate_mass_kg)
    if fit is None:
        return rec, None
    limit = Msg(
        "gain 1 +/- {gain:g}, lag within {lag_ms:g} ms",
        gain=ACCELEROMETER_GAIN_TOLERANCE,
        lag_ms=ACCELEROMETER_LAG_TOLERANCE_S * 1e3,
    )
    if fit.agrees:
        return rec, Finding.ok(
            "accelerometer_agrees",
            plain(fit.gain, 3),
            limit,
            Msg(
                "the plate accelerometer agrees with the displacement (gain {gain:.3f}, "
                "lag {lag_ms:.2f} ms)",
                gain=fit.gain,
                lag_ms=fit.lag_s * 1e3,
            ),
        )
    if fit.gain < 0:
        what = Msg("is inverted (wrong sign)")
    elif abs(fit.gain) < 0.2:
        what = Msg("is dead or disconnected")
    elif abs(fit.gain - 1.0) > ACCELEROMETER_GAIN_TOLERANCE:
        what = Msg("reads in the wrong unit or scale")
    else:
        what = Msg("lags the displacement by {lag_ms:.2f} ms", lag_ms=fit.lag_s * 1e3)
    channels = {k: v for k, v in rec.channels.items() if k != "plate_acceleration_m_s2"}
    return dataclasses.replace(rec, channels=channels), Finding.fail(
        "accelerometer_disagrees",
        plain(fit.gain, 3),
        limit,
        Msg(
            "the plate accelerometer {what}: gain {gain:.3f} and lag {lag_ms:.2f} ms "
            "against the second derivative of the displacement; the derived acceleration was "
            "used instead - check the accelerometer's wiring and units",
            what=what,
            gain=fit.gain,
            lag_ms=fit.lag_s * 1e3,
        ),
    )


def check_displacement_sign(rec: Recording, rest_end: int) -> Finding | None:
    """The plate rests at the bottom of its stroke and moves up from there (zeta from 0 to
    6 mm): a mean position below the rest level means an inverted channel.

    None when the recording has no rest period to judge by.
    """
    zeta = rec.plate_displacement_m
    if rest_end < MIN_REST_SAMPLES or rest_end >= zeta.size:
        return None
    rise_m = float(np.mean(zeta[rest_end:]) - np.mean(zeta[:rest_end]))
    if rise_m > 0:
        return Finding.ok(
            "displacement_sign",
            plain(rise_m * 1e3, 3),
            0.0,
            Msg("the plate moves up from its rest at the bottom of the stroke, as it should"),
        )
    return Finding.fail(
        "displacement_inverted",
        plain(rise_m * 1e3, 3),
        0.0,
        Msg(
            "re-test: the displacement signal is inverted (the plate seems to move down from "
            "its rest) - check the displacement sensor's sign; no grade from this recording"
        ),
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
            Msg(
                "the recording's plate mass agrees with the stand's self-test ({stand_kg:.2f} kg)",
                stand_kg=stand_kg,
            ),
        )
    return Finding.fail(
        "plate_mass_suspect",
        plain(diff, 2),
        PLATE_MASS_AGREEMENT_KG,
        Msg(
            "the recording says plate_mass_kg {recorded_kg:.2f} kg, the stand's self-test "
            "measured {stand_kg:.2f} kg: the inertia correction may be off by a few degrees - "
            "check the stand's configuration and run the self-test again",
            recorded_kg=recorded_kg,
            stand_kg=stand_kg,
        ),
    )
