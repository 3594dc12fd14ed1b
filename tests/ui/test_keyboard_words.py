"""The dashboard by keyboard in a real browser: the skip link, the tab headers while a tab is built when first
opened, the accessible names of every control (as Chromium computes them); and a link's refusal and the spectrum
zoom's boxes in words."""

from __future__ import annotations

import time

import pytest
from helpers import LOAD_TIMEOUT, deep_text, needs_page_script, no_traceback, open_dashboard, wait_until

pytestmark = [pytest.mark.ui, needs_page_script]

TABS = ("Teeth → stiffness → vibration", "Spectrum", "Feature ranking", "Studies", "Explore", "Measured record")

# [tag, class, text, left, top, width, height] of the element that has the keyboard focus, through shadow roots
FOCUSED = """() => { let a = document.activeElement; while (a && a.shadowRoot && a.shadowRoot.activeElement)
  a = a.shadowRoot.activeElement; if (!a || a === document.body) return null; const r = a.getBoundingClientRect();
  return [a.tagName, String(a.className || ''), (a.textContent || '').trim().slice(0, 60), r.left, r.top, r.width, r.height]; }"""

ACTIVE_TAB = """() => { const find = (root) => { const e = root.querySelector('.bk-tab.bk-active'); if (e) return e;
    for (const el of root.querySelectorAll('*')) if (el.shadowRoot) { const r = find(el.shadowRoot); if (r) return r; }
    return null; }; const e = find(document); return e ? e.textContent.trim() : null; }"""

ROLES = {"button", "tab", "link", "switch", "checkbox", "radio", "slider", "spinbutton", "textbox", "combobox",
         "menuitem", "listbox"}


def focused(pg):
    return pg.evaluate(FOCUSED)


def active_tab(pg) -> str | None:
    return pg.evaluate(ACTIVE_TAB)


def focused_header(pg) -> str | None:
    f = focused(pg)
    return f[2] if f and "bk-tab" in f[1] else None


def test_the_skip_link_reaches_the_tabs_in_one_tab_press(page_factory, app_url):
    pg = page_factory({"width": 1400, "height": 1000})
    open_dashboard(pg, app_url)
    link = pg.locator(".gv-skip")
    assert link.count() == 1 and link.inner_text() == "Skip to the tabs"
    box = link.bounding_box()
    assert box is None or box["x"] + box["width"] <= 0, box              # out of sight until it has the focus
    presses = 0
    while presses < 3:
        pg.keyboard.press("Tab")
        presses += 1
        f = focused(pg)
        if f and ("gv-skip" in f[1] or "bk-tab" in f[1]):
            break
    f = focused(pg)
    assert f and "gv-skip" in f[1], (presses, f)
    assert presses == 1, presses                                          # the page's first focusable element
    left, top, width, height = f[3:]
    assert width > 0 and height > 0 and 0 <= left < 1400 and 0 <= top < 1000, f        # shown while focused
    pg.keyboard.press("Enter")
    wait_until(lambda: focused_header(pg) == TABS[0], 10, "Enter on the skip link to focus the open tab's header")
    assert active_tab(pg) == TABS[0]
    no_traceback(pg)


def _keys_keep_focus_and_selection(pg, keys: tuple[str, ...], expected: str, hold: float = 4.0) -> None:
    """Press ``keys`` in quick succession on the focused header: the tab ``expected`` opens and its header keeps the
    focus while the tabs opened on the way are built (the focus is never on another header than the open tab's)."""
    for key in keys:
        pg.keyboard.press(key)
        time.sleep(0.15)
    wait_until(lambda: active_tab(pg) == expected and focused_header(pg) == expected, 60,
               f"{'+'.join(keys)} to open and focus {expected!r} (open: {active_tab(pg)!r}, focus: {focused_header(pg)!r})")
    end = time.monotonic() + hold
    while time.monotonic() < end:
        a, f = active_tab(pg), focused_header(pg)
        assert a == expected and f in (expected, None), (keys, a, f)
        time.sleep(0.1)
    wait_until(lambda: focused_header(pg) == expected, 20, f"the focus back on {expected!r}")


def test_keys_after_a_lazily_built_tab_keep_focus_and_selection(page_factory, app_url):
    pg = page_factory({"width": 1400, "height": 1000})
    open_dashboard(pg, app_url)                     # a new session: every tab but the first is built when first opened
    pg.get_by_text(TABS[0], exact=True).first.click()
    wait_until(lambda: focused_header(pg) == TABS[0], 10, "the first header focused")
    _keys_keep_focus_and_selection(pg, ("End",), TABS[-1])
    _keys_keep_focus_and_selection(pg, ("ArrowLeft",), TABS[-2])        # built while the focus moved on
    _keys_keep_focus_and_selection(pg, ("Home", "ArrowRight"), TABS[1])
    _keys_keep_focus_and_selection(pg, ("ArrowRight", "ArrowRight"), TABS[3])
    _keys_keep_focus_and_selection(pg, ("Home", "ArrowLeft"), TABS[-1])
    _keys_keep_focus_and_selection(pg, ("ArrowRight",), TABS[0])         # wraps round
    no_traceback(pg)


