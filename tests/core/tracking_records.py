"""Records of the model's severe gear played back at a varying shaft speed: the truth of the order-tracking tests.

The truth ``y(θ)`` is the model's one-revolution steady state (``gearviz.simulate(layout="severe")`` at 100 kHz,
the record ``gearviz simulate --level severe`` writes) as its Fourier series, cut at shaft order
:data:`Q_MAX` (a real acquisition's anti-alias filter: at +10 % speed the record's Nyquist order falls to
1514) and evaluated between the model's samples band-limited (the series zero-padded 16× by the FFT, then a
periodic cubic spline on that fine grid: error < 1e-9 of the r.m.s.). A record is ``y(θ(t))`` sampled at
100 kHz over 8 revolutions for a speed profile whose angle ``θ(t)`` has a closed form, with a tachometer of
``N`` pulses per revolution at ``θ = 2πk/N + PULSE_PHASE`` (edge times by Newton's method on the closed form,
then optionally jittered) drawn with 10 µs tanh edges. Used by ``tests/core/test_order_tracking.py`` and
``benchmarks/bench_tracking_accuracy.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

import gearviz
from gearviz.features import FEATURE_NAMES
from gearviz.measured import Record

TWO_PI = 2.0 * math.pi
FS = 100e3
REVS = 8.0
Q_MAX = 1200
PULSE_PHASE = 0.3            # rad: the first pulse's angle on the truth
DISPERSION = [FEATURE_NAMES.index(f"{s}-F{i}") for s in ("RAW", "RES", "DIFF", "FSB") for i in (8, 9, 10, 11)]


class Truth:
    """The model's severe steady state as a band-limited periodic function of the pinion angle [m]."""

    def __init__(self, level: str = "severe", q_max: int = Q_MAX, oversample: int = 16) -> None:
        sim = gearviz.simulate(layout=level, dynamics={"n_rev": 1, "fs": FS})
        self.f0 = float(sim.record.f_shaft)
        y = sim.y1 - sim.y1.mean()
        spec = np.fft.rfft(y)
        spec[q_max + 1:] = 0.0
        n = oversample * y.size
        fine = np.fft.irfft(spec, n=n) * oversample
        self._spline = CubicSpline(TWO_PI * np.arange(n + 1) / n, np.append(fine, fine[0]), bc_type="periodic")

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        return self._spline(np.mod(theta, TWO_PI))


