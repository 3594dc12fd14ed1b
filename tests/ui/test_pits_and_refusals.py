"""The pit editor's tap and the refusals in place, in a real browser (Debian's Chromium, ``panel serve app.py``).

One page, in order: a real mouse tap on the flank adds one pit there (and k_t changes), a tap on the root block
is refused with where pits may go; the page counts teeth and pits from 1; a refused pit names its condition and
1-based numbers; a refused sidebar value is explained right under its field (and cleared by the next accepted
change), typed letters in a number field too; labels are plain words; the ✕ buttons are named.
"""

from __future__ import annotations

import pytest
from helpers import (
    cds,
    changed,
    click_tab,
    deep_text,
    no_traceback,
    open_dashboard,
    open_pit_table,
    output,
    set_input,
    settle,
    wait_until,
)

from gearviz.geometry import derive

pytestmark = pytest.mark.ui

# page coordinates of data point (x, y) of the figure whose title starts with `prefix` (Bokeh's own scales)
DATA_TO_PAGE = """([prefix, x, y]) => { let out = null; const walk = (v) => { if (!v) return;
    if (v.model && v.model.type === 'Figure' && v.model.title && v.model.title.text.startsWith(prefix)) {
      const r = v.el.getBoundingClientRect();
      out = [r.left + v.frame.x_scale.compute(x), r.top + v.frame.y_scale.compute(y),
             v.frame.bbox.left, v.frame.bbox.right, v.frame.bbox.top, v.frame.bbox.bottom]; }
    for (const c of (v.child_views || [])) walk(c); };
  (Bokeh.index.values ? [...Bokeh.index.values()] : Object.values(Bokeh.index)).forEach(walk); return out; }"""

BOX = """(sel) => { const find = (root) => { const e = root.querySelector(sel); if (e) return e;
    for (const el of root.querySelectorAll('*')) if (el.shadowRoot) { const r = find(el.shadowRoot); if (r) return r; }
    return null; };
  const e = find(document); if (!e) return null; const r = e.getBoundingClientRect();
  return [r.left, r.top, r.width, r.height]; }"""


def tap_flank(pg, z_mm: float, u_mm: float) -> None:
    """A real mouse click on the flank drawing at (z, u) [mm]."""
    x, y, *_ = pg.evaluate(DATA_TO_PAGE, ["'", z_mm, u_mm])
    pg.mouse.click(x, y)


def box(pg, selector: str) -> list[float] | None:
    return pg.evaluate(BOX, selector)


@pytest.fixture(scope="module")
def pg(page_factory, app_url):
    page = page_factory({"width": 1400, "height": 1000})
    open_dashboard(page, app_url)
    return page


def test_01_a_tap_on_the_flank_adds_one_pit_where_tapped_and_off_the_flank_is_refused(pg):
    geo = derive()
    base, pitch, L = geo.pinion.base_height * 1e3, geo.pinion.pitch_height * 1e3, geo.L * 1e3
    pg.locator(".gv-pit-condition select").select_option("slight")
    wait_until(lambda: "slight: " in deep_text(pg, ".gv-view-pits"), 20, "'slight' picked")
    set_input(pg, ".gv-pit-tooth", "11")                           # the page's tooth 11 = the core's tooth 10
    wait_until(lambda: cds(pg, "strip:source")["sel"][10] == 1, 20, "tooth 11 selected")
    wait_until(lambda: "tooth 11:" in " ".join(_titles(pg)), 20, "the flank title to name tooth 11")
    assert cds(pg, "flank:source")["u_mm"] == []
    kt = cds(pg, "kt:slight:source")["k_t"]
    z0, u0 = 0.3 * L, pitch + 0.4
    pg.locator(".gv-view-pits").first.scroll_into_view_if_needed()
    tap_flank(pg, z0, u0)
    wait_until(lambda: len(cds(pg, "flank:source")["u_mm"]) == 1, 30, "the tapped pit")
    wait_until(lambda: changed(cds(pg, "kt:slight:source")["k_t"], kt), 30, "k_t of 'slight' to follow the new pit")
    f = cds(pg, "flank:source")
    assert len(f["u_mm"]) == 1, f
    assert abs(f["z_mm"][0] - z0) < 0.3 and abs(f["u_mm"][0] - u0) < 0.3, (f, z0, u0)
    assert f["radius_mm"] == [1.0] and f["depth_mm"] == [1.0]
    open_pit_table(pg)
    wait_until(lambda: pg.locator(".gv-pit-table .tabulator-row").count() == 1, 20, "one row in the pit table")
    assert not deep_text(pg, ".gv-pit-error").strip() or not pg.locator(".gv-pit-error").first.is_visible()
    settle(pg)
    pg.locator(".gv-view-pits").first.screenshot(path=str(output("pits_tap.png")))
    # a tap on the root–base block: refused, naming where pits may go; nothing else changes
    kt1 = cds(pg, "kt:slight:source")["k_t"]
    tap_flank(pg, 0.6 * L, base / 2)
    wait_until(lambda: "root–base block" in deep_text(pg, ".gv-pit-error"), 20, "the refusal of a tap on the root")
    msg = deep_text(pg, ".gv-pit-error")
    assert "pits go on the involute flank" in msg and f"{base:.2f}–" in msg, msg
    wait_until(lambda: len(cds(pg, "flank:source")["u_mm"]) == 1, 10, "the flank to show the one pit again")
    assert cds(pg, "flank:source") == f and cds(pg, "kt:slight:source")["k_t"] == kt1
    pg.locator(".gv-view-pits").first.screenshot(path=str(output("pits_tap_refused.png")))
    no_traceback(pg)


