"""Regression tests: every bad input found by fuzzing is an InputError naming the user's field, never a hang, a memory
blow-up or another exception. A pytest timeout stands against a hang; how fast the refusals are is measured by
``benchmarks/bench_refusals.py``."""

from __future__ import annotations

import base64
import json
import subprocess
import sys
import time
import zlib

import numpy as np
import pytest

from gearviz.errors import MAX_JSON_DEPTH, InputError, check_int, check_range, parse_json
from gearviz.order_domain import _fast_points_per_rev
from gearviz.pipeline import Pipeline
from gearviz.pitting import MAX_PITS_PER_TOOTH, PitLayout
from gearviz.ranking import rank_features
from gearviz.scenario import MAX_CONDITIONS, Scenario
from gearviz.ui.session.links import decode_scenario, encode_scenario


def _link(obj) -> str:
    raw = (obj if isinstance(obj, str) else json.dumps(obj)).encode()
    return base64.urlsafe_b64encode(zlib.compress(raw, 9)).rstrip(b"=").decode()


def _field(fn, *a, **kw) -> InputError:
    with pytest.raises(InputError) as e:
        fn(*a, **kw)
    return e.value


# 1. n_rev with a prime factor above 5 --------------------------------------------------------------
@pytest.mark.timeout(60)
@pytest.mark.parametrize("n_rev", [7, 11, 13, 14])
def test_any_record_length_finishes_with_a_finite_result(n_rev):
    res = Pipeline().run(Scenario(dynamics={"n_rev": n_rev}))
    raw = res.signals[0][0].raw
    assert raw.size % n_rev == 0 and np.all(np.isfinite(res.features))


@pytest.mark.parametrize("n, n_rev", [(13324, 4), (23317, 7), (36641, 11), (3331, 1)])
def test_points_per_rev_is_the_next_5_smooth_length(n, n_rev):
    p = _fast_points_per_rev(n, n_rev)
    smooth = [q for q in range(round(n / n_rev), p + 1) if all(_residue(q, f) for f in [q])]
    assert p >= round(n / n_rev) and _is_5_smooth(p) and smooth[0] == p


def _is_5_smooth(q: int) -> bool:
    for f in (2, 3, 5):
        while q % f == 0:
            q //= f
    return q == 1


def _residue(q: int, _: int) -> bool:
    return _is_5_smooth(q)


# 2. sizes bounded before allocating -----------------------------------------------------------------
@pytest.mark.timeout(10)
def test_a_link_with_a_billion_teeth_is_refused_at_once():
    sc = json.loads(Scenario().to_json())
    sc["conditions"][1]["layout"]["Z1"] = 1e9
    e = _field(decode_scenario, _link(sc))
    assert e.field == "s" and "Z1" in e.message and "[8, 200]" in e.message
    sc["conditions"][1]["layout"]["Z1"] = 10**9
    assert "Z1" in _field(decode_scenario, _link(sc)).message


def test_too_many_pits_or_conditions_are_refused_naming_the_limit():
    pits = [{"u_mm": 4.0, "z_mm": 1.0, "radius_mm": 0.01, "depth_mm": 0.1}] * (MAX_PITS_PER_TOOTH + 1)
    e = _field(PitLayout.from_dict, {"Z1": 19, "teeth": {"3": pits}})
    assert e.field == "tooth[3]" and str(MAX_PITS_PER_TOOTH) in e.message
    conds = Scenario().to_dict()["conditions"]
    many = [dict(conds[0], name=f"c{i}") for i in range(MAX_CONDITIONS + 1)]
    e = _field(Scenario.from_dict, {"conditions": many})
    assert e.field == "conditions" and str(MAX_CONDITIONS) in e.message


# 3. links and JSON -----------------------------------------------------------------------------------
@pytest.mark.parametrize("text", [
    "[" * 100000, "1" * 5000, '{"zeta": 1e400}', "[1,2]", '{"dynamics":[1]}', '{"conditions":["x"]}',
    '{"conditions":[{"layout":{"Z1":19}}, {"name":"a","layout":{"Z1":19}}, {"name":"b","layout":{"Z1":19}}]}',
    '{"pair": {"Z1": Infinity}}', '{"zeta": NaN}', "", "null", '"abc"', "\x00\xff",
])
def test_broken_scenario_json_is_an_input_error(text):
    e = _field(Scenario.from_json, text)
    assert e.field in ("scenario", "dynamics", "conditions", "conditions[0]", "Z1", "pair.Z1", "zeta") or \
        e.field.startswith("conditions"), e
    assert len(str(e)) < 300


@pytest.mark.parametrize("pits", [5.0, ["abc"], [[1, 2]], "x", [{"u_mm": "4", "z_mm": 1, "radius_mm": 1, "depth_mm": 1}],
                                  [{"u_mm": 4, "z_mm": 10, "radius_mm": None, "depth_mm": 1}]])
