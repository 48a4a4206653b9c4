"""Service benchmarks: uploads through a real `shocklab serve`, on SQLite and on PostgreSQL.

Per backend: sequential upload latency, throughput of 8 concurrent clients, then whether
every acknowledged upload is in the database and how long the queued friction jobs take.
The recordings go as the stand agent sends them (gzipped; SHOCKLAB_BENCH_PLAIN=1 sends
the plain CSV, as `shocklab upload` sends a .csv file).
Usage: `python benchmarks/bench_service.py [sqlite|postgresql ...]` (default: both).
"""

from __future__ import annotations

import hashlib
import os
import secrets
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script, not through run_all.py
    sys.path.insert(0, str(ROOT))

from backend.agent.uploader import gzipped, media_type  # noqa: E402
from benchmarks.common import Metric, Result, main_on_backends  # noqa: E402
from tests.live_service import (  # noqa: E402
    START_TIMEOUT_S,
    ServeProcess,
    hermetic_env,
    log_tail,
    serving,
    shocklab_json,
)

BACKENDS = ("sqlite", "postgresql")
PG_ADMIN = "postgresql://postgres@127.0.0.1:5432/postgres"

VEHICLE = "opel-agila-rear"
WHEEL = "RL"
RUNDOWN_SLOPE_HZ_PER_S = 1.5  # about 19 s of recording at 1 kHz
LATENCY_WARMUP, LATENCY_RUNS = 5, 100
CLIENTS, THROUGHPUT_UPLOADS, THROUGHPUT_VEHICLES = 8, 240, 8

MEDIAN_TARGET_MS = 60.0
P99_TARGET_MS = 200.0
THROUGHPUT_TARGET_PER_S = 20.0

REQUEST_TIMEOUT_S = 60.0
# Uploads are gzipped as the stand agent sends them; 1: plain CSV, as `shocklab upload`
# sends a .csv file.
PLAIN_UPLOADS = os.environ.get("SHOCKLAB_BENCH_PLAIN") == "1"
DRAIN_TIMEOUT_S = 900.0
POLL_INTERVAL_S = 0.25
EMAIL = "bench@shocklab.example"


@dataclass(frozen=True)
class Item:
    """One pre-generated recording to upload, as the stand sends it."""

    seed: int
    filename: str
    data: bytes
    sha256: str

    @classmethod
    def of(cls, seed: int, csv: bytes) -> Item:
        """The recording of `seed` gzipped as the stand agent sends it (on the stand PC,
        before the clock runs), or the plain CSV with SHOCKLAB_BENCH_PLAIN=1."""
        name = f"bench-{seed}.csv"
        name, data = (name, csv) if PLAIN_UPLOADS else gzipped(name, csv)
        return cls(seed, name, data, hashlib.sha256(data).hexdigest())


@dataclass(frozen=True)
class Ack:
    """An acknowledged upload: the measurement, its queued job and what was sent."""

    measurement_id: int
    job_id: int
    sha256: str


@dataclass
class Server:
    """A running `shocklab serve` and what it was started with."""

    backend: str
    url: str
    database_url: str
    env: dict[str, str]
    process: ServeProcess
    token: str = ""
    stand_keys: list[str] = field(default_factory=list)
    vins: list[str] = field(default_factory=list)


class UploadRejectedError(Exception):
    """An upload that was not answered 201."""


# What a client counts as a failed upload (and goes on after).
UPLOAD_ERRORS = (UploadRejectedError, httpx.HTTPError, ValueError, KeyError, TypeError)


@dataclass(frozen=True)
class AtLeast(Result):
    """A result gated by `metrics[metric] >= limit`."""

    @property
    def target(self) -> str:
        return f"{self.metric}>={self.limit:g}"

    @property
    def passed(self) -> bool:
        value = self.metrics.get(self.metric)
        return isinstance(value, int | float) and float(value) >= self.limit


def recordings(n: int, first_seed: int = 1000) -> list[Item]:
    """`n` distinct simulated standard tests of the Agila's rear wheel, as CSV bytes."""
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
        items.append(Item.of(seed, to_csv(rec).encode()))
    return items


@contextmanager
def _database(backend: str, data_dir: Path) -> Iterator[str]:
    """The SQLAlchemy URL of a fresh database; a PostgreSQL one is dropped afterwards."""
    if backend == "sqlite":
        yield f"sqlite:///{data_dir / 'shocklab.db'}"
        return
    import psycopg

    name = f"shocklab_bench_{secrets.token_hex(4)}"
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    try:
        yield f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}"
    finally:
        with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


