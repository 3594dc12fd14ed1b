"""The pit editor's rows: the pits of one tooth as a table, a typed cell turned into a pit (or refused naming the
cell), and a free spot for a new pit: functions of :class:`~gearviz.pitting.Pit` tuples, no widgets."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import pandas as pd

from ...errors import InputError
from ...pitting import Pit
from .fields import parse_number

__all__ = ["PIT_COLUMNS", "PIT_TITLES", "PIT_WORDS", "NEW_PIT", "pits_frame", "pits_table", "edited_pit", "free_spot",
           "pits_from_columns"]

PIT_COLUMNS = ("u_mm", "z_mm", "radius_mm", "depth_mm")
PIT_TITLES = {"u_mm": "u [mm]", "z_mm": "z [mm]", "radius_mm": "r [mm]", "depth_mm": "δ [mm]"}
#: A column in words, as a refusal of a typed cell names it (the table's title at the end)
PIT_WORDS = {"u_mm": "height u above the base line", "z_mm": "position z across the face", "radius_mm": "radius r",
             "depth_mm": "depth δ"}
NEW_PIT = {"radius_mm": 1.0, "depth_mm": 1.0}
"""Radius and depth of a pit added by a tap or by "add pit" [mm] (the presets' size, docs/model.md §3)."""


def pits_frame(pits: Sequence[Pit]) -> pd.DataFrame:
    """The pits of one tooth as a table (one row per pit, columns :data:`PIT_COLUMNS`)."""
    return pd.DataFrame({c: [float(getattr(p, c)) for p in pits] for c in PIT_COLUMNS}, columns=list(PIT_COLUMNS))


def pits_table(pits: Sequence[Pit]) -> pd.DataFrame:
    """:func:`pits_frame` as the editable table holds it: each number as text (shortest repr, full precision).

    Text cells, so that whatever is typed (``abc``, an empty cell) reaches the server and is refused with a
    message: a number column cannot hold it, and Bokeh drops such an edit with a traceback in the server log.
    """
    return pits_frame(pits).map(repr).astype(object)


def edited_pit(pits: Sequence[Pit], row: int, column: str, text: Any) -> tuple[Pit, ...]:
    """``pits`` with the value typed into ``row``, ``column`` of the table; :class:`InputError` naming the cell (the
    table's column title) if the text is not a finite number."""
    field = f"pit[{row}].{column}"
    if not 0 <= row < len(pits) or column not in PIT_COLUMNS:
        raise InputError(field, "that cell is not in the table")
    try:
        v = parse_number(text, field=PIT_TITLES[column])
    except InputError as e:
        raise InputError(field, f"{PIT_WORDS[column]} [mm]: {e.message}; type a number of millimetres") from None
    return (*pits[:row], replace(pits[row], **{column: float(v)}), *pits[row + 1:])


def free_spot(pits: Sequence[Pit], u_mm: float, face_width_mm: float, radius_mm: float = 1.0) -> tuple[float, float]:
    """A position (u, z) for a new pit of ``radius_mm`` on the line ``u_mm`` that overlaps none of ``pits``.

    Mid-face first, then outwards across the face width (nearest to the middle first), then one pit diameter
    above and below; falls back to the face centre (where the validation will explain the overlap).
    """
    mid = face_width_mm / 2
    zs = np.arange(radius_mm, face_width_mm - radius_mm + 1e-9, 0.25)
    zs = np.concatenate([[mid], zs[np.argsort(np.abs(zs - mid), kind="stable")]])
    for du in (0.0, 2 * radius_mm, -2 * radius_mm):
        u = u_mm + du
        for z in zs:
            if all(math.hypot(p.u_mm - u, p.z_mm - z) >= p.radius_mm + radius_mm for p in pits):
                return float(u), float(z)
    return float(u_mm), mid


def pits_from_columns(data: dict[str, Sequence[float]], x: str = "z_mm", y: str = "u_mm") -> tuple[Pit, ...]:
    """The pits in a point-draw source's columns (a missing or non-finite radius or depth: the new-pit size); a
    position that is not a finite number is an :class:`InputError` naming the pit."""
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
    pits = []
    for i in range(n):
        try:
            pits.append(Pit(u_mm=num(us[i], float("nan")), z_mm=num(zs[i], float("nan")), radius_mm=num(rs[i], 1.0),
                            depth_mm=num(ds[i], 1.0)))
        except InputError as e:
            raise InputError(f"pit[{i}].{e.field.removeprefix('pit.')}", "the drawn position is not a number") from None
    return tuple(pits)
