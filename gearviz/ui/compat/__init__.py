"""Every use of a Panel, Bokeh, Tornado or BokehJS internal, registered and guarded (docs/internals.md).

:mod:`gearviz.ui.compat.registry` holds the entries and the guard; this module registers them. The dashboard
calls :func:`apply_page_entries` once (``gearviz/ui/page/layout.py``), the ``--setup`` file applies the server entry
(``gearviz/ui/warm.py``), and the per-page helpers below consult their entry. ``GEARVIZ_COMPAT=off`` keeps every
upstream behaviour; ``GEARVIZ_COMPAT=serialise_skip_defaults,plain_tooltips`` switches those two off.

Not in the registry because they are public: ``Document.models.freeze()`` (:func:`one_model_walk`) and Bokeh's
``BOKEH_VALIDATE_DOC`` setting.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import Any

from . import bokeh_defaults as _bk
from . import panel_patches as _pn
from . import server_and_page as _srv
from .panel_patches import OfflineVanilla
from .registry import Entry, apply, apply_all, entries, entry, is_on, register, restore, restore_all, status

__all__ = ["OfflineVanilla", "one_model_walk", "serve_own_stylesheets", "local_styles_for_detached_models",
           "accept_one_connection_per_wakeup", "apply_page_entries", "page_script_allowed", "repull_buffers_allowed",
           "PAGE_ENTRIES",
           "SERVER_ENTRIES", "Entry", "apply", "apply_all", "entries", "entry", "is_on", "restore", "restore_all",
           "status"]

PANEL = {"panel": "1.9"}
BOKEH = {"bokeh": "3.9"}

register(Entry(
    name="serialise_skip_defaults",
    touches="bokeh.core.has_props.HasProps.query_properties_with_values (method replaced)",
    replaces="Bokeh's serialiser reading (computing, validating) every property default before dropping it",
    why="65-75 % of serialising a dashboard page was computing defaults that are then left out",
    buys="Document.to_json of a page 250-400 ms -> 60-100 ms",
    verified=BOKEH, upstream="bokeh/bokeh#12565 (why every property is read: unset required properties)",
    check=_bk.check_serialise, apply=_bk.apply_serialise, restore=_bk.restore_serialise))
register(Entry(
    name="walk_skip_defaults",
    touches="bokeh.model.util.visit_immediate_value_references (module function replaced)",
    replaces="the model-graph walk reading every unset reference property's default",
    why="a quarter of adding a page to its document, and of every patch with new models",
    buys="adding a page to its document 520-570 ms -> 400-430 ms",
    verified=BOKEH, upstream="none found",
    check=_bk.check_walk, apply=_bk.apply_walk, restore=_bk.restore_walk))
register(Entry(
    name="no_mathjax",
    touches="panel.io.resources._panel_use_mathjax (module function replaced)",
    replaces="Panel shipping MathJax with every page that holds a Markdown (HTML) pane",
    why="the dashboard's texts hold no LaTeX; the bundle is 1.8 MB of JavaScript",
    buys="about 0.17-0.2 s of the first render in the browser",
    verified=PANEL, upstream="holoviz/panel#8424 (added the decision), holoviz/panel#8179 (late MathJax, open)",
    check=_pn.check_mathjax, apply=_pn.apply_mathjax, restore=_pn.restore_mathjax))
register(Entry(
    name="plain_tooltips",
    touches="panel.widgets.base.Widget._process_param_change (method wrapped), Markdown._get_parser",
    replaces="markdown-it's HTML model inside every (?) tooltip of a plain-text widget description",
    why="one Bokeh model per field less to build, serialise and walk",
    buys="about 2.5 ms a widget; with the measured overlay change 552 -> 511 models on the first page",
    verified=PANEL, upstream="none found (public route: pass description=bokeh.models.Tooltip(...) per widget)",
    check=_pn.check_tooltips, apply=_pn.apply_tooltips, restore=_pn.restore_tooltips))
register(Entry(
    name="own_stylesheets",
    touches="panel.io.resources.patch_model_css, Document._template_variables['dist_url']",
    replaces="Panel's CDN style-sheet URLs in a session built from its websocket alone (--num-procs)",
    why="an offline classroom cannot reach cdn.holoviz.org; the HTML render rewrites them only in its process",
    buys="styled pages offline with --num-procs (correctness, not time)",
    verified=PANEL, upstream="holoviz/panel#7073 (stylings missing offline, open)",
    check=_pn.check_own_stylesheets))
register(Entry(
    name="detached_stylesheets",
    touches="panel.reactive.CDN_DIST (module global)",
    replaces="the CDN fallback of a Panel model outside any document (a pane on a hidden tab)",
    why="the browser fetched those style sheets from cdn.holoviz.org when the tab came back",
    buys="no off-loopback request from the ranking tab (correctness, not time)",
    verified=PANEL, upstream="holoviz/panel#7073 (stylings missing offline, open)",
    check=_pn.check_detached, apply=_pn.apply_detached, restore=_pn.restore_detached))
register(Entry(
    name="offline_vanilla",
    touches="panel.template.VanillaTemplate._resources (class attribute, overridden in a subclass)",
    replaces="Vanilla's Lato web font from fonts.googleapis.com",
    why="a style sheet on an unreachable host holds the first paint of an offline page",
    buys="no request off the server; the page does not wait for the font host",
    verified=PANEL, upstream="none found",
    check=_pn.check_vanilla, apply=_pn.apply_vanilla, restore=_pn.restore_vanilla))
register(Entry(
    name="page_script",
    touches="Vanilla's #sidebar/#content/#main and closeNav(); BokehJS classes bk-tab, bk-header, bk-active",
    replaces="nothing upstream: keyboard tab headers, Ctrl+Z/Ctrl+Shift+Z, a collapsed sidebar on narrow screens",
    why="accessibility and narrow screens (gearviz/ui/page/page_shim.py)",
    buys="keyboard use of the tabs; the main area keeps the whole width under 860 px",
    verified={**PANEL, **BOKEH}, upstream="none found",
    check=_srv.check_page_script))
register(Entry(
    name="repull_buffers",
    touches="BokehJS ClientConnection._pull_doc_json, Document.replace_with_json (prototype methods wrapped in the page)",
    replaces="BokehJS re-pulling a session's document after a reconnect without the reply's binary buffers",
    why="a page holding column data that came by patch (a tab opened, the first tab's lower sections) failed its "
        "re-pull ('buffer for id ... not found') and stopped following the server",
    buys="reconnects of every page; the first page sent without the first tab's lower sections (357 -> 209 models)",
    verified=BOKEH, upstream="bokeh/bokeh#15347 (fixed by bokeh/bokeh#15348, after 3.9.2)",
    check=_srv.check_repull))
register(Entry(
    name="accept_one_per_wakeup",
    touches="tornado.netutil._DEFAULT_BACKLOG (module global, read by add_accept_handler)",
    replaces="Tornado accepting up to 128 waiting connections per wake-up of the shared listening socket",
    why="with --num-procs the first process awake took a whole burst of arrivals",
    buys="20 pages opened at once: documents 14.6 s -> 8.0 s p50; CPU 1.4/23.3 s -> 12.7/11.5 s per process",
    verified={"tornado": "6.6"},
    upstream="tornadoweb/tornado#3062 (configurable accept batch, open; the maintainer would hard-code it)",
    check=_srv.check_accept, apply=_srv.apply_accept, restore=_srv.restore_accept))

PAGE_ENTRIES = ("serialise_skip_defaults", "walk_skip_defaults", "no_mathjax", "plain_tooltips", "own_stylesheets",
                "detached_stylesheets", "offline_vanilla", "page_script", "repull_buffers")
"""Applied when the dashboard module is imported."""
SERVER_ENTRIES = ("accept_one_per_wakeup",)
"""Applied by the ``--setup`` file of a classroom server."""


def apply_page_entries() -> dict[str, bool]:
    return apply_all(PAGE_ENTRIES)


def one_model_walk(doc: Any) -> AbstractContextManager[None]:
    """A context in which Bokeh recomputes ``doc``'s model graph once, at its end (Bokeh's public
    ``doc.models.freeze()``): without it Bokeh walks the whole document again for each root the template adds,
    about 0.6 s a session."""
    return doc.models.freeze()


def serve_own_stylesheets(doc: Any) -> None:
    """This server's style sheets for ``doc``'s Panel models, if the ``own_stylesheets`` entry is applied."""
    if entry("own_stylesheets").applied:
        _pn.own_stylesheets(doc)


def local_styles_for_detached_models() -> None:
    """This server's style-sheet prefix for Panel models outside any document (``detached_stylesheets``)."""
    apply("detached_stylesheets")


def page_script_allowed() -> bool:
    return entry("page_script").applied


def repull_buffers_allowed() -> bool:
    """Whether the page may wrap BokehJS's re-pull (``repull_buffers``), so that parts of the page may come by patch
    after the first page without breaking a reconnect."""
    return entry("repull_buffers").applied


def accept_one_connection_per_wakeup() -> None:
    """One accepted connection per wake-up (``accept_one_per_wakeup``), if the guard allows it."""
    apply("accept_one_per_wakeup")
