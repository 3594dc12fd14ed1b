"""Layout and navigation in a real browser: narrow screens, the tab headers by keyboard, "top features now",
undo/redo, the propagation player and the view carried by the link.

Read back from the page: Bokeh's data sources (``strip:source``: ``sel`` marks the pit editor's tooth), the DOM
(shadow roots included) and the address bar. ``screenshot_900px.png`` and ``screenshot_800px_sidebar.png`` (the
images of docs/) are written to the test output directory.
"""

from __future__ import annotations

import urllib.parse

import pytest
from helpers import (
    LOAD_TIMEOUT,
    cds,
    click_tab,
    compat_off,
    deep_text,
    needs_page_script,
    no_traceback,
    open_dashboard,
    output,
    set_input,
    settle,
    wait_until,
)

pytestmark = pytest.mark.ui

TABS = ("Teeth → stiffness → vibration", "Spectrum", "Feature ranking", "Studies", "Explore", "Measured record")

# geometry of the main area and its widest descendant (shadow roots included)
MAIN_BOX = """() => { const m = document.getElementById('main'); const s = document.getElementById('sidebar');
  const r = m.getBoundingClientRect(); let widest = 0, what = '';
  const host = (el) => { const h = el.getRootNode().host; return h ? String(h.className).slice(0, 60) : ''; };
  const walk = (root) => { for (const el of root.querySelectorAll('canvas, input, button, select, .bk-tab')) {
      const b = el.getBoundingClientRect();
      if (b.width > 0 && b.height > 0 && b.right - r.right > widest) { widest = b.right - r.right; what = host(el); } }
    for (const el of root.querySelectorAll('*')) if (el.shadowRoot) walk(el.shadowRoot); };
  walk(m);
  let wide = ''; const scan = (root) => { for (const el of root.querySelectorAll('*')) {
      if (el.scrollWidth > m.clientWidth + 1 && !wide) wide = String(el.className).slice(0, 60) + ' in ' + host(el);
      if (el.shadowRoot) scan(el.shadowRoot); } };
  if (m.scrollWidth > m.clientWidth + 1) scan(m);
  return {main: r.width, left: r.left, scroll: m.scrollWidth, client: m.clientWidth,
          sidebar: s ? s.getBoundingClientRect().width : 0, hidden: s ? s.classList.contains('hidden') : null,
          overflow: widest, what: what, wide: wide}; }"""

# the element that has the keyboard focus, through shadow roots
FOCUSED = """() => { let a = document.activeElement; while (a && a.shadowRoot && a.shadowRoot.activeElement)
  a = a.shadowRoot.activeElement; return a ? [a.className || '', (a.textContent || '').trim().slice(0, 60)] : null; }"""

ACTIVE_TAB = """() => { const find = (root) => { const e = root.querySelector('.bk-tab.bk-active'); if (e) return e;
    for (const el of root.querySelectorAll('*')) if (el.shadowRoot) { const r = find(el.shadowRoot); if (r) return r; }
    return null; }; const e = find(document); return e ? e.textContent.trim() : null; }"""


def active_tab(pg) -> str | None:
    return pg.evaluate(ACTIVE_TAB)


def query(pg) -> dict[str, str]:
    """The address bar's query now (page.url only sees updates between Playwright calls)."""
    q = urllib.parse.parse_qs(pg.evaluate("() => window.location.search").lstrip("?"), keep_blank_values=True)
    return {k: v[0] for k, v in q.items()}


CONDITION_NAMES = """() => { const out = {}; const walk = (root) => { for (const el of root.querySelectorAll('*')) {
    const m = String(el.className).match(/gv-cond-name-(\\d+)/);
    const box = m && el.shadowRoot && el.shadowRoot.querySelector('input');
    if (box && el.isConnected && el.getBoundingClientRect().width > 0) out[m[1]] = box.value;
    if (el.shadowRoot) walk(el.shadowRoot); } }; walk(document);
  return Object.keys(out).sort((a, b) => a - b).map((k) => out[k]); }"""


def condition_names(pg) -> list[str]:
    """The names in the sidebar's condition rows, in order."""
    return pg.evaluate(CONDITION_NAMES)


