"""Sweeps: a point's features are Pipeline.run's, the detection metrics against scipy and hand-worked examples, the
smallest detectable pit, the PdM metrics, files, refusals before work, cancel."""

from __future__ import annotations

import csv
import math
import threading
import time

import numpy as np
import pytest
from scipy.stats import mannwhitneyu, pearsonr

from gearviz.errors import InputError
from gearviz.features import FEATURE_NAMES
from gearviz.pipeline import Pipeline
from gearviz.prognostics import prognostic_metrics
from gearviz.sweep import (
    Axis,
    SweepBudget,
    SweepResult,
    SweepSpec,
    auc,
    effect_size,
    parse_axis,
    pod,
    single_pit_scenario,
    sweep,
    threshold,
)
from gearviz.sweep import run as sweep_run

SHORT = {"n_rev": 2}


def _base(**kw):
    sc = single_pit_scenario()
    return sc.replace(dynamics=SHORT, **kw)


@pytest.fixture(scope="module")
def small():
    """radius × SNR on the single-pit scenario, 4 seeds, short records."""
    sc = _base()
    return sweep(sc, [parse_axis("radius_mm=0.5,1,1.5", sc, 1), parse_axis("snr_db=0,30")], seeds=4, condition=1)


# --------------------------------------------------------------------------------------------------
# a point is what Pipeline.run computes
# --------------------------------------------------------------------------------------------------
def _assert_same_as_pipeline(res: SweepResult, i: int) -> None:
    run = Pipeline().run(res.point_scenario(i))
    c = res.spec.condition
    np.testing.assert_allclose(res.damaged[i], run.features[:, :, c], rtol=1e-12, atol=0, equal_nan=True)
    np.testing.assert_allclose(res.healthy_of(i), run.features[:, :, 0], rtol=1e-12, atol=0, equal_nan=True)


def test_a_point_has_the_features_pipeline_run_gives_its_scenario(small):
    for i in (0, 3, 5):
        _assert_same_as_pipeline(small, i)
    assert small.point_scenario(3).snr_db == small.points[3]["snr_db"]
    assert small.point_scenario(3).conditions[1].layout.teeth[3][0].radius_mm == small.points[3]["radius_mm"]


def test_model_and_noise_reference_axes_match_pipeline_run():
    sc = _base()
    res = sweep(sc, [Axis("zeta", (0.03, 0.1)), Axis("noise_reference", (0, 1)), Axis("Z2", (31, 37))], seeds=2,
                condition=1)
    assert len(res.points) == 8
    for i in (0, 3, 6):
        _assert_same_as_pipeline(res, i)
    assert res.points[3] == {"zeta": 0.03, "noise_reference": 1.0, "Z2": 37.0}   # the last axis runs fastest
    assert res.point_scenario(3).noise_reference == "reference" and res.point_scenario(3).pair == (("Z2", 37),)


def test_pinion_teeth_axis_carries_the_layouts():
    sc = _base(snr_db=10.0)
    res = sweep(sc, [Axis("Z1", (17, 21)), Axis("radius_mm", (0.8,))], seeds=2, condition=1)
    ps = res.point_scenario(0)
    assert ps.conditions[1].layout.Z1 == 17 and ps.conditions[1].layout.teeth[3][0].radius_mm == 0.8
    _assert_same_as_pipeline(res, 1)


# --------------------------------------------------------------------------------------------------
# the metrics
# --------------------------------------------------------------------------------------------------
def test_auc_is_the_mann_whitney_u_over_n1_n2():
    rng = np.random.default_rng(3)
    d = rng.normal(0.5, 1.0, (7, 2))
    h = rng.normal(0.0, 1.0, (9, 2))
    d[0, 1] = h[2, 1]                                     # a tie counts one half
    got = auc(d, h)
    for j in range(2):
        assert got[j] == pytest.approx(mannwhitneyu(d[:, j], h[:, j]).statistic / (7 * 9), abs=1e-15)


def test_auc_of_a_sweep_is_mann_whitney_on_its_seeds(small):
    for i, j in ((1, FEATURE_NAMES.index("RES-F8")), (4, FEATURE_NAMES.index("DIFF-F29"))):
        d, h = small.damaged[i][:, j], small.healthy_of(i)[:, j]
        assert small.auc[i, j] == pytest.approx(mannwhitneyu(d, h).statistic / (d.size * h.size), abs=1e-15)


