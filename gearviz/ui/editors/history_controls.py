"""The "↶ undo" / "↷ redo" buttons of the page header: they call
:meth:`~gearviz.ui.session.state.SessionState.undo` / :meth:`~gearviz.ui.session.state.SessionState.redo` and are disabled when
there is nothing to undo or redo. Ctrl+Z and Ctrl+Shift+Z press them (gearviz/ui/page/page_shim.py)."""

from __future__ import annotations

from typing import Any

import panel as pn

from ..session.state import SessionState

__all__ = ["undo_redo_buttons"]


def undo_redo_buttons(state: SessionState) -> tuple[pn.widgets.Button, pn.widgets.Button]:
    """The undo and redo buttons of ``state``, following ``state.can_undo`` / ``state.can_redo``."""
    kw: dict[str, Any] = {"color": "light", "variant": "outline", "width": 86, "margin": (10, 4)}
    # their tooltips are the buttons' native titles (set by gearviz/ui/page/page_shim.py): a Bokeh tooltip popover of
    # one button covers its neighbour
    undo = pn.widgets.Button(label="↶ undo", disabled=not state.can_undo, css_classes=["gv-undo"], **kw)
    redo = pn.widgets.Button(label="↷ redo", disabled=not state.can_redo, css_classes=["gv-redo"], **kw)
    undo.on_click(lambda _: state.undo())
    redo.on_click(lambda _: state.redo())

    def flags(*_: Any) -> None:
        if undo.disabled == state.can_undo:
            undo.disabled = not state.can_undo
        if redo.disabled == state.can_redo:
            redo.disabled = not state.can_redo
    state.param.watch(flags, ["can_undo", "can_redo"])
    return undo, redo
