"""The Panel internals gearviz replaces, each with ``apply``/``restore`` (idempotent) and a self-check.

* MathJax left out of pages with Markdown (``panel.io.resources._panel_use_mathjax``);
* plain-text widget descriptions as plain tooltips (``panel.widgets.base.Widget._process_param_change``);
* this server's style sheets for a page built from its websocket (``patch_model_css``,
  ``Document._template_variables['dist_url']``) and for a model outside any document (``panel.reactive.CDN_DIST``);
* the Vanilla template without its web font (the class attribute ``_resources``).
"""

from __future__ import annotations

import html
import inspect
from functools import lru_cache
from typing import Any

import panel as pn
import panel.io.resources as _resources
from panel.io.resources import CDN_DIST, LOCAL_DIST, patch_model_css

_ORIGINAL: dict[str, Any] = {}


# --- MathJax ---------------------------------------------------------------------------------------------------
def _no_mathjax(roots: Any) -> bool:
    return False


def panel_use_mathjax() -> Any:
    """Panel's own MathJax decision (whether or not the replacement is applied)."""
    return _ORIGINAL.get("mathjax", _resources._panel_use_mathjax)


def apply_mathjax() -> None:
    if "mathjax" not in _ORIGINAL:
        _ORIGINAL["mathjax"] = _resources._panel_use_mathjax
        _resources._panel_use_mathjax = _no_mathjax


def restore_mathjax() -> None:
    if "mathjax" in _ORIGINAL:
        _resources._panel_use_mathjax = _ORIGINAL.pop("mathjax")


def _markdown_roots() -> list[Any]:
    from bokeh.document import Document
    doc = Document()
    doc.add_root(pn.pane.Markdown("no LaTeX here").get_root(doc))
    return list(doc.roots)


def check_mathjax() -> str | None:
    """Panel still decides by that function, still asks for MathJax for a Markdown pane, and the bundle without it
    differs from Panel's only by the MathJax file."""
    if "_panel_use_mathjax(roots)" not in inspect.getsource(_resources.bundle_resources):
        return "bundle_resources no longer consults _panel_use_mathjax"
    roots = _markdown_roots()
    own = panel_use_mathjax()
    if not own(roots):
        return "Panel no longer adds MathJax for a Markdown pane"
    was = _resources._panel_use_mathjax
    try:
        _resources._panel_use_mathjax = own
        theirs = [str(f) for f in _resources.bundle_resources(roots, _resources.Resources(mode="server")).js_files]
        _resources._panel_use_mathjax = _no_mathjax
        ours = [str(f) for f in _resources.bundle_resources(roots, _resources.Resources(mode="server")).js_files]
    finally:
        _resources._panel_use_mathjax = was
    if ours != [f for f in theirs if "mathjax" not in f.lower()] or ours == theirs:
        return "the bundle without MathJax differs by more than the MathJax file"
    return None


# --- plain-text tooltips ------------------------------------------------------------------------------------------
TOOLTIP_STYLE = ":host { white-space: initial; max-width: 300px; }"
"""The style sheet Panel gives a description's tooltip (kept the same)."""


@lru_cache(maxsize=512)
def _plain(text: str) -> bool:
    from panel.pane.markup import Markdown
    parser = Markdown._get_parser("markdown-it", (), Markdown.hard_line_break)
    return parser.render(text).strip() == f"<p>{html.escape(text, quote=False)}</p>"


def _wrap_process(original: Any) -> Any:
    from bokeh.models import Tooltip

    def _process_param_change(self: Any, params: dict[str, Any]) -> dict[str, Any]:
        text = params.get("description")
        if isinstance(text, str) and text and _plain(text):
            params = {**params, "description": Tooltip(content=text, position="right", stylesheets=[TOOLTIP_STYLE],
                                                        syncable=False)}
        return original(self, params)

    return _process_param_change


