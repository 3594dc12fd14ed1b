"""A first page: the mesh stiffness of a preset pitting level against the healthy pair."""

from __future__ import annotations

import holoviews as hv
import numpy as np
import panel as pn
import param

from ..geometry import derive
from ..pitting import LEVELS, preset_layout
from ..stiffness import mesh_stiffness, sample_revolution

hv.extension("bokeh")


class StiffnessPreview(pn.viewable.Viewer):
    """Mesh stiffness k_t over one pinion revolution, perfect vs a preset level (SPEC §4)."""

    level = param.Selector(default="severe", objects=list(LEVELS[1:]), doc="Preset pitting level")

    def __init__(self, **params):
        super().__init__(**params)
        self._geo = derive()
        self._theta = sample_revolution(64, self._geo)

    @param.depends("level")
    def _plot(self) -> hv.Overlay:
        deg = np.degrees(self._theta)
        curves = []
        for name in ("perfect", self.level):
            k = mesh_stiffness(self._geo, preset_layout(name, self._geo))(self._theta)
            curves.append(hv.Curve((deg, k / 1e9), "pinion angle (deg)", "k_t (GN/m)", label=name))
        return hv.Overlay(curves).opts(
            hv.opts.Curve(tools=["hover"], responsive=True, height=380),
            hv.opts.Overlay(legend_position="bottom_right", title="Mesh stiffness over one pinion revolution"))

    def __panel__(self) -> pn.viewable.Viewable:
        return pn.Column(pn.widgets.RadioButtonGroup.from_param(self.param.level), self._plot, sizing_mode="stretch_width")
