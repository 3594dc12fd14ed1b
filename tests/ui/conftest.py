"""Browser-test fixtures: Debian's Chromium driven by Playwright, servers on 127.0.0.1 killed by PID."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = "/usr/bin/chromium"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_liveness(port: int, alive=lambda: True, timeout: float = 60.0, what: str = "the panel server") -> None:
    """Poll ``/liveness`` on loopback until it answers; fail if ``alive()`` turns False or after ``timeout``."""
    deadline = time.time() + timeout
    while True:
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/liveness", timeout=2)
            return
        except Exception:
            if not alive() or time.time() > deadline:
                raise RuntimeError(f"{what} did not start") from None
            time.sleep(0.2)


@pytest.fixture(scope="session")
def liveness():
    """:func:`wait_for_liveness`, for test modules that start their own server."""
    return wait_for_liveness


@pytest.fixture(scope="session")
def app_url():
    """`panel serve app.py` on loopback; yields the app URL; the server is killed by PID afterwards."""
    port = _free_port()
    log = open(ROOT / "test-results-serve.log", "w")  # noqa: SIM115
    proc = subprocess.Popen(
        [sys.executable, "-m", "panel", "serve", "app.py", "--address", "127.0.0.1", "--port", str(port),
         "--allow-websocket-origin", f"127.0.0.1:{port}", "--liveness"],
        cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    url = f"http://127.0.0.1:{port}/app"
    try:
        wait_for_liveness(port, alive=lambda: proc.poll() is None, what="panel serve (see test-results-serve.log)")
        yield url
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        log.close()


@pytest.fixture(scope="session")
def browser():
    if not os.path.exists(CHROMIUM):
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (tools/run-tests.sh does)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=[
            "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
            "--disable-component-update", "--disable-sync"])
        yield b
        b.close()


def _new_page(browser, viewport=None):
    """A page in a fresh browser context (own cookies, own Bokeh session) that cannot leave the loopback."""
    ctx = browser.new_context(viewport=viewport or {"width": 1400, "height": 1000})

    def _route(route):
        host = route.request.url.split("/")[2].split(":")[0]
        if host in ("127.0.0.1", "localhost"):
            return route.continue_()
        pg.blocked.append(route.request.url)
        return route.abort()  # no web fonts or CDNs: the machine is offline

    ctx.route("**/*", _route)
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.js_errors = errors
    pg.blocked = []
    return ctx, pg


@pytest.fixture
def page(browser):
    ctx, pg = _new_page(browser)
    yield pg
    ctx.close()


@pytest.fixture(scope="module")
def page_factory(browser):
    """``make(viewport=None)`` → a new page in its own context; all are closed at the end of the module."""
    contexts = []

    def make(viewport=None):
        ctx, pg = _new_page(browser, viewport)
        contexts.append(ctx)
        return pg
    yield make
    for ctx in contexts:
        ctx.close()


class SourceWrites:
    """Which named data sources of some views were written, and which of their columns (a partial write sends
    only the changed columns; a whole new data dict counts as every column)."""

    def __init__(self, *views) -> None:
        self.columns: dict[str, set[str]] = {}
        for view in views:
            for name, src in view._sources.items():
                src.on_change("data", self._recorder(name))

    def _recorder(self, name: str):
        def record(attr, old, new) -> None:
            cols = {c for c in new if c not in old or old[c] is not new[c]}
            self.columns.setdefault(name, set()).update(cols)
        return record

    @property
    def names(self) -> set[str]:
        return set(self.columns)

    def clear(self) -> None:
        self.columns.clear()


@pytest.fixture
def source_writes():
    """``source_writes(*views)``: a :class:`SourceWrites` recorder attached to the views' current sources."""
    return SourceWrites
