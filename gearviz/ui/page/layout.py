"""The whole dashboard of one browser session: template, teaching help, status line, URL link, downloads.

:func:`build_dashboard` arranges the components (scenario panel in the sidebar; pit editor, stiffness and
waveform views on the first tab, sharing one linked pinion-angle axis; spectrum, ranking and studies on the
next tabs, rendered when first opened). Nothing here computes: the components read the session's
:class:`~gearviz.ui.session.state.SessionState`.

The scenario travels in the URL (:mod:`gearviz.ui.session.links`), so a link restores the what-if; the downloads are the
scenario JSON and the features and ranking as CSV.
"""

from __future__ import annotations

import contextlib
import io
import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import panel as pn
from panel.io.document import unlocked

from ..compat import (
    OfflineVanilla,
    apply_page_entries,
    local_styles_for_detached_models,
    one_model_walk,
    repull_buffers_allowed,
    serve_own_stylesheets,
)
from ..editors.history_controls import undo_redo_buttons
from ..editors.pit_editor import PitEditor
from ..editors.player import PropagationPlayer
from ..editors.scenario_panel import ScenarioPanel
from ..session.links import encode_scenario
from ..session.state import SessionState
from ..session.text import PlainText, md
from ..session.url_state import apply_view, parse_view, sync_view
from ..views.lesson import attach_landing, landing
from ..views.spectrum_view import SpectrumView
from ..views.stiffness_view import StiffnessView
from ..views.top_features import TopFeatures
from ..views.waveform_view import WaveformView
from .downloads import features_csv, ranking_csv
from .page_shim import NARROW_CSS, attach_page_script

log = logging.getLogger("gearviz.ui")

# The Panel/Bokeh internals the pages lean on, each applied only on verified versions after a self-check
# (no MathJax bundle, plain-text tooltips, serialisation and model walk without unused defaults, ...;
# gearviz/ui/compat, docs/internals.md; GEARVIZ_COMPAT=off keeps Panel's and Bokeh's own behaviour).
apply_page_entries()

__all__ = ["Dashboard", "build_dashboard", "serve", "HELP"]

HELP = {
    "pits": """**Pit editor — where is the damage?** Pick a condition and a tooth (tap the strip). The strip sits on
the same pinion-angle axis as the plots below: box *j* is the mesh period in which tooth *j* is the newest tooth
in contact. The flank is drawn to scale (face width × height, mm); pits must stay on the involute flank, between
the base circle and the tip, and must not overlap. Tap to add a pit, drag to move it, select + Backspace to
delete it, or type in the table (*pits as numbers*). *Why it matters:* a pit removes width and section from the
tooth, so the tooth bends more exactly while the contact line crosses the pit.""",
    "stiffness": """**Mesh stiffness k_t — the cause.** Shaded: two tooth pairs share the load (stiff); white: one pair
(soft). *Look for* the dip of a pitted condition in the periods of its pitted teeth: a pit on tooth *j* lowers
k_t only while tooth *j* is in contact, i.e. from its entry angle for ε·360°/Z1 (the table's period *j* and
the double-pair part of period *j*+1; teeth are numbered 1…Z1). The largest loss is in the single-pair part,
where the pitted pair carries the whole load (Eq. 10, cf. the paper's Table 2).""",
    "waveform": """**Vibration y1 and its parts — the effect.** The pinion's bearing displacement over one revolution
(static deflection removed, nm), on the same angle axis: zoom one plot and the others follow. *Look for* a
spike where the stiffness dips. RAW is y1 without its mean; RES removes the mesh harmonics (what remains is the
fault and the noise); DIFF also removes the first sidebands; FSB keeps only those sidebands. With these
parameters y1 varies by only nanometres: the bearings are about ten times critically damped (docs/model.md §5.4).""",
    "spectrum": """**Spectrum — the signature.** A periodic stiffness loss once per revolution modulates the mesh
vibration: energy appears at the mesh harmonics f_m·h (dashed) and **sidebands spaced f_s** (shaft frequency)
around them, growing with severity. The zoom puts the conditions side by side at every spectral line; switch to
shaft orders to read the sidebands as 19h ± k.""",
}


