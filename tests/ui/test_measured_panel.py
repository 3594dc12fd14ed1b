"""The measured-record panel: in process (its sources hold the core's numbers), then uploaded in a real browser.

Once analysed, the record is the condition "measured" of the model's own views (waveform, spectrum, the ranking
tab's trend), on its own y axis in its own units; *remove record* takes it out of all of them.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from gearviz.features import FEATURE_NAMES
from gearviz.measured import read_record
from gearviz.measured_cli import at_model_length
from gearviz.ordertrack import analyse, record_features
from gearviz.scenario import Scenario
from gearviz.ui.editors.measured_panel import UPLOAD_LIMIT_BYTES, UPLOAD_VALUES, MeasuredPanel
from gearviz.ui.session.state import SessionState
from gearviz.ui.views.measured_overlay import MeasuredRecord, record_curve, record_spectrum


def _csv(path: Path, fs: float = 20e3, f0: float = 25.0, revs: float = 8.5) -> Path:
    t = np.arange(int(revs / f0 * fs)) / fs
    T = revs / f0       # the speed varies ±2 % once over the record
    th = 2 * math.pi * f0 * (t - 0.02 * T / (2 * math.pi) * (np.cos(2 * math.pi * t / T) - 1))
    acc = np.cos(19 * th) + 0.3 * np.cos(20 * th) + 0.2 * np.exp(-((np.mod(th, 2 * math.pi) - 2.0) / 0.05) ** 2)
    tach = np.zeros_like(t)
    for k in range(1, int(revs)):
        tk = np.interp(2 * math.pi * k, th, t)
        tach += 0.5 * (np.tanh((t - tk) / 60e-6) - np.tanh((t - tk - 1e-3) / 60e-6))
    np.savetxt(path, np.column_stack([t, acc, 5 * tach]), delimiter=",", header="t,acc,tach", comments="", fmt="%.12g")
    return path


@pytest.fixture(scope="module")
def state() -> SessionState:
    return SessionState(scenario=Scenario())


def test_upload_and_analyse_in_process(state: SessionState, tmp_path: Path) -> None:
    path = _csv(tmp_path / "rig.csv")
    p = MeasuredPanel(state)
    p.__panel__()
    assert p.load(path.read_bytes(), "rig.csv"), p.message
    assert p._channel.value == "acc" and p._tach.value == "tach"
    assert p.run(), p.message
    a = analyse(read_record(path, ["acc", "tach"]), "acc", tach="tach", tsa=True)
    np.testing.assert_array_equal(p.features, at_model_length(record_features(a.signals), a.signals.angle.size // 2 + 1))
    wave = p._sources["measured-wave"].data
    assert len(wave["angle"]) == a.signals.points_per_rev
    np.testing.assert_allclose(np.sort(wave["w"]), np.sort(a.signals.raw))   # RAW of the averaged revolution
    spec = p._sources["measured-spec"].data
    assert spec["f"][int(np.argmax(spec["amp"]))] == 19                     # the mesh order dominates
    trend = p._sources["measured-trend"].data
    assert len(trend["feature"]) == 5 and all(int(n.rsplit("-F", 1)[1]) not in (28, 30, 32, 34, 36) for n in trend["feature"])
    values = p._sources["measured-value"].data["value"]
    assert values == [float(p.features[FEATURE_NAMES.index(n)]) for n in trend["feature"]]
    assert "estimated position on the model's damage scale" in p._info.object.lower()
    state.signal = "fsb"
    np.testing.assert_allclose(np.sort(p._sources["measured-wave"].data["w"]), np.sort(a.signals.fsb))
    state.signal = "raw"


def test_refusals_name_the_uploaded_file(state: SessionState, tmp_path: Path) -> None:
    p = MeasuredPanel(state)
    assert not p.load(b"\0" * (UPLOAD_LIMIT_BYTES + 1), "big.csv") and "upload limit of 16 MiB" in p.message
    assert not p.load(b"x", "rig.xlsx") and "unknown format" in p.message
    bad = _csv(tmp_path / "r.csv").read_text().splitlines()
    bad[20] = bad[20].replace(",", ",abc,", 1).rsplit(",", 1)[0]
    assert not p.load("\n".join(bad).encode(), "mine.csv")
    assert "mine.csv, column" in p.message and "row 20 (line 21)" in p.message
    assert p.load(_csv(tmp_path / "ok.csv").read_bytes(), "ok.csv")
    p._tach.value = "(none: constant shaft speed)"
    assert not p.run() and "shaft speed" in p.message
    p._shaft.value = 25.0
    assert p.run(), p.message
    assert p.analysis.tracking.method == "constant speed"
    p._tach.value = "tach"
    assert p.run(), p.message                       # the tracker says how far its angle can be trusted
    assert "Angle: " in p._info.object and "mesh harmonic" in p._info.object, p._info.object


SCRIPT_NAME = "<img src=x onerror=alert(1)><script>window.__xss=1</script>.csv"


def test_upload_names_are_text_and_sizes_are_checked_before_decoding(state: SessionState, tmp_path: Path) -> None:
    """A file name with markup is escaped in the refusal and the record's details; an upload over the limit is dropped
    from its base64 length, never decoded; a compressed NPZ declaring more values than the upload budget is refused
    from its headers."""
    import base64
    import time
    import zipfile

    p = MeasuredPanel(state)
    p.__panel__()
    bad = _csv(tmp_path / "r.csv").read_text().splitlines()
    bad[20] += ",1"                                              # a row with one field too many
    assert not p.load("\n".join(bad).encode(), SCRIPT_NAME)
    assert "row 20 (line 21)" in p.message and "4 fields" in p.message
    for shown in (p._alert.object, p._info.object):
        assert not re.search(r"(?<!\\)<", shown), shown             # every "<" backslash-escaped: no tag
    assert "\\<img src=x onerror=alert(1)\\>" in p._alert.object
    ok = _csv(tmp_path / "ok.csv").read_text().replace("t,acc,tach", 't,"<b onmouseover=x>acc</b>",tach', 1)
    assert p.load(ok.encode(), SCRIPT_NAME), p.message
    assert "\\<b onmouseover=x\\>" in p._info.object and "\\<img" in p._info.object
    assert not re.search(r"(?<!\\)<(?!/?code>)", p._info.object), p._info.object      # only the panel's own <code>
    # over the limit: dropped before decoding (the base64 text would decode to limit + 3 bytes)
    text = "A" * ((UPLOAD_LIMIT_BYTES // 3 + 1) * 4)
    params = p._file._process_property_change({"value": text, "filename": "huge.csv"})
    assert params["value"] is None and p._file.oversize_bytes > UPLOAD_LIMIT_BYTES
    p._file.param.update(filename="huge.csv", **{k: v for k, v in params.items() if k in ("oversize",)})
    assert "huge.csv: 16.0 MiB is more than the upload limit of 16 MiB" in p.message
    small = base64.b64encode(b"t,v\n").decode()
    assert p._file._process_property_change({"value": small})["value"] == b"t,v\n"
    # a compressed bomb within the byte limit: refused from the members' headers
    path = tmp_path / "bomb.npz"
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in ("t", "vib", "tach"):
            with zf.open(name + ".npy", "w", force_zip64=True) as f:
                n = UPLOAD_VALUES // 2
                np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": (n,)})
                for _ in range(n * 8 // 2**20):
                    f.write(bytes(2**20))
    data = path.read_bytes()
    assert len(data) < UPLOAD_LIMIT_BYTES
    t0 = time.perf_counter()
    assert not p.load(data, "bomb.npz")
    assert time.perf_counter() - t0 < 1.0 and "values in all" in p.message and "bomb.npz" in p.message


def test_record_is_a_condition_of_the_models_views_in_process(tmp_path: Path) -> None:
    from gearviz.ui.views.ranking_view import RankingView
    from gearviz.ui.views.spectrum_view import SpectrumView
    from gearviz.ui.views.waveform_view import WaveformView

    st = SessionState(scenario=Scenario())
    wave, spec = WaveformView(st), SpectrumView(st)
    wave.__panel__(), spec.__panel__()
    ranking = RankingView(st)
    p = MeasuredPanel(st)
    p.__panel__()
    # no record: none of its axes, sources or renderers on the figures (a page without one builds none of them)
    fig = wave._figs[0]
    assert "wave:measured" not in wave._sources and wave._measured is None and "measured" not in fig.extra_y_ranges
    assert "spec:measured" not in spec._sources and spec._measured is None
    n_renderers = len(fig.renderers)
    assert p.load(_csv(tmp_path / "rig.csv").read_bytes(), "rig.csv")
    p._unit.value = "m/s²"
    assert p.run(), p.message
    rec = st.measured
    assert isinstance(rec, MeasuredRecord) and rec.unit == "m/s²" and rec.channel == "acc"
    # waveform: the record's RAW over its averaged revolution, on the right axis in its units
    _, deg, y = record_curve(rec.analysis, "raw")
    np.testing.assert_array_equal(wave._sources["wave:measured"].data["w"], y)
    assert wave._figs[0] is fig and len(fig.renderers) == n_renderers + 1     # added to the figure on screen
    assert "measured" in fig.extra_y_ranges and wave._measured["renderer"].y_range_name == "measured"
    assert wave._measured["axis"].visible and wave._measured["axis"].axis_label == "measured acc, RAW (m/s²)"
    assert fig.extra_y_ranges["measured"].start < y.min() and fig.extra_y_ranges["measured"].end > y.max()
    assert "measured" in [i.label.value for i in fig.legend[0].items if i.visible]
    assert fig.yaxis[0].axis_label == "RAW (nm)"         # the model's axis keeps the model's units
    # spectrum: orders up to the model's band; the zoom around f_m·h
    st.signal = "fsb"
    _, f, amp = record_spectrum(rec.analysis, "fsb", spec.unit)
    got = spec._sources["spec:measured"].data
    assert len(got["f"]) > 10 and max(got["amp"]) == pytest.approx(float(amp[(f > 0) & (f <= max(got["f"]))].max()))
    assert len(spec._sources["zoom:measured"].data["x"]) > 0
    assert spec._measured[0]["axis"].axis_label == "measured acc, FSB amplitude (m/s²)"
    np.testing.assert_array_equal(wave._sources["wave:measured"].data["w"], record_curve(rec.analysis, "fsb")[2])
    st.signal = "raw"
    # the trend: a scale-free feature gets the line "measured" at the record's normalised value
    feat = rec.position.features[0]
    ranking.select(feat)
    layers = ranking._measured_layers(*_trend_frame(ranking))
    line = layers[0].data
    assert len(line) == len(st.scenario.conditions)
    v = float(rec.features[FEATURE_NAMES.index(feat)])
    m = st.result.mean_features[FEATURE_NAMES.index(feat)]
    np.testing.assert_allclose(line["normalised"], (v - m[0]) / (m[-1] - m[0]))
    assert "Estimated position on the model's damage scale" in ranking.definition.object or \
        "No estimated position" in ranking.definition.object
    ranking.select("RAW-F8")                      # has units: not set beside the model's metres
    assert len(ranking._measured_layers(*_trend_frame(ranking))[0].data) == 0
    assert "not drawn" in ranking.definition.object
    # removed: out of every view
    p.remove()
    assert st.measured is None and wave._sources["wave:measured"].data["w"] == []
    assert spec._sources["spec:measured"].data["f"] == [] and not wave._measured["renderer"].visible
    assert not wave._measured["axis"].visible and not spec._measured[0]["axis"].visible
    assert "measured" not in [i.label.value for i in fig.legend[0].items if i.visible]
    assert "Measured record" not in ranking.definition.object


def _trend_frame(ranking):
    from gearviz.ui.views._holoviews import hv
    from gearviz.ui.views.ranking_table import trend_frame
    m, _ = trend_frame(ranking.state.result, ranking.feature)
    return m, hv.Dimension("condition"), hv.Dimension("normalised")


# the newest renderer carrying a legend entry ``label`` in each plot: its data (HoloViews' trend has no source names)
LEGEND_DATA = """(label) => { const d = Bokeh.documents[0]; if (!d) return [];
  const num = (m) => parseInt(String(m.id).replace(/\\D/g, ''), 10) || 0; const out = [];
  for (const m of d._all_models.values()) {
    if (!m.items || !m.location) continue;
    for (const it of m.items) { const l = it.label && (it.label.value !== undefined ? it.label.value : it.label);
      if (l !== label) continue;
      for (const r of it.renderers) { const o = {id: num(r), visible: r.visible, data: {}};
        for (const [k, v] of Object.entries(r.data_source.data)) o.data[k] = Array.from(v); out.push(o); } } }
  return out.sort((a, b) => b.id - a.id); }"""

# the plot holding the renderer ``name``: its extra y ranges and its right axes (label, range name, visible)
PLOT_OF = """(name) => { const d = Bokeh.documents[0]; if (!d) return null;
  for (const m of d._all_models.values()) {
    if (!m.renderers || !m.right || !m.renderers.some((r) => r.name === name)) continue;
    return {extra: Object.keys(Object.fromEntries(m.extra_y_ranges instanceof Map ? m.extra_y_ranges
                                                   : Object.entries(m.extra_y_ranges || {}))),
            right: m.right.filter((a) => a.y_range_name !== undefined).map((a) => [a.axis_label, a.y_range_name, a.visible])};
  } return null; }"""


def test_a_refused_upload_forgets_the_file_before_it(state: SessionState, tmp_path: Path) -> None:
    """A refused upload keeps its message through *analyse*, which does not analyse the file loaded before it; the
    record analysed earlier stays on screen under its own name. A binary file is refused as not text."""
    p = MeasuredPanel(state)
    p.__panel__()
    assert p.load(_csv(tmp_path / "rig.csv").read_bytes(), "rig.csv") and p.run(), p.message
    first = p.analysis
    junk = bytes(range(256)) * 40
    assert not p.load(junk, "junk.csv")
    assert "junk.csv: the first line" in p.message and "binary file" in p.message and "\x00" not in p.message
    assert not p.run() and "junk.csv" in p.message           # the refusal stays; nothing analysed
    assert p.analysis is first and "rig\\.csv" in p._info.object and p._go.disabled      # (Markdown-escaped)
    assert not p.load(b"0.0,1.0,0\n0.1,2.0,0\n", "nohead.csv")   # no header: refused, never a lost first row
    assert "header of column names" in p.message


@pytest.mark.ui
@pytest.mark.screenshots
def test_browser_record_in_the_models_views_and_removed(app_url: str, page, tmp_path: Path) -> None:
    """Acceptance: upload a CSV, analyse; the record is in the waveform (first tab, own right axis),
    the spectrum and the ranking tab's trend; *remove record* takes it out of all three."""
    from helpers import LOAD_TIMEOUT, cds, click_tab, deep_text, no_traceback, output, settle, wait_sources, wait_until

    path = _csv(tmp_path / "rig.csv")
    page.goto(app_url, timeout=LOAD_TIMEOUT)
    wait_sources(page, ["strip:source", "wave:perfect:source"], timeout=90)
    assert not (cds(page, "wave:measured:source") or {"w": []})["w"]          # no record: nothing drawn
    click_tab(page, "Measured record")
    page.locator(".gv-measured-file input[type=file]").set_input_files(str(path))
    wait_until(lambda: "rig.csv" in deep_text(page, ".gv-measured-info"), 60, "the upload")
    unit = page.locator(".gv-measured-unit input").first
    unit.fill("m/s²")
    unit.press("Enter")
    page.locator(".gv-measured-go button").click()
    wait_sources(page, ["measured-wave:source", "measured-trend:source"], timeout=60)
    info = deep_text(page, ".gv-measured-info")
    assert "Estimated position on the model's damage scale" in info or "No estimated position" in info
    scale_free = info.split("scale-free features (", 1)[1].split(")", 1)[0].split(", ")
    page.set_viewport_size({"width": 1400, "height": 1700})   # the whole panel on screen, so every figure paints
    view = page.locator(".gv-view-measured").first
    view.scroll_into_view_if_needed()
    settle(page)                                              # the figures' next paint
    view.screenshot(path=str(output("screenshot_measured.png")))
    page.set_viewport_size({"width": 1400, "height": 1000})
    # first tab: the waveform view holds "measured" on its own right axis, in the record's units
    click_tab(page, "Teeth → stiffness → vibration")
    wait_sources(page, ["wave:measured:source"], timeout=30)
    wave = cds(page, "wave:measured:source")
    assert len(wave["w"]) > 500 and 0 <= min(wave["angle"]) and max(wave["angle"]) < 360
    plot = page.evaluate(PLOT_OF, "wave:measured")
    assert "measured" in plot["extra"] and ["measured acc, RAW (m/s²)", "measured", True] in plot["right"], plot
    assert any(e["visible"] for e in page.evaluate(LEGEND_DATA, "measured"))
    wv = page.locator(".gv-view-waveform").first
    wv.scroll_into_view_if_needed()
    settle(page)
    wv.screenshot(path=str(output("screenshot_waveform_measured.png")))
    # Spectrum tab
    click_tab(page, "Spectrum")
    wait_sources(page, ["spec:measured:source", "zoom:measured:source"], timeout=60)
    spec = cds(page, "spec:measured:source")
    f_mean = float(info.split("whole revolutions at ", 1)[1].split(" Hz", 1)[0])
    peak = spec["f"][max(range(len(spec["amp"])), key=spec["amp"].__getitem__)]
    assert peak == pytest.approx(19 * f_mean, rel=0.01)        # its mesh frequency, in Hz as the view shows
    assert ["measured acc, RAW amplitude (m/s²)", "measured", True] in page.evaluate(PLOT_OF, "spec:measured")["right"]
    # Feature ranking tab: pick the record's best scale-free feature; the trend has the line "measured"
    click_tab(page, "Feature ranking")
    page.locator(".tabulator-row").first.wait_for(timeout=60_000)
    feat = scale_free[0]
    cell = page.locator('.tabulator-tableholder .tabulator-row .tabulator-cell[tabulator-field="feature"]',
                        has_text=re.compile(f"^{re.escape(feat)}$")).first
    cell.scroll_into_view_if_needed()
    cell.click()
    page.locator("h3", has_text=feat).wait_for(timeout=30_000)
    wait_until(lambda: "Measured record" in deep_text(page, ".gv-definition"), 30, "the record's text in the definition")
    wait_until(lambda: any(len(e["data"].get("normalised", [])) == 4 for e in page.evaluate(LEGEND_DATA, "measured")),
               30, "the trend's line 'measured'")
    assert "Estimated position" in deep_text(page, ".gv-definition") or "No estimated" in deep_text(page, ".gv-definition")
    no_traceback(page)
    # remove: gone from every view
    click_tab(page, "Measured record")       # a dynamic tab: its content is built again on the server
    wait_until(lambda: "whole revolutions at" in deep_text(page, ".gv-measured-info"), 60, "the record's tab again")
    settle(page)                             # the rebuilt tab at rest before its button is pressed
    page.locator(".gv-measured-remove button:not([disabled])").click()
    wait_until(lambda: "removed" in deep_text(page, ".gv-measured-info"), 60, "the removal")
    click_tab(page, "Feature ranking")
    wait_until(lambda: "Measured record" not in deep_text(page, ".gv-definition"), 30, "the definition without it")
    wait_until(lambda: all(not e["data"]["normalised"] for e in page.evaluate(LEGEND_DATA, "measured")[:1]), 30,
               "the trend without the line 'measured'")
    click_tab(page, "Spectrum")
    wait_until(lambda: not cds(page, "spec:measured:source")["f"] and not cds(page, "zoom:measured:source")["x"], 30,
               "the spectrum without the record")
    click_tab(page, "Teeth → stiffness → vibration")
    wait_until(lambda: not cds(page, "wave:measured:source")["w"], 30, "the waveform without the record")
    assert ["measured acc, RAW (m/s²)", "measured", False] in page.evaluate(PLOT_OF, "wave:measured")["right"]
    no_traceback(page)


