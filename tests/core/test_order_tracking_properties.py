"""Property tests of the order tracker's parts: the band-limited resampler against the analytic resampling of a
band-limited periodic signal, and the tracker's refusals for any time scale (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gearviz.angle import PASSBAND, AngleMap, Upsampled
from gearviz.errors import InputError
from gearviz.measured import Record
from gearviz.ordertrack import analyse

TWO_PI = 2.0 * math.pi


@st.composite
def warped_signals(draw):
    """A random band-limited periodic signal of the shaft angle, sampled at a random smooth speed."""
    f0 = 10.0
    fs = draw(st.sampled_from([1000.0, 2000.0, 3200.0]))
    revs = draw(st.integers(3, 6))
    depth = draw(st.floats(0.0, 0.2))
    cycles = draw(st.integers(1, 3))
    phi = draw(st.floats(0.0, TWO_PI))
    # highest order: inside the passband at the fastest instantaneous speed
    q_top = int(PASSBAND * 0.5 * fs / (f0 * (1 + depth * cycles / revs * revs)))
    q_top = max(2, min(q_top, 60))
    orders = draw(st.lists(st.integers(1, q_top), min_size=1, max_size=8, unique=True))
    amps = draw(st.lists(st.floats(0.1, 1.0), min_size=len(orders), max_size=len(orders)))
    phases = draw(st.lists(st.floats(0.0, TWO_PI), min_size=len(orders), max_size=len(orders)))
    return f0, fs, revs, depth, cycles, phi, np.array(orders), np.array(amps), np.array(phases)


def _theta(t, f0, T, depth, cycles, phi):
    """θ(t) = 2π f0 (t + depth·T/(2π·cycles)·(sin(2π·cycles·t/T + φ) − sin φ)): speed f0·(1 + depth·cos(…))."""
    w = TWO_PI * cycles / T
    return TWO_PI * f0 * (t + depth / w * (np.sin(w * t + phi) - math.sin(phi)))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(warped_signals())
def test_resampler_matches_the_analytic_resampling(sig) -> None:
    """y(θ(t)) sampled at fs, read back at the times of a uniform angle grid (exact inverse of θ(t)), equals the
    Fourier series at the grid angles within 1e-3 of its amplitude sum (away from the record's ends)."""
    f0, fs, revs, depth, cycles, phi, q, a, p = sig
    T = revs / f0
    t = np.arange(int(T * fs)) / fs
    y = np.cos(np.outer(_theta(t, f0, T, depth, cycles, phi), q) + p) @ a
    theta_end = float(_theta(t[-1], f0, T, depth, cycles, phi))

    def time_of(th: np.ndarray) -> np.ndarray:
        tau = th / (TWO_PI * f0)
        for _ in range(50):
            w = TWO_PI * cycles / T
            tau = tau - (_theta(tau, f0, T, depth, cycles, phi) - th) / (TWO_PI * f0 * (1 + depth * np.cos(w * tau + phi)))
        return tau

    margin = 40 * TWO_PI * f0 * (1 + depth) / fs                      # 40 samples of angle at each end
    grid = margin + (theta_end - 2 * margin) * np.arange(2000) / 2000
    amap = AngleMap(time_of, theta_end)
    got = Upsampled(0.0, fs, y)(amap(grid))
    want = np.cos(np.outer(grid, q) + p) @ a
    assert np.max(np.abs(got - want)) < 1e-3 * a.sum()


def _small(fs: float = 20e3, f0: float = 25.0, revs: float = 6.4) -> dict:
    t = np.arange(int(revs / f0 * fs)) / fs
    th = TWO_PI * f0 * t
    return {"t": t, "vib": np.cos(19 * th) + 0.2 * np.cos(38 * th), "tach": 5.0 * (np.mod(th, TWO_PI) < 1.0)}


@settings(max_examples=30, deadline=None)
@given(st.integers(-300, 300), st.sampled_from([{"tach": "tach"}, {"shaft_hz": 25.0},
                                                {"shaft_hz": 25.0, "tacho_less": True}]))
def test_any_time_scale_is_tracked_or_refused_by_name(exponent: int, source: dict) -> None:
    """Times scaled by 10^e: the record is analysed (a rate inside [1 Hz, 1 GHz], speed scaled alike) or refused
    with an InputError naming the time column — never another exception."""
    d = _small()
    scale = 10.0 ** exponent
    t = d["t"] * scale
    rec = Record(name="r.csv", fmt="csv", t=t, fs=20e3 / scale, channels={"vib": d["vib"], "tach": d["tach"]},
                 time_from_file=True)
    kw = dict(source)
    if "shaft_hz" in kw:
        kw["shaft_hz"] = 25.0 / scale
    fs = 20e3 / scale
    try:
        a = analyse(rec, "vib", **kw)
    except InputError as e:
        assert e.field in ("r.csv, column 't'", "shaft_hz", "--shaft-hz", "r.csv", "r.csv, column 'tach'"), e
        if not 1.0 <= fs <= 1e9:
            assert e.field in ("r.csv, column 't'", "shaft_hz", "--shaft-hz")
        return
    assert 1.0 <= fs <= 1e9 and a.tracking.n_rev >= 2
