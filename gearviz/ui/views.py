"""The linked physics views: mesh stiffness, waveform and spectrum over one pinion revolution.

Every view reads :attr:`SessionState.result <gearviz.ui.state.SessionState.result>` and nothing else: no
numbers of its own, no physics. What they derive for display (k_t sampled on a grid, the Eq. 10 table, the
amplitude spectrum of the displayed signal) comes from core functions applied to objects of the result, and
lives in the few cached helpers at the top of this module (:func:`stiffness_curve`, :func:`reduction`,
:func:`spectrum`) so no view repeats another one's work.

Linking: the stiffness view, the waveform view and the pit editor's tooth strip share the key dimension
:data:`ANGLE` (pinion angle in degrees) and one Bokeh range object per session (:func:`shared_range`,
given to each figure by a plot hook while HoloViews builds it), so a zoom on one zooms the others and a
spike lines up with the tooth that causes it; the waveform plots also share their y range (one scale for
all conditions). The spectrum zoom shows all conditions on one axis.

Updates: each view renders HoloViews ``DynamicMap`` objects, each driven by a private refresh stream and
keyed by what it shows. A new result whose *structure* (condition names, signal type, units, Z1) is
unchanged refreshes only the plots whose data changed, and does so by writing the new columns straight
into the Bokeh data sources HoloViews made (registered by a plot hook): HoloViews' own per-frame update
costs ~40 ms per plot here, the direct write ~1 ms, and the user's zoom is kept. If a source is not
(yet) rendered or its columns differ, the DynamicMap is refreshed the ordinary way. A structural change
rebuilds the view.
"""

from __future__ import annotations

import logging
import math
import weakref
from collections.abc import Callable, Hashable
from functools import lru_cache
from typing import Any

import holoviews as hv
import numpy as np
import panel as pn
import param
from bokeh.models import Range1d
from panel.io.document import unlocked

from ..pipeline import StudyResult
from ..signals import amplitude_spectrum, order_spectrum
from ..stiffness import MeshStiffness, ReductionTable, reduction_table, sample_revolution
from .state import SessionState

hv.extension("bokeh", logo=False)
# Plain canvas, not WebGL (HoloViews' default): the plots hold a few thousand points, which canvas draws in a
# few ms, while WebGL without a GPU (headless, VMs, many laptops' software GL) spends ~80 ms per plot
# blitting every repaint. Process-wide, so every plot of the dashboard behaves the same.
hv.renderer("bokeh").webgl = False

log = logging.getLogger("gearviz.ui")

__all__ = ["ANGLE", "condition_color", "stiffness_curve", "reduction", "spectrum", "signal_curve",
           "StiffnessView", "WaveformView", "SpectrumView"]

ANGLE = hv.Dimension("angle", label="pinion angle", unit="deg")
"""Shared x dimension of every per-revolution plot (the linked axis)."""

PALETTE = ("#4d4d4d", "#e6a100", "#e0601b", "#b2182b", "#762a83", "#2166ac", "#1b7837", "#8c510a")

SIGNAL_LABELS = {"y1": "y1 − y1,static", "raw": "RAW", "res": "RES", "diff": "DIFF", "fsb": "FSB"}

POINTS_PER_PERIOD = 64


def condition_color(i: int) -> str:
    """Colour of condition ``i`` in every view (healthy reference grey, then warm colours)."""
    return PALETTE[i % len(PALETTE)]


# ---------------------------------------------------------------------------------------------------
# The derived display data, in one place (cached: MeshStiffness is hashable, signal objects by identity)
# ---------------------------------------------------------------------------------------------------
@lru_cache(maxsize=128)
def stiffness_curve(ks: MeshStiffness, points_per_period: int = POINTS_PER_PERIOD) -> tuple[np.ndarray, ...]:
    """k_t over one revolution for display.

    Parameters
    ----------
    ks
        Mesh stiffness of one condition (from ``StudyResult.stiffness``).
    points_per_period
        Uniform samples per mesh period; the jump angles are added on both sides so the steps are vertical.

    Returns
    -------
    angle_deg, k_gn, tooth_new, tooth_old
        Pinion angle [deg], k_t [GN/m], the tooth that entered last and the one before it (−1: none).
    """
    base = sample_revolution(points_per_period, ks.geo)
    jumps = ks.jump_angles
    eps = 1e-9
    th = np.unique(np.concatenate([base, np.clip(jumps - eps, 0, None), jumps + eps, [2 * math.pi - eps]]))
    th = th[th < 2 * math.pi]
    k_new, k_old, t_new, t_old = ks.contributions(th)
    return np.degrees(th), (k_new + k_old) / 1e9, t_new, t_old


