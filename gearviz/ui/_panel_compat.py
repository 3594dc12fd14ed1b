"""Every use of a Panel or Bokeh internal, with the reason, in one place (tests/ui/test_panel_compat.py fails
loudly when Panel changes them).

* :class:`OfflineVanilla` — the Vanilla template without its web font (a class attribute);
* :func:`leave_out_mathjax` — no MathJax bundle with pages that hold Markdown (a module function replaced);
* :func:`one_model_walk` — one model-graph walk for all of a page's roots (``Document.models.freeze``);
* :func:`serve_own_stylesheets` — Panel's style sheets from this server, not its CDN (``patch_model_css``);
* :func:`accept_one_connection_per_wakeup` — Tornado's accept batch (a module global);
* :func:`plain_text_tooltips` — a widget's ``description`` as a plain-text tooltip (a method wrapped);
* :func:`serialise_without_reading_defaults` — Bokeh's serialiser no longer computes the default values it leaves
  out (a method replaced, same output);
* :func:`walk_models_without_reading_defaults` — Bokeh's model-graph walk no longer computes defaults that hold no
  model (a module function replaced, same models).

gearviz keeps its own objects beside Panel's, never as attributes set on them: a session's page and its
components are a :class:`gearviz.ui.layout.Dashboard`.
"""

from __future__ import annotations

import functools
from contextlib import AbstractContextManager
from typing import Any

import panel as pn
import panel.io.resources as _pn_resources
from panel.io.resources import CDN_DIST, LOCAL_DIST, patch_model_css

__all__ = ["OfflineVanilla", "leave_out_mathjax", "PANEL_USE_MATHJAX", "one_model_walk", "serve_own_stylesheets",
           "accept_one_connection_per_wakeup", "local_styles_for_detached_models", "plain_text_tooltips",
           "serialise_without_reading_defaults", "BOKEH_QUERY_PROPERTIES", "walk_models_without_reading_defaults",
           "BOKEH_VISIT_REFERENCES"]


class OfflineVanilla(pn.template.VanillaTemplate):
    """Panel's Vanilla template without its web font (Lato from Google's font server).

    The page must render offline, and a style sheet on an unreachable host holds the page's first paint; the
    system font is used. The Panel internal: a template's external files are its class attribute ``_resources``
    (emptied here). Its bundled files (``bundled/vanillatemplate/…``) are found through the class's bases, so the
    subclass needs no other trick (it used to take Vanilla's ``__name__``; Panel 1.9 resolves the same files
    without it, which the test checks).
    """

    _resources = {"css": {}}


def _no_mathjax(roots: Any) -> bool:
    return False


#: Panel's own decision, kept for the test that it still asks for MathJax (tests/ui/test_panel_compat.py).
PANEL_USE_MATHJAX = _pn_resources._panel_use_mathjax


def leave_out_mathjax() -> None:
    """Stop Panel from shipping MathJax with every page that holds a Markdown (HTML) pane.

    Panel adds MathJax (1.8 MB of JavaScript, a part of the first render: docs/notes.md) whenever a page holds one
    of its HTML models, in case it contains LaTeX (``panel.io.resources._panel_use_mathjax``, consulted by
    ``bundle_resources``). The dashboard's texts hold none. A page that loads the ``mathjax`` extension
    explicitly still gets it.
    """
    _pn_resources._panel_use_mathjax = _no_mathjax


def one_model_walk(doc: Any) -> AbstractContextManager[None]:
    """A context in which Bokeh recomputes ``doc``'s model graph once, at its end (``doc.models.freeze()``).

    Without it Bokeh walks the whole document again for each root the template adds (its cost per session:
    docs/notes.md). ``Document.models.freeze`` is public in Bokeh, but Panel's ``servable`` adding several roots
    is what makes it pay here.
    """
    return doc.models.freeze()


def serve_own_stylesheets(doc: Any) -> None:
    """Point the page's Panel style sheets at this server (``static/extensions/panel/…``), not Panel's CDN.

    Panel writes them as CDN URLs and rewrites them only while rendering the HTML of a page request
    (``panel.io.server.server_html_page_for_session``). With ``--num-procs`` the websocket of a page may reach another
    process than its HTML request did; that process builds the session from the websocket alone, and its style
    sheets would stay on cdn.holoviz.org, which an offline classroom cannot reach. Rewriting them here, when the
    page is built, is what the HTML render would do (and it still may, harmlessly, afterwards); the same prefix is
    left where Panel looks for it when it makes a model later in the session.
    """
    for root in doc.roots:
        patch_model_css(root, dist_url=LOCAL_DIST)
    # models made later in the session (a card opened, a loading spinner, a new figure) take their style sheets'
    # prefix from here (panel.reactive: doc._template_variables['dist_url'], else the CDN)
    doc._template_variables.setdefault("dist_url", LOCAL_DIST)


