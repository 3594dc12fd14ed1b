"""What a sweep found (:class:`SweepResult`): per point and feature the effect size, ROC AUC and probability of
detection (:mod:`gearviz.sweep.detect`), the smallest detectable pit, the prognostic metrics along a propagation
axis, a tidy CSV and the JSON definition that re-runs the sweep (docs/explore.md)."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError, excerpt
from ..features import FEATURE_NAMES, feature_index, feature_info
from ..pipeline import negligible_features
from ..prognostics import prognostic_metrics
from ..ranking import rank_features
from ..scenario import Scenario
from . import detect
from .spec import DEFAULT_BUDGET, SweepBudget, SweepSpec

__all__ = ["SweepResult", "SIZE_AXES"]

#: Axes that grow the pit, in the order :meth:`SweepResult.smallest_detectable` looks for one.
SIZE_AXES: tuple[str, ...] = ("radius_mm", "pit_count", "depth_mm")


@dataclass(frozen=True, eq=False)
class SweepResult:
    """The features of every point of a sweep and the detection metrics computed from them.

    Attributes
    ----------
    spec
        The :class:`SweepSpec` that produced it.
    points
        ``{axis: value}`` of each point.
    damaged
        ``(n_points, seeds, 114)``: the damaged condition's features at each point and noise seed.
    healthy, healthy_index
        ``(n_references, seeds, 114)`` the healthy reference's features, shared by the points with the same
        healthy record and noise; point ``i`` uses ``healthy[healthy_index[i]]``.
    area_fraction
        The largest pitted-area fraction of a tooth of the damaged condition at each point (flank area of the
        scenario, default the paper's 194 mm²).
    done
        Which points are computed (a partial result during a sweep, or after a cancel: the others are NaN).
    """

    spec: SweepSpec
    points: list[dict[str, float]]
    damaged: NDArray[np.float64]
    healthy: NDArray[np.float64]
    healthy_index: NDArray[np.int_]
    area_fraction: NDArray[np.float64]
    done: NDArray[np.bool_]
    cancelled: bool = False
    _memo: dict = field(default_factory=dict, repr=False)

    # --- what was swept ----------------------------------------------------------------------------------
    @property
    def axes(self) -> tuple:
        return self.spec.axes

    @property
    def feature_names(self) -> tuple[str, ...]:
        return FEATURE_NAMES

    @property
    def complete(self) -> bool:
        return bool(self.done.all())

    @property
    def nbytes(self) -> int:
        return self.damaged.nbytes + self.healthy.nbytes

    def point_scenario(self, i: int) -> Scenario:
        """The :class:`Scenario` of point ``i`` (to open it in the first tab; :class:`Pipeline` runs it to the same
        features: condition 0 the healthy reference, ``spec.condition`` the damaged one)."""
        if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 0 <= i < len(self.points):
            raise InputError("point", f"must be a point index in [0, {len(self.points) - 1}], got {excerpt(i)}")
        return self.spec.point_scenario(self.points[int(i)])

    def healthy_of(self, i: int) -> NDArray[np.float64]:
        """``(seeds, 114)``: the healthy reference's features of point ``i``."""
        return self.healthy[self.healthy_index[i]]

    # --- the metrics, per point and feature ----------------------------------------------------------------
    @property
    def negligible(self) -> NDArray[np.bool_]:
        """``(114,)``: features zero by construction (:func:`gearviz.pipeline.negligible_features`, the means of the
        zero-mean signals); their values are round-off, so their metrics are NaN."""
        if "negligible" not in self._memo:
            done = self.done
            if not done.any():
                return np.zeros(len(FEATURE_NAMES), bool)
            feats = np.concatenate([self.damaged[done].reshape(-1, len(FEATURE_NAMES)),
                                    self.healthy[np.unique(self.healthy_index[done])].reshape(-1, len(FEATURE_NAMES))])
            self._memo["negligible"] = negligible_features(feats[:, :, None])
        return self._memo["negligible"]

    def _metric(self, name: str) -> NDArray[np.float64]:
        if name not in self._memo:
            h = self.healthy[self.healthy_index]
            fn = {"effect_size": detect.effect_size, "auc": detect.auc, "pod": detect.pod}[name]
            vals = fn(self.damaged, h)
            vals[~self.done] = np.nan
            vals[:, self.negligible] = np.nan
            self._memo[name] = vals
        return self._memo[name]

    @property
    def effect_size(self) -> NDArray[np.float64]:
        """``(n_points, 114)``: Cohen's d, damaged against healthy over the seeds (pooled SD)."""
        return self._metric("effect_size")

    @property
    def auc(self) -> NDArray[np.float64]:
        """``(n_points, 114)``: ROC AUC = U / (n1 n2), P(damaged > healthy) + ½ P(tie); 0.5 chance."""
        return self._metric("auc")

    @property
    def pod(self) -> NDArray[np.float64]:
        """``(n_points, 114)``: probability of detection at a 5 % false alarm set on the healthy seeds."""
        return self._metric("pod")

    # --- selections -----------------------------------------------------------------------------------------
    def _line(self, along: str | None, snr: float | None, where: Mapping[str, float] | None) -> tuple[str, list[int]]:
        """The axis a line runs along and its points in increasing order, the other axes fixed by ``snr`` and
        ``where`` (every other swept axis must be fixed, unless it has one value)."""
        if self.spec.method != "grid":
            raise InputError("method", "a line through the sweep needs a grid sweep (method 'grid'), not a Latin "
                                       "hypercube")
        names = [a.name for a in self.axes]
        if along is None:
            along = next((n for n in SIZE_AXES if n in names), None)
            if along is None:
                raise InputError("along", f"no pit-size axis ({', '.join(SIZE_AXES)}) was swept; name one of "
                                          f"{', '.join(names)}")
        if along not in names:
            raise InputError("along", f"{excerpt(along)} is not a swept axis; swept: {', '.join(names)}")
        fixed = dict(where or {})
        if snr is not None:
            fixed["snr_db"] = float(snr)
        for a in self.axes:
            if a.name == along or a.name in fixed:
                continue
            if len(a.values) == 1:
                fixed[a.name] = a.values[0]
            elif a.name == "snr_db" and len(a.values) > 1:
                raise InputError("snr", f"the sweep has several SNRs; choose one of {_values(a.values)} dB")
            else:
                raise InputError("where", f"axis {a.name} has several values; fix it with where={{'{a.name}': "
                                          f"…}}, one of {_values(a.values)}")
        for k, v in fixed.items():
            ax = next((a for a in self.axes if a.name == k), None)
            if ax is None:
                if k == "snr_db" and self.spec.scenario.snr_db == v:
                    continue
                raise InputError("snr" if k == "snr_db" else "where", f"{k}={v:g} is not on a swept axis")
            if not any(math.isclose(v, x, rel_tol=1e-12, abs_tol=1e-12) for x in ax.values):
                raise InputError("snr" if k == "snr_db" else "where",
                                 f"{k}={v:g} is not a value of the axis; values: {_values(ax.values)}")
        idx = [i for i, p in enumerate(self.points)
               if all(k not in p or math.isclose(p[k], v, rel_tol=1e-12, abs_tol=1e-12) for k, v in fixed.items())]
        idx.sort(key=lambda i: self.points[i][along])
        return along, idx

    def smallest_detectable(self, feature: str, snr: float | None = None, *, level: float = detect.POD_LEVEL,
                            along: str | None = None, where: Mapping[str, float] | None = None) -> float | None:
        """The pit area fraction at which ``feature``'s POD first reaches ``level`` (default 0.9) along the size
        axis (default the first swept of radius, count, depth), interpolated linearly in the area fraction
        between the last point below and the first at or above; the smallest point's area if POD is already
        there; ``None`` if it never gets there. ``snr``: one of the SNR axis's values."""
        _, idx = self._line(along, snr, where)
        return _first_reaching(self.area_fraction[idx], self.pod[idx, feature_index(feature)], level)

    def detectable_table(self, snr: float | None = None, *, level: float = detect.POD_LEVEL,
                         along: str | None = None, where: Mapping[str, float] | None = None) -> list[dict]:
        """Every feature's smallest detectable area fraction at ``snr``, smallest first (never-detected last); the
        line of points is selected once for all features."""
        _, idx = self._line(along, snr, where)
        x, pod = self.area_fraction[idx], self.pod[idx]
        rows = [{"feature": f, "area_fraction": _first_reaching(x, pod[:, j], level)} for j, f in enumerate(FEATURE_NAMES)]
        return sorted(rows, key=lambda r: (r["area_fraction"] is None, r["area_fraction"] or 0.0))

    def pdm_metrics(self, along: str | None = None, members: str = "seeds", snr: float | None = None,
                    where: Mapping[str, float] | None = None) -> dict[str, Any]:
        """Monotonicity, trendability and prognosability (:func:`gearviz.prognostics.prognostic_metrics`) of every
        feature along a propagation axis, beside the paper's PCC (Eq. 19) of the seed-mean trajectory with the
        damage (the area fraction, or the axis's values if the area does not change, e.g. depth).

        The trajectory starts at the healthy reference and runs through the points of the line in increasing
        order. ``members="seeds"``: one member per noise seed; ``members="zeta"``: one member per value of the
        ζ axis (seed-mean trajectories). Features not finite along a trajectory get NaN.
        """
        if members not in ("seeds", "zeta"):
            raise InputError("members", f"must be 'seeds' or 'zeta', got {excerpt(members)}")
        if members == "zeta":
            zax = next((a for a in self.axes if a.name == "zeta"), None)
            if zax is None or len(zax.values) < 2:
                raise InputError("members", "members='zeta' needs a zeta axis with at least two values")
            lines = [self._line(along, snr, {**(where or {}), "zeta": z}) for z in zax.values]
            trajs = [self._trajectory(idx).mean(axis=0) for _, idx in lines]
            along, idx = lines[0]
        else:
            along, idx = self._line(along, snr, where)
            trajs = list(self._trajectory(idx))
        labels = np.concatenate([[0.0], self.area_fraction[idx]])
        if np.ptp(labels) == 0:
            labels = np.concatenate([[0.0], [self.points[i][along] for i in idx]])
        stack = np.stack(trajs)                                     # (members, 114, n)
        ok = np.all(np.isfinite(stack), axis=(0, 2))
        out = {k: np.full(len(FEATURE_NAMES), np.nan) for k in ("monotonicity", "trendability", "prognosability")}
        if ok.any() and stack.shape[2] >= 2:
            for k, v in prognostic_metrics([m[ok] for m in stack]).items():
                out[k][ok] = v
        pcc = np.full(len(FEATURE_NAMES), np.nan)
        if stack.shape[2] >= 3 and np.ptp(labels) > 0:
            for s in rank_features(FEATURE_NAMES, stack.mean(axis=0), labels):
                if s.pcc is not None:
                    pcc[feature_index(s.feature)] = s.pcc
        return {"feature": FEATURE_NAMES, **out, "pcc": pcc, "along": along, "members": members,
                "n_members": len(trajs), "labels": labels}

    def _trajectory(self, idx: list[int]) -> NDArray[np.float64]:
        """``(seeds, 114, 1 + len(idx))``: the healthy reference of the line's first point, then its points."""
        if not idx:
            raise InputError("where", "no point of the sweep lies on this line")
        h = self.healthy_of(idx[0])[:, :, None]
        return np.concatenate([h, np.moveaxis(self.damaged[idx], 0, 2)], axis=2)

    # --- files ----------------------------------------------------------------------------------------------
    def to_csv(self, path: str) -> None:
        """One row per point × feature: the axis values (units in the header), the area fraction, the feature
        and its unit, the healthy and damaged means and SDs over the seeds (in the feature's unit), effect
        size, AUC, POD and the effect's direction."""
        names = [a.name for a in self.axes]
        units = {a.name: a.unit or "-" for a in self.axes}
        h = self.healthy[self.healthy_index]
        with np.errstate(all="ignore"):
            stats = (h.mean(axis=1), h.std(axis=1, ddof=1), self.damaged.mean(axis=1),
                     self.damaged.std(axis=1, ddof=1))
        es, au, po = self.effect_size, self.auc, self.pod
        feat_units = [feature_info(f)[1].unit for f in FEATURE_NAMES]
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["point"] + [f"{n} [{units[n]}]" for n in names] + [
                "area_fraction [-]", "feature", "unit", "healthy_mean [unit]", "healthy_sd [unit]",
                "damaged_mean [unit]", "damaged_sd [unit]", "effect_size [-]", "auc [-]", "pod [-]", "direction"])
            for i, p in enumerate(self.points):
                if not self.done[i]:
                    continue
                head = [i] + [_g(p[n]) for n in names] + [_g(self.area_fraction[i])]
                for j, f in enumerate(FEATURE_NAMES):
                    up = stats[2][i, j] >= stats[0][i, j]
                    w.writerow(head + [f, feat_units[j]] + [_g(s[i, j]) for s in stats]
                               + [_g(es[i, j]), _g(au[i, j]), _g(po[i, j]), "up" if up else "down"])

    def to_json(self, **kw: Any) -> str:
        """The sweep's definition (:meth:`SweepSpec.to_json`); :meth:`from_json` re-runs it."""
        return self.spec.to_json(**kw)

    @classmethod
    def from_json(cls, text: str, scheduler: str | None = None, budget: SweepBudget = DEFAULT_BUDGET,
                  **run: Any) -> SweepResult:
        """Re-run the sweep defined by ``text`` (from :meth:`to_json`)."""
        from .run import run_spec

        return run_spec(SweepSpec.from_json(text, budget), scheduler, **run)

    def summary(self, snr: float | None = None, top: int = 10) -> str:
        """A short text: at ``snr`` (every SNR of the axis if ``None``), the ``top`` features by smallest detectable
        pit, or, where none reaches the POD level, the best PODs at the largest pit; without a size line, the
        features by their largest distance of the AUC from chance."""
        lines = [f"sweep of {len(self.points)} points × {self.spec.seeds} seeds over "
                 + ", ".join(f"{a.name} ({len(a.values)} values)" for a in self.axes)
                 + ("" if self.complete else f"; {int(self.done.sum())} points done")]
        snr_ax = next((a for a in self.axes if a.name == "snr_db"), None)
        levels = [snr] if snr is not None else (list(snr_ax.values) if snr_ax else [None])
        level = f"POD >= {detect.POD_LEVEL:g} at {detect.FALSE_ALARM:.0%} false alarm"
        try:
            for s in levels:
                at = f"{s:g} dB" if s is not None else f"{self.spec.scenario.snr_db:g} dB"
                rows = [r for r in self.detectable_table(s) if r["area_fraction"] is not None][:top]
                if rows:
                    lines.append(f"at {at}, smallest pit area fraction with {level}:")
                    lines += [f"  {r['feature']:<10} {r['area_fraction'] * 100:7.3f} %" for r in rows]
                    continue
                _, idx = self._line(None, s, None)
                last = idx[-1]
                order = np.argsort(-np.nan_to_num(self.pod[last], nan=-1.0))[:min(top, 5)]
                lines.append(f"at {at}, no feature reaches {level} up to {self.area_fraction[last] * 100:.3f} % "
                             "(the largest pit); best POD there: "
                             + ", ".join(f"{FEATURE_NAMES[j]} {self.pod[last, j]:.2f}" for j in order))
        except InputError as e:
            dist = np.abs(self.auc - 0.5)
            best = np.nanargmax(np.where(np.isnan(dist), -1.0, dist), axis=0)
            sep = self.auc[best, np.arange(len(FEATURE_NAMES))]
            order = np.argsort(-np.nan_to_num(np.abs(sep - 0.5), nan=-1.0))[:top]
            lines.append(f"(no detectability line: {e.message})")
            lines.append("features by the AUC farthest from chance (0.5) over the points:")
            lines += [f"  {FEATURE_NAMES[j]:<10} {sep[j]:.3f}" for j in order]
        return "\n".join(lines)


def _first_reaching(x: NDArray[np.float64], p: NDArray[np.float64], level: float) -> float | None:
    """The ``x`` at which ``p`` first reaches ``level``, interpolated linearly from the point before; the first
    point's ``x`` if ``p`` is there already; ``None`` if it never gets there."""
    for k in range(len(p)):
        if np.isfinite(p[k]) and p[k] >= level:
            if k == 0 or not np.isfinite(p[k - 1]):
                return float(x[k])
            return float(x[k - 1] + (level - p[k - 1]) * (x[k] - x[k - 1]) / (p[k] - p[k - 1]))
    return None


def _values(vals: tuple[float, ...]) -> str:
    shown = ", ".join(f"{v:g}" for v in vals[:8])
    return shown + (" …" if len(vals) > 8 else "")


def _g(v: float) -> str:
    return "" if not np.isfinite(v) else repr(float(v))

