"""The README's classroom server in a real browser: its exact flags (``--num-procs 2`` and the per-process setup),
links that open their scenario in whichever process, a dropped websocket, a tab closed in the middle of long work, a
server restart. The server is :class:`helpers.PanelServer` (the one behind every browser test's ``app_url``), here a
module's own so that it can be restarted; on 127.0.0.1, killed by PID; no request leaves the loopback."""

from __future__ import annotations

import time

import pytest
from helpers import (
    PanelServer,
    cds,
    click_tab,
    deep_text,
    new_page,
    no_traceback,
    open_downloads,
    readme_flags,
    set_input,
    wait_until,
)

from gearviz.scenario import Scenario
from gearviz.ui.session.links import encode_scenario

pytestmark = pytest.mark.ui


@pytest.fixture(scope="module")
def server():
    s = PanelServer(log="classroom.log")
    s.log.write_text("")
    s.start()
    yield s
    s.stop()
    assert "Traceback" not in s.log_text(), f"a traceback in the server log ({s.log})"


def status(pg) -> str:
    return deep_text(pg, ".gv-status")


def open_link(pg, url: str, zeta: float) -> None:
    pg.goto(f"{url}?s={encode_scenario(Scenario(zeta=zeta))}", timeout=90_000)
    wait_until(lambda: f"ζ = {zeta:g}" in status(pg), 60, f"the linked scenario (ζ = {zeta:g})")


def test_the_readme_command_is_the_classroom_one():
    flags = readme_flags()
    assert "--num-procs" in flags and "--setup" in flags and flags[flags.index("--address") + 1] == "127.0.0.1"


def test_links_open_their_scenario_in_every_process(server, browser):
    for z in (0.2, 0.3, 0.12, 0.05, 0.17, 0.09):   # fresh contexts: the kernel hands them to either process
        ctx, pg = new_page(browser)
        try:
            open_link(pg, server.url, z)
            no_traceback(pg)
        finally:
            ctx.close()


# the page's websockets, recorded as they are made: Playwright's offline mode leaves an open websocket open (only new
# connections fail), so the drop is the page's socket closed while the network is off
RECORD_SOCKETS = """window.__gvSockets = []; const Native = window.WebSocket;
window.WebSocket = function (...args) { const s = new Native(...args); window.__gvSockets.push(s); return s; };
window.WebSocket.prototype = Native.prototype;
Object.assign(window.WebSocket, {CONNECTING: 0, OPEN: 1, CLOSING: 2, CLOSED: 3});"""
SOCKET_STATES = "() => (window.__gvSockets || []).map((s) => s.readyState)"


README_RECONNECT = ("with --num-procs 2 the reconnect can land in the other server process, which does not hold the "
                     "session: there every edit of the page is an UnknownReferenceError and the page stays dead (about "
                     "half the drops); one process re-attaches every time")


@pytest.mark.parametrize("flags", [
    pytest.param(["--address", "127.0.0.1"], id="one-process"),
    pytest.param(None, id="readme", marks=pytest.mark.xfail(strict=False, reason=README_RECONNECT)),
])
def test_a_dropped_websocket_reconnects_and_edits_go_on(flags, browser, request):
    """The page's websocket closed while the network is off; once it is back, Panel's reconnect opens a new one,
    BokehJS re-pulls the session's document and an edit answers (own server each: a dead page leaves tracebacks in
    its log). The spectrum tab is open during the drop: its data came by patch, after the first page, and the
    re-pulled document must carry them again (binary buffers and all)."""
    server = PanelServer(flags=flags, log=f"classroom-{request.node.callspec.id}.log")
    server.log.write_text("")
    server.start()
    ctx, pg = new_page(browser)
    ctx.add_init_script(RECORD_SOCKETS)
    console: list[str] = []
    pg.on("console", lambda m: console.append(m.text) if m.type in ("error", "warning") else None)
    try:
        open_link(pg, server.url, 0.2)
        assert pg.evaluate(SOCKET_STATES) == [1], pg.evaluate(SOCKET_STATES)
        click_tab(pg, "Spectrum")
        spectrum = wait_until(lambda: cds(pg, "spec:severe:source"), 60, "the spectrum tab's data")
        ctx.set_offline(True)
        pg.evaluate("() => window.__gvSockets[0].close()")
        wait_until(lambda: pg.evaluate(SOCKET_STATES)[0] == 3, 20, "the page's websocket to close")
        ctx.set_offline(False)
        wait_until(lambda: 1 in pg.evaluate(SOCKET_STATES)[1:], 60, "a new websocket (Panel's reconnect)")
        set_input(pg, ".gv-zeta", "0.13")
        wait_until(lambda: "ζ = 0.13" in status(pg), 30, "the edit after the reconnect")
        assert not [m for m in console if "repull" in m.lower() or "buffer for id" in m], console
        again = cds(pg, "spec:severe:source")
        assert again is not None and len(again["f"]) == len(spectrum["f"]) > 0
        no_traceback(pg)
    finally:
        ctx.close()
        server.stop()
    assert "Traceback" not in server.log_text(), f"a traceback in the server log ({server.log})"


def test_a_tab_closed_during_long_work_leaves_the_class_served(server, browser):
    ctx, pg = new_page(browser)
    open_link(pg, server.url, 0.25)
    open_downloads(pg)
    pg.locator(".gv-report-build button").first.click()   # the studies and the report: seconds of work
    wait_until(lambda: "running the damping and noise studies" in deep_text(pg, ".gv-report-note"), 30,
               "the server to start the report")
    ctx.close()                                            # gone mid-computation
    ctx2, other = new_page(browser)
    try:
        t = time.monotonic()
        open_link(other, server.url, 0.07)
        set_input(other, ".gv-zeta", "0.08")
        wait_until(lambda: "ζ = 0.08" in status(other), 30, "another student's edit")
        assert time.monotonic() - t < 40      # served meanwhile: not after the abandoned work (a bound, not a speed)
        no_traceback(other)
    finally:
        ctx2.close()


def test_links_still_open_their_scenario_after_a_server_restart(server, browser):
    """A link copied before a restart opens its scenario after it, in a new tab. (A tab left open through the
    restart re-attaches on its own, but may first send the new server one change of its old document, which the
    server logs as an UnknownReferenceError: docs/deploy.md.)"""
    ctx, pg = new_page(browser)
    try:
        open_link(pg, server.url, 0.33)
        link = pg.url
    finally:
        ctx.close()
    server.stop()
    server.start()
    ctx, pg = new_page(browser)
    try:
        pg.goto(link, timeout=90_000)
        wait_until(lambda: "ζ = 0.33" in status(pg), 60, "the link's scenario after the restart")
        no_traceback(pg)
    finally:
        ctx.close()
