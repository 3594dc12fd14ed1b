"""A session's work on a shared server: edits coalesce, results land on the session's loop, closing a session cancels
what it has waiting, long work runs in its own bounded pool. The session's loop is played here by a queue that this
test thread drains, as Bokeh's ``add_next_tick_callback`` would (``helpers.Loop``); the pipeline's runs wait at a gate
the test opens, so edits pile up behind a computation whatever the machine's speed."""

from __future__ import annotations

import threading

import pytest
from helpers import Loop, gated_pipeline, wait_until

from gearviz.pipeline import Pipeline
from gearviz.scenario import Scenario
from gearviz.ui.session.state import SessionState

CountingPipeline = gated_pipeline(Pipeline)


@pytest.fixture
def session():
    pipe = CountingPipeline()
    state = SessionState(pipeline=pipe)
    pipe.runs.clear()
    pipe.threads.clear()
    loop = Loop()
    state.attach(loop.schedule)
    return state, pipe, loop


def test_ten_rapid_edits_cost_at_most_two_computations_and_the_last_is_shown(session):
    state, pipe, loop = session
    values = [round(0.02 + 0.01 * i, 3) for i in range(10)]
    shown = []
    state.param.watch(lambda e: shown.append(e.new.scenario.zeta), "result")
    pipe.hold()                                           # the first edit computes while the nine others arrive
    for z in values:
        assert state.submit(zeta=z)
    assert state.scenario.zeta == values[-1]              # the accepted scenario is the latest at once
    pipe.release()
    loop.run(until=lambda: not state.busy)
    assert pipe.runs == [values[0], values[-1]]
    assert state.result.scenario.zeta == values[-1] and shown[-1] == values[-1]
    assert all(t.startswith("gearviz-edit") for t in pipe.threads)   # off the session's loop
    assert state.computations == 1 + len(pipe.runs)          # the first page's evaluation + these


def test_a_refused_edit_is_refused_at_once_and_keeps_the_result(session):
    state, pipe, loop = session
    before = state.result
    assert not state.submit(zeta=2.0)
    assert "zeta" in state.error and state.result is before and not pipe.runs


def test_a_refusal_found_during_the_evaluation_restores_the_last_result(session):
    state, pipe, loop = session
    before = state.result
    fired = []
    state.param.watch(lambda e: fired.append(True), "refused")
    undamped = {"c1": 0.0, "c2": 0.0, "cp": 0.0, "cg": 0.0}
    assert state.submit(zeta=0.0, dynamics=undamped)    # passes the checks; the solver finds no steady state
    loop.run(until=lambda: not state.busy)
    assert fired and "zeta" in state.error and state.result is before and state.scenario is before.scenario


def test_closing_a_session_cancels_its_waiting_edits_and_applies_nothing(session):
    state, pipe, loop = session
    before = state.result
    pipe.hold()
    for z in (0.03, 0.04, 0.05, 0.06):
        state.submit(zeta=z)
    state.close()
    pipe.release()
    loop.run_next()          # the end of the one computation under way: nothing is shown, nothing else starts
    loop.drain()
    assert pipe.runs == [0.03] and state.result is before and loop.q.empty()


def test_studies_run_in_their_own_pool_and_a_new_scenario_cancels_them(session, monkeypatch):
    state, pipe, loop = session
    import gearviz.ui.session.state as st

    tables = (st.StudyTable("damping", (), ()), st.StudyTable("noise", (), ()))
    started = threading.Event()
    seen = []

    def slow_studies(self, sc, token):
        seen.append(threading.current_thread().name)
        started.set()
        if len(seen) == 1:     # the first study lasts until it is cancelled (checked between steps, as the real one)
            wait_until(lambda: token is not self._study_token, 30, "the study's cancellation", interval=0.02)
            raise st.Cancelled()
        return tables

    monkeypatch.setattr(st.SessionState, "_studies", slow_studies)
    outcome = []
    state.start_studies(done=outcome.append)
    assert started.wait(5) and seen[0].startswith("gearviz-study")
    state.submit(zeta=0.09)                    # a new scenario: the running study is cancelled
    loop.run(until=lambda: outcome and not state.busy)
    assert outcome == [False] and state.damping is None and state.noise is None
    state.start_studies(done=outcome.append)
    loop.run(until=lambda: len(outcome) == 2)
    assert outcome[1] is True and (state.damping, state.noise) == tables


def test_without_a_loop_submit_evaluates_at_once():
    state = SessionState(pipeline=Pipeline())
    assert state.submit(zeta=0.11) and state.result.scenario.zeta == 0.11 and state.computations == 2
    assert Scenario(zeta=0.11) == state.scenario
