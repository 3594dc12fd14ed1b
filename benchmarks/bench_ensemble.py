"""Timing of a run-to-failure ensemble: records → features per record → ranking (and, with members, the prognostic
metrics).

The records are the model's four presets as ``gearviz simulate`` writes them (4 revolutions at 100 kHz, 13,500
order-domain samples each), ``--copies`` members of them (each member its own files). It prints the median (min,
max) of the ensemble (reading, analysing and ranking, :func:`gearviz.ensemble.ensemble_features`) for 4 records and
for ``4 × copies`` records in ``copies`` members, the share of the analysis in it, and the model study
(``Pipeline().run(Scenario())``, the same four conditions simulated) for comparison. Nothing is asserted::

    python benchmarks/bench_ensemble.py [--reps 7] [--copies 4]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bench_measured import timed  # the same timing loop (run from the repository root: benchmarks/ is on the path)

import gearviz
from gearviz.ensemble import ensemble_features
from gearviz.measured import read_record
from gearviz.ordertrack import analyse
from gearviz.pipeline import Pipeline
from gearviz.scenario import Scenario

LEVELS = ("perfect", "slight", "moderate", "severe")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--copies", type=int, default=4)
    args = ap.parse_args()
    labels = [float(v) for v in Pipeline().run(Scenario()).labels]
    with tempfile.TemporaryDirectory(prefix="gearviz-bench-") as tmp:
        files = []
        for c in range(args.copies):
            for lvl in LEVELS:
                files.append(gearviz.simulate(layout=lvl).to_npz(Path(tmp) / f"m{c}-{lvl}.npz"))

        def analysed(paths):
            return [analyse(read_record(p), "y1", angle="angle") for p in paths]

        def one():
            ensemble_features(analysed(files[:4]), labels)

        def many():
            ensemble_features(analysed(files), labels * args.copies, [f"m{i // 4}" for i in range(len(files))])

        rows = [("4 records, one member", one), (f"{len(files)} records, {args.copies} members", many),
                ("analysis only, 4 records", lambda: analysed(files[:4])),
                ("model study Pipeline().run(Scenario()) (fresh caches)", lambda: Pipeline().run(Scenario()))]
        for name, fn in rows:
            med, lo, hi = timed(fn, args.reps)
            print(f"{name:<55} median {med * 1e3:8.1f} ms  (min {lo * 1e3:.1f}, max {hi * 1e3:.1f})")


if __name__ == "__main__":
    main()
