"""The dashboard's CSV downloads: the 114 features per condition and the ranking, with names and units.

Every feature row carries its signal (RAW/RES/DIFF/FSB), the indicator's name (docs/model.md §7, paper Table 3:
"standard deviation", "FM4", …) and the unit of its value for the model's signals (displacements in m: m, m², Hz
or dimensionless), from :func:`gearviz.features.feature_info`. The first column stays ``feature`` (``RAW-F8`` …),
so scripts can key rows by it. Pure functions of a :class:`~gearviz.pipeline.StudyResult` (no Panel).
"""

from __future__ import annotations

import csv
import io

from ...features import feature_info
from ...pipeline import StudyResult

__all__ = ["features_csv", "ranking_csv", "feature_columns", "FEATURE_COLUMNS"]

#: The columns that describe a feature, after ``feature`` in both CSV files.
FEATURE_COLUMNS: tuple[str, ...] = ("signal", "indicator", "unit")


def feature_columns(name: str) -> list[str]:
    """``[signal, indicator name, unit]`` of feature ``name`` ("dimensionless" spelled out)."""
    signal, ind = feature_info(name)
    return [signal, ind.name, "dimensionless" if ind.unit == "-" else ind.unit]


def features_csv(res: StudyResult) -> str:
    """The 114 features (mean over noise seeds) per condition, after a row of the damage labels.

    Columns: ``feature, signal, indicator, unit, <condition names…>``; the ``label`` row says in its
    indicator column what the labels are (the largest pitted-area fraction of a tooth, or the labels given).
    """
    out = io.StringIO()
    w = csv.writer(out)
    conds = res.scenario.conditions
    w.writerow(["feature", *FEATURE_COLUMNS, *(c.name for c in conds)])
    given = any(c.label is not None for c in conds)
    what = ("damage label given per condition (what the ranking correlates with)" if given else
            "damage label: largest pitted-area fraction of a tooth (pit area / flank area; docs/model.md §8)")
    w.writerow(["label", "", what, "dimensionless", *[f"{v:.6g}" for v in res.labels]])
    for f, row in zip(res.feature_names, res.mean_features, strict=True):
        w.writerow([f, *feature_columns(f), *[repr(float(v)) for v in row]])
    return out.getvalue()


def ranking_csv(res: StudyResult) -> str:
    """The ranking rows (sorted by |PCC|; unscored features last with the reason), each with its feature's
    signal, indicator name and unit; PCC, Spearman and monotonicity are dimensionless."""
    out = io.StringIO()
    cols = ["rank", "feature", *FEATURE_COLUMNS, "pcc", "spearman", "monotonicity", "pcc_mean", "pcc_std", "reason"]
    w = csv.DictWriter(out, fieldnames=cols)
    w.writeheader()
    for k, r in enumerate(res.ranking, 1):
        w.writerow({"rank": k, "reason": "", **dict(zip(FEATURE_COLUMNS, feature_columns(r.feature), strict=True)),
                    **r.to_dict()})
    return out.getvalue()
