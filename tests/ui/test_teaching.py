"""docs/teaching.md's lesson links, opened in a real browser: each opens the view its step describes.

The links come from ``tools/teaching_links.py``; the page must hold exactly those (so the lesson stays true when the
schema changes). Each link is opened against the test server (its host and port replace the lesson's), checked for
what the step says the class will see, and photographed under the name of ``docs/teaching_<step>.png`` in the test
output directory (``tools/screenshots.py`` refreshes docs/).
"""

from __future__ import annotations

import importlib.util
import re

import pytest
from helpers import LOAD_TIMEOUT, ROOT, cds, deep_text, no_traceback, output, settle, wait_sources, wait_until

pytestmark = pytest.mark.ui

DOCS = ROOT / "docs"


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


def test_the_lesson_holds_exactly_the_generated_links():
    text = (DOCS / "teaching.md").read_text()
    found = re.findall(r"\]\((http://127\.0\.0\.1:5006/app\?[^)\s]+)\)", text)
    assert found == list(LINKS.links().values())
    for key in LINKS.links():
        assert f"(teaching_{key}.png)" in text
    assert "(teaching_2-one-pit-vibration.png)" in text


def _open(pg, app_url: str, key: str) -> None:
    url = LINKS.links(app_url)[key]
    pg.goto(url, timeout=LOAD_TIMEOUT)
    pg.locator("canvas").first.wait_for(timeout=LOAD_TIMEOUT)


def _shot(pg, key: str, selector: str | None = None) -> None:
    settle(pg)
    if selector:
        pg.locator(selector).first.screenshot(path=str(output(f"teaching_{key}.png")))
    else:
        pg.screenshot(path=str(output(f"teaching_{key}.png")))


@pytest.fixture(scope="module")
def lesson_page(page_factory):
    return page_factory({"width": 1400, "height": 1000})


@pytest.mark.screenshots
def test_step_1_pits(lesson_page, app_url):
    pg = lesson_page
    _open(pg, app_url, "1-pits")
    wait_sources(pg, ["strip:source", "flank:source"])
    wait_until(lambda: pg.locator(".gv-pit-condition select").first.input_value() == "severe"
               and pg.locator(".gv-pit-tooth input").first.input_value() == "4", 30, "severe, tooth 4 in the editor")
    wait_until(lambda: len(cds(pg, "flank:source")["z_mm"]) == 36, 30,
               "the 36 pits (two rows of 18) of the most damaged tooth on the flank")
    _shot(pg, "1-pits", ".gv-view-pits")
    no_traceback(pg)


@pytest.mark.screenshots
def test_step_2_one_pit_difference(lesson_page, app_url):
    pg = lesson_page
    _open(pg, app_url, "2-one-pit")
    wait_sources(pg, ["dkt:one pit:source", "dwave:one pit:source"])
    dk = cds(pg, "dkt:one pit:source")["k_t"]
    assert min(dk) < 0 and max(abs(v) for v in dk) < 50      # a dip of a few MN/m, nothing elsewhere
    assert "tooth 10 in contact" in deep_text(pg) or cds(pg, "contact:source")
    _shot(pg, "2-one-pit", ".gv-view-stiffness")
    pg.locator(".gv-view-waveform").first.screenshot(path=str(output("teaching_2-one-pit-vibration.png")))
    no_traceback(pg)


@pytest.mark.screenshots
def test_step_3_vibration_focus(lesson_page, app_url):
    pg = lesson_page
    _open(pg, app_url, "3-vibration")
    wait_sources(pg, ["wave:severe:source", "wave:perfect:source"])
    wait_until(lambda: (a := pg.evaluate(GLYPH_ALPHA, "wave:perfect")) is not None and a < 0.5, 30,
               "the other conditions faded (focus on severe)")
    assert pg.evaluate(GLYPH_ALPHA, "wave:severe") > 0.5
    _shot(pg, "3-vibration", ".gv-view-waveform")
    no_traceback(pg)


@pytest.mark.screenshots
def test_step_4_spectrum_orders(lesson_page, app_url):
    pg = lesson_page
    _open(pg, app_url, "4-spectrum")
    wait_sources(pg, ["spec:severe:source", "zoom:severe:source"], timeout=90)
    zoom = cds(pg, "zoom:severe:source")["line"]
    assert min(zoom) >= 19 - 4 - 1e-9 and max(zoom) <= 19 + 4 + 1e-9    # orders near 19·h, h = 1, K = 3 markers
    _shot(pg, "4-spectrum", ".gv-view-spectrum")
    no_traceback(pg)


@pytest.mark.screenshots
def test_step_5_features(lesson_page, app_url):
    pg = lesson_page
    _open(pg, app_url, "5-features")
    wait_until(lambda: "RAW-F10" in deep_text(pg, ".gv-ranking"), 90, "the ranking table")
    _shot(pg, "5-features", ".gv-ranking")
    no_traceback(pg)


@pytest.mark.screenshots
def test_step_6_robustness(lesson_page, app_url):
    pg = lesson_page
    _open(pg, app_url, "6-robustness")
    run = pg.get_by_text("Run studies", exact=True)
    run.first.wait_for(timeout=60_000)
    run.first.click()
    busy = pg.get_by_text("computing the damping study", exact=False)
    wait_until(lambda: busy.count() > 0, 60, "the studies to start")
    wait_until(lambda: busy.count() == 0 and pg.locator(".gv-studies canvas").count() >= 2, 180,
               "the studies heat maps")
    _shot(pg, "6-robustness", ".gv-studies")
    no_traceback(pg)
