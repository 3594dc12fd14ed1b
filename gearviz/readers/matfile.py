"""The variables a MATLAB file declares (v4 and v5/v7 level-5 format), read from its headers alone.

:func:`mat_catalog` walks the file's top-level elements (the MAT-File Format reference, MathWorks: a level-5
element is an 8-byte tag — data type, byte count — then its data, padded to 8 bytes; ``miCOMPRESSED`` holds a
zlib stream of one ``miMATRIX``; a level-4 matrix is a 20-byte header — type, rows, columns, imaginary flag,
name length — then its name and data). For every variable it checks that the element lies inside the file and,
for a numeric array, that its data element declares exactly ``prod(dims) × item size`` bytes, decompressing
only the first bytes of a compressed element. So a file that declares more than it holds, or whose
compressed data would inflate beyond its declared dimensions, is refused before ``scipy.io.loadmat`` reads it.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from .common import MAX_COLUMNS, why

__all__ = ["MatVar", "mat_catalog"]

_MI_MATRIX, _MI_COMPRESSED = 14, 15
# level-5 data types: item size [bytes]
_MI_SIZE = {1: 1, 2: 1, 3: 2, 4: 2, 5: 4, 6: 4, 7: 4, 9: 8, 12: 8, 13: 8, 16: 1, 17: 2, 18: 4}
# level-5 array classes: name; the numeric ones are 6 (double) to 15 (uint64)
_CLASS = {1: "cell", 2: "struct", 3: "object", 4: "char", 5: "sparse", 6: "double", 7: "single", 8: "int8",
          9: "uint8", 10: "int16", 11: "uint16", 12: "int32", 13: "uint32", 14: "int64", 15: "uint64",
          16: "function", 17: "opaque"}
_HEADER_BYTES = 64 * 1024       # the most of a variable's header read (flags, dimensions, name, data tag)
_V4_SIZE = {0: 8, 1: 4, 2: 4, 3: 2, 4: 2, 5: 1}


@dataclass(frozen=True)
class MatVar:
    """One variable as its header declares it."""

    name: str
    shape: tuple[int, ...]
    numeric: bool
    description: str


def _refuse(path: Path, text: str) -> InputError:
    return InputError(path.name, f"not a readable MATLAB file: {text}")


def _tag(path: Path, b: bytes, at: int, end: str) -> tuple[int, int, int, int]:
    """(data type, byte count, data offset, next offset) of the sub-element at ``at`` of ``b``."""
    if at + 8 > len(b):
        raise _refuse(path, f"a variable header longer than {_HEADER_BYTES // 1024} KiB or cut short")
    first, second = struct.unpack(end + "II", b[at:at + 8])
    if first >> 16:                         # small data element: count in the upper half, data in 4 bytes
        return first & 0xFFFF, first >> 16, at + 4, at + 8
    return first, second, at + 8, at + 8 + second + (-second % 8)


def _matrix(path: Path, b: bytes, end: str, declared: int) -> MatVar:
    """A variable from the start ``b`` of its ``miMATRIX`` data (``declared`` bytes in all)."""
    t, n, at, nxt = _tag(path, b, 0, end)
    if t != 6 or n < 8:
        raise _refuse(path, "a variable without its array flags")
    flags = struct.unpack(end + "I", b[at:at + 4])[0]
    cls, cplx, logical = flags & 0xFF, bool(flags & 0x800), bool(flags & 0x200)
    t, n, at, nxt = _tag(path, b, nxt, end)
    if t != 5 or n % 4 or at + n > len(b):
        raise _refuse(path, "a variable whose dimensions cannot be read")
    shape = struct.unpack(end + f"{n // 4}i", b[at:at + n])
    if any(d < 0 for d in shape):
        raise _refuse(path, f"a variable of negative dimensions {shape}")
    t, n, at, nxt = _tag(path, b, nxt, end)
    name = b[at:at + n].decode("latin-1") if t == 1 and at + n <= len(b) else "?"
    kind = "logical" if logical else _CLASS.get(cls, f"class {cls}")
    what = f"class {kind}{' complex' if cplx else ''}, shape {shape}"
    numeric = 6 <= cls <= 15 and not cplx
    if numeric and nxt < declared:
        t, n, _, _ = _tag(path, b, nxt, end)
        count = math.prod(shape)
        if t not in _MI_SIZE or n != count * _MI_SIZE[t]:
            raise _refuse(path, f"variable {name[:60]!r} declares {n:,} bytes of data for {count:,} values "
                                f"of type {t}")
    return MatVar(name=name, shape=tuple(shape), numeric=numeric, description=what)


def _catalog5(path: Path, size: int, head: bytes) -> list[MatVar]:
    end = "<" if head[126:128] == b"IM" else ">"
    out: list[MatVar] = []
    pos = 128
    with open(path, "rb") as f:
        elements = 0
        while pos + 8 <= size:
            elements += 1
            if elements > MAX_COLUMNS:          # empty elements too: each costs a pass
                raise InputError(path.name, f"more than {MAX_COLUMNS} variables; at most {MAX_COLUMNS} are read")
            f.seek(pos)
            t, n = struct.unpack(end + "II", f.read(8))
            body = pos + 8
            if n > size - body:
                raise _refuse(path, f"the element at byte {pos:,} declares {n:,} bytes but {size - body:,} follow: "
                                    "the file is truncated")
            raw = f.read(min(n, _HEADER_BYTES))
            if t == _MI_COMPRESSED:
                try:
                    inner = zlib.decompressobj().decompress(raw, _HEADER_BYTES)
                except zlib.error as e:
                    raise _refuse(path, f"the compressed element at byte {pos:,}: {why(e)}") from None
                if len(inner) < 8:
                    raise _refuse(path, f"the compressed element at byte {pos:,} is empty or cut short")
                t2, n2 = struct.unpack(end + "II", inner[:8])
                if t2 != _MI_MATRIX:
                    raise _refuse(path, f"the compressed element at byte {pos:,} does not hold a matrix")
                out.append(_matrix(path, inner[8:], end, n2))
                pos = body + n
            elif t == _MI_MATRIX:
                if n:
                    out.append(_matrix(path, raw, end, n))
                pos = body + n + (-n % 8)
            else:
                raise _refuse(path, f"the element at byte {pos:,} is of type {t}, not a variable")
    return out


def _catalog4(path: Path, size: int) -> list[MatVar]:
    out: list[MatVar] = []
    pos = 0
    with open(path, "rb") as f:
        first = struct.unpack("<i", f.read(4).ljust(4, b"\0"))[0]
        end = "<" if 0 <= first <= 5000 else ">"     # once, from the first type, as scipy.io.loadmat does
        while pos < size:
            if len(out) >= MAX_COLUMNS:
                raise InputError(path.name, f"more than {MAX_COLUMNS} variables; at most {MAX_COLUMNS} are read")
            f.seek(pos)
            head = f.read(20)
            if len(head) < 20:
                raise _refuse(path, f"the file ends inside the header of the matrix at byte {pos:,}: it is truncated")
            mopt, rows, cols, imag, namlen = struct.unpack(end + "5i", head)
            m, o, p, t = mopt // 1000, mopt // 100 % 10, mopt // 10 % 10, mopt % 10
            if not (0 <= mopt < 5000 and m in (0, 1) and o == 0 and p in _V4_SIZE and t in (0, 1, 2)):
                raise _refuse(path, f"the matrix at byte {pos:,} has an unknown type {mopt}")
            if rows < 0 or cols < 0 or not 0 < namlen <= 4096:
                raise _refuse(path, f"the matrix at byte {pos:,} declares {rows} × {cols} values, a name of {namlen}")
            n = rows * cols * (2 if imag else 1) * _V4_SIZE[p]
            if pos + 20 + namlen + n > size:
                raise _refuse(path, f"the matrix at byte {pos:,} declares {n:,} bytes of data but the file ends "
                                    "before: it is truncated")
            name = f.read(namlen).rstrip(b"\x00").decode("latin-1")
            numeric = t == 0 and not imag
            out.append(MatVar(name=name, shape=(rows, cols), numeric=numeric,
                              description=f"{'text' if t == 1 else 'sparse' if t == 2 else 'numeric'}"
                                          f"{' complex' if imag else ''}, shape {(rows, cols)}"))
            pos += 20 + namlen + n
    return out


def mat_catalog(path: Path, size: int) -> list[MatVar]:
    """The variables of a MATLAB v4 or v5–v7 file, checked against the file (module docstring); v7.3 (HDF5)
    files are refused with how to save a readable one."""
    with open(path, "rb") as f:
        head = f.read(128)
    if 0 in head[:4]:                   # as scipy.io.loadmat tells them apart: a level-4 type has zero bytes
        return _catalog4(path, size)
    if len(head) == 128 and head[126:128] in (b"IM", b"MI"):
        version = struct.unpack(("<" if head[126:128] == b"IM" else ">") + "H", head[124:126])[0]
        if version == 0x0200:
            raise InputError(path.name, "MATLAB v7.3 (HDF5) files are not read: save with save(..., '-v7')")
        if version != 0x0100:
            raise _refuse(path, f"unknown level-5 version {version:#06x}")
        return _catalog5(path, size, head)
    raise _refuse(path, "neither a level-5 (v5–v7) nor a level-4 header")
