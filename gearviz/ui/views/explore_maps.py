"""The figures of the Explore tab: detectability maps of a sweep (:class:`~gearviz.sweep.SweepResult`).

* :func:`heat_figure` — feature × value of the first axis (the other axis fixed at one value), the colour the
  probability of detection (POD at 5 % false alarm, docs/explore.md), the features sorted by the smallest
  detectable pit (:func:`feature_order`);
* :func:`pair_figure` — first axis × second axis for one feature;
* :func:`curve_figure` — POD of the chosen features along the first axis, with the detection level 0.9.

The data are plain column dicts (:func:`heat_columns`, :func:`pair_columns`, :func:`curve_columns`), computed off
the session's loop while a sweep runs and written into the sources named ``explore-heat:source``,
``explore-pair:source``, ``explore-curve:source`` and ``explore-points:source``. Every cell carries its point index
(``point``): a tap opens that point's scenario (:meth:`SweepResult.point_scenario`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from bokeh.models import ColorBar, ColumnDataSource, FactorRange, LinearColorMapper, Span
from bokeh.palettes import Category10_10, Cividis256
from bokeh.plotting import figure

from ...features import feature_index, feature_info
from ...sweep import POD_LEVEL, SIZE_AXES, Axis, SweepResult
from ..session.text import tip
from .figures import hover, plain_figure

__all__ = ["axis_title", "value_text", "crossing", "feature_order", "best_text", "heat_columns", "pair_columns", "curve_columns",
           "heat_figure", "pair_figure", "pair_title", "curve_figure", "line_points", "POD_TITLE", "MAX_LABELLED_CELLS"]

POD_TITLE = "POD at 5 % false alarm"
#: Cells up to which the heat maps print their POD in the cell.
MAX_LABELLED_CELLS = 400
_MAP_TOOLS = "tap,reset,save"
_NAN_COLOR = "#e8e8e8"       # not computed yet, or a feature zero by construction
HEAT_COLUMNS = ("feature", "indicator", "x", "point", "pod", "auc", "d", "area", "text", "text_color", "values")


def axis_title(ax: Axis) -> str:
    """``"pit radius [mm]"`` (the field's label and unit, as the controls show them)."""
    return f"{ax.label or ax.name} [{ax.unit}]" if ax.unit else (ax.label or ax.name)


def value_text(v: float) -> str:
    """An axis value as a category of the maps (``"0.5"``, ``"20"``)."""
    return f"{v:.4g}"


def _line_where(res: SweepResult, fixed: Mapping[str, float] | None) -> dict[str, float]:
    return {k: float(v) for k, v in (fixed or {}).items()}


def line_points(res: SweepResult, fixed: Mapping[str, float] | None = None) -> list[int]:
    """The points along the first axis (in increasing order) where the other axes take the ``fixed`` values
    (the values of a grid's axes, compared exactly)."""
    along = res.axes[0].name
    where = _line_where(res, fixed)
    idx = [i for i, p in enumerate(res.points) if all(p.get(k) == v for k, v in where.items())]
    return sorted(idx, key=lambda i: res.points[i][along])


def crossing(pod: np.ndarray, level: float = POD_LEVEL) -> np.ndarray:
    """``(F,)``: where each column of ``pod`` (points along a line × features) first reaches ``level``, as a
    fractional point index (linear between the last point below and the first at or above, as
    :meth:`SweepResult.smallest_detectable` interpolates); ``inf`` where it never does."""
    out = np.full(pod.shape[1], np.inf)
    for j in range(pod.shape[1]):
        p = pod[:, j]
        hit = np.flatnonzero(np.isfinite(p) & (p >= level))
        if hit.size:
            k = int(hit[0])
            prev = p[k - 1] if k else np.nan
            out[j] = k if not np.isfinite(prev) else k - 1 + (level - prev) / (p[k] - prev)
    return out


def feature_order(res: SweepResult, fixed: Mapping[str, float] | None = None) -> list[str]:
    """The 114 features, the first to reach POD 0.9 along the first axis first: by the smallest detectable pit
    (:meth:`SweepResult.detectable_table`, the pitted-area fraction), then (where the area does not change along
    the axis: depth, noise, damping) by where on the axis POD first reaches 0.9 (:func:`crossing`), then by their
    best POD and AUC on the line; the features with no metric (zero by construction, or nothing computed yet)
    last."""
    along = res.axes[0].name
    table = res.detectable_table(along=along, where=_line_where(res, fixed))
    idx = line_points(res, fixed)
    with np.errstate(all="ignore"):
        pod = res.pod[idx]
        best = np.where(np.all(np.isnan(pod), axis=0), -1.0, np.nan_to_num(pod, nan=-1.0).max(axis=0))
        sep = np.nan_to_num(np.abs(res.auc[idx] - 0.5), nan=0.0).max(axis=0)
    first = crossing(pod)

    def key(row: dict) -> tuple:
        j = feature_index(row["feature"])
        a = row["area_fraction"]
        return (best[j] < 0, a is None, a or 0.0, first[j], -best[j], -sep[j])
    return [r["feature"] for r in sorted(table, key=key)]


def best_text(res: SweepResult, order: Sequence[str], fixed: Mapping[str, float] | None = None) -> str:
    """One sentence on the best feature (``order[0]``) of the line along the first axis: its smallest detectable
    pit (a size axis) or where on the axis its POD first reaches 0.9 (another axis)."""
    if not order:
        return ""
    f, ax = order[0], res.axes[0]
    idx = line_points(res, fixed)
    k = crossing(res.pod[idx][:, [feature_index(f)]])[0]
    if not np.isfinite(k):
        return f"No feature reaches POD {POD_LEVEL:g} on this line; the best is {f}."
    if ax.name in SIZE_AXES:
        area = res.smallest_detectable(f, along=ax.name, where=_line_where(res, fixed))
        return f"Smallest detectable pit on this line: {f} at {100 * area:.3g} % of the flank (POD ≥ {POD_LEVEL:g})."
    lo = res.points[idx[int(math.floor(k))]][ax.name]
    hi = res.points[idx[int(math.ceil(k))]][ax.name]
    unit = f" {ax.unit}" if ax.unit else ""
    return (f"First to reach POD {POD_LEVEL:g} on this line: {f}, at {ax.label or ax.name} ≈ "
            f"{lo + (k - math.floor(k)) * (hi - lo):.3g}{unit}.")


def _point_values(res: SweepResult, i: int) -> list[str]:
    return [value_text(res.points[i][a.name]) for a in res.axes]


def heat_columns(res: SweepResult, features: Sequence[str], fixed: Mapping[str, float] | None = None) -> dict[str, Any]:
    """One cell per feature × point of the line along the first axis (the other axes ``fixed``)."""
    idx = line_points(res, fixed)
    cols: dict[str, list] = {k: [] for k in HEAT_COLUMNS}
    pod, au, es = res.pod, res.auc, res.effect_size
    for f in features:
        j = feature_index(f)
        name = feature_info(f)[1].name
        for i in idx:
            p = float(pod[i, j])
            cols["feature"].append(f)
            cols["indicator"].append(name)
            cols["x"].append(value_text(res.points[i][res.axes[0].name]))
            cols["point"].append(int(i))
            cols["pod"].append(p)
            cols["auc"].append(float(au[i, j]))
            cols["d"].append(float(es[i, j]))
            cols["area"].append(float(res.area_fraction[i]) * 100)
            cols["text"].append("" if not math.isfinite(p) else f"{p:.2f}")
            cols["text_color"].append("white" if math.isfinite(p) and p < 0.55 else "black")
            cols["values"].append(", ".join(f"{a.name} = {v}" for a, v in zip(res.axes, _point_values(res, i),
                                                                               strict=True)))
    return cols


def pair_columns(res: SweepResult, feature: str) -> dict[str, Any]:
    """One cell per point of a two-axis grid: the first axis across, the second up, for one feature."""
    j = feature_index(feature)
    a1, a2 = res.axes[0].name, res.axes[1].name
    p = res.pod[:, j]
    return {"x": [value_text(pt[a1]) for pt in res.points], "y": [value_text(pt[a2]) for pt in res.points],
            "point": list(range(len(res.points))), "pod": [float(v) for v in p],
            "auc": [float(v) for v in res.auc[:, j]], "d": [float(v) for v in res.effect_size[:, j]],
            "area": [float(v) * 100 for v in res.area_fraction],
            "text": ["" if not math.isfinite(v) else f"{v:.2f}" for v in p],
            "text_color": ["white" if math.isfinite(v) and v < 0.55 else "black" for v in p]}


def curve_columns(res: SweepResult, features: Sequence[str], fixed: Mapping[str, float] | None = None
                  ) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(lines, points)``: POD of ``features`` along the first axis (lines: one per feature; points: every
    computed point, for the hover)."""
    along = res.axes[0].name
    idx = line_points(res, fixed)
    xs = [res.points[i][along] for i in idx]
    lines: dict[str, list] = {"xs": [], "ys": [], "feature": [], "color": []}
    pts: dict[str, list] = {"x": [], "pod": [], "auc": [], "d": [], "area": [], "feature": [], "color": [],
                            "point": []}
    for k, f in enumerate(features):
        j = feature_index(f)
        color = Category10_10[k % len(Category10_10)]
        ys = [float(res.pod[i, j]) for i in idx]
        lines["xs"].append(xs)
        lines["ys"].append(ys)
        lines["feature"].append(f"{f} ({feature_info(f)[1].name})")
        lines["color"].append(color)
        for x, i, y in zip(xs, idx, ys, strict=True):
            if math.isfinite(y):
                pts["x"].append(x)
                pts["pod"].append(y)
                pts["auc"].append(float(res.auc[i, j]))
                pts["d"].append(float(res.effect_size[i, j]))
                pts["area"].append(float(res.area_fraction[i]) * 100)
                pts["feature"].append(f)
                pts["color"].append(color)
                pts["point"].append(int(i))
    return lines, pts


# --------------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------------
def _mapper() -> LinearColorMapper:
    return LinearColorMapper(palette=Cividis256, low=0.0, high=1.0, nan_color=_NAN_COLOR)


def _colorbar(fig: figure, mapper: LinearColorMapper) -> None:
    fig.add_layout(ColorBar(color_mapper=mapper, title=POD_TITLE, title_text_font_size="11px", width=12,
                            major_label_text_font_size="11px"), "right")


def _cells(fig: figure, src: ColumnDataSource, y: str, mapper: LinearColorMapper, n_cells: int) -> Any:
    cells = fig.rect(x="x", y=y, width=0.96, height=0.92, source=src, line_color=None,
                     fill_color={"field": "pod", "transform": mapper}, name="explore-cells",
                     selection_line_color="#d62728", selection_line_width=2, nonselection_fill_alpha=1.0)
    if n_cells <= MAX_LABELLED_CELLS:
        fig.text(x="x", y=y, text="text", source=src, text_align="center", text_baseline="middle",
                 text_font_size="10px", text_color="text_color")
    fig.grid.grid_line_color = None
    fig.axis.major_tick_line_color = None
    fig.axis.axis_line_color = None
    return cells


def _hover_rows() -> list[tuple[str, str]]:
    return [("pitted area", "@area{0.000} % of the flank"), ("POD", "@pod{0.00} (5 % false alarm)"),
            ("ROC AUC", "@auc{0.000} (0.5 = chance)"), ("effect size d", "@d{+0.00}")]


def heat_figure(axes: Sequence[Axis], features: Sequence[str], at: str) -> tuple[figure, ColumnDataSource]:
    """Feature (rows, best first at the top) × value of the first axis; ``at`` says where the other axis is."""
    a1 = axes[0]
    src = ColumnDataSource({k: [] for k in HEAT_COLUMNS}, name="explore-heat:source")
    rows = list(features)[::-1]
    fig = plain_figure(f"POD by feature along {a1.label or a1.name}{at}: best first; tap a cell to open it",
                       80 + 20 * len(rows) + 60,
                       axis_title(a1), "feature", tools=_MAP_TOOLS,
                       x_range=FactorRange(*[value_text(v) for v in a1.values]), y_range=FactorRange(*rows),
                       min_border_left=90)
    mapper = _mapper()
    cells = _cells(fig, src, "feature", mapper, len(rows) * len(a1.values))
    fig.add_tools(hover([cells], [("feature", "@feature (@indicator)"), ("point", "@values")] + _hover_rows()))
    _colorbar(fig, mapper)
    fig.yaxis.major_label_text_font_size = "11px"
    return fig, src


def pair_title(feature: str, axes: Sequence[Axis]) -> str:
    """The title of the axis × axis map of ``feature`` (a figure title is canvas text: nothing to escape)."""
    return (f"POD of {feature} ({feature_info(feature)[1].name}) over {axes[0].label} × {axes[1].label}: "
            "tap a cell to open it")


def pair_figure(axes: Sequence[Axis], feature: str) -> tuple[figure, ColumnDataSource]:
    """First axis across × second axis up, the colour ``feature``'s POD."""
    a1, a2 = axes[0], axes[1]
    src = ColumnDataSource({k: [] for k in ("x", "y", "point", "pod", "auc", "d", "area", "text", "text_color")},
                           name="explore-pair:source")
    fig = plain_figure(pair_title(feature, axes), max(260, 90 + 34 * len(a2.values) + 60), axis_title(a1),
                       axis_title(a2), tools=_MAP_TOOLS,
                       x_range=FactorRange(*[value_text(v) for v in a1.values]),
                       y_range=FactorRange(*[value_text(v) for v in a2.values]), min_border_left=90)
    mapper = _mapper()
    cells = _cells(fig, src, "y", mapper, len(a1.values) * len(a2.values))
    fig.add_tools(hover([cells], [(tip(axis_title(a1)), "@x"), (tip(axis_title(a2)), "@y")] + _hover_rows()))
    _colorbar(fig, mapper)
    return fig, src


def curve_figure(axes: Sequence[Axis], at: str) -> tuple[figure, ColumnDataSource, ColumnDataSource]:
    """POD of the chosen features along the first axis, the detection level dashed."""
    a1 = axes[0]
    lines = ColumnDataSource({"xs": [], "ys": [], "feature": [], "color": []}, name="explore-curve:source")
    pts = ColumnDataSource({k: [] for k in ("x", "pod", "auc", "d", "area", "feature", "color", "point")},
                           name="explore-points:source")
    fig = plain_figure(f"Detection probability along {a1.label or a1.name}{at}", 340, axis_title(a1), POD_TITLE,
                       tools="pan,wheel_zoom,box_zoom,reset,save", y_range=(-0.03, 1.05), min_border_left=90)
    fig.multi_line(xs="xs", ys="ys", line_color="color", line_width=2, legend_field="feature", source=lines)
    dots = fig.scatter(x="x", y="pod", color="color", size=7, source=pts)
    fig.add_layout(Span(location=POD_LEVEL, dimension="width", line_dash="dashed", line_color="#555",
                        line_width=1))
    fig.add_tools(hover([dots], [("feature", "@feature"), (tip(axis_title(a1)), "@x{0.000}")] + _hover_rows()))
    fig.legend.location = "bottom_right"   # POD rises with the pit: the lower right stays free
    fig.legend.label_text_font_size = "11px"
    fig.legend.title = f"dashed: detectable (POD {POD_LEVEL:g})"
    fig.legend.title_text_font_size = "11px"
    return fig, lines, pts
