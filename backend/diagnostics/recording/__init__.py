"""Readers for stand-recording/1 files (CSV or JSON, plain or gzip) with complete validation.

`read_recording` either returns a `Recording` that satisfies every rule of
shared/spec/recording-format.md (plus warnings that do not reject it) or raises one
`RecordingError` naming the rule (a stable snake-case code, see `ERROR_CODES`), the
1-based physical line of the (decompressed) file or the JSON path, and what was found.

| module | what it holds |
|---|---|
| `limits` | the thresholds the format leaves open, each with its reason |
| `errors` | the error codes, `RecordingError`, `RecordingIssue` |
| `text` | bytes to text: the gzip guard and the text check |
| `metadata` | the metadata block against its schema (`models.recording.RecordingMeta`) |
| `columns` | the channel names |
| `csv_block` | the CSV data rows in one compiled pass (numba), behind `read_block` |
| `csv_document`, `json_document` | the two document forms |
| `validation` | the physical rules on the signals; the static load |
| `reader` | `read_recording`, `read_recording_file` |
"""

from backend.diagnostics.recording.errors import (
    ERROR_CODES,
    WARNING_CODES,
    RecordingError,
    RecordingIssue,
)
from backend.diagnostics.recording.reader import read_recording, read_recording_file
from backend.diagnostics.recording.text import is_gzip
from backend.diagnostics.recording.validation import rest_end_index, static_reaction_n

__all__ = [
    "ERROR_CODES",
    "WARNING_CODES",
    "RecordingError",
    "RecordingIssue",
    "is_gzip",
    "read_recording",
    "read_recording_file",
    "rest_end_index",
    "static_reaction_n",
]
