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

import csv
import io
import math
import os
import unicodedata
import warnings
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .errors import InputError, check_range

__all__ = ["Record", "read_record", "MAX_FILE_BYTES", "MAX_SAMPLES", "FORMATS", "TIME_NAMES"]

#: Largest file read [bytes] (256 MiB): a CSV of 500,000 samples and 3 columns is about 20 MB.
MAX_FILE_BYTES: int = 256 * 2**20
#: Largest record [samples per channel] (16 Mi: 5.6 min at 50 kHz).
MAX_SAMPLES: int = 16 * 2**20
#: File suffixes understood, and the reader used.
FORMATS: dict[str, str] = {".csv": "csv", ".txt": "csv", ".wav": "wav", ".mat": "mat", ".npz": "npz"}
#: Channel names taken as sample times [s] (CSV, MAT, NPZ).
TIME_NAMES: tuple[str, ...] = ("t",)
#: The longest first line (header of column names) a CSV record may have [bytes].
MAX_HEADER_BYTES: int = 64 * 1024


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
    """

    name: str
    fmt: str
    t: NDArray[np.float64]
    fs: float
    channels: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    time_from_file: bool = False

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
        return f"row {i + 1} (line {i + 2})" if self.fmt == "csv" else f"sample {i}"

    def field_of(self, column: str) -> str:
        """The :class:`InputError` field for ``column`` of this file."""
        return f"{self.name}, column {column!r}"

    def channel(self, name: str) -> NDArray[np.float64]:
        """The channel ``name``, or :class:`InputError` listing the channels there are."""
        try:
            return self.channels[name]
        except KeyError:
            raise InputError(self.field_of(name), f"no such channel; the file has {_names(self.channels)}") from None


def _names(names: Sequence[str] | dict) -> str:
    return ", ".join(repr(n) for n in names) or "none"


# --------------------------------------------------------------------------------------------------
# checks shared by the readers
# --------------------------------------------------------------------------------------------------
def _check_file(path: Path, max_bytes: int) -> str:
    if not path.is_file():
        raise InputError(str(path), "no such file")
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise InputError(path.name, f"unknown format {path.suffix!r}; one of {', '.join(sorted(FORMATS))}")
    size = os.stat(path).st_size
    if size > max_bytes:
        raise InputError(path.name, f"{size / 2**20:.1f} MiB is more than the limit of {max_bytes / 2**20:.0f} MiB")
    if size == 0:
        raise InputError(path.name, "the file is empty")
    return fmt


def _check_length(name: str, column: str, n: int, max_samples: int) -> None:
    if n > max_samples:
        raise InputError(f"{name}, column {column!r}", f"{n} samples is more than the limit of {max_samples}")


def _finite(rec_name: str, fmt: str, column: str, a: NDArray) -> NDArray[np.float64]:
    a = np.asarray(a, dtype=float)
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        i = int(bad[0])
        where = f"row {i + 1} (line {i + 2})" if fmt == "csv" else f"sample {i}"
        raise InputError(f"{rec_name}, column {column!r}", f"{where}: {a[i]} (NaN and inf are refused; "
                                                           f"{bad.size} such value{'s' if bad.size > 1 else ''})")
    return a


def _assemble(name: str, fmt: str, cols: dict[str, NDArray], fs_file: float | None, fs: float | None,
              max_samples: int) -> Record:
    """Check lengths, finiteness and the time base; build the :class:`Record`."""
    if not cols:
        raise InputError(name, "no numeric channel in the file")
    lengths = {k: v.size for k, v in cols.items()}
    for k, v in lengths.items():
        _check_length(name, k, v, max_samples)
    first = next(iter(lengths))
    for k, v in lengths.items():
        if v != lengths[first]:
            raise InputError(f"{name}, column {k!r}", f"{v} samples but column {first!r} has {lengths[first]}")
    n = lengths[first]
    if n < 4:
        raise InputError(name, f"needs at least 4 samples, got {n}")
    chans = {k: _finite(name, fmt, k, v) for k, v in cols.items()}
    if fs is not None:
        fs = check_range("fs", fs, 0.0, lo_open=True, unit=" Hz")
    t_name = next((k for k in TIME_NAMES if k in chans), None)
    if t_name is not None:
        t = chans.pop(t_name)
        steps = np.diff(t)
        bad = np.flatnonzero(~(steps > 0))
        if bad.size:
            i = int(bad[0]) + 1
            where = f"row {i + 1} (line {i + 2})" if fmt == "csv" else f"sample {i}"
            raise InputError(f"{name}, column {t_name!r}", f"{where}: time {t[i]:.9g} s does not increase "
                                                           f"(previous {t[i - 1]:.9g} s); times must be strictly increasing")
        fs_t = (t.size - 1) / float(t[-1] - t[0])
        for given, what in ((fs, "the given fs"), (fs_file, "the file's fs")):
            if given is not None and abs(given - fs_t) > 1e-3 * fs_t:
                raise InputError(f"{name}, column {t_name!r}", f"the times give {fs_t:.6g} Hz but {what} is "
                                                               f"{given:.6g} Hz; give one or make them agree")
        if not chans:
            raise InputError(name, f"no channel besides the time column {t_name!r}")
        return Record(name=name, fmt=fmt, t=t, fs=fs_t, channels=chans, time_from_file=True)
    rate = fs_file if fs_file is not None else fs
    if fs is not None and fs_file is not None and abs(fs - fs_file) > 1e-6 * fs_file:
        raise InputError("fs", f"the file {name} is sampled at {fs_file:.6g} Hz; the given {fs:.6g} Hz disagrees")
    if rate is None:
        raise InputError(f"{name}, column 't'", "no time column: give the sampling rate (--fs HZ)")
    return Record(name=name, fmt=fmt, t=np.arange(n, dtype=float) / rate, fs=float(rate), channels=chans)


# --------------------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------------------
def _csv_header(path: Path) -> tuple[list[str], str]:
    with open(path, "rb") as f:
        raw = f.readline(MAX_HEADER_BYTES + 1)
    if len(raw) > MAX_HEADER_BYTES:
        raise InputError(path.name, f"the first line is longer than {MAX_HEADER_BYTES // 1024} KiB: it must be a "
                                    "header of column names")
    try:
        line = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(path.name, "the first line is not text (UTF-8): a CSV record starts with a header of "
                                    "column names (is it a binary file?)") from None
    if any(unicodedata.category(ch) == "Cc" and ch not in "\t\r\n" for ch in line):
        raise InputError(path.name, "the first line holds control characters: a CSV record starts with a header of "
                                    "column names (is it a binary file?)")
    delim = next((d for d in (",", ";", "\t") if d in line), ",")
    names = [c.strip().strip('"').strip() for c in line.rstrip("\r\n").split(delim)]
    if not line.strip() or any(not c for c in names):
        raise InputError(path.name, "the first line must be a header of column names (one is empty)")
    try:
        float(names[0])
        numeric = True
    except ValueError:
        numeric = False
    if numeric:                     # a file without a header would lose its first row: refused instead
        raise InputError(path.name, f"the first line must be a header of column names, got {line.strip()[:60]!r}")
    if len(set(names)) != len(names):
        dup = next(c for c in names if names.count(c) > 1)
        raise InputError(path.name, f"column {dup!r} appears twice in the header")
    return names, delim


def _csv_locate_bad(path: Path, delim: str, names: list[str], idx: list[int]) -> InputError:
    """Scan the file row by row to name the first cell that is not a number (the slow path, errors only)."""
    with open(path, encoding="utf-8-sig", errors="replace", newline="") as f:
        reader = csv.reader(f, delimiter=delim)
        next(reader, None)
        for r, row in enumerate(reader):
            if not row or all(not c.strip() for c in row):
                return InputError(path.name, f"row {r + 1} (line {r + 2}) is empty")
            for j in idx:
                if j >= len(row):
                    return InputError(f"{path.name}, column {names[j]!r}",
                                      f"row {r + 1} (line {r + 2}) has {len(row)} fields, the header {len(names)}")
                try:
                    float(row[j])
                except ValueError:
                    return InputError(f"{path.name}, column {names[j]!r}",
                                      f"row {r + 1} (line {r + 2}): {row[j].strip()[:40]!r} is not a number")
    return InputError(path.name, "could not be read as numbers")


def _read_csv(path: Path, columns: Sequence[str] | None, max_samples: int) -> tuple[dict[str, NDArray], None]:
    names, delim = _csv_header(path)
    want = list(names) if columns is None else [c for c in dict.fromkeys(columns)]
    for c in TIME_NAMES:
        if c in names and c not in want:
            want.append(c)
    missing = [c for c in want if c not in names]
    if missing:
        raise InputError(f"{path.name}, column {missing[0]!r}", f"no such column; the header has {_names(names)}")
    idx = [names.index(c) for c in want]
    try:
        with open(path, encoding="utf-8-sig", errors="replace") as f:
            data = np.loadtxt(f, delimiter=delim, skiprows=1, usecols=idx, ndmin=2, max_rows=max_samples + 1,
                              comments=None, dtype=float)
    except ValueError:
        raise _csv_locate_bad(path, delim, names, idx) from None
    if data.shape[0] > max_samples:
        raise InputError(path.name, f"more than the limit of {max_samples} rows")
    return {c: np.ascontiguousarray(data[:, k]) for k, c in enumerate(want)}, None


# --------------------------------------------------------------------------------------------------
# WAV, MAT, NPZ
# --------------------------------------------------------------------------------------------------
def _read_wav(path: Path, columns: Sequence[str] | None, max_samples: int) -> tuple[dict[str, NDArray], float]:
    from scipy.io import wavfile

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", wavfile.WavFileWarning)  # unknown chunks (LIST, …) are skipped
            rate, data = wavfile.read(path, mmap=True)
    except ValueError as e:
        if "mmap" not in str(e):
            raise InputError(path.name, f"not a readable WAV file: {e}") from None
        rate, data = wavfile.read(path)  # 24-bit PCM has no memory map; the file size limit bounds it
    except Exception as e:  # noqa: BLE001 - wavfile raises assorted errors on broken headers
        raise InputError(path.name, f"not a readable WAV file: {e}") from None
    n = data.shape[0]
    _check_length(path.name, "ch0", n, max_samples)
    if rate <= 0:
        raise InputError(path.name, f"the WAV header's sampling rate is {rate} Hz")
    data = data.reshape(n, -1)
    kind = data.dtype
    scale, offset = 1.0, 0.0
    if kind == np.uint8:
        scale, offset = 1.0 / 128.0, 128.0
    elif np.issubdtype(kind, np.integer):
        scale = 1.0 / float(2 ** (8 * kind.itemsize - 1))
    names = [f"ch{j}" for j in range(data.shape[1])]
    if columns is not None:
        missing = [c for c in columns if c not in names]
        if missing:
            raise InputError(f"{path.name}, column {missing[0]!r}", f"no such channel; the file has {_names(names)}")
    out = {}
    for j, name in enumerate(names):
        if columns is not None and name not in columns:
            continue              # only the channels asked for are converted from the memory map
        col = np.asarray(data[:, j], dtype=float)
        if offset:
            col = col - offset
        out[name] = col * scale if scale != 1.0 else col
    if columns is not None:
        out = {c: out[c] for c in dict.fromkeys(columns)}
    return out, float(rate)


def _vector(name: str, a: NDArray) -> NDArray | None:
    """A 1-D view of ``a`` if it is a numeric vector (row or column), else None."""
    if not (np.issubdtype(a.dtype, np.number) or a.dtype == bool) or np.iscomplexobj(a):
        return None
    if a.size >= 2 and sum(d > 1 for d in a.shape) == 1:
        return a.reshape(-1)
    return None


def _scalar_fs(name: str, a: NDArray) -> float | None:
    if a.size == 1 and np.issubdtype(a.dtype, np.number) and not np.iscomplexobj(a):
        return check_range(f"{name}, variable 'fs'", float(a.reshape(-1)[0]), 0.0, lo_open=True, unit=" Hz")
    return None


def _pick(name: str, arrays: dict[str, NDArray], columns: Sequence[str] | None) -> tuple[dict[str, NDArray], float | None]:
    fs_file = _scalar_fs(name, arrays["fs"]) if "fs" in arrays else None
    vectors = {k: v for k, v in ((k, _vector(k, a)) for k, a in arrays.items() if k != "fs") if v is not None}
    if columns is None:
        return vectors, fs_file
    out = {}
    for c in list(dict.fromkeys(columns)) + [c for c in TIME_NAMES if c in vectors]:
        if c in vectors:
            out[c] = vectors[c]
        elif c in arrays:
            a = arrays[c]
            raise InputError(f"{name}, column {c!r}", f"not a numeric vector (dtype {a.dtype}, shape {a.shape})")
        else:
            raise InputError(f"{name}, column {c!r}", f"no such channel; the file has {_names(vectors)}")
    return out, fs_file


def _read_mat(path: Path, columns: Sequence[str] | None, max_samples: int) -> tuple[dict[str, NDArray], float | None]:
    from scipy.io import loadmat, whosmat

    try:
        info = whosmat(path)
    except NotImplementedError:
        raise InputError(path.name, "MATLAB v7.3 (HDF5) files are not read: save with save(..., '-v7')") from None
    except Exception as e:  # noqa: BLE001 - scipy.io raises assorted errors on broken files
        raise InputError(path.name, f"not a readable MATLAB file: {e}") from None
    wanted = None if columns is None else list(dict.fromkeys([*columns, *TIME_NAMES, "fs"]))
    for var, shape, _ in info:
        if wanted is None or var in wanted:   # only what will be loaded
            _check_length(path.name, var, math.prod(shape), max_samples)
    present = {v for v, _, _ in info}
    try:
        mat = loadmat(path, variable_names=None if wanted is None else [w for w in wanted if w in present])
    except Exception as e:  # noqa: BLE001
        raise InputError(path.name, f"not a readable MATLAB file: {e}") from None
    arrays = {k: np.asarray(v) for k, v in mat.items() if not k.startswith("__") and isinstance(v, np.ndarray)}
    return _pick(path.name, arrays, columns)


def _read_npz(path: Path, columns: Sequence[str] | None, max_samples: int) -> tuple[dict[str, NDArray], float | None]:
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as e:
        raise InputError(path.name, f"not a readable NPZ file: {e}") from None
    arrays = {}
    with zf:
        members = [m for m in zf.namelist() if m.endswith(".npy")]
        wanted = None if columns is None else set([*columns, *TIME_NAMES, "fs"])
        for m in members:
            key = m[:-4]
            if wanted is not None and key not in wanted:
                continue
            try:
                with zf.open(m) as f:
                    version = np.lib.format.read_magic(f)
                    shape, _, dtype = (np.lib.format.read_array_header_1_0(f) if version == (1, 0)
                                       else np.lib.format.read_array_header_2_0(f))
                _check_length(path.name, key, math.prod(shape), max_samples)
                if dtype.hasobject:
                    arrays[key] = np.empty(0, dtype=object)  # never unpickled
                    continue
                with zf.open(m) as f:
                    arrays[key] = np.lib.format.read_array(io.BufferedReader(f), allow_pickle=False)
            except InputError:
                raise
            except Exception as e:  # noqa: BLE001 - numpy raises assorted errors on broken members
                raise InputError(f"{path.name}, column {key!r}", f"not a readable array: {e}") from None
    return _pick(path.name, arrays, columns)


def read_record(path: str | os.PathLike, channels: Sequence[str] | None = None, fs: float | None = None, *,
                max_bytes: int = MAX_FILE_BYTES, max_samples: int = MAX_SAMPLES) -> Record:
    """Read a measured record (CSV, WAV, MAT or NPZ; see the module docstring).

    Parameters
    ----------
    path
        The file; its suffix chooses the reader (``.csv``/``.txt``, ``.wav``, ``.mat``, ``.npz``).
    channels
        Names of the channels needed (a time column ``t`` is always read when present); ``None``: all.
        Only these are parsed (CSV) or loaded (MAT, NPZ), so other columns may be anything.
    fs
        Sampling rate [Hz] for a file without a time base; if the file has one, it must agree (0.1 %).
    max_bytes, max_samples
        Size limits checked before large arrays are allocated (defaults :data:`MAX_FILE_BYTES`,
        :data:`MAX_SAMPLES`).

    Returns
    -------
    Record
    """
    p = Path(path)
    fmt = _check_file(p, max_bytes)
    if fmt == "csv":
        cols, fs_file = _read_csv(p, channels, max_samples)
    elif fmt == "wav":
        cols, fs_file = _read_wav(p, channels, max_samples)
    elif fmt == "mat":
        cols, fs_file = _read_mat(p, channels, max_samples)
    else:
        cols, fs_file = _read_npz(p, channels, max_samples)
    return _assemble(p.name, fmt, cols, fs_file, fs, max_samples)
