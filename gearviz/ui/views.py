"""The linked physics views: mesh stiffness, waveform and spectrum over one pinion revolution.

Every view reads :attr:`SessionState.result <gearviz.ui.state.SessionState.result>` and nothing else: no
numbers of its own, no physics. What they derive for display (k_t sampled on a grid, the Eq. 10 table, the
amplitude spectrum of the displayed signal) comes from core functions applied to objects of the result, and
lives in the few cached helpers at the top of this module (:func:`stiffness_curve`, :func:`reduction`,
:func:`spectrum`) so no view repeats another one's work.

Linking: the stiffness view, the waveform view and the pit editor's tooth strip share one pinion-angle
range per session (:func:`~gearviz.ui.figures.angle_range`), so a zoom on one zooms the others and a spike
lines up with the tooth that causes it; the waveform plots also share their y range (one scale for all
conditions). The spectrum zoom shows all conditions on one axis.

Updates (:class:`~gearviz.ui.figures.FigureView`): a new result whose *structure* (condition names, Z1,
units) is unchanged rewrites only the data sources whose content changed; a damping change, for instance,
leaves the stiffness figure untouched. A structural change builds new figures.
"""

from __future__ import annotations

import logging
import math
import weakref
from collections.abc import Callable, Hashable
from functools import lru_cache
from typing import Any

import numpy as np
import panel as pn
import param
from bokeh.models import BasicTicker, ColorBar, FactorRange, Legend, LegendItem, LinearColorMapper
from bokeh.palettes import Reds256

from ..pipeline import StudyResult
from ..signals import SIGNAL_LABELS as _SIGNAL_LABELS
from ..signals import amplitude_spectrum, order_spectrum
from ..stiffness import MeshStiffness, ReductionTable, reduction_table, sample_revolution
from . import measured_overlay
from .figures import FigureView, angle_figure, hover, padded, plain_figure, set_range, shared_range

log = logging.getLogger("gearviz.ui")

__all__ = ["condition_color", "stiffness_curve", "reduction", "spectrum", "signal_curve",
           "StiffnessView", "WaveformView", "SpectrumView"]

PALETTE = ("#4d4d4d", "#e6a100", "#e0601b", "#b2182b", "#762a83", "#2166ac", "#1b7837", "#8c510a")

SIGNAL_LABELS = {"y1": "y1 − y1,static", **_SIGNAL_LABELS}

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


_AMPLITUDES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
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
    return _memo(_AMPLITUDES, owner, (signal, unit), compute)




