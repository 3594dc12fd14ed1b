"""The undo/redo history of one session: the accepted scenarios, in the order they were shown.

:class:`History` knows nothing of Panel or of the pipeline; :class:`~gearviz.ui.session.state.SessionState` records a
scenario when its result is shown (so a refused change never enters, and the many submits of one drag, coalesced
into one evaluation, make one entry) and moves through the entries with ``undo()``/``redo()``.
"""

from __future__ import annotations

from typing import Generic, TypeVar

__all__ = ["History", "HISTORY_LENGTH"]

HISTORY_LENGTH = 50
"""Accepted scenarios kept per session (the oldest are dropped first)."""

T = TypeVar("T")


class History(Generic[T]):
    """A bounded list of accepted states with a position: ``record`` after an edit, ``back``/``forward`` to move.

    Parameters
    ----------
    limit
        The most entries kept (≥ 2); recording beyond it drops the oldest.
    """

    def __init__(self, limit: int = HISTORY_LENGTH) -> None:
        if limit < 2:
            raise ValueError(f"a history needs room for at least 2 entries, not {limit}")
        self.limit = limit
        self._entries: list[T] = []
        self._pos = -1

    def __len__(self) -> int:
        return len(self._entries)

    @property
    def current(self) -> T | None:
        """The entry at the position (None before the first record)."""
        return self._entries[self._pos] if self._entries else None

    @property
    def can_undo(self) -> bool:
        """Whether there is an entry before the position."""
        return self._pos > 0

    @property
    def can_redo(self) -> bool:
        """Whether there is an entry after the position (an undone one)."""
        return 0 <= self._pos < len(self._entries) - 1

    def record(self, item: T) -> bool:
        """A newly accepted state: drop the undone entries after the position, append ``item``. An item equal to
        the current entry is not recorded again (returns False)."""
        if self._entries and self._entries[self._pos] == item:
            return False
        del self._entries[self._pos + 1:]
        self._entries.append(item)
        if len(self._entries) > self.limit:
            del self._entries[: len(self._entries) - self.limit]
        self._pos = len(self._entries) - 1
        return True

    def back(self) -> T | None:
        """Move one entry back and return it (None, not moving, at the first entry)."""
        if not self.can_undo:
            return None
        self._pos -= 1
        return self._entries[self._pos]

    def forward(self) -> T | None:
        """Move one entry forward and return it (None, not moving, at the newest entry)."""
        if not self.can_redo:
            return None
        self._pos += 1
        return self._entries[self._pos]
