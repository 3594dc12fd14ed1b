"""No deprecation warning comes from gearviz's own calls while a whole page is built, every tab opened.

pyproject's ``error::PendingDeprecationWarning:gearviz`` filter only sees a warning attributed to a gearviz module;
Panel attributes some of its own (``name=`` of a widget, ``button_type=``) to its own frames. This test looks at
the call stack of every warning instead: a warning is gearviz's when the package that warns is the package gearviz
called (a Pandas warning about Bokeh's use of Pandas, inside a Panel call of ours, is not).
"""

from __future__ import annotations

import traceback
import warnings

import panel as pn
from bokeh.document import Document

from gearviz.ui.compat import one_model_walk
from gearviz.ui.page.layout import build_dashboard
from gearviz.ui.session.links import session_state


def _package(filename: str) -> str:
    path = filename.replace("\\", "/")
    return path.split("site-packages/", 1)[1].split("/", 1)[0] if "site-packages/" in path else path


def test_building_every_tab_warns_of_no_deprecation_from_a_gearviz_call():
    found: list[str] = []

    def record(message, category, filename, lineno, file=None, line=None):   # noqa: ANN001, ARG001
        if issubclass(category, (DeprecationWarning, PendingDeprecationWarning, FutureWarning)):
            stack = traceback.extract_stack()[:-1]                        # without this function
            stack = [f for f in stack if not f.filename.endswith("warnings.py")]
            ours = [k for k, f in enumerate(stack) if "/gearviz/" in f.filename.replace("\\", "/")]
            if ours and ours[-1] + 1 < len(stack):
                called, warner = stack[ours[-1] + 1], stack[-1]
                if _package(called.filename) == _package(warner.filename):
                    found.append(f"{category.__name__}: {message} (from {stack[ours[-1]].filename}:"
                                 f"{stack[ours[-1]].lineno})")

    doc = Document()
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = record
        with pn.io.server.set_curdoc(doc):
            page = build_dashboard(session_state(None))
            with one_model_walk(doc):
                page.template.server_doc(doc)
            for i in range(len(page.tabs.objects)):
                page.tabs.active = i
            doc.to_json()
    assert len(doc.models) > 300
    assert not found, "\n".join(found)
