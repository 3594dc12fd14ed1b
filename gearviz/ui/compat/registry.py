"""The registry of Panel, Bokeh, Tornado and BokehJS internals gearviz leans on, and the guard that applies them.

Each use of an internal is one :class:`Entry`: what it touches, what it replaces, why, the figure it buys, the
versions it was verified on and the upstream thread that tracks it. An entry is applied only when

1. ``GEARVIZ_COMPAT`` does not switch it off (``off`` switches every entry off; a comma list of entry names
   switches those off),
2. the installed versions of the packages it touches are within the ones it was verified on (the same
   ``major.minor`` line), and
3. its self-check passes: the same differential comparison the tests make, on a small page (for instance the
   page serialised with and without the replacement gives the same JSON).

Otherwise the upstream behaviour is kept and one warning (logger ``gearviz``) says which entry is off and why.
The decision is taken once per process (:func:`decide`), on first use; :func:`reset` forgets it (tests).
``GEARVIZ_COMPAT_VERSIONS`` (``panel=2.0,bokeh=4.0``) or :func:`force_versions` pretends other versions are
installed, which is how the tests force "unknown version".
"""

from __future__ import annotations

import logging
import os
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from importlib import metadata

__all__ = ["Entry", "ENV", "ENV_VERSIONS", "register", "entries", "entry", "installed_versions", "force_versions",
           "decide", "is_on", "apply", "restore", "apply_all", "restore_all", "reset", "status"]

log = logging.getLogger("gearviz")

ENV = "GEARVIZ_COMPAT"
"""``off`` (every entry off), or a comma list of entry names to switch off; unset or ``on``: every entry allowed."""
ENV_VERSIONS = "GEARVIZ_COMPAT_VERSIONS"
"""``package=version,…``: the versions the guard believes installed (a test hook: forces "unknown version")."""


@dataclass
class Entry:
    """One use of an upstream internal.

    ``apply``/``restore`` switch a process-wide replacement on and off (both idempotent; ``None`` for an entry
    that is only consulted, per page, through :func:`is_on`). ``check`` returns ``None`` when the replacement
    still behaves as the entry assumes on the installed versions, else the reason; it must leave the process as
    it found it.
    """

    name: str
    touches: str
    replaces: str
    why: str
    buys: str
    verified: dict[str, str]
    upstream: str
    check: Callable[[], str | None]
    apply: Callable[[], None] | None = None
    restore: Callable[[], None] | None = None
    applied: bool = field(default=False, compare=False)


_REGISTRY: dict[str, Entry] = {}
_DECIDED: dict[str, tuple[bool, str]] = {}
_FORCED: dict[str, str] | None = None


def register(e: Entry) -> Entry:
    if e.name in _REGISTRY:
        raise ValueError(f"two entries named {e.name}")
    _REGISTRY[e.name] = e
    return e


def entries() -> list[Entry]:
    return list(_REGISTRY.values())


def entry(name: str) -> Entry:
    return _REGISTRY[name]


def _parse_versions(text: str) -> dict[str, str]:
    out = {}
    for part in text.split(","):
        if "=" in part:
            k, v = part.split("=", 1)
            out[k.strip().lower()] = v.strip()
    return out


def force_versions(versions: dict[str, str] | None) -> None:
    """Pretend these versions are installed (``None``: the real ones again); forgets every decision."""
    global _FORCED
    _FORCED = None if versions is None else {k.lower(): v for k, v in versions.items()}
    reset()


def installed_versions(packages: Iterable[str]) -> dict[str, str]:
    forced = _FORCED if _FORCED is not None else _parse_versions(os.environ.get(ENV_VERSIONS, ""))
    out = {}
    for p in packages:
        if p in forced:
            out[p] = forced[p]
            continue
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = "not installed"
    return out


def _release(v: str) -> tuple[int, ...]:
    """The leading numbers of a version: ``3.9.0rc1`` → (3, 9, 0); ``not installed`` → ()."""
    nums = []
    for part in v.split("."):
        m = re.match(r"\d+", part)
        if not m:
            break
        nums.append(int(m.group(0)))
        if m.end() < len(part):
            break
    return tuple(nums)


def _within(installed: str, verified: str) -> bool:
    """``installed`` is on the verified line: ``3.9.2`` is within ``3.9``; ``3.10.0`` and ``4.0`` are not."""
    want = _release(verified)
    have = _release(installed)
    return bool(want) and have[:len(want)] == want


def _switched_off(name: str) -> bool:
    value = os.environ.get(ENV, "").strip().lower()
    if value in ("", "on", "all"):
        return False
    if value in ("off", "none", "0", "false"):
        return True
    return name.lower() in {v.strip() for v in value.split(",")}


def decide(name: str) -> tuple[bool, str]:
    """Whether entry ``name`` may be applied in this process, and why not (decided once, logged once)."""
    if name in _DECIDED:
        return _DECIDED[name]
    e = _REGISTRY[name]
    reason = ""
    if _switched_off(name):
        reason = f"switched off by {ENV}={os.environ.get(ENV)}"
    else:
        have = installed_versions(e.verified)
        outside = [f"{p} {have[p]} (verified on {v}.x)" for p, v in e.verified.items() if not _within(have[p], v)]
        if outside:
            reason = "unverified version: " + ", ".join(outside)
        else:
            try:
                problem = e.check()
            except Exception as exc:  # noqa: BLE001 - any failure of the check keeps the upstream behaviour
                problem = f"{type(exc).__name__}: {exc}"
            if problem:
                reason = f"self-check failed: {problem}"
    verdict = (not reason, reason)
    _DECIDED[name] = verdict
    if reason:
        log.warning("gearviz speed-up %r is off, upstream behaviour kept (%s)", name, reason)
    return verdict


def is_on(name: str) -> bool:
    return decide(name)[0]


def apply(name: str) -> bool:
    """Apply entry ``name`` if the guard allows it (idempotent); whether it is applied now."""
    e = _REGISTRY[name]
    if e.applied:
        return True
    if not is_on(name):
        return False
    if e.apply is not None:
        e.apply()
    e.applied = True
    return True


def restore(name: str) -> None:
    """Undo entry ``name`` (idempotent): Bokeh's, Panel's or Tornado's own objects are back in place."""
    e = _REGISTRY[name]
    if e.applied and e.restore is not None:
        e.restore()
    e.applied = False


def apply_all(names: Iterable[str] | None = None) -> dict[str, bool]:
    return {n: apply(n) for n in (names if names is not None else list(_REGISTRY))}


def restore_all() -> None:
    for n in list(_REGISTRY):
        restore(n)


def reset() -> None:
    """Forget every decision (the next :func:`decide` checks, and logs, again). Applied entries stay applied."""
    _DECIDED.clear()


def status() -> dict[str, dict[str, object]]:
    """Every entry: applied or not, and the reason when it is off (decides the undecided ones)."""
    out = {}
    for n, e in _REGISTRY.items():
        on, why = decide(n)
        out[n] = {"on": on, "applied": e.applied, "reason": why}
    return out
