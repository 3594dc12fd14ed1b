"""In process (no browser): what the page says in words — a link's refusal, the spectrum zoom's boxes, the trend's
legend without a record, a record in metres drawn in nm, the Eq. 10 table's periods, the top features' names and the
player's note."""

from __future__ import annotations

import base64
import dataclasses
import json
import math
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gearviz.pitting import Pit, PitLayout
from gearviz.report import PERIODS_CAPTION
from gearviz.scenario import Condition, Scenario
from gearviz.stiffness import mesh_stiffness, reduction_table
from gearviz.ui.editors.measured_panel import MeasuredPanel
from gearviz.ui.editors.player import PropagationPlayer
from gearviz.ui.session.links import session_state
from gearviz.ui.session.messages import humanise
from gearviz.ui.session.state import SessionState
from gearviz.ui.views.measured_overlay import MEASURED, Position, display_unit
from gearviz.ui.views.ranking_view import RankingView
from gearviz.ui.views.spectrum_view import SpectrumView
from gearviz.ui.views.stiffness_view import PERIOD_LABEL
from gearviz.ui.views.top_features import TopFeatures, hover_data, moves, plain_name

ROOT = Path(__file__).resolve().parents[2]


def _link(d: dict) -> str:
    return base64.urlsafe_b64encode(zlib.compress(json.dumps(d).encode())).decode().rstrip("=")


def _bad_pit_link(name: str, tooth: int, pit: int) -> str:
    d = json.loads(Scenario().to_json())
    d["conditions"][1]["name"] = d["conditions"][1]["layout"]["name"] = name
    teeth = d["conditions"][1]["layout"]["teeth"]
    pits = teeth[str(tooth)] = teeth.get(str(tooth)) or [dict(u_mm=4.0, z_mm=19.0, radius_mm=1.0, depth_mm=1.0)]
    while len(pits) <= pit:
        pits.append(dict(pits[-1], z_mm=pits[-1]["z_mm"] + 3.0))
    pits[pit]["radius_mm"] = 0
    return _link(d)


# --------------------------------------------------------------------------------------------------
# refusals: a link's scenario in the page's words
# --------------------------------------------------------------------------------------------------
def test_a_refused_link_names_its_pit_in_words_and_from_1():
    state = session_state(_bad_pit_link("early", 3, 0))
    assert state.origin == "link" and state.scenario == Scenario()           # the default scenario is shown
    msg = state.error
    assert "'early', tooth 4, pit 1: radius 0 mm must be > 0" in msg, msg
    for code in ("tooth[", "pit[", "radius_mm", "s: "):
        assert code not in msg, msg


def test_link_messages_and_tooth_ranges_in_words():
    assert humanise("s: the linked scenario is refused: 'conditions[2].layout.tooth[0].pit[1].depth_mm: bad'",
                    ["a", "b", "c"]) == "the linked scenario is refused: 'c', tooth 1, pit 2: bad"
    assert humanise("big.tooth[25]: tooth index is outside the allowed range [0, 18]") == \
        "'big', tooth 26: the tooth number is outside 1 … 19"
    text = "the record is empty: nothing to read (KeyError: 'x')"
    assert humanise(text) == text                                            # no field: as it was


@settings(max_examples=60, deadline=None)
@given(name=st.text(st.characters(blacklist_characters="'\":()[].\n", blacklist_categories=("Cs", "Cc")),
                    min_size=1, max_size=12).filter(lambda s: s.strip() == s and ": " not in s),
       tooth=st.integers(0, 199), pit=st.integers(0, 49), field=st.sampled_from(["radius_mm", "depth_mm", "u_mm"]),
       quoted=st.booleans())
def test_every_pit_path_reads_1_based(name, tooth, pit, field, quoted):
    core = f"{name}.tooth[{tooth}].pit[{pit}].{field}: must be > 0"
    text = humanise(f"s: the linked scenario is refused: '{core}'" if quoted else core, [name])
    assert f"'{name}', tooth {tooth + 1}, pit {pit + 1}: must be > 0" in text, text
    assert "[" not in text and field not in text, text


# --------------------------------------------------------------------------------------------------
# the spectrum zoom's boxes
# --------------------------------------------------------------------------------------------------
def test_spectrum_boxes_refuse_values_out_of_range_with_the_range():
    view = SpectrumView(SessionState())
    view.__panel__()
    h, k = view._boxes["harmonic"], view._boxes["sidebands"]
    h.value = 0
    assert view.harmonic == 1 and h.value == 1                               # refused: the box shows what is kept
    assert view._box_error.visible and view._box_error.value == "mesh harmonic h: 0 is outside 1 … 50; kept h = 1"
    k.value = 50
    assert view.sidebands == 3 and k.value == 3
    assert view._box_error.value == "sideband markers K: 50 is outside 1 … 10; kept K = 3"
    h.value = None
    assert view.harmonic == 1 and "a whole number is required" in view._box_error.value
    h.value = 4
    assert view.harmonic == 4 and not view._box_error.visible                # accepted: applied, message gone
    view.sidebands = 7                                                        # e.g. from the link
    assert k.value == 7
    assert "h = 1 … 50" in h.description and "K = 1 … 10" in k.description


# --------------------------------------------------------------------------------------------------
# the trend's legend, a record in metres
# --------------------------------------------------------------------------------------------------
def _legend_items(view: RankingView) -> dict[str, bool]:
    from bokeh.models import LegendItem

    out = {}
    for item in view.trend.get_root().select({"type": LegendItem}):
        label = item.label
        out[label.get("value") if isinstance(label, dict) else getattr(label, "value", label)] = item.visible
    return out


