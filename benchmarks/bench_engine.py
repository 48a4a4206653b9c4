"""Engine benchmarks: one standard test, a reference solver, calibration curves, start-up."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import Result, format_line, stats_ms, timeit_ms
from models import kernel, simulate
from models.calibration import calibration_curve
from models.excitation import StandardTest
from models.quarter_car import QuarterCar
from models.simulate import Excitation, SensorOptions
from models.vehicle import G, load_vehicle

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
VEHICLE = "opel-astra-van-rear"
VEHICLES = ("opel-astra-van-rear", "opel-agila-rear")
DAMPER_SCALE = 1.0  # setting 19, the Astra's reference setting
ENGINE_RUNS, ENGINE_WARMUP = 50, 3
IVP_RUNS = 3
CURVE_RUNS, CURVE_WARMUP = 5, 1
CLI_RUNS, CLI_WARMUP = 5, 1
COLD_RUNS = 5

RUN_TARGET_MS = 15.0
CURVE_TARGET_MS = 1000.0
CLI_TARGET_MS = 3000.0
COLD_TARGET_MS = 2000.0
# The reference solver should agree to well below the force sensor's noise (10 N, 1 sigma).
IVP_AGREEMENT_TARGET_N = 1.0

COLD_START_SCRIPT = """\
import time
_t0 = time.perf_counter()
import json
import models.simulate as simulate
from models import kernel
from models.quarter_car import QuarterCar
from models.vehicle import load_vehicle
_t1 = time.perf_counter()
qc = QuarterCar.from_vehicle(load_vehicle("opel-astra-van-rear"), 1.0)
truth = simulate.run(qc, simulate.stepped_sine_excitation(10.0, 1.0))
_t2 = time.perf_counter()
st = kernel.integrate.stats
print(json.dumps({
    "import_ms": (_t1 - _t0) * 1e3,
    "first_run_ms": (_t2 - _t1) * 1e3,
    "script_ms": (_t2 - _t0) * 1e3,
    "cache_hits": sum(st.cache_hits.values()),
    "cache_misses": sum(st.cache_misses.values()),
    "samples": int(truth.t_s.shape[0]),
}))
"""


def _astra() -> tuple[QuarterCar, StandardTest, Excitation]:
    """The Astra van at setting 19, all effects on, and its prepared standard excitation."""
    v = load_vehicle(VEHICLE)
    qc = QuarterCar.from_vehicle(v, DAMPER_SCALE)
    test = StandardTest(amplitude_m=v.stand.amplitude_m)
    return qc, test, simulate.standard_excitation(qc.static_load_n, test)


def bench_run(qc: QuarterCar, exc: Excitation) -> Result:
    """`simulate.run` on a prepared excitation, with its parts timed on their own."""
    t = timeit_ms(lambda: simulate.run(qc, exc), ENGINE_RUNS, ENGINE_WARMUP)
    m = exc.motion
    p = qc.kernel_params()
    y0 = qc.static_state(float(m.zeta_m[0]))
    integ = timeit_ms(
        lambda: kernel.integrate(p, m.zeta_m, m.zeta_dot_m_s, exc.step_s, y0, exc.every),
        ENGINE_RUNS,
        ENGINE_WARMUP,
    )
    static = timeit_ms(lambda: qc.static_state(0.0), ENGINE_RUNS, ENGINE_WARMUP)
    params = timeit_ms(qc.kernel_params, ENGINE_RUNS, ENGINE_WARMUP)
    metrics = {
        **t,
        "runs": ENGINE_RUNS,
        "stand_s": float(m.t_s[-1]),
        "samples": int(exc.output_times_s.shape[0]),
        "rk4_steps": exc.n_steps,
        "integrate_ms": integ["median_ms"],
        "static_state_ms": static["median_ms"],
        "kernel_params_ms": params["median_ms"],
    }
    return Result("engine.run", "median_ms", RUN_TARGET_MS, metrics)


def bench_simulate_standard_test(qc: QuarterCar, test: StandardTest) -> Result:
    """The whole `simulate_standard_test`: excitation, integration and sensor model."""
    sensors = SensorOptions(noise=True, seed=1)
    t = timeit_ms(lambda: simulate.simulate_standard_test(qc, sensors), ENGINE_RUNS, ENGINE_WARMUP)
    exc_t = timeit_ms(
        lambda: simulate.standard_excitation(qc.static_load_n, test), ENGINE_RUNS, ENGINE_WARMUP
    )
    truth = simulate.run(qc, simulate.standard_excitation(qc.static_load_n, test))
    rec_t = timeit_ms(lambda: simulate.to_recording(qc, truth, sensors), ENGINE_RUNS, ENGINE_WARMUP)
    metrics = {
        **t,
        "runs": ENGINE_RUNS,
        "excitation_ms": exc_t["median_ms"],
        "to_recording_ms": rec_t["median_ms"],
    }
    return Result("engine.simulate_standard_test", "median_ms", RUN_TARGET_MS, metrics)


def _contact_force_n(p: np.ndarray, y: np.ndarray, z: float, zd: float) -> float:
    """Contact force N from the right-hand side: m1 (zeta1'' + g) + m2 (zeta2'' + g)."""
    d = kernel.rhs_python(p, y, z, zd)
    return float(p[kernel.P_M1] * (d[1] + G) + p[kernel.P_M2] * (d[3] + G))


def bench_solve_ivp(qc: QuarterCar, exc: Excitation, engine_median_ms: float) -> Result:
    """scipy's RK45 on the kernel's right-hand side, against the engine's contact force."""
    from scipy.integrate import solve_ivp

    m = exc.motion
    p = qc.kernel_params()
    y0 = qc.static_state(float(m.zeta_m[0]))
    # Writeable copies: np.interp copies a read-only (cached, shared) array on every call.
    tg, zg, zdg = (np.array(a) for a in (m.t_s, m.zeta_m, m.zeta_dot_m_s))
    t_out = exc.output_times_s

    def fun(t: float, y: np.ndarray) -> np.ndarray:
        z = float(np.interp(t, tg, zg))
        zd = float(np.interp(t, tg, zdg))
        return kernel.rhs_python(p, y, z, zd)

    sols: list[Any] = []

    def solve() -> None:
        sols.append(
            solve_ivp(
                fun,
                (0.0, float(t_out[-1])),
                y0,
                method="RK45",
                rtol=1e-6,
                atol=1e-9,
                max_step=1e-3,
                t_eval=t_out,
            )
        )

    kernel.rhs_python(p, y0, 0.0, 0.0)  # compile or load the Python-callable right-hand side
    t = timeit_ms(solve, IVP_RUNS, warmup=0)
    sol = sols[-1]
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    truth = simulate.run(qc, exc)
    zd_out = m.zeta_dot_m_s[:: 2 * exc.every]
    n_ivp = np.array(
        [_contact_force_n(p, sol.y[:, i], truth.zeta_m[i], zd_out[i]) for i in range(t_out.size)]
    )
    metrics = {
        **t,
        "runs": IVP_RUNS,
        "nfev": int(sol.nfev),
        "engine_ms": engine_median_ms,
        "ratio_ivp_to_engine": t["median_ms"] / engine_median_ms,
        "max_abs_dN_n": float(np.max(np.abs(n_ivp - truth.contact_force_n))),
        "max_abs_f_dz_n": float(np.max(np.abs(truth.f_dz_n))),
        "max_abs_dbody_m": float(np.max(np.abs(sol.y[0] - truth.body_m - y0[0]))),
        "max_abs_dwheel_m": float(np.max(np.abs(sol.y[2] - truth.wheel_m - y0[2]))),
    }
    return Result("engine.solve_ivp_rk45", "max_abs_dN_n", IVP_AGREEMENT_TARGET_N, metrics)


