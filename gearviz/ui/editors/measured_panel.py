"""Upload a measured record and set it beside the model: waveform, spectrum, feature trends, damage estimate.

One :class:`MeasuredPanel` per session (its own tab, built when first opened). The record goes through the
core only (:func:`gearviz.measured.read_record`, :func:`gearviz.ordertrack.analyse`,
:func:`gearviz.ordertrack.record_features`, :func:`gearviz.measured_cli.damage_position`); the panel draws:

* the "measured" waveform of the signal chosen in the waveform view (``state.signal``) over one revolution,
  on the session's shared pinion-angle axis (zoom linked with the model's views) but on **its own y axis in
  the file's units** — a measured acceleration is not mixed with the model's displacement in nm;
* its amplitude spectrum against shaft order or Hz, with the mesh harmonics marked;
* the normalised trend (Eq. 20) of the model's top-ranked scale-free features over its conditions, with the
  record's value of each (a line at its height) and the estimated position on the damage scale (median over
  those features, with their range).

The upload is limited to :data:`UPLOAD_LIMIT_BYTES`, checked on the server from the length of the base64 text the
browser sends, before it is decoded (Bokeh's websocket refuses messages over 20 MB anyway), and the record read from
it to :data:`UPLOAD_VALUES` values, checked from the file's headers before anything is loaded or decompressed. The
file's name and its column names are shown as text (:func:`gearviz.ui.session.text.md`), never as markup. Named data
sources (``measured-wave:source``, ``measured-spec:source``, ``measured-marks:source``, ``measured-trend:source``,
``measured-value:source``) for the browser tests.
"""

from __future__ import annotations

import logging
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import panel as pn
import param
from bokeh.models import ColumnDataSource, Range1d

from ...errors import InputError
from ...features import FEATURE_NAMES
from ...measured import FORMATS, Record, check_variation, read_record
from ...measured_cli import SCALE_FREE, comparable_features
from ...ordertrack import Analysis, analyse
from ...ranking import normalised_trend
from ...signals import amplitude_spectrum, order_spectrum
from ..session.text import md
from ..views.curves import SIGNAL_LABELS, condition_color
from ..views.figures import angle_figure, hover, padded, plain_figure, set_range
from ..views.measured_overlay import MEASURED_COLOR, TOP, MeasuredRecord, display_unit, estimate
from .measured_ensemble import MeasuredEnsemble

log = logging.getLogger("gearviz.ui")

__all__ = ["MeasuredPanel", "LimitedFileInput", "UPLOAD_LIMIT_BYTES", "UPLOAD_VALUES"]

#: Largest upload accepted [bytes]: 16 MiB (a 10 s, 50 kHz, 2-channel CSV is ≈ 12 MiB, the WAV 2 MiB).
UPLOAD_LIMIT_BYTES: int = 16 * 2**20
#: Most values read from an upload, all channels together (8 Mi: 64 MiB as float64; a compressed NPZ or MAT file of
#: 16 MiB could otherwise declare gigabytes).
UPLOAD_VALUES: int = 8 * 2**20


class LimitedFileInput(pn.widgets.FileInput):
    """A ``FileInput`` that drops an upload over ``limit`` bytes before decoding it: the browser sends the file as
    base64 text, 4 characters per 3 bytes, so its length gives the size. ``oversize`` counts the uploads dropped and
    ``oversize_bytes`` holds the size of the last one."""

    limit = param.Integer(default=UPLOAD_LIMIT_BYTES, bounds=(1, None), doc="Largest upload kept [bytes]")
    oversize = param.Integer(default=0, doc="Uploads dropped for their size")

    _rename = {**pn.widgets.FileInput._rename, "limit": None, "oversize": None}   # server-side only

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self.oversize_bytes = 0

    def _process_property_change(self, props: dict[str, Any]) -> dict[str, Any]:
        value = props.get("value")
        size = len(value) // 4 * 3 if isinstance(value, str) else 0
        if size > self.limit:
            props = {k: v for k, v in props.items() if k != "value"}
        params = super()._process_property_change(props)
        if size > self.limit:
            self.oversize_bytes = size
            params["value"] = None
            params["oversize"] = self.oversize + 1
        return params


NO_TACH = "(none: constant shaft speed)"

