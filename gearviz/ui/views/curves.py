"""The display data of the physics views, derived from a result by core functions, in one place (cached).

The views (:mod:`.stiffness_view`, :mod:`.waveform_view`, :mod:`.spectrum_view`)
read :attr:`SessionState.result <gearviz.ui.session.state.SessionState.result>` (and the pinned ``baseline``) and
nothing else; what they draw that is not in the result (k_t sampled on a grid, the Eq. 10 table, the amplitude
spectrum of the shown signal, differences against the reference condition, the pitted teeth's contact intervals)
comes from here, so no view repeats another one's work. Tooth numbers handed to the user are 1-based (teeth
1 … Z1); indices into layouts stay 0-based.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable, Hashable
from functools import lru_cache
from typing import Any

import numpy as np

from ...geometry import PairGeometry
from ...palette import PALETTE, condition_color
from ...pipeline import StudyResult
from ...pitting import PitLayout
from ...signals import SIGNAL_LABELS as _SIGNAL_LABELS
from ...signals import amplitude_spectrum, order_spectrum
from ...stiffness import MeshStiffness, ReductionTable, reduction_table, sample_revolution

__all__ = ["PALETTE", "SIGNAL_LABELS", "SIGNAL_BUTTONS", "POINTS_PER_PERIOD", "condition_color", "stiffness_curve", "reduction",
           "signal_curve", "spectrum", "on_grid", "signal_difference", "stiffness_difference", "contact_intervals",
           "emphasised", "teeth_text"]

SIGNAL_LABELS: dict[str, str] = {"y1": "y1 − y1,static", **_SIGNAL_LABELS}
#: The short name of each signal on its button (the one signal-name map of the views; axis titles above).
SIGNAL_BUTTONS: dict[str, str] = {"y1": "y1", **_SIGNAL_LABELS}

POINTS_PER_PERIOD = 64


# ---------------------------------------------------------------------------------------------------
# The derived display data, in one place (cached: MeshStiffness is hashable, signal objects by identity)
# ---------------------------------------------------------------------------------------------------
@lru_cache(maxsize=128)
def stiffness_curve(ks: MeshStiffness, points_per_period: int = POINTS_PER_PERIOD) -> tuple[np.ndarray, ...]:
    """k_t over one revolution for display.

    Parameters
    ----------
    ks
        Mesh stiffness of one condition (from ``StudyResult.stiffness``).
    points_per_period
        Uniform samples per mesh period; the jump angles are added on both sides so the steps are vertical.

    Returns
    -------
    angle_deg, k_gn, tooth_new, tooth_old
        Pinion angle [deg], k_t [GN/m], the tooth that entered last and the one before it (−1: none).
    """
    base = sample_revolution(points_per_period, ks.geo)
    jumps = ks.jump_angles
    eps = 1e-9
    th = np.unique(np.concatenate([base, np.clip(jumps - eps, 0, None), jumps + eps, [2 * math.pi - eps]]))
    th = th[th < 2 * math.pi]
    k_new, k_old, t_new, t_old = ks.contributions(th)
    return np.degrees(th), (k_new + k_old) / 1e9, t_new, t_old


@lru_cache(maxsize=128)
def reduction(damaged: MeshStiffness, perfect: MeshStiffness) -> ReductionTable:
    """Eq. 10 reduction [%] for every mesh period of a revolution, period 1 starting with tooth 0."""
    return reduction_table(damaged, perfect, start_tooth=0, n_periods=perfect.geo.pinion.Z)


_AMPLITUDES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_CURVES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _memo(store: weakref.WeakKeyDictionary, owner: Any, key: Hashable, compute: Callable[[], Any]) -> Any:
    per = store.get(owner)
    if per is None:
        per = store[owner] = {}
    if key not in per:
        per[key] = compute()
    return per[key]


def signal_curve(res: StudyResult, i: int, signal: str) -> tuple[np.ndarray, np.ndarray]:
    """The displayed signal of condition ``i`` over its first revolution, sorted by pinion angle.

    ``y1`` is the simulated record minus its static deflection (time samples); RAW/RES/DIFF/FSB come from
    the first noise seed's :class:`~gearviz.signals.SignalSet` on its angle grid.

    Returns
    -------
    angle_deg, value_nm
        Pinion angle in [0, 360) [deg] and the signal [nm].
    """
    if signal == "y1":
        rec = res.records[i]
        owner: Any = rec

        def compute() -> tuple[np.ndarray, np.ndarray]:
            n = rec.samples_per_rev
            return _wrap(rec.theta[:n], (rec.y1[:n] - rec.y1_static) * 1e9)
    else:
        sig = res.signals[0][i]
        owner = sig

        def compute() -> tuple[np.ndarray, np.ndarray]:
            n = sig.angle.size // sig.n_rev
            return _wrap(sig.angle[:n], np.asarray(sig[signal][:n]) * 1e9)
    return _memo(_CURVES, owner, signal, compute)


def _wrap(theta: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    deg = np.degrees(np.mod(theta, 2 * math.pi))
    order = np.argsort(deg, kind="stable")
    return deg[order], y[order]


def spectrum(res: StudyResult, i: int, signal: str, unit: str) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of the displayed signal of condition ``i`` (whole record, seed 0).

    Parameters
    ----------
    unit
        ``"Hz"`` (:func:`~gearviz.signals.amplitude_spectrum`) or ``"order"`` (shaft orders,
        :func:`~gearviz.signals.order_spectrum`).

    Returns
    -------
    x, amp_nm
        Frequency [Hz] or shaft order [-], amplitude [nm].
    """
    if signal == "y1":
        rec = res.records[i]
        owner: Any = rec

        def values() -> tuple[np.ndarray, float, int]:
            return rec.y1 - rec.y1.mean(), rec.fs, rec.n_rev
    else:
        sig = res.signals[0][i]
        owner = sig

        def values() -> tuple[np.ndarray, float, int]:
            return np.asarray(sig[signal]), sig.fs, sig.n_rev

    def compute() -> tuple[np.ndarray, np.ndarray]:
        x, fs, n_rev = values()
        f, a = amplitude_spectrum(x, fs) if unit == "Hz" else order_spectrum(x, n_rev)
        return f, a * 1e9
    return _memo(_AMPLITUDES, owner, (signal, unit), compute)



