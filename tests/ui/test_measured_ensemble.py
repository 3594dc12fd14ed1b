"""Several uploaded records ranked as a propagation of their own, beside the model's ranking: in process (the
sources hold the core's numbers), then uploaded in a real browser."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gearviz
from gearviz.ensemble import ensemble_features
from gearviz.features import FEATURE_NAMES
from gearviz.measured import read_record
from gearviz.ordertrack import analyse
from gearviz.scenario import Scenario
from gearviz.ui.editors.measured_ensemble import MeasuredEnsemble
from gearviz.ui.editors.measured_panel import MeasuredPanel
from gearviz.ui.session.state import SessionState

LEVELS = ("perfect", "slight", "moderate", "severe")
HOSTILE = "<img src=x onerror=window.__gvPwned=1>[a](javascript:alert(1)) severe.npz"


@pytest.fixture(scope="module")
def records(tmp_path_factory) -> list[Path]:
    """The four presets of the default scenario, as `gearviz simulate --out` writes them; the last one under a
    hostile file name."""
    folder = tmp_path_factory.mktemp("ensemble")
    names = [f"{lvl}.npz" for lvl in LEVELS[:3]] + [HOSTILE]
    return [gearviz.simulate(layout=lvl).to_npz(folder / n) for lvl, n in zip(LEVELS, names, strict=True)]


@pytest.fixture(scope="module")
def state() -> SessionState:
    return SessionState(scenario=Scenario())


def test_records_ranked_beside_the_model_in_process(state: SessionState, records: list[Path]) -> None:
    p = MeasuredPanel(state)
    p.__panel__()
    e = p.ensemble
    assert isinstance(e, MeasuredEnsemble)
    assert e.load([(r.read_bytes(), r.name) for r in records]), e.message
    assert e._channel.value == "y1" and e._unit.value == "m"
    labels = [float(v) for v in state.result.labels]
    e.set_labels(labels)
    e._tsa.value = False            # as the model: the averaged revolution's fewer samples move the order statistics
    assert e.run(), e.message
    # the core's numbers, computed here independently of the panel
    analyses = [analyse(read_record(r), "y1", angle="angle") for r in records]
    ens = ensemble_features(analyses, labels)
    np.testing.assert_array_equal(e.ensemble.features, ens.features)
    rows = e._sources["ensemble-ranking"].data
    model = [s for s in state.result.ranking if s.pcc is not None][:10]
    assert rows["model_feature"] == [s.feature for s in model]
    assert rows["feature"] == [s.feature for s in ens.ranking[:10]]
    assert rows["model_pcc"] == [f"{s.pcc_mean:.3f}" for s in model]
    # the records of the model's own conditions rank as the model
    assert rows["feature"] == rows["model_feature"] and rows["pcc"] == rows["model_pcc"]
    recs = e._sources["ensemble-records"].data
    assert recs["file"] == [r.name for r in records] and set(recs["reference"]) == {"perfect.npz"}
    trend = e._sources["ensemble-trend"].data
    assert trend["feature"] == rows["feature"][:5] and all(len(x) == 4 for x in trend["xs"])
    j = FEATURE_NAMES.index(trend["feature"][0])
    np.testing.assert_allclose(trend["ys"][0], ens.trend[j])
    model_trend = e._sources["ensemble-model-trend"].data
    np.testing.assert_allclose(model_trend["ys"][0], trend["ys"][0], rtol=1e-6, atol=1e-9)
    assert "4 records ranked" in e._info.object and "10 of the top 10 ranks" in e._info.object
    ranking = e._csv("ranking").getvalue().decode()
    assert ranking.splitlines()[1].split(",")[1] == rows["feature"][0]
    assert HOSTILE.split(">")[0] not in e._info.object
    # a new upload replaces the ranked records: nothing stale stays on screen
    assert not e.load([(r.read_bytes(), r.name) for r in records[:2]])
    assert e.ensemble is None and e._sources["ensemble-ranking"].data["feature"] == [] and e._downloads[0].disabled


def test_refusals_name_the_file(state: SessionState, records: list[Path], tmp_path: Path) -> None:
    e = MeasuredEnsemble(state)
    e.__panel__()
    files = [(r.read_bytes(), r.name) for r in records]
    assert not e.load(files[:2]) and "give 3 to" in e.message and e._go.disabled
    assert not e.load([*files[:3], (b"x", "rig.xlsx")]) and "rig.xlsx: unknown format" in e.message
    assert not e.load([*files[:3], (b"t,acc\n0,1\n0.1,x\n", "bad.csv")]) and "bad.csv, column" in e.message
    assert not e.load([files[0], files[0], files[1]]) and "two records are named perfect.npz" in e.message
    assert not e.run() and "upload 3 or more records" in e.message
    assert e.load(files), e.message
    e.set_labels([1.0, 1.0, 1.0, 1.0])
    assert not e.run() and "damage label" in e.message and "all labels are equal" in e.message
    e.set_labels([0.0, 1.0, 2.0, 3.0], ["a", "a", "b", ""])
    assert not e.run() and "member" in e.message and HOSTILE in e.message
    e.set_labels([0.0, 1.0, 2.0, 3.0], ["a", "a", "a", "b"])
    assert not e.run() and "member 'b' has 1 record" in e.message
    e.set_labels([0.0, 1.0, 2.0, 3.0], ["<i>a", "<i>a", "b", "b"])
    assert e.run(), e.message
    assert e.ensemble.prognostics is not None and "2 members (\\<i\\>a, b)" in e._info.object   # text, not markup
    # a record that fails the analysis is named: too short for a constant speed's two revolutions
    t = np.arange(300) / 10e3
    short = "t,y1\n" + "".join(f"{a:.12g},{np.sin(a):.12g}\n" for a in t)
    assert e.load([*[(_csv_bytes(tmp_path, i), f"ok{i}.csv") for i in range(2)], (short.encode(), "short.csv")]), e.message
    e._shaft.value = 30.0
    e.set_labels([0.0, 1.0, 2.0])
    assert not e.run() and "short.csv" in e.message and "revolutions" in e.message


def _csv_bytes(tmp_path: Path, i: int) -> bytes:
    t = np.arange(4000) / 10e3
    y = np.cos(2 * np.pi * 19 * 30 * t) * (1 + 0.1 * i) + 0.01 * i * np.cos(2 * np.pi * 30 * t)
    return ("t,y1\n" + "".join(f"{a:.12g},{b:.12g}\n" for a, b in zip(t, y, strict=True))).encode()


@pytest.mark.ui
def test_browser_four_records_ranked_beside_the_model(app_url: str, page, records: list[Path]) -> None:
    """Acceptance: upload the four records (one with a hostile name) in one go, give their labels, rank them; the
    table of the records' best features beside the model's appears, the hostile name as text; no traceback, no
    request off the host."""
    from helpers import LOAD_TIMEOUT, cds, click_tab, deep_text, no_traceback, output, settle, wait_sources, wait_until

    labels = [float(v) for v in SessionState(scenario=Scenario()).result.labels]
    page.goto(app_url, timeout=LOAD_TIMEOUT)
    wait_sources(page, ["strip:source"], timeout=90)
    click_tab(page, "Measured record")
    page.locator(".gv-ensemble-files input[type=file]").set_input_files([str(r) for r in records])
    wait_until(lambda: "4 records loaded" in deep_text(page, ".gv-ensemble-info"), 60, "the upload")
    boxes = page.locator(".gv-ensemble-label input")
    wait_until(lambda: boxes.count() == 4, 30, "four label inputs")
    for i, v in enumerate(labels):
        boxes.nth(i).fill(repr(v))
        boxes.nth(i).press("Enter")
    page.locator(".gv-ensemble-tsa input").uncheck()
    settle(page)
    page.locator(".gv-ensemble-go button").click()
    wait_sources(page, ["ensemble-ranking:source", "ensemble-trend:source"], timeout=60)
    rows = cds(page, "ensemble-ranking:source")
    assert len(rows["feature"]) == 10 and rows["feature"] == rows["model_feature"], rows
    assert rows["pcc"] == rows["model_pcc"]
    assert cds(page, "ensemble-records:source")["file"][-1] == HOSTILE
    text = deep_text(page, ".gv-view-ensemble")
    assert HOSTILE in text and "4 records ranked" in text and rows["feature"][0] in text
    assert page.evaluate("() => window.__gvPwned === undefined")
    assert page.locator(".gv-view-ensemble img").count() == 0
    page.set_viewport_size({"width": 1400, "height": 1800})
    view = page.locator(".gv-view-ensemble").first
    view.scroll_into_view_if_needed()
    settle(page)
    view.screenshot(path=str(output("screenshot_measured_ensemble.png")))
    no_traceback(page)
