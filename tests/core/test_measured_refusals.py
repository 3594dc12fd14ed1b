"""What `gearviz features` and `gearviz.measured.read_record` refuse: hostile files, built here in tmp_path.

Every case is a file (CSV, WAV, MAT, NPZ) or a flag that once gave a traceback, a hang, a memory blow-up or a result
that was silently wrong. Each must now give an :class:`InputError` whose field and message name what is wrong (the
file, the column, the row and the file's line), quickly; the files that declare large arrays are refused from their
headers, which the ``tracemalloc`` peak and the wall time show. The good files beside them are read back against an
independent reading (numpy, scipy.io) so that the checks do not refuse what is right.
"""

from __future__ import annotations

import io
import math
import struct
import time
import tracemalloc
import zipfile
import zlib
from argparse import Namespace
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from scipy.io import wavfile

from gearviz.errors import InputError
from gearviz.features import FEATURE_NAMES
from gearviz.measured import FS_RANGE, MAX_ABS_VALUE, MAX_COLUMNS, check_variation, read_record
from gearviz.measured_cli import MODEL_LINES, _add_features, at_model_length, run_features
from gearviz.ordertrack import analyse, record_features

FS = 20e3
F0 = 25.0


def _refused(path: Path, *words: str, channels=None, fs=None, **limits) -> InputError:
    with pytest.raises(InputError) as e:
        read_record(path, channels, fs, **limits)
    msg = str(e.value)
    for w in words:
        assert w in msg, msg
    return e.value


def _quick(fn, seconds: float = 1.0, megabytes: float = 16.0):
    """Run ``fn``; assert it took under ``seconds`` and allocated (tracemalloc peak) under ``megabytes``."""
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        out = fn()
    finally:
        dt = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert dt < seconds, f"took {dt:.2f} s"
    assert peak < megabytes * 2**20, f"allocated {peak / 2**20:.1f} MiB"
    return out


def _record(revs: float = 6.5) -> dict[str, np.ndarray]:
    t = np.arange(int(revs / F0 * FS)) / FS
    th = 2 * math.pi * F0 * t
    vib = np.cos(19 * th) + 0.3 * np.cos(20 * th) + 0.1 * np.sin(57 * th)
    tach = 5.0 * (np.mod(th, 2 * math.pi) < 0.4)
    tach = np.convolve(tach, np.ones(3) / 3, mode="same")
    return {"t": t, "vib": vib, "tach": tach}


def _lines(d: dict, cols=("t", "tach", "vib")) -> list[str]:
    return [",".join(cols)] + [",".join(f"{d[c][i]:.17g}" for c in cols) for i in range(d["t"].size)]


def _write(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines) + "\n")
    return path


# --------------------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("line, words", [
    ("0.001,5,1,234.5", ["row 20 (line 21)", "4 fields, but the header has 3"]),   # extra field: was vib = 1
    ("0.001,5", ["row 20 (line 21)", "2 fields"]),
    ('0.001,5,"1.5', ["row 20 (line 21)", "quote that does not close"]),
    ("0.001,5," + "1" * 131072, ["row 20 (line 21)", "longer than 64 KiB"]),
    ("0.001,5,1_000", ["column 'vib'", "row 20 (line 21)", "'1_000'", "underscores are not accepted"]),
    ('0.001,5,"1.5"x', ["row 20 (line 21)", "quote"]),
    ("0.001,5,1.2.3", ["column 'vib'", "row 20 (line 21)", "'1.2.3' is not a number"]),
    ("0.001,5,", ["column 'vib'", "row 20 (line 21)", "empty"]),
    ("0.001,5,1.797e308", ["column 'vib'", "row 20 (line 21)", "beyond ±1e+30"]),
    ("0.001,5,nan", ["column 'vib'", "row 20 (line 21)", "NaN and inf are refused"]),
])
def test_csv_bad_row_is_named_by_row_and_line(tmp_path: Path, line: str, words: list) -> None:
    lines = _lines(_record())
    lines[20] = line
    _refused(_write(tmp_path / "r.csv", lines), "r.csv", *words, channels=["vib", "tach"])


