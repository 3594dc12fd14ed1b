"""Robustness studies of the feature ranking (docs/model.md §8): damping, noise, stable and recommended features.

* **Damping study**: the ranking at each mesh damping ratio ζ (default 0, 0.05, 0.10, 0.15), noise free.
  A feature in the top ``top`` (default 10, by |PCC|) under every ζ is *damping-insensitive*.
* **Noise study** (ζ of the scenario, default 0.07): the ranking at each SNR (default none, 10, 0, −10 dB),
  repeated over the scenario's noise seeds; each row carries the mean and standard deviation of the PCC
  over the seeds. A feature's robustness is its *worst* |mean PCC| over the levels; the *stable* features
  are the ``top`` best by that worst case (ranked by the lowest PCC over the levels).
* **Recommended** features are damping-insensitive and stable.

Sweeps run in-process through the shared :class:`~gearviz.pipeline.Pipeline` (its caches make a second
study nearly free). For sweeps bigger than one machine, pass ``scheduler``: ``"local"`` starts a Dask
``LocalCluster``, any other string is the address of a running ``dask.distributed`` scheduler; each
setting is then one task evaluated on a worker.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .cluster import check_scheduler, dask_client
from .errors import InputError, check_range
from .pipeline import FeatureScore, Pipeline, shared_pipeline
from .scenario import Scenario

__all__ = ["DAMPING_LEVELS", "SNR_LEVELS", "StudyTable", "damping_study", "noise_study", "stable_features",
           "damping_insensitive", "recommended_features", "snr_key", "run_rankings"]

DAMPING_LEVELS: tuple[float, ...] = (0.0, 0.05, 0.10, 0.15)
SNR_LEVELS: tuple[float | None, ...] = (None, 10.0, 0.0, -10.0)

Progress = Callable[[str, float], None]


def snr_key(snr: float | None) -> str:
    """JSON key of an SNR level: ``"none"`` or the dB value as in ``"10"``, ``"-10"``, ``"2.5"``."""
    return "none" if snr is None else f"{snr:g}"


@dataclass(frozen=True)
class StudyTable:
    """Rankings of one study, one per setting, in setting order."""

    name: str
    keys: tuple[str, ...]
    rankings: tuple[tuple[FeatureScore, ...], ...]

    def as_dict(self) -> dict[str, list[dict]]:
        return {k: [r.to_dict() for r in rk] for k, rk in zip(self.keys, self.rankings, strict=True)}

    def pcc(self, feature: str) -> list[float | None]:
        """Mean PCC of ``feature`` at every setting."""
        out = []
        for rk in self.rankings:
            row = next((r for r in rk if r.feature == feature), None)
            out.append(None if row is None else row.pcc_mean)
        return out


#: Longest a study may take on Dask before it is given up [s].
DASK_STUDY_TIMEOUT_S = 300


def _ranking_task(scenario: Scenario) -> tuple[FeatureScore, ...]:
    return shared_pipeline().run(scenario).ranking


def run_rankings(scenarios: Sequence[Scenario], pipeline: Pipeline | None = None, scheduler: str | None = None,
                 progress: Progress | None = None) -> list[tuple[FeatureScore, ...]]:
    """The ranking of each scenario: in-process (cached) or on Dask when ``scheduler`` is given."""
    say = progress or (lambda stage, frac: None)
    scheduler = check_scheduler(scheduler)
    if scheduler is None:
        pipe = pipeline or shared_pipeline()
        out = []
        for i, sc in enumerate(scenarios):
            say(f"setting {i + 1}/{len(scenarios)}", i / len(scenarios))
            out.append(pipe.run(sc).ranking)
        say("done", 1.0)
        return out
    from dask.distributed import as_completed

    scenarios = list(scenarios)
    # one key per scenario's content: every server process asking for the same setting shares one task (computed
    # once while the scheduler holds it); a worker lost mid-task is retried on another one
    keys = [f"gearviz-ranking-{hashlib.sha1(sc.to_json().encode()).hexdigest()}" for sc in scenarios]
    with dask_client(scheduler) as client:
        futures = client.map(_ranking_task, scenarios, key=keys, pure=True, retries=2)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list = [None] * len(futures)
        try:
            for n, fut in enumerate(as_completed(futures, timeout=DASK_STUDY_TIMEOUT_S), 1):
                results[index[fut.key]] = fut.result()
                say(f"setting {n}/{len(futures)} (dask)", n / len(futures))
        except TimeoutError:
            raise InputError("scheduler", f"the Dask cluster at {scheduler} did not finish the study within "
                                          f"{DASK_STUDY_TIMEOUT_S} s (no workers?)") from None
    return results


def damping_study(scenario: Scenario, zetas: Sequence[float] = DAMPING_LEVELS, pipeline: Pipeline | None = None,
                  scheduler: str | None = None, progress: Progress | None = None) -> StudyTable:
    """Ranking at each damping ratio, without noise (docs/model.md §8)."""
    if not zetas:
        raise InputError("zetas", "need at least one damping ratio")
    zs = [check_range("zetas", z, 0.0, 1.0) for z in zetas]
    scs = [scenario.replace(zeta=z, snr_db=None, seeds=1) for z in zs]
    return StudyTable("damping", tuple(f"{z:g}" if z != 0 else "0.0" for z in zs),
                      tuple(run_rankings(scs, pipeline, scheduler, progress)))


def noise_study(scenario: Scenario, snrs: Sequence[float | None] = SNR_LEVELS, pipeline: Pipeline | None = None,
                scheduler: str | None = None, progress: Progress | None = None) -> StudyTable:
    """Ranking at each SNR level, over the scenario's seeds (mean and spread of each PCC), docs/model.md §8."""
    if not snrs:
        raise InputError("snrs", "need at least one SNR level")
    levels = [None if s is None else check_range("snrs", s, -60.0, 200.0, unit=" dB") for s in snrs]
    scs = [scenario.replace(snr_db=s) for s in levels]
    return StudyTable("noise", tuple(snr_key(s) for s in levels), tuple(run_rankings(scs, pipeline, scheduler, progress)))


