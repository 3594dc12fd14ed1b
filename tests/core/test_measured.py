"""Measured records: readers, order tracking, TSA, features and ``gearviz features``, on records made to be hard.

The "measured" record is built from the model's severe record: its one-revolution steady state, band-limited
to shaft order 600 (the anti-alias filter of any acquisition; 0.05 % of the power lies above), is the truth
``y(θ)``. It is played back at a shaft speed varying ±5 % sinusoidally over the record, sampled at 50 kHz,
with 20 dB noise and a 1-pulse-per-revolution tachometer whose pulses have 1 µs (r.m.s.) timing jitter and
30 µs edges. The tests set the features the tracker finds beside those of the constant-speed model record
computed by the model's own chain (:func:`gearviz.signals.make_signals`).

The noise (docs/measured.md, "Accuracy"): to measure the *tracker*, the constant-speed model record carries
the **same** noise as the measured one — a band-limited random function of the shaft angle over the whole
record (:class:`AngleNoise`, band-limited at shaft order 600 like the truth: the acquisition's anti-alias
filter band-limits the noise too), added to both. Then whatever differs between the two records' features is
the tracker's doing (the tachometer's jitter, the interpolation between pulses, the resampling), and F8–F11
of all four signals must agree within 1 %. A second test keeps the usual case, independent white noise in
time against the noiseless model, with its honest bound: there the noise itself moves the order statistics
F10/F11 by a few per cent (two noise realisations of the model differ by as much), whatever the tracker.

Why the comparison uses the measured angle grid (measured, not assumed): F10 and F11 (median absolute
deviation, IQR) of this record on ~1700 points per revolution change by up to 4 % when the grid is shifted by
a fraction of a grid step (the signal repeats nearly every mesh period, so the order statistics see about 90
distinct phases); so the model record is evaluated on the angles of the measured grid (the tachometer's
pulse phase and the index of its first pulse are known to the test).
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from scipy.interpolate import CubicSpline
from scipy.io import wavfile

import gearviz
from gearviz.errors import InputError
from gearviz.features import FEATURE_NAMES, feature_matrix
from gearviz.measured import Record, read_record
from gearviz.measured_cli import at_model_length, run_features  # noqa: F401  (the command's entry point is importable)
from gearviz.ordertrack import (
    JITTER_TOLERANCE,
    analyse,
    pulse_times,
    record_features,
    track_constant,
    track_pulses,
)
from gearviz.signals import make_signals, order_resample, order_spectrum

ROOT = Path(__file__).resolve().parents[2]
TWO_PI = 2.0 * math.pi
DISPERSION = [FEATURE_NAMES.index(f"{s}-F{i}") for s in ("RAW", "RES", "DIFF", "FSB") for i in (8, 9, 10, 11)]
FS = 50e3
TACH_PHASE = 0.4        # the tachometer pulses sit at θ = 2πk + TACH_PHASE of the truth's angle
WAV_FULL = 0.5          # the WAV's vibration channel peaks at half of full scale


# --------------------------------------------------------------------------------------------------
# the hard record
# --------------------------------------------------------------------------------------------------
class Truth:
    """The model's severe steady state as a band-limited periodic function of the pinion angle [m]."""

    def __init__(self, q_max: int = 600, oversample: int = 32) -> None:
        sim = gearviz.simulate(layout="severe", dynamics={"n_rev": 1})
        self.f0 = sim.record.f_shaft
        y = sim.y1 - sim.y1.mean()
        spec = np.fft.rfft(y)
        spec[q_max + 1:] = 0.0
        n = oversample * y.size
        fine = np.fft.irfft(spec, n=n) * oversample      # the Fourier series on a 32× finer grid
        self._spline = CubicSpline(TWO_PI * np.arange(n + 1) / n, np.append(fine, fine[0]), bc_type="periodic")

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        return self._spline(np.mod(theta, TWO_PI))


def _angle(t: np.ndarray, f0: float, T: float, depth: float, phi: float, th0: float) -> np.ndarray:
    """θ(t) = th0 + 2π f0 ∫(1 + depth·sin(2πs/T + phi)) ds: the speed varies ±depth once over the record."""
    return th0 + TWO_PI * f0 * (t - depth * T / TWO_PI * (np.cos(TWO_PI * t / T + phi) - math.cos(phi)))


def _edges(targets: np.ndarray, f0: float, T: float, depth: float, phi: float, th0: float) -> np.ndarray:
    """Times at which θ(t) reaches ``targets`` (Newton's method on the closed form, to round-off)."""
    tau = (targets - th0) / (TWO_PI * f0)
    for _ in range(30):
        err = _angle(tau, f0, T, depth, phi, th0) - targets
        tau -= err / (TWO_PI * f0 * (1.0 + depth * np.sin(TWO_PI * tau / T + phi)))
    return tau


