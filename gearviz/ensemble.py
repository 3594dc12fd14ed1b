"""Run-to-failure ensembles of measured records: labels, members, features per record, ranking and trends.

Several measured records of one gearbox (or of several) taken as its damage grows are the *conditions of a
propagation of their own*, as the model's perfect → slight → moderate → severe (docs/measured.md, "Run-to-failure
ensembles"). Each record is analysed on its own (:func:`gearviz.ordertrack.analyse`; sampling rates and record
lengths may differ between records), then:

* its 114 features (:func:`gearviz.ordertrack.record_features`), the starred gear metrics normalised by the
  record with the lowest label of its member (the member's healthy start, as the model's first condition), or by
  one given reference record;
* the ranking over all records against their damage labels (:func:`gearviz.ranking.rank_features`: PCC,
  Eq. 19 of the paper; Spearman's ρ; monotonicity in label order, Coble & Hines 2009), the features zero by
  construction left unscored (:func:`gearviz.pipeline.negligible_features`);
* with several *members* (runs to failure), the prognostic metrics of :mod:`gearviz.prognostics` over them
  (mean monotonicity, trendability, prognosability; Coble & Hines 2009);
* the normalised trend (Eq. 20) of every feature per record, from the member's first to its last record in label
  order.

A member is one run: its records in lifetime order, which is taken to be the order of their labels. The labels
are numbers that grow with the damage (a pitted-area fraction, hours run, a crack length); only their order and
spacing matter to the ranking.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .errors import InputError, excerpt, parse_float
from .features import FEATURE_NAMES, feature_info
from .ordertrack import Analysis, record_features
from .pipeline import negligible_features
from .prognostics import prognostic_metrics
from .ranking import FeatureScore, normalised_trend, rank_features

__all__ = ["MIN_RECORDS", "MAX_RECORDS", "MAX_LABELS_FILE_BYTES", "Ensemble", "LabelRow", "parse_labels",
           "parse_members", "read_labels_file", "check_ensemble", "ensemble_features", "feature_unit",
           "features_csv", "ranking_csv", "compare_rankings", "ComparisonRow"]

#: Fewest records of an ensemble: a correlation over fewer than 3 conditions means nothing.
MIN_RECORDS: int = 3
#: Most records of one ensemble (each is analysed whole; the dashboard's upload has the same bound).
MAX_RECORDS: int = 200
#: Largest labels file read [bytes].
MAX_LABELS_FILE_BYTES: int = 1 * 2**20
#: Longest member name [characters].
MAX_MEMBER_CHARS: int = 40

_PROGNOSTIC = ("monotonicity", "trendability", "prognosability")


# --------------------------------------------------------------------------------------------------
# labels and members
# --------------------------------------------------------------------------------------------------
def _number(text: str, field: str, where: str) -> float:
    return parse_float(field, text, where=where, hint="; labels are numbers that grow with the damage, e.g. 0,0.1,0.3,0.6")


def parse_labels(text: str, n_records: int | None = None, field: str = "--labels") -> NDArray[np.float64]:
    """Comma-separated damage labels (``"0,0.1,0.3,0.6"``) as floats, one per record.

    Refused (:class:`InputError` naming ``field``): an item that is not a finite number (its position said), a count
    other than ``n_records`` (when given), fewer than :data:`MIN_RECORDS`, all labels equal.
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError(field, "give one damage label per record, separated by commas, e.g. 0,0.1,0.3,0.6")
    items = text.split(",")
    if len(items) > MAX_RECORDS:
        raise InputError(field, f"{len(items)} labels; at most {MAX_RECORDS} records are analysed at once")
    values = np.array([_number(s, field, f"label {i + 1}") for i, s in enumerate(items)], dtype=float)
    return _check_values(values, n_records, field)


def _check_values(values: NDArray[np.float64], n_records: int | None, field: str) -> NDArray[np.float64]:
    if n_records is not None and values.size != n_records:
        raise InputError(field, f"{values.size} label{'s' if values.size != 1 else ''} for {n_records} "
                                f"record{'s' if n_records != 1 else ''}: give one label per record")
    if values.size < MIN_RECORDS:
        raise InputError(field, f"{values.size} record{'s' if values.size != 1 else ''}: a ranking needs at least "
                                f"{MIN_RECORDS} records with their labels")
    if values.max() == values.min():
        raise InputError(field, f"all labels are equal ({values[0]:g}): the correlation with them is undefined")
    return values


