"""The sidebar's fields: typed numbers parsed and checked against the parameter classes' bounds, the ✕ button.

A number box of Bokeh drops typed letters without a word, so every numeric field of the sidebar is a text box
whose text is parsed here (:func:`parse_number`, :func:`parse_field`); a refusal names the field's range as the
tooltip gives it.
"""

from __future__ import annotations

import math
from html import escape
from typing import Any

import panel as pn
import param
from bokeh.models import Button as BokehButton
from bokeh.models.dom import HTML

from ...errors import InputError, check_range, range_text
from ..session.text import PlainText

__all__ = ["UI_LIMITS", "FIELD_ERROR_STYLE", "FieldMessage", "parse_number", "parse_field", "check_bounds", "set_value", "fmt",
           "param_range_text", "remove_button"]

UI_LIMITS: dict[str, tuple[float, float]] = {"fs": (10e3, 400e3), "n_rev": (1, 16), "max_harmonic": (1, 20)}
"""Dashboard-only limits (a shared server must stay responsive); the model itself allows more."""
SR_ONLY = "position:absolute;width:1px;height:1px;overflow:hidden;clip-path:inset(50%);white-space:nowrap"
"""Inline style of text for screen readers only (the accessible name of the ✕ buttons; inline, as a DOM label
renders in a shadow root of its own)."""
FIELD_ERROR_STYLE = {"color": "#b00020", "font-size": "12px", "line-height": "1.3"}


def parse_number(text: Any, *, allow_none: bool = False, integer: bool = False, field: str = "value") -> float | int | None:
    """Parse a typed number ("5e8", "0.07", "", …), raising :class:`InputError` with a plain message."""
    if text is None or (isinstance(text, str) and not text.strip()):
        if allow_none:
            return None
        raise InputError(field, "a value is required")
    try:
        v = float(str(text).strip().replace("−", "-").replace(",", "."))
    except ValueError:
        raise InputError(field, f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise InputError(field, f"must be a finite number, got {text!r}")
    if integer:
        if not v.is_integer():
            raise InputError(field, f"must be a whole number, got {text!r}")
        return int(v)
    return v


def param_bounds(p: param.Parameter, name: str) -> tuple[Any, Any, bool, bool]:
    """``(lo, hi, lo_inclusive, hi_inclusive)`` of parameter ``p`` named ``name`` (the dashboard limit if any)."""
    lo, hi = getattr(p, "bounds", None) or (None, None)
    ilo, ihi = getattr(p, "inclusive_bounds", (True, True))
    if name in UI_LIMITS:
        lo, hi, ilo, ihi = UI_LIMITS[name][0], UI_LIMITS[name][1], True, True
    return lo, hi, ilo, ihi


def param_range_text(p: param.Parameter, name: str) -> str:
    """The allowed range of ``p`` as the tooltips and messages quote it (``[8, 200]``, ``(0, ∞)``)."""
    lo, hi, ilo, ihi = param_bounds(p, name)
    if lo is None and hi is None:
        return ""
    return range_text(lo, hi, not ilo, not ihi).replace("-inf", "−∞").replace("inf", "∞")


def check_bounds(cls: type[param.Parameterized], name: str, value: Any) -> None:
    """Raise :class:`InputError` if ``value`` is outside the bounds of ``cls.param[name]`` (or the UI limit)."""
    if value is None:
        return
    lo, hi, ilo, ihi = param_bounds(cls.param[name], name)
    try:
        check_range(name, value, lo, hi, lo_open=not ilo, hi_open=not ihi)
    except InputError as e:
        raise InputError(name, e.message + (" (dashboard limit)" if name in UI_LIMITS else "")) from None


def set_value(widget: pn.widgets.Widget, value: Any) -> None:
    """Show ``value`` in ``widget`` from the server (no event if it already shows it)."""
    if widget.value != value:
        widget.value = value


def fmt(v: Any) -> str:
    """A value as its text box shows it (``""`` for None)."""
    if v is None:
        return ""
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e5:
        return f"{v:g}"
    return f"{v:g}"


def parse_field(cls: type[param.Parameterized], name: str, value: Any) -> float | int | None:
    """The number typed into the box of ``cls.param[name]``; a refusal names the allowed range."""
    p = cls.param[name]
    integer = isinstance(p, param.Integer)
    try:
        return parse_number(value, allow_none=getattr(p, "allow_None", False), integer=integer, field=name)
    except InputError as e:
        rng = param_range_text(p, name)
        want = "a whole number" if integer else "a number"
        raise InputError(name, f"{e.message}; enter {want}" + (f" in {rng}" if rng else "")) from None


def remove_button(name: str, i: int) -> BokehButton:
    """The ✕ that removes condition ``name`` (row ``i``): its accessible name and its title say which.

    A Bokeh button (in a :class:`panel.pane.Bokeh`): its label may be a DOM node, so the ✕ is hidden from
    screen readers and "remove condition '<name>'" is read instead; the title is the mouse tooltip.
    """
    say = f"remove condition '{name}'"
    label = HTML(html=f'<span aria-hidden="true">✕</span><span style="{SR_ONLY}">{escape(say)}</span>')
    return BokehButton(label=label, width=36, button_type="light", css_classes=[f"gv-cond-remove-{i}"],
                       html_attributes={"title": f"{say} (at least 3 conditions are needed to rank features)"})


class FieldMessage:
    """One small red line shown right under the field whose change was refused (at most one at a time).

    Nothing is built into the page until a refusal: the line is inserted after the field (or the row holding
    it) in that field's container, and taken out again by :meth:`clear` (the next accepted change).
    """

    def __init__(self) -> None:
        self.text = PlainText(value="", css_classes=["gv-field-error"], styles=FIELD_ERROR_STYLE,
                                          margin=(0, 10, 4, 10), sizing_mode="stretch_width")
        self._anchors: dict[int, tuple[Any, Any, Any]] = {}
        self._home: Any = None

    def anchor(self, widget: Any, container: Any, after: Any = None) -> None:
        """A refusal caused by ``widget`` is shown in ``container`` (a Panel layout) after ``after`` (default: the
        widget itself)."""
        self._anchors[id(widget)] = (widget, container, widget if after is None else after)

    def show(self, widget: Any, text: str) -> None:
        """Show ``text`` under ``widget``; a widget without a place (or not on the page yet): nowhere."""
        entry = self._anchors.get(id(widget)) if widget is not None else None
        where = entry[1:] if entry is not None and entry[0] is widget else None
        with pn.io.hold():   # the new text and its new place reach the browser in one message
            self._show(where, text)

    def _show(self, where: tuple[Any, Any] | None, text: str) -> None:
        if self._home is not None and (where is None or where[0] is not self._home):
            self.clear()
        self.text.value = text
        if where is None:
            return
        container, after = where
        objects = [o for o in container.objects if o is not self.text]
        if not any(o is after for o in objects):
            return
        k = next(i for i, o in enumerate(objects) if o is after)
        objects.insert(k + 1, self.text)
        container.objects = objects
        self._home = container

    def clear(self) -> None:
        """Take the line off the page."""
        home, self._home = self._home, None
        if home is not None and any(o is self.text for o in home.objects):
            home.objects = [o for o in home.objects if o is not self.text]
