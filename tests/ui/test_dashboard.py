"""The dashboard in a real browser: Debian's Chromium driven by Playwright against ``panel serve app.py``.

Read back from the page itself: the plotted data come from the Bokeh document (``Bokeh.documents[0]``, the
sources are named ``kt:<condition>:source``, ``wave:<condition>:source``, …), texts from the rendered DOM
(shadow roots included). Screenshots of every view go to the test output directory (``helpers.OUTPUT``) under the
names of ``docs/screenshot_*.png`` (``tools/screenshots.py`` refreshes those).

Tests 01–05, 07 and 08 share one page (a session, opened once: a page load takes ~4–6 s on the 2-core CI
machine) and run in order: render → damping → pit → invalid pit → studies → isolation → odd values.
"""

from __future__ import annotations

import html
import math
import urllib.parse
from pathlib import Path

import pytest
from helpers import (
    LOAD_TIMEOUT,
    NAMES,
    cds,
    changed,
    click_tab,
    deep_text,
    figure_titles,
    no_traceback,
    open_dashboard,
    open_downloads,
    open_pit_table,
    output,
    select_tooth,
    set_input,
    settle,
    wait_sources,
    wait_stable,
    wait_until,
)

from gearviz.geometry import derive
from gearviz.pitting import Pit
from gearviz.scenario import Condition, Scenario, default_conditions
from gearviz.ui.session.links import decode_scenario, encode_scenario

pytestmark = pytest.mark.ui



# --------------------------------------------------------------------------------------------------
# one session for the first four tests
# --------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def dash(page_factory, app_url):
    pg = page_factory({"width": 1400, "height": 1000})
    open_dashboard(pg, app_url)
    return pg


@pytest.mark.screenshots
def test_01_page_renders_every_view_with_data(dash):
    pg = dash
    names = (["strip:source", "flank:source", "eq10:source"] + [f"kt:{n}:source" for n in NAMES]
             + [f"wave:{n}:source" for n in NAMES])
    wait_sources(pg, names)
    assert pg.locator("canvas").count() >= 8
    k = cds(pg, "kt:perfect:source")["k_t"]
    assert 1.0 < min(k) < 1.2 and 1.8 < max(k) < 1.9, "healthy k_t should span ~1.12–1.86 GN/m (docs/model.md §10)"
    assert len(cds(pg, "flank:source")["u_mm"]) == 36          # severe tooth n: two rows of 18
    assert not pg.blocked, f"the page requested hosts other than the loopback: {pg.blocked}"
    settle(pg)
    pg.screenshot(path=str(output("screenshot_dashboard.png")))
    for view in ("pits", "stiffness", "waveform"):
        pg.locator(f".gv-view-{view}").first.screenshot(path=str(output(f"screenshot_{view}.png")))
    # the waveforms as one figure per condition (same sources, same shared ranges), and back
    assert [t for t in figure_titles(pg) if t.startswith("Vibration RAW of every condition")]
    pg.locator(".gv-wave-arrangement").get_by_text("one per condition").click()
    wait_until(lambda: {f"{n}: RAW" for n in NAMES} <= set(figure_titles(pg)), 20, "one waveform figure per condition")
    wait_sources(pg, [f"wave:{n}:source" for n in NAMES])
    settle(pg)
    pg.locator(".gv-view-waveform").first.screenshot(path=str(output("screenshot_waveform_multiples.png")))
    pg.locator(".gv-wave-arrangement").get_by_text("overlaid").click()
    wait_until(lambda: not {f"{n}: RAW" for n in NAMES} & set(figure_titles(pg)), 20, "the overlaid waveforms")
    pg.set_viewport_size({"width": 1400, "height": 1700})   # the whole sidebar
    settle(pg)
    pg.locator(".gv-view-scenario").first.screenshot(path=str(output("screenshot_scenario.png")))
    pg.set_viewport_size({"width": 1400, "height": 1000})

    click_tab(pg, "Spectrum")
    wait_sources(pg, [f"spec:{n}:source" for n in NAMES] + [f"zoom:{n}:source" for n in NAMES])
    f = cds(pg, "spec:perfect:source")
    assert max(f["amp_full"]) > 0 and len(f["amp_full"]) > 1000
    settle(pg)
    pg.locator(".gv-view-spectrum").first.screenshot(path=str(output("screenshot_spectrum.png")))

    click_tab(pg, "Feature ranking")
    wait_until(lambda: pg.locator(".gv-ranking .tabulator-row").count() > 5, 60, "the ranking table")
    settle(pg)
    pg.locator(".gv-ranking").first.screenshot(path=str(output("screenshot_tab_ranking.png")))
    click_tab(pg, "Teeth → stiffness → vibration")
    wait_sources(pg, ["kt:perfect:source"])
    no_traceback(pg)


