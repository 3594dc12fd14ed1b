"""Data shaping of the ranking and studies views against the StudyResult / StudyTable numbers (no browser)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from bokeh.models import Title

from gearviz.features import FEATURE_NAMES, feature_index
from gearviz.pipeline import FeatureScore, shared_pipeline
from gearviz.ranking import normalised_trend
from gearviz.scenario import Scenario
from gearviz.studies import damping_insensitive, damping_study, noise_study, recommended_features, stable_features
from gearviz.ui.session.state import SessionState
from gearviz.ui.views.ranking_table import (
    ROUNDOFF_NOTE,
    condition_ticks,
    heatmap_features,
    indicator_of,
    is_unstable,
    ranking_frame,
    signal_type,
    sparkline_svg,
    study_frame,
    study_level_labels,
    study_lists,
    trend_frame,
)
from gearviz.ui.views.ranking_view import RankingView
from gearviz.ui.views.studies_view import StudiesView


@pytest.fixture(scope="module")
def result():
    return shared_pipeline().run(Scenario())


@pytest.fixture(scope="module")
def noisy():
    return shared_pipeline().run(Scenario(snr_db=0.0, seeds=3))


@pytest.fixture(scope="module")
def studies():
    sc = Scenario()
    return damping_study(sc), noise_study(sc)


def test_names_and_indicators():
    assert signal_type("DIFF-F29") == "DIFF" and signal_type("RAW-F1") == "RAW"
    assert indicator_of("FSB-F6").name == "trimmed mean" and indicator_of("RES-F27").name == "NA4"
    assert is_unstable("RES-F5") and not is_unstable("RES-F15")
    assert {signal_type(f) for f in FEATURE_NAMES} == {"RAW", "RES", "DIFF", "FSB"}
    with pytest.raises(Exception, match="unknown feature"):
        signal_type("RAW-F99")


def test_ranking_frame_follows_the_ranking(result):
    df = ranking_frame(result)
    assert len(df) == 114 and sorted(df.feature) == sorted(FEATURE_NAMES)
    assert list(df.feature) == [r.feature for r in result.ranking]
    assert list(df["rank"]) == list(range(1, 115))
    for row, fs in zip(df.itertuples(), result.ranking, strict=True):
        if fs.pcc_mean is None:
            assert math.isnan(row.pcc) and row.note.startswith(fs.reason)
        else:
            assert row.pcc == pytest.approx(fs.pcc_mean) and row.spearman == pytest.approx(fs.spearman)
            assert row.monotonicity == pytest.approx(fs.monotonicity) and row.spread == pytest.approx(0.0)
    scored = df.abs_pcc.to_numpy()[np.isfinite(df.pcc.to_numpy())]
    assert np.all(np.diff(scored) <= 1e-15)  # sorted by |PCC|
    f5 = df[df.feature.str.endswith("-F5")]
    assert len(f5) == 4 and f5.note.str.contains("unstable on zero-mean").all() and f5.indicator.str.contains("⚠").all()
    assert not df[~df.feature.str.endswith("-F5") & (df.note != "")].note.str.contains("unstable").any()


def test_roundoff_features_are_flagged(result):
    tiny = result.negligible  # the pipeline's round-off decision (negligible_features), unscored
    assert tiny == {"RAW-F3", "RES-F3", "DIFF-F3", "FSB-F3"}  # the means of the four zero-mean signals
    for f in tiny:
        assert np.abs(result.mean_features[feature_index(f)]).max() < 1e-9 * result.mean_features[
            feature_index(f"{signal_type(f)}-F21")].max()
    df = ranking_frame(result).set_index("feature")
    assert all(ROUNDOFF_NOTE in df.loc[f, "note"] for f in tiny)
    assert not df.drop(index=list(tiny)).note.str.contains("round-off").any()


def test_ranking_frame_with_seeds(noisy):
    df = ranking_frame(noisy)
    top = noisy.ranking[0]
    assert df.feature.iloc[0] == top.feature
    assert df.pcc.iloc[0] == pytest.approx(top.pcc_mean) and df.spread.iloc[0] == pytest.approx(top.pcc_std)
    assert (df.spread.dropna() > 0).any()


def test_sparkline_encodes_the_normalised_trend(result):
    i = feature_index("RAW-F11")
    trend = normalised_trend(result.mean_features[i])
    svg = ranking_frame(result).set_index("feature").loc["RAW-F11", "trend"]
    assert svg.startswith("<svg") and ", ".join(f"{v:.2f}" for v in trend) in svg
    assert svg.count("<circle") == len(result.scenario.conditions)
    assert sparkline_svg([0.0, float("nan"), 1.0]).startswith("<span")
    # the y pixel order follows the values (SVG y grows downwards)
    pts = sparkline_svg([0.0, 0.5, 1.0]).split('points="')[1].split('"')[0].split()
    ys = [float(p.split(",")[1]) for p in pts]
    assert ys[0] > ys[1] > ys[2]


def test_trend_frame_single_seed(result):
    m, seeds = trend_frame(result, "RAW-F11")
    i = feature_index("RAW-F11")
    np.testing.assert_allclose(m.value, result.mean_features[i])
    np.testing.assert_allclose(m.normalised, normalised_trend(result.mean_features[i]))
    assert m.normalised.iloc[0] == 0 and m.normalised.iloc[-1] == pytest.approx(1.0)
    assert (m.spread == 0).all() and len(seeds) == len(m)
    np.testing.assert_allclose(m.label_normalised, normalised_trend(result.labels))
    assert list(m.condition) == condition_ticks(result) and m.condition.iloc[1].startswith("slight (0.146")


def test_trend_frame_spread_over_seeds(noisy):
    f = noisy.ranking[0].feature
    m, seeds = trend_frame(noisy, f)
    vals = noisy.features[:, feature_index(f), :]
    mean = vals.mean(axis=0)
    expected = ((vals - mean[0]) / (mean[-1] - mean[0])).std(axis=0)
    np.testing.assert_allclose(m.spread, expected)
    assert (m.spread > 0).all() and len(seeds) == 3 * len(m)
    np.testing.assert_allclose(seeds.groupby("condition", sort=False).normalised.mean(), m.normalised, atol=1e-12)


def test_study_frames_match_the_study_tables(result, studies):
    d, n = studies
    feats = heatmap_features(result, d, n, top=15)
    assert feats[:15] == [r.feature for r in result.ranking if r.pcc is not None][:15]
    assert set(recommended_features(d, n)) <= set(feats) and len(set(feats)) == len(feats)
    df = study_frame(d, feats)
    assert len(df) == len(feats) * len(d.keys)
    for f in feats[:5]:
        np.testing.assert_allclose(df[df.feature == f].pcc, [np.nan if v is None else v for v in d.pcc(f)])
    assert study_level_labels(d) == ["0", "0.05", "0.1", "0.15"]
    assert study_level_labels(n) == ["none", "10 dB", "0 dB", "−10 dB"]
    flagged = study_frame(d, feats, flagged={feats[0]})
    assert (flagged.row == flagged.feature + np.where(flagged.feature == feats[0], " ⚠", "")).all()
    nf = study_frame(n, feats)
    assert list(nf.level.unique()) == study_level_labels(n)
    lists = study_lists(d, n)
    assert lists["insensitive"] == damping_insensitive(d, 10)
    assert [r["feature"] for r in lists["stable"]] == [r["feature"] for r in stable_features(n, 10)]
    assert lists["recommended"] == recommended_features(d, n, 10)


def test_views_follow_the_state_without_a_server():
    state = SessionState()
    view = RankingView(state)
    assert view.feature == state.result.ranking[0].feature and view.table.selection == [0]
    view.select("RAW-F11")
    assert view.feature == "RAW-F11" and "interquartile range" in view.definition.object
    root = view.trend.get_root()
    assert view.trend_title().startswith("RAW-F11 (interquartile range)")
    assert view.trend_title() in [t.text for t in root.select({"type": Title})]  # the drawn title follows
    state.submit(zeta=0.0)
    assert view.feature == "RAW-F11"
    assert view.table.value.feature.iloc[view.table.selection[0]] == "RAW-F11"
    assert list(view.table.value.feature) == [r.feature for r in state.result.ranking]
    view.select("DIFF-F5")
    assert "unstable on zero-mean" in view.definition.object
    view.signal = "DIFF"
    assert len(view.table.current_view) == 32

    studies = StudiesView(state)
    assert state.damping is None
    studies.run(wait=True)
    assert state.damping is not None and "Recommended" in studies.lists.object
    state.submit(zeta=0.05)  # follow: recomputed for the new scenario
    assert state.damping is not None and state.scenario.zeta == 0.05


def test_unscored_features_are_listed_last_with_their_reason(result):
    i = feature_index("RES-F5")
    feats = result.features.copy()
    feats[:, i, 1] = np.inf  # what a harmonic mean of a zero-mean signal can do
    rest = [r for r in result.ranking if r.feature != "RES-F5"]
    broken = replace(result, features=feats, ranking=(*rest, FeatureScore("RES-F5", None, None, None, None, None,
                                                                           "not finite in some condition")))
    df = ranking_frame(broken)
    last = df.iloc[-1]
    assert last.feature == "RES-F5" and math.isnan(last.pcc) and math.isnan(last.spearman)
    assert last.note.startswith("not finite in some condition") and "unstable on zero-mean" in last.note
    assert last.trend.startswith("<span")  # no sparkline
    m, _ = trend_frame(broken, "RES-F5")
    assert not np.isfinite(m.value.iloc[1])
    state = SessionState()
    state.result = broken
    view = RankingView(state)
    view.select("RES-F5")
    assert "No score: not finite in some condition" in view.definition.object
    assert "no score" in view.trend_title()
    view.trend.get_root()  # draws without raising
