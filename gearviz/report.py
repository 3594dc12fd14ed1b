"""Standalone HTML report of a study: the paper's figures re-made from our model, and the tables.

Figures (HoloViews, rendered with Bokeh, JavaScript inlined so the file opens offline):
mesh stiffness over one revolution (paper Fig. 5), RAW/RES/DIFF/FSB waveforms of each condition over one
revolution (Fig. 6–7), amplitude spectra and the sidebands around the first mesh harmonic (Fig. 8), the
normalised trends of the best six features (Fig. 9), and the PCC of the top features over damping ratio
and over SNR (Figs. 10–11). Tables: Eq. 10 reduction per mesh period, the ranking, stable and
recommended features.
"""

from __future__ import annotations

import html
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import holoviews as hv
import numpy as np
from bokeh.document import Document
from bokeh.embed import file_html
from bokeh.layouts import column
from bokeh.models import Div
from bokeh.resources import INLINE

from .palette import condition_color
from .pipeline import StudyResult
from .ranking import normalised_trend
from .signals import SIGNAL_KEYS, SIGNAL_LABELS, amplitude_spectrum
from .stiffness import reduction_table, sample_revolution
from .studies import StudyTable, recommended_features, stable_features

__all__ = ["write_report", "report_html", "scenario_report", "figures", "PERIODS_CAPTION"]

_W = 1100

PERIODS_CAPTION = "period p starts when tooth p enters mesh, teeth counted from 1 as on the dashboard"
"""How the scenario report's Eq. 10 table counts (docs/model.md §4.3): period p (1-based) begins at the angle
(p − 1)·2π/Z1 where tooth p (the core's tooth p − 1) enters mesh, as the dashboard's table says."""


def _stiffness_fig(res: StudyResult) -> hv.Overlay:
    geo = res.scenario.geometry()
    th = sample_revolution(64, geo)
    curves = [hv.Curve((np.degrees(th), ms(th) / 1e9), "pinion angle (deg)", "k_t (GN/m)", label=c.name).opts(
                  color=condition_color(i))
              for i, (c, ms) in enumerate(zip(res.scenario.conditions, res.stiffness, strict=True))]
    return hv.Overlay(curves).opts(title="Mesh stiffness over one pinion revolution (Eq. 9)")


def _waveform_fig(res: StudyResult) -> hv.Layout:
    plots = []
    for key in SIGNAL_KEYS:
        curves = []
        for i, (c, s) in enumerate(zip(res.scenario.conditions, res.signals[0], strict=True)):
            n = s.points_per_rev
            curves.append(hv.Curve((np.degrees(s.angle[:n] - s.angle[0]), s[key][:n] * 1e9), "pinion angle (deg)",
                                   "displacement (nm)", label=c.name).opts(color=condition_color(i)))
        plots.append(hv.Overlay(curves).opts(title=f"{SIGNAL_LABELS[key]} over one revolution"))
    return hv.Layout(plots).cols(1).opts(shared_axes=False)


