"""The definition of a sweep in the Explore tab: base scenario, up to two axes, seeds, and its price.

:class:`SweepControls` turns its widgets into a checked :class:`~gearviz.sweep.SweepSpec` (:meth:`~SweepControls.spec`):
each axis is read as ``parse_axis``'s ``name=start:stop:n`` over the base scenario, so its range is the schema's; the
whole sweep is priced against the session's budget before any work. A refusal is shown beside the axis it concerns,
in the words of the page (the field's label and unit, its allowed range), or under the cost line.
"""

from __future__ import annotations

from typing import Any

import panel as pn

from ...errors import InputError
from ...scenario import MAX_SEEDS, Scenario
from ...sweep import Axis, SweepBudget, SweepSpec, axis_fields, parse_axis
from ...sweep import single_pit_scenario as one_pit
from ..session.state import SessionState
from ..session.text import PlainText
from .fields import FIELD_ERROR_STYLE, parse_number

__all__ = ["SweepControls", "AxisRow", "RowRefusal", "SESSION_BUDGET", "BASES", "NO_AXIS", "RECORD_S", "SET_S"]

#: The work one dashboard session may ask of one sweep (docs/deploy.md, "Sweeps on a course server").
SESSION_BUDGET = SweepBudget(points=2_000, records=200, sets=20_000, samples=300_000_000)
#: The base scenarios offered: name shown → which.
BASES: dict[str, str] = {"one pit on tooth 4 (perfect → one pit → severe)": "pit",
                         "the scenario on screen (damaged: its last condition)": "screen"}
NO_AXIS = "(none)"
#: Core-seconds per simulated record and per noisy feature set (docs/deploy.md), for the estimate shown before.
RECORD_S, SET_S = 0.045, 0.002


class AxisRow:
    """The controls of one axis: the field, start / stop / number of values, its allowed range and its message."""

    def __init__(self, i: int, name: str | None, start: str, stop: str, n: str, optional: bool) -> None:
        self.optional = optional
        self.field = pn.widgets.Select(label=f"axis {i + 1}", width=250, css_classes=[f"gv-explore-axis{i + 1}"])
        self.start = pn.widgets.TextInput(label="start", value=start, width=80, css_classes=[f"gv-explore-start{i + 1}"])
        self.stop = pn.widgets.TextInput(label="stop", value=stop, width=80, css_classes=[f"gv-explore-stop{i + 1}"])
        self.n = pn.widgets.TextInput(label="values", value=n, width=60, css_classes=[f"gv-explore-n{i + 1}"])
        self.range = PlainText(value="", styles={"font-size": "12px", "color": "#555"}, margin=(30, 5, 0, 5),
                               width=220)
        self.message = PlainText(value="", styles=FIELD_ERROR_STYLE, visible=False, sizing_mode="stretch_width",
                                 css_classes=[f"gv-explore-axis{i + 1}-error"])
        self._initial = name
        self.fields: dict[str, tuple] = {}

    def set_fields(self, fields: dict[str, tuple]) -> None:
        """The sweepable fields of the base (labels with units; the current choice kept)."""
        self.fields = fields
        opts = {(f"{f[0]} [{f[1]}]" if f[1] else f[0]): k for k, f in fields.items()}
        if self.optional:
            opts = {NO_AXIS: NO_AXIS, **opts}
        keep = self.field.value if self.field.value in opts.values() else (self._initial or next(iter(opts.values())))
        self.field.options = opts
        self.field.value = keep
        self.show_range()

    @property
    def name(self) -> str | None:
        return None if self.field.value in (None, NO_AXIS) else str(self.field.value)

    def show_range(self) -> None:
        f = self.fields.get(self.name or "")
        if f is None:
            self.range.value = ""
            return
        unit = f" {f[1]}" if f[1] else ""
        self.range.value = f"allowed {f[2]:.4g} … {f[3]:.4g}{unit}" + (" (whole numbers)" if f[4] else "")

    def label(self) -> str:
        f = self.fields.get(self.name or "")
        return (f"{f[0]} [{f[1]}]" if f[1] else f[0]) if f else str(self.name)

    def axis(self, base: Scenario, condition: int) -> Axis:
        """The checked axis (``parse_axis``: the grid start:stop:n, the schema's range); InputError names it."""
        name = self.name
        try:
            start = parse_number(self.start.value, field="start")
            stop = parse_number(self.stop.value, field="stop")
            n = parse_number(self.n.value, integer=True, field="values")
        except InputError as e:
            raise InputError(f"axis {name}", f"{e.field}: {e.message}") from None
        return parse_axis(f"{name}={start!r}:{stop!r}:{n}", base, condition)

    def widgets(self) -> list[Any]:
        return [self.field, self.start, self.stop, self.n, self.range]


