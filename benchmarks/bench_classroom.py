"""A class on one server: N Bokeh client sessions arriving over A seconds, each editing with think time.

    python benchmarks/bench_classroom.py [--sessions 30] [--arrive-over A] [--duration 90] [--think 3 10]
                                         [--serve-args "..."] [--url http://host:port/app] [--json out.json]
                                         [--client light|bokeh]

No browser: each student's laptop renders its own page and only the server is shared, so this one process
must cost the server's replies nothing (all the students share its GIL). Every session runs in its own thread
with its own event loop, which keeps running for the whole session, so server patches are read as they arrive.

* ``--client light`` (default, :class:`LightStudent`): a bare Bokeh-protocol websocket client (Tornado's
  ``websocket_connect``; the handshake, framing and messages of ``bokeh.client``: ACK, PULL-DOC-REQ/REPLY,
  PATCH-DOC, OK/ERROR). It parses the page with :mod:`json` only and keeps the attributes of the few models
  it edits or watches; no Bokeh model is built. A page costs it ≈ 0.01–0.1 s of CPU, a patch ≤ 0.3 ms.
* ``--client bokeh`` (:class:`BokehStudent`, the former client): a :class:`bokeh.client.ClientSession` as
  ``pull_session`` makes it (Panel's Bokeh models registered first, so the document deserialises; a subclass,
  to time each patch it applies). It deserialises every page (≈ 0.6 s of GIL-bound CPU) and builds Bokeh models
  for every patch: with 20 sessions at once (``--arrive-over 0``) it measures itself, not the server.

**Arrival.** Session *i* connects at ``i·A/N`` s (``--arrive-over 0``: all in the same second; default A = N,
one student a second).

**Page open** = from requesting the page (the light client asks for the HTML page first, as a browser does, then
opens the websocket with its token; ``--ws-only`` skips the page) until the document is fully pulled (the session's page has
been built by the server, serialised, sent and parsed here: the light client's JSON scan, or ``pull``
returning with the document deserialised, ``--client bokeh``). The first-tab data sources (strip, flank,
Eq. 10 table, k_t and waveform of every condition) are checked to hold data then; a page whose sources are
still empty waits for them (``ready`` ≥ ``open``). The time until the server's PULL-DOC reply has arrived
(before this client parses it) is printed first: it is what the server costs a student (a browser renders
the page on the student's own machine). With ``--client bokeh`` the ``pull`` time also holds this process's
deserialising (≈ 0.5–0.8 s of CPU a page), which the GIL serialises: when 20 documents arrive together the
last one waits ≈ 10 s for this client, not for the server.
Each client then reports the document ready, as BokehJS does once it has rendered a page (Panel runs a page's
``onload`` callbacks on it); data that arrives by patch after the document counts towards "first tab with data".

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
spent applying patches (per patch; the light client's JSON scan), the CPU time of opening a page (connect,
pull and parse / deserialise), and the lag of a 20 ms sleep in a probe thread (how long a ready client
thread may wait for the GIL).

**Server** (started here unless ``--url``): ``python3 -m panel serve app.py`` with ``--serve-args``
(default the flags of the README's first command, read from README.md, its ``--port`` and ``--show`` left
out) plus ``--allow-websocket-origin`` and ``--liveness``; killed by its PID at the end (``try/finally`` and
``atexit``: the process group, so the
``--num-procs`` children too). Its RSS and CPU are those of the process *and its children* (psutil, recursive;
with ``--num-procs N`` the parent and its N forked workers; the process count is printed; summed RSS counts
the pages the forks share copy-on-write once per process, so it overstates their memory). RSS is
sampled every 0.5 s: *idle* before the first session, *peak* during the class, *after* the class left (all
sessions closed, ``--after-wait`` s later: Bokeh drops an unused session after 15 s, checked every 17 s).
"""

from __future__ import annotations

import argparse
import asyncio
import atexit
import base64
import contextlib
import importlib
import json
import math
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


def cpu_by_proc(pid: int | None) -> dict[int, float] | None:
    """User + system CPU time of the server process and of each of its children, by PID [s]."""
    if pid is None:
        return None
    import psutil
    try:
        p = psutil.Process(pid)
        procs = [p, *p.children(recursive=True)]
    except psutil.Error:
        return None
    out = {}
    for q in procs:
        with contextlib.suppress(psutil.Error):
            t = q.cpu_times()
            out[q.pid] = t.user + t.system
    return out


