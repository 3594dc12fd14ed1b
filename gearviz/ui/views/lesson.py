"""What the physics views share to make the lesson visible: the difference mode, the focus, the pinned baseline and
the pitted teeth's contact bands.

* **Difference** (:class:`LessonOptions`, one per session): each condition minus the reference (the first
  condition), for k_t and for the shown signal; off by default, and nothing is computed for it while off.
* **Focus** (``SessionState.focus``, set by the propagation player): the named condition keeps its colour, the
  others fade to :data:`FADED` of their alpha. Only glyph alphas change (:class:`Emphasis`), no data are resent.
* **Compare** (``SessionState.baseline``): :func:`compare_controls` pins the result on screen; the views then draw
  the pinned curves dashed, same colours, lower alpha, where the condition names match (:func:`pinned_pairs`).
* **Contact bands** (:func:`contact_bands`): a light band over the angles where each pitted tooth of the
  emphasised condition is in contact, labelled with its 1-based tooth number, so a single pit's effect is seen at
  its angle.
* **Landing** (:func:`landing`, the link's ``at`` key): the part of the first tab or of the spectrum a lesson step is
  about is scrolled to the top of the main area once the page is drawn (:func:`landing_js`), so a class opening the
  step's link sees its plots on the first screen.
"""

from __future__ import annotations

import json
import weakref
from typing import Any

import numpy as np
import panel as pn
import param
from bokeh.models import ColumnDataSource, CustomJS, LabelSet

from ...pipeline import StudyResult
from ..session.state import SessionState
from ..session.text import PlainText
from .curves import contact_intervals, emphasised
from .figures import hover

__all__ = ["LessonOptions", "lesson_options", "Emphasis", "FADED", "PINNED_ALPHA", "PINNED_DASH", "pinned_pairs",
           "compare_controls", "contact_bands", "band_columns", "band_key", "put_bands", "BAND_COLUMNS", "LANDINGS", "landing",
           "landing_js", "attach_landing"]

FADED = 0.2
"""Alpha factor of the conditions other than the focused one."""
PINNED_ALPHA = 0.55
"""Alpha of a pinned (baseline) curve, before the focus factor."""
PINNED_DASH = "dashed"
BAND_COLOR = "#fdae6b"
BAND_COLUMNS = ("x0", "x1", "xm", "label", "text", "ly")

_OPTIONS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


class LessonOptions(param.Parameterized):
    """View options of one session shared by the stiffness and waveform views (their toggles are linked)."""

    difference = param.Boolean(False, doc="Show each condition minus the reference condition (the first one): "
                                          "ΔK for k_t [MN/m], Δ of the shown signal [nm]")


def lesson_options(state: SessionState) -> LessonOptions:
    """The :class:`LessonOptions` of ``state``'s session (made on first use)."""
    opts = _OPTIONS.get(state)
    if opts is None:
        opts = _OPTIONS[state] = LessonOptions()
    return opts


class Emphasis:
    """The renderers of a view by condition name with their own alpha; :meth:`apply` fades all but the focus."""

    def __init__(self) -> None:
        self._items: list[tuple[str, Any, float]] = []
        self._applied: str | None = None

    def clear(self) -> None:
        """Forget every renderer (the view builds new figures)."""
        self._items = []
        self._applied = None

    def add(self, name: str, renderer: Any, alpha: float = 1.0) -> Any:
        """Register ``renderer`` of condition ``name`` drawn at ``alpha``; returns the renderer."""
        self._items.append((name, renderer, alpha))
        self._applied = None
        return renderer

    def apply(self, focus: str) -> None:
        """Alpha ``alpha`` for the focused condition (every one when ``focus`` names none), ``FADED·alpha`` else."""
        if focus == self._applied:      # every refresh calls this: nothing to do unless the focus changed
            return
        self._applied = focus
        names = {n for n, _, _ in self._items}
        on = focus if focus in names else ""
        for name, r, alpha in self._items:
            a = alpha if not on or name == on else FADED * alpha
            if r.glyph.line_alpha != a:
                r.glyph.line_alpha = a


