"""A class on one server: N Bokeh client sessions arriving over A seconds, each editing with think time.

    python benchmarks/bench_classroom.py [--sessions 30] [--arrive-over A] [--duration 90] [--think 3 10]
                                         [--serve-args "..."] [--url http://host:port/app] [--json out.json]

No browser: each student is a :class:`bokeh.client.ClientSession` (Panel's Bokeh models registered first, so
the document deserialises), because each student's laptop renders its own page and only the server is
shared. A session is what ``pull_session`` makes (a ``ClientSession`` whose ``pull()`` returns the document; a
subclass here, to time each patch it applies). Every session runs in its own thread with its own Tornado
IOLoop, and that loop keeps running for the whole session, so server patches are applied as they arrive.

**Arrival.** Session *i* connects at ``i·A/N`` s (``--arrive-over 0``: all in the same second; default A = N,
one student a second).

**Page open** = from starting the connection until the document is fully pulled (``pull`` returns; the
session's page has been built by the server, serialised, sent and deserialised here). The first-tab data
sources (strip, flank, Eq. 10 table, k_t and waveform of every condition) are checked to hold data then; a
page whose sources are still empty waits for them (``ready`` ≥ ``open``). The time until the server's
PULL-DOC reply has arrived (before this client deserialises it, ≈ 0.5–0.8 s of CPU here) is printed first:
it is what the server costs a student (a browser renders the page on the student's own machine), while the
``pull`` time also holds this process's deserialising, which the GIL serialises: when 20 documents arrive
together (``--arrive-over 0``) the last one waits ≈ 10 s for this client, not for the server.

**Edits.** After its page is open a session waits a think time (uniform ``--think`` s, default 3–10) before
each edit, for ``--duration`` s; the edits cycle ζ → SNR → pit drag (starting at kind ``i mod 3``):

* ζ: the ``gv-zeta`` box's ``value`` (a new random value in 0.02–0.15 with 3 decimals: rarely a cache hit);
* SNR: the custom ``gv-snr-db`` box's ``value`` (as Enter sends it; a new value in −5…20 dB, 1 decimal);
* pit drag: ``flank:source.data`` replaced with the topmost pit of the edited tooth (severe, tooth 3) moved
  0.02–0.27 mm up the flank (it stays on the flank and off its neighbours), as Bokeh's point-draw tool sends the end of a drag.

**Edit latency** = from the edit being sent until the arrival of the last PATCH-DOC the server sends back for
it: we wait for the edit's marker (a patch touching ``wave:severe:source`` for ζ/SNR, ``kt:severe:source``
for a pit; or the status line saying the change was refused), then until the session has been quiet for
``--settle`` s (default 0.5); the latency is the arrival time of the last patch before that quiet window
(the window itself is not counted). Patches that only toggle Panel's busy spinner are not counted: Panel
keeps one process-wide ``busy`` state and syncs every session's spinner to it, so another student's edit
toggles mine (their number is reported). The time to the marker is reported as well (``data``). An edit with no
marker within ``--timeout`` s makes its session **lost** (it stops editing). Server-side compute of each
edit is read from the status line (``updated in … ms``).

**Client overhead** (the benchmark must not be what is slow): the CPU time this process used, the time
spent applying patches (per patch), the CPU time of deserialising a page, and the lag of a 20 ms sleep in a
probe thread (how long a ready client thread may wait for the GIL).

**Server** (started here unless ``--url``): ``python3 -m panel serve app.py`` with ``--serve-args``
(default the README's: ``--address 127.0.0.1 --port <free> --warm``) plus ``--allow-websocket-origin`` and
``--liveness``; killed by its PID at the end (``try/finally`` and ``atexit``). Its RSS (with children) is
sampled every 0.5 s: *idle* before the first session, *peak* during the class, *after* the class left (all
sessions closed, ``--after-wait`` s later: Bokeh drops an unused session after 15 s, checked every 17 s).
"""

from __future__ import annotations