@contextmanager
def serve(
    backend: str, settings: dict[str, str] | None = None, start_timeout_s: float = START_TIMEOUT_S
) -> Iterator[Server]:
    """A `shocklab serve` on a free port with its own data dir and database, until exit.

    `settings` adds SHOCKLAB_* variables, e.g. {"SHOCKLAB_WORKER_THREADS": "0"}.
    """
    with tempfile.TemporaryDirectory(prefix=f"shocklab-bench-{backend}-") as tmp:
        data_dir = Path(tmp) / "data"
        with _database(backend, data_dir) as database_url:
            env = hermetic_env(
                data_dir, {"SHOCKLAB_DATABASE_URL": database_url, **(settings or {})}
            )
            with serving(env, Path(tmp) / "serve.log", ready_timeout_s=start_timeout_s) as proc:
                yield Server(backend, proc.url, database_url, env, proc)


def _vin(n: int) -> str:
    """A valid 17-character VIN (no I, O or Q) numbered n."""
    return f"W0LBENCH{n:09d}"


def provision(server: Server, stands: int, vehicles: int) -> None:
    """Workshop, admin and stand keys by the CLI; a bearer token and the vehicles by the API."""
    shocklab_json(server.env, "admin", "create-workshop", "Bench")
    password = secrets.token_urlsafe(16)
    user = ("--workshop", "Bench", "--email", EMAIL, "--password", password, "--role", "admin")
    shocklab_json(server.env, "admin", "create-user", *user)
    for i in range(1, stands + 1):
        key = shocklab_json(
            server.env, "admin", "create-stand-key", "--workshop", "Bench", "--stand-id", f"s{i}"
        )
        server.stand_keys.append(str(key["key"]))
    with httpx.Client(base_url=server.url, timeout=REQUEST_TIMEOUT_S) as client:
        r = client.post("/api/v1/auth/token", data={"username": EMAIL, "password": password})
        r.raise_for_status()
        server.token = str(r.json()["access_token"])
        auth = {"Authorization": f"Bearer {server.token}"}
        for n in range(1, vehicles + 1):
            body = {"vin": _vin(n), "vehicle_model_name": VEHICLE, "make": "Opel"}
            r = client.post("/api/v1/vehicles", json=body, headers=auth)
            if r.status_code != 201:
                raise RuntimeError(f"creating vehicle {n}: {r.status_code} {r.text}")
            server.vins.append(_vin(n))


def upload(client: httpx.Client, key: str, vin: str, item: Item) -> tuple[float, Ack]:
    """POST one recording; the wall time in s to the parsed 201 answer, and the answer's ids."""
    t0 = time.perf_counter()
    r = client.post(
        "/api/v1/measurements",
        headers={"X-API-Key": key},
        data={"vin": vin, "wheel": WHEEL},
        files={"file": (item.filename, item.data, media_type(item.data))},
    )
    body = r.json()
    elapsed = time.perf_counter() - t0
    if r.status_code != 201:
        raise UploadRejectedError(f"{r.status_code}: {str(body)[:300]}")
    ack = Ack(int(body["id"]), int(body["result"]["friction"]["job_id"]), item.sha256)
    return elapsed, ack


def _ms(samples_s: Sequence[float]) -> dict[str, float]:
    """Median, p90, p99, min and max of durations in s, as ms."""
    ms = np.asarray(samples_s, dtype=float) * 1e3
    return {
        "median_ms": float(np.median(ms)),
        "p90_ms": float(np.percentile(ms, 90)),
        "p99_ms": float(np.percentile(ms, 99)),
        "min_ms": float(np.min(ms)),
        "max_ms": float(np.max(ms)),
    }


def bench_latency(
    server: Server, items: Sequence[Item], acks: list[Ack], errors: list[str]
) -> list[Result]:
    """Sequential uploads by one stand, after warm-up ones: median and p99 wall time."""
    warm, timed = items[:LATENCY_WARMUP], items[LATENCY_WARMUP:]
    load_1m = os.getloadavg()[0]
    samples = []
    with httpx.Client(base_url=server.url, timeout=REQUEST_TIMEOUT_S) as client:
        key, vin = server.stand_keys[0], server.vins[0]
        for n, item in enumerate(items):
            try:
                elapsed, ack = upload(client, key, vin, item)
            except UPLOAD_ERRORS as exc:
                errors.append(f"{type(exc).__name__}: {exc}")
                continue
            acks.append(ack)
            if n >= len(warm):
                samples.append(elapsed)
    stats = _ms(samples) if samples else {}
    metrics: dict[str, Metric] = {
        **stats,
        "runs": len(samples),
        "warmup": len(warm),
        "errors": len(errors),
        "upload_kb": float(np.mean([len(i.data) for i in timed]) / 1024),
        "load_1m": load_1m,
    }
    name = f"service.upload_latency[{server.backend}]"
    p99: dict[str, Metric] = {"p99_ms": stats.get("p99_ms"), "runs": len(samples)}
    return [
        Result(name, "median_ms", MEDIAN_TARGET_MS, metrics),
        Result(f"service.upload_latency_p99[{server.backend}]", "p99_ms", P99_TARGET_MS, p99),
    ]


