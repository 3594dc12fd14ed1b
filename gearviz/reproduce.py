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

from .cluster import check_scheduler, dask_client
from .errors import check_int
from .features import FEATURE_NAMES
from .geometry import derive
from .outpaths import check_out_dir
from .pipeline import Pipeline
from .pitting import preset_layout
from .scenario import MAX_SEEDS, Scenario
from .stiffness import mesh_stiffness, reduction_table
from .studies import damping_insensitive, damping_study, noise_study, recommended_features, stable_features

__all__ = ["reproduce", "main", "table2"]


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


def table2(n: int = 3) -> dict[str, dict[str, list[float]]]:
    """Eq. 10 reduction table (paper Table 2) of the three presets for the default pair, in percent."""
    geo = derive()
    perfect = mesh_stiffness(geo)
    start = (n - 3) % geo.pinion.Z
    return {lvl: reduction_table(mesh_stiffness(geo, preset_layout(lvl, geo, n=n)), perfect, start_tooth=start).to_dict()
            for lvl in ("slight", "moderate", "severe")}


def _write_json(path: Path, obj: object) -> None:
    path.write_text(json.dumps(obj, indent=1, allow_nan=False))


def reproduce(out: str | Path, seeds: int = 5, scheduler: str | None = None, quiet: bool = False,
              pipeline: Pipeline | None = None, force: bool = True) -> dict[str, float]:
    """Run the study of docs/model.md §8 with the default settings and write every output file to ``out``.

    ``out`` must be a new or empty folder unless ``force``. Returns the wall time of each stage [s].
    """
    from .report import write_report

    check_int("seeds", seeds, 1, MAX_SEEDS)
    scheduler = check_scheduler(scheduler)
    out = check_out_dir(str(out), force=force)
    if scheduler not in (None, "local"):
        with dask_client(scheduler):  # an address that does not answer fails now, not after the baseline
            pass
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
    reproduce(args.out, seeds=args.seeds, scheduler=args.scheduler, force=args.force)
    return 0
