"""Damping / noise studies (docs/model.md §8) and their Dask path."""

import pytest

from gearviz.errors import InputError
from gearviz.pipeline import Pipeline
from gearviz.scenario import Scenario
from gearviz.studies import (
    damping_insensitive,
    damping_study,
    noise_study,
    recommended_features,
    run_rankings,
    stable_features,
)


@pytest.fixture(scope="module")
def pipe():
    return Pipeline()


@pytest.fixture(scope="module")
def studies(pipe):
    sc = Scenario(seeds=2)
    return damping_study(sc, pipeline=pipe), noise_study(sc, pipeline=pipe)


def test_study_keys_and_settings(studies, pipe):
    damp, noise = studies
    assert damp.keys == ("0.0", "0.05", "0.1", "0.15")
    assert noise.keys == ("none", "10", "0", "-10")
    # the noise-free level of the noise study is the plain ranking (ζ = 0.07)
    base = pipe.run(Scenario()).ranking
    assert noise.rankings[0][0].feature == base[0].feature
    assert noise.rankings[0][0].pcc_std == 0.0
    assert any(r.pcc_std > 0 for r in noise.rankings[3] if r.pcc_std is not None)


def test_stable_is_ranked_by_worst_case(studies):
    _, noise = studies
    rows = stable_features(noise, top=5)
    for r in rows:
        assert r["worst_abs_pcc"] == pytest.approx(min(abs(v) for v in r["pcc"].values()))
        assert r["worst_abs_pcc"] == pytest.approx(min(abs(v) for v in noise.pcc(r["feature"])))


def test_recommended_is_the_intersection(studies):
    damp, noise = studies
    rec = recommended_features(damp, noise)
    assert set(rec) == set(damping_insensitive(damp)) & {r["feature"] for r in stable_features(noise)}
    for f in damping_insensitive(damp):
        for rk in damp.rankings:
            assert f in [r.feature for r in rk[:10]]


def test_noise_reshuffles_more_than_damping(studies):
    damp, noise = studies

    def moved(study):
        first = [r.feature for r in study.rankings[0][:10]]
        return max(len(set(first) - {r.feature for r in rk[:10]}) for rk in study.rankings[1:])

    assert moved(noise) >= moved(damp)


@pytest.mark.parametrize("call, field", [
    (lambda: damping_study(Scenario(), zetas=[-0.1]), "zetas"),
    (lambda: damping_study(Scenario(), zetas=[]), "zetas"),
    (lambda: noise_study(Scenario(), snrs=[float("nan")]), "snrs"),
    (lambda: stable_features(None, top=0), "top"),
])
def test_bad_study_settings(call, field):
    with pytest.raises(InputError) as e:
        call()
    assert e.value.field == field


def test_dask_local_cluster_gives_the_same_rankings(pipe):
    pytest.importorskip("dask.distributed")
    scs = [Scenario(zeta=z) for z in (0.0, 0.1)]
    local = run_rankings(scs, pipeline=pipe)
    remote = run_rankings(scs, scheduler="local")
    for a, b in zip(local, remote, strict=True):
        assert [r.feature for r in a] == [r.feature for r in b]
        assert [r.reason for r in a] == [r.reason for r in b]
        assert [r.pcc for r in a if r.pcc is not None] == pytest.approx([r.pcc for r in b if r.pcc is not None], rel=1e-12)
