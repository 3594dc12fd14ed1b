"""NPZ and MATLAB records: arrays chosen by name, their declared sizes checked before any is loaded.

Only real numeric arrays are channels (``bool``, integer or float dtypes/classes; not complex, not
``timedelta64``, not text, cells, structs or objects): 1-D vectors (or rows/columns) of at least 2 values. A
vector ``t`` holds the sample times, a real scalar ``fs`` the sampling rate. Without ``columns`` every
channel-like array is read and the rest skipped unread; an array asked for by name that is not a numeric
vector is refused.

Sizes are taken from what the file declares — an NPZ member's ZIP entry (``file_size``; the end of central directory
record of PKWARE's APPNOTE for the member count) and ``.npy`` header (shape × itemsize; numpy's NEP 1), a MAT
element's header (:mod:`gearviz.readers.matfile`) — and checked against the limits
before anything is decompressed or loaded, so a compressed bomb costs the reading of its headers only.
"""

from __future__ import annotations

import io
import math
import struct
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import InputError
from .common import MAX_COLUMNS, TIME_NAMES, Columns, Limits, check_count, check_fs, column_field, names_text, why
from .matfile import MatVar, mat_catalog

__all__ = ["read_npz", "read_mat", "is_channel_dtype"]

_EOCD = b"PK\x05\x06"
_MAX_DIRECTORY = 4 * 2**20          # the ZIP central directory of an NPZ [bytes]


def is_channel_dtype(dtype: np.dtype) -> bool:
    """A dtype whose values are real numbers (bool, integer, float; not complex, time, text or object)."""
    return dtype.kind in "biuf" and dtype.fields is None


def _is_vector(shape: tuple[int, ...]) -> bool:
    return math.prod(shape) >= 2 and sum(d > 1 for d in shape) == 1


def _wanted(columns: Sequence[str] | None) -> list[str] | None:
    return None if columns is None else list(dict.fromkeys([*columns, *TIME_NAMES, "fs"]))


def _fs(name: str, value: np.ndarray) -> float:
    return check_fs(f"{name}, variable 'fs'", float(value.reshape(-1)[0]), "the file's fs")


def _choose(name: str, found: dict[str, tuple[tuple[int, ...], bool, str]], columns: Sequence[str] | None
            ) -> list[str]:
    """Names to load, from ``found``: array name → (shape, is real numeric, description for messages)."""
    if "fs" in found:
        shape, numeric, what = found["fs"]
        if not (numeric and math.prod(shape) == 1):
            raise InputError(f"{name}, variable 'fs'", f"must be a real number (the sampling rate in Hz), got {what}")
    channels = [k for k, (shape, numeric, _) in found.items() if k != "fs" and numeric and _is_vector(shape)]
    if columns is None:
        return channels + (["fs"] if "fs" in found else [])
    out = []
    for c in [*dict.fromkeys(columns), *(c for c in TIME_NAMES if c in found)]:
        if c in channels:
            out.append(c)
        elif c in found:
            raise InputError(column_field(name, c), f"not a numeric vector ({found[c][2]})")
        else:
            raise InputError(column_field(name, c), f"no such channel; the file has {names_text(channels)}")
    return out + (["fs"] if "fs" in found else [])


def _columns(name: str, arrays: dict[str, np.ndarray]) -> Columns:
    fs = _fs(name, arrays.pop("fs")) if "fs" in arrays else None
    return Columns(cols={k: np.asarray(v, dtype=float).reshape(-1) for k, v in arrays.items()}, fs_file=fs)


