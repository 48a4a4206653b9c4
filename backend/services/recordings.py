"""Reading uploaded recordings within a memory budget: capped in size, a few at a time."""

from __future__ import annotations

import threading

from backend.diagnostics.recording_io import RecordingIssue, read_recording
from models.recording import Recording

# A parse holds up to a few times the decompressed file in memory: two at once (one per
# core) bound the upload path's memory; more would only queue for the CPU.
PARSE_SLOTS = 2
# How long an upload waits for a slot before the client is told to come back.
PARSE_WAIT_S = 60.0
RETRY_AFTER_S = 5

_slots = threading.BoundedSemaphore(PARSE_SLOTS)


class ServiceBusyError(Exception):
    """The service cannot take this request now; the client should retry after a while."""

    def __init__(self, message: str, retry_after_s: int = RETRY_AFTER_S) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


def read_upload(
    data: bytes, filename: str | None, max_bytes: int | None, self_test: bool = False
) -> tuple[Recording, list[RecordingIssue]]:
    """Parse and validate an uploaded recording, at most PARSE_SLOTS at a time.

    max_bytes caps the file before and after decompression (the request body limit).
    Raises RecordingError for a bad file, ServiceBusyError when no slot frees in time.
    """
    if not _slots.acquire(timeout=PARSE_WAIT_S):
        raise ServiceBusyError("too many recordings are being read; try again shortly")
    try:
        return read_recording(data, filename, max_bytes=max_bytes, self_test=self_test)
    finally:
        _slots.release()
