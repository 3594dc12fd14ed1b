"""The scenario panel in process (no browser): damage labels typed in the advanced section."""

from __future__ import annotations

import numpy as np
import pytest

from gearviz.scenario import Scenario
from gearviz.ui.editors.scenario_panel import ScenarioPanel
from gearviz.ui.session.state import SessionState


def test_labels_typed_replace_the_pitted_area_labels_and_change_the_ranking():
    state = SessionState(scenario=Scenario())
    panel = ScenarioPanel(state)
    area = state.result.labels.copy()
    assert panel._labels.value == "" and area[0] == 0 and np.all(np.diff(area) > 0)
    before = {r.feature: r.pcc for r in state.result.ranking}
    panel._labels.value = "0, 1, 2, 3"
    assert state.error == ""
    np.testing.assert_array_equal(state.result.labels, [0, 1, 2, 3])
    assert [c.label for c in state.scenario.conditions] == [0, 1, 2, 3]
    after = {r.feature: r.pcc for r in state.result.ranking}
    assert any(after[f] != pytest.approx(before[f], abs=1e-9) for f in before if before[f] is not None)
    assert "label 3" in panel._tags[3].value
    panel._labels.value = ""                        # back to the pitted-area labels
    np.testing.assert_allclose(state.result.labels, area)


@pytest.mark.parametrize("text, message, shown", [  # the core's field path, the page's words (1-based numbers)
    ("0, 1", "one number per condition (4", "one number per condition (4"),
    ("1, 1, 1, 1", "all labels are equal", "all labels are equal"),
    ("0, 1, x, 3", "labels[2]", "damage label 3: 'x' is not a number")])
def test_bad_labels_are_refused_with_the_reason_and_the_box_shows_the_accepted_ones(text, message, shown):
    state = SessionState(scenario=Scenario())
    panel = ScenarioPanel(state)
    good = state.scenario
    panel._labels.value = text
    assert message in state.error and state.scenario is good
    assert panel._alert.visible and shown in panel._alert.object
    assert panel._labels.value == ""


ODD_TEXT = ["", " ", "abc", "nan", "inf", "-inf", "1e308", "-1e308", "0", "-0", "1,5", "١٢", "1e-320", "5e-324", "None"]
ODD_INT = [0, -1, 10**9, -(10**9)]


def test_every_scenario_field_takes_any_text_without_an_escaping_error():
    """Each text field of the sidebar, fed odd text: accepted (a valid scenario) or refused with a message naming
    the field; never an exception out of the widget callback, and the state always holds a valid result."""
    state = SessionState(scenario=Scenario())
    panel = ScenarioPanel(state)
    boxes = {**{n: w for n, w in panel.widgets.items() if hasattr(w, "value_input") or isinstance(w.value, str)},
             "labels": panel._labels, "n_harmonics": panel._n_harm, "flank_area_mm2": panel._flank}
    for name, box in boxes.items():
        if not isinstance(box.value, str):
            continue
        for text in ODD_TEXT:
            before = state.scenario
            box.value = text
            assert state.result is not None and state.result.scenario == state.scenario
            assert "internal error" not in state.error, (name, text, state.error)   # a reason, naming the field
            if state.scenario is before and state.error:
                assert panel._alert.visible, (name, text)
            if state.scenario != Scenario():
                state.submit(Scenario())                       # back to the default for the next value
            panel._alert.visible = False
            state.error = ""


def test_every_integer_field_takes_any_number_without_an_escaping_error():
    state = SessionState(scenario=Scenario())
    panel = ScenarioPanel(state)
    # integer fields are text boxes (a number box would drop typed letters without a word)
    ints = {n: w for n, w in panel.widgets.items() if isinstance(w.value, str) and w.value.isdigit()}
    assert {"Z1", "Z2", "seeds", "n_rev"} <= set(ints)
    for name, box in ints.items():
        for v in ODD_INT:
            box.value = str(v)
            assert state.result is not None and state.result.scenario == state.scenario, (name, v)
            assert state.scenario == Scenario() or state.error == "", (name, v)
            if state.scenario != Scenario():
                state.submit(Scenario())
