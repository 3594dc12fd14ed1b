"""WAV records: the RIFF chunks are walked and checked, then the samples read through a memory map.

The layout is that of the RIFF/WAVE specification (IBM and Microsoft, *Multimedia Programming Interface and Data
Specifications 1.0*, 1991; ``WAVE_FORMAT_EXTENSIBLE`` for the sub-format tag): a ``RIFF`` (little-endian) or
``RIFX`` (big-endian) header, then chunks of a 4-byte id, a 4-byte size and the data, padded to an even length.

The header is checked against the file before any sample is read: a ``fmt `` chunk of PCM (8, 16, 24, 32 or
64 bits) or IEEE float (32, 64 bits) with ``block align = channels × bytes per sample``, and a ``data`` chunk
that lies inside the file and holds whole sample frames — a truncated file, an empty data chunk or a partial
frame is refused, not read short. Channels are ``ch0``, ``ch1``, …; integer PCM is scaled to full scale ±1
(``uint8`` centred and divided by 128, signed ``b``-bit by 2^(b−1)), float samples are kept as they are.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .common import MAX_COLUMNS, Columns, Limits, check_count, check_fs, column_field, names_text

__all__ = ["read_wav", "WavLayout", "wav_layout"]

_PCM, _FLOAT, _EXTENSIBLE = 1, 3, 0xFFFE
_MAX_CHUNKS = 1000          # chunks before the data chunk (LIST, fact, …)


@dataclass(frozen=True)
class WavLayout:
    """What a WAV header declares (checked against the file by :func:`wav_layout`)."""

    channels: int
    rate: int
    bits: int
    is_float: bool
    big_endian: bool
    data_offset: int
    frames: int


def _refuse(path: Path, text: str) -> InputError:
    return InputError(path.name, f"not a readable WAV file: {text}")


def _fmt(path: Path, body: bytes, end: str) -> tuple[int, int, int, int, int]:
    if len(body) < 16:
        raise _refuse(path, f"the fmt chunk holds {len(body)} bytes, at least 16 are needed")
    tag, channels, rate, _, align, bits = struct.unpack(end + "HHIIHH", body[:16])
    if tag == _EXTENSIBLE:
        if len(body) < 26:
            raise _refuse(path, "the extensible fmt chunk is too short for its sub-format")
        tag = struct.unpack(end + "H", body[24:26])[0]
    return tag, channels, rate, align, bits


def wav_layout(path: Path, size: int) -> WavLayout:
    """Walk the RIFF chunks of ``path`` (``size`` bytes) and check the header (module docstring)."""
    with open(path, "rb") as f:
        head = f.read(12)
        if len(head) < 12 or head[:4] not in (b"RIFF", b"RIFX") or head[8:12] != b"WAVE":
            raise _refuse(path, "it does not start with a RIFF/WAVE header")
        end = "<" if head[:4] == b"RIFF" else ">"
        fmt = None
        pos = 12
        for _ in range(_MAX_CHUNKS):
            tag = f.read(8)
            if len(tag) < 8:
                raise _refuse(path, "no data chunk" if fmt is not None else "no fmt chunk")
            cid, n = tag[:4], struct.unpack(end + "I", tag[4:])[0]
            body = pos + 8
            if cid == b"fmt ":
                if n > 4096:
                    raise _refuse(path, f"the fmt chunk declares {n} bytes")
                raw = f.read(n)
                if len(raw) < n:
                    raise _refuse(path, "the file ends inside the fmt chunk")
                fmt = _fmt(path, raw, end)
            elif cid == b"data":
                if fmt is None:
                    raise _refuse(path, "the data chunk comes before the fmt chunk")
                return _layout(path, fmt, end, body, n, size)
            pos = body + n + (n & 1)                # chunks are padded to an even length
            f.seek(pos)
        raise _refuse(path, f"more than {_MAX_CHUNKS} chunks before the data chunk")


def _layout(path: Path, fmt: tuple[int, int, int, int, int], end: str, offset: int, n: int, size: int) -> WavLayout:
    tag, channels, rate, align, bits = fmt
    if tag not in (_PCM, _FLOAT):
        raise _refuse(path, f"format tag {tag:#06x}: only PCM (1) and IEEE float (3) samples are read")
    allowed = (8, 16, 24, 32, 64) if tag == _PCM else (32, 64)
    if bits not in allowed:
        raise _refuse(path, f"{bits}-bit {'PCM' if tag == _PCM else 'float'} samples; {allowed} bits are read")
    if not 1 <= channels <= MAX_COLUMNS:
        raise _refuse(path, f"{channels} channels; 1 to {MAX_COLUMNS} are read")
    if align != channels * bits // 8:
        raise _refuse(path, f"the block align is {align} bytes, but {channels} channel(s) of {bits} bits need "
                            f"{channels * bits // 8}")
    check_fs(path.name, rate, "the WAV header's sampling rate")
    if n > size - offset:
        raise _refuse(path, f"the data chunk declares {n:,} bytes but only {max(0, size - offset):,} follow its "
                            "header: the file is truncated")
    if n == 0:
        raise _refuse(path, "the data chunk is empty: no samples")
    if n % align:
        raise _refuse(path, f"the data chunk ({n:,} bytes) ends inside a sample frame of {align} bytes: the file is "
                            "truncated or its header is wrong")
    return WavLayout(channels=channels, rate=rate, bits=bits, is_float=tag == _FLOAT, big_endian=end == ">",
                     data_offset=offset, frames=n // align)


def _channel(path: Path, lay: WavLayout, j: int) -> np.ndarray:
    """Channel ``j`` as float, scaled (module docstring), read through a memory map."""
    nbytes = lay.bits // 8
    order = ">" if lay.big_endian else "<"
    if lay.bits == 24:
        raw = np.memmap(path, dtype=np.uint8, mode="r", offset=lay.data_offset, shape=(lay.frames, lay.channels, 3))
        b = raw[:, j, :].astype(np.int32)
        lo, mid, hi = (b[:, 2], b[:, 1], b[:, 0]) if lay.big_endian else (b[:, 0], b[:, 1], b[:, 2])
        v = (lo | (mid << 8) | (hi << 16)).astype(np.int32)
        v = np.where(v >= 1 << 23, v - (1 << 24), v)
        return v / float(1 << 23)
    kind = "f" if lay.is_float else ("u" if lay.bits == 8 else "i")
    data = np.memmap(path, dtype=np.dtype(f"{order}{kind}{nbytes}"), mode="r", offset=lay.data_offset,
                     shape=(lay.frames, lay.channels))
    col = np.asarray(data[:, j], dtype=float)
    if lay.is_float:
        return col
    if lay.bits == 8:
        return (col - 128.0) / 128.0
    return col / float(2 ** (lay.bits - 1))


def read_wav(path: Path, columns: Sequence[str] | None, limits: Limits, size: int) -> Columns:
    """The channels ``columns`` (all if None) of a WAV record (module docstring)."""
    lay = wav_layout(path, size)
    names = [f"ch{j}" for j in range(lay.channels)]
    want = names if columns is None else list(dict.fromkeys(columns))
    missing = [c for c in want if c not in names]
    if missing:
        raise InputError(column_field(path.name, missing[0]), f"no such channel; the file has {names_text(names)}")
    check_count(path.name, {c: lay.frames for c in want}, limits)
    return Columns(cols={c: _channel(path, lay, names.index(c)) for c in want}, fs_file=float(lay.rate))
