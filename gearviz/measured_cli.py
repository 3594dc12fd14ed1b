"""``gearviz features FILE …``: the 114 features of a measured record, set beside the default model study.

    gearviz features FILE [--channel NAME] [--fs HZ] [--tach NAME --pulses-per-rev N | --shaft-hz F [--tacho-less]]
                     [--z1 N] [--reference FILE] [--tsa] [--out FILE.csv]

Writes ``feature,value`` rows (the 114 features in the order of :data:`gearviz.features.FEATURE_NAMES`) to
``--out``, or to stdout without it (then the summary goes to stderr, so stdout stays a clean CSV). The
summary says how the record was tracked (and what the mesh harmonic says of the angle's accuracy), what
normalised the starred gear metrics, and, for the
top-ranked features of the default model study (``Pipeline().run(Scenario())``), the record's value beside
the model's value per condition and the nearest condition. Errors: one line on stderr, exit status 2.

Checked before any work: the flags' ranges, and that ``--out`` is a writable file other than the record and the
reference (paths resolved, symlinks followed). Refused after reading: a vibration channel (of the record or the
reference) without usable variation (:func:`gearviz.measured.check_variation`), and features that come out NaN or
inf where the definitions allow none. F23 (mean spectral amplitude) is written at the default model study's record
length (:func:`at_model_length`, ``docs/measured.md``), so records of any length compare.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np

from .errors import InputError
from .readers.common import FS_RANGE

if TYPE_CHECKING:
    from .signals import SignalSet

__all__ = ["run_features", "model_comparison", "damage_position", "at_model_length", "comparable_features", "check_out",
           "SCALE_FREE", "MODEL_LINES"]

#: Indicators whose value does not depend on the record's units or scale (ratios, shape factors). The starred
#: gear metrics (F28, F30, F32, F34, F36) are left out: the model's are normalised by its own perfect record.
SCALE_FREE: frozenset[int] = frozenset({12, 13, 14, 15, 16, 17, 18, 22, 27, 29, 31, 33, 35})

_GEARVIZ_ANGLE = "angle"   # the shaft angle channel of `gearviz simulate --out` records

#: Spectral lines K₀ = N₀/2 + 1 of the default model study's signals (N₀ = 4 revolutions × 3375 points): F23 of a
#: measured record is expressed for a record of this length (:func:`at_model_length`).
MODEL_LINES: int = 6751
#: Features whose definitions allow a non-finite value (F5, the literal harmonic mean, on zero-mean signals).
_MAY_BE_NONFINITE = ("-F5",)
#: Ranges of the flags (the --z1 range is the geometry's, pulses per revolution the tracker's).
Z1_RANGE, PPR_RANGE, SHAFT_HZ_RANGE = (8, 200), (1, 10000), (1e-3, 1e5)


def _indicator(name: str) -> int:
    return int(name.rsplit("-F", 1)[1])


def _default_channel(channels: Sequence[str], exclude: Sequence[str]) -> str:
    if "y1" in channels:
        return "y1"
    cands = [c for c in channels if c not in exclude]
    if len(cands) == 1:
        return cands[0]
    raise InputError("--channel", f"the file has the channels {', '.join(map(repr, channels))}: choose one with "
                                  "--channel NAME")


def _analyse(path: str, args: argparse.Namespace):
    from .measured import check_variation, read_record
    from .ordertrack import analyse

    if args.tach is None and args.shaft_hz is None:
        rec = read_record(path, None, args.fs)        # a gearviz record holds its own shaft angle
        if _GEARVIZ_ANGLE not in rec.channels:
            raise InputError("--tach", f"{rec.name} has no tachometer given and no shaft angle channel "
                                       f"{_GEARVIZ_ANGLE!r}: give --tach NAME --pulses-per-rev N or --shaft-hz F")
        channel = args.channel or _default_channel(list(rec.channels), [_GEARVIZ_ANGLE])
        angle = _GEARVIZ_ANGLE
    else:
        want = None if args.channel is None else [args.channel] + ([args.tach] if args.tach else [])
        rec = read_record(path, want, args.fs)
        channel = args.channel or _default_channel(list(rec.channels), [args.tach] if args.tach else [])
        angle = None
    check_variation(rec, channel)
    return analyse(rec, channel, tach=args.tach, pulses_per_rev=args.pulses_per_rev, shaft_hz=args.shaft_hz,
                   angle=angle, Z1=args.z1, tsa=args.tsa, tacho_less=args.tacho_less)


def at_model_length(values: np.ndarray, lines: int, model_lines: int = MODEL_LINES) -> np.ndarray:
    """The 114 features with F23 (mean spectral amplitude) expressed for a record of ``model_lines`` lines.

    F23 = ΣX/K (docs/model.md §7) averages the one-sided amplitude spectrum X = 2|FFT|/N over its K lines. For a
    signal periodic in the shaft revolution the amplitude sits on the shaft orders, so ΣX does not depend on the
    record's length or its points per revolution while K does: the same signal over 39 revolutions has an F23
    39/4 = 9.75 times smaller than over 4. ``values`` with F23 replaced by ΣX/K₀ = F23·K/K₀ (K = ``lines`` of the analysed
    signals, K₀ = ``model_lines``) compare with the model's F23 whatever the record's length (and after a TSA);
    for a record of the model's length it is the identity. A copy; the other features are unchanged.
    """
    from .features import FEATURE_NAMES

    out = np.array(values, dtype=float, copy=True)
    for i, name in enumerate(FEATURE_NAMES):
        if name.endswith("-F23"):
            out[i] *= lines / model_lines
    return out


def _lines(signals: SignalSet) -> int:
    return int(signals.angle.size) // 2 + 1


def comparable_features(signals: SignalSet, reference: SignalSet | None = None, field: str = "channel") -> np.ndarray:
    """The 114 features of a measured record's signals (:func:`gearviz.ordertrack.record_features`, the starred
    metrics normalised by ``reference`` if given), refused (:class:`InputError` naming ``field``, or
    ``--reference``) if any is NaN or inf where the definitions allow none, with F23 at the model's record length
    (:func:`at_model_length`): what ``gearviz features`` writes and the dashboard shows."""
    from .ordertrack import record_features

    values = record_features(signals, reference)
    _check_finite(values, reference is not None, field)
    return at_model_length(values, _lines(signals))


def _check_finite(values: np.ndarray, reference: bool, field: str) -> None:
    from .features import FEATURE_NAMES

    bad = [n for n, v in zip(FEATURE_NAMES, values, strict=True)
           if not math.isfinite(float(v)) and not n.endswith(_MAY_BE_NONFINITE)]
    if bad:
        starred = all(_indicator(n) in (28, 30, 32, 34, 36) for n in bad)
        where = ("--reference" if reference and starred else field)
        raise InputError(where, f"the features {', '.join(bad[:6])}{' …' if len(bad) > 6 else ''} are not finite: "
                                + ("the reference's signals have no variation" if where == "--reference" else
                                   "the channel's signals (RAW/RES/DIFF/FSB) have no usable variation"))


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except (OSError, ValueError, RuntimeError):
        return False


def check_out(out: str, inputs: Sequence[str | None]) -> Path:
    """``--out`` as a path: not empty, not a folder, in an existing writable folder, and not one of ``inputs`` (the
    record, the reference; compared after resolving symlinks), or :class:`InputError` before any work."""
    if not out.strip() or "\x00" in out:
        raise InputError("--out", f"needs a file name, got {out[:60]!r}")
    path = Path(out)
    for name in inputs:
        if name is not None and _same_file(path, Path(name)):
            raise InputError("--out", f"{out[:200]} is the input file {name[:200]}: writing it would overwrite the "
                                      "record; give another file")
    try:
        if path.is_dir():
            raise InputError("--out", f"{out[:200]} is a folder; give a file name such as {path / 'features.csv'}")
        parent = path.resolve().parent
        if not parent.is_dir():
            raise InputError("--out", f"cannot write {out[:200]}: the folder {parent} does not exist")
        if not os.access(parent, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
            raise InputError("--out", f"{out[:200]} is not writable")
    except OSError as e:
        raise InputError("--out", f"cannot write {out[:200]}: {e.strerror or e}") from None
    return path


def damage_position(model: np.ndarray, labels: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, float, float, float]:
    """Where measured feature values sit on the model's damage scale.

    Parameters
    ----------
    model
        (k, C) the model's values of k features over C conditions.
    labels
        (C,) the conditions' damage labels (e.g. the largest pitted-area fraction).
    values
        (k,) the record's values of the same features.

    Returns
    -------
    per_feature, median, low, high
        For each feature, the label at which the model's piecewise-linear curve (conditions ordered by label)
        first reaches the record's value, NaN if the value is outside the model's range; then the median and
        the smallest and largest of the finite ones (NaN if none).
    """
    order = np.argsort(labels, kind="stable")
    lab = np.asarray(labels, dtype=float)[order]
    out = np.full(len(values), np.nan)
    for j, v in enumerate(values):
        m = np.asarray(model[j], dtype=float)[order]
        if not math.isfinite(float(v)):
            continue
        for c in range(len(m) - 1):
            a, b = m[c], m[c + 1]
            if min(a, b) <= v <= max(a, b):
                out[j] = lab[c] if a == b else lab[c] + (v - a) / (b - a) * (lab[c + 1] - lab[c])
                break
    ok = out[np.isfinite(out)]
    if ok.size == 0:
        return out, math.nan, math.nan, math.nan
    return out, float(np.median(ok)), float(ok.min()), float(ok.max())


def model_comparison(values: np.ndarray, top: int = 5, result=None) -> list[str]:
    """Lines setting ``values`` (114 features) beside the default model study's top-ranked features.

    Two tables: the ``top`` best-ranked features of ``Pipeline().run(Scenario())`` (model displacement in m:
    a record's values with units compare only if it is a displacement in m) and the ``top`` best-ranked
    scale-free ones (:data:`SCALE_FREE`), which compare whatever the record's units. For each: the PCC, the
    record's value, the model's value per condition, and the condition whose value is nearest. ``result``: the
    default study if already run.
    """
    from .features import FEATURE_NAMES
    from .pipeline import Pipeline
    from .scenario import Scenario

    res = result if result is not None else Pipeline().run(Scenario())
    names = [c.name for c in res.scenario.conditions]
    model = res.mean_features
    scored = [s for s in res.ranking if s.pcc is not None]
    lines = [f"against the default model study ({', '.join(names)}; ζ = {res.scenario.zeta:g}, no noise; "
             "model features are of the pinion displacement y1 in m):"]
    head = f"  {'feature':<9}{'PCC':>7}{'record':>12}" + "".join(f"{n:>12}" for n in names) + "   nearest"
    free = [s for s in scored if _indicator(s.feature) in SCALE_FREE][:top]
    for title, rows in (("top-ranked features", scored[:top]),
                        ("top-ranked scale-free features (independent of the record's units; starred metrics left out, "
                         "the model's being normalised by its perfect record)", free)):
        lines += [f" {title}:", head]
        for s in rows:
            i = FEATURE_NAMES.index(s.feature)
            v = float(values[i])
            m = model[i]
            near = names[int(np.nanargmin(np.abs(m - v)))] if math.isfinite(v) else "-"
            lines.append(f"  {s.feature:<9}{s.pcc_mean:>7.3f}{v:>12.4g}" + "".join(f"{x:>12.4g}" for x in m)
                         + f"   {near}")
    idx = [FEATURE_NAMES.index(s.feature) for s in free]
    per, med, lo, hi = damage_position(model[idx], res.labels, values[idx])
    used = int(np.isfinite(per).sum())
    lines.append(" estimated position on the model's damage scale (largest pitted-area fraction; per feature, where the "
                 "model's curve through the conditions reaches the record's value; median of the "
                 f"{len(idx)} scale-free features above, range over them): "
                 + (f"{med:.3g} ({lo:.3g}–{hi:.3g}), {used} of {len(idx)} features inside the model's range"
                    if used else "none of them inside the model's range"))
    return lines


def run_features(args: argparse.Namespace, out: TextIO = sys.stdout, err: TextIO = sys.stderr) -> int:
    """The ``features`` command (see the module docstring)."""
    from .features import FEATURE_NAMES

    if args.tach is None and args.pulses_per_rev is not None:
        raise InputError("--pulses-per-rev", "is the tachometer's pulses per revolution: give it with --tach NAME")
    if args.tacho_less and args.shaft_hz is None:
        raise InputError("--tacho-less", "needs a guess of the shaft speed: give --shaft-hz F (within ±25 %)")
    args.pulses_per_rev = 1 if args.pulses_per_rev is None else args.pulses_per_rev
    out_path = None if args.out is None else check_out(args.out, [args.file, args.reference])
    a = _analyse(args.file, args)
    ref = None
    if args.reference is not None:
        try:
            ref = _analyse(args.reference, args)
        except InputError as e:
            raise InputError(f"--reference {e.field}", e.message) from None
    values = comparable_features(a.signals, None if ref is None else ref.signals, a.record.field_of(a.channel))

    text = "feature,value\n" + "".join(f"{n},{float(v)!r}\n" for n, v in zip(FEATURE_NAMES, values, strict=True))
    say = out if args.out else err
    if out_path is not None:
        try:
            out_path.write_text(text)
        except OSError as e:
            raise InputError("--out", f"cannot write {args.out}: {e.strerror or e}") from None
    else:
        out.write(text)
    tr, sig = a.tracking, a.signals
    if tr.method == "tachometer":
        how = f"tachometer {args.tach!r}, {args.pulses_per_rev} pulse(s) per revolution"
    elif tr.method == "constant speed":
        how = f"constant shaft speed {args.shaft_hz:g} Hz"
    elif tr.method == "mesh phase":
        how = f"its mesh harmonics (tacho-less, from a speed guess of {args.shaft_hz:g} Hz)"
    else:
        how = f"the record's shaft angle channel {_GEARVIZ_ANGLE!r}"
    lines = [f"{a.record.name}, channel {a.channel!r}: {a.record.n} samples at {a.record.fs:.6g} Hz; order tracked by "
             f"{how}; {tr.n_rev} whole revolutions at {tr.shaft_freq:.5g} Hz mean ({tr.speed_min:.5g}–"
             f"{tr.speed_max:.5g} Hz); {sig.points_per_rev} points per revolution, Z1 = {sig.Z1}"
             + (f"; time-synchronous average over {tr.n_rev} revolutions" if a.tsa else ""),
             f"angle: {a.accuracy}",
             "starred gear metrics (F28, F30, F32, F34, F36) normalised by "
             + (f"the reference record {ref.record.name}" if ref is not None
                else "the record itself (no --reference): each equals its unstarred metric")]
    if args.out:
        lines.append(f"wrote {len(FEATURE_NAMES)} features -> {args.out}")
    lines.append(f"F23 (mean spectral amplitude) at the model's record length ({MODEL_LINES} spectral lines; the "
                 f"record's signals have {_lines(sig)})")
    lines += model_comparison(values)
    say.write("\n".join(lines) + "\n")
    return 0


def _whole(lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number in [{lo}, {hi}], got {text[:40]!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be a whole number in [{lo}, {hi}], got {v}")
        return v
    return parse


def _number(lo: float, hi: float, unit: str):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number in [{lo:g}, {hi:g}] {unit}, got {text[:40]!r}") from None
        if not (math.isfinite(v) and lo <= v <= hi):
            raise argparse.ArgumentTypeError(f"must be a number in [{lo:g}, {hi:g}] {unit}, got {text[:40]!r}")
        return v
    return parse


def _one_line_error(prog: str):
    def error(message: str) -> None:
        print(f"{prog}: error: {message}", file=sys.stderr)
        sys.exit(2)
    return error


def _add_features(sub: argparse._SubParsersAction) -> None:
    """Register ``gearviz features`` on the CLI's subparsers."""
    p = sub.add_parser("features", help="the 114 features of a measured record (CSV/WAV/MAT/NPZ), order-tracked, "
                                        "beside the model study",
                       description="Read a measured record, order-track it, write the 114 features as "
                                   "feature,value rows and set them beside the default model study.")
    p.add_argument("file", nargs="+", help="record: .csv (header row, time column t or --fs), .wav (channels ch0, "
                                           "ch1, …), .mat (MATLAB v4–v7) or .npz (as gearviz simulate --out writes); "
                                           "several records, or a folder, for an ensemble (--labels)")
    p.add_argument("--channel", default=None, metavar="NAME", help="vibration channel (default: y1, or the only other channel)")
    p.add_argument("--fs", type=_number(*FS_RANGE, "Hz"), default=None, metavar="HZ",
                   help="sampling rate [Hz] of a file without a time column")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--tach", default=None, metavar="NAME", help="tachometer pulse-train channel (rising edges)")
    g.add_argument("--shaft-hz", type=_number(*SHAFT_HZ_RANGE, "Hz"), default=None, metavar="F",
                   help="constant shaft (pinion) speed [Hz], when there is no tachometer")
    p.add_argument("--tacho-less", action="store_true",
                   help="no tachometer: follow the shaft speed from the mesh harmonics; --shaft-hz F is then only a "
                        "guess (within ±25 %%)")
    p.add_argument("--pulses-per-rev", type=_whole(*PPR_RANGE), default=None, metavar="N",
                   help="tachometer pulses per shaft revolution (default 1)")
    p.add_argument("--z1", type=_whole(*Z1_RANGE), default=19, metavar="N", help="pinion teeth (mesh order; default 19)")
    p.add_argument("--reference", default=None, metavar="FILE",
                   help="healthy record (same channels and options) normalising the starred gear metrics")
    p.add_argument("--tsa", action="store_true", help="time-synchronous average over the revolutions first")
    p.add_argument("--out", default=None, metavar="FILE.csv", help="write the feature,value rows here (default stdout)")
    from .ensemble_cli import add_ensemble_arguments  # several records: a run-to-failure ensemble

    add_ensemble_arguments(p)
    p.error = _one_line_error(p.prog)  # one line, exit 2, as the command's other errors
    p.set_defaults(func=_cmd_features)


def _cmd_features(args: argparse.Namespace) -> int:
    from .ensemble_cli import is_ensemble, run_ensemble  # several records: a run-to-failure ensemble

    if is_ensemble(args):
        return run_ensemble(args)
    args.file = args.file[0]
    try:
        return run_features(args)
    except OSError as e:
        raise InputError(args.file, f"cannot read: {e.strerror or e}") from None
