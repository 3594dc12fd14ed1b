"""The ranking view's trend title says when a feature falls with the damage (Eq. 20 maps every trend onto 0 → 1)."""

from __future__ import annotations

from gearviz.ui.session.state import SessionState
from gearviz.ui.views.ranking_view import RankingView


def test_a_falling_feature_is_said_to_fall():
    view = RankingView(SessionState())
    scored = [r for r in view.state.result.ranking if r.pcc_mean is not None]
    falling = next(r for r in scored if r.pcc_mean < 0)
    rising = next(r for r in scored if r.pcc_mean > 0)
    view.feature = falling.feature
    assert "falls as the damage grows" in view.trend_title() and f"PCC {falling.pcc_mean:+.3f}" in view.trend_title()
    view.feature = rising.feature
    assert "falls" not in view.trend_title()
