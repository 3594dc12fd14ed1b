"""The propagation player: steps through the health conditions (perfect → slight → moderate → severe by default),
setting ``state.focus`` to the one shown, so the views emphasise it, and the pit editor's condition with it;
the stop "all" sets ``focus = ''`` (every condition alike).

A Panel ``DiscretePlayer`` (plain Bokeh model; the server only sees a new value per step), its options following
the conditions' names when they are added, removed or renamed.
"""

from __future__ import annotations

from typing import Any

import panel as pn
import param

from ..session.state import SessionState
from ..session.text import PlainText

__all__ = ["PropagationPlayer", "ALL"]

ALL = "all"
"""The player's stop where no condition is emphasised (``state.focus == ''``)."""
INTERVAL_MS = 3000
"""Time on each condition while playing: long enough to point at a spike and say what grew (a play-through of the
four default conditions lasts about 12 s)."""


class PropagationPlayer:
    """Step through the conditions of ``state.scenario``; ``editor`` (a :class:`~gearviz.ui.editors.pit_editor.PitEditor`,
    or anything with a ``condition`` parameter) follows the condition shown."""

    def __init__(self, state: SessionState, editor: param.Parameterized | None = None,
                 interval_ms: int = INTERVAL_MS) -> None:
        self.state = state
        self.editor = editor
        self._names = self._condition_names()
        self.widget = pn.widgets.DiscretePlayer(
            label="step through the propagation", options=[ALL, *self._names],
            value=state.focus if state.focus in self._names else ALL, interval=interval_ms, loop_policy="once",
            show_loop_controls=False, visible_buttons=["first", "previous", "pause", "play", "next", "last"],
            show_value=True, value_align="start", css_classes=["gv-player"], width=280, margin=(0, 10))
        self.note = PlainText(value=self._note_text(), margin=(0, 10), sizing_mode="stretch_width",
                              styles={"color": "#555", "font-size": "12px"}, css_classes=["gv-player-note"])
        self.widget.param.watch(self._on_step, ["value"])
        state.param.watch(self._on_scenario, ["scenario"])
        state.param.watch(self._on_focus, ["focus"])

    def _condition_names(self) -> list[str]:
        return [c.name for c in self.state.scenario.conditions]

    def _note_text(self) -> str:
        names = self._names
        path = " → ".join(names) if len(names) <= 4 else f"{names[0]} → … → {names[-1]} ({len(names)} conditions)"
        return f"{path}: the views emphasise the condition shown and the pit editor edits it; all: every condition alike"

    def _on_step(self, event: Any) -> None:
        name = event.new
        focus = "" if name == ALL or name not in self._names else name
        if self.state.focus != focus:
            self.state.focus = focus
        if focus and self.editor is not None and getattr(self.editor, "condition", None) != focus:
            self.editor.condition = focus

    def _on_focus(self, event: Any) -> None:
        want = event.new if event.new in self._names else ALL
        if self.widget.value != want:
            self.widget.value = want

    def _on_scenario(self, *_: Any) -> None:
        names = self._condition_names()
        if names == self._names:
            return
        self._names = names
        value = self.widget.value if self.widget.value in names else ALL
        self.widget.param.update(options=[ALL, *names], value=value)
        self.note.value = self._note_text()
        if self.state.focus and self.state.focus not in names:
            self.state.focus = ""

    def __panel__(self) -> pn.viewable.Viewable:
        # the note beside the buttons: the player is one row above the waveforms it steps through
        return pn.Row(self.widget, self.note, css_classes=["gv-player-box"], sizing_mode="stretch_width")