def test_csv_quoted_numbers_are_read_as_numbers(tmp_path: Path) -> None:
    d = _record()
    lines = _lines(d)
    lines[5] = ",".join(f'"{v}"' for v in lines[5].split(","))
    lines[6] = lines[6] + ""
    rec = read_record(_write(tmp_path / "q.csv", lines), ["vib", "tach"])
    np.testing.assert_array_equal(rec.channels["vib"], d["vib"])
    # a quoted cell of an unused column may hold the separator
    lines = [line + ",x" for line in _lines(d, ("t", "vib", "tach"))]
    lines[0] = "t,vib,tach,note"
    lines[3] = lines[3][:-1] + '"a, b"'
    np.testing.assert_array_equal(read_record(_write(tmp_path / "n.csv", lines), ["vib"]).channels["vib"], d["vib"])


def test_csv_without_header_is_refused_not_short_of_a_row(tmp_path: Path) -> None:
    lines = _lines(_record())[1:]
    _refused(_write(tmp_path / "h.csv", lines), "h.csv", "header of column names", "is a number", fs=FS)


def test_csv_blank_lines_are_skipped_and_messages_name_the_files_line(tmp_path: Path) -> None:
    d = _record()
    lines = _lines(d)
    lines[30] = "0.5,1,abc"
    with_blanks = lines[:10] + ["", "  "] + lines[10:] + [""]
    e = _refused(_write(tmp_path / "b.csv", with_blanks), channels=["vib", "tach"])
    assert e.message.startswith("row 30 (line 33)"), e.message
    ok = _lines(d)
    ok = ok[:10] + [""] + ok[10:200] + ["", ""] + ok[200:] + [""]
    rec = read_record(_write(tmp_path / "ok.csv", ok), ["vib", "tach"])
    np.testing.assert_array_equal(rec.channels["vib"], d["vib"])
    assert rec.where(8) == "row 9 (line 10)" and rec.where(9) == "row 10 (line 12)"
    assert rec.where(198) == "row 199 (line 201)" and rec.where(199) == "row 200 (line 204)"
    assert rec.where(200) == "row 201 (line 205)"
    # Windows line ends written through a text-mode file: every other line blank
    (tmp_path / "w.csv").write_bytes(("\r\r\n".join(_lines(d)) + "\r\r\n").encode())
    np.testing.assert_array_equal(read_record(tmp_path / "w.csv", ["vib"]).channels["vib"], d["vib"])


@pytest.mark.parametrize("end", ["\n", "\r\n", "\r"])
def test_csv_line_ends(tmp_path: Path, end: str) -> None:
    d = _record()
    lines = _lines(d)
    (tmp_path / "e.csv").write_bytes((end.join(lines) + end).encode())
    np.testing.assert_array_equal(read_record(tmp_path / "e.csv", ["vib"]).channels["vib"], d["vib"])
    lines[40] = "0.1,1,abc"
    (tmp_path / "b.csv").write_bytes((end.join(lines) + end).encode())
    _refused(tmp_path / "b.csv", "column 'vib'", "row 40 (line 41)", "'abc' is not a number")


def test_csv_time_scaled_out_of_the_physical_range(tmp_path: Path) -> None:
    d = _record()
    for scale, words in ((1e-200, ["column 't'", "outside the allowed range [1, 1e+08] Hz"]),
                         (1e200, ["column 't'", "beyond ±1e+30"]), (1e-6, ["outside the allowed range"]),
                         (1e5, ["outside the allowed range"])):
        _refused(_write(tmp_path / "s.csv", _lines({**d, "t": d["t"] * scale})), "s.csv", *words)
    assert read_record(_write(tmp_path / "ok.csv", _lines({**d, "t": d["t"] * 1e-3}))).fs == pytest.approx(FS * 1e3)


@pytest.mark.parametrize("fs", [1e308, 1e-300, 0.5, 2e8, math.inf, math.nan, -1.0])
def test_given_fs_outside_the_range(tmp_path: Path, fs: float) -> None:
    d = _record()
    p = _write(tmp_path / "r.csv", _lines(d, ("vib", "tach")))
    e = _refused(p, "[1, 1e+08]", fs=fs)
    assert e.field == "fs"


