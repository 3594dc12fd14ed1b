"""report.html of `gearviz reproduce` opens offline in Chromium and shows every figure."""

from pathlib import Path

from gearviz.reproduce import reproduce

DOCS = Path(__file__).resolve().parents[2] / "docs"
COUNT_CANVASES = ("(() => { let n = 0; const walk = r => r.querySelectorAll('*').forEach(e => {"
                  " if (e.tagName === 'CANVAS') n++; if (e.shadowRoot) walk(e.shadowRoot); }); walk(document); return n; })()")


def test_report_opens_offline_with_every_figure(browser, tmp_path):
    reproduce(tmp_path, seeds=1, quiet=True)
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
    page.screenshot(path=str(DOCS / "report.png"))
    assert not errors
    assert requested == [(tmp_path / "report.html").as_uri()]  # self-contained: nothing else is fetched
    ctx.close()
