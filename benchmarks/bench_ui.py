"""Dashboard timings measured in the browser (Debian's Chromium via Playwright), not a test.

    python benchmarks/bench_ui.py [--repeat 9] [--starts 3] [--no-warm] [--compat on|off|ENTRY,ENTRY…]

1. **first full render**: the server is started as the README does (``panel serve app.py --warm``, 127.0.0.1,
   random port; ``--warm`` imports everything and computes the default scenario before the server listens).
   Measured from the moment the server accepts connections until every view of the first tab (tooth strip,
   flank, stiffness, Eq. 10 table, the waveforms) holds its data in the page's Bokeh document and the next
   animation frame has been painted (target ≤ 4 s). The time from launching ``panel serve`` is printed too.
   The browser is launched before the server so its own start-up is not counted; ``--starts`` fresh servers,
   median reported.
2. **damping change** (ζ typed into its box, a new value each time so nothing is cached) and **SNR change**
   (custom SNR in dB, new each time): from the Enter key until the waveforms, the stiffness view and the
   status line show the new result (target ≤ 0.5 s median).
3. **pit edit**: a pit dragged to a new height (the point-draw tool's data change, as a drag sends it) until
   the stiffness curve of that condition has changed (target ≤ 0.5 s median).

Each change is timed two ways:

* **painted** (the figure to compare): on the page's own clock, from the Enter key (``keydown``) or the drag's data
  change to the end of the first frame painted after the awaited sources and the status line have all received the
  new result (a ``requestAnimationFrame`` armed once the last of them changed, then a task after that frame). This
  is what the user sees, however the server splits the result into messages.
* **data seen** (the figure of older measurements): from the Python side, until a 20 ms poll in the page finds the new
  data. The poll runs between the page's tasks, so it depends on how the update is split: a result sent as one
  message is applied and painted in one task before the poll can run, a result sent as several messages lets the
  poll see the first data before the rest is received or painted. Kept for comparison with the older figures of
  docs/benchmarks.md.

``--compat`` sets ``GEARVIZ_COMPAT`` for the servers (gearviz/ui/compat, docs/internals.md): ``off`` measures Panel's
and Bokeh's own behaviour throughout.

Server-side compute time of each change (``updated in … ms`` in the status line) is printed beside it.
Each server is killed by its PID.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import socket
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
POLL_MS = 20   # page-side polling interval of the wait conditions (rAF polling of them slows a busy page)
CONDITIONS = ("perfect", "slight", "moderate", "severe")
WAIT_EDIT = ["wave:severe:source"]   # ζ and SNR: the last condition's waveform (and the status line)
FIRST_TAB = (["strip:source", "flank:source", "eq10:source"] + [f"kt:{n}:source" for n in CONDITIONS]
             + [f"wave:{n}:source" for n in CONDITIONS])

NEWEST = """const newest = (name) => { const d = Bokeh.documents[0]; if (!d) return null;
  try { return d.get_model_by_name(name); } catch (e) { return null; } };"""
READY = NEWEST + """ return (names) => window.Bokeh && Bokeh.documents.length > 0
  && names.every((n) => { const s = newest(n); return s && Object.values(s.data).some((v) => v.length > 0); });"""
STATUS = """() => { const find = (root) => { const e = root.querySelector('.gv-status'); if (e) return e;
  for (const el of root.querySelectorAll('*')) if (el.shadowRoot) { const r = find(el.shadowRoot); if (r) return r; }
  return null; }; const e = find(document); if (!e) return '';
  const deep = (n) => { let t = ''; if (n.shadowRoot) t += deep(n.shadowRoot);
    for (const c of n.childNodes) t += c.nodeType === 3 ? c.textContent
      : (c.nodeType === 1 && c.nodeName !== 'STYLE' ? deep(c) : ''); return t; };
  return deep(e); }"""


# Page-clock latency: ``arm`` listens (once) for the named sources' data and, optionally, for a status text; when
# all have changed it waits for the next frame and records its end. ``t0`` is set by the Enter key or by the drag.
PAINT = NEWEST + """ return (a) => { const [names, text] = a; const d = Bokeh.documents[0];
  const g = window.__gv || (window.__gv = { gen: 0 });
  if (!g.keys) { g.keys = true; document.addEventListener('keydown', (e) => {
    if (e.key === 'Enter') g.t0 = performance.now(); }, true); }
  const gen = ++g.gen; g.done = null; g.t0 = null; const left = new Set(names); if (text) left.add('status');
  const fire = (n) => { if (g.gen !== gen || !left.delete(n) || left.size) return;
    requestAnimationFrame(() => setTimeout(() => { if (g.gen === gen) g.done = performance.now(); }, 0)); };
  for (const n of names) { const s = newest(n); s.connect(s.properties.data.change, () => fire(n)); }
  if (text) { const st = [...d.all_models].find((m) => m.css_classes && m.css_classes.includes('gv-status'));
    const check = () => { if (String(st.text).includes(text)) fire('status'); };
    st.connect(st.change, check); } }"""


def arm_paint(pg, names: list[str], status_text: str | None = None) -> None:
    """Arm the page-clock measurement of the next change (see :data:`PAINT`)."""
    pg.evaluate(_fn(PAINT), [names, status_text])


def painted(pg) -> float:
    """Seconds on the page's clock from the change (``t0``) to the end of the frame painted after it."""
    pg.wait_for_function("() => window.__gv && window.__gv.done !== null && window.__gv.t0 !== null",
                         polling=POLL_MS, timeout=60_000)
    return pg.evaluate("() => (window.__gv.done - window.__gv.t0) / 1000")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _route(route) -> None:
    host = route.request.url.split("/")[2].split(":")[0]
    return route.continue_() if host in ("127.0.0.1", "localhost") else route.abort()


