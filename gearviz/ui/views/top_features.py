""""Top features now": the five best-ranked features of the result on screen and how they moved since the result
before it, for the first tab, so a pit edit shows its effect on the ranking at once.

Nothing is computed: the list is ``state.result.ranking`` (sorted by |PCC|, docs/model.md §8), compared with the
ranking of the previous result. It is drawn as text on a small Bokeh canvas whose data are rewritten only when
the result changes, and only when its text changes (see :class:`TopFeatures` for why not HTML).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import panel as pn
from bokeh.models import ColumnDataSource, HoverTool, LabelSet, Range1d
from bokeh.plotting import figure

from ...errors import InputError
from ...features import feature_info
from ...pipeline import StudyResult
from ...ranking import FeatureScore
from ..session.state import SessionState
from .column_data import write_columns
from .figures import derived_glyphs, session_parts, share_parts

__all__ = ["TopFeatures", "Move", "moves", "table_data", "hover_data", "plain_name", "TOP_N"]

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


#: x positions (data units of the 0–1 wide canvas) and alignment of the four columns
COLUMNS = (("rank", 0.02, "left"), ("feature", 0.10, "left"), ("pcc", 0.58, "right"), ("change", 0.98, "right"))
# short enough for the 270 px the list gets beside a narrow sidebar (the hover says it in full)
HEADER = {"rank": "#", "feature": "feature", "pcc": "PCC", "change": "Δ since edit"}
UP, DOWN, SAME = "#1a7f37", "#b42318", "#555555"
ROW_PX = 21
HINT = "edit to see the moves (↑/↓, Δ PCC) here"


def _change(m: Move) -> tuple[str, str]:
    """The "since last edit" text of a row and its colour."""
    mark = m.marker
    colour = UP if mark.startswith("↑") or mark == "new" else DOWN if mark.startswith("↓") else SAME
    dp = m.pcc_change
    dtext = "" if dp is None or abs(dp) < 5e-4 else f"{dp:+.3f}"
    return " ".join(t for t in (mark, dtext) if t) or "–", colour


def table_data(rows: list[Move], changed: bool, n: int = TOP_N) -> dict[str, list[Any]]:
    """The canvas's text cells: one entry per (row, column), row 0 the header at the top (y = n + 1), then the
    features, then (before the first edit, or when nothing could be scored) a hint across the row under them."""
    out: dict[str, list[Any]] = {k: [] for k in ("x", "y", "text", "align", "colour", "weight")}

    def cell(x: float, y: float, text: str, align: str, colour: str = "#222222", weight: str = "normal") -> None:
        for k, v in zip(out, (x, y, text, align, colour, weight), strict=True):
            out[k].append(v)
    top = n + 1
    for key, x, align in COLUMNS:
        cell(x, top, HEADER[key], align, "#555555", "bold")
    for i, m in enumerate(rows):
        y = top - 1 - i
        change, colour = _change(m)
        pcc = "–" if m.pcc is None else f"{m.pcc:+.3f}"
        for (key, x, align), text in zip(COLUMNS, (str(m.rank), m.feature, pcc, change), strict=True):
            cell(x, y, text, align, colour if key == "change" else "#222222")
    if not rows:
        cell(0.02, top - 1, "no feature could be scored for this scenario", "left", "#555555")
    elif not changed:
        cell(0.02, top - 1 - len(rows), HINT, "left", "#777777")
    # always the same number of cells (empty ones below the canvas): a source whose length changes makes BokehJS
    # restyle the text glyph against the new length before it has read the new text ("undefined" font errors)
    while len(out["text"]) < len(COLUMNS) * (n + 1) + 1:
        cell(0.02, -10.0, "", "left")
    return out


def plain_name(feature: str) -> str:
    """The feature with its indicator's name in words: ``"RAW-F14"`` → ``"RAW-F14 (kurtosis)"`` (Table 3)."""
    try:
        return f"{feature} ({feature_info(feature)[1].name})"
    except InputError:
        return feature


