"""The Explore tab: in process (its sources hold the core's sweep numbers; refusals by field and by budget before any
work; progress, cancel and restart on a stand-in session loop; a tapped cell submits that point), then in a real
browser (a 2-axis sweep started, watched, cancelled, restarted, finished, a cell tapped into the first tab)."""

from __future__ import annotations

import csv
import io
import json
import math
import threading
import urllib.parse

import numpy as np
import pytest
from helpers import Loop
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import gearviz.sweep.run as sweep_run
from gearviz.features import FEATURE_NAMES, feature_index
from gearviz.sweep import SweepSpec, parse_axis, single_pit_scenario, sweep
from gearviz.ui.session.state import SessionState
from gearviz.ui.views.explore_maps import feature_order, line_points
from gearviz.ui.views.explore_view import SESSION_BUDGET, ExploreView


def _small(v: ExploreView, n1: str = "3", snr: tuple[str, str, str] = ("20", "40", "2"), seeds: int = 4) -> None:
    r1, r2 = v.rows
    r1.field.value, r1.start.value, r1.stop.value, r1.n.value = "radius_mm", "0.5", "1.5", n1
    r2.field.value, (r2.start.value, r2.stop.value, r2.n.value) = "snr_db", snr
    v.seeds.value = seeds


@pytest.fixture(scope="module")
def session() -> SessionState:
    return SessionState()


@pytest.fixture(scope="module")
def done(session: SessionState) -> tuple[ExploreView, list[int]]:
    opened: list[int] = []
    v = ExploreView(session, open_first=lambda: opened.append(1))
    v.__panel__()
    _small(v)
    assert v.start() and v.result is not None and v.result.complete
    return v, opened


def test_the_maps_hold_the_cores_numbers(done) -> None:
    v, _ = done
    res = v.result
    sc = single_pit_scenario()
    ref = sweep(sc, [parse_axis("radius_mm=0.5:1.5:3", sc, 1), parse_axis("snr_db=20:40:2")], seeds=4, condition=1)
    np.testing.assert_array_equal(res.pod, ref.pod)                 # the same sweep as the core's, same bits
    assert [p["radius_mm"] for p in res.points] == [0.5, 0.5, 1.0, 1.0, 1.5, 1.5]
    heat = v._sources["heat"].data
    line = line_points(res, {"snr_db": 40.0})                         # the "at" default: the last SNR
    assert line == [1, 3, 5]
    rows = list(dict.fromkeys(heat["feature"]))
    assert rows == feature_order(res, {"snr_db": 40.0})[:20] and len(heat["pod"]) == 20 * 3
    for k, (f, i) in enumerate(zip(heat["feature"], heat["point"], strict=True)):
        assert i in line
        j = feature_index(f)
        assert heat["pod"][k] == res.pod[i, j] and heat["auc"][k] == res.auc[i, j]
        assert heat["area"][k] == pytest.approx(100 * res.area_fraction[i])
    # rows: the smallest detectable pit first (the core's, at 40 dB), never-detected after every detected one
    area = [res.smallest_detectable(f, 40.0) for f in rows]
    det = [a for a in area if a is not None]
    assert det == sorted(det) and all(a is None for a in area[len(det):])
    assert list(v._figs["heat"].y_range.factors) == rows[::-1]        # best at the top
    # the axis × axis map: every point, the first chosen feature
    pair = v._sources["pair"].data
    f0 = v.features.value[0]
    assert pair["point"] == list(range(6)) and pair["pod"] == [float(x) for x in res.pod[:, feature_index(f0)]]
    assert pair["x"] == ["0.5", "0.5", "1", "1", "1.5", "1.5"] and pair["y"] == ["20", "40"] * 3
    # the curves: the three best by default, along the radius at 40 dB
    lines = v._sources["lines"].data
    assert v.features.value == rows[:3] and len(lines["xs"]) == 3 and lines["xs"][0] == [0.5, 1.0, 1.5]
    assert lines["ys"][0] == [float(res.pod[i, feature_index(rows[0])]) for i in line]
    assert v._figs["heat"].xaxis.axis_label == "pit radius [mm]"
    assert v._figs["curve"].yaxis.axis_label == "POD at 5 % false alarm"
    assert "done: 6 points × 4 seeds" in v.status.value