@pytest.mark.ui
def test_browser_upload_shows_the_record_in_its_views(app_url: str, page, tmp_path: Path) -> None:
    from helpers import LOAD_TIMEOUT, cds, click_tab, deep_text, wait_sources, wait_until

    path = _csv(tmp_path / "rig.csv")
    page.goto(app_url, timeout=LOAD_TIMEOUT)
    wait_sources(page, ["strip:source"], timeout=90)
    click_tab(page, "Measured record")
    page.locator(".gv-measured-file input[type=file]").set_input_files(str(path))
    wait_until(lambda: "rig.csv" in deep_text(page, ".gv-measured-info"), 60, "the upload")
    page.locator(".gv-measured-go button").click()
    wait_sources(page, ["measured-wave:source", "measured-spec:source", "measured-trend:source",
                        "measured-value:source"], timeout=60)
    wave = cds(page, "measured-wave:source")
    assert len(wave["w"]) > 500 and max(wave["angle"]) < 360
    assert "whole revolutions" in deep_text(page, ".gv-measured-info")
    assert not page.js_errors, page.js_errors
    trend = cds(page, "measured-trend:source")
    assert len(trend["feature"]) == 5 and all(len(ys) == 4 for ys in trend["ys"])


@pytest.mark.ui
def test_browser_script_named_upload_is_plain_text(app_url: str, page, tmp_path: Path) -> None:
    """An upload named with a script payload, refused (a row with a field too many) and then accepted: its name shows
    as text in the refusal and in the record's details; nothing runs, no element carries the payload."""
    from helpers import LOAD_TIMEOUT, click_tab, deep_text, wait_sources, wait_until

    page.add_init_script("window.alert = () => { window.__xss = (window.__xss || 0) + 1; };")
    page.goto(app_url, timeout=LOAD_TIMEOUT)
    wait_sources(page, ["strip:source"], timeout=90)
    click_tab(page, "Measured record")
    upload = page.locator(".gv-measured-file input[type=file]")
    upload.wait_for(state="attached", timeout=60_000)
    lines = _csv(tmp_path / "r.csv").read_text().splitlines()
    bad = lines.copy()
    bad[20] += ",1"
    upload.set_input_files({"name": SCRIPT_NAME, "mimeType": "text/csv", "buffer": ("\n".join(bad) + "\n").encode()})
    wait_until(lambda: "4 fields" in deep_text(page, ".gv-measured-error"), 60, "the refusal")
    assert "<img src=x onerror=alert(1)><script>window.__xss=1</script>.csv: row 20 (line 21)" in deep_text(
        page, ".gv-measured-error")
    upload.set_input_files({"name": SCRIPT_NAME, "mimeType": "text/csv", "buffer": ("\n".join(lines) + "\n").encode()})
    wait_until(lambda: "<img src=x onerror=alert(1)>" in deep_text(page, ".gv-measured-info"), 60, "the upload")
    injected = page.evaluate("""() => { const out = []; const walk = (root) => { for (const el of root.querySelectorAll('*')) {
        if (['IMG', 'SCRIPT'].includes(el.tagName) && (el.outerHTML.includes('onerror') || el.outerHTML.includes('__xss')))
          out.push(el.outerHTML.slice(0, 80));
        if (el.shadowRoot) walk(el.shadowRoot); } }; walk(document); return out; }""")
    assert injected == [], injected
    assert page.evaluate("() => window.__xss || 0") == 0
    assert not page.js_errors, page.js_errors
