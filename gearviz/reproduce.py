"""``gearviz reproduce``: the paper's whole study from our model, written to a directory.

Files: ``table2.json``, ``features.csv``, ``ranking.json``, ``damping.json``, ``noise.json``, ``stable.json``,
``recommended.json`` and ``report.html`` (standalone, offline). Progress and per-stage times go to stderr.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

from .errors import InputError
from .features import FEATURE_NAMES
from .pipeline import Pipeline, Scenario
from .studies import damping_insensitive, damping_study, noise_study, recommended_features, stable_features

__all__ = ["reproduce", "main"]


class _Clock:
    def __init__(self, quiet: bool = False) -> None:
        self.t0 = self.t = time.perf_counter()
        self.quiet = quiet
        self.stages: dict[str, float] = {}

    def say(self, msg: str) -> None:
        if not self.quiet:
            print(f"[{time.perf_counter() - self.t0:6.1f} s] {msg}", file=sys.stderr, flush=True)

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.stages[stage] = now - self.t
        self.t = now
        self.say(f"{stage} done in {self.stages[stage]:.2f} s")


def _write_json(path: Path, obj: object) -> None:
    path.write_text(json.dumps(obj, indent=1, allow_nan=False))


def reproduce(out: str | Path, seeds: int = 5, scheduler: str | None = None, quiet: bool = False,
              pipeline: Pipeline | None = None) -> dict[str, float]:
    """Run the study of docs/model.md §8 with the default settings and write every output file to ``out``.

    Returns the wall time of each stage [s].
    """
    from .cli import table2
    from .report import write_report

    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 1 <= seeds <= 64:
        raise InputError("seeds", f"must be a whole number in [1, 64], got {seeds!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    clock = _Clock(quiet)
    pipe = pipeline or Pipeline()

    clock.say("Table 2 (Eq. 10) ...")
    tab = table2()
    _write_json(out / "table2.json", tab)
    clock.lap("table2")

    sc = Scenario(seeds=seeds)
    clock.say("simulating the four conditions (ζ = 0.07, no noise) ...")
    res = pipe.run(sc, progress=lambda s, f: clock.say(f"  {s}"))
    names = [c.name for c in sc.conditions]
    with open(out / "features.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["feature", *names])
        for i, f in enumerate(FEATURE_NAMES):
            w.writerow([f, *(repr(float(v)) for v in res.mean_features[i])])
    _write_json(out / "ranking.json", [r.to_dict() for r in res.ranking])
    clock.lap("baseline")

    clock.say("damping study ...")
    damp = damping_study(sc, pipeline=pipe, scheduler=scheduler, progress=lambda s, f: clock.say(f"  {s}"))
    _write_json(out / "damping.json", damp.as_dict())
    clock.lap("damping")

    clock.say(f"noise study ({seeds} seeds per level) ...")
    noise = noise_study(sc, pipeline=pipe, scheduler=scheduler, progress=lambda s, f: clock.say(f"  {s}"))
    _write_json(out / "noise.json", noise.as_dict())
    stable = stable_features(noise)
    _write_json(out / "stable.json", stable)
    rec = recommended_features(damp, noise)
    _write_json(out / "recommended.json", {"recommended": rec, "damping_insensitive": damping_insensitive(damp),
                                           "stable": [r["feature"] for r in stable]})
    clock.lap("noise")

    clock.say("report.html ...")
    write_report(out / "report.html", res, tab, damp, noise, stable, rec)
    clock.lap("report")
    clock.say(f"all done in {time.perf_counter() - clock.t0:.1f} s -> {out}")
    return clock.stages


def main(args: argparse.Namespace) -> int:
    reproduce(args.out, seeds=args.seeds, scheduler=args.scheduler)
    return 0