def test_another_slice_and_features_redraw(done) -> None:
    v, _ = done
    v.at.value = 20.0
    assert v._sources["heat"].data["point"][:3] == [0, 2, 4]
    assert "at signal-to-noise ratio = 20 dB" in v._figs["heat"].title.text
    v.features.value = ["RES-F28", "RAW-F8"]
    assert [f.split(" ")[0] for f in v._sources["lines"].data["feature"]] == ["RES-F28", "RAW-F8"]
    assert v._sources["pair"].data["pod"] == [float(x) for x in v.result.pod[:, feature_index("RES-F28")]]
    assert "RES-F28" in v._figs["pair"].title.text
    v.at.value = 40.0


def test_downloads_the_tidy_csv_and_the_json_that_reruns_it(done) -> None:
    v, _ = done
    rows = list(csv.reader(io.StringIO(v._csv().getvalue().decode())))
    assert rows[0][:4] == ["point", "radius_mm [mm]", "snr_db [dB]", "area_fraction [-]"]
    assert len(rows) == 1 + 6 * len(FEATURE_NAMES)
    spec = SweepSpec.from_json(v._json().getvalue().decode())
    assert spec.to_dict() == v.result.spec.to_dict() and json.loads(v._json().getvalue())["seeds"] == 4


def test_a_tapped_cell_opens_its_point_in_the_first_tab(done, session: SessionState) -> None:
    v, opened = done
    heat = v._sources["heat"]
    k = heat.data["point"].index(3)                   # radius 1 mm at 40 dB
    heat.selected.indices = [k]
    assert opened and heat.selected.indices == []
    want = v.result.point_scenario(3)
    assert session.scenario == want and session.result.scenario == want
    assert session.scenario.snr_db == 40.0 and session.scenario.seeds == 4
    assert session.scenario.conditions[1].layout.teeth[3][0].radius_mm == 1.0
    assert "pit radius = 1 mm, signal-to-noise ratio = 40 dB" in v.opened.value


def test_bad_axes_are_refused_by_the_field_and_the_last_result_stays(done) -> None:
    v, _ = done
    before, heat = v.result, dict(v._sources["heat"].data)
    r1 = v.rows[0]
    r1.stop.value = "5"
    assert r1.message.visible and r1.message.value.startswith("pit radius [mm]: ")
    assert "outside the allowed range [0.01, 1.8654] mm" in r1.message.value
    assert not v.start() and v.result is before and v._sources["heat"].data == heat   # nothing ran, nothing redrawn
    r1.stop.value = "1.5"
    assert not r1.message.visible and v.cost.value.startswith("cost: 6 points")
    r1.n.value = "many"
    assert "pit radius [mm]: values: 'many' is not a number" in r1.message.value
    r1.n.value = "3"
    v.rows[1].field.value = "radius_mm"
    assert v.rows[1].message.visible and "already swept by the axis above" in v.rows[1].message.value and not r1.message.visible
    v.rows[1].field.value = "snr_db"
    assert not v.rows[1].message.visible


def test_a_sweep_over_the_session_limit_is_refused_with_its_cost_before_any_work(session, monkeypatch) -> None:
    def never(task):
        raise AssertionError("a refused sweep simulated a record")
    monkeypatch.setattr(sweep_run, "record_features", never)
    v = ExploreView(session)
    _small(v, n1="100", snr=("-10", "40", "20"), seeds=20)          # 2,000 points × 20 seeds
    assert not v.start() and v.result is None and not v.running
    assert "2,000 points (100 simulated records × their noise levels) × 20 seeds = 40,000 noisy feature sets" \
        in v.cost.value and f"limit of {SESSION_BUDGET.sets:,}" in v.cost.value
    _small(v, n1="201", snr=("20", "20", "1"), seeds=2)
    assert not v.start() and "more than the limit of 200 simulated records" in v.cost.value


