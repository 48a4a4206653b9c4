"""Where a sample lives, for messages: CSV line and column, or the JSON path."""

from __future__ import annotations

import json
from typing import Any

from backend.diagnostics.recording.errors import RecordingError
from backend.i18n import Msg


class CsvWhere:
    """Locates samples of a parsed CSV: physical line numbers and the field's text."""

    def __init__(self, block: bytes, first_line: int, columns: list[str]) -> None:
        self.block = block
        self.first_line = first_line
        self.columns = columns

    def line(self, index: int) -> int:
        """1-based physical line of sample `index`."""
        return self.first_line + index

    def label(self, column: str, index: int) -> str:
        """The column as named in error reports."""
        return column

    def text(self, column: str, index: int) -> str:
        """The sample's text as written (error path only: splits the block)."""
        row = self.block.split(b"\n", index + 1)[index]
        fields = row.rstrip(b"\r").split(b",")
        return fields[self.columns.index(column)].strip().decode("utf-8", "replace")

    def at(self, column: str, index: int) -> Msg | str:
        """'line N, column C' for messages."""
        return Msg("line {line}, column {column}", line=self.line(index), column=column)


class JsonWhere:
    """Locates samples of a parsed JSON document by JSON path."""

    def __init__(self, channels: dict[str, list[Any]]) -> None:
        self.channels = channels

    def line(self, index: int) -> int | None:
        """JSON samples have no meaningful line (the writer emits one line)."""
        return None

    def label(self, column: str, index: int) -> str:
        """JSON path of the sample."""
        return f"channels.{column}[{index}]"

    def text(self, column: str, index: int) -> str:
        """The sample's JSON text."""
        return json.dumps(self.channels[column][index])

    def at(self, column: str, index: int) -> Msg | str:
        """The JSON path for messages."""
        return self.label(column, index)


Where = CsvWhere | JsonWhere


def sample_error(
    code: str, where: Where, column: str, index: int, message: Msg | str, found: str | None = None
) -> RecordingError:
    """A RecordingError located at one sample (line/column for CSV, path for JSON)."""
    return RecordingError(
        code,
        Msg("{value}: {message}", value=where.at(column, index), message=message),
        line=where.line(index),
        column=where.label(column, index),
        found=where.text(column, index) if found is None else found,
    )
