"""Writing a plot's data: only the columns that changed go to the browser.

A view recomputes its columns on every change of the scenario; :func:`write_columns` compares them with what the
source holds and sends the changed columns alone (or the whole data when a column's length or the column names
changed), so an edit that moves one curve sends one curve.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from bokeh.models import ColumnDataSource

__all__ = ["write_columns", "changed_columns"]


def write_columns(src: ColumnDataSource, data: dict[str, Any]) -> bool:
    """Write ``data`` into ``src``: only the columns that changed (:func:`changed_columns`), or the whole dict when a
    column's length or the column names changed. Returns whether anything was written."""
    changed = changed_columns(src.data, data)
    if changed is None:
        src.data = data
    elif changed:
        src.data.update(changed)
    return changed is None or bool(changed)


def changed_columns(old: Mapping[str, Any], new: Mapping[str, Any]) -> dict[str, Any] | None:
    """The columns of ``new`` whose values differ from ``old``'s, or ``None`` when only a whole new data dict will do
    (other column names, or a column of another length: a partial update would leave columns of unequal length).

    Equal means the same length, kind of values (numbers, strings, …) and elements (``NaN`` never equals).
    """
    if set(old) != set(new):
        return None
    out = {}
    for c, v in new.items():
        if len(old[c]) != len(v):
            return None
        try:
            a, b = np.asarray(old[c]), np.asarray(v)
        except ValueError:          # ragged (lists of lists): sent as it is
            out[c] = v
            continue
        if a.shape != b.shape or a.dtype.kind != b.dtype.kind or not np.array_equal(a, b):
            out[c] = v
    return out