def cdn_prefix() -> str:
    """Panel's CDN prefix (for the test that the rewrite above still applies)."""
    return CDN_DIST


def accept_one_connection_per_wakeup() -> None:
    """Make this server process accept one waiting connection each time its listening socket wakes it.

    The processes of ``panel serve --num-procs`` share one listening socket, and Tornado's accept handler takes up
    to ``tornado.netutil._DEFAULT_BACKLOG`` (128) waiting connections per wake-up: the first process awake took a
    whole burst of arrivals (20 students in the same second: 23 s of CPU in one process, 1 s in the other;
    docs/notes.md). Taking one leaves the next to whichever process is idle (level-triggered epoll wakes them all).
    The listen backlog itself was set when the socket was bound and is unchanged.
    """
    import tornado.netutil

    tornado.netutil._DEFAULT_BACKLOG = 1


def local_styles_for_detached_models() -> None:
    """Give a Panel model that has no document this server's style-sheet prefix instead of Panel's CDN.

    ``panel.reactive`` takes the prefix from the model's document (``doc._template_variables['dist_url']``) and falls
    back to the CDN when there is none. A pane on a tab that is not shown (``Tabs(dynamic=True)``) keeps a model
    outside the document; updating it (a new result rewrites the ranking view's Markdown) gave it CDN style sheets,
    which the browser fetched from cdn.holoviz.org when the tab came back (found by the browser test that refuses
    every off-loopback request). In a served dashboard the fallback is this server's own files.
    """
    import panel.reactive

    panel.reactive.CDN_DIST = LOCAL_DIST


#: The tooltip Panel makes of a widget's ``description``, but with the text itself as its content.
TOOLTIP_STYLE = ":host { white-space: initial; max-width: 300px; }"


def plain_text_tooltips() -> None:
    """Make the (?) tooltip of a widget whose ``description`` is plain text hold that text, not an HTML model.

    Panel renders every ``description`` through markdown-it into a Bokeh ``HTML`` model inside a ``Tooltip``
    (``panel.widgets.base.Widget._process_param_change``, the internal wrapped here): one more Bokeh model per
    field, built, serialised and walked with every page (≈ 2.5 ms a widget; the dashboard's first page holds some
    twenty). A Bokeh ``Tooltip`` takes a plain string as its content, which the browser shows the same way. A
    description whose rendering is more than its escaped text in one paragraph (backticks, emphasis, links, HTML)
    keeps Panel's rendering.
    """
    import html
    from functools import lru_cache

    from bokeh.models import Tooltip
    from panel.pane.markup import Markdown
    from panel.widgets.base import Widget

    @lru_cache(maxsize=512)
    def plain(text: str) -> bool:
        parser = Markdown._get_parser("markdown-it", (), Markdown.hard_line_break)
        return parser.render(text).strip() == f"<p>{html.escape(text, quote=False)}</p>"

    original = Widget._process_param_change
    if getattr(original, "_gearviz_plain", False):
        return

    def process(self: Any, params: dict[str, Any]) -> dict[str, Any]:
        text = params.get("description")
        if isinstance(text, str) and text and plain(text):
            params = {**params, "description": Tooltip(content=text, position="right", stylesheets=[TOOLTIP_STYLE],
                                                        syncable=False)}
        return original(self, params)

    process._gearviz_plain = True  # type: ignore[attr-defined]
    Widget._process_param_change = process  # type: ignore[method-assign]


#: Bokeh's own ``HasProps.query_properties_with_values`` (for the test that the replacement returns what it returns).
BOKEH_QUERY_PROPERTIES = None