@dataclass
class _Load:
    """What the concurrent clients share: the next item, the answers and the failures."""

    items: Sequence[Item]
    next_index: int = 0
    acks: list[Ack] = field(default_factory=list)
    latencies_s: list[float] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    first_start: float = float("inf")
    last_end: float = 0.0
    lock: threading.Lock = field(default_factory=threading.Lock)

    def take(self) -> int | None:
        """The index of the next item to upload, None when all are taken."""
        with self.lock:
            if self.next_index >= len(self.items):
                return None
            self.next_index += 1
            return self.next_index - 1


def _client_loop(server: Server, load: _Load, key: str, barrier: threading.Barrier) -> None:
    """One stand's client: upload items until none are left, recording every outcome."""
    with httpx.Client(base_url=server.url, timeout=REQUEST_TIMEOUT_S) as client:
        barrier.wait()
        while (i := load.take()) is not None:
            vin = server.vins[i % len(server.vins)]
            t0 = time.perf_counter()
            try:
                elapsed, ack = upload(client, key, vin, load.items[i])
            except UPLOAD_ERRORS as exc:
                with load.lock:
                    load.errors.append(f"{type(exc).__name__}: {exc}")
                continue
            t1 = time.perf_counter()
            with load.lock:
                load.acks.append(ack)
                load.latencies_s.append(elapsed)
                load.first_start = min(load.first_start, t0)
                load.last_end = max(load.last_end, t1)


