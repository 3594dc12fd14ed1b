"""User- and link-supplied strings shown as text, never as markup.

A condition name, a link's value, an uploaded file's name or column header, a refusal that quotes what was typed:
each may hold ``<img onerror=…>``, ``<script>`` or Markdown link syntax. Panel renders a Markdown (or Alert) pane's
object as Markdown with raw HTML allowed, and a ``StaticText``'s string value as HTML, so such a string is passed
through :func:`md` before it enters a Markdown text, is shown in a :class:`PlainText` rather than a
``StaticText``, and goes through :func:`tip` into a hover tooltip's template.
"""

from __future__ import annotations

import html
import re
from typing import Any

import panel as pn

__all__ = ["md", "tip", "PlainText", "MAX_SHOWN"]

#: The most characters of one user string that a message shows (a 1 MB name must not become a 1 MB page).
MAX_SHOWN = 200

# the characters that start markup inside a line (HTML and entities, emphasis, code, links and images through their
# brackets, strikethrough, math, a heading's #): each backslash-escaped, which CommonMark shows as the character
_MD_PUNCT = re.compile(r"([\\`*_\[\]<>&~$#|])")
# what markdown-it's linkify and the block rules would still read: a URL scheme, a dot inside a word ("evil.com",
# "www.x", "a@b.org": a fuzzy link; not in a number), a leading "-", "+", "1." or "1)" (a list)
_AUTOLINK = re.compile(r"(?i)\b(?:https?|ftp|mailto|javascript|vbscript|data|file):|(?<=[^\W\d])\.(?=\w)|(?<=\w)\.(?=[^\W\d])")
_LIST_START = re.compile(r"^(\s*\d*)((?<=\d)[.)]|(?<!\d)[-+])(?=\s|$)")


def _cut(text: str) -> str:
    return text if len(text) <= MAX_SHOWN else text[:MAX_SHOWN] + f"… ({len(text):,} characters)"


def md(value: Any) -> str:
    """``value`` as literal text inside a Markdown text: no HTML, no link, no emphasis, no line break; long strings
    are cut to :data:`MAX_SHOWN` characters (with the full length said)."""
    text = _cut(" ".join(str(value).split()))   # newlines and tabs as spaces: a message stays one paragraph
    text = _MD_PUNCT.sub(r"\\\1", text)
    text = _AUTOLINK.sub(lambda m: m.group(0)[:-1] + "\\" + m.group(0)[-1], text)   # no bare URL becomes a link
    return _LIST_START.sub(lambda m: m.group(1) + "\\" + m.group(2), text)        # nor a leading "-" a list


def tip(value: Any) -> str:
    """``value`` as literal text in a Bokeh hover tooltip's template: BokehJS inserts a template as HTML and reads
    ``@name``, ``$name`` and ``{format}`` in it as placeholders, so those are written as character references."""
    text = html.escape(_cut(str(value)), quote=True)
    return text.replace("@", "&#64;").replace("$", "&#36;").replace("{", "&#123;").replace("}", "&#125;")


class PlainText(pn.widgets.StaticText):
    """A ``StaticText`` whose value is always shown as text (escaped), never interpreted as HTML."""

    def _process_param_change(self, params: dict[str, Any]) -> dict[str, Any]:
        if isinstance(params.get("value"), str):
            params = {**params, "value": html.escape(params["value"], quote=False)}
        return super()._process_param_change(params)
