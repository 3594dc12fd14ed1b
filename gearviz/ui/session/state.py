"""The param state of one browser session: the scenario, its result, errors and the studies.

Views subscribe to ``result`` (and ``studies``); widgets change the scenario only through
:meth:`SessionState.submit`, which validates it at once and evaluates it through the shared, cached pipeline. A
refused scenario leaves ``scenario`` and ``result`` as they were and sets ``error`` to a message that names the
field and the allowed range, so the last good result stays on screen.

On a server (a session with a Bokeh document) the evaluation runs off the session's event loop, in a small
bounded thread pool shared by all sessions (:data:`EDIT_POOL`), so one session's computation never holds up other
sessions' pages and edits. Edits coalesce: while a computation runs, newer submits only replace the one waiting,
so a drag that sends many events costs at most two computations — the one running and the latest. Results are
applied on the session's own loop (``doc.add_next_tick_callback``, Bokeh's thread-safe entry). A closed session
cancels what it has waiting. Without a server (tests, notebooks) :meth:`submit` evaluates at once.

Every scenario whose result is shown enters the session's undo history (:mod:`gearviz.ui.session.history`, the last 50):
:meth:`SessionState.undo` and :meth:`SessionState.redo` submit the previous/next one without recording it again;
a refused change never enters, and a coalesced drag makes one entry.

Long work (the damping and noise studies, the report) runs in :data:`STUDY_POOL`, one study at a time per server
process, or on Dask when ``GEARVIZ_DASK_SCHEDULER`` names a scheduler (docs/deploy.md); it is cancelled when the
scenario changes or the session closes.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import param

from ...cluster import env_scheduler
from ...errors import InputError
from ...pipeline import Pipeline, StudyResult, shared_pipeline
from ...scenario import Scenario
from ...signals import SIGNAL_KEYS
from ...studies import StudyTable, damping_study, noise_study
from .history import HISTORY_LENGTH, History

log = logging.getLogger("gearviz.ui")

SIGNALS = ("y1", *SIGNAL_KEYS)

#: Threads evaluating edits for all sessions of a server process (the pipeline releases the GIL in numpy).
EDIT_POOL = ThreadPoolExecutor(max_workers=2, thread_name_prefix="gearviz-edit")
#: Threads running studies/reports (long work): one at a time, so a student's 20-seed study cannot crowd out
#: the class's edits.
STUDY_POOL = ThreadPoolExecutor(max_workers=1, thread_name_prefix="gearviz-study")


class Cancelled(Exception):
    """Raised inside long work whose session closed or whose scenario changed."""


class SessionState(param.Parameterized):
    """One user's what-if: a :class:`~gearviz.scenario.Scenario` and what the pipeline made of it."""

    scenario = param.ClassSelector(class_=Scenario, doc="The latest accepted scenario (always a valid one)")
    result = param.ClassSelector(class_=StudyResult, allow_None=True, doc="The evaluation on screen")
    error = param.String("", doc="Why the last submitted change was refused ('' when it was accepted)")
    refused = param.Event(doc="Fired when a change is refused after it was accepted (during its evaluation)")
    busy = param.Boolean(False, doc="True while the pipeline runs")
    status = param.String("", doc="Progress / last timing, for the status line")
    signal = param.Selector(default="raw", objects=list(SIGNALS), doc="Signal shown in the waveform and spectrum views")
    damping = param.ClassSelector(class_=StudyTable, allow_None=True, doc="Damping study of the scenario")
    noise = param.ClassSelector(class_=StudyTable, allow_None=True, doc="Noise study of the scenario")
    compute_time = param.Number(0.0, doc="Wall time of the last evaluation [s]")
    computations = param.Integer(0, doc="Evaluations started by this session (coalesced edits are not counted)")
    # shared by the teaching components (each view reads them; one writer each)
    focus = param.String("", doc="Name of the condition the views emphasise ('' = all alike); set by the "
                                 "propagation player")
    baseline = param.ClassSelector(class_=StudyResult, allow_None=True,
                                   doc="A pinned result the views draw dashed beside the live one (compare)")
    measured = param.Parameter(None, doc="The analysed measured record shown beside the model's conditions "
                                         "(None: no record); set by the measured-record panel")
    can_undo = param.Boolean(False, doc="Whether undo() has an earlier accepted scenario to go back to")
    can_redo = param.Boolean(False, doc="Whether redo() has an undone scenario to go forward to")

    #: Accepted scenarios kept for undo (per session).
    history_length: int = HISTORY_LENGTH

    def __init__(self, pipeline: Pipeline | None = None, scenario: Scenario | None = None,
                 schedule: Callable[[Callable[[], None]], None] | None = None, **params: Any) -> None:
        super().__init__(**params)
        self.pipeline = pipeline or shared_pipeline()
        self._schedule = schedule          # None: evaluate synchronously
        self._pending: Scenario | None = None
        self._running = False
        self._closed = False
        self._lock = threading.Lock()
        self._study_token = object()
        self.origin = ""                   # which component submitted last ("scenario", "pits")
        self._history: History[Scenario] = History(self.history_length)
        self._from_history: Scenario | None = None   # submitted by undo/redo: not recorded again when shown
        self._history_revert: Callable[[], Any] | None = None   # puts the position back if that one is refused
        self.submit(scenario or Scenario())

    # --- the session's loop -------------------------------------------------------------------------
    def attach(self, schedule: Callable[[Callable[[], None]], None]) -> None:
        """Evaluate later submits off the loop, applying results through ``schedule(fn)`` (thread-safe)."""
        self._schedule = schedule

    def close(self) -> None:
        """The session ended: drop waiting work, cancel long work, apply nothing more."""
        self._closed = True
        self._pending = None
        self._study_token = object()

    # --- edits ----------------------------------------------------------------------------------------
    def submit(self, scenario: Scenario | None = None, **changes: Any) -> bool:
        """Accept ``scenario`` (or the current one with ``changes``) and have it evaluated.

        Returns False, with ``error`` set and everything else unchanged, if the scenario is refused by its checks.
        Any unexpected exception is logged with its traceback and reported as a message, never raised into the page.
        """
        try:
            new = (scenario or self.scenario).replace(**changes) if changes else (scenario or self.scenario)
            if self._schedule is None:
                return self._evaluate_now(new)
        except InputError as e:
            return self._refuse(str(e))
        except Exception as e:  # noqa: BLE001 - the page must never see a traceback
            log.exception("scenario failed")
            return self._refuse(f"internal error ({type(e).__name__}): {e}; the previous result is kept")
        with param.parameterized.batch_call_watchers(self):
            self.scenario = new
            self.error = ""
            self.busy = True
            self.damping = None
            self.noise = None
        self._study_token = object()
        with self._lock:
            self._pending = new
            start = not self._running
            self._running = True
        if start:
            self._launch()
        return True

    # --- undo / redo ----------------------------------------------------------------------------------
    def undo(self) -> bool:
        """Submit the accepted scenario before the one on screen (False when there is none or it is refused)."""
        target = self._history.back()
        return target is not None and self._go(target, self._history.forward)

    def redo(self) -> bool:
        """Submit the scenario the last undo left (False when there is none or it is refused)."""
        target = self._history.forward()
        return target is not None and self._go(target, self._history.back)

    def _go(self, target: Scenario, revert: Callable[[], Any]) -> bool:
        self._from_history, self._history_revert = target, revert
        self.origin = "history"
        ok = self.submit(target)
        if not ok and self._history_revert is revert:
            revert()
            self._from_history, self._history_revert = None, None
        self._history_flags()
        return ok

    def _history_flags(self) -> None:
        with param.parameterized.batch_call_watchers(self):
            if self.can_undo != self._history.can_undo:
                self.can_undo = self._history.can_undo
            if self.can_redo != self._history.can_redo:
                self.can_redo = self._history.can_redo

    def _refuse(self, message: str) -> bool:
        with param.parameterized.batch_call_watchers(self):
            self.error = message
            self.status = "change refused"
        return False

    def _evaluate_now(self, new: Scenario) -> bool:
        self.busy = True
        self.computations += 1
        t0 = time.perf_counter()
        try:
            res = self.pipeline.run(new)
        except InputError as e:
            self.busy = False
            return self._refuse(str(e))
        except Exception as e:  # noqa: BLE001
            log.exception("pipeline failed")
            self.busy = False
            return self._refuse(f"internal error ({type(e).__name__}): {e}; the previous result is kept")
        self._show(new, res, time.perf_counter() - t0)
        return True

    def _show(self, sc: Scenario, res: StudyResult, dt: float) -> None:
        if sc is not self._from_history:
            self._history.record(sc)
        self._from_history, self._history_revert = None, None
        with param.parameterized.batch_call_watchers(self):
            self.can_undo, self.can_redo = self._history.can_undo, self._history.can_redo
            self.scenario = sc
            self.result = res
            self.error = ""
            self.compute_time = dt
            self.status = f"updated in {dt * 1e3:.0f} ms"
            self.damping = None
            self.noise = None
            self.busy = False

    def _launch(self) -> None:
        with self._lock:
            sc, self._pending = self._pending, None
            if sc is None or self._closed:
                self._running = False
                return
        self.computations += 1
        t0 = time.perf_counter()
        fut = EDIT_POOL.submit(self.pipeline.run, sc)
        fut.add_done_callback(lambda f: self._schedule(lambda: self._finish(sc, f, t0)))

    def _finish(self, sc: Scenario, fut: Future, t0: float) -> None:
        """On the session's loop: show the result unless a newer edit is waiting; then start the next."""
        try:
            if self._closed:
                return
            superseded = self._pending is not None
            try:
                res = fut.result()
            except InputError as e:
                if not superseded:
                    self._late_refusal(str(e))
                return
            except Exception as e:  # noqa: BLE001
                log.exception("pipeline failed")
                if not superseded:
                    self._late_refusal(f"internal error ({type(e).__name__}): {e}; the previous result is kept")
                return
            if not superseded:
                self._show(sc, res, time.perf_counter() - t0)
        finally:
            self._launch()

    def _late_refusal(self, message: str) -> None:
        if self._history_revert is not None:      # an undo/redo whose scenario failed: the position goes back
            self._history_revert()
            self._from_history, self._history_revert = None, None
            self._history_flags()
        with param.parameterized.batch_call_watchers(self):
            if self.result is not None:
                self.scenario = self.result.scenario
            self.error = message
            self.status = "change refused"
            self.busy = False
        self.param.trigger("refused")

    # --- long work ------------------------------------------------------------------------------------
    def _studies(self, sc: Scenario, token: object) -> tuple[StudyTable, StudyTable]:
        def check(what: str) -> Callable[[str, float], None]:
            def progress(stage: str, frac: float) -> None:
                if token is not self._study_token:
                    raise Cancelled(f"{what}: {stage}")
            return progress
        scheduler = env_scheduler()
        d = damping_study(sc, pipeline=self.pipeline, scheduler=scheduler, progress=check("damping study"))
        n = noise_study(sc, pipeline=self.pipeline, scheduler=scheduler, progress=check("noise study"))
        return d, n

    def start_studies(self, done: Callable[[bool], None] | None = None) -> Future | None:
        """Run the damping and noise studies of the current scenario in :data:`STUDY_POOL`; ``done(ok)`` is called
        on the session's loop. Cancelled by a new scenario or the end of the session."""
        if self.damping is not None and self.noise is not None:
            if done:
                done(True)
            return None
        if self._schedule is None:
            self.run_studies()
            if done:
                done(self.damping is not None)
            return None
        sc, token = self.scenario, self._study_token
        self.status = "studies queued"

        def finished(tables: tuple[StudyTable, StudyTable] | None, error: Exception | None) -> None:
            ok = False
            if token is self._study_token:
                if error is None and tables is not None:
                    ok = self._store_studies(*tables)
                elif error is not None and not isinstance(error, Cancelled):
                    self._study_failed(error)
            if done:
                done(ok)
        return self.run_long(lambda: self._studies(sc, token), finished)

    def run_long(self, work: Callable[[], Any], done: Callable[[Any, Exception | None], None]) -> Future:
        """``work()`` in :data:`STUDY_POOL`, then ``done(value, error)`` on the session's loop (at once, waiting for
        the work, without a loop); nothing is called back once the session has closed."""
        fut = STUDY_POOL.submit(work)

        def finish(f: Future) -> None:
            if self._closed:
                return
            try:
                value, error = f.result(), None
            except Exception as e:  # noqa: BLE001 - handed to done, never raised into the page
                value, error = None, e
            done(value, error)
        if self._schedule is None:
            finish(fut)
        else:
            fut.add_done_callback(lambda f: self._schedule(lambda: finish(f)))
        return fut

    def run_studies(self) -> None:
        """Compute the damping and noise studies of the current scenario here and now (cached by the pipeline)."""
        if self.damping is not None and self.noise is not None:
            return
        sc = self.scenario  # snapshot: a submit during the studies must not get a mix of two scenarios
        try:
            self.busy = True
            d, n = self._studies(sc, self._study_token)
            if self.scenario is sc:
                self._store_studies(d, n)
        except Cancelled:
            pass
        except Exception as e:  # noqa: BLE001
            self._study_failed(e)
        finally:
            self.busy = False

    def _store_studies(self, d: StudyTable, n: StudyTable) -> bool:
        with param.parameterized.batch_call_watchers(self):
            self.damping, self.noise = d, n
            self.status = "studies updated"
        return True

    def _study_failed(self, e: Exception) -> None:
        log.error("study failed", exc_info=e)
        self.error = f"study failed: {e}"
