"""Timing of a measured record → 114 features: 10 s at 50 kHz (500,000 samples), order-tracked.

Target: ≤ 0.5 s (median) from the record to the features with the mesh-harmonic refinement on (tachometer
edges and checks, quintic and cubic pulse maps assessed, refinement passes, band-limited resampling,
decomposition, 114 features). Run on demand::

    python benchmarks/bench_measured.py [--reps 7] [--tsa]

The record: a gear-like vibration (mesh harmonics, a once-per-revolution dip at one tooth, 20 dB noise) at a
shaft speed varying ±5 % around 30 Hz, and a 1-pulse-per-revolution tachometer. It prints the median (min,
max) of the in-memory analysis with and without the refinement side by side, the stages, then reading each
format (CSV, WAV, MAT, NPZ) and analysing, and the one-off cost of the default model study the CLI sets the
record beside. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.io
from scipy.io import wavfile

from gearviz.measured import Record, read_record
from gearviz.ordertrack import analyse, order_signals, record_features, track_pulses

FS = 50e3
DURATION = 10.0
F0 = 30.0
Z1 = 19


def record() -> dict[str, np.ndarray]:
    n = int(DURATION * FS)
    t = np.arange(n) / FS
    theta = 2 * np.pi * F0 * (t - 0.05 * DURATION / (2 * np.pi) * (np.cos(2 * np.pi * t / DURATION) - 1.0))
    rng = np.random.default_rng(0)
    y = sum(1e-8 / h * np.cos(h * Z1 * theta + h) for h in range(1, 6))
    tooth = np.mod(theta, 2 * np.pi) - 2 * np.pi * 7 / Z1
    y = y - 3e-9 * np.exp(-(tooth / 0.05) ** 2) * np.cos(Z1 * theta)
    y = y + rng.standard_normal(n) * np.sqrt(np.var(y) / 100)
    phase = np.mod(theta, 2 * np.pi)
    tach = 5.0 * (phase < 0.3)     # a square 1-per-revolution pulse (edges quantised to a sample)
    tach = np.convolve(tach, np.ones(3) / 3, mode="same")  # ~ 40 µs edges: sub-sample edge times
    return {"t": t, "vib": y, "tach": tach}


def timed(fn, reps: int) -> tuple[float, float, float]:
    fn()  # warm-up
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), min(ts), max(ts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=7)
    parser.add_argument("--tsa", action="store_true", help="also time-synchronous averaging")
    args = parser.parse_args()
    d = record()
    rec = Record(name="bench", fmt="npz", t=d["t"], fs=FS, channels={"vib": d["vib"], "tach": d["tach"]})

    def in_memory(refine: bool = True) -> np.ndarray:
        return record_features(analyse(rec, "vib", tach="tach", tsa=args.tsa, refine=refine).signals)

    a = analyse(rec, "vib", tach="tach", tsa=args.tsa)
    print(f"record: {rec.n} samples at {FS:g} Hz, {a.tracking.n_rev} revolutions at {a.tracking.speed_min:.4g}–"
          f"{a.tracking.speed_max:.4g} Hz, {a.signals.points_per_rev} points/rev, TSA {args.tsa}")
    print(f"angle: {a.tracking.accuracy_text()}")
    on = timed(in_memory, args.reps)
    off = timed(lambda: in_memory(False), args.reps)
    print(f"in memory → 114 features: refinement on  median {on[0]:.3f} s (min {on[1]:.3f}, max {on[2]:.3f}); "
          f"target ≤ 0.5 s")
    print(f"                          refinement off median {off[0]:.3f} s (min {off[1]:.3f}, max {off[2]:.3f}); "
          f"on/off {on[0] / off[0]:.2f}")
    tr = track_pulses(rec.t, rec.channels["tach"], 1, y=rec.channels["vib"])
    sig = order_signals(rec.channels["vib"], tr, Z1, tsa=args.tsa)
    stages = {
        "tachometer edges and checks, pulse maps, refinement": lambda: track_pulses(rec.t, rec.channels["tach"], 1,
                                                                                    y=rec.channels["vib"]),
        "the same without refinement (residual measured)": lambda: track_pulses(rec.t, rec.channels["tach"], 1,
                                                                                y=rec.channels["vib"], refine=False),
        "decomposition (record on the grid reused)": lambda: order_signals(rec.channels["vib"], tr, Z1, tsa=args.tsa),
        "114 features": lambda: record_features(sig),
    }
    for name, fn in stages.items():
        m, _, _ = timed(fn, args.reps)
        print(f"  of which {name}: median {m:.3f} s")

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        files = {
            "csv": root / "r.csv", "wav": root / "r.wav", "mat": root / "r.mat", "npz": root / "r.npz"}
        np.savetxt(files["csv"], np.column_stack([d["t"], d["vib"], d["tach"]]), delimiter=",", header="t,vib,tach",
                   comments="", fmt="%.10g")
        k = 0.5 * 32768 / np.abs(d["vib"]).max()
        wavfile.write(files["wav"], int(FS), np.column_stack([np.round(d["vib"] * k),
                                                              np.round(d["tach"] * 6000)]).astype(np.int16))
        scipy.io.savemat(files["mat"], {"vib": d["vib"], "tach": d["tach"], "fs": FS})
        np.savez(files["npz"], **d)
        for fmt, path in files.items():
            names = ("ch0", "ch1") if fmt == "wav" else ("vib", "tach")

            def from_file(path: Path = path, names: tuple = names) -> np.ndarray:
                r = read_record(path, names)
                return record_features(analyse(r, names[0], tach=names[1], tsa=args.tsa).signals)
            m, lo, hi = timed(from_file, args.reps)
            print(f"{fmt} ({path.stat().st_size / 2**20:.1f} MiB) read + → 114 features: median {m:.3f} s "
                  f"(min {lo:.3f}, max {hi:.3f})")

    from gearviz.pipeline import Pipeline
    from gearviz.scenario import Scenario
    t0 = time.perf_counter()
    Pipeline().run(Scenario())
    print(f"default model study (the CLI's comparison, once per command): {time.perf_counter() - t0:.3f} s")


if __name__ == "__main__":
    main()