def cpu_seconds(pid: int | None) -> float | None:
    """User + system CPU time of the server process and its children [s]."""
    by = cpu_by_proc(pid)
    return None if by is None else sum(by.values())


def server_procs(pid: int | None) -> int | None:
    """How many processes the server is: the process and its (recursive) children."""
    import psutil
    try:
        return 1 + len(psutil.Process(pid).children(recursive=True)) if pid else None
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
    """One student in its own thread: open the page, then edit until ``duration`` is over. The subclasses are the
    two clients (:class:`LightStudent`, :class:`BokehStudent`); the script, the edits and their timing are shared."""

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
        self.base_u: float | None = None
        self._event: asyncio.Event | None = None
        self._marker: set[str] = set()
        self._marker_t: float | None = None
        self._last_patch: float | None = None

    # -- what a client provides ------------------------------------------------------------------------------
    def status_text(self) -> str:
        raise NotImplementedError

    def _first_tab_ready(self) -> bool:
        raise NotImplementedError

    async def _apply(self, kind: str) -> Any:
        """Send one edit (never the value already shown: that would send nothing); returns the value sent."""
        raise NotImplementedError

    def _close(self) -> None:
        raise NotImplementedError

    # -- patches ------------------------------------------------------------------------------------------
    def _on_ids(self, t_arrive: float, ids: set[Any]) -> None:
        """A PATCH-DOC touching the models ``ids`` arrived at ``t_arrive`` (and has been applied)."""
        if ids and ids <= self.cosmetic:
            self.busy_patches += 1      # Panel's busy spinner (process-wide state: any session's event toggles it)
            return
        self._last_patch = t_arrive
        if self._marker_t is None and self._marker:
            if ids & self._marker:
                self._marker_t = t_arrive
            elif self.ids.get("status") in ids and "refused" in (self.status_text() or ""):
                self._marker_t = t_arrive
        if self._event is not None:
            self._event.set()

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
            self._close()

    async def edit(self, kind: str) -> None:
        a = self.args
        self._marker, self._marker_t, self._last_patch = {self._marker_id(kind)}, None, None
        status_before = self.status_text()
        t_send = perf()
        value = await self._apply(kind)
        deadline = t_send + a.timeout
        while self._marker_t is None and perf() < deadline:
            await self._wait(deadline)
        if self._marker_t is None:
            self.lost = True
            self.errors.append(f"{kind} edit to {value!r}: no answer within {a.timeout:g} s (session lost; last patch "
                               f"{'none' if self._last_patch is None else f'{self._last_patch - t_send:.2f} s'} after "
                               f"the edit; status {self.status_text()!r})")
            return
        while perf() < self._last_patch + a.settle:
            await self._wait(self._last_patch + a.settle)
        self._marker = set()
        text = self.status_text() or ""
        m = re.search(r"updated in (\d+) ms", text)
        self.edits.append({"kind": kind, "latency": self._last_patch - t_send, "data": self._marker_t - t_send,
                           "value": value, "refused": "refused" in text, "t": t_send,
                           "server_ms": int(m.group(1)) if m and text != status_before else None})


class BokehStudent(Student):
    """``--client bokeh``: a :class:`bokeh.client.ClientSession` (what ``pull_session`` makes) in its own Tornado
    IOLoop; it deserialises the whole document and applies every patch to it (the heavy client)."""

    def on_patch(self, t_arrive: float, message: Any, apply: Any) -> None:
        c0 = perf()
        apply(message)
        self.patches.append(perf() - c0)
        ids = {(e.get("model") or {}).get("id") for e in message.content.get("events", []) if isinstance(e, dict)}
        self._on_ids(t_arrive, ids)

    def status_text(self) -> str:
        return self.status.text

    def _close(self) -> None:
        self.session.close()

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
            # as BokehJS does once the page is rendered: the rest of the first tab is built on this event
            from bokeh.events import DocumentReady
            self.doc.callbacks.send_event(DocumentReady())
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
        self.ids = {"status": self.status.id}
        self.cosmetic = {m.id for m in self.doc.models if getattr(m, "name", None) == "busy_indicator"}

    def _marker_id(self, kind: str) -> str:
        return self.doc.get_model_by_name(MARKER[kind]).id

    def _first_tab_ready(self) -> bool:
        for name in FIRST_TAB:
            src = self.doc.get_model_by_name(name)
            if src is None or not any(len(v) for v in src.data.values()):
                return False
        return True

    async def _apply(self, kind: str) -> Any:
        if kind == "zeta":
            v = self.zeta.value
            while float(v or "nan") == float(self.zeta.value or "nan") or v == self.zeta.value:
                v = f"{self.rng.uniform(0.02, 0.15):.3f}"   # a text box (typed text gets a message)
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


