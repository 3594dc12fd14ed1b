"""A dashboard link: the scenario in the URL, and the state of a session opened from one.

The scenario travels as ``?s=<zlib + base64url of Scenario.to_json()>`` (:func:`encode_scenario`), under 1 kB for the
default propagation; :func:`decode_scenario` refuses anything else (truncated, altered, a zip bomb, a refused
scenario) with an :class:`~gearviz.errors.InputError` of field ``s``, and :func:`session_state` opens the default
scenario instead, saying why.
"""

from __future__ import annotations

import base64
import binascii
import zlib

from ...errors import InputError, excerpt
from ...scenario import Scenario
from .messages import humanise
from .state import SessionState

__all__ = ["encode_scenario", "decode_scenario", "session_state", "MAX_LINK_BYTES"]

MAX_LINK_BYTES = 2_000_000
"""Largest decompressed scenario accepted from a link (a guard against zip bombs)."""

def encode_scenario(sc: Scenario) -> str:
    """A compact, URL-safe text for ``sc``: base64url (no padding) of zlib-compressed ``Scenario.to_json()``."""
    raw = sc.to_json(separators=(",", ":")).encode()
    return base64.urlsafe_b64encode(zlib.compress(raw, 9)).rstrip(b"=").decode("ascii")


def decode_scenario(text: str) -> Scenario:
    """Inverse of :func:`encode_scenario`; raises :class:`InputError` for anything that is not a scenario link."""
    if not isinstance(text, str) or len(text) > 4 * MAX_LINK_BYTES:
        raise InputError("s", f"the link is not a gearviz scenario link (longer than {4 * MAX_LINK_BYTES} characters)")
    try:
        data = base64.urlsafe_b64decode(text.strip() + "=" * (-len(text.strip()) % 4))
        d = zlib.decompressobj()
        raw = d.decompress(data, MAX_LINK_BYTES)
        if d.unconsumed_tail:
            raise InputError("s", f"the linked scenario is larger than {MAX_LINK_BYTES} bytes")
    except (binascii.Error, zlib.error, ValueError) as e:
        if isinstance(e, InputError):
            raise
        raise InputError("s", "the link does not hold a gearviz scenario (it is truncated or altered)") from None
    try:
        return Scenario.from_json(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise InputError("s", "the link does not hold a gearviz scenario") from None
    except InputError as e:
        raise InputError("s", f"the linked scenario is refused: {excerpt(str(e), 200)}") from None
    except (KeyError, TypeError, AttributeError, ValueError, OverflowError, RecursionError) as e:
        raise InputError("s", f"the linked scenario is incomplete ({type(e).__name__}: {excerpt(str(e), 120)})") from None


def session_state(link: str | None = None) -> SessionState:
    """A new session's state, from the ``s`` link parameter when given (a refused link falls back to the default
    scenario, with the reason in ``state.error``)."""
    scenario, problem = None, ""
    if link:
        try:
            scenario = decode_scenario(link)
        except InputError as e:
            problem = str(e)
    state = SessionState(scenario=scenario)
    if state.result is None:   # the linked scenario was refused by the pipeline
        problem = state.error
        state.submit(Scenario())
    if problem:
        state.error = f"{humanise(problem)}; showing the default scenario"
        state.origin = "link"
    return state