@lru_cache(maxsize=128)
def reduction(damaged: MeshStiffness, perfect: MeshStiffness) -> ReductionTable:
    """Eq. 10 reduction [%] for every mesh period of a revolution, period 1 starting with tooth 0."""
    return reduction_table(damaged, perfect, start_tooth=0, n_periods=perfect.geo.pinion.Z)


_SPECTRA: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_CURVES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _memo(store: weakref.WeakKeyDictionary, owner: Any, key: Hashable, compute: Callable[[], Any]) -> Any:
    per = store.get(owner)
    if per is None:
        per = store[owner] = {}
    if key not in per:
        per[key] = compute()
    return per[key]


def signal_curve(res: StudyResult, i: int, signal: str) -> tuple[np.ndarray, np.ndarray]:
    """The displayed signal of condition ``i`` over its first revolution, sorted by pinion angle.

    ``y1`` is the simulated record minus its static deflection (time samples); RAW/RES/DIFF/FSB come from
    the first noise seed's :class:`~gearviz.signals.SignalSet` on its angle grid.

    Returns
    -------
    angle_deg, value_nm
        Pinion angle in [0, 360) [deg] and the signal [nm].
    """
    if signal == "y1":
        rec = res.records[i]
        owner: Any = rec

        def compute() -> tuple[np.ndarray, np.ndarray]:
            n = rec.samples_per_rev
            return _wrap(rec.theta[:n], (rec.y1[:n] - rec.y1_static) * 1e9)
    else:
        sig = res.signals[0][i]
        owner = sig

        def compute() -> tuple[np.ndarray, np.ndarray]:
            n = sig.angle.size // sig.n_rev
            return _wrap(sig.angle[:n], np.asarray(sig[signal][:n]) * 1e9)
    return _memo(_CURVES, owner, signal, compute)


