"""The small page the self-checks compare on: a few Panel widgets and panes and a Bokeh figure in a Document.

Small enough to cost a few tens of milliseconds at startup, but with what the dashboard's pages hold: widgets
with plain-text and Markdown descriptions, Markdown panes, a tab layout, a figure with a data source, a tool and a
legend.
"""

from __future__ import annotations

import json
from typing import Any


def probe_panel() -> Any:
    import panel as pn
    from bokeh.models import ColumnDataSource, HoverTool
    from bokeh.plotting import figure

    src = ColumnDataSource({"x": [0.0, 1.0, 2.0], "y": [1.0, 0.5, 2.0]}, name="probe:source")
    fig = figure(height=160, title="probe", tools="pan,reset")
    fig.line("x", "y", source=src, legend_label="y")
    fig.add_tools(HoverTool(tooltips=[("y", "@y")]))
    return pn.Column(
        pn.widgets.TextInput(label="m", description="Module m [mm], range [0.5, 20]"),
        pn.widgets.FloatInput(label="b", value=1.0, description="Face width, see `gearviz reproduce`"),
        pn.widgets.Button(label="run"),
        pn.pane.Markdown("**probe** text"),
        pn.Tabs(("one", pn.pane.Bokeh(fig)), ("two", pn.pane.Markdown("second")), dynamic=True),
    )


def probe_document(fresh: bool = False) -> Any:
    """A Document holding :func:`probe_panel` as its root: one per process, shared by the self-checks (which
    leave it as they found it), or a new one."""
    global _SHARED
    if fresh or _SHARED is None:
        from bokeh.document import Document

        doc = Document()
        doc.add_root(probe_panel().get_root(doc))
        if fresh:
            return doc
        _SHARED = doc
    return _SHARED


_SHARED: Any = None


def document_json(doc: Any) -> str:
    """The document as the server sends it (``Document.to_json``), as a canonical string."""
    return json.dumps(doc.to_json(deferred=False), sort_keys=True, default=str)
