"""Plain Bokeh figures for the views, and the base class of a view that owns them.

Why not HoloViews here: a browser session builds its figures afresh, and turning HoloViews elements into
Bokeh models was most of the first tab's build time per session (figures in
docs/benchmarks.md#first-render-where-the-time-goes). The
views below build the same figures with ``bokeh.plotting``, far faster, and update them by writing new
columns into their named data sources (cheap, and the user's zoom is kept).

Conventions every view keeps (the browser tests and the benchmark read the page by them):

* a data source is named ``<renderer>:source`` (``kt:<condition>:source``, ``wave:<condition>:source``,
  ``strip:source``, ``flank:source``, ``eq10:source``, ``spec:<condition>:source``, ``zoom:<condition>:source``);
* every per-revolution figure uses the session's one pinion-angle range (:func:`angle_range`), so a zoom on
  one zooms all, and the same frame borders (:data:`ANGLE_BORDERS`), so their frames line up on the page.
"""

from __future__ import annotations

import logging
import math
import weakref
from collections.abc import Callable, Hashable, Sequence
from typing import Any

import panel as pn
from bokeh.models import (
    AllIndices,
    AllLabels,
    Axis,
    BasicTicker,
    BasicTickFormatter,
    ColorBar,
    ColumnDataSource,
    CustomJS,
    DataRange1d,
    FixedTicker,
    GlyphRenderer,
    HoverTool,
    LinearScale,
    Model,
    NoOverlap,
    PrintfTickFormatter,
    Range1d,
    Selection,
    UnionRenderers,
)
from bokeh.plotting import figure
from panel.io.document import unlocked

from ...pipeline import StudyResult
from ..session.state import SessionState
from ..session.text import md
from .column_data import write_columns

log = logging.getLogger("gearviz.ui")

__all__ = ["FigureView", "angle_range", "shared_range", "shared_data_range",
           "follow_window", "angle_figure", "plain_figure", "hover", "padded", "set_range", "ANGLE_LABEL", "ANGLE_BORDERS",
           "session_parts", "share_parts"]

ANGLE_LABEL = "pinion angle (deg)"
ANGLE_BORDERS = {"min_border_left": 80, "min_border_right": 120}
"""Equal frame borders for every figure on the pinion-angle axis (room for a colour bar on the right)."""
TOOLS = "xpan,xwheel_zoom,xbox_zoom,reset,save"

_SHARED_RANGES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_WINDOWS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()   # state → (callback, {owner: figures})
_PARTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_FRESH: dict[type, Model] = {}   # a new instance of each shareable class, its properties compared with


def session_parts(state: SessionState) -> dict[str, Model]:
    """The session's one instance of each Bokeh model that every figure, axis, renderer or source otherwise gets a
    fresh copy of, although it holds no state of its own in the browser.

    ``filter`` (a renderer view's :class:`AllIndices`), ``policy`` (a source's :class:`UnionRenderers`),
    ``labels`` / ``overlap`` (an axis's / a colour bar's label policy), ``scale`` (a figure's :class:`LinearScale`:
    BokehJS gives each frame its own clone), ``ticker`` and ``formatter`` (an axis's default
    :class:`BasicTicker` and :class:`BasicTickFormatter`) and ``selection``: the :class:`Selection` of the sources of
    a view without any selecting tool (nothing is ever selected in them). Shared, they are one model each in the
    session's document instead of one per use: fewer models to build, walk and send with every page
    (docs/benchmarks.md#a-lighter-first-page).
    """
    per = _PARTS.get(state)
    if per is None:
        per = _PARTS[state] = {"filter": AllIndices(), "policy": UnionRenderers(), "labels": AllLabels(),
                               "overlap": NoOverlap(), "scale": LinearScale(), "ticker": BasicTicker(),
                               "formatter": BasicTickFormatter(), "selection": Selection()}
    return per


