"""The spectrum view: the full amplitude spectrum of every condition and a zoom around mesh harmonic h, with the mesh
harmonics, the sidebands (index k) and the mesh and shaft frequencies written on the plots."""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import numpy as np
import panel as pn
import param
from bokeh.models import LabelSet, LegendItem

from ...pipeline import StudyResult
from ..editors.fields import FIELD_ERROR_STYLE
from ..session.text import PlainText, tip
from . import measured_overlay
from .curves import SIGNAL_LABELS, condition_color, spectrum
from .figures import FigureView, hover, plain_figure, set_range
from .lesson import PINNED_ALPHA, PINNED_DASH, Emphasis, compare_controls, pinned_pairs
from .stiffness_view import fit_to_width, legend

__all__ = ["SpectrumView"]

MINUS = "−"

BOXES = {"harmonic": ("mesh harmonic h", "Zoom around f_m·h"),
         "sidebands": ("sideband markers K", "Markers at f_m·h ± k·f_s, k = 1 … K")}
"""The zoom's number boxes: parameter → (label, tooltip)."""


def _signed(k: int) -> str:
    return f"{MINUS}{-k}" if k < 0 else f"+{k}"


def _top_labels(fig: Any, source: Any, color: str) -> None:
    """Texts of ``source`` (x, y, text), ``y`` just under the top of ``fig``'s y range (set by the view)."""
    fig.add_layout(LabelSet(x="x", y="y", text="text", source=source, text_align="center",
                            text_baseline="top", text_font_size="10px", text_color=color,
                            background_fill_color="white", background_fill_alpha=0.7))


