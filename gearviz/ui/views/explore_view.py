"""The Explore tab: detectability sweeps ("which feature sees how small a pit, at which noise?", docs/explore.md).

:class:`ExploreView` sets up to two axes of a sweep (:mod:`gearviz.sweep`) over a base scenario, prices it before
any work against the session's budget (:data:`SESSION_BUDGET`), runs it in the study pool or on Dask
(``GEARVIZ_DASK_SCHEDULER``, like the studies), draws the partial result as records finish, with progress, an
estimate of the time left and *cancel*, and offers the tidy CSV and the JSON that re-runs the sweep. The maps are
:mod:`gearviz.ui.views.explore_maps`'; a tap on a cell opens that point's scenario in the first tab.
"""

from __future__ import annotations

import io
import logging
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path
from typing import Any

import panel as pn
import param
from panel.io.document import unlocked

from ...cluster import env_scheduler
from ...errors import InputError
from ...features import FEATURE_NAMES
from ...sweep import (
    NOISE_FIELDS,
    Axis,
    SweepBudget,
    SweepResult,
    SweepSpec,
    run_spec,
)
from ..editors.explore_controls import SESSION_BUDGET, AxisRow, SweepControls
from ..editors.fields import FIELD_ERROR_STYLE
from ..session.messages import humanise
from ..session.state import STUDY_POOL, SessionState
from ..session.text import PlainText
from .column_data import write_columns
from .explore_maps import (
    axis_title,
    best_text,
    curve_columns,
    curve_figure,
    feature_order,
    heat_columns,
    heat_figure,
    pair_columns,
    pair_figure,
    pair_title,
    value_text,
)

log = logging.getLogger("gearviz.ui")

__all__ = ["ExploreView", "SESSION_BUDGET", "PARTIAL_EVERY_S"]

#: Least time between two partial redraws while a sweep runs [s].
PARTIAL_EVERY_S = 0.4

_HELP = """**Explore — how small a pit does each feature see, at which noise?** A sweep varies up to two fields (pit
size, noise, damping, …) over a grid. At every point the damaged condition and the healthy reference are seen
through *seeds* noise realisations; a feature *detects* the pit with probability **POD** if its value on the damaged
gear lies beyond a threshold that only 5 % of the healthy seeds cross. The heat map sorts the features by the
smallest pit they detect with POD ≥ 0.9; a tap on a cell opens that point in the first tab (docs/explore.md)."""


