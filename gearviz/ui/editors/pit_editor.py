"""Pit editor: pick a condition and a pinion tooth, draw, drag and type its pits (docs/model.md §3).

* **Tooth strip** – one box per pinion tooth on the pinion-angle axis (box j spans the mesh period in which
  tooth j is the newest tooth in contact), coloured by pitted-area fraction; it shares the linked angle axis
  with the stiffness and waveform views, so the tooth sits right above the stiffness dip it causes. Tap a
  box (or use the tooth field) to select the tooth.
* **Flank** – the selected tooth's meshing flank to scale (face width × height in mm, equal axis scales):
  the involute flank from the base-circle section to the tip, the pitch line, and each pit as a circle of
  its true radius. With the point-draw tool: tap the flank to add a pit there (r = δ = 1 mm, the preset
  size; a tap outside the flank is refused, naming where pits may go), drag to move it, select it and press
  Backspace to delete it.
* **Table** – the same pits as numbers (u, z, radius, depth in mm), in a card built when first opened; edit a
  cell, or select rows and delete them.

Every edit builds a new :class:`~gearviz.pitting.PitLayout` with :meth:`~gearviz.pitting.PitLayout.with_tooth`
and submits ``conditions=…`` once. A refused edit (overlap, outside the flank, too deep…) shows the reason
here and puts the plot and the table back to the last valid layout, which stays on screen everywhere.

The page counts teeth 1…Z1 and pits 1…n (:mod:`gearviz.ui.session.messages`); :attr:`PitEditor.tooth` and the core stay
0-based.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np
import panel as pn
import param
from bokeh import events
from bokeh.models import BasicTicker, ColorBar, LabelSet, LinearColorMapper, Range1d
from bokeh.palettes import Reds256

from ...errors import InputError
from ...pipeline import StudyResult
from ...pitting import PAPER_FLANK_AREA_MM2, Pit, pitted_area_fraction
from ...scenario import Condition
from ..session.messages import humanise, tooth_name
from ..session.state import SessionState
from ..session.text import PlainText, md
from ..views.figures import FigureView, angle_figure, hover
from .fields import set_value
from .flank_figure import flank_figure
from .pit_rows import NEW_PIT, PIT_COLUMNS, PIT_TITLES, edited_pit, free_spot, pits_frame, pits_from_columns, pits_table

log = logging.getLogger("gearviz.ui")

__all__ = ["PitEditor", "pits_frame", "free_spot"]

COPY_PROMPT, COPY_ALL = "choose a tooth…", "every other tooth"
STRIP_TOP = 60.0
"""Pitted-area percentage at the dark end of the tooth strip's colour scale."""


