"""The scenario panel: gear pair, dynamic model, damping, noise and the health conditions of one session.

The widgets are generated from the parameter classes (:class:`~gearviz.geometry.GearPair`,
:class:`~gearviz.dynamics.DynamicsConfig`): their docs and bounds become the tooltips, and a value outside the
bounds is refused with the same range text. Every user action submits the scenario **once**
(:meth:`SessionState.submit <gearviz.ui.session.state.SessionState.submit>`); a refused change shows the reason in
place and the widget goes back to the accepted value (the last good result stays on screen).

Some settings are limited further here than in the model, to keep a shared server responsive (record length,
sampling rate, harmonics); the reference ODE solver (15–40 s per record) is not offered.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import panel as pn
import param
from bokeh.models import Tooltip

from ...dynamics import DynamicsConfig
from ...errors import InputError
from ...geometry import GearPair, derive
from ...params import dashboard_fields
from ...pitting import LEVELS, carry_layout
from ...scenario import Condition, Scenario, ScenarioOptions
from ..session.messages import field_label, humanise
from ..session.state import SessionState
from ..session.text import PlainText, md
from ..views.curves import SIGNAL_BUTTONS
from . import condition_edits as edits
from .fields import UI_LIMITS, FieldMessage, check_bounds, parse_number, remove_button, set_value
from .fields import fmt as _fmt
from .fields import param_range_text as _range_text
from .fields import parse_field as _parse_field

log = logging.getLogger("gearviz.ui")

__all__ = ["ScenarioPanel", "COMMON_PAIR", "ADVANCED_PAIR", "DYNAMICS_UI", "ZETA_SLIDER"]

# the fields the sidebar shows, in the schema's order: on the first screen, and in the advanced card
COMMON_PAIR = dashboard_fields(GearPair, common=True)
ADVANCED_PAIR = dashboard_fields(GearPair, common=False)
DYNAMICS_UI = dashboard_fields(DynamicsConfig, common=False)
ZETA_SLIDER: tuple[float, float] = (0.0, 0.3)
"""Range of the ζ slider (the paper's damping study and some margin); the box beside it takes the model's range."""

SNR_LEVELS = {"none": None, "10 dB": 10.0, "0 dB": 0.0, "−10 dB": -10.0}
SIGNAL_NAMES = {label: key for key, label in SIGNAL_BUTTONS.items()}


class ScenarioPanel(pn.viewable.Viewer):
    """Sidebar controls of one session; every action is one :meth:`SessionState.submit`."""

    def __init__(self, state: SessionState, **params: Any) -> None:
        super().__init__(**params)
        self.state = state
        self._syncing = False
        self.loading_targets: Callable[[], list[pn.viewable.Viewable]] = list
        """Returns the panes to mark ``loading`` during a slow change (set by the layout)."""
        self._alert = pn.pane.Alert("", alert_type="danger", visible=False, sizing_mode="stretch_width",
                                    css_classes=["gv-scenario-error"])
        self._pair_w = {n: self._make(GearPair, n) for n in COMMON_PAIR + ADVANCED_PAIR}
        self._dyn_w = {n: self._make(DynamicsConfig, n) for n in DYNAMICS_UI}
        # a slider (submits on release, value_throttled) and a box for exact values (submits on Enter)
        self._zeta_slider = pn.widgets.FloatSlider(label="", start=ZETA_SLIDER[0], end=ZETA_SLIDER[1], step=0.01,
                                                   value=state.scenario.zeta,
                                                   show_value=False, sizing_mode="stretch_width",
                                                   css_classes=["gv-zeta-slider"])
        self._zeta = self._make(DynamicsConfig, "zeta", width=150, css=("gv-zeta",))
        self._snr = pn.widgets.RadioButtonGroup(label="noise", options=[*SNR_LEVELS, "custom"], value="none",
                                                color="primary", variant="outline", sizing_mode="stretch_width",
                                                css_classes=["gv-snr"])
        self._snr_db = self._make(ScenarioOptions, "snr_db", label="SNR [dB] (custom)", width=120, css=("gv-snr-db",))
        self._seeds = self._make(ScenarioOptions, "seeds", width=100, css=("gv-seeds",))
        self._noise_ref = pn.widgets.RadioButtonGroup(   # what the SNR refers to (docs/model.md §6, noise reference)
            options={"each condition": "each", "the healthy condition": "reference"},
            value=state.scenario.noise_reference, color="primary", variant="outline", sizing_mode="stretch_width",
            css_classes=["gv-noise-ref"], description="Each condition (the paper's): the noise power is each record's "
            "own variance / 10^(SNR/10). The healthy condition: the first condition's variance for all, the same "
            "absolute noise as a real sensor adds (docs/model.md §6)")
        # a plain-text Tooltip: a text given as str would be rendered as Markdown into one more (HTML) model
        self._noise_ref_tip = pn.widgets.TooltipIcon(value=Tooltip(content=self._noise_ref.description, position="right"),
                                                     margin=(8, 0))
        self._seed = self._make(ScenarioOptions, "seed", width=90)
        self._signal = pn.widgets.RadioButtonGroup.from_param(state.param.signal, options=SIGNAL_NAMES, label="signal shown",
                                                              color="primary", variant="outline",
                                                              sizing_mode="stretch_width")
        self._n_harm = self._make(ScenarioOptions, "n_harmonics", label="mesh harmonics removed (empty: all)")
        self._sb = self._make(ScenarioOptions, "sideband_orders")
        self._flank = self._make(ScenarioOptions, "flank_area_mm2")
        self._labels = pn.widgets.TextInput(
            label="damage labels (empty: pitted area)", value="", sizing_mode="stretch_width", css_classes=["gv-labels"],
            description="One number per condition, in order, e.g. 0, 1, 2, 3 for the propagation stages; empty: each "
                        "condition's largest pitted-area fraction (docs/model.md §8). The ranking correlates the features with "
                        "these labels.")
        self._preset_n = pn.widgets.TextInput(label="most damaged tooth (presets)", value="4", width=130,
                                              description="The tooth (1…Z1) that carries the most damage in the presets "
                                                          "used by 'reset to…' (docs/model.md §3, where it is tooth n + 1)")
        self._add_cond = pn.widgets.Button(label="add condition", color="primary", width=130,
                                           description="Append a healthy condition (then give it pits in the pit editor)")
        self._conditions = pn.Column(sizing_mode="stretch_width", css_classes=["gv-conditions"])
        self._cond_names: tuple[str, ...] = ()
        self._tags: list[pn.widgets.StaticText] = []
        self._name_inputs: list[pn.widgets.TextInput] = []
        self._field_msg = FieldMessage()   # a refusal is also shown right under the field that caused it
        self._last_widget: Any = None
        self._layout: pn.viewable.Viewable | None = None

        for n, w in self._pair_w.items():
            w.param.watch(self._callback(lambda v, n=n: self._set_pair(n, v), w), "value")
        for n, w in self._dyn_w.items():
            w.param.watch(self._callback(lambda v, n=n: self._set_dynamics(n, v), w), "value")
        self._zeta.param.watch(self._callback(self._set_zeta, self._zeta), "value")
        self._zeta_slider.param.watch(self._callback(self._set_zeta, self._zeta), "value_throttled")
        self._snr.param.watch(self._callback(self._set_snr_choice, self._snr), "value")
        self._snr_db.param.watch(self._callback(self._set_snr_text, self._snr_db), "value")
        for n, w in (("seeds", self._seeds), ("seed", self._seed), ("n_harmonics", self._n_harm),
                     ("sideband_orders", self._sb), ("flank_area_mm2", self._flank)):
            w.param.watch(self._callback(lambda v, n=n: self._submit(**{n: _parse_field(ScenarioOptions, n, v)}), w),
                          "value")
        self._noise_ref.param.watch(self._callback(lambda v: self._submit(noise_reference=v), self._noise_ref), "value")
        self._labels.param.watch(self._callback(self._set_labels, self._labels), "value")
        self._flank.param.watch(self._callback(
            lambda v: self._submit(flank_area_mm2=parse_number(v, field="flank_area_mm2")), self._flank), "value")
        self._preset_good = self._preset_n.value
        self._preset_n.param.watch(self._callback(self._check_preset, self._preset_n), "value")
        self._add_cond.on_click(self._callback(lambda _: self._add_condition(), self._add_cond))
        state.param.watch(self._on_scenario, ["scenario"])
        state.param.watch(self._on_refused, ["refused"])
        self.sync()

    def _on_refused(self, *_: Any) -> None:
        """A change accepted by its checks but refused while it was evaluated (e.g. no steady state)."""
        if getattr(self.state, "origin", "") != "pits":
            self._show_error(self._last_widget)

    # ---- widget factory ------------------------------------------------------------------------------------
    def _make(self, cls: type[param.Parameterized], name: str, *, label: str | None = None, width: int | None = None,
              css: tuple[str, ...] = ()) -> pn.widgets.TextInput:
        """The text box of ``cls.param[name]``: its label, doc, range and default from the schema."""
        p = cls.param[name]
        doc = (p.doc or name).strip()
        default = p.default
        rng = _range_text(p, name)
        limit = " (dashboard limit)" if name in UI_LIMITS else ""
        tip = f"{doc}. Allowed range {rng}{limit}; default {_fmt(default) or 'computed'}."
        if getattr(p, "allow_None", False) and default is None:
            tip += " Leave empty for the default."
        tip += f" Code name: {name} (scenario JSON, CLI)."
        size: dict[str, Any] = {"width": width} if width else {"sizing_mode": "stretch_width"}
        # a text box for integers too: a number box silently drops typed letters, a text box lets us say why
        return pn.widgets.TextInput(label=label or field_label(name), value=_fmt(default), description=tip,
                                    css_classes=[f"gv-field-{name}", *css], **size)

    # ---- callbacks --------------------------------------------------------------------------------------------
    def _callback(self, fn: Callable[[Any], Any], widget: Any = None) -> Callable[[Any], None]:
        """Wrap a widget callback: ignore our own syncing, turn any error into a message (under ``widget``),
        revert on refusal."""
        def cb(event: Any) -> None:
            if self._syncing:
                return
            self._last_widget = widget
            try:
                fn(getattr(event, "new", event))
            except InputError as e:
                self._refuse(str(e), widget)
            except Exception as e:  # noqa: BLE001 - never a traceback on the page
                log.exception("scenario widget callback failed")
                self._refuse(f"internal error ({type(e).__name__}): {e}", widget)
        return cb

    def _refuse(self, message: str, widget: Any = None) -> None:
        self.state.error = message
        self.state.status = "change refused"
        self._show_error(widget)
        self.sync()

    def _show_error(self, widget: Any = None) -> None:
        """The refusal in the page's words: one line at the top, and the same under the field that caused it."""
        text = humanise(self.state.error, [c.name for c in self.state.scenario.conditions])
        self._alert.object = f"**Change refused** — {md(text)}. The last valid scenario is kept."
        self._alert.visible = True
        self._field_msg.show(widget, text)

    def _clear_errors(self) -> None:
        """An accepted change: the refusal messages go."""
        self._alert.visible = False
        self._field_msg.clear()

    def _submit(self, scenario: Scenario | None = None, slow: bool = False, **changes: Any) -> None:
        """One submit; on refusal the reason is shown here and the widgets go back to the accepted scenario.

        ``slow`` (a new gear pair, record length, conditions added or removed: new stiffness curves, new
        plots): the target panes are marked ``loading`` first and the work runs on the next tick, so the
        browser shows the indicator while the server works. Fast changes (ζ, SNR, pits: ~0.1–0.3 s) run at
        once, without an indicator flash.
        """
        sc = scenario or self.state.scenario
        if changes and all(getattr(sc, k) == v for k, v in changes.items()) and scenario is None:
            return
        doc = pn.state.curdoc
        targets = self.loading_targets() if slow else []
        if not targets or doc is None or doc.session_context is None:
            self._do_submit(scenario, changes)
            return
        for t in targets:
            t.loading = True

        def clear(*_: Any) -> None:
            if not self.state.busy:
                self.state.param.unwatch(watcher)
                for t in targets:
                    t.loading = False
        watcher = self.state.param.watch(clear, "busy")

        def later() -> None:
            try:
                self._do_submit(scenario, changes)
            except Exception:  # noqa: BLE001
                log.exception("deferred submit failed")
            finally:
                clear()
        doc.add_next_tick_callback(later)

    def _do_submit(self, scenario: Scenario | None, changes: dict[str, Any]) -> None:
        self.state.origin = "scenario"
        widget = self._last_widget
        if self.state.submit(scenario, **changes):
            self._clear_errors()
        else:
            self._show_error(widget)
            self.sync()

    def _set_pair(self, name: str, value: Any) -> None:
        v = _parse_field(GearPair, name, value)
        check_bounds(GearPair, name, v)
        pair = dict(self.state.scenario.pair)
        if pair.get(name, GearPair.param[name].default) == v:
            return
        pair[name] = v
        sc = self.state.scenario
        # the new geometry alone (an impossible pair is refused here, with the reason); the scenario is built only
        # once its layouts are carried over to the new tooth count
        new_geo = derive(**pair)
        n = self._preset_tooth()
        conds = tuple(Condition(c.name, carry_layout(c.layout, sc.geometry(), new_geo, n), c.label)
                      for c in sc.conditions)
        self._submit(sc.replace(pair=pair, conditions=conds), slow=True)

    def _set_dynamics(self, name: str, value: Any) -> None:
        p = DynamicsConfig.param[name]
        v = _parse_field(DynamicsConfig, name, value)
        check_bounds(DynamicsConfig, name, v)
        dyn = dict(self.state.scenario.dynamics)
        if dyn.get(name, p.default) == v:
            return
        if v is None or v == p.default:
            dyn.pop(name, None)
        else:
            dyn[name] = v
        self._submit(dynamics=dyn, slow=name in UI_LIMITS)

    def _set_zeta(self, value: Any) -> None:
        self._submit(zeta=_parse_field(DynamicsConfig, "zeta", value))

    def _check_preset(self, _: Any) -> None:
        try:
            self._preset_tooth()
            self._preset_good = self._preset_n.value
        except InputError:
            self._syncing = True
            self._preset_n.value = self._preset_good
            self._syncing = False
            raise

    def _preset_tooth(self) -> int:
        """The presets' most damaged tooth, 0-based (the box shows 1…Z1)."""
        z = self.state.scenario.geometry().pinion.Z
        shown = parse_number(self._preset_n.value, integer=True, field="most damaged tooth n")
        if not 1 <= int(shown) <= z:
            raise InputError("most damaged tooth n", f"tooth {shown} is outside the allowed range [1, {z}] (Z1 = {z})")
        return int(shown) - 1

    def _set_snr_choice(self, choice: str) -> None:
        if choice == "custom":
            v = parse_number(self._snr_db.value, allow_none=True, field="snr_db")
            if v is None:
                self._syncing = True
                self._snr_db.value = "5"
                self._syncing = False
                v = 5.0
            self._submit(snr_db=v)
        elif choice in SNR_LEVELS:
            self._submit(snr_db=SNR_LEVELS[choice])
        else:
            raise InputError("snr", f"unknown noise choice {choice!r}; allowed: {', '.join([*SNR_LEVELS, 'custom'])}")

    def _set_snr_text(self, text: str) -> None:
        self._submit(snr_db=parse_number(text, allow_none=True, field="snr_db"))

    # ---- conditions --------------------------------------------------------------------------------------------
    def _replace_conditions(self, conds: tuple[Condition, ...]) -> None:
        names_change = [c.name for c in conds] != [c.name for c in self.state.scenario.conditions]
        self._submit(conditions=conds, slow=names_change)

    def _rename(self, i: int, name: str) -> None:
        if (name or "").strip() != self.state.scenario.conditions[i].name:
            self._replace_conditions(edits.renamed(self.state.scenario, i, name))

    def _reset(self, i: int, level: str) -> None:
        if level in LEVELS:
            self._replace_conditions(edits.reset_to(self.state.scenario, i, level, self._preset_tooth()))

    def _set_labels(self, text: str) -> None:
        self._replace_conditions(edits.with_labels(self.state.scenario, text))

    def _remove(self, i: int) -> None:
        self._replace_conditions(edits.removed(self.state.scenario, i))

    def _add_condition(self) -> None:
        self._replace_conditions(edits.added(self.state.scenario))

    def _condition_rows(self) -> list[pn.viewable.Viewable]:
        rows: list[pn.viewable.Viewable] = []
        self._tags, self._name_inputs = [], []
        for i, c in enumerate(self.state.scenario.conditions):
            # what the boxes do is said once above the rows (a tooltip each would be two models a row)
            name = pn.widgets.TextInput(value=c.name, width=120, margin=(2, 4), css_classes=[f"gv-cond-name-{i}"])
            preset = pn.widgets.Select(options=["reset to…", *LEVELS], value="reset to…", width=105, margin=(2, 4),
                                       css_classes=[f"gv-cond-preset-{i}"])
            remove = remove_button(c.name, i)
            row = pn.Row(name, preset, pn.pane.Bokeh(remove, margin=(2, 4)), sizing_mode="stretch_width")
            name.param.watch(self._callback(lambda v, i=i: self._rename(i, v), row), "value")
            self._name_inputs.append(name)
            preset.param.watch(self._callback(lambda v, i=i: self._reset(i, v), row), "value")
            remove.on_click(self._callback(lambda _, i=i: self._remove(i), row))
            tag = PlainText(value="", margin=(8, 2), styles={"font-size": "11px"})   # filled by sync()
            self._tags.append(tag)
            row.append(tag)
            self._field_msg.anchor(row, self._conditions)
            rows.append(row)
        return rows

    @staticmethod
    def _tag(i: int, c: Condition, label: float) -> str:
        return f"{c.layout.n_pits} pits, label {label:.3g}" + (" (reference)" if i == 0 else "")

    # ---- state → widgets -------------------------------------------------------------------------------------------
    def _on_scenario(self, *_: Any) -> None:
        self._clear_errors()
        self.sync()

    def sync(self) -> None:
        """Set every widget to the accepted scenario (never submits)."""
        sc = self.state.scenario
        self._syncing = True
        try:
            pair = dict(sc.pair)
            for n, w in self._pair_w.items():
                set_value(w, _fmt(pair.get(n, GearPair.param[n].default)))
            dyn, snap = dict(sc.dynamics), sc.dynamics_params()
            for n, w in self._dyn_w.items():
                set_value(w, _fmt(dyn.get(n, DynamicsConfig.param[n].default)))
                if DynamicsConfig.param[n].allow_None:   # empty: derived (the inertias), the value it takes shown
                    w.placeholder = f"derived: {getattr(snap, n):.3g}"
            set_value(self._zeta, _fmt(sc.zeta))
            set_value(self._zeta_slider, min(max(sc.zeta, ZETA_SLIDER[0]), ZETA_SLIDER[1]))
            set_value(self._snr, next((k for k, v in SNR_LEVELS.items() if v == sc.snr_db), "custom"))
            set_value(self._snr_db, _fmt(sc.snr_db))
            set_value(self._seeds, str(sc.seeds))
            set_value(self._noise_ref, sc.noise_reference)
            set_value(self._seed, str(sc.seed))
            set_value(self._n_harm, _fmt(sc.n_harmonics))
            set_value(self._sb, str(sc.sideband_orders))
            set_value(self._flank, _fmt(sc.flank_area_mm2))
            labels = sc.labels()
            given = any(c.label is not None for c in sc.conditions)
            set_value(self._labels, ", ".join(f"{v:g}" for v in labels) if given else "")
            key = tuple(c.name for c in sc.conditions)
            if key != self._cond_names:      # new rows only when conditions are added, removed or renamed
                self._cond_names = key
                self._conditions.objects = self._condition_rows()
            for i, (tag, box, c) in enumerate(zip(self._tags, self._name_inputs, sc.conditions, strict=True)):
                text = self._tag(i, c, labels[i])
                if tag.value != text:
                    tag.value = text
                set_value(box, c.name)
        finally:
            self._syncing = False

    def __panel__(self) -> pn.viewable.Viewable:
        if self._layout is None:
            self._layout = self._build_layout()
        return self._layout

    def _build_layout(self) -> pn.viewable.Viewable:
        noise_row = pn.Row(self._snr_db, self._seeds)
        cond_row = pn.Row(self._add_cond, self._preset_n)
        sc_help = pn.pane.Markdown("Changes apply on Enter or when leaving a field; hover the (?) marks for units and ranges.",
                                   styles={"font-size": "12px", "color": "#555"}, margin=(0, 10))
        contents = [
            pn.pane.Markdown("**Material**", margin=(0, 5)), *(self._pair_w[n] for n in ADVANCED_PAIR),
            pn.pane.Markdown("**Dynamic model** (docs/model.md §5)", margin=(0, 5)), *self._dyn_w.values(),
            pn.pane.Markdown("**Signal options** (docs/model.md §6)", margin=(0, 5)), self._n_harm, self._sb,
            self._flank, self._seed, pn.pane.Markdown("**Ranking**", margin=(0, 5)), self._labels]
        # filled when first opened: ~25 widgets fewer to build and lay out for the first page
        advanced = pn.Card(pn.pane.Markdown("…", margin=(0, 5)), title="advanced", collapsed=True,
                           sizing_mode="stretch_width", css_classes=["gv-advanced"])

        def open_advanced(event: Any) -> None:
            if not event.new and len(advanced.objects) == 1:
                advanced.objects = contents
        advanced.param.watch(open_advanced, "collapsed")
        column = pn.Column(
            self._alert, sc_help,
            pn.pane.Markdown("### Gear pair", margin=(0, 5)), *(self._pair_w[n] for n in COMMON_PAIR),
            pn.pane.Markdown("### Operating point and noise", margin=(0, 5)), self._zeta, self._zeta_slider,
            pn.pane.Markdown("noise (SNR)", margin=(0, 10)), self._snr, noise_row,
            pn.Row(pn.pane.Markdown("noise scaled to", margin=(0, 10)), self._noise_ref_tip), self._noise_ref,
            pn.pane.Markdown("signal shown", margin=(0, 10)), self._signal,
            pn.pane.Markdown("### Health conditions\nThe first is the healthy reference. Type a new name in a box "
                             "(names are unique); *reset to…* replaces a condition's pits by a preset (docs/model.md "
                             "§3); ✕ removes it.", margin=(0, 5)), self._conditions,
            cond_row, advanced, sizing_mode="stretch_width", css_classes=["gv-view-scenario"])
        # where a refusal is shown: right under the field (or the row holding it)
        for n in COMMON_PAIR:
            self._field_msg.anchor(self._pair_w[n], column, self._pair_w[n])
        self._field_msg.anchor(self._zeta, column, self._zeta_slider)
        self._field_msg.anchor(self._snr, column, self._snr)
        self._field_msg.anchor(self._noise_ref, column, self._noise_ref)
        for w in (self._snr_db, self._seeds):
            self._field_msg.anchor(w, column, noise_row)
        for w in (self._add_cond, self._preset_n):
            self._field_msg.anchor(w, column, cond_row)
        for w in (*(self._pair_w[n] for n in ADVANCED_PAIR), *self._dyn_w.values(), self._n_harm, self._sb,
                  self._flank, self._seed, self._labels):
            self._field_msg.anchor(w, advanced, w)
        return column

    @property
    def widgets(self) -> dict[str, pn.widgets.Widget]:
        """Pair and dynamics widgets by field name (for tests)."""
        return {**self._pair_w, **self._dyn_w, "zeta": self._zeta, "snr": self._snr, "snr_db": self._snr_db,
                "seeds": self._seeds, "noise_reference": self._noise_ref}

