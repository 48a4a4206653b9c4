"""MacPherson corner benchmarks: one mixed-mode platform test, the reference set, W_y analysis.

Run directly (`python benchmarks/bench_lateral.py`) or through `run_all.py`.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

if __package__ in (None, ""):  # run as a script: make the repository root importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from backend.diagnostics import lateral
from backend.diagnostics.lateral_references import DEFECT_DESIGN, GOOD_DESIGN
from benchmarks.common import Result, format_line, timeit_ms
from models import platform
from models.macpherson import MacPhersonCorner
from models.simulate import SensorOptions
from models.vehicle import CONDITION_NAMES, load_macpherson

VEHICLE = "citroen-ax-front"
RUNS, WARMUP = 30, 3
REFERENCE_RUNS = 3
# Issue 7: one simulated mixed-mode test in at most 50 ms after warm-up.
TEST_TARGET_MS = 50.0
# Issue 13: the reference set over the nuisance parameters (66 corners) within 2 s, the
# W_y curve and classification once the references are cached within 50 ms.
REFERENCES_TARGET_MS = 2000.0
ANALYSIS_TARGET_MS = 50.0


def _corner() -> MacPhersonCorner:
    return MacPhersonCorner.from_vehicle(load_macpherson(VEHICLE), "ball_joint_backlash")


def bench_run(corner: MacPhersonCorner) -> Result:
    """`platform.run` on a prepared mixed-mode excitation (the integration alone)."""
    exc = platform.corner_excitation(corner)
    t = timeit_ms(lambda: platform.run(corner, exc), RUNS, WARMUP)
    metrics = {
        **t,
        "runs": RUNS,
        "stand_s": float(exc.vertical.motion.t_s[-1]),
        "rk4_steps": exc.vertical.n_steps,
        "step_ms": exc.vertical.step_s * 1e3,
    }
    return Result("lateral.run", "median_ms", TEST_TARGET_MS, metrics)


def bench_simulate(corner: MacPhersonCorner) -> Result:
    """The whole simulated test: excitation (cached), integration, sensors and recording."""
    sensors = SensorOptions(seed=1, wheel="FL")
    t = timeit_ms(lambda: platform.simulate_platform_test(corner, sensors), RUNS, WARMUP)
    return Result("lateral.simulate_mixed_test", "median_ms", TEST_TARGET_MS, {**t, "runs": RUNS})


def bench_references(corner: MacPhersonCorner) -> Result:
    """The reference set of a new platform test (a cache miss): 66 simulations in parallel."""
    rec, _ = platform.simulate_platform_test(corner, SensorOptions(seed=2, wheel="FL"))
    curve = lateral.w_y_curve(rec, corner.static_load_n)
    assert curve is not None
    lateral.reference_set(corner.vehicle, curve)  # compiles or loads the kernels
    samples = []
    for k in range(1, REFERENCE_RUNS + 1):
        # Another lateral amplitude (0.01 mm steps) is another platform test: not cached.
        new = replace(curve, lateral_amplitude_m=curve.lateral_amplitude_m + k * 1e-5)
        t0 = time.perf_counter()
        lateral.reference_set(corner.vehicle, new)
        samples.append((time.perf_counter() - t0) * 1e3)
    metrics = {
        "median_ms": sorted(samples)[len(samples) // 2],
        "min_ms": min(samples),
        "runs": REFERENCE_RUNS,
        "simulations": len(GOOD_DESIGN) + (len(CONDITION_NAMES) - 1) * len(DEFECT_DESIGN),
    }
    return Result("lateral.reference_curves", "median_ms", REFERENCES_TARGET_MS, metrics)


def bench_analysis(corner: MacPhersonCorner) -> Result:
    """W_y extraction and classification of one recording, references cached."""
    rec, _ = platform.simulate_platform_test(corner, SensorOptions(seed=3, wheel="FL"))
    load = corner.static_load_n
    t = timeit_ms(lambda: lateral.lateral_result(rec, load, corner.vehicle), RUNS, WARMUP)
    return Result("lateral.analysis_cached", "median_ms", ANALYSIS_TARGET_MS, {**t, "runs": RUNS})


def run() -> list[dict[str, Any]]:
    """All lateral benchmarks, as result dicts (see benchmarks.common)."""
    corner = _corner()
    results = [
        bench_run(corner),
        bench_simulate(corner),
        bench_references(corner),
        bench_analysis(corner),
    ]
    return [r.as_dict() for r in results]


if __name__ == "__main__":
    for r in run():
        print(format_line(r))
