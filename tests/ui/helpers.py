"""Helpers shared by the browser tests (and the in-process session tests): where outputs go, ``panel serve`` on
loopback killed by PID, waiting for a condition, and reading the page back (Bokeh's data sources, texts through
shadow roots).

Everything a test writes (screenshots, server logs) goes to :data:`OUTPUT`, ``build/test-output/`` (ignored by git;
``GEARVIZ_TEST_OUTPUT`` overrides it): a test run leaves the tree as it found it. The screenshots that illustrate the
docs keep the names of the images in ``docs/``; ``python3 tools/screenshots.py`` refreshes those on purpose.
"""

from __future__ import annotations

import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
OUTPUT = Path(os.environ.get("GEARVIZ_TEST_OUTPUT") or ROOT / "build" / "test-output").resolve()
CHROMIUM = "/usr/bin/chromium"
LOAD_TIMEOUT = 90_000


def output(name: str) -> Path:
    """``OUTPUT / name``, the directory created: where a test writes ``name`` (a screenshot, a log)."""
    OUTPUT.mkdir(parents=True, exist_ok=True)
    return OUTPUT / name


# --------------------------------------------------------------------------------------------------
# waiting
# --------------------------------------------------------------------------------------------------
def wait_until(fn, timeout: float = 30.0, what: str = "condition", interval: float = 0.1):
    """Poll ``fn()`` until it returns a truthy value (returned); fail after ``timeout`` seconds naming ``what``."""
    t0 = time.monotonic()
    while True:
        v = fn()
        if v:
            return v
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(interval)


# the page at rest: every Bokeh view has finished rendering, and the boxes of the canvases, the table rows, the sidebar,
# the main area and the page
# have not moved for 10 animation frames (state kept on window between the polls of wait_for_function)
SETTLED = """() => { if (!window.Bokeh || !Bokeh.index) return false;
  const views = Bokeh.index.values ? [...Bokeh.index.values()] : Object.values(Bokeh.index);
  if (!views.length || !views.every((v) => !v.has_finished || v.has_finished())) { window.__gvStill = 0; return false; }
  const boxes = []; const walk = (root) => { for (const el of root.querySelectorAll('canvas, .tabulator-row, #sidebar, #main')) {
      const r = el.getBoundingClientRect(); boxes.push([r.x, r.y, r.width, r.height, el.width || 0].map(Math.round)); }
    for (const el of root.querySelectorAll('*')) if (el.shadowRoot) walk(el.shadowRoot); };
  walk(document);
  const sig = JSON.stringify([document.documentElement.scrollWidth, document.documentElement.scrollHeight, boxes]);
  window.__gvStill = sig === window.__gvSig ? (window.__gvStill || 0) + 1 : 0; window.__gvSig = sig;
  return window.__gvStill >= 10; }"""


def settle(pg, timeout: float = 30.0) -> None:
    """Wait until the page is at rest (rendered, nothing moving), e.g. before a screenshot or after a resize."""
    pg.evaluate("() => { window.__gvStill = 0; window.__gvSig = null; }")
    pg.wait_for_function(SETTLED, polling="raf", timeout=timeout * 1e3)


def wait_stable(fn, timeout: float = 30.0, what: str = "value", polls: int = 3, interval: float = 0.2):
    """Poll ``fn()`` until it returns the same truthy value ``polls`` times in a row (``interval`` apart)."""
    last, same = object(), 0

    def steady():
        nonlocal last, same
        v = fn()
        same = same + 1 if v and v == last else 0
        last = v
        return v if same >= polls - 1 else None
    return wait_until(steady, timeout, f"{what} to stop changing", interval)