@dataclass(frozen=True)
class Profile:
    """Shaft speed ``f0·s(τ)``, ``τ = t/T`` over the record of duration ``T``; ``theta`` its closed-form angle."""

    name: str
    kind: str
    depth: float = 0.0
    seed: int = 0

    def _walk(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rng = np.random.default_rng(self.seed)
        j = np.arange(1, 3, dtype=float)                       # 1 and 2 cycles over the record, Brownian 1/j
        a = rng.standard_normal(j.size) / j
        ph = rng.uniform(0, TWO_PI, j.size)
        tau = np.linspace(0, 1, 2001)
        peak = np.max(np.abs(np.sin(TWO_PI * np.outer(tau, j) + ph) @ a - np.sin(ph) @ a))
        return j, a * self.depth / peak, ph

    def speed(self, tau: np.ndarray) -> np.ndarray:
        if self.kind == "constant":
            return np.ones_like(tau)
        if self.kind == "sine":
            return 1.0 + self.depth * np.sin(TWO_PI * tau + 0.7)
        if self.kind == "ramp":
            return 1.0 + self.depth * tau
        j, a, ph = self._walk()
        return 1.0 + np.sin(TWO_PI * np.outer(tau, j) + ph) @ a - np.sin(ph) @ a

    def turns(self, tau: np.ndarray) -> np.ndarray:
        """``∫₀^τ s dτ'`` (revolutions per ``f0·T``), closed form."""
        if self.kind == "constant":
            return tau.copy()
        if self.kind == "sine":
            return tau - self.depth / TWO_PI * (np.cos(TWO_PI * tau + 0.7) - math.cos(0.7))
        if self.kind == "ramp":
            return tau + 0.5 * self.depth * tau ** 2
        j, a, ph = self._walk()
        return tau - (np.cos(TWO_PI * np.outer(tau, j) + ph) - np.cos(ph)) @ (a / (TWO_PI * j)) - tau * (np.sin(ph) @ a)


PROFILES: dict[str, Profile] = {p.name: p for p in (
    Profile("constant", "constant"),
    Profile("sine ±2 %", "sine", 0.02),
    Profile("sine ±5 %", "sine", 0.05),
    Profile("sine ±10 %", "sine", 0.10),
    Profile("ramp +10 %/s", "ramp", 0.0),          # depth set from the duration below
    Profile("ramp +10 % over the record", "ramp", 0.10),
    Profile("random walk ±5 %", "walk", 0.05, seed=4),
)}


def _duration(truth: Truth, p: Profile) -> tuple[float, Profile]:
    """The record's duration for :data:`REVS` revolutions, and the profile with a per-second ramp resolved."""
    if p.name == "ramp +10 %/s":
        T = REVS / truth.f0
        for _ in range(20):                       # revolutions = f0·T·(1 + depth/2), depth = 0.1·T
            T = REVS / (truth.f0 * (1.0 + 0.05 * T))
        return T, Profile(p.name, "ramp", 0.1 * T)
    T = REVS / (truth.f0 * float(p.turns(np.ones(1))[0]))
    return T, p


def make_record(truth: Truth, profile: str, ppr: int = 1, jitter: float = 0.0, seed: int = 1,
                tach: bool = True) -> dict:
    """``{"record": Record(t, vib[, tach]), "theta": θ(t) (truth angle), "f0", "first_pulse"}``."""
    T, p = _duration(truth, PROFILES[profile])
    t = np.arange(int(round(T * FS))) / FS
    scale = TWO_PI * truth.f0 * T

    def theta_of(tt: np.ndarray) -> np.ndarray:
        return scale * p.turns(tt / T)

    theta = theta_of(t)
    channels = {"vib": truth(theta)}
    first = None
    if tach:
        k = np.arange(math.ceil((theta[0] - PULSE_PHASE) * ppr / TWO_PI + 1e-9),
                      math.floor((theta[-1] - PULSE_PHASE) * ppr / TWO_PI - 1e-9) + 1)
        targets = TWO_PI * k / ppr + PULSE_PHASE
        tau = targets / scale * T                       # Newton on θ(τ) = target
        for _ in range(40):
            tau -= (theta_of(tau) - targets) / (scale / T * p.speed(tau / T))
        tau = tau + jitter * np.random.default_rng(seed).standard_normal(tau.size)
        width = 0.4 / (ppr * truth.f0 * 1.15)
        x = np.zeros_like(t)
        for tk in tau:
            sl = slice(max(0, np.searchsorted(t, tk - 1e-4)), np.searchsorted(t, tk + width + 1e-4))
            x[sl] += 0.5 * (np.tanh((t[sl] - tk) / 10e-6) - np.tanh((t[sl] - tk - width) / 10e-6))
        channels["tach"] = 5.0 * x
        first = float(targets[0])
    rec = Record(name=f"{profile}.npz", fmt="npz", t=t, fs=FS, channels=channels, time_from_file=True)
    return {"record": rec, "theta": theta, "f0": truth.f0, "first_pulse": first}


def worst(got: np.ndarray, ref: np.ndarray) -> tuple[float, str]:
    """Largest relative deviation of F8–F11 of RAW/RES/DIFF/FSB, and the feature's name."""
    rel = got[DISPERSION] / ref[DISPERSION] - 1.0
    i = int(np.argmax(np.abs(rel)))
    return float(rel[i]), FEATURE_NAMES[DISPERSION[i]]
