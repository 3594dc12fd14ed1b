"""Ranking (docs/model.md §8) against scipy.stats and hand-made cases."""

import numpy as np
import pytest
from scipy import stats

from gearviz.errors import InputError
from gearviz.ranking import monotonicity, normalised_trend, rank_features

LABELS = [0.0, 0.146, 0.292, 0.584]


def test_pearson_and_spearman_match_scipy():
    rng = np.random.default_rng(3)
    vals = rng.normal(size=(30, 4))
    names = [f"f{i}" for i in range(30)]
    ranking = rank_features(names, vals, LABELS)
    by = {s.feature: s for s in ranking}
    for i, n in enumerate(names):
        assert by[n].pcc == pytest.approx(stats.pearsonr(vals[i], LABELS).statistic, abs=1e-12)
        assert by[n].spearman == pytest.approx(stats.spearmanr(vals[i], LABELS).statistic, abs=1e-12)
    assert [abs(s.pcc) for s in ranking] == sorted((abs(s.pcc) for s in ranking), reverse=True)


def test_constant_and_nonfinite_features_get_a_reason_not_nan():
    vals = np.array([[1, 2, 3, 4], [5, 5, 5, 5], [1, np.nan, 2, 3], [1, np.inf, 2, 3.0]], dtype=float)
    r = rank_features(["up", "flat", "nan", "inf"], vals, LABELS)
    assert r[0].feature == "up" and r[0].pcc > 0.9
    tail = {s.feature: s for s in r[1:]}
    assert tail["flat"].pcc is None and "constant" in tail["flat"].reason
    assert tail["nan"].pcc is None and "finite" in tail["nan"].reason
    assert all(s.pcc is None or np.isfinite(s.pcc) for s in r)


def test_same_quantity_on_zero_mean_signal_ranks_together():
    # variance and std² are the same quantity: same sign and |PCC| tie broken by order only if equal
    std = np.array([1.0, 1.1, 1.5, 2.4])
    r = rank_features(["rms", "std"], np.vstack([std, std]), LABELS)
    assert r[0].pcc == r[1].pcc


def test_monotonicity_score():
    assert monotonicity(np.array([1, 2, 3, 4.0]), np.array(LABELS)) == 1.0
    assert monotonicity(np.array([4, 3, 2, 1.0]), np.array(LABELS)) == 1.0
    assert monotonicity(np.array([1, 2, 1, 2.0]), np.array(LABELS)) == pytest.approx(1 / 3)
    # order follows the labels, not the columns
    assert monotonicity(np.array([3, 1, 2, 4.0]), np.array([0.2, 0.0, 0.1, 0.3])) == 1.0


def test_normalised_trend_eq20():
    np.testing.assert_allclose(normalised_trend(np.array([2.0, 2.5, 3.0, 4.0])), [0, 0.25, 0.5, 1])
    assert np.isnan(normalised_trend(np.array([1.0, 2.0, 1.0]))).all()


@pytest.mark.parametrize("labels", [[0, 1, 2], [1, 1, 1, 1], [0, np.nan, 1, 2], ["a", "b", "c", "d"]])
def test_bad_labels_are_refused(labels):
    with pytest.raises(InputError) as e:
        rank_features(["a"], np.ones((1, 4)) * [1, 2, 3, 4], labels)
    assert e.value.field == "labels"


def test_average_ranks_equal_scipy_rankdata_with_ties() -> None:
    from gearviz.ranking import average_ranks
    rng = np.random.default_rng(3)
    a = rng.integers(0, 4, (40, 7)).astype(float)      # many ties
    np.testing.assert_array_equal(average_ranks(a), stats.rankdata(a, axis=1))
    np.testing.assert_array_equal(average_ranks(a[0]), stats.rankdata(a[0]))
    np.testing.assert_array_equal(average_ranks([2.0, 2.0, 2.0]), [2.0, 2.0, 2.0])
