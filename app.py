"""gearviz dashboard: ``panel serve app.py --address 127.0.0.1``. Only assembles the ui components."""

import logging

import panel as pn

from gearviz.ui.layout import build_dashboard, serve, session_state

# reconnect: a dropped websocket (Wi-Fi, a proxy) re-attaches to the session instead of freezing the page; when that
# fails the page offers a reload, and the URL (?s=) brings the scenario back
pn.extension("tabulator", sizing_mode="stretch_width", notifications=True, reconnect=True)

try:
    link = pn.state.session_args.get("s", [b""])[0].decode("utf-8", "replace") if pn.state.session_args else ""
    serve(build_dashboard(session_state(link or None)))
except Exception as e:  # noqa: BLE001 - a message, never a traceback, on the page
    logging.getLogger("gearviz.ui").exception("dashboard failed to build")
    pn.pane.Alert(f"The dashboard could not be built ({type(e).__name__}); see the server log.", alert_type="danger").servable()