def _member_name(text: str, field: str, where: str) -> str:
    name = text.strip()
    if not name or len(name) > MAX_MEMBER_CHARS:
        raise InputError(field, f"{where}: a member name must be a non-empty text of at most {MAX_MEMBER_CHARS} "
                                f"characters, got {excerpt(name)}")
    return name


def parse_members(text: str, n_records: int, field: str = "--members") -> tuple[str, ...]:
    """Comma-separated member names (``"a,a,a,b,b,b"``), one per record: the run each record belongs to."""
    if not isinstance(text, str) or not text.strip():
        raise InputError(field, "give one member name per record, separated by commas, e.g. a,a,a,b,b,b")
    items = text.split(",")
    if len(items) != n_records:
        raise InputError(field, f"{len(items)} member name{'s' if len(items) != 1 else ''} for {n_records} "
                                f"record{'s' if n_records != 1 else ''}: give one per record")
    return tuple(_member_name(s, field, f"member {i + 1}") for i, s in enumerate(items))


@dataclass(frozen=True)
class LabelRow:
    """One row of a labels file: the record's path (as written), its label and its member (``""``: none given)."""

    file: str
    label: float
    member: str = ""


def read_labels_file(path: str | Path) -> list[LabelRow]:
    """A labels file: a CSV with the header ``file,label`` or ``file,label,member`` (any order, any case), then one
    row per record. Each error names the file, the column and the line."""
    p = Path(path)
    name = p.name
    if not p.is_file():
        raise InputError(str(path), "no such labels file (a CSV of file,label[,member] rows)")
    if p.stat().st_size > MAX_LABELS_FILE_BYTES:
        raise InputError(name, f"a labels file of more than {MAX_LABELS_FILE_BYTES // 2**20} MiB")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(name, "the labels file is not UTF-8 text") from None
    rows = [r for r in csv.reader(io.StringIO(text)) if any(c.strip() for c in r)]
    if not rows:
        raise InputError(name, "the labels file is empty: write a header file,label[,member], then one row per record")
    head = [c.strip().lower() for c in rows[0]]
    if "file" not in head or "label" not in head or any(c not in ("file", "label", "member") for c in head) \
            or len(set(head)) != len(head):
        raise InputError(name, f"the first line must be the header file,label[,member], got {excerpt(','.join(rows[0]))}")
    col = {c: head.index(c) for c in head}
    out = []
    for line, r in enumerate(rows[1:], 2):
        if len(r) != len(head):
            raise InputError(name, f"line {line} has {len(r)} fields, the header {len(head)}")
        file = r[col["file"]].strip()
        if not file:
            raise InputError(f"{name}, column 'file'", f"line {line}: empty file name")
        label = _number(r[col["label"]], f"{name}, column 'label'", f"line {line}")
        member = _member_name(r[col["member"]], f"{name}, column 'member'", f"line {line}") if "member" in col else ""
        out.append(LabelRow(file, label, member))
    files = [r.file for r in out]
    dup = next((f for f in files if files.count(f) > 1), None)
    if dup is not None:
        raise InputError(f"{name}, column 'file'", f"{excerpt(dup)} is listed twice")
    _check_values(np.array([r.label for r in out]), None, f"{name}, column 'label'")
    return out


def check_ensemble(names: Sequence[str], labels: Sequence[float], members: Sequence[str] | None = None,
                   labels_field: str = "--labels", members_field: str = "--members") -> tuple[NDArray, tuple[str, ...]]:
    """The labels (one per record, finite, not all equal, at least :data:`MIN_RECORDS`) and the members (one per
    record; ``None``: all records one member ``""``; every member of several needs at least 2 records: its start
    and its end)."""
    n = len(names)
    y = np.asarray(labels, dtype=float)
    if y.ndim != 1 or not np.all(np.isfinite(y)):
        raise InputError(labels_field, "every label must be a finite number")
    y = _check_values(y, n, labels_field)
    mem = tuple("" for _ in names) if members is None else tuple(members)
    if len(mem) != n:
        raise InputError(members_field, f"{len(mem)} member names for {n} records: give one per record")
    groups = list(dict.fromkeys(mem))
    if len(groups) > 1:
        for g in groups:
            k = mem.count(g)
            if k < 2:
                raise InputError(members_field, f"member {excerpt(g)} has {k} record; each member (one run to "
                                                "failure) needs at least 2, its start and its end")
    return y, mem


