"""Property-based tests of input handling: whatever a user, a JSON file, a link or a command line
holds, the outcome is a finite result or an InputError naming a field the user sees, within a time limit per
case and under a memory limit. Bounded examples so that the suite takes about a minute."""

from __future__ import annotations

import base64
import json
import math
import os
import re
import resource
import signal
import zlib
from contextlib import contextmanager

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gearviz.dynamics import DynamicsConfig
from gearviz.errors import InputError
from gearviz.geometry import GearPair
from gearviz.pipeline import Pipeline
from gearviz.pitting import PitLayout
from gearviz.ranking import rank_features
from gearviz.scenario import DYNAMICS_FIELDS, PAIR_FIELDS, Scenario

_N = int(os.environ.get("GEARVIZ_FUZZ_EXAMPLES", "150"))  # more (and random) for a longer campaign
# CI runs the same bounded examples every time (a red CI must mean a changed program); a campaign explores anew
_FIXED = "GEARVIZ_FUZZ_EXAMPLES" not in os.environ
FAST = settings(max_examples=_N, deadline=None, suppress_health_check=list(HealthCheck), database=None,
                derandomize=_FIXED)
SLOW = settings(max_examples=max(12, _N // 10), deadline=None, suppress_health_check=list(HealthCheck), database=None,
                derandomize=_FIXED)

_SCALARS = {"zeta", "snr_db", "seeds", "seed", "n_harmonics", "sideband_orders", "flank_area_mm2"}
_USER_FIELD = re.compile(
    r"^(?:(?:[^.]{1,40}\.)?(?:label|layout(?:\.name)?|Z1|teeth|tooth\[\d+\](?:\.pit\[\d+\](?:\.(?:u_mm|z_mm|radius_mm|"
    r"depth_mm))?)?)|pair(?:\.\S+)?|dynamics(?:\.\S+)?|conditions(?:\[\d+\](?:\.name)?)?|condition name|scenario|s|"
    r"contact_ratio|json|labels|" + "|".join(sorted(set(PAIR_FIELDS) | set(DYNAMICS_FIELDS) | _SCALARS)) + r")$")


class Hang(Exception):
    pass


@contextmanager
def bounded(seconds: float, extra_bytes: int = 3 * 2**30):
    """Fail a case that runs longer than ``seconds`` (SIGALRM) or allocates more than ``extra_bytes``."""
    def alarm(signum, frame):
        raise Hang(f"no answer within {seconds} s")

    old_handler = signal.signal(signal.SIGALRM, alarm)
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/statm") as fh:
        vm = int(fh.read().split()[0]) * resource.getpagesize()
    limit = vm + extra_bytes if hard == resource.RLIM_INFINITY else min(hard, vm + extra_bytes)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old_handler)
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def check_refusal(e: InputError) -> None:
    assert _USER_FIELD.match(e.field), f"internal or unknown field {e.field!r}: {e}"
    assert len(str(e)) < 500, f"message too long ({len(str(e))} characters)"
    assert e.message.strip(), "empty message"


def outcome(fn, *a, seconds: float = 5.0, **kw):
    """``fn(*a, **kw)`` or the InputError it raised; anything else fails the test."""
    with bounded(seconds):
        try:
            return fn(*a, **kw)
        except InputError as e:
            check_refusal(e)
            return e


# --- value strategies ---------------------------------------------------------------------------------------
nasty = st.one_of(
    st.integers(min_value=-10**6, max_value=10**6), st.integers(min_value=10**300, max_value=10**310),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(min_value=-1e-300, max_value=1e-300),
    st.sampled_from([0, 1, -1, 0.5, 1e-320, 5e-324, 2.2e-308, 1e308, 10**400, True, False, None, "", "abc", "19", "19.0",
                     [19], [1, 2], {}, {"a": 1}, 1j, 3 + 0j, "x" * 5000]),
    st.text(max_size=20),
)