def test_malformed_pits_name_the_tooth(pits):
    d = Scenario().to_dict()
    d["conditions"][1]["layout"]["teeth"] = {"3": pits}
    e = _field(Scenario.from_dict, d)
    assert e.field.startswith("slight.tooth[3]"), e


def test_a_label_that_is_not_a_number_names_the_condition():
    d = Scenario().to_dict()
    d["conditions"][2]["label"] = "abc"
    assert _field(Scenario.from_dict, d).field == "moderate.label"


@pytest.mark.parametrize("link", ["%%%", "AAAA", _link("[1,2]"), _link("[" * 5000), _link('{"seeds": 1e400}'),
                                  "A" * 10_000_000])
def test_a_broken_link_opens_the_default_scenario_with_a_message(link):
    from gearviz.ui.session.links import session_state

    state = session_state(link)
    assert state.scenario == Scenario() and "link" in state.error and len(state.error) < 400


def test_a_good_link_round_trips():
    sc = Scenario(zeta=0.1)
    assert decode_scenario(encode_scenario(sc)) == sc


def test_json_depth_and_size_are_bounded():
    assert parse_json("[" * MAX_JSON_DEPTH + "]" * MAX_JSON_DEPTH, "x") is not None
    assert "nested" in _field(parse_json, "[" * (MAX_JSON_DEPTH + 1) + "]" * (MAX_JSON_DEPTH + 1), "x").message


# 4. values that skipped their schema ----------------------------------------------------------------
@pytest.mark.parametrize("pair, field", [
    ({"Z1": "abc"}, "Z1"), ({"Z1": None}, "Z1"), ({"Z1": "19.0"}, "Z1"), ({"Z1": [19]}, "Z1"), ({"Z1": 10**400}, "Z1"),
    ({"Z1": 19.0}, "Z1"), ({"module_mm": True}, "module_mm"), ({"module_mm": 45.0}, "module_mm"),
    ({"youngs_modulus_gpa": 1e-6}, "youngs_modulus_gpa"), ({"poisson": 0.4999}, "poisson"),
    ({"module_mm": 3 + 1j}, "module_mm"),
])
def test_pair_values_are_checked_against_the_gear_pair_schema(pair, field):
    e = _field(Scenario, pair=pair)
    assert e.field == field and ("range" in e.message or "number" in e.message)


@pytest.mark.parametrize("dyn, field", [({"kg": [1]}, "kg"), ({"solver": 1}, "solver"), ({"method": "rk45"}, "method"),
                                        ({"m1": 1j}, "m1"), ({"n_rev": 4.0}, "n_rev"), ({"n_rev": True}, "n_rev")])
def test_dynamics_values_are_checked_against_their_schema(dyn, field):
    assert _field(Scenario, dynamics=dyn).field == field


@pytest.mark.parametrize("kw, field", [(dict(seed="a"), "seed"), (dict(sideband_orders=[]), "sideband_orders"),
                                       (dict(seeds=2.0), "seeds"), (dict(zeta=True), "zeta"), (dict(snr_db="0"), "snr_db"),
                                       (dict(n_harmonics=0), "n_harmonics")])
def test_scalars_are_checked(kw, field):
    assert _field(Scenario, **kw).field == field


@pytest.mark.parametrize("tooth", [3.0, "3", True])
def test_api_tooth_must_be_an_integer(tooth):
    import gearviz

    assert _field(gearviz.simulate, layout="severe", tooth=tooth).field == "tooth"


# 5. tiny physical values -------------------------------------------------------------------------------
@pytest.mark.parametrize("pair, field", [({"youngs_modulus_gpa": 1e-320 / 1e9}, "youngs_modulus_gpa"),
                                         ({"youngs_modulus_gpa": 1e-300}, "youngs_modulus_gpa"),
                                         ({"module_mm": 2.2e-308}, "module_mm")])
def test_denormal_physical_values_are_refused_by_their_bounds(pair, field):
    e = _field(Scenario, pair=pair)
    assert e.field == field and "outside the allowed range" in e.message


# 6. ranking with extreme labels ------------------------------------------------------------------------
@pytest.mark.parametrize("scale", [5e-324, 1e-300, 1.0, 1e160, 1e300])
def test_pcc_does_not_change_when_labels_are_rescaled(scale):
    rng = np.random.default_rng(0)
    values = rng.normal(size=(6, 4))
    base = np.array([0.0, 1.0, 2.0, 3.0])
    ref = {s.feature: s.pcc for s in rank_features(list("abcdef"), values, base)}
    got = {s.feature: s.pcc for s in rank_features(list("abcdef"), values, base * scale)}
    direct = {k: float(np.corrcoef(values[i], base)[0, 1]) for i, k in enumerate("abcdef")}
    for k in ref:
        assert got[k] == pytest.approx(ref[k], abs=1e-12) and got[k] == pytest.approx(direct[k], abs=1e-12)


def test_pcc_of_huge_feature_values_is_finite_and_right():
    values = np.array([[1e300, 2e300, 2.5e300, 4e300]])
    s = rank_features(["a"], values, [0, 1, 2, 3])[0]
    assert s.pcc == pytest.approx(np.corrcoef([1, 2, 2.5, 4], [0, 1, 2, 3])[0, 1], abs=1e-12)