# --------------------------------------------------------------------------------------------------
# servers on loopback, killed by PID
# --------------------------------------------------------------------------------------------------
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_liveness(port: int, alive=lambda: True, timeout: float = 60.0, what: str = "the panel server") -> None:
    """Poll ``/liveness`` on loopback until it answers; fail if ``alive()`` turns False or after ``timeout``."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/liveness", timeout=2)
            return
        except Exception:
            if not alive() or time.monotonic() > deadline:
                raise RuntimeError(f"{what} did not start") from None
            time.sleep(0.2)


def readme_flags() -> list[str]:
    """The ``panel serve app.py`` flags of the README's first command, without ``--port N`` and ``--show``
    (``tools/readme_flags.py``)."""
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        from readme_flags import serve_flags
    finally:
        sys.path.pop(0)
    return serve_flags()


class PanelServer:
    """``panel serve <app> <flags> --port P --allow-websocket-origin 127.0.0.1:P --liveness`` from the repository
    root, in its own process group (killed by PID), its output appended to ``OUTPUT / log``.

    The default is the README's classroom command (:func:`readme_flags`): every browser test runs against what a
    lecturer runs."""

    def __init__(self, app: str = "app.py", flags: list[str] | None = None, log: str = "serve.log",
                 start_timeout: float = 120.0) -> None:
        self.app = app
        self.flags = readme_flags() if flags is None else list(flags)
        self.port = free_port()
        self.log = output(log)
        self.start_timeout = start_timeout
        self.proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/{Path(self.app).stem}"

    def start(self) -> None:
        with open(self.log, "a") as log:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "panel", "serve", self.app, *self.flags, "--port", str(self.port),
                 "--allow-websocket-origin", f"127.0.0.1:{self.port}", "--liveness"],
                cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        wait_for_liveness(self.port, alive=lambda: self.proc.poll() is None, timeout=self.start_timeout,
                          what=f"panel serve {self.app} (see {self.log})")

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(15)

    def log_text(self) -> str:
        return self.log.read_text(errors="replace")


# --------------------------------------------------------------------------------------------------
# reading the page back
# --------------------------------------------------------------------------------------------------
# the data of the newest source with that name (BokehJS keeps replaced models in its registry for a while)
CDS = """(name) => { const d = Bokeh.documents[0]; if (!d) return null;
  const num = (m) => parseInt(String(m.id).replace(/\\D/g, ''), 10) || 0;
  const all = Array.from(d._all_models.values()).filter((m) => m.name === name && m.data);
  if (!all.length) return null; const s = all.reduce((a, b) => (num(b) > num(a) ? b : a));
  const o = {}; for (const [k, v] of Object.entries(s.data)) o[k] = Array.from(v); return o; }"""

# text of the first element matching a CSS selector anywhere (shadow roots included), or of the whole page
DEEP_TEXT = """(sel) => {
  const deep = (n) => { let t = ''; if (n.shadowRoot) t += deep(n.shadowRoot);
    for (const c of n.childNodes) t += c.nodeType === 3 ? c.textContent
      : (c.nodeType === 1 && c.nodeName !== 'STYLE' && c.nodeName !== 'SCRIPT' ? deep(c) : '');
    return t; };
  const find = (root) => { const e = root.querySelector(sel); if (e) return e;
    for (const el of root.querySelectorAll('*')) if (el.shadowRoot) { const r = find(el.shadowRoot); if (r) return r; }
    return null; };
  if (!sel) return deep(document.body);
  const e = find(document); return e ? deep(e) : null; }"""

FIGURE_TITLES = """() => { const out = []; const walk = (v) => { if (!v) return;
    if (v.model && v.model.type === 'Figure' && v.model.title) out.push(v.model.title.text);
    for (const c of (v.child_views || [])) walk(c); };
  (Bokeh.index.values ? [...Bokeh.index.values()] : Object.values(Bokeh.index)).forEach(walk); return out; }"""


def cds(pg, name: str) -> dict | None:
    return pg.evaluate(CDS, name)


def deep_text(pg, selector: str | None = None) -> str:
    return pg.evaluate(DEEP_TEXT, selector) or ""


def figure_titles(pg) -> list[str]:
    """Titles of the figures on the page now (live views only)."""
    return pg.evaluate(FIGURE_TITLES)


def wait_sources(pg, names, timeout: float = 60.0) -> None:
    wait_until(lambda: all((d := cds(pg, n)) and any(len(v) for v in d.values()) for n in names), timeout,
               f"data sources {names}")


def open_dashboard(pg, url: str) -> None:
    pg.goto(url, timeout=LOAD_TIMEOUT)
    pg.locator("canvas").first.wait_for(timeout=LOAD_TIMEOUT)
    wait_sources(pg, ["strip:source", "eq10:source"])


def open_pit_table(pg) -> None:
    """Open the pit editor's "pits as numbers" card (its table is built when it is first opened)."""
    card = pg.locator(".gv-pit-numbers").first
    if not pg.locator(".gv-pit-table").count():
        card.locator(".card-header").first.click()
    pg.locator(".gv-pit-table .tabulator").first.wait_for(timeout=30_000)


def open_downloads(pg) -> None:
    """Open the sidebar's "Share and download" card (its controls are built when it is first opened)."""
    pg.locator(".gv-downloads .card-header").first.click()
    pg.locator(".gv-report-build button").first.wait_for(timeout=30_000)


def set_input(pg, css: str, value: str) -> None:
    box = pg.locator(f"{css} input").first
    box.fill(value)
    box.press("Enter")


def click_tab(pg, name: str) -> None:
    pg.get_by_text(name, exact=True).first.click()


def no_traceback(pg) -> None:
    """No traceback on the page, no script error, and no request off the loopback host so far (every tab and
    button a test has used: an offline classroom must get everything from the server)."""
    assert "Traceback" not in deep_text(pg), "a server traceback reached the page"
    assert not pg.js_errors, pg.js_errors
    assert not getattr(pg, "blocked", []), f"the page requested hosts other than the loopback: {pg.blocked}"


def changed(a: list, b: list, tol: float = 1e-12) -> list[int]:
    return [i for i, (x, y) in enumerate(zip(a, b, strict=True)) if abs(x - y) > tol * max(1.0, abs(y))]


