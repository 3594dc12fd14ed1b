"""Script-bearing, huge and unicode strings through every input path of the page: nothing runs, nothing is fetched
from another host, and what the page echoes is shown as text.

Paths: the link's view keys and unknown keys, the ``?s=`` scenario (condition names, a refused value, a broken
value), the sidebar's text fields, renaming a condition (then picking it), the pit table, and an uploaded record's
file name and column header. Each payload, if it ran, would add one to ``window.__xss``; each element the page holds
is checked for an attribute carrying the payload's code (an injected ``<img onerror>`` would have one even where it
did not run) and for ``javascript:`` links.
"""

from __future__ import annotations

import base64
import json
import math
import urllib.parse
import zlib

import numpy as np
import pytest
from helpers import LOAD_TIMEOUT, click_tab, deep_text, open_dashboard, open_pit_table, set_input, wait_sources, wait_until

from gearviz.scenario import Condition, Scenario, default_conditions
from gearviz.ui.session.links import encode_scenario

pytestmark = pytest.mark.ui

# each at most 40 characters (the longest condition name a scenario takes), so every path can carry every shape
PAYLOADS = (
    "<img src=x onerror=__xss=1>",
    "<script>__xss=1</script>",
    "<svg onload=__xss=1>",
    '"><img src=x onerror=__xss=1>',
    "'><details open ontoggle=__xss=1>",
    "<iframe srcdoc='<b onclick=__xss=1>'>",
    "[click me](javascript:__xss=1)",
    '![pit](x" onerror="__xss=1)',
    '<a href="javascript:__xss=1">link</a>',
    "<img src=http://evil.example/p.png>",
    "<input autofocus onfocus=__xss=1>",
    "@x{safe} $index **b** `c` {{7*7}}",
    "Zahnrad Ω̈́ 👩‍🔬 \u202eevil\u202c ⚙ 歯車",
)
HUGE = "<b>" + "x" * 100_000 + "</b>"

# every element (shadow roots included) with an attribute that carries a payload's code, or a javascript: link
INJECTED = """() => { const out = [];
  const active = (name) => name.startsWith('on') || ['src', 'href', 'srcdoc', 'xlink:href', 'action', 'formaction',
                                                      'data'].includes(name);
  const walk = (root) => { for (const el of root.querySelectorAll('*')) {
      for (const a of Array.from(el.attributes || [])) {
        const v = String(a.value);
        if (active(a.name) && (v.includes('__xss') || /^\\s*javascript:/i.test(v)))
          out.push(el.tagName + '[' + a.name + '=' + v.slice(0, 60) + ']');
      }
      if (el.shadowRoot) walk(el.shadowRoot); } };
  walk(document); return out; }"""


def inert(pg) -> None:
    """No payload ran, none left an element behind, no request left the loopback host, no script error."""
    assert pg.evaluate("() => window.__xss || 0") == 0, "a payload ran in the page"
    found = pg.evaluate(INJECTED)
    assert not found, f"markup from a payload became elements: {found}"
    assert not pg.blocked, f"a payload made the page request another host: {pg.blocked}"
    assert not pg.js_errors, pg.js_errors
    assert "Traceback" not in deep_text(pg)


def shown(pg, text: str, selector: str | None = None, timeout: float = 30) -> None:
    """``text`` (its first 60 characters, whitespace collapsed) appears as text on the page."""
    want = " ".join(text.split())[:60]
    wait_until(lambda: want in " ".join(deep_text(pg, selector).split()), timeout, f"{want!r} shown as text")


def _s_link(url: str, names: tuple[str, ...]) -> str:
    conds = tuple(Condition(n, c.layout, c.label) for n, c in zip(names, default_conditions(), strict=False))
    return url + "?s=" + encode_scenario(Scenario(conditions=conds))


@pytest.mark.parametrize("start", [0, 7])
def test_link_view_values(page, app_url, start):
    keys = ("cond", "signal", "tab", "tooth", "h", "unit", "focus", "diff")
    values = {k: PAYLOADS[(start + i) % len(PAYLOADS)] for i, k in enumerate(keys)}
    values[PAYLOADS[(start + 8) % len(PAYLOADS)]] = "1"          # an unknown key
    values["h"] = "<b>" + "9" * 3000 + "</b>" if start else values["h"]    # long, yet within a URL's limits
    open_dashboard(page, app_url + "?" + urllib.parse.urlencode(values))
    shown(page, "Part of the link not used", ".gv-link-view")
    for k in ("cond", "signal", "tab"):
        shown(page, f"{k}={values[k][:30]}", ".gv-link-view")
    inert(page)


@pytest.mark.parametrize("names", [PAYLOADS[0:4], PAYLOADS[4:8], PAYLOADS[8:12], PAYLOADS[12:] + ("a", "b", "c")])
def test_scenario_link_condition_names(page, app_url, names):
    open_dashboard(page, _s_link(app_url, names))
    for i, name in enumerate(names):           # pick each condition in the pit editor
        page.locator(".gv-pit-condition select").first.select_option(index=i)
        shown(page, name, ".gv-view-pits")
    inert(page)