# ---------------------------------------------------------------------------------------------------
# downloads
# ---------------------------------------------------------------------------------------------------
def _downloads(state: SessionState) -> pn.Card:
    """The "share and download" card of the sidebar: collapsed, and filled the first time it is opened (its six
    controls and their tooltips are not models of every first page)."""
    card = pn.Card(title="Share and download", collapsed=True, sizing_mode="stretch_width",
                   css_classes=["gv-downloads"])

    def open_card(event: Any) -> None:
        if not event.new and not card.objects:
            card.objects = _download_controls(state)
    card.param.watch(open_card, "collapsed")
    return card


def _download_controls(state: SessionState) -> list[pn.viewable.Viewable]:
    def text(fn: Callable[[], str]) -> Callable[[], io.BytesIO]:
        def cb() -> io.BytesIO:
            try:
                return io.BytesIO(fn().encode("utf-8"))
            except Exception as e:  # noqa: BLE001
                log.exception("download failed")
                return io.BytesIO(f"download failed: {e}\n".encode())
        return cb

    kw: dict[str, Any] = {"color": "default", "sizing_mode": "stretch_width", "embed": False}
    return [
        pn.pane.Markdown("The page URL holds the scenario: copy it to share this what-if.",
                         styles={"font-size": "12px"}, margin=(0, 10)),
        pn.widgets.FileDownload(callback=text(lambda: state.scenario.to_json(indent=2)), filename="gearviz_scenario.json",
                                label="scenario (JSON)", css_classes=["gv-dl-scenario"], **kw),
        pn.widgets.FileDownload(callback=text(lambda: features_csv(state.result)), filename="gearviz_features.csv",
                                label="features (CSV)", css_classes=["gv-dl-features"], **kw),
        pn.widgets.FileDownload(callback=text(lambda: ranking_csv(state.result)), filename="gearviz_ranking.csv",
                                label="ranking (CSV)", css_classes=["gv-dl-ranking"], **kw),
        *_report_controls(state)]


def _report_controls(state: SessionState) -> list[pn.viewable.Viewable]:
    """"build report" → the studies of the scenario on screen and the standalone report (≈ 6 s, with a spinner),
    then "save report" downloads it. A later change of scenario withdraws the report (it would be stale)."""
    build = pn.widgets.Button(label="build report (HTML)", color="primary", sizing_mode="stretch_width",
                              css_classes=["gv-report-build"],
                              description="The report of `gearviz reproduce` for the scenario on screen: every figure, "
                                          "Eq. 10 table, ranking, damping and noise studies; one offline HTML file")
    save = pn.widgets.FileDownload(filename="gearviz_report.html", label="save report", color="success",
                                   sizing_mode="stretch_width", embed=False, visible=False, css_classes=["gv-report-save"])
    note = PlainText(value="", css_classes=["gv-report-note"], styles={"font-size": "12px"},
                                 sizing_mode="stretch_width")

    def on_build(_: Any) -> None:
        build.loading, build.disabled, save.visible = True, True, False
        note.value = "running the damping and noise studies and drawing the report (≈ 6 s) …"
        t0 = time.perf_counter()

        def done_building(page: str | None, error: Exception | str | None) -> None:
            build.loading, build.disabled = False, False
            if page is None:
                if isinstance(error, Exception):
                    log.error("report failed", exc_info=error)
                    error = f"{type(error).__name__}: {error}"
                note.value = f"the report could not be built ({error})"
                return
            save.file = io.BytesIO(page.encode("utf-8"))
            save.visible = True
            note.value = f"report ready: {len(page) / 1e6:.1f} MB, built in {time.perf_counter() - t0:.1f} s"

        def studies_done(ok: bool) -> None:
            if not ok or state.damping is None or state.noise is None:
                done_building(None, state.error or "the studies did not finish: the scenario changed")
                return
            res, damp, noise = state.result, state.damping, state.noise

            def draw() -> str:
                from ...report import scenario_report
                return scenario_report(res, damp, noise)
            state.run_long(draw, done_building)
        state.start_studies(done=studies_done)

    def on_scenario(*_: Any) -> None:
        if save.visible:
            save.visible = False
            note.value = "the scenario changed: build the report again"
    build.on_click(on_build)
    state.param.watch(on_scenario, ["scenario"])
    return [build, save, note]


