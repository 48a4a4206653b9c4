"""Bytes to text: the gzip guard (decompression capped) and the check that it is text."""

from __future__ import annotations

import re
import zlib

from backend.diagnostics.recording.errors import RecordingError
from backend.i18n import Msg

GZIP_MAGIC = b"\x1f\x8b"
BOM = b"\xef\xbb\xbf"
# Tab, LF and CR are text; any other C0 control character (or DEL) means binary data.
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")
_TEXT_BYTES = bytes(c for c in range(256) if c in (9, 10, 13) or 32 <= c != 127)


def is_gzip(data: bytes) -> bool:
    """Whether `data` are gzip-compressed (by gzip's magic bytes, not by a file name)."""
    return data[:2] == GZIP_MAGIC


def gunzip(data: bytes, limit: int) -> bytes:
    """Decompress all gzip members, stopping as soon as the output would exceed `limit`."""
    out: list[bytes] = []
    total = 0
    rest = data
    while rest:
        d = zlib.decompressobj(wbits=16 + zlib.MAX_WBITS)
        try:
            # Output capped at limit + 1: reaching it proves the data are too large
            # without ever holding more than that in memory.
            chunk = d.decompress(rest, limit + 1 - total)
        except zlib.error as exc:
            raise RecordingError(
                "decompression_failed", Msg("the gzip data are corrupt: {exc}", exc=exc)
            ) from None
        total += len(chunk)
        if total > limit:
            raise RecordingError(
                "too_large",
                Msg("the decompressed data exceed the limit of {limit} bytes", limit=limit),
                found=f"> {limit} bytes",
            )
        out.append(chunk)
        if not d.eof:
            raise RecordingError(
                "decompression_failed", Msg("the gzip data are truncated (the stream does not end)")
            )
        rest = d.unused_data
        if rest.strip(b"\x00") == b"":  # zero padding after the last member is legal
            break
        if not is_gzip(rest):
            raise RecordingError(
                "decompression_failed", Msg("unexpected bytes after the end of the gzip data")
            )
    return b"".join(out)


def check_text(raw: bytes) -> None:
    """Reject bytes that are not UTF-8 text, naming the line of the first offending byte."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        hint = Msg(" (it looks like UTF-16)") if raw[:2] in (b"\xff\xfe", b"\xfe\xff") else ""
        line = raw.count(b"\n", 0, exc.start) + 1
        raise RecordingError(
            "not_text",
            Msg("line {line}: the file is not UTF-8 text{hint}", line=line, hint=hint),
            line=line,
            found=raw[exc.start : exc.start + 8].hex(" "),
        ) from None
    # bytes.translate deleting every text byte is ~10x faster than a regex search;
    # the regex then only runs to locate an offending byte.
    m = _CONTROL.search(text) if raw.translate(None, _TEXT_BYTES) else None
    if m is not None:
        line = text.count("\n", 0, m.start()) + 1
        raise RecordingError(
            "not_text",
            Msg(
                "line {line}: binary data (control character {value!r}), not a text recording",
                line=line,
                value=m.group(),
            ),
            line=line,
            found=repr(m.group()),
        )