def hover_data(rows: list[Move], n: int = TOP_N) -> dict[str, list[Any]]:
    """One invisible band per feature row, carrying what the hover shows."""
    return {"y": [n - i for i in range(len(rows))], "feature": [m.feature for m in rows],
            "name": [plain_name(m.feature) for m in rows],
            "rank": [m.rank for m in rows], "pcc": [m.pcc for m in rows], "change": [_change(m)[0] for m in rows]}


class TopFeatures:
    """The compact "top features now" list of one session (``__panel__``: a title and a small canvas).

    A canvas, not an HTML table: a new result only rewrites two data sources, which the browser repaints in that
    plot alone. A changed text of an HTML pane makes Bokeh lay out the whole main area again (every figure of the
    tab), which cost 50–80 ms of every edit in bench_ui (docs/benchmarks.md#edits-what-is-sent-and-redone).
    """

    def __init__(self, state: SessionState, n: int = TOP_N) -> None:
        self.state = state
        self.n = n
        self._shown: StudyResult | None = state.result
        self.rows: list[Move] = moves(state.result.ranking, None, n) if state.result is not None else []
        shared = session_parts(state)    # nothing is ever selected in the list: the session's shared selection
        self.cells = ColumnDataSource(table_data(self.rows, False, n), name="top:source", selected=shared["selection"],
                                      selection_policy=shared["policy"])
        self.bands = ColumnDataSource(hover_data(self.rows, n), name="top:hover", selected=shared["selection"],
                                      selection_policy=shared["policy"])
        state.param.watch(self._on_result, ["result"])

    def _on_result(self, event: Any) -> None:
        res = event.new
        if res is None or res is self._shown:
            return
        before = self._shown.ranking if self._shown is not None else None
        self._shown = res
        self.rows = moves(res.ranking, before, self.n)
        # only changed columns: the cells' positions, alignment and weights mostly stay
        write_columns(self.cells, table_data(self.rows, before is not None, self.n))
        write_columns(self.bands, hover_data(self.rows, self.n))

    def _figure(self) -> figure:
        n = self.n
        # no axes, grids or title: none of their models (a plain text table)
        fig = figure(height=ROW_PX * (n + 2) + 8, sizing_mode="stretch_width", x_range=Range1d(0, 1),
                     y_range=Range1d(-0.6, n + 1.5), tools="", toolbar_location=None, output_backend="canvas",
                     x_axis_type=None, y_axis_type=None, title=None, min_border=0, outline_line_color=None,
                     background_fill_alpha=0, border_fill_alpha=0, css_classes=["gv-top-features"], name="top")
        bands = fig.hbar(y="y", left=0, right=1, height=0.96, source=self.bands, fill_alpha=0,
                         line_color="#e3e8ee", line_alpha=1, hover_fill_color="#eef3f8", hover_fill_alpha=1)
        fig.add_layout(LabelSet(x="x", y="y", text="text", text_align="align", text_color="colour",
                                text_font_style="weight", text_baseline="middle", text_font_size="12.5px",
                                source=self.cells))
        derived_glyphs([fig])
        share_parts(self.state, [fig])
        fig.add_tools(HoverTool(renderers=[bands], tooltips=[("feature", "@name"), ("rank now", "@rank"),
                                                             ("PCC now", "@pcc{+0.000}"),
                                                             ("since last edit", "@change")]))
        return fig

    def __panel__(self) -> pn.viewable.Viewable:
        title = pn.widgets.StaticText(
            value=f"<b>Top {self.n} features now</b> <span style='color:#555;font-size:12px'>(|PCC| with the damage "
                  "label, docs/model.md §8; full table on the <i>Feature ranking</i> tab)</span>",
            margin=(0, 10), sizing_mode="stretch_width")
        return pn.Column(title, pn.pane.Bokeh(self._figure(), sizing_mode="stretch_width", margin=(0, 10)),
                         css_classes=["gv-top"], sizing_mode="stretch_width",
                         styles={"background": "#fafbfc", "border": "1px solid #e3e8ee", "border-radius": "4px"})