def ranking_rows(pg, n: int = 12) -> list[str]:
    return pg.locator(".gv-ranking .tabulator-row").all_inner_texts()[:n]


def test_02_damping_changes_the_ranking_table(dash):
    pg = dash
    click_tab(pg, "Feature ranking")
    wait_until(lambda: pg.locator(".gv-ranking .tabulator-row").count() > 5, 60, "the ranking table")
    before = wait_stable(lambda: ranking_rows(pg), 30, "the ranking table (sort, formatting)")
    wave_before = cds(pg, "wave:severe:source")["w"]
    set_input(pg, ".gv-zeta", "0.15")
    wait_until(lambda: "ζ = 0.15" in deep_text(pg, ".gv-status"), 30, "ζ = 0.15 to be accepted")
    wait_until(lambda: ranking_rows(pg) != before, 30, "the ranking table to change after ζ = 0.15")
    click_tab(pg, "Teeth → stiffness → vibration")   # the tabs render when shown: the waveform follows ζ too
    wait_until(lambda: (d := cds(pg, "wave:severe:source")) and changed(d["w"], wave_before), 30, "the waveform")
    no_traceback(pg)


STRIP_FRAME = """() => { const out = []; const walk = (v) => { if (!v) return;
    if (v.model && v.model.type === 'Figure' && v.model.title && v.model.title.text.startsWith('Pinion teeth')) {
      const r = v.el.getBoundingClientRect();
      out.push([r.left + v.frame.bbox.left, r.top + v.frame.bbox.top, v.frame.bbox.width, v.frame.bbox.height]); }
    for (const c of (v.child_views || [])) walk(c); };
  (Bokeh.index.values ? [...Bokeh.index.values()] : Object.values(Bokeh.index)).forEach(walk); return out.pop() || null; }"""


def tap_tooth(pg, tooth: int, z1: int = 19) -> None:
    """Click the middle of tooth ``tooth``'s box on the strip (its frame spans 0–360°)."""
    x, y, w, h = pg.evaluate(STRIP_FRAME)
    pg.mouse.click(x + w * (tooth + 0.5) / z1, y + h / 2)


def test_03_a_pit_changes_the_stiffness_only_in_its_tooths_mesh_periods(dash):
    pg, tooth = dash, 10
    select_tooth(pg, "slight", tooth)
    assert cds(pg, "flank:source")["u_mm"] == []
    before = {n: cds(pg, f"kt:{n}:source") for n in NAMES}
    eq10 = cds(pg, "eq10:source")
    pg.locator(".gv-pit-add button").click()
    wait_until(lambda: changed(cds(pg, "kt:slight:source")["k_t"], before["slight"]["k_t"]), 30, "k_t of 'slight'")
    after = cds(pg, "kt:slight:source")
    idx = changed(after["k_t"], before["slight"]["k_t"])
    geo = derive()
    start = math.degrees(tooth * geo.mesh_angle)
    end = start + math.degrees(geo.contact_angle)            # tooth 10 is in contact for ε mesh periods
    angles = [after["angle"][i] for i in idx]
    assert start - 1e-6 <= min(angles) and max(angles) <= end + 1e-6, (min(angles), max(angles), start, end)
    assert all(a < b for a, b in zip(after["k_t"], before["slight"]["k_t"], strict=True) if a != b), "a pit softens"
    for n in ("perfect", "moderate", "severe"):
        assert cds(pg, f"kt:{n}:source")["k_t"] == before[n]["k_t"], f"'{n}' must not change"
    assert len(cds(pg, "flank:source")["u_mm"]) == 1
    open_pit_table(pg)
    wait_until(lambda: pg.locator(".gv-pit-table .tabulator-row").count() == 1, 20, "one row in the pit table")
    new_eq10 = cds(pg, "eq10:source")
    rows = [(p, r) for p, r, a, b in zip(eq10["period"], eq10["row"], eq10["zvalues"], new_eq10["zvalues"], strict=True)
            if abs(a - b) > 1e-9]
    assert rows and {r for _, r in rows} <= {"slight · single", "slight · double"}
    assert {p for p, _ in rows} <= {tooth + 1, tooth + 2}, rows   # Eq. 10 periods of tooth 10 (1-based)
    # tapping the strip picks a tooth too
    tap_tooth(pg, 12)
    wait_until(lambda: cds(pg, "strip:source")["sel"][12] == 1, 20, "tooth 12 picked by a tap")
    assert pg.locator(".gv-pit-tooth input").first.input_value() == "13"   # the page's tooth 13
    select_tooth(pg, "slight", tooth)
    no_traceback(pg)


