"""In process (no browser): the page's words for refusals, the pit editor's tap and "add pit", the field messages."""

from __future__ import annotations

import pytest

from gearviz.geometry import derive
from gearviz.pitting import Pit
from gearviz.scenario import Scenario
from gearviz.ui.editors.pit_editor import PitEditor, free_spot
from gearviz.ui.editors.scenario_panel import ScenarioPanel
from gearviz.ui.session.messages import field_label, humanise
from gearviz.ui.session.state import SessionState

NAMES = ["perfect", "slight", "moderate", "severe"]


@pytest.mark.parametrize("core, page", [
    ("slight.tooth[10].pit[0].radius_mm: radius 0 mm must be > 0", "'slight', tooth 11, pit 1: radius 0 mm must be > 0"),
    ("conditions[1].layout.tooth[10].pit[0].radius_mm: radius 0 mm", "'slight', tooth 11, pit 1: radius 0 mm"),
    ("moderate.tooth[0].pit[3]: overlaps pit[1] (centres 1.000 mm apart", "'moderate', tooth 1, pit 4: overlaps pit 2"),
    ("big.tooth[3]: 40 pits on one tooth", "'big', tooth 4: 40 pits on one tooth"),
    ("n_rev: 100000 is outside the allowed range [1, 16] (dashboard limit)",
     "Record length n_rev [revolutions]: 100000 is outside the allowed range [1, 16]"),
    ("labels[2]: 'x' is not a number", "damage label 3: 'x' is not a number"),
    ("conditions: need at least 3", "health conditions: need at least 3"),
])
def test_core_messages_in_the_pages_words(core, page):
    assert humanise(core, NAMES).startswith(page)


def test_labels_are_plain_words_with_symbol_and_unit():
    assert field_label("module_mm") == "Module m [mm]" and field_label("Z1") == "Teeth on the pinion Z1"
    panel = ScenarioPanel(SessionState(scenario=Scenario()))
    for name, w in panel.widgets.items():
        assert "_" not in w.name.split("[")[0] or name in ("n_rev", "f_load"), (name, w.name)   # symbols may have _
        if name in panel._pair_w or name in panel._dyn_w:
            assert f"Code name: {name}" in w.description


def test_add_pit_goes_mid_face_on_the_pitch_line_then_the_nearest_free_spot():
    geo = derive()
    L, pitch = geo.L * 1e3, geo.pinion.pitch_height * 1e3
    assert free_spot((), pitch, L) == (pytest.approx(pitch), pytest.approx(L / 2))
    u, z = free_spot((Pit(u_mm=pitch, z_mm=L / 2),), pitch, L)
    assert u == pytest.approx(pitch) and abs(z - L / 2) == pytest.approx(2.0, abs=0.25)   # beside it


def test_a_tap_adds_a_default_pit_there_and_a_tap_off_the_flank_is_refused():
    state = SessionState(scenario=Scenario())
    pits = PitEditor(state)
    pits.__panel__()
    pits.condition, pits.tooth = "slight", 10
    geo = derive()
    base = geo.pinion.base_height * 1e3
    src = pits._sources["flank"]
    src.data = {"z_mm": [12.3], "u_mm": [4.6], "radius_mm": [0.0], "depth_mm": [0.0]}   # Bokeh ≤ 3.8 padded with 0
    assert state.scenario.conditions[1].layout.teeth[10] == (Pit(u_mm=4.6, z_mm=12.3, radius_mm=1.0, depth_mm=1.0),)
    src.data = {"z_mm": [12.3, 0.2], "u_mm": [4.6, 4.0], "radius_mm": [1.0, 1.0], "depth_mm": [1.0, 1.0]}
    assert state.scenario.conditions[1].layout.teeth[10][1].z_mm == pytest.approx(1.0)   # nudged onto the face
    good = state.scenario
    now = {c: list(v) for c, v in src.data.items()}                                        # as drawn: z = 1.0
    assert now["z_mm"] == [12.3, pytest.approx(1.0)]
    src.data = {"z_mm": [*now["z_mm"], 20.0], "u_mm": [*now["u_mm"], base / 2], "radius_mm": [1.0] * 3,
                "depth_mm": [1.0] * 3}
    assert state.scenario is good and "root–base block" in pits._alert.object and "tooth[" not in pits._alert.object
    assert len(pits._sources["flank"].data["u_mm"]) == 2                                  # drawn back


def test_a_refusal_is_placed_under_its_field_and_goes_with_the_next_accepted_change():
    state = SessionState(scenario=Scenario())
    panel = ScenarioPanel(state)
    column = panel.__panel__()
    z1 = panel.widgets["Z1"]
    z1.value = "abc"
    objs = list(column.objects)
    k = next(i for i, o in enumerate(objs) if o is z1)
    assert objs[k + 1] is panel._field_msg.text and "Teeth on the pinion Z1" in panel._field_msg.text.value
    assert "whole number in [8, 200]" in panel._field_msg.text.value and z1.value == "19"
    panel.widgets["zeta"].value = "0.09"
    assert state.scenario.zeta == 0.09 and all(o is not panel._field_msg.text for o in column.objects)
    assert not panel._alert.visible
