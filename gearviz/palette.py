"""The condition colours shared by the dashboard and the report (no Panel, no Bokeh: plain hex strings).

Condition ``i`` (healthy reference first, docs/model.md §8) has the same colour in every view and in the
standalone report: the reference grey, then warm colours that darken with the damage of the presets.
"""

from __future__ import annotations

__all__ = ["PALETTE", "condition_color"]

#: Colour of condition 0, 1, … (cycled beyond eight conditions).
PALETTE: tuple[str, ...] = ("#4d4d4d", "#e6a100", "#e0601b", "#b2182b", "#762a83", "#2166ac", "#1b7837", "#8c510a")


def condition_color(i: int) -> str:
    """Colour of condition ``i`` in every view (healthy reference grey, then warm colours)."""
    return PALETTE[i % len(PALETTE)]