def _sync_url(state: SessionState) -> None:
    """Keep ``?s=`` in the browser's address bar equal to the accepted scenario."""
    loc = pn.state.location
    if loc is None:
        return

    def push(*_: Any) -> None:
        try:
            loc.update_query(s=encode_scenario(state.scenario))
        except Exception:  # noqa: BLE001
            log.exception("could not update the URL")
    state.param.watch(push, ["scenario"])


# ---------------------------------------------------------------------------------------------------
# The page
# ---------------------------------------------------------------------------------------------------
def _help(key: str) -> pn.pane.Markdown:
    return pn.pane.Markdown(HELP[key], sizing_mode="stretch_width", css_classes=["gv-help"],
                            styles={"font-size": "13px", "background": "#f4f8fb", "border-left": "3px solid #0072B5",
                                    "padding": "0 10px"}, margin=(5, 10))


def _safe(make: Callable[[], Any] | None, what: str) -> pn.viewable.Viewable:
    if make is None:
        return pn.pane.Alert(f"The {what} view is not available in this build yet.", alert_type="info")
    try:
        return pn.panel(make())
    except Exception as e:  # noqa: BLE001 - one broken view must not take the page down
        log.exception("%s view failed", what)
        return pn.pane.Alert(f"The {what} view could not be built ({type(e).__name__}: {md(e)}).", alert_type="warning")


def _status_text(state: SessionState) -> str:
    res = state.result
    what = ""
    if res is not None:
        sc = res.scenario
        noise = "no noise" if sc.snr_db is None else f"SNR {sc.snr_db:g} dB × {sc.seeds} seed(s)"
        what = f" · {len(sc.conditions)} conditions · ζ = {sc.zeta:g} · {noise}"
    if state.error and state.origin == "link":     # nothing was changed yet: the link itself was not usable
        return f"the link could not be used (see the message); showing the default scenario{what}"
    if state.error:
        return f"last change refused (see the message); showing the last valid scenario{what}"
    return f"ok: {state.status or 'ready'}{what}"


def ranking_view(state: SessionState) -> Any:
    """The feature-ranking view (imported when its tab is first opened: it brings HoloViews, ≈ 1 s)."""
    from ..views.ranking_view import RankingView
    return RankingView(state)


def studies_view(state: SessionState) -> Any:
    """The damping and noise studies view (imported when its tab is first opened)."""
    from ..views.studies_view import StudiesView
    return StudiesView(state)


def explore_view(state: SessionState, open_first: Callable[[], None]) -> Any:
    """The sweeps and detectability maps (imported when its tab is first opened); ``open_first`` shows the first
    tab (a tapped sweep point is submitted as the session's scenario)."""
    from ..views.explore_view import ExploreView
    return ExploreView(state, open_first=open_first)


def measured_view(state: SessionState) -> Any:
    """The measured-record view (imported when its tab is first opened)."""
    from ..editors.measured_panel import MeasuredPanel
    return MeasuredPanel(state)


@dataclass(frozen=True)
class Dashboard:
    """One session's page and what it is built from (:func:`build_dashboard`; :func:`serve` adds it to the session).

    Attributes
    ----------
    template
        The page (Panel's Vanilla template without its web font).
    state
        The session state every component reads.
    scenario, pits, stiffness, waveform, spectrum
        The components of the sidebar and of the first two tabs.
    tabs, player, top
        The page's tabs, the propagation player (above the waveforms) and the "top features now" list (first tab).
    """

    template: OfflineVanilla
    state: SessionState
    scenario: ScenarioPanel
    pits: PitEditor
    stiffness: StiffnessView
    waveform: WaveformView
    spectrum: SpectrumView
    tabs: pn.Tabs
    player: PropagationPlayer
    top: TopFeatures
    landing: str = ""
    """The CSS selector the page scrolls to once drawn (the link's ``at``: :func:`~gearviz.ui.views.lesson.landing`)."""


