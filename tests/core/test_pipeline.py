"""The cached pipeline: stage caching, invalidation, scenario round trip and errors."""

import numpy as np
import pytest

from gearviz.errors import InputError
from gearviz.pipeline import Pipeline
from gearviz.pitting import Pit
from gearviz.scenario import Condition, Scenario


@pytest.fixture(scope="module")
def pipe():
    return Pipeline()


@pytest.fixture(scope="module")
def base(pipe):
    sc = Scenario()
    return sc, pipe.run(sc)


def test_default_study_ranks_dispersion_features_first(base):
    _, res = base
    assert res.features.shape == (1, 114, 4)
    np.testing.assert_allclose(res.labels, [0, 0.1457, 0.2915, 0.5830], atol=1e-3)
    top = [r.feature for r in res.ranking[:10]]
    dispersion = {"F8", "F9", "F10", "F11", "F21"}
    assert sum(f.split("-")[1] in dispersion for f in top) >= 6
    assert abs(res.ranking[0].pcc) > 0.95
    assert all(r.pcc is None or np.isfinite(r.pcc) for r in res.ranking)


def test_snr_change_does_not_resimulate(pipe, base):
    sc, _ = base
    misses = pipe.sims.misses
    res = pipe.run(sc.replace(snr_db=0.0, seeds=2))
    assert pipe.sims.misses == misses
    assert res.features.shape[0] == 2
    assert all(r.pcc_std is not None for r in res.ranking if r.pcc is not None)


def test_editing_one_condition_resimulates_only_that_one(pipe, base):
    sc, _ = base
    misses = pipe.sims.misses
    conds = list(sc.conditions)
    lay = conds[1].layout.with_tooth(12, [Pit(4.5, 19.0, 0.8, 0.5)])
    conds[1] = Condition(conds[1].name, lay)
    pipe.run(sc.replace(conditions=tuple(conds)))
    assert pipe.sims.misses == misses + 1


def test_scenario_json_round_trip():
    sc = Scenario(zeta=0.1, snr_db=-10.0, seeds=3, pair={"face_width_mm": 40.0}, dynamics={"Im": 2e-3})
    back = Scenario.from_json(sc.to_json())
    assert back == sc and hash(back) == hash(sc)


@pytest.mark.parametrize("kw, field", [
    (dict(zeta=-0.1), "zeta"),
    (dict(snr_db=float("nan")), "snr_db"),
    (dict(seeds=0), "seeds"),
    (dict(pair={"Z9": 3}), "pair.Z9"),
    (dict(conditions=()), "conditions"),
])
def test_bad_scenarios_name_the_field(kw, field):
    with pytest.raises(InputError) as e:
        Scenario(**kw)
    assert e.value.field == field


def test_equal_labels_are_refused(pipe):
    sc = Scenario()
    conds = tuple(Condition(c.name, c.layout, label=1.0) for c in sc.conditions)
    with pytest.raises(InputError, match="labels"):
        pipe.run(sc.replace(conditions=conds))


def test_cache_is_bounded_in_bytes():
    from gearviz.cache import BoundedCache

    c = BoundedCache(max_entries=100, max_bytes=3 * 8000)
    for i in range(10):
        c.get_or_compute(i, lambda: np.zeros(1000))
    assert len(c) == 3 and c.bytes <= 3 * 8000
    assert 9 in c and 0 not in c


def test_mean_of_zero_mean_signals_is_unscored_not_ranked(base):
    _, res = base
    unscored = {r.feature: r.reason for r in res.ranking if r.pcc is None}
    for s in ("RAW", "RES", "DIFF", "FSB"):
        assert "zero by construction" in unscored[f"{s}-F3"]
    assert "RAW-F21" not in unscored


def test_same_quantity_on_zero_mean_signals_ranks_together(base):
    _, res = base
    pos = {r.feature: i for i, r in enumerate(res.ranking)}
    pcc = {r.feature: r.pcc for r in res.ranking}
    for s in ("RAW", "RES", "DIFF", "FSB"):
        std, rms = f"{s}-F8", f"{s}-F21"   # std (1/N) and RMS coincide when the mean is zero
        assert pcc[std] == pytest.approx(pcc[rms], abs=1e-9)
        between = [f for f, i in pos.items() if min(pos[std], pos[rms]) < i < max(pos[std], pos[rms])]
        assert all(pcc[f] == pytest.approx(pcc[std], abs=1e-9) for f in between)


@pytest.mark.parametrize("kw, field", [({"pair": {"Z1": 5}}, "Z1"), ({"pair": {"module_mm": -1.0}}, "module_mm"),
                                       ({"dynamics": {"fs": 10.0}}, "fs")])
def test_scenario_checks_pair_and_dynamics_overrides_when_built(kw, field):
    with pytest.raises(InputError) as e:
        Scenario(**kw)
    assert field in str(e.value)
