"""The pinion's tooth count changes in the browser: presets are rebuilt for the new Z1 (same damage story), a custom
layout keeps its pits, and a change that would drop pitted teeth is refused naming them."""

from __future__ import annotations

import pytest
from helpers import cds, deep_text, no_traceback, open_dashboard, set_input, wait_until

pytestmark = pytest.mark.ui


def _boxes(pg) -> int:
    return len((cds(pg, "strip:source") or {}).get("sel", []))


def test_z1_changes_and_the_strip_follows(page, app_url):
    open_dashboard(page, app_url)
    assert _boxes(page) == 19
    set_input(page, ".gv-field-Z1", "25")
    wait_until(lambda: _boxes(page) == 25, 60, "25 boxes in the tooth strip")
    assert "refused" not in deep_text(page, ".gv-view-scenario")
    wait_until(lambda: max(cds(page, "wave:severe:source")["tooth"]) == 25, 60, "the waveform over 25 teeth")
    # a pit on tooth 25 of the healthy condition, added in the editor
    page.locator(".gv-pit-condition select").select_option("perfect")
    set_input(page, ".gv-pit-tooth", "25")
    wait_until(lambda: cds(page, "strip:source")["sel"][24] == 1, 20, "tooth 25 selected")
    page.locator(".gv-pit-add button").first.click()
    wait_until(lambda: len(cds(page, "flank:source")["u_mm"]) == 1, 30, "the pit added on tooth 25")
    # fewer teeth would lose it: refused, naming the tooth and the way out; the 25-tooth result stays
    set_input(page, ".gv-field-Z1", "20")
    wait_until(lambda: "tooth 25" in deep_text(page, ".gv-view-scenario"), 30, "the refusal naming tooth 25")
    text = deep_text(page, ".gv-view-scenario")
    assert "'perfect'" in text and "remove those pits" in text, text
    assert _boxes(page) == 25
    # removing the pit makes the change possible; the presets follow
    page.locator(".gv-pit-clear button").first.click()
    wait_until(lambda: len(cds(page, "flank:source")["u_mm"]) == 0, 30, "the pit removed")
    set_input(page, ".gv-field-Z1", "20")
    wait_until(lambda: _boxes(page) == 20, 60, "20 boxes in the tooth strip")
    page.locator(".gv-pit-condition select").select_option("severe")
    wait_until(lambda: sum(1 for v in cds(page, "strip:source")["pitted"] if v > 0) >= 3, 30,
               "the severe preset rebuilt on the 20-tooth pinion")
    no_traceback(page)