def _decode(rep: Any, bufs: dict[str, bytes]) -> Any:
    """A ``data`` value as Bokeh 3 serialises it, decoded just enough: a ``map`` → dict, an ``ndarray`` (inline
    base64 or a binary buffer) → numpy array; lists are kept as sent (their items may be number reps)."""
    import numpy as np
    if isinstance(rep, dict):
        typ = rep.get("type")
        if typ == "map":
            return {_decode(k, bufs): _decode(v, bufs) for k, v in rep.get("entries", [])}
        if typ == "ndarray":
            arr = rep["array"]
            if isinstance(arr, dict) and arr.get("type") == "bytes":
                raw = arr["data"]
                raw = bufs[raw["id"]] if isinstance(raw, dict) else base64.b64decode(raw)
                dt = np.dtype(rep["dtype"]).newbyteorder("<" if rep.get("order", "little") == "little" else ">")
                return np.frombuffer(raw, dtype=dt).reshape(rep.get("shape") or [-1])
            return np.asarray(arr)
    return rep


def _encode_list(col: Any) -> list[Any]:
    """A column as Bokeh sends a Python list: numbers as JSON numbers, a non-finite float as a number rep."""
    out = col.tolist() if hasattr(col, "tolist") else list(col)
    return [{"type": "number", "value": "nan" if x != x else ("+inf" if x > 0 else "-inf")}
            if isinstance(x, float) and not math.isfinite(x) else x for x in out]


def _models_in(obj: Any, found: dict[str, dict[str, Any]]) -> None:
    """Every model definition (``{"type": "object", "id": …, "attributes": …}``) inside a JSON value."""
    stack = [obj]
    while stack:
        o = stack.pop()
        if isinstance(o, dict):
            if o.get("type") == "object" and "id" in o:
                found.setdefault(o["id"], o)
            stack.extend(v for v in o.values() if isinstance(v, (dict, list)))
        elif isinstance(o, list):
            stack.extend(v for v in o if isinstance(v, (dict, list)))