def _pulse_train(t: np.ndarray, tau: np.ndarray, width: float = 2e-3, rise: float = 30e-6, volts: float = 5.0):
    x = np.zeros_like(t)
    for tk in tau:
        sl = slice(np.searchsorted(t, tk - 0.01), np.searchsorted(t, tk + width + 0.01))
        x[sl] += 0.5 * (np.tanh((t[sl] - tk) / rise) - np.tanh((t[sl] - tk - width) / rise))
    return volts * x


class AngleNoise:
    """Unit-variance Gaussian noise as a function of the shaft angle over ``revs`` revolutions from ``start``,
    band-limited to shaft order ``q_max`` (random Fourier coefficients, white up to ``q_max``)."""

    def __init__(self, start: float, revs: int, q_max: int = 600, oversample: int = 8, seed: int = 5) -> None:
        n = revs * oversample * 2 * q_max
        spec = np.fft.rfft(np.random.default_rng(seed).standard_normal(n))
        spec[q_max * revs + 1:] = 0.0                      # bin j is shaft order j / revs
        x = np.fft.irfft(spec, n=n)
        x /= x.std()
        self.start, self.span = start, TWO_PI * revs
        self._spline = CubicSpline(self.span * np.arange(n + 1) / n, np.append(x, x[0]), bc_type="periodic")

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        return self._spline(np.mod(theta - self.start, self.span))


def make_hard(truth: Truth, snr_db: float | None = 20.0, depth: float = 0.05, jitter: float = 1e-6,
              revs: float = 40.5, seed: int = 3, noise: str = "angle") -> dict:
    """The hard record. ``noise="angle"``: :class:`AngleNoise` (the model record can carry the same);
    ``"time"``: independent white noise per sample. ``snr_db`` against the clean record's variance."""
    f0 = truth.f0
    T = revs / f0
    t = np.arange(int(T * FS)) / FS
    phi, th0 = 0.7, 1.0
    theta = _angle(t, f0, T, depth, phi, th0)
    vib = truth(theta)
    rng = np.random.default_rng(seed)
    angle_noise, sd = None, 0.0
    if snr_db is not None:
        sd = math.sqrt(vib.var() / 10 ** (snr_db / 10))
        if noise == "angle":
            angle_noise = AngleNoise(th0, math.ceil(revs) + 1)
            vib = vib + sd * angle_noise(theta)
        else:
            vib = vib + sd * rng.standard_normal(t.size)
    k = np.arange(math.ceil((theta[0] - TACH_PHASE) / TWO_PI) + 1, math.floor((theta[-1] - TACH_PHASE) / TWO_PI))
    tau = _edges(TWO_PI * k + TACH_PHASE, f0, T, depth, phi, th0) + jitter * rng.standard_normal(k.size)
    return {"t": t, "vib": vib, "tach": _pulse_train(t, tau), "tau": tau, "theta": theta, "f0": f0,
            "first_pulse": TWO_PI * int(k[0]) + TACH_PHASE, "noise": angle_noise, "noise_sd": sd}


def model_on_grid(truth: Truth, a, d: dict | None = None, noise_seed: int | None = None) -> np.ndarray:
    """Features of the constant-speed model record on the measured grid's angles (the model's own chain).

    The model record covers the analysed revolutions of ``a`` (an :class:`~gearviz.ordertrack.Analysis`) at the
    constant mean speed, sampled on its angle grid; it carries the same :class:`AngleNoise` as the measured
    record ``d`` when ``d`` has one, or independent white noise of the same level with ``noise_seed``, else none;
    it is averaged over its revolutions when ``a`` was (TSA), then decomposed by :func:`make_signals`.
    """
    sig = a.signals
    P, n_rev = sig.points_per_rev, a.tracking.n_rev
    t = np.arange(P * n_rev) / (P * truth.f0)
    # tracker angle 0 is the first pulse, which sits at truth angle d["first_pulse"] (2π·k0 + TACH_PHASE)
    theta = sig.angle[0] + TWO_PI * truth.f0 * t + (d["first_pulse"] if d is not None else TACH_PHASE)
    y = truth(theta)
    if d is not None and noise_seed is not None:
        y = y + d["noise_sd"] * np.random.default_rng(noise_seed).standard_normal(y.size)
    elif d is not None and d["noise"] is not None:
        y = y + d["noise_sd"] * d["noise"](theta)
    if sig.n_rev == 1 and n_rev > 1:           # the measured record was averaged: average the model's alike
        y, t, theta, n_rev = y.reshape(n_rev, P).mean(axis=0), t[:P], theta[:P], 1
    s = make_signals(t, theta, y, n_rev=n_rev, points_per_rev=P)
    return feature_matrix([s], s.fs)[:, 0]


@pytest.fixture(scope="module")
def truth() -> Truth:
    return Truth()


@pytest.fixture(scope="module")
def hard(truth: Truth) -> dict:
    return make_hard(truth)


