"""The one error type for bad input, so every layer (CLI, pipeline, dashboard) can show it plainly."""

from __future__ import annotations

import json
from typing import Any


class InputError(ValueError):
    """A request the model cannot honour.

    Parameters
    ----------
    field
        Name of the offending field as the user sees it (e.g. ``"Z1"`` or ``"pit[2].radius"``).
    message
        What is wrong and the allowed range.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


def check_range(field: str, value: float, lo: float | None = None, hi: float | None = None,
                *, lo_open: bool = False, hi_open: bool = False, unit: str = "") -> float:
    """Return ``value`` as float, or raise :class:`InputError` naming ``field`` and the allowed range."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(field, f"must be a number, got {value!r}") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise InputError(field, f"must be a finite number, got {value!r}")
    bad = (lo is not None and (v < lo or (lo_open and v == lo))) or (
        hi is not None and (v > hi or (hi_open and v == hi)))
    if bad:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise InputError(field, f"{v:g}{unit} is outside the allowed range {left}{lo_s}, {hi_s}{right}{unit}")
    return v


def parse_json(text: str, field: str) -> Any:
    """``json.loads(text)``, or :class:`InputError` naming ``field`` and where the text stops being JSON."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(field, f"not valid JSON: {e.msg} at position {e.pos}") from None
