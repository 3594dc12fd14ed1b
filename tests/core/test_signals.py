"""docs/model.md §6: order resampling, RAW/RES/DIFF/FSB decomposition, spectra, envelope and noise."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from gearviz.errors import InputError
from gearviz.features import feature_matrix
from gearviz.signals import (
    SIGNAL_KEYS,
    SignalSet,
    add_noise,
    amplitude_spectrum,
    decompose,
    envelope,
    make_signals,
    order_resample,
    order_spectrum,
)

N_REV = 4
Z1 = 19
PPR = 3375  # 4·3375 = 13500, a 5-smooth length


@pytest.fixture(scope="module")
def white() -> np.ndarray:
    """White noise on an angle grid: every order bin populated."""
    return np.random.default_rng(7).standard_normal(N_REV * PPR) + 3.0


def _bins_above(amp: np.ndarray, rel: float = 1e-10) -> np.ndarray:
    return np.flatnonzero(amp > rel * amp.max())


# ---------------------------------------------------------------------------------------------- decompose
def test_decomposition_identities_hold_to_round_off(white: np.ndarray) -> None:
    d = decompose(white, N_REV, Z1)
    scale = np.abs(d.raw).max()
    np.testing.assert_allclose(d.raw, white - white.mean(), rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(d.raw, d.mesh + d.res, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(d.res, d.diff + d.fsb, rtol=0, atol=1e-13 * scale)
    assert abs(d.raw.mean()) < 1e-14 * scale
    # the parts are not trivially zero
    for part in (d.mesh, d.res, d.diff, d.fsb):
        assert np.std(part) > 0.05


def test_fsb_holds_only_first_sidebands_and_res_has_no_mesh(white: np.ndarray) -> None:
    d = decompose(white, N_REV, Z1)
    nyq_order = (white.size // 2) / N_REV
    h = np.arange(1, int(nyq_order // Z1) + 1)
    sb_orders = np.sort(np.concatenate([Z1 * h - 1, Z1 * h + 1]))
    sb_orders = sb_orders[sb_orders <= nyq_order]
    orders, fsb_amp = order_spectrum(d.fsb, N_REV)
    np.testing.assert_array_equal(_bins_above(fsb_amp), N_REV * sb_orders)
    np.testing.assert_array_equal(orders[N_REV * sb_orders], sb_orders)
    _, res_amp = order_spectrum(d.res, N_REV)
    mesh_bins = N_REV * Z1 * h
    assert res_amp[mesh_bins].max() < 1e-13 * res_amp.max()
    assert res_amp[0] < 1e-13 * res_amp.max()
    # everything else survives in RES
    others = np.setdiff1d(np.arange(1, res_amp.size), mesh_bins)
    assert res_amp[others].min() > 1e-6 * res_amp.max()
    _, diff_amp = order_spectrum(d.diff, N_REV)
    assert diff_amp[np.concatenate([mesh_bins, N_REV * sb_orders])].max() < 1e-13 * diff_amp.max()
    np.testing.assert_array_equal(d.mesh_orders, Z1 * h)
    np.testing.assert_array_equal(d.sideband_orders, sb_orders)
    assert d.n_harmonics == h[-1]


def test_decomposition_options_harmonics_and_sideband_orders(white: np.ndarray) -> None:
    d = decompose(white, N_REV, Z1, n_harmonics=3, sideband_orders=2)
    _, fsb_amp = order_spectrum(d.fsb, N_REV)
    expected = sorted(Z1 * h + k for h in (1, 2, 3) for k in (-2, -1, 1, 2))
    np.testing.assert_array_equal(_bins_above(fsb_amp), N_REV * np.array(expected))
    _, res_amp = order_spectrum(d.res, N_REV)
    assert res_amp[N_REV * Z1 * np.array([1, 2, 3])].max() < 1e-13 * res_amp.max()
    assert res_amp[N_REV * Z1 * 4] > 1e-6 * res_amp.max()  # the 4th harmonic was kept
    assert d.mesh_mask.sum() == 3 and d.sideband_mask.sum() == 12


def test_decomposition_is_read_only(white: np.ndarray) -> None:
    d = decompose(white, N_REV, Z1)
    with pytest.raises(ValueError):
        d.res[0] = 1.0


# ---------------------------------------------------------------------------------------------- resampling
def _nonuniform_record(n: int, method_orders: dict[int, tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """θ non-uniform in the sample index (speed varying ±5 % once per revolution), y a sum of cosines in θ."""
    u = 2 * np.pi * N_REV * np.arange(n) / n
    theta = 0.4 + u + 0.05 * np.sin(u)
    y = sum(a * np.cos(q * theta + ph) for q, (a, ph) in method_orders.items())
    return theta, y


ORDERS = {19: (1.0, 0.3), 38: (0.5, -1.1), 18: (0.2, 2.0), 20: (0.1, 0.7)}


@pytest.mark.parametrize(("method", "tol"), [("cubic", 1e-6), ("linear", 3e-3)])
def test_order_resample_puts_order_q_on_bin_4q(method: str, tol: float) -> None:
    theta, y = _nonuniform_record(13324, ORDERS)
    grid, ya = order_resample(theta, y, N_REV, method=method)
    assert grid.size == ya.size and grid.size % N_REV == 0
    np.testing.assert_allclose(np.diff(grid), 2 * np.pi * N_REV / grid.size, rtol=1e-9)
    assert grid[0] == theta[0]
    orders, amp = order_spectrum(ya, N_REV)
    for q, (a, _) in ORDERS.items():
        assert orders[N_REV * q] == q
        assert amp[N_REV * q] == pytest.approx(a, abs=tol)
    others = np.setdiff1d(np.arange(amp.size), [N_REV * q for q in ORDERS])
    assert amp[others].max() < tol
    # and the phase is right too: compare with the analytic signal on the grid
    exact = sum(a * np.cos(q * grid + ph) for q, (a, ph) in ORDERS.items())
    assert np.abs(ya - exact).max() < 5 * tol


def test_order_resample_default_grid_is_fft_friendly_and_close_to_sample_count() -> None:
    theta, y = _nonuniform_record(13324, ORDERS)
    grid, _ = order_resample(theta, y, N_REV)
    ppr = grid.size // N_REV
    assert 13324 / N_REV <= ppr <= 1.03 * 13324 / N_REV
    m = grid.size
    for p in (2, 3, 5):
        while m % p == 0:
            m //= p
    assert m == 1


def test_order_resample_uniform_angles_is_identity() -> None:
    n = 4 * 1000
    theta = 2 * np.pi * N_REV * np.arange(n) / n
    y = np.random.default_rng(1).standard_normal(n)
    for method in ("cubic", "linear"):
        _, ya = order_resample(theta, y, N_REV, points_per_rev=1000, method=method)
        np.testing.assert_allclose(ya, y, rtol=0, atol=1e-10)  # knots vs grid differ by ~1 ulp in angle


def test_order_resample_accepts_endpoint_sample() -> None:
    n = 4000
    theta = 2 * np.pi * N_REV * np.arange(n + 1) / n  # includes θ0 + 8π
    y = np.cos(19 * theta)
    _, ya = order_resample(theta, y, N_REV, points_per_rev=1000)
    np.testing.assert_allclose(ya, y[:-1], atol=1e-12)


@pytest.mark.parametrize("span_rev", [3.9, 4.1])
def test_order_resample_rejects_wrong_span(span_rev: float) -> None:
    theta = 2 * np.pi * span_rev * np.arange(1000) / 1000
    with pytest.raises(InputError) as e:
        order_resample(theta, np.zeros(1000), N_REV)
    assert e.value.field == "theta"


def test_order_resample_rejects_bad_input() -> None:
    theta = 2 * np.pi * N_REV * np.arange(1000) / 1000
    with pytest.raises(InputError) as e:
        order_resample(theta, np.zeros(999), N_REV)
    assert e.value.field == "y"
    with pytest.raises(InputError) as e:
        order_resample(theta[::-1], np.zeros(1000), N_REV)
    assert e.value.field == "theta"
    for bad in (0, 2.5, True, "4"):
        with pytest.raises(InputError) as e:
            order_resample(theta, np.zeros(1000), bad)
        assert e.value.field == "n_rev"
    with pytest.raises(InputError) as e:
        order_resample(theta, np.zeros(1000), N_REV, method="sinc")
    assert e.value.field == "method"


# ---------------------------------------------------------------------------------------------- spectra
def test_amplitude_spectrum_convention() -> None:
    fs, n = 1000.0, 1000
    t = np.arange(n) / fs
    x = 0.7 + 2.0 * np.sin(2 * np.pi * 50 * t) + 0.3 * np.cos(2 * np.pi * 123 * t + 1.0) + 0.1 * np.cos(np.pi * fs * t)
    freq, amp = amplitude_spectrum(x, fs)
    assert freq.size == n // 2 + 1 and freq[-1] == fs / 2
    assert amp[0] == pytest.approx(0.7, rel=1e-12, abs=0)
    assert amp[50] == pytest.approx(2.0, rel=1e-12, abs=0)
    assert amp[123] == pytest.approx(0.3, rel=1e-12, abs=0)
    assert amp[-1] == pytest.approx(0.1, rel=1e-10, abs=0)  # Nyquist line: |FFT|/N
    mask = np.ones(amp.size, bool)
    mask[[0, 50, 123, n // 2]] = False
    assert amp[mask].max() < 1e-12
    # odd length: no Nyquist line, still A on a bin
    freq, amp = amplitude_spectrum(np.sin(2 * np.pi * 5 * np.arange(101) / 101), 101.0)
    assert freq.size == 51 and amp[5] == pytest.approx(1.0, rel=1e-12, abs=0)


def test_order_spectrum_axis_is_in_shaft_orders() -> None:
    m = N_REV * 500
    ang = 2 * np.pi * N_REV * np.arange(m) / m
    orders, amp = order_spectrum(1.5 * np.cos(19 * ang), N_REV)
    assert orders[np.argmax(amp)] == 19.0
    assert amp.max() == pytest.approx(1.5, rel=1e-12, abs=0)


def test_envelope_of_am_tone() -> None:
    n, fs = 8000, 8000.0
    t = np.arange(n) / fs
    mod = 1.0 + 0.4 * np.cos(2 * np.pi * 30 * t)
    x = mod * np.cos(2 * np.pi * 570 * t)
    np.testing.assert_allclose(envelope(x), mod, atol=1e-10)
    np.testing.assert_allclose(envelope(x), np.abs(scipy.signal.hilbert(x)), atol=1e-13)


# ---------------------------------------------------------------------------------------------- noise
@pytest.mark.parametrize("snr_db", [10.0, 0.0, -10.0])
def test_noise_power_matches_snr(snr_db: float) -> None:
    y = 3e-9 * np.sin(2 * np.pi * np.arange(400_000) / 333.0) + 8e-7
    noisy = add_noise(y, snr_db, seed=3)
    noise = noisy - y
    assert np.var(noise) == pytest.approx(np.var(y) / 10 ** (snr_db / 10), rel=0.05, abs=0)
    assert abs(noise.mean()) < 5 * noise.std() / math.sqrt(noise.size)


def test_noise_is_seeded() -> None:
    y = np.sin(np.arange(5000) / 10.0)
    a = add_noise(y, 0.0, seed=11)
    np.testing.assert_array_equal(a, add_noise(y, 0.0, seed=11))
    assert np.abs(a - add_noise(y, 0.0, seed=12)).max() > 0.5
    none = add_noise(y, None, seed=11)
    np.testing.assert_array_equal(none, y)
    assert none is not y


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), "10", True, [10.0], 500.0, -100.0])
def test_bad_snr_raises(bad: object) -> None:
    with pytest.raises(InputError) as e:
        add_noise(np.ones(10), bad, seed=0)  # type: ignore[arg-type]
    assert e.value.field == "snr_db"
    assert "dB" in e.value.message


@pytest.mark.parametrize("bad", [-1, 1.5, None, "0"])
def test_bad_seed_raises(bad: object) -> None:
    with pytest.raises(InputError) as e:
        add_noise(np.ones(10), 0.0, seed=bad)  # type: ignore[arg-type]
    assert e.value.field == "seed"


# ---------------------------------------------------------------------------------------------- options
@pytest.mark.parametrize("bad", [0, 10, 2.5, -1])
def test_bad_sideband_orders_raise(white: np.ndarray, bad: object) -> None:
    with pytest.raises(InputError) as e:
        decompose(white, N_REV, Z1, sideband_orders=bad)  # type: ignore[arg-type]
    assert e.value.field == "sideband_orders"
    assert "[1, 9]" in e.value.message


def test_largest_sideband_order_is_accepted(white: np.ndarray) -> None:
    d = decompose(white, N_REV, Z1, n_harmonics=2, sideband_orders=9)
    assert d.sideband_mask.sum() == 2 * 2 * 9


@pytest.mark.parametrize("bad", [0, 89, 1.5, -3])
def test_bad_n_harmonics_raise(white: np.ndarray, bad: object) -> None:
    # Nyquist order = 6750/4 = 1687.5; 19·88 + 1 = 1673 is the last admissible
    with pytest.raises(InputError) as e:
        decompose(white, N_REV, Z1, n_harmonics=bad)  # type: ignore[arg-type]
    assert e.value.field == "n_harmonics"
    assert "[1, 88]" in e.value.message
    assert decompose(white, N_REV, Z1, n_harmonics=88).n_harmonics == 88


def test_grid_too_coarse_for_the_mesh_order_raises() -> None:
    with pytest.raises(InputError) as e:
        decompose(np.random.default_rng(0).standard_normal(4 * 30), N_REV, Z1)
    assert e.value.field == "points_per_rev"


# ---------------------------------------------------------------------------------------------- make_signals
def _record(n: int = 13324, fs: float = 100e3, f_shaft: float = 30.02) -> tuple[np.ndarray, ...]:
    t = np.arange(n) / fs
    theta = 2 * np.pi * f_shaft * t + 0.2
    y1 = 8.4e-7 + 1e-8 * np.cos(Z1 * theta) + 2e-9 * np.cos((Z1 + 1) * theta) + 1e-9 * np.cos(7 * theta)
    return t, theta, y1


def test_make_signals_chain() -> None:
    t, theta, y1 = _record()
    s = make_signals(t, theta, y1, N_REV, Z1)
    assert isinstance(s, SignalSet)
    assert tuple(s) == SIGNAL_KEYS and set(s.keys()) == {"raw", "res", "diff", "fsb"}
    assert s.offset == pytest.approx(np.mean(y1), rel=1e-12, abs=0)
    assert s.shaft_freq == pytest.approx(30.02, rel=1e-12, abs=0)
    assert s.mesh_freq == pytest.approx(19 * 30.02, rel=1e-12, abs=0)
    assert s.fs == pytest.approx(s.points_per_rev * 30.02, rel=1e-12, abs=0)
    np.testing.assert_allclose(np.diff(s.time), 1 / s.fs, rtol=1e-9)
    assert s.time.size == s.angle.size == s.raw.size
    freq, amp = amplitude_spectrum(s.raw, s.fs)
    assert freq[np.argmax(amp)] == pytest.approx(s.mesh_freq, rel=1e-9, abs=0)
    assert amp.max() == pytest.approx(1e-8, rel=1e-6, abs=0)
    _, famp = order_spectrum(s["fsb"], N_REV)
    assert famp[N_REV * 20] == pytest.approx(2e-9, rel=1e-5, abs=0)
    _, damp = order_spectrum(s["diff"], N_REV)
    assert damp[N_REV * 7] == pytest.approx(1e-9, rel=1e-5, abs=0)
    assert damp.max() == pytest.approx(1e-9, rel=1e-5, abs=0)
    # a SignalSet goes straight into feature_matrix
    assert feature_matrix([s, s], s.fs).shape == (114, 2)


def test_make_signals_adds_noise_before_decomposition() -> None:
    t, theta, y1 = _record()
    clean = make_signals(t, theta, y1, N_REV, Z1)
    noisy = make_signals(t, theta, y1, N_REV, Z1, snr_db=0.0, seed=5)
    assert noisy.snr_db == 0.0 and noisy.seed == 5
    # 0 dB: noise as strong as the signal, so RAW's variance doubles (within the spread of 13 k samples)
    assert np.var(noisy.raw) / np.var(clean.raw) == pytest.approx(2.0, rel=0.06, abs=0)
    np.testing.assert_allclose(noisy.y_time, add_noise(y1 - np.mean(y1), 0.0, seed=5))
    again = make_signals(t, theta, y1, N_REV, Z1, snr_db=0.0, seed=5)
    np.testing.assert_array_equal(again.fsb, noisy.fsb)
    other = make_signals(t, theta, y1, N_REV, Z1, snr_db=0.0, seed=6)
    assert np.abs(other.fsb - noisy.fsb).max() > 0.1 * np.abs(noisy.fsb).max()


def test_make_signals_validates() -> None:
    t, theta, y1 = _record()
    with pytest.raises(InputError) as e:
        make_signals(t, theta[:-1], y1, N_REV, Z1)
    assert e.value.field == "theta"
    with pytest.raises(InputError) as e:
        make_signals(t, theta, y1[:-1], N_REV, Z1)
    assert e.value.field == "y1"
    t_bad = t.copy()
    t_bad[100] += 0.3 / 100e3
    with pytest.raises(InputError) as e:
        make_signals(t_bad, theta, y1, N_REV, Z1)
    assert e.value.field == "t"
    with pytest.raises(InputError) as e:
        make_signals(t, theta, y1, N_REV, Z1, snr_db=float("nan"))
    assert e.value.field == "snr_db"
    with pytest.raises(InputError) as e:
        make_signals(t, theta, y1, 3, Z1)
    assert e.value.field == "theta"
    y_nan = y1.copy()
    y_nan[3] = np.nan
    with pytest.raises(InputError) as e:
        make_signals(t, theta, y_nan, N_REV, Z1)
    assert e.value.field == "y1"
