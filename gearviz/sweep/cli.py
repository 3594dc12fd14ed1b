"""``gearviz sweep``: a detectability sweep from the command line, writing ``sweep.csv``, ``sweep.json`` (the
definition, re-run with ``--spec``) and ``summary.txt`` into ``--out`` (docs/explore.md)."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from ..errors import InputError
from ..scenario import Scenario

__all__ = ["add_sweep", "main"]


def add_sweep(sub: argparse._SubParsersAction) -> None:
    """Register the ``sweep`` subcommand."""
    p = sub.add_parser(
        "sweep", help="sweep pit size, noise or model fields; write detectability per point and feature",
        description="Detectability sweep: for every point of the axes, the damaged condition's features against the "
                    "healthy reference's over the noise seeds (effect size, ROC AUC, POD at 5 % false alarm). "
                    "Writes sweep.csv, sweep.json and summary.txt into --out. Runs on a Dask LocalCluster of this "
                    "machine's cores by default; --scheduler none runs in this process.")
    p.add_argument("--axis", action="append", default=[], metavar="FIELD=VALUES",
                   help="a swept field: FIELD=start:stop:n (n values, ends included) or FIELD=v1,v2,… "
                        "(repeat for more axes; fields: radius_mm, depth_mm, pit_count, u_mm, tooth, snr_db, "
                        "noise_reference, zeta, gear-pair and dynamics fields)")
    p.add_argument("--seeds", type=int, default=20, help="noise seeds per point (default 20)")
    p.add_argument("--lhs", type=int, default=None, metavar="N",
                   help="N Latin-hypercube points over the axes' ranges instead of the full grid")
    p.add_argument("--lhs-seed", type=int, default=0, help="seed of the Latin hypercube (default 0)")
    p.add_argument("--scenario", default=None, metavar="FILE",
                   help="base scenario JSON (default: perfect, one pit of 1 mm radius on tooth 3, severe; 0 dB)")
    p.add_argument("--condition", type=int, default=None,
                   help="damaged condition index (default: 1 for the default scenario, else the last)")
    p.add_argument("--tooth", type=int, default=None, help="tooth the pit fields act on (default: the most pitted)")
    p.add_argument("--spec", default=None, metavar="FILE", help="re-run the sweep.json of an earlier sweep")
    p.add_argument("--out", required=True, help="output directory (new or empty, unless --force)")
    p.add_argument("--force", action="store_true", help="write into a non-empty output directory")
    p.add_argument("--scheduler", default="local",
                   help="'local' (default): a Dask LocalCluster of 2 worker processes; 'none': in this process; "
                        "or a Dask scheduler address tcp://host:8786")
    p.set_defaults(func=main)


def _spec(args: argparse.Namespace):
    from .axes import parse_axis
    from .spec import SweepSpec, single_pit_scenario

    if args.spec:
        return SweepSpec.from_json(_read(args.spec, "--spec"))
    if not args.axis:
        raise InputError("--axis", "give at least one axis, e.g. --axis radius_mm=0.25:1.75:7 --axis snr_db=-10,0,10")
    if args.scenario:
        sc = Scenario.from_json(_read(args.scenario, "--scenario"))
        condition = -1 if args.condition is None else args.condition
    else:
        sc, condition = single_pit_scenario(), 1 if args.condition is None else args.condition
    axes = tuple(parse_axis(a, sc, condition, args.tooth) for a in args.axis)
    return SweepSpec(scenario=sc, axes=axes, seeds=args.seeds, method="lhs" if args.lhs else "grid",
                     n_points=args.lhs, lhs_seed=args.lhs_seed, condition=condition, tooth=args.tooth)


def _read(path: str, flag: str) -> str:
    try:
        with open(path, encoding="utf-8") as fh:
            return fh.read(4_000_000)
    except OSError as e:
        raise InputError(flag, f"cannot read {path}: {e.strerror or e}") from None


def _out_dir(path: str, force: bool) -> Path:
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{path} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise InputError("--out", f"{path} is not empty (use --force to write into it)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError("--out", f"cannot create {path}: {e.strerror or e}") from None
    if not os.access(out, os.W_OK):
        raise InputError("--out", f"{path} is not writable")
    return out


def main(args: argparse.Namespace) -> int:
    from ..cluster import check_scheduler
    from .run import run_spec

    spec = _spec(args)
    scheduler = check_scheduler(None if str(args.scheduler).lower() == "none" else args.scheduler)
    out = _out_dir(args.out, args.force)
    t0 = time.perf_counter()
    last = [0.0]

    def progress(done: int, total: int, _partial) -> None:
        now = time.perf_counter()
        if now - last[0] > 2 or done == total:
            last[0] = now
            print(f"  {done}/{total} points ({now - t0:.1f} s)", file=sys.stderr)

    res = run_spec(spec, scheduler, progress)
    res.to_csv(str(out / "sweep.csv"))
    (out / "sweep.json").write_text(res.to_json(indent=1), encoding="utf-8")
    text = res.summary() + f"\n({time.perf_counter() - t0:.1f} s)\n"
    (out / "summary.txt").write_text(text, encoding="utf-8")
    print(text, end="")
    print(f"-> {out}/sweep.csv, sweep.json, summary.txt")
    return 0
