"""Warm one server process before its first student: ``panel serve app.py --setup gearviz/ui/warm.py``.

Panel runs a ``--setup`` file once in every server process (after the fork of ``--num-procs``, where ``--warm``
cannot run the app on Python < 3.12). Importing the dashboard and computing the default scenario here means the first
page of each process costs what every later page costs.
"""

import os

from gearviz.pipeline import shared_pipeline
from gearviz.scenario import Scenario
from gearviz.ui.page import layout  # noqa: F401 - imports Panel, Bokeh and every dashboard module once
from gearviz.ui.session import links

shared_pipeline().run(Scenario())


def _build_one_page() -> None:
    """Build and serialise one throw-away page: the first page of a process costs ≈ 0.4 s more than later ones
    (Panel's and Bokeh's first uses: templates, style sheets, property defaults;
    docs/benchmarks.md#the-classroom-command-each-lever)."""
    from bokeh.document import Document
    from panel.io.state import set_curdoc

    from gearviz.ui.compat import one_model_walk

    doc = Document()
    with set_curdoc(doc):
        page = layout.build_dashboard(links.session_state())
        with one_model_walk(doc):
            page.template.server_doc(doc)
    doc.to_json()


_build_one_page()

# a burst of arrivals spread over the processes of --num-procs (Tornado's accept batch: gearviz/ui/compat, guarded)
from gearviz.ui.compat import accept_one_connection_per_wakeup  # noqa: E402

accept_one_connection_per_wakeup()

# Bokeh re-validates every document it sends (a development check of model references): ≈ 10 % of a page's cost on
# the server (docs/benchmarks.md#the-classroom-command-each-lever). gearviz's documents are built by Panel; a user
# can still set BOKEH_VALIDATE_DOC=true.
os.environ.setdefault("BOKEH_VALIDATE_DOC", "false")