def test_04_an_invalid_pit_shows_a_message_and_leaves_the_plots(dash):
    pg = dash
    kt, wave, flank = (cds(pg, "kt:slight:source"), cds(pg, "wave:slight:source"), cds(pg, "flank:source"))
    # 1) a radius that leaves the flank, typed into the table
    open_pit_table(pg)
    cell = pg.locator(".gv-pit-table .tabulator-row").first.locator(".tabulator-cell[tabulator-field='radius_mm']")
    cell.click()
    editor = pg.locator(".gv-pit-table .tabulator-cell[tabulator-field='radius_mm'] input").first
    editor.fill("5")
    editor.press("Enter")
    wait_until(lambda: "Pit edit refused" in deep_text(pg, ".gv-pit-error"), 20, "the refusal message")
    msg = deep_text(pg, ".gv-pit-error")
    assert "'slight', tooth 11, pit 1" in msg and ("face" in msg or "flank" in msg), msg   # 1-based on the page
    wait_until(lambda: cell.inner_text().strip() == "1.000", 10, "the table to show the accepted radius")
    assert cds(pg, "kt:slight:source") == kt and cds(pg, "wave:slight:source") == wave
    # 2) the pit dragged above the tip (what the point-draw tool sends): refused, drawn back where it was
    pg.evaluate("""() => { const s = Array.from(Bokeh.documents[0]._all_models.values())
                             .filter((m) => m.name === 'flank:source').pop();
                           const d = {...s.data}; d.u_mm = [7.2]; s.data = d; }""")
    wait_until(lambda: cds(pg, "flank:source")["u_mm"] == flank["u_mm"], 20, "the pit to be drawn back")
    assert "Pit edit refused" in deep_text(pg, ".gv-pit-error")
    assert cds(pg, "kt:slight:source") == kt and cds(pg, "wave:slight:source") == wave
    no_traceback(pg)


@pytest.mark.screenshots
def test_05_studies_view_screenshot(dash):
    pg = dash
    click_tab(pg, "Studies")
    run = pg.get_by_text("Run studies", exact=True)
    run.first.wait_for(timeout=30_000)
    run.first.click()
    busy = pg.get_by_text("computing the damping study", exact=False)
    wait_until(lambda: busy.count() > 0, 60, "the studies to start")
    wait_until(lambda: busy.count() == 0 and pg.locator(".gv-studies canvas").count() >= 2, 180,
               "the studies heat maps")    # the placeholders are canvases too: wait for the end of the work
    settle(pg)
    pg.locator(".gv-studies").first.screenshot(path=str(output("screenshot_tab_studies.png")))
    no_traceback(pg)


# --------------------------------------------------------------------------------------------------
# links, sessions, odd values
# --------------------------------------------------------------------------------------------------
def _link_scenario() -> Scenario:
    geo = derive()
    conds = [Condition(name, c.layout.renamed(name)) for name, c in
             zip(("healthy", "light", "medium", "heavy"), default_conditions(geo), strict=True)]
    conds[3] = Condition("heavy", conds[3].layout.with_tooth(12, [Pit(u_mm=4.5, z_mm=10.0, radius_mm=0.8, depth_mm=0.5)]))
    return Scenario(conditions=tuple(conds), zeta=0.12, snr_db=10.0, seeds=2)


