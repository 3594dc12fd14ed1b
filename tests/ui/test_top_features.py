"""The "top features now" list (gearviz/ui/views/top_features.py): ranks and moves against the result before, as
the cells of its canvas, checked against a ranking recomputed here."""

from __future__ import annotations

import dataclasses

from gearviz.pipeline import Pipeline
from gearviz.scenario import Scenario
from gearviz.ui.session.state import SessionState
from gearviz.ui.views.top_features import DOWN, HINT, UP, Move, TopFeatures, hover_data, moves, table_data


def _rows(cells: dict) -> dict[float, list[str]]:
    out: dict[float, list[tuple[float, str]]] = {}
    for x, y, t in zip(cells["x"], cells["y"], cells["text"], strict=True):
        out.setdefault(y, []).append((x, t))
    return {y: [t for _, t in sorted(v)] for y, v in out.items()}


def test_cells_hold_rank_feature_pcc_and_move_with_its_colour():
    rows = [Move("RAW-F8", 1, 0.9912, 3, 0.9801), Move("RES-F2", 2, -0.9, 1, -0.95), Move("FSB-F1", 3, 0.8, None, None)]
    cells = table_data(rows, True, n=5)
    by_row = _rows(cells)
    assert by_row[6] == ["#", "feature", "PCC", "Δ since edit"]
    assert by_row[5] == ["1", "RAW-F8", "+0.991", "↑2 +0.011"]
    assert by_row[4] == ["2", "RES-F2", "-0.900", "↓1 +0.050"]
    assert by_row[3] == ["3", "FSB-F1", "+0.800", "new"]
    colour = {t: c for t, c in zip(cells["text"], cells["colour"], strict=True)}
    assert colour["↑2 +0.011"] == UP and colour["↓1 +0.050"] == DOWN and colour["new"] == UP
    assert HINT not in cells["text"]
    assert HINT in table_data(rows, False, n=5)["text"]                    # before the first edit: the hint
    assert "no feature could be scored for this scenario" in table_data([], True)["text"]
    # the same number of cells whatever is shown: BokehJS restyles a text glyph whose source changes length
    # against the new length before it reads the new text
    sizes = {len(v) for d in (cells, table_data(rows, False, 5), table_data([], True, 5), table_data(rows[:1], True, 5))
             for v in d.values()}
    assert sizes == {4 * 6 + 1}
    assert hover_data(rows, 5)["y"] == [5, 4, 3] and hover_data(rows, 5)["change"][0] == "↑2 +0.011"


def test_the_list_follows_a_new_result_against_the_one_before():
    st = SessionState(scenario=Scenario())
    top = TopFeatures(st)
    first = st.result
    ranked = [r.feature for r in first.ranking if r.pcc is not None][:5]
    assert [m.feature for m in top.rows] == ranked and all(m.marker == "" for m in top.rows)
    new = Pipeline().run(dataclasses.replace(st.scenario, zeta=0.12))
    st.result = new
    want = moves(new.ranking, first.ranking)
    assert top.rows == want
    old_rank = {r.feature: k for k, r in enumerate([r for r in first.ranking if r.pcc is not None], 1)}
    for m in top.rows:
        assert m.old_rank == old_rank.get(m.feature)
    assert _rows(top.cells.data)[5][1] == want[0].feature
    assert top.bands.data["feature"] == [m.feature for m in want]
