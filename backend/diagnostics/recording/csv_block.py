"""The CSV data block: comma-separated decimal rows parsed by one compiled pass (numba).

Per-row Python or np.loadtxt costs several ms per 20 s file; `read_block` is the one
entry, the kernel stays behind it.
"""

from __future__ import annotations

import re

import numba as nb
import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.recording.errors import RecordingError
from backend.diagnostics.recording.limits import MAX_SAMPLES
from backend.i18n import Msg

_NON_FINITE = re.compile(r"\s*[+-]?(nan|inf|infinity)\s*", re.IGNORECASE)
_POW10 = np.array([10.0**i for i in range(23)])


@nb.njit(cache=True, nogil=True)
def _count_newlines(buf: NDArray[np.uint8]) -> int:
    """Number of LF bytes (a compiled loop: bytes.count is ~6x slower here)."""
    k = 0
    for i in range(buf.shape[0]):
        k += buf[i] == 10
    return k


@nb.njit(cache=True, nogil=True)
def _parse_block(buf: NDArray[np.uint8], n_cols: int, n_rows: int, pow10: NDArray) -> tuple:
    """Parse comma-separated decimal rows into a (n_cols, n_rows) array in one pass.

    Decimals with at most 2^53 as mantissa and |exponent| <= 22 are converted exactly
    (Clinger's fast path: one correctly rounded operation on exact operands), so the
    result equals Python's float(); other fields are returned as (start, end) spans for
    float() in Python. Stops at the first bad field or row with a status code.
    """
    n = buf.shape[0]
    out = np.empty((n_cols, n_rows))
    slow = np.empty((3, 64), np.int64)
    n_slow = 0
    row = 0
    col = 0
    i = 0
    while True:
        start = i
        while i < n and (buf[i] == 32 or buf[i] == 9):
            i += 1
        neg = False
        if i < n and (buf[i] == 43 or buf[i] == 45):
            neg = buf[i] == 45
            i += 1
        mant = 0
        e10 = 0
        digits = 0
        exact = True
        while i < n and 48 <= buf[i] <= 57:
            if mant < 100_000_000_000_000_000:
                mant = mant * 10 + (buf[i] - 48)
            else:
                e10 += 1
                exact = False
            digits += 1
            i += 1
        if i < n and buf[i] == 46:
            i += 1
            while i < n and 48 <= buf[i] <= 57:
                if mant < 100_000_000_000_000_000:
                    mant = mant * 10 + (buf[i] - 48)
                    e10 -= 1
                else:
                    exact = False
                digits += 1
                i += 1
        if digits == 0:
            return out, slow, n_slow, 1, row, col, start
        if i < n and (buf[i] == 101 or buf[i] == 69):
            i += 1
            eneg = False
            if i < n and (buf[i] == 43 or buf[i] == 45):
                eneg = buf[i] == 45
                i += 1
            ev = 0
            edigits = 0
            while i < n and 48 <= buf[i] <= 57:
                if ev < 100_000:
                    ev = ev * 10 + (buf[i] - 48)
                edigits += 1
                i += 1
            if edigits == 0:
                return out, slow, n_slow, 1, row, col, start
            e10 += -ev if eneg else ev
        while i < n and (buf[i] == 32 or buf[i] == 9):
            i += 1
        if i < n and buf[i] == 13 and (i + 1 == n or buf[i + 1] == 10):
            i += 1
        if i < n and buf[i] != 44 and buf[i] != 10:
            return out, slow, n_slow, 1, row, col, start
        if exact and mant <= 9_007_199_254_740_992 and -22 <= e10 <= 22:
            v = mant * pow10[e10] if e10 >= 0 else mant / pow10[-e10]
            out[col, row] = -v if neg else v
        else:
            if n_slow == slow.shape[1]:
                grown = np.empty((3, 2 * n_slow), np.int64)
                grown[:, :n_slow] = slow
                slow = grown
            slow[0, n_slow] = col * n_rows + row
            slow[1, n_slow] = start
            slow[2, n_slow] = i
            n_slow += 1
        if i >= n or buf[i] == 10:
            if col != n_cols - 1:
                return out, slow, n_slow, 3, row, col, start
            row += 1
            col = 0
            i += 1
            if i >= n:
                return out, slow, n_slow, 0, row, col, i
            if row == n_rows:  # more lines than counted cannot happen; guard anyway
                return out, slow, n_slow, 2, row, col, i
        else:
            col += 1
            if col >= n_cols:
                return out, slow, n_slow, 2, row, col, start
            i += 1


def read_block(block: bytes, first_line: int, names: list[str]) -> NDArray[np.float64]:
    """The data rows as a (columns, rows) array; a bad row or field is a RecordingError.

    `block` holds the rows without trailing whitespace, its first row on physical line
    `first_line`; `names` are the header's columns.
    """
    buf = np.frombuffer(block, dtype=np.uint8)
    n_rows = _count_newlines(buf) + 1
    if n_rows > MAX_SAMPLES:
        raise RecordingError(
            "too_long",
            Msg(
                "{n_rows} samples: a recording has at most {MAX_SAMPLES}",
                n_rows=n_rows,
                MAX_SAMPLES=MAX_SAMPLES,
            ),
            found=f"{n_rows} rows",
        )
    out, slow, n_slow, status, row, col, err_pos = _parse_block(buf, len(names), n_rows, _POW10)
    if status != 0:
        raise _csv_row_error(block, first_line, names, int(row), int(col), int(err_pos))
    if row != n_rows:  # cannot happen (the kernel reads every counted line); never silently
        raise RecordingError("ragged_row", Msg("the data rows could not be counted consistently"))
    flat = out.reshape(-1)
    for j in range(int(n_slow)):
        flat[slow[0, j]] = float(block[slow[1, j] : slow[2, j]])
    return out


def _csv_row_error(
    block: bytes, first_line: int, names: list[str], row: int, col: int, pos: int
) -> RecordingError:
    """Explain the first bad row or field the parser stopped at (error path only)."""
    line_start = block.rfind(b"\n", 0, pos) + 1
    line_end = block.find(b"\n", pos)
    text = block[line_start : len(block) if line_end < 0 else line_end].decode("utf-8")
    text = text.removesuffix("\r")
    line = first_line + row
    fields = text.split(",")
    if text.lstrip().startswith("#"):
        return RecordingError(
            "bad_metadata",
            Msg("line {line}: metadata lines must come before the column header", line=line),
            line=line,
            found=text,
        )
    if not text.strip():
        return RecordingError(
            "ragged_row",
            Msg("line {line}: empty line inside the data", line=line),
            line=line,
            found=text,
        )
    if len(fields) != len(names):
        hint = Msg(" (decimal comma? the decimal point is '.')") if len(fields) > len(names) else ""
        return RecordingError(
            "ragged_row",
            Msg(
                "line {line}: {value} fields, but the header has {value2}{hint}",
                line=line,
                value=len(fields),
                value2=len(names),
                hint=hint,
            ),
            line=line,
            found=text,
        )
    field = fields[col].strip()
    if _NON_FINITE.fullmatch(field):
        return RecordingError(
            "non_finite",
            Msg(
                "line {line}, column {value}: {field!r} is not a finite number",
                line=line,
                value=names[col],
                field=field,
            ),
            line=line,
            column=names[col],
            found=field,
        )
    return RecordingError(
        "non_numeric",
        Msg(
            "line {line}, column {value}: {field!r} is not a decimal number",
            line=line,
            value=names[col],
            field=field,
        ),
        line=line,
        column=names[col],
        found=field,
    )