def _untouched(model: Model, cls: type) -> bool:
    """``model`` is exactly a ``cls`` with every property equal to a new one's (so one shared instance can stand in)."""
    if type(model) is not cls:
        return False
    fresh = _FRESH.get(cls) or _FRESH.setdefault(cls, cls())
    return all(getattr(fresh, k) == v for k, v in model.properties_with_values(include_defaults=False).items())


def share_parts(state: SessionState, figs: Sequence[Model]) -> None:
    """Let ``figs`` use the session's shared stateless models (:func:`session_parts`) wherever they hold an untouched
    default copy of one: the look and the behaviour stay the same. Call it once a view's figures are built (a
    ticker or formatter changed later must not be a shared one)."""
    parts = session_parts(state)
    for fig in figs:
        for attr in ("x_scale", "y_scale"):
            if _untouched(getattr(fig, attr, None), LinearScale):
                setattr(fig, attr, parts["scale"])
        for item in (*getattr(fig, "left", ()), *getattr(fig, "right", ()), *getattr(fig, "above", ()),
                     *getattr(fig, "below", ())):
            if not isinstance(item, Axis | ColorBar):
                continue
            for attr, cls, key in (("major_label_policy", AllLabels, "labels"), ("major_label_policy", NoOverlap, "overlap"),
                                   ("ticker", BasicTicker, "ticker"), ("formatter", BasicTickFormatter, "formatter")):
                if _untouched(getattr(item, attr, None), cls):
                    setattr(item, attr, parts[key])
        for r in getattr(fig, "renderers", ()):
            if not isinstance(r, GlyphRenderer):
                continue
            if _untouched(r.view.filter, AllIndices):
                r.view.filter = parts["filter"]
            if _untouched(r.data_source.selection_policy, UnionRenderers):
                r.data_source.selection_policy = parts["policy"]


def shared_range(state: SessionState, key: str) -> Range1d:
    """A Bokeh range shared by the figures of one session that show the same quantity (linked zoom).

    ``"angle"`` is the pinion-angle axis [deg] of the tooth strip, the stiffness and every waveform plot.
    """
    per = _SHARED_RANGES.setdefault(state, {})
    if key not in per:
        per[key] = (Range1d(start=0.0, end=360.0, bounds=(0.0, 360.0), reset_start=0.0, reset_end=360.0, name="angle:x")
                    if key == "angle" else Range1d(start=0.0, end=1.0))
    return per[key]


def shared_data_range(state: SessionState, key: str) -> DataRange1d:
    """A y range shared by the figures of one session that show the same quantity, fitted by the browser to the
    data of its ``renderers`` inside the visible x window.

    Register the figures with :func:`follow_window`: a zoom or pan of the shared angle axis then rescales y to what
    is on screen, in the browser without a server round trip; reset returns to the whole revolution.
    ``only_visible``: a condition hidden from the legend no longer counts. Named ``<key>:y``.
    """
    per = _SHARED_RANGES.setdefault(state, {})
    name = f"{key}:y"
    if name not in per:
        per[name] = DataRange1d(range_padding=0.06, only_visible=True, name=name)
    return per[name]


# Bokeh's windowed auto-ranging (``window_axis="x"``) refits every auto-ranged renderer of a plot and re-checks the
# plot's layout (a DOM measurement) on *every* paint of it, a data update or a hover alike; over the whole revolution
# it gives exactly the plain fit (the window holds every point). So it is on only while the angle axis is zoomed in.
# Switching back waits two frames: the first paint at the full view still refits to the whole revolution.
_WINDOW_JS = """
const full = (r) => r.start <= lo + 1e-9 && r.end >= hi - 1e-9;
const set = (axis) => { for (const f of figs) if (f.window_axis !== axis) f.window_axis = axis; };
if (!full(cb_obj)) set("x");
else requestAnimationFrame(() => requestAnimationFrame(() => { if (full(cb_obj)) set("none"); }));
"""


def _zoomed(rng: Range1d) -> bool:
    lo, hi = rng.bounds
    return not (rng.start <= lo + 1e-9 and rng.end >= hi - 1e-9)


