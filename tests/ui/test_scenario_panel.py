"""The scenario panel in process (no browser): damage labels typed in the advanced section."""

from __future__ import annotations

import numpy as np
import pytest

from gearviz.pipeline import Scenario
from gearviz.ui.scenario import ScenarioPanel
from gearviz.ui.state import SessionState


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


@pytest.mark.parametrize("text, message", [("0, 1", "one number per condition (4"), ("1, 1, 1, 1", "all labels are equal"),
                                           ("0, 1, x, 3", "labels[2]")])
def test_bad_labels_are_refused_with_the_reason_and_the_box_shows_the_accepted_ones(text, message):
    state = SessionState(scenario=Scenario())
    panel = ScenarioPanel(state)
    good = state.scenario
    panel._labels.value = text
    assert message in state.error and state.scenario is good
    assert panel._alert.visible and message in panel._alert.object
    assert panel._labels.value == ""
