"""Hardening benchmarks against a real `shocklab serve` (SQLite): hostile uploads.

- the 10 kB gzip bomb (11 MB of empty JSON objects): time to its 422 and the server's
  extra peak memory (VmHWM after the request minus VmRSS before, HWM reset first).
Usage: `python benchmarks/bench_hardening.py`.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script, not through run_all.py
    sys.path.insert(0, str(ROOT))

from benchmarks.bench_service import REQUEST_TIMEOUT_S, Server, provision, serve  # noqa: E402
from benchmarks.common import Result, format_line  # noqa: E402
from tests.recording_factory import json_bomb_gz  # noqa: E402

BOMB_TARGET_S = 1.0
BOMB_MEMORY_TARGET_MB = 100.0
NO_WORKER = {"SHOCKLAB_WORKER_THREADS": "0", "SHOCKLAB_RIG_PORT": "0"}


def _status_kb(pid: int, field: str) -> int:
    """A memory figure of /proc/PID/status in kB (VmRSS, VmHWM)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(f"{field}:"):
            return int(line.split()[1])
    raise KeyError(field)


def _post(client: httpx.Client, server: Server, data: bytes) -> httpx.Response:
    """Upload `data` as a gzip JSON recording with the stand key."""
    return client.post(
        "/api/v1/measurements",
        headers={"X-API-Key": server.stand_keys[0]},
        data={"vin": server.vins[0]},
        files={"file": ("upload.json.gz", data, "application/gzip")},
    )


def bench_gzip_bomb(server: Server) -> Result:
    """Upload the bomb by a stand key: wall time to the answer and extra peak memory."""
    bomb = json_bomb_gz()
    pid = server.proc.pid
    with httpx.Client(base_url=server.url, timeout=REQUEST_TIMEOUT_S) as client:
        for _ in range(2):  # the first requests import the upload path: not the bomb's cost
            _post(client, server, b"not a recording")
        # Resets the peak to the current size, so the peak below is this request's.
        Path(f"/proc/{pid}/clear_refs").write_text("5")
        rss_kb = _status_kb(pid, "VmRSS")
        t0 = time.perf_counter()
        r = _post(client, server, bomb)
        elapsed = time.perf_counter() - t0
    peak_kb = _status_kb(pid, "VmHWM")
    detail = r.json().get("error", {}).get("detail", {})
    metrics: dict[str, Any] = {
        "seconds": elapsed,
        "extra_memory_mb": (peak_kb - rss_kb) / 1024,
        "memory_target_mb": BOMB_MEMORY_TARGET_MB,
        "memory_ok": (peak_kb - rss_kb) / 1024 <= BOMB_MEMORY_TARGET_MB,
        "status": r.status_code,
        "code": detail.get("code", ""),
        "bomb_bytes": len(bomb),
    }
    # A refusal other than 422, or over the memory budget, cannot meet the target.
    ok = r.status_code == 422 and metrics["memory_ok"]
    return Result("hardening.gzip_bomb", "seconds", BOMB_TARGET_S if ok else -1.0, metrics)


def run() -> list[dict[str, Any]]:
    """All hardening benchmarks, as result dicts (see benchmarks.common)."""
    with serve("sqlite", NO_WORKER) as server:
        provision(server, stands=1, vehicles=1)
        results = [bench_gzip_bomb(server)]
    return [r.as_dict() for r in results]


if __name__ == "__main__":
    for r in run():
        print(format_line(r))