class ExploreView(pn.viewable.Viewer):
    """Sweep controls, progress, the three detectability views and the downloads of one session.

    Parameters
    ----------
    state
        The session (its scenario is one base; a tapped point is submitted to it).
    open_first
        Called after a tapped point was submitted (the layout switches to the first tab).
    schedule
        Runs a function on the session's loop (thread-safe); default the session document's next tick, and none
        (everything synchronous) outside a server session.
    budget
        The limits of one sweep (default :data:`SESSION_BUDGET`).
    """

    running = param.Boolean(default=False, doc="True while a sweep runs")
    result = param.ClassSelector(class_=SweepResult, allow_None=True, doc="The sweep on screen (partial while running)")

    def __init__(self, state: SessionState, open_first: Callable[[], None] | None = None,
                 schedule: Callable[[Callable[[], None]], None] | None = None, budget: SweepBudget = SESSION_BUDGET,
                 **params: Any) -> None:
        super().__init__(**params)
        self.state, self.budget, self._open_first = state, budget, open_first or (lambda: None)
        doc = pn.state.curdoc
        self._closed = False
        if schedule is None and doc is not None and doc.session_context is not None:
            def schedule(fn: Callable[[], None]) -> None:
                if not self._closed:      # nothing is applied to a closed session's page
                    doc.add_next_tick_callback(lambda: _unlocked(fn))
            doc.on_session_destroyed(self._session_closed)
        self._schedule = schedule
        self._token: object = object()
        self._cancel_ev = threading.Event()
        self._future: Future | None = None
        self._t0 = 0.0
        self._next_draw = 0.0
        self._chosen_by_user = False
        self._frames_order: list[str] = []
        self._syncing = False
        self._sources: dict[str, Any] = {}
        self._figs: dict[str, Any] = {}
        self.controls = SweepControls(state, budget)
        self.start_button = pn.widgets.Button(label="Start sweep", color="primary", width=140,
                                              css_classes=["gv-explore-start"])
        self.cancel_button = pn.widgets.Button(label="Cancel", color="warning", width=100, disabled=True,
                                               css_classes=["gv-explore-cancel"])
        self.progress = pn.indicators.Progress(value=0, max=100, width=220, margin=(18, 10), visible=False)
        self.status = PlainText(value="no sweep yet", sizing_mode="stretch_width", css_classes=["gv-explore-status"],
                                styles={"font-size": "13px"}, margin=(14, 10))
        self.message = PlainText(value="", styles=FIELD_ERROR_STYLE, visible=False, sizing_mode="stretch_width",
                                 css_classes=["gv-explore-error"])
        self.at = pn.widgets.Select(label="other axis at", options=[], width=200, visible=False,
                                    css_classes=["gv-explore-at"])
        self.top = pn.widgets.Select(label="features in the heat map", options=[10, 20, 40, 114], value=20, width=170)
        self.features = pn.widgets.MultiChoice(label="features of the curves and the map (default: the 3 best)",
                                               options=list(FEATURE_NAMES), max_items=8, width=420,
                                               css_classes=["gv-explore-features"])
        kw: dict[str, Any] = {"embed": False, "width": 200, "disabled": True}
        self.csv_download = pn.widgets.FileDownload(callback=self._csv, filename="gearviz_sweep.csv",
                                                    label="sweep table (CSV)", css_classes=["gv-explore-csv"], **kw)
        self.json_download = pn.widgets.FileDownload(callback=self._json, filename="gearviz_sweep.json",
                                                     label="sweep definition (JSON)", css_classes=["gv-explore-json"],
                                                     **kw)
        self.opened = PlainText(value="", sizing_mode="stretch_width", css_classes=["gv-explore-opened"],
                                styles={"font-size": "13px"})
        self._maps = pn.Column(sizing_mode="stretch_width", css_classes=["gv-explore-maps"])
        self.start_button.on_click(lambda _: self.start())
        self.cancel_button.on_click(lambda _: self.cancel())
        for w in (self.at, self.top):
            w.param.watch(lambda _: self.redraw(), "value")
        self.features.param.watch(self._on_features, "value")
        flex = {"sizing_mode": "stretch_width"}
        self._layout = pn.Column(
            pn.pane.Markdown(_HELP, sizing_mode="stretch_width", styles={"font-size": "13px"}),
            *self.controls.panels(), pn.FlexBox(self.start_button, self.cancel_button, self.progress, **flex), self.status,
            self.message, pn.FlexBox(self.at, self.top, self.features, **flex), self.opened, self._maps,
            pn.FlexBox(self.csv_download, self.json_download, **flex), sizing_mode="stretch_width",
            css_classes=["gv-view-explore"])

    def __panel__(self) -> pn.viewable.Viewable:
        return self._layout

    # --- the definition (explore_controls.py) --------------------------------------------------------
    @property
    def rows(self) -> list[AxisRow]:
        return self.controls.rows

    @property
    def seeds(self) -> pn.widgets.IntInput:
        return self.controls.seeds

    @property
    def cost(self) -> PlainText:
        return self.controls.cost

    @property
    def base(self) -> pn.widgets.Select:
        return self.controls.base

    def preview(self) -> SweepSpec | None:
        """Check the controls and show the cost, or the refusal beside its field (None)."""
        return self.controls.preview()

    def _refuse(self, e: InputError) -> None:
        self.message.visible = False
        self.controls.refuse(e)

    # --- running --------------------------------------------------------------------------------------
    def start(self) -> bool:
        """Start the sweep the controls define (refused before any work if invalid or over the budget)."""
        if self.running:
            return False
        spec = self.preview()
        if spec is None:
            return False
        try:
            scheduler = env_scheduler()
        except InputError as e:
            self._refuse(e)
            return False
        token, cancel = object(), threading.Event()
        self._token, self._cancel_ev = token, cancel
        self._t0 = self._next_draw = time.monotonic()
        self.running = True
        self.start_button.disabled, self.cancel_button.disabled = True, False
        self.progress.value, self.progress.visible = 0, True
        self.status.value = ("starting: pricing the points (waits while other long work of this server, e.g. a "
                             "study, runs) …")
        self._build(spec.axes)

        def progress(done: int, total: int, partial: SweepResult) -> None:
            # the maps' data are made here, off the loop, but in the sweep's own thread: a redraw waits at least
            # four times its own cost, so drawing takes at most a fifth of the sweep's time
            frames, now = None, time.monotonic()
            if done < total and now >= self._next_draw:
                frames = self._frames(partial)
                self._next_draw = time.monotonic() + max(PARTIAL_EVERY_S, 4 * (time.monotonic() - now))
            self._later(lambda: self._progress(token, done, total, partial, frames))

        def run() -> tuple[SweepResult, dict]:
            res = run_spec(spec, scheduler, progress, cancel)
            return res, self._frames(res)

        if self._schedule is None:
            try:
                (res, frames), error = run(), None
            except Exception as e:  # noqa: BLE001 - shown, never raised into the page
                res, frames, error = None, None, e
            self._finished(token, res, frames, error)
            return True
        fut = STUDY_POOL.submit(run)
        self._future = fut

        def done(f: Future) -> None:
            try:
                (res, frames), error = f.result(), None
            except Exception as e:  # noqa: BLE001
                res, frames, error = None, None, e
            self._later(lambda: self._finished(token, res, frames, error))
        fut.add_done_callback(done)
        return True

    def _session_closed(self, ctx: Any) -> None:
        self._closed = True
        self._cancel_ev.set()

    def cancel(self) -> None:
        """Stop the running sweep between two records (the partial result stays on screen)."""
        self._cancel_ev.set()
        if self.running:
            self.status.value = "cancelling after the record in progress …"

    def _later(self, fn: Callable[[], None]) -> None:
        if self._schedule is None:
            fn()
        else:
            self._schedule(fn)

    def _progress(self, token: object, done: int, total: int, partial: SweepResult, frames: dict | None) -> None:
        if token is not self._token or not self.running:
            return
        dt = time.monotonic() - self._t0
        left = dt / done * (total - done) if done else float("nan")
        self.progress.value = int(100 * done / max(total, 1))
        self.status.value = (f"running: {done:,} of {total:,} points ({100 * done / max(total, 1):.0f} %), "
                             f"{dt:.1f} s so far, ≈ {left:.0f} s left")
        if frames is not None:
            self.result = partial
            self._write(frames)

    def _finished(self, token: object, res: SweepResult | None, frames: dict | None,
                  error: Exception | None) -> None:
        if token is not self._token:
            return
        self.running = False
        self.start_button.disabled, self.cancel_button.disabled = False, True
        self.progress.visible = False
        dt = time.monotonic() - self._t0
        if res is None:
            if isinstance(error, InputError):
                self._refuse(error)
                self.status.value = "the sweep was refused before any work (see above)"
            else:
                log.error("sweep failed", exc_info=error)
                self.status.value = f"the sweep failed ({type(error).__name__}); the last result is kept"
            return
        self.result = res
        self._write(frames)
        self.csv_download.disabled = self.json_download.disabled = False
        n = int(res.done.sum())
        if res.cancelled:
            self.status.value = f"cancelled after {n:,} of {len(res.points):,} points ({dt:.1f} s): partial result shown"
        else:
            best = best_text(res, self._frames_order, self._fixed(res))
            self.status.value = f"done: {n:,} points × {res.spec.seeds} seeds in {dt:.1f} s. {best}"

    # --- drawing --------------------------------------------------------------------------------------
    def _fixed(self, res: SweepResult) -> dict[str, float]:
        """The value the other axis is fixed at (the ``at`` choice, default its last value)."""
        if len(res.axes) < 2:
            return {}
        ax = res.axes[1]
        v = self.at.value
        return {ax.name: float(v) if v is not None and float(v) in ax.values else ax.values[-1]}

    def _chosen(self, order: list[str]) -> list[str]:
        return list(self.features.value) if self._chosen_by_user and self.features.value else order[:3]

    def _frames(self, res: SweepResult) -> dict[str, Any]:
        """What the figures show for ``res`` (plain columns; computed off the loop while a sweep runs)."""
        fixed = self._fixed(res)
        order = feature_order(res, fixed)
        rows = order[: int(self.top.value)]
        feats = self._chosen(order)
        lines, pts = curve_columns(res, feats, fixed)
        out = {"order": order, "rows": rows, "feats": feats, "heat": heat_columns(res, rows, fixed),
               "lines": lines, "points": pts}
        if len(res.axes) > 1:
            out["pair"] = pair_columns(res, feats[0])
        return out

    def _at_text(self, axes: tuple[Axis, ...]) -> str:
        if len(axes) < 2:
            return ""
        ax = axes[1]
        v = self.at.value if self.at.value is not None and float(self.at.value) in ax.values else ax.values[-1]
        unit = f" {ax.unit}" if ax.unit else ""
        return f" at {ax.label or ax.name} = {float(v):g}{unit}"

    def _build(self, axes: tuple[Axis, ...]) -> None:
        """New figures for a sweep over ``axes`` (its cells grey until computed)."""
        self._syncing = True
        try:
            if len(axes) > 1:
                opts = {f"{value_text(v)} {axes[1].unit}".strip(): v for v in axes[1].values}
                keep = self.at.value if self.at.value in axes[1].values else axes[1].values[-1]
                self.at.options, self.at.value = opts, keep
                self.at.label = f"{axis_title(axes[1])} at"
            self.at.visible = len(axes) > 1
        finally:
            self._syncing = False
        at = self._at_text(axes)
        rows = list(FEATURE_NAMES[: int(self.top.value)])
        heat, hsrc = heat_figure(axes, rows, at)
        curve, lines, pts = curve_figure(axes, at)
        self._figs, self._sources = {"heat": heat, "curve": curve}, {"heat": hsrc, "lines": lines, "points": pts}
        figs = [heat]
        if len(axes) > 1:
            pair, psrc = pair_figure(axes, self._chosen(self._frames_order or rows)[0])
            self._figs["pair"], self._sources["pair"] = pair, psrc
            figs.append(pair)
        figs.append(curve)
        for name in ("heat", "pair"):
            if name in self._sources:
                self._sources[name].selected.on_change("indices", self._tapped(name))
        self._maps.objects = [pn.pane.Bokeh(f, sizing_mode="stretch_width") for f in figs]

    def _write(self, frames: dict[str, Any]) -> None:
        if not self._figs:
            return
        self._frames_order = frames["order"]
        heat = self._figs["heat"]
        factors = list(frames["rows"])[::-1]
        if list(heat.y_range.factors) != factors:
            heat.y_range.factors = factors
        write_columns(self._sources["heat"], frames["heat"])
        write_columns(self._sources["lines"], frames["lines"])
        write_columns(self._sources["points"], frames["points"])
        if "pair" in frames and "pair" in self._sources:
            write_columns(self._sources["pair"], frames["pair"])
            ax = self.result.axes if self.result is not None else ()
            if len(ax) > 1 and self._figs["pair"].title.text != (title := pair_title(frames["feats"][0], ax)):
                self._figs["pair"].title.text = title
        if not self._chosen_by_user:
            self._syncing = True
            try:
                self.features.value = list(frames["feats"])
            finally:
                self._syncing = False

    def redraw(self) -> None:
        """Rebuild the figures of the result on screen (another slice, number of rows or features)."""
        if self._syncing or self.result is None:
            return
        try:
            self._build(self.result.axes)
            self._write(self._frames(self.result))
        except InputError as e:
            self._refuse(e)

    def _on_features(self, event: param.parameterized.Event) -> None:
        if self._syncing:
            return
        self._chosen_by_user = bool(event.new)
        self.redraw()

    # --- a tapped cell --------------------------------------------------------------------------------
    def _tapped(self, name: str) -> Callable[[str, Any, Any], None]:
        def cb(attr: str, old: Any, new: Any) -> None:
            if not new:
                return
            src = self._sources.get(name)
            try:
                i = int(src.data["point"][new[0]])
            except (IndexError, KeyError, TypeError, AttributeError):
                return
            src.selected.indices = []
            self.open_point(i)
        return cb

    def open_point(self, i: int) -> bool:
        """Submit point ``i``'s scenario (:meth:`SweepResult.point_scenario`) and open the first tab."""
        res = self.result
        if res is None:
            return False
        try:
            sc = res.point_scenario(i)
        except InputError as e:
            self.message.value, self.message.visible = f"this point cannot be opened: {e}", True
            return False
        if not self.state.submit(sc):
            self.message.value, self.message.visible = f"this point was refused: {humanise(self.state.error)}", True
            return False
        shown = ", ".join(f"{a.label or a.name} = {res.points[i][a.name]:g}{(' ' + a.unit) if a.unit else ''}"
                          for a in res.axes)
        noise = "" if any(a.name in NOISE_FIELDS for a in res.axes) else f", SNR {sc.snr_db:g} dB"
        self.opened.value = f"opened point {i + 1} ({shown}{noise}, {sc.seeds} seeds) in the first tab"
        self._open_first()
        return True

    # --- downloads ------------------------------------------------------------------------------------
    def _csv(self) -> io.BytesIO:
        if self.result is None:
            return io.BytesIO(b"no sweep yet\n")
        with tempfile.TemporaryDirectory(prefix="gearviz-sweep-") as d:
            path = Path(d) / "sweep.csv"
            self.result.to_csv(str(path))
            return io.BytesIO(path.read_bytes())

    def _json(self) -> io.BytesIO:
        if self.result is None:
            return io.BytesIO(b"{}\n")
        return io.BytesIO(self.result.to_json(indent=2).encode("utf-8"))


def _unlocked(fn: Callable[[], None]) -> None:
    """``fn`` on the session's loop with its model changes sent as one patch (as the layout applies results)."""
    try:
        with unlocked():
            fn()
    except Exception:  # noqa: BLE001 - a view must never put a traceback on the page
        log.exception("explore view update failed")
