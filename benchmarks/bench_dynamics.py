"""Benchmark: the dynamic model's fast solver against the solve_ivp reference (docs/model.md §5).

For one record (default parameters: 4 revolutions at 100 kHz) on the real default mesh stiffness
(``gearviz.stiffness``; a synthetic rectangular wave if that is not importable) it prints:

* the median wall time of the fast solver (warm: stiffness table cached; and cold: tabulated), of the
  reference with BDF and with Radau (few repeats: tens of seconds each), their ratios and the
  relative error RMS(Δ mean-removed y1)/RMS(mean-removed y1) between each pair;
* with ``--accuracy``: fast vs reference (BDF) over ζ ∈ {0, 0.07, 0.15} for the healthy and the
  slight, moderate and severe pitting curves, also with the step-mean-only model for comparison;
* the fast cost for 1, 4, 16 revolutions at 50, 100 and 200 kHz.

    python benchmarks/bench_dynamics.py [--quick] [--accuracy] [--accuracy-revs 1] [--repeat 21]
                                        [--ref-repeat 1] [--rtol 1e-10]

``--quick`` skips Radau (the slowest part, ~3× BDF).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from gearviz.dynamics import DynamicsConfig, DynamicsParams, DynamicsResult, simulate


def stiffness(level: str = "perfect") -> tuple[Any, float, Any, str]:
    """(kt, kbar, geometry, description): the real curve if gearviz.stiffness imports, else synthetic."""
    from gearviz.geometry import derive

    geo = derive()
    try:
        from gearviz.pitting import preset_layout
        from gearviz.stiffness import mean_healthy_stiffness, mesh_stiffness

        layout = None if level == "perfect" else preset_layout(level, geo, n=3)
        return mesh_stiffness(geo, layout), mean_healthy_stiffness(geo), geo, f"gearviz.stiffness ({level})"
    except Exception as exc:  # noqa: BLE001 - any failure falls back to the synthetic curve
        print(f"[gearviz.stiffness unavailable ({exc!r}); using the synthetic rectangular wave]")

        class Rect:
            def __init__(self, reduced: float) -> None:
                d = 2 * np.pi / 19
                self.jump_angles = np.sort(np.concatenate([np.arange(19) * d, np.arange(19) * d + 0.602 * d]))
                self.reduced = reduced

            def __call__(self, theta: np.ndarray) -> np.ndarray:
                th = np.mod(theta, 2 * np.pi)
                j = np.minimum(np.floor(th / (2 * np.pi / 19)).astype(int), 18)
                ph = th / (2 * np.pi / 19) - j
                k = np.where(ph < 0.602, 1.860e9, 1.116e9)
                return np.where(j == 3, k * (1 - self.reduced), k)

        red = {"perfect": 0.0, "slight": 0.03, "moderate": 0.06, "severe": 0.12}[level]
        return Rect(red), 1.557e9, geo, f"synthetic rectangular wave ({level})"


def timed(fn: Callable[[], DynamicsResult], repeat: int) -> tuple[float, DynamicsResult, float]:
    """Median wall time [s] over ``repeat`` calls, the last result, the minimum time [s]."""
    ts = []
    res = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = fn()
        ts.append(time.perf_counter() - t0)
    assert res is not None
    return statistics.median(ts), res, min(ts)


def rel_err(a: DynamicsResult, b: DynamicsResult) -> float:
    x = a.y1 - a.y1.mean()
    y = b.y1 - b.y1.mean()
    return float(np.sqrt(np.mean((x - y) ** 2)) / np.sqrt(np.mean(y**2)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the Radau reference")
    ap.add_argument("--accuracy", action="store_true", help="fast vs reference over ζ ∈ {0, 0.07, 0.15}")
    ap.add_argument("--accuracy-revs", type=int, default=1, help="revolutions of the accuracy records (default 1)")
    ap.add_argument("--repeat", type=int, default=21, help="repeats of the fast solver (default 21)")
    ap.add_argument("--ref-repeat", type=int, default=1, help="repeats of each reference solve (default 1)")
    ap.add_argument("--rtol", type=float, default=1e-10, help="reference relative tolerance (default 1e-10)")
    a = ap.parse_args()

    kt, kbar, geo, what = stiffness()
    p: DynamicsParams = DynamicsConfig().snapshot(geo)
    print(f"record: {p.n_rev} revolutions at {p.fs / 1e3:g} kHz, default parameters, stiffness: {what}")

    # ---- one record: fast (cold, warm), BDF, Radau ---------------------------------------------
    t0 = time.perf_counter()
    simulate(kt, kbar, p)
    cold = time.perf_counter() - t0
    t_fast, fast, t_min = timed(lambda: simulate(kt, kbar, p), a.repeat)
    print(f"fast: median {t_fast * 1e3:.2f} ms (min {t_min * 1e3:.2f} ms, {a.repeat} repeats; "
          f"first call incl. stiffness tabulation {cold * 1e3:.1f} ms), {fast.t.size} samples at "
          f"{fast.fs:.2f} Hz, {fast.info['n_split_steps']} split steps/rev, {fast.info['n_nodes']} Chebyshev nodes "
          f"(check error {fast.info['interp_check_error']:.1e})")
    refs: dict[str, tuple[float, DynamicsResult]] = {}
    for solver in ("BDF",) + (() if a.quick else ("Radau",)):
        t_ref, ref, _ = timed(lambda s=solver: simulate(kt, kbar, p, method="reference", solver=s, rtol=a.rtol),
                           a.ref_repeat)
        refs[solver] = (t_ref, ref)
        print(f"reference {solver}: median {t_ref:.1f} s ({a.ref_repeat} repeat(s), rtol {a.rtol:g}, "
              f"{ref.info['nfev']} RHS calls, {ref.info['pieces']} pieces) → fast is {t_ref / t_fast:,.0f}× faster; "
              f"relative error fast vs {solver}: {rel_err(fast, ref):.2e}")
    if len(refs) == 2:
        print(f"relative difference BDF vs Radau: {rel_err(refs['BDF'][1], refs['Radau'][1]):.2e}")
    print(f"mean y1 {fast.y1.mean() * 1e6:.5f} µm (static −M1/(Rb1 k1) = {fast.y1_static * 1e6:.5f} µm), "
          f"RMS fluctuation {fast.y1.std() * 1e9:.3f} nm")

    # ---- accuracy table over ζ ---------------------------------------------------------------
    if a.accuracy:
        print(f"\naccuracy, {a.accuracy_revs} revolution(s) at {p.fs / 1e3:g} kHz, reference BDF rtol {a.rtol:g}:")
        print(f"{'curve':10s} {'ζ':>5s} {'fast':>10s} {'step-mean':>10s} {'fast ms':>8s} {'BDF s':>7s}")
        for level in ("perfect", "slight", "moderate", "severe"):
            ktl, kbl, _, _ = stiffness(level)
            for zeta in (0.0, 0.07, 0.15):
                q = p.replace(zeta=zeta, n_rev=a.accuracy_revs)
                tf, f, _ = timed(lambda q=q, ktl=ktl, kbl=kbl: simulate(ktl, kbl, q), 5)
                fm = simulate(ktl, kbl, q, step_model="mean")
                tr, r, _ = timed(lambda q=q, ktl=ktl, kbl=kbl: simulate(ktl, kbl, q, method="reference", rtol=a.rtol), 1)
                print(f"{level:10s} {zeta:5.2f} {rel_err(f, r):10.2e} {rel_err(fm, r):10.2e} {tf * 1e3:8.2f} {tr:7.1f}")

    # ---- fast cost over record length and rate -----------------------------------------------
    print("\nfast solver, median ms (stiffness table cached):")
    rates = (50e3, 100e3, 200e3)
    print(f"{'revs':>5s} " + " ".join(f"{r / 1e3:>8.0f}k" for r in rates))
    for n_rev in (1, 4, 16):
        row = []
        for fs in rates:
            q = p.replace(n_rev=n_rev, fs=fs)
            simulate(kt, kbar, q)
            row.append(timed(lambda q=q: simulate(kt, kbar, q), max(5, a.repeat // 2))[0] * 1e3)
        print(f"{n_rev:5d} " + " ".join(f"{v:9.2f}" for v in row))
    q = p.replace(n_rev=4)
    t_chain, _, _ = timed(lambda: simulate(kt, kbar, q, tile=False), max(5, a.repeat // 2))
    print(f"(4 revolutions chained through the recurrence instead of tiled, tile=False: {t_chain * 1e3:.2f} ms)")


if __name__ == "__main__":
    main()