def _teeth_text(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    sa = a.astype(str)
    return np.where(b >= 0, np.char.add(np.char.add(sa, " + "), b.astype(str)), sa)


def _legend(fig: Any, items: list[LegendItem]) -> None:
    """A one-line legend between title and frame (never over the data); click an entry to hide it."""
    fig.add_layout(Legend(items=items, orientation="horizontal", click_policy="hide", label_text_font_size="11px",
                          margin=0, padding=2, spacing=12, border_line_alpha=0), "above")


# ---------------------------------------------------------------------------------------------------
# Mesh stiffness
# ---------------------------------------------------------------------------------------------------
KT_LABEL = "mesh stiffness k_t (GN/m)"
PERIOD_LABEL = "mesh period (period p starts when tooth p − 1 enters mesh)"


class StiffnessView(FigureView):
    """k_t over one revolution for every condition with the single/double-pair zones, and the Eq. 10 table."""

    def _structure(self, res: StudyResult) -> Hashable:
        return (tuple(c.name for c in res.scenario.conditions), res.stiffness[0].geo)

    def _build(self, res: StudyResult) -> list[Any]:
        geo = res.stiffness[0].geo
        z = geo.pinion.Z
        names = [c.name for c in res.scenario.conditions]
        fig = angle_figure(self.state, "Mesh stiffness k_t over one pinion revolution", 330, KT_LABEL, z=z,
                           y_range=shared_range(self.state, "kt"))
        d, dbl = math.degrees(geo.mesh_angle), math.degrees(geo.double_pair_angle)
        x0 = np.arange(z) * d
        zones = fig.vstrip(x0=x0, x1=x0 + dbl, fill_color="#9ecae1", fill_alpha=0.3, line_alpha=0)
        items = []
        for i, n in enumerate(names):
            r = fig.line("angle", "k_t", source=self.source(f"kt:{n}", ("angle", "k_t", "teeth")),
                         color=condition_color(i), line_width=2, name=f"kt:{n}")
            fig.add_tools(hover([r], [("condition", n), ("pinion angle", "@angle{0.00} deg"),
                                      ("k_t", "@k_t{0.0000} GN/m"), ("teeth in mesh", "@teeth")]))
            items.append(LegendItem(label=n, renderers=[r]))
        _legend(fig, [*items, LegendItem(label="shaded: two tooth pairs in contact", renderers=[zones])])

        rows = [f"{n} · {part}" for n in names[1:] for part in ("single", "double")]
        self._cmap = LinearColorMapper(palette=Reds256[::-1], low=0.0, high=1.0)
        table = plain_figure(f"Stiffness reduction per mesh period vs '{names[0]}' (Eq. 10, cf. paper Table 2)",
                             90 + 24 * len(rows), PERIOD_LABEL, "condition · contact part", tools="save",
                             x_range=(0.5, z + 0.5), y_range=FactorRange(*reversed(rows)))
        src = self.source("eq10", ("period", "row", "zvalues", "text", "ink"))
        cells = table.rect("period", "row", 1, 1, source=src, fill_color={"field": "zvalues", "transform": self._cmap},
                           line_color="white", name="eq10")
        table.text("period", "row", text="text", text_color="ink", source=src, text_align="center",
                   text_baseline="middle", text_font_size="8pt")
        table.add_tools(hover([cells], [("mesh period", "@period"), ("condition · part", "@row"),
                                        ("Eq. 10 reduction δ", "@zvalues{0.00} %")]))
        table.add_layout(ColorBar(color_mapper=self._cmap, title="δ (%)", width=12, ticker=BasicTicker()), "right")
        table.xaxis.ticker = list(range(1, z + 1))
        table.grid.visible = False
        return [fig, table]

    def _refresh(self, res: StudyResult) -> None:
        data = [stiffness_curve(ks) for ks in res.stiffness]
        hi = max(float(d[1].max()) for d in data)
        lo = min(float(d[1].min()) for d in data)
        set_range(shared_range(self.state, "kt"), padded(min(lo, 0.85 * hi), hi))
        for c, ks, (deg, k, a, b) in zip(res.scenario.conditions, res.stiffness, data, strict=True):
            self.put(f"kt:{c.name}", (ks,), lambda deg=deg, k=k, a=a, b=b: {"angle": deg, "k_t": k, "teeth": _teeth_text(a, b)})
        self.put("eq10", tuple(res.stiffness), lambda: self._cells(res))

    def _cells(self, res: StudyResult) -> dict[str, list]:
        """Eq. 10 cells: period, row, δ [%], its label and the label's ink (white on dark cells)."""
        ref = res.stiffness[0]
        rows, cols, vals = [], [], []
        for cond, ks in list(zip(res.scenario.conditions, res.stiffness, strict=True))[1:]:
            t = reduction(ks, ref)
            for part, v in (("single", t.single), ("double", t.double)):
                rows += [f"{cond.name} · {part}"] * len(v)
                cols += list(range(1, len(v) + 1))
                vals += [float(x) for x in v]
        top = max(1.0, max(vals, default=1.0))
        self._cmap.update(low=0.0, high=top)
        return {"period": cols, "row": rows, "zvalues": vals, "text": [f"{v:.1f}" if v >= 0.05 else "" for v in vals],
                "ink": ["white" if v > 0.55 * top else "black" for v in vals]}


# ---------------------------------------------------------------------------------------------------
# Waveform
# ---------------------------------------------------------------------------------------------------
SIGNAL_BUTTONS = {"y1": "y1", **_SIGNAL_LABELS}


class WaveformView(FigureView):
    """y1 or RAW/RES/DIFF/FSB per condition over one revolution, on the stiffness view's angle axis.

    Overlaid in one figure (legend: click a condition to hide it), or one small plot per condition; either
    way on one common y range (so growth with damage reads directly) and linked in x with the stiffness
    view. Switching the signal type rewrites data and labels in place.
    """

    _watch = ("result", "signal", "measured")

    arrangement = param.Selector(default="overlaid", objects=["overlaid", "one per condition"],
                                 doc="All conditions in one figure, or a figure per condition")

    def __init__(self, state: Any, **params: Any) -> None:
        super().__init__(state, **params)
        self._figs: list[Any] = []
        self._hovers: list[Any] = []
        self.param.watch(self._on_change, ["arrangement"])
        self._controls = [pn.Row(
            pn.widgets.RadioButtonGroup.from_param(
                state.param.signal, label="signal", options={v: k for k, v in SIGNAL_BUTTONS.items()},
                color="primary", variant="outline", width=360),
            pn.widgets.RadioButtonGroup.from_param(self.param.arrangement, color="default",
                                                   variant="outline", width=280, css_classes=["gv-wave-arrangement"]),
            sizing_mode="stretch_width")]

    def _structure(self, res: StudyResult) -> Hashable:
        return (tuple(c.name for c in res.scenario.conditions), res.stiffness[0].geo.pinion.Z, self.arrangement)

    def _build(self, res: StudyResult) -> list[Any]:
        z = res.stiffness[0].geo.pinion.Z
        conds = res.scenario.conditions
        overlaid = self.arrangement == "overlaid"
        self._figs, self._hovers = [], [None] * len(conds)
        items: list[LegendItem] = [None] * len(conds)
        fig = None
        # overlaid: drawn from the last condition to the first, so the healthy trace is never hidden
        for i in (reversed(range(len(conds))) if overlaid else range(len(conds))):
            cond = conds[i]
            last = i == len(conds) - 1   # one x label under the stack of small multiples
            if fig is None or not overlaid:
                fig = angle_figure(self.state, cond.name, 320 if overlaid else (200 if last else 170), None,
                                   x_label=overlaid or last, z=z, y_range=shared_range(self.state, "wave"))
                if not overlaid:
                    fig.yaxis.ticker.desired_num_ticks = 4
                self._figs.append(fig)
            r = fig.line("angle", "w", source=self.source(f"wave:{cond.name}", ("angle", "w", "tooth")),
                         color=condition_color(i), line_width=1.5, name=f"wave:{cond.name}")
            tool = hover([r], [], mode="vline" if not overlaid else "mouse")
            fig.add_tools(tool)
            self._hovers[i] = tool
            items[i] = LegendItem(label=cond.name, renderers=[r])
        if overlaid:
            _legend(self._figs[0], items)
        measured_overlay.add_to_waveform(self, self._figs[0])   # the measured record, on its own y axis
        return list(self._figs)

    def _source(self, res: StudyResult, i: int) -> Any:
        return res.records[i] if self.state.signal == "y1" else res.signals[0][i]

    def _refresh(self, res: StudyResult) -> None:
        sig = self.state.signal
        n = len(res.scenario.conditions)
        z = res.stiffness[0].geo.pinion.Z
        ys = [signal_curve(res, i, sig)[1] for i in range(n)]
        set_range(shared_range(self.state, "wave"), padded(min(float(y.min()) for y in ys), max(float(y.max()) for y in ys)))
        label = SIGNAL_LABELS[sig]
        what = label + (" (static deflection removed)" if sig == "y1" else "")
        for i, cond in enumerate(res.scenario.conditions):
            def columns(i: int = i) -> dict[str, Any]:
                deg, y = signal_curve(res, i, sig)
                return {"angle": deg, "w": y, "tooth": np.minimum((deg // (360.0 / z)).astype(int), z - 1)}
            self.put(f"wave:{cond.name}", (self._source(res, i), sig), columns)
            tips = [("condition", cond.name), ("pinion angle", "@angle{0.00} deg"), (f"{label}", "@w{0.0000} nm"),
                    ("tooth entered last", "@tooth")]
            if self._hovers[i].tooltips != tips:
                self._hovers[i].tooltips = tips
        titles = ([f"Vibration {what} of every condition over one pinion revolution"] if len(self._figs) == 1
                  else [f"{c.name}: {what}" for c in res.scenario.conditions])
        for fig, title in zip(self._figs, titles, strict=True):
            if fig.title.text != title:
                fig.title.text = title
            if fig.yaxis[0].axis_label != f"{label} (nm)":
                fig.yaxis[0].axis_label = f"{label} (nm)"
        measured_overlay.refresh_waveform(self, res)


# ---------------------------------------------------------------------------------------------------
# Spectrum
# ---------------------------------------------------------------------------------------------------
class SpectrumView(FigureView):
    """Full amplitude spectrum (all conditions) and a zoom around mesh harmonic h with sideband markers.

    The zoom draws every condition's spectral lines side by side (dodged by a fraction of the line spacing;
    the hover shows the true frequency) on one shared axis, so the conditions are linked by construction.
    """

    _watch = ("result", "signal", "measured")

    unit = param.Selector(default="Hz", objects=["Hz", "order"], doc="Frequency axis: Hz or pinion shaft orders")
    harmonic = param.Integer(default=1, bounds=(1, 50), doc="Mesh harmonic h of the zoom")
    sidebands = param.Integer(default=3, bounds=(1, 10), doc="Sideband markers k = 1 … K around f_m·h")

    def __init__(self, state: Any, **params: Any) -> None:
        super().__init__(state, **params)
        self.param.watch(self._on_change, ["unit", "harmonic", "sidebands"])
        self._controls = [pn.Row(
            pn.widgets.RadioButtonGroup.from_param(self.param.unit, options={"Hz": "Hz", "shaft orders": "order"},
                                                   color="primary", variant="outline", width=200),
            pn.widgets.IntInput.from_param(self.param.harmonic, label="mesh harmonic h", width=140,
                                           description="Zoom around f_m·h"),
            pn.widgets.IntInput.from_param(self.param.sidebands, label="sideband markers K", width=140,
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

    def _x_label(self) -> str:
        return "frequency (Hz)" if self.unit == "Hz" else "pinion shaft order (-)"

    def _source_of(self, res: StudyResult, i: int) -> Any:
        return res.records[i] if self.state.signal == "y1" else res.signals[0][i]

    def _build(self, res: StudyResult) -> list[Any]:
        conds = res.scenario.conditions
        n = len(conds)
        u = "Hz" if self.unit == "Hz" else ""
        self._full = plain_figure("Amplitude spectrum", 270, self._x_label(), None, x_range=(0.0, 1.0), y_range=(0.0, 1.0))
        marks = self._full.vspan("x", source=self.source("specmarks", ("x",)), line_color="#888888", line_dash="dashed")
        items, self._hovers = [], []
        for i, c in enumerate(conds):
            r = self._full.line("f", "amp_full", source=self.source(f"spec:{c.name}", ("f", "amp_full")),
                                color=condition_color(i), line_width=1.5, name=f"spec:{c.name}")
            tool = hover([r], [])
            self._full.add_tools(tool)
            self._hovers.append((tool, c.name, "@f{0.00}"))
            items.append(LegendItem(label=c.name, renderers=[r]))
        _legend(self._full, [*items, LegendItem(label=f"mesh harmonics f_m·h{' (Hz)' if u else ''}", renderers=[marks])])

        self._zoomfig = plain_figure("Zoom around mesh harmonic h", 270, self._x_label(), None,
                                     x_range=(0.0, 1.0), y_range=(0.0, 1.0))
        centre = self._zoomfig.vspan("x", source=self.source("zoomcentre", ("x",)), line_color="#d62728",
                                     line_dash="dashed", line_width=1.5)
        bands = self._zoomfig.vspan("x", source=self.source("zoombands", ("x",)), line_color="#2ca02c",
                                    line_dash="dotted", line_width=1.5)
        items = []
        for i, c in enumerate(conds):
            r = self._zoomfig.segment("x", "y0", "x", "y1", source=self.source(f"zoom:{c.name}", ("x", "y0", "y1", "line")),
                                      color=condition_color(i), line_width=max(2, 12 // n), name=f"zoom:{c.name}")
            tool = hover([r], [])
            self._zoomfig.add_tools(tool)
            self._hovers.append((tool, c.name, "@line{0.00}"))
            items.append(LegendItem(label=c.name, renderers=[r]))
        _legend(self._zoomfig, [*items, LegendItem(label="f_m·h", renderers=[centre]),
                                LegendItem(label="f_m·h ± k·f_s", renderers=[bands])])
        measured_overlay.add_to_spectrum(self, self._full, self._zoomfig)   # the measured record, own y axes
        return [self._full, self._zoomfig]

    def _refresh(self, res: StudyResult) -> None:
        sig, unit = self.state.signal, self.unit
        conds = res.scenario.conditions
        n = len(conds)
        fm, fsh = self._scale(res)
        hmax = res.scenario.dynamics_params().max_harmonic
        band = fm * (hmax + 0.5)
        specs = [spectrum(res, i, sig, unit) for i in range(n)]
        top = max(float(a[(f > 0) & (f <= band)].max(initial=0.0)) for f, a in specs)
        set_range(self._full.x_range, (0.0, band))
        set_range(self._full.y_range, (0.0, 1.08 * top if top > 0 else 1.0))
        self.put("specmarks", (fm, hmax), lambda: {"x": fm * np.arange(1, hmax + 1)})
        for i, (c, (f, a)) in enumerate(zip(conds, specs, strict=True)):
            self.put(f"spec:{c.name}", (self._source_of(res, i), sig, unit), lambda f=f, a=a: {"f": f, "amp_full": a})
        # zoom
        k, h = self.sidebands, self.harmonic
        centre = fm * h
        lo, hi = centre - (k + 1) * fsh, centre + (k + 1) * fsh
        ztop = 0.0
        for i, (c, (f, a)) in enumerate(zip(conds, specs, strict=True)):
            sel = (f >= lo) & (f <= hi)
            ztop = max(ztop, float(a[sel].max(initial=0.0)))

            def columns(f: np.ndarray = f, a: np.ndarray = a, sel: np.ndarray = sel, i: int = i) -> dict[str, Any]:
                step = f[1] - f[0]
                x = f[sel] + (i - (n - 1) / 2) * 0.8 * step / n
                return {"x": x, "y0": np.zeros(x.size), "y1": a[sel], "line": f[sel]}
            self.put(f"zoom:{c.name}", (self._source_of(res, i), sig, unit, h, k), columns)
        set_range(self._zoomfig.x_range, (lo, hi))
        set_range(self._zoomfig.y_range, (0.0, 1.1 * ztop if ztop > 0 else 1.0))
        kk = np.arange(1, k + 1)
        self.put("zoomcentre", (centre,), lambda: {"x": np.array([centre])})
        self.put("zoombands", (centre, fsh, k), lambda: {"x": np.concatenate([centre - kk * fsh, centre + kk * fsh])})
        # texts follow the signal and the unit
        label = f"{SIGNAL_LABELS[sig]} amplitude (nm)"
        what = "Hz" if unit == "Hz" else "shaft orders"
        titles = ((self._full, f"Amplitude spectrum of {SIGNAL_LABELS[sig]} against {what} (dashed: mesh harmonics f_m·h)"),
                  (self._zoomfig, f"{SIGNAL_LABELS[sig]} around f_m·{h}: red f_m·h, green f_m·h ± k·f_s"))
        for fig, title in titles:
            if fig.title.text != title:
                fig.title.text = title
            if fig.yaxis[0].axis_label != label:
                fig.yaxis[0].axis_label = label
        measured_overlay.refresh_spectrum(self, res, band, (lo, hi), float(specs[0][0][1] - specs[0][0][0]))
        xu = "Hz" if unit == "Hz" else "order"
        for tool, name, field in self._hovers:
            tips = [("condition", name), (f"{'frequency' if unit == 'Hz' else 'shaft order'}", f"{field} {xu}"),
                    (label, "@amp_full{0.0000}" if field == "@f{0.00}" else "@y1{0.0000}")]
            if tool.tooltips != tips:
                tool.tooltips = tips