def _wrap(theta: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    deg = np.degrees(np.mod(theta, 2 * math.pi))
    order = np.argsort(deg, kind="stable")
    return deg[order], y[order]


def spectrum(res: StudyResult, i: int, signal: str, unit: str) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of the displayed signal of condition ``i`` (whole record, seed 0).

    Parameters
    ----------
    unit
        ``"Hz"`` (:func:`~gearviz.signals.amplitude_spectrum`) or ``"order"`` (shaft orders,
        :func:`~gearviz.signals.order_spectrum`).

    Returns
    -------
    x, amp_nm
        Frequency [Hz] or shaft order [-], amplitude [nm].
    """
    if signal == "y1":
        rec = res.records[i]
        owner: Any = rec

        def values() -> tuple[np.ndarray, float, int]:
            return rec.y1 - rec.y1.mean(), rec.fs, rec.n_rev
    else:
        sig = res.signals[0][i]
        owner = sig

        def values() -> tuple[np.ndarray, float, int]:
            return np.asarray(sig[signal]), sig.fs, sig.n_rev

    def compute() -> tuple[np.ndarray, np.ndarray]:
        x, fs, n_rev = values()
        f, a = amplitude_spectrum(x, fs) if unit == "Hz" else order_spectrum(x, n_rev)
        return f, a * 1e9
    return _memo(_SPECTRA, owner, (signal, unit), compute)


# ---------------------------------------------------------------------------------------------------
# Small HoloViews helpers
# ---------------------------------------------------------------------------------------------------
def _padded(lo: float, hi: float, pad: float = 0.06) -> tuple[float, float]:
    """``(lo, hi)`` widened by ``pad`` of the span (a flat or non-finite range gets a sensible one)."""
    lo, hi = float(lo), float(hi)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return 0.0, 1.0
    span = hi - lo if hi > lo else max(abs(hi), 1e-12)
    return lo - pad * span, hi + pad * span


def _set_range(rng: Any, lim: tuple[float, float] | None) -> None:
    if lim is not None and rng is not None and hasattr(rng, "start"):
        lo, hi = float(lim[0]), float(lim[1])
        if (rng.start, rng.end) != (lo, hi):
            rng.update(start=lo, end=hi, reset_start=lo, reset_end=hi)


_SHARED_RANGES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def shared_range(state: SessionState, key: str) -> Range1d:
    """A Bokeh range shared by the plots of one session that show the same quantity (linked zoom).

    ``"angle"`` is the pinion-angle axis [deg] of the tooth strip, the stiffness and every waveform plot.
    """
    per = _SHARED_RANGES.setdefault(state, {})
    if key not in per:
        per[key] = (Range1d(start=0.0, end=360.0, bounds=(0.0, 360.0), reset_start=0.0, reset_end=360.0)
                    if key == "angle" else Range1d(start=0.0, end=1.0))
    return per[key]


def angle_range(state: SessionState) -> Range1d:
    """The pinion-angle range [deg] shared by every per-revolution plot of one session."""
    return shared_range(state, "angle")


ANGLE_BORDERS = {"plot.min_border_left": 150, "plot.min_border_right": 170}
"""Equal frame borders for every plot on the pinion-angle axis, so their frames line up on the page."""


def angle_ticks(z: int) -> list[tuple[float, str]]:
    """x ticks at the angles where the pinion's teeth enter mesh [deg] (a grid line per mesh period)."""
    d = 360.0 / z
    return [(j * d, f"{j * d:.0f}") for j in range(z + 1)]


def zones(geo: Any) -> hv.VSpans:
    """The double-pair parts of every mesh period as shaded spans [deg] (single-pair parts stay white)."""
    d, dbl = math.degrees(geo.mesh_angle), math.degrees(geo.double_pair_angle)
    x0 = np.arange(geo.pinion.Z) * d
    return hv.VSpans((x0, x0 + dbl), kdims=[hv.Dimension("zone_x0", label=ANGLE.label), "zone_x1"]).opts(
        color="#9ecae1", alpha=0.3, line_alpha=0)


def _teeth_text(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    sa = a.astype(str)
    return np.where(b >= 0, np.char.add(np.char.add(sa, " + "), b.astype(str)), sa)


class _Entry:
    """One DynamicMap of a view: its refresh stream, content key and optional direct patcher."""

    __slots__ = ("stream", "content", "last", "patch")

    def __init__(self, stream: hv.streams.Stream, content: Callable[[StudyResult], Hashable], last: Hashable,
                 patch: Callable[[StudyResult], bool] | None) -> None:
        self.stream, self.content, self.last, self.patch = stream, content, last, patch


# ---------------------------------------------------------------------------------------------------
# Base class
# ---------------------------------------------------------------------------------------------------
class _ResultView(pn.viewable.Viewer):
    """A view of ``state.result`` made of DynamicMaps, each refreshed only when its own data changed."""

    _watch: tuple[str, ...] = ("result",)
    _n_panes = 1

    def __init__(self, state: SessionState, **params: Any) -> None:
        super().__init__(**params)
        self.state = state
        self._key: Hashable = None
        self._doc: Any = None
        self._entries: list[_Entry] = []
        self._handles: dict[str, dict[str, Any]] = {}               # renderer name -> HoloViews plot handles
        self._texts: dict[str, dict[str, Any]] = {}                 # renderer name -> title / ylabel / hover label
        self._lims: dict[str, dict[str, tuple[float, float]]] = {}  # group -> {"x"|"y"|"c": range}
        self._message = pn.pane.Alert("", alert_type="warning", visible=False, sizing_mode="stretch_width")
        self._panes = [self._new_pane() for _ in range(self._n_panes)]
        self._holder = pn.Column(*self._panes, sizing_mode="stretch_width")
        self._controls: list[pn.viewable.Viewable] = []
        state.param.watch(self._on_change, list(self._watch))

    @staticmethod
    def _new_pane() -> pn.pane.HoloViews:
        return pn.pane.HoloViews(None, sizing_mode="stretch_width", linked_axes=False)

    # subclasses ------------------------------------------------------------------------------------
    def _structure(self, res: StudyResult) -> Hashable:
        """What, when it changes, needs new plots (condition names, signal type, units...)."""
        raise NotImplementedError

    def _build(self, res: StudyResult) -> tuple[Any, ...]:
        """One HoloViews object per pane, made of :meth:`_dmap` DynamicMaps (the number may vary)."""
        raise NotImplementedError

    # machinery --------------------------------------------------------------------------------------
    def _dmap(self, fn: Callable[[StudyResult], Any], content: Callable[[StudyResult], Hashable],
              patch: Callable[[StudyResult], bool] | None = None) -> hv.DynamicMap:
        """A DynamicMap of ``fn(state.result)``, refreshed when ``content(result)`` changes.

        ``patch(result)``, if given, writes the new data straight into the registered Bokeh sources and
        returns True, or returns False (nothing written) to fall back to a DynamicMap refresh.
        """
        stream = hv.streams.Counter()
        self._entries.append(_Entry(stream, content, content(self.state.result), patch))

        def cb(counter: int) -> Any:
            return fn(self.state.result)
        return hv.DynamicMap(cb, streams=[stream], cache_size=1)

    def _hook(self, prefix: str, group: str, link_angle: bool = False, link_y: str | None = None) -> Callable[[Any, Any], None]:
        """Plot hook: name the renderer ``prefix:<label>``, register its handles, apply ranges and texts.

        ``link_angle`` gives the figure the session's shared pinion-angle x range (:func:`angle_range`),
        ``link_y`` a shared y range of that name. Done here, while HoloViews builds the figure and before it
        joins the document, sharing costs nothing; Panel's ``linked_axes`` does it after the fact at ~60 ms
        per figure on this machine.
        """
        def hook(plot: Any, element: Any) -> None:
            fig = plot.state
            for axis, key in (("x_range", "angle" if link_angle else None), ("y_range", link_y)):
                if key is not None:
                    shared = shared_range(self.state, key)
                    if getattr(fig, axis) is not shared:
                        setattr(fig, axis, shared)
                    plot.handles[axis] = shared
            h = dict(plot.handles)
            name = f"{prefix}:{element.label}" if element.label else prefix
            r, src = h.get("glyph_renderer"), h.get("source")
            if r is not None:
                r.name = name
            if src is not None:
                src.name = f"{name}:source"
            self._handles[name] = h
            self._apply(name, group)
        return hook

    def _apply(self, name: str, group: str) -> None:
        """Apply the group's ranges and the renderer's texts (title, y label, hover label) to its figure."""
        h = self._handles[name]
        lims = self._lims.get(group, {})
        _set_range(h.get("x_range"), lims.get("x"))
        _set_range(h.get("y_range"), lims.get("y"))
        cm = h.get("color_mapper")
        if cm is not None and "c" in lims:
            cm.update(low=lims["c"][0], high=lims["c"][1])
        texts = self._texts.get(name)
        if not texts:
            return
        fig, yaxis, hover = h.get("plot"), h.get("yaxis"), h.get("hover")
        if "title" in texts and fig is not None and fig.title is not None and fig.title.text != texts["title"]:
            fig.title.text = texts["title"]
        if "ylabel" in texts and yaxis is not None and yaxis.axis_label != texts["ylabel"]:
            yaxis.axis_label = texts["ylabel"]
        if "hover" in texts and hover is not None and isinstance(hover.tooltips, list):
            field, label = texts["hover"]
            tips = [(label if f == field else lab, f) for lab, f in hover.tooltips]
            if tips != hover.tooltips:
                hover.tooltips = tips

    def _write(self, columns: dict[str, dict[str, Any]], group: str) -> bool:
        """Write ``{renderer name: {column: values}}`` into the registered sources, then apply ranges and texts.

        Returns False, writing nothing, unless every source is registered, attached to a document and all
        its columns are given (extra columns given are ignored).
        """
        targets = []
        for name, cols in columns.items():
            src = self._handles.get(name, {}).get("source")
            if src is None or src.document is None or not set(src.data) <= set(cols):
                return False
            targets.append((src, {k: cols[k] for k in src.data}))
        with unlocked():
            for src, cols in targets:
                src.data = cols
            for name in columns:
                self._apply(name, group)
        return True

    def _on_change(self, *_: Any) -> None:
        self.update()

    def _locked(self, fn: Callable[[], None]) -> None:
        """Run ``fn`` holding the Bokeh document lock.

        HoloViews stream callbacks (Tap, PointDraw) run outside the lock in a server session; anything that
        changes models from there must go through the document's next tick.
        """
        doc = self._doc or pn.state.curdoc
        if doc is not None and doc.session_context is not None:
            doc.add_next_tick_callback(fn)
        else:
            fn()

    def update(self) -> None:
        """Show the current result: rebuild on a structural change, else refresh what changed."""
        res = self.state.result
        if res is None:
            return
        try:
            with unlocked():   # widget callbacks run without the document lock: let Panel dispatch our model edits
                self._update(res)
            self._message.visible = False
        except Exception as e:  # noqa: BLE001 - a view must never put a traceback on the page
            log.exception("%s failed", type(self).__name__)
            self._key = None
            self._message.object = f"This view could not be drawn ({type(e).__name__}: {e}); the rest of the page is unaffected."
            self._message.visible = True

    def _update(self, res: StudyResult) -> None:
        key = self._structure(res)
        if self._doc is None and pn.state.curdoc is not None and pn.state.curdoc.session_context is not None:
            self._doc = pn.state.curdoc
        if key != self._key:
            self._entries, self._handles = [], {}
            objs = self._build(res)
            if len(objs) != len(self._panes):
                self._panes = [self._new_pane() for _ in objs]
                self._holder.objects = list(self._panes)
            for pane, obj in zip(self._panes, objs, strict=True):
                pane.object = obj
            self._key = key
        else:
            for e in self._entries:
                k = e.content(res)
                if k != e.last:
                    e.last = k
                    if e.patch is None or not e.patch(res):
                        e.stream.event()

    @property
    def panes(self) -> list[pn.pane.HoloViews]:
        """The current HoloViews panes (for loading indicators)."""
        return list(self._panes)

    def __panel__(self) -> pn.viewable.Viewable:
        if self._key is None:
            self.update()
        return pn.Column(*self._controls, self._message, self._holder, sizing_mode="stretch_width")


# ---------------------------------------------------------------------------------------------------
# Mesh stiffness
# ---------------------------------------------------------------------------------------------------
KT = hv.Dimension("k_t", label="mesh stiffness k_t", unit="GN/m")
TEETH = hv.Dimension("teeth", label="teeth in mesh")
PERIOD = hv.Dimension("period", label="mesh period (period p starts when tooth p − 1 enters mesh)")
ROW = hv.Dimension("row", label="condition · contact part")
DELTA = hv.Dimension("delta", label="Eq. 10 reduction δ", unit="%")


class StiffnessView(_ResultView):
    """k_t over one revolution for every condition with the single/double-pair zones, and the Eq. 10 table."""

    _n_panes = 2

    def _structure(self, res: StudyResult) -> Hashable:
        return (tuple(c.name for c in res.scenario.conditions), res.stiffness[0].geo)

    def _kt_columns(self, res: StudyResult) -> dict[str, dict[str, Any]]:
        data = [stiffness_curve(ks) for ks in res.stiffness]
        lo = min(float(d[1].min()) for d in data)
        hi = max(float(d[1].max()) for d in data)
        self._lims["kt"] = {"y": _padded(min(lo, 0.85 * hi), hi)}
        return {f"kt:{c.name}": {"angle": deg, "k_t": k, "teeth": _teeth_text(a, b)}
                for c, (deg, k, a, b) in zip(res.scenario.conditions, data, strict=True)}

    def _curves(self, res: StudyResult) -> hv.Overlay:
        cols = self._kt_columns(res)
        return hv.Overlay([hv.Curve((d["angle"], d["k_t"], d["teeth"]), ANGLE, [KT, TEETH], label=c.name)
                           for c, d in zip(res.scenario.conditions, cols.values(), strict=True)])

    def _cells(self, res: StudyResult) -> tuple[list[int], list[str], list[float], list[str], list[str]]:
        """Eq. 10 cells: period, row, δ [%], its label and the label's ink (white on dark cells)."""
        ref = res.stiffness[0]
        rows, cols, vals = [], [], []
        for cond, ks in list(zip(res.scenario.conditions, res.stiffness, strict=True))[1:]:
            t = reduction(ks, ref)
            for part, v in (("single", t.single), ("double", t.double)):
                rows += [f"{cond.name} · {part}"] * len(v)
                cols += list(range(1, len(v) + 1))
                vals += list(v)
        top = max(1.0, max(vals, default=1.0))
        self._lims["eq10"] = {"c": (0.0, top)}
        text = [f"{v:.1f}" if v >= 0.05 else "" for v in vals]
        ink = ["white" if v > 0.55 * top else "black" for v in vals]
        return cols, rows, vals, text, ink

    def _table(self, res: StudyResult) -> hv.Overlay:
        cols, rows, vals, text, ink = self._cells(res)
        return (hv.HeatMap((cols, rows, vals), [PERIOD, ROW], DELTA)
                * hv.Labels((cols, rows, text, ink), [PERIOD, ROW], ["text", "ink"]))

    def _patch_table(self, res: StudyResult) -> bool:
        """New δ values into the heat map and label sources, cell by cell in their own (sorted) order."""
        heat, labels = self._handles.get("eq10", {}).get("source"), self._handles.get("eq10text", {}).get("source")
        if heat is None or labels is None or "zvalues" not in heat.data or "text" not in labels.data:
            return False
        cols, rows, vals, text, ink = self._cells(res)
        cell = {(int(p), r): k for k, (p, r) in enumerate(zip(cols, rows, strict=True))}
        try:
            hk = [cell[(int(p), r)] for p, r in zip(heat.data["period"], heat.data["row"], strict=True)]
            lk = [cell[(int(p), r)] for p, r in zip(labels.data["period"], labels.data["row"], strict=True)]
        except KeyError:
            return False
        hd = dict(heat.data)
        hd["zvalues"] = np.array([vals[k] for k in hk])
        if "delta" in hd:
            hd["delta"] = [DELTA.pprint_value(vals[k]) for k in hk]
        ld = dict(labels.data)
        ld["text"] = [text[k] for k in lk]
        if "ink" in ld:
            ld["ink"] = [ink[k] for k in lk]
        if "text_color" in ld:
            ld["text_color"] = [ink[k] for k in lk]
        return self._write({"eq10": hd, "eq10text": ld}, "eq10")

    def _build(self, res: StudyResult) -> tuple[Any, ...]:
        geo = res.stiffness[0].geo
        names = [c.name for c in res.scenario.conditions]
        palette = hv.Cycle([condition_color(i) for i in range(len(names))])
        curves = self._dmap(self._curves, lambda r: r.stiffness,
                            lambda r: self._write(self._kt_columns(r), "kt")).opts(hv.opts.Curve(
                                color=palette, tools=["hover"], responsive=True, height=300, show_grid=True,
                                line_width=2, hooks=[self._hook("kt", "kt", link_angle=True)]))
        plot = (zones(geo) * curves).opts(hv.opts.Overlay(
            title="Mesh stiffness k_t over one pinion revolution (shaded: two tooth pairs in contact)",
            legend_position="top_right", legend_cols=len(names), responsive=True, height=320, xlim=(0, 360),
            xticks=angle_ticks(geo.pinion.Z), legend_opts={"background_fill_alpha": 0.85},
            xlabel=f"{ANGLE.label} ({ANGLE.unit})", ylabel=f"{KT.label} ({KT.unit})", backend_opts=ANGLE_BORDERS))
        n_rows = 2 * (len(names) - 1)
        table = self._dmap(self._table, lambda r: r.stiffness, self._patch_table).opts(
            hv.opts.HeatMap(cmap="Reds", colorbar=True, tools=["hover"], responsive=True, height=90 + 24 * n_rows,
                            xticks=list(range(1, geo.pinion.Z + 1)), invert_yaxis=True, hooks=[self._hook("eq10", "eq10")],
                            title=f"Stiffness reduction per mesh period vs '{names[0]}' (Eq. 10, cf. paper Table 2)"),
            hv.opts.Labels(text_font_size="8pt", text_color="ink", hooks=[self._hook("eq10text", "eq10")]))
        return plot, table


# ---------------------------------------------------------------------------------------------------
# Waveform
# ---------------------------------------------------------------------------------------------------
TOOTH = hv.Dimension("tooth", label="tooth entered last")
SIGNAL_BUTTONS = {"y1": "y1", "raw": "RAW", "res": "RES", "diff": "DIFF", "fsb": "FSB"}


class WaveformView(_ResultView):
    """y1 or RAW/RES/DIFF/FSB per condition over one revolution, on the stiffness view's angle axis.

    One small plot per condition, all on one common y range (so growth with damage reads directly) and
    linked in x with the stiffness view. Switching the signal type rewrites data and labels in place.
    """

    _watch = ("result", "signal")

    def __init__(self, state: SessionState, **params: Any) -> None:
        super().__init__(state, **params)
        self._controls = [pn.widgets.RadioButtonGroup.from_param(
            state.param.signal, name="signal", options={v: k for k, v in SIGNAL_BUTTONS.items()},
            button_type="primary", button_style="outline", width=360)]

    def _structure(self, res: StudyResult) -> Hashable:
        return (tuple(c.name for c in res.scenario.conditions), res.stiffness[0].geo.pinion.Z)

    def _source(self, res: StudyResult, i: int) -> Any:
        return res.records[i] if self.state.signal == "y1" else res.signals[0][i]

    def _common_y(self, res: StudyResult) -> tuple[float, float]:
        ys = [signal_curve(res, i, self.state.signal)[1] for i in range(len(res.scenario.conditions))]
        lim = _padded(min(float(y.min()) for y in ys), max(float(y.max()) for y in ys))
        self._lims["wave"] = {"y": lim}
        return lim

    def _columns(self, res: StudyResult, i: int) -> dict[str, Any]:
        sig = self.state.signal
        z = res.stiffness[0].geo.pinion.Z
        name = res.scenario.conditions[i].name
        label = SIGNAL_LABELS[sig]
        self._texts[f"wave:{name}"] = {
            "title": f"{name}: {label}" + (" (static deflection removed)" if sig == "y1" else ""),
            "ylabel": f"{label} (nm)", "hover": ("@{w}", f"{label} (nm)")}
        deg, y = signal_curve(res, i, sig)
        return {"angle": deg, "w": y, "tooth": np.minimum((deg // (360.0 / z)).astype(int), z - 1)}

    def _one(self, i: int) -> Callable[[StudyResult], hv.Curve]:
        def fn(res: StudyResult) -> hv.Curve:
            self._common_y(res)
            c = self._columns(res, i)
            return hv.Curve(tuple(c.values()), ANGLE, [WAVE, TOOTH], label=res.scenario.conditions[i].name)
        return fn

    def _patch(self, i: int) -> Callable[[StudyResult], bool]:
        def patch(res: StudyResult) -> bool:
            self._common_y(res)
            return self._write({f"wave:{res.scenario.conditions[i].name}": self._columns(res, i)}, "wave")
        return patch

    def _build(self, res: StudyResult) -> tuple[Any, ...]:
        geo = res.stiffness[0].geo
        plots = []
        for i, cond in enumerate(res.scenario.conditions):
            curve = self._dmap(self._one(i), lambda r, i=i: (id(self._source(r, i)), self._common_y(r)), self._patch(i))
            last = i == len(res.scenario.conditions) - 1   # one x label under the stack of small multiples
            plots.append(curve.opts(hv.opts.Curve(
                color=condition_color(i), tools=["hover"], responsive=True, height=200 if last else 170, show_grid=True,
                xlim=(0, 360), xticks=angle_ticks(geo.pinion.Z), xlabel=f"{ANGLE.label} ({ANGLE.unit})" if last else "",
                hooks=[self._hook("wave", "wave", link_angle=True, link_y="wave")], title=cond.name,
                backend_opts=ANGLE_BORDERS)))
        return tuple(plots)


WAVE = hv.Dimension("w", label="signal", unit="nm")


# ---------------------------------------------------------------------------------------------------
# Spectrum
# ---------------------------------------------------------------------------------------------------
class SpectrumView(_ResultView):
    """Full amplitude spectrum (all conditions) and a zoom around mesh harmonic h with sideband markers.

    The zoom draws every condition's spectral lines side by side (dodged by a fraction of the line spacing;
    the hover shows the true frequency) on one shared axis, so the conditions are linked by construction.
    """

    _watch = ("result", "signal")
    _n_panes = 2

    unit = param.Selector(default="Hz", objects=["Hz", "order"], doc="Frequency axis: Hz or pinion shaft orders")
    harmonic = param.Integer(default=1, bounds=(1, 50), doc="Mesh harmonic h of the zoom")
    sidebands = param.Integer(default=3, bounds=(1, 10), doc="Sideband markers k = 1 … K around f_m·h")

    def __init__(self, state: SessionState, **params: Any) -> None:
        super().__init__(state, **params)
        self.param.watch(self._on_change, ["unit", "harmonic", "sidebands"])
        self._controls = [pn.Row(
            pn.widgets.RadioButtonGroup.from_param(self.param.unit, options={"Hz": "Hz", "shaft orders": "order"},
                                                   button_type="primary", button_style="outline", width=200),
            pn.widgets.IntInput.from_param(self.param.harmonic, name="mesh harmonic h", width=140,
                                           description="Zoom around f_m·h"),
            pn.widgets.IntInput.from_param(self.param.sidebands, name="sideband markers K", width=140,
                                           description="Markers at f_m·h ± k·f_s, k = 1 … K"),
            sizing_mode="stretch_width")]

    def _structure(self, res: StudyResult) -> Hashable:
        return (tuple(c.name for c in res.scenario.conditions), self.unit)

    def _scale(self, res: StudyResult) -> tuple[float, float]:
        """Mesh and shaft frequency in the chosen unit."""
        if self.unit == "Hz":
            r = res.records[0]
            return r.f_mesh, r.f_shaft
        return float(res.stiffness[0].geo.pinion.Z), 1.0

    def _dims(self, part: str) -> tuple[hv.Dimension, hv.Dimension]:
        u = self.unit
        lab = "frequency" if u == "Hz" else "pinion shaft order"
        return (hv.Dimension(f"f_{part}_{u}", label=lab, unit="Hz" if u == "Hz" else None),
                hv.Dimension(f"amp_{part}", label="amplitude", unit="nm"))

    def _set_texts(self, res: StudyResult, prefix: str, title: str) -> None:
        lab = f"{SIGNAL_LABELS[self.state.signal]} amplitude (nm)"
        field = "@{amp_full}" if prefix == "spec" else "@{amp_zoom}"
        for c in res.scenario.conditions:
            self._texts[f"{prefix}:{c.name}"] = {"title": title, "ylabel": lab, "hover": (field, lab)}

    def _band(self, res: StudyResult) -> float:
        return self._scale(res)[0] * (res.scenario.dynamics_params().max_harmonic + 0.5)

    # full spectrum -----------------------------------------------------------------------------------
    def _full_columns(self, res: StudyResult) -> dict[str, dict[str, Any]]:
        band = self._band(res)
        specs = [spectrum(res, i, self.state.signal, self.unit) for i in range(len(res.scenario.conditions))]
        top = max(float(a[(f > 0) & (f <= band)].max(initial=0.0)) for f, a in specs)
        self._lims["spec"] = {"y": (0.0, 1.08 * top if top > 0 else 1.0)}
        fd, ad = self._dims("full")
        unit = "Hz" if self.unit == "Hz" else "shaft orders"
        self._set_texts(res, "spec", f"Amplitude spectrum of {SIGNAL_LABELS[self.state.signal]} against {unit} "
                                     "(dashed: mesh harmonics f_m·h)")
        return {f"spec:{c.name}": {fd.name: f, ad.name: a} for c, (f, a) in zip(res.scenario.conditions, specs, strict=True)}

    def _full(self, res: StudyResult) -> hv.Overlay:
        fd, ad = self._dims("full")
        cols = self._full_columns(res)
        return hv.Overlay([hv.Curve((d[fd.name], d[ad.name]), fd, ad, label=c.name)
                           for c, d in zip(res.scenario.conditions, cols.values(), strict=True)])

    # zoom --------------------------------------------------------------------------------------------
    def _window(self, res: StudyResult) -> tuple[float, float, float, float]:
        fm, fsh = self._scale(res)
        k = self.sidebands
        c = fm * self.harmonic
        return c, fsh, c - (k + 1) * fsh, c + (k + 1) * fsh

    def _zoom_columns(self, res: StudyResult) -> dict[str, dict[str, Any]]:
        fd, ad = self._dims("zoom")
        _, _, lo, hi = self._window(res)
        n = len(res.scenario.conditions)
        out, top = {}, 0.0
        for i, cond in enumerate(res.scenario.conditions):
            f, a = spectrum(res, i, self.state.signal, self.unit)
            sel = (f >= lo) & (f <= hi)
            step = f[1] - f[0]
            x = f[sel] + (i - (n - 1) / 2) * 0.8 * step / n
            top = max(top, float(a[sel].max(initial=0.0)))
            out[f"zoom:{cond.name}"] = {"x": x, "y0": np.zeros(x.size), "y1": a[sel], fd.name: x, ad.name: a[sel],
                                        "line": f[sel]}
        self._lims["zoom"] = {"x": (lo, hi), "y": (0.0, 1.1 * top if top > 0 else 1.0)}
        self._set_texts(res, "zoom", f"{SIGNAL_LABELS[self.state.signal]} around f_m·{self.harmonic}: "
                                     "red f_m·h, green f_m·h ± k·f_s")
        return out

    def _zoom(self, res: StudyResult) -> hv.Overlay:
        fd, ad = self._dims("zoom")
        line = hv.Dimension("line", label="spectral line", unit=fd.unit)
        c, fsh, _, _ = self._window(res)
        cols = self._zoom_columns(res)
        layers = [hv.Spikes((d["x"], d["y1"], d["line"]), fd, [ad, line], label=cond.name)
                  for cond, d in zip(res.scenario.conditions, cols.values(), strict=True)]
        kk = np.arange(1, self.sidebands + 1)
        marks = [hv.VLines([c], kdims=[fd]).opts(color="#d62728", line_dash="dashed", line_width=1.5),
                 hv.VLines(np.concatenate([c - kk * fsh, c + kk * fsh]), kdims=[fd]).opts(
                     color="#2ca02c", line_dash="dotted", line_width=1.5)]
        return hv.Overlay([*marks, *layers])

    def _marks_key(self, res: StudyResult) -> Hashable:
        return (self._scale(res), self.harmonic, self.sidebands)

    def _build(self, res: StudyResult) -> tuple[Any, ...]:
        n = len(res.scenario.conditions)
        palette = hv.Cycle([condition_color(i) for i in range(n)])
        fd, _ = self._dims("full")
        full = self._dmap(self._full, lambda r: (id(r), self.state.signal, self.unit),
                          lambda r: self._write(self._full_columns(r), "spec")).opts(hv.opts.Curve(
                              color=palette, tools=["hover"], responsive=True, height=260, show_grid=True,
                              hooks=[self._hook("spec", "spec")]))
        hmax = res.scenario.dynamics_params().max_harmonic
        marks = hv.VLines(self._scale(res)[0] * np.arange(1, hmax + 1), kdims=[fd]).opts(
            color="#888888", line_dash="dashed", line_width=1)
        full = (marks * full).opts(hv.opts.Overlay(
            title="Amplitude spectrum", legend_position="right", responsive=True, height=260, xlim=(0, self._band(res))))
        marks_at_build = self._marks_key(res)

        def patch_zoom(r: StudyResult) -> bool:
            return self._marks_key(r) == marks_at_build and self._write(self._zoom_columns(r), "zoom")

        zoom = self._dmap(self._zoom, lambda r: (id(r), self.state.signal, self.unit, self.harmonic, self.sidebands),
                          patch_zoom).opts(
            hv.opts.Spikes(color=palette, line_width=max(2, 12 // n), tools=["hover"], responsive=True, height=260,
                           hooks=[self._hook("zoom", "zoom")]),
            hv.opts.Overlay(title="Zoom around mesh harmonic h", legend_position="right", responsive=True, height=260,
                            show_grid=True))
        return full, zoom