def follow_window(state: SessionState, owner: str, figs: Sequence[Model]) -> None:
    """Let the y ranges (:func:`shared_data_range`) of ``figs`` follow the visible window of the session's angle axis.

    Bokeh's windowed auto-ranging (``window_axis="x"``), switched on in the browser while the angle axis is zoomed
    in and off over the whole revolution, where it would refit the same bounds on every paint. ``owner`` names the
    view: its figures replace the ones it registered before (one callback per session on the angle range).
    """
    rng = angle_range(state)
    axis = "x" if _zoomed(rng) else "none"
    for f in figs:
        f.window_axis = axis
    if state not in _WINDOWS:
        lo, hi = rng.bounds
        cb = CustomJS(args={"figs": [], "lo": lo, "hi": hi}, code=_WINDOW_JS)
        rng.js_on_change("start", cb)
        rng.js_on_change("end", cb)
        _WINDOWS[state] = (cb, {})
    cb, owners = _WINDOWS[state]
    owners[owner] = list(figs)
    cb.args = {**cb.args, "figs": [f for group in owners.values() for f in group]}


def angle_range(state: SessionState) -> Range1d:
    """The pinion-angle range [deg] shared by every per-revolution figure of one session."""
    return shared_range(state, "angle")


def padded(lo: float, hi: float, pad: float = 0.06) -> tuple[float, float]:
    """``(lo, hi)`` widened by ``pad`` of the span (a flat or non-finite range gets a sensible one)."""
    lo, hi = float(lo), float(hi)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return 0.0, 1.0
    span = hi - lo if hi > lo else max(abs(hi), 1e-12)
    return lo - pad * span, hi + pad * span


def set_range(rng: Range1d, lim: tuple[float, float]) -> None:
    """Set a range (and what its reset tool returns to), if it differs."""
    lo, hi = float(lim[0]), float(lim[1])
    if (rng.start, rng.end, rng.reset_start, rng.reset_end) != (lo, hi, lo, hi):
        rng.update(start=lo, end=hi, reset_start=lo, reset_end=hi)


def plain_figure(title: str, height: int, x_label: str | None, y_label: str | None, *, tools: str = TOOLS,
                 **kw: Any) -> figure:
    """A stretch-width canvas figure with grid, axis labels (units in brackets) and the toolbar on the right.

    Canvas, not WebGL: the plots hold a few thousand points, which canvas draws in a few ms, while WebGL
    without a GPU (headless, VMs, many laptops' software GL) spends ~80 ms per plot on every repaint.
    """
    fig = figure(title=title, height=height, sizing_mode="stretch_width", tools=tools, toolbar_location="right",
                 output_backend="canvas", **kw)
    fig.xaxis.axis_label = x_label
    fig.yaxis.axis_label = y_label
    fig.toolbar.logo = None
    fig.title.text_font_size = "12px"
    return fig


def angle_figure(state: SessionState, title: str, height: int, y_label: str | None, *, x_label: bool = True,
                 z: int = 19, **kw: Any) -> figure:
    """A figure on the session's shared pinion-angle axis: labelled ticks every 90 deg (readable at any width), a
    minor tick and a light grid line at every mesh period (``360/z`` deg), where one tooth enters mesh."""
    fig = plain_figure(title, height, ANGLE_LABEL if x_label else None, y_label, x_range=angle_range(state),
                       **ANGLE_BORDERS, **kw)
    fig.xaxis.ticker = FixedTicker(ticks=[0.0, 90.0, 180.0, 270.0, 360.0],
                                   minor_ticks=[360.0 * j / z for j in range(z + 1)])
    fig.xaxis.formatter = PrintfTickFormatter(format="%.0f")
    fig.xgrid.minor_grid_line_color = "#e5e5e5"
    return fig


