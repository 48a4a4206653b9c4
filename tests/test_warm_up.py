"""The warm-up does what the first upload would otherwise do lazily.

A numba dispatcher compiles a new signature on its first call with it; after the
warm-up, an upload of a car with its vehicle model and its friction job must not add
any (else the first request compiles), and that car's calibration curves come from
the warm-up (the first upload of a car with its model computed them in the request).
"""

from __future__ import annotations

import numba

from backend.diagnostics import calibration_cache
from backend.diagnostics.phase import analyze_prepared
from backend.diagnostics.pipeline import complete_analysis
from backend.diagnostics.prepared import prepare
from backend.services.warm_up import WARM_UP_VEHICLE, warm_up
from models import calibration, harmonics, kernel
from models.quarter_car import QuarterCar
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import load_vehicle


def _signatures() -> dict[str, int]:
    """Compiled signatures per numba dispatcher of the analysis's kernels."""
    out = {}
    for module in (kernel, harmonics, calibration):
        for name, obj in vars(module).items():
            if isinstance(obj, numba.core.registry.CPUDispatcher):
                out[f"{module.__name__}.{name}"] = len(obj.signatures)
    return out


def test_after_the_warm_up_an_upload_and_its_friction_job_compile_nothing() -> None:
    calibration_cache.curves_for.cache_clear()
    warm_up(friction=True)
    before = _signatures()
    assert before["models.harmonics._fundamental_weights"] >= 1
    assert before["models.kernel.integrate"] >= 1
    misses = calibration_cache.curves_for.cache_info().misses
    # An upload of that car on the same test program: its curves come from the warm-up.
    v = load_vehicle(WARM_UP_VEHICLE)
    rec, _ = simulate_standard_test(QuarterCar.from_vehicle(v, 0.8), SensorOptions(seed=77))
    prep = prepare(rec, vehicle=v)
    fast = analyze_prepared(prep, v)
    assert calibration_cache.curves_for.cache_info().misses == misses
    complete_analysis(prep, fast, v, fast.band_hz, friction=True)
    assert _signatures() == before