class SweepControls:
    """The widgets that define a sweep, their checks and the cost line.

    Parameters
    ----------
    state
        The session (its scenario is the second base offered).
    budget
        The limits of one sweep (refused before any work beyond them).
    """

    def __init__(self, state: SessionState, budget: SweepBudget = SESSION_BUDGET) -> None:
        self.state, self.budget = state, budget
        self.base = pn.widgets.Select(label="base scenario", options=list(BASES), width=330,
                                      css_classes=["gv-explore-base"])
        self.rows = [AxisRow(0, "radius_mm", "0.25", "1.75", "7", optional=False),
                     AxisRow(1, "snr_db", "0", "40", "3", optional=True)]
        self.seeds = pn.widgets.IntInput(label="noise seeds per point", value=10, start=2, end=MAX_SEEDS, width=160,
                                         css_classes=["gv-explore-seeds"])
        self.cost = PlainText(value="", sizing_mode="stretch_width", css_classes=["gv-explore-cost"],
                              styles={"font-size": "13px"})
        self.base.param.watch(lambda _: self.refresh_fields(), "value")
        for row in self.rows:
            row.field.param.watch(lambda _, r=row: (r.show_range(), self.preview()), "value")
            for w in (row.start, row.stop, row.n):
                w.param.watch(lambda _: self.preview(), "value")
        self.seeds.param.watch(lambda _: self.preview(), "value")
        state.param.watch(lambda _: self.refresh_fields() if BASES[self.base.value] == "screen" else None, "scenario")
        self.refresh_fields()

    def panels(self) -> list[Any]:
        """The controls, row by row (fixed-width widgets in boxes that wrap on a narrow screen)."""
        flex = {"sizing_mode": "stretch_width"}
        return [pn.FlexBox(self.base, self.seeds, **flex),
                *[pn.Column(pn.FlexBox(*r.widgets(), **flex), r.message, **flex) for r in self.rows], self.cost]

    def base_scenario(self) -> tuple[Scenario, int]:
        if BASES[self.base.value] == "pit":
            return one_pit(), 1
        return self.state.scenario, -1

    def refresh_fields(self) -> None:
        try:
            base, cond = self.base_scenario()
            fields = axis_fields(base, cond)
        except InputError as e:     # e.g. the scenario on screen has only its healthy reference
            self.refuse(e)
            return
        for row in self.rows:
            row.set_fields(fields)
        self.preview()

    def spec(self) -> SweepSpec:
        """The sweep the controls define, checked and priced against the budget (InputError otherwise)."""
        base, cond = self.base_scenario()
        axes, seen = [], set()
        for row in self.rows:
            if row.name is None:
                continue
            try:
                if row.name in seen:
                    raise InputError(f"axis {row.name}", "is already swept by the axis above; choose another field")
                seen.add(row.name)
                axes.append(row.axis(base, cond))
            except InputError as e:
                raise RowRefusal(row, e) from None
        spec = SweepSpec(scenario=base, axes=tuple(axes), seeds=self.seeds.value, condition=cond, budget=self.budget)
        spec.check_budget(spec.n_grid(), spec.n_records(), base.dynamics_params().n_samples)
        return spec

    def preview(self) -> SweepSpec | None:
        """Check the controls and show the cost (or the refusal beside its field); the spec, or None if refused."""
        try:
            spec = self.spec()
        except InputError as e:
            self.refuse(e)
            return None
        self.clear()
        points, records = spec.n_grid(), spec.n_records()
        sets = points * spec.seeds
        levels = points // max(records, 1)
        core_s = records * RECORD_S + sets * SET_S
        self.cost.value = (f"cost: {points:,} points ({records:,} simulated records × {levels} noise level"
                           f"{'s' * (levels != 1)}) × {spec.seeds} seeds = {sets:,} noisy feature sets, "
                           f"≈ {core_s:.1f} s of a core (this session's limit: {self.budget.sets:,} sets, "
                           f"{self.budget.records:,} records)")
        self.cost.styles = {"font-size": "13px", "color": "inherit"}
        return spec

    def refuse(self, e: InputError) -> None:
        """Show ``e`` beside the axis it names (its label and range), else under the cost line."""
        self.clear()
        rows = [e.row] if isinstance(e, RowRefusal) else [r for r in self.rows if e.field == f"axis {r.name}"]
        if rows:
            row = rows[0]
            row.message.value = f"{row.label()}: {e.message}"
            row.message.visible = True
            self.cost.value = "refused: see the axis above"
        else:
            self.cost.value = f"refused ({e.field}): {e.message}"
        self.cost.styles = {"font-size": "13px", **FIELD_ERROR_STYLE}

    def clear(self) -> None:
        for r in self.rows:
            r.message.visible = False


class RowRefusal(InputError):
    """A refusal of one axis row's values (shown beside that row)."""

    def __init__(self, row: AxisRow, e: InputError) -> None:
        super().__init__(e.field, e.message)
        self.row = row