def _unnamed(pg) -> tuple[list[tuple[str, str]], dict[str, str]]:
    """The interactive nodes of Chromium's accessibility tree without a name, and the names of all of them."""
    cdp = pg.context.new_cdp_session(pg)
    try:
        nodes = cdp.send("Accessibility.getFullAXTree")["nodes"]
    finally:
        cdp.detach()
    missing, names = [], {}
    for n in nodes:
        role = n.get("role", {}).get("value")
        if role not in ROLES or n.get("ignored"):
            continue
        name = str(n.get("name", {}).get("value") or "").strip()
        if name:
            names[name] = role
        else:
            missing.append((role, n.get("backendDOMNodeId")))
    return missing, names


def test_every_control_of_the_first_page_has_a_name(page_factory, app_url):
    pg = page_factory({"width": 1400, "height": 1000})
    open_dashboard(pg, app_url)
    missing, names = wait_until(lambda: (r := _unnamed(pg)) and not r[0] and r, 20,
                                f"every control to have an accessible name (without: {_unnamed(pg)[0]})")
    assert names.get("advanced (show or hide)") == "button", sorted(names)        # the card toggles
    assert names.get("tooth: one more") == "button" and names.get("tooth: one less") == "button", sorted(names)
    assert names.get("name of condition 2") == "textbox", sorted(names)
    assert names.get("mesh damping ratio ζ") == "slider", sorted(names)
    assert names.get("Skip to the tabs") == "link"
    assert sum(r == "tab" for r in names.values()) == len(TABS)
    # a condition added later gets its names too
    pg.get_by_role("button", name="add condition").click()
    wait_until(lambda: "name of condition 5" in _unnamed(pg)[1] and not _unnamed(pg)[0], 30,
               "the new condition row's names")
    no_traceback(pg)


# a control each lazily built tab brings (the names are checked once it is on the page)
TAB_CONTROLS = {"Spectrum": ".gv-view-spectrum", "Feature ranking": ".tabulator", "Studies": ".bk-Checkbox",
                "Explore": ".gv-explore-features", "Measured record": ".gv-ensemble-files"}

DEEP_COUNT = """(sel) => { let n = 0; const walk = (root) => { n += root.querySelectorAll(sel).length;
  for (const el of root.querySelectorAll('*')) if (el.shadowRoot) walk(el.shadowRoot); }; walk(document); return n; }"""


def test_every_control_of_every_tab_has_a_name(page_factory, app_url):
    pg = page_factory({"width": 1400, "height": 1000})
    open_dashboard(pg, app_url)
    for tab, control in TAB_CONTROLS.items():
        pg.get_by_text(tab, exact=True).first.click()
        wait_until(lambda c=control: pg.evaluate(DEEP_COUNT, c) > 0, 60, f"the {tab} tab's controls")
        wait_until(lambda: not _unnamed(pg)[0], 20, f"every control of {tab} to have a name (without: {_unnamed(pg)[0]})")
    no_traceback(pg)


# --------------------------------------------------------------------------------------------------
# words: a link's refusal, the spectrum zoom's boxes
# --------------------------------------------------------------------------------------------------
def _bad_pit_link() -> str:
    """A scenario link whose condition 'early' has a pit of radius 0 on the core's tooth 3, pit 0."""
    import base64
    import json
    import zlib

    from gearviz.scenario import Scenario

    d = json.loads(Scenario().to_json())
    d["conditions"][1]["name"] = d["conditions"][1]["layout"]["name"] = "early"
    d["conditions"][1]["layout"]["teeth"]["3"][0]["radius_mm"] = 0
    return base64.urlsafe_b64encode(zlib.compress(json.dumps(d).encode())).decode().rstrip("=")


def test_a_links_refusal_and_the_spectrum_boxes_in_words(page_factory, app_url):
    pg = page_factory({"width": 1400, "height": 1000})
    pg.goto(f"{app_url}?s={_bad_pit_link()}&tab=spectrum", timeout=LOAD_TIMEOUT)
    alert = wait_until(lambda: deep_text(pg, ".gv-error"), 30, "the link's refusal")
    assert "'early', tooth 4, pit 1: radius 0 mm must be > 0" in alert, alert
    assert "tooth[" not in alert and "pit[" not in alert and "radius_mm" not in alert, alert
    status = deep_text(pg, ".gv-status")
    assert "the link could not be used" in status and "last change refused" not in status, status
    wait_until(lambda: active_tab(pg) == "Spectrum", 60, "the linked tab")
    boxes = pg.locator(".gv-view-spectrum input")
    wait_until(lambda: boxes.count() >= 2, 60, "the spectrum's boxes")
    error = pg.locator(".gv-spectrum-error")
    for i, typed, words, kept in ((0, "0", "mesh harmonic h: 0 is outside 1 … 50; kept h = 1", "1"),
                                  (1, "50", "sideband markers K: 50 is outside 1 … 10; kept K = 3", "3")):
        boxes.nth(i).fill(typed)
        boxes.nth(i).press("Enter")
        wait_until(lambda w=words: error.count() and error.first.is_visible() and w in deep_text(pg, ".gv-spectrum-error"),
                   20, f"the refusal of {typed}")
        wait_until(lambda i=i, k=kept: boxes.nth(i).input_value() == k, 20, "the box to show the value kept")
    boxes.nth(0).fill("3")
    boxes.nth(0).press("Enter")
    wait_until(lambda: not error.first.is_visible(), 20, "the refusal to go with an accepted value")
    wait_until(lambda: "h=3" in pg.evaluate("() => window.location.search"), 20, "h = 3 applied (the link follows)")
    no_traceback(pg)
