"""Warm one server process before its first student: ``panel serve app.py --setup gearviz/ui/warm.py``.

Panel runs a ``--setup`` file once in every server process (after the fork of ``--num-procs``, where ``--warm``
cannot run the app on Python < 3.12). Importing the dashboard and computing the default scenario here means the first
page of each process costs what every later page costs.
"""

import os

from gearviz.pipeline import Scenario, shared_pipeline
from gearviz.ui import layout  # noqa: F401 - imports Panel, Bokeh and every dashboard module once

shared_pipeline().run(Scenario())

# Spread a burst of arrivals over the processes of --num-procs: they share one listening socket, and Tornado's
# accept handler takes up to 128 waiting connections each time it wakes, so the first process awake took a whole
# class (docs/notes.md). Taking one connection per wake-up leaves the rest to whichever process is idle next.
import tornado.netutil  # noqa: E402

tornado.netutil._DEFAULT_BACKLOG = 1

# Bokeh re-validates every document it sends (a development check of model references): ≈ 10 % of a page's cost on
# the server (docs/notes.md). gearviz's documents are built by Panel; a user can still set BOKEH_VALIDATE_DOC=true.
os.environ.setdefault("BOKEH_VALIDATE_DOC", "false")
