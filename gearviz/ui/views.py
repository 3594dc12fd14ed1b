"""The linked physics views: mesh stiffness, waveform and spectrum over one pinion revolution.

Every view reads :attr:`SessionState.result <gearviz.ui.state.SessionState.result>` (and the teaching parameters
``focus`` and ``baseline``) and nothing else: no numbers of its own, no physics. What they derive for display
comes from core functions, in the cached helpers of :mod:`gearviz.ui.curves`. The views live in
:mod:`~gearviz.ui.stiffness_view`, :mod:`~gearviz.ui.waveform_view` and :mod:`~gearviz.ui.spectrum_view`; what
they share to make the lesson visible (difference mode, focus, pinned baseline, contact bands) in
:mod:`~gearviz.ui.lesson`. This module keeps the names importable from one place.

Linking: the stiffness view, the waveform view and the pit editor's tooth strip share one pinion-angle
range per session (:func:`~gearviz.ui.figures.angle_range`), so a zoom on one zooms the others and a spike
lines up with the tooth that causes it; the waveform plots also share their y range (one scale for all
conditions), which follows the visible angle window (:func:`~gearviz.ui.figures.shared_data_range`). The
spectrum zoom shows all conditions on one axis.

Updates (:class:`~gearviz.ui.figures.FigureView`): a new result whose *structure* (condition names, Z1,
units, the view mode, the pinned conditions) is unchanged rewrites only the data sources whose content changed;
a damping change, for instance, leaves the stiffness figure untouched. A structural change builds new figures.
"""

from __future__ import annotations

from .curves import (
    PALETTE,
    POINTS_PER_PERIOD,
    SIGNAL_LABELS,
    condition_color,
    reduction,
    signal_curve,
    signal_difference,
    spectrum,
    stiffness_curve,
    stiffness_difference,
)
from .spectrum_view import SpectrumView
from .stiffness_view import DKT_LABEL, KT_LABEL, PERIOD_LABEL, StiffnessView
from .waveform_view import SIGNAL_BUTTONS, WaveformView

__all__ = ["condition_color", "stiffness_curve", "reduction", "spectrum", "signal_curve", "signal_difference",
           "stiffness_difference", "StiffnessView", "WaveformView", "SpectrumView", "PALETTE", "POINTS_PER_PERIOD",
           "SIGNAL_LABELS", "SIGNAL_BUTTONS", "KT_LABEL", "DKT_LABEL", "PERIOD_LABEL"]
