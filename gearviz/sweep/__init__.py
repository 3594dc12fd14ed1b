"""Explore: sweeps and detectability maps — how big must a pit be before a feature sees it, at which noise?
(docs/explore.md).

``sweep(scenario, axes, seeds)`` varies pit, noise and model fields over a grid or a Latin hypercube, simulates
each record once (in process or on Dask), adds every noise level and seed, and returns a :class:`SweepResult`
with the effect size, ROC AUC and probability of detection of every feature at every point.
"""

from .axes import NOISE_FIELDS, PIT_FIELDS, Axis, axis_fields, latin_hypercube, parse_axis
from .detect import FALSE_ALARM, POD_LEVEL, auc, effect_size, pod, threshold
from .results import SIZE_AXES, SweepResult
from .run import record_features, run_spec, sweep
from .spec import (
    DEFAULT_BUDGET,
    MAX_SWEEP_POINTS,
    MAX_SWEEP_RECORDS,
    MAX_SWEEP_SAMPLES,
    MAX_SWEEP_SETS,
    SweepBudget,
    SweepSpec,
    single_pit_scenario,
)

__all__ = ["Axis", "parse_axis", "axis_fields", "latin_hypercube", "PIT_FIELDS", "NOISE_FIELDS", "sweep",
           "run_spec", "record_features", "SweepResult", "SweepSpec", "SweepBudget", "DEFAULT_BUDGET",
           "MAX_SWEEP_POINTS", "MAX_SWEEP_RECORDS", "MAX_SWEEP_SETS", "MAX_SWEEP_SAMPLES", "single_pit_scenario",
           "effect_size", "auc", "pod", "threshold", "FALSE_ALARM", "POD_LEVEL", "SIZE_AXES"]
