"""Command line: ``gearviz table2 | simulate | reproduce`` (argparse; files and progress only, no physics)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from .errors import InputError

__all__ = ["main", "table2"]


def table2(n: int = 3) -> dict[str, dict[str, list[float]]]:
    """Eq. 10 reduction table (paper Table 2) of the three presets for the default pair, in percent."""
    from .geometry import derive
    from .pitting import preset_layout
    from .stiffness import mesh_stiffness, reduction_table

    geo = derive()
    perfect = mesh_stiffness(geo)
    start = (n - 3) % geo.pinion.Z
    return {lvl: reduction_table(mesh_stiffness(geo, preset_layout(lvl, geo, n=n)), perfect, start_tooth=start).to_dict()
            for lvl in ("slight", "moderate", "severe")}


def _cmd_table2(args: argparse.Namespace) -> int:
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


_EXTRA_COMMANDS: list = []


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as e:
        print(f"gearviz: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