def test_auc_orientation_rises_with_the_damage():
    h = np.arange(5.0)[:, None]
    assert auc(h + 10, h)[0] == 1.0 and auc(h - 10, h)[0] == 0.0 and auc(h, h)[0] == 0.5


def test_effect_size_by_hand():
    d = np.array([[1.0], [2.0], [3.0]])                  # mean 2, s² = 1
    h = np.array([[0.0], [0.0], [3.0]])                  # mean 1, s² = 3
    # pooled s² = (2·1 + 2·3) / 4 = 2
    assert effect_size(d, h)[0] == pytest.approx(1 / math.sqrt(2), rel=1e-15)
    assert effect_size(h, h)[0] == 0.0
    assert effect_size(np.ones((3, 1)), np.zeros((3, 1)))[0] == math.inf


def test_effect_size_of_a_sweep_by_hand(small):
    i, j = 5, FEATURE_NAMES.index("RAW-F21")
    d, h = small.damaged[i][:, j], small.healthy_of(i)[:, j]
    sp = math.sqrt(((d.size - 1) * np.var(d, ddof=1) + (h.size - 1) * np.var(h, ddof=1)) / (d.size + h.size - 2))
    assert small.effect_size[i, j] == pytest.approx((d.mean() - h.mean()) / sp, rel=1e-12)


def test_pod_hand_worked():
    h = np.arange(1.0, 21.0)[:, None]                    # 20 healthy seeds: k = ⌊0.05·20⌋ = 1
    assert threshold(h, np.array([True]))[0] == 19.0      # one healthy seed (20) beyond: 5 % false alarm
    assert threshold(h, np.array([False]))[0] == 2.0
    up = np.array([18.0, 19.5, 20.0, 25.0, 30.0])[:, None]   # beyond 19: 19.5, 20, 25, 30
    assert pod(up, h)[0] == pytest.approx(0.8)
    down = np.array([-1.0, 1.0, 2.0, 3.0, 10.0])[:, None]    # mean 3 < 10.5; below 2: -1, 1
    assert pod(down, h)[0] == pytest.approx(0.4)
    assert pod(h, h)[0] == pytest.approx(1 / 20)             # the healthy against itself: the false-alarm rate


def test_negligible_features_get_no_metric(small):
    j = FEATURE_NAMES.index("RES-F3")
    assert small.negligible[j] and np.all(np.isnan(small.pod[:, j]))
    assert np.isfinite(small.pod[:, FEATURE_NAMES.index("RES-F8")]).all()


# --------------------------------------------------------------------------------------------------
# smallest detectable pit and the PdM metrics
# --------------------------------------------------------------------------------------------------
def _crafted(pods: list[float], seeds: int = 10) -> SweepResult:
    """A result whose first feature has the given POD at three radii (healthy 0 … 9, damaged beyond or not)."""
    sc = _base()
    spec = SweepSpec(sc, (Axis("radius_mm", (0.5, 1.0, 1.5)),), seeds=seeds, condition=1)
    h = np.tile(np.arange(float(seeds))[:, None], (1, len(FEATURE_NAMES)))[None]
    dam = np.repeat(h, 3, axis=0).copy()
    for i, p in enumerate(pods):
        hits = round(p * seeds)
        dam[i, :hits, 0] = 100.0 + np.arange(hits)
        dam[i, hits:, 0] = 4.5                        # the healthy mean: inside the healthy range, not detected
    area = np.array([0.01, 0.02, 0.04])
    return SweepResult(spec=spec, points=spec.points(), damaged=dam, healthy=h, healthy_index=np.zeros(3, int),
                       area_fraction=area, done=np.ones(3, bool))


def test_smallest_detectable_interpolates_in_area():
    res = _crafted([0.0, 0.8, 1.0])
    np.testing.assert_allclose(res.pod[:, 0], [0.0, 0.8, 1.0])
    # 0.9 lies half-way between 0.8 (area 0.02) and 1.0 (area 0.04)
    assert res.smallest_detectable(FEATURE_NAMES[0]) == pytest.approx(0.03)
    assert _crafted([1.0, 1.0, 1.0]).smallest_detectable(FEATURE_NAMES[0]) == pytest.approx(0.01)
    assert _crafted([0.0, 0.2, 0.5]).smallest_detectable(FEATURE_NAMES[0]) is None


