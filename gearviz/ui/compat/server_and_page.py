"""Tornado's accept batch, and the page script's reliance on Vanilla's page and BokehJS's class names.

* :func:`apply_accept` — ``tornado.netutil._DEFAULT_BACKLOG``, the number of connections Tornado's accept handler
  takes per wake-up of the listening socket (one, so a burst spreads over the processes of ``--num-procs``);
* the page script (:mod:`gearviz.ui.page.page_shim`) — Vanilla's ``#sidebar``/``#content`` and ``closeNav()``, and
  BokehJS's ``bk-tab``/``bk-header``/``bk-active`` class names; checked in the files the server sends.
"""

from __future__ import annotations

import inspect
from pathlib import Path

_ORIGINAL: dict[str, int] = {}


def apply_accept() -> None:
    """Accept one waiting connection per wake-up of the listening socket (the processes of ``--num-procs`` share
    it; level-triggered epoll wakes them all, so the next connection goes to whichever is idle). The listen
    backlog is unchanged: ``bind_sockets`` took its default when Tornado was imported."""
    import tornado.netutil
    if "backlog" not in _ORIGINAL:
        _ORIGINAL["backlog"] = tornado.netutil._DEFAULT_BACKLOG
        tornado.netutil._DEFAULT_BACKLOG = 1


def restore_accept() -> None:
    import tornado.netutil
    if "backlog" in _ORIGINAL:
        tornado.netutil._DEFAULT_BACKLOG = _ORIGINAL.pop("backlog")


def check_accept() -> str | None:
    """Tornado's accept handler still loops ``range(_DEFAULT_BACKLOG)`` on the module global, and the listen
    backlog is not read from it at call time (its default was bound at import)."""
    import tornado.netutil as nu
    if not isinstance(getattr(nu, "_DEFAULT_BACKLOG", None), int):
        return "tornado.netutil has no integer _DEFAULT_BACKLOG"
    if "range(_DEFAULT_BACKLOG)" not in inspect.getsource(nu.add_accept_handler):
        return "add_accept_handler no longer takes its batch from _DEFAULT_BACKLOG"
    default = inspect.signature(nu.bind_sockets).parameters["backlog"].default
    if not isinstance(default, int) or default < 16:
        return "bind_sockets' listen backlog is not a bound default"
    return None


VANILLA_NEEDS = ('id="sidebar"', 'id="content"', 'id="main"', "function closeNav", 'classList.add("hidden")')
BOKEHJS_NEEDS = ("bk-tab", "bk-header", "bk-active")


def check_page_script() -> str | None:
    """Vanilla's page still has the elements and the function the script and the narrow-screen CSS use, and
    BokehJS still names its tab headers with the classes the script looks for."""
    import bokeh
    import panel.template.vanilla as vanilla

    page = (Path(vanilla.__file__).parent / "vanilla.html").read_text(encoding="utf-8")
    missing = [s for s in VANILLA_NEEDS if s not in page]
    if missing:
        return f"Vanilla's page lacks {missing}"
    js = Path(bokeh.__file__).parent / "server" / "static" / "js" / "bokeh.min.js"
    text = js.read_text(encoding="utf-8", errors="replace")
    missing = [c for c in BOKEHJS_NEEDS if f'"{c}"' not in text]
    if missing:
        return f"BokehJS lacks the classes {missing}"
    return None