def test_no_measured_legend_entry_without_a_record():
    view = RankingView(SessionState())
    items = _legend_items(view)
    assert items.get("selected feature") is True and items.get(MEASURED) is False, items


@pytest.fixture(scope="module")
def simulated(tmp_path_factory) -> Path:
    """A `gearviz simulate` record (metres) of the severe condition."""
    out = tmp_path_factory.mktemp("sim") / "severe.npz"
    subprocess.run([sys.executable, "-m", "gearviz.cli", "simulate", "--level", "severe", "--revs", "4", "--fs", "50000",
                    "--out", str(out)], check=True, cwd=ROOT, capture_output=True)
    return out


def test_a_record_in_metres_is_drawn_in_nm(simulated):
    assert display_unit("m") == (1e9, "nm") and display_unit(" V ") == (1.0, "V") and display_unit("") == (1.0, "file units")
    state = SessionState()
    p = MeasuredPanel(state)
    p.__panel__()
    assert p.load(simulated.read_bytes(), simulated.name), p.message
    assert p._unit.value == "m"
    assert p.run(), p.message
    rec = state.measured
    raw = np.asarray(rec.analysis.signals.raw)
    n = raw.size // rec.analysis.signals.n_rev
    wave = np.sort(np.asarray(p._sources["measured-wave"].data["w"]))
    if state.signal == "raw":
        np.testing.assert_allclose(wave, np.sort(raw[:n] * 1e9))
    assert 1 < np.abs(wave).max() < 1e4                                          # nm, not 1e-8
    assert p._wave.yaxis.axis_label.endswith("(nm)") and p._spec.yaxis.axis_label == "amplitude (nm)"
    # a record made from the severe condition reads 'severe', and says how many features the estimate rests on
    pos = rec.position
    assert pos.in_words() == "at 'severe' (label 0.583)", pos.text()
    words = pos.text()
    assert f"from 1 of {len(pos.features)}" in words or f"over {pos.used} of" in words or "agree" in words, words
    assert pos.used + pos.beyond == len(pos.features), words        # each feature inside the range or past 'severe'
    if pos.beyond:
        assert f"{pos.beyond} lie" in words and "beyond 'severe'" in words, words
    if pos.used == 1:
        assert "spread" not in words, words                          # no zero-width "spread" of one value
    # and the trend's legend names the record now
    view = RankingView(state)
    assert _legend_items(view).get(MEASURED) is True


# --------------------------------------------------------------------------------------------------
# Eq. 10: period p starts when tooth p enters mesh
# --------------------------------------------------------------------------------------------------
def test_eq10_periods_are_counted_as_the_dashboard_and_the_report_say():
    sc = Scenario()
    geo = sc.geometry()
    tooth = 5                                                  # the core's tooth 5 is the page's tooth 6
    layout = PitLayout.healthy(geo.pinion.Z, "one").with_tooth(tooth, [Pit(u_mm=geo.pinion.pitch_height * 1e3,
                                                                            z_mm=geo.L * 5e2, radius_mm=2.0, depth_mm=1.0)])
    t = reduction_table(mesh_stiffness(geo, layout), mesh_stiffness(geo), start_tooth=0, n_periods=geo.pinion.Z)
    # the single-pair part of a period is carried by the tooth that entered at its start alone
    single = [p + 1 for p, v in enumerate(t.single) if v > 1e-6]
    assert single == [tooth + 1], t.single
    assert "period p starts when tooth p enters mesh" in PERIODS_CAPTION and "counted from 1" in PERIODS_CAPTION
    assert "starts when tooth p enters mesh" in PERIOD_LABEL


# --------------------------------------------------------------------------------------------------
# top features, the player's note
# --------------------------------------------------------------------------------------------------
def test_top_features_hover_names_the_indicator_in_words():
    state = SessionState()
    top = TopFeatures(state)
    assert plain_name("RAW-F14") == "RAW-F14 (kurtosis)" and plain_name("DIFF-F29") == "DIFF-F29 (FM4)"
    names = top.bands.data["name"]
    assert names == [plain_name(m.feature) for m in top.rows] and all("(" in n for n in names)
    assert hover_data(moves(state.result.ranking, None), 5)["feature"] == [m.feature for m in top.rows]


def test_the_player_note_names_the_conditions_played():
    state = SessionState()
    player = PropagationPlayer(state)
    assert player.note.value.startswith("perfect → slight → moderate → severe:")
    sc = state.scenario
    conds = [Condition(n, c.layout.renamed(n)) for n, c in zip(("new", "worn", "pitted"), sc.conditions[:3], strict=True)]
    assert state.submit(dataclasses.replace(sc, conditions=tuple(conds)))
    assert player.note.value.startswith("new → worn → pitted:") and "severe" not in player.note.value


def test_one_feature_and_features_past_the_last_condition_in_words():
    conds = (("perfect", 0.0), ("severe", 0.5))
    one = Position(features=("RAW-F15", "RES-F16", "RAW-F13"), values=(1.0, 2.0, 3.0), per_feature=(0.49, math.nan,
                   math.nan), median=0.49, low=0.49, high=0.49, conditions=conds, beyond=2)
    assert "(from 1 of 3 features; 2 lie beyond 'severe', past the model's range)" in one.text()
    none = dataclasses.replace(one, per_feature=(math.nan,) * 3, median=math.nan, low=math.nan, high=math.nan, beyond=3)
    assert "lies inside the model's range (3 beyond 'severe')." in none.text()
