"""The param state of one browser session: the scenario, its result, errors and the studies.

Views subscribe to ``result`` (and ``studies``); widgets change the scenario only through
:meth:`SessionState.submit`, which validates and evaluates it through the shared, cached pipeline. A
refused scenario leaves ``scenario`` and ``result`` as they were and sets ``error`` to a message that
names the field and the allowed range, so the last good result stays on screen.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import param

from ..errors import InputError
from ..pipeline import Pipeline, Scenario, StudyResult, shared_pipeline
from ..signals import SIGNAL_KEYS
from ..studies import StudyTable, damping_study, noise_study

log = logging.getLogger("gearviz.ui")

SIGNALS = ("y1", *SIGNAL_KEYS)


class SessionState(param.Parameterized):
    """One user's what-if: a :class:`~gearviz.pipeline.Scenario` and what the pipeline made of it."""

    scenario = param.ClassSelector(class_=Scenario, doc="The scenario on screen (always a valid one)")
    result = param.ClassSelector(class_=StudyResult, allow_None=True, doc="Its evaluation")
    error = param.String("", doc="Why the last submitted change was refused ('' when it was accepted)")
    busy = param.Boolean(False, doc="True while the pipeline runs")
    status = param.String("", doc="Progress / last timing, for the status line")
    signal = param.Selector(default="raw", objects=list(SIGNALS), doc="Signal shown in the waveform and spectrum views")
    damping = param.ClassSelector(class_=StudyTable, allow_None=True, doc="Damping study of the scenario")
    noise = param.ClassSelector(class_=StudyTable, allow_None=True, doc="Noise study of the scenario")
    compute_time = param.Number(0.0, doc="Wall time of the last evaluation [s]")

    def __init__(self, pipeline: Pipeline | None = None, scenario: Scenario | None = None, **params: Any) -> None:
        super().__init__(**params)
        self.pipeline = pipeline or shared_pipeline()
        self.submit(scenario or Scenario())

    def submit(self, scenario: Scenario | None = None, **changes: Any) -> bool:
        """Evaluate ``scenario`` (or the current one with ``changes``); on success show it.

        Returns False, with ``error`` set and everything else unchanged, if the scenario is refused. Any
        unexpected exception is logged with its traceback and reported as a message, never raised into
        the page.
        """
        try:
            new = (scenario or self.scenario).replace(**changes) if changes else (scenario or self.scenario)
            self.busy = True
            t0 = time.perf_counter()
            res = self.pipeline.run(new, progress=lambda stage, frac: setattr(self, "status", stage))
            dt = time.perf_counter() - t0
        except InputError as e:
            self.busy = False
            self.error = str(e)
            self.status = "change refused"
            return False
        except Exception as e:  # noqa: BLE001 - the page must never see a traceback
            log.exception("pipeline failed")
            self.busy = False
            self.error = f"internal error ({type(e).__name__}): {e}; the previous result is kept"
            self.status = "change refused"
            return False
        with param.parameterized.batch_call_watchers(self):
            self.scenario = new
            self.result = res
            self.error = ""
            self.compute_time = dt
            self.status = f"updated in {dt * 1e3:.0f} ms"
            self.damping = None
            self.noise = None
            self.busy = False
        return True

    def run_studies(self) -> None:
        """Compute the damping and noise studies of the current scenario (cached by the pipeline)."""
        if self.damping is not None and self.noise is not None:
            return
        sc = self.scenario  # snapshot: a submit during the studies must not get a mix of two scenarios
        try:
            self.busy = True
            d = damping_study(sc, pipeline=self.pipeline,
                              progress=lambda s, f: setattr(self, "status", f"damping study: {s}"))
            n = noise_study(sc, pipeline=self.pipeline,
                            progress=lambda s, f: setattr(self, "status", f"noise study: {s}"))
            if self.scenario is not sc:
                return
            with param.parameterized.batch_call_watchers(self):
                self.damping, self.noise = d, n
                self.status = "studies updated"
        except Exception as e:  # noqa: BLE001
            log.exception("study failed")
            self.error = f"study failed: {e}"
        finally:
            self.busy = False
