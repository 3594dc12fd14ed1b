"""The teaching additions of the physics views in process (no browser): difference mode, contact bands, focus, the
pinned baseline and the spectrum's annotations."""

from __future__ import annotations

import math

import numpy as np

from gearviz.geometry import derive
from gearviz.pitting import Pit
from gearviz.scenario import Condition, Scenario, default_conditions
from gearviz.ui.session.state import SessionState
from gearviz.ui.views.curves import contact_intervals, signal_curve, stiffness_curve
from gearviz.ui.views.figures import angle_range
from gearviz.ui.views.lesson import FADED, PINNED_ALPHA, lesson_options, pinned_pairs
from gearviz.ui.views.spectrum_view import SpectrumView
from gearviz.ui.views.stiffness_view import StiffnessView
from gearviz.ui.views.waveform_view import WaveformView

NAMES = ("perfect", "slight", "moderate", "severe")
TOOTH = 9          # 0-based index of the pitted tooth: "tooth 10" on screen


def one_pit_scenario() -> Scenario:
    """perfect, one 1 mm pit on tooth 10 (index 9), and a second healthy condition."""
    c0 = Scenario().conditions[0]
    pit = c0.layout.renamed("one pit").with_tooth(TOOTH, [Pit(u_mm=4.5, z_mm=19.05, radius_mm=1.0, depth_mm=1.0)])
    return Scenario(conditions=(c0, Condition("one pit", pit), Condition("no pit", c0.layout.renamed("no pit"))))


def _views(state: SessionState) -> tuple[StiffnessView, WaveformView, SpectrumView]:
    views = StiffnessView(state), WaveformView(state), SpectrumView(state)
    for v in views:
        v.__panel__()
    return views


def _data(view, name: str) -> dict:
    return view._sources[name].data


def _renderer(fig, name: str):
    return next(r for r in fig.renderers if r.name == name)


def test_the_difference_mode_shows_each_condition_minus_the_reference_and_costs_nothing_when_off():
    state = SessionState(scenario=one_pit_scenario())
    stiff, wave, _ = _views(state)
    assert not any(k.startswith(("dkt", "dwave")) for k in [*stiff._sources, *wave._sources])   # off: nothing made
    lesson_options(state).difference = True
    assert {"dkt:one pit", "dkt:no pit"} <= set(stiff._sources) and "dkt:perfect" not in stiff._sources
    assert {"dwave:one pit", "dwave:no pit"} <= set(wave._sources)
    assert wave._toggle.label == stiff._toggle.label == "difference from 'perfect'" and wave._toggle.value
    res = state.result
    deg, k, _, _ = stiffness_curve(res.stiffness[1])
    _, k0, _, _ = stiffness_curve(res.stiffness[0])
    dk = np.asarray(_data(stiff, "dkt:one pit")["k_t"])
    np.testing.assert_allclose(dk, (k - k0) * 1e3)                           # MN/m
    geo = derive()
    lo, hi = math.degrees(TOOTH * geo.mesh_angle), math.degrees(TOOTH * geo.mesh_angle + geo.contact_angle)
    hit = np.asarray(_data(stiff, "dkt:one pit")["angle"])[np.abs(dk) > 1e-9]
    assert hit.size and lo - 1e-6 <= hit.min() and hit.max() <= hi + 1e-6
    assert np.all(np.asarray(_data(stiff, "dkt:no pit")["k_t"]) == 0)
    a1, y1 = signal_curve(res, 1, "raw")
    _, y0 = signal_curve(res, 0, "raw")
    np.testing.assert_allclose(_data(wave, "dwave:one pit")["w"], y1 - y0)
    assert wave._figs[0].yaxis[0].axis_label == "Δ RAW (nm)" and "minus 'perfect'" in wave._figs[0].title.text
    assert stiff._fig.yaxis[0].axis_label.endswith("(MN/m)")
    assert _data(wave, "dwave:one pit")["tooth"][np.searchsorted(a1, 0.5 * (lo + hi))] == TOOTH + 1   # 1-based
    # the y ranges fit the data in the visible x window, in the browser: windowed auto-ranging, switched on by a
    # callback of the shared angle range while it is zoomed in (off over the whole revolution, where it changes nothing)
    assert all(f.window_axis == "none" and f.y_range.name == "dwave:y" for f in wave._figs)
    rng = angle_range(state)
    (cb,) = {c for cbs in rng.js_property_callbacks.values() for c in cbs}
    assert set(rng.js_property_callbacks) == {"change:start", "change:end"}
    assert set(cb.args["figs"]) == {*wave._figs, stiff._fig}
    assert {r.name for r in wave._figs[0].y_range.renderers} == {"dwave:one pit", "dwave:no pit"}
    wave.arrangement = "one per condition"
    assert [f.title.text for f in wave._figs] == ["one pit − perfect: Δ RAW", "no pit − perfect: Δ RAW"]
    assert set(cb.args["figs"]) == {*wave._figs, stiff._fig}          # the rebuilt figures replace the old ones
    rng.update(start=100.0, end=200.0)                                 # a zoom the browser sent: new figures window
    wave.arrangement = "overlaid"
    assert all(f.window_axis == "x" for f in wave._figs)
    rng.update(start=0.0, end=360.0)
    lesson_options(state).difference = False
    assert "wave:perfect" in wave._sources and "kt:perfect" in stiff._sources