import argparse
import asyncio
import atexit
import contextlib
import importlib
import json
import os
import random
import re
import shlex
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
CONDITIONS = ("perfect", "slight", "moderate", "severe")
FIRST_TAB = ("strip:source", "flank:source", "eq10:source", *[f"kt:{n}:source" for n in CONDITIONS],
             *[f"wave:{n}:source" for n in CONDITIONS])
KINDS = ("zeta", "snr", "pit")
MARKER = {"zeta": "wave:severe:source", "snr": "wave:severe:source", "pit": "kt:severe:source"}
perf = time.perf_counter


def register_panel_models() -> None:
    """Import Panel's Bokeh models so a pulled document deserialises: ``import panel`` registers the common
    ones (layout, markup, widgets, tabs, state, …); the Tabulator (the pit table) only when imported."""
    import panel  # noqa: F401
    import panel.models  # noqa: F401
    for name in ("tabulator", "reactive_html", "layout", "markup", "widgets", "tabs", "state", "location", "browser"):
        importlib.import_module(f"panel.models.{name}")


# ---------------------------------------------------------------------------------------------------
# server
# ---------------------------------------------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """``python3 -m panel serve app.py <args>`` in its own process group, killed by PID."""

    def __init__(self, serve_args: str, log_path: Path) -> None:
        args = shlex.split(serve_args)
        if "--port" not in args:
            args += ["--port", str(_free_port())]
        self.port = int(args[args.index("--port") + 1])
        addr = args[args.index("--address") + 1] if "--address" in args else "localhost"
        if "--allow-websocket-origin" not in args:
            args += ["--allow-websocket-origin", f"{addr}:{self.port}"]
        if "--liveness" not in args:
            args += ["--liveness"]
        self.url = f"http://{addr}:{self.port}/app"
        self.cmd = [sys.executable, "-m", "panel", "serve", "app.py", *args]
        self.log = open(log_path, "w")  # noqa: SIM115
        self.proc = subprocess.Popen(self.cmd, cwd=ROOT, stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        atexit.register(self.stop)

    def wait_live(self, timeout: float = 240.0) -> float:
        t0 = perf()
        base = self.url.rsplit("/", 1)[0]
        while True:
            try:
                urllib.request.urlopen(f"{base}/liveness", timeout=2)
                return perf() - t0
            except Exception:
                if self.proc.poll() is not None or perf() - t0 > timeout:
                    raise RuntimeError(f"panel serve did not start; see {self.log.name}") from None
                time.sleep(0.1)

    def stop(self) -> None:
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        if not self.log.closed:
            self.log.close()


def cpu_seconds(pid: int | None) -> float | None:
    """User + system CPU time of the server process and its children [s]."""
    if pid is None:
        return None
    import psutil
    try:
        p = psutil.Process(pid)
        procs = [p, *p.children(recursive=True)]
        total = 0.0
        for q in procs:
            with contextlib.suppress(psutil.Error):
                t = q.cpu_times()
                total += t.user + t.system
        return total
    except psutil.Error:
        return None


def rss_bytes(pid: int | None) -> int | None:
    """RSS of the server process and its children [bytes]; None when there is no (live) server."""
    import psutil
    try:
        p = psutil.Process(pid) if pid else None
        if p is None or p.status() == psutil.STATUS_ZOMBIE:
            return None
        total = p.memory_info().rss
    except psutil.Error:
        return None
    for c in p.children(recursive=True):
        with contextlib.suppress(psutil.Error):
            total += c.memory_info().rss
    return total


class Sampler(threading.Thread):
    """Server RSS every 0.5 s, and the lag of a 20 ms sleep (how long a ready thread here waits for the GIL)."""

    def __init__(self, pid: int | None) -> None:
        super().__init__(daemon=True, name="sampler")
        self.pid, self.samples, self.lags = pid, [], []
        self.stop_event = threading.Event()

    def run(self) -> None:
        next_rss = 0.0
        while not self.stop_event.is_set():
            t = perf()
            time.sleep(0.02)
            self.lags.append(perf() - t - 0.02)
            if self.pid is not None and perf() >= next_rss:
                next_rss = perf() + 0.5
                r = rss_bytes(self.pid)
                if r is not None:
                    self.samples.append((perf(), r))

    def peak(self, t0: float, t1: float) -> int | None:
        xs = [r for t, r in self.samples if t0 <= t <= t1]
        return max(xs) if xs else None


# ---------------------------------------------------------------------------------------------------
# one student
# ---------------------------------------------------------------------------------------------------
class Student(threading.Thread):
    """One client session in its own thread and IOLoop: pull the page, then edit until ``duration`` is over."""

    def __init__(self, idx: int, url: str, start_at: float, args: argparse.Namespace) -> None:
        super().__init__(daemon=True, name=f"student-{idx}")
        self.idx, self.url, self.start_at, self.args = idx, url, start_at, args
        self.rng = random.Random(1000 + idx)
        self.page_open: float | None = None
        self.page_ready: float | None = None
        self.pull_cpu: float | None = None
        self.page_reply: float | None = None
        self.edits: list[dict[str, Any]] = []
        self.errors: list[str] = []
        self.patches: list[float] = []       # client time applying each patch [s]
        self.lost = False
        self.script_done = False
        self.done = False
        self.ids: dict[str, str] = {}
        self.cosmetic: set[str] = set()
        self.busy_patches = 0
        self._event: asyncio.Event | None = None
        self._marker: set[str] = set()
        self._marker_t: float | None = None
        self._last_patch: float | None = None

    # -- patches ------------------------------------------------------------------------------------------
    def on_patch(self, t_arrive: float, message: Any, apply: Any) -> None:
        c0 = perf()
        apply(message)
        self.patches.append(perf() - c0)
        ids = {(e.get("model") or {}).get("id") for e in message.content.get("events", []) if isinstance(e, dict)}
        if ids and ids <= self.cosmetic:
            self.busy_patches += 1      # Panel's busy spinner (process-wide state: any session's event toggles it)
            return
        self._last_patch = t_arrive
        if self._marker_t is None and self._marker:
            if ids & self._marker:
                self._marker_t = t_arrive
            elif self.ids.get("status") in ids and "refused" in (self.status.text or ""):
                self._marker_t = t_arrive
        if self._event is not None:
            self._event.set()

    # -- thread ---------------------------------------------------------------------------------------------
    def run(self) -> None:
        from bokeh.client.session import ClientSession
        from bokeh.client.util import websocket_url_for_server_url
        from bokeh.util.token import generate_session_id
        from tornado.ioloop import IOLoop

        student = self

        class TimedSession(ClientSession):
            def _handle_patch(self, message: Any) -> None:
                student.on_patch(perf(), message, super()._handle_patch)

        loop = IOLoop()
        session = None
        try:
            time.sleep(max(0.0, self.start_at - perf()))
            t0, c0 = perf(), time.thread_time()
            session = TimedSession(session_id=generate_session_id(), websocket_url=websocket_url_for_server_url(self.url),
                                   io_loop=loop)
            guard = loop.call_later(self.args.timeout, lambda: session.close("page open timed out"))
            conn, ask = session._connection, session._connection._send_message_wait_for_reply

            def timed_ask(message: Any) -> Any:
                reply = ask(message)
                self.page_reply = perf() - t0      # the PULL-DOC reply is here (not yet deserialised)
                return reply
            conn._send_message_wait_for_reply = timed_ask
            session.pull()
            loop.remove_timeout(guard)
            self.page_open, self.pull_cpu = perf() - t0, time.thread_time() - c0
            if not session.connected:
                raise RuntimeError(f"page open failed: {session.error_reason} {session.error_detail}")
            self.session, self.doc = session, session.document
            self._find_models()
            self.page_ready = self.page_open if self._first_tab_ready() else None
            loop.add_callback(self.script, t0)
            session._connection.loop_until_closed()
            if not self.script_done:         # the loop ended before the script: the server dropped the session
                self.lost = True
                self.errors.append("the connection was closed by the server mid-session")
        except Exception as e:  # noqa: BLE001 - counted and reported
            self.errors.append(f"{type(e).__name__}: {e}")
        finally:
            if session is not None:
                with contextlib.suppress(Exception):
                    session.close()
            with contextlib.suppress(Exception):
                loop.close(all_fds=True)
            self.done = True

    def _find_models(self) -> None:
        by_css: dict[str, Any] = {}
        for m in self.doc.models:
            for c in getattr(m, "css_classes", None) or []:
                by_css.setdefault(c, m)
        self.zeta, self.snr, self.status = by_css["gv-zeta"], by_css["gv-snr-db"], by_css["gv-status"]
        self.flank = self.doc.get_model_by_name("flank:source")
        self.ids = {"status": self.status.id, **{k: self.doc.get_model_by_name(v).id for k, v in MARKER.items()}}
        self.cosmetic = {m.id for m in self.doc.models if getattr(m, "name", None) == "busy_indicator"}
        self.base_u = None

    def _first_tab_ready(self) -> bool:
        for name in FIRST_TAB:
            src = self.doc.get_model_by_name(name)
            if src is None or not any(len(v) for v in src.data.values()):
                return False
        return True

    async def _wait(self, until: float) -> None:
        """Wait for the next patch or until ``until`` (perf time)."""
        rem = until - perf()
        if rem <= 0:
            return
        self._event.clear()
        with contextlib.suppress(asyncio.TimeoutError, TimeoutError):
            await asyncio.wait_for(self._event.wait(), rem)

    async def script(self, t0: float) -> None:
        a = self.args
        self._event = asyncio.Event()
        try:
            if self.page_ready is None:       # the page's data came after the document (patches)
                deadline = perf() + a.timeout
                while not self._first_tab_ready() and perf() < deadline:
                    await self._wait(deadline)
                if not self._first_tab_ready():
                    raise RuntimeError("the first tab's views never held data")
                self.page_ready = perf() - t0
            end = perf() + a.duration
            k = self.idx % 3
            while True:
                think = self.rng.uniform(*a.think)
                if perf() + think > end:
                    break
                await asyncio.sleep(think)
                await self.edit(KINDS[k % 3])
                k += 1
                if self.lost:
                    break
        except Exception as e:  # noqa: BLE001
            self.errors.append(f"{type(e).__name__}: {e}")
        finally:
            self.script_done = True
            self.session.close()

    def _apply(self, kind: str) -> Any:
        """Send one edit (never the value already shown: that would send nothing); returns the value sent."""
        if kind == "zeta":
            v = self.zeta.value
            while v == self.zeta.value:
                v = round(self.rng.uniform(0.02, 0.15), 3)
            self.zeta.value = v
            return v
        if kind == "snr":
            v = self.snr.value
            while v == self.snr.value or float(v or "nan") == 0.0:
                v = f"{self.rng.uniform(-5.0, 20.0):.1f}"
            self.snr.value = v
            return v
        else:
            data = {k: list(v) for k, v in self.flank.data.items()}
            top = max(range(len(data["u_mm"])), key=lambda j: (data["u_mm"][j], data["z_mm"][j]))
            if self.base_u is None:
                self.base_u = float(data["u_mm"][top])
            data["u_mm"][top] = self.base_u + self.rng.uniform(0.02, 0.27)
            self.flank.data = data
            return data["u_mm"][top]

    async def edit(self, kind: str) -> None:
        a = self.args
        self._marker, self._marker_t, self._last_patch = {self.ids[kind]}, None, None
        status_before = self.status.text
        t_send = perf()
        value = self._apply(kind)
        deadline = t_send + a.timeout
        while self._marker_t is None and perf() < deadline:
            await self._wait(deadline)
        if self._marker_t is None:
            self.lost = True
            self.errors.append(f"{kind} edit to {value!r}: no answer within {a.timeout:g} s (session lost; last patch "
                               f"{'none' if self._last_patch is None else f'{self._last_patch - t_send:.2f} s'} after "
                               f"the edit; status {self.status.text!r})")
            return
        while perf() < self._last_patch + a.settle:
            await self._wait(self._last_patch + a.settle)
        self._marker = set()
        text = self.status.text or ""
        m = re.search(r"updated in (\d+) ms", text)
        self.edits.append({"kind": kind, "latency": self._last_patch - t_send, "data": self._marker_t - t_send,
                           "value": value, "refused": "refused" in text, "t": t_send,
                           "server_ms": int(m.group(1)) if m and text != status_before else None})


# ---------------------------------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------------------------------
def pct(xs: list[float], q: float) -> float | None:
    if not xs:
        return None
    xs = sorted(xs)
    return xs[min(len(xs) - 1, max(0, round(q / 100 * len(xs) + 0.5) - 1))]   # nearest rank


def stats(xs: list[float]) -> dict[str, Any]:
    return {"n": len(xs), "p50": pct(xs, 50), "p95": pct(xs, 95), "max": max(xs) if xs else None}


def fmt(st: dict[str, Any], unit: float = 1.0) -> str:
    if not st["n"]:
        return "n=0"
    return f"p50 {st['p50'] * unit:.2f}  p95 {st['p95'] * unit:.2f}  max {st['max'] * unit:.2f}  (n={st['n']})"


def mb(x: int | None) -> str:
    return "?" if x is None else f"{x / 2**20:.0f} MB"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sessions", type=int, default=30)
    ap.add_argument("--arrive-over", type=float, default=None, help="arrivals spread over A s (0: at once; default N)")
    ap.add_argument("--duration", type=float, default=90.0, help="editing time of each session after its page opened [s]")
    ap.add_argument("--think", type=float, nargs=2, default=(3.0, 10.0), metavar=("MIN", "MAX"))
    ap.add_argument("--settle", type=float, default=0.5, help="quiet window ending an edit's answer [s]")
    ap.add_argument("--timeout", type=float, default=120.0, help="per page open / per edit answer [s]")
    ap.add_argument("--serve-args", default="--address 127.0.0.1 --warm", help="panel serve flags (a free --port is added)")
    ap.add_argument("--url", help="an existing server's app URL (no server started)")
    ap.add_argument("--server-pid", type=int, help="with --url: the server's PID, for its RSS")
    ap.add_argument("--after-wait", type=float, default=35.0, help="wait after the class left before 'after' RSS [s]")
    ap.add_argument("--json", help="write the figures (and every edit) to this file")
    args = ap.parse_args()
    n = args.sessions
    arrive = float(n if args.arrive_over is None else args.arrive_over)

    register_panel_models()
    # a SIGTERM (or SIGINT, which a background job ignores) runs the finally below: the server is killed too
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    server = None
    try:
        if args.url:
            url, pid, started = args.url, args.server_pid, None
        else:
            server = Server(args.serve_args, ROOT / f"bench-classroom-serve-{n}.log")
            started = server.wait_live()
            url, pid = server.url, server.proc.pid
        sampler = Sampler(pid)
        sampler.start()
        time.sleep(2.0)
        idle = rss_bytes(pid)
        load0 = os.getloadavg()
        cpu0, scpu0, t_class = time.process_time(), cpu_seconds(pid), perf()
        students = [Student(i, url, t_class + (arrive * i / n if n > 1 else 0.0), args) for i in range(n)]
        for s in students:
            s.start()
        limit = t_class + arrive + args.duration + 2 * args.timeout + 60
        for s in students:
            s.join(max(0.1, limit - perf()))
        t_left = perf()
        cpu = time.process_time() - cpu0
        scpu1 = cpu_seconds(pid)
        server_cpu = None if scpu0 is None or scpu1 is None else scpu1 - scpu0
        hung = [s.idx for s in students if s.is_alive()]
        load1 = os.getloadavg()
        peak = sampler.peak(t_class, t_left)
        time.sleep(args.after_wait)
        after = rss_bytes(pid)
        sampler.stop_event.set()
        sampler.join(5)
    finally:
        if server is not None:
            server.stop()

    edits = [e for s in students for e in s.edits]
    errors = [f"session {s.idx}: {e}" for s in students for e in s.errors] + [f"session {i}: thread hung" for i in hung]
    lost = sum(1 for s in students if s.lost or s.idx in hung or (s.page_open is None))
    patches = [p for s in students for p in s.patches]
    out: dict[str, Any] = {
        "sessions": n, "arrive_over": arrive, "duration": args.duration, "think": list(args.think), "settle": args.settle,
        "url": url, "serve_cmd": None if server is None else shlex.join(server.cmd[1:]),
        "server_live_after_s": started, "loadavg_before": load0, "loadavg_after": load1,
        "edits": len(edits), "refused": sum(e["refused"] for e in edits),
        "edit_latency": stats([e["latency"] for e in edits]), "edit_data": stats([e["data"] for e in edits]),
        "by_kind": {k: {"latency": stats([e["latency"] for e in edits if e["kind"] == k]),
                        "server_ms": stats([e["server_ms"] for e in edits if e["kind"] == k and e["server_ms"] is not None])}
                    for k in KINDS},
        "page_open": stats([s.page_open for s in students if s.page_open is not None]),
        "page_reply": stats([s.page_reply for s in students if s.page_reply is not None]),
        "page_ready": stats([s.page_ready for s in students if s.page_ready is not None]),
        "busy_spinner_patches": sum(s.busy_patches for s in students),
        "errors": errors, "lost_sessions": lost,
        "server_cpu_s": server_cpu,
        "rss_idle": idle, "rss_peak": peak, "rss_after": after,
        "client": {"cpu_s": cpu, "wall_s": t_left - t_class, "patch_apply": stats(patches),
                   "pull_cpu": stats([s.pull_cpu for s in students if s.pull_cpu is not None]),
                   "gil_lag": stats(sampler.lags)},
        "all_edits": edits,
    }
    c = out["client"]
    print(f"server: {out['serve_cmd'] or url} (live after {started or 0:.1f} s)")
    print(f"load average before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}; after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    print(f"sessions {n} arriving over {arrive:g} s, editing {args.duration:g} s each (think {args.think[0]:g}–"
          f"{args.think[1]:g} s, settle {args.settle:g} s)")
    print(f"edits {len(edits)} ({out['refused']} refused); edit latency [s] {fmt(out['edit_latency'])}")
    for k in KINDS:
        bk = out["by_kind"][k]
        print(f"  {k:5s} latency [s] {fmt(bk['latency'])}; server compute [ms] {fmt(bk['server_ms'])}")
    print(f"  to the marker data [s] {fmt(out['edit_data'])}")
    print(f"page open, the server's document received [s] {fmt(out['page_reply'])}")
    print(f"page open, pull_session returned (+ deserialised here) [s] {fmt(out['page_open'])}; first tab with data "
          f"{fmt(out['page_ready'])}")
    print(f"errors {len(errors)}; lost sessions {lost}; busy-spinner-only patches received {out['busy_spinner_patches']}")
    for e in errors[:10]:
        print(f"  {e}")
    if server_cpu is not None:
        print(f"server CPU during the class {server_cpu:.1f} s over {c['wall_s']:.0f} s wall "
              f"({100 * server_cpu / max(c['wall_s'], 1e-9):.0f} % of one core)")
    print(f"server RSS idle {mb(idle)}, peak {mb(peak)}, after the class left ({args.after_wait:g} s) {mb(after)}")
    print(f"client overhead: CPU {cpu:.1f} s over {c['wall_s']:.0f} s wall ({100 * cpu / max(c['wall_s'], 1e-9):.0f} % of "
          f"one core); patch apply [ms] {fmt(c['patch_apply'], 1e3)}; page deserialise CPU [s] {fmt(c['pull_cpu'])}; "
          f"GIL lag [ms] {fmt(c['gil_lag'], 1e3)}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
