"""A dashboard page as JSON, built the way a served session builds it, and its canonical form for comparisons
(tests/ui/test_compat_registry.py, benchmarks)."""

from __future__ import annotations

import html
import json
import re
from typing import Any

import panel as pn
from bokeh.document import Document
from panel.io.resources import CDN_DIST, LOCAL_DIST

from gearviz.ui import compat
from gearviz.ui.compat.server_and_page import REPULL_JS
from gearviz.ui.page import layout
from gearviz.ui.page.page_shim import PAGE_JS, attach_page_script
from gearviz.ui.session import links

_ID = re.compile(r"\bp\d{3,}\b")                           # Bokeh model ids
_NAME = re.compile(r"\b([A-Z][A-Za-z]*)\d{5}\b")          # Panel object names (a per-class counter)
_PYID = re.compile(r"\b([a-z]+)-\d{9,}\b")                # Panel's names made of id(obj)
_UUID = re.compile(r"\b[0-9a-f]{32}\b")
_VERSIONED = re.compile(r"(\.css)\?v=[0-9][\w.]*")      # the version query Panel adds to some sheets
_TIME = re.compile(r"updated in \d+ ms")                  # the status line's timing


def page_document() -> Document:
    """A session's page in a Document, as ``layout.serve`` makes it (one model walk, this server's style
    sheets, the page script)."""
    doc = Document()
    with pn.io.server.set_curdoc(doc):
        page = layout.build_dashboard(links.session_state(None))
        with compat.one_model_walk(doc):
            page.template.server_doc(doc)
            compat.serve_own_stylesheets(doc)
            attach_page_script(doc)
    return doc


def page_json() -> dict[str, Any]:
    return page_document().to_json(deferred=False)


def _plain_tooltips(o: Any) -> Any:
    """Panel's tooltip of a plain-text description (an ``HTML`` model of ``<p>text</p>``) written as the text."""
    if isinstance(o, dict):
        if o.get("name") == "Tooltip" and isinstance(o.get("attributes", {}).get("content"), dict):
            content = o["attributes"]["content"]
            markup = "".join(content.get("attributes", {}).get("html", []))
            m = re.fullmatch(r"<p>(.*)</p>\n?", markup, re.S)
            if content.get("name") in ("HTML", "bokeh.models.dom.HTML") and m and "<" not in m.group(1):
                return {**o, "attributes": {**o["attributes"], "content": html.unescape(m.group(1))}}
        return {k: _plain_tooltips(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain_tooltips(v) for v in o]
    return o


#: The page script as attached with ``page_script``, ``repull_buffers`` or both on.
PAGE_SCRIPTS = (PAGE_JS, REPULL_JS, REPULL_JS + PAGE_JS)


def _without_page_script(o: dict[str, Any]) -> dict[str, Any]:
    out = dict(o)
    cb = out.get("callbacks")
    if cb and all(n == "document_ready" and all(c.get("attributes", {}).get("code") in PAGE_SCRIPTS for c in cs)
                  for n, cs in cb["entries"]):
        del out["callbacks"]
    return out


def canonical(doc_json: dict[str, Any], *, tooltips_as_text: bool = False, cdn_as_local: bool = False,
              drop_page_script: bool = False) -> str:
    """``doc_json`` with its ids numbered by first appearance (keys sorted) and the per-process names, uuids and
    timings blanked; optionally with the documented differences of three entries written away: Panel's
    plain-description tooltips as their text, CDN style sheets as this server's, the page script (and the
    re-pull's) left out."""
    if drop_page_script:
        doc_json = _without_page_script(doc_json)
    if tooltips_as_text:
        doc_json = _plain_tooltips(doc_json)
    ids: dict[str, str] = {}

    def s(x: str) -> str:
        if cdn_as_local:                                   # what Panel's HTML render would write
            x = _VERSIONED.sub(r"\1", x.replace(CDN_DIST, LOCAL_DIST))
        x = _ID.sub(lambda m: ids.setdefault(m.group(0), f"m{len(ids)}"), x)
        x = _NAME.sub(r"\1#", x)
        x = _PYID.sub(r"\1-#", x)
        x = _UUID.sub("uuid", x)
        return _TIME.sub("updated in # ms", x)

    def walk(o: Any) -> Any:
        if isinstance(o, dict):
            return {s(k): walk(o[k]) for k in sorted(o)}
        if isinstance(o, (list, tuple)):
            return [walk(v) for v in o]
        return s(o) if isinstance(o, str) else o

    return json.dumps(walk(doc_json), sort_keys=True, indent=0)


def first_difference(a: str, b: str, context: int = 3) -> str:
    import difflib
    lines = list(difflib.unified_diff(a.splitlines(), b.splitlines(), n=context, lineterm=""))
    return "\n".join(lines[:40])