def test_smallest_detectable_needs_one_snr(small):
    with pytest.raises(InputError) as e:
        small.smallest_detectable("RES-F8")
    assert e.value.field == "snr" and "0, 30" in e.value.message
    with pytest.raises(InputError):
        small.smallest_detectable("RES-F8", snr=5.0)
    got = small.smallest_detectable("RES-F8", snr=30.0)
    assert got is None or small.area_fraction.min() <= got <= small.area_fraction.max()


def test_detectable_table_is_every_features_smallest_detectable_pit_in_order(small):
    table = small.detectable_table(snr=30.0)
    assert sorted(r["feature"] for r in table) == sorted(FEATURE_NAMES)
    for r in table:
        assert r["area_fraction"] == small.smallest_detectable(r["feature"], snr=30.0)
    found = [r["area_fraction"] for r in table if r["area_fraction"] is not None]
    assert found == sorted(found) and all(r["area_fraction"] is None for r in table[len(found):])


def test_pdm_metrics_are_the_prognostics_of_the_seed_trajectories(small):
    out = small.pdm_metrics(snr=30.0)
    j = FEATURE_NAMES.index("RAW-F21")
    idx = [i for i, p in enumerate(small.points) if p["snr_db"] == 30.0]
    idx.sort(key=lambda i: small.points[i]["radius_mm"])
    members = [np.concatenate([[small.healthy_of(idx[0])[s, j]], small.damaged[idx, s, j]]) for s in range(4)]
    ref = prognostic_metrics(members)
    for k in ("monotonicity", "trendability", "prognosability"):
        assert out[k][j] == pytest.approx(ref[k][0], abs=1e-12)
    labels = np.concatenate([[0.0], small.area_fraction[idx]])
    assert out["pcc"][j] == pytest.approx(pearsonr(np.mean(members, axis=0), labels).statistic, abs=1e-12)
    assert out["n_members"] == 4 and out["along"] == "radius_mm"


# --------------------------------------------------------------------------------------------------
# files
# --------------------------------------------------------------------------------------------------
def test_csv_is_tidy_with_units(small, tmp_path):
    path = tmp_path / "s.csv"
    small.to_csv(str(path))
    rows = list(csv.reader(path.open(encoding="utf-8")))
    assert rows[0][:4] == ["point", "radius_mm [mm]", "snr_db [dB]", "area_fraction [-]"]
    assert len(rows) == 1 + len(small.points) * len(FEATURE_NAMES)
    row = rows[1 + 5 * len(FEATURE_NAMES) + FEATURE_NAMES.index("RES-F8")]
    assert row[4] == "RES-F8" and row[5] == "m"
    assert float(row[rows[0].index("auc [-]")]) == pytest.approx(small.auc[5, FEATURE_NAMES.index("RES-F8")])


def test_json_definition_re_runs_the_sweep(small):
    again = SweepResult.from_json(small.to_json())
    assert again.points == small.points
    np.testing.assert_array_equal(again.damaged, small.damaged)
    assert SweepSpec.from_json(small.to_json()) == small.spec


# --------------------------------------------------------------------------------------------------
# refusals, before any work
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("text, field, words", [
    ("radius_mm=0:9:3", "axis radius_mm", "allowed range [0.01"),
    ("snr_db=-100,0", "axis snr_db", "[-60, 200] dB"),
    ("pit_count=1.5,2", "axis pit_count", "whole number"),
    ("zeta=0.1,0.1", "axis zeta", "repeat"),
    ("colour=1,2", "axis colour", "unknown field"),
    ("Z2=5,31", "axis Z2", "[8, 400]"),
    ("radius_mm=1:2:x", "axis radius_mm", "whole number"),
    ("radius_mm", "--axis", "name=start:stop:n"),
    ("radius_mm=1,,2", "axis radius_mm", "needs values"),
])
def test_bad_axes_are_refused_naming_the_field(text, field, words):
    with pytest.raises(InputError) as e:
        parse_axis(text, single_pit_scenario(), 1)
    assert e.value.field == field and words in e.value.message


