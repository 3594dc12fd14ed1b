"""Undo/redo of a session's scenarios, in process: what enters the history, what undo and redo submit, the bound, and
that a coalesced drag makes one entry. The session's loop is played by a queue drained here (``helpers.Loop``); the
pipeline's runs wait at a gate the test opens, so edits pile up behind a computation whatever the machine's speed."""

from __future__ import annotations

import pytest
from helpers import Loop, gated_pipeline

from gearviz.pipeline import Pipeline
from gearviz.scenario import Scenario
from gearviz.ui.session.history import History
from gearviz.ui.session.state import SessionState

SlowPipeline = gated_pipeline(Pipeline)


def test_history_list_semantics():
    h: History[int] = History(limit=3)
    assert h.current is None and not h.can_undo and not h.can_redo
    for v in (1, 2, 3):
        assert h.record(v)
    assert not h.record(3)                     # the same state again is not a new entry
    assert (h.back(), h.back(), h.back()) == (2, 1, None)
    assert h.current == 1 and h.can_redo
    assert h.forward() == 2
    assert h.record(9)                         # a new state after an undo drops the undone ones
    assert not h.can_redo and h.forward() is None
    assert h.record(10) and len(h) == 3        # bounded: the oldest go first
    assert (h.back(), h.back(), h.back()) == (9, 2, None)
    with pytest.raises(ValueError):
        History(limit=1)


def test_undo_redo_submit_without_recording():
    state = SessionState()
    first = state.scenario
    assert not state.can_undo and not state.can_redo
    assert state.submit(zeta=0.11) and state.submit(zeta=0.12)
    assert state.can_undo and not state.can_redo
    assert state.undo() and state.scenario.zeta == 0.11 and state.result.scenario.zeta == 0.11
    assert state.can_redo
    assert state.undo() and state.scenario == first and not state.can_undo
    assert not state.undo() and state.scenario == first          # nothing before the first
    assert state.redo() and state.redo() and state.scenario.zeta == 0.12
    assert not state.redo() and not state.can_redo
    # undo then a new edit: the undone entry is gone, the new one is on top
    assert state.undo() and state.submit(zeta=0.2)
    assert not state.can_redo and state.undo() and state.scenario.zeta == 0.11


def test_refused_change_does_not_enter_history():
    state = SessionState()
    assert state.submit(zeta=0.11)
    assert not state.submit(zeta=-1.0) and state.error
    assert not state.submit(seeds=10**6)
    assert state.undo() and state.scenario == Scenario()
    assert state.redo() and state.scenario.zeta == 0.11 and not state.can_redo


def test_history_is_bounded_per_session():
    class Short(SessionState):
        history_length = 4
    state = Short()
    for k in range(6):
        assert state.submit(zeta=0.01 + 0.001 * k)
    n = 0
    while state.undo():
        n += 1
    assert n == 3 and abs(state.scenario.zeta - (0.01 + 0.001 * 2)) < 1e-12
    assert SessionState.history_length == 50


def test_coalesced_edits_make_one_entry():
    pipe = SlowPipeline()
    state = SessionState(pipeline=pipe)
    pipe.runs.clear()
    loop = Loop()
    state.attach(loop.schedule)
    pipe.hold()
    for z in (0.20, 0.21, 0.22, 0.23, 0.24):      # a drag: five submits while the first computes
        assert state.submit(zeta=z)
    pipe.release()
    loop.run(lambda: not state.busy and state.result.scenario.zeta == 0.24)
    assert len(pipe.runs) == 2                   # the first and the latest
    # history: the default, 0.20 was never shown (superseded), 0.24 → one entry for the drag
    assert state.undo()
    loop.run(lambda: not state.busy)
    assert state.result.scenario == Scenario() and not state.can_undo
    assert state.redo()
    loop.run(lambda: not state.busy)
    assert state.result.scenario.zeta == 0.24 and not state.can_redo


def test_undo_superseded_by_an_edit_keeps_a_consistent_history():
    pipe = SlowPipeline()
    state = SessionState(pipeline=pipe)
    loop = Loop()
    state.attach(loop.schedule)
    state.submit(zeta=0.3)
    loop.run(lambda: not state.busy)
    pipe.hold()
    assert state.undo()                          # back to the default …
    state.submit(zeta=0.4)                       # … superseded before it was shown
    pipe.release()
    loop.run(lambda: not state.busy and state.result.scenario.zeta == 0.4)
    assert not state.can_redo
    assert state.undo()
    loop.run(lambda: not state.busy)
    assert state.result.scenario == Scenario()
