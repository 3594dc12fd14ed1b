"""docs/teaching.md's lesson links, opened in a real browser: each opens the view its step describes, with the step's
plots on the first screen.

The links come from ``tools/teaching_links.py``; the page must hold exactly those (so the lesson stays true when the
schema changes). Each link is opened against the test server (its host and port replace the lesson's) at 1400 × 1000
and at 900 × 800 (a projector's laptop, a narrow window), checked for what the step says the class will see, with the
step's plots inside the viewport without scrolling (their boxes, read from BokehJS), and the screen photographed under
the names of ``docs/teaching_<step>.png`` and ``docs/teaching_<step>_900.png`` in the test output directory
(``tools/screenshots.py`` refreshes docs/). At 900 px the tests also check what a narrow screen used to spoil: titles
and legends wider than their figure, Eq. 10 labels wider than their cell, the flank's y axis far taller than the
tooth, the ranking's count over its buttons.
"""

from __future__ import annotations

import importlib.util
import re

import pytest
from helpers import (
    LOAD_TIMEOUT,
    ROOT,
    cds,
    deep_text,
    figure_titles,
    no_traceback,
    output,
    settle,
    wait_sources,
    wait_until,
)

from gearviz.geometry import derive

pytestmark = pytest.mark.ui

DOCS = ROOT / "docs"
SIZES = {"1400": {"width": 1400, "height": 1000}, "900": {"width": 900, "height": 800}}


