"""Warm start: the first upload after a fresh install (an empty numba cache).

`shocklab serve` with NUMBA_CACHE_DIR pointing at a new directory: the time until /readyz
says ready, then the wall time of the first upload (goal: within 1 s).
Usage: `python benchmarks/bench_warm_start.py`.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script, not through run_all.py
    sys.path.insert(0, str(ROOT))

from benchmarks.bench_service import (  # noqa: E402
    REQUEST_TIMEOUT_S,
    provision,
    recordings,
    serve,
    upload,
)
from benchmarks.common import Result, format_line  # noqa: E402

FIRST_UPLOAD_TARGET_S = 1.0
# Compiling everything on a loaded 2-core machine takes minutes.
READY_TIMEOUT_S = 1800.0


def bench_first_upload() -> Result:
    """Seconds to ready with an empty cache, and the first upload's wall time after it."""
    item = recordings(1, first_seed=7000)[0]
    with tempfile.TemporaryDirectory(prefix="shocklab-numba-") as cache:
        started = time.perf_counter()
        env = {"NUMBA_CACHE_DIR": cache, "SHOCKLAB_RIG_PORT": "0"}
        # Importing the engine compiles its kernels: with an empty cache even /healthz
        # takes a while.
        with serve("sqlite", env, start_timeout_s=READY_TIMEOUT_S) as server:
            deadline = started + READY_TIMEOUT_S
            while httpx.get(f"{server.url}/readyz", timeout=10).status_code != 200:
                if time.perf_counter() > deadline:
                    raise RuntimeError(f"not ready after {READY_TIMEOUT_S:g} s")
                time.sleep(0.5)
            ready_s = time.perf_counter() - started
            provision(server, stands=1, vehicles=1)
            with httpx.Client(base_url=server.url, timeout=REQUEST_TIMEOUT_S) as client:
                first_s, _ = upload(client, server.stand_keys[0], server.vins[0], item)
    metrics: dict[str, Any] = {"first_upload_s": first_s, "ready_after_s": ready_s}
    return Result("warm_start.first_upload", "first_upload_s", FIRST_UPLOAD_TARGET_S, metrics)


def run() -> list[dict[str, Any]]:
    """The warm-start benchmark, as result dicts (see benchmarks.common)."""
    return [bench_first_upload().as_dict()]


if __name__ == "__main__":
    for r in run():
        print(format_line(r))