def bench_throughput(
    server: Server, items: Sequence[Item], acks: list[Ack], errors: list[str]
) -> tuple[Result, float]:
    """CLIENTS stands uploading at once to several vehicles: uploads/s; the end time."""
    load = _Load(items)
    load_1m = os.getloadavg()[0]
    barrier = threading.Barrier(CLIENTS)
    threads = [
        threading.Thread(target=_client_loop, args=(server, load, server.stand_keys[c], barrier))
        for c in range(CLIENTS)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    acks += load.acks
    wall_s = load.last_end - load.first_start if load.acks else float("nan")
    rate = len(load.acks) / wall_s if load.acks else 0.0
    lat = _ms(load.latencies_s) if load.latencies_s else {}
    metrics: dict[str, Metric] = {
        "uploads_per_s": rate,
        "uploads": len(load.acks),
        "clients": CLIENTS,
        "vehicles": len(server.vins),
        "wall_s": wall_s,
        "errors": len(load.errors),
        "median_ms": lat.get("median_ms"),
        "p99_ms": lat.get("p99_ms"),
        "load_1m": load_1m,
    }
    errors += load.errors
    name = f"service.upload_throughput[{server.backend}]"
    return AtLeast(name, "uploads_per_s", THROUGHPUT_TARGET_PER_S, metrics), load.last_end


def _engine(server: Server) -> Any:
    """A plain SQLAlchemy engine on the server's database, for reading behind its back."""
    from sqlalchemy import create_engine

    return create_engine(server.database_url)


def bench_durability(server: Server, acks: Sequence[Ack]) -> Result:
    """Every acknowledged upload is stored, with the bytes sent and a current analysis."""
    from sqlalchemy import select

    from backend.storage.models import Analysis, Job, Measurement

    engine = _engine(server)
    try:
        with engine.connect() as conn:
            stored = dict(conn.execute(select(Measurement.id, Measurement.sha256)).all())
            current = set(
                conn.execute(
                    select(Analysis.measurement_id).where(Analysis.is_current.is_(True))
                ).scalars()
            )
            jobs = set(conn.execute(select(Job.id)).scalars())
    finally:
        engine.dispose()
    missing = [a.measurement_id for a in acks if a.measurement_id not in stored]
    wrong = [a.measurement_id for a in acks if stored.get(a.measurement_id, a.sha256) != a.sha256]
    metrics: dict[str, Metric] = {
        "acknowledged": len(acks),
        "stored": len(stored),
        "missing": len(missing),
        "sha_mismatch": len(wrong),
        "no_current_analysis": sum(a.measurement_id not in current for a in acks),
        "job_rows_missing": sum(a.job_id not in jobs for a in acks),
        # Stored although the client got no 201 (an error after the commit).
        "unacknowledged": len(stored.keys() - {a.measurement_id for a in acks}),
    }
    metrics["lost"] = sum(
        int(metrics[k])  # type: ignore[arg-type]
        for k in ("missing", "sha_mismatch", "no_current_analysis", "job_rows_missing")
    )
    return Result(f"service.durability[{server.backend}]", "lost", 0, metrics)


def _job_states(server: Server, job_ids: set[int]) -> dict[int, str]:
    """The status of each of the jobs, read from the database."""
    from sqlalchemy import select

    from backend.storage.models import Job

    engine = _engine(server)
    try:
        with engine.connect() as conn:
            rows = conn.execute(select(Job.id, Job.status).where(Job.id.in_(job_ids))).all()
    finally:
        engine.dispose()
    return {int(i): str(getattr(s, "value", s)) for i, s in rows}


def _seconds(start: str | None, end: str | None) -> float | None:
    """Seconds between two ISO times, None if either is missing."""
    if not start or not end:
        return None
    return (datetime.fromisoformat(end) - datetime.fromisoformat(start)).total_seconds()


def bench_job_drain(server: Server, acks: Sequence[Ack], uploads_end: float) -> Result:
    """Wait for every queued friction job to finish; drain time after the last upload."""
    job_ids = {a.job_id for a in acks}
    states = _job_states(server, job_ids)
    open_at_check = sum(s not in ("done", "failed") for s in states.values())
    deadline = time.perf_counter() + DRAIN_TIMEOUT_S
    while time.perf_counter() < deadline:
        states = _job_states(server, job_ids)
        if len(states) == len(job_ids) and all(s in ("done", "failed") for s in states.values()):
            break
        time.sleep(POLL_INTERVAL_S)
    drained = time.perf_counter()
    # The API's view of each job, as a client polling GET /api/v1/jobs/{id} sees it.
    api: dict[int, dict[str, Any]] = {}
    with httpx.Client(base_url=server.url, timeout=REQUEST_TIMEOUT_S) as client:
        auth = {"Authorization": f"Bearer {server.token}"}
        for job_id in sorted(job_ids):
            r = client.get(f"/api/v1/jobs/{job_id}", headers=auth)
            api[job_id] = r.json() if r.status_code == 200 else {"status": f"http {r.status_code}"}
    run_s = [_seconds(j.get("started_at"), j.get("finished_at")) for j in api.values()]
    runs = [s for s in run_s if s is not None]
    failed = [j for j in api.values() if j.get("status") == "failed"]
    unfinished = sum(j.get("status") not in ("done", "failed") for j in api.values())
    metrics: dict[str, Metric] = {
        "jobs": len(job_ids),
        "done": sum(j.get("status") == "done" for j in api.values()),
        "failed": len(failed),
        "unfinished": unfinished,
        "open_after_uploads": open_at_check,
        "drain_s": drained - uploads_end,
        "job_median_ms": float(np.median(runs) * 1e3) if runs else None,
        "job_p90_ms": float(np.percentile(runs, 90) * 1e3) if runs else None,
        "not_done": len(failed) + unfinished,
    }
    if failed:
        metrics["first_error"] = str(failed[0].get("error"))[:200]
    return Result(f"service.job_drain[{server.backend}]", "not_done", 0, metrics)


def bench_backend(backend: str, items: Sequence[Item]) -> list[Result]:
    """All service benchmarks on one backend, on a server of its own."""
    n_latency = LATENCY_WARMUP + LATENCY_RUNS
    acks: list[Ack] = []
    latency_errors: list[str] = []
    throughput_errors: list[str] = []
    with serve(backend) as server:
        provision(server, CLIENTS, THROUGHPUT_VEHICLES)
        results = bench_latency(server, items[:n_latency], acks, latency_errors)
        throughput, uploads_end = bench_throughput(
            server, items[n_latency:], acks, throughput_errors
        )
        results.append(throughput)
        errors = latency_errors + throughput_errors
        metrics: dict[str, Metric] = {
            "errors": len(errors),
            "latency_errors": len(latency_errors),
            "throughput_errors": len(throughput_errors),
            "attempts": len(items),
        }
        if errors:
            metrics["first_error"] = errors[0][:200]
            sys.stderr.write(
                f"[{backend}] {len(errors)} upload(s) failed; server log tail:\n"
                f"{log_tail(server.process.log, 60)}\n"
            )
        results.append(Result(f"service.upload_errors[{backend}]", "errors", 0, metrics))
        results.append(bench_durability(server, acks))
        results.append(bench_job_drain(server, acks, uploads_end))
    return results


def run(backends: Sequence[str] = BACKENDS) -> list[dict[str, Any]]:
    """The service benchmarks on each backend, as result dicts."""
    items = recordings(LATENCY_WARMUP + LATENCY_RUNS + THROUGHPUT_UPLOADS)
    results: list[Result] = []
    for backend in backends:
        results += bench_backend(backend, items)
    return [r.as_dict() for r in results]


if __name__ == "__main__":
    main_on_backends(run, BACKENDS)
