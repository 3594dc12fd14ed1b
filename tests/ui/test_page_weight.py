"""The weight of a session's first page: the Bokeh models of the document the server sends. Every model is built,
walked and serialised for every student who opens the link, so the count is part of what the page does
(docs/benchmarks.md#a-lighter-first-page). The first page a server sends (the README's classroom command, pulled as a
browser's BokehJS pulls it) holds the sidebar and the pits; the stiffness and vibration sections follow once the
browser reports the page ready (where the ``repull_buffers`` entry of gearviz/ui/compat lets a reconnect re-pull
them). In process (no server) the first tab is built whole, as ``benchmarks/bench_page.py`` counts it.
"""

from __future__ import annotations

import re
import urllib.request
from concurrent.futures import ThreadPoolExecutor

import panel as pn
import pytest
from bokeh.document import Document
from bokeh.models import AllIndices, ColumnDataSource, GlyphRenderer, LinearScale, UnionRenderers
from bokeh.plotting import figure
from helpers import PanelServer

from gearviz.ui.compat import one_model_walk
from gearviz.ui.page.layout import build_dashboard
from gearviz.ui.session.links import session_state

pytestmark = pytest.mark.ui

FIRST_TAB_MODELS = 370
"""The most Bokeh models the default page may hold with its first tab whole: 357 at the time of writing (512 before
the shared parts), with room for a few more tabs (each tab not yet opened adds its panel and a placeholder)."""
FIRST_PAGE_MODELS = 300
"""The most Bokeh models of the first page a server sends a new session: 209 at the time of writing."""


def _page() -> tuple[Document, object]:
    pn.extension("tabulator", sizing_mode="stretch_width", notifications=True)   # as app.py and bench_page.py
    doc = Document()
    with pn.io.server.set_curdoc(doc):
        page = build_dashboard(session_state(None))
        with one_model_walk(doc):
            page.template.server_doc(doc)
    return doc, page


def test_the_page_with_its_first_tab_whole_holds_at_most_its_budget_of_models():
    doc, _ = _page()
    assert len(doc.models) <= FIRST_TAB_MODELS, f"{len(doc.models)} Bokeh models on the page"


def _pulled_models(url: str) -> list:
    """The page requested as a browser requests it (the server builds the session there), then its document pulled
    by Bokeh's own client over the session's websocket, which reports no ``document_ready``."""
    import panel.models  # noqa: F401 - Panel's Bokeh models, so the pulled document deserialises
    from bokeh.client import pull_session
    from bokeh.util.token import get_session_id

    html = urllib.request.urlopen(url, timeout=60).read().decode("utf-8")
    token = re.search(r'"token"\s*:\s*"([^"]+)"', html).group(1)
    with pull_session(session_id=get_session_id(token), url=url) as session:
        return list(session.document.models)


def test_the_first_page_a_server_sends_holds_the_pits_and_at_most_its_budget_of_models():
    # one process, so that the websocket reaches the process that built the page (with --num-procs the other one
    # builds the session again for the websocket, whole: gearviz/ui/page/layout.py); Bokeh's client in a thread of
    # its own (its loop may not run inside the browser tests' loop of this thread)
    server = PanelServer(flags=["--address", "127.0.0.1"], log="page-weight.log")
    server.start()
    try:
        with ThreadPoolExecutor(1) as pool:
            models = pool.submit(_pulled_models, server.url).result(timeout=120)
    finally:
        server.stop()
    names = {m.name for m in models}
    assert len(models) <= FIRST_PAGE_MODELS, f"{len(models)} Bokeh models on the first page sent"
    assert {"strip:source", "flank:source"} <= names        # the pit editor is on it
    assert not {"kt:perfect:source", "wave:perfect:source"} & names   # these follow once the page is shown


def test_the_figures_of_a_session_share_its_stateless_parts_and_sessions_share_nothing():
    doc_a, page_a = _page()
    doc_b, _ = _page()
    models = list(doc_a.models)
    figs = [m for m in models if isinstance(m, figure)]
    renderers = [m for m in models if isinstance(m, GlyphRenderer)]
    assert len(figs) >= 5 and len(renderers) >= 10
    # one AllIndices, one UnionRenderers, one LinearScale for the whole page, however many renderers and figures
    assert len({id(r.view.filter) for r in renderers}) == 1
    assert len([m for m in models if isinstance(m, AllIndices)]) == 1
    assert len([m for m in models if isinstance(m, LinearScale)]) == 1
    assert len([m for m in models if isinstance(m, UnionRenderers)]) <= 2          # + the pit table's own source
    # the flank's pits are selected by the point-draw tool: their source keeps a selection of its own
    flank = next(m for m in models if isinstance(m, ColumnDataSource) and m.name == "flank:source")
    kt = next(m for m in models if isinstance(m, ColumnDataSource) and m.name == "kt:perfect:source")
    wave = next(m for m in models if isinstance(m, ColumnDataSource) and m.name == "wave:perfect:source")
    assert kt.selected is wave.selected and flank.selected is not kt.selected
    # each session's document holds its own models (a Bokeh model can belong to one document only)
    assert not {m.id for m in doc_a.models} & {m.id for m in doc_b.models}
    assert page_a.state.result is not None


def test_the_pit_table_is_built_when_its_card_is_first_opened_and_follows_the_editor():
    doc, page = _page()
    pits = page.pits
    card = pits._numbers
    assert card.collapsed and not card.objects
    assert not [m for m in doc.models if "gv-pit-table" in (getattr(m, "css_classes", None) or [])]
    card.collapsed = False
    assert card.objects == [pits.table, pits._delete]
    severe = page.state.scenario.conditions[-1].layout.teeth[pits.tooth]
    assert pits.condition == "severe" and len(pits.table.value) == len(severe) > 0
    pits.tooth = 10                                      # a tooth of 'severe' without pits: the table follows
    assert page.state.scenario.conditions[-1].layout.teeth[10] == () and len(pits.table.value) == 0


def test_the_download_controls_are_built_when_their_card_is_first_opened():
    doc, page = _page()
    card = page.template.sidebar[-1]
    assert card.collapsed and not card.objects
    assert not [m for m in doc.models if "gv-dl-scenario" in (getattr(m, "css_classes", None) or [])]
    card.collapsed = False
    classes = {c for o in card.objects for c in o.css_classes or []}
    assert {"gv-dl-scenario", "gv-dl-features", "gv-dl-ranking", "gv-report-build", "gv-report-save"} <= classes
    n = len(card.objects)
    card.collapsed, card.collapsed = True, False      # opened again: the same controls, not a second set
    assert len(card.objects) == n
