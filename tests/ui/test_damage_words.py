"""The damage estimate of a measured record in words: the nearest model condition, and what its spread means."""

from __future__ import annotations

import math

from gearviz.ui.views.measured_overlay import Position

CONDS = (("perfect", 0.0), ("slight", 0.0577), ("moderate", 0.233), ("severe", 0.583))


def _pos(values: tuple[float, ...]) -> Position:
    ok = [v for v in values if math.isfinite(v)]
    ok.sort()
    med = ok[len(ok) // 2] if len(ok) % 2 else (ok[len(ok) // 2 - 1] + ok[len(ok) // 2]) / 2
    return Position(features=tuple(f"RAW-F{12 + i}" for i in range(len(values))), values=values, per_feature=values,
                    median=med, low=min(ok), high=max(ok), conditions=CONDS)


def test_a_record_of_the_severe_condition_reads_severe():
    p = _pos((0.583, 0.583, 0.583, 0.583, 0.583))
    assert p.in_words() == "at 'severe' (label 0.583)"
    text = p.text()
    assert "0.583, at 'severe' (label 0.583)" in text and "all 5 features agree" in text and "spread" not in text


def test_between_two_conditions_and_beyond_the_last():
    p = _pos((0.30, 0.35, 0.40))
    assert p.in_words() == "between 'moderate' (0.233) and 'severe' (0.583), nearer 'moderate'"
    assert "spread 0.3–0.4 over 3 of 3 features" in p.text()
    assert _pos((0.9, 0.95)).in_words() == "beyond 'severe' (0.583)"
    assert _pos((0.9, math.nan)).used == 1


def test_names_are_shown_as_text():
    p = Position(features=("RAW-F12",), values=(0.1,), per_feature=(0.1,), median=0.1, low=0.1, high=0.1,
                 conditions=(("<b>a</b>", 0.1), ("z", 0.5)))
    assert "<b>" not in p.in_words() and "\\<b\\>" in p.in_words()