def _titles(pg) -> list[str]:
    return pg.evaluate("""() => { const out = []; const walk = (v) => { if (!v) return;
        if (v.model && v.model.type === 'Figure' && v.model.title) out.push(v.model.title.text);
        for (const c of (v.child_views || [])) walk(c); };
      (Bokeh.index.values ? [...Bokeh.index.values()] : Object.values(Bokeh.index)).forEach(walk); return out; }""")


def test_02_the_page_counts_teeth_and_pits_from_one(pg):
    strip = cds(pg, "strip:source")
    assert strip["label"] == [str(k) for k in range(1, 20)] and strip["tooth"] == list(range(1, 20))
    assert pg.locator(".gv-pit-tooth input").first.input_value() == "11"
    assert cds(pg, "kt:perfect:source")["teeth"][0] == "1 + 19"     # at 0°: tooth 1 has just entered, 19 leaves
    wave = cds(pg, "wave:perfect:source")["tooth"]
    assert min(wave) == 1 and max(wave) == 19
    options = pg.locator(".gv-pit-copy select option").all_inner_texts()
    assert "tooth 1" in options and "tooth 19" in options and "tooth 11" not in options and "tooth 0" not in options
    assert "most pitted tooth 4 " in deep_text(pg, ".gv-view-pits")   # the presets' most damaged tooth, n = 3 in the core
    # a refused pit names the condition and the 1-based tooth and pit
    open_pit_table(pg)
    cell = pg.locator(".gv-pit-table .tabulator-row").first.locator(".tabulator-cell[tabulator-field='radius_mm']")
    msg = _refused_radius(pg, cell, "9", "pit 1:")
    assert "'slight', tooth 11, pit 1:" in msg and "tooth[" not in msg, msg
    # an absurd radius (1e308) is refused naming the radius, never an internal error
    msg = _refused_radius(pg, cell, "1e308", "1e+308 mm")
    assert "'slight', tooth 11, pit 1: radius 1e+308 mm does not fit on the flank" in msg and "internal" not in msg, msg
    no_traceback(pg)


def _refused_radius(pg, cell, text: str, expect: str) -> str:
    """Type ``text`` as the radius in ``cell`` of the pit table; the refusal's text (once it holds ``expect``), after
    the table has gone back to the accepted 1 mm."""
    cell.click()
    editor = pg.locator(".gv-pit-table .tabulator-cell[tabulator-field='radius_mm'] input").first
    editor.fill(text)
    editor.press("Enter")
    wait_until(lambda: expect in deep_text(pg, ".gv-pit-error"), 20, f"the refusal of a {text} mm pit")
    msg = deep_text(pg, ".gv-pit-error")
    wait_until(lambda: cell.inner_text().strip() == "1.000", 10, "the table to show the accepted radius")
    return msg


