"""docs/model.md §7: the 36 indicators and the 114 features, against independent computations and known answers."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.signal
import scipy.special
import scipy.stats as st

from gearviz.errors import InputError
from gearviz.features import (
    FEATURE_NAMES,
    INDICATORS,
    envelope_batch,
    feature_index,
    feature_matrix,
    gear_metrics,
    normalized_moment,
    signal_indicators,
)
from gearviz.signals import decompose

FS = 100_000.0


def col(number: int) -> int:
    """Column of indicator F<number> in signal_indicators' output."""
    return number - 1


# ---------------------------------------------------------------------------------------------- sine
@pytest.fixture(scope="module")
def sine() -> tuple[np.ndarray, float, int]:
    amp, k0, n = 2.5, 10, 100_000  # 10 whole cycles, 10 000 samples per cycle
    return amp * np.sin(2 * np.pi * k0 * np.arange(n) / n), amp, k0


def test_sine_known_answers(sine: tuple[np.ndarray, float, int]) -> None:
    x, a, k0 = sine
    v = signal_indicators(x, FS)
    assert v.shape == (26,)
    rms = a / math.sqrt(2)
    c = scipy.special.gamma(0.75) / (math.sqrt(math.pi) * scipy.special.gamma(1.25))  # mean √|sin|
    expected = {
        1: (a, 1e-12), 2: (-a, 1e-12), 4: (2 * a, 1e-12),
        7: (a * a / 2, 1e-12), 8: (rms, 1e-12), 9: (2 * a / math.pi, 1e-6),
        10: (a / math.sqrt(2), 1e-4), 11: (math.sqrt(2) * a, 1e-4),
        12: (math.sqrt(2), 1e-12), 14: (1.5, 1e-12), 15: (math.pi / (2 * math.sqrt(2)), 1e-6),
        16: (math.sqrt(2), 1e-12), 17: (1 / c ** 2, 1e-4), 18: (math.pi / 2, 1e-6),
        20: (3 * a ** 4 / 8, 1e-12), 21: (rms, 1e-12),
    }
    for f, (val, rel) in expected.items():
        assert v[col(f)] == pytest.approx(val, rel=rel), f"F{f}"
    for f in (3, 6, 13, 19):  # zero by symmetry
        assert abs(v[col(f)]) < 1e-10 * a ** (4 if f == 19 else 1), f"F{f}"


def test_sine_spectral_indicators(sine: tuple[np.ndarray, float, int]) -> None:
    x, a, k0 = sine
    n = x.size
    v = signal_indicators(x, FS)
    k_lines = n // 2 + 1
    f0 = k0 * FS / n
    assert v[col(23)] == pytest.approx(a / k_lines, rel=1e-9, abs=0)
    assert v[col(24)] == pytest.approx(f0, rel=1e-9, abs=0)
    # F25/F26 weight the FFT's round-off floor (~1e-16·A on every line) by f²: exact to ~1e-6 here
    assert v[col(25)] == pytest.approx(f0, rel=1e-6, abs=0)
    assert v[col(26)] < 0.05  # Hz, against a line spacing of 1 Hz: a pure tone has no spread


def test_two_tones_spectral_centre_and_spread() -> None:
    n = 20_000
    t = np.arange(n) / FS
    a1, f1, a2, f2 = 1.0, 500.0, 3.0, 2_000.0  # both on bins (fs/N = 5 Hz)
    x = a1 * np.cos(2 * np.pi * f1 * t) + a2 * np.sin(2 * np.pi * f2 * t)
    v = signal_indicators(x, FS)
    fc = (a1 * f1 + a2 * f2) / (a1 + a2)
    assert v[col(24)] == pytest.approx(fc, rel=1e-9, abs=0)
    assert v[col(25)] == pytest.approx(math.sqrt((a1 * f1 ** 2 + a2 * f2 ** 2) / (a1 + a2)), rel=1e-9, abs=0)
    assert v[col(26)] == pytest.approx(math.sqrt(a1 * a2) / (a1 + a2) * abs(f2 - f1), rel=1e-7, abs=0)