def test_progress_cancel_and_restart_on_the_sessions_loop(session, monkeypatch) -> None:
    """Records wait at a gate: the first finishes, its partial maps are drawn on the loop, cancel stops the rest;
    a restart runs the whole sweep."""
    gate, calls = threading.Event(), []
    real = sweep_run.record_features

    def gated(task):
        calls.append(task)
        if len(calls) > 1 and not gate.wait(60):
            raise AssertionError("the test never opened the gate")
        return real(task)
    monkeypatch.setattr(sweep_run, "record_features", gated)
    monkeypatch.setattr("gearviz.ui.views.explore_view.PARTIAL_EVERY_S", 0.0)
    loop = Loop()
    v = ExploreView(session, schedule=loop.schedule)
    _small(v)
    assert v.start() and v.running and v.cancel_button.disabled is False and v.start_button.disabled
    loop.run(until=lambda: v.result is not None and v.result.done.any())
    part = v.result
    assert part.done.tolist() == [True, True, False, False, False, False]    # one record: radius 0.5 at both SNRs
    assert "running: 2 of 6 points (33 %)" in v.status.value and "s left" in v.status.value
    pods = v._sources["heat"].data["pod"]
    assert any(math.isfinite(p) for p in pods) and any(math.isnan(p) for p in pods)   # grey until computed
    v.cancel()
    gate.set()
    loop.run(until=lambda: not v.running)
    assert v.result.cancelled and 2 <= int(v.result.done.sum()) < 6 and "cancelled after" in v.status.value
    assert not v.start_button.disabled and not v.csv_download.disabled
    calls.clear()
    assert v.start()                                                           # restart
    loop.run(until=lambda: not v.running)
    assert v.result.complete and not v.result.cancelled and len(calls) == 3
    assert all(math.isfinite(p) for p in v._sources["pair"].data["pod"])
    best = feature_order(v.result, {"snr_db": 40.0})
    assert v.features.value == best[:3] and v._sources["points"].data["feature"][0] == best[0]   # not the partial's


def test_the_sweep_goes_to_the_dask_scheduler_the_server_names(session, monkeypatch) -> None:
    """GEARVIZ_DASK_SCHEDULER sends the sweep to Dask, as the studies; a scheduler that does not answer is a message
    (here a closed loopback port), the view ready for the next start."""
    monkeypatch.setenv("GEARVIZ_DASK_SCHEDULER", "tcp://127.0.0.1:9")
    v = ExploreView(session)
    _small(v)
    assert v.start() and not v.running and v.result is None
    assert "refused (scheduler): no Dask scheduler answered at tcp://127.0.0.1:9" in v.cost.value
    assert "refused before any work" in v.status.value and not v.start_button.disabled


def test_the_tab_is_in_the_dashboard_and_in_links(session) -> None:
    from gearviz.ui.page.layout import build_dashboard
    from gearviz.ui.session.url_state import TAB_KEYS, parse_view

    page = build_dashboard(session)
    titles = [str(t.name) for t in page.tabs.objects]
    assert titles[3:6] == ["Studies", "Explore", "Measured record"] and TAB_KEYS[titles.index("Explore")] == "explore"
    values, problems = parse_view({"tab": "explore"}, titles, ["perfect"], 19, (1, 5))
    assert values == {"tab": 4} and not problems


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from(["start", "stop", "n"]), st.text(max_size=30) | st.sampled_from(["1e400", "nan", "-1", "0",
                                                                                          "1001", "2.5", "−0.3"]))
def test_any_typed_text_is_a_cost_or_a_message_beside_its_axis(session, which, text) -> None:
    v = ExploreView(session)
    setattr_ = getattr(v.rows[0], which)
    setattr_.value = text
    spec = v.preview()
    if spec is None:
        assert v.rows[0].message.visible and v.rows[0].message.value.startswith("pit radius [mm]: ")
    else:
        assert v.cost.value.startswith("cost: ") and all(0.01 <= x <= 1.87 for x in spec.axes[0].values)


# --------------------------------------------------------------------------------------------------
# in a browser
# --------------------------------------------------------------------------------------------------
CELL_XY = """([name, k]) => { const d = Bokeh.documents[0];
  const views = Bokeh.index.values ? [...Bokeh.index.values()] : Object.values(Bokeh.index);
  const find = (v) => { if (!v) return null; if (v.renderer_views) for (const [m, rv] of v.renderer_views)
      if (m.data_source && m.data_source.name === name && m.glyph.type === 'Rect') return [v, m];
    for (const c of (v.child_views || [])) { const r = find(c); if (r) return r; } return null; };
  for (const root of views) { const hit = find(root); if (!hit) continue; const [pv, r] = hit;
    const src = r.data_source.data; const fx = pv.frame.x_scale, fy = pv.frame.y_scale;
    const x = pv.model.x_range.synthetic(src.x[k]), y = pv.model.y_range.synthetic(src[r.glyph.y.field][k]);
    const box = pv.canvas_view.el.getBoundingClientRect();
    return [box.left + fx.compute(x), box.top + fy.compute(y)]; } return null; }"""


