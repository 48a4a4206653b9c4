"""The reader's results besides the recording: its error codes, the error and the warning."""

from __future__ import annotations

from dataclasses import dataclass

from backend.diagnostics.errors import CodedError
from backend.diagnostics.recording.limits import MAX_FOUND_CHARS
from backend.i18n import Msg

ERROR_CODES: dict[str, str] = {
    "empty_file": "the file (after decompression) is empty or only whitespace",
    "not_text": "not UTF-8 text, or contains binary control characters",
    "decompression_failed": "gzip magic bytes but the stream is corrupt or truncated",
    "too_large": "the data (after decompression) exceed max_bytes or the gzip-bomb limit",
    "bad_format_line": "first line is not `# format: stand-recording/1` (JSON: `format`)",
    "bad_json": "JSON syntax error",
    "json_too_complex": "more JSON objects, arrays or strings, or deeper nesting, than a recording",
    "number_too_long": "a JSON integer of more than 4300 digits (no float64 has that many)",
    "bad_structure": "JSON document does not have the format's shape",
    "bad_metadata": "a `#` line before the header is not `key: value`, or too many",
    "duplicate_metadata": "a metadata key appears twice",
    "missing_metadata": "`wheel` or `plate_mass_kg` is missing",
    "bad_metadata_value": "a known metadata key has a malformed or out-of-range value",
    "missing_column": "a required column (or the header line) is missing",
    "unknown_column": "a column name the format does not define (units are SI)",
    "duplicate_column": "a column appears twice",
    "ragged_row": "a CSV row has a different number of fields than the header",
    "channel_length_mismatch": "JSON channel arrays differ in length",
    "non_numeric": "a sample is not a decimal number",
    "non_finite": "a sample is NaN or infinite",
    "time_not_increasing": "time_s does not strictly increase",
    "sample_rate_too_low": "sample rate below 500 Hz",
    "non_uniform_sampling": "a sampling interval deviates more than 10 % from the median",
    "too_short": "too few samples, or the run-down does not cover 18 Hz down to 4 Hz",
    "too_long": "longer than 120 s or more than 600,000 samples",
    "displacement_in_mm": "a displacement channel's values look like millimetres",
    "amplitude_out_of_range": "excitation amplitude outside 3 mm +/- 0.3 mm",
    "plate_mass_implausible": "plate_mass_kg outside the 5-40 kg of a stand plate",
    "force_delay_implausible": "force_delay_s beyond 20 ms",
    "force_clipped": "plate_force_N sits at its extreme for many consecutive samples",
    "no_rest_period": "no static_force_N and no >= 0.5 s still period at the start",
    "static_load_out_of_range": "static wheel load outside 100..1100 daN",
}
WARNING_CODES: dict[str, str] = {
    "low_sample_rate": "sample rate 500 Hz to 1 kHz: accepted, phase less precise",
}


@dataclass(frozen=True)
class RecordingIssue:
    """A finding that does not reject the recording (a warning for the operator)."""

    code: str
    message: Msg | str


class RecordingError(CodedError, ValueError):
    """A rejected recording: which rule (code), where (line or JSON path) and what was found."""

    def __init__(
        self,
        code: str,
        message: Msg | str,
        *,
        line: int | None = None,
        column: str | None = None,
        found: str | None = None,
    ) -> None:
        super().__init__(
            code, message, line=line, column=column, found=None if found is None else clip(found)
        )

    @property
    def line(self) -> int | None:
        """The line (CSV) where the rule was broken."""
        return self.details["line"]

    @property
    def column(self) -> str | None:
        """The column (CSV) or JSON path where the rule was broken."""
        return self.details["column"]

    @property
    def found(self) -> str | None:
        """What was found there, clipped."""
        return self.details["found"]

    def __repr__(self) -> str:
        return f"RecordingError({self.code!r}, {self.message!r}, line={self.line!r})"


def clip(text: str) -> str:
    """Shorten a found text so an error never carries a whole file."""
    return text if len(text) <= MAX_FOUND_CHARS else text[: MAX_FOUND_CHARS - 3] + "..."
