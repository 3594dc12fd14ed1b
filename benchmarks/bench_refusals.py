"""Benchmark: how fast bad inputs are refused (the checks run before any work or connection).

The tests (tests/core/test_bad_input.py, tests/core/test_cluster.py) check that these inputs are refused with an
InputError naming the field, under a pytest timeout against a hang; the times are measured here. Prints the median
wall time (and the slowest) of each refusal:

* a link whose condition has Z1 = 1e9 teeth (``decode_scenario``),
* records of 1.5e9 and 1e8 samples (``Scenario(dynamics=...)``),
* a tooth with 12,000 pits (``Scenario(conditions=...)``),
* malformed Dask scheduler names (``check_scheduler``).

    python benchmarks/bench_refusals.py [--repeat 21]
"""

from __future__ import annotations

import argparse
import base64
import json
import statistics
import time
import zlib
from collections.abc import Callable

from gearviz.cluster import check_scheduler
from gearviz.errors import InputError
from gearviz.pipeline import Scenario
from gearviz.pitting import Pit, PitLayout
from gearviz.ui.layout import decode_scenario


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=21)
    args = ap.parse_args()
    print(f"{'refusal':42s} {'median ms':>10s} {'max ms':>10s}")
    for name, fn in cases().items():
        ts = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            _refused(fn)
            ts.append((time.perf_counter() - t0) * 1e3)
        print(f"{name:42s} {statistics.median(ts):10.3f} {max(ts):10.3f}")


if __name__ == "__main__":
    main()
