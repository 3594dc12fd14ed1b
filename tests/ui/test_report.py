"""report.html of `gearviz reproduce` opens offline in Chromium and shows every figure (its screenshot, named as
``docs/report.png``, goes to the test output directory)."""

import base64
import gzip
import json
import re

import numpy as np
import pytest
from helpers import output

from gearviz.palette import PALETTE
from gearviz.reproduce import reproduce

COUNT_CANVASES = ("(() => { let n = 0; const walk = r => r.querySelectorAll('*').forEach(e => {"
                  " if (e.tagName === 'CANVAS') n++; if (e.shadowRoot) walk(e.shadowRoot); }); walk(document); return n; })()")


def _models(html_text):
    """Every Bokeh model of the report's embedded document (the JSON Bokeh renders from)."""
    m = re.search(r'<script type="application/json" id="[^"]*">\s*(.*?)\s*</script>', html_text, re.S)
    out = []

    def walk(o):
        if isinstance(o, dict):
            if o.get("type") == "object":
                out.append(o)
            for v in o.values():
                walk(v)
        elif isinstance(o, list):
            for v in o:
                walk(v)
    walk(json.loads(m.group(1)))
    return out


def _column(source, name):
    entries = dict(source["attributes"]["data"]["entries"])
    v = entries[name]
    if isinstance(v, dict) and v.get("type") == "ndarray":
        raw = base64.b64decode(v["array"]["data"])
        return np.frombuffer(gzip.decompress(raw) if raw[:2] == b"\x1f\x8b" else raw, dtype=v["dtype"])
    return v


def _check_report_content(text):
    """The report's figures use the dashboard's colours, dodge the sideband bars and label the heat-map cells."""
    models = _models(text)
    glyph_color = {}
    for r in (m for m in models if m["name"] == "GlyphRenderer"):
        g = r["attributes"]["glyph"]
        color = g["attributes"].get("line_color", {})
        glyph_color.setdefault(r["attributes"].get("name"), set()).add(
            color.get("value") if isinstance(color, dict) else color)
    for i, cond in enumerate(("perfect", "slight", "moderate", "severe")):
        assert glyph_color[cond] == {PALETTE[i]}, (cond, glyph_color[cond])   # one colour per condition, everywhere
    # sideband zoom: one Segment glyph per condition, the bars of one spectral line side by side, not on top
    segs = [r for r in models if r["name"] == "GlyphRenderer" and r["attributes"]["glyph"]["name"] == "Segment"]
    assert len(segs) == 4
    # (HoloViews writes "frequency (Hz)" as frequency_left_parenthesis_Hz_right_parenthesis)
    x0 = [_column(r["attributes"]["data_source"], "frequency_left_parenthesis_Hz_right_parenthesis") for r in segs]
    line = [_column(r["attributes"]["data_source"], "line_left_parenthesis_Hz_right_parenthesis") for r in segs]
    assert all(np.array_equal(line[0], li) for li in line)
    gaps = np.diff(np.stack(x0), axis=0)
    assert np.all(gaps > 0) and np.all(gaps < np.diff(line[0]).min() / 4)
    # heat maps: every cell carries its signed PCC as text, ink light on the dark cells and dark on the light ones
    texts = [r for r in models if r["name"] == "GlyphRenderer" and r["attributes"]["glyph"]["name"] == "Text"]
    assert len(texts) == 2
    for r in texts:
        src = r["attributes"]["data_source"]
        values = list(_column(src, "PCC_value"))
        ink = list(_column(src, "text_color"))
        assert len(values) == 15 * 4 and all(re.fullmatch(r"-?\d\.\d{3}|–", v) for v in values)
        assert set(ink) <= {"#222222", "#ffffff"}
        mags = [abs(float(v)) if v != "–" else np.nan for v in values]
        assert ink[int(np.nanargmin(mags))] == "#ffffff" and ink[int(np.nanargmax(mags))] == "#222222"


@pytest.mark.screenshots
def test_report_opens_offline_with_every_figure(browser, tmp_path):
    reproduce(tmp_path, seeds=1, quiet=True)
    _check_report_content((tmp_path / "report.html").read_text())
    ctx = browser.new_context(viewport={"width": 1200, "height": 900})
    requested = []

    def route(r):
        requested.append(r.request.url)
        return r.continue_() if r.request.url == (tmp_path / "report.html").as_uri() else r.abort()

    ctx.route("**/*", route)
    page = ctx.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto((tmp_path / "report.html").as_uri())
    # Bokeh 3 draws inside shadow roots: count canvases through them (one or more per figure)
    page.wait_for_function("() => " + COUNT_CANVASES + " >= 8", timeout=60_000)
    text = page.evaluate("() => { let t = ''; const walk = r => r.querySelectorAll('*').forEach(e => {"
                         " if (e.shadowRoot) { t += e.shadowRoot.textContent + ' '; walk(e.shadowRoot); } });"
                         " walk(document); return t + document.body.innerText; }")
    for heading in ("Mesh stiffness", "Waveforms", "Spectra and sidebands", "Feature trends", "Damping effect",
                    "Noise effect", "Stable features", "Recommended features", "Stiffness reduction per mesh period"):
        assert heading in text
    page.screenshot(path=str(output("report.png")))
    assert not errors
    assert requested == [(tmp_path / "report.html").as_uri()]  # self-contained: nothing else is fetched
    ctx.close()


