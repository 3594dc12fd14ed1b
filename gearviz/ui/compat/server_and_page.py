"""Tornado's accept batch, the page script's reliance on Vanilla's page and BokehJS's class names, and BokehJS's
re-pull of a session after a reconnect.

* :func:`apply_accept` — ``tornado.netutil._DEFAULT_BACKLOG``, the number of connections Tornado's accept handler
  takes per wake-up of the listening socket (one, so a burst spreads over the processes of ``--num-procs``);
* the page script (:mod:`gearviz.ui.page.page_shim`) — Vanilla's ``#sidebar``/``#content`` and ``closeNav()``, and
  BokehJS's ``bk-tab``/``bk-header``/``bk-active`` class names; checked in the files the server sends;
* :data:`REPULL_JS` — after a dropped websocket BokehJS pulls the session's document again and replaces its own with
  it, but ``Document.replace_with_json`` drops the reply's binary buffers, so a document holding a column that came
  by patch (a tab built when first opened) fails to re-pull ("buffer for id … not found") and the page stops
  following the server. The script hands the buffers on, as BokehJS does for the first pull. It also gives each
  new connection a new message receiver: BokehJS keeps one for the connection object's life, so a message cut
  off by the drop (a patch of many frames) swallows the next connection's ACK ("First message was not an ACK").
  Checked in ``bokeh.min.js`` (:func:`check_repull`) and again in the page before it wraps anything.
"""

from __future__ import annotations

import functools
import inspect
import re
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


@functools.lru_cache(maxsize=1)
def _bokehjs() -> str:
    """The BokehJS bundle the server sends (``bokeh.min.js``), read once for the checks that look into it."""
    import bokeh

    return (Path(bokeh.__file__).parent / "server" / "static" / "js" / "bokeh.min.js").read_text(
        encoding="utf-8", errors="replace")


def check_page_script() -> str | None:
    """Vanilla's page still has the elements and the function the script and the narrow-screen CSS use, and
    BokehJS still names its tab headers with the classes the script looks for."""
    import panel.template.vanilla as vanilla

    page = (Path(vanilla.__file__).parent / "vanilla.html").read_text(encoding="utf-8")
    missing = [s for s in VANILLA_NEEDS if s not in page]
    if missing:
        return f"Vanilla's page lacks {missing}"
    text = _bokehjs()
    missing = [c for c in BOKEHJS_NEEDS if f'"{c}"' not in text]
    if missing:
        return f"BokehJS lacks the classes {missing}"
    return None


# The BokehJS code the re-pull script wraps, as bokeh.min.js has it (names minified): replace_with_json of one
# argument, called with one by the re-pull; _pull_doc_json returning the reply's buffers; from_json taking them.
REPULL_NEEDS = (r"replace_with_json\((\w+)\)\{\w+\.from_json\(\1\)\.destructively_move\(this\)\}",
                r"this\.session\.document\.replace_with_json\(\w+\)[,;]",
                r"_pull_doc_json\(\)\{.{0,300}?return\{doc_json:\w+\.content\.doc,buffers:\w+\.buffers\}",
                r"static from_json\(\w+,\w+,\w+=new Map\)",
                r"this\._receiver=new [\w$]+\.Receiver",
                r"async connect\(\)\{if\(this\.closed_permanently\)(?:(?!_receiver).){0,400}?new WebSocket\(")

REPULL_JS = """
(() => {
  const B = window.Bokeh;
  if (!B || typeof B.require !== 'function' || B.__gvRepull) return;
  let CC = null, Doc = null, Receiver = null;
  try { CC = B.require('client/connection').ClientConnection; Doc = B.require('document/document').Document;
        Receiver = B.require('protocol/receiver').Receiver; }
  catch (e) { return; }
  if (!CC || !Doc || !Receiver || typeof CC.prototype._pull_doc_json !== 'function'
      || typeof CC.prototype.connect !== 'function' || Doc.prototype.replace_with_json.length !== 1) return;
  B.__gvRepull = true;
  // a message cut by the drop must not swallow the next connection's first (its ACK): a new receiver per connection
  const connect = CC.prototype.connect;
  CC.prototype.connect = function (...args) { this._receiver = new Receiver(); return connect.apply(this, args); };
  const pull = CC.prototype._pull_doc_json;
  CC.prototype._pull_doc_json = async function () {
    const reply = await pull.call(this);
    if (this.session != null) this.session.document.__gvBuffers = reply.buffers;
    return reply;
  };
  const replace = Doc.prototype.replace_with_json;
  Doc.prototype.replace_with_json = function (json) {
    const buffers = this.__gvBuffers;
    delete this.__gvBuffers;
    if (buffers == null) return replace.call(this, json);
    Doc.from_json(json, undefined, buffers).destructively_move(this);
  };
})();
"""
"""Page script: the re-pull's buffers handed to ``Document.replace_with_json`` (wrapped only where it takes one
argument, i.e. BokehJS has not been fixed)."""


def check_repull() -> str | None:
    """BokehJS still re-pulls through a one-argument ``replace_with_json`` that drops the buffers its
    ``_pull_doc_json`` returns, ``Document.from_json`` still takes them (the first pull's route), and a connection
    still makes its message receiver once, in its constructor, not in ``connect()``."""

    text = _bokehjs()
    missing = [n for n in REPULL_NEEDS if not re.search(n, text)]
    if missing:
        return f"BokehJS's re-pull is not the one the script wraps (no match for {missing})"
    return None
