"""``gearviz features REC … --labels L,…`` or ``gearviz features DIR``: a run-to-failure ensemble of records.

    gearviz features REC1 REC2 REC3 … --labels 0,0.1,0.3,0.6 [--members a,a,b,b] [--unit U] [--out DIR]
    gearviz features DIR [--labels-file DIR/labels.csv] [--out DIR]

Every record is analysed as ``gearviz features FILE`` analyses one (the same ``--channel --fs --tach
--pulses-per-rev --shaft-hz --z1 --tsa``), each on its own, so sampling rates and record lengths may differ. The
labels come from ``--labels`` (one per record, in the order given) or from a labels file (``file,label[,member]``,
file names relative to the labels file; ``DIR/labels.csv`` by default for a folder). With ``--out DIR`` the
folder receives ``features.csv`` (one row per record × feature, with units and the normalised trend) and
``ranking.csv``; without it the ranking CSV goes to stdout. The summary (stderr, or stdout with ``--out``)
lists the records and sets the records' ten best-ranked features beside the default model study's.
See :mod:`gearviz.ensemble` for what is computed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from .errors import InputError, excerpt
from .measured import FORMATS

if TYPE_CHECKING:
    from .ensemble import Ensemble

__all__ = ["add_ensemble_arguments", "is_ensemble", "run_ensemble", "resolve_records"]

LABELS_FILE = "labels.csv"


def add_ensemble_arguments(p: argparse.ArgumentParser) -> None:
    """The ensemble's options on the ``features`` parser."""
    g = p.add_argument_group("several records (a run-to-failure ensemble)",
                             "give several record files (or one folder); --out then names a folder that receives "
                             "features.csv (record × feature rows) and ranking.csv")
    g.add_argument("--labels", default=None, metavar="L1,L2,…",
                   help="one damage label per record, in the order of the files (numbers growing with the damage)")
    g.add_argument("--labels-file", default=None, metavar="FILE.csv",
                   help=f"a CSV of file,label[,member] rows (default {LABELS_FILE} in a folder given as the record)")
    g.add_argument("--members", default=None, metavar="M1,M2,…",
                   help="one member (run to failure) name per record; several members add trendability and "
                        "prognosability")
    g.add_argument("--unit", default=None, metavar="U",
                   help="the vibration channel's unit for the CSV's unit column (default m for a gearviz simulate "
                        "record, else 'file units')")


def is_ensemble(args: argparse.Namespace) -> bool:
    """Whether ``args`` ask for an ensemble: several files, a folder, or any ensemble option."""
    files = args.file
    return (len(files) > 1 or Path(files[0]).is_dir() or any(getattr(args, k, None) is not None
                                                             for k in ("labels", "labels_file", "members")))


def _folder_records(folder: Path, skip: Path) -> list[Path]:
    """The records of ``folder`` in name order: its files of a known format, but ``skip`` (its labels file)."""
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in FORMATS
                  and p.resolve() != skip.resolve())


def resolve_records(files: list[str], labels: str | None, labels_file: str | None,
                    members: str | None) -> tuple[list[Path], list[float], list[str] | None]:
    """The record paths, their labels and members from the command line's files and options (module docstring)."""
    from .ensemble import MAX_RECORDS, parse_labels, parse_members, read_labels_file

    if labels is not None and labels_file is not None:
        raise InputError("--labels", "give the labels once: --labels L1,L2,… or --labels-file FILE.csv")
    folder = Path(files[0]) if len(files) == 1 and Path(files[0]).is_dir() else None
    if folder is None:
        for f in files:
            if Path(f).is_dir():
                raise InputError(f, "is a folder: give one folder (with its labels file) or record files")
    if labels_file is None and labels is None:
        if folder is None:
            raise InputError("--labels", f"{len(files)} records: give one damage label per record (--labels "
                                         "L1,L2,…) or a labels file (--labels-file FILE.csv)")
        labels_file = str(folder / LABELS_FILE)
        if not Path(labels_file).is_file():
            raise InputError("--labels-file", f"{folder} has no {LABELS_FILE} (rows file,label[,member]): write one, "
                                              "or give --labels-file FILE.csv or --labels L1,L2,…")
    if labels is not None:
        paths = _folder_records(folder, folder / LABELS_FILE) if folder is not None else [Path(f) for f in files]
        if len(paths) > MAX_RECORDS:
            raise InputError("file", f"{len(paths)} records; at most {MAX_RECORDS} are analysed at once")
        y = [float(v) for v in parse_labels(labels, len(paths))]
        mem = None if members is None else list(parse_members(members, len(paths)))
        return paths, y, mem
    rows = read_labels_file(labels_file)
    lf = Path(labels_file)
    base = lf.parent
    if folder is not None:
        paths = [Path(r.file) if Path(r.file).is_absolute() else base / r.file for r in rows]
        chosen = rows
    else:                                   # the files given, each found in the labels file by its name
        by = {r.file: r for r in rows}
        chosen = []
        for f in files:
            r = by.get(f) or by.get(Path(f).name)
            if r is None:
                raise InputError(f"{lf.name}, column 'file'", f"no row for the record {excerpt(Path(f).name, 80)}")
            chosen.append(r)
        paths = [Path(f) for f in files]
    if len(paths) > MAX_RECORDS:
        raise InputError(lf.name, f"{len(paths)} records; at most {MAX_RECORDS} are analysed at once")
    has_member = [bool(r.member) for r in chosen]
    if members is not None:
        if any(has_member):
            raise InputError("--members", f"{lf.name} has a member column: give the members in one place")
        mem = list(parse_members(members, len(paths)))
    elif any(has_member):
        mem = [r.member for r in chosen]
    else:
        mem = None
    return paths, [r.label for r in chosen], mem