def test_csv_downloads_name_every_feature_with_its_unit():
    """The dashboard's features and ranking CSV: signal, indicator name and unit per row, first column ``feature``,
    the label row saying what the labels are; values as the result holds them."""
    import csv
    import io

    from gearviz.features import FEATURE_NAMES
    from gearviz.pipeline import Pipeline
    from gearviz.scenario import Scenario
    from gearviz.ui.page.downloads import features_csv, ranking_csv
    res = Pipeline().run(Scenario())
    rows = list(csv.reader(io.StringIO(features_csv(res))))
    assert rows[0] == ["feature", "signal", "indicator", "unit", "perfect", "slight", "moderate", "severe"]
    assert rows[1][:4] == ["label", "", rows[1][2], "dimensionless"] and "largest pitted-area fraction" in rows[1][2]
    np.testing.assert_allclose([float(v) for v in rows[1][4:]], res.labels, rtol=1e-5)
    body = {r[0]: r for r in rows[2:]}
    assert [r[0] for r in rows[2:]] == list(FEATURE_NAMES)
    expect = {"RAW-F8": ("RAW", "standard deviation", "m"), "RES-F7": ("RES", "variance", "m²"),
              "DIFF-F20": ("DIFF", "fourth central moment", "m⁴"), "FSB-F24": ("FSB", "frequency centre", "Hz"),
              "DIFF-F29": ("DIFF", "FM4", "dimensionless"), "FSB-F36": ("FSB", "NB4*", "dimensionless"),
              "RAW-F14": ("RAW", "kurtosis", "dimensionless"), "RES-F11": ("RES", "interquartile range", "m")}
    for f, cols in expect.items():
        assert tuple(body[f][1:4]) == cols, f
    i8 = FEATURE_NAMES.index("RAW-F8")
    np.testing.assert_array_equal([float(v) for v in body["RAW-F8"][4:]], res.mean_features[i8])
    # a standard deviation in m is the square root of the variance in m²
    np.testing.assert_allclose(np.square([float(v) for v in body["RAW-F8"][4:]]),
                               [float(v) for v in body["RAW-F7"][4:]], rtol=1e-12)
    rank = list(csv.DictReader(io.StringIO(ranking_csv(res))))
    assert list(rank[0])[:5] == ["rank", "feature", "signal", "indicator", "unit"] and len(rank) == 114
    assert all((r["signal"], r["indicator"], r["unit"]) == tuple(body[r["feature"]][1:4]) for r in rank)
    # labels typed by the user are said to be given
    given = Pipeline().run(Scenario(conditions=tuple(c.__class__(c.name, c.layout, float(k))
                                                     for k, c in enumerate(Scenario().conditions))))
    assert "given per condition" in list(csv.reader(io.StringIO(features_csv(given))))[1][2]


def test_noise_reference_widget_rescales_the_noise_and_rides_the_link(page_factory, app_url):
    """Beside the SNR controls: "noise scaled to: each condition / the healthy condition". Switching to the healthy
    condition's variance changes the damaged conditions' noisy waveforms (their noise is now the healthy one's),
    leaves the healthy one's as it was, and the link carries the choice (decoded and restored on a new page)."""
    import urllib.parse

    from helpers import cds, changed, deep_text, no_traceback, open_dashboard, wait_sources, wait_until

    from gearviz.scenario import Scenario
    from gearviz.ui.session.links import decode_scenario, encode_scenario

    sc = Scenario(snr_db=-10.0)
    pg = page_factory()
    open_dashboard(pg, f"{app_url}?s={encode_scenario(sc)}")
    wait_sources(pg, ["wave:perfect:source", "wave:severe:source"])
    wait_until(lambda: "SNR -10 dB" in deep_text(pg, ".gv-status") or "SNR −10 dB" in deep_text(pg, ".gv-status"),
               30, "the noisy scenario")
    before = {n: cds(pg, f"wave:{n}:source")["w"] for n in ("perfect", "severe")}
    buttons = pg.locator(".gv-noise-ref button")
    assert buttons.count() == 2 and "each condition" in buttons.nth(0).inner_text()
    assert "active" in (buttons.nth(0).get_attribute("class") or "")
    buttons.nth(1).click()

    def link():
        q = urllib.parse.parse_qs(pg.evaluate("() => window.location.search").lstrip("?")).get("s")
        return q and decode_scenario(q[0])
    got = wait_until(lambda: (s := link()) and s.noise_reference == "reference" and s, 30, "the link to follow")
    assert got == sc.replace(noise_reference="reference")
    wait_until(lambda: changed(cds(pg, "wave:severe:source")["w"], before["severe"]), 30, "severe's noise rescaled")
    assert cds(pg, "wave:perfect:source")["w"] == before["perfect"]     # the healthy condition's noise is the same
    # severe's noisy RAW is less spread now: its noise is the healthy condition's (~3× less power), not its own
    spread = {k: float(np.std(v)) for k, v in (("before", before["severe"]),
                                                ("after", cds(pg, "wave:severe:source")["w"]))}
    assert spread["after"] < 0.8 * spread["before"], spread
    no_traceback(pg)
    # a link with the choice opens with it selected
    other = page_factory()
    open_dashboard(other, f"{app_url}?s={encode_scenario(got)}")
    wait_sources(other, ["wave:severe:source"])
    assert "active" in (other.locator(".gv-noise-ref button").nth(1).get_attribute("class") or "")
    no_traceback(other)
