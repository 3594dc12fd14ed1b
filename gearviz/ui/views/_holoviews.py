"""HoloViews with its Bokeh backend, set up once for the ranking and studies views (imported when their tab is first
opened: HoloViews takes ≈ 1 s to import)."""

import holoviews as hv

hv.extension("bokeh", logo=False)
# Plain canvas, not WebGL (HoloViews' default), as for the other views: WebGL without a GPU (headless, VMs, many
# laptops' software GL) spends ~80 ms per plot on every repaint.
hv.renderer("bokeh").webgl = False

__all__ = ["hv"]
