"""Fixtures of the browser tests: the built dashboard, a real `shocklab serve` on a free port
with a seeded temporary database, and Debian's Chromium driven by Playwright.

The server runs without job worker threads; a `shocklab worker` process is started when a
test wants the queued friction separations done, so that a test can see a job still queued.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest

REPO = Path(__file__).resolve().parents[2]
FRONTEND = REPO / "frontend"
DIST = FRONTEND / "dist"
SCREENSHOTS = REPO / "test-artifacts" / "screenshots"
CHROMIUM = Path(os.environ.get("SHOCKLAB_CHROMIUM", "/usr/bin/chromium"))
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
]
EMAIL = "tech@browser.test"
PASSWORD = "browser-test-password"
VIN = "W0L0XCF0812345678"
REGISTRATION = "SL-AG 42"
UPLOAD_VIN = "W0L0SDL0887654321"
BIN = Path(sys.executable).parent
SHOCKLAB = str(BIN / "shocklab") if (BIN / "shocklab").exists() else "shocklab"


def _newest_source_mtime() -> float:
    paths = [FRONTEND / "index.html", FRONTEND / "package-lock.json", FRONTEND / "vite.config.ts"]
    paths += [p for p in (FRONTEND / "src").rglob("*") if p.is_file()]
    paths += [p for p in (FRONTEND / "public").rglob("*") if p.is_file()]
    return max(p.stat().st_mtime for p in paths if p.exists())


def _run(cmd: list[str], cwd: Path, **kw: Any) -> None:
    done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, **kw)
    if done.returncode != 0:
        output = f"{done.stdout[-4000:]}\n{done.stderr[-4000:]}"
        raise RuntimeError(f"{' '.join(cmd)} failed ({done.returncode}):\n{output}")


@pytest.fixture(scope="session")
def dashboard_dist() -> Path:
    """frontend/dist, built (npm ci && npm run build) when missing or older than its sources."""
    npm = shutil.which("npm")
    index = DIST / "index.html"
    # One build at a time, also across pytest-xdist workers.
    lock_path = Path(tempfile.gettempdir()) / "shocklab-dashboard-build.lock"
    with open(lock_path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        stale = not index.exists() or index.stat().st_mtime < _newest_source_mtime()
        if stale:
            if npm is None:
                pytest.fail("npm is needed to build the dashboard (frontend/): install Node.js")
            if not (FRONTEND / "node_modules" / ".package-lock.json").exists():
                _run([npm, "ci", "--no-audit", "--no-fund"], FRONTEND)
            _run([npm, "run", "build"], FRONTEND)
    assert index.exists()
    return DIST


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Service:
    """The running service: its URL, environment, data and what the seed made."""

    url: str
    env: dict[str, str]
    data_dir: Path
    log: Path
    user_id: int
    workshop_id: int
    seed: dict[str, Any] = field(default_factory=dict)
    _worker: subprocess.Popen[bytes] | None = None

    def client(self, token: str | None = None) -> httpx.Client:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return httpx.Client(base_url=self.url, headers=headers, timeout=60)

    def token(self) -> str:
        with self.client() as c:
            r = c.post("/api/v1/auth/token", data={"username": EMAIL, "password": PASSWORD})
            r.raise_for_status()
            return str(r.json()["access_token"])

    def start_worker(self) -> None:
        """A `shocklab worker` process that runs the queued jobs (friction separation)."""
        if self._worker is None or self._worker.poll() is not None:
            self._worker = subprocess.Popen(
                [SHOCKLAB, "worker", "--threads", "1"],
                env=self.env,
                stdout=open(self.data_dir / "worker.log", "ab"),  # noqa: SIM115
                stderr=subprocess.STDOUT,
            )

    def stop_worker(self) -> None:
        if self._worker is None:
            return
        if self._worker.poll() is None:
            self._worker.send_signal(signal.SIGINT)
            try:
                self._worker.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self._worker.kill()
                self._worker.wait()
        self._worker = None

    def wait_jobs(self, token: str, job_ids: list[int], timeout: float = 900) -> None:
        """Until every job is done (the worker must be running)."""
        deadline = time.monotonic() + timeout
        with self.client(token) as c:
            for job_id in job_ids:
                while True:
                    job = c.get(f"/api/v1/jobs/{job_id}").json()
                    if job["status"] == "done":
                        break
                    if job["status"] == "failed":
                        raise AssertionError(f"job {job_id} failed: {job['error']}")
                    if time.monotonic() > deadline:
                        raise AssertionError(f"job {job_id} still {job['status']}")
                    time.sleep(0.2)


def _cli(env: dict[str, str], *args: str) -> dict[str, Any]:
    done = subprocess.run([SHOCKLAB, *args], env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"shocklab {' '.join(args)}: {done.stderr}")
    out = done.stdout.strip()
    return json.loads(out) if out.startswith("{") else {}


def _wait_ready(url: str, proc: subprocess.Popen[bytes], log: Path, timeout: float = 300) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"shocklab serve exited:\n{log.read_text()[-4000:]}")
        with contextlib.suppress(httpx.HTTPError):
            if httpx.get(f"{url}/readyz", timeout=2).status_code == 200:
                return
        time.sleep(0.2)
    raise RuntimeError(f"shocklab serve not ready:\n{log.read_text()[-4000:]}")


def _seed(service: Service) -> dict[str, Any]:
    """A vehicle with one visit (rear axle from simulations stored through the API)."""
    token = service.token()
    with service.client(token) as c:
        r = c.post(
            "/api/v1/vehicles",
            json={
                "vin": VIN,
                "registration": REGISTRATION,
                "make": "Opel",
                "model": "Agila",
                "year": 2004,
                "vehicle_model_name": "opel-agila-rear",
            },
        )
        r.raise_for_status()
        vehicle_id = r.json()["id"]
        stored: dict[str, Any] = {}
        for wheel, setting, seed in (("RL", 10, 1), ("RR", 5, 2)):
            r = c.post(
                "/api/v1/simulations",
                json={
                    "vehicle_model": "opel-agila-rear",
                    "setting": setting,
                    "seed": seed,
                    "wheel": wheel,
                    "store": {"vin": VIN},
                },
            )
            r.raise_for_status()
            stored[wheel] = r.json()
        session_id = stored["RL"]["stored"]["test_session_id"]
        assert stored["RR"]["stored"]["test_session_id"] == session_id
        jobs = [s["result"]["friction"]["job_id"] for s in stored.values()]
        service.start_worker()
        try:
            service.wait_jobs(token, [j for j in jobs if j is not None])
        finally:
            service.stop_worker()
        view = c.get(f"/api/v1/test-sessions/{session_id}").json()
        by_wheel = {m["wheel"]: m for m in view["measurements"]}
        recording = c.get(f"/api/v1/measurements/{by_wheel['RL']['id']}/recording").content
    return {
        "vehicle_id": vehicle_id,
        "session_id": session_id,
        "measurements": by_wheel,
        "recording_csv": recording,
        "recording_csv_no_vin": b"".join(
            line
            for line in recording.splitlines(keepends=True)
            if not line.startswith(b"# vehicle_vin:")
        ),
    }


@pytest.fixture(scope="session")
def service(dashboard_dist: Path) -> Iterator[Service]:
    """`shocklab serve` on a free port over a fresh SQLite database, seeded via CLI and API."""
    base = Path(tempfile.mkdtemp(prefix="shocklab-browser-"))
    env = {
        **os.environ,
        "SHOCKLAB_DATA_DIR": str(base / "data"),
        "SHOCKLAB_DASHBOARD_DIR": str(dashboard_dist),
        "SHOCKLAB_WORKER_THREADS": "0",
        "SHOCKLAB_RIG_PORT": "0",
    }
    for key in ("SHOCKLAB_DATABASE_URL", "SHOCKLAB_SECRET_KEY", "SHOCKLAB_MODELS_DIR"):
        env.pop(key, None)
    _cli(env, "db", "upgrade")
    workshop = _cli(env, "admin", "create-workshop", "Browser tests")
    user = _cli(
        env,
        "admin",
        "create-user",
        "--workshop",
        "Browser tests",
        "--email",
        EMAIL,
        "--password",
        PASSWORD,
        "--role",
        "admin",
    )
    port = _free_port()
    log = base / "serve.log"
    proc = subprocess.Popen(
        [SHOCKLAB, "serve", "--host", "127.0.0.1", "--port", str(port)],
        env=env,
        stdout=open(log, "ab"),  # noqa: SIM115
        stderr=subprocess.STDOUT,
    )
    url = f"http://127.0.0.1:{port}"
    svc = Service(url, env, base / "data", log, int(user["id"]), int(workshop["id"]))
    try:
        _wait_ready(url, proc, log)
        svc.seed = _seed(svc)
        yield svc
    finally:
        svc.stop_worker()
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        shutil.rmtree(base, ignore_errors=True)


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    """Debian's Chromium, headless, driven by Playwright (no browser download)."""
    from playwright.sync_api import sync_playwright

    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: run scripts/ensure-chromium.sh (apt-get chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


class PageProblems:
    """Script errors and console errors of a page (a CSP violation is one)."""

    def __init__(self) -> None:
        self.items: list[str] = []
        self.allowed: list[str] = []

    def _add(self, text: str) -> None:
        if not any(a in text for a in self.allowed):
            self.items.append(text)

    def console(self, msg: Any) -> None:
        # A 4xx answer is logged by the browser itself; the tests provoke some on purpose.
        if msg.type == "error" and "Failed to load resource" not in msg.text:
            self._add(f"console: {msg.text}")

    def error(self, exc: Any) -> None:
        self._add(f"page error: {exc}")


@pytest.fixture
def open_page(browser: Any, service: Service) -> Iterator[Callable[..., Any]]:
    """A new browser context and page at a viewport; its script errors fail the test."""
    contexts: list[Any] = []
    problems = PageProblems()

    def make(width: int = 1280, height: int = 800) -> Any:
        ctx = browser.new_context(
            viewport={"width": width, "height": height},
            base_url=service.url,
            accept_downloads=True,
        )
        ctx.set_default_timeout(20_000)
        contexts.append(ctx)
        page = ctx.new_page()
        page.on("console", problems.console)
        page.on("pageerror", problems.error)
        page.allow_problem = problems.allowed.append
        return page

    yield make
    for ctx in contexts:
        ctx.close()
    assert not problems.items, "\n".join(problems.items)


def sign_in(page: Any, email: str = EMAIL, password: str = PASSWORD) -> None:
    page.goto("/signin")
    page.get_by_label("Email").fill(email)
    page.get_by_label("Password").fill(password)
    page.get_by_role("button", name="Sign in").click()
    page.wait_for_url("**/vehicles")


def screenshot(page: Any, name: str, full_page: bool = True) -> Path:
    """A screenshot kept in test-artifacts/screenshots/ (the viewport only, for a dialog)."""
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    vp = page.viewport_size
    path = SCREENSHOTS / f"{name}-{vp['width']}x{vp['height']}.png"
    page.screenshot(path=str(path), full_page=full_page)
    return path