class LightStudent(Student):
    """``--client light`` (default): a bare Bokeh-protocol websocket client, as a browser's BokehJS would be but with
    no document. It requests the page as a browser does (the server builds the session there; its token is read
    from the page), then opens its websocket (``ws://host:port/app/ws``, subprotocols ``["bokeh", token]``; with
    ``--ws-only`` for a new session id instead, as ``bokeh.client`` does, so the server builds the session for the
    websocket), waits for the ACK, sends PULL-DOC-REQ and parses the PULL-DOC-REPLY with :mod:`json`
    only: it keeps the attributes of the few models the script needs (found by ``css_classes`` / ``name``) and
    builds no Bokeh models. Edits are PATCH-DOC messages with a ``ModelChanged`` event, as ``ClientSession`` sends
    them; an incoming PATCH-DOC is timed on arrival, and only its events on those few models are applied (to the
    kept attributes). The server's OK / ERROR replies are read (an ERROR is an error); Tornado answers pings."""

    MAX_MESSAGE = 20 * 1024 * 1024      # bokeh.client's default

    def __init__(self, *a: Any, **kw: Any) -> None:
        super().__init__(*a, **kw)
        self.ws: Any = None
        self.models: dict[str, dict[str, Any]] = {}      # id → attributes, for the models the script needs
        self.names: dict[str, str] = {}
        self._msgid = 0

    # -- wire ---------------------------------------------------------------------------------------------------
    async def _read(self) -> tuple[dict[str, Any], str, dict[str, bytes]] | None:
        """One message: header, metadata, content (+ a buffer header and payload per buffer); None once closed."""
        frames = []
        for _ in range(3):
            f = await self.ws.read_message()
            if f is None:
                return None
            frames.append(f)
        header = json.loads(frames[0])
        bufs: dict[str, bytes] = {}
        for _ in range(header.get("num_buffers", 0)):
            bh, payload = await self.ws.read_message(), await self.ws.read_message()
            if bh is None or payload is None:
                return None
            bufs[json.loads(bh)["id"]] = payload
        return header, frames[2], bufs

    async def _send(self, msgtype: str, content: dict[str, Any]) -> str:
        self._msgid += 1
        msgid = f"{self.idx}-{self._msgid}"
        for frame in (json.dumps({"msgid": msgid, "msgtype": msgtype}), "{}", json.dumps(content)):
            await self.ws.write_message(frame)
        return msgid

    # -- thread ---------------------------------------------------------------------------------------------
    def run(self) -> None:
        try:
            asyncio.run(self._main())
        except Exception as e:  # noqa: BLE001 - counted and reported
            self.errors.append(f"{type(e).__name__}: {e}")
        finally:
            self.done = True

    async def _main(self) -> None:
        time.sleep(max(0.0, self.start_at - perf()))
        t0, c0 = perf(), time.thread_time()
        try:
            try:
                await asyncio.wait_for(self._open(t0), self.args.timeout)
            except TimeoutError:
                raise RuntimeError("page open timed out") from None
            self.page_open, self.pull_cpu = perf() - t0, time.thread_time() - c0
            self.page_ready = self.page_open if self._first_tab_ready() else None
            script = asyncio.ensure_future(self.script(t0))
            while (msg := await self._read()) is not None:
                self._dispatch(perf(), *msg)
            if not self.script_done:         # the socket closed before the script ended: the server dropped us
                self.lost = True
                self.errors.append("the connection was closed by the server mid-session")
                script.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await script
        finally:
            if self.ws is not None:
                self.ws.close()

    async def _open(self, t0: float) -> None:
        from bokeh.util.token import generate_jwt_token, generate_session_id
        from tornado.websocket import websocket_connect
        ws_url = re.sub("^http", "ws", self.url) + "/ws"
        if self.args.ws_only:
            token = generate_jwt_token(generate_session_id())
        else:   # as a browser: the page first (the server builds the session there), then its websocket
            from tornado.httpclient import AsyncHTTPClient
            page = await AsyncHTTPClient().fetch(self.url, request_timeout=self.args.timeout)
            found = re.search(r'"token"\s*:\s*"([^"]+)"', page.body.decode("utf-8", "replace"))
            if found is None:
                raise RuntimeError("page open failed: no session token in the page")
            token = found.group(1)
        self.ws = await websocket_connect(ws_url, subprotocols=["bokeh", token], max_message_size=self.MAX_MESSAGE)
        msg = await self._read()
        if msg is None or msg[0].get("msgtype") != "ACK":
            raise RuntimeError(f"page open failed: no ACK ({'closed' if msg is None else msg[0].get('msgtype')})")
        req = await self._send("PULL-DOC-REQ", {})
        while True:
            msg = await self._read()
            if msg is None:
                raise RuntimeError("page open failed: the connection closed before the PULL-DOC-REPLY")
            header, content, bufs = msg
            if header.get("reqid") == req:
                break
            self._dispatch(perf(), header, content, bufs)
        self.page_reply = perf() - t0        # the PULL-DOC reply is here (not yet parsed)
        if header["msgtype"] != "PULL-DOC-REPLY":
            raise RuntimeError(f"page open failed: {header['msgtype']} {content[:200]}")
        found: dict[str, dict[str, Any]] = {}
        _models_in(json.loads(content)["doc"], found)
        self._find_models(found, bufs)
        # as BokehJS does once the page is rendered: the rest of the first tab is built on this event
        await self._send("PATCH-DOC", {"events": [{"kind": "MessageSent", "msg_type": "bokeh_event", "msg_data": {
            "type": "event", "name": "document_ready", "values": {"type": "map", "entries": []}}}]})

    def _find_models(self, found: dict[str, dict[str, Any]], bufs: dict[str, bytes]) -> None:
        by_css: dict[str, str] = {}
        for mid, m in found.items():
            attrs = m.get("attributes") or {}
            for c in attrs.get("css_classes") or []:
                if isinstance(c, str):
                    by_css.setdefault(c, mid)
            if isinstance(attrs.get("name"), str):
                self.names.setdefault(attrs["name"], mid)
        self.zeta, self.snr, self.status = by_css["gv-zeta"], by_css["gv-snr-db"], by_css["gv-status"]
        self.flank = self.names["flank:source"]
        self.ids = {"status": self.status}
        self.cosmetic = {mid for mid, m in found.items() if (m.get("attributes") or {}).get("name") == "busy_indicator"}
        self._keep(found, bufs)

    def _keep(self, found: dict[str, dict[str, Any]], bufs: dict[str, bytes]) -> None:
        """Keep (a copy of) the attributes of the models the script reads, their ``data`` decoded."""
        want = {self.zeta, self.snr, self.status, self.flank, *(self.names.get(n) for n in FIRST_TAB)}
        for mid in want & found.keys() - self.models.keys():
            attrs = dict(found[mid].get("attributes") or {})
            if "data" in attrs:
                attrs["data"] = _decode(attrs["data"], bufs)
            self.models[mid] = attrs

    def _dispatch(self, t_arrive: float, header: dict[str, Any], content: str, bufs: dict[str, bytes]) -> None:
        kind = header.get("msgtype")
        if kind == "PATCH-DOC":
            self._on_patch(t_arrive, content, bufs)
        elif kind == "ERROR":
            self.errors.append(f"server ERROR reply: {content[:300]}")

    def _on_patch(self, t_arrive: float, content: str, bufs: dict[str, bytes]) -> None:
        c0 = perf()
        events = json.loads(content).get("events", [])
        ids = {(e.get("model") or {}).get("id") for e in events if isinstance(e, dict)}
        if '"object"' in content:             # models new to this page (e.g. a view built later): learn their names
            found: dict[str, dict[str, Any]] = {}
            _models_in(events, found)
            for mid, m in found.items():
                name = (m.get("attributes") or {}).get("name")
                if isinstance(name, str):
                    self.names.setdefault(name, mid)
                    if name == "busy_indicator":
                        self.cosmetic.add(mid)
            self._keep(found, bufs)
        for e in events:
            mid = (e.get("model") or {}).get("id") if isinstance(e, dict) else None
            if mid in self.models:
                self._apply_event(self.models[mid], e, bufs)
        self.patches.append(perf() - c0)
        self._on_ids(t_arrive, ids)

    @staticmethod
    def _apply_event(attrs: dict[str, Any], e: dict[str, Any], bufs: dict[str, bytes]) -> None:
        kind = e.get("kind")
        if kind == "ModelChanged":
            attrs[e["attr"]] = _decode(e["new"], bufs) if e["attr"] == "data" else e["new"]
        elif kind == "ColumnDataChanged":
            data = attrs.setdefault("data", {})
            new = _decode(e.get("data"), bufs) or {}
            for col in e.get("cols") or new.keys():
                if col in new:
                    data[col] = new[col]
        elif kind == "ColumnsStreamed":
            import numpy as np
            data = attrs.setdefault("data", {})
            for col, v in (_decode(e.get("data"), bufs) or {}).items():
                old = data.get(col, [])
                data[col] = np.concatenate([np.asarray(old), np.asarray(v)]) if hasattr(v, "dtype") or hasattr(old, "dtype") \
                    else list(old) + list(v)

    # -- what the script reads and sends --------------------------------------------------------------------
    def status_text(self) -> str:
        return self.models[self.status].get("text") or ""

    def _marker_id(self, kind: str) -> str:
        return self.names[MARKER[kind]]

    def _first_tab_ready(self) -> bool:
        for name in FIRST_TAB:
            attrs = self.models.get(self.names.get(name, ""))
            data = None if attrs is None else attrs.get("data")
            if not isinstance(data, dict) or not any(len(v) for v in data.values()):
                return False
        return True

    async def _change(self, mid: str, attr: str, new: Any) -> None:
        await self._send("PATCH-DOC", {"events": [{"kind": "ModelChanged", "model": {"id": mid}, "attr": attr, "new": new}]})

    async def _apply(self, kind: str) -> Any:
        if kind == "zeta":
            z = self.models[self.zeta]
            v = z.get("value")
            while v == z.get("value") or float(v or "nan") == float(z.get("value") or "nan"):
                v = f"{self.rng.uniform(0.02, 0.15):.3f}"   # a text box
            z["value"] = v
            await self._change(self.zeta, "value", v)
            return v
        if kind == "snr":
            b = self.models[self.snr]
            v = b.get("value")
            while v == b.get("value") or float(v or "nan") == 0.0:
                v = f"{self.rng.uniform(-5.0, 20.0):.1f}"
            b["value"] = v
            await self._change(self.snr, "value", v)
            return v
        data = {k: list(v) for k, v in self.models[self.flank]["data"].items()}
        top = max(range(len(data["u_mm"])), key=lambda j: (data["u_mm"][j], data["z_mm"][j]))
        if self.base_u is None:
            self.base_u = float(data["u_mm"][top])
        data["u_mm"][top] = self.base_u + self.rng.uniform(0.02, 0.27)
        self.models[self.flank]["data"] = data
        await self._change(self.flank, "data", {"type": "map", "entries": [[k, _encode_list(v)] for k, v in data.items()]})
        return data["u_mm"][top]

    def _close(self) -> None:
        if self.ws is not None:
            self.ws.close()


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