class PitEditor(FigureView):
    """Tooth strip, flank drawing (Bokeh point-draw tool) and pit table for one condition and tooth."""

    condition = param.String(default="", doc="Name of the condition being edited")
    tooth = param.Integer(default=3, bounds=(0, None), doc="Pinion tooth being edited (0-based; the page shows tooth + 1)")

    _watch = ("result",)
    _selected = ("flank",)   # the point-draw tool selects pits

    def __init__(self, state: SessionState, **params: Any) -> None:
        super().__init__(state, **params)
        names = [c.name for c in state.scenario.conditions]
        if self.condition not in names:
            self.condition = names[-1]
        self._cond_select = pn.widgets.Select(label="condition", options=names, value=self.condition, width=170,
                                              css_classes=["gv-pit-condition"],
                                              description="Health condition whose pits you edit")
        self._tooth_input = pn.widgets.IntInput(label="tooth", value=self.tooth + 1, start=1, end=self._z(), width=90,
                                                css_classes=["gv-pit-tooth"],
                                                description="Pinion tooth 1…Z1; tooth j enters mesh at (j − 1)·360°/Z1 "
                                                            "(or tap its box on the strip)")
        self._add = pn.widgets.Button(label="add pit", color="primary", width=90, css_classes=["gv-pit-add"],
                                      description="Add a pit of radius 1 mm, 1 mm deep, mid-face on the pitch line (or "
                                                  "the nearest free spot); or tap the flank where it should go")
        self._delete = pn.widgets.Button(label="delete selected", color="warning", width=120, css_classes=["gv-pit-delete"],
                                         description="Delete the pits selected in the table")
        self._clear = pn.widgets.Button(label="clear tooth", color="light", width=100, css_classes=["gv-pit-clear"],
                                        description="Remove every pit of this tooth")
        self._copy = pn.widgets.Select(label="copy these pits to", options=[COPY_PROMPT], value=COPY_PROMPT, width=150,
                                       css_classes=["gv-pit-copy"],
                                       description="Replace the pits of another tooth of this condition (or of every "
                                                   "other tooth) by a copy of this tooth's pits")
        self._copy.param.watch(self._on_copy, "value")
        # StaticText, not Markdown: a Markdown update makes Bokeh recompute the whole document (slow,
        # docs/benchmarks.md#figures-behind-code-comments)
        self._info = PlainText(value="", margin=(0, 10), sizing_mode="stretch_width")
        self._alert = pn.pane.Alert("", alert_type="danger", visible=False, sizing_mode="stretch_width",
                                    css_classes=["gv-pit-error"])
        self._table = pn.widgets.Tabulator(
            pits_table(()), show_index=False, selectable="checkbox", width=520, height=200,
            titles=PIT_TITLES, layout="fit_columns", css_classes=["gv-pit-table"],
            editors={c: {"type": "input", "verticalNavigation": "table"} for c in PIT_COLUMNS},
            formatters={c: {"type": "money", "precision": 3, "symbol": ""} for c in PIT_COLUMNS})
        self._table.on_edit(self._on_table_edit)
        # the table and its "delete selected" in a card filled when first opened: ≈ 20 Bokeh models (columns,
        # formatters, editors, source) fewer on every first page (docs/benchmarks.md#a-lighter-first-page)
        self._numbers = pn.Card(title="pits as numbers (table)", collapsed=True, width=540, margin=(5, 10),
                                css_classes=["gv-pit-numbers"])
        self._numbers.param.watch(self._open_numbers, "collapsed")
        self._cond_select.param.watch(self._on_pick, "value")
        self._tooth_input.param.watch(self._on_pick, "value")
        self._add.on_click(self._on_add)
        self._delete.on_click(self._on_delete)
        self._clear.on_click(self._on_clear)
        self.param.watch(self._on_selection, ["condition", "tooth"])
        state.param.watch(self._on_refused, ["refused"])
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
    def _build(self, res: StudyResult) -> list[Any]:
        geo = res.stiffness[0].geo
        z = geo.pinion.Z
        self._tooth_input.end = z
        return [self._build_strip(z), self._build_flank(geo)]

    def _build_strip(self, z: int) -> Any:
        fig = angle_figure(self.state, "Pinion teeth", 130, None, z=z, y_range=Range1d(0.0, 1.0),
                           tools="xpan,xwheel_zoom,reset")
        src = self.source("strip", ("left", "right", "bottom", "top", "mid", "label", "pitted", "tooth", "pits", "sel",
                                    "line_width", "line_color", "ink"))
        cmap = LinearColorMapper(palette=Reds256[::-1], low=0.0, high=STRIP_TOP)
        boxes = fig.quad("left", "right", "top", "bottom", source=src, fill_color={"field": "pitted", "transform": cmap},
                         line_color="line_color", line_width="line_width", name="strip")
        # labels as an annotation of the same source: one model, not a renderer, its glyph and view
        fig.add_layout(LabelSet(x="mid", y=0.5, text="label", source=src, text_align="center", text_baseline="middle",
                                text_font_size="8pt", text_color="ink"))
        fig.add_tools(hover([boxes], [("tooth", "@tooth"), ("pits", "@pits"), ("pitted area", "@pitted{0.0} % of flank")]))
        fig.add_layout(ColorBar(color_mapper=cmap, title="% pitted", width=10, ticker=BasicTicker(desired_num_ticks=4)),
                       "right")
        fig.left, fig.center = [], [g for g in fig.center if g not in fig.ygrid]   # no y axis or y grid (no models)
        fig.on_event(events.Tap, lambda ev: self._pick_at(ev.x))
        self._strip_fig = fig
        return fig

    def _build_flank(self, geo: Any) -> Any:
        """The tooth flank to scale (:func:`~gearviz.ui.editors.flank_figure.flank_figure`), its pits in source ``flank``."""
        fig = flank_figure(self, geo)
        self._sources["flank"].on_change("data", self._on_draw)
        self._flank_fig = fig
        return fig

    def _refresh(self, res: StudyResult) -> None:
        key = (res.scenario.conditions, self.condition, self.tooth)
        self.put("strip", key, lambda: self._strip_columns(res))
        self.put("flank", key, lambda: {c: col.to_numpy() for c, col in pits_frame(self._current_pits()).items()})
        sc = res.scenario
        cond = sc.conditions[self._cond_index()]
        # short enough for a 900 px screen; the colour bar says what the colour is (pitted % of the flank)
        titles = ((self._strip_fig, f"Pinion teeth 1–{sc.geometry().pinion.Z} of '{cond.name}': tap one to edit it"),
                  (self._flank_fig, self._flank_title(res)))
        for fig, title in titles:
            if fig.title.text != title:
                fig.title.text = title

    def _strip_columns(self, res: StudyResult) -> dict[str, Any]:
        sc = res.scenario
        z = sc.geometry().pinion.Z
        d = 360.0 / z
        cond = sc.conditions[self._cond_index()]
        j = np.arange(z)
        sel = (j == self.tooth).astype(float)
        x0, x1 = j * d + 0.06 * d, (j + 1) * d - 0.06 * d
        pitted = pitted_area_fraction(cond.layout, sc.flank_area_mm2) * 100.0
        return {"left": x0, "right": x1, "bottom": np.zeros(z), "top": np.ones(z), "mid": 0.5 * (x0 + x1),
                "label": [str(k + 1) for k in j], "pitted": pitted,
                "ink": np.where(pitted > 0.45 * STRIP_TOP, "white", "#08306b"),
                "tooth": j + 1, "pits": np.array([len(t) for t in cond.layout.teeth]), "sel": sel,
                "line_width": 0.5 + 3.0 * sel, "line_color": np.where(sel > 0, "#08306b", "#777777")}

    def _flank_title(self, res: StudyResult) -> str:
        cond = res.scenario.conditions[self._cond_index()]
        pits = self._current_pits()
        area = sum(p.area_mm2 for p in pits)
        return (f"'{cond.name}', {tooth_name(self.tooth)}: {len(pits)} pit{'' if len(pits) == 1 else 's'}, {area:.1f} mm² "
                f"({100 * area / res.scenario.flank_area_mm2:.1f} % of the flank), to scale")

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
            self._tooth_input.end = z
            if self.tooth > z - 1:
                self.tooth = z - 1
            set_value(self._tooth_input, self.tooth + 1)
            options = self._copy_options()
            if list(self._copy.options) != options:
                self._copy.options = options
            set_value(self._copy, COPY_PROMPT)
            pits = self._current_pits()
            frame = pits_table(pits)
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
        n, teeth = cond.layout.n_pits, int((frac > 0).sum())
        return (f"{cond.name}: {n} pit{'' if n == 1 else 's'} on {teeth} {'tooth' if teeth == 1 else 'teeth'}; most pitted tooth "
                f"{worst + 1} ({100 * frac[worst]:.1f} %, the label used for ranking). Flank area "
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
                self.tooth = int(min(max(0, event.new - 1), self._z() - 1))   # the box shows 1…Z1
        except Exception:  # noqa: BLE001
            log.exception("pit editor selection failed")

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
        return self._submit_teeth({self.tooth: tuple(pits)})

    def _submit_teeth(self, teeth: dict[int, tuple[Pit, ...]]) -> bool:
        """Replace the pits of the given teeth of the edited condition; one submit (see :meth:`_submit_pits`)."""
        try:
            sc = self.state.scenario
            i = self._cond_index()
            cond = sc.conditions[i]
            layout = cond.layout
            for j, pits in teeth.items():
                layout = layout.with_tooth(j, pits)
            if layout.teeth == cond.layout.teeth:
                return True
            conditions = sc.conditions[:i] + (Condition(cond.name, layout, cond.label),) + sc.conditions[i + 1:]
            self.state.origin = "pits"
            ok = self.state.submit(conditions=conditions)
        except Exception as e:  # noqa: BLE001 - never a traceback on the page
            log.exception("pit edit failed")
            ok = False
            self.state.error = f"pit edit failed: {e}"
        if ok:
            self._alert.visible = False
        else:
            self._refuse(self.state.error)
        return ok

    def _refuse(self, message: str) -> None:
        """Say why (in the page's words: the condition's name, teeth and pits 1-based), show the accepted layout."""
        text = humanise(message, [c.name for c in self.state.scenario.conditions])
        self._alert.object = f"**Pit edit refused**: {md(text)}. The last valid layout is shown."
        self._alert.visible = True
        self._revert()

    def _on_refused(self, *_: Any) -> None:
        """A pit edit accepted by its checks but refused while it was evaluated: say so, show the accepted layout."""
        if getattr(self.state, "origin", "") == "pits":
            self._refuse(self.state.error)

    def _revert(self) -> None:
        """Put the table and the flank drawing back to the accepted layout."""
        self._sync_widgets()
        res = self.state.result
        if res is None:
            return
        self.invalidate("flank")
        self._refresh(res)

    def _on_draw(self, attr: str, old: Any, new: dict) -> None:
        """The point-draw tool's edit (a tap, the end of a drag, a deletion): one submit."""
        if self._writing or self._syncing or new is None:
            return
        try:
            pits = pits_from_columns(new)
        except InputError as e:
            self._refuse(str(e))
            return
        old = self._current_pits()
        kept = [(p.u_mm, p.z_mm) for p in pits[:-1]] == [(q.u_mm, q.z_mm) for q in old]
        if len(pits) == len(old) + 1 and kept:
            placed = self._place_tapped(pits[-1])   # a tap added this pit
            if placed is None:
                return
            pits = (*old, placed)
        self._submit_pits(pits)

    def _place_tapped(self, pit: Pit) -> Pit | None:
        """The pit of a tap at (pit.z, pit.u): on the flank, nudged so that its circle fits (radius 1 mm); a tap
        off the flank (the root–base block, beyond the tip, off the face) is refused with where pits may go."""
        geo = self.state.scenario.geometry()
        base, tip, L = geo.pinion.base_height * 1e3, geo.pinion.tip_height * 1e3, geo.L * 1e3
        r = NEW_PIT["radius_mm"]
        u, z = pit.u_mm, pit.z_mm
        if not (math.isfinite(u) and math.isfinite(z) and base <= u <= tip and 0.0 <= z <= L):
            where = ("in the root–base block (no pits in the model)" if math.isfinite(u) and u < base
                     else "beyond the tip" if math.isfinite(u) and u > tip else "off the face")
            self._refuse(f"the tap at z = {z:.2f} mm, u = {u:.2f} mm is {where}; pits go on the involute flank, "
                         f"height u {base:.2f}–{tip:.2f} mm (base line to tip), z 0–{L:.2f} mm across the face")
            return None
        return Pit(u_mm=min(max(u, base + r), tip - r), z_mm=min(max(z, r), L - r), **NEW_PIT)

    def _open_numbers(self, event: Any) -> None:
        if not event.new and not self._numbers.objects:
            self._numbers.objects = [self._table, self._delete]

    def _on_table_edit(self, event: Any) -> None:
        if self._syncing:
            return
        log.debug("pit table edit %s", event)
        try:
            pits = edited_pit(self._current_pits(), int(event.row), str(event.column), event.value)
        except InputError as e:
            self.state.error = f"conditions[{self._cond_index()}].layout.tooth[{self.tooth}].{e.field}: {e.message}"
            self._refuse(self.state.error)
            return
        self._submit_pits(pits)

    def _on_add(self, *_: Any) -> None:
        geo = self.state.scenario.geometry()
        pits = self._current_pits()
        u, z = free_spot(pits, geo.pinion.pitch_height * 1e3, geo.L * 1e3)
        self._submit_pits((*pits, Pit(u_mm=u, z_mm=z, **NEW_PIT)))

    def _on_delete(self, *_: Any) -> None:
        sel = set(self._table.selection)
        if sel:
            self._submit_pits(tuple(p for k, p in enumerate(self._current_pits()) if k not in sel))

    def _on_clear(self, *_: Any) -> None:
        self._submit_pits(())

    def _copy_options(self) -> list[str]:
        return [COPY_PROMPT, COPY_ALL, *(tooth_name(j) for j in range(self._z()) if j != self.tooth)]

    def _on_copy(self, event: Any) -> None:
        """Copy the edited tooth's pits onto another tooth (or every other tooth) of the same condition."""
        if self._syncing or event.new in (None, COPY_PROMPT):
            return
        try:
            pits = self._current_pits()
            z = self._z()
            targets = ([j for j in range(z) if j != self.tooth] if event.new == COPY_ALL
                       else [int(event.new.split()[-1]) - 1])   # "tooth 12" is the core's tooth 11
            self._submit_teeth({j: pits for j in targets if 0 <= j < z})
        except Exception:  # noqa: BLE001 - never a traceback on the page
            log.exception("pit copy failed")
        finally:
            self._syncing = True
            self._copy.value = COPY_PROMPT
            self._syncing = False

    def parts(self) -> list[pn.viewable.Viewable]:
        self._first_show()
        # a FlexBox, not a Row: it wraps on a narrow screen (a Row's minimum width is the sum of its widgets')
        controls = pn.FlexBox(self._cond_select, self._tooth_input, self._add, self._clear, self._copy,
                              flex_wrap="wrap", align_items="flex-end", sizing_mode="stretch_width",
                              css_classes=["gv-pit-controls"])
        return [controls, self._alert, self._holder,
                pn.FlexBox(self._numbers, self._info, flex_wrap="wrap", sizing_mode="stretch_width")]

    @property
    def table(self) -> pn.widgets.Tabulator:
        """The pit table (for tests and the layout)."""
        return self._table