def test_the_pitted_teeth_of_the_emphasised_condition_are_banded_with_1_based_numbers(source_writes):
    state = SessionState(scenario=Scenario())
    stiff, wave, _ = _views(state)
    geo = state.result.stiffness[0].geo
    bands = _data(stiff, "contact")
    assert [lab.split()[1] for lab in bands["label"]] == ["1", "2", "3", "4", "5", "6", "7"]   # severe: teeth 0..6
    assert all("'severe'" in lab for lab in bands["label"])
    d, c = math.degrees(geo.mesh_angle), math.degrees(geo.contact_angle)
    np.testing.assert_allclose(bands["x0"], np.arange(7) * d)
    np.testing.assert_allclose(np.asarray(bands["x1"]) - bands["x0"], c)
    state.focus = "slight"                                          # teeth index 2, 3, 4
    assert [t.split()[1] for t in _data(wave, "wavecontact")["label"]] == ["3", "4", "5"]
    assert _data(wave, "wavecontact")["text"][0] == "tooth 3 in contact"
    # a pit moved on a pitted tooth leaves the bands as they are (not re-sent); a pit on a new tooth adds its band
    writes = source_writes(wave, stiff)
    sc = state.scenario
    slight = sc.conditions[1]
    pits = list(slight.layout.teeth[3])
    pits[0] = Pit(u_mm=pits[0].u_mm + 0.01, z_mm=pits[0].z_mm, radius_mm=pits[0].radius_mm, depth_mm=pits[0].depth_mm)
    moved = Condition(slight.name, slight.layout.with_tooth(3, pits))
    state.submit(conditions=(sc.conditions[0], moved, *sc.conditions[2:]))
    assert state.scenario.conditions[1] == moved
    assert "wave:slight" in writes.names and not writes.names & {"wavecontact", "contact"}
    new = Condition(slight.name, moved.layout.with_tooth(12, [Pit(u_mm=4.5, z_mm=19.05, radius_mm=1.0, depth_mm=1.0)]))
    state.submit(conditions=(sc.conditions[0], new, *sc.conditions[2:]))
    assert [t.split()[1] for t in _data(wave, "wavecontact")["label"]] == ["3", "4", "5", "13"]
    assert [t.split()[1] for t in _data(stiff, "contact")["label"]] == ["3", "4", "5", "13"]
    # the last tooth's interval wraps past 360°
    lay = Scenario().conditions[0].layout.with_tooth(18, [Pit(u_mm=4.5, z_mm=19.05)])
    assert [(t, round(a, 3), round(b, 3)) for t, a, b in contact_intervals(geo, lay)] == [
        (19, round(18 * d, 3), 360.0), (19, 0.0, round(18 * d + c - 360, 3))]


def test_focus_fades_the_other_conditions_by_glyph_alpha_only(source_writes):
    state = SessionState(scenario=Scenario())
    stiff, wave, spec = _views(state)
    writes = source_writes(stiff, wave, spec)
    state.focus = "moderate"
    for fig, prefix in ((stiff._fig, "kt"), (wave._figs[0], "wave"), (spec._full, "spec"), (spec._zoomfig, "zoom")):
        alphas = {n: _renderer(fig, f"{prefix}:{n}").glyph.line_alpha for n in NAMES}
        assert alphas == {"perfect": FADED, "slight": FADED, "moderate": 1.0, "severe": FADED}, (prefix, alphas)
    assert writes.names == {"contact", "wavecontact"}    # no curve data resent; the bands show moderate's teeth
    state.focus = ""
    assert {_renderer(wave._figs[0], f"wave:{n}").glyph.line_alpha for n in NAMES} == {1.0}
    state.focus = "no such condition"                                # all alike
    assert {_renderer(stiff._fig, f"kt:{n}").glyph.line_alpha for n in NAMES} == {1.0}