def test_csv_header_of_many_columns_is_refused_fast(tmp_path: Path) -> None:
    (tmp_path / "wide.csv").write_text(",".join(f"c{i}" for i in range(5000)) + "\n" + ",".join(["1"] * 5000) + "\n")
    _quick(lambda: _refused(tmp_path / "wide.csv", f"more than the limit of {MAX_COLUMNS}"), 0.5)
    (tmp_path / "long.csv").write_text(",".join(f"c{i}" for i in range(100000)) + "\n1\n")
    _quick(lambda: _refused(tmp_path / "long.csv", "longer than 64 KiB"), 0.5)
    dup = ",".join(f"c{i}" for i in range(MAX_COLUMNS - 1)) + ",c7"
    (tmp_path / "dup.csv").write_text(dup + "\n")
    _quick(lambda: _refused(tmp_path / "dup.csv", "'c7' appears twice"), 0.5)


def test_csv_memory_is_that_of_the_rows_read_not_of_the_row_limit(tmp_path: Path) -> None:
    """64 columns × 500 rows: the reading allocates about the data (once 16 Mi rows × 64 columns were reserved)."""
    cols = [f"c{i}" for i in range(63)]
    rows = ["t," + ",".join(cols)] + [f"{i / FS}," + ",".join(["0.5"] * 63) for i in range(500)]
    rec = _quick(lambda: read_record(_write(tmp_path / "w.csv", rows)), 2.0, 8.0)
    assert len(rec.channels) == 63 and rec.n == 500


def test_csv_row_limit_and_blank_line_flood_are_refused_fast(tmp_path: Path) -> None:
    d = _record()
    p = _write(tmp_path / "r.csv", _lines(d))
    _refused(p, "more than the limit of 1000 rows", max_samples=1000)
    (tmp_path / "blank.csv").write_bytes(b"t,vib\n" + b"\n" * (8 * 2**20))
    _quick(lambda: _refused(tmp_path / "blank.csv", "lines or more", max_samples=2**20), 1.0)
    _refused(tmp_path / "blank.csv", "needs at least 4 samples", max_samples=2**23)


def test_csv_values_budget(tmp_path: Path) -> None:
    p = _write(tmp_path / "r.csv", _lines(_record()))
    _refused(p, "values in all, more than the limit of 3000", max_values=3000)


# --------------------------------------------------------------------------------------------------
# WAV
# --------------------------------------------------------------------------------------------------
def _wav(channels: int, rate: int, bits: int, data: bytes, *, align: int | None = None, declared: int | None = None,
         tag: int = 1, extra: bytes = b"") -> bytes:
    align = channels * bits // 8 if align is None else align
    fmt = struct.pack("<HHIIHH", tag, channels, rate, rate * align, align, bits)
    size = len(data) if declared is None else declared
    body = b"WAVE" + b"fmt " + struct.pack("<I", 16) + fmt + extra + b"data" + struct.pack("<I", size) + data
    return b"RIFF" + struct.pack("<I", len(body)) + body


_PCM16 = (np.sin(np.arange(1000) / 10) * 20000).astype("<i2").tobytes()


@pytest.mark.parametrize("data, kw, words", [
    (b"", {}, ["data chunk is empty"]),
    (_PCM16[:1000], {"declared": 2000}, ["declares 2,000 bytes but only 1,000 follow", "truncated"]),
    (_PCM16[:999], {}, ["ends inside a sample frame of 2 bytes"]),
    (_PCM16, {"align": 65535}, ["block align is 65535 bytes"]),
    (_PCM16, {"tag": 2}, ["format tag 0x0002"]),
    (_PCM16, {"declared": 0xFFFFFFFF}, ["truncated"]),
])
def test_wav_bad_data_chunk(tmp_path: Path, data: bytes, kw: dict, words: list) -> None:
    (tmp_path / "w.wav").write_bytes(_wav(1, 8000, 16, data, **kw))
    _refused(tmp_path / "w.wav", "w.wav", "not a readable WAV file", *words)


