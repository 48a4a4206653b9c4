"""Analysis benchmarks: the fast diagnosis, the friction fit, identification + friction fit.

Each benchmark analyses simulated 20 s, 1 kHz stand recordings (standard test with a
1.5 Hz/s run-down and a 2.2 s rest) of the Opel Astra Van rear at setting 15 with its
table friction (40 N). Every timed run gets its own recording (a different noise seed),
so nothing recording-specific is cached between runs; in particular each identified
model is new and its calibration curves are computed inside the timed run, as for a
new car in the workshop. The vehicle's own calibration curves are cached (warm-up).
The friction separation and the identification are also timed alone, on one kernel
thread as a service job runs them (`JOB_KERNEL_THREADS`).
"""

from __future__ import annotations

from typing import Any

from benchmarks.common import Result, format_line, stats_ms
from models.excitation import StandardTest
from models.quarter_car import QuarterCar
from models.recording import Recording
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import VehicleModel, load_vehicle

VEHICLE = "opel-astra-van-rear"
SETTING = 15
ATS1_N = 40.0
TEST = StandardTest(rundown_slope_hz_per_s=1.5, rest_s=2.2)  # 20.0 s at 1 kHz

FAST_TARGET_MS = 10.0
FRICTION_TARGET_MS = 1000.0
IDENTIFIED_TARGET_MS = 3000.0
# Issue 16: each at least 5x cheaper in CPU than on 2026-12-17 before the work (friction
# fit 261 ms, identification + friction 790 ms on a quiet machine): 1/5 of those.
FRICTION_CPU_TARGET_MS = 261.0 / 5
IDENTIFICATION_CPU_TARGET_MS = (790.0 - 261.0) / 5
FAST_RUNS = 30
FRICTION_RUNS = 5
IDENTIFIED_RUNS = 5
# The parts alone: more recordings, for a median the shared machine's swings move less.
PARTS_RUNS = 15
WARMUP = 1


def recordings(vehicle: VehicleModel, n: int, first_seed: int) -> list[Recording]:
    """`n` simulated recordings of the benchmark wheel, differing only in sensor noise."""
    scale = {r.setting: r.multiplier for r in vehicle.damper.settings}[SETTING]
    qc = QuarterCar.from_vehicle(vehicle, scale, ats1_n=ATS1_N)
    return [
        simulate_standard_test(qc, SensorOptions(seed=first_seed + i), test=TEST)[0]
        for i in range(n)
    ]


def _time_each(
    fn: Any, recs: list[Any], warmup: int = WARMUP, setup: Any = None
) -> tuple[dict, Any]:
    """Time `fn(setup(rec))` once per recording after `warmup` untimed calls on the first
    ones; `setup` (untimed) runs just before, as a job prepares its recording.

    Wall time and the process's CPU time (all threads): on a shared machine the CPU
    time is the cost that load does not inflate, and what a worker's capacity divides.
    """
    import time

    def given(rec: Any) -> Any:
        return rec if setup is None else setup(rec)

    for rec in recs[:warmup]:
        fn(given(rec))
    samples, cpu, last = [], [], None
    for rec in recs[warmup:]:
        arg = given(rec)
        t0, c0 = time.perf_counter(), time.process_time()
        last = fn(arg)
        samples.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    cpu_ms = stats_ms(cpu)
    return {**stats_ms(samples), "cpu_median_ms": cpu_ms["median_ms"]}, last


def bench_fast(vehicle: VehicleModel) -> Result:
    """`prepare` + `analyze_prepared` with the vehicle model and every data-quality check
    (calibration curves cached)."""
    from backend.diagnostics.phase import analyze_prepared
    from backend.diagnostics.prepared import prepare

    recs = recordings(vehicle, FAST_RUNS + 3, 100)
    t, res = _time_each(
        lambda r: analyze_prepared(prepare(r, vehicle=vehicle), vehicle), recs, warmup=3
    )
    metrics = {**t, "target_ms": FAST_TARGET_MS, "runs": FAST_RUNS, "duration_s": res.duration_s}
    return Result("analysis.fast", "median_ms", FAST_TARGET_MS, metrics)