def bench_calibration_curve(name: str) -> Result:
    """One vehicle's non-linear calibration curve, in process."""
    import numba

    v = load_vehicle(name)
    curves: list[Any] = []
    t = timeit_ms(
        lambda: curves.append(calibration_curve(v, "nonlinear")), CURVE_RUNS, CURVE_WARMUP
    )
    metrics = {
        **t,
        "runs": CURVE_RUNS,
        "points": len(curves[-1].points),
        "numba_threads": numba.get_num_threads(),
    }
    return Result(f"engine.calibration_curve[{name}]", "median_ms", CURVE_TARGET_MS, metrics)


def _run_checked(cmd: list[str]) -> str:
    """Run a command from the project root; its stdout, or an error with its stderr."""
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}: {proc.stderr.strip()}")
    return proc.stdout


def bench_cli_calibration(name: str) -> Result:
    """`shocklab calibration --json` as a whole process, imports included."""
    cmd = [
        str(BIN / "shocklab"),
        "calibration",
        "--vehicle",
        name,
        "--model",
        "nonlinear",
        "--json",
    ]
    outputs: list[str] = []
    t = timeit_ms(lambda: outputs.append(_run_checked(cmd)), CLI_RUNS, CLI_WARMUP)
    doc = json.loads(outputs[-1])
    metrics = {**t, "runs": CLI_RUNS, "points": len(doc["points"])}
    return Result(f"cli.calibration[{name}]", "median_ms", CLI_TARGET_MS, metrics)


def bench_cold_start() -> Result:
    """A fresh process: import the engine and run one short test, numba cache present."""
    cmd = [sys.executable, "-c", COLD_START_SCRIPT]
    _run_checked(cmd)  # warm the numba cache
    walls, inner = [], []
    for _ in range(COLD_RUNS):
        t0 = time.perf_counter()
        out = _run_checked(cmd)
        walls.append(time.perf_counter() - t0)
        inner.append(json.loads(out.strip().splitlines()[-1]))
    wall = stats_ms(walls)

    def med(key: str) -> float:
        return float(np.median([d[key] for d in inner]))

    metrics = {
        "wall_median_ms": wall["median_ms"],
        "wall_p90_ms": wall["p90_ms"],
        "wall_min_ms": wall["min_ms"],
        "script_median_ms": med("script_ms"),
        "import_median_ms": med("import_ms"),
        "first_run_median_ms": med("first_run_ms"),
        "runs": COLD_RUNS,
        "cache_hits": int(min(d["cache_hits"] for d in inner)),
        "cache_misses": int(max(d["cache_misses"] for d in inner)),
    }
    return Result("engine.cold_start", "wall_median_ms", COLD_TARGET_MS, metrics)


def run() -> list[dict[str, Any]]:
    """All engine benchmarks, as result dicts."""
    qc, test, exc = _astra()
    results = [bench_run(qc, exc), bench_simulate_standard_test(qc, test)]
    engine_ms = float(results[0].metrics["median_ms"])  # type: ignore[arg-type]
    results.append(bench_solve_ivp(qc, exc, engine_ms))
    results += [bench_calibration_curve(n) for n in VEHICLES]
    results += [bench_cli_calibration(n) for n in VEHICLES]
    results.append(bench_cold_start())
    return [r.as_dict() for r in results]


if __name__ == "__main__":
    for r in run():
        print(format_line(r))