def _analyse_named(path: Path, args: argparse.Namespace):
    """One record analysed as ``gearviz features FILE`` does; an error that does not name the file is made to."""
    from .measured_cli import _analyse

    try:
        return _analyse(str(path), args)
    except InputError as e:
        if path.name in e.field or path.name in e.message or str(path) in e.field:
            raise
        raise InputError(f"{path.name}, {e.field}", e.message) from None
    except OSError as e:
        raise InputError(str(path), f"cannot read: {e.strerror or e}") from None


def _default_unit(analysis) -> str:
    rec = analysis.record
    return "m" if analysis.channel == "y1" and "angle" in rec.channels else "file units"


def _summary(ens: Ensemble, analyses: list, model, unit: str) -> list[str]:
    from .ensemble import compare_rankings

    lines = [f"{len(ens.names)} records, ranked against their labels (starred metrics normalised by each member's "
             "lowest-labelled record unless --reference):"]
    for i, a in enumerate(analyses):
        tr = a.tracking
        lines.append(f"  {ens.names[i]}: label {ens.labels[i]:g}" + (f", member {ens.members[i]}" if ens.members[i] else "")
                     + f"; {a.record.n} samples at {a.record.fs:.6g} Hz, {tr.n_rev} revolutions at {tr.shaft_freq:.5g} Hz"
                     f"; reference {ens.references[i]}")
    rates = {round(a.record.fs, 6) for a in analyses}
    sizes = {a.record.n for a in analyses}
    if len(rates) > 1 or len(sizes) > 1:
        lines.append("  sampling rates or record lengths differ: allowed, every record's features are its own")
    if ens.prognostics is not None:
        lines.append(f"  {len(ens.member_names)} members ({', '.join(ens.member_names)}): ranking.csv adds their mean "
                     "monotonicity, trendability and prognosability")
    names = ", ".join(c.name for c in model.scenario.conditions)
    lines += [f"top-ranked features of the records beside the default model study's ({names}; PCC against each one's "
              f"own labels; units of the records: {unit}):",
              f"  {'rank':>4}  {'records':<10}{'PCC':>7}{'(model)':>9}   {'model':<10}{'PCC':>7}{'(records)':>11}"]
    fmt = lambda v: "-" if v is None else f"{v:.3f}"   # noqa: E731
    for r in compare_rankings(ens.ranking, model.ranking):
        lines.append(f"  {r.rank:>4}  {r.feature:<10}{fmt(r.pcc):>7}{fmt(r.pcc_in_model):>9}   {r.model_feature:<10}"
                     f"{fmt(r.model_pcc):>7}{fmt(r.model_pcc_in_records):>11}")
    return lines


def run_ensemble(args: argparse.Namespace, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """The ``features`` command for several records (module docstring); ``out``, ``err`` default to the streams
    of the moment (``sys.stdout``, ``sys.stderr``)."""
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    from .ensemble import check_ensemble, ensemble_features, features_csv, ranking_csv
    from .outpaths import check_out_dir
    from .pipeline import shared_pipeline
    from .scenario import Scenario

    if args.tach is None and args.pulses_per_rev is not None:
        raise InputError("--pulses-per-rev", "is the tachometer's pulses per revolution: give it with --tach NAME")
    args.pulses_per_rev = 1 if args.pulses_per_rev is None else args.pulses_per_rev
    if args.out is not None and Path(args.out).suffix.lower() == ".csv":
        raise InputError("--out", f"for several records --out is a folder (features.csv and ranking.csv are written "
                                  f"in it), got {excerpt(args.out)}")
    out_dir = None if args.out is None else check_out_dir(args.out, force=True)
    paths, labels, members = resolve_records(list(args.file), args.labels, args.labels_file, args.members)
    check_ensemble([p.name for p in paths], labels, members)       # before any record is analysed
    names = [p.name for p in paths]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise InputError("file", f"two records are named {excerpt(dup)}: the rows of features.csv are keyed by name")
    analyses = [_analyse_named(p, args) for p in paths]
    ref = None if args.reference is None else _analyse_named(Path(args.reference), args)
    ens = ensemble_features(analyses, labels, members, reference=ref)
    unit = args.unit if args.unit is not None else _default_unit(analyses[0])
    say = err
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "features.csv").write_text(features_csv(ens, unit))
        (out_dir / "ranking.csv").write_text(ranking_csv(ens, unit))
        say = out
    else:
        out.write(ranking_csv(ens, unit))
    lines = _summary(ens, analyses, shared_pipeline().run(Scenario()), unit)
    if out_dir is not None:
        lines.append(f"wrote {len(ens.names)} × 114 feature rows -> {out_dir / 'features.csv'}, the ranking -> "
                     f"{out_dir / 'ranking.csv'}")
    say.write("\n".join(lines) + "\n")
    return 0