# ---------------------------------------------------------------------------------------------- Gaussian
def test_gaussian_sample_statistics() -> None:
    sigma = 2.0
    x = 1.0 + sigma * np.random.default_rng(2024).standard_normal(1_000_000)
    v = signal_indicators(x, FS)
    assert v[col(14)] == pytest.approx(3.0, abs=0.03)
    assert v[col(13)] == pytest.approx(0.0, abs=0.01)
    assert v[col(8)] == pytest.approx(sigma, rel=0.005, abs=0)
    assert v[col(9)] == pytest.approx(sigma * math.sqrt(2 / math.pi), rel=0.005, abs=0)
    assert v[col(10)] == pytest.approx(sigma * st.norm.ppf(0.75), rel=0.005, abs=0)
    assert v[col(11)] == pytest.approx(2 * sigma * st.norm.ppf(0.75), rel=0.005, abs=0)
    assert v[col(6)] == pytest.approx(1.0, abs=0.01)
    # white noise: flat spectrum, frequency centre at fs/4
    assert v[col(24)] == pytest.approx(FS / 4, rel=0.01, abs=0)


# ---------------------------------------------------------------------------------------------- scipy
def _skewed(n: int, seed: int, ties: bool) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = rng.gamma(2.0, 1.0, n) - 1.5 + 0.3 * np.sin(np.arange(n) / 7.0)
    return np.round(x, 1) if ties else x


@pytest.mark.parametrize("n", [10_000, 10_001, 13_500])
@pytest.mark.parametrize("ties", [False, True])
def test_against_scipy_and_numpy(n: int, ties: bool) -> None:
    x = _skewed(n, n, ties)
    v = signal_indicators(x, FS)
    ref = {
        1: x.max(), 2: x.min(), 3: np.mean(x), 4: np.ptp(x),
        6: st.trim_mean(x, 0.05), 7: np.var(x), 8: np.std(x), 9: np.mean(np.abs(x - x.mean())),
        10: st.median_abs_deviation(x), 11: st.iqr(x),
        12: np.abs(x).max() / np.sqrt(np.mean(x ** 2)),
        13: st.skew(x, bias=True), 14: st.kurtosis(x, fisher=False, bias=True),
        15: np.linalg.norm(x) / math.sqrt(n) / np.mean(np.abs(x)),
        16: x.max() / np.linalg.norm(x) * math.sqrt(n),
        17: np.abs(x).max() / np.mean(np.sqrt(np.abs(x))) ** 2,
        18: np.abs(x).max() / np.mean(np.abs(x)),
        19: st.moment(x, 3), 20: st.moment(x, 4), 21: np.linalg.norm(x) / math.sqrt(n),
        22: st.kurtosis(x ** 2 - np.roll(x, 1) * np.roll(x, -1), fisher=False, bias=True),
    }
    for f, r in ref.items():
        assert v[col(f)] == pytest.approx(r, rel=1e-11, abs=1e-14), f"F{f}"
    # IQR and median from numpy's percentile, exactly its linear rule
    assert v[col(11)] == pytest.approx(np.percentile(x, 75) - np.percentile(x, 25), rel=1e-14, abs=1e-15)


def test_harmonic_mean_on_positive_data_and_trim_parameter() -> None:
    x = np.random.default_rng(5).gamma(3.0, 2.0, 5001)
    assert signal_indicators(x, FS)[col(5)] == pytest.approx(st.hmean(x), rel=1e-12, abs=0)
    for p in (0.0, 0.1, 0.25, 0.49):
        assert signal_indicators(x, FS, trim_proportion=p)[col(6)] == pytest.approx(st.trim_mean(x, p), rel=1e-12, abs=0)


