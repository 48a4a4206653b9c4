"""Calibration curves matched to a recording's sweep, computed once per process and reused."""

from __future__ import annotations

from functools import lru_cache

from models.calibration import CalibrationCurve, linear_curve, nonlinear_curve
from models.excitation import MAX_RUNDOWN_SLOPE_HZ_PER_S, StandardTest
from models.vehicle import VehicleModel

SLOPE_STEP_HZ_PER_S = 0.1


def matched_test(slope_hz_per_s: float, amplitude_m: float) -> StandardTest:
    """A standard test with the recording's run-down slope (rounded, so curves can be shared)."""
    slope = round(slope_hz_per_s / SLOPE_STEP_HZ_PER_S) * SLOPE_STEP_HZ_PER_S
    slope = min(max(slope, SLOPE_STEP_HZ_PER_S), MAX_RUNDOWN_SLOPE_HZ_PER_S)
    return StandardTest(amplitude_m=round(amplitude_m, 4), rundown_slope_hz_per_s=slope)


@lru_cache(maxsize=64)
def curves_for(
    vehicle: VehicleModel, band_hz: tuple[float, float], test: StandardTest
) -> tuple[CalibrationCurve, CalibrationCurve]:
    """(linear, non-linear) calibration curves of a vehicle for a band and a sweep."""
    return linear_curve(vehicle, band_hz), nonlinear_curve(vehicle, band_hz, test=test)
