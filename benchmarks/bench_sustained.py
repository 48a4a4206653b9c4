"""Sustained load: stands upload at a fixed rate to a real `shocklab serve`; do results keep up?

Per backend (SQLite, PostgreSQL) and per kind of car (with its vehicle model; without one,
so the job identifies a model too): stand clients upload distinct Astra Van recordings at
RATE_PER_S for DURATION_S, open loop (a slow answer does not slow the next upload), gzipped
as the stand agent sends them (SHOCKLAB_BENCH_PLAIN=1: the plain CSV). Reported:
acknowledged/s, completed/s, the upload->completed latency from the job's own timestamps
(created_at -> finished_at) and the backlog when the uploads stop.
Usage: `python benchmarks/bench_sustained.py [sqlite|postgresql ...]`; SHOCKLAB_BENCH_SECONDS
(default 60) and SHOCKLAB_BENCH_RATE (default 10) shorten or slow a trial run;
SHOCKLAB_BENCH_WORKERS=N has serve start N worker processes (default: its own default, one
per core, as `make run` starts it); SHOCKLAB_BENCH_WORKER_THREADS sets their job threads;
SHOCKLAB_BENCH_CARS=with_model runs one kind of car.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script, not through run_all.py
    sys.path.insert(0, str(ROOT))

from benchmarks.bench_service import (  # noqa: E402
    BACKENDS,
    REQUEST_TIMEOUT_S,
    UPLOAD_ERRORS,
    Ack,
    AtLeast,
    Item,
    Server,
    provision,
    serve,
    upload,
)
from benchmarks.common import Metric, Result, main_on_backends  # noqa: E402

VEHICLE = "opel-astra-van-rear"  # the baseline car: the dearer friction fit
WHEEL = "RL"
RUNDOWN_SLOPE_HZ_PER_S = 1.5
DURATION_S = float(os.environ.get("SHOCKLAB_BENCH_SECONDS", "60"))
RATE_PER_S = float(os.environ.get("SHOCKLAB_BENCH_RATE", "10"))
# The `shocklab worker` processes serve starts (None: its default, one per core) and
# their job threads (None: serve's default, 1).
WORKERS = os.environ.get("SHOCKLAB_BENCH_WORKERS")
THREADS = os.environ.get("SHOCKLAB_BENCH_WORKER_THREADS")
STANDS = 8  # stand keys the uploads rotate over
VEHICLES = 8
CLIENT_THREADS = 16  # enough that a slow answer never delays the next upload's start
# Targets of issue 16 (required; the goal is 15/s with p95 < 5 s).
COMPLETED_TARGET_PER_S = 9.0
P95_TARGET_S = 10.0
# Waiting for the backlog after the uploads stop: long enough to measure, bounded.
DRAIN_TIMEOUT_S = float(os.environ.get("SHOCKLAB_BENCH_DRAIN_S", "300"))
POLL_INTERVAL_S = 0.5
CARS = ("with_model", "without_model")
# A subset of CARS for a trial run, e.g. SHOCKLAB_BENCH_CARS=with_model.
RUN_CARS = tuple(os.environ.get("SHOCKLAB_BENCH_CARS", ",".join(CARS)).split(","))


def recordings(n: int, first_seed: int, with_model: bool) -> list[Item]:
    """`n` distinct simulated Astra Van tests as CSV; without the model name when asked."""
    from models.excitation import StandardTest
    from models.quarter_car import QuarterCar
    from models.recording import to_csv
    from models.simulate import SensorOptions, simulate_standard_test
    from models.vehicle import load_vehicle

    qc = QuarterCar.from_vehicle(load_vehicle(VEHICLE), 1.0)
    test = StandardTest(rundown_slope_hz_per_s=RUNDOWN_SLOPE_HZ_PER_S)
    items = []
    for seed in range(first_seed, first_seed + n):
        rec, _ = simulate_standard_test(qc, SensorOptions(seed=seed, wheel=WHEEL), test=test)
        if not with_model:
            # A measured-like file: no model named, so the job identifies one.
            extra = {k: v for k, v in rec.meta.extra.items() if k != "vehicle_model"}
            rec = dataclasses.replace(rec, meta=dataclasses.replace(rec.meta, extra=extra))
        items.append(Item.of(seed, to_csv(rec).encode()))
    return items


def add_vehicles(server: Server, first: int, n: int, model: str | None) -> list[str]:
    """`n` vehicles, with `model` or none; their VINs."""
    vins = [f"W0LSUST{model is None:d}{k:09d}" for k in range(first, first + n)]
    with httpx.Client(base_url=server.url, timeout=REQUEST_TIMEOUT_S) as client:
        auth = {"Authorization": f"Bearer {server.token}"}
        for vin in vins:
            body: dict[str, Any] = {"vin": vin, "make": "Opel"}
            if model is not None:
                body["vehicle_model_name"] = model
            r = client.post("/api/v1/vehicles", json=body, headers=auth)
            if r.status_code != 201:
                raise RuntimeError(f"creating vehicle {vin}: {r.status_code} {r.text}")
    return vins


def _job_rows(server: Server, job_ids: Sequence[int]) -> list[tuple[int, str, Any, Any]]:
    """(id, status, created_at, finished_at) of the jobs, read from the database."""
    from sqlalchemy import create_engine, select

    from backend.storage.models import Job

    engine = create_engine(server.database_url)
    try:
        with engine.connect() as conn:
            rows = conn.execute(
                select(Job.id, Job.status, Job.created_at, Job.finished_at).where(
                    Job.id.in_(list(job_ids))
                )
            ).all()
    finally:
        engine.dispose()
    return [(int(i), str(getattr(s, "value", s)), c, f) for i, s, c, f in rows]


def tree_cpu_s(roots: Sequence[int]) -> float:
    """CPU seconds (user + system) the processes `roots` and their descendants have used
    so far, from Linux's /proc: the service's cost per test, whatever else the machine
    runs (the database server's own processes are not among them)."""
    parents: dict[int, tuple[int, int]] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            text = (d / "stat").read_text()
        except OSError:  # ended meanwhile
            continue
        fields = text[text.rindex(")") + 2 :].split()
        parents[int(d.name)] = (int(fields[1]), int(fields[11]) + int(fields[12]))
    tree = set(roots)
    grown = True
    while grown:
        children = {pid for pid, (ppid, _) in parents.items() if ppid in tree} - tree
        tree |= children
        grown = bool(children)
    ticks = sum(t for pid, (_, t) in parents.items() if pid in tree)
    return ticks / os.sysconf("SC_CLK_TCK")


def _open(rows: Sequence[tuple[int, str, Any, Any]]) -> int:
    return sum(status not in ("done", "failed") for _, status, _, _ in rows)


def offered_load(
    server: Server, items: Sequence[Item], vins: Sequence[str], rate_per_s: float
) -> tuple[list[Ack], list[str], float, float]:
    """Upload item k at start + k / rate (open loop); acks, errors, start and end (epoch s)."""
    acks: list[Ack] = []
    errors: list[str] = []
    lock = threading.Lock()
    local = threading.local()

    def one(k: int) -> None:
        client = getattr(local, "client", None)
        if client is None:
            client = local.client = httpx.Client(base_url=server.url, timeout=REQUEST_TIMEOUT_S)
        key = server.stand_keys[k % len(server.stand_keys)]
        try:
            _, ack = upload(client, key, vins[k % len(vins)], items[k])
        except UPLOAD_ERRORS as exc:
            with lock:
                errors.append(f"{type(exc).__name__}: {exc}")
            return
        with lock:
            acks.append(ack)

    start = time.time()
    t0 = time.perf_counter()
    with ThreadPoolExecutor(CLIENT_THREADS, thread_name_prefix="stand") as pool:
        for k in range(len(items)):
            delay = t0 + k / rate_per_s - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            pool.submit(one, k)
    return acks, errors, start, time.time()


def bench_car(
    server: Server, car: str, items: Sequence[Item], vins: Sequence[str], pids: Sequence[int]
) -> Result:
    """One sustained run; every metric the issue asks for, gated on completed/s.

    `pids`: the service's processes (serve and any workers), whose CPU time is reported
    per completed test.
    """
    load_1m = os.getloadavg()[0]
    cpu_start_s = tree_cpu_s(pids)
    acks, errors, start, end = offered_load(server, items, vins, RATE_PER_S)
    job_ids = [a.job_id for a in acks]
    backlog = _open(_job_rows(server, job_ids)) if job_ids else 0
    deadline = time.monotonic() + DRAIN_TIMEOUT_S
    rows = _job_rows(server, job_ids) if job_ids else []
    while job_ids and _open(rows) and time.monotonic() < deadline:
        time.sleep(POLL_INTERVAL_S)
        rows = _job_rows(server, job_ids)
    cpu_s = tree_cpu_s(pids) - cpu_start_s
    window_s = end - start
    done = [(c, f) for _, status, c, f in rows if status == "done"]
    latency_s = np.array([(f - c).total_seconds() for c, f in done])
    # Completed during the upload window, by the jobs' own (timezone-aware) finish times.
    finished = np.array([f.timestamp() for _, f in done])
    in_window = int(np.sum(finished <= end))
    span_s = float(finished.max() - start) if done else float("nan")
    metrics: dict[str, Metric] = {
        "offered_per_s": RATE_PER_S,
        "duration_s": round(window_s, 1),
        "acknowledged": len(acks),
        "acknowledged_per_s": len(acks) / window_s,
        "upload_errors": len(errors),
        "completed_per_s": in_window / window_s,
        "completed_per_s_to_drain": len(done) / span_s if done else 0.0,
        "latency_median_s": float(np.median(latency_s)) if done else None,
        "latency_p95_s": float(np.percentile(latency_s, 95)) if done else None,
        "backlog_at_end": backlog,
        "done": len(done),
        "failed": sum(status == "failed" for _, status, _, _ in rows),
        "unfinished_after_drain": _open(rows),
        "load_1m": load_1m,
        "service_cpu_ms_per_test": 1e3 * cpu_s / len(done) if done else None,
    }
    if errors:
        metrics["first_error"] = errors[0][:200]
    workers = WORKERS or f"{os.cpu_count()} (one per core)"
    threads = f",threads={THREADS}" if THREADS else ""
    name = f"service.sustained[{server.backend},{car},workers={workers}{threads}]"
    return AtLeast(name, "completed_per_s", COMPLETED_TARGET_PER_S, metrics)


def p95_result(completed: Result) -> Result:
    """The latency gate of the same run."""
    metrics: dict[str, Metric] = {
        "latency_p95_s": completed.metrics.get("latency_p95_s"),
        "unfinished_after_drain": completed.metrics.get("unfinished_after_drain"),
    }
    name = completed.name.replace("sustained", "sustained_p95")
    return Result(name, "latency_p95_s", P95_TARGET_S, metrics)


# Budget of database bytes per uploaded test (recording, analysis, job and their indexes).
BYTES_PER_TEST_BUDGET = 1_000_000


def database_bytes(server: Server) -> int:
    """The size of the server's database now (PostgreSQL: the database; SQLite: the file
    after a checkpoint)."""
    from sqlalchemy import create_engine

    engine = create_engine(server.database_url)
    try:
        with engine.connect() as conn:
            if server.backend == "postgresql":
                return int(
                    conn.exec_driver_sql("SELECT pg_database_size(current_database())").scalar()
                    or 0
                )
            conn.exec_driver_sql("PRAGMA wal_checkpoint(TRUNCATE)")
            pages = int(conn.exec_driver_sql("PRAGMA page_count").scalar() or 0)
            return pages * int(conn.exec_driver_sql("PRAGMA page_size").scalar() or 0)
    finally:
        engine.dispose()


def storage_result(server: Server, uploaded_bytes: Sequence[int], empty_bytes: int) -> Result:
    """Database bytes per stored test: the growth since `empty_bytes` over the tests stored."""
    from sqlalchemy import String, create_engine, func, select

    from backend.storage.models import Analysis, Job, Measurement

    engine = create_engine(server.database_url)
    try:
        with engine.connect() as conn:
            n = int(conn.scalar(select(func.count()).select_from(Measurement)) or 0)
            n_jobs = int(conn.scalar(select(func.count()).select_from(Job)) or 0)
            gz = float(conn.scalar(select(func.avg(func.length(Measurement.recording_gz)))) or 0)
            as_text = func.length(func.cast(Analysis.result, String))
            json_bytes = float(conn.scalar(select(func.avg(as_text))) or 0)
            size = (
                {  # with TOAST and indexes; the names are constants
                    table: int(
                        conn.exec_driver_sql(f"SELECT pg_total_relation_size('{table}')").scalar()
                        or 0
                    )
                    for table in ("measurements", "analyses", "jobs")
                }
                if server.backend == "postgresql"
                else {}
            )
    finally:
        engine.dispose()
    grown = database_bytes(server) - empty_bytes
    metrics: dict[str, Metric] = {
        "tests": n,
        "upload_bytes": float(np.mean(uploaded_bytes)) if uploaded_bytes else None,
        "recording_gz_bytes": gz,
        "analysis_json_bytes": json_bytes,
        "bytes_per_test": grown / n if n else None,
        "database_growth_bytes": grown,
    }
    for table, bytes_ in size.items():
        rows = n_jobs if table == "jobs" else n
        metrics[f"{table}_bytes_per_row"] = bytes_ / rows if rows else None
    name = f"service.storage_per_test[{server.backend}]"
    return Result(name, "bytes_per_test", BYTES_PER_TEST_BUDGET, metrics)


def run(backends: Sequence[str] = BACKENDS) -> list[dict[str, Any]]:
    """The sustained-load runs on each backend, both kinds of car, as result dicts."""
    n = max(1, round(DURATION_S * RATE_PER_S))
    results: list[Result] = []
    for b, backend in enumerate(backends):
        hosted = {
            k: v
            for k, v in (
                ("SHOCKLAB_WORKER_PROCESSES", WORKERS),
                ("SHOCKLAB_WORKER_THREADS", THREADS),
            )
            if v is not None
        }
        with serve(backend, hosted) as server:
            provision(server, STANDS, 0)
            uploaded: list[int] = []
            empty_bytes = database_bytes(server)
            for c, car in enumerate(CARS):
                if car not in RUN_CARS:
                    continue
                with_model = car == "with_model"
                items = recordings(n, 50_000 + 10_000 * (2 * b + c), with_model)
                vins = add_vehicles(server, c * VEHICLES, VEHICLES, VEHICLE if with_model else None)
                completed = bench_car(server, car, items, vins, [server.process.proc.pid])
                results += [completed, p95_result(completed)]
                uploaded += [len(i.data) for i in items]
            results.append(storage_result(server, uploaded, empty_bytes))
    return [r.as_dict() for r in results]


if __name__ == "__main__":
    main_on_backends(run, BACKENDS)