def serialise_without_reading_defaults() -> None:
    """Stop Bokeh from computing, for every model it serialises, the default of every property it then leaves out.

    Serialising a model asks ``HasProps.query_properties_with_values(..., include_defaults=False)`` for the values to
    send: the properties set on the model, its mutable ("unstable") defaults and its theme's values. Bokeh 3 reads
    *every* property first (computing and validating each default) and only then drops those not selected (its
    own "TODO": it reads them to learn whether a required property is unset). That was 65–75 % of serialising a
    dashboard page (docs/notes.md, "Round 3, fourth session"). The replacement skips a property that is not selected
    and has a default, before reading it; a property without a default is read as before, so an unset required
    property still raises. Every other call (``include_defaults=True``) is Bokeh's own. Same result for every
    model (tested against Bokeh's function on every model of a page).
    """
    global BOKEH_QUERY_PROPERTIES
    from bokeh.core.has_props import HasProps
    from bokeh.core.property.descriptors import UnsetValueError
    from bokeh.core.property.singletons import Undefined
    from bokeh.core.property.wrappers import PropertyValueContainer

    original = HasProps.query_properties_with_values
    if getattr(original, "_gearviz_skip_defaults", False):
        return
    BOKEH_QUERY_PROPERTIES = original

    def query_properties_with_values(self: Any, query: Any, *, include_defaults: bool = True,
                                     include_undefined: bool = False) -> dict[str, Any]:
        if include_defaults:
            return original(self, query, include_defaults=True, include_undefined=include_undefined)
        themed = self.themed_values()
        themed_keys = set(themed) if themed is not None else set()
        selected = set(self._property_values) | set(self._unstable_default_values) | themed_keys
        result: dict[str, Any] = {}
        for key in self.properties(_with_props=True):
            descriptor = self.lookup(key)
            if not query(descriptor):
                continue
            if key not in selected and descriptor.property._default is not Undefined:
                continue                      # a default Bokeh would compute and then leave out
            try:
                value = descriptor.get_value(self)
            except UnsetValueError:
                if not include_undefined:
                    raise
                value = Undefined
            else:
                if key not in selected:
                    continue
                if (key not in themed_keys and isinstance(value, PropertyValueContainer)
                        and key in self._unstable_default_values):
                    continue                  # an unmodified mutable default
            result[key] = value
        return result

    query_properties_with_values._gearviz_skip_defaults = True  # type: ignore[attr-defined]
    HasProps.query_properties_with_values = query_properties_with_values  # type: ignore[method-assign]


#: Bokeh's own ``bokeh.model.util.visit_immediate_value_references`` (for the test that the walk finds the same models).
BOKEH_VISIT_REFERENCES = None


def _holds_a_model(value: Any) -> bool:
    from bokeh.core.has_props import HasProps
    if isinstance(value, HasProps):
        return True
    if isinstance(value, (list, tuple, set, frozenset)):
        return any(_holds_a_model(v) for v in value)
    if isinstance(value, dict):
        return any(_holds_a_model(k) or _holds_a_model(v) for k, v in value.items())
    return False


def walk_models_without_reading_defaults() -> None:
    """Stop Bokeh's model-graph walk from computing the defaults of properties that are not set and hold no model.

    To find the models of a document (every root added, every patch with new models), Bokeh visits each model's
    properties that may refer to models (``bokeh.model.util.visit_immediate_value_references``) by reading them:
    an unset one computes and validates its default (``None``, an empty tuple, a number) each time. That was a
    quarter of adding a page to its document (docs/notes.md, "Round 3, fourth session"). The replacement reads the
    values the model holds (set values and its mutable defaults) and skips an unset property whose default is
    immutable and holds no model — per class, decided once. A model with theme values is walked by Bokeh's own
    function. Same models found (tested against Bokeh's walk on a page with every tab built).
    """
    global BOKEH_VISIT_REFERENCES

    from bokeh.core.has_props import HasProps
    from bokeh.model import util

    original = util.visit_immediate_value_references
    if getattr(original, "_gearviz_skip_defaults", False):
        return
    BOKEH_VISIT_REFERENCES = original
    visit_value = util.visit_value_and_its_immediate_references

    @functools.cache
    def must_read(cls: type) -> frozenset[str]:
        """The reference properties of ``cls`` whose unset value may hold a model (read as Bokeh does)."""
        out = set()
        for name, prop in cls.properties_with_refs().items():
            if prop._may_have_unstable_default() or _holds_a_model(prop._default):
                out.add(name)
        return frozenset(out)

    def visit_immediate_value_references(value: Any, visitor: Any) -> None:
        if not isinstance(value, HasProps) or value.themed_values() is not None:
            original(value, visitor)
            return
        held, unstable, read = value._property_values, value._unstable_default_values, must_read(type(value))
        for attr in value.properties_with_refs():
            if attr in held:
                visit_value(held[attr], visitor)
            elif attr in unstable:
                visit_value(unstable[attr], visitor)
            elif attr in read:
                visit_value(getattr(value, attr), visitor)

    visit_immediate_value_references._gearviz_skip_defaults = True  # type: ignore[attr-defined]
    util.visit_immediate_value_references = visit_immediate_value_references
