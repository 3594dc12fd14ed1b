"""The README's classroom server in a real browser (issue 11, point 4): its exact flags (``--num-procs 2`` and the
per-process setup), links that open their scenario in whichever process, a dropped websocket, a tab closed in the
middle of long work, a server restart. Servers on 127.0.0.1, killed by PID; no request leaves the loopback."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import ROOT, _free_port, _new_page, wait_for_liveness
from test_dashboard import deep_text, no_traceback, set_input, wait_until

from gearviz.pipeline import Scenario
from gearviz.ui.layout import encode_scenario

pytestmark = pytest.mark.ui


def readme_flags() -> list[str]:
    """The ``panel serve app.py`` flags of the README's first command, without ``--port N`` and ``--show``."""
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        from readme_flags import serve_flags
    finally:
        sys.path.pop(0)
    return serve_flags()


class ReadmeServer:
    def __init__(self) -> None:
        self.port = _free_port()
        self.proc: subprocess.Popen | None = None
        self.log = ROOT / "test-results-classroom.log"

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/app"

    def start(self) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "panel", "serve", "app.py", *readme_flags(), "--port", str(self.port),
             "--allow-websocket-origin", f"127.0.0.1:{self.port}", "--liveness"],
            cwd=ROOT, stdout=open(self.log, "a"), stderr=subprocess.STDOUT, start_new_session=True)  # noqa: SIM115
        wait_for_liveness(self.port, alive=lambda: self.proc.poll() is None, timeout=120,
                          what="the README's server (see test-results-classroom.log)")

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)


@pytest.fixture(scope="module")
def server():
    s = ReadmeServer()
    s.log.write_text("")
    s.start()
    yield s
    s.stop()
    assert "Traceback" not in s.log.read_text(), "a traceback in the server log (test-results-classroom.log)"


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
        ctx, pg = _new_page(browser)
        try:
            open_link(pg, server.url, z)
            no_traceback(pg)
        finally:
            ctx.close()


def test_a_dropped_websocket_reconnects_and_edits_go_on(server, browser):
    ctx, pg = _new_page(browser)
    try:
        open_link(pg, server.url, 0.2)
        ctx.set_offline(True)
        time.sleep(3)
        ctx.set_offline(False)
        deadline = time.time() + 60
        while True:   # the page re-attaches to its session (Panel's reconnect); an edit then answers
            set_input(pg, ".gv-zeta", "0.13")
            try:
                wait_until(lambda: "ζ = 0.13" in status(pg), 8, "the edit after the reconnect")
                break
            except AssertionError:
                if time.time() > deadline:
                    raise
        no_traceback(pg)
    finally:
        ctx.close()


def test_a_tab_closed_during_long_work_leaves_the_class_served(server, browser):
    ctx, pg = _new_page(browser)
    open_link(pg, server.url, 0.25)
    pg.locator(".gv-report-build button").first.click()   # the studies and the report: seconds of work
    time.sleep(0.5)
    ctx.close()                                            # gone mid-computation
    ctx2, other = _new_page(browser)
    try:
        t = time.time()
        open_link(other, server.url, 0.07)
        set_input(other, ".gv-zeta", "0.08")
        wait_until(lambda: "ζ = 0.08" in status(other), 30, "another student's edit")
        assert time.time() - t < 40
        no_traceback(other)
    finally:
        ctx2.close()


def test_links_still_open_their_scenario_after_a_server_restart(server, browser):
    ctx, pg = _new_page(browser)
    try:
        open_link(pg, server.url, 0.33)
        link = pg.url
        server.stop()
        server.start()
        pg.goto(link, timeout=90_000)
        wait_until(lambda: "ζ = 0.33" in status(pg), 60, "the link's scenario after the restart")
        no_traceback(pg)
    finally:
        ctx.close()