def check_layout(pg, width: int, settle: float = 15.0) -> dict:
    """The main area is wide enough (or the sidebar collapsed) and nothing sticks out of it (given ``settle``
    seconds for the page to finish laying out)."""
    def fits():
        b = pg.evaluate(MAIN_BOX)
        return b if b["scroll"] <= b["client"] + 1 and b["overflow"] <= 1 else None
    try:
        wait_until(fits, settle, "the layout to settle")
    except AssertionError:
        pass
    box = pg.evaluate(MAIN_BOX)
    assert box["main"] >= 560 or box["hidden"], (width, box)
    assert box["scroll"] <= box["client"] + 1, f"horizontal overflow of the main area at {width} px: {box}"
    assert box["overflow"] <= 1, f"something sticks out of the main area at {width} px: {box}"
    return box


# every tab fits the main area (rows of fixed-width widgets are FlexBoxes that wrap)
FITS = tuple(TABS)


def visit_every_tab(pg, width: int) -> None:
    for name in (*TABS[1:], TABS[0]):
        click_tab(pg, name)
        wait_until(lambda n=name: active_tab(pg) == n, 30, f"tab {name} at {width} px")
        if name in FITS:
            check_layout(pg, width)


# --------------------------------------------------------------------------------------------------
# narrow screens
# --------------------------------------------------------------------------------------------------
@pytest.mark.screenshots
def test_layout_at_900_1000_1400_px(page_factory, app_url):
    pg = page_factory({"width": 900, "height": 900})
    open_dashboard(pg, app_url)
    box = check_layout(pg, 900)
    assert not box["hidden"] and box["sidebar"] <= 320, box          # narrower sidebar beside the plots
    settle(pg)
    pg.screenshot(path=str(output("screenshot_900px.png")))
    visit_every_tab(pg, 900)
    for width in (1000, 1400):
        pg.set_viewport_size({"width": width, "height": 900})
        settle(pg)
        box = check_layout(pg, width)
        assert box["main"] >= (680 if width == 1000 else 1000), box
    no_traceback(pg)


@pytest.mark.screenshots
@needs_page_script
def test_layout_at_800_px_sidebar_collapsed_and_openable(page_factory, app_url):
    pg = page_factory({"width": 800, "height": 900})
    open_dashboard(pg, app_url)
    box = check_layout(pg, 800)
    assert box["hidden"] and box["main"] >= 760, box                  # collapsed: the plots get the whole width
    visit_every_tab(pg, 800)
    pg.locator("#sidebar-button").click()
    wait_until(lambda: pg.evaluate(MAIN_BOX)["sidebar"] >= 280, 10, "the sidebar to open")
    assert pg.locator(".gv-zeta input").first.is_visible()
    assert pg.evaluate(MAIN_BOX)["main"] >= 760                      # over the main area, which keeps its width
    settle(pg)
    pg.screenshot(path=str(output("screenshot_800px_sidebar.png")))
    pg.locator("#sidebar-button").click()
    wait_until(lambda: pg.evaluate(MAIN_BOX)["hidden"], 10, "the sidebar to close")
    no_traceback(pg)


# --------------------------------------------------------------------------------------------------
# one session for keyboard, top features, undo/redo and the player
# --------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def nav(page_factory, app_url):
    pg = page_factory({"width": 1400, "height": 1000})
    open_dashboard(pg, app_url)
    return pg


@needs_page_script
def test_tab_headers_by_keyboard(nav):
    pg = nav
    pg.locator(".gv-status").first.click()           # start the Tab walk from the header, as a user would
    for _ in range(400):
        pg.keyboard.press("Tab")
        f = pg.evaluate(FOCUSED)
        if f and "bk-tab" in f[0] and f[1] == "Spectrum":
            break
    else:
        raise AssertionError("Tab never reached the Spectrum header")
    assert active_tab(pg) == TABS[0]
    pg.keyboard.press("Enter")
    wait_until(lambda: active_tab(pg) == "Spectrum", 20, "Enter to open the Spectrum tab")
    wait_until(lambda: cds(pg, "zoom:perfect:source") or "Spectrum" in deep_text(pg, ".gv-view-spectrum"), 60,
               "the spectrum view")
    wait_until(lambda: (f := pg.evaluate(FOCUSED)) and f[1] == "Spectrum", 20, "the focus to stay on the header")
    pg.keyboard.press("ArrowRight")
    wait_until(lambda: active_tab(pg) == "Feature ranking", 20, "→ to open the next tab")
    assert "Feature ranking" in pg.evaluate(FOCUSED)[1]
    pg.keyboard.press("Home")
    wait_until(lambda: active_tab(pg) == TABS[0], 20, "Home to open the first tab")
    pg.keyboard.press("ArrowLeft")
    wait_until(lambda: active_tab(pg) == TABS[-1], 20, "← from the first to wrap to the last tab")
    pg.keyboard.press("Home")
    wait_until(lambda: active_tab(pg) == TABS[0], 20, "back on the first tab")
    no_traceback(pg)