# --------------------------------------------------------------------------------------------------
# the ensemble
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Ensemble:
    """Features, ranking and trends of an ensemble of records (module docstring).

    Attributes
    ----------
    names, labels, members
        Per record, in the order given: its name (the file's), damage label and member (``""`` if one run).
    references
        Per record, the name of the record whose variance normalised its starred metrics.
    features
        (114, n) the features, rows in :data:`gearviz.features.FEATURE_NAMES` order (may be non-finite).
    trend
        (114, n) the normalised trend (Eq. 20) per record, within its member: 0 at its lowest label, 1 at its
        highest (NaN where the feature does not change between them).
    ranking
        :class:`~gearviz.ranking.FeatureScore` per feature, sorted by |PCC| over all records (unscored last).
    prognostics
        With several members: ``{"monotonicity", "trendability", "prognosability"}`` → (114,) arrays over the
        members (NaN for a feature not finite in every record or zero by construction); ``None`` with one member.
    """

    names: tuple[str, ...]
    labels: NDArray[np.float64]
    members: tuple[str, ...]
    references: tuple[str, ...]
    features: NDArray[np.float64]
    trend: NDArray[np.float64]
    ranking: tuple[FeatureScore, ...]
    prognostics: dict[str, NDArray[np.float64]] | None

    @property
    def member_names(self) -> tuple[str, ...]:
        """The members in order of first appearance."""
        return tuple(dict.fromkeys(self.members))

    def member_order(self, member: str) -> NDArray[np.int64]:
        """Indices of ``member``'s records in lifetime (label) order."""
        idx = np.array([i for i, m in enumerate(self.members) if m == member], dtype=np.int64)
        return idx[np.argsort(self.labels[idx], kind="stable")]


def ensemble_features(analyses: Sequence[Analysis], labels: Sequence[float], members: Sequence[str] | None = None,
                      reference: Analysis | None = None, names: Sequence[str] | None = None) -> Ensemble:
    """Features per record, their ranking over the records, the prognostic metrics and trends (module docstring).

    ``analyses`` are the records, each order-tracked and decomposed on its own; ``names`` default to their
    file names. ``reference``: one healthy record for every starred metric (default: each member's
    lowest-labelled record).
    """
    names = tuple(a.record.name for a in analyses) if names is None else tuple(names)
    y, mem = check_ensemble(names, labels, members)
    n = len(names)
    ref_of = [0] * n
    for g in dict.fromkeys(mem):
        idx = [i for i in range(n) if mem[i] == g]
        first = idx[int(np.argmin(y[idx]))]         # the lowest label; the first such record on a tie
        for i in idx:
            ref_of[i] = first
    feats = np.empty((len(FEATURE_NAMES), n))
    for i, a in enumerate(analyses):
        ref = reference if reference is not None else analyses[ref_of[i]]
        feats[:, i] = record_features(a.signals, ref.signals)
    refs = tuple(reference.record.name if reference is not None else names[ref_of[i]] for i in range(n))
    zero = negligible_features(feats[None])
    ranking = rank_features(FEATURE_NAMES, feats, y, zero)
    trend = np.full_like(feats, np.nan)
    runs = []
    for g in dict.fromkeys(mem):
        idx = np.array([i for i in range(n) if mem[i] == g])
        idx = idx[np.argsort(y[idx], kind="stable")]
        v = feats[:, idx]
        trend[:, idx] = normalised_trend(v)        # Eq. 20 within the member
        runs.append(v)
    prog = None
    if len(runs) > 1:
        ok = np.all(np.isfinite(feats), axis=1) & ~zero
        prog = {k: np.full(len(FEATURE_NAMES), np.nan) for k in _PROGNOSTIC}
        if ok.any():
            for k, val in prognostic_metrics([r[ok] for r in runs]).items():
                prog[k][ok] = val
    return Ensemble(names=names, labels=y, members=mem, references=refs, features=feats, trend=trend,
                    ranking=tuple(ranking), prognostics=prog)