def build_dashboard(state: SessionState, ranking: Callable[[SessionState], Any] | None = ranking_view,
                    studies: Callable[[SessionState], Any] | None = studies_view,
                    view: Mapping[str, str] | None = None) -> Dashboard:
    """The page of one session (``.template``) with its state and components.

    Parameters
    ----------
    state
        The session state every component reads.
    ranking, studies
        Factories of the feature-ranking and studies views, called when their tab is first shown
        (``None``: a placeholder).
    view
        The link's arguments (``tab``, ``signal``, ``cond``, ``tooth``, ``h``, ``unit``, ``focus``:
        gearviz/ui/session/url_state.py; ``at``, the part scrolled into view: gearviz/ui/views/lesson.py); a value that cannot be
        used is left out with a message on the page.
    """
    scenario = ScenarioPanel(state)
    pits, stiff, wave, spec = PitEditor(state), StiffnessView(state), WaveformView(state), SpectrumView(state)
    # A StaticText, not a Markdown pane: a Markdown update re-sends its stylesheets, which makes Bokeh
    # recompute the whole document's model graph (docs/benchmarks.md#figures-behind-code-comments).
    # Updated once per accepted/refused change, not per pipeline stage (a synchronous change is over before the
    # browser could show the stages).
    # in the header: a root of its own, so a new status text re-lays out the header only, not the main area
    status_line = PlainText(value=_status_text(state), css_classes=["gv-status"], margin=(12, 10),
                                        sizing_mode="stretch_width", styles={"color": "white", "font-size": "13px"})

    def on_status(*_: Any) -> None:
        if state.busy:
            return
        text = _status_text(state)
        if status_line.value != text:
            status_line.value = text
    state.param.watch(on_status, ["status", "busy", "error"])
    scenario.loading_targets = lambda: [*pits.panes, *stiff.panes, *wave.panes, *spec.panes]
    # Refusals are shown in place (scenario panel, pit editor); this alert only carries a problem with the link
    # the session was opened with, until the next accepted change.
    alert = pn.pane.Alert(f"**Link not used:** {md(state.error)}" if state.error else "", alert_type="warning",
                          visible=bool(state.error), css_classes=["gv-error"], sizing_mode="stretch_width")

    def on_error(event: Any) -> None:
        if not event.new and alert.visible:
            alert.visible = False
    state.param.watch(on_error, ["error"])
    def section(key: str, view: Any, css: str, *extra: Any) -> pn.Column:
        # the view's parts straight in the section's column: no column of the view's own (one model fewer)
        return pn.Column(_help(key), *extra, *view.parts(), css_classes=[css], sizing_mode="stretch_width")

    def later(make: Callable[[], Any]) -> pn.param.ParamFunction:
        """Content built the first time its tab is shown (the tabs are dynamic), not with the page."""
        return pn.param.ParamFunction(make, lazy=True, sizing_mode="stretch_width")

    player, top = PropagationPlayer(state, editor=pits), TopFeatures(state)
    # the list on top of the tab; the player above the waveforms it steps through (one screen with them)
    first = pn.Column(top.__panel__(), section("pits", pits, "gv-view-pits"),
                      name="Teeth → stiffness → vibration", sizing_mode="stretch_width")

    def lower_sections() -> list[pn.Column]:
        return [section("stiffness", stiff, "gv-view-stiffness"),
                section("waveform", wave, "gv-view-waveform", player.__panel__())]

    def rest_of_first_tab() -> None:
        """The stiffness and vibration sections, added once the browser reports the page ready (Panel's onload), in
        one patch and one walk of the document's models: the first page a session's server builds and sends is the
        sidebar and the pits (docs/benchmarks.md#a-lighter-first-page)."""
        doc = pn.state.curdoc
        with (one_model_walk(doc) if doc is not None else contextlib.nullcontext()), unlocked():
            first.extend(lower_sections())

    if repull_buffers_allowed() and not _built_from_websocket():
        pn.state.onload(rest_of_first_tab)   # a reconnect re-pulls the patched sections' data too (gearviz/ui/compat)
    else:
        first.extend(lower_sections())
    tabs = pn.Tabs(
        first,
        pn.Column(later(lambda: section("spectrum", spec, "gv-view-spectrum")), name="Spectrum",
                  sizing_mode="stretch_width"),
        pn.Column(later(lambda: _safe(ranking and (lambda: ranking(state)), "feature ranking")), css_classes=["gv-ranking"],
                  name="Feature ranking", sizing_mode="stretch_width"),
        pn.Column(later(lambda: _safe(studies and (lambda: studies(state)), "studies")), css_classes=["gv-studies"],
                  name="Studies", sizing_mode="stretch_width"),
        pn.Column(later(lambda: _safe(lambda: explore_view(state, lambda: setattr(tabs, "active", 0)), "explore")),
                  css_classes=["gv-explore"], name="Explore", sizing_mode="stretch_width"),
        pn.Column(later(lambda: _safe(lambda: measured_view(state), "measured record")), css_classes=["gv-measured"],
                  name="Measured record", sizing_mode="stretch_width"),
        dynamic=True, sizing_mode="stretch_width", css_classes=["gv-tabs"])
    _sync_url(state)
    values, problems = parse_view(view or {}, [str(t.name) for t in tabs.objects],
                                  [c.name for c in state.scenario.conditions], state.scenario.geometry().pinion.Z,
                                  SpectrumView.param.harmonic.bounds)
    target, off = landing(view or {})
    problems += off
    apply_view(values, tabs=tabs, state=state, editor=pits, spectrum=spec)
    sync_view(tabs=tabs, state=state, editor=pits, spectrum=spec, now=bool(problems))
    view_note = pn.pane.Alert("**Part of the link not used:** " + "; ".join(map(md, problems)) + ".", alert_type="warning",
                              visible=bool(problems), css_classes=["gv-link-view"], sizing_mode="stretch_width")
    if problems:
        def hide_view_note(*_: Any) -> None:
            view_note.visible = False
        state.param.watch(hide_view_note, ["scenario"])
    undo, redo = undo_redo_buttons(state)
    # Vanilla, not Fast: the same page renders sooner (no FAST web components;
    # docs/benchmarks.md#first-render-where-the-time-goes), and it loads no web font
    template = OfflineVanilla(
        title="gearviz — spur-gear pitting lab",
        sidebar=[scenario.__panel__(), _downloads(state)],
        # the link's alerts only when there is something to say: they are never shown again once hidden
        header=[undo, redo, status_line], main=[pn.Column(*[a for a in (alert, view_note) if a.visible], tabs,
                                                          sizing_mode="stretch_width")],
        sidebar_width=360,
        # no busy indicator: Panel's follows the process-wide busy state, so every student's edit would send a
        # patch to every open page; the status line shows this session's own progress
        header_background="#0072B5", busy_indicator=None)
    template.config.raw_css.append(NARROW_CSS)
    return Dashboard(template=template, state=state, scenario=scenario, pits=pits, stiffness=stiff, waveform=wave,
                     spectrum=spec, tabs=tabs, player=player, top=top, landing=target)


