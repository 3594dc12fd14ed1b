"""The plain-Bokeh views in process (no browser): named sources, what a change rewrites, linked ranges."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gearviz.scenario import Scenario
from gearviz.ui.editors.pit_editor import PitEditor
from gearviz.ui.session.state import SessionState
from gearviz.ui.views.column_data import changed_columns
from gearviz.ui.views.curves import stiffness_curve
from gearviz.ui.views.figures import angle_range
from gearviz.ui.views.spectrum_view import SpectrumView
from gearviz.ui.views.stiffness_view import StiffnessView
from gearviz.ui.views.waveform_view import WaveformView

NAMES = ("perfect", "slight", "moderate", "severe")


def _views(state: SessionState) -> tuple[PitEditor, StiffnessView, WaveformView, SpectrumView]:
    views = PitEditor(state), StiffnessView(state), WaveformView(state), SpectrumView(state)
    for v in views:
        v.__panel__()
    return views


def _data(view, name: str) -> dict:
    return view._sources[name].data


def test_sources_are_named_and_hold_the_result():
    state = SessionState(scenario=Scenario())
    pits, stiff, wave, spec = _views(state)
    assert set(stiff._sources) == {f"kt:{n}" for n in NAMES} | {"eq10", "contact"}
    # + the contact bands (the measured record's source only once there is a record: test_measured_panel.py)
    assert {f"wave:{n}" for n in NAMES} | {"wavecontact"} == set(wave._sources)
    # the line glyphs' non-selected and muted looks are left to the browser (no explicit copies)
    assert all(r.nonselection_glyph == "auto" and r.muted_glyph == "auto" for f in wave._figs for r in f.renderers)
    assert stiff._sources["kt:severe"].name == "kt:severe:source"
    deg, k, _, _ = stiffness_curve(state.result.stiffness[3])
    np.testing.assert_array_equal(_data(stiff, "kt:severe")["k_t"], k)
    assert len(_data(pits, "flank")["u_mm"]) == 36          # severe tooth 3: two rows of 18 pits
    assert list(_data(pits, "strip")["sel"]).index(1.0) == 3
    eq10 = _data(stiff, "eq10")
    assert len(eq10["zvalues"]) == 2 * 3 * 19 and max(eq10["zvalues"]) > 50   # severe single-pair ≈ 56.6 %
    assert {f"spec:{n}" for n in NAMES} <= set(spec._sources)


def test_a_damping_change_rewrites_the_waveforms_but_not_the_stiffness(source_writes):
    state = SessionState(scenario=Scenario())
    pits, stiff, wave, _ = _views(state)
    waves = {n: _data(wave, f"wave:{n}")["w"] for n in NAMES}
    angles = {n: np.array(_data(wave, f"wave:{n}")["angle"]) for n in NAMES}
    writes = source_writes(pits, stiff, wave)
    assert state.submit(zeta=0.12)
    # k_t, the Eq. 10 table, the strip and the bands do not depend on ζ: not resent; of the waveforms only the
    # values are (their angle grid and tooth numbers are the same)
    assert writes.columns == {f"wave:{n}": {"w"} for n in NAMES}
    for n in NAMES:
        assert not np.array_equal(_data(wave, f"wave:{n}")["w"], waves[n])
        np.testing.assert_array_equal(_data(wave, f"wave:{n}")["angle"], angles[n])
    # a new key with the same content sends nothing
    writes.clear()
    same = {c: np.array(v) for c, v in _data(wave, "wave:severe").items()}
    assert wave.put("wave:severe", ("another key",), lambda: same) is False and not writes.names


def test_a_pit_edit_rewrites_only_its_condition_and_a_refused_one_nothing(source_writes):
    state = SessionState(scenario=Scenario())
    pits, stiff, _, _ = _views(state)
    pits.condition, pits.tooth = "slight", 10
    kt = np.array(_data(stiff, "kt:slight")["k_t"])
    src = pits._sources["flank"]
    writes = source_writes(stiff)
    src.data = {"z_mm": [10.0], "u_mm": [4.0], "radius_mm": [1.0], "depth_mm": [1.0]}   # what a tap sends
    assert state.result.scenario.conditions[1].layout.teeth[10]
    assert "k_t" in writes.columns["kt:slight"] and not np.array_equal(_data(stiff, "kt:slight")["k_t"], kt)
    assert not writes.names & {f"kt:{n}" for n in ("perfect", "moderate", "severe")}
    good = state.scenario
    src.data = {"z_mm": [10.0], "u_mm": [40.0], "radius_mm": [1.0], "depth_mm": [1.0]}  # dragged off the flank
    assert state.scenario is good and "'slight', tooth 11, pit 1" in pits._alert.object   # the page counts from 1
    assert list(_data(pits, "flank")["u_mm"]) == [4.0]          # drawn back where it was


def test_per_revolution_figures_share_one_angle_range_per_session():
    a, b = SessionState(scenario=Scenario()), SessionState(scenario=Scenario())
    va, vb = _views(a), _views(b)
    figs_a = [va[0]._strip_fig, *(p.object for p in va[1].panes[0].objects[:1]), *va[2]._figs]
    assert all(f.x_range is angle_range(a) for f in figs_a)
    assert vb[2]._figs[0].x_range is angle_range(b) is not angle_range(a)


def test_the_waveforms_switch_between_one_figure_and_one_per_condition():
    state = SessionState(scenario=Scenario())
    wave = WaveformView(state)
    wave.__panel__()
    assert len(wave._figs) == 1 and len([r for r in wave._figs[0].renderers if r.name in {f"wave:{n}" for n in NAMES}]) == 4
    data = _data(wave, "wave:severe")["w"]
    wave.arrangement = "one per condition"
    assert len(wave._figs) == 4 and [f.title.text for f in wave._figs] == [f"{n}: RAW" for n in NAMES]
    np.testing.assert_array_equal(_data(wave, "wave:severe")["w"], data)
    assert len({id(f.y_range) for f in wave._figs}) == 1       # one common scale


def test_the_pit_editor_copies_a_tooths_pits_to_another_tooth_or_to_every_tooth():
    state = SessionState(scenario=Scenario())
    pits, stiff, _, _ = _views(state)
    pits.condition, pits.tooth = "slight", 3
    src = state.scenario.conditions[1].layout.teeth[3]
    assert src and not state.scenario.conditions[1].layout.teeth[10]
    kt = _data(stiff, "kt:slight")["k_t"]
    pits._copy.value = "tooth 11"                                # the page counts teeth 1…Z1: the core's tooth 10
    lay = state.scenario.conditions[1].layout
    assert lay.teeth[10] == src and lay.teeth[3] == src and pits._copy.value.startswith("choose")
    assert not np.array_equal(_data(stiff, "kt:slight")["k_t"], kt)
    assert "tooth 4" not in pits._copy.options and "tooth 3" in pits._copy.options   # not onto itself
    pits._copy.value = "every other tooth"
    assert all(t == src for t in state.scenario.conditions[1].layout.teeth)
    assert state.scenario.conditions[0].layout.n_pits == 0       # other conditions untouched


def test_a_view_never_shown_does_no_work_until_it_is_shown():
    state = SessionState(scenario=Scenario())
    spec = SpectrumView(state)                  # like the Spectrum tab before it is first opened
    assert state.submit(zeta=0.12)
    assert spec._key is None and not spec._sources
    spec.__panel__()
    assert {f"spec:{n}" for n in NAMES} <= set(spec._sources)


_COLUMN = st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=0, max_size=6)


@settings(max_examples=200, deadline=None)
@given(old=st.fixed_dictionaries({"a": _COLUMN, "b": _COLUMN}), edits=st.lists(st.tuples(st.sampled_from("ab"), _COLUMN)),
       strings=st.booleans())
def test_changed_columns_send_exactly_what_differs(old, edits, strings):
    """Applying the changed columns to the old data gives the new data; an unsent column equals the old one; a
    length or name change asks for a whole new data dict."""
    new = dict(old)
    for c, v in edits:
        new[c] = [str(x) for x in v] if strings else v
    changed = changed_columns(old, new)
    if changed is None:
        assert any(len(old[c]) != len(new[c]) for c in new)
        return
    merged = {**old, **changed}
    for c in new:
        a, b = np.asarray(merged[c]), np.asarray(new[c])
        assert a.dtype.kind == b.dtype.kind and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
        if c not in changed:
            assert np.array_equal(np.asarray(old[c]), b)        # (NaN never counts as equal: a NaN column is sent)
    assert changed_columns({"a": [1.0]}, {"a": [1.0], "c": [2.0]}) is None       # other names: whole new data
