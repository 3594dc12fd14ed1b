"""The dashboard of ``app.py`` plus a box bound to ``SessionState.focus`` (what the propagation player sets), served by
tests/ui/test_lesson_views.py to drive the focus from the browser."""

import panel as pn

from gearviz.ui.page.layout import build_dashboard, serve
from gearviz.ui.session.links import session_state

pn.extension("tabulator", sizing_mode="stretch_width", notifications=True)

link = pn.state.session_args.get("s", [b""])[0].decode("utf-8", "replace") if pn.state.session_args else ""
page = build_dashboard(session_state(link or None))
page.template.main.append(pn.widgets.TextInput.from_param(page.state.param.focus, name="focus (test)",
                                                          css_classes=["gv-test-focus"]))
serve(page)