def _near(pg, msg_sel: str, field_sel: str, limit: float = 150.0) -> None:
    """The message ``msg_sel`` ends up within ``limit`` px of the field ``field_sel`` and inside the viewport (the
    browser may show the new text a moment before it has laid the message out at its new place: wait up to 10 s)."""
    def gap() -> float | None:
        m, f = box(pg, msg_sel), box(pg, field_sel)
        if not (m and f):
            return None
        return max(m[1] - (f[1] + f[3]), f[1] - (m[1] + m[3]), 0.0)
    try:
        wait_until(lambda: (g := gap()) is not None and g < limit, 10, f"the message to sit by {field_sel}")
    except AssertionError:
        raise AssertionError((box(pg, msg_sel), box(pg, field_sel), gap())) from None
    m = box(pg, msg_sel)
    height = pg.evaluate("() => window.innerHeight")
    assert 0 <= m[1] and m[1] + m[3] <= height, (m, height)   # within the viewport


def typed(pg, css: str, text: str) -> None:
    """Type into a field the way a user does: with the field in the middle of the screen, not at its edge."""
    pg.locator(css).first.evaluate("(e) => e.scrollIntoView({block: 'center'})")
    set_input(pg, css, text)


def test_03_a_refused_value_is_explained_under_its_field_and_cleared_by_the_next_accepted_change(pg):
    pg.get_by_text("advanced", exact=True).first.click()
    pg.locator(".gv-field-n_rev input").first.wait_for(timeout=10_000)
    typed(pg, ".gv-field-n_rev", "100000")
    wait_until(lambda: "[1, 16]" in deep_text(pg, ".gv-field-error"), 20, "the message under n_rev")
    msg = deep_text(pg, ".gv-field-error")
    assert "Record length n_rev" in msg and "dashboard limit" in msg, msg
    wait_until(lambda: pg.locator(".gv-field-n_rev input").first.input_value() == "4", 10, "n_rev back to 4")
    _near(pg, ".gv-field-error", ".gv-field-n_rev")
    assert "Change refused" in deep_text(pg, ".gv-scenario-error")    # and a one-line summary at the top
    pg.locator(".gv-view-scenario").first.screenshot(path=str(output("field_error.png")))
    # the next accepted change clears both
    set_input(pg, ".gv-zeta", "0.08")
    wait_until(lambda: "ζ = 0.08" in deep_text(pg, ".gv-status"), 30, "ζ = 0.08 to be accepted")
    wait_until(lambda: box(pg, ".gv-field-error") is None, 10, "the field message to go")
    assert not pg.locator(".gv-scenario-error").first.is_visible()
    # letters typed into a number field: a message too (a number box would drop them silently)
    typed(pg, ".gv-field-Z1", "abc")
    wait_until(lambda: "not a number" in deep_text(pg, ".gv-field-error"), 20, "the message under Z1")
    msg = deep_text(pg, ".gv-field-error")
    assert "Teeth on the pinion Z1" in msg and "whole number in [8, 200]" in msg, msg
    wait_until(lambda: pg.locator(".gv-field-Z1 input").first.input_value() == "19", 10, "Z1 back to 19")
    _near(pg, ".gv-field-error", ".gv-field-Z1")
    typed(pg, ".gv-zeta", "abc")
    wait_until(lambda: "mesh damping ratio ζ" in deep_text(pg, ".gv-field-error"), 20, "the message under ζ")
    _near(pg, ".gv-field-error", ".gv-zeta")
    wait_until(lambda: pg.locator(".gv-zeta input").first.input_value() == "0.08", 10, "ζ back to 0.08")
    no_traceback(pg)


def test_04_labels_are_plain_words_and_the_remove_buttons_are_named(pg):
    label = pg.locator(".gv-field-module_mm label").first.inner_text()
    assert label.strip().startswith("Module m [mm]") and "module_mm" not in label, label
    assert pg.locator(".gv-field-Z1 label").first.inner_text().strip().startswith("Teeth on the pinion Z1")
    remove = pg.get_by_role("button", name="remove condition 'severe'")
    assert remove.count() == 1
    pg.locator(".gv-conditions").first.scroll_into_view_if_needed()
    pg.locator(".gv-conditions").first.screenshot(path=str(output("conditions.png")))
    assert "remove condition 'severe'" in (pg.locator(".gv-cond-remove-3").first.get_attribute("title") or "")
    remove.click()
    wait_until(lambda: "3 conditions" in deep_text(pg, ".gv-status"), 30, "'severe' removed")
    assert pg.get_by_role("button", name="remove condition 'severe'").count() == 0
    click_tab(pg, "Teeth → stiffness → vibration")
    no_traceback(pg)