def _write(fmt: str, d: dict, path: Path) -> Path:
    if fmt == "csv":
        np.savetxt(path, np.column_stack([d["t"], d["vib"], d["tach"]]), delimiter=",", header="t,vib,tach",
                   comments="", fmt="%.17g")
    elif fmt == "wav":
        k = WAV_FULL * 32768 / np.abs(d["vib"]).max()
        data = np.column_stack([np.round(d["vib"] * k), np.round(d["tach"] / 5.0 * 16000)]).astype(np.int16)
        wavfile.write(path, int(FS), data)
    elif fmt == "mat":
        scipy.io.savemat(path, {"vib": d["vib"][:, None], "tach": d["tach"], "fs": FS})
    else:
        np.savez(path, t=d["t"], vib=d["vib"], tach=d["tach"], note=np.array("a string, not a channel"))
    return path


def _wav_scale(d: dict) -> float:
    """Factor from the WAV's full-scale units back to metres."""
    return float(np.abs(d["vib"]).max()) / WAV_FULL


@pytest.fixture(scope="module")
def files(hard: dict, tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("measured")
    return {fmt: _write(fmt, hard, root / f"hard.{fmt}") for fmt in ("csv", "wav", "mat", "npz")}


# --------------------------------------------------------------------------------------------------
# readers
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", ["csv", "wav", "mat", "npz"])
def test_readers_give_back_the_channels(fmt: str, hard: dict, files: dict) -> None:
    rec = read_record(files[fmt], ["vib", "tach"] if fmt != "wav" else ["ch0", "ch1"])
    vib, tach = (rec.channel("ch0"), rec.channel("ch1")) if fmt == "wav" else (rec.channel("vib"), rec.channel("tach"))
    assert rec.n == hard["t"].size and rec.fs == pytest.approx(FS, rel=1e-9)
    np.testing.assert_allclose(rec.t, hard["t"], rtol=0, atol=1e-12)
    if fmt == "wav":
        np.testing.assert_allclose(vib * _wav_scale(hard), hard["vib"], rtol=0, atol=0.51 * _wav_scale(hard) / 32768)
        np.testing.assert_allclose(tach, hard["tach"] / 5.0 * 16000 / 32768, atol=1 / 32768)
    else:
        np.testing.assert_array_equal(vib, hard["vib"])
        np.testing.assert_array_equal(tach, hard["tach"])
    assert rec.time_from_file == (fmt in ("csv", "npz"))


def test_npz_of_gearviz_simulate_is_read_with_its_angle(tmp_path: Path) -> None:
    sim = gearviz.simulate(layout="moderate")
    path = sim.to_npz(tmp_path / "sim.npz")
    rec = read_record(path)
    assert {"angle", "y1", "raw", "res", "diff", "fsb"} <= set(rec.channels) and "params" not in rec.channels
    a = analyse(rec, "y1", angle="angle")
    assert a.tracking.n_rev == sim.record.n_rev
    # the stored angle is the model's own: the features are the pipeline's (its default grid) to round-off
    r = sim.record
    s = make_signals(r.t, r.theta, r.y1, n_rev=r.n_rev)
    model = feature_matrix([s], s.fs)[:, 0]
    got = record_features(a.signals)
    # the npz holds the order-domain grid (y1 resampled once); analysing it resamples again onto the same grid:
    # round-off apart, the same features. Features zero by construction or by symmetry (the means of the zero-mean
    # signals, FSB's odd moments) hold round-off only: each is compared with the same indicator of the other signals
    from gearviz.features import FEATURE_NAMES

    family = [n.split("-", 1)[1] for n in FEATURE_NAMES]
    scale = np.array([max(abs(model[j]) for j, g in enumerate(family) if g == f) for f in family])
    from gearviz.pipeline import negligible_features

    roundoff = ((np.abs(model) < 1e-6 * scale) & (np.abs(got) < 1e-6 * scale)) | negligible_features(model[:, None])
    np.testing.assert_allclose(got[~roundoff], model[~roundoff], rtol=1e-8)
    assert roundoff.sum() <= 12


# --------------------------------------------------------------------------------------------------
# the hard record's features against the model's
# --------------------------------------------------------------------------------------------------
def _rel(got: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return got[DISPERSION] / ref[DISPERSION] - 1.0


F8_F9 = [j for j, i in enumerate(DISPERSION) if FEATURE_NAMES[i].endswith(("-F8", "-F9"))]
F10_F11 = [j for j, i in enumerate(DISPERSION) if FEATURE_NAMES[i].endswith(("-F10", "-F11"))]


@pytest.mark.parametrize("fmt", ["csv", "wav", "mat", "npz"])
def test_dispersion_features_within_1pct_of_the_constant_speed_model(fmt: str, truth: Truth, hard: dict,
                                                                     files: dict) -> None:
    """±5 % speed, 1-pulse tachometer with 1 µs jitter, 20 dB noise of the shaft angle; TSA over the 37 revolutions.

    The constant-speed model record carries the same noise (module docstring), so F8–F11 of all four signals
    must come back within 1 % (measured ≤ 0.4 %): the tracker's error, not the noise's.
    """
    names = ("ch0", "ch1") if fmt == "wav" else ("vib", "tach")
    rec = read_record(files[fmt], names, fs=FS if fmt == "mat" else None)
    a = analyse(rec, names[0], tach=names[1], pulses_per_rev=1, tsa=True)
    n_rev = hard["tau"].size - 1
    assert a.tracking.n_rev == n_rev and a.tracking.method == "tachometer" and a.signals.n_rev == 1
    assert a.tracking.speed_min < 0.96 * truth.f0 and a.tracking.speed_max > 1.04 * truth.f0
    got = record_features(a.signals)
    if fmt == "wav":
        got = got * _wav_scale(hard)  # F8–F11 are linear in the scale
    rel = _rel(got, model_on_grid(truth, a, hard))
    names16 = [FEATURE_NAMES[i] for i in DISPERSION]
    assert np.all(np.abs(rel) < 0.01), dict(zip(names16, np.round(rel, 4), strict=True))


def test_same_noise_without_tsa_within_1pct(truth: Truth, hard: dict, files: dict) -> None:
    """Without the average the noise stays whole in both records, and still F8–F11 agree within 1 % (≤ 0.5 %)."""
    a = analyse(read_record(files["npz"], ["vib", "tach"]), "vib", tach="tach")
    assert a.signals.n_rev == hard["tau"].size - 1
    rel = _rel(record_features(a.signals), model_on_grid(truth, a, hard))
    assert np.all(np.abs(rel) < 0.01), np.round(rel, 4)


def test_features_clearly_off_without_order_tracking(truth: Truth, hard: dict, files: dict) -> None:
    rec = read_record(files["npz"], ["vib", "tach"])
    model = model_on_grid(truth, analyse(rec, "vib", tach="tach", tsa=True), hard)
    off = analyse(rec, "vib", tach="tach", tsa=True, order_tracking=False)
    assert off.tracking.method == "constant speed"
    rel_off = _rel(record_features(off.signals), model)
    f8 = [DISPERSION.index(FEATURE_NAMES.index(f"{s}-F8")) for s in ("RAW", "RES", "DIFF", "FSB")]
    assert np.all(rel_off[f8] < -0.5)            # the revolutions average out of phase: the std collapses
    assert np.median(np.abs(rel_off)) > 0.3


def test_independent_time_noise_against_the_noiseless_model(truth: Truth, tmp_path: Path) -> None:
    """The usual case: white noise per sample (20 dB), independent of anything the model knows; TSA.

    Against the *noiseless* constant-speed model F8 and F9 come back within 1 % (measured ≤ 0.3 %), F10 and F11
    (median absolute deviation, IQR: order statistics of impulsive signals) only within 5 % (measured up to
    4.1 %): the noise left after the average (1.6 % of RAW's r.m.s.) moves them by that much. Not the tracker:
    two noise realisations of the model record itself, both tracked by nothing, differ by as much (checked
    here), so no tracker can reach 1 % on them. docs/measured.md, "Accuracy".
    """
    d = make_hard(truth, noise="time")
    rec = read_record(_write("npz", d, tmp_path / "white.npz"), ["vib", "tach"])
    a = analyse(rec, "vib", tach="tach", tsa=True)
    rel = _rel(record_features(a.signals), model_on_grid(truth, a))
    assert np.all(np.abs(rel[F8_F9]) < 0.01), np.round(rel, 4)
    assert np.all(np.abs(rel[F10_F11]) < 0.05), np.round(rel, 4)
    # two realisations of the noisy constant-speed model, same level, averaged alike
    m1, m2 = model_on_grid(truth, a, d, noise_seed=11), model_on_grid(truth, a, d, noise_seed=12)
    between = _rel(m1, m2)
    assert np.all(np.abs(between[F8_F9]) < 0.01)
    assert np.max(np.abs(between[F10_F11])) > 0.01, np.round(between, 4)


def test_noiseless_record_all_within_1pct(truth: Truth, tmp_path: Path) -> None:
    """Without noise (±5 % speed, jittered tachometer): all 16 within 1 % with TSA, F8 and F9 without it.

    Without TSA the jitter's non-synchronous phase errors of the large mesh harmonics stay in RES and DIFF
    (RES-F10 +4 % measured); the average removes them.
    """
    d = make_hard(truth, snr_db=None)
    rec = read_record(_write("npz", d, tmp_path / "clean.npz"), ["vib", "tach"])
    a = analyse(rec, "vib", tach="tach", tsa=True)
    rel = _rel(record_features(a.signals), model_on_grid(truth, a, d))
    assert np.all(np.abs(rel) < 0.01), np.round(rel, 4)
    a = analyse(rec, "vib", tach="tach")
    assert a.signals.n_rev == d["tau"].size - 1
    rel = _rel(record_features(a.signals), model_on_grid(truth, a, d))
    assert np.all(np.abs(rel[F8_F9]) < 0.01), np.round(rel, 4)
    off = analyse(rec, "vib", tach="tach", order_tracking=False)
    rel_off = _rel(record_features(off.signals), model_on_grid(truth, a, d))
    assert np.max(np.abs(rel_off)) > 0.3   # the mesh harmonics smear into RES, DIFF, FSB


def test_pulse_edges_are_found_to_a_fraction_of_a_sample(hard: dict) -> None:
    times, index = pulse_times(hard["t"], hard["tach"])
    assert times.size == hard["tau"].size
    assert np.max(np.abs(times - hard["tau"])) < 0.05 / FS
    assert np.all(hard["t"][index] <= times) and np.all(times < hard["t"][index + 1])


# --------------------------------------------------------------------------------------------------
# the tracker against an analytic chirp
# --------------------------------------------------------------------------------------------------
def test_tracker_against_an_analytic_chirp() -> None:
    """θ(t) = 2π(f_a t + ½ a t²), 20 → 40 Hz over 0.5 s (a run-up), 8 pulses per revolution at their exact times."""
    fs, f_a, f_b, T = 51.2e3, 20.0, 40.0, 0.5
    a_ = (f_b - f_a) / T
    t = np.arange(int(T * fs)) / fs
    theta = TWO_PI * (f_a * t + 0.5 * a_ * t * t)
    ppr = 8
    k = np.arange(1, int(theta[-1] / TWO_PI * ppr))
    tau = (-f_a + np.sqrt(f_a * f_a + 2 * a_ * k / ppr)) / a_          # θ(τ_k) = 2πk/ppr, closed form
    tach = _pulse_train(t, tau, width=1e-3, rise=40e-6)
    tr = track_pulses(t, tach, ppr)
    # the pulse times, then the angle between pulses, against the closed forms
    np.testing.assert_allclose(tr.pulses, tau, rtol=0, atol=0.02 / fs)
    exact = TWO_PI * (f_a * tr.t + 0.5 * a_ * tr.t ** 2) - TWO_PI / ppr * k[0]
    assert np.max(np.abs(tr.theta - exact)) < 2e-4                      # rad, PCHIP between pulses 1/8 rev apart
    assert tr.n_rev == (k.size - 1) // ppr
    assert tr.speed_min == pytest.approx(f_a, rel=0.08) and tr.speed_max == pytest.approx(f_b, rel=0.08)
    # an order-27 tone of the chirp lands on one order line once tracked, and not without tracking
    y = np.cos(27 * theta)
    _, y_ang = order_resample(tr.theta, y[tr.start:tr.stop], tr.n_rev, 512)
    orders, amp = order_spectrum(y_ang, tr.n_rev)
    line = int(np.argmax(amp))
    assert orders[line] == 27 and amp[line] == pytest.approx(1.0, abs=2e-3)
    assert np.sum(amp ** 2) - amp[line] ** 2 < 1e-5
    flat = track_constant(t, theta[-1] / TWO_PI / T)
    _, y_flat = order_resample(flat.theta, y[flat.start:flat.stop], flat.n_rev, 512)
    assert np.max(order_spectrum(y_flat, flat.n_rev)[1]) < 0.3


def test_tsa_keeps_synchronous_orders_and_cancels_others() -> None:
    """Over an even number of revolutions, order 10.5 sums to zero exactly; orders 19 and 38 are kept."""
    fs, f0, revs = 40e3, 25.0, 8.25
    t = np.arange(int(revs / f0 * fs)) / fs
    th = TWO_PI * f0 * t
    y = np.cos(19 * th) + 0.5 * np.sin(38 * th) + 0.7 * np.cos(10.5 * th)
    rec = Record(name="tone.csv", fmt="csv", t=t, fs=fs, channels={"y": y})
    a = analyse(rec, "y", shaft_hz=f0, tsa=True)
    assert a.tracking.n_rev == 8 and a.signals.n_rev == 1
    P = a.signals.points_per_rev
    g = a.signals.angle
    np.testing.assert_allclose(a.signals.raw, np.cos(19 * g) + 0.5 * np.sin(38 * g), atol=2e-4)
    assert P >= 1600 and P == g.size


# --------------------------------------------------------------------------------------------------
# bad files
# --------------------------------------------------------------------------------------------------
def _small(fs: float = 20e3, f0: float = 25.0, revs: float = 6.5, drop: int | None = None, extra: bool = False,
           shift: float = 0.0) -> dict:
    t = np.arange(int(revs / f0 * fs)) / fs
    th = TWO_PI * f0 * t
    vib = np.cos(19 * th) + 0.3 * np.cos(20 * th) + 0.1 * np.sin(57 * th)
    tau = list((np.arange(1, int(revs)) + 0.25) / f0)
    if shift:
        tau[3] += shift / f0
    if extra:
        tau.insert(4, 0.5 * (tau[3] + tau[4]))
    if drop is not None:
        del tau[drop]
    return {"t": t, "vib": vib, "tach": _pulse_train(t, np.array(tau), width=1e-3, rise=40e-6)}


def _csv(path: Path, d: dict, header: str = "t,vib,tach", cols: tuple = ("t", "vib", "tach")) -> Path:
    np.savetxt(path, np.column_stack([d[c] for c in cols]), delimiter=",", header=header, comments="", fmt="%.17g")
    return path


def _edit_line(path: Path, line: int, column: int, text: str) -> Path:
    lines = path.read_text().splitlines()
    cells = lines[line - 1].split(",")
    cells[column] = text
    lines[line - 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    return path


def _fails(path: Path, *words: str, **kw) -> InputError:
    with pytest.raises(InputError) as e:
        rec = read_record(path, kw.pop("channels", ["vib", "tach"]), kw.pop("fs", None), **kw.pop("limits", {}))
        analyse(rec, "vib", **({"tach": "tach"} | kw))
    msg = str(e.value)
    for w in words:
        assert w in msg, msg
    return e.value


def test_good_small_record_passes(tmp_path: Path) -> None:
    rec = read_record(_csv(tmp_path / "ok.csv", _small()), ["vib", "tach"])
    a = analyse(rec, "vib", tach="tach")
    assert a.tracking.n_rev == 4


def test_bad_missing_column(tmp_path: Path) -> None:
    _fails(_csv(tmp_path / "r.csv", _small(), "t,acc,tach"), "r.csv", "column 'vib'", "no such column", "'acc'")


def test_bad_non_numeric_cell(tmp_path: Path) -> None:
    p = _edit_line(_csv(tmp_path / "r.csv", _small()), 18, 1, "abc")
    e = _fails(p, "r.csv", "column 'vib'", "row 17 (line 18)", "'abc' is not a number")
    assert e.field == "r.csv, column 'vib'"


def test_bad_text_in_an_unused_column_is_ignored(tmp_path: Path) -> None:
    d = _small()
    d["note"] = np.zeros_like(d["t"])
    p = _edit_line(_csv(tmp_path / "r.csv", d, "t,vib,tach,note", ("t", "vib", "tach", "note")), 5, 3, "n/a")
    assert analyse(read_record(p, ["vib", "tach"]), "vib", tach="tach").tracking.n_rev == 4


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_bad_nan_or_inf(tmp_path: Path, value: str) -> None:
    p = _edit_line(_csv(tmp_path / "r.csv", _small()), 101, 2, value)
    _fails(p, "r.csv", "column 'tach'", "row 100 (line 101)", "NaN and inf are refused")


def test_bad_non_increasing_time(tmp_path: Path) -> None:
    d = _small()
    d["t"][250] = d["t"][249]
    _fails(_csv(tmp_path / "r.csv", d), "r.csv", "column 't'", "row 251 (line 252)", "does not increase")


def test_bad_npz_time_goes_back(tmp_path: Path) -> None:
    d = _small()
    d["t"][40] = d["t"][38]
    np.savez(tmp_path / "r.npz", **d)
    _fails(tmp_path / "r.npz", "r.npz", "column 't'", "sample 40", "does not increase")


def test_bad_fewer_than_two_revolutions(tmp_path: Path) -> None:
    _fails(_csv(tmp_path / "r.csv", _small(revs=2.6)), "r.csv", "column 'tach'", "pulse", "at least 3")
    _fails(_csv(tmp_path / "s.csv", _small(revs=1.9)), "s.csv", "1.9 whole revolutions", "at least 2",
           tach=None, shaft_hz=25.0)


def test_bad_missing_pulse(tmp_path: Path) -> None:
    d = _small(revs=9.5, drop=4)
    _fails(_csv(tmp_path / "r.csv", d), "r.csv", "column 'tach'", "missing pulse", "row ")


def test_bad_extra_pulse(tmp_path: Path) -> None:
    _fails(_csv(tmp_path / "r.csv", _small(revs=9.5, extra=True)), "r.csv", "column 'tach'", "extra pulse")


def test_bad_jitter_beyond_tolerance(tmp_path: Path) -> None:
    e = _fails(_csv(tmp_path / "r.csv", _small(revs=9.5, shift=0.08)), "r.csv", "column 'tach'", "jitter",
               f"tolerance {100 * JITTER_TOLERANCE:g} %")
    row = int(str(e).split("row ")[1].split(" ")[0])
    assert abs((row - 1) / 20e3 - (4.25 + 0.08) / 25.0) < 2 / 20e3 or abs((row - 1) / 20e3 - 5.25 / 25.0) < 2 / 20e3
    # jitter just under the tolerance passes (the deviation is about 1.5× the shift)
    analyse(read_record(_csv(tmp_path / "ok.csv", _small(revs=9.5, shift=0.02)), ["vib", "tach"]), "vib", tach="tach")


def test_bad_sampling_rate_too_low_for_the_mesh_harmonics(tmp_path: Path) -> None:
    _fails(_csv(tmp_path / "r.csv", _small(fs=4e3)), "r.csv", "column 't'", "row ", "mesh harmonic 5 of Z1 = 19",
           "needs more than 192")
    d = _small(fs=4e3)
    np.savez(tmp_path / "r.npz", vib=d["vib"])
    _fails(tmp_path / "r.npz", "r.npz, fs", "sample ", "at 25 Hz, fs > 4800 Hz", channels=["vib"], fs=4e3, tach=None,
           shaft_hz=25.0)


def test_bad_sizes_are_refused_before_reading(tmp_path: Path) -> None:
    p = _csv(tmp_path / "r.csv", _small())
    _fails(p, "r.csv", "MiB is more than the limit", limits={"max_bytes": 10_000})
    _fails(p, "r.csv", "more than the limit of 1000 rows", limits={"max_samples": 1000})
    d = _small()
    np.savez(tmp_path / "r.npz", **d)
    _fails(tmp_path / "r.npz", "r.npz, column", "samples is more than the limit of 1000", limits={"max_samples": 1000})
    scipy.io.savemat(tmp_path / "r.mat", {"vib": d["vib"], "tach": d["tach"], "fs": 20e3})
    _fails(tmp_path / "r.mat", "r.mat, column", "is more than the limit of 1000", limits={"max_samples": 1000})
    wavfile.write(tmp_path / "r.wav", 20000, np.zeros((5000, 2), np.int16))
    _fails(tmp_path / "r.wav", "r.wav, column 'ch0'", "5000 samples is more than the limit of 1000",
           channels=["ch0"], limits={"max_samples": 1000})


def test_bad_no_time_base_and_other_file_errors(tmp_path: Path) -> None:
    d = _small()
    _fails(_csv(tmp_path / "r.csv", d, "vib,tach", ("vib", "tach")), "r.csv", "no time column", "--fs")
    assert read_record(tmp_path / "r.csv", ["vib", "tach"], fs=20e3).fs == 20e3
    _fails(_csv(tmp_path / "f.csv", d), "f.csv", "the times give 20000 Hz but the given fs is 10000 Hz", fs=10e3)
    (tmp_path / "e.csv").write_text("")
    _fails(tmp_path / "e.csv", "e.csv", "empty")
    (tmp_path / "x.xlsx").write_text("x")
    _fails(tmp_path / "x.xlsx", "x.xlsx", "unknown format")
    _fails(tmp_path / "none.csv", "none.csv", "no such file")
    (tmp_path / "b.wav").write_bytes(b"RIFF0000WAVEjunk")
    _fails(tmp_path / "b.wav", "b.wav", "not a readable WAV", channels=["ch0"])
    (tmp_path / "b.npz").write_bytes(b"not a zip")
    _fails(tmp_path / "b.npz", "b.npz", "not a readable NPZ")
    np.savez(tmp_path / "o.npz", vib=np.array(["a", "b", "c", "d"]), tach=d["tach"][:4])
    _fails(tmp_path / "o.npz", "o.npz, column 'vib'", "not a numeric vector", fs=1e3)
    scipy.io.savemat(tmp_path / "l.mat", {"vib": d["vib"], "tach": d["tach"][:-5], "fs": 20e3})
    _fails(tmp_path / "l.mat", "l.mat, column", "samples but column")
    d["tach"][:] = 1.0
    _fails(_csv(tmp_path / "c.csv", d), "c.csv, column 'tach'", "constant")
    # a MATLAB v7.3 (HDF5) file: its 128-byte header says version 0x0200
    head = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, HDF5 schema 1.00 .".ljust(116, b" ") + bytes(8) + b"\x00\x02IM"
    (tmp_path / "v73.mat").write_bytes(head + b"\x89HDF\r\n\x1a\n" + bytes(512))
    _fails(tmp_path / "v73.mat", "v73.mat", "v7.3 (HDF5)", "-v7")


# --------------------------------------------------------------------------------------------------
# the command line
# --------------------------------------------------------------------------------------------------
def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gearviz.cli", "features", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("fmt", ["csv", "wav", "mat", "npz"])
def test_cli_contract_on_every_format(fmt: str, files: dict, hard: dict, tmp_path: Path) -> None:
    names = ("ch0", "ch1") if fmt == "wav" else ("vib", "tach")
    out = tmp_path / "f.csv"
    extra = ["--fs", "50000"] if fmt == "mat" else []
    r = _cli(str(files[fmt]), "--channel", names[0], "--tach", names[1], "--pulses-per-rev", "1", "--tsa",
             "--out", str(out), *extra)
    assert r.returncode == 0, r.stderr
    rows = [line.split(",") for line in out.read_text().splitlines()]
    assert rows[0] == ["feature", "value"] and [n for n, _ in rows[1:]] == list(FEATURE_NAMES)
    values = np.array([float(v) for _, v in rows[1:]])
    rec = read_record(files[fmt], names, fs=50e3 if fmt == "mat" else None)
    sig = analyse(rec, names[0], tach=names[1], tsa=True).signals
    np.testing.assert_array_equal(values, at_model_length(record_features(sig), sig.angle.size // 2 + 1))
    n_rev = hard["tau"].size - 1
    assert "normalised by the record itself" in r.stdout and f"{n_rev} whole revolutions" in r.stdout
    assert f"time-synchronous average over {n_rev} revolutions" in r.stdout
    assert "RAW-F10" in r.stdout and "nearest" in r.stdout and r.stderr == ""


def test_cli_without_out_writes_csv_to_stdout_and_reference(files: dict, truth: Truth, tmp_path: Path) -> None:
    healthy = tmp_path / "healthy.npz"
    d = _small(fs=50e3, f0=truth.f0, revs=12.5)
    np.savez(healthy, t=d["t"], vib=d["vib"] * 1e-9, tach=d["tach"])
    r = _cli(str(files["npz"]), "--channel", "vib", "--tach", "tach", "--tsa", "--reference", str(healthy))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "feature,value" and len(lines) == 115
    assert "normalised by the reference record healthy.npz" in r.stderr
    vals = dict(line.split(",") for line in lines[1:])
    a = analyse(read_record(files["npz"], ["vib", "tach"]), "vib", tach="tach", tsa=True)
    h = analyse(read_record(healthy, ["vib", "tach"]), "vib", tach="tach", tsa=True)
    diff, diff_h = a.signals.diff, h.signals.diff
    fm4_star = np.mean((diff - diff.mean()) ** 4) / np.var(diff_h) ** 2        # F30 by hand
    assert float(vals["DIFF-F30"]) == pytest.approx(fm4_star, rel=1e-9)
    assert float(vals["DIFF-F29"]) == pytest.approx(np.mean((diff - diff.mean()) ** 4) / np.var(diff) ** 2, rel=1e-9)


def test_cli_on_a_gearviz_simulate_record(tmp_path: Path) -> None:
    gearviz.simulate(layout="severe").to_npz(tmp_path / "sev.npz")
    r = _cli(str(tmp_path / "sev.npz"))
    assert r.returncode == 0, r.stderr
    assert "shaft angle channel 'angle'" in r.stderr
    top = [line for line in r.stderr.splitlines() if line.strip().startswith("RAW-F10")]
    assert top and top[0].split()[-1] == "severe"           # the model's own severe record sits at "severe"


@pytest.mark.parametrize("args, words", [
    (["nothere.csv", "--shaft-hz", "30"], ["nothere.csv", "no such file"]),
    (["{csv}", "--channel", "nope", "--tach", "tach"], ["column 'nope'", "no such column"]),
    (["{csv}", "--channel", "vib", "--tach", "tach", "--shaft-hz", "3"], ["not allowed with argument --tach"]),
    (["{csv}", "--channel", "vib", "--pulses-per-rev", "2", "--shaft-hz", "3"], ["--pulses-per-rev", "--tach"]),
    (["{csv}", "--channel", "vib", "--tach", "tach", "--pulses-per-rev", "0"], ["--pulses-per-rev", "[1, 10000]"]),
    (["{csv}", "--channel", "vib"], ["--tach NAME --pulses-per-rev N or --shaft-hz F"]),
    (["{csv}", "--channel", "vib", "--tach", "tach", "--out", "/nonexistent/dir/f.csv"], ["--out", "cannot write"]),
])
def test_cli_errors_are_one_line_exit_2(args: list, words: list, files: dict) -> None:
    r = _cli(*[a.format(csv=files["csv"]) for a in args])
    assert r.returncode == 2
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in err[0], err[0]


def test_damage_position_inverts_the_model_curves() -> None:
    from gearviz.measured_cli import damage_position
    labels = np.array([0.0, 0.1, 0.3, 0.6])
    model = np.array([[1.0, 2.0, 3.0, 4.0],      # rising: 2.5 ↔ 0.2
                      [9.0, 7.0, 5.0, 1.0],      # falling: 3.0 ↔ 0.45
                      [1.0, 1.0, 1.0, 2.0]])     # outside its range: 5.0 → NaN
    per, med, lo, hi = damage_position(model, labels, np.array([2.5, 3.0, 5.0]))
    np.testing.assert_allclose(per[:2], [0.2, 0.45])
    assert math.isnan(per[2]) and med == pytest.approx(0.325) and (lo, hi) == (pytest.approx(0.2), pytest.approx(0.45))
    # labels given in any order: the curve runs through the conditions sorted by label
    per2, *_ = damage_position(model[:, ::-1], labels[::-1], np.array([2.5, 3.0, 5.0]))
    np.testing.assert_allclose(per2[:2], [0.2, 0.45])