class SpectrumView(FigureView):
    """Full amplitude spectrum (all conditions) and a zoom around mesh harmonic h with sideband markers.

    The zoom draws every condition's spectral lines side by side (dodged by a fraction of the line spacing;
    the hover shows the true frequency) on one shared axis, so the conditions are linked by construction. The
    mesh harmonic lines carry h·f_m, the sideband markers their index k, the titles f_m and f_s with units. A
    pinned baseline is drawn dashed (full spectrum) and as dashes at its line heights (zoom).
    """

    _watch = ("result", "signal", "baseline", "measured")

    unit = param.Selector(default="Hz", objects=["Hz", "order"], doc="Frequency axis: Hz or pinion shaft orders")
    harmonic = param.Integer(default=1, bounds=(1, 50), doc="Mesh harmonic h of the zoom")
    sidebands = param.Integer(default=3, bounds=(1, 10), doc="Sideband markers k = 1 … K around f_m·h")

    def __init__(self, state: Any, **params: Any) -> None:
        super().__init__(state, **params)
        self._emph = Emphasis()
        self.param.watch(self._on_change, ["unit", "harmonic", "sidebands"])
        # number boxes without bounds of their own: a value out of range is refused here, with the range, under them
        self._boxes = {name: pn.widgets.IntInput(label=label, value=getattr(self, name), width=140,
                                                 description="{}; {} = {} … {}".format(what, label.split()[-1],
                                                                                      *self.param[name].bounds))
                       for name, (label, what) in BOXES.items()}
        self._box_error = PlainText(value="", styles=FIELD_ERROR_STYLE, visible=False, sizing_mode="stretch_width",
                                    css_classes=["gv-spectrum-error"], margin=(0, 10))
        for name, box in self._boxes.items():
            box.param.watch(lambda e, n=name: self._typed(n, e.new), "value")
        self.param.watch(lambda e: setattr(self._boxes[e.name], "value", e.new), ["harmonic", "sidebands"])
        self._controls = [pn.Row(
            pn.widgets.RadioButtonGroup.from_param(self.param.unit, options={"Hz": "Hz", "shaft orders": "order"},
                                                   color="primary", variant="outline", width=200),
            *self._boxes.values(), sizing_mode="stretch_width", css_classes=["gv-spectrum-controls"]),
            self._box_error, compare_controls(state)]

    def _typed(self, name: str, value: int | None) -> None:
        """A number typed into the box of ``name``: applied when within the parameter's bounds, else refused under
        the boxes naming the range (the box shows the value kept)."""
        now = getattr(self, name)
        if value == now:
            return
        lo, hi = self.param[name].bounds
        if value is None or not lo <= value <= hi:
            label = BOXES[name][0]
            typed = "a whole number is required" if value is None else f"{value} is outside {lo} … {hi}"
            self._box_error.value = f"{label}: {typed}; kept {label.split()[-1]} = {now}"
            self._box_error.visible = True
            self._boxes[name].value = now
            return
        self._box_error.visible = False
        setattr(self, name, value)

    def _structure(self, res: StudyResult) -> Hashable:
        pairs = tuple(n for _, _, n in pinned_pairs(res, self.state.baseline)[0])
        return (tuple(c.name for c in res.scenario.conditions), self.unit, pairs)

    def _scale(self, res: StudyResult) -> tuple[float, float]:
        """Mesh and shaft frequency in the chosen unit."""
        if self.unit == "Hz":
            r = res.records[0]
            return r.f_mesh, r.f_shaft
        return float(res.stiffness[0].geo.pinion.Z), 1.0

    def _x_label(self) -> str:
        return "frequency (Hz)" if self.unit == "Hz" else "pinion shaft order (-)"

    @staticmethod
    def _owner(res: StudyResult, i: int, signal: str) -> Any:
        return res.records[i] if signal == "y1" else res.signals[0][i]

    def _build(self, res: StudyResult) -> list[Any]:
        conds = res.scenario.conditions
        n = len(conds)
        u = "Hz" if self.unit == "Hz" else ""
        pairs = pinned_pairs(res, self.state.baseline)[0]
        self._emph.clear()
        self._full = plain_figure("Amplitude spectrum", 270, self._x_label(), None, x_range=(0.0, 1.0),
                                  y_range=(0.0, 1.0))
        marks = self._full.vspan("x", source=self.source("specmarks", ("x",)), line_color="#888888", line_dash="dashed")
        _top_labels(self._full, self.source("speclabels", ("x", "y", "text")), "#555555")
        items, pins, self._hovers = [], [], []
        for i, c in enumerate(conds):
            r = self._full.line("f", "amp_full", source=self.source(f"spec:{c.name}", ("f", "amp_full")),
                                color=condition_color(i), line_width=1.5, name=f"spec:{c.name}")
            tool = hover([r], [])
            self._full.add_tools(tool)
            self._hovers.append((tool, c.name, "@f{0.00}"))
            items.append(LegendItem(label=c.name, renderers=[self._emph.add(c.name, r)]))
        for i, _, name in pairs:
            r = self._full.line("f", "amp_full", source=self.source(f"pin:spec:{name}", ("f", "amp_full")),
                                color=condition_color(i), line_width=1.2, line_dash=PINNED_DASH, name=f"pin:spec:{name}")
            r.glyph.line_alpha = PINNED_ALPHA
            pins.append(LegendItem(label=f"pinned: {name}", renderers=[self._emph.add(name, r, PINNED_ALPHA)]))
        # live entries and the markers on the first row, the pinned ones below
        legend(self._full, [*items, LegendItem(label=f"mesh harmonics h·f_m{' (Hz)' if u else ''}", renderers=[marks]),
                            *pins])

        self._zoomfig = plain_figure("Zoom around mesh harmonic h", 270, self._x_label(), None,
                                     x_range=(0.0, 1.0), y_range=(0.0, 1.0))
        centre = self._zoomfig.vspan("x", source=self.source("zoomcentre", ("x",)), line_color="#d62728",
                                     line_dash="dashed", line_width=1.5)
        bands = self._zoomfig.vspan("x", source=self.source("zoombands", ("x",)), line_color="#2ca02c",
                                    line_dash="dotted", line_width=1.5)
        _top_labels(self._zoomfig, self.source("zoomlabels", ("x", "y", "text")), "#1b5e20")
        items, pins = [], []
        for i, c in enumerate(conds):
            r = self._zoomfig.segment("x", "y0", "x", "y1", source=self.source(f"zoom:{c.name}", ("x", "y0", "y1", "line")),
                                      color=condition_color(i), line_width=max(2, 12 // n), name=f"zoom:{c.name}")
            tool = hover([r], [])
            self._zoomfig.add_tools(tool)
            self._hovers.append((tool, c.name, "@line{0.00}"))
            items.append(LegendItem(label=c.name, renderers=[self._emph.add(c.name, r)]))
        for i, _, name in pairs:
            r = self._zoomfig.scatter("x", "y1", source=self.source(f"pin:zoom:{name}", ("x", "y1", "line")), marker="dash",
                                      size=max(8, 40 // n), line_width=2, color=condition_color(i), name=f"pin:zoom:{name}")
            r.glyph.line_alpha = PINNED_ALPHA
            pins.append(LegendItem(label=f"pinned: {name}", renderers=[self._emph.add(name, r, PINNED_ALPHA)]))
        legend(self._zoomfig, [*items, LegendItem(label="h·f_m", renderers=[centre]), *pins,
                               LegendItem(label="h·f_m + k·f_s (k written on top)", renderers=[bands])])
        fit_to_width([self._full, self._zoomfig])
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
        yend = 1.15 * top if top > 0 else 1.0
        set_range(self._full.y_range, (0.0, yend))
        hs = np.arange(1, hmax + 1)
        xu = "Hz" if unit == "Hz" else "order"
        self.put("specmarks", (fm, hmax), lambda: {"x": fm * hs})
        self.put("speclabels", (fm, hmax, unit, yend), lambda: {
            "x": fm * hs, "y": [0.99 * yend] * hmax,
            "text": [f"{h}·f_m = {fm * h:.0f} Hz" if unit == "Hz" else f"{h}·f_m = order {fm * h:g}" for h in hs]})
        for i, (c, (f, a)) in enumerate(zip(conds, specs, strict=True)):
            self.put(f"spec:{c.name}", (self._owner(res, i, sig), sig, unit), lambda f=f, a=a: {"f": f, "amp_full": a})
        base = self.state.baseline
        pairs = pinned_pairs(res, base)[0]
        for _, j, name in pairs:
            self.put(f"pin:spec:{name}", (self._owner(base, j, sig), sig, unit),
                     lambda j=j: dict(zip(("f", "amp_full"), spectrum(base, j, sig, unit), strict=True)))
        # zoom
        k, h = self.sidebands, self.harmonic
        centre = fm * h
        lo, hi = centre - (k + 1) * fsh, centre + (k + 1) * fsh
        ztop = 0.0

        def lines(f: np.ndarray, a: np.ndarray, i: int) -> dict[str, Any]:
            sel = (f >= lo) & (f <= hi)
            step = f[1] - f[0]
            x = f[sel] + (i - (n - 1) / 2) * 0.8 * step / n
            return {"x": x, "y0": np.zeros(x.size), "y1": a[sel], "line": f[sel]}
        for i, (c, (f, a)) in enumerate(zip(conds, specs, strict=True)):
            ztop = max(ztop, float(a[(f >= lo) & (f <= hi)].max(initial=0.0)))
            self.put(f"zoom:{c.name}", (self._owner(res, i, sig), sig, unit, h, k), lambda f=f, a=a, i=i: lines(f, a, i))
        for i, j, name in pairs:
            def pinned(i: int = i, j: int = j) -> dict[str, Any]:
                d = lines(*spectrum(base, j, sig, unit), i)
                return {"x": d["x"], "y1": d["y1"], "line": d["line"]}
            self.put(f"pin:zoom:{name}", (self._owner(base, j, sig), sig, unit, h, k), pinned)
        set_range(self._zoomfig.x_range, (lo, hi))
        zend = 1.2 * ztop if ztop > 0 else 1.0
        set_range(self._zoomfig.y_range, (0.0, zend))
        kk = np.arange(1, k + 1)
        self.put("zoomcentre", (centre,), lambda: {"x": np.array([centre])})
        self.put("zoombands", (centre, fsh, k), lambda: {"x": np.concatenate([centre - kk * fsh, centre + kk * fsh])})
        ks = [*range(-k, 0), *range(1, k + 1)]
        self.put("zoomlabels", (centre, fsh, k, unit, zend), lambda: {
            "x": [centre + q * fsh for q in ks] + [centre], "y": [0.99 * zend] * (len(ks) + 1),
            "text": [f"k = {_signed(q)}" for q in ks]
            + [f"{h}·f_m = {centre:.1f} Hz" if unit == "Hz" else f"{h}·f_m = order {centre:g}"]})
        # texts follow the signal and the unit
        label = f"{SIGNAL_LABELS[sig]} amplitude (nm)"
        r0 = res.records[0]
        # short enough for a 900 px screen (the legends say what the lines and markers are)
        freqs = (f"f_m = {r0.f_mesh:.1f} Hz (mesh), f_s = {r0.f_shaft:.2f} Hz (pinion shaft)" if unit == "Hz" else
                 f"in shaft orders: f_m = order {fm:g} ({r0.f_mesh:.1f} Hz), f_s = order 1")
        titles = ((self._full, f"Spectrum of {SIGNAL_LABELS[sig]}{':' if unit == 'Hz' else ''} {freqs}"),
                  (self._zoomfig, f"{SIGNAL_LABELS[sig]} around {h}·f_m: sidebands k, f_s = {fsh:.2f} {xu} apart"))
        for fig, title in titles:
            if fig.title.text != title:
                fig.title.text = title
            if fig.yaxis[0].axis_label != label:
                fig.yaxis[0].axis_label = label
        measured_overlay.refresh_spectrum(self, res, band, (lo, hi), float(specs[0][0][1] - specs[0][0][0]))
        for tool, name, field in self._hovers:
            tips = [("condition", tip(name)), (f"{'frequency' if unit == 'Hz' else 'shaft order'}", f"{field} {xu}"),
                    (label, "@amp_full{0.0000}" if field == "@f{0.00}" else "@y1{0.0000}")]
            if tool.tooltips != tips:
                tool.tooltips = tips

    def _emphasise(self, res: StudyResult) -> None:
        self._emph.apply(self.state.focus)