HELP = """**A measured record beside the model.** Upload a record (CSV with a header row and a time column `t`,
WAV, MATLAB v4–v7 `.mat` or NPZ; at most 16 MiB), choose its vibration channel and its tachometer (rising edges,
*N* pulses per revolution) or a constant shaft speed, and *analyse*: it is order-tracked, optionally averaged over
its revolutions (TSA), and split into RAW/RES/DIFF/FSB exactly like the model's conditions (docs/measured.md).
It then appears as one more condition, **measured**, in the model's views — the waveform (first tab), the spectrum
and the feature trend (Feature ranking tab) — on its own y axis in its own units (angle 0 = the first tachometer
pulse, not the model's tooth 0); *remove record* takes it out of every view. Below: the record's details and where
its values of the model's best-ranked scale-free features fall on the model's damage scale."""


def _wrap(theta: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    deg = np.degrees(np.mod(theta - theta[0], 2 * math.pi))
    order = np.argsort(deg, kind="stable")
    return deg[order], y[order]


class MeasuredPanel(pn.viewable.Viewer):
    """Upload, channel choice and the measured record's views (module docstring)."""

    analysis = param.ClassSelector(class_=Analysis, allow_None=True, doc="The analysed record")
    features = param.Array(default=None, allow_None=True, doc="Its 114 features (FEATURE_NAMES order)")
    message = param.String("", doc="Why the last upload or analysis was refused ('' if it was not)")
    unit = param.Selector(default="order", objects=["order", "Hz"], doc="Spectrum axis")

    def __init__(self, state: Any, **params: Any) -> None:
        super().__init__(**params)
        self.state = state
        self._record: Record | None = None
        self._sources: dict[str, ColumnDataSource] = {}
        self._file = LimitedFileInput(accept=",".join(sorted(FORMATS)), multiple=False, label="record",
                                      css_classes=["gv-measured-file"], limit=UPLOAD_LIMIT_BYTES)
        self._fs = pn.widgets.FloatInput(label="sampling rate [Hz] (files without a time column)", value=None,
                                         start=1.0, width=300)
        self._channel = pn.widgets.Select(label="vibration channel", options=[], width=220)
        self._tach = pn.widgets.Select(label="tachometer channel", options=[NO_TACH], width=220)
        self._ppr = pn.widgets.IntInput(label="pulses per revolution", value=1, start=1, end=10000, width=160)
        self._shaft = pn.widgets.FloatInput(label="shaft speed [Hz] (without tachometer)", value=None, start=0.01, width=240)
        self._tsa = pn.widgets.Checkbox(label="time-synchronous average over the revolutions", value=True)
        self._go = pn.widgets.Button(label="analyse", color="primary", width=120, disabled=True,
                                     css_classes=["gv-measured-go"])
        self._unit = pn.widgets.TextInput(label="channel units (as the file has them)", value="", width=220,
                                          placeholder="e.g. m/s², V, g", css_classes=["gv-measured-unit"])
        self._remove = pn.widgets.Button(label="remove record", width=140, disabled=True,
                                         css_classes=["gv-measured-remove"],
                                         description="Take the record out of every view")
        self._remove.on_click(lambda *_: self.remove())
        self._alert = pn.pane.Alert("", alert_type="warning", visible=False, css_classes=["gv-measured-error"],
                                    sizing_mode="stretch_width")
        self._info = pn.pane.Markdown("", css_classes=["gv-measured-info"], sizing_mode="stretch_width")
        self._file.param.watch(self._on_upload, ["value"])
        self._file.param.watch(self._on_oversize, ["oversize"])
        self._fs.param.watch(lambda *_: self._on_upload(), ["value"])
        self._go.on_click(lambda *_: self.run())
        self._figs = self._build()
        self.ensemble = MeasuredEnsemble(state)    # several records: gearviz/ui/editors/measured_ensemble.py
        self.param.watch(lambda *_: self._redraw(), ["analysis", "unit"])
        state.param.watch(lambda *_: self._redraw(), ["signal", "result"])

    # --- input ----------------------------------------------------------------------------------------
    def _refuse(self, text: str) -> None:
        self.message = text
        self._alert.object = md(text)
        self._alert.visible = True

    def _refuse_upload(self, text: str) -> bool:
        """A refused upload: say why, and forget the file loaded before it (*analyse* must not analyse that one under
        the new file's name); the record already analysed stays on screen, named."""
        self._record = None
        self._go.disabled = True
        shown = self.analysis.record.name if self.analysis is not None else None
        self._info.object = (f"The views still show **{md(shown)}**, analysed before." if shown else "")
        self._refuse(text + ". Upload another file")
        return False

    def _too_big(self, filename: str, size: int) -> bool:
        return self._refuse_upload(f"{filename}: {size / 2**20:.1f} MiB is more than the upload limit of "
                                   f"{UPLOAD_LIMIT_BYTES / 2**20:.0f} MiB")

    def _on_oversize(self, *_: Any) -> None:
        self._alert.visible, self.message = False, ""
        self._too_big(self._file.filename or "record", self._file.oversize_bytes)

    def load(self, data: bytes, filename: str) -> bool:
        """Read an uploaded file (its bytes and name); fill the channel choices. False, with a message, if refused."""
        self._alert.visible, self.message = False, ""
        suffix = Path(filename or "").suffix.lower()
        if len(data) > UPLOAD_LIMIT_BYTES:
            return self._too_big(filename, len(data))
        if suffix not in FORMATS:
            return self._refuse_upload(f"{filename}: unknown format {suffix!r}; one of {', '.join(sorted(FORMATS))}")
        try:
            with tempfile.TemporaryDirectory(prefix="gearviz-upload-") as tmp:
                path = Path(tmp) / ("record" + suffix)
                path.write_bytes(data)
                rec = read_record(path, None, self._fs.value or None, max_bytes=UPLOAD_LIMIT_BYTES,
                                  max_values=UPLOAD_VALUES)
        except InputError as e:
            return self._refuse_upload(str(e).replace("record" + suffix, filename))
        except Exception as e:  # noqa: BLE001 - the page must never see a traceback
            log.exception("measured record upload failed")
            return self._refuse_upload(f"{filename} could not be read ({type(e).__name__})")
        rec = Record(name=filename, fmt=rec.fmt, t=rec.t, fs=rec.fs, channels=rec.channels,
                     time_from_file=rec.time_from_file, gaps=rec.gaps)
        self._record = rec
        names = list(rec.channels)
        self._channel.options = names
        self._channel.value = "y1" if "y1" in names else next((n for n in names if not n.lower().startswith(("tach", "angle"))),
                                                              names[0])
        self._tach.options = [NO_TACH, *names]
        self._tach.value = next((n for n in names if n.lower().startswith("tach")), NO_TACH)
        self._unit.value = "m" if "y1" in names and "angle" in names else ""   # a `gearviz simulate` record is in m
        self._go.disabled = False
        self._info.object = (f"**{md(filename)}**: {rec.n} samples at {rec.fs:.6g} Hz ({rec.duration:.3g} s), channels "
                             + ", ".join(f"<code>{md(n)}</code>" for n in names))
        return True

    def _on_upload(self, *_: Any) -> None:
        if self._file.value:
            self.load(self._file.value, self._file.filename or "record")

    def run(self) -> bool:
        """Analyse the loaded record with the chosen options; False, with a message, if refused."""
        rec = self._record
        if rec is None:
            if not self._alert.visible:         # a refused upload's message stays until another file is tried
                self._refuse("upload a record first")
            return False
        self._alert.visible, self.message = False, ""
        tach = None if self._tach.value == NO_TACH else self._tach.value
        shaft = None if tach is not None else self._shaft.value
        angle = "angle" if tach is None and shaft is None and "angle" in rec.channels else None
        try:
            if tach is None and shaft is None and angle is None:
                raise InputError("tachometer", "choose a tachometer channel or give the shaft speed [Hz]")
            check_variation(rec, self._channel.value)
            a = analyse(rec, self._channel.value, tach=tach, pulses_per_rev=self._ppr.value or 1, shaft_hz=shaft,
                        angle=angle, Z1=self.state.scenario.geometry().pinion.Z, tsa=self._tsa.value)
            feats = comparable_features(a.signals, field=rec.field_of(a.channel))
        except InputError as e:
            self._refuse(str(e))
            return False
        except Exception as e:  # noqa: BLE001
            log.exception("measured record analysis failed")
            self._refuse(f"the analysis failed ({type(e).__name__}: {e})")
            return False
        res = self.state.result
        unit = self._unit.value.strip() or "file units"
        rec = MeasuredRecord(analysis=a, channel=a.channel, unit=unit, features=feats)
        if res is not None:
            rec = MeasuredRecord(analysis=a, channel=a.channel, unit=unit, features=feats, position=estimate(rec, res),
                                 result=res)
        self.state.measured = rec       # the model's views draw it as the condition "measured"
        with param.parameterized.batch_call_watchers(self):
            self.features = feats
            self.analysis = a
        self._remove.disabled = False
        return True

    def remove(self) -> None:
        """Take the record out of every view (the model's and this panel's); the upload stays loaded."""
        self.state.measured = None
        with param.parameterized.batch_call_watchers(self):
            self.features = None
            self.analysis = None
        for src in self._sources.values():
            src.data = {c: [] for c in src.data}
        self._info.object = "Record removed from the views; *analyse* shows it again."
        self._remove.disabled = True

    # --- figures --------------------------------------------------------------------------------------
    def _source(self, name: str, columns: tuple[str, ...]) -> ColumnDataSource:
        src = ColumnDataSource({c: [] for c in columns}, name=f"{name}:source")
        self._sources[name] = src
        return src

    def _build(self) -> list[Any]:
        wave = angle_figure(self.state, "measured: upload and analyse a record", 260, "measured (file units)",
                            z=self.state.scenario.geometry().pinion.Z, y_range=Range1d(0.0, 1.0))
        r = wave.line("angle", "w", source=self._source("measured-wave", ("angle", "w")), color=MEASURED_COLOR,
                      line_width=1.5, name="measured-wave")
        wave.add_tools(hover([r], [("pinion angle", "@angle{0.00} deg"), ("value", "@w{0.0000e}")]))
        spec = plain_figure("measured: amplitude spectrum", 260, "pinion shaft order (-)", "amplitude (file units)",
                            x_range=(0.0, 1.0), y_range=(0.0, 1.0))
        spec.vspan("x", source=self._source("measured-marks", ("x",)), line_color="#888888", line_dash="dashed")
        r = spec.line("f", "amp", source=self._source("measured-spec", ("f", "amp")), color=MEASURED_COLOR,
                      line_width=1.5, name="measured-spec")
        spec.add_tools(hover([r], [("x", "@f{0.00}"), ("amplitude", "@amp{0.0000e}")]))
        trend = plain_figure("model's top scale-free features over its conditions (solid, normalised trend Eq. 20) and "
                             "the record's values (dashed)", 300, "damage label (largest pitted-area fraction)",
                             "normalised value (perfect 0, last 1)", tools="save,reset", x_range=(0.0, 1.0),
                             y_range=(-0.2, 1.2))
        model = trend.multi_line("xs", "ys", source=self._source("measured-trend", ("xs", "ys", "feature", "color")),
                                 line_color="color", line_width=2, name="measured-trend", legend_field="feature")
        meas = trend.multi_line("xs", "ys", source=self._source("measured-value", ("xs", "ys", "feature", "color", "value")),
                                line_color="color", line_dash="dashed", line_width=1.5, name="measured-value")
        trend.add_tools(hover([model], [("feature", "@feature")]),
                        hover([meas], [("feature", "@feature"), ("record's value", "@value{0.0000}")]))
        trend.legend.orientation = "horizontal"
        trend.legend.label_text_font_size = "11px"
        trend.legend.location = "bottom_right"
        self._wave, self._spec, self._trend = wave, spec, trend
        return [wave, spec, trend]

    def _redraw(self) -> None:
        a = self.analysis
        if a is None:
            return
        try:
            self._draw_wave(a)
            self._draw_spectrum(a)
            self._draw_trend()
        except Exception:  # noqa: BLE001 - a drawing problem must not take the panel down
            log.exception("measured panel redraw failed")

    def _signal(self, a: Analysis) -> tuple[str, np.ndarray, np.ndarray]:
        """The shown signal over the first revolution: (label, angle [rad], values)."""
        sig, tr = a.signals, a.tracking
        key = self.state.signal
        if key == "y1":
            first = tr.theta < tr.theta[0] + 2 * math.pi
            return f"{a.channel} (mean removed)", tr.theta[first], np.asarray(sig.y_time)[first]
        n = sig.angle.size // sig.n_rev
        return SIGNAL_LABELS[key], sig.angle[:n], np.asarray(sig[key])[:n]

    def _draw_wave(self, a: Analysis) -> None:
        label, th, y = self._signal(a)
        scale, unit = display_unit(self._unit.value)
        deg, w = _wrap(th, y * scale)
        self._sources["measured-wave"].data = {"angle": deg, "w": w}
        set_range(self._wave.y_range, padded(float(w.min()), float(w.max())))
        self._wave.title.text = (f"measured: {label} of {a.record.name}, channel '{a.channel}', over one revolution"
                                 + (" (time-synchronous average)" if a.tsa else ""))
        self._wave.yaxis.axis_label = f"{label} ({unit})"

    def _draw_spectrum(self, a: Analysis) -> None:
        sig = a.signals
        key = "raw" if self.state.signal == "y1" else self.state.signal
        x = np.asarray(sig[key])
        f, amp = order_spectrum(x, sig.n_rev) if self.unit == "order" else amplitude_spectrum(x, sig.fs)
        scale, unit = display_unit(self._unit.value)
        amp = amp * scale
        mesh = float(sig.Z1) if self.unit == "order" else sig.mesh_freq
        band = mesh * 5.5
        sel = f <= band
        self._sources["measured-spec"].data = {"f": f[sel], "amp": amp[sel]}
        self._sources["measured-marks"].data = {"x": mesh * np.arange(1, 6)}
        set_range(self._spec.x_range, (0.0, band))
        top = float(amp[sel][1:].max(initial=0.0))
        set_range(self._spec.y_range, (0.0, 1.08 * top if top > 0 else 1.0))
        self._spec.xaxis.axis_label = "pinion shaft order (-)" if self.unit == "order" else "frequency (Hz)"
        self._spec.title.text = f"measured: amplitude spectrum of {SIGNAL_LABELS[key]} (dashed: mesh harmonics)"
        self._spec.yaxis.axis_label = f"amplitude ({unit})"

    def _draw_trend(self) -> None:
        res, values = self.state.result, self.features
        if res is None or values is None:
            return
        free = [s for s in res.ranking if s.pcc is not None and int(s.feature.rsplit("-F", 1)[1]) in SCALE_FREE][:TOP]
        idx = [FEATURE_NAMES.index(s.feature) for s in free]
        labels = np.asarray(res.labels, dtype=float)
        model = res.mean_features[idx]
        order = np.argsort(labels, kind="stable")
        xs, ys, mx, my, names, colors, vals = [], [], [], [], [], [], []
        lo_x, hi_x = float(labels.min()), float(labels.max())
        for j, (s, m) in enumerate(zip(free, model, strict=True)):
            v = float(values[idx[j]])
            span = m[-1] - m[0]     # Eq. 20 normalises by the first and last condition; the record's value likewise
            xs.append(labels[order].tolist())
            ys.append(normalised_trend(m)[order].tolist())
            mx.append([lo_x, hi_x])
            my.append([float((v - m[0]) / span)] * 2 if span != 0 else [math.nan] * 2)
            names.append(s.feature)
            colors.append(condition_color(j + 1))
            vals.append(v)
        self._sources["measured-trend"].data = {"xs": xs, "ys": ys, "feature": names, "color": colors}
        self._sources["measured-value"].data = {"xs": mx, "ys": my, "feature": names, "color": colors, "value": vals}
        set_range(self._trend.x_range, padded(lo_x, hi_x, 0.04))
        finite = [v for pair in my for v in pair if math.isfinite(v)] + [0.0, 1.0]
        set_range(self._trend.y_range, padded(max(min(finite), -3.0), min(max(finite), 4.0)))
        a = self.analysis
        rec = self.state.measured
        pos = estimate(rec, res) if isinstance(rec, MeasuredRecord) and rec.analysis is a else None
        tr = a.tracking
        self._info.object = (
            f"**{md(a.record.name)}**, channel <code>{md(a.channel)}</code>: {tr.n_rev} whole revolutions at "
            f"{tr.shaft_freq:.5g} Hz mean "
            f"({tr.speed_min:.5g}–{tr.speed_max:.5g} Hz), tracked by {tr.method}"
            + (", time-synchronous average" if a.tsa else "") + f". Angle: {md(a.accuracy)}. "
            "Its values of the model's best-ranked scale-free features: "
            f"{', '.join(f'{n} = {v:.4g}' for n, v in zip(names, vals, strict=True))}. "
            + (pos.text() if pos is not None else "") + " Starred metrics normalised by the record itself.")

    def __panel__(self) -> pn.viewable.Viewable:
        def row(*items: Any) -> pn.FlexBox:   # wraps on a narrow screen (a Row's minimum width is its widgets' sum)
            return pn.FlexBox(*items, flex_wrap="wrap", sizing_mode="stretch_width")
        controls = pn.Column(
            row(self._file, self._fs), row(self._channel, self._unit, self._tach), row(self._ppr, self._shaft),
            row(self._tsa, self._go, self._remove, pn.widgets.RadioButtonGroup.from_param(
                self.param.unit, options={"shaft orders": "order", "Hz": "Hz"}, color="primary",
                variant="outline", width=200)),
            sizing_mode="stretch_width")
        return pn.Column(pn.pane.Markdown(HELP, sizing_mode="stretch_width", css_classes=["gv-help"]), controls,
                         self._alert, self._info, *[pn.pane.Bokeh(f, sizing_mode="stretch_width") for f in self._figs],
                         self.ensemble, sizing_mode="stretch_width", css_classes=["gv-view-measured"])
