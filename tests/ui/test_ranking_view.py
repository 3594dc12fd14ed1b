"""The ranking and studies views alone, served on 127.0.0.1 with a real SessionState, driven in Chromium."""

from __future__ import annotations

import threading

import numpy as np
import panel as pn
import pytest
from helpers import free_port, output, settle, wait_until
from playwright.sync_api import expect

from gearviz.ui.session.state import SessionState
from gearviz.ui.views.ranking_view import RankingView
from gearviz.ui.views.studies_view import StudiesView

pytestmark = pytest.mark.ui

ROWS = ".tabulator-tableholder .tabulator-row"


class Sessions:
    """The components of the latest browser session of each route, captured on the server side."""

    def __init__(self) -> None:
        self.latest: dict[str, dict] = {}

    def _app(self, route: str):
        def build() -> pn.viewable.Viewable:
            state = SessionState()
            view = RankingView(state) if route == "ranking" else StudiesView(state)
            self.latest[route] = {"state": state, "view": view, "doc": pn.state.curdoc}
            return pn.Column(view, sizing_mode="stretch_width")
        return build

    def on_server(self, route: str, fn, timeout: float = 30.0):
        """Run ``fn()`` on the session's event loop (as a widget callback would) and return its value."""
        doc, box, done = self.latest[route]["doc"], {}, threading.Event()

        def cb() -> None:
            try:
                box["value"] = fn()
            finally:
                done.set()

        doc.add_next_tick_callback(cb)
        assert done.wait(timeout), "server callback did not run"
        return box.get("value")


@pytest.fixture(scope="module")
def served(liveness):
    """Both components on their own routes (`/ranking`, `/studies`), on loopback; stopped afterwards."""
    port = free_port()
    sessions = Sessions()
    server = pn.serve({"ranking": sessions._app("ranking"), "studies": sessions._app("studies")},
                      address="127.0.0.1", port=port, threaded=True, show=False,
                      websocket_origin=[f"127.0.0.1:{port}"], liveness=True)
    try:
        liveness(port, timeout=30)
        yield f"http://127.0.0.1:{port}", sessions
    finally:
        server.stop()
        server.join(10)


def _column(page, field: str) -> list[str]:
    return page.locator(f'{ROWS} .tabulator-cell[tabulator-field="{field}"]').all_inner_texts()


def _open_ranking(page, served):
    url, sessions = served
    page.goto(f"{url}/ranking", timeout=60_000)
    expect(page.locator(ROWS)).to_have_count(114, timeout=60_000)  # locators pierce Panel's shadow roots
    return sessions


def test_table_lists_114_features_sorted_by_abs_pcc(page, served):
    sessions = _open_ranking(page, served)
    state = sessions.latest["ranking"]["state"]
    features = _column(page, "feature")
    assert len(features) == 114
    assert features == [r.feature for r in state.result.ranking]
    pcc = [float(t.replace("−", "-")) for t in _column(page, "pcc") if t.strip() not in ("", "—")]
    assert len(pcc) >= 100
    assert np.all(np.diff(np.abs(pcc)) <= 1e-3)  # shown with 3 decimals
    assert page.locator(f'{ROWS} .tabulator-cell[tabulator-field="trend"] svg').count() >= 100
    assert page.get_by_text("unstable on zero-mean").count() >= 1
    assert not page.js_errors


@pytest.mark.screenshots
def test_selecting_a_row_shows_its_trend_and_definition(page, served):
    sessions = _open_ranking(page, served)
    view = sessions.latest["ranking"]["view"]
    row = page.locator(ROWS).nth(4)
    name = row.locator('.tabulator-cell[tabulator-field="feature"]').inner_text()
    row.locator('.tabulator-cell[tabulator-field="indicator"]').click()
    page.locator("h3", has_text=name).wait_for(timeout=10_000)
    assert view.feature == name
    assert view.trend_title().startswith(name)
    settle(page)
    page.screenshot(path=str(output("screenshot_ranking.png")), full_page=True)
    # the signal-type filter
    page.get_by_role("button", name="DIFF", exact=True).click()
    expect(page.locator(ROWS)).to_have_count(32, timeout=10_000)
    assert all(t == "DIFF" for t in _column(page, "signal"))
    page.get_by_role("button", name="all", exact=True).click()
    expect(page.locator(ROWS)).to_have_count(114, timeout=10_000)
    assert not page.js_errors


def test_damping_change_on_the_server_updates_the_table(page, served):
    sessions = _open_ranking(page, served)
    state, view = sessions.latest["ranking"]["state"], sessions.latest["ranking"]["view"]
    sessions.on_server("ranking", lambda: view.select("RAW-F11"))
    before_pcc = _column(page, "pcc")
    before = [r.feature for r in state.result.ranking]
    assert sessions.on_server("ranking", lambda: state.submit(zeta=0.0), timeout=60)
    after = [r.feature for r in state.result.ranking]
    assert after != before  # ζ reshuffles the ranking (a little)
    wait_until(lambda: _column(page, "feature") == after, 15, "the table to show the new ranking")
    assert _column(page, "pcc") != before_pcc
    assert view.feature == "RAW-F11"  # the selection is kept
    assert page.locator(".tabulator-row.tabulator-selected").inner_text().startswith(
        str(after.index("RAW-F11") + 1))
    assert not page.js_errors


@pytest.mark.screenshots
def test_studies_view_shows_two_heat_maps(page, served):
    url, sessions = served
    page.goto(f"{url}/studies", timeout=60_000)
    page.get_by_role("button", name="Run studies").click()
    page.get_by_text("Recommended (damping-insensitive and stable)").wait_for(timeout=60_000)
    page.get_by_text("studies of the current scenario").wait_for(timeout=10_000)
    view = sessions.latest["studies"]["view"]
    for pane in (view.damping_plot, view.noise_plot):
        assert type(pane.object).__name__ == "Overlay" and "HeatMap" in str(pane.object)
    wait_until(lambda: page.locator(".bk-Canvas canvas, canvas").count() >= 2, 30, "the two heat maps drawn")
    settle(page)
    page.screenshot(path=str(output("screenshot_studies.png")), full_page=True)
    # once run, the studies follow the scenario: a submit resets them and the view recomputes them
    state = sessions.latest["studies"]["state"]
    first = state.damping
    assert sessions.on_server("studies", lambda: state.submit(zeta=0.1))
    wait_until(lambda: not view.running and state.damping is not None and state.damping is not first, 60,
               "the studies of the new scenario")
    assert state.scenario.zeta == 0.1 and state.noise is not None
    page.get_by_text("studies of the current scenario").wait_for(timeout=10_000)
    assert not page.js_errors
