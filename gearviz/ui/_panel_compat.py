"""Every use of a Panel or Bokeh internal, with the reason, in one place (tests/ui/test_panel_compat.py fails
loudly when Panel changes them)."""

from __future__ import annotations

from typing import Any

from panel.io.resources import CDN_DIST, LOCAL_DIST, patch_model_css

__all__ = ["serve_own_stylesheets", "accept_one_connection_per_wakeup"]


def serve_own_stylesheets(doc: Any) -> None:
    """Point the page's Panel style sheets at this server (``static/extensions/panel/…``), not Panel's CDN.

    Panel writes them as CDN URLs and rewrites them only while rendering the HTML of a page request
    (``panel.io.server.server_html_page_for_session``). With ``--num-procs`` the websocket of a page may reach another
    process than its HTML request did; that process builds the session from the websocket alone, and its style
    sheets would stay on cdn.holoviz.org, which an offline classroom cannot reach. Rewriting them here, when the
    page is built, is what the HTML render would do (and it still may, harmlessly, afterwards).
    """
    for root in doc.roots:
        patch_model_css(root, dist_url=LOCAL_DIST)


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
