"""How close the order tracker brings a varying-speed record to the constant-speed one: the table of
``docs/measured.md`` ("Accuracy of the angle").

The records are those of ``tests/core/test_order_tracking.py`` (``tests/core/tracking_records.py``): the model's
severe gear (``gearviz simulate --level severe``: its steady state, band-limited at shaft order 1200), played back
at 100 kHz over 8 revolutions at a varying speed, noise-free, with a tachometer of N pulses per revolution
(10 µs edges, optionally jittered). For each profile, pulse count and method the worst relative deviation of
F8–F11 of RAW, RES, DIFF and FSB from the *constant-speed record analysed by the same method* (same pulse
phase, same grid of 3375 points per revolution) is printed, with the feature. Methods:

* ``PCHIP + linear`` / ``PCHIP + cubic``: the tracker as it was — angle between pulses by
  ``scipy.interpolate.PchipInterpolator`` of angle against time, the samples interpolated onto the grid linearly
  (``order_resample(method="linear")``) or by the periodic cubic spline of the samples (its default);
* ``spline``: the pulse map (quintic or cubic spline of time against angle), band-limited resampling, no
  refinement (``analyse(..., refine=False)``);
* ``spline + refinement``: the default (mesh-harmonic refinement, synchronous pulse-spline error removed);
* ``tacho-less``: no tachometer, the speed guessed 10 % high (``analyse(..., shaft_hz=…, tacho_less=True)``);
  its angle 0 is arbitrary, so its grid is not the reference's.

Run on demand (about a minute)::

    python benchmarks/bench_tracking_accuracy.py [--markdown]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.interpolate import PchipInterpolator

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "core"))
from tracking_records import PROFILES, TWO_PI, Truth, make_record, worst  # noqa: E402

from gearviz.features import feature_matrix  # noqa: E402
from gearviz.ordertrack import analyse, pulse_times, record_features  # noqa: E402
from gearviz.signals import make_signals  # noqa: E402

P = 3375
METHODS = ("PCHIP + linear", "PCHIP + cubic", "spline", "spline + refinement", "tacho-less")


def _old(d: dict, ppr: int, method: str) -> np.ndarray:
    """The tracker as it was: PCHIP angle from the first pulse's sample, then ``order_resample``."""
    rec = d["record"]
    times, index = pulse_times(rec.t, rec.channels["tach"])
    angle = TWO_PI * np.arange(times.size) / ppr
    n_rev = (times.size - 1) // ppr
    start = int(index[0])
    th = PchipInterpolator(times, angle, extrapolate=True)(rec.t[start:])
    keep = th < th[0] + TWO_PI * n_rev - 1e-9
    s = make_signals(rec.t[start:][keep], th[keep], rec.channels["vib"][start:][keep], n_rev=n_rev,
                     points_per_rev=P, method="linear" if method == "PCHIP + linear" else "cubic")
    return feature_matrix([s], s.fs)[:, 0]


def features(truth: Truth, profile: str, ppr: int, jitter: float, method: str) -> np.ndarray:
    if method == "tacho-less":
        d = make_record(truth, profile, tach=False)
        return record_features(analyse(d["record"], "vib", shaft_hz=1.1 * truth.f0, tacho_less=True,
                                       points_per_rev=P).signals)
    d = make_record(truth, profile, ppr, jitter)
    if method.startswith("PCHIP"):
        return _old(d, ppr, method)
    return record_features(analyse(d["record"], "vib", tach="tach", pulses_per_rev=ppr, points_per_rev=P,
                                   refine=method != "spline", tolerance=0.5).signals)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    args = parser.parse_args()
    t_start = time.perf_counter()
    truth = Truth()
    refs = {(ppr, m): features(truth, "constant", ppr, 0.0, m) for ppr in (1, 10, 60) for m in METHODS
            if m != "tacho-less" or ppr == 1}
    # the constant-speed record, tracked, against the model's own chain on the tracker's grid (angle 0 = 1st pulse)
    d0 = make_record(truth, "constant", 1)
    g = d0["first_pulse"] + TWO_PI * 7 * np.arange(7 * P) / (7 * P)
    s = make_signals(np.arange(g.size) / (P * truth.f0), g, truth(g), n_rev=7, points_per_rev=P)
    model = feature_matrix([s], s.fs)[:, 0]
    rows = []
    for profile in [p for p in PROFILES if p != "constant"]:
        for ppr in (1, 10, 60):
            for jitter in (0.0, 20e-6):
                cells = []
                for m in METHODS:
                    if m == "tacho-less" and (ppr != 1 or jitter):
                        cells.append("")
                        continue
                    rel, name = worst(features(truth, profile, ppr, jitter, m), refs[(ppr if m != "tacho-less" else 1, m)])
                    cells.append(f"{100 * rel:+.2f} % ({name})")
                rows.append((profile, ppr, f"{jitter * 1e6:g} µs", cells))
    head = ["profile", "ppr", "jitter", *METHODS]
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for profile, ppr, jit, cells in rows:
            print(f"| {profile} | {ppr} | {jit} | " + " | ".join(c or "—" for c in cells) + " |")
    else:
        print(f"{'profile':<28}{'ppr':>4}{'jitter':>8}  " + "".join(f"{m:>26}" for m in METHODS))
        for profile, ppr, jit, cells in rows:
            print(f"{profile:<28}{ppr:>4}{jit:>8}  " + "".join(f"{c or '—':>26}" for c in cells))
    for ppr in (1, 10, 60):
        a = analyse(make_record(truth, "constant", ppr)["record"], "vib", tach="tach", pulses_per_rev=ppr,
                    points_per_rev=P)
        if ppr == 1:
            rel, name = worst(record_features(a.signals), model)
            print(f"constant-speed record, spline + refinement, 1 ppr, against the model's own chain on the same grid: "
                  f"{100 * rel:+.3f} % ({name})")
        print(f"constant speed, {ppr} ppr: {a.tracking.accuracy_text()}")
    print(f"({time.perf_counter() - t_start:.0f} s)")


if __name__ == "__main__":
    main()