def _spectrum_fig(res: StudyResult) -> hv.Layout:
    """The RAW spectrum and its zoom around f_m, the conditions' lines dodged side by side (as the dashboard's)."""
    full, zoom = [], []
    conds = res.scenario.conditions
    n = len(conds)
    for i, (c, s) in enumerate(zip(conds, res.signals[0], strict=True)):
        f, a = amplitude_spectrum(s.raw, s.fs)
        keep = f <= 6 * s.mesh_freq
        full.append(hv.Curve((f[keep], a[keep] * 1e9), "frequency (Hz)", "amplitude (nm)", label=c.name).opts(
            color=condition_color(i)))
        near = np.abs(f - s.mesh_freq) <= 6 * s.shaft_freq
        step = float(f[1] - f[0])
        x = f[near] + (i - (n - 1) / 2) * 0.8 * step / n   # each condition's line beside the others, not on top
        zoom.append(hv.Segments((x, np.zeros(x.size), x, a[near] * 1e9, f[near]),
                                ["frequency (Hz)", "amplitude (nm)", "x1", "y1"], ["line (Hz)"], label=c.name).opts(
            color=condition_color(i), line_width=max(2, 12 // n)))
    s0 = res.signals[0][0]
    marks = hv.Overlay([hv.VLine(s0.mesh_freq + k * s0.shaft_freq).opts(
        color="#d62728" if k == 0 else "#2ca02c", line_dash="dashed" if k == 0 else "dotted", line_width=1)
        for k in range(-5, 6)])
    return hv.Layout([
        hv.Overlay(full).opts(title="RAW amplitude spectrum", logy=False),
        (hv.Overlay(zoom) * marks).opts(title="Sidebands around the mesh frequency: red f_m, green f_m ± k·f_s "
                                              "(conditions side by side at each line)"),
    ]).cols(1).opts(shared_axes=False)


def _trend_fig(res: StudyResult, top: int = 6) -> hv.Overlay:
    names = [c.name for c in res.scenario.conditions]
    idx = {f: i for i, f in enumerate(res.feature_names)}
    curves = []
    for r in [r for r in res.ranking if r.pcc is not None][:top]:
        y = normalised_trend(res.mean_features[idx[r.feature]])
        curves.append(hv.Curve((names, y), "health condition", "normalised value (Eq. 20)",
                               label=f"{r.feature} (PCC {r.pcc_mean:.3f})") * hv.Scatter((names, y)))
    return hv.Overlay(curves).opts(title=f"Normalised trends of the best {top} features")


def _study_fig(study: StudyTable, features: Sequence[str], xlabel: str, title: str) -> hv.Overlay:
    """|PCC| heat map of ``features`` over the study's settings, each cell carrying its signed PCC."""
    rows = [(k, f, abs(v) if v is not None else np.nan, v if v is not None else np.nan)
            for f in features for k, v in zip(study.keys, study.pcc(f), strict=True)]
    mags = np.array([r[2] for r in rows], float)
    ok = mags[np.isfinite(mags)]
    lo, hi = (float(ok.min()), float(ok.max())) if ok.size else (0.0, 1.0)
    span = hi - lo if hi > lo else 1.0
    # viridis is dark at the low end: white ink there, near-black on the light (green-yellow) upper part
    labels = [(k, f, "–" if not np.isfinite(m) else f"{p:.3f}",
               "#222222" if not np.isfinite(m) or (m - lo) / span > 0.55 else "#ffffff")
              for (k, f, m, p) in rows]
    heat = hv.HeatMap(rows, [xlabel, "feature"], ["|PCC|", "PCC"]).opts(
        title=title, colorbar=True, cmap="viridis", tools=["hover"], xrotation=0, clim=(lo, hi))
    text = hv.Labels(labels, [xlabel, "feature"], ["PCC value", "ink"]).opts(
        text_color="ink", text_font_size="9pt")
    return (heat * text).opts(title=title)


def figures(res: StudyResult, damping: StudyTable, noise: StudyTable, top: int = 15) -> list[tuple[str, object]]:
    """The report's figures as (heading, HoloViews object) pairs."""
    best = [r.feature for r in res.ranking if r.pcc is not None][:top]
    return [
        ("Mesh stiffness", _stiffness_fig(res)),
        ("Waveforms", _waveform_fig(res)),
        ("Spectra and sidebands", _spectrum_fig(res)),
        ("Feature trends", _trend_fig(res)),
        ("Damping effect", _study_fig(damping, best, "damping ratio ζ", f"PCC of the top {top} features over ζ")),
        ("Noise effect", _study_fig(noise, best, "SNR (dB)", f"Mean PCC of the top {top} features over SNR")),
    ]


def _table(head: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    def cell(v: object) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        return html.escape("" if v is None else str(v))
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{cell(v)}</td>" for v in r) + "</tr>" for r in rows)
    return f"<table class='gv'><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"


_CSS = """<style>
body{font-family:sans-serif;margin:0}.gv{border-collapse:collapse;margin:6px 0 18px 0;font-size:13px}
.gv td,.gv th{border:1px solid #ccc;padding:3px 8px;text-align:right}.gv th{background:#eef}
h1,h2{font-family:sans-serif;color:#234}</style>"""


def report_html(res: StudyResult, table2: Mapping[str, Mapping[str, Sequence[float]]], damping: StudyTable,
                noise: StudyTable, stable: Sequence[Mapping], recommended: Sequence[str],
                table_title: str = "Stiffness reduction per mesh period (Eq. 10, paper Table 2), %") -> str:
    """The standalone report as one HTML text (Bokeh JS inlined; no network needed to open it).

    ``table2`` maps a condition to its ``{"single": [...], "double": [...]}`` reductions per mesh period [%].
    """
    hv.extension("bokeh", logo=False)
    opts = [hv.opts.Curve(width=_W, height=320, tools=["hover"], show_grid=True),
            hv.opts.Spikes(width=_W, height=320, tools=["hover"]),
            hv.opts.Segments(width=_W, height=320, tools=["hover"]),
            hv.opts.HeatMap(width=_W, height=420),
            hv.opts.Overlay(legend_position="right", width=_W, height=320)]
    sc = res.scenario
    geo = sc.geometry()
    noise_text = "no noise" if sc.snr_db is None else f"SNR {sc.snr_db:g} dB, {sc.seeds} seed(s)" + (
        ", noise scaled to the first (healthy) condition's variance" if sc.noise_reference == "reference" else "")
    label_text = ("given per condition" if any(c.label is not None for c in sc.conditions)
                  else "largest pitted-area fraction")
    periods = max((len(v) for parts in table2.values() for v in parts.values()), default=0)
    intro = Div(width=_W, text=_CSS + (
        "<h1>gearviz: pitting propagation study</h1>"
        f"<p>Gear pair Z1 = {geo.pinion.Z}, Z2 = {geo.gear.Z}, m = {geo.pinion.m * 1e3:g} mm, face width "
        f"{geo.L * 1e3:g} mm; ζ = {sc.zeta:g}, {html.escape(noise_text)}; conditions "
        f"{html.escape(', '.join(c.name for c in sc.conditions))} with labels "
        f"{', '.join(f'{v:.3f}' for v in res.labels)} ({label_text}). Model and equations: "
        "docs/model.md of gearviz; paper: Liang, Liu, Pan and Zuo, Spur gear tooth pitting propagation "
        "assessment using model-based analysis, Chinese Journal of Mechanical Engineering, 2017.</p>"
        f"<h2>{html.escape(table_title)}</h2>" + _table(
            ["condition", "part", *map(str, range(1, periods + 1))],
            [[lvl, part, *vals] for lvl, parts in table2.items() for part, vals in parts.items()])))
    blocks: list = [intro]
    # a document of the report's own (the renderer in its server mode attaches the plots to the document given):
    # hv.render attaches them to the process's current document, which on a server can be a closed session's,
    # already destroyed (the render then fails on its theme)
    own_doc, renderer = Document(), hv.renderer("bokeh").instance(mode="server")
    for heading, fig in figures(res, damping, noise):
        blocks.append(Div(text=f"<h2>{html.escape(heading)}</h2>", width=_W))
        fig = fig.opts(*opts)
        if heading in ("Damping effect", "Noise effect"):
            fig = fig.opts(hv.opts.Overlay(height=460, legend_position="right"))
        blocks.append(renderer.get_plot(fig, doc=own_doc).state)
    ranked = [r for r in res.ranking if r.pcc is not None]
    blocks.append(Div(width=_W, text=(   # each Div renders in its own shadow root: it needs its own style sheet
        _CSS + f"<h2>Ranking ({html.escape(noise_text)}, top 30 by |PCC|)</h2>" + _table(
            ["rank", "feature", "PCC", "Spearman", "monotonicity"],
            [[i + 1, r.feature, r.pcc, r.spearman, r.monotonicity] for i, r in enumerate(ranked[:30])])
        + "<h2>Stable features (worst |PCC| over the SNR levels)</h2>" + _table(
            ["feature", "worst |PCC|", *noise.keys], [[r["feature"], r["worst_abs_pcc"], *r["pcc"].values()] for r in stable])
        + "<h2>Recommended features (damping-insensitive and stable)</h2><p>"
        + html.escape(", ".join(recommended) or "none") + "</p>")))
    page = column(*blocks)
    own_doc.add_root(page)      # the page is the whole of its document: file_html uses it as it is, with its theme
    doc = file_html(page, resources=INLINE, title="gearviz report", theme=None)
    # importing HoloViews/Panel registers Panel's bokeh extensions, whose shims and style sheets INLINE still
    # links as files or CDN URLs; the report uses only Bokeh's own models (inlined), so drop every link and keep
    # the page self-contained and offline
    doc = re.sub(r'<script[^>]*\ssrc="[^"]*"[^>]*></script>\n?', "", doc)
    return re.sub(r'<link[^>]*\shref="[^"]*"[^>]*>\n?', "", doc)


def write_report(path: str | Path, res: StudyResult, table2: Mapping[str, Mapping[str, Sequence[float]]],
                 damping: StudyTable, noise: StudyTable, stable: Sequence[Mapping], recommended: Sequence[str]) -> Path:
    """Write :func:`report_html` to ``path``."""
    path = Path(path)
    path.write_text(report_html(res, table2, damping, noise, stable, recommended), encoding="utf-8")
    return path


def scenario_report(res: StudyResult, damping: StudyTable, noise: StudyTable) -> str:
    """The report of any scenario (what the dashboard downloads): its own Eq. 10 table over one revolution
    (every condition against the first, period 1 starting when tooth 0 enters mesh) and its studies."""
    ref = res.stiffness[0]
    table = {c.name: reduction_table(ks, ref, start_tooth=0, n_periods=ref.geo.pinion.Z).to_dict()
             for c, ks in list(zip(res.scenario.conditions, res.stiffness, strict=True))[1:]}
    stable = stable_features(noise)
    return report_html(res, table, damping, noise, stable, recommended_features(damping, noise),
                       table_title=f"Stiffness reduction per mesh period vs '{res.scenario.conditions[0].name}' "
                                   f"(Eq. 10; {PERIODS_CAPTION}), %")
