"""The view in the link: besides the scenario (``?s=``), the address bar holds what is shown, so a
lecturer hands out one link per exercise.

=========  ==================================================================  =============================
key        what                                                                example
=========  ==================================================================  =============================
``tab``    the tab shown: ``teeth``, ``spectrum``, ``ranking``, ``studies``,    ``tab=spectrum``
           ``explore``, ``measured`` (the tab's title is accepted too)
``signal`` the signal of the waveform and spectrum views (``state.signal``)     ``signal=res``
``cond``   the condition the pit editor edits                                  ``cond=slight``
``tooth``  the pit editor's tooth, 1-based as the page shows it (1 … Z1)       ``tooth=4``
``h``      the spectrum zoom's mesh harmonic                                   ``h=2``
``unit``   the spectrum's frequency axis: ``Hz`` or ``order``                  ``unit=order``
``focus``  the condition the views emphasise (the propagation player), or ""   ``focus=severe``
``diff``   the stiffness and waveform views as differences from the reference  ``diff=1``
           condition (``1``) or as they are (``0``)
``at``     the part of the page scrolled into view once drawn: ``pits``,        ``at=waveform``
           ``stiffness``, ``waveform``, ``spectrum``, ``ranking``, ``studies``
           (:data:`..views.lesson.LANDINGS`)
=========  ==================================================================  =============================

:func:`parse_view` checks a link's values (a bad one is left out, with a message naming the key, the value and what
is allowed); :func:`apply_view` sets the accepted ones on the page's components; :func:`sync_view` keeps the
address bar equal to the view afterwards (``pn.state.location.update_query``, like ``?s=``).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import panel as pn

from ..views.lesson import lesson_options
from .state import SIGNALS, SessionState

log = logging.getLogger("gearviz.ui")

__all__ = ["TAB_KEYS", "VIEW_KEYS", "link_args", "parse_view", "apply_view", "view_query", "sync_view"]

TAB_KEYS = ("teeth", "spectrum", "ranking", "studies", "explore", "measured")
"""The ``tab`` values, in the order of the dashboard's tabs."""

VIEW_KEYS = ("tab", "signal", "cond", "tooth", "h", "unit", "focus", "diff")
"""The link's keys for the view (``s`` holds the scenario)."""

UNITS = {"hz": "Hz", "order": "order", "orders": "order"}


def link_args() -> dict[str, str]:
    """The session's query arguments as text (first value of each; ``{}`` outside a server session)."""
    args = pn.state.session_args if pn.state.curdoc is not None else None
    out: dict[str, str] = {}
    for k, v in (args or {}).items():
        if v:
            raw = v[0]
            out[str(k)] = raw.decode("utf-8", "replace") if isinstance(raw, bytes) else str(raw)
    return out


def _cut(text: str, n: int = 40) -> str:
    return text if len(text) <= n else text[: n - 1] + "…"


