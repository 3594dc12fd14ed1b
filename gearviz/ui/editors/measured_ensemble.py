"""Several measured records as the conditions of a propagation of their own, ranked like the model's conditions.

One :class:`MeasuredEnsemble` per session, in the Measured record tab below the single record. Upload several
records at once (one multi-file input), give each its damage label (and, for several runs to failure, its member),
choose the channels as for one record, and *rank the records*: every record is analysed on its own through the
core (:func:`gearviz.ordertrack.analyse`), then :func:`gearviz.ensemble.ensemble_features` gives the features per
record, their ranking over the records (PCC, Spearman, monotonicity; with several members also trendability and
prognosability) and the normalised trends (docs/measured.md, "Run-to-failure ensembles"). On screen:

* a table of the ten best-ranked features of the records beside the ten of the model's study on screen, each
  with its PCC in both rankings (``ensemble-ranking:source``);
* the records with their labels, members, references and tracking (``ensemble-records:source``);
* the normalised trend (Eq. 20) of the records' five best features per member, against the normalised label
  (0 at the member's first record, 1 at its last), with the model's trend of the same features dashed on the
  same scale (``ensemble-trend:source``, ``ensemble-model-trend:source``);
* downloads of ``features.csv`` and ``ranking.csv`` (the same files as ``gearviz features … --out DIR``).

File names and refusals are user text: shown through :func:`~gearviz.ui.session.text.md` or
:class:`~gearviz.ui.session.text.PlainText`,
and in the tables through Bokeh's ``StringFormatter`` (text, never HTML).
"""

from __future__ import annotations

import io
import logging
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import panel as pn
import param
from bokeh.models import ColumnDataSource, DataTable, StringFormatter, TableColumn

from ...ensemble import MAX_RECORDS, Ensemble, check_ensemble, compare_rankings, ensemble_features, features_csv, ranking_csv
from ...errors import InputError
from ...features import FEATURE_NAMES
from ...measured import FORMATS, Record, read_record
from ...ordertrack import Analysis, analyse
from ...palette import condition_color
from ...ranking import normalised_trend
from ..session.text import PlainText, md
from ..views.figures import hover, padded, plain_figure, set_range

log = logging.getLogger("gearviz.ui")

__all__ = ["MeasuredEnsemble", "ENSEMBLE_UPLOAD_LIMIT_BYTES", "MAX_UPLOAD_RECORDS"]

#: Largest upload of all records together [bytes] (Bokeh's websocket refuses messages over 20 MB anyway).
ENSEMBLE_UPLOAD_LIMIT_BYTES: int = 16 * 2**20
#: Most records of one upload.
MAX_UPLOAD_RECORDS: int = min(24, MAX_RECORDS)
NO_TACH = "(none: constant shaft speed)"
TOP_TREND = 5

HELP = """**Several records: a run-to-failure ensemble.** Upload several records at once (the same formats; at most
16 MiB together), give each its **damage label** (a number that grows with the damage: a pitted-area fraction,
hours run, …) and, if they come from several runs to failure, its **member** (the run's name). *Rank the records*
analyses each one on its own (sampling rates and lengths may differ), normalises the starred metrics by each member's
lowest-labelled record, and ranks the 114 features over the records as the model ranks them over its conditions:
below, the records' best features beside the model's, the records and their trends (docs/measured.md)."""


def _fmt(v: float | None) -> str:
    return "—" if v is None or not np.isfinite(v) else f"{v:.3f}"


def _table(source: ColumnDataSource, columns: list[tuple[str, str, int]], height: int, css: str) -> DataTable:
    cols = [TableColumn(field=f, title=t, width=w, formatter=StringFormatter()) for f, t, w in columns]
    return DataTable(source=source, columns=cols, height=height, sizing_mode="stretch_width", index_position=None,
                     sortable=False, reorderable=False, css_classes=[css])


