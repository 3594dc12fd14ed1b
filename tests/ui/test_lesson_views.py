"""The lesson made visible, in a real browser: difference view, y following the visible x window, the pitted tooth's
contact band, a pinned baseline and the focus (Debian's Chromium via Playwright, server on 127.0.0.1 killed by PID).

The server serves ``tests/ui/lesson_app.py``: the dashboard of ``app.py`` plus a text box bound to
``SessionState.focus`` (the propagation player's parameter), so the focus can be set from the page. The scenario
comes through a link (``?s=``): perfect, ONE 1 mm pit on tooth 10 of "one pit", and a second healthy condition.
Writes ``screenshot_difference.png`` (the image of docs/) to the test output directory.
"""

from __future__ import annotations

import math

import pytest
from helpers import (
    LOAD_TIMEOUT,
    PanelServer,
    cds,
    click_tab,
    deep_text,
    figure_titles,
    no_traceback,
    output,
    set_input,
    settle,
    wait_sources,
    wait_until,
)

from gearviz.geometry import derive
from gearviz.pitting import Pit
from gearviz.scenario import Condition, Scenario
from gearviz.ui.session.links import encode_scenario

pytestmark = pytest.mark.ui

TOOTH = 9               # 0-based: "tooth 10" on screen
PITTED, REF, CLEAN = "one pit", "perfect", "no pit"

NEWEST = """const newest = (name) => { const d = Bokeh.documents[0]; if (!d) return null;
  const num = (m) => parseInt(String(m.id).replace(/\\D/g, ''), 10) || 0;
  const all = Array.from(d._all_models.values()).filter((m) => m.name === name);
  return all.length ? all.reduce((a, b) => (num(b) > num(a) ? b : a)) : null; };"""
RANGE = "(name) => { " + NEWEST + " const r = newest(name); return r ? [r.start, r.end] : null; }"
SET_ANGLE = "([a, b]) => { " + NEWEST + " const r = newest('angle:x'); r.setv({start: a, end: b}); }"
GLYPH = ("(name) => { " + NEWEST + """ const r = newest(name); if (!r) return null;
  const v = (p) => (p !== null && typeof p === 'object' && 'value' in p ? p.value : p);
  return {alpha: v(r.glyph.line_alpha), dash: v(r.glyph.line_dash), n: r.data_source.get_length()}; }""")


def one_pit_scenario() -> Scenario:
    c0 = Scenario().conditions[0]
    pit = c0.layout.renamed(PITTED).with_tooth(TOOTH, [Pit(u_mm=4.5, z_mm=19.05, radius_mm=1.0, depth_mm=1.0)])
    return Scenario(conditions=(c0, Condition(PITTED, pit), Condition(CLEAN, c0.layout.renamed(CLEAN))))


@pytest.fixture(scope="module")
def lesson_url():
    """``panel serve tests/ui/lesson_app.py`` on loopback (output: ``lesson-serve.log`` in the test output directory)."""
    server = PanelServer("tests/ui/lesson_app.py", flags=["--address", "127.0.0.1"], log="lesson-serve.log")
    server.log.write_text("")
    try:
        server.start()
        yield server.url
    finally:
        server.stop()


WINDOW_AXES = """(name) => [...Bokeh.documents[0].all_models].filter((m) => m.window_axis !== undefined && m.y_range
  && m.y_range.name === name).map((m) => m.window_axis)"""


def y_range(pg, key: str) -> tuple[float, float] | None:
    r = pg.evaluate(RANGE, f"{key}:y")
    return tuple(r) if r and all(v is not None and math.isfinite(v) for v in r) else None


def set_angle(pg, a: float, b: float) -> None:
    pg.evaluate(SET_ANGLE, [a, b])


def glyph(pg, name: str) -> dict | None:
    return pg.evaluate(GLYPH, name)


LIVE_RENDERERS = """() => { const out = []; const walk = (v) => { if (!v) return;
    if (v.model && v.model.type === 'Figure') for (const r of v.model.renderers) out.push(r.name || '');
    for (const c of (v.child_views || [])) walk(c); };
  (Bokeh.index.values ? [...Bokeh.index.values()] : Object.values(Bokeh.index)).forEach(walk); return out; }"""


