"""CSV records: a header of column names, then one row per sample, read in chunks of lines.

Each chunk's lines are checked before they are parsed: the number of fields (the header's), a line's length
(:data:`~gearviz.readers.common.MAX_LINE_BYTES`), quotes (a quoted cell is read as its content, a quote that
does not close is refused), blank lines (skipped, but counted, so a message names the file's line); then the
columns asked for are parsed by ``numpy.loadtxt``. Rows and values are counted against the limits chunk by
chunk, so nothing larger than the limits is ever allocated.
"""

from __future__ import annotations

import csv
import io
import operator
import re
import unicodedata
from collections.abc import Sequence
from itertools import repeat
from pathlib import Path
from typing import TextIO

import numpy as np

from ..errors import InputError
from .common import MAX_COLUMNS, MAX_LINE_BYTES, TIME_NAMES, Columns, Limits, check_count, column_field, names_text, why

__all__ = ["read_csv", "csv_header"]

_CHUNK_BYTES = 1 << 22          # lines are read and parsed about 4 MiB at a time
_DELIMITERS = (",", ";", "\t")
_OTHER_BREAKS = re.compile("[\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]")   # str.splitlines ends lines there too


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def csv_header(path: Path) -> tuple[list[str], str]:
    """The column names of a CSV record and its separator (``,``, ``;`` or tab, the first found in the header)."""
    with open(path, "rb") as f:
        raw = f.read(MAX_LINE_BYTES + 1)
    ends = [i for i in (raw.find(b"\n"), raw.find(b"\r")) if i >= 0]    # any line end: \n, \r\n or \r alone
    raw = raw[: min(ends) + 1] if ends else raw
    if len(raw) > MAX_LINE_BYTES:
        raise InputError(path.name, f"the first line is longer than {MAX_LINE_BYTES // 1024} KiB: it must be a "
                                    "header of column names")
    try:
        line = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(path.name, "the first line is not text (UTF-8): a CSV record starts with a header of "
                                    "column names (is it a binary file?)") from None
    if any(unicodedata.category(ch) == "Cc" and ch not in "\t\r\n" for ch in line):
        raise InputError(path.name, "the first line holds control characters: a CSV record starts with a header of "
                                    "column names (is it a binary file?)")
    delim = next((d for d in _DELIMITERS if d in line), ",")
    try:
        fields = next(csv.reader([line.rstrip("\r\n")], delimiter=delim, strict=True), [])
    except csv.Error as e:
        raise InputError(path.name, f"line 1 (the header): {why(e)}") from None
    names = [c.strip() for c in fields]
    if len(names) > MAX_COLUMNS:
        raise InputError(path.name, f"the header has {len(names):,} columns, more than the limit of {MAX_COLUMNS}")
    if not line.strip() or any(not c for c in names):
        raise InputError(path.name, "the first line must be a header of column names (one is empty)")
    numeric = [c for c in names if _is_number(c)]
    if numeric:                     # a file without a header would lose its first row: refused instead
        raise InputError(path.name, f"the first line must be a header of column names, but {numeric[0][:40]!r} is a "
                                    f"number (line 1: {line.strip()[:60]!r}); add a header such as t,vib,tach")
    seen: dict[str, int] = {}
    for c in names:
        if c in seen:
            raise InputError(path.name, f"column {c[:60]!r} appears twice in the header")
        seen[c] = len(seen)
    return names, delim


def _why_not_a_number(cell: str) -> str:
    c = cell.strip()
    if not c:
        return "the cell is empty"
    if '"' in c or "'" in c:
        return f"{c[:40]!r} is not a number (a quote that does not enclose the whole cell)"
    if "_" in c and _is_number(c):
        return f"{c[:40]!r} is not a number (underscores are not accepted as digit separators)"
    if "," in c and _is_number(c.replace(",", ".", 1)):
        return f"{c[:40]!r} is not a number (the decimal separator must be '.')"
    return f"{c[:40]!r} is not a number"


def _block(f: TextIO) -> str:
    """About :data:`_CHUNK_BYTES` of text from ``f``, ending at a line end (or the end of the file)."""
    block = f.read(_CHUNK_BYTES)
    if block.endswith("\r"):
        block += f.read(1)                  # a "\r\n" is not split
    if block and not block.endswith(("\n", "\r")):
        block += f.readline(MAX_LINE_BYTES + 1)
    return block