def open_many(pages_urls) -> None:
    """Open several pages at once (the browser loads them in parallel), then wait until each is ready."""
    for pg, url in pages_urls:
        pg.goto(url, timeout=LOAD_TIMEOUT, wait_until="commit")
    for pg, _ in pages_urls:
        pg.locator("canvas").first.wait_for(timeout=LOAD_TIMEOUT)
        wait_sources(pg, ["strip:source", "eq10:source"])


def test_06_the_url_round_trips_a_scenario(page_factory, app_url):
    sc = _link_scenario()
    pg, broken = page_factory(), page_factory()
    open_many([(pg, f"{app_url}?s={encode_scenario(sc)}"), (broken, f"{app_url}?s=not-a-scenario")])
    wait_sources(pg, [f"kt:{n}:source" for n in ("healthy", "light", "medium", "heavy")])
    assert pg.locator(".gv-zeta input").first.input_value() == "0.12"
    assert [pg.locator(f".gv-cond-name-{i} input").first.input_value() for i in range(4)] == [
        "healthy", "light", "medium", "heavy"]
    assert pg.locator(".gv-seeds input").first.input_value() == "2"
    status = deep_text(pg, ".gv-status")
    assert "ζ = 0.12" in status and "SNR 10 dB × 2 seed(s)" in status, status
    # an edit updates the link, which decodes to the edited scenario
    set_input(pg, ".gv-zeta", "0.13")

    def link():   # the address bar (page.url would only see the update between Playwright calls)
        q = urllib.parse.parse_qs(pg.evaluate("() => window.location.search").lstrip("?")).get("s")
        return q and decode_scenario(q[0])
    got = wait_until(lambda: (s := link()) and s.zeta == 0.13 and s, 30, "the URL to follow the edit")
    assert got == sc.replace(zeta=0.13)
    # a broken link opens the default scenario with a message
    assert "Link not used" in deep_text(broken, ".gv-error")
    assert broken.locator(".gv-zeta input").first.input_value() == "0.07"
    no_traceback(pg)
    no_traceback(broken)


def test_07_two_sessions_do_not_see_each_others_edits(dash, page_factory, app_url):
    a, b = dash, page_factory()
    click_tab(a, "Teeth → stiffness → vibration")
    open_dashboard(b, app_url)
    wait_sources(b, ["wave:perfect:source", "kt:moderate:source"])
    wave_b, kt_b = cds(b, "wave:perfect:source")["w"], cds(b, "kt:moderate:source")["k_t"]
    set_input(a, ".gv-zeta", "0.2")
    wait_until(lambda: "ζ = 0.2" in deep_text(a, ".gv-status"), 30, "session A to accept ζ = 0.2")
    kt_a = cds(a, "kt:moderate:source")["k_t"]
    select_tooth(a, "moderate", 12)
    a.locator(".gv-pit-add button").click()
    wait_until(lambda: changed(cds(a, "kt:moderate:source")["k_t"], kt_a), 30, "session A's pit on tooth 12")
    # B must NOT receive A's edits: A's are on A's screen now, and a leak would reach B as fast; a short wait lets
    # any such message arrive before B is read (a condition cannot be awaited for something that must not happen)
    b.wait_for_timeout(300)
    assert b.locator(".gv-zeta input").first.input_value() == "0.07"
    assert "ζ = 0.07" in deep_text(b, ".gv-status")
    assert cds(b, "wave:perfect:source")["w"] == wave_b
    assert cds(b, "kt:moderate:source")["k_t"] == kt_b
    assert "moderate: 21 pits" not in deep_text(b, ".gv-view-pits")
    no_traceback(a)
    no_traceback(b)


