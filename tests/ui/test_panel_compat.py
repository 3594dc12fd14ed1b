"""The Panel internals gearviz leans on (gearviz/ui/_panel_compat.py) still behave as it assumes."""

from __future__ import annotations

import panel as pn
from bokeh.document import Document
from bokeh.models import ImportedStyleSheet

from gearviz.ui._panel_compat import accept_one_connection_per_wakeup, cdn_prefix, serve_own_stylesheets


def test_style_sheets_are_rewritten_from_the_cdn_to_this_server():
    doc = Document()
    col = pn.Column(pn.widgets.Button(label="x"), pn.pane.Markdown("y"))
    doc.add_root(col.get_root(doc))
    sheets = [s for r in doc.roots for s in r.select({"type": ImportedStyleSheet})]
    assert sheets and any(s.url.startswith(cdn_prefix()) for s in sheets), "Panel no longer writes CDN URLs"
    serve_own_stylesheets(doc)
    urls = [s.url for r in doc.roots for s in r.select({"type": ImportedStyleSheet})]
    assert urls and not any("cdn.holoviz.org" in u for u in urls), urls
    assert all(u.startswith("static/extensions/panel/") for u in urls if "panel" in u), urls


def test_tornado_reads_its_accept_batch_size_from_the_module_global():
    import inspect

    import tornado.netutil

    src = inspect.getsource(tornado.netutil.add_accept_handler)
    assert "range(_DEFAULT_BACKLOG)" in src, "Tornado changed how many connections it accepts per wake-up"
    old = tornado.netutil._DEFAULT_BACKLOG
    try:
        accept_one_connection_per_wakeup()
        assert tornado.netutil._DEFAULT_BACKLOG == 1
    finally:
        tornado.netutil._DEFAULT_BACKLOG = old
