"""The CSV recording: format line, `# key: value` metadata, header, then the data block."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.recording.columns import check_columns
from backend.diagnostics.recording.csv_block import read_block
from backend.diagnostics.recording.errors import RecordingError
from backend.diagnostics.recording.limits import MAX_META_LINES
from backend.diagnostics.recording.locate import CsvWhere
from backend.diagnostics.recording.metadata import META_LINE, MetaEntry, build_meta
from backend.i18n import Msg
from models.recording import ALL_COLUMNS, FORMAT_ID, RecordingMeta


def parse_csv(
    raw: bytes, self_test: bool
) -> tuple[RecordingMeta, dict[str, NDArray[np.float64]], CsvWhere]:
    """Parse CSV bytes: format line, metadata, header, then the data block in one pass."""
    pos = 0
    line_no = 0
    entries: dict[str, MetaEntry] = {}
    header: str | None = None
    while pos < len(raw):
        end = raw.find(b"\n", pos)
        end = len(raw) if end < 0 else end
        line_no += 1
        line = raw[pos:end].decode("utf-8").removesuffix("\r")
        pos = end + 1
        if line_no == 1:
            _check_format_line(line)
            entries["format"] = MetaEntry(FORMAT_ID, 1, None, False)
            continue
        if line.startswith("#"):
            if len(entries) >= MAX_META_LINES:
                raise RecordingError(
                    "bad_metadata",
                    Msg(
                        "line {line_no}: more than {MAX_META_LINES} metadata lines",
                        line_no=line_no,
                        MAX_META_LINES=MAX_META_LINES,
                    ),
                    line=line_no,
                )
            m = META_LINE.fullmatch(line.strip())
            if m is None or not m.group(2).strip():
                raise RecordingError(
                    "bad_metadata",
                    Msg("line {line_no}: metadata lines must read '# key: value'", line_no=line_no),
                    line=line_no,
                    found=line,
                )
            key, value = m.group(1), m.group(2).strip()
            if key in entries:
                raise RecordingError(
                    "duplicate_metadata",
                    Msg(
                        "line {line_no}: metadata key {key} appears twice (first on line {line})",
                        line_no=line_no,
                        key=key,
                        line=entries[key].line,
                    ),
                    line=line_no,
                    found=line,
                )
            entries[key] = MetaEntry(value, line_no, None, False)
            continue
        if not line.strip():
            continue  # blank lines between metadata and header carry nothing
        header = line
        break
    del entries["format"]
    meta = build_meta(entries, is_json=False, self_test=self_test)
    if header is None:
        raise RecordingError(
            "missing_column", Msg("the file has no column header line after the metadata")
        )
    names = [s.strip() for s in header.split(",")]
    check_columns(names, meta.mode, line_no, json_path=False)
    header_line = line_no
    block = raw[pos:].rstrip(b" \t\r\n")
    if not block:
        raise RecordingError("too_short", Msg("the file has a header but no data rows"))
    out = read_block(block, header_line + 1, names)
    channels = {c: out[names.index(c)] for c in ALL_COLUMNS if c in names}
    return meta, channels, CsvWhere(block, header_line + 1, names)


def _check_format_line(line: str) -> None:
    """The first line must be '# format: stand-recording/1'."""
    m = META_LINE.fullmatch(line.strip())
    if m is not None and m.group(1) == "format" and m.group(2).strip() == FORMAT_ID:
        return
    if m is not None and m.group(1) == "format":
        why = Msg(
            "unsupported format {found!r}; this reader reads {format}",
            found=m.group(2).strip(),
            format=FORMAT_ID,
        )
    elif "time_s" in line:
        why = Msg(
            "the file starts with the column header; add '# format: {format}' first",
            format=FORMAT_ID,
        )
    else:
        why = Msg("the first line must be '# format: {format}'", format=FORMAT_ID)
    raise RecordingError("bad_format_line", Msg("line 1: {why}", why=why), line=1, found=line)
