"""A noisy SignalSet as the clean set plus σ times the seed's resampled, decomposed unit noise
(gearviz.signals.unit_noise / with_noise), against the direct chain: add the noise, then resample and decompose."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gearviz.errors import InputError
from gearviz.pipeline import Pipeline
from gearviz.scenario import Scenario
from gearviz.signals import add_noise, decompose, make_signals, order_resample, unit_noise, with_noise

N_REV, Z1 = 4, 19
PARTS = ("raw", "mesh", "res", "diff", "fsb")


def _record(n: int = 2400) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A record with a little speed ripple (θ not affine in t), a mesh tone and a once-per-rev modulation."""
    t = np.arange(n) / (n / N_REV) / 30.0
    theta = 2 * np.pi * 30.0 * t + 1e-3 * np.sin(2 * np.pi * 30.0 * t)
    y1 = 2e-6 + 1e-8 * (1 + 0.2 * np.cos(theta)) * np.sin(Z1 * theta)
    return t, theta, y1


def _direct(t, theta, y1, snr, seed, ref, n_harmonics=None, sidebands=1):
    """The chain as it reads in docs/model.md §6: noise added to RAW(t), then resampled, then split."""
    y_time = add_noise(y1 - np.mean(y1), snr, seed, reference_var=ref)
    _, y_ang = order_resample(theta, y_time, N_REV)
    return y_time, decompose(y_ang, N_REV, Z1, n_harmonics, sidebands)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(snr=st.floats(-30.0, 80.0), seed=st.integers(0, 2**32 - 1), use_ref=st.booleans(),
       harmonics=st.sampled_from([None, 1, 3]), sidebands=st.sampled_from([1, 2]))
def test_noisy_set_equals_noise_added_before_resampling(snr, seed, use_ref, harmonics, sidebands):
    t, theta, y1 = _record()
    ref = 3e-17 if use_ref else None
    s = make_signals(t, theta, y1, N_REV, Z1, snr_db=snr, seed=seed, n_harmonics=harmonics,
                     sideband_orders=sidebands, noise_ref_var=ref)
    y_time, dec = _direct(t, theta, y1, snr, seed, ref, harmonics, sidebands)
    assert s.snr_db == snr and s.seed == seed
    np.testing.assert_array_equal(s.y_time, y_time)
    scale = np.abs(dec.raw).max()          # round-off is relative to the record, not to a small part of it
    for k in PARTS:
        assert np.abs(getattr(s.decomposition, k) - getattr(dec, k)).max() <= 1e-12 * scale, k
    np.testing.assert_array_equal(s.decomposition.sideband_mask, dec.sideband_mask)
    assert not s.raw.flags.writeable and not s.y_time.flags.writeable


def test_with_noise_adds_the_scaled_unit_noise_and_refuses_a_mismatch():
    t, theta, y1 = _record()
    clean = make_signals(t, theta, y1, N_REV, Z1)
    noise = unit_noise(theta, N_REV, Z1, seed=3)
    assert noise.y_time.size == t.size and np.var(noise.y_time) == pytest.approx(1.0, rel=0.1)
    noisy = with_noise(clean, noise, 20.0)
    sigma = np.sqrt(np.var(clean.y_time) / 100.0)
    np.testing.assert_allclose(noisy.fsb, clean.fsb + sigma * noise.decomposition.fsb, rtol=0, atol=1e-24)
    assert noisy.angle is clean.angle and noisy.offset == clean.offset and clean.snr_db is None
    with pytest.raises(InputError) as e:
        with_noise(noisy, noise, 20.0)                                   # noise twice
    assert e.value.field == "clean"
    with pytest.raises(InputError) as e:
        with_noise(clean, unit_noise(theta, N_REV, Z1, 3, sideband_orders=2), 20.0)
    assert e.value.field == "noise"
    with pytest.raises(InputError) as e:
        with_noise(clean, noise, 500.0)
    assert e.value.field == "snr_db"
    with pytest.raises(InputError) as e:
        with_noise(clean, noise, None)  # type: ignore[arg-type]
    assert e.value.field == "snr_db"


def test_the_pipeline_adds_cached_parts_for_a_new_snr(monkeypatch):
    import gearviz.pipeline as pipeline

    calls = []
    real = pipeline.unit_noise
    monkeypatch.setattr(pipeline, "unit_noise", lambda *a, **k: calls.append(a[3]) or real(*a, **k))
    p = Pipeline()
    base = dataclasses.replace(Scenario(), snr_db=10.0, seeds=2)
    res = p.run(base)
    assert sorted(calls) == sorted([0, 1] * len(base.conditions))  # one unit noise per condition and seed
    calls.clear()
    for snr in (0.0, -10.0):
        other = p.run(dataclasses.replace(base, snr_db=snr))
        assert calls == []                                          # a new SNR reuses them
        s = other.signals[1][2]
        r = other.records[2]
        want = make_signals(r.t, r.theta, r.y1, n_rev=r.n_rev, Z1=base.geometry().pinion.Z, snr_db=snr, seed=s.seed)
        for k in PARTS:
            np.testing.assert_array_equal(getattr(s.decomposition, k), getattr(want.decomposition, k))
    assert res.signals[0][0].snr_db == 10.0
