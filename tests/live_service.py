"""A real `shocklab serve` process on a free port: one helper for tests and benchmarks."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx

SHOCKLAB = str(Path(sys.executable).parent / "shocklab")
ROOT = Path(__file__).resolve().parents[1]
# Sized for a loaded 2-core machine: readiness waits for the numba kernels to compile.
START_TIMEOUT_S = 300.0
STOP_TIMEOUT_S = 45.0  # above the server's own 30 s grace for running jobs


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def hermetic_env(data_dir: Path, settings: Mapping[str, str] | None = None) -> dict[str, str]:
    """This process's environment without its SHOCKLAB_* settings, with a data directory."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("SHOCKLAB_")}
    return env | {"SHOCKLAB_DATA_DIR": str(data_dir)} | dict(settings or {})


def shocklab_json(env: Mapping[str, str], *args: str) -> dict[str, Any]:
    """Run `shocklab ARGS`; its JSON output ({} when it prints none)."""
    done = subprocess.run(
        [SHOCKLAB, *args], cwd=ROOT, env=dict(env), capture_output=True, text=True
    )
    if done.returncode != 0:
        raise RuntimeError(f"shocklab {' '.join(args[:2])} exited {done.returncode}: {done.stderr}")
    out = done.stdout.strip()
    return json.loads(out) if out.startswith(("{", "[")) else {}


def log_tail(path: Path, lines: int = 40) -> str:
    """The last lines of a log file ('' if it cannot be read)."""
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return ""


@dataclass
class ServeProcess:
    """A running `shocklab serve`: its URL, environment, log and process."""

    url: str
    env: dict[str, str]
    log: Path
    proc: subprocess.Popen[bytes]

    def wait_ready(self, timeout_s: float = START_TIMEOUT_S) -> None:
        """Until /readyz answers 200; an error with the log's tail if it dies or hangs."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"shocklab serve exited:\n{log_tail(self.log)}")
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(f"{self.url}/readyz", timeout=2.0).status_code == 200:
                    return
            time.sleep(0.1)
        raise RuntimeError(f"shocklab serve not ready after {timeout_s:g} s:\n{log_tail(self.log)}")

    def stop(self, sig: int = signal.SIGTERM) -> None:
        """Stop gracefully with `sig`; kill only if it hangs."""
        if self.proc.poll() is not None:
            return
        self.proc.send_signal(sig)
        try:
            self.proc.wait(STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def start_serve(
    env: Mapping[str, str], log: Path, port: int | None = None, host: str = "127.0.0.1"
) -> ServeProcess:
    """Start `shocklab serve` (not waiting for it: see `ServeProcess.wait_ready`)."""
    port = port or free_port()
    with log.open("ab") as out:
        proc = subprocess.Popen(
            [SHOCKLAB, "serve", "--host", host, "--port", str(port)],
            cwd=ROOT,
            env=dict(env),
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    return ServeProcess(f"http://{host}:{port}", dict(env), log, proc)


@contextlib.contextmanager
def serving(
    env: Mapping[str, str],
    log: Path,
    port: int | None = None,
    ready_timeout_s: float = START_TIMEOUT_S,
) -> Iterator[ServeProcess]:
    """A ready `shocklab serve` until the block ends; the log's tail on stderr if it fails."""
    server = start_serve(env, log, port)
    try:
        server.wait_ready(ready_timeout_s)
        yield server
    except BaseException:
        sys.stderr.write(f"shocklab serve log tail:\n{log_tail(log, 60)}\n")
        raise
    finally:
        server.stop()