def apply_tooltips() -> None:
    """A widget's plain-text ``description`` becomes a Bokeh ``Tooltip`` whose content is the text itself, not an
    ``HTML`` model of markdown-it's rendering (one model less per field); a description whose rendering is more
    than its escaped text in one paragraph keeps Panel's rendering."""
    from panel.widgets.base import Widget
    if "process" not in _ORIGINAL:
        _ORIGINAL["process"] = Widget.__dict__["_process_param_change"]
        Widget._process_param_change = _wrap_process(_ORIGINAL["process"])  # type: ignore[method-assign]


def restore_tooltips() -> None:
    from panel.widgets.base import Widget
    if "process" in _ORIGINAL:
        Widget._process_param_change = _ORIGINAL.pop("process")  # type: ignore[method-assign]


def _html_text(model: Any) -> str:
    """The markup of a Bokeh ``HTML`` model (its ``html`` is a list of strings and nodes)."""
    value = model.html
    return "".join(map(str, value)) if isinstance(value, (list, tuple)) else str(value)


def _tooltip_fields(tip: Any) -> dict[str, Any]:
    return {k: v for k, v in tip.properties_with_values(include_defaults=False).items() if k != "content"}


def check_tooltips() -> str | None:
    """Panel's tooltip of a plain description is an ``HTML`` model holding ``<p>text</p>``; the replacement's holds
    the text, with every other property the same; a Markdown description keeps Panel's ``HTML``."""
    from bokeh.document import Document
    from bokeh.models import Tooltip
    from bokeh.models.dom import HTML
    from panel.widgets.base import Widget

    text = "Module m [mm], range [0.5, 20]"
    own = _ORIGINAL.get("process", Widget.__dict__["_process_param_change"])
    was = Widget.__dict__["_process_param_change"]
    tips = {}
    try:
        for key, fn in (("theirs", own), ("ours", _wrap_process(own))):
            Widget._process_param_change = fn  # type: ignore[method-assign]
            doc = Document()
            tips[key] = (pn.widgets.TextInput(label="a", description=text).get_root(doc).description,
                         pn.widgets.TextInput(label="b", description="see `x`").get_root(doc).description)
    finally:
        Widget._process_param_change = was  # type: ignore[method-assign]
    theirs, ours = tips["theirs"][0], tips["ours"][0]
    if not (isinstance(theirs, Tooltip) and isinstance(theirs.content, HTML)):
        return "Panel no longer renders a description into Tooltip(HTML)"
    if _html_text(theirs.content).strip() != f"<p>{html.escape(text, quote=False)}</p>":
        return "Panel renders a plain description differently"
    if not (isinstance(ours, Tooltip) and ours.content == text) or _tooltip_fields(ours) != _tooltip_fields(theirs):
        return "the plain tooltip differs from Panel's by more than its content"
    if not isinstance(tips["ours"][1].content, HTML):
        return "a Markdown description lost Panel's rendering"
    return None


# --- this server's style sheets -----------------------------------------------------------------------------------
def _sheet_urls(model: Any) -> list[str]:
    from bokeh.models import ImportedStyleSheet
    return [s.url for s in model.select({"type": ImportedStyleSheet})]


def own_stylesheets(doc: Any) -> None:
    """Point the page's Panel style sheets at this server (``static/extensions/panel/…``), and leave the prefix
    where Panel looks for it when it makes a model later in the session."""
    for root in doc.roots:
        patch_model_css(root, dist_url=LOCAL_DIST)
    doc._template_variables.setdefault("dist_url", LOCAL_DIST)