def derived_glyphs(figs: Sequence[Model], keep: Sequence[Model] = ()) -> None:
    """Let the browser derive the non-selection and muted look of every glyph of ``figs`` (``"auto"``).

    ``figure.line`` & co. build both as explicit copies of the glyph: two more Bokeh models per renderer to build,
    send and walk with every page and every patch, for looks these views never show (no selection on their
    sources; the legends hide, they do not mute). BokehJS makes the same defaults itself when one is needed. The
    renderers of the sources in ``keep`` (a tool selects in them) keep Bokeh's explicit looks.
    """
    kept = {id(s) for s in keep}
    for fig in figs:
        for r in getattr(fig, "renderers", ()):
            if isinstance(r, GlyphRenderer) and id(r.data_source) not in kept:
                r.nonselection_glyph = "auto"
                r.muted_glyph = "auto"


def hover(renderers: Sequence[Model], tooltips: list[tuple[str, str]], mode: str = "mouse") -> HoverTool:
    """A hover tool for ``renderers`` (labels with units)."""
    return HoverTool(renderers=list(renderers), tooltips=tooltips, mode=mode)


class FigureView(pn.viewable.Viewer):
    """A view of ``state.result`` drawn in plain Bokeh figures.

    Subclasses give :meth:`_structure` (what, when it changes, needs new figures), :meth:`_build` (the
    figures, their sources made by :meth:`source`) and :meth:`_refresh` (the data, written with :meth:`put`).
    A result with the same structure only rewrites the sources whose content key changed.
    """

    _watch: tuple[str, ...] = ("result",)
    _selected: tuple[str, ...] = ()
    """The sources in which a tool of the view selects: each keeps a Selection of its own, and its renderers Bokeh's
    explicit non-selected and muted looks (every other glyph leaves them to the browser: :func:`derived_glyphs`)."""

    def __init__(self, state: SessionState, **params: Any) -> None:
        super().__init__(**params)
        self.state = state
        self._key: Hashable = None
        self._sources: dict[str, ColumnDataSource] = {}
        self._last: dict[str, tuple[Any, ...]] = {}
        self._writing = False
        self._shown = False
        self._message = pn.pane.Alert("", alert_type="warning", sizing_mode="stretch_width")   # in _holder when shown
        self._panes: list[pn.pane.Bokeh] = []
        self._holder = pn.Column(sizing_mode="stretch_width")
        self._controls: list[pn.viewable.Viewable] = []
        state.param.watch(self._on_change, list(self._watch))
        state.param.watch(self._on_focus, ["focus"])

    # subclasses -------------------------------------------------------------------------------------
    def _structure(self, res: StudyResult) -> Hashable:
        raise NotImplementedError

    def _build(self, res: StudyResult) -> list[Model]:
        raise NotImplementedError

    def _refresh(self, res: StudyResult) -> None:
        raise NotImplementedError

    def _emphasise(self, res: StudyResult) -> None:
        """Follow ``state.focus`` (glyph alphas and the like; no rebuild). Called after every refresh too."""

    # machinery --------------------------------------------------------------------------------------
    def source(self, name: str, columns: Sequence[str]) -> ColumnDataSource:
        """A new, empty data source ``<name>:source`` with ``columns`` (filled by :meth:`put`)."""
        parts = session_parts(self.state)
        shared = {} if name in self._selected else {"selected": parts["selection"]}
        src = ColumnDataSource({c: [] for c in columns}, name=f"{name}:source", selection_policy=parts["policy"], **shared)
        self._sources[name] = src
        self._last.pop(name, None)
        return src

    def fixed(self, **columns: Any) -> ColumnDataSource:
        """An unnamed source holding ``columns`` as they are (drawing data that never changes: zones, frames,
        labels): as a glyph's literal data would, but on the session's shared :class:`Selection` and selection
        policy."""
        parts = session_parts(self.state)
        return ColumnDataSource(columns, selected=parts["selection"], selection_policy=parts["policy"])

    def put(self, name: str, key: tuple[Any, ...], compute: Callable[[], dict[str, Any]]) -> bool:
        """Write ``compute()`` into source ``name`` unless ``key`` equals the key of its current data.

        Only the columns whose values changed are sent (:mod:`.column_data`): a new damping ratio re-sends the
        waveforms' values, not their angle grid and tooth numbers.

        ``key`` holds what the data are made of (objects compared by identity and kept alive with the key,
        so an identity is never reused while it is compared). Returns whether anything was sent (False as well when
        every column equals what the source holds).
        """
        old = self._last.get(name)
        if old is not None and len(old) == len(key) and all(a is b or _eq(a, b) for a, b in zip(old, key, strict=True)):
            return False
        data = compute()
        src = self._sources[name]
        self._writing = True
        try:
            wrote = write_columns(src, data)
        finally:
            self._writing = False
        self._last[name] = key
        return wrote

    def invalidate(self, name: str) -> None:
        """Forget the key of source ``name`` (its next :meth:`put` writes)."""
        self._last.pop(name, None)

    def _on_change(self, *_: Any) -> None:
        if self._shown:   # a view on a tab never opened does no work; it draws when first shown
            self.update()

    def _on_focus(self, *_: Any) -> None:
        res = self.state.result
        if not self._shown or self._key is None or res is None:
            return
        try:
            with unlocked():
                self._emphasise(res)
        except Exception:  # noqa: BLE001 - a view must never put a traceback on the page
            log.exception("%s: focus failed", type(self).__name__)

    def _first_show(self) -> None:
        """Called by ``__panel__``: from now on the view follows the state."""
        self._shown = True
        if self._key is None:
            self.update()

    def update(self) -> None:
        """Show the current result: new figures on a structural change, else new data where it changed."""
        res = self.state.result
        if res is None:
            return
        try:
            with unlocked():   # widget callbacks run without the document lock: let Panel dispatch our model edits
                key = self._structure(res)
                if key != self._key:
                    self._sources, self._last = {}, {}
                    figs = self._build(res)
                    derived_glyphs(figs, keep=[self._sources[n] for n in self._selected if n in self._sources])
                    share_parts(self.state, figs)
                    self._refresh(res)
                    self._emphasise(res)
                    self._show(figs)
                    self._key = key
                else:
                    self._refresh(res)
                    self._emphasise(res)
            self._say(None)
        except Exception as e:  # noqa: BLE001 - a view must never put a traceback on the page
            log.exception("%s failed", type(self).__name__)
            self._key = None
            self._say(f"This view could not be drawn ({type(e).__name__}: {md(e)}); the rest of the page is unaffected.")

    def _say(self, text: str | None) -> None:
        """Show ``text`` above the view's figures, or no message (``None``). The message is in the page's document
        only while it is shown: a hidden pane would still be a model of every page."""
        kept = [o for o in self._holder.objects if o is not self._message]
        if text is not None:
            self._message.object = text
            self._holder.objects = [self._message, *kept]
        elif len(kept) != len(self._holder.objects):
            self._holder.objects = kept

    def _show(self, figs: list[Model]) -> None:
        if len(figs) == len(self._panes):
            for pane, fig in zip(self._panes, figs, strict=True):
                pane.object = fig
        else:
            self._panes = [pn.pane.Bokeh(f, sizing_mode="stretch_width") for f in figs]
            self._holder.objects = list(self._panes)

    @property
    def panes(self) -> list[pn.Column]:
        """What to mark ``loading`` during a slow change: the column holding the figures (Panel's Bokeh pane
        itself cannot show a loading spinner: it fails on the figure's style sheets)."""
        return [self._holder]

    def parts(self) -> list[pn.viewable.Viewable]:
        """The view's controls, message and figures, for a layout to hold without a column of their own (each Panel
        layout is one more Bokeh model on the page); from now on the view follows the state."""
        self._first_show()
        return [*self._controls, self._holder]

    def __panel__(self) -> pn.viewable.Viewable:
        return pn.Column(*self.parts(), sizing_mode="stretch_width")


def _eq(a: Any, b: Any) -> bool:
    try:
        return bool(a == b)
    except (TypeError, ValueError):   # arrays and the like: identity only
        return False