class _Chunks:
    """The data lines of one CSV file, checked and cleaned, chunk by chunk (module docstring)."""

    def __init__(self, path: Path, names: list[str], delim: str, idx: list[int], limits: Limits) -> None:
        self.path, self.names, self.delim, self.idx, self.limits = path, names, delim, idx, limits
        self.n_fields = len(names)
        self.rows = 0               # data rows kept so far
        self.gap_rows: list[int] = []      # blank lines: the data rows before each run of them ...
        self.gap_lines: list[int] = []     # ... and the blank lines up to the end of that run

    def _blank(self, rows_before: int, count: int) -> None:
        if self.gap_rows and self.gap_rows[-1] == rows_before:
            self.gap_lines[-1] += count
        else:
            self.gap_rows.append(rows_before)
            self.gap_lines.append((self.gap_lines[-1] if self.gap_lines else 0) + count)

    def gaps(self) -> np.ndarray:
        """(runs, 2): data rows before each run of blank lines, blank lines up to its end (``Record.gaps``)."""
        return np.array([self.gap_rows, self.gap_lines], dtype=np.int64).T.reshape(-1, 2)

    def _check_lines(self, line: int) -> None:
        most = 2 * self.limits.max_samples + 1      # blank lines are skipped, but each costs a pass
        if line - 1 > most:
            raise InputError(self.path.name, f"{line - 1} lines or more: more than the limit of "
                                             f"{self.limits.max_samples} rows even if every other line were blank")

    def _error(self, row: int, line: int, text: str, column: int | None = None) -> InputError:
        field = self.path.name if column is None else column_field(self.path.name, self.names[column])
        return InputError(field, f"row {row} (line {line}): {text}")

    def _odd(self, row: int, line_no: int, line: str) -> str | None:
        """A line that is blank, too long, quoted or of another field count: cleaned, None if blank, else refused."""
        if not line.strip():
            self._blank(row - 1, 1)
            return None
        if len(line) > MAX_LINE_BYTES:
            raise self._error(row, line_no, f"the line is longer than {MAX_LINE_BYTES // 1024} KiB")
        if '"' in line:
            try:
                fields = next(csv.reader([line.rstrip("\r\n")], delimiter=self.delim, strict=True))
            except csv.Error as e:
                raise self._error(row, line_no, f"a quote that does not close on its line ({why(e)}); a quoted cell "
                                                "must end on the line it starts") from None
        else:
            fields = line.rstrip("\r\n").split(self.delim)
        if len(fields) != self.n_fields:
            raise self._error(row, line_no, f"{len(fields)} fields, but the header has {self.n_fields}: every row "
                                            "must have one field per column")
        for j in self.idx:
            if self.delim in fields[j]:
                raise self._error(row, line_no, _why_not_a_number(fields[j]), j)
        want = set(self.idx)        # the other columns may hold anything: blanked before parsing
        return self.delim.join(f if j in want else "" for j, f in enumerate(fields)) + "\n"

    def _loadtxt(self, lines: list[str]) -> np.ndarray:
        return np.loadtxt(lines, delimiter=self.delim, usecols=self.idx, ndmin=2, comments=None, dtype=float)

    def _parse(self, lines: list[str], numbers: Sequence[int]) -> np.ndarray:
        try:
            return self._loadtxt(lines)
        except ValueError:
            pass
        lo, hi = 0, len(lines)      # the slow path, errors only: bisect to the first line that fails
        while hi - lo > 1:
            mid = (lo + hi) // 2
            try:
                self._loadtxt(lines[lo:mid])
                lo = mid
            except ValueError:
                hi = mid
        cells = lines[lo].rstrip("\r\n").split(self.delim)
        for j in self.idx:
            cell = cells[j]
            try:
                if not cell.strip():
                    raise ValueError(cell)
                np.loadtxt([cell], comments=None, dtype=float)
            except ValueError:
                raise self._error(self.rows + lo + 1, numbers[lo], _why_not_a_number(cell), j) from None
        raise self._error(self.rows + lo + 1, numbers[lo], "could not be read as numbers")

    def read(self) -> np.ndarray:
        nd = self.n_fields - 1
        parts: list[np.ndarray] = []
        line = 1                    # the file line of the last line read (the header is line 1)
        with open(self.path, encoding="utf-8-sig", errors="replace", newline="") as f:
            f.readline(MAX_LINE_BYTES + 1)
            while block := _block(f):
                if block.isspace():                                     # a run of blank lines, counted in C
                    n = block.count("\n") + block.count("\r") - block.count("\r\n")
                    self._blank(self.rows, n)
                    line += n
                    self._check_lines(line)
                    continue
                lines = (io.StringIO(block, newline="").readlines() if _OTHER_BREAKS.search(block)
                         else block.splitlines(keepends=True))     # the same lines when only \n and \r end them
                first, line = line + 1, line + len(lines)
                self._check_lines(line)
                counts = list(map(str.count, lines, repeat(self.delim)))     # C loops: the usual case is clean
                clean = (counts.count(nd) == len(lines) and not any(map(operator.contains, lines, repeat('"')))
                         and max(map(len, lines)) <= MAX_LINE_BYTES and (nd > 0 or all(map(str.strip, lines))))
                odd = [] if clean else [k for k, ln in enumerate(lines) if counts[k] != nd or '"' in ln
                                        or len(ln) > MAX_LINE_BYTES or not ln.strip()]
                numbers: Sequence[int] = range(first, line + 1)
                if odd:
                    clean, kept, bad = [], [], set(odd)
                    for k, ln in enumerate(lines):
                        if k in bad and (ln := self._odd(self.rows + len(clean) + 1, first + k, ln)) is None:
                            continue
                        clean.append(ln)
                        kept.append(first + k)
                    lines, numbers = clean, kept
                if not lines:
                    continue
                check_count(self.path.name, {self.names[j]: self.rows + len(lines) for j in self.idx}, self.limits,
                            "rows")
                parts.append(self._parse(lines, numbers))
                self.rows += len(lines)
        if not parts:
            return np.empty((0, len(self.idx)))
        return parts[0] if len(parts) == 1 else np.concatenate(parts)


def read_csv(path: Path, columns: Sequence[str] | None, limits: Limits) -> Columns:
    """The columns ``columns`` (all if None; the time column always) of a CSV record (module docstring)."""
    names, delim = csv_header(path)
    want = list(names) if columns is None else list(dict.fromkeys(columns))
    for c in TIME_NAMES:
        if c in names and c not in want:
            want.append(c)
    index = {c: j for j, c in enumerate(names)}
    missing = [c for c in want if c not in index]
    if missing:
        raise InputError(column_field(path.name, missing[0]), f"no such column; the header has {names_text(names)}")
    chunks = _Chunks(path, names, delim, [index[c] for c in want], limits)
    data = chunks.read()
    return Columns(cols={c: np.ascontiguousarray(data[:, k]) for k, c in enumerate(want)},
                   gaps=chunks.gaps())
