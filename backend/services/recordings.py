"""Reading uploaded recordings within a memory budget: capped in size, a few at a time."""

from __future__ import annotations

from backend.diagnostics.recording import RecordingIssue, read_recording
from backend.i18n import N_
from backend.services.capacity import Slots
from models.recording import Recording

# A parse holds up to a few times the decompressed file in memory: two at once (one per
# core) bound the upload path's memory; more would only queue for the CPU.
PARSING = Slots(2, wait_s=60.0, what=N_("recordings being read"))


def read_upload(
    data: bytes, filename: str | None, max_bytes: int | None, self_test: bool = False
) -> tuple[Recording, list[RecordingIssue]]:
    """Parse and validate an uploaded recording, a bounded number at a time.

    max_bytes caps the file before and after decompression (the request body limit).
    Raises RecordingError for a bad file, ServiceBusyError when no slot frees in time.
    """
    with PARSING.hold():
        return read_recording(data, filename, max_bytes=max_bytes, self_test=self_test)
