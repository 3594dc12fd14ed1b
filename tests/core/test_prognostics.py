"""The ensemble metrics against hand-worked examples and numpy's own correlation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gearviz.errors import InputError
from gearviz.prognostics import ensemble_monotonicity, prognosability, prognostic_metrics, trendability


def test_monotonicity_hand_worked() -> None:
    # [1, 2, 3, 2]: two rises, one fall over 3 steps → 1/3; [4, 3, 2]: two falls over 2 steps → 1; mean 2/3
    assert ensemble_monotonicity([[1, 2, 3, 2], [4, 3, 2]]) == pytest.approx([2 / 3])


def test_trendability_hand_worked() -> None:
    # (1, 2, 3) against (1, 3, 2): deviations (−1, 0, 1)·(−1, 1, 0) = 1 over √2·√2 → 0.5
    assert trendability([[1, 2, 3], [1, 3, 2]]) == pytest.approx([0.5])
    # a falling member correlates −1 with the rising one: |−1| = 1, the pair with (1, 3, 2) keeps the minimum
    assert trendability([[1, 2, 3], [1, 3, 2], [3, 2, 1]]) == pytest.approx([0.5])
    assert trendability([[1, 2, 3], [2, 4, 6], [3, 2, 1]]) == pytest.approx([1.0])


def test_trendability_resamples_to_the_longest_member() -> None:
    # (0, 1) over the normalised lifetime is (0, 0.5, 1) at three points: the same straight line
    assert trendability([[0, 1], [0, 0.5, 1]]) == pytest.approx([1.0])
    # a bent member: (0, 1) becomes (0, 0.5, 1), correlated with (0, 1, 0) by 0
    assert trendability([[0, 1], [0, 1, 0]]) == pytest.approx([0.0], abs=1e-12)


def test_trendability_equals_numpy_corrcoef() -> None:
    rng = np.random.default_rng(3)
    members = [rng.normal(size=(5, 9)) for _ in range(4)]
    want = [min(abs(np.corrcoef(members[j][f], members[k][f])[0, 1]) for j in range(4) for k in range(4) if j != k)
            for f in range(5)]
    assert trendability(members) == pytest.approx(want, rel=1e-12)


def test_trendability_of_flat_and_single_members() -> None:
    assert trendability([[1, 1, 1], [1, 2, 3]]) == pytest.approx([0.0])
    assert trendability([[1, 2, 5]]) == pytest.approx([1.0])


def test_prognosability_hand_worked() -> None:
    # ends 10 and 12 (std √2 with m − 1), both from 0 (mean travel 11): exp(−√2 / 11)
    assert prognosability([[0, 5, 10], [0, 7, 12]]) == pytest.approx([math.exp(-math.sqrt(2) / 11)])
    assert prognosability([[0, 5, 10], [0, 7, 10]]) == pytest.approx([1.0])   # the same end: perfectly prognosable
    assert prognosability([[2, 2], [3, 3]]) == pytest.approx([0.0])           # nothing travels


def test_metrics_are_vectorised_over_features() -> None:
    rng = np.random.default_rng(7)
    members = [rng.normal(size=(3, 6)), rng.normal(size=(3, 4))]
    both = prognostic_metrics(members)
    for f in range(3):
        one = prognostic_metrics([m[f] for m in members])
        for name, values in both.items():
            assert values[f] == pytest.approx(one[name][0], rel=1e-12)
            assert 0.0 <= values[f] <= 1.0


@pytest.mark.parametrize("members", [[], "abc", [[1]], [[1, 2], [[1, 2], [3, 4]]], [[1, float("nan")]],
                                     [["a", "b"]], [[1, 2], [1e400, 2]]])
def test_bad_members_are_refused(members) -> None:
    with pytest.raises(InputError) as e:
        prognostic_metrics(members)
    assert e.value.field.startswith("members")


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.floats(-1e6, 1e6), min_size=2, max_size=8), min_size=1, max_size=5))
def test_metrics_lie_in_the_unit_interval(members) -> None:
    for values in prognostic_metrics(members).values():
        assert values.shape == (1,) and 0.0 <= values[0] <= 1.0 + 1e-12