def parse_view(args: Mapping[str, str], tab_titles: Sequence[str], conditions: Sequence[str], z1: int,
               harmonics: tuple[int, int]) -> tuple[dict[str, Any], list[str]]:
    """The accepted view values of a link's ``args`` and a message for each value left out.

    Returns ``(values, problems)``: ``values`` maps the keys of :data:`VIEW_KEYS` to checked values (``tab`` an index,
    ``tooth`` 0-based, ``focus`` a condition name or ``''``); ``problems`` are messages such as
    ``"tab=99 ignored (tab is one of teeth, spectrum, …)"``.
    """
    values: dict[str, Any] = {}
    problems: list[str] = []

    def bad(key: str, allowed: str) -> None:
        problems.append(f"{key}={_cut(args[key])} ignored ({key} is {allowed})")

    def condition(key: str, allow_all: bool) -> str | None:
        text = args[key].strip()
        if allow_all and text.lower() in ("", "all"):
            return ""
        match = [c for c in conditions if c == text] or [c for c in conditions if c.lower() == text.lower()]
        if match:
            return match[0]
        bad(key, "a condition of the scenario: " + ", ".join(conditions) + (" or all" if allow_all else ""))
        return None

    if "tab" in args:
        text = args["tab"].strip().lower()
        titles = [t.lower() for t in tab_titles]
        idx = next((i for i, k in enumerate(TAB_KEYS[: len(tab_titles)]) if text in (k, titles[i], titles[i].split()[0])),
                   None)
        if idx is None:
            bad("tab", "one of " + ", ".join(TAB_KEYS[: len(tab_titles)]))
        else:
            values["tab"] = idx
    if "signal" in args:
        text = args["signal"].strip().lower()
        if text in SIGNALS:
            values["signal"] = text
        else:
            bad("signal", "one of " + ", ".join(SIGNALS))
    if "cond" in args and (c := condition("cond", allow_all=False)) is not None:
        values["cond"] = c
    if "tooth" in args:
        try:
            n = int(args["tooth"].strip())
        except ValueError:
            n = 0
        if 1 <= n <= z1:
            values["tooth"] = n - 1
        else:
            bad("tooth", f"a tooth number from 1 to {z1}")
    if "h" in args:
        lo, hi = harmonics
        try:
            h = int(args["h"].strip())
        except ValueError:
            h = lo - 1
        if lo <= h <= hi:
            values["h"] = h
        else:
            bad("h", f"a mesh harmonic from {lo} to {hi}")
    if "unit" in args:
        unit = UNITS.get(args["unit"].strip().lower())
        if unit is None:
            bad("unit", "Hz or order")
        else:
            values["unit"] = unit
    if "focus" in args and (c := condition("focus", allow_all=True)) is not None:
        values["focus"] = c
    if "diff" in args:
        text = args["diff"].strip().lower()
        if text in ("1", "0", "true", "false", "yes", "no", "on", "off"):
            values["diff"] = text in ("1", "true", "yes", "on")
        else:
            bad("diff", "1 (differences from the reference condition) or 0")
    return values, problems


def apply_view(values: Mapping[str, Any], *, tabs: Any, state: SessionState, editor: Any, spectrum: Any) -> None:
    """Set the checked ``values`` (from :func:`parse_view`) on the page: the tabs, the state, the pit editor and
    the spectrum view."""
    if "signal" in values:
        state.signal = values["signal"]
    if "focus" in values:
        state.focus = values["focus"]
    if "diff" in values:
        lesson_options(state).difference = values["diff"]
    editor_changes = {k: values[v] for k, v in (("condition", "cond"), ("tooth", "tooth")) if v in values}
    if editor_changes:
        editor.param.update(**editor_changes)
    spec_changes = {k: values[v] for k, v in (("harmonic", "h"), ("unit", "unit")) if v in values}
    if spec_changes:
        spectrum.param.update(**spec_changes)
    if "tab" in values:
        tabs.active = values["tab"]


def view_query(*, tabs: Any, state: SessionState, editor: Any, spectrum: Any) -> dict[str, str]:
    """The view's link values, as :func:`parse_view` reads them back."""
    active = int(tabs.active or 0)
    return {"tab": TAB_KEYS[active] if active < len(TAB_KEYS) else TAB_KEYS[0], "signal": state.signal,
            "cond": editor.condition, "tooth": str(int(editor.tooth) + 1), "h": str(int(spectrum.harmonic)),
            "unit": spectrum.unit, "focus": state.focus, "diff": "1" if lesson_options(state).difference else "0"}


def sync_view(*, tabs: Any, state: SessionState, editor: Any, spectrum: Any, now: bool = False) -> None:
    """From now on keep the address bar's view keys equal to the page's view (``now``: write them at once too,
    e.g. to replace a link's bad values)."""
    loc = pn.state.location
    if loc is None:
        return
    last: dict[str, str] = {}

    def push(*_: Any) -> None:
        try:
            q = view_query(tabs=tabs, state=state, editor=editor, spectrum=spectrum)
            if q != last:
                last.clear()
                last.update(q)
                loc.update_query(**q)
        except Exception:  # noqa: BLE001 - a URL that does not follow is no reason for a traceback
            log.exception("could not update the URL's view")
    tabs.param.watch(push, ["active"])
    state.param.watch(push, ["signal", "focus"])
    lesson_options(state).param.watch(push, ["difference"])
    editor.param.watch(push, ["condition", "tooth"])
    spectrum.param.watch(push, ["harmonic", "unit"])
    if now:   # once the page is up (the location is synced with the browser then)
        if pn.state.curdoc is not None and pn.state.curdoc.session_context is not None:
            pn.state.onload(push)
        else:
            push()
