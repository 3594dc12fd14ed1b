"""Browser-test fixtures: Debian's Chromium driven by Playwright, servers on 127.0.0.1 killed by PID. The helpers
themselves live in ``helpers.py``; outputs go to ``helpers.OUTPUT`` (``build/test-output/``)."""

from __future__ import annotations

import os

import pytest
from helpers import CHROMIUM, ROOT, PanelServer, free_port, new_page, output, wait_for_liveness

__all__ = ["ROOT", "_free_port", "_new_page", "wait_for_liveness"]

# the names these had here before helpers.py (kept for modules that still import them from conftest)
_free_port = free_port
_new_page = new_page


def pytest_configure(config) -> None:
    config.addinivalue_line("markers", "screenshots: writes images of docs/ (under the same names) to the test "
                                       "output directory; tools/screenshots.py runs these and refreshes docs/")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    """A failed browser test carries the tail of the shared server's log (``serve.log``), so a failure seen only on a
    CI machine says what the server did at the time."""
    report = yield
    if report.failed and call.when == "call" and "app_url" in getattr(item, "fixturenames", ()):
        log = output("serve.log")
        if log.exists():
            tail = log.read_text(errors="replace").splitlines()[-80:]
            report.sections.append(("serve.log (last 80 lines)", "\n".join(tail)))
    return report


@pytest.fixture(scope="session")
def liveness():
    """:func:`helpers.wait_for_liveness`, for test modules that start their own server."""
    return wait_for_liveness


@pytest.fixture(scope="session")
def app_url():
    """The README's classroom command (``tools/readme_flags.py``: ``--num-procs``, ``--setup`` …) on loopback, plus
    the port, the websocket origin and ``--liveness``; yields the app URL; the server is killed by PID afterwards.
    Its output: ``serve.log`` in the test output directory."""
    server = PanelServer(log="serve.log")
    server.log.write_text("")
    try:
        server.start()
        yield server.url
    finally:
        server.stop()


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


@pytest.fixture
def page(browser):
    ctx, pg = new_page(browser)
    yield pg
    ctx.close()


@pytest.fixture(scope="module")
def page_factory(browser):
    """``make(viewport=None)`` → a new page in its own context; all are closed at the end of the module."""
    contexts = []

    def make(viewport=None):
        ctx, pg = new_page(browser, viewport)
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
