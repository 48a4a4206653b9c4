"""What the requests learnt about the storage (disk full, locked), for /readyz."""

from __future__ import annotations

import shutil
import threading
import time
from pathlib import Path

# A storage failure keeps the service "not ready" this long after it was last seen.
FAILURE_WINDOW_S = 30.0
# Less free space than this beside the SQLite database: not ready (writes would fail).
MIN_FREE_BYTES = 64 * 1024 * 1024
RETRY_AFTER_S = 30


def storage_reason(message: str) -> str:
    """A short, path-free reason from a driver's message: disk full, locked or unavailable."""
    text = message.lower()
    if "full" in text or "no space" in text or "could not extend" in text:
        return "disk full"
    if "locked" in text or "lock timeout" in text:
        return "database locked"
    return "database unavailable"


class StorageHealth:
    """The last storage failure a request met, and the free disk of the data directory."""

    def __init__(self, data_dir: Path | None) -> None:
        self._data_dir = data_dir
        self._lock = threading.Lock()
        self._last: tuple[float, str] | None = None

    def failed(self, reason: str) -> None:
        """Remember a failure met just now."""
        with self._lock:
            self._last = (time.monotonic(), reason)

    def problem(self) -> str | None:
        """Why storage is not ready now (a recent failure or too little disk), if so."""
        if self._data_dir is not None:
            try:
                if shutil.disk_usage(self._data_dir).free < MIN_FREE_BYTES:
                    return "disk full"
            except OSError:
                return "data directory unavailable"
        with self._lock:
            last = self._last
        if last is not None and time.monotonic() - last[0] < FAILURE_WINDOW_S:
            return last[1]
        return None