def pinned_pairs(res: StudyResult, base: StudyResult | None) -> tuple[tuple[tuple[int, int, str], ...], str]:
    """The conditions of ``res`` that have a counterpart of the same name in the pinned ``base``.

    Returns
    -------
    pairs, note
        ``(live index, pinned index, name)`` per match (empty without a baseline), and '' or a sentence saying
        what does not match (a different Z1, conditions only on one side).
    """
    if base is None:
        return (), ""
    live = [c.name for c in res.scenario.conditions]
    pinned = [c.name for c in base.scenario.conditions]
    pairs = tuple((i, pinned.index(n), n) for i, n in enumerate(live) if n in pinned)
    notes = []
    z_live, z_pin = res.stiffness[0].geo.pinion.Z, base.stiffness[0].geo.pinion.Z
    if z_live != z_pin:
        notes.append(f"the pinned pinion has Z1 = {z_pin} teeth, the live one {z_live}: compare on the pinion angle")
    only_pin = [n for n in pinned if n not in live]
    only_live = [n for n in live if n not in pinned]
    if only_pin:
        notes.append("pinned only (not drawn): " + ", ".join(f"'{n}'" for n in only_pin))
    if only_live:
        notes.append("not in the pinned result: " + ", ".join(f"'{n}'" for n in only_live))
    if not pairs:
        notes.append("no condition name matches, nothing pinned is drawn")
    return pairs, ("Pinned result differs: " + "; ".join(notes) + ".") if notes else ""


def _describe(res: StudyResult) -> str:
    sc = res.scenario
    noise = "no noise" if sc.snr_db is None else f"SNR {sc.snr_db:g} dB"
    pits = sum(c.layout.n_pits for c in sc.conditions)
    return f"pinned: ζ = {sc.zeta:g}, {noise}, {len(sc.conditions)} conditions ({pits} pit{'s' if pits != 1 else ''})"


def compare_controls(state: SessionState) -> pn.Row:
    """*pin as baseline* (``state.baseline = state.result``) and *clear baseline*, with what is pinned and any
    mismatch with the live result."""
    pin = pn.widgets.Button(label="pin as baseline", width=130, css_classes=["gv-pin"],
                            description="Keep the result on screen as a baseline: every view draws it dashed "
                                        "beside the live one")
    clear = pn.widgets.Button(label="clear baseline", width=120, css_classes=["gv-unpin"],
                              disabled=state.baseline is None)
    note = PlainText(value="", css_classes=["gv-pin-note"], sizing_mode="stretch_width",
                                 styles={"font-size": "12px", "color": "#555555"})

    def on_pin(_: Any) -> None:
        if state.result is not None:
            state.baseline = state.result

    def on_clear(_: Any) -> None:
        state.baseline = None

    def show(*_: Any) -> None:
        base, res = state.baseline, state.result
        text = ""
        if base is not None and res is not None:
            text = _describe(base)
            mismatch = pinned_pairs(res, base)[1]
            if mismatch:
                text += " — " + mismatch
        if note.value != text:
            note.value = text
        clear.disabled = base is None
    pin.on_click(on_pin)
    clear.on_click(on_clear)
    state.param.watch(show, ["baseline", "result"])
    show()
    return pn.Row(pin, clear, note, sizing_mode="stretch_width")


def contact_bands(fig: Any, source: ColumnDataSource) -> Any:
    """Light bands over the pitted teeth's contact intervals of ``source`` (:func:`band_columns`), their labels
    along the top of the frame, and a hover naming the tooth; returns the band renderer."""
    bands = fig.vstrip(x0="x0", x1="x1", source=source, fill_color=BAND_COLOR, fill_alpha=0.18, line_alpha=0,
                       level="underlay")
    fig.add_layout(LabelSet(x="xm", y="ly", y_units="screen", text="text", source=source, text_align="center",
                            text_baseline="top", text_font_size="9px", text_color="#a63603"))
    fig.add_tools(hover([bands], [("in contact", "@label"), ("from", "@x0{0.0} deg"), ("to", "@x1{0.0} deg")]))
    return bands


def band_key(res: StudyResult, focus: str, height: int) -> tuple[Any, ...]:
    """What :func:`band_columns` depends on: the emphasised condition, its geometry and which of its teeth carry
    pits (a pit moved or resized on a pitted tooth leaves the bands as they are: nothing is re-sent)."""
    i = emphasised(res, focus)
    cond = res.scenario.conditions[i]
    return i, cond.name, res.stiffness[i].geo, tuple(bool(p) for p in cond.layout.teeth), height


def put_bands(view: Any, name: str, res: StudyResult, focus: str, height: int) -> None:
    """Write the bands of ``res`` into ``view``'s source ``name`` (a :class:`~gearviz.ui.views.figures.FigureView`), unless
    what they show (:func:`band_key`) is what the source holds already."""
    view.put(name, band_key(res, focus, height), lambda: band_columns(res, focus, height))


