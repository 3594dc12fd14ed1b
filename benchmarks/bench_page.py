"""The server's cost of one dashboard page, in process (no browser, no network): what every student's page open
costs the server, and what queues when a class opens the link at once.

    python benchmarks/bench_page.py [--repeat 8] [--compat on|off|ENTRY,ENTRY…]

Each repeat builds a session's page as ``app.py`` does (``build_dashboard`` of the default scenario, its result
cached after the first), adds it to a fresh Bokeh document the way ``layout.serve`` does (one model walk) and
serialises the document as the server's PULL-DOC reply does (``Document.to_json``). Printed: the median and the
minimum of each part and of their sum (the minimum is the least disturbed by other load on a shared machine), and
the number of Bokeh models in the document. The first build (imports, the pipeline's cold caches) is not counted.

``--compat`` sets ``GEARVIZ_COMPAT`` for the run (gearviz/ui/compat, docs/internals.md): ``off`` measures the page with
Panel's and Bokeh's own behaviour throughout, a list of entries measures it with those switched off. The cost of the
guard's self-checks (run once per process) is printed too, measured again in the warmed process.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import panel as pn
from bokeh.document import Document


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=8)
    ap.add_argument("--compat", default="on", help="GEARVIZ_COMPAT for the run: on (default), off, or entries to switch off")
    args = ap.parse_args()
    os.environ["GEARVIZ_COMPAT"] = args.compat
    pn.extension("tabulator", sizing_mode="stretch_width", notifications=True)
    from gearviz.ui import compat
    from gearviz.ui.compat import one_model_walk
    from gearviz.ui.page.layout import build_dashboard
    from gearviz.ui.session.links import session_state

    parts: dict[str, list[float]] = {"build": [], "document": [], "serialise": [], "page": []}
    models = 0
    for k in range(args.repeat + 1):
        doc = Document()
        with pn.io.server.set_curdoc(doc):
            t0 = time.perf_counter()
            page = build_dashboard(session_state(None))
            t1 = time.perf_counter()
            with one_model_walk(doc):
                page.template.server_doc(doc)
            t2 = time.perf_counter()
            doc.to_json()
            t3 = time.perf_counter()
        models = len(doc.models)
        if k:
            for name, dt in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t3 - t0), strict=True):
                parts[name].append(dt)
    for name, v in parts.items():
        print(f"{name:10s} median {statistics.median(v) * 1e3:6.0f} ms   min {min(v) * 1e3:6.0f} ms")
    print(f"Bokeh models in the page's document: {models}")
    on = [e.name for e in compat.entries() if e.applied]
    print(f"GEARVIZ_COMPAT={args.compat}: entries applied: {', '.join(on) or 'none'}")
    t0 = time.perf_counter()
    for e in compat.entries():
        if e.name in on:
            e.check()
    print(f"self-checks of the applied entries (once per process, warmed): {(time.perf_counter() - t0) * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
