"""The job workers of `shocklab serve` as child processes, each restarted if it dies.

A friction fit holds the interpreter lock about a third of its time: as a thread beside
the request handlers it made every database round trip of an upload wait for the lock
(PostgreSQL upload median 84 ms with the worker thread busy against 59 ms without it).
In its own process, niced, it only takes the CPU the requests leave.
"""

from __future__ import annotations

import ctypes
import logging
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Mapping

from backend.jobs.queue import JOB_THREAD_NICENESS, SHUTDOWN_TIMEOUT_S

log = logging.getLogger(__name__)

# Niceness of the worker process, as of job threads inside the server: the OS gives the
# requests the CPU first.
WORKER_NICENESS = JOB_THREAD_NICENESS
# Seconds between restarts of a worker that keeps dying, doubling up to the maximum.
RESTART_DELAY_S, MAX_RESTART_DELAY_S = 1.0, 30.0
# A worker that ran this long before it died is restarted after the first delay again.
STABLE_RUN_S = 60.0
_PR_SET_PDEATHSIG = 1


def exit_with_parent(parent_pid: int) -> None:
    """Make the kernel send this process SIGTERM when `parent_pid` ends (Linux), or exit now.

    Called first thing in a worker started by `shocklab serve`: a server that is killed
    (OOM, kill -9) cannot stop its worker itself.
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        log.info("cannot ask the kernel to end the worker with its server on this platform")
    if os.getppid() != parent_pid:  # the server ended before the request took effect
        raise SystemExit(0)


class WorkerProcess:
    """`shocklab worker` as a supervised, niced child of the server process."""

    def __init__(self, env: Mapping[str, str], threads: int) -> None:
        # The settings are the whole configuration: none of the server's own SHOCKLAB_*.
        inherited = {k: v for k, v in os.environ.items() if not k.startswith("SHOCKLAB_")}
        self._env = {**inherited, **env}
        self._threads = threads
        self._stopping = threading.Event()
        self._lock = threading.Lock()
        self._proc: subprocess.Popen[bytes] | None = None
        self._thread = threading.Thread(target=self._supervise, name="job-worker", daemon=True)

    @property
    def pid(self) -> int | None:
        """The running worker's process id, None between restarts."""
        with self._lock:
            proc = self._proc
        return None if proc is None or proc.poll() is not None else proc.pid

    def command(self) -> list[str]:
        """The worker's command line (this interpreter, so the same environment)."""
        return [
            sys.executable,
            "-m",
            "backend.cli",
            "worker",
            "--threads",
            str(self._threads),
            "--niceness",
            str(WORKER_NICENESS),
            "--parent-pid",
            str(os.getpid()),
        ]

    def start(self) -> None:
        """Start the worker and the thread that restarts it."""
        self._thread.start()

    def _spawn(self) -> subprocess.Popen[bytes] | None:
        with self._lock:
            if self._stopping.is_set():
                return None
            # Started from the supervising thread: the kernel's parent-death signal is tied
            # to the thread that forked, which lives as long as the child. In a session of
            # its own: Ctrl+C in the terminal interrupts the server only, which then stops
            # the worker gracefully (huey takes SIGINT as "stop now", abandoning jobs).
            self._proc = subprocess.Popen(self.command(), env=self._env, start_new_session=True)
            return self._proc

    def _supervise(self) -> None:
        delay = RESTART_DELAY_S
        while (proc := self._spawn()) is not None:
            started = time.monotonic()
            code = proc.wait()
            if self._stopping.is_set():
                return
            if time.monotonic() - started > STABLE_RUN_S:
                delay = RESTART_DELAY_S
            log.error("the job worker exited with status %s: restarting in %.0f s", code, delay)
            if self._stopping.wait(delay):
                return
            delay = min(2 * delay, MAX_RESTART_DELAY_S)

    def stop(self) -> None:
        """Stop the worker, letting running jobs finish (up to SHUTDOWN_TIMEOUT_S)."""
        with self._lock:
            self._stopping.set()
            proc = self._proc
        if proc is not None and proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(SHUTDOWN_TIMEOUT_S + 5.0)
            except subprocess.TimeoutExpired:
                log.error("the job worker did not stop in time: killed")
                proc.kill()
                proc.wait()
        self._thread.join(SHUTDOWN_TIMEOUT_S)


class WorkerProcesses:
    """Several supervised `shocklab worker` children, by default one per core.

    Jobs are the unit of parallelism: each child runs its jobs' compiled kernels on one
    thread, so two fits on two cores share neither an interpreter lock nor kernel threads
    (measured with 10 uploads/s on 2 cores: two children completed 9.3 analyses/s, one
    child with two threads 7.0/s).
    """

    def __init__(self, env: Mapping[str, str], threads: int, processes: int) -> None:
        self.members = [WorkerProcess(env, threads) for _ in range(processes)]

    def start(self) -> None:
        """Start every worker and its supervising thread."""
        for worker in self.members:
            worker.start()

    def stop(self) -> None:
        """Stop the workers together, each letting its running jobs finish."""
        stopping = [threading.Thread(target=w.stop) for w in self.members]
        for t in stopping:
            t.start()
        for t in stopping:
            t.join()
