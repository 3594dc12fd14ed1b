"""``gearviz features FILE …``: the 114 features of a measured record, set beside the default model study.

    gearviz features FILE [--channel NAME] [--fs HZ] [--tach NAME --pulses-per-rev N | --shaft-hz F [--tacho-less]]
                     [--z1 N] [--reference FILE] [--tsa] [--out FILE.csv]

Writes ``feature,value`` rows (the 114 features in the order of :data:`gearviz.features.FEATURE_NAMES`) to
``--out``, or to stdout without it (then the summary goes to stderr, so stdout stays a clean CSV). The
summary says how the record was tracked (and what the mesh harmonic says of the angle's accuracy), what
normalised the starred gear metrics, and, for the
top-ranked features of the default model study (``Pipeline().run(Scenario())``), the record's value beside
the model's value per condition and the nearest condition. Errors: one line on stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import numpy as np

from .errors import InputError

__all__ = ["run_features", "model_comparison", "damage_position", "SCALE_FREE"]

#: Indicators whose value does not depend on the record's units or scale (ratios, shape factors). The starred
#: gear metrics (F28, F30, F32, F34, F36) are left out: the model's are normalised by its own perfect record.
SCALE_FREE: frozenset[int] = frozenset({12, 13, 14, 15, 16, 17, 18, 22, 27, 29, 31, 33, 35})

_GEARVIZ_ANGLE = "angle"   # the shaft angle channel of `gearviz simulate --out` records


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
    from .measured import read_record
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
    return analyse(rec, channel, tach=args.tach, pulses_per_rev=args.pulses_per_rev, shaft_hz=args.shaft_hz,
                   angle=angle, Z1=args.z1, tsa=args.tsa, tacho_less=args.tacho_less)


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


def model_comparison(values: np.ndarray, top: int = 5) -> list[str]:
    """Lines setting ``values`` (114 features) beside the default model study's top-ranked features.

    Two tables: the ``top`` best-ranked features of ``Pipeline().run(Scenario())`` (model displacement in m:
    a record's values with units compare only if it is a displacement in m) and the ``top`` best-ranked
    scale-free ones (:data:`SCALE_FREE`), which compare whatever the record's units. For each: the PCC, the
    record's value, the model's value per condition, and the condition whose value is nearest.
    """
    from .features import FEATURE_NAMES
    from .pipeline import Pipeline, Scenario

    res = Pipeline().run(Scenario())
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
    from .ordertrack import record_features

    if args.tach is None and args.pulses_per_rev is not None:
        raise InputError("--pulses-per-rev", "is the tachometer's pulses per revolution: give it with --tach NAME")
    if args.tacho_less and args.shaft_hz is None:
        raise InputError("--tacho-less", "needs a guess of the shaft speed: give --shaft-hz F (within ±25 %)")
    args.pulses_per_rev = 1 if args.pulses_per_rev is None else args.pulses_per_rev
    a = _analyse(args.file, args)
    ref = None
    if args.reference is not None:
        ref = _analyse(args.reference, args)
    values = record_features(a.signals, None if ref is None else ref.signals)

    text = "feature,value\n" + "".join(f"{n},{float(v)!r}\n" for n, v in zip(FEATURE_NAMES, values, strict=True))
    say = out if args.out else err
    if args.out:
        try:
            Path(args.out).write_text(text)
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
    lines += model_comparison(values)
    say.write("\n".join(lines) + "\n")
    return 0


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return v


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
    p.add_argument("file", help="record: .csv (header row, time column t or --fs), .wav (channels ch0, ch1, …), "
                                ".mat (MATLAB v4–v7) or .npz (as gearviz simulate --out writes)")
    p.add_argument("--channel", default=None, metavar="NAME", help="vibration channel (default: y1, or the only other channel)")
    p.add_argument("--fs", type=_positive_float, default=None, metavar="HZ",
                   help="sampling rate [Hz] of a file without a time column")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--tach", default=None, metavar="NAME", help="tachometer pulse-train channel (rising edges)")
    g.add_argument("--shaft-hz", type=_positive_float, default=None, metavar="F",
                   help="constant shaft (pinion) speed [Hz], when there is no tachometer")
    p.add_argument("--tacho-less", action="store_true",
                   help="no tachometer: follow the shaft speed from the mesh harmonics; --shaft-hz F is then only a "
                        "guess (within ±25 %%)")
    p.add_argument("--pulses-per-rev", type=_positive_int, default=None, metavar="N",
                   help="tachometer pulses per shaft revolution (default 1)")
    p.add_argument("--z1", type=_positive_int, default=19, metavar="N", help="pinion teeth (mesh order; default 19)")
    p.add_argument("--reference", default=None, metavar="FILE",
                   help="healthy record (same channels and options) normalising the starred gear metrics")
    p.add_argument("--tsa", action="store_true", help="time-synchronous average over the revolutions first")
    p.add_argument("--out", default=None, metavar="FILE.csv", help="write the feature,value rows here (default stdout)")
    p.error = _one_line_error(p.prog)  # one line, exit 2, as the command's other errors
    p.set_defaults(func=_cmd_features)


def _cmd_features(args: argparse.Namespace) -> int:
    try:
        return run_features(args)
    except OSError as e:
        raise InputError(args.file, f"cannot read: {e.strerror or e}") from None
