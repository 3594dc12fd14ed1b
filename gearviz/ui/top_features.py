""""Top features now": the five best-ranked features of the result on screen and how they moved since the result
before it (issue 12 item 10), for the first tab, so a pit edit shows its effect on the ranking at once.

Nothing is computed: the list is ``state.result.ranking`` (sorted by |PCC|, docs/model.md §8), compared with the
ranking of the previous result. It is one Bokeh ``Div`` (Panel ``StaticText``) rewritten only when the result
changes, and only when its text changes.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import panel as pn

from ..pipeline import StudyResult
from ..ranking import FeatureScore
from .state import SessionState

__all__ = ["TopFeatures", "Move", "moves", "TOP_N"]

TOP_N = 5


@dataclass(frozen=True)
class Move:
    """One row of the list: the feature, its rank (1-based) and PCC now, and before the last change.

    ``old_rank`` is None when the feature was not scored before (or there was no earlier result).
    """

    feature: str
    rank: int
    pcc: float | None
    old_rank: int | None
    old_pcc: float | None

    @property
    def marker(self) -> str:
        """``↑n`` (moved up n places), ``↓n``, ``new`` (not ranked before) or ``''`` (same place)."""
        if self.old_rank is None:
            return "new"
        d = self.old_rank - self.rank
        return f"↑{d}" if d > 0 else f"↓{-d}" if d < 0 else ""

    @property
    def pcc_change(self) -> float | None:
        """PCC now minus before (None when either is missing)."""
        if self.pcc is None or self.old_pcc is None:
            return None
        return self.pcc - self.old_pcc


def _scored(ranking: Sequence[FeatureScore]) -> list[FeatureScore]:
    return [r for r in ranking if r.pcc is not None]


def moves(now: Sequence[FeatureScore], before: Sequence[FeatureScore] | None, n: int = TOP_N) -> list[Move]:
    """The first ``n`` scored features of ``now`` with their rank and PCC in ``before`` (None: no earlier result)."""
    old = {r.feature: (k, r.pcc) for k, r in enumerate(_scored(before or ()), 1)} if before is not None else {}
    out = []
    for k, r in enumerate(_scored(now)[:n], 1):
        o_rank, o_pcc = old.get(r.feature, (None, None)) if before is not None else (k, r.pcc)
        out.append(Move(r.feature, k, r.pcc, o_rank, o_pcc))
    return out


def _html(rows: list[Move], changed: bool) -> str:
    head = ("<table class='gv-top-table' style='border-collapse:collapse;font-size:12.5px;width:100%'>"
            "<tr style='color:#555;text-align:left'><th>#</th><th>feature</th><th style='text-align:right'>PCC</th>"
            "<th style='text-align:right' title='change of rank and PCC since the result before this one'>"
            "since last edit</th></tr>")
    body = []
    for m in rows:
        mark = m.marker
        colour = "#1a7f37" if mark.startswith("↑") or mark == "new" else "#b42318" if mark.startswith("↓") else "#555"
        dp = m.pcc_change
        dtext = "" if dp is None or abs(dp) < 5e-4 else f"{dp:+.3f}"
        change = " ".join(t for t in (mark, dtext) if t) or "–"
        body.append(f"<tr style='border-top:1px solid #e3e8ee'><td>{m.rank}</td><td><code>{html.escape(m.feature)}"
                    f"</code></td><td style='text-align:right'>{m.pcc:+.3f}</td>"
                    f"<td class='gv-top-change' style='text-align:right;color:{colour}'>{html.escape(change)}</td></tr>")
    if not rows:
        body.append("<tr><td colspan='4'>no feature could be scored for this scenario</td></tr>")
    note = "" if changed else ("<div style='color:#777;font-size:11.5px'>edit a pit or a parameter: the change of rank "
                               "(↑/↓) and of PCC appears here</div>")
    return head + "".join(body) + "</table>" + note


class TopFeatures:
    """The compact "top features now" list of one session (``__panel__``: a title and one ``StaticText``)."""

    def __init__(self, state: SessionState, n: int = TOP_N) -> None:
        self.state = state
        self.n = n
        self._before: tuple[FeatureScore, ...] | None = None
        self._shown: StudyResult | None = state.result
        self.rows: list[Move] = moves(state.result.ranking, None, n) if state.result is not None else []
        self.text = pn.widgets.StaticText(value=_html(self.rows, False), css_classes=["gv-top-features"],
                                          sizing_mode="stretch_width", margin=(0, 10))
        state.param.watch(self._on_result, ["result"])

    def _on_result(self, event: Any) -> None:
        res = event.new
        if res is None or res is self._shown:
            return
        before = self._shown.ranking if self._shown is not None else None
        self._shown = res
        self.rows = moves(res.ranking, before, self.n)
        text = _html(self.rows, before is not None)
        if self.text.value != text:
            self.text.value = text

    def __panel__(self) -> pn.viewable.Viewable:
        title = pn.widgets.StaticText(
            value=f"<b>Top {self.n} features now</b> <span style='color:#555;font-size:12px'>(|PCC| with the damage "
                  "label, docs/model.md §8; full table on the <i>Feature ranking</i> tab)</span>",
            margin=(0, 10), sizing_mode="stretch_width")
        return pn.Column(title, self.text, css_classes=["gv-top"], sizing_mode="stretch_width",
                         styles={"background": "#fafbfc", "border": "1px solid #e3e8ee", "border-radius": "4px"})