def test_harmonic_mean_is_literal_and_may_be_non_finite() -> None:
    x = np.array([1.0, -1.0, 2.0, -2.0, 0.5])
    assert signal_indicators(x, FS)[col(5)] == pytest.approx(5 / np.sum(1 / x))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        v = signal_indicators(np.array([0.0, 1.0, -1.0, 2.0]), FS)
    assert not np.isfinite(v[col(5)]) or v[col(5)] == 0.0


@pytest.mark.parametrize("n", range(3, 14))
def test_order_statistics_small_lengths(n: int) -> None:
    x = _skewed(n, 100 + n, ties=n % 3 == 0)
    v = signal_indicators(x, FS)
    assert v[col(6)] == pytest.approx(st.trim_mean(x, 0.05), rel=1e-13, abs=1e-15)
    assert v[col(10)] == pytest.approx(st.median_abs_deviation(x), rel=1e-13, abs=1e-15)
    assert v[col(11)] == pytest.approx(st.iqr(x), rel=1e-13, abs=1e-15)


def test_spectral_indicators_against_full_fft() -> None:
    x = _skewed(4097, 9, ties=False)  # odd length: no Nyquist line
    n = x.size
    for xx in (x, x[:-1]):  # and even
        n = xx.size
        full = np.abs(np.fft.fft(xx)) / n
        k = n // 2 + 1
        amp = full[:k].copy()
        amp[1:(n + 1) // 2] *= 2
        f = np.arange(k) * FS / n
        fc = np.sum(f * amp) / amp.sum()
        v = signal_indicators(xx, FS)
        assert v[col(23)] == pytest.approx(amp.mean(), rel=1e-12, abs=0)
        assert v[col(24)] == pytest.approx(fc, rel=1e-12, abs=0)
        assert v[col(25)] == pytest.approx(math.sqrt(np.sum(f ** 2 * amp) / amp.sum()), rel=1e-12, abs=0)
        assert v[col(26)] == pytest.approx(math.sqrt(np.sum((f - fc) ** 2 * amp) / amp.sum()), rel=1e-9, abs=0)


def test_signal_indicators_batch_equals_rows() -> None:
    xs = np.stack([_skewed(2000, s, False) for s in range(3)])
    batch = signal_indicators(xs, FS)
    assert batch.shape == (3, 26)
    for r in range(3):
        np.testing.assert_allclose(batch[r], signal_indicators(xs[r], FS), rtol=1e-13)


# ---------------------------------------------------------------------------------------------- gear metrics
def _condition(alpha_res: float, alpha_diff: float, m_fsb: float, n: int = 13_500) -> dict[str, np.ndarray]:
    """Sines of known amplitude in RES and DIFF, an AM tone in FSB (envelope 1 + m cos)."""
    k = np.arange(n)
    rng = np.random.default_rng(int(1000 * alpha_res))
    fsb = (1.0 + m_fsb * np.cos(2 * np.pi * 4 * k / n)) * np.cos(2 * np.pi * 4 * 19 * k / n)
    return {
        "raw": rng.standard_normal(n),
        "res": alpha_res * np.sin(2 * np.pi * 7 * k / n),
        "diff": alpha_diff * np.cos(2 * np.pi * 13 * k / n + 0.3),
        "fsb": fsb,
    }


def test_gear_metrics_known_answers_and_starred_scaling() -> None:
    conds = [_condition(1.0, 2.0, 0.2), _condition(1.5, 3.0, 0.4), _condition(2.0, 1.0, 0.3)]
    m = feature_matrix(conds, FS, healthy_index=0)
    row = {name: m[feature_index(name)] for name in FEATURE_NAMES[104:]}
    np.testing.assert_allclose(row["RES-F27"], 1.5, rtol=1e-10)  # NA4 of a sine
    np.testing.assert_allclose(row["DIFF-F29"], 1.5, rtol=1e-10)  # FM4
    np.testing.assert_allclose(row["DIFF-F31"], 2.5, rtol=1e-10)  # M6A: (5/16)/(1/8)
    np.testing.assert_allclose(row["DIFF-F33"], 4.375, rtol=1e-10)  # M8A: (35/128)/(1/16)
    np.testing.assert_allclose(row["FSB-F35"], 1.5, rtol=1e-8)  # NB4: envelope 1 + m cos
    res_ratio = np.array([1.0, 1.5, 2.0]) / 1.0
    diff_ratio = np.array([2.0, 3.0, 1.0]) / 2.0
    env_ratio = np.array([0.2, 0.4, 0.3]) / 0.2
    np.testing.assert_allclose(row["RES-F28"], 1.5 * res_ratio ** 4, rtol=1e-10)
    np.testing.assert_allclose(row["DIFF-F30"], 1.5 * diff_ratio ** 4, rtol=1e-10)
    np.testing.assert_allclose(row["DIFF-F32"], 2.5 * diff_ratio ** 6, rtol=1e-10)
    np.testing.assert_allclose(row["DIFF-F34"], 4.375 * diff_ratio ** 8, rtol=1e-10)
    np.testing.assert_allclose(row["FSB-F36"], 1.5 * env_ratio ** 4, rtol=1e-8)


def test_starred_equals_unstarred_for_own_healthy_record() -> None:
    rng = np.random.default_rng(3)
    conds = []
    for _ in range(3):
        d = decompose(rng.standard_normal(13_500) ** 3, 4, 19)
        conds.append({"raw": d.raw, "res": d.res, "diff": d.diff, "fsb": d.fsb})
    for hi in range(3):
        m = feature_matrix(conds, FS, healthy_index=hi)
        for plain, star in (("RES-F27", "RES-F28"), ("DIFF-F29", "DIFF-F30"), ("DIFF-F31", "DIFF-F32"),
                            ("DIFF-F33", "DIFF-F34"), ("FSB-F35", "FSB-F36")):
            assert m[feature_index(star), hi] == pytest.approx(m[feature_index(plain), hi], rel=1e-14, abs=0)
            others = [c for c in range(3) if c != hi]
            assert np.all(m[feature_index(star), others] != m[feature_index(plain), others])
    # NA4 is the kurtosis of RES; gear metrics match the literal sums of docs/model.md §7 on zero-mean DIFF
    m = feature_matrix(conds, FS, healthy_index=1)
    r, d, dh = conds[0]["res"], conds[0]["diff"], conds[1]["diff"]
    n = d.size
    rc = r - r.mean()
    assert m[feature_index("RES-F27"), 0] == pytest.approx(n * np.sum(rc ** 4) / np.sum(rc ** 2) ** 2, rel=1e-12, abs=0)
    assert m[feature_index("RES-F27"), 0] == pytest.approx(st.kurtosis(r, fisher=False), rel=1e-12, abs=0)
    assert m[feature_index("DIFF-F31"), 0] == pytest.approx(n ** 2 * np.sum(d ** 6) / np.sum(d ** 2) ** 3, rel=1e-9, abs=0)
    assert m[feature_index("DIFF-F33"), 0] == pytest.approx(n ** 3 * np.sum(d ** 8) / np.sum(d ** 2) ** 4, rel=1e-9, abs=0)
    assert m[feature_index("DIFF-F34"), 0] == pytest.approx(n ** 3 * np.sum(d ** 8) / np.sum(dh ** 2) ** 4, rel=1e-9, abs=0)
    e = np.abs(scipy.signal.hilbert(conds[0]["fsb"]))
    eh = np.abs(scipy.signal.hilbert(conds[1]["fsb"]))
    assert m[feature_index("FSB-F35"), 0] == pytest.approx(st.kurtosis(e, fisher=False), rel=1e-10, abs=0)
    assert m[feature_index("FSB-F36"), 0] == pytest.approx(st.moment(e, 4) / np.var(eh) ** 2, rel=1e-10, abs=0)
    # the single-condition helpers agree
    g = gear_metrics(conds[0], conds[1])
    np.testing.assert_allclose(g, m[104:, 0], rtol=1e-12)
    assert normalized_moment(d, 6, dh) == pytest.approx(m[feature_index("DIFF-F32"), 0], rel=1e-12, abs=0)
    np.testing.assert_allclose(gear_metrics(conds[2])[1::2], gear_metrics(conds[2])[0::2], rtol=1e-14)


def test_envelope_batch_matches_scipy_hilbert() -> None:
    b = np.stack([_skewed(1001, 1, False), _skewed(1001, 2, False)])
    np.testing.assert_allclose(envelope_batch(b), np.abs(scipy.signal.hilbert(b, axis=-1)), atol=1e-12)
    b1 = _skewed(1000, 3, False)
    np.testing.assert_allclose(envelope_batch(b1), np.abs(scipy.signal.hilbert(b1)), atol=1e-12)


# ---------------------------------------------------------------------------------------------- matrix
def test_feature_names_and_indicator_metadata() -> None:
    assert len(FEATURE_NAMES) == 114 and len(set(FEATURE_NAMES)) == 114
    assert FEATURE_NAMES[0] == "RAW-F1" and FEATURE_NAMES[25] == "RAW-F26"
    assert FEATURE_NAMES[26] == "RES-F1" and FEATURE_NAMES[52] == "DIFF-F1" and FEATURE_NAMES[103] == "FSB-F26"
    assert FEATURE_NAMES[104:] == ("RES-F27", "RES-F28", "DIFF-F29", "DIFF-F30", "DIFF-F31", "DIFF-F32",
                                   "DIFF-F33", "DIFF-F34", "FSB-F35", "FSB-F36")
    assert feature_index("DIFF-F29") == 106
    with pytest.raises(InputError):
        feature_index("RAW-F27")
    assert [i.number for i in INDICATORS] == list(range(1, 37))
    assert INDICATORS[13].name == "kurtosis" and INDICATORS[26].name == "NA4"
    assert all(i.signals == ("RAW", "RES", "DIFF", "FSB") for i in INDICATORS[:26])
    assert [i.signals for i in INDICATORS[26:]] == [("RES",)] * 2 + [("DIFF",)] * 6 + [("FSB",)] * 2
    # every feature name is an indicator on one of its signals
    count = sum(len(i.signals) for i in INDICATORS)
    assert count == 114


def test_feature_matrix_shape_and_consistency_with_indicators() -> None:
    conds = [_condition(1.0 + c, 2.0, 0.2 + 0.1 * c) for c in range(4)]
    for c in conds:
        c["res"] = c["res"] + 0.1 * c["raw"]
    m = feature_matrix(conds, FS)
    assert m.shape == (114, 4)
    for c, cond in enumerate(conds):
        for j, key in enumerate(("raw", "res", "diff", "fsb")):
            got, ref = m[26 * j:26 * (j + 1), c], signal_indicators(cond[key], FS)
            np.testing.assert_allclose(got[:25], ref[:25], rtol=1e-11, atol=1e-12)
            # batch and single FFTs round differently; F26 of a pure tone is that round-off (~0.01 Hz)
            assert got[25] == pytest.approx(ref[25], rel=1e-5, abs=0)
    assert feature_matrix(conds[:1], FS).shape == (114, 1)


def test_feature_matrix_mixed_lengths() -> None:
    a = _condition(1.0, 2.0, 0.2, n=13_500)
    b = _condition(1.5, 3.0, 0.4, n=12_000)
    b["raw"] = b["raw"][:11_111]
    m = feature_matrix([a, b], FS)
    alone = feature_matrix([b], FS)
    unstarred = [i for i, nm in enumerate(FEATURE_NAMES) if nm.split("-")[1] not in ("F28", "F30", "F32", "F34", "F36")]
    np.testing.assert_allclose(m[unstarred, 1], alone[unstarred, 0], rtol=1e-12)
    assert m[feature_index("RES-F28"), 1] == pytest.approx(1.5 * 1.5 ** 4, rel=1e-10, abs=0)


def test_feature_matrix_results_are_not_workspace_views() -> None:
    c1 = [_condition(1.0, 2.0, 0.2)]
    c2 = [_condition(2.0, 1.0, 0.4)]
    first = feature_matrix(c1, FS)
    keep = first.copy()
    feature_matrix(c2, FS)
    np.testing.assert_array_equal(first, keep)
    np.testing.assert_array_equal(feature_matrix(c1, FS), keep)


def test_degenerate_signals_give_non_finite_values_without_raising() -> None:
    cond = _condition(1.0, 2.0, 0.2)
    cond["fsb"] = np.zeros_like(cond["fsb"])
    cond["res"] = np.full_like(cond["res"], 3.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = feature_matrix([cond], FS)
    assert np.isnan(m[feature_index("FSB-F35"), 0])
    assert np.isnan(m[feature_index("RES-F14"), 0])
    assert m[feature_index("RES-F5"), 0] == pytest.approx(3.0)
    assert np.isfinite(m[feature_index("DIFF-F14"), 0])


def test_feature_matrix_validation() -> None:
    conds = [_condition(1.0, 2.0, 0.2), _condition(1.5, 3.0, 0.4)]
    for fs in (0.0, -1.0, float("nan"), "fast"):
        with pytest.raises(InputError) as e:
            feature_matrix(conds, fs)  # type: ignore[arg-type]
        assert e.value.field == "fs"
    for hi in (2, -1, True, 0.5):
        with pytest.raises(InputError) as e:
            feature_matrix(conds, FS, healthy_index=hi)  # type: ignore[arg-type]
        assert e.value.field == "healthy_index" and "[0, 1]" in e.value.message
    with pytest.raises(InputError) as e:
        feature_matrix([], FS)
    assert e.value.field == "signal_sets"
    with pytest.raises(InputError) as e:
        feature_matrix(conds[0], FS)  # type: ignore[arg-type]
    assert e.value.field == "signal_sets"
    bad = dict(conds[1])
    del bad["diff"]
    with pytest.raises(InputError) as e:
        feature_matrix([conds[0], bad], FS)
    assert e.value.field == "signal_sets[1]" and "'diff'" in e.value.message
    bad = dict(conds[1])
    bad["res"] = bad["res"].copy()
    bad["res"][5] = np.inf
    with pytest.raises(InputError) as e:
        feature_matrix([conds[0], bad], FS)
    assert e.value.field == "signal_sets[1]['res']"
    for value in (np.nan, -np.inf):  # finiteness is checked on each row's extremes: NaN and -inf must reach them
        bad = dict(conds[1])
        bad["fsb"] = bad["fsb"].copy()
        bad["fsb"][-1] = value
        with pytest.raises(InputError) as e:
            feature_matrix([conds[0], bad], FS)
        assert e.value.field == "signal_sets[1]['fsb']" and "finite" in e.value.message
    # finite samples whose mean overflows are valid input: no error, and the extremes are the samples'
    huge = {k: np.full(50, 1.7e308) for k in ("raw", "res", "diff", "fsb")}
    m = feature_matrix([huge], FS)
    assert m[feature_index("RAW-F1"), 0] == 1.7e308 and m[feature_index("FSB-F2"), 0] == 1.7e308
    # the first bad signal in order is named, whatever its fault: here a NaN before a wrong shape
    first = dict(conds[0])
    first["diff"] = first["diff"].copy()
    first["diff"][0] = np.nan
    bad = dict(conds[1])
    bad["raw"] = np.ones((2, 100))
    with pytest.raises(InputError) as e:
        feature_matrix([first, bad], FS)
    assert e.value.field == "signal_sets[0]['diff']"
    with pytest.raises(InputError):
        feature_matrix([bad], FS)
    with pytest.raises(InputError) as e:
        feature_matrix(conds, FS, trim_proportion=0.5)
    assert e.value.field == "trim_proportion"
    with pytest.raises(InputError) as e:
        signal_indicators(np.ones(2), FS)
    assert e.value.field == "x"
    with pytest.raises(InputError) as e:
        normalized_moment(np.ones(10), 5)
    assert e.value.field == "order"