def test_a_pinned_baseline_is_drawn_dashed_beside_the_live_result():
    state = SessionState(scenario=Scenario())
    stiff, wave, spec = _views(state)
    pinned = state.result
    state.baseline = pinned
    assert state.submit(zeta=0.12)
    for n in NAMES:
        r = _renderer(wave._figs[0], f"pin:wave:{n}")
        assert r.glyph.line_dash == [6] or r.glyph.line_dash == "dashed"
        assert r.glyph.line_alpha == PINNED_ALPHA
        np.testing.assert_array_equal(r.data_source.data["w"], signal_curve(pinned, NAMES.index(n), "raw")[1])
        assert not np.array_equal(r.data_source.data["w"], _data(wave, f"wave:{n}")["w"])   # live moved on, ζ
        assert len(_renderer(stiff._fig, f"pin:kt:{n}").data_source.data["k_t"]) > 100
        assert len(_renderer(spec._full, f"pin:spec:{n}").data_source.data["amp_full"]) > 1000
        assert len(_renderer(spec._zoomfig, f"pin:zoom:{n}").data_source.data["y1"]) > 0
    labels = [it.label.value for it in wave._figs[0].legend[0].items]
    assert "pinned: severe" in labels
    lesson_options(state).difference = True
    assert len(_renderer(wave._figs[0], "pin:dwave:severe").data_source.data["w"]) > 100
    assert len(_renderer(stiff._fig, "pin:dkt:severe").data_source.data["k_t"]) > 100
    lesson_options(state).difference = False
    state.focus = "slight"
    assert _renderer(wave._figs[0], "pin:wave:severe").glyph.line_alpha == FADED * PINNED_ALPHA
    state.baseline = None
    assert not [r for r in wave._figs[0].renderers if (r.name or "").startswith("pin:")]


def test_a_structural_mismatch_pins_what_matches_and_says_so():
    state = SessionState(scenario=Scenario())
    stiff, wave, _ = _views(state)
    state.baseline = state.result
    conds = list(default_conditions(derive(Z1=20)))
    conds[3] = Condition("worst", conds[3].layout.renamed("worst"))
    assert state.submit(Scenario(conditions=tuple(conds), pair={"Z1": 20})), state.error
    pairs, note = pinned_pairs(state.result, state.baseline)
    assert [n for _, _, n in pairs] == ["perfect", "slight", "moderate"]
    assert "Z1 = 19" in note and "'severe'" in note and "'worst'" in note
    assert {r.name for r in wave._figs[0].renderers if (r.name or "").startswith("pin:")} == {
        "pin:wave:perfect", "pin:wave:slight", "pin:wave:moderate"}
    texts = [c.objects[-1].value for c in stiff._controls[0].objects if hasattr(c, "objects")]
    assert any("Pinned result differs" in t for t in texts), texts


def test_the_spectrum_names_the_mesh_and_shaft_frequencies_and_the_sideband_index():
    state = SessionState(scenario=Scenario())
    spec = SpectrumView(state)
    spec.__panel__()
    r = state.result.records[0]
    assert f"f_m = {r.f_mesh:.1f} Hz" in spec._full.title.text and f"f_s = {r.f_shaft:.2f} Hz" in spec._full.title.text
    labels = _data(spec, "zoomlabels")
    assert labels["text"][:6] == ["k = −3", "k = −2", "k = −1", "k = +1", "k = +2", "k = +3"]
    assert labels["text"][6] == f"1·f_m = {r.f_mesh:.1f} Hz"
    np.testing.assert_allclose(labels["x"][:6], r.f_mesh + np.array([-3, -2, -1, 1, 2, 3]) * r.f_shaft)
    assert _data(spec, "speclabels")["text"][1] == f"2·f_m = {2 * r.f_mesh:.0f} Hz"
    spec.unit = "order"
    assert "f_m = order 19" in spec._full.title.text
    assert _data(spec, "zoomlabels")["text"][6] == "1·f_m = order 19"
