"""With every gearviz speed-up off (the versions forced unknown, as a Panel or Bokeh release outside the verified
ones would be), the served dashboard's first tab still works: Panel's and Bokeh's own behaviour throughout."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys

import pytest
from conftest import ROOT, _free_port
from helpers import (
    NAMES,
    cds,
    changed,
    figure_titles,
    open_dashboard,
    open_pit_table,
    output,
    select_tooth,
    wait_sources,
    wait_until,
)

from gearviz.geometry import derive
from gearviz.ui import compat

pytestmark = pytest.mark.ui

UNKNOWN = "panel=0.0.1,bokeh=0.0.1,tornado=0.0.1"


@pytest.fixture(scope="module")
def upstream_server(liveness):
    """``panel serve app.py`` with the classroom's setup file, every entry's versions forced unknown; yields the
    app URL and the server's log file."""
    port = _free_port()
    log_path = output("serve-compat-off.log")
    log = open(log_path, "w")  # noqa: SIM115
    env = {**os.environ, "GEARVIZ_COMPAT_VERSIONS": UNKNOWN, "PYTHONPATH": str(ROOT)}
    env.pop("GEARVIZ_COMPAT", None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "panel", "serve", "app.py", "--address", "127.0.0.1", "--port", str(port),
         "--allow-websocket-origin", f"127.0.0.1:{port}", "--liveness", "--setup", "gearviz/ui/warm.py"],
        cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        liveness(port, alive=lambda: proc.poll() is None, timeout=120, what=f"panel serve (see {log_path.name})")
        yield f"http://127.0.0.1:{port}/app", log_path
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        log.close()


SCRIPTS = "() => Array.from(document.scripts).map((s) => s.src)"
SIDEBAR = "() => { const s = document.getElementById('sidebar'); return s ? s.className : null; }"
PLAIN_TIP = """(text) => { const d = Bokeh.documents[0];
  const tips = Array.from(d._all_models.values()).filter((m) => m.type === 'Tooltip');
  const t = tips.find((m) => (typeof m.content === 'string' ? m.content : String(m.content.html)).includes(text));
  return t ? (typeof t.content === 'string' ? 'text' : 'model') : null; }"""


def test_the_first_tab_works_with_every_speed_up_off(upstream_server, page):
    url, log_path = upstream_server
    pg = page
    open_dashboard(pg, url)
    names = (["strip:source", "flank:source", "eq10:source"] + [f"kt:{n}:source" for n in NAMES]
             + [f"wave:{n}:source" for n in NAMES])
    wait_sources(pg, names)

    # the server kept the upstream behaviour of every entry, and said so once per entry
    text = log_path.read_text(encoding="utf-8", errors="replace")
    for e in compat.entries():
        lines = [ln for ln in text.splitlines() if f"speed-up {e.name!r} is off" in ln]
        assert len(lines) == 1 and "unverified version" in lines[0], (e.name, lines)
    # ... and the page is Panel's own: MathJax shipped, Vanilla's web font asked for (refused here: offline),
    # no page script, tooltips rendered by markdown-it
    assert any("mathjax" in s.lower() for s in pg.evaluate(SCRIPTS)), "MathJax missing: no_mathjax still applied"
    asked = pg.blocked + pg.upstream
    assert asked and all("fonts.googleapis.com" in u or "fonts.gstatic.com" in u for u in asked), asked
    assert "gv-ready" not in (pg.evaluate(SIDEBAR) or ""), "the page script ran"
    # a plain-text description: Panel's markdown-it HTML model (with plain_tooltips, the text itself)
    assert pg.evaluate(PLAIN_TIP, "Health condition whose pits you edit") == "model"

    # the first tab: the views' data, a pit changing one condition's stiffness in its tooth's periods
    k = cds(pg, "kt:perfect:source")["k_t"]
    assert 1.0 < min(k) < 1.2 and 1.8 < max(k) < 1.9
    assert len(cds(pg, "flank:source")["u_mm"]) == 36
    tooth = 10
    select_tooth(pg, "slight", tooth)
    before = {n: cds(pg, f"kt:{n}:source") for n in NAMES}
    wave_before = cds(pg, "wave:slight:source")["w"]
    pg.locator(".gv-pit-add button").click()
    wait_until(lambda: changed(cds(pg, "kt:slight:source")["k_t"], before["slight"]["k_t"]), 40, "k_t of 'slight'")
    after = cds(pg, "kt:slight:source")
    idx = changed(after["k_t"], before["slight"]["k_t"])
    geo = derive()
    start = math.degrees(tooth * geo.mesh_angle)
    end = start + math.degrees(geo.contact_angle)
    angles = [after["angle"][i] for i in idx]
    assert start - 1e-6 <= min(angles) and max(angles) <= end + 1e-6, (min(angles), max(angles), start, end)
    for n in ("perfect", "moderate", "severe"):
        assert cds(pg, f"kt:{n}:source")["k_t"] == before[n]["k_t"], n
    open_pit_table(pg)
    wait_until(lambda: pg.locator(".gv-pit-table .tabulator-row").count() == 1, 20, "one row in the pit table")
    wait_until(lambda: changed(cds(pg, "wave:slight:source")["w"], wave_before), 40, "the waveform of 'slight'")
    # the waveforms one figure per condition and back
    pg.locator(".gv-wave-arrangement").get_by_text("one per condition").click()
    wait_until(lambda: {f"{n}: RAW" for n in NAMES} <= set(figure_titles(pg)), 30, "one waveform figure per condition")
    pg.locator(".gv-wave-arrangement").get_by_text("overlaid").click()
    wait_until(lambda: not {f"{n}: RAW" for n in NAMES} & set(figure_titles(pg)), 30, "the overlaid waveforms")
    assert not pg.js_errors, pg.js_errors
    assert "Traceback" not in log_path.read_text(encoding="utf-8", errors="replace")
