"""Bounds on expensive steps: at most a few at once, the rest told to come back later."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

from backend.i18n import Msg, text

RETRY_AFTER_S = 5


class ServiceBusyError(Exception):
    """The service cannot take this request now; the client should retry after a while."""

    def __init__(self, message: Msg | str, retry_after_s: int = RETRY_AFTER_S) -> None:
        super().__init__(text(message))
        self.words = message
        self.retry_after_s = retry_after_s


class Slots:
    """At most `size` callers in a step at once; a caller waits up to `wait_s` for a slot."""

    def __init__(self, size: int, wait_s: float, what: str) -> None:
        self.size = size
        self.wait_s = wait_s
        self.what = what
        self.semaphore = threading.BoundedSemaphore(size)

    @contextmanager
    def hold(self) -> Iterator[None]:
        """A slot for the duration of the block; ServiceBusyError if none frees in time."""
        if not self.semaphore.acquire(timeout=self.wait_s):
            raise ServiceBusyError(
                Msg("too many {what} at once; try again shortly", what=Msg(self.what))
            )
        try:
            yield
        finally:
            self.semaphore.release()