def teeth_text(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hover text of the teeth in mesh as the page numbers them (1…Z1): ``"a+1 + b+1"`` (``a+1`` alone where the
    core's 0-based ``b`` is −1)."""
    sa = (a + 1).astype(str)
    return np.where(b >= 0, np.char.add(np.char.add(sa, " + "), (b + 1).astype(str)), sa)


# ---------------------------------------------------------------------------------------------------
# Differences against the reference condition, contact intervals, emphasis
# ---------------------------------------------------------------------------------------------------
def on_grid(x_ref: np.ndarray, x: np.ndarray, y: np.ndarray, period: float = 360.0) -> np.ndarray:
    """``y(x)`` on the grid ``x_ref``: the same array when the grids are equal, else periodic linear interpolation."""
    if x.shape == x_ref.shape and np.array_equal(x, x_ref):
        return y
    return np.interp(x_ref, x, y, period=period)


def signal_difference(res: StudyResult, i: int, signal: str, ref: StudyResult | None = None,
                      j: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Shown signal of condition ``i`` minus that of the reference condition ``j`` (of ``ref``, default ``res``).

    The conditions of one scenario are simulated on one time grid, so their revolutions share one angle grid;
    where they do not (a pinned result of another pair), the reference is interpolated onto condition ``i``'s.

    Returns
    -------
    angle_deg, delta_nm
        Pinion angle [deg] and the difference [nm].
    """
    deg, y = signal_curve(res, i, signal)
    deg0, y0 = signal_curve(ref if ref is not None else res, j, signal)
    return deg, y - on_grid(deg, deg0, y0)


def stiffness_difference(ks: MeshStiffness, ks_ref: MeshStiffness) -> tuple[np.ndarray, np.ndarray]:
    """ΔK = k_t − k_t,ref over one revolution.

    Returns
    -------
    angle_deg, dk_mn
        Pinion angle [deg] and ΔK [MN/m] (1 GN/m = 1000 MN/m).
    """
    deg, k, _, _ = stiffness_curve(ks)
    deg0, k0, _, _ = stiffness_curve(ks_ref)
    return deg, (k - on_grid(deg, deg0, k0)) * 1e3


def contact_intervals(geo: PairGeometry, layout: PitLayout) -> list[tuple[int, float, float]]:
    """Where each pitted pinion tooth is in contact, over one revolution.

    Tooth ``j`` (0-based) enters mesh at ``j · mesh_angle`` and stays in contact for ``contact_angle``
    (ε · 360°/Z1; :class:`~gearviz.geometry.PairGeometry`, as :attr:`MeshStiffness.jump_angles
    <gearviz.stiffness.MeshStiffness.jump_angles>` uses them). An interval past 360° is split at 0°.

    Returns
    -------
    list of (tooth, start_deg, end_deg)
        ``tooth`` 1-based (as the user sees it), angles in [0, 360] [deg].
    """
    d, c = math.degrees(geo.mesh_angle), math.degrees(geo.contact_angle)
    out = []
    for j, pits in enumerate(layout.teeth):
        if not pits:
            continue
        a, b = j * d, j * d + c
        if b <= 360.0:
            out.append((j + 1, a, b))
        else:
            out += [(j + 1, a, 360.0), (j + 1, 0.0, b - 360.0)]
    return out


def emphasised(res: StudyResult, focus: str) -> int:
    """Index of the condition the views emphasise: ``focus`` when it names one, else the most damaged (largest
    damage label; the last such)."""
    names = [c.name for c in res.scenario.conditions]
    if focus in names:
        return names.index(focus)
    lab = np.asarray(res.scenario.labels(), dtype=float)
    return int(len(lab) - 1 - np.argmax(lab[::-1]))