def _near(p):
    lo, hi = p.bounds if p.bounds else (None, None)
    vals = [p.default]
    for b in (lo, hi):
        if b is not None:
            vals += [b, b * (1 + 1e-9) if b else 1e-12, b * (1 - 1e-9) if b else -1e-12]
    return st.sampled_from([v for v in vals if v is not None])


def field_values(owner, names):
    return st.dictionaries(st.sampled_from(names),
                           st.one_of(nasty, *[_near(owner.param[n]) for n in names if hasattr(owner.param[n], "bounds")]),
                           max_size=3)


pit_value = st.one_of(st.floats(min_value=-5, max_value=45), nasty)
pit = st.one_of(st.fixed_dictionaries({k: pit_value for k in ("u_mm", "z_mm", "radius_mm", "depth_mm")}), nasty,
                st.dictionaries(st.sampled_from(["u_mm", "z_mm", "radius_mm", "depth_mm", "w"]), pit_value, max_size=5))
layout = st.one_of(
    st.fixed_dictionaries({"Z1": st.one_of(st.just(19), nasty),
                           "teeth": st.one_of(st.dictionaries(st.one_of(st.sampled_from(["0", "3", "18", "19", "-1", "a"]),
                                                                        st.text(max_size=3)),
                                                              st.one_of(st.lists(pit, max_size=4), nasty), max_size=3),
                                              nasty)}),
    nasty)
condition = st.one_of(st.fixed_dictionaries({"name": st.one_of(st.text(max_size=8), nasty), "layout": layout},
                                            optional={"label": nasty}), nasty)


def scenario_dicts():
    base = Scenario().to_dict()
    return st.fixed_dictionaries({}, optional={
        "pair": st.one_of(field_values(GearPair, list(PAIR_FIELDS)), nasty),
        "dynamics": st.one_of(field_values(DynamicsConfig, list(DYNAMICS_FIELDS)), nasty),
        "conditions": st.one_of(st.lists(condition, max_size=5), st.just(base["conditions"]), nasty,
                                st.lists(st.just(base["conditions"][0]), max_size=14)),
        **{k: nasty for k in _SCALARS}, "extra": nasty})


# --- properties ------------------------------------------------------------------------------------------------
@FAST
@given(scenario_dicts())
def test_scenario_dicts_give_a_scenario_or_a_named_refusal(d):
    r = outcome(Scenario.from_dict, d)
    assert isinstance(r, (Scenario, InputError))
    if isinstance(r, Scenario):
        assert Scenario.from_json(r.to_json()) == r
        assert np.all(np.isfinite(r.labels()))


@FAST
@given(st.one_of(st.text(max_size=200), st.binary(max_size=200).map(lambda b: b.decode("latin-1")),
                 scenario_dicts().map(lambda d: json.dumps(d, default=repr))))
def test_json_text_gives_a_scenario_or_a_named_refusal(text):
    assert isinstance(outcome(Scenario.from_json, text), (Scenario, InputError))


@FAST
@given(layout)
def test_layout_dicts_give_a_layout_or_a_named_refusal(d):
    from gearviz.geometry import derive
    from gearviz.pitting import validate_layout

    r = outcome(PitLayout.from_dict, d)
    if isinstance(r, PitLayout) and r.Z1 == 19:
        outcome(validate_layout, r, derive())


@FAST
@given(st.one_of(st.binary(max_size=300), scenario_dicts().map(lambda d: json.dumps(d, default=repr).encode())))
def test_links_open_a_scenario_or_the_default_with_a_message(raw):
    from gearviz.ui.session.links import decode_scenario

    for link in (base64.urlsafe_b64encode(zlib.compress(raw)).decode().rstrip("="), raw.decode("latin-1")):
        assert isinstance(outcome(decode_scenario, link), (Scenario, InputError))


@FAST
@given(st.dictionaries(st.sampled_from(sorted(_SCALARS)), nasty, max_size=3),
       field_values(GearPair, list(PAIR_FIELDS)), field_values(DynamicsConfig, list(DYNAMICS_FIELDS)))