def test_a_point_the_model_cannot_represent_is_refused_before_work(monkeypatch):
    monkeypatch.setattr(sweep_run, "record_features", _no_work)
    sc = _base()
    with pytest.raises(InputError) as e:          # a 1.8 mm pit does not fit at the flank's top
        sweep(sc, [Axis("radius_mm", (0.5, 1.8)), Axis("u_mm", (4.0, 6.0))], seeds=2, condition=1)
    assert e.value.field == "axis radius_mm" and "radius_mm=1.8, u_mm=6" in e.value.message


def _no_work(task):
    raise AssertionError("work started")


def test_an_over_limit_sweep_is_refused_before_work_with_its_cost(monkeypatch):
    monkeypatch.setattr(sweep_run, "record_features", _no_work)
    sc = _base()
    axes = [Axis("radius_mm", tuple(np.linspace(0.2, 1.5, 50))), Axis("snr_db", tuple(range(-10, 30, 2)))]
    with pytest.raises(InputError) as e:
        sweep(sc, axes, seeds=20, condition=1, budget=SweepBudget(sets=10_000))
    assert "1,000 points (50 simulated records" in e.value.message and "20,000 noisy feature sets" in e.value.message
    big = [Axis("radius_mm", tuple(np.linspace(0.2, 1.5, 1000))), Axis("zeta", tuple(np.linspace(0, 1, 1000))),
           Axis("snr_db", tuple(np.linspace(-10, 30, 1000)))]
    t0 = time.perf_counter()
    with pytest.raises(InputError) as e:
        sweep(sc, big, seeds=2, condition=1)
    assert time.perf_counter() - t0 < 5 and "1,000,000,000 points" in e.value.message


def test_a_sweep_needs_noise_and_a_damaged_condition():
    sc = _base()
    with pytest.raises(InputError) as e:
        sweep(sc.replace(snr_db=None), [Axis("radius_mm", (1.0,))], seeds=2, condition=1)
    assert e.value.field == "snr_db"
    with pytest.raises(InputError) as e:
        sweep(sc, [Axis("radius_mm", (1.0,))], seeds=2, condition=0)
    assert e.value.field == "condition"
    with pytest.raises(InputError) as e:
        sweep(sc, [Axis("radius_mm", (1.0,))], seeds=1, condition=1)
    assert e.value.field == "seeds"


# --------------------------------------------------------------------------------------------------
# progress and cancel
# --------------------------------------------------------------------------------------------------
def test_progress_reports_partial_results_and_cancel_stops_between_tasks():
    sc = _base()
    stop = threading.Event()
    seen = []

    def progress(done, total, partial):
        seen.append((done, total, int(partial.done.sum())))
        stop.set()

    res = sweep(sc, [Axis("radius_mm", (0.5, 1.0, 1.5)), Axis("snr_db", (0.0, 10.0))], seeds=2, condition=1,
                progress=progress, cancel=stop)
    assert seen == [(2, 6, 2)]                    # one record (its two noise levels), then stopped
    assert res.cancelled and not res.complete and int(res.done.sum()) == 2
    assert np.isnan(res.pod[~res.done]).all() and np.isfinite(res.effect_size[res.done][:, 20]).all()


def test_pdm_metrics_with_damping_values_as_members():
    sc = _base(snr_db=20.0)
    res = sweep(sc, [Axis("zeta", (0.04, 0.1)), Axis("radius_mm", (0.5, 1.0, 1.5))], seeds=2, condition=1)
    out = res.pdm_metrics(members="zeta")
    j = FEATURE_NAMES.index("RES-F21")
    members = []
    for z in (0.04, 0.1):
        idx = [i for i, p in enumerate(res.points) if p["zeta"] == z]
        traj = np.concatenate([res.healthy_of(idx[0])[:, j:j + 1], res.damaged[idx, :, j].T], axis=1)
        members.append(traj.mean(axis=0))
    ref = prognostic_metrics(members)
    assert out["n_members"] == 2 and out["members"] == "zeta"
    for k in ("monotonicity", "trendability", "prognosability"):
        assert out[k][j] == pytest.approx(ref[k][0], abs=1e-12)
    with pytest.raises(InputError) as e:
        res.pdm_metrics()                          # seeds as members: the zeta axis must be fixed
    assert e.value.field == "where" and "zeta" in e.value.message