def _built_from_websocket() -> bool:
    """Whether the session is being built for a websocket that arrived without its page (a reconnect after a server
    restart, or a page served by another process of ``--num-procs``): such a session is sent whole, before its ACK,
    and a page re-pulled after a reconnect reports no second ``document_ready``."""
    doc = pn.state.curdoc
    ctx = getattr(doc, "session_context", None) if doc is not None else None
    request = getattr(ctx, "request", None) if ctx is not None else None
    return str(getattr(request, "path", "") or "").endswith("/ws")


def _one_patch(fn: Callable[[], None]) -> Callable[[], None]:
    """``fn`` (a result applied on the session's loop) with every model change it causes sent as one patch.

    Without it each view's write, the status line and the ranking list went out as separate messages, and Bokeh
    builds each message's serializer over every model of the document (``synced_references``): the per-edit cost
    grew with the page, not with what changed (docs/benchmarks.md#edits-what-is-sent-and-redone, "one patch per result").
    """
    def run() -> None:
        with unlocked():
            fn()
    return run


def serve(page: Dashboard) -> None:
    """Add ``page.template`` to the session's document (``.servable()``) with one model-graph walk for the whole page
    (:func:`~gearviz.ui.compat.one_model_walk`), and tie the session state to the session."""
    doc = pn.state.curdoc
    if doc is None:
        page.template.servable()
        return
    with one_model_walk(doc):
        page.template.servable()
        if doc.session_context is not None:
            serve_own_stylesheets(doc)
            local_styles_for_detached_models()
            attach_page_script(doc)
            attach_landing(doc, page.landing)
    if doc.session_context is not None:
        state = page.state
        state.attach(lambda fn: doc.add_next_tick_callback(_one_patch(fn)))   # edits evaluated off the loop (state.py)
        doc.on_session_destroyed(lambda ctx: state.close())