def test_wav_24_bit_partial_frame_and_other_headers(tmp_path: Path) -> None:
    (tmp_path / "p.wav").write_bytes(_wav(2, 8000, 24, bytes(6 * 100 + 4)))
    _refused(tmp_path / "p.wav", "ends inside a sample frame of 6 bytes")
    (tmp_path / "r.wav").write_bytes(_wav(1, 0, 16, _PCM16))
    _refused(tmp_path / "r.wav", "sampling rate is 0 Hz")
    (tmp_path / "b.wav").write_bytes(_wav(1, 8000, 12, _PCM16))
    _refused(tmp_path / "b.wav", "12-bit PCM")
    chunks = b"".join(b"LIST" + struct.pack("<I", 0) for _ in range(2000))
    (tmp_path / "c.wav").write_bytes(_wav(1, 8000, 16, _PCM16, extra=chunks))
    _quick(lambda: _refused(tmp_path / "c.wav", "more than 1000 chunks"), 0.5)
    (tmp_path / "n.wav").write_bytes(b"RIFF\x10\x00\x00\x00WAVEdata\x04\x00\x00\x00abcd")
    _refused(tmp_path / "n.wav", "data chunk comes before the fmt chunk")


@pytest.mark.parametrize("bits", [8, 16, 24, 32])
def test_wav_pcm_is_read_at_full_scale(tmp_path: Path, bits: int) -> None:
    x = np.sin(np.arange(2000) / 7.0) * 0.9
    if bits == 24:
        v = np.round(x * 2**23).astype(np.int32)
        raw = np.stack([v & 255, (v >> 8) & 255, (v >> 16) & 255], axis=1).astype(np.uint8).tobytes()
        (tmp_path / "x.wav").write_bytes(_wav(1, 8000, 24, raw))
        _, ref = wavfile.read(tmp_path / "x.wav")        # scipy: 24-bit left-justified in int32
        expected = ref / 2.0**31
    else:
        dtype = {8: np.uint8, 16: np.int16, 32: np.int32}[bits]
        v = np.round(x * 2 ** (bits - 1) + (128 if bits == 8 else 0)).astype(dtype)
        wavfile.write(tmp_path / "x.wav", 8000, np.column_stack([v, v]))
        expected = (v.astype(float) - (128 if bits == 8 else 0)) / 2 ** (bits - 1)
    rec = read_record(tmp_path / "x.wav")
    np.testing.assert_array_equal(rec.channels["ch0"], expected)
    assert rec.fs == 8000 and np.max(np.abs(rec.channels["ch0"] - x)) < 2.0 ** (1 - bits)


