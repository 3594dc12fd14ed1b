"""The Python API's entry points refuse whatever they are handed with an InputError naming the field: values of
any type (None, bools, huge integers, non-finite floats, strings, containers) through every keyword of
:func:`gearviz.simulate`, :class:`~gearviz.pitting.Pit`, :meth:`PitLayout.with_tooth`, :class:`Scenario` and the
ranking's labels. A value that is valid gives a result; anything else is an InputError, never another exception."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import gearviz
from gearviz.errors import InputError
from gearviz.pitting import Pit, PitLayout
from gearviz.ranking import check_labels
from gearviz.scenario import Scenario

ANY = st.one_of(
    st.none(), st.booleans(), st.integers(-10**400, 10**400), st.integers(-5, 25),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8), st.sampled_from(["3", "0.1", "fast", "each"]),
    st.lists(st.integers(0, 3), max_size=3), st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.tuples(st.floats(0, 1)), st.just(3.0), st.just(1 + 2j))
CASES = settings(max_examples=120, deadline=None, suppress_health_check=list(HealthCheck), database=None,
                 derandomize=True)


def _only_input_errors(fn, field: str) -> None:
    try:
        fn()
    except InputError as e:
        assert e.field.split(".")[-1].split("[")[0] in (field, "pit", "tooth") or field in e.field, e


# the cheap keywords; a valid value simulates (cached after the first of each)
@pytest.mark.parametrize("keyword", ["tooth", "zeta", "snr_db", "seed", "n_harmonics", "sideband_orders", "method"])
@CASES
@given(value=ANY)
def test_simulate_keywords(keyword: str, value) -> None:
    _only_input_errors(lambda: gearviz.simulate(layout="slight", **{keyword: value}), keyword)


@CASES
@given(st.fixed_dictionaries({k: ANY for k in ("u_mm", "z_mm", "radius_mm", "depth_mm")}))
def test_pit_fields(fields: dict) -> None:
    try:
        pit = Pit(**fields)
    except InputError as e:
        assert e.field.startswith("pit.") and e.field[4:] in fields
        return
    assert all(math.isfinite(getattr(pit, k)) for k in fields)


@CASES
@given(value=ANY)
def test_tooth_index(value) -> None:
    try:
        lay = PitLayout.healthy().with_tooth(value, (Pit(5.0, 5.0, 0.5, 0.1),))
    except InputError as e:
        assert e.field == "tooth" and "[0, 18]" in e.message
        return
    assert lay.n_pits == 1 and isinstance(value, int)


@pytest.mark.parametrize("name", ["zeta", "snr_db", "seeds", "seed", "n_harmonics", "sideband_orders", "flank_area_mm2",
                                  "noise_reference", "pair", "dynamics", "conditions"])
@CASES
@given(value=ANY)
def test_scenario_fields(name: str, value) -> None:
    _only_input_errors(lambda: Scenario(**{name: value}), name)


@CASES
@given(st.lists(ANY, min_size=0, max_size=5))
def test_labels(labels: list) -> None:
    try:
        y = check_labels(labels, 4)
    except InputError as e:
        assert e.field == "labels"
        return
    assert y.shape == (4,) and np.all(np.isfinite(y))


@pytest.mark.parametrize("call, field", [
    (lambda: PitLayout.healthy().with_tooth(None, ()), "tooth"),
    (lambda: PitLayout.healthy().with_tooth(3.0, ()), "tooth"),
    (lambda: PitLayout.healthy().with_tooth("3", ()), "tooth"),
    (lambda: Pit(1.0, 0.0, [1], 0.1), "pit.radius_mm"),
    (lambda: gearviz.simulate(sideband_orders={"a": 1}), "sideband_orders"),
    (lambda: gearviz.simulate(n_harmonics=[3]), "n_harmonics"),
    (lambda: check_labels([0, 1, 2, 10**400], 4), "labels"),
])
def test_the_cases_a_fuzzer_found(call, field: str) -> None:
    with pytest.raises(InputError) as e:
        call()
    assert e.value.field == field