def _check_top(top: int) -> int:
    if isinstance(top, bool) or not isinstance(top, int) or not 1 <= top <= 114:
        raise InputError("top", f"must be a whole number in [1, 114], got {top!r}")
    return top


def damping_insensitive(study: StudyTable, top: int = 10) -> list[str]:
    """Features in the top ``top`` by |PCC| under every damping ratio, in the order of the first ranking."""
    _check_top(top)
    tops = [[r.feature for r in rk if r.pcc is not None][:top] for rk in study.rankings]
    common = set.intersection(*(set(t) for t in tops))
    return [f for f in tops[0] if f in common]


def stable_features(study: StudyTable, top: int = 10) -> list[dict]:
    """The ``top`` features with the highest worst-case |mean PCC| over the noise levels.

    Returns rows ``{"feature", "worst_abs_pcc", "pcc": {level: mean PCC}}``; a feature unscored at any level
    is left out.
    """
    _check_top(top)
    table: dict[str, dict[str, float | None]] = {}
    for key, rk in zip(study.keys, study.rankings, strict=True):
        for r in rk:
            table.setdefault(r.feature, {})[key] = r.pcc_mean
    rows = [{"feature": f, "worst_abs_pcc": min(abs(v) for v in lv.values()), "pcc": lv}
            for f, lv in table.items() if len(lv) == len(study.keys) and all(v is not None for v in lv.values())]
    rows.sort(key=lambda r: -r["worst_abs_pcc"])
    return rows[:top]


def recommended_features(damping: StudyTable, noise: StudyTable, top: int = 10) -> list[str]:
    """Damping-insensitive and stable (docs/model.md §8), in stable order."""
    insensitive = set(damping_insensitive(damping, top))
    return [r["feature"] for r in stable_features(noise, top) if r["feature"] in insensitive]