def live_renderers(pg) -> list[str]:
    """Names of the renderers of the figures on the page now."""
    return pg.evaluate(LIVE_RENDERERS)


def interval() -> tuple[float, float]:
    geo = derive()
    lo = math.degrees(TOOTH * geo.mesh_angle)
    return lo, lo + math.degrees(geo.contact_angle)


@pytest.mark.screenshots
def test_difference_view_of_one_pit_zoom_pin_and_focus(page_factory, lesson_url):
    pg = page_factory({"width": 1400, "height": 1000})
    pg.goto(f"{lesson_url}?s={encode_scenario(one_pit_scenario())}", timeout=LOAD_TIMEOUT)
    pg.locator("canvas").first.wait_for(timeout=LOAD_TIMEOUT)
    wait_sources(pg, [f"wave:{n}:source" for n in (REF, PITTED, CLEAN)] + ["kt:one pit:source"], 90)
    # the band of the one pitted tooth, 1-based
    bands = cds(pg, "wavecontact:source")
    lo, hi = interval()
    assert bands["label"] == [f"tooth {TOOTH + 1} of '{PITTED}' (pitted)"] and bands["text"] == [f"tooth {TOOTH + 1} in contact"]
    assert abs(bands["x0"][0] - lo) < 1e-9 and abs(bands["x1"][0] - hi) < 1e-9
    full = wait_until(lambda: y_range(pg, "wave"), 30, "the waveform y range")

    # 1) the difference view: toggle once (both views follow), Δ non-zero only in tooth 10's contact interval
    pg.locator(".gv-difference button").first.click()
    wait_sources(pg, [f"dwave:{n}:source" for n in (PITTED, CLEAN)] + [f"dkt:{n}:source" for n in (PITTED, CLEAN)], 60)
    assert "difference from 'perfect'" in deep_text(pg, ".gv-view-waveform")
    d = cds(pg, f"dwave:{PITTED}:source")
    inside = [abs(w) for a, w in zip(d["angle"], d["w"], strict=True) if lo <= a <= hi]
    outside = [abs(w) for a, w in zip(d["angle"], d["w"], strict=True) if not lo <= a <= hi]
    peak = max(inside)
    assert 0.05 < peak < 2.0, f"a 1 mm pit changes RAW by a fraction of a nm, got {peak}"
    assert max(outside) < 0.1 * peak, (max(outside), peak)
    assert max(abs(w) for w in cds(pg, f"dwave:{CLEAN}:source")["w"]) == 0.0
    k = cds(pg, f"dkt:{PITTED}:source")
    hit = [a for a, v in zip(k["angle"], k["k_t"], strict=True) if abs(v) > 1e-9]
    assert hit and lo - 1e-6 <= min(hit) and max(hit) <= hi + 1e-6 and min(k["k_t"]) < -1.0   # MN/m
    # the difference plot's y range is of the order of the difference, not the ±50 nm of the signal
    span = wait_until(lambda: (r := y_range(pg, "dwave")) and r[1] - r[0] < 5 * peak and r, 30, "the Δ y range")
    data_span = max(d["w"]) - min(d["w"])
    assert data_span <= span[1] - span[0] < 1.5 * data_span, (span, data_span)
    assert full[1] - full[0] > 20 * (span[1] - span[0])

    # 2) y follows the visible x window: away from the pit the Δ is tiny and y shrinks; back to 0–360 it returns
    set_angle(pg, 260.0, 320.0)
    far = wait_until(lambda: (r := y_range(pg, "dwave")) and r[1] - r[0] < 0.5 * (span[1] - span[0]) and r, 30,
                     "the Δ y range to follow the zoom")
    window = [w for a, w in zip(d["angle"], d["w"], strict=True) if 260.0 <= a <= 320.0]
    assert far[0] <= min(window) and max(window) <= far[1]
    set_angle(pg, lo - 3.0, hi + 3.0)
    near = wait_until(lambda: (r := y_range(pg, "dwave")) and r[1] - r[0] > 0.8 * data_span and r, 30, "y at the pit")
    assert near[0] <= -peak + 1e-9 or near[1] >= peak - 1e-9
    assert set(pg.evaluate(WINDOW_AXES, "dwave:y")) == {"x"}            # windowed auto-ranging while zoomed in
    set_angle(pg, 0.0, 360.0)   # back to the whole revolution: y fits every point again, windowing off
    wait_until(lambda: set(pg.evaluate(WINDOW_AXES, "dwave:y")) == {"none"}, 30, "windowing off at the full view")
    back = y_range(pg, "dwave")
    assert back and abs((back[1] - back[0]) - (span[1] - span[0])) <= 1e-6 * (span[1] - span[0]), (back, span)
    pg.set_viewport_size({"width": 1400, "height": 2400})
    settle(pg)
    boxes = [pg.locator(f".gv-view-{v}").first.bounding_box() for v in ("stiffness", "waveform")]
    top = boxes[0]["y"] + 0.0
    bottom = boxes[1]["y"] + boxes[1]["height"]
    pg.screenshot(path=str(output("screenshot_difference.png")), full_page=True,
                  clip={"x": boxes[0]["x"], "y": top, "width": boxes[0]["width"], "height": bottom - top})
    pg.set_viewport_size({"width": 1400, "height": 1000})

    # 3) pin as baseline: dashed renderers with data; the live curves move on (ζ), the pinned stay
    pg.locator(".gv-pin button").first.click()
    pinned = wait_until(lambda: (g := glyph(pg, f"pin:dwave:{PITTED}")) and g["n"] > 100 and g, 30, "the pinned Δ")
    assert pinned["dash"] not in (None, "solid", []) and pinned["alpha"] < 1.0
    assert (glyph(pg, f"pin:dkt:{PITTED}") or {}).get("n", 0) > 100
    before = cds(pg, f"pin:dwave:{PITTED}:source")["w"]
    live = cds(pg, f"dwave:{PITTED}:source")["w"]
    set_input(pg, ".gv-zeta", "0.12")
    wait_until(lambda: cds(pg, f"dwave:{PITTED}:source")["w"] != live, 30, "the live Δ to follow ζ = 0.12")
    assert cds(pg, f"pin:dwave:{PITTED}:source")["w"] == before
    assert "pinned: ζ = 0.07" in deep_text(pg, ".gv-pin-note")
    lesson_off = pg.locator(".gv-difference button").first
    lesson_off.click()
    wait_until(lambda: (g := glyph(pg, f"pin:wave:{PITTED}")) and g["n"] > 100, 30, "the pinned waveform")
    wait_until(lambda: (g := glyph(pg, f"pin:kt:{PITTED}")) and g["n"] > 100, 30, "the pinned k_t")
    settle(pg)
    pg.locator(".gv-view-waveform").first.screenshot(path=str(output("lesson-pinned-waveform.png")))

    # 4) focus: the others fade (glyph alpha only)
    assert glyph(pg, f"wave:{CLEAN}")["alpha"] == 1.0
    set_input(pg, ".gv-test-focus", PITTED)
    wait_until(lambda: abs(glyph(pg, f"wave:{CLEAN}")["alpha"] - 0.2) < 1e-9, 30, "the other conditions to fade")
    assert glyph(pg, f"wave:{PITTED}")["alpha"] == 1.0 and abs(glyph(pg, f"kt:{REF}")["alpha"] - 0.2) < 1e-9
    set_input(pg, ".gv-test-focus", "")
    wait_until(lambda: glyph(pg, f"wave:{CLEAN}")["alpha"] == 1.0, 30, "all alike again")

    # 5) the spectrum: f_m, f_s and k written on the plots; the pinned spectra dashed
    click_tab(pg, "Spectrum")
    wait_sources(pg, [f"spec:{PITTED}:source", "zoomlabels:source", f"pin:spec:{PITTED}:source"], 60)
    assert cds(pg, "zoomlabels:source")["text"][:3] == ["k = −3", "k = −2", "k = −1"]
    settle(pg)
    pg.locator(".gv-view-spectrum").first.screenshot(path=str(output("lesson-pinned-spectrum.png")))
    assert any("f_m = 570.4 Hz (mesh), f_s = 30.02 Hz (pinion shaft)" in t for t in figure_titles(pg)), figure_titles(pg)
    click_tab(pg, "Teeth → stiffness → vibration")
    pg.locator(".gv-unpin button").first.click()
    wait_until(lambda: f"wave:{PITTED}" in (names := live_renderers(pg)) and not [n for n in names if n.startswith("pin:")],
               30, "the baseline cleared")
    no_traceback(pg)
