"""Pit editor: pick a condition and a pinion tooth, draw, drag and type its pits (SPEC §3).

* **Tooth strip** – one box per pinion tooth on the pinion-angle axis (box j spans the mesh period in which
  tooth j is the newest tooth in contact), coloured by pitted-area fraction; it shares the linked angle axis
  with the stiffness and waveform views, so the tooth sits right above the stiffness dip it causes. Tap a
  box (or use the tooth field) to select the tooth.
* **Flank** – the selected tooth's meshing flank to scale (face width × height in mm, equal axis scales):
  the involute flank from the base-circle section to the tip, the pitch line, and each pit as a circle of
  its true radius. With the point-draw tool: tap to add a pit (r = δ = 1 mm, the preset size), drag to
  move it, select it and press Backspace to delete it.
* **Table** – the same pits as numbers (u, z, radius, depth in mm); edit a cell, add or delete rows.

Every edit builds a new :class:`~gearviz.pitting.PitLayout` with :meth:`~gearviz.pitting.PitLayout.with_tooth`
and submits ``conditions=…`` once. A refused edit (overlap, outside the flank, too deep…) shows the reason
here and puts the plot and the table back to the last valid layout, which stays on screen everywhere.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Hashable, Sequence
from typing import Any

import holoviews as hv
import numpy as np
import pandas as pd
import panel as pn
import param
from bokeh import events

from ..pipeline import Condition, StudyResult
from ..pitting import PAPER_FLANK_AREA_MM2, Pit, pitted_area_fraction
from .scenario import set_value
from .state import SessionState
from .views import ANGLE, ANGLE_BORDERS, _ResultView

log = logging.getLogger("gearviz.ui")

__all__ = ["PitEditor", "pits_frame", "free_spot"]

PIT_COLUMNS = ("u_mm", "z_mm", "radius_mm", "depth_mm")
PIT_TITLES = {"u_mm": "u [mm]", "z_mm": "z [mm]", "radius_mm": "r [mm]", "depth_mm": "δ [mm]"}
Z_DIM = hv.Dimension("z_mm", label="across the face width z", unit="mm")
"""Flank axes: z across the face width, u the height along the tooth centre line from the root section (SPEC §2)."""
U_DIM = hv.Dimension("u_mm", label="height u", unit="mm")
FRACTION = hv.Dimension("pitted", label="pitted area", unit="% of flank")


def pits_frame(pits: Sequence[Pit]) -> pd.DataFrame:
    """The pits of one tooth as a table (one row per pit, columns :data:`PIT_COLUMNS`)."""
    return pd.DataFrame({c: [float(getattr(p, c)) for p in pits] for c in PIT_COLUMNS}, columns=list(PIT_COLUMNS))


def free_spot(pits: Sequence[Pit], u_mm: float, face_width_mm: float, radius_mm: float = 1.0) -> tuple[float, float]:
    """A position (u, z) for a new pit of ``radius_mm`` on the line ``u_mm`` that overlaps none of ``pits``.

    Scans across the face width, then one pit diameter above and below; falls back to the face centre
    (where the validation will explain the overlap).
    """
    for du in (0.0, 2 * radius_mm, -2 * radius_mm):
        u = u_mm + du
        for z in np.arange(radius_mm, face_width_mm - radius_mm + 1e-9, 0.25):
            if all(math.hypot(p.u_mm - u, p.z_mm - z) >= p.radius_mm + radius_mm for p in pits):
                return float(u), float(z)
    return float(u_mm), face_width_mm / 2


def _pits_from_columns(data: dict[str, Sequence[float]], x: str = "z_mm", y: str = "u_mm") -> tuple[Pit, ...]:
    zs, us = list(data.get(x, [])), list(data.get(y, []))
    n = len(zs)
    rs = list(data.get("radius_mm", [1.0] * n))
    ds = list(data.get("depth_mm", [1.0] * n))

    def num(v: Any, default: float) -> float:
        try:
            f = float(v)
        except (TypeError, ValueError):
            return default
        return f if math.isfinite(f) else default
    return tuple(Pit(u_mm=num(us[i], float("nan")), z_mm=num(zs[i], float("nan")), radius_mm=num(rs[i], 1.0),
                     depth_mm=num(ds[i], 1.0)) for i in range(n))


class PitEditor(_ResultView):
    """Tooth strip, flank drawing (PointDraw) and pit table for one condition and tooth."""

    condition = param.String(default="", doc="Name of the condition being edited")
    tooth = param.Integer(default=3, bounds=(0, None), doc="Pinion tooth being edited (0-based)")

    _watch = ("result",)
    _n_panes = 2

    def __init__(self, state: SessionState, **params: Any) -> None:
        super().__init__(state, **params)
        names = [c.name for c in state.scenario.conditions]
        if self.condition not in names:
            self.condition = names[-1]
        self._cond_select = pn.widgets.Select(name="condition", options=names, value=self.condition, width=170,
                                              css_classes=["gv-pit-condition"],
                                              description="Health condition whose pits you edit")
        self._tooth_input = pn.widgets.IntInput(name="tooth", value=self.tooth, start=0, end=self._z() - 1, width=90,
                                                css_classes=["gv-pit-tooth"],
                                                description="Pinion tooth (0-based); tooth j enters mesh at j·360°/Z1")
        self._add = pn.widgets.Button(name="add pit", button_type="primary", width=90, css_classes=["gv-pit-add"],
                                      description="Add a 1 mm pit (1 mm deep) at a free spot on the pitch line")
        self._delete = pn.widgets.Button(name="delete selected", button_type="warning", width=120, css_classes=["gv-pit-delete"],
                                         description="Delete the pits selected in the table")
        self._clear = pn.widgets.Button(name="clear tooth", button_type="light", width=100, css_classes=["gv-pit-clear"],
                                        description="Remove every pit of this tooth")
        # StaticText, not Markdown: a Markdown update makes Bokeh recompute the whole document (~0.3 s)
        self._info = pn.widgets.StaticText(value="", margin=(0, 10), sizing_mode="stretch_width")
        self._alert = pn.pane.Alert("", alert_type="danger", visible=False, sizing_mode="stretch_width",
                                    css_classes=["gv-pit-error"])
        self._table = pn.widgets.Tabulator(
            pits_frame(()), show_index=False, selectable="checkbox", width=520, height=200,
            titles=PIT_TITLES, layout="fit_columns", css_classes=["gv-pit-table"],
            editors={c: {"type": "number", "step": 0.1, "verticalNavigation": "table"} for c in PIT_COLUMNS},
            formatters={c: {"type": "money", "precision": 3, "symbol": ""} for c in PIT_COLUMNS})
        self._table.on_edit(self._on_table_edit)
        self._cond_select.param.watch(self._on_pick, "value")
        self._tooth_input.param.watch(self._on_pick, "value")
        self._add.on_click(self._on_add)
        self._delete.on_click(self._on_delete)
        self._clear.on_click(self._on_clear)
        self.param.watch(self._on_selection, ["condition", "tooth"])
        self._draw: hv.streams.PointDraw | None = None
        self._syncing = False
        self._sync_widgets()

    # ---- helpers ------------------------------------------------------------------------------------------
    def _z(self) -> int:
        return self.state.scenario.geometry().pinion.Z

    def _cond_index(self) -> int:
        names = [c.name for c in self.state.scenario.conditions]
        return names.index(self.condition) if self.condition in names else len(names) - 1

    def _current_pits(self) -> tuple[Pit, ...]:
        cond = self.state.scenario.conditions[self._cond_index()]
        t = min(self.tooth, cond.layout.Z1 - 1)
        return cond.layout.teeth[t]

    def _structure(self, res: StudyResult) -> Hashable:
        return res.stiffness[0].geo

    # ---- plots ---------------------------------------------------------------------------------------------
    def _strip_columns(self, res: StudyResult) -> dict[str, Any]:
        sc = res.scenario
        z = sc.geometry().pinion.Z
        d = 360.0 / z
        cond = sc.conditions[self._cond_index()]
        frac = pitted_area_fraction(cond.layout, sc.flank_area_mm2) * 100.0
        j = np.arange(z)
        sel = (j == self.tooth).astype(float)
        npits = np.array([len(t) for t in cond.layout.teeth])
        x0, x1 = j * d + 0.06 * d, (j + 1) * d - 0.06 * d
        self._lims["strip"] = {"c": (0.0, 60.0)}
        self._texts["strip"] = {"title": f"Pinion teeth of '{cond.name}' (tap one to edit it; colour: "
                                                      f"pitted % of the {sc.flank_area_mm2:g} mm² flank)"}
        return {"left": x0, "right": x1, "bottom": np.zeros(z), "top": np.ones(z), "angle": x0,
                "strip_y0": np.zeros(z), "strip_x1": x1, "strip_y1": np.ones(z), "pitted": frac, "tooth": j,
                "pits": npits, "sel": sel, "color": frac, "line_width": 0.5 + 3.0 * sel,
                "line_color": np.where(sel > 0, "#08306b", "#777777")}

    def _strip(self, res: StudyResult) -> hv.Overlay:
        c = self._strip_columns(res)
        rects = hv.Rectangles((c["angle"], c["strip_y0"], c["strip_x1"], c["strip_y1"], c["pitted"], c["tooth"],
                               c["pits"], c["sel"]), [ANGLE, "strip_y0", "strip_x1", "strip_y1"],
                              [FRACTION, hv.Dimension("tooth"), hv.Dimension("pits", label="pits"), "sel"])
        mid = 0.5 * (c["angle"] + c["strip_x1"])
        labels = hv.Labels((mid, np.full(mid.size, 0.5), [str(t) for t in c["tooth"]]), [ANGLE, "strip_y0"], "text")
        return rects * labels

    def _flank_columns(self, res: StudyResult) -> dict[str, Any]:
        f = pits_frame(self._current_pits())
        self._texts["flank"] = {"title": self._flank_title(res)}
        return {"z_mm": f["z_mm"].to_numpy(), "u_mm": f["u_mm"].to_numpy(), "radius": f["radius_mm"].to_numpy(),
                "radius_mm": f["radius_mm"].to_numpy(), "depth_mm": f["depth_mm"].to_numpy()}

    def _flank_title(self, res: StudyResult) -> str:
        cond = res.scenario.conditions[self._cond_index()]
        pits = self._current_pits()
        area = sum(p.area_mm2 for p in pits)
        return (f"'{cond.name}', tooth {self.tooth}: {len(pits)} pits, {area:.1f} mm² "
                f"({100 * area / res.scenario.flank_area_mm2:.1f} % of the flank), to scale")

    def _pits_element(self, res: StudyResult) -> hv.Points:
        c = self._flank_columns(res)
        return hv.Points((c["z_mm"], c["u_mm"], c["radius_mm"], c["depth_mm"]), [Z_DIM, U_DIM],
                         [hv.Dimension("radius_mm", label="radius", unit="mm"),
                          hv.Dimension("depth_mm", label="depth", unit="mm")])

    def _flank_frame(self, res: StudyResult) -> hv.Overlay:
        """The static drawing: root block, involute flank, base/pitch/tip lines with their heights."""
        geo = res.stiffness[0].geo
        t = geo.pinion
        base, pitch, tip, L = t.base_height * 1e3, t.pitch_height * 1e3, t.tip_height * 1e3, geo.L * 1e3
        root = hv.Rectangles([(0, 0, L, base)], [Z_DIM, U_DIM, "fz1", "fu1"]).opts(
            color="#d9d9d9", line_color="#999999", alpha=0.8)
        flank = hv.Rectangles([(0, base, L, tip)], [Z_DIM, U_DIM, "fz1", "fu1"]).opts(
            color="#fff7e6", line_color="#555555", line_width=1.5)
        lines = hv.Segments([(0, base, L, base), (0, pitch, L, pitch), (0, tip, L, tip)],
                            [Z_DIM, U_DIM, "lz1", "lu1"]).opts(color="#1f77b4", line_dash="dashed", line_width=1.2)
        text = hv.Labels(([L + 0.4] * 3 + [L * 0.01], [base, pitch, tip, base / 2],
                          [f"base {base:.2f} mm", f"pitch {pitch:.2f} mm", f"tip {tip:.2f} mm",
                           "root–base block (no pits in the model)"]), [Z_DIM, U_DIM], "text").opts(
            text_align="left", text_baseline="middle", text_font_size="8pt", text_color="#333333")
        return root * flank * lines * text

    def _build(self, res: StudyResult) -> tuple[Any, ...]:
        geo = res.stiffness[0].geo
        z = geo.pinion.Z
        strip = self._dmap(self._strip, lambda r: (r.scenario.conditions, self.condition, self.tooth),
                           lambda r: self._write({"strip": self._strip_columns(r)}, "strip"))
        strip = strip.opts(
            hv.opts.Rectangles(color="pitted", cmap="Reds", clim=(0, 60), line_width=hv.dim("sel") * 3 + 0.5,
                               line_color="#555555", tools=["hover", "tap"], responsive=True, height=120,
                               yaxis=None, colorbar=True, clabel="% pitted", xlim=(0, 360), show_legend=False,
                               hooks=[self._hook("strip", "strip", link_angle=True), self._tap_hook], toolbar="right",
                               default_tools=["xpan", "xwheel_zoom", "reset"], active_tools=["tap"]),
            hv.opts.Labels(text_font_size="8pt", text_color="#08306b"),
            hv.opts.Overlay(title="Pinion teeth", responsive=True, height=120, show_legend=False, backend_opts=ANGLE_BORDERS))

        pits = self._dmap(self._pits_element, lambda r: (r.scenario.conditions, self.condition, self.tooth),
                          lambda r: self._write({"flank": self._flank_columns(r)}, "flank"))
        pits = pits.opts(hv.opts.Points(radius=hv.dim("radius_mm"), color="#b2182b", alpha=0.55, line_color="#67000d",
                                        tools=["hover"], hooks=[self._hook("flank", "flank")], responsive=True))
        self._draw = hv.streams.PointDraw(source=pits, empty_value=1.0, add=True, drag=True,
                                          tooltip="Pits: tap to add, drag to move, select + Backspace to delete")
        self._draw.add_subscriber(self._on_draw)
        L, tip = geo.L * 1e3, geo.pinion.tip_height * 1e3
        (x0, x1), (y0, y1) = (-0.5, 1.2 * L), (-0.3, tip + 0.4)   # room on the right for the line labels
        # responsive with equal data scales (data_aspect=1): one mm is as long across the face as up the tooth
        flank = (self._flank_frame(res) * pits).opts(hv.opts.Overlay(
            title="Tooth flank", responsive=True, data_aspect=1, xlim=(x0, x1), ylim=(y0, y1), show_legend=False))
        self._tooth_input.end = z - 1
        return strip, flank

    # ---- widget sync ----------------------------------------------------------------------------------------
    def _sync_widgets(self) -> None:
        """Widgets ← state and params (never submits)."""
        self._syncing = True
        try:
            names = [c.name for c in self.state.scenario.conditions]
            if self.condition not in names:   # renamed or removed: stay at the same position in the list
                old = list(self._cond_select.options)
                idx = old.index(self.condition) if self.condition in old else len(names) - 1
                self.condition = names[min(idx, len(names) - 1)]
            if list(self._cond_select.options) != names:
                self._cond_select.options = names
            set_value(self._cond_select, self.condition)
            z = self._z()
            self._tooth_input.end = z - 1
            if self.tooth > z - 1:
                self.tooth = z - 1
            set_value(self._tooth_input, self.tooth)
            pits = self._current_pits()
            frame = pits_frame(pits)
            if not frame.equals(self._table.value):
                self._table.value = frame
            self._table.selection = [i for i in self._table.selection if i < len(frame)]
            info = self._info_text()
            if self._info.value != info:
                self._info.value = info
        finally:
            self._syncing = False

    def _info_text(self) -> str:
        sc = self.state.scenario
        cond = sc.conditions[self._cond_index()]
        frac = pitted_area_fraction(cond.layout, sc.flank_area_mm2)
        worst = int(np.argmax(frac))
        return (f"{cond.name}: {cond.layout.n_pits} pits on {int((frac > 0).sum())} teeth; most pitted tooth "
                f"{worst} ({100 * frac[worst]:.1f} %, the label used for ranking). Flank area "
                f"{sc.flank_area_mm2:g} mm² (paper: {PAPER_FLANK_AREA_MM2:g}).")

    def update(self) -> None:
        """Redraw from the state (after any accepted change, here or elsewhere)."""
        if not self._syncing:
            self._sync_widgets()
        super().update()

    def _on_selection(self, *_: Any) -> None:
        if self._syncing:
            return
        self._sync_widgets()
        super().update()

    def _on_pick(self, event: Any) -> None:
        if self._syncing:
            return
        try:
            if event.obj is self._cond_select and event.new in [c.name for c in self.state.scenario.conditions]:
                self.condition = event.new
            elif event.obj is self._tooth_input and event.new is not None:
                self.tooth = int(min(max(0, event.new), self._z() - 1))
        except Exception:  # noqa: BLE001
            log.exception("pit editor selection failed")

    def _tap_hook(self, plot: Any, element: Any) -> None:
        """Listen to taps on the strip's figure (a Bokeh event callback on the server, registered once per figure)."""
        fig = plot.state
        if getattr(fig, "_gv_tap", False):
            return
        fig.on_event(events.Tap, lambda ev: self._pick_at(ev.x))
        fig._gv_tap = True

    def _pick_at(self, x: float | None) -> None:
        """Select the tooth whose box contains pinion angle ``x`` [deg] (runs in a Bokeh event callback)."""
        if x is None:
            return
        try:
            z = self._z()
            self.tooth = min(max(int(math.floor(float(x) % 360.0 / (360.0 / z))), 0), z - 1)
        except Exception:  # noqa: BLE001
            log.exception("tooth tap failed")

    # ---- edits ------------------------------------------------------------------------------------------------
    def _submit_pits(self, pits: Sequence[Pit]) -> bool:
        """Replace the selected tooth's pits; one submit. Refused → message here and the last valid layout back."""
        try:
            sc = self.state.scenario
            i = self._cond_index()
            cond = sc.conditions[i]
            if tuple(pits) == tuple(cond.layout.teeth[self.tooth]):
                return True
            new = Condition(cond.name, cond.layout.with_tooth(self.tooth, pits), cond.label)
            conditions = sc.conditions[:i] + (new,) + sc.conditions[i + 1:]
            ok = self.state.submit(conditions=conditions)
        except Exception as e:  # noqa: BLE001 - never a traceback on the page
            log.exception("pit edit failed")
            ok = False
            self.state.error = f"pit edit failed: {e}"
        if ok:
            self._alert.visible = False
        else:
            self._alert.object = f"**Pit edit refused**: {self.state.error}. The last valid layout is shown."
            self._alert.visible = True
            self._revert()
        return ok

    def _revert(self) -> None:
        """Put the table and the flank drawing back to the accepted layout."""
        self._sync_widgets()
        res = self.state.result
        if res is None:
            return
        if not self._write({"flank": self._flank_columns(res)}, "flank"):
            for e in self._entries:
                e.stream.event()

    def _on_draw(self, data: dict | None = None, **_: Any) -> None:
        if self._syncing or not data:
            return
        pits = _pits_from_columns(data)
        self._locked(lambda: self._submit_pits(pits))

    def _on_table_edit(self, event: Any) -> None:
        if self._syncing:
            return
        log.debug("pit table edit %s", event)
        self._submit_pits(_pits_from_columns({c: list(self._table.value[c]) for c in PIT_COLUMNS}))

    def _on_add(self, *_: Any) -> None:
        geo = self.state.scenario.geometry()
        pits = self._current_pits()
        u, z = free_spot(pits, geo.pinion.pitch_height * 1e3, geo.L * 1e3)
        self._submit_pits((*pits, Pit(u_mm=u, z_mm=z, radius_mm=1.0, depth_mm=1.0)))

    def _on_delete(self, *_: Any) -> None:
        sel = set(self._table.selection)
        if sel:
            self._submit_pits(tuple(p for k, p in enumerate(self._current_pits()) if k not in sel))

    def _on_clear(self, *_: Any) -> None:
        self._submit_pits(())

    def __panel__(self) -> pn.viewable.Viewable:
        if self._key is None:
            super().update()
        controls = pn.Row(self._cond_select, self._tooth_input, self._add, self._delete, self._clear,
                          sizing_mode="stretch_width")
        return pn.Column(controls, self._alert, self._message, self._panes[0], self._panes[1],
                         pn.Row(self._table, self._info, sizing_mode="stretch_width"), sizing_mode="stretch_width")

    @property
    def table(self) -> pn.widgets.Tabulator:
        """The pit table (for tests and the layout)."""
        return self._table