def _links_module():
    spec = importlib.util.spec_from_file_location("teaching_links", ROOT / "tools" / "teaching_links.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


LINKS = _links_module()

GLYPH_ALPHA = """(name) => { const d = Bokeh.documents[0]; if (!d) return null;
  const num = (m) => parseInt(String(m.id).replace(/\\D/g, ''), 10) || 0;
  const all = Array.from(d._all_models.values()).filter((m) => m.name === name && m.glyph);
  if (!all.length) return null; const r = all.reduce((a, b) => (num(b) > num(a) ? b : a));
  const a = r.glyph.line_alpha; return (a !== null && typeof a === 'object' && 'value' in a) ? a.value : a; }"""

# The live plot views on the page (BokehJS's view tree), each with its box on screen, its renderers' names, the
# width its title needs (measured in the title's font) and the room it has, its legends' boxes and rows, its ranges
# and its x axis ticks; and the main area's box (the part of the page that scrolls, under the header and the tabs).
PLOTS = """() => { const out = []; const seen = new Set();
  const ctx = document.createElement('canvas').getContext('2d');
  const walk = (v) => { if (!v || seen.has(v)) return; seen.add(v);
    if (v.model && v.model.type === 'Figure' && v.el && v.el.isConnected) {
      const r = v.el.getBoundingClientRect(); const m = v.model; const f = v.frame.bbox;
      const t = m.title; let need = 0;
      if (t && t.text) { ctx.font = `${t.text_font_style} ${t.text_font_size} ${t.text_font}`;
        need = ctx.measureText(t.text).width; }
      const legends = [];
      for (const rv of v.renderer_views.values()) if (rv.model.type === 'Legend' && rv.bbox)
        legends.push({x: rv.bbox.left, w: rv.bbox.width, rows: rv.model.nrows});
      const labels = m.center.filter((a) => a.type === 'LabelSet').map((a) => ({visible: a.visible,
        size: typeof a.text_font_size === 'object' ? a.text_font_size.value : a.text_font_size}));
      out.push({names: m.renderers.map((x) => x.name).filter((n) => n), box: [r.left, r.top, r.width, r.height],
                title: t ? t.text : '', need, room: r.width - f.left, width: r.width, frame: [f.left, f.width, f.height],
                legends, labels, x: [m.x_range.start, m.x_range.end], y: [m.y_range.start, m.y_range.end],
                ticks: m.below.length && m.below[0].ticker && m.below[0].ticker.ticks
                  ? Array.from(m.below[0].ticker.ticks) : null});
    }
    for (const c of (v.child_views || [])) walk(c); };
  (Bokeh.index.values ? [...Bokeh.index.values()] : Object.values(Bokeh.index)).forEach(walk);
  const main = document.getElementById('main').getBoundingClientRect();
  return {plots: out, main: [main.left, main.top, main.width, main.height], vh: innerHeight, vw: innerWidth}; }"""

# boxes of the elements matching a CSS selector anywhere (shadow roots included), optionally only those whose own
# text contains a string
BOXES = """([sel, text]) => { const out = [];
  const walk = (root) => { for (const e of root.querySelectorAll(sel)) {
      if (text && !(e.textContent || '').includes(text)) continue;
      const r = e.getBoundingClientRect(); if (r.width && r.height) out.push([r.left, r.top, r.width, r.height]); }
    for (const el of root.querySelectorAll('*')) if (el.shadowRoot) walk(el.shadowRoot); };
  walk(document); return out; }"""


def _plots(pg) -> dict:
    return pg.evaluate(PLOTS)


def _plot(page: dict, renderer: str) -> dict:
    found = [p for p in page["plots"] if renderer in p["names"]]
    assert found, f"no plot with a renderer {renderer!r} on the page"
    return found[-1]


def _on_first_screen(page: dict, box: list[float], what: str, tol: float = 2.0) -> None:
    """``box`` (left, top, width, height) lies inside the main area as the viewport shows it: not under the header
    or the tabs, not below the bottom of the screen, not off its right edge."""
    x, y, w, h = box
    top = page["main"][1]
    assert y >= top - tol, f"{what}: its top is at {y:.0f} px, above the main area's top ({top:.0f} px): scrolled away"
    assert y + h <= page["vh"] + tol, f"{what}: its bottom is at {y + h:.0f} px, below the screen ({page['vh']} px)"
    assert x >= -tol and x + w <= page["vw"] + tol, f"{what}: {x:.0f}…{x + w:.0f} px is off the {page['vw']} px screen"


def _plots_in_view(pg, renderers: list[str]) -> dict:
    page = _plots(pg)
    for name in renderers:
        _on_first_screen(page, _plot(page, name)["box"], f"the plot of {name!r}")
    return page


def _fits(page: dict, renderers: list[str]) -> None:
    """The plots' titles and legends fit their figure (at 900 px they used to be cut at both ends)."""
    for name in renderers:
        _fit(_plot(page, name))


def _fit(p: dict) -> None:
    """One plot's title and legends fit its figure."""
    assert p["need"] <= p["room"] + 1, f"title {p['title']!r} needs {p['need']:.0f} px, has {p['room']:.0f}"
    for leg in p["legends"]:
        lo, hi = leg["x"], leg["x"] + leg["w"]
        assert lo >= -1 and hi <= p["width"] + 1, \
            f"the legend of {p['title']!r} ({lo:.0f}…{hi:.0f} px) is cut by its {p['width']:.0f} px figure"


def _overlap(a: list[float], b: list[float]) -> bool:
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


def test_the_lesson_holds_exactly_the_generated_links():
    text = (DOCS / "teaching.md").read_text()
    found = re.findall(r"\]\((http://127\.0\.0\.1:5006/app\?[^)\s]+)\)", text)
    assert found == list(LINKS.links().values())
    for key in LINKS.links():
        assert f"(teaching_{key}.png)" in text and f"(teaching_{key}_900.png)" in text
        assert (DOCS / f"teaching_{key}.png").is_file() and (DOCS / f"teaching_{key}_900.png").is_file()
    assert all("at" in view for key, _, view in LINKS.steps())   # every step lands on its plots


def test_a_link_lands_on_its_part_and_says_so_of_a_bad_one():
    from gearviz.ui.views.lesson import LANDINGS, landing, landing_js

    assert landing({}) == ("", []) and landing({"at": ""}) == ("", [])
    assert landing({"at": " Stiffness "}) == (LANDINGS["stiffness"], [])
    target, problems = landing({"at": "<b>x</b>"})
    assert target == "" and problems == ["at=<b>x</b> ignored (at is one of pits, stiffness, waveform, spectrum, ranking, "
                                               "studies)"]
    assert '".gv-pit-controls"' in landing_js(LANDINGS["pits"])          # the selector as a JS string literal


@pytest.fixture(scope="module")
def pages(page_factory):
    return {size: page_factory(viewport) for size, viewport in SIZES.items()}


def _open(pg, app_url: str, key: str) -> None:
    url = LINKS.links(app_url)[key]
    pg.goto(url, timeout=LOAD_TIMEOUT)
    pg.locator("canvas").first.wait_for(timeout=LOAD_TIMEOUT)


def _landed(pg, key: str) -> None:
    """Wait until the link's part has been brought into view (the page script marks it), then for the page at rest."""
    view = dict(next(v for k, _, v in LINKS.steps() if k == key))
    if "at" in view:
        wait_until(lambda: pg.evaluate("() => window.__gvLanded || null"), 30, f"the page to land on {view['at']}")
    settle(pg)


def _shot(pg, key: str, size: str) -> None:
    settle(pg)
    pg.screenshot(path=str(output(f"teaching_{key}.png" if size == "1400" else f"teaching_{key}_{size}.png")))


def _angle_ticks(page: dict, renderer: str) -> None:
    assert _plot(page, renderer)["ticks"] == [0, 90, 180, 270, 360]


@pytest.mark.screenshots
@pytest.mark.parametrize("size", list(SIZES))
def test_step_1_pits(pages, app_url, size):
    pg = pages[size]
    _open(pg, app_url, "1-pits")
    wait_sources(pg, ["strip:source", "flank:source"])
    wait_until(lambda: pg.locator(".gv-pit-condition select").first.input_value() == "severe"
               and pg.locator(".gv-pit-tooth input").first.input_value() == "4", 30, "severe, tooth 4 in the editor")
    wait_until(lambda: len(cds(pg, "flank:source")["z_mm"]) == 36, 30,
               "the 36 pits (two rows of 18) of the most damaged tooth on the flank")
    _landed(pg, "1-pits")
    page = _plots_in_view(pg, ["strip", "flank"])
    _on_first_screen(page, pg.evaluate(BOXES, [".gv-pit-condition", None])[0], "the condition box")
    _angle_ticks(page, "strip")
    # the flank fitted to the tooth: its y axis spans the tooth's height with a small margin, at equal scales
    geo = derive()
    tip, face = geo.pinion.tip_height * 1e3, geo.L * 1e3
    flank = _plot(page, "flank")
    lo, hi = flank["y"]
    assert -1.5 <= lo <= 0.0 and tip <= hi <= tip + 1.5, f"the flank's y axis spans {lo:.1f}…{hi:.1f} mm, the tooth 0…{tip:.2f}"
    x0, x1 = flank["x"]
    assert x0 <= 0.0 and x1 >= face and (x1 - x0) <= face + 6.0
    px_per_mm = flank["frame"][1] / (x1 - x0)
    assert px_per_mm >= 9.0, f"a 1 mm pit is {px_per_mm:.1f} px across its radius: too small to tap"
    _fits(page, ["strip", "flank"])
    _shot(pg, "1-pits", size)
    no_traceback(pg)


@pytest.mark.screenshots
@pytest.mark.parametrize("size", list(SIZES))
def test_step_2_one_pit_difference(pages, app_url, size):
    pg = pages[size]
    _open(pg, app_url, "2-one-pit")
    wait_sources(pg, ["dkt:one pit:source", "dkt:2 mm deep:source", "eq10:source"])
    dk = cds(pg, "dkt:one pit:source")["k_t"]
    assert min(dk) < 0 and max(abs(v) for v in dk) < 50      # a dip of a few MN/m, nothing elsewhere
    assert "tooth 10 in contact" in cds(pg, "contact:source")["text"]
    _landed(pg, "2-one-pit")
    page = _plots_in_view(pg, ["dkt:one pit", "eq10"])
    _angle_ticks(page, "dkt:one pit")
    _fits(page, ["dkt:one pit", "eq10"])
    # both pitted conditions drawn at full strength (the step compares them)
    assert pg.evaluate(GLYPH_ALPHA, "dkt:2 mm deep") == pytest.approx(1.0)
    _cells_fit(_plot(page, "eq10"), 19)
    _shot(pg, "2-one-pit", size)
    no_traceback(pg)


def _cells_fit(table: dict, z: int) -> None:
    """The Eq. 10 labels (at most three characters, ≈ 0.5 em each) fit their cells, or are hidden."""
    cell = table["frame"][1] / z
    for lab in table["labels"]:
        if lab["visible"]:
            px = float(str(lab["size"]).replace("px", "")) * (4 / 3 if str(lab["size"]).endswith("pt") else 1)
            assert 3 * 0.5 * px + 3 <= cell + 0.5, f"Eq. 10 labels of {px:.1f} px in cells of {cell:.1f} px"


@pytest.mark.screenshots
@pytest.mark.parametrize("size", list(SIZES))
def test_step_2_one_pit_vibration(pages, app_url, size):
    pg = pages[size]
    _open(pg, app_url, "2-one-pit-vibration")
    wait_sources(pg, ["dwave:one pit:source", "dwave:2 mm deep:source"])
    _landed(pg, "2-one-pit-vibration")
    page = _plots_in_view(pg, ["dwave:one pit"])
    _fits(page, ["dwave:one pit"])
    _shot(pg, "2-one-pit-vibration", size)
    no_traceback(pg)


@pytest.mark.screenshots
@pytest.mark.parametrize("size", list(SIZES))
def test_step_3_vibration_focus(pages, app_url, size):
    pg = pages[size]
    _open(pg, app_url, "3-vibration")
    wait_sources(pg, ["wave:severe:source", "wave:perfect:source"])
    wait_until(lambda: (a := pg.evaluate(GLYPH_ALPHA, "wave:perfect")) is not None and a < 0.5, 30,
               "the other conditions faded (focus on severe)")
    assert pg.evaluate(GLYPH_ALPHA, "wave:severe") > 0.5
    _landed(pg, "3-vibration")
    page = _plots_in_view(pg, ["wave:severe"])
    player = pg.evaluate(BOXES, [".gv-player", None])
    assert player, "the propagation player"
    _on_first_screen(page, player[0], "the propagation player")    # beside the waveforms it steps through
    # a play-through of the four conditions lasts long enough to point at each (it was 4.5 s)
    interval = pg.evaluate("""() => Array.from(Bokeh.documents[0]._all_models.values())
      .filter((m) => m.interval !== undefined && Array.isArray(m.options) && m.options.includes('severe'))
      .map((m) => m.interval)""")
    assert len(interval) == 1 and 4 * interval[0] >= 10_000, interval
    _fits(page, ["wave:severe"])
    _angle_ticks(page, "wave:severe")
    assert "tooth 4" in " ".join(cds(pg, "wavecontact:source")["text"])
    _shot(pg, "3-vibration", size)
    no_traceback(pg)


@pytest.mark.screenshots
@pytest.mark.parametrize("size", list(SIZES))
def test_step_4_spectrum_orders(pages, app_url, size):
    pg = pages[size]
    _open(pg, app_url, "4-spectrum")
    wait_sources(pg, ["spec:severe:source", "zoom:severe:source"], timeout=90)
    zoom = cds(pg, "zoom:severe:source")["line"]
    assert min(zoom) >= 19 - 4 - 1e-9 and max(zoom) <= 19 + 4 + 1e-9    # orders near 19·h, h = 1, K = 3 markers
    _landed(pg, "4-spectrum")
    page = _plots_in_view(pg, ["spec:severe", "zoom:severe"])
    _fits(page, ["spec:severe", "zoom:severe"])
    _shot(pg, "4-spectrum", size)
    no_traceback(pg)


@pytest.mark.screenshots
@pytest.mark.parametrize("size", list(SIZES))
def test_step_5_features(pages, app_url, size):
    pg = pages[size]
    _open(pg, app_url, "5-features")
    wait_until(lambda: "RAW-F10" in deep_text(pg, ".gv-ranking"), 90, "the ranking table")
    _landed(pg, "5-features")
    page = _plots(pg)
    left = page["main"][0]
    rows = [b for b in pg.evaluate(BOXES, [".tabulator-row", None]) if b[0] >= left]
    assert len(rows) >= 5
    for i, row in enumerate(rows[:5]):
        _on_first_screen(page, row, f"row {i + 1} of the ranking")
    # the selected feature's trend (the paper's Fig. 9) on the same screen as the table's first rows
    trend = [p for p in page["plots"] if "normalised trend" in p["title"]]
    assert trend, "no trend plot on the page"
    _on_first_screen(page, trend[-1]["box"], "the trend plot")
    _fit(trend[-1])
    count = [b for b in pg.evaluate(BOXES, ["p", "features shown"]) if b[0] >= left]
    buttons = [b for name in ("all", "RAW", "RES", "DIFF", "FSB")
               for b in pg.evaluate(BOXES, ["button", name]) if b[0] >= left and b[3] < 60]
    assert count and len(buttons) >= 5
    smallest = min(count, key=lambda b: b[2] * b[3])
    assert not [b for b in buttons if _overlap(smallest, b)], "the count of features overlaps the signal buttons"
    _shot(pg, "5-features", size)
    no_traceback(pg)


@pytest.mark.screenshots
@pytest.mark.parametrize("size", list(SIZES))
def test_step_6_robustness(pages, app_url, size):
    pg = pages[size]
    _open(pg, app_url, "6-robustness")
    run = pg.get_by_text("Run studies", exact=True)
    run.first.wait_for(timeout=60_000)
    run.first.click()
    # the placeholders are figures with the maps' short titles: wait for the maps' own titles (with their settings)
    drawn = ("PCC over ζ (no noise)", "PCC over SNR (ζ = 0.07, 1 seed)")
    wait_until(lambda: set(drawn) <= set(figure_titles(pg)), 180, "the studies heat maps")
    _landed(pg, "6-robustness")
    page = _plots(pg)
    maps = sorted((p for p in page["plots"] if p["title"].startswith("PCC over")), key=lambda p: p["box"][0])
    assert tuple(m["title"] for m in maps) == drawn
    # side by side at both sizes, rows shared (the same frame height, the names on the left one), both on the first
    # screen, with cells wide enough for a signed PCC ("−0.61") and titles that fit
    assert abs(maps[0]["box"][1] - maps[1]["box"][1]) < 2 and abs(maps[0]["frame"][2] - maps[1]["frame"][2]) < 2
    for m in maps:
        _on_first_screen(page, m["box"], f"the heat map {m['title']!r}")
        assert m["frame"][1] / 4 >= 36, f"{m['title']!r}: cells {m['frame'][1] / 4:.0f} px wide"
        _fit(m)
    _shot(pg, "6-robustness", size)
    no_traceback(pg)
