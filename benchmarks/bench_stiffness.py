"""Benchmark: mesh stiffness k_t over one revolution for the severe preset (docs/model.md §4).

Prints median times of the fast path cold (per-tooth cache empty), warm with one tooth edited, and
a naive evaluation that calls ``scipy.integrate.quad`` for every compliance term at every angle,
with the ratio and the largest relative difference between the two.

    python benchmarks/bench_stiffness.py [--points 64] [--repeat 15] [--naive-periods 19]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from gearviz.geometry import derive
from gearviz.pitting import Pit, preset_layout
from gearviz.stiffness import cache_clear, hertz_stiffness, mesh_stiffness, sample_revolution, section_losses
from gearviz.stiffness import tooth_compliance_quad as tq


def naive_kt(geo, layout, theta):
    """k_t by quad at each angle: Eq. 8 per pair in contact, Eq. 9 summed. No caching, no vectorising."""
    ms = mesh_stiffness(geo, layout)
    _, _, new, old = ms.contributions(theta)
    d = geo.mesh_angle
    out = np.zeros_like(theta)
    for i, th in enumerate(theta):
        for j in (new[i], old[i]):
            if j < 0:
                continue
            phi = np.mod(th - j * d, 2 * np.pi)
            s = geo.s_start + geo.pinion.Rb * phi
            key = ms.keys[j]
            a1p = float(geo.pinion_alpha1(s))
            cp = tq(geo.pinion, geo.E, geo.nu, geo.L, a1p, key).total[0]
            cg = tq(geo.gear, geo.E, geo.nu, geo.L, float(geo.gear_alpha1(s))).total[0]
            dL = section_losses(np.array([geo.pinion.x_of_alpha(-a1p)]), np.array([geo.pinion.h(-a1p)]), geo.L, key)[0]
            out[i] += 1.0 / (1.0 / hertz_stiffness(geo.E, geo.nu, geo.L, dL[0]) + cp + cg)
    return out


def median_ms(fn, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(ts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=64, help="points per mesh period (default 64)")
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--naive-periods", type=int, default=4, help="mesh periods evaluated by the naive path")
    a = ap.parse_args()
    geo = derive()
    layout = preset_layout("severe", geo)
    theta = sample_revolution(a.points, geo)

    def cold():
        cache_clear()
        return mesh_stiffness(geo, layout)(theta)

    counter = iter(range(10**9))

    def warm_edit():
        # a new pit size on tooth 3 each time: only that tooth's curve is recomputed
        r = 0.5 + 0.4 * ((next(counter) % 997) / 997)
        return mesh_stiffness(geo, layout.with_tooth(3, [Pit(4.5, 19.05, r, 0.5)]))(theta)

    cold()
    t_cold = median_ms(cold, a.repeat)
    mesh_stiffness(geo, layout)(theta)
    t_warm = median_ms(warm_edit, a.repeat)
    t_hit = median_ms(lambda: mesh_stiffness(geo, layout)(theta), a.repeat)

    n_naive = a.naive_periods * a.points
    t0 = time.perf_counter()
    k_naive = naive_kt(geo, layout, theta[:n_naive])
    t_naive = (time.perf_counter() - t0) * 1e3 * len(theta) / n_naive
    cache_clear()
    k_fast = mesh_stiffness(geo, layout)(theta[:n_naive])
    err = float(np.max(np.abs(k_fast - k_naive) / k_naive))

    print(f"severe preset, {len(theta)} angles ({a.points} per mesh period), median of {a.repeat}")
    print(f"  cold (cache empty)          {t_cold:8.2f} ms   target <= 50 ms")
    print(f"  warm, one tooth edited      {t_warm:8.2f} ms   target <= 10 ms")
    print(f"  warm, nothing changed       {t_hit:8.2f} ms")
    print(f"  naive quad per angle        {t_naive:8.0f} ms   ({'extrapolated from ' + str(n_naive) + ' angles' if n_naive < len(theta) else 'full'})")  # noqa: E501
    print(f"  ratio naive / cold          {t_naive / t_cold:8.0f} x")
    print(f"  ratio naive / warm edit     {t_naive / t_warm:8.0f} x")
    print(f"  max relative difference fast vs quad: {err:.2e}")


if __name__ == "__main__":
    main()