def _top_rows(pg) -> list[list[str]]:
    """The rows of the "top features now" canvas under its header, as the cells' texts left to right."""
    d = cds(pg, "top:source")
    if not d or not d.get("text"):
        return []
    rows: dict[float, list[tuple[float, str]]] = {}
    for x, y, t in zip(d["x"], d["y"], d["text"], strict=True):
        rows.setdefault(y, []).append((x, t))
    return [[t for _, t in sorted(cells)] for y, cells in sorted(rows.items(), reverse=True)][1:]


def test_top_features_follow_a_pit_edit(nav):
    pg = nav
    rows = wait_until(lambda: _top_rows(pg), 60, "the top features list")
    features = [r[1] for r in rows if len(r) == 4]
    assert len(features) == 5 and all(f.split("-")[0] in ("RAW", "RES", "DIFF", "FSB") for f in features), rows
    assert [r[0] for r in rows[:5]] == ["1", "2", "3", "4", "5"], rows
    before = rows
    pg.locator(".gv-pit-condition select").select_option("slight")
    set_input(pg, ".gv-pit-tooth", "9")                                  # the page counts teeth from 1
    wait_until(lambda: cds(pg, "strip:source")["sel"][8] == 1, 20, "tooth 9 picked")
    pg.locator(".gv-pit-add button").click()
    wait_until(lambda: _top_rows(pg) != before, 30, "the list to follow the pit edit")
    after = " ".join(r[3] for r in _top_rows(pg) if len(r) == 4)
    assert any(m in after for m in ("↑", "↓", "new", "+0.", "-0.")), after      # a change marker
    assert pg.locator(".gv-top-features").count() >= 1                    # the canvas is on the page
    no_traceback(pg)


def test_undo_brings_back_a_removed_condition(nav):
    pg = nav
    names = condition_names(pg)
    assert names == ["perfect", "slight", "moderate", "severe"], names
    redo_btn, undo_btn = pg.locator(".gv-redo button").first, pg.locator(".gv-undo button").first
    assert undo_btn.is_enabled() and not redo_btn.is_enabled()         # the pit of the test before is undoable
    pg.locator(".gv-cond-remove-1 button").first.click()
    wait_until(lambda: condition_names(pg) == ["perfect", "moderate", "severe"], 30, "slight removed")
    wait_until(lambda: cds(pg, "kt:moderate:source") and "3 conditions" in deep_text(pg, ".gv-status"), 30, "3 shown")
    undo_btn.click()
    wait_until(lambda: condition_names(pg) == names, 30, "undo to bring 'slight' back")
    wait_until(lambda: "4 conditions" in deep_text(pg, ".gv-status"), 30, "the result of the undone scenario")
    wait_until(lambda: redo_btn.is_enabled(), 10, "redo enabled")
    redo_btn.click()
    wait_until(lambda: condition_names(pg) == ["perfect", "moderate", "severe"], 30, "redo to remove it again")
    if not compat_off("page_script"):       # the shortcuts come with the page script
        # Ctrl+Z from the page (not from a text box) is undo
        pg.locator(".gv-status").first.click()
        pg.keyboard.press("Control+z")
        wait_until(lambda: condition_names(pg) == names, 30, "Ctrl+Z to undo")
        # the browser knows there is something to redo once the server has enabled the button (a key pressed before
        # that finds nothing to redo, as the button itself would)
        wait_until(lambda: redo_btn.is_enabled(), 10, "redo enabled after Ctrl+Z")
        pg.keyboard.press("Control+Shift+z")
        wait_until(lambda: condition_names(pg) == ["perfect", "moderate", "severe"], 30, "Ctrl+Shift+Z to redo")
    undo_btn.click()
    wait_until(lambda: condition_names(pg) == names and redo_btn.is_enabled(), 30, "back to four conditions")
    no_traceback(pg)