def _bench_whole(
    name: str, model: VehicleModel | None, recs: list, runs: int, target_ms: float
) -> Result:
    """The whole analysis (with the friction fit) of `recs` against `model`."""
    from backend.diagnostics.pipeline import analyze_recording

    t, res = _time_each(lambda r: analyze_recording(r, model), recs)
    fr = res.friction
    metrics = {
        **t,
        "target_ms": target_ms,
        "runs": runs,
        "status": fr.status,
        "ats1_true_n": ATS1_N,
        "ats1_est_n": fr.estimate_n,
        "ats1_sigma_n": fr.uncertainty_n,
    }
    return Result(name, "median_ms", target_ms, metrics)


def bench_friction(vehicle: VehicleModel) -> Result:
    """The whole analysis with the friction fit on the vehicle's own model."""
    recs = recordings(vehicle, FRICTION_RUNS + WARMUP, 200)
    return _bench_whole("analysis.friction_fit", vehicle, recs, FRICTION_RUNS, FRICTION_TARGET_MS)


def bench_identified(vehicle: VehicleModel) -> Result:
    """The whole analysis without a vehicle model: identification, theta1 and friction."""
    recs = recordings(vehicle, IDENTIFIED_RUNS + WARMUP, 300)
    return _bench_whole(
        "analysis.identify_and_friction_fit", None, recs, IDENTIFIED_RUNS, IDENTIFIED_TARGET_MS
    )


def bench_parts(vehicle: VehicleModel) -> list[Result]:
    """The friction separation alone (vehicle model) and the identification alone, after
    `prepare` and the fast part (not timed), on the kernel threads of a service job."""
    import numba

    from backend.jobs.queue import JOB_KERNEL_THREADS
    from models import kernel

    threads = numba.get_num_threads()
    kernel.use_threads(JOB_KERNEL_THREADS)
    try:
        return _parts(vehicle, JOB_KERNEL_THREADS)
    finally:
        kernel.use_threads(threads)


def _parts(vehicle: VehicleModel, kernel_threads: int) -> list[Result]:
    from backend.diagnostics.friction import separate_friction
    from backend.diagnostics.identification import identify_model
    from backend.diagnostics.phase import analyze_prepared
    from backend.diagnostics.prepared import prepare

    recs = recordings(vehicle, PARTS_RUNS + WARMUP, 400)

    def with_model(r: Recording) -> tuple[Any, Any]:
        p = prepare(r, vehicle=vehicle)
        return p, analyze_prepared(p, vehicle)

    # Each recording prepared just before its fit and dropped after it, as in a job: a
    # fit on a recording prepared long before (all of them kept) costs 20-25 % more
    # CPU (its arrays out of the caches, the heap grown by every replay kept).
    t_fr, fr = _time_each(
        lambda pf: separate_friction(pf[0], vehicle, pf[1]), recs, setup=with_model
    )
    t_id, ident = _time_each(identify_model, recs, setup=prepare)
    common = {"runs": PARTS_RUNS, "kernel_threads": kernel_threads}
    fr_metrics = {**t_fr, **common, "ats1_est_n": fr.estimate_n}
    id_metrics = {**t_id, **common, "ats1_est_n": ident.parameters["ats1_n"]}
    return [
        Result(
            "analysis.friction_separation_only", "cpu_median_ms", FRICTION_CPU_TARGET_MS, fr_metrics
        ),
        Result(
            "analysis.identification_only",
            "cpu_median_ms",
            IDENTIFICATION_CPU_TARGET_MS,
            id_metrics,
        ),
    ]


def run() -> list[dict[str, Any]]:
    """All analysis benchmarks, as result dicts (name, median_ms, target_ms, pass, ...)."""
    v = load_vehicle(VEHICLE)
    results = [bench_fast(v), bench_friction(v), bench_identified(v), *bench_parts(v)]
    return [r.as_dict() for r in results]


if __name__ == "__main__":
    for r in run():
        print(format_line(r))
