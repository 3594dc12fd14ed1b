"""The one error type for bad input and the one set of checks that raise it.

Every layer (CLI, pipeline, dashboard) shows an :class:`InputError` plainly: the field as the user sees it,
what is wrong and the allowed range. The checks here are strict about types: a bool, a string, a complex
number or a list is not a number, whatever ``float()`` would make of it, and a message quotes at most a short
excerpt of the offending value.
"""

from __future__ import annotations

import json
import math
import numbers
from typing import Any

__all__ = ["InputError", "check_range", "check_int", "parse_float", "range_text", "excerpt", "parse_json", "MAX_JSON_CHARS",
           "MAX_JSON_DEPTH"]

#: Longest JSON text (scenario files, layouts, links) accepted [characters].
MAX_JSON_CHARS = 2_000_000
#: Deepest nesting of JSON arrays/objects accepted (a scenario needs 5).
MAX_JSON_DEPTH = 12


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


def excerpt(value: Any, limit: int = 48) -> str:
    """``repr(value)`` cut to about ``limit`` characters (a 10 MB field must not make a 10 MB message)."""
    if isinstance(value, str) and len(value) > 4 * limit:
        value = value[: 2 * limit]  # repr of a huge string is never built
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 4 * limit:
        return f"an integer of {value.bit_length()} bits"
    try:
        r = repr(value)
    except Exception:  # pragma: no cover - a repr that fails is still not worth a traceback
        r = f"<{type(value).__name__}>"
    return r if len(r) <= limit else r[: limit - 1] + "…"


def _bound(x: float) -> str:
    """A range end as typed: whole numbers in full (``4294967295``, not ``4.29497e+09``), others by ``:g``."""
    return str(int(x)) if isinstance(x, numbers.Integral) else f"{x:g}"


def range_text(lo: float | None, hi: float | None, lo_open: bool = False, hi_open: bool = False, unit: str = "") -> str:
    """``[lo, hi]`` / ``(lo, hi)`` as the checks quote it (``-inf``/``inf`` for a missing end), unit appended."""
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    lo_s = "-inf" if lo is None else _bound(lo)
    hi_s = "inf" if hi is None else _bound(hi)
    return f"{left}{lo_s}, {hi_s}{right}{unit}"


def check_range(field: str, value: Any, lo: float | None = None, hi: float | None = None,
                *, lo_open: bool = False, hi_open: bool = False, unit: str = "") -> float:
    """Return ``value`` as float, or raise :class:`InputError` naming ``field`` and the allowed range.

    Only real numbers are numbers: ``int``, ``float`` and numpy's real scalars (not ``bool``, ``str``, complex
    or containers). Non-finite values and values outside ``[lo, hi]`` (open ends with ``lo_open``/``hi_open``)
    are refused.
    """
    rng = range_text(lo, hi, lo_open, hi_open, unit)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(field, f"must be a number in {rng}, got {excerpt(value)}")
    try:
        v = float(value)
    except (OverflowError, ValueError, TypeError):
        raise InputError(field, f"must be a number in {rng}, got {excerpt(value)}") from None
    if not math.isfinite(v):
        raise InputError(field, f"must be a finite number in {rng}, got {excerpt(value)}")
    bad = (lo is not None and (v < lo or (lo_open and v == lo))) or (
        hi is not None and (v > hi or (hi_open and v == hi)))
    if bad:
        raise InputError(field, f"{v:g}{unit} is outside the allowed range {rng}")
    return v


def check_int(field: str, value: Any, lo: int | None = None, hi: int | None = None, *, unit: str = "") -> int:
    """Return ``value`` as int if it is an integer (``int`` or a numpy integer, not ``bool``) in ``[lo, hi]``.

    A float is refused even when whole (``3.0``): integer fields are counts and indices.
    """
    rng = range_text(lo, hi, False, False, unit)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(field, f"must be a whole number in {rng}, got {excerpt(value)}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise InputError(field, f"{excerpt(v)}{unit} is outside the allowed range {rng}")
    return v


def parse_float(field: str, text: str, *, where: str = "", hint: str = "") -> float:
    """Typed ``text`` as a finite float, else :class:`InputError` naming ``field`` (``where`` leads the message, e.g.
    the line it came from; ``hint`` follows "is not a number")."""
    lead = f"{where}: " if where else ""
    s = text.strip()
    try:
        v = float(s)
    except ValueError:
        raise InputError(field, f"{lead}{excerpt(s)} is not a number{hint}") from None
    if not math.isfinite(v):
        raise InputError(field, f"{lead}{excerpt(s)} is not a finite number")
    return v


def _reject_constant(name: str) -> Any:
    raise InputError("json", f"{name} is not a number JSON allows; use a finite number")


def _finite_float(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise InputError("json", f"number {excerpt(text)} is too large (not a finite double)")
    return v


def parse_json(text: Any, field: str) -> Any:
    """``json.loads(text)``, or :class:`InputError` naming ``field`` and what is wrong with the text.

    Bounded before parsing: at most :data:`MAX_JSON_CHARS` characters and :data:`MAX_JSON_DEPTH` levels of
    nesting; ``NaN``/``Infinity`` and numbers beyond a double (``1e400``) or with thousands of digits are refused.
    """
    if isinstance(text, bytes | bytearray):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(field, "is not UTF-8 text") from None
    if not isinstance(text, str):
        raise InputError(field, f"must be JSON text, got {type(text).__name__}")
    if len(text) > MAX_JSON_CHARS:
        raise InputError(field, f"is {len(text):,} characters long; at most {MAX_JSON_CHARS:,} are accepted")
    # a cheap bound on nesting before the parser recurses: count the deepest run of open brackets
    depth = deepest = 0
    in_str = esc = False
    for ch in text if text.count("[") + text.count("{") > MAX_JSON_DEPTH else ():
        if in_str:
            if esc:
                esc = False
            elif ch == "\\":
                esc = True
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
        elif ch in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > MAX_JSON_DEPTH:
                    raise InputError(field, f"is nested more than {MAX_JSON_DEPTH} levels deep")
        elif ch in "]}":
            depth -= 1
    try:
        return json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float)
    except InputError as e:
        raise InputError(field, e.message) from None
    except json.JSONDecodeError as e:
        raise InputError(field, f"not valid JSON: {e.msg} at position {e.pos}") from None
    except (ValueError, RecursionError) as e:  # e.g. an integer of more than 4300 digits
        raise InputError(field, f"not valid JSON: {excerpt(str(e), 80)}") from None