def band_columns(res: StudyResult, focus: str, height: int) -> dict[str, Any]:
    """Columns of :func:`contact_bands`: the contact interval of every pitted tooth of the emphasised condition
    (``focus``, else the most damaged; :func:`~gearviz.ui.views.curves.emphasised`), tooth numbers 1-based.

    ``height`` is the figure's frame height [px]: labels are staggered in two rows below its top when many."""
    i = emphasised(res, focus)
    cond = res.scenario.conditions[i]
    spans = contact_intervals(res.stiffness[i].geo, cond.layout)
    long = len({t for t, _, _ in spans}) <= 3
    x0 = np.array([a for _, a, _ in spans], dtype=float)
    x1 = np.array([b for _, _, b in spans], dtype=float)
    label = [f"tooth {t} of '{cond.name}' (pitted)" for t, _, _ in spans]
    text = [(f"tooth {t} in contact" if long else f"tooth {t}") if b - a > 3.0 else "" for t, a, b in spans]
    top = height - 4.0
    ly = [top - 11.0 * (k % 2) for k in range(len(spans))] if not long else [top] * len(spans)
    return {"x0": x0, "x1": x1, "xm": (x0 + x1) / 2, "label": label, "text": text, "ly": ly}


LANDINGS = {"pits": ".gv-pit-controls", "stiffness": ".gv-stiffness-controls", "waveform": ".gv-view-waveform",
            "spectrum": ".gv-spectrum-controls", "ranking": ".gv-ranking-controls", "studies": ".gv-studies-controls"}
"""The link's ``at`` values and the element each brings to the top of the main area: the pit editor's controls (strip
and flank below), the stiffness view's controls (k_t or ΔK and the Eq. 10 table below), the waveform section (the
player, the signal buttons and the waveforms), the spectrum's controls (both spectra below), the ranking's signal
buttons (the table and the trend below) and the studies' *Run studies* row (both heat maps below)."""


def landing(args: Any) -> tuple[str, list[str]]:
    """The CSS selector of the link's ``at`` value (``''`` without one) and a message if it is not one of
    :data:`LANDINGS` (left out, as the other view keys of a link are)."""
    text = str(args.get("at", "") if args else "").strip().lower()
    if not text:
        return "", []
    if text in LANDINGS:
        return LANDINGS[text], []
    shown = text if len(text) <= 40 else text[:39] + "…"
    return "", [f"at={shown} ignored (at is one of {', '.join(LANDINGS)})"]


# Polls for the element (a tab built when first shown appears later; figures change height as they render) and
# scrolls its nearest scrolling ancestor so that the element's top is at that ancestor's top; stops when the user
# scrolls, types or clicks, once the element has stayed in place for 2 s, or after 20 s.
_LANDING_JS = """
const sel = SELECTOR;
const find = (root) => { const e = root.querySelector(sel); if (e) return e;
  for (const el of root.querySelectorAll('*')) if (el.shadowRoot) { const r = find(el.shadowRoot); if (r) return r; }
  return null; };
const scroller = (el) => { for (let n = el; n; n = n.parentNode || n.host) {
    if (n.nodeType === 1 && n.scrollHeight > n.clientHeight + 1 && /(auto|scroll)/.test(getComputedStyle(n).overflowY))
      return n; }
  return document.scrollingElement; };
let done = false, ticks = 0, still = 0;
const stop = () => { done = true; };
for (const ev of ['wheel', 'touchstart', 'keydown', 'mousedown']) window.addEventListener(ev, stop, {capture: true, once: true});
const tick = () => {
  if (done) return;
  const el = find(document);
  const r = el && el.getBoundingClientRect();
  if (r && r.height > 0) {
    const box = scroller(el);
    const top = box === document.scrollingElement ? 0 : box.getBoundingClientRect().top;
    const dy = Math.round(r.top - top);
    const before = box.scrollTop;
    if (Math.abs(dy) > 2) box.scrollTop += dy;
    still = box.scrollTop === before ? still + 1 : 0;
    window.__gvLanded = sel;
  }
  if (++ticks < 80 && still < 8) setTimeout(tick, 250);
};
tick();
"""


def landing_js(selector: str) -> str:
    """The page script that brings ``selector`` (from :func:`landing`) to the top of its scrolling area."""
    return _LANDING_JS.replace("SELECTOR", json.dumps(selector))


def attach_landing(doc: Any, selector: str) -> None:
    """Run :func:`landing_js` for ``selector`` once ``doc``'s page is ready (nothing without a selector: a page opened
    without ``at`` holds no model for it)."""
    if selector:
        doc.js_on_event("document_ready", CustomJS(code=landing_js(selector)))