def _fn(body: str) -> str:
    return f"(arg) => {{ const f = (() => {{ {body} }})(); return f(arg); }}"


def wait_changed(pg, name: str, col: str, old: list) -> None:
    """Wait until column ``col`` of source ``name`` differs from ``old``."""
    if os.environ.get("BENCH_DEBUG"):
        time.sleep(3)
        print("DEBUG", pg.evaluate(STATUS), len(old), column(pg, name, col)[:3], old[:3])
    pg.wait_for_function("(a) => { " + NEWEST + " const s = newest(a[0]); if (!s) return false;"
                         " const v = Array.from(s.data[a[1]]); return v.length !== a[2].length"
                         " || v.some((x, i) => x !== a[2][i]); }", arg=[name, col, old], polling=POLL_MS, timeout=60_000)


def column(pg, name: str, col: str) -> list:
    return pg.evaluate("(a) => { " + NEWEST + " const s = newest(a[0]); return s ? Array.from(s.data[a[1]]) : null; }",
                       [name, col])


def wait_status(pg, text: str) -> str:
    pg.wait_for_function(f"(t) => ({STATUS})().includes(t)", arg=text, polling=POLL_MS, timeout=60_000)
    return pg.evaluate(STATUS)


def server_ms(status: str) -> str:
    m = re.search(r"updated in (\d+) ms", status)
    return m.group(1) if m else "?"


def typed(pg, css: str, value: str) -> float:
    box = pg.locator(f"{css} input").first
    box.fill(value)
    t0 = time.perf_counter()
    box.press("Enter")
    return t0


def start_server(port: int, warm: bool, log: Any) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "panel", "serve", "app.py", "--address", "127.0.0.1", "--port", str(port),
           "--allow-websocket-origin", f"127.0.0.1:{port}", "--liveness", *(["--warm"] if warm else [])]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def wait_live(proc: subprocess.Popen, port: int, t_start: float) -> float:
    while True:
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/liveness", timeout=2)
            return time.perf_counter()
        except Exception:
            if proc.poll() is not None or time.perf_counter() - t_start > 180:
                raise RuntimeError("panel serve did not start; see bench-ui-serve.log") from None
            time.sleep(0.02)


def stop_server(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)