def readme_serve_args() -> str:
    """The ``panel serve app.py`` flags of the README's first command, without ``--port N`` and ``--show``."""
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        from readme_flags import serve_flags
    finally:
        sys.path.pop(0)
    return " ".join(serve_flags())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sessions", type=int, default=30)
    ap.add_argument("--arrive-over", type=float, default=None, help="arrivals spread over A s (0: at once; default N)")
    ap.add_argument("--duration", type=float, default=90.0, help="editing time of each session after its page opened [s]")
    ap.add_argument("--think", type=float, nargs=2, default=(3.0, 10.0), metavar=("MIN", "MAX"))
    ap.add_argument("--settle", type=float, default=0.5, help="quiet window ending an edit's answer [s]")
    ap.add_argument("--timeout", type=float, default=120.0, help="per page open / per edit answer [s]")
    ap.add_argument("--serve-args", default=readme_serve_args(),
                    help="panel serve flags (a free --port is added); default: the README's first command's")
    ap.add_argument("--url", help="an existing server's app URL (no server started)")
    ap.add_argument("--server-pid", type=int, help="with --url: the server's PID, for its RSS")
    ap.add_argument("--after-wait", type=float, default=35.0, help="wait after the class left before 'after' RSS [s]")
    ap.add_argument("--json", help="write the figures (and every edit) to this file")
    ap.add_argument("--ws-only", action="store_true",
                    help="light client: open the websocket with a new session id, without requesting the page first "
                         "(the server builds the session for the websocket, as for a reconnect)")
    ap.add_argument("--client", choices=("light", "bokeh"), default="light",
                    help="light: a bare websocket client (no Document); bokeh: bokeh.client's ClientSession (heavy)")
    args = ap.parse_args()
    n = args.sessions
    arrive = float(n if args.arrive_over is None else args.arrive_over)

    if args.client == "bokeh":
        register_panel_models()
    student_cls = BokehStudent if args.client == "bokeh" else LightStudent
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
        idle, procs = rss_bytes(pid), server_procs(pid)
        load0 = os.getloadavg()
        cpu0, scpu0, t_class = time.process_time(), cpu_by_proc(pid), perf()
        students = [student_cls(i, url, t_class + (arrive * i / n if n > 1 else 0.0), args) for i in range(n)]
        for s in students:
            s.start()
        limit = t_class + arrive + args.duration + 2 * args.timeout + 60
        for s in students:
            s.join(max(0.1, limit - perf()))
        t_left = perf()
        cpu = time.process_time() - cpu0
        scpu1 = cpu_by_proc(pid)
        # per process (the parent first; with --num-procs its workers): how the class was shared out
        cpu_split = None if scpu0 is None or scpu1 is None else [t - scpu0.get(q, 0.0) for q, t in scpu1.items()]
        server_cpu = None if cpu_split is None else sum(cpu_split)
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
        "client_kind": args.client,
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
        "server_cpu_s": server_cpu, "server_cpu_by_process_s": cpu_split,
        "server_procs": procs, "rss_idle": idle, "rss_peak": peak, "rss_after": after,
        "client": {"cpu_s": cpu, "wall_s": t_left - t_class, "patch_apply": stats(patches),
                   "pull_cpu": stats([s.pull_cpu for s in students if s.pull_cpu is not None]),
                   "gil_lag": stats(sampler.lags)},
        "all_edits": edits,
    }
    c = out["client"]
    print(f"server: {out['serve_cmd'] or url} (live after {started or 0:.1f} s); client: {args.client}")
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
              f"({100 * server_cpu / max(c['wall_s'], 1e-9):.0f} % of one core)"
              + (f"; by process (parent first) {' / '.join(f'{x:.1f}' for x in cpu_split)} s" if len(cpu_split) > 1 else ""))
    print(f"server RSS ({procs or '?'} processes) idle {mb(idle)}, peak {mb(peak)}, after the class left "
          f"({args.after_wait:g} s) {mb(after)}")
    print(f"client overhead: CPU {cpu:.1f} s over {c['wall_s']:.0f} s wall ({100 * cpu / max(c['wall_s'], 1e-9):.0f} % of "
          f"one core); patch apply [ms] {fmt(c['patch_apply'], 1e3)}; page deserialise CPU [s] {fmt(c['pull_cpu'])}; "
          f"GIL lag [ms] {fmt(c['gil_lag'], 1e3)}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