# 7. work bounded --------------------------------------------------------------------------------------
@pytest.mark.timeout(20)
@pytest.mark.parametrize("dyn", [{"n_rev": 1000, "fs": 1.5e6}, {"f_load": 1.0, "fs": 1e7}])
def test_huge_records_are_refused_before_any_work(dyn):
    e = _field(Scenario, dynamics=dyn)
    assert e.field == "f_load" and "samples" in e.message


def test_total_work_is_bounded_naming_the_limit():
    e = _field(Scenario, dynamics={"n_rev": 100}, snr_db=0.0, seeds=64)
    assert e.field == "seeds" and "limit" in e.message


@pytest.mark.timeout(20)
def test_thousands_of_pits_on_one_tooth_are_refused_quickly():
    lay = PitLayout.healthy(19)
    many = tuple(lay.teeth[0] for _ in range(0))  # noqa: F841 - keep the name local
    from gearviz.pitting import Pit

    pits = tuple(Pit(4.0, 0.01 + 0.003 * i, 0.001, 0.01) for i in range(12000))
    bad = lay.with_tooth(3, pits)
    conds = Scenario().conditions
    e = _field(Scenario, conditions=(conds[0], conds[1].__class__("big", bad), conds[2]))
    assert e.field == "big.tooth[3]" and str(MAX_PITS_PER_TOOTH) in e.message


# 8. messages --------------------------------------------------------------------------------------------
def test_messages_quote_a_short_excerpt_of_a_huge_value():
    e = _field(check_range, "zeta", "x" * 10_000_000, 0, 1)
    assert len(str(e)) < 200
    e = _field(check_int, "seeds", 10**5000, 1, 64)
    assert len(str(e)) < 200


def test_a_nan_pit_radius_names_the_radius():
    d = Scenario().to_dict()
    d["conditions"][1]["layout"]["teeth"]["3"][0]["radius_mm"] = float("nan")
    e = _field(Scenario.from_dict, json.loads(json.dumps(d)))
    assert e.field == "slight.tooth[3].pit[0].radius_mm"


def test_an_overflowing_pit_radius_names_the_radius_not_the_labels():
    from gearviz.pitting import Pit

    sc = Scenario()
    lay = sc.conditions[1].layout.with_tooth(3, (Pit(4.0, 10.0, 1e308, 1.0),))
    conds = list(sc.conditions)
    conds[1] = conds[1].__class__("slight", lay)
    e = _field(Scenario, conditions=tuple(conds))
    assert e.field.startswith("slight.tooth[3].pit[0]") and "labels" not in e.field


def test_equal_default_labels_name_the_conditions_not_an_internal_field():
    from gearviz.scenario import Condition

    healthy = Scenario().conditions[0].layout
    sc = Scenario(conditions=tuple(Condition(n, healthy) for n in ("a", "b", "c")))
    e = _field(sc.labels)
    assert e.field == "conditions" and "pitted area" in e.message


# 9. CLI ------------------------------------------------------------------------------------------------
def _cli(*args: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gearviz.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=60)


@pytest.mark.parametrize("make, args, needle", [
    (None, ["simulate", "--out", ""], "empty"),
    ("dir", ["simulate", "--out", "d"], "folder"),
    (None, ["simulate", "--out", "missing/x.npz"], "does not exist"),
    ("file", ["simulate", "--out", "f/x.npz"], "is a file"),
    (None, ["simulate", "--out", "a" * 300], "longer than"),
    ("file", ["reproduce", "--out", "f"], "is a file"),
    ("full", ["reproduce", "--out", "d"], "not empty"),
    (None, ["reproduce", "--out", "new", "--scheduler", "bogus"], "scheduler"),
    (None, ["reproduce", "--out", "/"], "not empty"),
])
def test_cli_refuses_bad_outputs_with_one_line_and_exit_2(tmp_path, make, args, needle):
    if make == "dir":
        (tmp_path / "d").mkdir()
    elif make == "file":
        (tmp_path / "f").write_text("x")
    elif make == "full":
        (tmp_path / "d").mkdir()
        (tmp_path / "d" / "x").write_text("x")
    r = _cli(*args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr and needle in lines[0], r.stderr
    assert not (tmp_path / "..npz").exists() and not (tmp_path / "new").exists()


@pytest.mark.timeout(30)
def test_cli_unreachable_scheduler_fails_within_the_stated_timeout(tmp_path):
    from gearviz.cluster import CONNECT_TIMEOUT_S

    t = time.perf_counter()
    r = _cli("reproduce", "--out", "new", "--scheduler", "tcp://127.0.0.1:9", cwd=tmp_path)
    wall = time.perf_counter() - t
    assert r.returncode == 2 and "within" in r.stderr and "Traceback" not in r.stderr
    assert CONNECT_TIMEOUT_S <= 10 and wall < CONNECT_TIMEOUT_S + 8
