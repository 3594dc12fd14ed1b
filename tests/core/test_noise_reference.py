"""What the SNR refers to (docs/model.md §6): each condition's own variance (the paper's) or the healthy one's.

The noise actually added is recovered independently of the pipeline as the noisy time record minus the
record's mean-removed y1 (``SignalSet.y_time − (y1 − mean y1)``).
"""

import json

import numpy as np
import pytest

from gearviz.errors import InputError
from gearviz.features import FEATURE_NAMES
from gearviz.pipeline import Pipeline
from gearviz.pitting import Pit
from gearviz.scenario import NOISE_REFERENCES, Scenario
from gearviz.signals import add_noise, make_signals
from gearviz.studies import noise_study

SNR = -10.0
F7 = FEATURE_NAMES.index("RAW-F7")
F8 = FEATURE_NAMES.index("RAW-F8")


@pytest.fixture(scope="module")
def pipe():
    return Pipeline()


@pytest.fixture(scope="module")
def runs(pipe):
    return {ref: pipe.run(Scenario(snr_db=SNR, seeds=3, noise_reference=ref)) for ref in NOISE_REFERENCES} | {
        "clean": pipe.run(Scenario())}


def _noise(res, seed_index, i):
    rec = res.records[i]
    return res.signals[seed_index][i].y_time - (rec.y1 - rec.y1.mean())


def test_reference_puts_the_same_absolute_noise_on_every_condition(runs):
    res = runs["reference"]
    healthy_var = np.var(runs["clean"].records[0].y1)   # var(RAW) of the healthy record, computed here
    for k in range(3):
        var = [np.var(_noise(res, k, i)) for i in range(4)]
        np.testing.assert_allclose(var, var[0], rtol=1e-12)              # identical for all conditions
        assert var[0] == pytest.approx(healthy_var / 10 ** (SNR / 10), rel=0.05, abs=0)   # 13k samples: ±1.2 % per σ


def test_each_scales_the_noise_to_every_condition_own_variance(runs):
    res = runs["each"]
    own = [np.var(r.y1) for r in runs["clean"].records]
    var = [np.var(_noise(res, 0, i)) for i in range(4)]
    np.testing.assert_allclose(np.array(var) / np.array(own), 10 ** (-SNR / 10), rtol=0.05)
    assert var[3] > 2.5 * var[0]          # the severe record's noise is ~2.9× the healthy one's


def test_reference_keeps_the_damage_increments_of_the_variance(runs):
    """Same absolute noise: RAW-F7 (variance) rises over the healthy value as much as without noise; scaled per
    condition, the noise itself grows with the damage and inflates that rise ~(1 + 10^(−SNR/10)) = 11-fold."""
    clean = runs["clean"].mean_features[F7]
    rise_clean = clean[2:] - clean[0]
    ref, each = runs["reference"].mean_features[F7], runs["each"].mean_features[F7]
    np.testing.assert_allclose((ref[2:] - ref[0]) / rise_clean, 1.0, atol=0.12)
    assert np.all((each[2:] - each[0]) / rise_clean > 7)
    # the relative growth of a dispersion feature: unchanged by per-condition noise (it is scale-free there), masked
    # by the same absolute noise (√(σ_c² + σ_n²) grows less than σ_c)
    c8, r8, e8 = (runs[k].mean_features[F8] for k in ("clean", "reference", "each"))
    np.testing.assert_allclose(e8 / e8[0], c8 / c8[0], rtol=0.01)
    growth = r8[3] / r8[0] - 1
    assert 0.02 < growth < 0.5 * (c8[3] / c8[0] - 1)
    # and with noise at the healthy level it is close to the closed form √((σ_c² + σ_n²)/(σ_0² + σ_n²))
    v = runs["clean"].mean_features[F7]
    expect = np.sqrt((v + v[0] * 10) / (v[0] + v[0] * 10))
    np.testing.assert_allclose(r8 / r8[0], expect, atol=0.01)


def test_healthy_condition_is_the_same_either_way_and_each_is_the_former_computation(runs):
    for k in range(3):
        np.testing.assert_array_equal(runs["each"].signals[k][0].y_time, runs["reference"].signals[k][0].y_time)
    # "each" is what make_signals / add_noise always did (no reference variance)
    rec = runs["each"].records[2]
    s = make_signals(rec.t, rec.theta, rec.y1, n_rev=rec.n_rev, Z1=19, snr_db=SNR, seed=1)
    np.testing.assert_array_equal(s.raw, runs["each"].signals[1][2].raw)
    y = rec.y1 - rec.y1.mean()
    np.testing.assert_array_equal(add_noise(y, SNR, 4, reference_var=float(np.var(y))), add_noise(y, SNR, 4))
    assert Scenario() == Scenario(noise_reference="each")


def test_cache_keys_follow_the_noise_reference_and_the_healthy_record(pipe, runs):
    sc = Scenario(snr_db=SNR, seeds=3, noise_reference="reference")
    assert not np.array_equal(runs["each"].features, runs["reference"].features)
    sims = pipe.sims.misses
    again = pipe.run(sc.replace(noise_reference="each"))
    np.testing.assert_array_equal(again.features, runs["each"].features)
    assert pipe.sims.misses == sims          # a noise-reference change does not re-simulate
    # a pit on the healthy condition changes the reference variance, so every condition's noise
    c0 = sc.conditions[0]
    pitted = c0.layout.with_tooth(5, [Pit(u_mm=4.0, z_mm=19.0, radius_mm=1.0, depth_mm=0.5)])
    sc2 = sc.replace(conditions=(type(c0)(c0.name, pitted), *sc.conditions[1:]))
    r2 = pipe.run(sc2)
    assert abs(np.var(_noise(r2, 0, 3)) / np.var(_noise(runs["reference"], 0, 3)) - 1) > 1e-4
    np.testing.assert_allclose(np.var(_noise(r2, 0, 3)), np.var(_noise(r2, 0, 0)), rtol=1e-12)


def test_noise_study_honours_the_noise_reference(pipe, runs):
    sc = Scenario(seeds=3, noise_reference="reference")
    study = noise_study(sc, snrs=(None, SNR), pipeline=pipe)
    assert [r.feature for r in study.rankings[1]] == [r.feature for r in runs["reference"].ranking]
    assert [r.feature for r in study.rankings[1]] != [r.feature for r in runs["each"].ranking]


def test_json_round_trip_old_json_and_bad_values():
    sc = Scenario(snr_db=0.0, noise_reference="reference")
    assert Scenario.from_json(sc.to_json()) == sc
    d = json.loads(Scenario(snr_db=0.0).to_json())
    del d["noise_reference"]                       # a link or file from before the field existed
    assert Scenario.from_dict(d).noise_reference == "each"
    for bad in ("healthy", "", "EACH", 1, None, ["each"]):
        with pytest.raises(InputError) as e:
            Scenario.from_dict({**d, "noise_reference": bad})
        assert e.value.field == "noise_reference" and "'each'" in str(e.value) and "'reference'" in str(e.value)
    with pytest.raises(InputError) as e:
        add_noise(np.ones(8), 0.0, reference_var=-1.0)
    assert e.value.field == "reference_var"