def check_own_stylesheets() -> str | None:
    """Panel writes CDN style sheets, ``patch_model_css`` rewrites them, and a model made later in the document
    takes the prefix left in ``_template_variables``."""
    import panel.reactive
    from bokeh.document import Document
    was = panel.reactive.CDN_DIST
    panel.reactive.CDN_DIST = _ORIGINAL.get("cdn", was)      # Panel's own fallback, whatever detached_… does
    try:
        doc = Document()
        doc.add_root(pn.Column(pn.widgets.Button(label="x"), pn.pane.Markdown("y")).get_root(doc))
        if not any(u.startswith(CDN_DIST) for r in doc.roots for u in _sheet_urls(r)):
            return "Panel no longer writes CDN style sheets"
        own_stylesheets(doc)
        if any("cdn.holoviz.org" in u for r in doc.roots for u in _sheet_urls(r)):
            return "patch_model_css left CDN style sheets"
        later = _sheet_urls(pn.pane.Markdown("later").get_root(doc))
    finally:
        panel.reactive.CDN_DIST = was
    if not later or any("cdn.holoviz.org" in u for u in later):
        return "a model made later ignores the document's dist_url"
    return None


def apply_detached() -> None:
    """A Panel model with no document (a pane on a hidden tab) gets this server's style-sheet prefix instead of
    the CDN that ``panel.reactive`` falls back to."""
    import panel.reactive
    if "cdn" not in _ORIGINAL:
        _ORIGINAL["cdn"] = panel.reactive.CDN_DIST
        panel.reactive.CDN_DIST = LOCAL_DIST


def restore_detached() -> None:
    import panel.reactive
    if "cdn" in _ORIGINAL:
        panel.reactive.CDN_DIST = _ORIGINAL.pop("cdn")


def check_detached() -> str | None:
    import panel.reactive
    if not hasattr(panel.reactive, "CDN_DIST"):
        return "panel.reactive has no CDN_DIST"
    src = inspect.getsource(panel.reactive.Reactive._get_properties)
    if "dist_url = CDN_DIST" not in src:
        return "Panel's style-sheet fallback no longer reads panel.reactive.CDN_DIST"
    was = panel.reactive.CDN_DIST
    try:
        panel.reactive.CDN_DIST = LOCAL_DIST
        md = pn.pane.Markdown("a")
        md.get_root(None)
        md.object = "b"
        after = _sheet_urls(md.get_root(None))
    finally:
        panel.reactive.CDN_DIST = was
    if not after or any("cdn.holoviz.org" in u for u in after):
        return "a detached model still gets CDN style sheets"
    return None


# --- the Vanilla template without its web font --------------------------------------------------------------------
class OfflineVanilla(pn.template.VanillaTemplate):
    """Panel's Vanilla template; without its web font (Lato from Google's font server) while the
    ``offline_vanilla`` entry is applied. The page must render offline, and a style sheet on an unreachable host
    holds the first paint; the system font is used."""


def apply_vanilla() -> None:
    OfflineVanilla._resources = {"css": {}}


def restore_vanilla() -> None:
    if "_resources" in OfflineVanilla.__dict__:
        del OfflineVanilla._resources


def check_vanilla() -> str | None:
    """Vanilla still loads a web font, the subclass resolves Vanilla's own bundled files and renders its page."""
    vanilla = pn.template.VanillaTemplate
    if not any("fonts.googleapis.com" in u for u in vanilla._resources.get("css", {}).values()):
        return "Vanilla no longer loads a web font"

    class Probe(pn.template.VanillaTemplate):
        _resources = {"css": {}}

    theirs = vanilla().resolve_resources(cdn=False)
    ours = Probe().resolve_resources(cdn=False)
    if ours["css"] != {k: u for k, u in theirs["css"].items() if "googleapis" not in u}:
        return "the template's style sheets differ by more than the web font"
    if ours["js"] != theirs["js"] or ours["js_modules"] != theirs["js_modules"]:
        return "the template's scripts differ"
    if not any("bundled/vanillatemplate/" in u for u in ours["css"].values()):
        return "Vanilla's bundled style sheet is not found through the subclass"
    if Probe(title="t")._template != vanilla._template:
        return "the subclass renders another page"
    return None
