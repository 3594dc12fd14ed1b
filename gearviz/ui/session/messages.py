"""What the dashboard calls things: field labels in plain words, 1-based tooth and pit numbers, readable refusals.

The core names fields by their code names and counts teeth and pits from 0 (``slight.tooth[10].pit[0].radius_mm``,
``n_rev``); the page shows plain words with the symbol and unit (*Record length n_rev [revolutions]*) and counts
teeth 1…Z1 and pits 1…n (*'slight', tooth 11, pit 1: radius*). :func:`humanise` turns a core message into the
page's words; the code names stay in the tooltips so a user can map a field to the scenario JSON and the CLI.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from ...dynamics import DynamicsConfig
from ...geometry import GearPair
from ...params import schema_labels
from ...scenario import ScenarioOptions

__all__ = ["FIELD_LABELS", "field_label", "humanise", "tooth_name"]

FIELD_LABELS: dict[str, str] = {
    # the schema's labels: gear pair, dynamic model, noise and signal options
    **schema_labels(GearPair, DynamicsConfig, ScenarioOptions),
    # the dashboard's own controls
    "snr": "noise",
    "labels": "damage labels",
    "conditions": "health conditions",
    "most damaged tooth n": "most damaged tooth n (presets)",
}
"""The label a user sees for each field code name (the code name stays in the tooltip)."""


def field_label(name: str) -> str:
    """The label a user sees for field ``name`` (the name itself when it has none)."""
    return FIELD_LABELS.get(name, name)


def tooth_name(j: int) -> str:
    """Tooth ``j`` (0-based, the core's index) as the page names it: ``"tooth j+1"``."""
    return f"tooth {j + 1}"


_PATH = re.compile(r"tooth\[(\d+)\](?:\.pit\[(\d+)\])?(?:\.(\w+))?")
_PIT = re.compile(r"\bpit\[(\d+)\]")
_INDEX = re.compile(r"^(labels)\[(\d+)\]")


def _where(path: str, names: Sequence[str]) -> str:
    """A core field path → the page's words: ``slight.tooth[10].pit[0].radius_mm`` → ``'slight', tooth 11, pit 1``."""
    parts: list[str] = []
    m = re.match(r"conditions\[(\d+)\](?:\.layout|\.name)?\.?", path)   # a scenario file's path
    if m:
        i = int(m.group(1))
        parts.append(f"'{names[i]}'" if i < len(names) else f"condition {i + 1}")
        path = path[m.end():]
    elif ".tooth[" in path:                       # '<condition name>.tooth[j]…'
        name, _, tail = path.partition(".tooth[")
        parts.append(f"'{name}'")
        path = "tooth[" + tail
    else:
        for name in sorted(names, key=len, reverse=True):
            if path == name or path.startswith(name + "."):
                parts.append(f"'{name}'")
                path = path[len(name):].lstrip(".")
                path = "" if path in ("layout", "name") else path
                break
    t = _PATH.match(path)
    if t:
        parts.append(tooth_name(int(t.group(1))))
        if t.group(2) is not None:
            parts.append(f"pit {int(t.group(2)) + 1}")
        path = path[t.end():]
    if path.strip("."):
        i = _INDEX.match(path)
        parts.append(f"damage label {int(i.group(2)) + 1}" if i else field_label(path.strip(".")))
    return ", ".join(parts)


_FIELD = re.compile(r"(?:^|(?<=: )|(?<=['\"(]))(?P<path>[^\s'\"():][^'\"():]*?): ")
_QUOTED = re.compile(r"(?<=: )'(?P<inner>[^']+?: [^']*)'")     # a core message quoted inside another
_TOOTH_RANGE = re.compile(r"tooth index is outside the allowed range \[0, (\d+)\]")
LINK_FIELDS = ("s",)
"""Fields that are the link's own parameters (``?s=``): the message says what the link held, not the key."""


def _is_path(path: str, names: Sequence[str]) -> bool:
    """Whether ``path`` (the text before a ``": "``) names a field: a code name or path without spaces, or a
    condition's path (its name may have spaces)."""
    return (" " not in path or ".tooth[" in path or path.startswith("conditions[")
            or any(path == n or path.startswith(n + ".") for n in names))


def humanise(message: str, names: Sequence[str] = ()) -> str:
    """A core refusal (``field: what is wrong``) in the page's words, with 1-based tooth and pit numbers.

    ``names`` are the scenario's condition names (to name ``conditions[i]``). Every field path of the message is
    turned into words, also one quoted inside another message (a link's scenario refused:
    ``s: the linked scenario is refused: 'early.tooth[3].pit[0].radius_mm: …'`` → ``the linked scenario is
    refused: 'early', tooth 4, pit 1: …``); ``pit[k]`` references and the core's 0-based tooth range are
    renumbered. Text that names no field passes through.
    """
    message = _QUOTED.sub(lambda m: humanise(m.group("inner"), names), message)

    def field(m: re.Match[str]) -> str:
        path = m.group("path").strip()
        if path in LINK_FIELDS:
            return ""
        return f"{_where(path, names)}: " if _is_path(path, names) else m.group(0)
    out = _FIELD.sub(field, message)
    out = _TOOTH_RANGE.sub(lambda m: f"the tooth number is outside 1 … {int(m.group(1)) + 1}", out)
    return _PIT.sub(lambda m: f"pit {int(m.group(1)) + 1}", out)