# --------------------------------------------------------------------------------------------------
# NPZ
# --------------------------------------------------------------------------------------------------
def _check_directory(path: Path, size: int) -> None:
    """Refuse, from its end record, a ZIP whose directory is too large to parse (more than MAX_COLUMNS members)."""
    with open(path, "rb") as f:
        f.seek(max(0, size - 22 - 65535))
        tail = f.read()
    at = tail.rfind(_EOCD)
    if at < 0 or len(tail) - at < 22:
        raise InputError(path.name, "not a readable NPZ file: no ZIP end record (is it a .npz?)")
    entries, cd_size = struct.unpack("<HI", tail[at + 10:at + 16])
    if entries == 0xFFFF or entries > MAX_COLUMNS:
        raise InputError(path.name, f"the NPZ holds {'more than 65,535' if entries == 0xFFFF else f'{entries:,}'} "
                                    f"arrays; at most {MAX_COLUMNS} are read")
    if cd_size > _MAX_DIRECTORY:
        raise InputError(path.name, f"the NPZ's ZIP directory declares {cd_size:,} bytes; at most "
                                    f"{_MAX_DIRECTORY // 2**20} MiB are read")


def _npy_header(zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> tuple[tuple[int, ...], np.dtype, int]:
    with zf.open(info) as f:
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(f)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            raise ValueError(f".npy format version {version[0]}.{version[1]} is not read")
        return tuple(shape), dtype, f.tell()


def read_npz(path: Path, columns: Sequence[str] | None, limits: Limits, size: int) -> Columns:
    """The arrays ``columns`` (all channels if None) of an NPZ record, read without pickles (module docstring)."""
    _check_directory(path, size)
    try:
        zf = zipfile.ZipFile(path)
    except Exception as e:  # noqa: BLE001 - zipfile raises assorted errors on broken archives
        raise InputError(path.name, f"not a readable NPZ file: {why(e)}") from None
    with zf:
        members = {i.filename[:-4]: i for i in zf.infolist() if i.filename.endswith(".npy")}
        wanted = _wanted(columns)
        found, headers = {}, {}
        for key, info in members.items():
            if wanted is not None and key not in wanted:
                continue
            try:
                shape, dtype, start = _npy_header(zf, info)
            except Exception as e:  # noqa: BLE001 - zipfile and numpy raise assorted errors on broken members
                raise InputError(column_field(path.name, key), f"not a readable array: {why(e)}") from None
            n = math.prod(shape)
            if info.file_size < start + n * dtype.itemsize:
                raise InputError(column_field(path.name, key), f"its header declares {n:,} values of {dtype.itemsize} "
                                                               f"bytes but the member holds {info.file_size:,} bytes")
            found[key] = (shape, is_channel_dtype(dtype), f"dtype {dtype}, shape {shape}")
            headers[key] = n
        load = _choose(path.name, found, columns)
        check_count(path.name, {k: headers[k] for k in load}, limits)
        arrays = {}
        for key in load:
            try:
                with zf.open(members[key]) as f:
                    arrays[key] = np.lib.format.read_array(io.BufferedReader(f), allow_pickle=False)
            except Exception as e:  # noqa: BLE001
                raise InputError(column_field(path.name, key), f"not a readable array: {why(e)}") from None
    return _columns(path.name, arrays)


# --------------------------------------------------------------------------------------------------
# MAT
# --------------------------------------------------------------------------------------------------
def read_mat(path: Path, columns: Sequence[str] | None, limits: Limits, size: int) -> Columns:
    """The variables ``columns`` (all channels if None) of a MATLAB v4–v7 record (module docstring)."""
    from scipy.io import loadmat

    catalog: list[MatVar] = mat_catalog(path, size)
    wanted = _wanted(columns)
    found = {v.name: (v.shape, v.numeric, v.description) for v in catalog if wanted is None or v.name in wanted}
    load = _choose(path.name, found, columns)
    check_count(path.name, {k: math.prod(found[k][0]) for k in load}, limits)
    if not load:
        return Columns(cols={})
    try:
        mat = loadmat(path, variable_names=load)
    except Exception as e:  # noqa: BLE001 - scipy.io raises assorted errors on broken files
        raise InputError(path.name, f"not a readable MATLAB file: {why(e)}") from None
    arrays = {k: np.asarray(mat[k]) for k in load if k in mat}
    for k, a in arrays.items():
        if not is_channel_dtype(a.dtype):
            raise InputError(column_field(path.name, k), f"not a numeric vector (dtype {a.dtype})")
    return _columns(path.name, arrays)