# --------------------------------------------------------------------------------------------------
# CSV and the comparison with the model
# --------------------------------------------------------------------------------------------------
def feature_unit(name: str, unit: str = "m") -> str:
    """The unit of feature ``name`` for a channel in ``unit`` (the model's: m): ``unit``, its powers (F7, F19, F20),
    Hz (F24–F26) or "dimensionless"."""
    base = feature_info(name)[1].unit
    if base == "-":
        return "dimensionless"
    if base == "Hz":
        return "Hz"
    u = unit.strip() or "file units"
    power = base[1:]                                    # "", "²", "³", "⁴"
    if power and re.search(r"[\s/*·^]", u):
        u = f"({u})"
    return u + power


def _num(v: float | None) -> str:
    return "" if v is None or not math.isfinite(v) else repr(float(v))


def features_csv(ens: Ensemble, unit: str = "m") -> str:
    """One row per record × feature: ``file, member, label, reference, feature, signal, indicator, unit, value,
    trend`` (the normalised trend within the member; empty where undefined). ``unit`` is the channel's."""
    out = io.StringIO()
    w = csv.writer(out)
    w.writerow(["file", "member", "label", "reference", "feature", "signal", "indicator", "unit", "value", "trend"])
    for i, name in enumerate(ens.names):
        for j, f in enumerate(FEATURE_NAMES):
            signal, ind = feature_info(f)
            w.writerow([name, ens.members[i], repr(float(ens.labels[i])), ens.references[i], f, signal, ind.name,
                        feature_unit(f, unit), _num(ens.features[j, i]), _num(ens.trend[j, i])])
    return out.getvalue()


def ranking_csv(ens: Ensemble, unit: str = "m") -> str:
    """The ranking: ``rank, feature, signal, indicator, unit, pcc, spearman, monotonicity`` (over all records in
    label order), then with several members ``member_monotonicity, trendability, prognosability``
    (:mod:`gearviz.prognostics`; empty with one member), and ``reason`` for an unscored feature."""
    out = io.StringIO()
    w = csv.writer(out)
    w.writerow(["rank", "feature", "signal", "indicator", "unit", "pcc", "spearman", "monotonicity",
                "member_monotonicity", "trendability", "prognosability", "reason"])
    for k, s in enumerate(ens.ranking, 1):
        signal, ind = feature_info(s.feature)
        j = FEATURE_NAMES.index(s.feature)
        prog = ["", "", ""] if ens.prognostics is None else [_num(ens.prognostics[m][j]) for m in _PROGNOSTIC]
        w.writerow([k, s.feature, signal, ind.name, feature_unit(s.feature, unit), _num(s.pcc), _num(s.spearman),
                    _num(s.monotonicity), *prog, s.reason])
    return out.getvalue()


@dataclass(frozen=True)
class ComparisonRow:
    """Rank ``rank`` of the records' ranking beside the same rank of the model's, and each feature's PCC in the
    other ranking (``None``: unscored there)."""

    rank: int
    feature: str
    pcc: float | None
    pcc_in_model: float | None
    model_feature: str
    model_pcc: float | None
    model_pcc_in_records: float | None


def _pcc(s: FeatureScore) -> float | None:
    return s.pcc_mean if s.pcc_mean is not None else s.pcc


def compare_rankings(records: Sequence[FeatureScore], model: Sequence[FeatureScore], top: int = 10) -> list[ComparisonRow]:
    """The ``top`` ranks of the records' ranking and of the model's side by side (a model study's PCC is its mean
    over noise seeds)."""
    rec = {s.feature: s.pcc for s in records}
    mod = {s.feature: _pcc(s) for s in model}
    r_top = [s for s in records if s.pcc is not None][:top]
    m_top = [s for s in model if s.pcc is not None][:top]
    rows = []
    for k in range(max(len(r_top), len(m_top))):
        r = r_top[k] if k < len(r_top) else None
        m = m_top[k] if k < len(m_top) else None
        rows.append(ComparisonRow(k + 1, r.feature if r else "", r.pcc if r else None,
                                  mod.get(r.feature) if r else None, m.feature if m else "", _pcc(m) if m else None,
                                  rec.get(m.feature) if m else None))
    return rows
