"""Limits and checks shared by the record readers (:mod:`gearviz.measured`, ``docs/measured.md``).

Every reader checks what the file *declares* (a header's row count, a WAV chunk's size, a MAT element's
dimensions, an NPZ member's ``.npy`` header) against these limits before it allocates anything of that size,
so a small file that declares a large array — or decompresses to one — is refused at the cost of reading
its headers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

__all__ = ["Limits", "Columns", "MAX_FILE_BYTES", "MAX_SAMPLES", "MAX_VALUES", "MAX_COLUMNS", "MAX_LINE_BYTES",
           "FS_RANGE", "MAX_ABS_VALUE", "TIME_NAMES", "names_text", "check_count", "check_fs", "column_field", "why"]

#: Largest file read [bytes] (256 MiB): a CSV of 500,000 samples and 3 columns is about 20 MB.
MAX_FILE_BYTES: int = 256 * 2**20
#: Largest record [samples per channel] (16 Mi: 5.6 min at 50 kHz).
MAX_SAMPLES: int = 16 * 2**20
#: Most values loaded from one file, all channels together (64 Mi: 512 MiB as float64).
MAX_VALUES: int = 64 * 2**20
#: Most columns (CSV header names, WAV channels, MAT variables, NPZ members) in one file.
MAX_COLUMNS: int = 1024
#: Longest line of a CSV record, the header included [bytes].
MAX_LINE_BYTES: int = 64 * 1024
#: Sampling rates accepted [Hz], from the time column, the file's ``fs`` or ``--fs``: 1 Hz to 100 MHz.
FS_RANGE: tuple[float, float] = (1.0, 1e8)
#: Largest magnitude of a value in a channel: its eighth power (the moments of M8A, F33) stays a finite double.
MAX_ABS_VALUE: float = 1e30
#: Channel names taken as sample times [s] (CSV, MAT, NPZ).
TIME_NAMES: tuple[str, ...] = ("t",)


@dataclass(frozen=True)
class Limits:
    """The limits one read is held to (defaults: the module's constants)."""

    max_bytes: int = MAX_FILE_BYTES
    max_samples: int = MAX_SAMPLES
    max_values: int = MAX_VALUES


@dataclass
class Columns:
    """What a reader gives back: the channels read, the file's own rate, and (CSV) the runs of blank lines skipped
    (``Record.gaps``, so that messages name the file's line)."""

    cols: dict[str, NDArray]
    fs_file: float | None = None
    gaps: NDArray[np.int64] = field(default_factory=lambda: np.empty((0, 2), dtype=np.int64))


def names_text(names: Sequence[str] | dict) -> str:
    """``'a', 'b'`` (at most 20 names, then how many more), or ``none``."""
    names = list(names)
    shown = ", ".join(repr(n) if len(n) <= 40 else repr(n[:40] + "…") for n in names[:20])
    return (shown + (f" and {len(names) - 20} more" if len(names) > 20 else "")) or "none"


def check_fs(field: str, value: float, what: str) -> float:
    """``value`` [Hz] if it is a sampling rate in :data:`FS_RANGE`, else :class:`InputError` naming ``field`` and
    saying that ``what`` (e.g. "the WAV header's sampling rate") is outside the range."""
    lo, hi = FS_RANGE
    if not (math.isfinite(value) and lo <= value <= hi):
        raise InputError(field, f"{what} is {value:.6g} Hz, outside the allowed range [{lo:g}, {hi:g}] Hz")
    return float(value)


def why(e: BaseException, limit: int = 120) -> str:
    """A library's error text for a message, cut to ``limit`` characters (it may quote the file's bytes)."""
    text = " ".join(str(e).split()) or type(e).__name__
    return text if len(text) <= limit else text[: limit - 1] + "…"


def column_field(name: str, column: str) -> str:
    """The :class:`InputError` field naming ``column`` of file ``name``."""
    return f"{name}, column {column[:60]!r}"


def check_count(name: str, sizes: dict[str, int], limits: Limits, what: str = "samples") -> None:
    """Refuse channels longer than ``limits.max_samples`` or more values than ``limits.max_values`` in all."""
    for k, n in sizes.items():
        if n > limits.max_samples:
            raise InputError(column_field(name, k), f"{n} {what} is more than the limit of {limits.max_samples} {what}")
    total = sum(sizes.values())
    if total > limits.max_values:
        raise InputError(name, f"the channels read hold {total} values in all, more than the limit of "
                               f"{limits.max_values} ({limits.max_values * 8 / 2**20:.0f} MiB as float64)")