# --------------------------------------------------------------------------------------------------
# NPZ
# --------------------------------------------------------------------------------------------------
def _npz_bomb(path: Path, members: dict[str, tuple[int, str]]) -> Path:
    """Compressed members of zeros (``name → (values, dtype)``), written in pieces: small files, large arrays."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, (n, dtype) in members.items():
            with zf.open(name + ".npy", "w", force_zip64=True) as f:
                np.lib.format.write_array_header_1_0(f, {"descr": np.dtype(dtype).str, "fortran_order": False,
                                                         "shape": (n,)})
                block = bytes(2**20)
                left = n * np.dtype(dtype).itemsize
                while left > 0:
                    f.write(block[:min(left, len(block))])
                    left -= len(block)
    return path


def test_npz_compressed_bomb_is_refused_from_the_headers(tmp_path: Path) -> None:
    # 3 members of 1.5 Mi float64 each (36 MiB inflated, a few hundred KiB on disk), against a 4 Mi-value budget
    p = _npz_bomb(tmp_path / "bomb.npz", {"t": (1536 * 1024, "<f8"), "vib": (1536 * 1024, "<f8"),
                                          "tach": (1536 * 1024, "<f8")})
    assert p.stat().st_size < 2**20
    _quick(lambda: _refused(p, "values in all, more than the limit of 4194304", max_values=4 * 2**20), 0.5, 2.0)
    _quick(lambda: _refused(p, "column 'vib'", "more than the limit of 1000000 samples", channels=["vib"],
                            max_samples=10**6), 0.5, 2.0)
    # an itemsize the count alone does not show: int8 members are loaded as float64 (8 bytes a value)
    q = _npz_bomb(tmp_path / "int8.npz", {"a": (3 * 2**20, "|i1"), "b": (3 * 2**20, "|i1")})
    _quick(lambda: _refused(q, "values in all", max_values=4 * 2**20), 0.5, 2.0)


def test_npz_declared_shape_beyond_the_member_is_refused(tmp_path: Path) -> None:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": (2**40,)})
    with zipfile.ZipFile(tmp_path / "h.npz", "w") as zf:
        zf.writestr("vib.npy", buf.getvalue() + bytes(64))
    _quick(lambda: _refused(tmp_path / "h.npz", "column 'vib'", "declares 1,099,511,627,776 values", fs=FS), 0.5, 2.0)


def test_npz_unsupported_zip_version_and_compression(tmp_path: Path) -> None:
    np.savez(tmp_path / "ok.npz", vib=np.sin(np.arange(100.0)), fs=1000.0)
    raw = bytearray((tmp_path / "ok.npz").read_bytes())
    for sig, method_at, version_at in ((b"PK\x03\x04", 8, 4), (b"PK\x01\x02", 10, 6)):
        i = raw.find(sig)
        while i >= 0:
            raw[i + method_at:i + method_at + 2] = struct.pack("<H", 99)
            raw[i + version_at:i + version_at + 2] = struct.pack("<H", 81)
            i = raw.find(sig, i + 4)
    (tmp_path / "v.npz").write_bytes(bytes(raw))
    _refused(tmp_path / "v.npz", "v.npz", "not a readable")


@pytest.mark.parametrize("fs, words", [
    (np.timedelta64(5, "s"), ["variable 'fs'", "timedelta64"]),
    (np.array([1e3, 2e3]), ["variable 'fs'", "shape (2,)"]),
    (np.array("fast"), ["variable 'fs'", "must be a real number"]),
    (1e308, ["variable 'fs'", "outside the allowed range"]),
    (1 + 2j, ["variable 'fs'", "complex"]),
])
def test_npz_fs_must_be_a_real_scalar_in_range(tmp_path: Path, fs, words: list) -> None:
    np.savez(tmp_path / "f.npz", vib=np.sin(np.arange(100.0)), fs=fs)
    _refused(tmp_path / "f.npz", *words)


def test_npz_reads_only_the_members_asked_for(tmp_path: Path) -> None:
    d = _record()
    np.savez(tmp_path / "r.npz", **d, junk=np.array(["a"] * 10), obj=np.array([{}], dtype=object),
             grid=np.zeros((30, 30)), td=np.arange(10).astype("m8[s]"))
    rec = read_record(tmp_path / "r.npz")
    assert sorted(rec.channels) == ["tach", "vib"]
    np.testing.assert_array_equal(rec.channels["vib"], d["vib"])
    for name in ("obj", "grid", "td"):
        _refused(tmp_path / "r.npz", f"column '{name}'", "not a numeric vector", channels=[name])


def test_npz_with_too_many_members_is_refused_before_the_directory_is_parsed(tmp_path: Path) -> None:
    with zipfile.ZipFile(tmp_path / "many.npz", "w") as zf:
        for i in range(MAX_COLUMNS + 1):
            zf.writestr(f"a{i}.npy", b"")
    _quick(lambda: _refused(tmp_path / "many.npz", f"{MAX_COLUMNS + 1:,} arrays", f"at most {MAX_COLUMNS}"), 0.5)


# --------------------------------------------------------------------------------------------------
# MAT
# --------------------------------------------------------------------------------------------------
def _mat5_header() -> bytes:
    return b"MATLAB 5.0 MAT-file, written by hand".ljust(116, b" ") + bytes(8) + struct.pack("<H", 0x0100) + b"IM"


def _mat5_matrix(name: bytes, dims: tuple[int, ...], data_bytes: int, cls: int = 6, mi: int = 9,
                 payload: bytes = b"") -> bytes:
    """A level-5 miMATRIX element of class ``cls`` declaring ``data_bytes`` of type ``mi`` (the payload may be short)."""
    def el(t: int, b: bytes, n: int | None = None) -> bytes:
        n = len(b) if n is None else n
        return struct.pack("<II", t, n) + b + bytes(-len(b) % 8)
    body = (el(6, struct.pack("<II", cls, 0)) + el(5, struct.pack(f"<{len(dims)}i", *dims)) + el(1, name)
            + struct.pack("<II", mi, data_bytes) + payload)
    return struct.pack("<II", 14, len(body) + (data_bytes - len(payload))) + body


def test_mat_element_declaring_2_gib_is_refused_from_its_header(tmp_path: Path) -> None:
    el = _mat5_matrix(b"vib", (1, 2**28), 2**31, payload=bytes(64))
    (tmp_path / "big.mat").write_bytes(_mat5_header() + el)
    _quick(lambda: _refused(tmp_path / "big.mat", "big.mat", "declares 2,147,483,704 bytes", "truncated"), 0.5, 2.0)


def test_mat_compressed_element_whose_data_exceeds_its_dimensions(tmp_path: Path) -> None:
    inner = _mat5_matrix(b"vib", (1, 4), 2**30, payload=bytes(256))
    comp = zlib.compress(inner)
    (tmp_path / "z.mat").write_bytes(_mat5_header() + struct.pack("<II", 15, len(comp)) + comp)
    _quick(lambda: _refused(tmp_path / "z.mat", "variable 'vib' declares 1,073,741,824 bytes of data for 4 values",
                            fs=FS), 0.5, 2.0)


def test_mat_bomb_of_compressed_zeros_is_refused_by_the_budget(tmp_path: Path) -> None:
    scipy.io.savemat(tmp_path / "z.mat", {"vib": np.zeros(3 * 2**20), "tach": np.zeros(3 * 2**20)},
                     do_compression=True)
    assert (tmp_path / "z.mat").stat().st_size < 2**20
    _quick(lambda: _refused(tmp_path / "z.mat", "values in all", fs=FS, max_values=4 * 2**20), 0.5, 2.0)


def test_mat_cells_structs_and_many_variables(tmp_path: Path) -> None:
    d = _record()
    cell = np.empty((2, 2), dtype=object)
    cell[:] = [[np.zeros(3), np.ones(2)], [np.zeros(1), "x"]]
    scipy.io.savemat(tmp_path / "c.mat", {"vib": d["vib"], "tach": d["tach"], "fs": FS, "c": cell, "s": "text",
                                          "st": {"a": 1}, "z": np.ones(9) * (1 + 1j)}, do_compression=True)
    rec = read_record(tmp_path / "c.mat")
    assert sorted(rec.channels) == ["tach", "vib"] and rec.fs == FS
    np.testing.assert_array_equal(rec.channels["vib"], d["vib"])
    for name, what in (("c", "class cell"), ("s", "class char"), ("st", "class struct"), ("z", "complex")):
        _refused(tmp_path / "c.mat", f"column '{name}'", "not a numeric vector", what, channels=[name])
    scipy.io.savemat(tmp_path / "many.mat", {f"v{i}": 1.0 for i in range(MAX_COLUMNS + 1)})
    _quick(lambda: _refused(tmp_path / "many.mat", f"more than {MAX_COLUMNS} variables"), 1.0)
    (tmp_path / "empty.mat").write_bytes(_mat5_header() + struct.pack("<II", 14, 0) * 2**20)   # 1 Mi empty elements
    _quick(lambda: _refused(tmp_path / "empty.mat", f"more than {MAX_COLUMNS} variables"), 0.5)


def test_mat_v4_read_and_truncated(tmp_path: Path) -> None:
    d = _record()
    scipy.io.savemat(tmp_path / "v4.mat", {"vib": d["vib"], "tach": d["tach"], "fs": FS}, format="4")
    rec = read_record(tmp_path / "v4.mat")
    np.testing.assert_array_equal(rec.channels["vib"], d["vib"])
    raw = (tmp_path / "v4.mat").read_bytes()
    (tmp_path / "cut.mat").write_bytes(raw[: len(raw) // 2])
    _refused(tmp_path / "cut.mat", "cut.mat", "truncated")


# --------------------------------------------------------------------------------------------------
# channels without usable variation, paths
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("make, words", [
    (lambda v: np.full_like(v, 3.0), ["is constant (3)"]),
    (lambda v: np.zeros_like(v), ["is constant (0)"]),
    (lambda v: v * 1e-300, ["no usable variation"]),
    (lambda v: 1.0 + v * 1e-14, ["no usable variation", "1e-12"]),
])
def test_channel_without_usable_variation(tmp_path: Path, make, words: list) -> None:
    d = _record()
    np.savez(tmp_path / "r.npz", t=d["t"], vib=make(d["vib"]), tach=d["tach"])
    rec = read_record(tmp_path / "r.npz")
    with pytest.raises(InputError) as e:
        check_variation(rec, "vib")
    assert e.value.field == "r.npz, column 'vib'"
    for w in words:
        assert w in e.value.message, e.value.message
    np.testing.assert_array_equal(check_variation(rec, "tach"), d["tach"])


def test_values_at_the_magnitude_limit(tmp_path: Path) -> None:
    d = _record()
    np.savez(tmp_path / "ok.npz", t=d["t"], vib=d["vib"] / np.max(np.abs(d["vib"])) * MAX_ABS_VALUE, tach=d["tach"])
    assert np.max(np.abs(read_record(tmp_path / "ok.npz").channels["vib"])) <= MAX_ABS_VALUE
    np.savez(tmp_path / "big.npz", t=d["t"], vib=d["vib"] * 1e200, tach=d["tach"])
    e = _refused(tmp_path / "big.npz", "sample 0", "beyond ±1e+30")
    assert e.field == "big.npz, column 'vib'"


@pytest.mark.parametrize("name", ["bad\x00name.csv", "x" * 5000 + ".csv", "", "."])
def test_impossible_paths(name: str) -> None:
    with pytest.raises(InputError) as e:
        read_record(name)
    assert "no such file" in e.value.message


# --------------------------------------------------------------------------------------------------
# the command line
# --------------------------------------------------------------------------------------------------
def _args(file: Path, **kw) -> Namespace:
    base = dict(file=str(file), channel="vib", fs=None, tach="tach", shaft_hz=None, pulses_per_rev=None, z1=19,
                reference=None, tsa=False, out=None, tacho_less=False)
    return Namespace(**(base | kw))


def _run(args: Namespace) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    return run_features(args, out, err), out.getvalue(), err.getvalue()


def _cli_refused(args: Namespace, field: str, *words: str) -> InputError:
    with pytest.raises(InputError) as e:
        _quick(lambda: _run(args), 5.0, 256.0)
    assert e.value.field.startswith(field), e.value
    for w in words:
        assert w in e.value.message, e.value.message
    return e.value


@pytest.fixture()
def good(tmp_path: Path) -> Path:
    d = _record(revs=8.5)
    np.savez(tmp_path / "good.npz", **d)
    return tmp_path / "good.npz"


def test_out_must_not_be_the_input_its_symlink_or_the_reference(good: Path, tmp_path: Path) -> None:
    before = good.read_bytes()
    (tmp_path / "link.npz").symlink_to(good)
    ref = tmp_path / "ref.npz"
    ref.write_bytes(before)
    for out, kw in ((good, {}), (tmp_path / "link.npz", {}), (tmp_path / "." / "good.npz", {}),
                    (ref, {"reference": str(ref)})):
        _cli_refused(_args(good, out=str(out), **kw), "--out", "is the input file")
    assert good.read_bytes() == before and ref.read_bytes() == before
    _cli_refused(_args(good, out=str(tmp_path)), "--out", "is a folder")
    _cli_refused(_args(good, out=str(tmp_path / "no" / "f.csv")), "--out", "does not exist")


@pytest.mark.parametrize("make, field, words", [
    (lambda d: {**d, "vib": np.zeros_like(d["vib"])}, "good.npz, column 'vib'", ["constant"]),
    (lambda d: {**d, "vib": np.full_like(d["vib"], 2.5)}, "good.npz, column 'vib'", ["constant"]),
    (lambda d: {**d, "vib": d["vib"] * 1e-300}, "good.npz, column 'vib'", ["no usable variation"]),
])
def test_cli_refuses_a_channel_without_variation(tmp_path: Path, make, field: str, words: list) -> None:
    np.savez(tmp_path / "good.npz", **make(_record(revs=8.5)))
    _cli_refused(_args(tmp_path / "good.npz"), field, *words)


def test_cli_refuses_an_all_zero_reference(good: Path, tmp_path: Path) -> None:
    d = _record(revs=8.5)
    np.savez(tmp_path / "zero.npz", **{**d, "vib": np.zeros_like(d["vib"])})
    _cli_refused(_args(good, reference=str(tmp_path / "zero.npz")), "--reference zero.npz, column 'vib'", "constant")


def test_features_that_are_not_finite_are_refused_but_f5(good: Path, monkeypatch) -> None:
    """NaN or inf in a feature whose definition allows none is refused, naming the channel (or the reference, when
    only starred metrics are hit); F5, the literal harmonic mean, may be non-finite on a zero-mean signal."""
    import gearviz.ordertrack as ordertrack
    from gearviz.measured_cli import comparable_features

    a = analyse(read_record(good), "vib", tach="tach")
    true = record_features(a.signals)
    for name, ref, field in (("DIFF-F29", False, "ch"), ("RES-F28", True, "--reference"), ("RAW-F23", True, "ch")):
        bad = true.copy()
        bad[FEATURE_NAMES.index(name)] = math.nan
        monkeypatch.setattr(ordertrack, "record_features", lambda s, r=None, v=bad: v)
        with pytest.raises(InputError) as e:
            comparable_features(a.signals, a.signals if ref else None, "ch")
        assert e.value.field == field and name in e.value.message
    f5 = true.copy()
    f5[FEATURE_NAMES.index("RES-F5")] = math.inf
    monkeypatch.setattr(ordertrack, "record_features", lambda s, r=None: f5)
    assert math.isinf(comparable_features(a.signals)[FEATURE_NAMES.index("RES-F5")])


@pytest.mark.parametrize("flag, value, words", [
    ("--fs", "1e308", ["[1, 1e+08] Hz"]), ("--fs", "1e-300", ["[1, 1e+08] Hz"]), ("--fs", "nan", ["[1, 1e+08]"]),
    ("--shaft-hz", "1e9", ["[0.001, 100000] Hz"]), ("--z1", "100000", ["[8, 200]"]),
    ("--pulses-per-rev", "1000000", ["[1, 10000]"]), ("--z1", "0x10", ["whole number"]),
])
def test_cli_flag_ranges(flag: str, value: str, words: list, capsys) -> None:
    import argparse
    parser = argparse.ArgumentParser(prog="gearviz")
    _add_features(parser.add_subparsers())
    with pytest.raises(SystemExit) as e:
        parser.parse_args(["features", "x.csv", flag, value])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag in err[0], err
    for w in words:
        assert w in err[0], err[0]


# --------------------------------------------------------------------------------------------------
# F23 at the model's record length
# --------------------------------------------------------------------------------------------------
def test_f23_at_the_model_length_is_independent_of_the_record_length(tmp_path: Path) -> None:
    """The same shaft-periodic signal over 4 and over 39 revolutions: raw F23 differs by 39/4, scaled it agrees."""
    i23 = [i for i, n in enumerate(FEATURE_NAMES) if n.endswith("-F23")]
    vals = {}
    for revs in (4, 39):
        fs, P = 3375 * F0, 3375
        t = np.arange(revs * P + 1) / fs             # one sample past the last revolution: the tracker keeps `revs`
        th = 2 * math.pi * F0 * t
        vib = np.cos(19 * th) + 0.3 * np.cos(20 * th) + 0.1 * np.sin(57 * th) + 0.05 * np.cos(3 * th)
        rec = read_record(_npz(tmp_path / f"r{revs}.npz", t=t, vib=vib))
        a = analyse(rec, "vib", shaft_hz=F0)
        assert a.tracking.n_rev == revs
        raw = record_features(a.signals)
        vals[revs] = (raw, at_model_length(raw, a.signals.angle.size // 2 + 1))
    raw4, cmp4 = vals[4]
    raw39, cmp39 = vals[39]
    np.testing.assert_allclose(raw4[i23] / raw39[i23], (39 * 3375 // 2 + 1) / (4 * 3375 // 2 + 1), rtol=1e-6)
    np.testing.assert_allclose(cmp4[i23], cmp39[i23], rtol=1e-6)
    # the identity at the model's length (4 revolutions of 3375 points: the default study's grid) ...
    np.testing.assert_array_equal(cmp4, raw4)
    # ... and no other feature changes
    others = [i for i in range(len(FEATURE_NAMES)) if i not in i23]
    np.testing.assert_array_equal(cmp39[others], raw39[others])


def test_model_lines_is_the_default_studys() -> None:
    from gearviz.pipeline import Pipeline
    from gearviz.scenario import Scenario
    res = Pipeline().run(Scenario())
    assert {s.angle.size // 2 + 1 for s in res.signals[0]} == {MODEL_LINES}


def _npz(path: Path, **arrays) -> Path:
    np.savez(path, **arrays)
    return path


def test_fs_range_is_stated() -> None:
    assert FS_RANGE == (1.0, 1e8)
