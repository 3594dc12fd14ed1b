"""gearviz dashboard: ``panel serve app.py --address 127.0.0.1``. Only assembles the ui components."""

import logging

import panel as pn

from gearviz.ui.page.layout import build_dashboard, serve
from gearviz.ui.session.links import session_state
from gearviz.ui.session.url_state import link_args

# reconnect: a dropped websocket (Wi-Fi, a proxy) re-attaches to the session instead of freezing the page; when that
# fails the page offers a reload, and the URL (?s=) brings the scenario back
pn.extension("tabulator", sizing_mode="stretch_width", notifications=True, reconnect=True)

try:
    args = link_args()          # ?s= the scenario; tab, signal, cond, tooth, h, unit, focus: the view
    serve(build_dashboard(session_state(args.get("s") or None), view=args))
except Exception as e:  # noqa: BLE001 - a message, never a traceback, on the page
    logging.getLogger("gearviz.ui").exception("dashboard failed to build")
    pn.pane.Alert(f"The dashboard could not be built ({type(e).__name__}); see the server log.", alert_type="danger").servable()
