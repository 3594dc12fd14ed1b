"""Property-based tests of the record readers: whatever bytes a file holds, `read_record` gives a Record or an
InputError (never another exception), within a deadline per example and without large allocations.

Three kinds of input: random bytes under each suffix, random CSV text over the characters that matter (digits,
separators, quotes, signs, exponents, blank lines, underscores), and random damage (bytes overwritten, cut short,
inserted) to valid WAV, MAT and NPZ files, so that the headers' parsers are reached with plausible values.
"""

from __future__ import annotations

import os
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.io import wavfile

from gearviz.errors import InputError
from gearviz.measured import FORMATS, Record, read_record

_N = int(os.environ.get("GEARVIZ_FUZZ_EXAMPLES", "120"))
_FIXED = "GEARVIZ_FUZZ_EXAMPLES" not in os.environ
# a per-example deadline: a reader that loops or inflates a file shows as a failed example, not a hung suite
CASES = settings(max_examples=_N, deadline=2000, suppress_health_check=list(HealthCheck), database=None,
                 derandomize=_FIXED)
_MAX_PEAK = 64 * 2**20          # bytes allocated while reading one small fuzzed file


def _read(path: Path, channels=None, fs=None) -> Record | None:
    """The outcome of reading ``path``: a Record, or None for an InputError; anything else fails the test."""
    tracemalloc.start()
    try:
        return read_record(path, channels, fs)
    except InputError as e:
        assert e.field and e.message and len(str(e)) < 2000
        return None
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak < _MAX_PEAK, f"{peak / 2**20:.0f} MiB allocated"


def _valid(rec: Record | None) -> None:
    if rec is None:
        return
    assert rec.n >= 4 and np.all(np.diff(rec.t) > 0)
    for v in rec.channels.values():
        assert v.shape == rec.t.shape and np.all(np.isfinite(v))


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@CASES
@given(data=st.binary(max_size=4096), suffix=st.sampled_from(sorted(FORMATS)))
def test_random_bytes(work: Path, data: bytes, suffix: str) -> None:
    p = work / f"r{suffix}"
    p.write_bytes(data)
    _valid(_read(p, fs=1000.0 if suffix in (".csv", ".txt") else None))


_CELL = st.text(alphabet="0123456789.-+eE_ \"'naif", min_size=0, max_size=8)
_SEP = st.sampled_from([",", ";", "\t", ",,", "\"", "\r", "\n", "\r\n", "\n\n"])


@CASES
@given(header=st.sampled_from(["t,vib,tach", "vib;tach", "t\tvib", "t,vib", "\"t\",\"vib\"", "1,2,3", "t,,vib", ""]),
       body=st.lists(st.tuples(_CELL, _SEP), max_size=200), channels=st.sampled_from([None, ["vib"], ["vib", "tach"]]))
def test_random_csv_text(work: Path, header: str, body: list, channels) -> None:
    p = work / "r.csv"
    p.write_text(header + "\n" + "".join(c + s for c, s in body))
    _valid(_read(p, channels, fs=None if header.startswith(("t", "\"t")) else 1000.0))


@CASES
@given(rows=st.lists(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=3, max_size=3),
                     min_size=0, max_size=60))
def test_random_csv_numbers(work: Path, rows: list) -> None:
    p = work / "n.csv"
    p.write_text("t,vib,tach\n" + "".join(",".join(repr(v) for v in r) + "\n" for r in rows))
    rec = _read(p)
    _valid(rec)
    if rec is not None:   # read back exactly
        np.testing.assert_array_equal(rec.channels["vib"], [r[1] for r in rows])


def _seeds(work: Path) -> dict[str, bytes]:
    x = np.sin(np.arange(64) / 3.0)
    out = {}
    wavfile.write(work / "s.wav", 8000, (x * 3e4).astype(np.int16).reshape(-1, 1).repeat(2, axis=1))
    out[".wav"] = (work / "s.wav").read_bytes()
    scipy.io.savemat(work / "s.mat", {"vib": x, "tach": x > 0, "fs": 1e3})
    out[".mat"] = (work / "s.mat").read_bytes()
    scipy.io.savemat(work / "c.mat", {"vib": x, "fs": 1e3}, do_compression=True)
    out[".matz"] = (work / "c.mat").read_bytes()
    scipy.io.savemat(work / "4.mat", {"vib": x, "fs": 1e3}, format="4")
    out[".mat4"] = (work / "4.mat").read_bytes()
    np.savez(work / "s.npz", t=np.arange(64) / 1e3, vib=x)
    out[".npz"] = (work / "s.npz").read_bytes()
    np.savez_compressed(work / "z.npz", vib=x, fs=1e3)
    out[".npzz"] = (work / "z.npz").read_bytes()
    return out


@CASES
@given(kind=st.sampled_from([".wav", ".mat", ".matz", ".mat4", ".npz", ".npzz"]),
       edits=st.lists(st.tuples(st.integers(0, 10**6), st.binary(min_size=1, max_size=8)), max_size=4),
       cut=st.one_of(st.none(), st.integers(0, 10**6)), insert=st.booleans())
def test_damaged_files(work: Path, kind: str, edits: list, cut, insert: bool) -> None:
    seeds = getattr(test_damaged_files, "_seeds", None) or _seeds(work)
    test_damaged_files._seeds = seeds
    raw = bytearray(seeds[kind])
    for at, b in edits:
        i = at % len(raw)
        if insert:
            raw[i:i] = b
        else:
            raw[i:i + len(b)] = b
    if cut is not None:
        raw = raw[: cut % (len(raw) + 1)]
    p = work / f"d{kind[:4]}"
    p.write_bytes(bytes(raw))
    _valid(_read(p, fs=None))
