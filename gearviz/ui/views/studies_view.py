"""Robustness studies of one session (docs/model.md §8): PCC heat maps over damping and noise, and the feature lists.

:class:`StudiesView` reads a :class:`~gearviz.ui.session.state.SessionState`: the damping and noise studies
(``state.damping`` / ``state.noise``, :class:`~gearviz.studies.StudyTable`) as two PCC heat maps (feature ×
setting) and the damping-insensitive, stable and recommended features of :mod:`gearviz.studies`. The frames
drawn are :mod:`gearviz.ui.views.ranking_table`'s.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Collection, Sequence
from typing import Any

import panel as pn
import param
from bokeh.models import HoverTool

from ...studies import StudyTable
from ..session.state import SessionState
from ._holoviews import hv
from .ranking_table import (
    HEATMAP_FLOOR,
    heatmap_features,
    indicator_of,
    is_unstable,
    study_frame,
    study_level_labels,
    study_lists,
)

log = logging.getLogger("gearviz.ui")

__all__ = ["StudiesView"]

_STUDIES_HELP = """\
**What to look for.** Would a feature still work with other damping, or in noise? Each heat map row is a
feature, each column a setting; the cell shows its PCC with the damage labels, the colour its |PCC| from
0.9 (light) to 1 (dark blue), grey below 0.9. A robust feature stays dark along its row.
**Damping-insensitive**: in the top 10 under every damping ratio ζ (noise free). **Stable**: the best
worst-case |PCC| over the SNR levels (at the scenario's ζ, mean over its noise seeds). **Recommended**: both.
As in the paper, noise reshuffles the ranking far more than damping does.
"""


class StudiesView(pn.viewable.Viewer):
    """The damping and noise studies of the session's scenario: two PCC heat maps and the feature lists.

    The studies (8 scenario evaluations, ~2 s cold, cached afterwards) run on a worker thread when the
    button is pressed; once run, the view recomputes them after every scenario change while ``follow`` is
    on (``state.submit`` resets ``state.damping``/``state.noise`` to None).

    Parameters
    ----------
    state
        The session; its ``run_studies`` computes ``damping`` and ``noise``.

    Attributes
    ----------
    button : pn.widgets.Button
        "Run studies".
    damping_plot, noise_plot : pn.pane.HoloViews
        PCC of the heat-map features (:func:`~gearviz.ui.views.ranking_table.heatmap_features`) over ζ and over SNR.
    lists : pn.pane.Markdown
        Damping-insensitive, stable (with worst |PCC|) and recommended features.
    """

    top = param.Integer(default=15, bounds=(1, 114), doc="Heat-map rows: the top features of the current ranking")
    follow = param.Boolean(default=True, doc="Recompute the studies after each scenario change once they were run")
    running = param.Boolean(default=False, doc="True while the studies are being computed")

    def __init__(self, state: SessionState, **params: Any) -> None:
        super().__init__(**params)
        self.state = state
        self._requested = False
        self._lock = threading.Lock()
        self.button = pn.widgets.Button(label="Run studies", color="primary", width=160)
        self.button.on_click(self._on_click)
        self._spinner = pn.indicators.LoadingSpinner(value=False, size=28, margin=(8, 10), visible=False)
        self._status = pn.pane.Markdown("", margin=(8, 10))
        self._follow = pn.widgets.Checkbox.from_param(self.param.follow, label="recompute on every scenario change",
                                                      margin=(14, 10))
        # side by side down to a 900 px screen beside the sidebar: the two maps share their rows, so the feature
        # names are on the left one only, the colour bar and the toolbar on the right one only (one reads a row
        # across both; the left one's hover stays active without its toolbar)
        self.damping_plot = pn.pane.HoloViews(self._placeholder("damping"), sizing_mode="stretch_width",
                                              min_height=360, min_width=200, styles={"flex": "1 1 250px"},
                                              name="damping heat map")
        self.noise_plot = pn.pane.HoloViews(self._placeholder("noise"), sizing_mode="stretch_width",
                                            min_height=360, min_width=200, styles={"flex": "1 1 250px"},
                                            name="noise heat map")
        self.lists = pn.pane.Markdown("", sizing_mode="stretch_width", name="study lists")
        self._stable = pn.pane.Markdown("", sizing_mode="stretch_width", name="stable features")
        state.param.watch(self._on_studies, ["damping", "noise"])
        self.param.watch(lambda e: self._refresh(), "top")
        self.param.watch(self._on_running, "running")
        self._layout = pn.Column(
            pn.pane.Markdown(_STUDIES_HELP, sizing_mode="stretch_width", styles={"font-size": "0.9em"}),
            pn.Row(self.button, self._spinner, self._follow, self._status, css_classes=["gv-studies-controls"]),
            pn.FlexBox(self.damping_plot, self.noise_plot, flex_wrap="wrap", sizing_mode="stretch_width"),
            pn.Row(self.lists, self._stable, sizing_mode="stretch_width"), sizing_mode="stretch_width", name="Studies")
        self._refresh()

    # --- public -------------------------------------------------------------------------------------
    def run(self, wait: bool = False) -> None:
        """Compute the studies of the current scenario (on a worker thread in a server session).

        Parameters
        ----------
        wait
            Run in the calling thread and return when done (the default outside a server session).
        """
        self._requested = True
        if self.state.damping is not None and self.state.noise is not None:
            self._refresh()
            return
        with self._lock:
            if self.running:
                return
            self.running = True
        if wait:
            self._work(None)
        else:  # in the session's study pool (off the loop, cancelled with the scenario or the session)
            self.state.start_studies(done=lambda ok: self._finish())

    def __panel__(self) -> pn.viewable.Viewable:
        return self._layout

    # --- internals ----------------------------------------------------------------------------------
    def _on_click(self, event: param.parameterized.Event) -> None:
        self.run()

    def _work(self, doc: Any) -> None:
        try:
            for _ in range(5):  # the scenario may change while we compute: then compute again
                scenario = self.state.scenario
                self.state.run_studies()
                if self.state.scenario is scenario:
                    break
                with param.parameterized.batch_call_watchers(self.state):
                    self.state.damping, self.state.noise = None, None
        except Exception:  # noqa: BLE001
            log.exception("studies view: run failed")
        finally:
            if doc is None:
                self._finish()
            else:
                doc.add_next_tick_callback(self._finish)

    def _finish(self) -> None:
        self.running = False
        self._refresh()

    def _on_running(self, event: param.parameterized.Event) -> None:
        self._spinner.value = self._spinner.visible = event.new
        self.button.disabled = event.new
        self.damping_plot.loading = self.noise_plot.loading = event.new
        if event.new:
            self._status.object = "computing the damping study (4 ζ) and the noise study (4 SNR levels × seeds)…"

    def _on_studies(self, *events: param.parameterized.Event) -> None:
        if self.running:
            return  # the worker refreshes when it is done
        stale = self.state.damping is None or self.state.noise is None
        if stale and self._requested and self.follow:
            self.run()
        else:
            self._refresh()

    def _placeholder(self, which: str) -> hv.Text:
        title = "PCC over ζ" if which == "damping" else "PCC over SNR"
        return hv.Text(0.5, 0.5, "press “Run studies”").opts(
            title=title, xaxis=None, yaxis=None, responsive=True, height=360, text_color="#888", toolbar=None)

    def _refresh(self) -> None:
        d, n, res = self.state.damping, self.state.noise, self.state.result
        if d is None or n is None or res is None:
            self.damping_plot.object = self._placeholder("damping")
            self.noise_plot.object = self._placeholder("noise")
            self.lists.object = self._stable.object = ""
            if not self.running:
                self._status.object = ("studies out of date: press “Run studies”" if self._requested
                                       else "not computed yet (~2 s)")
            return
        try:
            feats = heatmap_features(res, d, n, self.top)
            flagged = {f for f in feats if is_unstable(f)} | res.negligible
            self.damping_plot.object = self._heatmap(d, feats, "damping ratio ζ", "PCC over ζ (no noise)",
                                                     flagged, rows=True)
            seeds = res.scenario.seeds
            self.noise_plot.object = self._heatmap(
                n, feats, "SNR", f"PCC over SNR (ζ = {res.scenario.zeta:g}, {seeds} seed{'s' * (seeds != 1)})",
                flagged, rows=False)
            self.lists.object, self._stable.object = self._lists_text(d, n)
            self._status.object = f"studies of the current scenario ({len(feats)} features shown)"
        except Exception:  # noqa: BLE001
            log.exception("studies view: refresh failed")
            self._status.object = "could not draw the studies (see the server log)"

    @staticmethod
    def _heatmap(study: StudyTable, features: Sequence[str], xlabel: str, title: str,
                 flagged: Collection[str] = (), rows: bool = True) -> hv.Overlay:
        """One study's heat map: with the feature names (``rows``) or with the colour bar (the map on the right)."""
        df = study_frame(study, features, flagged=flagged)
        x = hv.Dimension("level", label=xlabel, values=study_level_labels(study))
        y = hv.Dimension("row", label="feature (⚠: see the ranking's note)" if flagged else "feature",
                         values=list(dict.fromkeys(df.row))[::-1])
        hover = HoverTool(tooltips=[("feature", "@row"), (xlabel, "@level"), ("PCC", "@pcc{0.000}"),
                                    ("± over seeds", "@spread{0.000}")])
        hm = hv.HeatMap(df, [x, y], [hv.Dimension("abs_pcc", label="|PCC|"), "pcc", "spread"]).opts(
            cmap="Blues", clim=(HEATMAP_FLOOR, 1.0), clipping_colors={"min": "#d9d9d9", "NaN": "#ffffff"},
            # the frame's height, not the figure's: both maps' rows at the same heights whatever their axis labels
            colorbar=not rows, yaxis="left" if rows else None, toolbar=None if rows else "right", tools=[hover],
            responsive=True, frame_height=max(250, 22 * len(features)), title=title, fontsize={"title": "11pt"},
            colorbar_opts={"title": "|PCC|", "width": 12, "title_standoff": 4}, line_color="white", line_width=1)
        labels = hv.Labels(df, [x, y], ["text", "text_color"]).opts(text_font_size="8pt", text_color="text_color")
        return (hm * labels).opts(responsive=True)

    @staticmethod
    def _lists_text(damping: StudyTable, noise: StudyTable, top: int = 10) -> tuple[str, str]:
        lists = study_lists(damping, noise, top)
        ins = ", ".join(f"`{f}`" for f in lists["insensitive"]) or "none"
        rec = ", ".join(f"**`{f}`**" for f in lists["recommended"]) or "none"
        stable = "\n".join(f"| {i} | `{r['feature']}` | {indicator_of(r['feature']).name} | {r['worst_abs_pcc']:.3f} |"
                           for i, r in enumerate(lists["stable"], 1))
        return (f"#### Recommended (damping-insensitive and stable)\n{rec}\n\n"
                f"#### Damping-insensitive (top {top} at every ζ)\n{ins}\n",
                f"#### Stable (top {top} by the worst |PCC| over the SNR levels)\n\n"
                f"| # | feature | indicator | worst \\|PCC\\| |\n|---:|---|---|---:|\n{stable}\n")
