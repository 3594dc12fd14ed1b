"""A page whose websocket came back to a server process that does not hold its session reloads itself.

With ``--num-procs N`` every process accepts connections on the same port. When a page's websocket drops (Wi-Fi, a
proxy), BokehJS reconnects with the same session id; if the new connection lands in another process, that process
builds a new session for it and BokehJS takes its document, but the page's widgets still talk about the models of
the old one, and every edit fails on the server ("can't resolve reference"). The page cannot tell the two cases
apart by the session id (the same), so each session's document carries a token of its own: after a reconnect
(BokehJS's ``client_reconnected`` document event, which Panel's own reconnect notice also uses) the page compares
the token now in its document with the one it was built with, and reloads on a difference. The link (``?s=`` and
the view keys, kept current by the page) brings the scenario and the view back; a reconnect to the same process
changes nothing.
"""

from __future__ import annotations

import secrets
from typing import Any

__all__ = ["attach_reconnect_check", "MARKER"]

MARKER = "gv-session:"
"""The prefix of the tag, on every root model of a session's document, that carries the session's token."""

_JS = """
const doc = Bokeh.documents[Bokeh.documents.length - 1];
const mine = "%s";
if (doc != null && !window.__gvReconnectCheck) {
  window.__gvReconnectCheck = true;
  doc.on_event("client_reconnected", () => {
    if (!doc.roots().some((r) => (r.tags || []).includes(mine))) window.location.reload();
  });
}
"""


def attach_reconnect_check(doc: Any) -> str:
    """Tag the roots of ``doc`` (a session's Bokeh document, its page added) with a token of the session's own and
    add the page-side check; returns the tag."""
    from bokeh.models import CustomJS

    tag = MARKER + secrets.token_hex(8)
    for root in doc.roots:
        root.tags = [*root.tags, tag]
    doc.js_on_event("document_ready", CustomJS(code=_JS % tag))
    return tag