class MeasuredEnsemble(pn.viewable.Viewer):
    """The ensemble's upload, labels, options, ranking table, records and trends (module docstring)."""

    ensemble = param.ClassSelector(class_=Ensemble, allow_None=True, doc="The ranked records")
    message = param.String("", doc="Why the last upload or ranking was refused ('' if it was not)")

    def __init__(self, state: Any, **params: Any) -> None:
        super().__init__(**params)
        self.state = state
        self._records: list[Record] = []
        self._analyses: list[Analysis] = []
        self._unit_used = "file units"
        self._files = pn.widgets.FileInput(accept=",".join(sorted(FORMATS)), multiple=True, css_classes=["gv-ensemble-files"])
        self._files.param.watch(self._on_upload, ["value"])
        self._rows = pn.Column(sizing_mode="stretch_width", css_classes=["gv-ensemble-rows"])
        self._labels: list[pn.widgets.FloatInput] = []
        self._members: list[pn.widgets.TextInput] = []
        self._fs = pn.widgets.FloatInput(label="sampling rate [Hz] (files without a time column)", value=None, start=1.0,
                                         width=300)
        self._channel = pn.widgets.Select(label="vibration channel", options=[], width=220)
        self._tach = pn.widgets.Select(label="tachometer channel", options=[NO_TACH], width=220)
        self._ppr = pn.widgets.IntInput(label="pulses per revolution", value=1, start=1, end=10000, width=160)
        self._shaft = pn.widgets.FloatInput(label="shaft speed [Hz] (without tachometer)", value=None, start=0.01, width=240)
        self._tsa = pn.widgets.Checkbox(label="time-synchronous average over the revolutions", value=True,
                                        css_classes=["gv-ensemble-tsa"])
        self._unit = pn.widgets.TextInput(label="channel units", value="", width=180, placeholder="e.g. m/s², V")
        self._go = pn.widgets.Button(label="rank the records", color="primary", width=160, disabled=True,
                                     css_classes=["gv-ensemble-go"])
        self._go.on_click(lambda *_: self.run())
        self._alert = pn.pane.Alert("", alert_type="warning", visible=False, css_classes=["gv-ensemble-error"],
                                    sizing_mode="stretch_width")
        self._info = pn.pane.Markdown("", css_classes=["gv-ensemble-info"], sizing_mode="stretch_width")
        self._downloads = [pn.widgets.FileDownload(callback=lambda k=k: self._csv(k), filename=f"{k}.csv",
                                                   label=f"download {k}.csv", color="default", width=200,
                                                   embed=False, disabled=True, css_classes=[f"gv-ensemble-{k}"])
                           for k in ("ranking", "features")]
        self._sources: dict[str, ColumnDataSource] = {}
        self._build()
        self._doc = pn.state.curdoc                                  # the session's document (None in process)
        state.param.watch(self._on_result, ["result"])              # the model's ranking beside the records'

    # --- upload ---------------------------------------------------------------------------------------
    def _refuse(self, text: str) -> bool:
        self.message = text
        self._alert.object = md(text)
        self._alert.visible = True
        return False

    def load(self, files: list[tuple[bytes, str]]) -> bool:
        """Read uploaded records (bytes and name each); one label and member row per record. False, with a message
        naming the file, if one is refused (then none is kept)."""
        self._alert.visible, self.message = False, ""
        self._records, self._go.disabled = [], True
        self._clear()
        if not 3 <= len(files) <= MAX_UPLOAD_RECORDS:
            return self._refuse(f"{len(files)} record{'s' if len(files) != 1 else ''} uploaded: give 3 to "
                                f"{MAX_UPLOAD_RECORDS} records at once (a ranking needs at least 3)")
        total = sum(len(d) for d, _ in files)
        if total > ENSEMBLE_UPLOAD_LIMIT_BYTES:
            return self._refuse(f"{total / 2**20:.1f} MiB uploaded, more than the limit of "
                                f"{ENSEMBLE_UPLOAD_LIMIT_BYTES / 2**20:.0f} MiB for all records together")
        names = [n for _, n in files]
        dup = next((n for n in names if names.count(n) > 1), None)
        if dup is not None:
            return self._refuse(f"two records are named {dup}: give each record its own file name")
        recs = []
        for data, name in files:
            rec = self._read(data, name)
            if rec is None:
                return False
            recs.append(rec)
        self._records = recs
        common = [c for c in recs[0].channels if all(c in r.channels for r in recs[1:])]
        if not common:
            return self._refuse("the records have no channel name in common: the same channel is analysed in each")
        self._channel.options = common
        self._channel.value = "y1" if "y1" in common else next(
            (n for n in common if not n.lower().startswith(("tach", "angle"))), common[0])
        self._tach.options = [NO_TACH, *common]
        self._tach.value = next((n for n in common if n.lower().startswith("tach")), NO_TACH)
        if not self._unit.value.strip() and "y1" in common and "angle" in common:
            self._unit.value = "m"                    # `gearviz simulate` records are in m
        self._labels = [pn.widgets.FloatInput(value=float(i), width=140, css_classes=["gv-ensemble-label"])
                        for i in range(len(recs))]
        self._members = [pn.widgets.TextInput(value="", width=140, placeholder="one run", css_classes=["gv-ensemble-member"])
                         for _ in recs]
        head = pn.Row(PlainText(value="record", width=280), PlainText(value="damage label", width=140),
                      PlainText(value="member (run)", width=140))
        self._rows[:] = [head, *[pn.Row(PlainText(value=r.name, width=280, css_classes=["gv-ensemble-name"]), lab, mem)
                                 for r, lab, mem in zip(recs, self._labels, self._members, strict=True)]]
        self._go.disabled = False
        self._info.object = (f"{len(recs)} records loaded: give each its damage label (and member, for several runs), "
                             "then *rank the records*.")
        return True

    def _clear(self) -> None:
        """Forget the ranked records (a new upload replaces them): empty tables and trends, no downloads."""
        self.ensemble, self._analyses = None, []
        for src in self._sources.values():
            src.data = {c: [] for c in src.data}
        for d in self._downloads:
            d.disabled = True
        self._rows[:] = []

    def _read(self, data: bytes, name: str) -> Record | None:
        suffix = Path(name or "").suffix.lower()
        if suffix not in FORMATS:
            return self._refuse(f"{name}: unknown format {suffix!r}; one of {', '.join(sorted(FORMATS))}") or None
        try:
            with tempfile.TemporaryDirectory(prefix="gearviz-ensemble-") as tmp:
                path = Path(tmp) / ("record" + suffix)
                path.write_bytes(data)
                rec = read_record(path, None, self._fs.value or None, max_bytes=ENSEMBLE_UPLOAD_LIMIT_BYTES)
        except InputError as e:
            return self._refuse(str(e).replace("record" + suffix, name)) or None
        except Exception as e:  # noqa: BLE001 - the page must never see a traceback
            log.exception("ensemble upload failed")
            return self._refuse(f"{name} could not be read ({type(e).__name__})") or None
        return Record(name=name, fmt=rec.fmt, t=rec.t, fs=rec.fs, channels=rec.channels,
                      time_from_file=rec.time_from_file)

    def _on_upload(self, *_: Any) -> None:
        values, names = self._files.value, self._files.filename
        if values:
            values = values if isinstance(values, list) else [values]
            names = names if isinstance(names, list) else [names]
            self.load(list(zip(values, names, strict=True)))

    # --- ranking --------------------------------------------------------------------------------------
    def set_labels(self, labels: list[float], members: list[str] | None = None) -> None:
        """Fill the label (and member) inputs, as typing them does."""
        for w, v in zip(self._labels, labels, strict=True):
            w.value = float(v)
        for w, m in zip(self._members, members or [""] * len(self._members), strict=True):
            w.value = m

    def run(self) -> bool:
        """Analyse every loaded record and rank the features over them; False, with a message, if refused."""
        recs = self._records
        if not recs:
            return self._refuse("upload 3 or more records first")
        self._alert.visible, self.message = False, ""
        tach = None if self._tach.value == NO_TACH else self._tach.value
        shaft = None if tach is not None else self._shaft.value
        angle = "angle" if tach is None and shaft is None and all("angle" in r.channels for r in recs) else None
        z1 = self.state.scenario.geometry().pinion.Z
        try:
            if tach is None and shaft is None and angle is None:
                raise InputError("tachometer", "choose a tachometer channel or give the shaft speed [Hz]")
            labels = []
            for r, w in zip(recs, self._labels, strict=True):
                if w.value is None:
                    raise InputError(f"{r.name}, damage label", "give a number")
                labels.append(float(w.value))
            members = [w.value.strip() for w in self._members]
            if len(set(members)) > 1 and "" in members:
                bad = recs[members.index("")].name
                raise InputError(f"{bad}, member", "give every record a member, or none (one run)")
            members = members if len(set(members)) > 1 else None
            check_ensemble([r.name for r in recs], labels, members, "damage label", "member")
            analyses = []
            for r in recs:
                try:
                    analyses.append(analyse(r, self._channel.value, tach=tach, pulses_per_rev=self._ppr.value or 1,
                                            shaft_hz=shaft, angle=angle, Z1=z1, tsa=self._tsa.value))
                except InputError as e:
                    raise (e if r.name in e.field or r.name in e.message
                           else InputError(f"{r.name}, {e.field}", e.message)) from None
            ens = ensemble_features(analyses, labels, members)
        except InputError as e:
            return self._refuse(str(e))
        except Exception as e:  # noqa: BLE001
            log.exception("ensemble ranking failed")
            return self._refuse(f"the ranking failed ({type(e).__name__})")
        self._analyses = analyses
        self._unit_used = self._unit.value.strip() or "file units"
        self.ensemble = ens
        for d in self._downloads:
            d.disabled = False
        self._draw()
        return True

    def _csv(self, kind: str) -> io.BytesIO:
        ens = self.ensemble
        try:
            text = "" if ens is None else (ranking_csv if kind == "ranking" else features_csv)(ens, self._unit_used)
        except Exception as e:  # noqa: BLE001 - a download never shows a traceback
            log.exception("ensemble download failed")
            text = f"download failed ({type(e).__name__})\n"
        return io.BytesIO(text.encode("utf-8"))

    # --- views ----------------------------------------------------------------------------------------
    def _source(self, name: str, columns: tuple[str, ...]) -> ColumnDataSource:
        src = ColumnDataSource({c: [] for c in columns}, name=f"{name}:source")
        self._sources[name] = src
        return src

    def _build(self) -> None:
        rank = self._source("ensemble-ranking", ("rank", "feature", "pcc", "pcc_in_model", "model_feature", "model_pcc",
                                                 "model_pcc_in_records"))
        self._rank_table = _table(rank, [("rank", "rank", 40), ("feature", "records: feature", 110),
                                         ("pcc", "PCC", 60), ("pcc_in_model", "its PCC in the model", 120),
                                         ("model_feature", "model: feature", 110), ("model_pcc", "PCC", 60),
                                         ("model_pcc_in_records", "its PCC in the records", 130)], 300,
                                  "gv-ensemble-ranking")
        recs = self._source("ensemble-records", ("file", "member", "label", "reference", "tracking"))
        self._rec_table = _table(recs, [("file", "record", 200), ("member", "member", 80), ("label", "label", 70),
                                        ("reference", "starred metrics by", 160), ("tracking", "tracking", 300)], 200,
                                 "gv-ensemble-records")
        fig = plain_figure("records' best features: normalised trend (Eq. 20) per member (solid) and the model's "
                           "(dashed)", 320, "normalised damage label (member's first record 0, last 1)",
                           "normalised value (first 0, last 1)", tools="save,reset", x_range=(-0.04, 1.04),
                           y_range=(-0.2, 1.2))
        rec = fig.multi_line("xs", "ys", source=self._source("ensemble-trend", ("xs", "ys", "feature", "member", "color")),
                             line_color="color", line_width=2, legend_field="feature", name="ensemble-trend")
        mod = fig.multi_line("xs", "ys", source=self._source("ensemble-model-trend", ("xs", "ys", "feature", "color")),
                             line_color="color", line_dash="dashed", line_width=1.5, name="ensemble-model-trend")
        fig.add_tools(hover([rec], [("feature", "@feature"), ("member", "@member")]),
                      hover([mod], [("model", "@feature")]))
        fig.legend.orientation = "horizontal"
        fig.legend.label_text_font_size = "11px"
        fig.legend.location = "bottom_right"
        self._trend = fig

    def _on_result(self, *_: Any) -> None:
        """A new model result may be set off the session's loop (the edit pool): redraw on the loop, under the
        document's lock, as every write to a served document must be."""
        # the document captured when the panel was built, else the one its sources were added to (a tab built
        # when first shown may be built where no current document is set)
        doc = self._doc or next((src.document for src in self._sources.values() if src.document is not None), None)
        if doc is not None and doc.session_context is not None:
            doc.add_next_tick_callback(self._draw)
        else:
            self._draw()

    def _draw(self) -> None:
        ens, res = self.ensemble, self.state.result
        if ens is None:
            return
        try:
            model = res.ranking if res is not None else []
            rows = compare_rankings(ens.ranking, model)
            self._sources["ensemble-ranking"].data = {
                "rank": [str(r.rank) for r in rows], "feature": [r.feature for r in rows],
                "pcc": [_fmt(r.pcc) for r in rows], "pcc_in_model": [_fmt(r.pcc_in_model) for r in rows],
                "model_feature": [r.model_feature or "—" for r in rows], "model_pcc": [_fmt(r.model_pcc) for r in rows],
                "model_pcc_in_records": [_fmt(r.model_pcc_in_records) for r in rows]}
            self._rec_table.height = min(420, 32 + 26 * len(ens.names))
            self._sources["ensemble-records"].data = {
                "file": list(ens.names), "member": [m or "—" for m in ens.members],
                "label": [f"{v:.4g}" for v in ens.labels], "reference": list(ens.references),
                "tracking": [f"{a.tracking.n_rev} rev. at {a.tracking.shaft_freq:.4g} Hz, {a.record.fs:.5g} Hz sampling, "
                             f"{a.tracking.method}" for a in self._analyses]}
            self._draw_trend(ens, res)
            top = [s for s in ens.ranking if s.pcc is not None][:3]
            same = sum(r.feature == r.model_feature for r in rows)
            self._info.object = (
                f"**{len(ens.names)} records ranked** against their labels"
                + (f", {len(ens.member_names)} members ({', '.join(md(m) for m in ens.member_names)}): "
                   "trendability and prognosability in ranking.csv" if ens.prognostics is not None else "")
                + ". Best: " + ", ".join(f"{s.feature} (PCC {s.pcc:.3f})" for s in top)
                + (f". {same} of the top {len(rows)} ranks hold the same feature as the model's study on screen"
                   if res is not None else "") + ".")
        except Exception:  # noqa: BLE001 - a drawing problem must not take the panel down
            log.exception("ensemble redraw failed")

    def _draw_trend(self, ens: Ensemble, res: Any) -> None:
        top = [s.feature for s in ens.ranking if s.pcc is not None][:TOP_TREND]
        xs, ys, feats, mems, colors = [], [], [], [], []
        for k, f in enumerate(top):
            j = FEATURE_NAMES.index(f)
            for m in ens.member_names:
                idx = ens.member_order(m)
                lab = ens.labels[idx]
                xs.append(((lab - lab[0]) / (lab[-1] - lab[0]) if lab[-1] != lab[0] else np.zeros(lab.size)).tolist())
                ys.append(ens.trend[j, idx].tolist())
                feats.append(f)
                mems.append(m or "—")
                colors.append(condition_color(k + 1))
        self._sources["ensemble-trend"].data = {"xs": xs, "ys": ys, "feature": feats, "member": mems, "color": colors}
        mx, my, mf, mc = [], [], [], []
        if res is not None:
            lab = np.asarray(res.labels, dtype=float)
            order = np.argsort(lab, kind="stable")
            x = (lab[order] - lab[order][0]) / (lab[order][-1] - lab[order][0])
            for k, f in enumerate(top):
                v = res.mean_features[FEATURE_NAMES.index(f)][order]
                if v[-1] != v[0]:
                    mx.append(x.tolist())
                    my.append(normalised_trend(v).tolist())
                    mf.append(f)
                    mc.append(condition_color(k + 1))
        self._sources["ensemble-model-trend"].data = {"xs": mx, "ys": my, "feature": mf, "color": mc}
        finite = [v for line in ys + my for v in line if np.isfinite(v)] + [0.0, 1.0]
        set_range(self._trend.y_range, padded(max(min(finite), -3.0), min(max(finite), 4.0)))

    def __panel__(self) -> pn.viewable.Viewable:
        def row(*items: Any) -> pn.FlexBox:
            return pn.FlexBox(*items, flex_wrap="wrap", sizing_mode="stretch_width")
        controls = pn.Column(row(self._files, self._fs), self._rows,
                             row(self._channel, self._unit, self._tach, self._ppr, self._shaft),
                             row(self._tsa, self._go, *self._downloads), sizing_mode="stretch_width")
        return pn.Column(pn.pane.Markdown(HELP, sizing_mode="stretch_width", css_classes=["gv-help"]), controls,
                         self._alert, self._info, pn.pane.Bokeh(self._rank_table, sizing_mode="stretch_width"),
                         pn.pane.Bokeh(self._rec_table, sizing_mode="stretch_width"),
                         pn.pane.Bokeh(self._trend, sizing_mode="stretch_width"),
                         sizing_mode="stretch_width", css_classes=["gv-view-ensemble"])