#: The hosts Panel's own page asks for where a gearviz compat entry is switched off (docs/internals.md): its
#: template's web font, its CDN style sheets. Those requests are Panel's documented behaviour, not gearviz's.
UPSTREAM_HOSTS = {"offline_vanilla": ("fonts.googleapis.com", "fonts.gstatic.com"),
                  "own_stylesheets": ("cdn.holoviz.org",), "detached_stylesheets": ("cdn.holoviz.org",)}


def compat_off(name: str) -> bool:
    """Whether ``GEARVIZ_COMPAT`` (inherited by the servers the tests start) switches entry ``name`` off."""
    value = os.environ.get("GEARVIZ_COMPAT", "").strip().lower()
    if value in ("", "on", "all"):
        return False
    return value in ("off", "none", "0", "false") or name.lower() in {v.strip() for v in value.split(",")}


def upstream_hosts() -> set[str]:
    """The off-loopback hosts Panel's own page may ask for under this run's ``GEARVIZ_COMPAT`` (none when on)."""
    return {h for name, hosts in UPSTREAM_HOSTS.items() if compat_off(name) for h in hosts}


#: For a test of what the page script does (keyboard tab headers, the narrow layout): skipped where it is off.
needs_page_script = pytest.mark.skipif(compat_off("page_script"), reason="the page_script compat entry is switched "
                                       "off (GEARVIZ_COMPAT): the page is Panel's own")


def new_page(browser, viewport=None):
    """A page in a fresh browser context (own cookies, own Bokeh session) that cannot leave the loopback. A request
    off the loopback is aborted and listed in ``pg.blocked``; one to :func:`upstream_hosts` (Panel's own, with the
    compat entries off) in ``pg.upstream``."""
    ctx = browser.new_context(viewport=viewport or {"width": 1400, "height": 1000})
    upstream = upstream_hosts()

    def _route(route):
        host = route.request.url.split("/")[2].split(":")[0]
        if host in ("127.0.0.1", "localhost"):
            return route.continue_()
        (pg.upstream if host in upstream else pg.blocked).append(route.request.url)
        return route.abort()  # no web fonts or CDNs: the machine is offline

    ctx.route("**/*", _route)
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.js_errors = errors
    pg.blocked = []
    pg.upstream = []
    return ctx, pg


# --------------------------------------------------------------------------------------------------
# a session's loop and a pipeline that waits to be let through (in-process session tests)
# --------------------------------------------------------------------------------------------------
class Loop:
    """A stand-in for a session's event loop: ``schedule`` is thread-safe, ``run`` runs what was scheduled (on the
    thread that created the loop) until ``until()`` holds."""

    def __init__(self) -> None:
        self.q: queue.Queue = queue.Queue()
        self.thread = threading.get_ident()

    def schedule(self, fn) -> None:
        self.q.put(fn)

    def run(self, until, timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while not until():
            try:
                fn = self.q.get(timeout=max(0.0, end - time.monotonic()))
            except queue.Empty:
                raise AssertionError("the session's work did not finish in time") from None
            assert threading.get_ident() == self.thread
            fn()

    def run_next(self, timeout: float = 60.0) -> None:
        """Wait for the next scheduled callback and run it."""
        try:
            fn = self.q.get(timeout=timeout)
        except queue.Empty:
            raise AssertionError("nothing was scheduled on the session's loop in time") from None
        fn()

    def drain(self) -> None:
        """Run what is scheduled now, without waiting."""
        while not self.q.empty():
            self.q.get()()


def gated_pipeline(base):
    """A subclass of the pipeline class ``base`` whose runs are recorded (``runs``: the ζ of each, ``threads``) and
    wait at the gate while it is closed (``hold()`` … ``release()``): edits pile up behind a computation for as long as
    the test wants, whatever the machine's speed."""

    class Gated(base):
        def __init__(self, *a, **kw) -> None:
            super().__init__(*a, **kw)
            self.runs: list[float] = []
            self.threads: set[str] = set()
            self._gate = threading.Event()
            self._gate.set()

        def hold(self) -> None:
            self._gate.clear()

        def release(self) -> None:
            self._gate.set()

        def run(self, sc, progress=None):
            self.runs.append(sc.zeta)
            self.threads.add(threading.current_thread().name)
            if not self._gate.wait(60):
                raise AssertionError("the test never released the pipeline's gate")
            return super().run(sc, progress)

    Gated.__name__ = Gated.__qualname__ = f"Gated{base.__name__}"
    return Gated


NAMES = ("perfect", "slight", "moderate", "severe")
"""The default propagation's conditions."""


def select_tooth(pg, condition: str, tooth: int) -> None:
    """Pick the core's tooth ``tooth`` (0-based): the page numbers teeth 1…Z1, so its box shows tooth + 1."""
    pg.locator(".gv-pit-condition select").select_option(condition)
    wait_until(lambda: f"{condition}: " in deep_text(pg, ".gv-view-pits"), 20, f"condition {condition} selected")
    set_input(pg, ".gv-pit-tooth", str(tooth + 1))
    wait_until(lambda: cds(pg, "strip:source")["sel"][tooth] == 1, 20, f"tooth {tooth} selected")