def first_render(ctx: Any, warm: bool, log: Any, keep: bool = False) -> tuple[float, float, Any, Any]:
    """Start a server, open the page; (ready → render, launch → render, page, server) — page and server kept
    open only with ``keep``."""
    port = _free_port()
    pg = ctx.new_page()
    t_start = time.perf_counter()
    proc = start_server(port, warm, log)
    try:
        t_live = wait_live(proc, port, t_start)
        pg.goto(f"http://127.0.0.1:{port}/app", timeout=120_000, wait_until="commit")
        pg.wait_for_function(_fn(READY), arg=FIRST_TAB, polling=POLL_MS, timeout=120_000)
        pg.evaluate("() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))")
        t_render = time.perf_counter()
    except BaseException:
        stop_server(proc)
        raise
    if not keep:
        pg.close()
        stop_server(proc)
    return t_render - t_live, t_render - t_start, pg, proc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=9, help="changes of each kind (default 9)")
    ap.add_argument("--starts", type=int, default=3, help="fresh servers for the first render (default 3)")
    ap.add_argument("--no-warm", action="store_true", help="serve without --warm (imports paid by the first page)")
    ap.add_argument("--compat", default="on", help="GEARVIZ_COMPAT of the servers: on (default), off, or entries to switch off")
    args = ap.parse_args()
    os.environ["GEARVIZ_COMPAT"] = args.compat          # inherited by every server started below
    print(f"GEARVIZ_COMPAT={args.compat}")
    from playwright.sync_api import sync_playwright

    log = open(ROOT / "bench-ui-serve.log", "w")  # noqa: SIM115
    warm = not args.no_warm
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=[
            "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking"])
        ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
        ctx.route("**/*", _route)
        firsts = [first_render(ctx, warm, log, keep=k == args.starts - 1) for k in range(args.starts)]
        pg, proc = firsts[-1][2], firsts[-1][3]
        ready = [f[0] for f in firsts]
        launch = [f[1] for f in firsts]
        print(f"first full render ({'with' if warm else 'without'} --warm, {args.starts} fresh servers): median "
              f"{statistics.median(ready):.2f} s after the server accepts connections (target ≤ 4 s; samples "
              f"{', '.join(f'{x:.2f}' for x in ready)}); {statistics.median(launch):.2f} s after launching `panel serve`")
        try:
            damping, snr, pits = [], [], []
            for k in range(args.repeat):
                z = f"{0.08 + 0.01 * k:.2f}"
                old = column(pg, "wave:severe:source", "w")
                arm_paint(pg, WAIT_EDIT, f"ζ = {float(z):g}")
                t0 = typed(pg, ".gv-zeta", z)
                wait_changed(pg, "wave:severe:source", "w", old)
                status = wait_status(pg, f"ζ = {float(z):g}")
                damping.append((time.perf_counter() - t0, server_ms(status), painted(pg)))
            for k in range(args.repeat):
                v = 20 - k
                old = column(pg, "wave:severe:source", "w")
                arm_paint(pg, WAIT_EDIT, f"SNR {v:g} dB")
                t0 = typed(pg, ".gv-snr-db", str(v))
                wait_changed(pg, "wave:severe:source", "w", old)
                status = wait_status(pg, f"SNR {v:g} dB")
                snr.append((time.perf_counter() - t0, server_ms(status), painted(pg)))
            typed(pg, ".gv-snr-db", "")
            wait_status(pg, "no noise")
            # a pit on tooth 11 of 'slight' (the page counts from 1: the core's tooth 10), then dragged to new heights
            pg.locator(".gv-pit-condition select").select_option("slight")
            typed(pg, ".gv-pit-tooth", "11")
            pg.wait_for_function("(a) => { " + NEWEST + " const s = newest('strip:source'); return s && s.data.sel[10] === 1; }",
                                 arg=None, polling=POLL_MS, timeout=60_000)
            pg.locator(".gv-pit-add button").click()
            pg.wait_for_function("() => { " + NEWEST + " const s = newest('flank:source');"
                                 " return s && s.data.u_mm.length === 1; }", polling=POLL_MS, timeout=60_000)
            for k in range(args.repeat):
                u = 3.4 + 0.12 * k
                old = column(pg, "kt:slight:source", "k_t")
                arm_paint(pg, ["kt:slight:source"])
                t0 = time.perf_counter()
                pg.evaluate("(u) => { " + NEWEST + " const s = newest('flank:source'); const d = {...s.data};"
                            " d.u_mm = [u]; window.__gv.t0 = performance.now(); s.data = d; }", u)
                wait_changed(pg, "kt:slight:source", "k_t", old)
                pits.append((time.perf_counter() - t0, "?", painted(pg)))
        finally:
            stop_server(proc)
            log.close()
            browser.close()

    for name, xs, target in (("damping change", damping, 0.5), ("SNR change", snr, 0.5), ("pit edit", pits, 0.5)):
        t = [x for x, _, _ in xs]
        p = [x for _, _, x in xs]
        print(f"{name:15s} painted median {statistics.median(p):.3f} s (target ≤ {target} s; samples "
              f"{', '.join(f'{x:.2f}' for x in p)}); data seen median {statistics.median(t):.3f} s (samples "
              f"{', '.join(f'{x:.2f}' for x in t)}); server ms {', '.join(s for _, s, _ in xs)}")


if __name__ == "__main__":
    main()
