"""Command line: ``gearviz table2 | simulate | reproduce | features | sweep`` (argparse; files and progress only, no physics)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from .errors import InputError

__all__ = ["main"]


def _cmd_table2(args: argparse.Namespace) -> int:
    from .reproduce import table2

    tab = table2(args.tooth)
    if args.json:
        print(json.dumps(tab))
        return 0
    print("Stiffness reduction per mesh period, Eq. 10 (paper Table 2), percent")
    print(f"{'level':<9}{'part':<8}" + "".join(f"{p:>8}" for p in range(1, 9)))
    for lvl, parts in tab.items():
        for part, vals in parts.items():
            print(f"{lvl:<9}{part:<8}" + "".join(f"{v:8.2f}" for v in vals))
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="gearviz", description="Spur-gear pitting diagnostics lab")
    sub = ap.add_subparsers(dest="cmd", required=True)
    t2 = sub.add_parser("table2", help="print the Eq. 10 stiffness-reduction table for the presets")
    t2.add_argument("--json", action="store_true", help="print JSON {level: {double: [8], single: [8]}}")
    t2.add_argument("--tooth", type=int, default=3, help="most damaged tooth n, 0-based (default 3)")
    t2.set_defaults(func=_cmd_table2)
    for register in _EXTRA_COMMANDS:
        register(sub)
    return ap


def _snr(text: str) -> float | None:
    if text.lower() == "none":
        return None
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"SNR must be a number of dB or 'none', got {text!r}") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"SNR must be a finite number of dB, got {text!r}")
    return v


def _settable_fields() -> dict[str, type]:
    """``{field: owner}`` of every field ``--set`` takes: the gear pair's and the dynamic model's, from their schema."""
    from .dynamics import DynamicsConfig
    from .geometry import GearPair
    from .params import schema_fields

    dyn = (n for n in schema_fields(DynamicsConfig) if n != "method")   # the solver has a flag of its own
    return {**{n: GearPair for n in schema_fields(GearPair)}, **{n: DynamicsConfig for n in dyn}}


def field_settings(items: Sequence[str]) -> tuple[dict, dict]:
    """``--set FIELD=VALUE`` items → (gear-pair fields, dynamics fields), each value typed and checked by its schema."""
    import param

    from .dynamics import DynamicsConfig
    from .errors import parse_float
    from .params import check_param

    owners = _settable_fields()
    pair: dict = {}
    dyn: dict = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or name not in owners:
            raise InputError("--set", f"give FIELD=VALUE with FIELD one of {', '.join(owners)}, got {item[:60]!r}")
        owner = owners[name]
        p = owner.param[name]
        value: object = text.strip()
        if p.allow_None and text.strip().lower() in ("", "none"):
            value = None
        elif not isinstance(p, param.Selector):
            value = parse_float(f"--set {name}", text)
            if isinstance(p, param.Integer) and value.is_integer():
                value = int(value)
        (dyn if owner is DynamicsConfig else pair)[name] = check_param(owner, name, value, field=f"--set {name}")
    return pair, dyn


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .api import simulate
    from .geometry import GearPair
    from .outpaths import check_out_file

    pair, dyn = field_settings(args.set or ())
    out = check_out_file(args.out, ".npz")
    sim = simulate(pair=GearPair(**pair), layout=args.level, zeta=args.zeta, snr_db=args.snr, seed=args.seed,
                   method=args.method, tooth=args.tooth, dynamics={"n_rev": args.revs, "fs": args.fs} | dyn)
    try:
        sim.to_npz(out)
    except OSError as e:
        raise InputError("--out", f"cannot write {out}: {e.strerror or e}") from None
    r = sim.record
    print(f"{args.level}: {r.n_rev} revolutions at {r.fs:.1f} Hz ({r.t.size} samples, method {r.method}); "
          f"mean y1 {r.y1.mean() * 1e6:.4f} µm (static {r.y1_static * 1e6:.4f} µm), "
          f"RAW rms {sim.raw.std() * 1e9:.3f} nm -> {out}")
    return 0


def _add_simulate(sub: argparse._SubParsersAction) -> None:
    from .pitting import LEVELS

    p = sub.add_parser("simulate", help="simulate one health condition and write t, angle, y1, raw, res, diff, fsb")
    p.add_argument("--level", choices=LEVELS, default="perfect", help="preset pitting level (docs/model.md §3)")
    p.add_argument("--tooth", type=int, default=3, help="most damaged tooth n, 0-based (default 3)")
    p.add_argument("--zeta", type=float, default=None, help="mesh damping ratio ζ in [0, 1] (default 0.07)")
    p.add_argument("--snr", type=_snr, default=None, metavar="DB", help="add white noise at this SNR [dB]")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--method", choices=("fast", "reference"), default="fast", help="solver (default fast)")
    p.add_argument("--revs", type=int, default=4, help="pinion revolutions in the record (default 4)")
    p.add_argument("--fs", type=float, default=100e3, help="sampling rate [Hz] (default 100 kHz)")
    p.add_argument("--set", action="append", metavar="FIELD=VALUE",
                   help="a gear-pair or dynamic-model field (repeat for more; docs/model.md Table 1): "
                        + ", ".join(_settable_fields()))
    p.add_argument("--out", required=True, help="output .npz file")
    p.set_defaults(func=_cmd_simulate)


def _add_reproduce(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="re-run the paper's study: tables, rankings, studies and report.html")
    p.add_argument("--out", required=True, help="output directory (new or empty, unless --force)")
    p.add_argument("--force", action="store_true", help="write into a non-empty output directory")
    p.add_argument("--seeds", type=int, default=5, help="noise seeds per SNR level (default 5)")
    p.add_argument("--scheduler", default=None,
                   help="run the study sweeps on Dask: 'local' for a LocalCluster or a scheduler address "
                        "(tcp://host:8786; one that does not answer within 10 s is an error)")
    p.set_defaults(func=lambda a: __import__("gearviz.reproduce", fromlist=["main"]).main(a))


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    from .sweep.cli import add_sweep

    add_sweep(sub)


_EXTRA_COMMANDS: list = [_add_simulate, _add_reproduce, __import__("gearviz.measured_cli", fromlist=["_"])._add_features,
                         _add_sweep]


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as e:
        print(f"gearviz: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # a file that could not be written after the checks (disk full, removed folder)
        print(f"gearviz: error: {e.strerror or e}{f': {e.filename}' if e.filename else ''}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