ODD = [  # (field css, typed text, part of the message, value shown afterwards)
    (".gv-field-Z1", "5", "outside the allowed range [8, 200]", "19"),
    (".gv-field-module_mm", "abc", "not a number", "3.2"),
    (".gv-field-face_width_mm", "-3", "outside the allowed range", "38.1"),
    (".gv-seeds", "0", "seeds", "1"),
    (".gv-snr-db", "nan", "finite", ""),
    (".gv-field-n_rev", "100000", "dashboard limit", "4"),
    (".gv-field-I1", "-1", "outside the allowed range", ""),
    (".gv-cond-name-1", "perfect", "unique", "slight"),
]


def test_08_odd_widget_values_are_refused_with_a_message_never_a_traceback(dash):
    pg = dash   # session A of test 07: ζ = 0.2
    pg.get_by_text("advanced", exact=True).first.click()
    pg.locator(".gv-field-n_rev input").first.wait_for(timeout=10_000)
    for css, text, message, shown in ODD:
        set_input(pg, css, text)
        wait_until(lambda m=message: m in deep_text(pg, ".gv-scenario-error"), 20, f"the refusal of {css} = {text!r}")
        wait_until(lambda c=css, s=shown: pg.locator(f"{c} input").first.input_value() == s, 10,
                   f"{css} to show the accepted value {shown!r}")
        no_traceback(pg)
    assert "ζ = 0.2" in deep_text(pg, ".gv-status")      # the last valid scenario is still on screen
    # fewer than 3 conditions cannot be ranked: the second removal is refused
    pg.locator(".gv-cond-remove-3 button").first.click()
    wait_until(lambda: "3 conditions" in deep_text(pg, ".gv-status"), 30, "the removal of 'severe'")
    pg.locator(".gv-cond-remove-2 button").first.click()
    wait_until(lambda: "at least 3" in deep_text(pg, ".gv-scenario-error"), 20, "the refusal to go below 3")
    assert "3 conditions" in deep_text(pg, ".gv-status")
    no_traceback(pg)


def _download(pg, css: str) -> str:
    with pg.expect_download(timeout=60_000) as info:
        pg.locator(f"{css} button, {css} a").first.click()
    return Path(info.value.path()).read_text(encoding="utf-8")


def test_09_downloads_hold_the_scenario_on_screen(page_factory, app_url):
    sc = Scenario(zeta=0.11)
    pg = page_factory()
    open_dashboard(pg, f"{app_url}?s={encode_scenario(sc)}")
    wait_until(lambda: "ζ = 0.11" in deep_text(pg, ".gv-status"), 30, "the linked scenario")
    open_downloads(pg)
    # scenario JSON, features and ranking CSV
    assert Scenario.from_json(_download(pg, ".gv-dl-scenario")) == sc
    feats = _download(pg, ".gv-dl-features").splitlines()
    assert feats[0] == "feature,signal,indicator,unit,perfect,slight,moderate,severe"
    assert feats[1].startswith("label,,damage label: largest pitted-area fraction") and ",dimensionless,0," in feats[1]
    assert len(feats) == 2 + 114 and feats[2 + 7].startswith("RAW-F8,RAW,standard deviation,m,")
    rank = _download(pg, ".gv-dl-ranking").splitlines()
    assert rank[0].startswith("rank,feature,signal,indicator,unit,pcc,spearman,monotonicity") and len(rank) == 1 + 114
    # the report: built on demand (studies + figures), then saved; it describes this scenario
    pg.locator(".gv-report-build button").first.click()
    wait_until(lambda: "report ready" in deep_text(pg, ".gv-report-note"), 120, "the report to be built")
    report = html.unescape(_download(pg, ".gv-report-save"))   # the texts sit HTML-escaped in the document JSON
    assert report.startswith("<!DOCTYPE html>") and "<h1>gearviz: pitting propagation study</h1>" in report
    assert "ζ = 0.11" in report or "\\u03b6 = 0.11" in report
    assert "Stiffness reduction per mesh period vs" in report and "perfect" in report
    assert "Recommended features" in report and "Damping effect" in report
    # a change of scenario withdraws the (now stale) report
    set_input(pg, ".gv-zeta", "0.12")
    wait_until(lambda: "build the report again" in deep_text(pg, ".gv-report-note"), 30, "the stale report withdrawn")
    no_traceback(pg)
