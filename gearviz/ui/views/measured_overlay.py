"""The analysed measured record as one more condition, "measured", in the model's own views.

:class:`MeasuredRecord` is what :attr:`SessionState.measured <gearviz.ui.session.state.SessionState.measured>` holds once
the measured-record panel has analysed a record (``None``: no record): the :class:`~gearviz.ordertrack.Analysis`,
the channel and its units as the user gave them, the record's 114 features and its estimated position on the
model's damage scale (:func:`estimate`, from the best-ranked scale-free features; docs/measured.md).

The views call two hooks each, so they stay a few lines in the view modules:

* waveform: :func:`add_to_waveform` in the build, :func:`refresh_waveform` in the refresh;
* spectrum: :func:`add_to_spectrum` in the build, :func:`refresh_spectrum` in the refresh.

The record is drawn on its **own y axis in its own units** (a second ``LinearAxis`` on the right on an extra
y range named ``"measured"``, labelled "measured <channel> … (<unit>)"): a measured acceleration is never mixed
with the model's displacement in nm. Its sources are ``wave:measured:source``, ``spec:measured:source`` and
``zoom:measured:source``. Without a record the renderer, its axis and its legend entry are hidden and the
sources empty, so the first tab pays a few idle Bokeh models and no computation.

Its angle axis: angle 0 is the record's first tachometer pulse (or its first sample), not the model's tooth 0;
the hover says so.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from bokeh.models import Legend, LegendItem, LinearAxis, Range1d

from ...signals import SIGNAL_LABELS as _SIGNAL_LABELS
from ...signals import amplitude_spectrum, order_spectrum
from ..session.text import md, tip
from .figures import hover, padded, set_range

if TYPE_CHECKING:
    from ...ordertrack import Analysis
    from ...pipeline import StudyResult

__all__ = ["MeasuredRecord", "Position", "estimate", "comparable", "scale_free", "record_curve", "record_spectrum", "MEASURED",
           "MEASURED_COLOR", "add_to_waveform", "refresh_waveform", "add_to_spectrum", "refresh_spectrum"]

#: The record's condition name in every view (legend entry, source names).
MEASURED = "measured"
MEASURED_COLOR = "#1b9e77"
#: Best-ranked scale-free features the damage position is estimated from.
TOP = 5
_LABELS = {"y1": "y1 − mean", **_SIGNAL_LABELS}
_RANGE = "measured"


@dataclass(frozen=True)
class Position:
    """Where a record sits on the model's damage scale.

    Attributes
    ----------
    features, values
        The model's best-ranked scale-free features (at most :data:`TOP`) and the record's values of them.
    per_feature
        For each, the damage label at which the model's curve through its conditions first reaches the record's
        value (NaN: outside the model's range); :func:`gearviz.measured_cli.damage_position`.
    median, low, high
        The estimate (median of the finite ones) and its spread (their smallest and largest); NaN if none.
    """

    features: tuple[str, ...]
    values: tuple[float, ...]
    per_feature: tuple[float, ...]
    median: float
    low: float
    high: float
    conditions: tuple[tuple[str, float], ...] = ()
    """The model's conditions and their damage labels (to say the estimate in words)."""
    beyond: int = 0
    """How many of the features without a position lie past the model's most damaged condition (the record's value
    beyond the model's there, in the direction the model's curve moves from the least to the most damaged)."""

    def _last(self) -> str:
        return f"'{md(max(self.conditions, key=lambda c: c[1])[0])}'" if self.conditions else "the last condition"

    def in_words(self) -> str:
        """Where the estimate sits among the model's conditions: "at 'severe'" (within 2 % of the label range of
        it), else "between 'moderate' (0.233) and 'severe' (0.583)", or beyond the first or last."""
        if not self.conditions or not math.isfinite(self.median):
            return ""
        conds = sorted(self.conditions, key=lambda c: c[1])
        span = (conds[-1][1] - conds[0][1]) or 1.0
        name, lab = min(conds, key=lambda c: abs(c[1] - self.median))
        if abs(lab - self.median) <= 0.02 * span:
            return f"at '{md(name)}' (label {lab:.3g})"
        below = [c for c in conds if c[1] < self.median]
        above = [c for c in conds if c[1] > self.median]
        if below and above:
            (n0, l0), (n1, l1) = below[-1], above[0]
            return f"between '{md(n0)}' ({l0:.3g}) and '{md(n1)}' ({l1:.3g}), nearer '{md(name)}'"
        return f"beyond '{md(name)}' ({lab:.3g})"

    @property
    def used(self) -> int:
        """How many features gave a position."""
        return sum(math.isfinite(v) for v in self.per_feature)

    def text(self) -> str:
        """One sentence: the estimate, its spread, and how it was made."""
        n = len(self.features)
        past = (f"; {self.beyond} {'lies' if self.beyond == 1 else 'lie'} beyond {self._last()}, past the model's "
                "range") if self.beyond else ""
        if not self.used:
            return (f"No estimated position on the model's damage scale: none of the record's values of the model's "
                    f"{n} best-ranked scale-free features lies inside the model's range"
                    + (f" ({self.beyond} beyond {self._last()})." if self.beyond else "."))
        words = self.in_words()
        if self.used == 1:
            spread = f"from 1 of {n} features{past}"
        elif self.high - self.low <= 1e-9 * max(1.0, abs(self.median)):
            spread = f"all {self.used} features agree{past}"
        else:
            spread = f"spread {self.low:.3g}–{self.high:.3g} over {self.used} of {n} features{past}"
        return (f"**Estimated position on the model's damage scale: {self.median:.3g}"
                + (f", {words}" if words else "") + f"** ({spread}). How: for each of the model's "
                f"best-ranked scale-free features ({', '.join(self.features)}), the damage label at which the model's "
                "curve through its conditions first reaches the record's value; the median of those, with their range.")


@dataclass(frozen=True, eq=False)
class MeasuredRecord:
    """An analysed measured record, as the model's views need it (module docstring)."""

    analysis: Analysis
    channel: str
    unit: str
    features: np.ndarray
    position: Position | None = None
    result: Any = field(default=None, repr=False)   # the StudyResult ``position`` was estimated against

    @property
    def name(self) -> str:
        """The record's file name."""
        return self.analysis.record.name


_POSITIONS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def estimate(rec: MeasuredRecord, res: StudyResult) -> Position:
    """The record's position on the damage scale of ``res`` (cached per result; the stored one for its own)."""
    if rec.position is not None and rec.result is res:
        return rec.position
    per = _POSITIONS.setdefault(res, {})
    if rec not in per:
        per.clear()      # one record at a time per session; keep the cache small
        per[rec] = _estimate(rec.features, res)
    return per[rec]


def _estimate(values: np.ndarray, res: StudyResult) -> Position:
    from ...features import FEATURE_NAMES
    from ...measured_cli import SCALE_FREE, damage_position

    free = [s for s in res.ranking if s.pcc is not None and int(s.feature.rsplit("-F", 1)[1]) in SCALE_FREE][:TOP]
    idx = [FEATURE_NAMES.index(s.feature) for s in free]
    vals = np.asarray([float(values[i]) for i in idx])
    labels = np.asarray(res.labels, dtype=float)
    model = res.mean_features[idx]
    per, med, lo, hi = damage_position(model, labels, vals)
    order = np.argsort(labels, kind="stable")
    first, last = model[:, order[0]], model[:, order[-1]]
    beyond = int(np.sum(np.isnan(per) & np.isfinite(vals) & ((last - first) * (vals - last) > 0)))
    return Position(features=tuple(s.feature for s in free), values=tuple(float(v) for v in vals),
                    per_feature=tuple(float(p) for p in per), median=med, low=lo, high=hi,
                    conditions=tuple((c.name, float(v)) for c, v in zip(res.scenario.conditions, res.labels, strict=True)),
                    beyond=beyond)


# ---------------------------------------------------------------------------------------------------
# the record's curves
# ---------------------------------------------------------------------------------------------------
_FORMAT = {False: "0.0000e", True: "0.000"}
"""Hover number formats: a record in file units (any magnitude), in nm."""


def display_unit(unit: str) -> tuple[float, str]:
    """The factor and unit a record's values are drawn in: a record in metres in nm, the model's displacement
    unit (its 2e-8 m read 20 nm, not 2.000e−8 m); any other unit as the file has it."""
    u = unit.strip()
    return (1e9, "nm") if u == "m" else (1.0, u or "file units")


def record_curve(a: Analysis, signal: str) -> tuple[str, np.ndarray, np.ndarray]:
    """The shown signal of the record over its first (or averaged) revolution, sorted by angle.

    Returns
    -------
    label, angle_deg, values
        The signal's label, the angle from the first pulse in [0, 360) [deg], the values in the file's units.
    """
    sig, tr = a.signals, a.tracking
    if signal == "y1":
        first = tr.theta < tr.theta[0] + 2 * math.pi
        label, th, y = f"{a.channel} − mean", tr.theta[first], np.asarray(sig.y_time)[first]
    else:
        n = sig.angle.size // sig.n_rev
        label, th, y = _LABELS[signal], sig.angle[:n], np.asarray(sig[signal])[:n]
    deg = np.degrees(np.mod(th - th[0], 2 * math.pi))
    order = np.argsort(deg, kind="stable")
    return label, deg[order], y[order]


def record_spectrum(a: Analysis, signal: str, unit: str) -> tuple[str, np.ndarray, np.ndarray]:
    """Amplitude spectrum of the shown signal (RAW for y1: the tracked channel) in shaft orders or Hz."""
    sig = a.signals
    key = "raw" if signal == "y1" else signal
    x = np.asarray(sig[key])
    f, amp = order_spectrum(x, sig.n_rev) if unit == "order" else amplitude_spectrum(x, sig.fs)
    return _LABELS[key], f, amp


# ---------------------------------------------------------------------------------------------------
# hooks of the waveform view
# ---------------------------------------------------------------------------------------------------
def _attach(fig: Any, renderer_kind: str, source: Any, **glyph: Any) -> dict[str, Any]:
    """An extra y range, a right axis, a hidden renderer and a hidden legend entry for the record on ``fig``."""
    rng = Range1d(0.0, 1.0)
    fig.extra_y_ranges = {**fig.extra_y_ranges, _RANGE: rng}
    axis = LinearAxis(y_range_name=_RANGE, axis_label=f"{MEASURED} (file units)", visible=False,
                      axis_label_text_color=MEASURED_COLOR, major_label_text_color=MEASURED_COLOR,
                      axis_line_color=MEASURED_COLOR, major_tick_line_color=MEASURED_COLOR,
                      minor_tick_line_color=MEASURED_COLOR)
    fig.add_layout(axis, "right")
    r = getattr(fig, renderer_kind)(source=source, y_range_name=_RANGE, color=MEASURED_COLOR, visible=False,
                                    name=source.name.rsplit(":", 1)[0], **glyph)
    tool = hover([r], [])
    fig.add_tools(tool)
    item = LegendItem(label=MEASURED, renderers=[r], visible=False)
    if fig.legend:
        fig.legend[0].items = [*fig.legend[0].items, item]
    else:
        fig.add_layout(Legend(items=[item], orientation="horizontal", click_policy="hide", label_text_font_size="11px",
                              margin=0, padding=2, border_line_alpha=0), "above")
    return {"range": rng, "axis": axis, "renderer": r, "hover": tool, "item": item, "shown": False}


def _show(parts: dict[str, Any], on: bool) -> None:
    if parts["shown"] != on:
        parts["axis"].visible = parts["renderer"].visible = parts["item"].visible = on
        parts["shown"] = on


def _later(view: Any, attach: Callable[[], Any]) -> None:
    """Put the record's axes on the view's figures only once a record is there (``attach()``): a page without one
    (most of them) builds, sends and lays out none of their Bokeh models."""
    view._measured, view._measured_attach = None, attach


def _parts(view: Any, rec: MeasuredRecord | None) -> Any:
    """The record's axes of ``view`` (attached now if there is a record and they are not yet), or ``None``."""
    parts = getattr(view, "_measured", None)
    attach = getattr(view, "_measured_attach", None)
    if parts is None and rec is not None and attach is not None:
        parts = view._measured = attach()
    return parts


def add_to_waveform(view: Any, fig: Any) -> None:
    """In the waveform view's build: the record's trace ``wave:measured`` on ``fig``'s own right y axis (added to
    ``fig`` when there is a record)."""
    def attach() -> dict[str, Any]:
        src = view.source(f"wave:{MEASURED}", ("angle", "w"))
        return _attach(fig, "line", src, x="angle", y="w", line_width=1.8, line_alpha=0.9)
    _later(view, attach)


def refresh_waveform(view: Any, res: StudyResult) -> None:
    """In the waveform view's refresh: the record's trace of ``state.signal`` (or nothing without a record)."""
    rec: MeasuredRecord | None = view.state.measured
    parts = _parts(view, rec)
    if parts is None:
        return
    signal = view.state.signal
    if rec is None:
        view.put(f"wave:{MEASURED}", (None,), lambda: {"angle": [], "w": []})
        _show(parts, False)
        return
    label, deg, y = record_curve(rec.analysis, signal)
    scale, unit = display_unit(rec.unit)
    y = y * scale
    view.put(f"wave:{MEASURED}", (rec, signal), lambda: {"angle": deg, "w": y})
    set_range(parts["range"], padded(float(y.min()), float(y.max())))
    parts["axis"].axis_label = f"{MEASURED} {rec.channel}, {label} ({unit})"
    tips = [("condition", f"{MEASURED} ({tip(rec.name)}, channel {tip(rec.channel)})"),
            ("angle from the first pulse", "@angle{0.00} deg"), (label, f"@w{{{_FORMAT[unit == 'nm']}}} {unit}")]
    if parts["hover"].tooltips != tips:
        parts["hover"].tooltips = tips
    _show(parts, True)


# ---------------------------------------------------------------------------------------------------
# hooks of the spectrum view
# ---------------------------------------------------------------------------------------------------
def add_to_spectrum(view: Any, full: Any, zoom: Any) -> None:
    """In the spectrum view's build: ``spec:measured`` on the full spectrum and ``zoom:measured`` on the zoom,
    each on its own right y axis (added when there is a record)."""
    _later(view, lambda: (
        _attach(full, "line", view.source(f"spec:{MEASURED}", ("f", "amp")), x="f", y="amp", line_width=1.5),
        _attach(zoom, "segment", view.source(f"zoom:{MEASURED}", ("x", "y0", "y1", "line")), x0="x", y0="y0",
                x1="x", y1="y1", line_width=3, line_alpha=0.8)))


def refresh_spectrum(view: Any, res: StudyResult, band: float, window: tuple[float, float], step: float) -> None:
    """In the spectrum view's refresh: the record's spectrum up to ``band`` and its lines in the zoom ``window``
    (drawn ``step``·0.45 right of their frequency, beside the model's dodged lines), in the view's unit."""
    rec: MeasuredRecord | None = view.state.measured
    parts = _parts(view, rec)
    if parts is None:
        return
    full, zoom = parts
    if rec is None:
        view.put(f"spec:{MEASURED}", (None,), lambda: {"f": [], "amp": []})
        view.put(f"zoom:{MEASURED}", (None,), lambda: {"x": [], "y0": [], "y1": [], "line": []})
        _show(full, False)
        _show(zoom, False)
        return
    signal, unit = view.state.signal, view.unit
    label, f, amp = record_spectrum(rec.analysis, signal, unit)
    scale, shown = display_unit(rec.unit)
    amp = amp * scale
    sel = (f > 0) & (f <= band)
    view.put(f"spec:{MEASURED}", (rec, signal, unit, band), lambda: {"f": f[sel], "amp": amp[sel]})
    top = float(amp[sel].max(initial=0.0))
    set_range(full["range"], (0.0, 1.08 * top if top > 0 else 1.0))
    lo, hi = window
    z = (f >= lo) & (f <= hi)
    view.put(f"zoom:{MEASURED}", (rec, signal, unit, lo, hi, step),
             lambda: {"x": f[z] + 0.45 * step, "y0": np.zeros(int(z.sum())), "y1": amp[z], "line": f[z]})
    ztop = float(amp[z].max(initial=0.0))
    set_range(zoom["range"], (0.0, 1.1 * ztop if ztop > 0 else 1.0))
    xu = "Hz" if unit == "Hz" else "order"
    for parts_, field_ in ((full, "@f"), (zoom, "@line")):
        parts_["axis"].axis_label = f"{MEASURED} {rec.channel}, {label} amplitude ({shown})"
        tips = [("condition", f"{MEASURED} ({tip(rec.name)}, channel {tip(rec.channel)})"),
                ("frequency" if unit == "Hz" else "shaft order", f"{field_}{{0.00}} {xu}"),
                (f"{label} amplitude", f"@{'amp' if field_ == '@f' else 'y1'}{{{_FORMAT[shown == 'nm']}}} {shown}")]
        if parts_["hover"].tooltips != tips:
            parts_["hover"].tooltips = tips
        _show(parts_, True)


def comparable(feature: str, rec: MeasuredRecord) -> bool:
    """Whether the record's value of ``feature`` can be set beside the model's: a scale-free feature, or any
    feature when the record is in metres (the model's displacement unit)."""
    return scale_free(feature) or rec.unit.strip() == "m"


def scale_free(feature: str) -> bool:
    """Whether ``feature`` (e.g. ``"RAW-F15"``) is independent of the signal's units (docs/measured.md)."""
    from ...measured_cli import SCALE_FREE

    return int(feature.rsplit("-F", 1)[1]) in SCALE_FREE
