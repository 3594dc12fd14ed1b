"""The parameter schema: ``param`` types with a unit, and the one check of a value against them.

One description of each parameter (bounds, unit, doc) serves the widgets, the CLI help and the
validation; :func:`check_param` makes the validation speak the project's error language (the field name
and the allowed range, e.g. ``zeta: -1 is outside the allowed range [0, 1]``), and :class:`Schema` applies it
to the values a parameter class is constructed with.
"""

from __future__ import annotations

from typing import Any

import param

from .errors import InputError, check_int, check_range, excerpt

__all__ = ["Schema", "Number", "Integer", "check_param", "COMMON", "HIDDEN", "schema_fields", "dashboard_fields",
           "schema_labels"]

#: ``precedence`` of a parameter shown on the dashboard's first screen; without a precedence a parameter is shown in
#: the *advanced* card, with :data:`HIDDEN` not at all (it stays settable by the scenario JSON, the API and the CLI).
COMMON = 1.0
HIDDEN = -1.0


def schema_fields(owner: type[param.Parameterized]) -> tuple[str, ...]:
    """Every parameter of ``owner`` in declaration order (param's own ``name`` left out)."""
    return tuple(n for n in owner.param if n != "name")


def dashboard_fields(owner: type[param.Parameterized], common: bool) -> tuple[str, ...]:
    """The parameters of ``owner`` the dashboard shows on its first screen (``common``) or in its advanced card."""
    def shown(p: param.Parameter) -> bool:
        prec = p.precedence
        return prec == COMMON if common else prec is None or (prec >= 0 and prec != COMMON)
    return tuple(n for n in schema_fields(owner) if shown(owner.param[n]))


def schema_labels(*owners: type[param.Parameterized]) -> dict[str, str]:
    """``{field: label}`` of every parameter of ``owners``: the words a user sees for it."""
    return {n: o.param[n].label for o in owners for n in schema_fields(o)}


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


class Schema(param.Parameterized):
    """A parameter class that checks the values it is constructed with by :func:`check_param`.

    ``Schema(**values)`` raises :class:`InputError` naming the field and its allowed range (param itself would
    raise a bare ``ValueError``); widgets bound to the parameters cannot leave the bounds anyway.
    """

    def __init__(self, **params: Any) -> None:
        cls = type(self)
        for k, v in params.items():
            if k != "name" and k in cls.param:
                params[k] = check_param(cls, k, v)
        super().__init__(**params)


class Number(param.Number):
    """``param.Number`` with a ``unit`` (shown in range texts and messages)."""

    __slots__ = ["unit"]

    def __init__(self, default: Any = 0.0, *, unit: str = "", **kw: Any) -> None:
        super().__init__(default, **kw)
        self.unit = unit


class Integer(param.Integer):
    """``param.Integer`` with a ``unit`` (shown in range texts and messages)."""

    __slots__ = ["unit"]

    def __init__(self, default: Any = 0, *, unit: str = "", **kw: Any) -> None:
        super().__init__(default, **kw)
        self.unit = unit