def _encoded(doc: dict) -> str:
    raw = json.dumps(doc, separators=(",", ":")).encode()
    return base64.urlsafe_b64encode(zlib.compress(raw, 9)).rstrip(b"=").decode("ascii")


@pytest.mark.parametrize("payload", [PAYLOADS[0], PAYLOADS[6], PAYLOADS[10]])
def test_scenario_link_refused_or_broken(page, app_url, payload):
    doc = Scenario().to_dict()
    doc["pair"]["Z2"] = payload                # a scenario whose Z2 is the payload: refused, naming the field
    name_doc = Scenario().to_dict()
    name_doc["conditions"][1]["name"] = payload + HUGE        # a name too long: refused, quoted cut short
    for link in (_encoded(doc), _encoded(name_doc), payload):      # ... and a value that is no scenario link at all
        page.goto(app_url + "?s=" + urllib.parse.quote(link), timeout=LOAD_TIMEOUT)
        wait_sources(page, ["strip:source", "eq10:source"])
        shown(page, "Link not used", ".gv-error")
        shown(page, "the link could not be used", ".gv-status")     # nothing was changed: no "change refused"
        inert(page)


FIELDS = (".gv-field-Z2", ".gv-field-module_mm", ".gv-zeta", ".gv-seeds", ".gv-field-face_width_mm", ".gv-labels")


def test_sidebar_fields_and_rename(page, app_url):
    open_dashboard(page, app_url)
    page.get_by_text("advanced", exact=True).first.click()
    for k, css in enumerate(FIELDS):
        for payload in (PAYLOADS[k], PAYLOADS[k + len(FIELDS)], HUGE)[: 3 if k == 0 else 2]:
            set_input(page, css, payload)
            shown(page, "refused", ".gv-view-scenario")
            inert(page)
    for k in (0, 3, 7, 11, 12):                # rename the second condition, then pick it
        box = page.locator(".gv-cond-name-1 input").first
        box.fill(PAYLOADS[k])
        box.press("Enter")
        options = page.locator(".gv-pit-condition select option")
        wait_until(lambda k=k, o=options: PAYLOADS[k] in o.all_inner_texts(), 20, "the renamed condition in the editor")
        page.locator(".gv-pit-condition select").first.select_option(index=1)
        shown(page, PAYLOADS[k], ".gv-view-pits")
        inert(page)


@pytest.mark.parametrize("typed", ["abc", "NaN", "", "1e999", "-", "e"])
def test_pit_table_refuses_what_is_not_a_number(page, app_url, typed):
    open_dashboard(page, app_url + "?cond=severe&tooth=4")
    open_pit_table(page)
    cell = page.locator(".gv-pit-table .tabulator-row").first.locator(".tabulator-cell[tabulator-field='radius_mm']")
    before = cell.inner_text().strip()
    cell.click()
    editor = page.locator(".gv-pit-table .tabulator-cell[tabulator-field='radius_mm'] input").first
    editor.press("Control+a")
    editor.press("Delete")
    if typed:
        editor.press_sequentially(typed)
    editor.press("Enter")
    wait_until(lambda: "Pit edit refused" in deep_text(page, ".gv-pit-error"), 20, f"the refusal of r = {typed!r}")
    msg = deep_text(page, ".gv-pit-error")
    assert "radius" in msg and "mm" in msg, msg                     # names the field the user sees, with its unit
    wait_until(lambda: cell.inner_text().strip() == before, 10, "the table to show the accepted radius again")
    inert(page)


def _record(names: tuple[str, str, str]) -> bytes:
    fs, f0, revs = 20e3, 25.0, 6.5
    t = np.arange(int(revs / f0 * fs)) / fs
    th = 2 * math.pi * f0 * t
    acc = np.cos(19 * th) + 0.3 * np.cos(20 * th)
    tach = ((np.mod(th, 2 * math.pi) < 0.2) * 5.0).astype(float)
    rows = "\n".join(f"{a:.9g},{b:.9g},{c:.3g}" for a, b, c in zip(t, acc, tach, strict=True))
    header = ",".join('"' + n.replace('"', '""') + '"' for n in names)
    return (header + "\n" + rows + "\n").encode()


@pytest.mark.parametrize("k", [0, 3, 9, 11, 12])
def test_upload_file_name_and_header(page, app_url, k):
    payload = PAYLOADS[k]
    open_dashboard(page, app_url)
    click_tab(page, "Measured record")
    upload = page.locator(".gv-measured-file input[type=file]")
    upload.wait_for(state="attached", timeout=60_000)
    name = payload.replace("/", "∕")[:200] + ".csv"                 # a file name holds no slash
    upload.set_input_files({"name": name, "mimeType": "text/csv", "buffer": _record(("t", payload[:100], "tach"))})
    wait_until(lambda: deep_text(page, ".gv-measured-info").strip() or deep_text(page, ".gv-measured-error").strip(),
               60, "the upload's answer")
    shown(page, name[:40], ".gv-view-measured")
    inert(page)
    page.locator(".gv-measured-go button").click()
    wait_until(lambda: "whole revolutions" in deep_text(page, ".gv-measured-info")
               or deep_text(page, ".gv-measured-error").strip(), 60, "the analysis")
    inert(page)
