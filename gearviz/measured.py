"""Measured records: read a vibration record (CSV, WAV, MATLAB ``.mat``, NPZ) into named channels.

A :class:`Record` is what a test rig gives: sample times and a few named channels (an accelerometer, a
tachometer pulse train, ...). Order tracking and the features are in :mod:`gearviz.ordertrack`; the model
side (signals, features) is the same code as for the simulations (``docs/measured.md``).

Formats (channels are chosen by name):

====  ==========================================================================================
CSV   one header row of column names, then one row per sample; separator ``,`` (or ``;`` / tab, taken
      from the header). A column ``t`` holds the sample times [s]; without it the sampling rate must be
      given (``fs``). Only the columns asked for are parsed, so other columns may hold anything.
WAV   ``scipy.io.wavfile``; channels ``ch0``, ``ch1``, … Integer PCM is scaled to full scale ±1
      (``int16`` divided by 32768, ``int32`` by 2³¹, ``uint8`` centred and divided by 128); float WAV as is.
MAT   ``scipy.io.loadmat`` (MATLAB v4–v7; v7.3/HDF5 files are refused: save with ``-v7``). Every numeric
      vector is a channel named by its variable; a vector ``t`` holds the times, a scalar ``fs`` the rate.
NPZ   ``numpy.load`` without pickles, as ``gearviz simulate --out`` writes it (``t``, ``angle``, ``y1``,
      ``raw``, …); like MAT, 1-D numeric arrays are channels, ``t`` the times, a scalar ``fs`` the rate.
====  ==========================================================================================

Checks, each an :class:`~gearviz.errors.InputError` whose field names the file and the column and whose
message names the row (CSV: data row, 1-based, and the line of the file; other formats: the sample index,
0-based): a missing or non-numeric column, NaN or inf, a time column that does not increase, channels of
different lengths, and sizes beyond :data:`MAX_FILE_BYTES` / :data:`MAX_SAMPLES` (checked from the file
size and the array headers before any large array is allocated).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .errors import InputError, check_range
from .readers.arrays import read_mat, read_npz
from .readers.common import (
    FS_RANGE,
    MAX_ABS_VALUE,
    MAX_COLUMNS,
    MAX_FILE_BYTES,
    MAX_LINE_BYTES,
    MAX_SAMPLES,
    MAX_VALUES,
    TIME_NAMES,
    Columns,
    Limits,
    check_fs,
    column_field,
    names_text,
    why,
)
from .readers.table import read_csv
from .readers.wav import read_wav

__all__ = ["Record", "read_record", "check_variation", "MAX_FILE_BYTES", "MAX_SAMPLES", "MAX_VALUES", "MAX_COLUMNS",
           "MAX_LINE_BYTES", "MAX_ABS_VALUE", "FS_RANGE", "MIN_RELATIVE_SPAN", "FORMATS", "TIME_NAMES"]

#: File suffixes understood, and the reader used.
FORMATS: dict[str, str] = {".csv": "csv", ".txt": "csv", ".wav": "wav", ".mat": "mat", ".npz": "npz"}
#: The smallest peak-to-peak of a usable channel, relative to its largest magnitude (:func:`check_variation`):
#: below it, the variation is a few bits of round-off on an offset.
MIN_RELATIVE_SPAN: float = 1e-12


@dataclass(frozen=True, eq=False)
class Record:
    """A measured record: sample times and named channels of equal length.

    Attributes
    ----------
    name
        The file's name (as shown in messages).
    fmt
        ``"csv"``, ``"wav"``, ``"mat"`` or ``"npz"``.
    t
        Sample times [s], strictly increasing (from the file's time column, else ``n/fs``).
    fs
        Sampling rate [Hz]: the given or stored one, else ``(N − 1)/(t[−1] − t[0])``.
    channels
        Channel name → float array (same length as ``t``).
    time_from_file
        True when ``t`` came from a time column of the file.
    gaps
        CSV: the blank lines skipped, one row per run of them: the data rows before the run and the blank
        lines up to its end (so that :meth:`where` names the file's line); shape (runs, 2).
    """

    name: str
    fmt: str
    t: NDArray[np.float64]
    fs: float
    channels: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    time_from_file: bool = False
    gaps: NDArray[np.int64] = field(default_factory=lambda: np.empty((0, 2), dtype=np.int64))

    @property
    def n(self) -> int:
        """Samples per channel."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """``t[−1] − t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    def where(self, i: int) -> str:
        """How the messages name sample ``i`` (0-based): CSV data row and file line, else the sample index."""
        return _where(self.fmt, i, self.gaps)

    def field_of(self, column: str) -> str:
        """The :class:`InputError` field for ``column`` of this file."""
        return column_field(self.name, column)

    def channel(self, name: str) -> NDArray[np.float64]:
        """The channel ``name``, or :class:`InputError` listing the channels there are."""
        try:
            return self.channels[name]
        except KeyError:
            raise InputError(self.field_of(name), f"no such channel; the file has {names_text(self.channels)}") from None


def _where(fmt: str, i: int, gaps: NDArray[np.int64]) -> str:
    if fmt != "csv":
        return f"sample {i}"
    k = int(np.searchsorted(gaps[:, 0], i, side="right"))
    line = i + 2 + (int(gaps[k - 1, 1]) if k else 0)
    return f"row {i + 1} (line {line})"


def check_variation(record: Record, channel: str, field: str | None = None) -> NDArray[np.float64]:
    """The channel ``channel`` of ``record`` if it varies usably, else :class:`InputError`.

    Refused: a constant channel (all its features but the mean would be 0/0), and one whose peak-to-peak is
    below :data:`MIN_RELATIVE_SPAN` of its largest magnitude (a variation of round-off on an offset) or whose
    variation is so small that its fourth power underflows (peak-to-peak below 1e-60: the normalised moments
    of the features would be 0/0). ``field`` names the channel in the message (default: the file's column).
    """
    x = record.channel(channel)
    lo, hi = float(x.min()), float(x.max())
    span, top = hi - lo, max(abs(lo), abs(hi))
    name = field or record.field_of(channel)
    if span == 0:
        raise InputError(name, f"the channel is constant ({lo:g}): it has no variation to analyse")
    if span < MIN_RELATIVE_SPAN * top or span < 1e-60:
        raise InputError(name, f"the channel varies by {span:.3g} around {top:.3g}: no usable variation (it must "
                               f"vary by at least {MIN_RELATIVE_SPAN:g} of its magnitude, and by more than 1e-60)")
    return x


# --------------------------------------------------------------------------------------------------
# checks shared by the readers
# --------------------------------------------------------------------------------------------------
def _check_file(path: Path, max_bytes: int) -> tuple[str, int]:
    try:
        is_file = path.is_file()
        size = os.stat(path).st_size if is_file else 0
    except (OSError, ValueError):
        is_file = False
    if not is_file:
        raise InputError(str(path)[:200], "no such file")
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise InputError(path.name, f"unknown format {path.suffix[:20]!r}; one of {', '.join(sorted(FORMATS))}")
    if size > max_bytes:
        raise InputError(path.name, f"{size / 2**20:.1f} MiB is more than the limit of {max_bytes / 2**20:.0f} MiB")
    if size == 0:
        raise InputError(path.name, "the file is empty")
    return fmt, size


def _checked(name: str, fmt: str, column: str, a: NDArray, gaps: NDArray) -> NDArray[np.float64]:
    """``a`` as float if every value is finite and within ±MAX_ABS_VALUE, else the first bad one named."""
    a = np.asarray(a, dtype=float)
    bad = np.flatnonzero(~(np.abs(a) <= MAX_ABS_VALUE))
    if bad.size:
        i = int(bad[0])
        where = _where(fmt, i, gaps)
        if not math.isfinite(a[i]):
            n = int(np.count_nonzero(~np.isfinite(a)))
            raise InputError(column_field(name, column), f"{where}: {a[i]} (NaN and inf are refused; "
                                                         f"{n} such value{'s' if n > 1 else ''})")
        raise InputError(column_field(name, column), f"{where}: {a[i]:.6g} is beyond ±{MAX_ABS_VALUE:g} (the largest "
                                                     "magnitude accepted: its eighth power must stay finite)")
    return a


def _assemble(name: str, fmt: str, got: Columns, fs: float | None, max_samples: int) -> Record:
    """Check lengths, values and the time base; build the :class:`Record`."""
    cols, fs_file = got.cols, got.fs_file
    if not cols:
        raise InputError(name, "no numeric channel in the file")
    lengths = {k: v.size for k, v in cols.items()}
    first = next(iter(lengths))
    for k, v in lengths.items():
        if v > max_samples:
            raise InputError(column_field(name, k), f"{v} samples is more than the limit of {max_samples} samples")
        if v != lengths[first]:
            raise InputError(column_field(name, k), f"{v} samples but column {first!r} has {lengths[first]}")
    n = lengths[first]
    if n < 4:
        raise InputError(name, f"needs at least 4 samples, got {n}")
    chans = {k: _checked(name, fmt, k, v, got.gaps) for k, v in cols.items()}
    if fs is not None:
        fs = check_range("fs", fs, FS_RANGE[0], FS_RANGE[1], unit=" Hz")
    t_name = next((k for k in TIME_NAMES if k in chans), None)
    if t_name is not None:
        t = chans.pop(t_name)
        steps = np.diff(t)
        bad = np.flatnonzero(~(steps > 0))
        if bad.size:
            i = int(bad[0]) + 1
            raise InputError(column_field(name, t_name), f"{_where(fmt, i, got.gaps)}: time {t[i]:.9g} s does "
                                                         f"not increase (previous {t[i - 1]:.9g} s); times must be "
                                                         "strictly increasing")
        fs_t = check_fs(column_field(name, t_name), (t.size - 1) / float(t[-1] - t[0]),
                         "the sampling rate its times give")
        for given, what in ((fs, "the given fs"), (fs_file, "the file's fs")):
            if given is not None and abs(given - fs_t) > 1e-3 * fs_t:
                raise InputError(column_field(name, t_name), f"the times give {fs_t:.6g} Hz but {what} is "
                                                             f"{given:.6g} Hz; give one or make them agree")
        if not chans:
            raise InputError(name, f"no channel besides the time column {t_name!r}")
        return Record(name=name, fmt=fmt, t=t, fs=fs_t, channels=chans, time_from_file=True, gaps=got.gaps)
    if fs is not None and fs_file is not None and abs(fs - fs_file) > 1e-6 * fs_file:
        raise InputError("fs", f"the file {name} is sampled at {fs_file:.6g} Hz; the given {fs:.6g} Hz disagrees")
    rate = fs_file if fs_file is not None else fs
    if rate is None:
        raise InputError(column_field(name, "t"), "no time column: give the sampling rate (--fs HZ)")
    return Record(name=name, fmt=fmt, t=np.arange(n, dtype=float) / rate, fs=float(rate), channels=chans,
                  gaps=got.gaps)


def read_record(path: str | os.PathLike, channels: Sequence[str] | None = None, fs: float | None = None, *,
                max_bytes: int = MAX_FILE_BYTES, max_samples: int = MAX_SAMPLES,
                max_values: int = MAX_VALUES) -> Record:
    """Read a measured record (CSV, WAV, MAT or NPZ; see the module docstring).

    Parameters
    ----------
    path
        The file; its suffix chooses the reader (``.csv``/``.txt``, ``.wav``, ``.mat``, ``.npz``).
    channels
        Names of the channels needed (a time column ``t`` is always read when present); ``None``: all.
        Only these are parsed (CSV) or loaded (WAV, MAT, NPZ), so other columns may be anything.
    fs
        Sampling rate [Hz] for a file without a time base, in :data:`FS_RANGE`; if the file has one, it
        must agree (0.1 %).
    max_bytes, max_samples, max_values
        Size limits checked before large arrays are allocated: the file's size, the samples per channel and
        the values of all channels read (defaults :data:`MAX_FILE_BYTES`, :data:`MAX_SAMPLES`,
        :data:`MAX_VALUES`).

    Returns
    -------
    Record

    Raises
    ------
    InputError
        For anything the file or the arguments do not allow (module docstring); never another exception for
        what a file holds.
    """
    p = Path(path)
    fmt, size = _check_file(p, max_bytes)
    limits = Limits(max_bytes=max_bytes, max_samples=max_samples, max_values=max_values)
    try:
        if fmt == "csv":
            got = read_csv(p, channels, limits)
        elif fmt == "wav":
            got = read_wav(p, channels, limits, size)
        elif fmt == "mat":
            got = read_mat(p, channels, limits, size)
        else:
            got = read_npz(p, channels, limits, size)
    except MemoryError:
        raise InputError(p.name, "not enough memory to read the file") from None
    except OSError as e:
        raise InputError(p.name, f"cannot read: {e.strerror or why(e)}") from None
    return _assemble(p.name, fmt, got, fs, max_samples)