@pytest.mark.ui
@pytest.mark.screenshots
def test_browser_sweep_progress_cancel_restart_and_tap(app_url: str, page) -> None:
    from helpers import LOAD_TIMEOUT, cds, click_tab, deep_text, no_traceback, output, settle, wait_sources, wait_until

    from gearviz.ui.session.links import decode_scenario

    page.goto(app_url, timeout=LOAD_TIMEOUT)
    wait_sources(page, ["strip:source"], timeout=90)
    click_tab(page, "Explore")
    page.locator(".gv-explore-start button").wait_for(timeout=60_000)

    def typed(css: str, value: str) -> None:
        box = page.locator(f"{css} input").first
        box.fill(value)
        box.press("Enter")
    # a bad axis: refused beside it, naming the field and its range, before any work
    typed(".gv-explore-stop1", "9")
    wait_until(lambda: "pit radius [mm]" in deep_text(page, ".gv-explore-axis1-error"), 20, "the axis refusal")
    assert "allowed range [0.01, 1.8654] mm" in deep_text(page, ".gv-explore-axis1-error")
    # a sweep long enough to watch: radius 30 values × SNR 2 values, 10 seeds
    typed(".gv-explore-stop1", "1.75")
    typed(".gv-explore-n1", "30")
    typed(".gv-explore-start2", "20")
    typed(".gv-explore-n2", "2")
    typed(".gv-explore-seeds", "10")
    wait_until(lambda: "cost: 60 points" in deep_text(page, ".gv-explore-cost"), 20, "the cost of 60 points")
    page.locator(".gv-explore-start button").click()
    wait_until(lambda: "running:" in deep_text(page, ".gv-explore-status"), 60, "progress")
    wait_until(lambda: any(isinstance(p, float) and p == p for p in (cds(page, "explore-heat:source") or {}).get(
        "pod", [])), 60, "partial results drawn")
    page.locator(".gv-explore-cancel button").click()
    wait_until(lambda: "cancelled after" in deep_text(page, ".gv-explore-status"), 60, "the cancel")
    text = deep_text(page, ".gv-explore-status")
    n_done = int(text.split("cancelled after ", 1)[1].split(" ", 1)[0])
    assert 0 < n_done < 60, text
    # restart: a smaller sweep, finished
    typed(".gv-explore-n1", "3")
    typed(".gv-explore-seeds", "4")
    wait_until(lambda: "cost: 6 points" in deep_text(page, ".gv-explore-cost"), 20, "the cost of 6 points")
    page.locator(".gv-explore-start button").click()
    wait_until(lambda: "done: 6 points" in deep_text(page, ".gv-explore-status"), 90, "the finished sweep")
    heat = wait_until(lambda: (d := cds(page, "explore-heat:source")) and len(d["pod"]) == 60 and d, 30, "the heat map")
    assert all(p == p for p in heat["pod"][:3]) and set(heat["x"]) == {"0.25", "1", "1.75"}
    assert len(cds(page, "explore-pair:source")["pod"]) == 6
    top3 = list(dict.fromkeys(heat["feature"]))[:3]
    assert [f.split(" ")[0] for f in cds(page, "explore-curve:source")["feature"]] == top3   # the best three
    page.set_viewport_size({"width": 1400, "height": 2400})   # the whole tab on screen, so every figure paints
    view = page.locator(".gv-view-explore").first
    view.scroll_into_view_if_needed()
    settle(page)
    view.screenshot(path=str(output("screenshot_explore.png")))
    page.set_viewport_size({"width": 1400, "height": 1000})
    no_traceback(page)
    # tap the heat map's cell of the top feature at radius 1 mm (40 dB): the first tab opens with that scenario
    k = next(k for k, x in enumerate(heat["x"]) if x == "1")
    point = heat["point"][k]
    page.locator(".gv-explore-maps").first.scroll_into_view_if_needed()
    xy = page.evaluate(CELL_XY, ["explore-heat:source", k])
    assert xy, "the heat map's cells"
    page.mouse.click(*xy)
    wait_until(lambda: "SNR 40 dB × 4 seed" in deep_text(page, ".gv-status"), 60, "the point's scenario on screen")
    q = urllib.parse.parse_qs(page.evaluate("() => window.location.search").lstrip("?"))
    sc = decode_scenario(q["s"][0])
    assert point == 3 and sc.snr_db == 40.0 and sc.seeds == 4
    assert sc.conditions[1].layout.teeth[3][0].radius_mm == 1.0
    wait_until(lambda: "tab=teeth" in page.evaluate("() => window.location.search"), 30, "the first tab open")
    no_traceback(page)