def test_player_steps_through_the_conditions(nav):
    pg = nav
    wait_until(lambda: condition_names(pg) == ["perfect", "slight", "moderate", "severe"], 30, "four conditions")
    player = pg.locator(".gv-player")
    wait_until(lambda: player.locator("button.next").count() >= 1, 60, "the player's buttons")
    seen = []
    for _ in range(4):           # first → next × 4: perfect, slight, moderate, severe
        player.locator("button.next").first.click()
        prev = seen[-1] if seen else ""
        focus = wait_until(lambda p=prev: (f := query(pg).get("focus")) and f != p and f, 20, "the URL to carry the focus")
        seen.append(focus)
        wait_until(lambda c=focus: pg.locator(".gv-pit-condition select").first.input_value() == c, 20,
                   "the pit editor's condition to follow the player")
    assert seen == ["perfect", "slight", "moderate", "severe"], seen
    player.locator("button.first").first.click()          # the first stop: all conditions alike
    wait_until(lambda: query(pg).get("focus") == "", 20, "focus '' for 'all'")
    no_traceback(pg)


# --------------------------------------------------------------------------------------------------
# the link carries the view
# --------------------------------------------------------------------------------------------------
def test_link_opens_the_view_and_follows_it(page_factory, app_url):
    pg = page_factory({"width": 1400, "height": 1000})
    pg.goto(f"{app_url}?tab=Spectrum&signal=res&h=2&unit=order&cond=slight&tooth=4&diff=1", timeout=LOAD_TIMEOUT)
    wait_until(lambda: active_tab(pg) == "Spectrum", 60, "the linked tab")
    wait_until(lambda: pg.locator(".gv-view-spectrum input").count() >= 2, 60, "the spectrum view")
    assert "2" in [pg.locator(".gv-view-spectrum input").nth(i).input_value()
                   for i in range(pg.locator(".gv-view-spectrum input").count())]
    active = pg.locator(".gv-view-spectrum .bk-btn.bk-active")
    assert any("order" in active.nth(i).inner_text() for i in range(active.count())), "shaft orders selected"
    assert "RES" in [b.inner_text().strip() for b in pg.locator(".bk-btn.bk-active").all()], "signal RES shown"
    click_tab(pg, TABS[0])
    wait_until(lambda: (d := cds(pg, "strip:source")) and d["sel"][3] == 1, 60, "tooth 4 (1-based) picked")
    assert pg.locator(".gv-pit-condition select").first.input_value() == "slight"
    wait_until(lambda: (d := cds(pg, "dkt:severe:source")) and min(d["k_t"]) < 0, 60, "the difference view (diff=1)")
    # change something: the URL follows
    click_tab(pg, "Feature ranking")
    wait_until(lambda: query(pg).get("tab") == "ranking", 20, "tab in the URL")
    q = query(pg)
    assert (q["signal"], q["cond"], q["tooth"], q["h"], q["unit"], q["diff"]) == ("res", "slight", "4", "2", "order", "1"), q
    no_traceback(pg)


def test_bad_link_values_are_ignored_with_a_message(page_factory, app_url):
    pg = page_factory({"width": 1400, "height": 1000})
    open_dashboard(pg, f"{app_url}?tab=99&signal=xyz&tooth=-4&h=0&focus=nowhere&diff=maybe")
    msg = wait_until(lambda: deep_text(pg, ".gv-link-view"), 30, "the message about the link")
    for part in ("tab=99", "signal=xyz", "tooth=-4", "h=0", "focus=nowhere", "diff=maybe"):
        assert part in msg, msg
    assert "1 to 19" in msg and "teeth, spectrum" in msg, msg
    assert active_tab(pg) == TABS[0]
    wait_until(lambda: query(pg).get("tab") == "teeth" and query(pg).get("signal") == "raw", 20,
               "the URL to hold valid values")
    no_traceback(pg)
