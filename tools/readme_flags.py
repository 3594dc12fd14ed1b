"""The ``panel serve app.py`` flags of the README's first command (for the class benchmark and the browser test of
the README's server: both use exactly what a lecturer runs)."""

from __future__ import annotations

import shlex
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def serve_flags(drop: tuple[str, ...] = ("--port", "--show")) -> list[str]:
    """The flags after ``panel serve app.py`` on the README's first such line, without ``drop`` (with their value
    for ``--port``)."""
    line = next(ln for ln in README.read_text().splitlines() if "panel serve app.py" in ln)
    words = shlex.split(line.split("panel serve app.py", 1)[1].split("#", 1)[0])
    out, skip = [], False
    for w in words:
        if skip:
            skip = False
        elif w == "--port" and w in drop:
            skip = True
        elif w not in drop:
            out.append(w)
    return out
