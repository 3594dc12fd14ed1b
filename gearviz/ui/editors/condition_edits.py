"""The sidebar's edits of the health conditions, as pure functions: a scenario and the user's input in, the new
conditions out (or an :class:`~gearviz.errors.InputError` naming the field).

The scenario panel submits what these return; a preset's most damaged tooth ``n`` is 0-based here (the page shows
1…Z1).
"""

from __future__ import annotations

import re

from ...errors import InputError
from ...pitting import LEVELS, PitLayout, preset_layout
from ...scenario import Condition, Scenario
from .fields import parse_number

__all__ = ["renamed", "reset_to", "with_labels", "removed", "added"]

Conditions = tuple[Condition, ...]


def renamed(sc: Scenario, i: int, name: str) -> Conditions:
    """Condition ``i`` under a new name (its layout renamed with it)."""
    name = (name or "").strip()
    if not name:
        raise InputError(f"conditions[{i}].name", "a condition needs a name")
    c = sc.conditions[i]
    return sc.conditions[:i] + (Condition(name, c.layout.renamed(name), c.label),) + sc.conditions[i + 1:]


def reset_to(sc: Scenario, i: int, level: str, n: int) -> Conditions:
    """Condition ``i``'s pits replaced by the preset ``level`` with the most damaged tooth ``n`` (docs/model.md §3)."""
    if level not in LEVELS:
        raise InputError("reset to", f"unknown preset {level!r}; allowed: {', '.join(LEVELS)}")
    c = sc.conditions[i]
    lay = preset_layout(level, sc.geometry(), n=n).renamed(c.name)
    return sc.conditions[:i] + (Condition(c.name, lay, c.label),) + sc.conditions[i + 1:]


def with_labels(sc: Scenario, text: str) -> Conditions:
    """The conditions with the labels of "0, 1, 2, 3" (one number each, in order), or none (pitted area) when empty."""
    parts = [p for p in re.split(r"[,;\s]+", (text or "").strip()) if p]
    if parts and len(parts) != len(sc.conditions):
        raise InputError("labels", f"give one number per condition ({len(sc.conditions)}, in order), got {len(parts)}")
    labels = ([float(parse_number(p, field=f"labels[{i}]")) for i, p in enumerate(parts)] if parts
              else [None] * len(sc.conditions))
    return tuple(Condition(c.name, c.layout, lab) for c, lab in zip(sc.conditions, labels, strict=True))


def removed(sc: Scenario, i: int) -> Conditions:
    """The conditions without condition ``i``."""
    return sc.conditions[:i] + sc.conditions[i + 1:]


def added(sc: Scenario) -> Conditions:
    """The conditions and a new healthy one, named "condition k" with the first k not taken."""
    names = {c.name for c in sc.conditions}
    k = len(sc.conditions) + 1
    while f"condition {k}" in names:
        k += 1
    name = f"condition {k}"
    return sc.conditions + (Condition(name, PitLayout.healthy(sc.geometry().pinion.Z, name=name)),)
