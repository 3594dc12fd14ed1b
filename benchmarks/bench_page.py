"""The server's cost of one dashboard page, in process (no browser, no network): what every student's page open
costs the server, and what queues when a class opens the link at once.

    python benchmarks/bench_page.py [--repeat 8]

Each repeat builds a session's page as ``app.py`` does (``build_dashboard`` of the default scenario, its result
cached after the first), adds it to a fresh Bokeh document the way ``layout.serve`` does (one model walk) and
serialises the document as the server's PULL-DOC reply does (``Document.to_json``). Printed: the median and the
minimum of each part and of their sum (the minimum is the least disturbed by other load on a shared machine), and
the number of Bokeh models in the document. The first build (imports, the pipeline's cold caches) is not counted.
"""

from __future__ import annotations

import argparse
import statistics
import time

import panel as pn
from bokeh.document import Document


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=8)
    args = ap.parse_args()
    pn.extension("tabulator", sizing_mode="stretch_width", notifications=True)
    from gearviz.ui._panel_compat import one_model_walk
    from gearviz.ui.layout import build_dashboard, session_state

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


if __name__ == "__main__":
    main()
