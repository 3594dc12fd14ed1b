"""Sweep axes and the command line: parsing against the schema's bounds (property-based), the Latin hypercube,
``gearviz sweep`` writing its files and refusing bad input with exit code 2."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gearviz.cli import main
from gearviz.dynamics import DynamicsConfig
from gearviz.errors import InputError
from gearviz.features import FEATURE_NAMES
from gearviz.geometry import GearPair
from gearviz.sweep import Axis, SweepSpec, axis_fields, latin_hypercube, parse_axis, single_pit_scenario

SC = single_pit_scenario()
FIELDS = axis_fields(SC, 1)


def test_fields_take_their_bounds_from_the_schema():
    assert FIELDS["module_mm"][2:4] == GearPair.param["module_mm"].bounds
    assert FIELDS["Z2"][2:] == (8, 400, True)
    assert FIELDS["zeta"][2:4] == DynamicsConfig.param["zeta"].bounds
    assert FIELDS["f_load"][1] == "Hz" and FIELDS["snr_db"][2:4] == (-60.0, 200.0)
    geo = SC.geometry()
    pitch, base = geo.pinion.pitch_height * 1e3, geo.pinion.base_height * 1e3
    assert FIELDS["radius_mm"][3] == pytest.approx(pitch - base)     # a pit at the pitch line stays on the flank
    assert FIELDS["tooth"][2:] == (0, geo.pinion.Z - 1, True)
    assert "method" not in FIELDS and "name" not in FIELDS


def test_grid_and_list_forms():
    a = parse_axis("radius_mm=0.25:1.75:7", SC, 1)
    assert a.values == pytest.approx(tuple(np.linspace(0.25, 1.75, 7))) and a.unit == "mm" and a.label == "pit radius"
    assert parse_axis("snr_db=-10,0,10").values == (-10.0, 0.0, 10.0)
    assert parse_axis("radius_mm=0.25:1.75:7").values == a.values       # default: the single-pit base
    assert parse_axis("pit_count=1:9:5", SC, 1).values == (1, 3, 5, 7, 9)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(sorted(FIELDS) + ["bogus", ""]),
       spec=st.one_of(st.text(max_size=30),
                      st.tuples(st.floats(allow_nan=True), st.floats(allow_nan=True), st.integers(-3, 2000))
                      .map(lambda t: f"{t[0]}:{t[1]}:{t[2]}"),
                      st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=6).map(lambda v: ",".join(map(str, v)))))
def test_any_axis_text_is_an_axis_within_bounds_or_an_input_error(name, spec):
    try:
        ax = parse_axis(f"{name}={spec}", SC, 1)
    except InputError as e:
        assert e.field in ("--axis", f"axis {name}")
        return
    _, _, lo, hi, integer = FIELDS[ax.name]
    assert all(lo <= v <= hi for v in ax.values) and len(set(ax.values)) == len(ax.values)
    assert not integer or all(v == round(v) for v in ax.values)


def test_latin_hypercube_puts_one_point_in_each_stratum():
    axes = (Axis("radius_mm", (0.2, 1.6)), Axis("snr_db", (-10.0, 30.0)), Axis("pit_count", (1, 4)))
    pts = latin_hypercube(axes, 10, FIELDS, seed=4)
    assert pts == latin_hypercube(axes, 10, FIELDS, seed=4) and len(pts) == 10
    for name, lo, hi in (("radius_mm", 0.2, 1.6), ("snr_db", -10.0, 30.0)):
        strata = sorted(int((p[name] - lo) / (hi - lo) * 10) for p in pts)
        assert strata == list(range(10))
    assert {p["pit_count"] for p in pts} <= {1.0, 2.0, 3.0, 4.0}
    spec = SweepSpec(SC, axes, seeds=2, method="lhs", n_points=10, condition=1)
    assert spec.points() == latin_hypercube(axes, 10, FIELDS, seed=0)
    with pytest.raises(InputError) as e:
        SweepSpec(SC, axes, seeds=2, method="lhs", condition=1)
    assert e.value.field == "--lhs"


def test_cli_sweep_writes_csv_json_and_summary(tmp_path, capsys):
    out = tmp_path / "sw"
    rc = main(["sweep", "--axis", "radius_mm=0.5,1.5", "--axis", "snr_db=0,40", "--seeds", "3", "--out", str(out),
               "--scheduler", "none"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "at 40 dB" in text and "POD >= 0.9 at 5% false alarm" in text
    rows = list(csv.reader((out / "sweep.csv").open(encoding="utf-8")))
    assert len(rows) == 1 + 4 * len(FEATURE_NAMES)
    spec = SweepSpec.from_json((out / "sweep.json").read_text(encoding="utf-8"))
    assert spec.seeds == 3 and [a.name for a in spec.axes] == ["radius_mm", "snr_db"]
    assert (out / "summary.txt").read_text(encoding="utf-8").startswith("sweep of 4 points")
    again = tmp_path / "again"
    assert main(["sweep", "--spec", str(out / "sweep.json"), "--out", str(again), "--scheduler", "none"]) == 0
    assert (again / "sweep.csv").read_text(encoding="utf-8") == (out / "sweep.csv").read_text(encoding="utf-8")
    assert json.loads((again / "sweep.json").read_text(encoding="utf-8")) == spec.to_dict()


@pytest.mark.parametrize("argv, field", [
    (["--axis", "radius_mm=0:9:3"], "axis radius_mm"),
    (["--axis", "speed=1,2"], "axis speed"),
    ([], "--axis"),
    (["--axis", "radius_mm=1", "--seeds", "1"], "seeds"),
    (["--axis", "radius_mm=1", "--scheduler", "not a host"], "scheduler"),
])
def test_cli_sweep_errors_name_the_field(argv, field, tmp_path, capsys):
    assert main(["sweep", *argv, "--out", str(tmp_path / "x")]) == 2
    assert f"gearviz: error: {field}:" in capsys.readouterr().err
