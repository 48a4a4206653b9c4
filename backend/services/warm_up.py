"""Warm start: run the upload path once so numba compiles before the first request needs it."""

from __future__ import annotations

import logging
import time

from backend.diagnostics.phase import analyze_prepared
from backend.diagnostics.pipeline import complete_analysis
from backend.diagnostics.prepared import prepare
from backend.diagnostics.recording import read_recording
from backend.diagnostics.result import Notice
from models.quarter_car import QuarterCar
from models.recording import to_csv
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import load_vehicle

log = logging.getLogger(__name__)

# A shipped model: the warm-up's recording is a simulated test of it.
WARM_UP_VEHICLE = "opel-agila-rear"


def warm_up(friction: bool = False) -> float:
    """Read and analyse one simulated recording as an upload does; the seconds it took.

    Compiles (or loads from numba's cache, NUMBA_CACHE_DIR) every kernel of that path,
    for a car with its vehicle model (whose calibration curves it computes) and one
    without; with `friction` also those of the friction job the worker runs after an
    upload (identification and friction separation).
    """
    t0 = time.perf_counter()
    vehicle = load_vehicle(WARM_UP_VEHICLE)
    qc = QuarterCar.from_vehicle(vehicle, 1.0)
    simulated, _ = simulate_standard_test(qc, SensorOptions(seed=1, wheel="RL"))
    rec, issues = read_recording(to_csv(simulated).encode())
    notices = Notice.of_issues(issues)
    # As an upload for a car with its model: its calibration curves and model checks.
    analyze_prepared(prepare(rec, None, None, notices, vehicle), vehicle)
    prep = prepare(rec, None, None, notices)
    fast = analyze_prepared(prep, None)
    if friction:
        complete_analysis(prep, fast, None, fast.band_hz, friction=True)
    seconds = time.perf_counter() - t0
    log.info("warm-up done in %.1f s", seconds)
    return seconds
