"""Benchmark: how fast bad inputs are refused (the checks run before any work or connection).

The tests (tests/core/test_bad_input.py, tests/core/test_cluster.py) check that these inputs are refused with an
InputError naming the field, under a pytest timeout against a hang; the times are measured here. Prints the median
wall time (and the slowest) of each refusal:

* a link whose condition has Z1 = 1e9 teeth (``decode_scenario``),
* records of 1.5e9 and 1e8 samples (``Scenario(dynamics=...)``),
* a tooth with 12,000 pits (``Scenario(conditions=...)``),
* malformed Dask scheduler names (``check_scheduler``);

and with ``--records``, hostile measured records (``read_record``; tests/core/test_measured_refusals.py) built in a
temporary folder: compressed NPZ and MAT files that would inflate to 0.6–1.5 GB, a MAT element declaring 2 GiB, a
truncated WAV, a CSV of 32 Mi blank lines and one whose header has 5000 columns. Each also prints the peak memory
the refusal allocated (``tracemalloc``).

    python benchmarks/bench_refusals.py [--repeat 21] [--records]
"""

from __future__ import annotations

import argparse
import base64
import json
import statistics
import struct
import tempfile
import time
import tracemalloc
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy.io

from gearviz.cluster import check_scheduler
from gearviz.errors import InputError
from gearviz.measured import read_record
from gearviz.pitting import Pit, PitLayout
from gearviz.scenario import Scenario
from gearviz.ui.session.links import decode_scenario


def _link(obj) -> str:
    raw = json.dumps(obj).encode()
    return base64.urlsafe_b64encode(zlib.compress(raw, 9)).rstrip(b"=").decode()


def _refused(fn: Callable[[], object]) -> None:
    try:
        fn()
    except InputError:
        return
    raise SystemExit(f"not refused: {fn}")


def cases() -> dict[str, Callable[[], object]]:
    sc = json.loads(Scenario().to_json())
    sc["conditions"][1]["layout"]["Z1"] = 1e9
    link = _link(sc)
    conds = Scenario().conditions
    big = PitLayout.healthy(19).with_tooth(3, tuple(Pit(4.0, 0.01 + 0.003 * i, 0.001, 0.01) for i in range(12000)))
    out: dict[str, Callable[[], object]] = {
        "link with Z1 = 1e9": lambda: decode_scenario(link),
        "record of 1.5e9 samples": lambda: Scenario(dynamics={"n_rev": 1000, "fs": 1.5e6}),
        "record of 1e8 samples (f_load = 1 Hz)": lambda: Scenario(dynamics={"f_load": 1.0, "fs": 1e7}),
        "12,000 pits on one tooth": lambda: Scenario(conditions=(conds[0], conds[1].__class__("big", big), conds[2])),
    }
    for bad in ("bogus", "tcp://", "http://x", 5, "a b:1"):
        out[f"scheduler {bad!r}"] = lambda b=bad: check_scheduler(b)
    return out


def _npz_bomb(path: Path, members: int, values: int) -> Path:
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for k in range(members):
            with zf.open(f"c{k}.npy", "w", force_zip64=True) as f:
                np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": (values,)})
                for _ in range(values * 8 // 2**20):
                    f.write(bytes(2**20))
    return path


def record_cases(tmp: Path) -> dict[str, Callable[[], object]]:
    npz = _npz_bomb(tmp / "bomb.npz", 12, 15 * 2**20)          # 12 × 120 MiB of zeros
    scipy.io.savemat(tmp / "bomb.mat", {f"v{k}": np.zeros(15 * 2**20) for k in range(5)}, do_compression=True)
    head = b"MATLAB 5.0 MAT-file".ljust(116, b" ") + bytes(8) + struct.pack("<H", 0x0100) + b"IM"
    body = (struct.pack("<II", 6, 8) + struct.pack("<II", 6, 0) + struct.pack("<II", 5, 8) + struct.pack("<2i", 1, 2**28)
            + struct.pack("<II", 1, 3) + b"vib\0\0\0\0\0" + struct.pack("<II", 9, 2**31))
    (tmp / "big.mat").write_bytes(head + struct.pack("<II", 14, len(body) + 2**31) + body)
    fmt = struct.pack("<HHIIHH", 1, 1, 8000, 16000, 2, 16)
    riff = b"WAVEfmt " + struct.pack("<I", 16) + fmt + b"data" + struct.pack("<I", 2**31) + bytes(1000)
    (tmp / "cut.wav").write_bytes(b"RIFF" + struct.pack("<I", len(riff)) + riff)
    (tmp / "blank.csv").write_bytes(b"t,vib\n" + b"\n" * (32 * 2**20))
    (tmp / "wide.csv").write_text(",".join(f"c{i}" for i in range(5000)) + "\n")
    sizes = {p.name: p.stat().st_size for p in tmp.iterdir()}
    print("hostile records: " + ", ".join(f"{k} {v / 2**20:.2f} MiB" for k, v in sorted(sizes.items())))
    return {
        f"NPZ: 12 members of 120 MiB ({sizes['bomb.npz'] / 2**20:.1f} MiB file)": lambda: read_record(npz),
        f"MAT: 5 compressed variables of 120 MiB ({sizes['bomb.mat'] / 2**20:.1f} MiB)": lambda: read_record(
            tmp / "bomb.mat", fs=1e3),
        "MAT: an element declaring 2 GiB": lambda: read_record(tmp / "big.mat", fs=1e3),
        "WAV: a data chunk declaring 2 GiB, 1000 bytes": lambda: read_record(tmp / "cut.wav"),
        "CSV: 32 Mi blank lines": lambda: read_record(tmp / "blank.csv"),
        "CSV: a header of 5000 columns": lambda: read_record(tmp / "wide.csv"),
    }


def _report(all_cases: dict[str, Callable[[], object]], repeat: int, memory: bool) -> None:
    print(f"{'refusal':52s} {'median ms':>10s} {'max ms':>10s}" + (f" {'peak MiB':>9s}" if memory else ""))
    for name, fn in all_cases.items():
        ts = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            _refused(fn)
            ts.append((time.perf_counter() - t0) * 1e3)
        peak = ""
        if memory:
            tracemalloc.start()
            _refused(fn)
            peak = f" {tracemalloc.get_traced_memory()[1] / 2**20:9.2f}"
            tracemalloc.stop()
        print(f"{name:52s} {statistics.median(ts):10.3f} {max(ts):10.3f}{peak}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=21)
    ap.add_argument("--records", action="store_true", help="also hostile measured records (read_record)")
    args = ap.parse_args()
    _report(cases(), args.repeat, memory=False)
    if args.records:
        with tempfile.TemporaryDirectory(prefix="gearviz-bench-") as tmp:
            _report(record_cases(Path(tmp)), max(3, args.repeat // 3), memory=True)


if __name__ == "__main__":
    main()
