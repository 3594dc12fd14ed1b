"""``param`` parameter types whose bad values raise :class:`~gearviz.errors.InputError`.

One description of each parameter (bounds, unit, doc) serves the widgets, the CLI help and the
validation; these types make the validation speak the project's error language: the field name and
the allowed range, e.g. ``zeta: -1 is outside the allowed range [0, 1]``.
"""

from __future__ import annotations

from typing import Any

import param

from .errors import InputError, check_int, check_range, excerpt

__all__ = ["Number", "Integer", "range_text", "check_param"]


def range_text(bounds: tuple[Any, Any], inclusive: tuple[bool, bool], unit: str = "") -> str:
    """``[lo, hi]``/``(lo, hi)`` text of a param bound, with an optional unit."""
    lo, hi = bounds
    left = "[" if inclusive[0] and lo is not None else "("
    right = "]" if inclusive[1] and hi is not None else ")"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f"{left}{lo_s}, {hi_s}{right}{(' ' + unit) if unit else ''}"


def check_param(owner: type[param.Parameterized], name: str, value: Any, field: str | None = None) -> Any:
    """Check ``value`` against the schema of ``owner.<name>`` (type, bounds, choices) and return it normalised.

    The one check of a parameter value that did not come through a widget (JSON, links, the Python API): the
    bounds are the parameter's own, so the widgets, the CLI help and this check never disagree. ``field`` is
    the name shown in the error (default ``name``).
    """
    p = owner.param[name]
    field = field or name
    if value is None and p.allow_None:
        return None
    if isinstance(p, param.Selector):
        if not any(value == o and type(value) is type(o) for o in p.objects):
            raise InputError(field, f"must be one of {', '.join(map(repr, p.objects))}, got {excerpt(value)}")
        return value
    unit = f" {p.unit}" if getattr(p, "unit", "") else ""
    lo, hi = p.bounds or (None, None)
    if isinstance(p, param.Integer):
        return check_int(field, value, lo, hi, unit=unit)
    ilo, ihi = p.inclusive_bounds
    return check_range(field, value, lo, hi, lo_open=not ilo, hi_open=not ihi, unit=unit)


class _Checked:
    """Mixin: translate param's ValueError on bounds and type into :class:`InputError`."""

    unit: str
    name: str

    def _validate_bounds(self, val: Any, bounds: Any, inclusive_bounds: Any) -> None:
        try:
            super()._validate_bounds(val, bounds, inclusive_bounds)  # type: ignore[misc]
        except ValueError:
            raise InputError(self.name, f"{val!r} is outside the allowed range "
                                        f"{range_text(bounds, inclusive_bounds, self.unit)}") from None

    def _validate_value(self, val: Any, allow_None: bool) -> None:
        try:
            super()._validate_value(val, allow_None)  # type: ignore[misc]
        except ValueError:
            raise InputError(self.name, f"must be a {self._kind}, got {val!r}") from None


class Number(_Checked, param.Number):
    """``param.Number`` with a ``unit`` and :class:`InputError` on bad values."""

    __slots__ = ["unit"]
    _kind = "number"

    def __init__(self, default: Any = 0.0, *, unit: str = "", **kw: Any) -> None:
        super().__init__(default, **kw)
        self.unit = unit


class Integer(_Checked, param.Integer):
    """``param.Integer`` with a ``unit`` and :class:`InputError` on bad values."""

    __slots__ = ["unit"]
    _kind = "whole number"

    def __init__(self, default: Any = 0, *, unit: str = "", **kw: Any) -> None:
        super().__init__(default, **kw)
        self.unit = unit