def test_python_api_keywords_give_a_scenario_or_a_named_refusal(scalars, pair, dyn):
    assert isinstance(outcome(Scenario, pair=pair, dynamics=dyn, **scalars), (Scenario, InputError))


finite_labels = st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=4, max_size=4)


@FAST
@given(finite_labels, st.sampled_from([5e-324, 1e-300, 1e-10, 1.0, 1e10, 1e160, 1e300]))
def test_ranking_is_finite_and_scale_free_for_any_finite_labels(labels, scale):
    vals = np.array([[1.0, 2.0, 2.5, 4.0], [3.0, -1.0, 2.0, 0.5], [1e-300, 2e-300, 0.0, 5e-300]])
    r = outcome(rank_features, ["a", "b", "c"], vals, labels)
    if isinstance(r, InputError):
        return
    y = np.asarray(labels)
    for s in r:
        if s.pcc is None:
            continue
        assert -1.0 <= s.pcc <= 1.0
        yn = y / np.max(np.abs(y))
        v = vals["abc".index(s.feature)]
        assert s.pcc == pytest.approx(np.corrcoef(v / np.max(np.abs(v)), yn)[0, 1], abs=1e-9)
    with np.errstate(over="ignore", under="ignore"):
        scaled = y * scale
    exact = np.all(np.isfinite(scaled)) and np.array_equal(scaled / scale, y)  # no rounding in the rescale
    if exact and scaled.max() > scaled.min():
        again = {s.feature: s.pcc for s in outcome(rank_features, ["a", "b", "c"], vals, scaled)}
        for s in r:
            if s.pcc is not None and again[s.feature] is not None:
                assert again[s.feature] == pytest.approx(s.pcc, abs=1e-9)


plausible_dyn = st.fixed_dictionaries({}, optional={
    "n_rev": st.integers(1, 16), "fs": st.sampled_from([2e4, 5e4, 1e5, 2e5]), "f_load": st.floats(5, 60),
    "max_harmonic": st.integers(1, 8), "M1": st.floats(0.5, 100), "theta0": st.floats(-10, 10)})


@SLOW
@given(plausible_dyn, st.floats(0, 1), st.one_of(st.none(), st.floats(-20, 60)), st.integers(1, 3))
def test_accepted_scenarios_run_to_a_finite_result(dyn, zeta, snr, seeds):
    sc = outcome(Scenario, dynamics=dyn, zeta=zeta, snr_db=snr, seeds=seeds)
    if isinstance(sc, InputError):
        return
    res = outcome(Pipeline().run, sc, seconds=60)
    if isinstance(res, InputError):
        return
    assert np.all(np.isfinite(res.features))
    assert all(s.pcc is None or math.isfinite(s.pcc) for s in res.ranking)


cli_token = st.one_of(st.sampled_from(["--level", "severe", "--zeta", "--snr", "--seed", "--revs", "--fs", "--tooth",
                                       "--method", "--out", "--seeds", "--scheduler", "--force", "-1", "0", "7", "1e400",
                                       "nan", "none", "abc", "", "/", "x.npz", "d/", "local", "tcp://"]), st.text(max_size=6))


@SLOW
@given(st.sampled_from(["simulate", "reproduce", "table2"]), st.lists(cli_token, max_size=6))
def test_cli_arguments_give_exit_0_or_2_without_a_traceback(tmp_path_factory, cmd, argv):
    from gearviz.cli import main

    if cmd == "reproduce" and "--out" not in argv:
        argv = [*argv, "--out", "/"]          # refused unless --force: never run the whole study here
    if cmd == "reproduce" and "--force" in argv:
        argv = [a for a in argv if a != "--force"]
    if cmd == "simulate" and "--method" in argv:
        argv = [a for a in argv if a not in ("--method", "reference")]
    cwd = tmp_path_factory.mktemp("cli")
    here = os.getcwd()
    os.chdir(cwd)
    try:
        with bounded(60):
            try:
                rc = main([cmd, *argv])
            except SystemExit as e:  # argparse's own usage errors exit 2
                rc = e.code
    finally:
        os.chdir(here)
    assert rc in (0, 2)
