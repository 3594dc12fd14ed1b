"""Server memory over many session opens and closes.

    python benchmarks/bench_sessions_memory.py [--sessions 200] [--batch 10] [--serve-args "..."]

Starts the README's server (its flags, plus a short ``--unused-session-lifetime`` / ``--check-unused-sessions`` so
closed sessions are freed within seconds, not the default 15–17 s), then opens ``--sessions`` sessions in batches of
``--batch`` (each the light client of ``bench_classroom.py``: page pulled, closed; ``--edits S``: S seconds of
edits first), waits until the
server has freed them and samples the server's RSS (all its processes). Prints the RSS after the first batch, after
every later one, and the growth from the first batch to the last; target ≤ 300 MB. The per-process caches (bounded in
bytes, docs/deploy.md) fill early; what must not grow is the memory held by closed sessions.
"""

from __future__ import annotations

import argparse
import sys
import time
from types import SimpleNamespace

from bench_classroom import ROOT, LightStudent, Server, mb, readme_serve_args, rss_bytes

FREE_FLAGS = "--unused-session-lifetime 1000 --check-unused-sessions 500"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sessions", type=int, default=200)
    ap.add_argument("--batch", type=int, default=10)
    ap.add_argument("--serve-args", default=f"{readme_serve_args()} {FREE_FLAGS}")
    ap.add_argument("--settle", type=float, default=4.0, help="wait after a batch closed, before sampling [s]")
    ap.add_argument("--edits", type=float, default=0.0,
                    help="seconds of edits per session (default 0: open the page, close it; edits make new scenarios, "
                         "which fill the bounded caches and so measure the caches, not the sessions)")
    args = ap.parse_args()
    server = Server(args.serve_args, ROOT / "bench-memory-serve.log")
    rows = []
    try:
        server.wait_live()
        idle = rss_bytes(server.proc.pid)
        print(f"server: {args.serve_args}; RSS idle {mb(idle)}", flush=True)
        opened = errors = 0
        sargs = SimpleNamespace(duration=args.edits, think=(0.2, 0.4), settle=0.3, timeout=120.0)
        while opened < args.sessions:
            k = min(args.batch, args.sessions - opened)
            now = time.perf_counter()
            studs = [LightStudent(opened + i, server.url, now + 0.3 * i, sargs) for i in range(k)]
            for s in studs:
                s.start()
            for s in studs:
                s.join(300)
                errors += len(s.errors) + (1 if s.lost or s.page_open is None else 0)
            opened += k
            time.sleep(args.settle)
            rss = rss_bytes(server.proc.pid)
            rows.append((opened, rss))
            print(f"  after {opened:4d} sessions opened and closed: RSS {mb(rss)}", flush=True)
        first, last = rows[0][1], rows[-1][1]
        peak = max(r for _, r in rows)
        growth = (last - first) / 2**20
        print(f"sessions {opened}, errors {errors}; RSS idle {mb(idle)}, after the first {rows[0][0]} {mb(first)}, "
              f"peak {mb(peak)}, after {opened} {mb(last)}: growth {growth:+.0f} MB (target <= +300 MB)")
        return 0 if errors == 0 and growth <= 300 else 1
    finally:
        server.stop()


if __name__ == "__main__":
    sys.exit(main())
