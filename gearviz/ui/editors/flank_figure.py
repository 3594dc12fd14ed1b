"""The pit editor's flank drawing: the selected tooth's meshing flank to scale (face width × height in mm, equal axis
scales), fitted to the tooth at any screen width, with its pits as circles the point-draw tool adds, drags and
deletes (docs/model.md §3)."""

from __future__ import annotations

from typing import Any

from bokeh.models import CustomJS, DataRange1d, FixedTicker, LabelSet, PointDrawTool

from ..views.figures import hover, plain_figure
from .pit_rows import NEW_PIT, PIT_COLUMNS

__all__ = ["flank_figure", "FLANK_FRAME"]

FLANK_FRAME = (60, 330)
"""Least and most height of the flank's frame [px]; between them it is the width × the tooth's height / face width."""
#: The flank frame's inner width on a 1400 px wide screen [px]: its first height is the fitted one there, and a
#: width that asks for at most ``_SLACK`` px more or less keeps it (a new height lays the whole first tab out again
#: after its first paint, ≈ 0.7 s of the first render).
_TYPICAL_WIDTH = 815
_SLACK = 8
# the flank's frame height from its width, so that equal scales show the tooth and its margin, nothing more
_FIT_JS = """const w = fig.inner_width; if (!w) return;
const h = Math.max(lo, Math.min(hi, Math.round(w * ratio)));
if (Math.abs((fig.frame_height || 0) - h) > SLACK) fig.frame_height = h;"""


def flank_figure(view: Any, geo: Any) -> Any:
    """The tooth flank to scale: root block, involute flank, base/pitch/tip lines, and the pits (draggable), drawn
    from the source ``flank`` of ``view`` (a :class:`~gearviz.ui.editors.pit_editor.PitEditor`).

    The frame is fitted to the tooth: its height follows its width (:data:`_FIT_JS`) so that, at equal scales,
    the ranges hold the face width and the tooth's height with a small margin at any screen width (no empty
    band above and below the tooth); the base, pitch and tip heights are the y axis's labelled ticks."""
    t = geo.pinion
    base, pitch, tip, L = t.base_height * 1e3, t.pitch_height * 1e3, t.tip_height * 1e3, geo.L * 1e3
    x0, x1, y0, y1 = -0.6, L + 0.6, -0.5, tip + 0.6
    fig = plain_figure("Tooth flank", 300, "across the face width z (mm)", "height u (mm)", tools="pan,wheel_zoom,reset",
                       match_aspect=True, x_range=DataRange1d(range_padding=0), y_range=DataRange1d(range_padding=0),
                       frame_height=max(FLANK_FRAME[0], min(FLANK_FRAME[1], round(_TYPICAL_WIDTH * (y1 - y0) / (x1 - x0)))))
    fig.js_on_change("inner_width", CustomJS(args={"fig": fig, "ratio": (y1 - y0) / (x1 - x0), "lo": FLANK_FRAME[0],
                                                   "hi": FLANK_FRAME[1]}, code=_FIT_JS.replace("SLACK", str(_SLACK))))
    fig.yaxis.ticker = FixedTicker(ticks=[0.0, base, pitch, tip])
    fig.yaxis.major_label_overrides = {0.0: "0", base: f"base {base:.2f}", pitch: f"pitch {pitch:.2f}",
                                       tip: f"tip {tip:.2f}"}
    fig.ygrid.grid_line_color = None
    # root block, flank, and an invisible box: the margin the ranges fit
    frame = fig.quad("left", "right", "top", "bottom", source=view.fixed(
        left=[0.0, 0.0, x0], right=[L, L, x1], bottom=[0.0, base, y0], top=[base, tip, y1],
        fill=["#d9d9d9", "#fff7e6", "#ffffff"], line=["#999999", "#555555", "#ffffff"], width=[1.0, 1.5, 0.0],
        alpha=[1.0, 1.0, 0.0]), fill_color="fill", line_color="line", line_width="width", fill_alpha="alpha",
        line_alpha="alpha")
    fig.segment("x0", "y0", "x1", "y1", source=view.fixed(x0=[0.0] * 3, y0=[base, pitch, tip], x1=[L] * 3,
                                                         y1=[base, pitch, tip]),
                line_color="#1f77b4", line_dash="dashed", line_width=1.2)
    fig.add_layout(LabelSet(x="x", y="y", text="text", source=view.fixed(
        x=[L * 0.01], y=[base / 2], text=["root–base block (no pits in the model)"]), text_align="left",
        text_baseline="middle", text_font_size="8pt", text_color="#333333"))
    fig.x_range.renderers = fig.y_range.renderers = [frame]
    src = view.source("flank", PIT_COLUMNS)
    pits = fig.circle("z_mm", "u_mm", radius="radius_mm", source=src, fill_color="#b2182b", fill_alpha=0.55,
                      line_color="#67000d", name="flank")
    fig.add_tools(hover([pits], [("z", "@z_mm{0.00} mm"), ("u", "@u_mm{0.00} mm"), ("radius", "@radius_mm{0.00} mm"),
                                 ("depth", "@depth_mm{0.00} mm")]))
    # a tap fills the new row's other columns from default_overrides (else a numeric column gets 0)
    draw = PointDrawTool(renderers=[pits], empty_value=1.0, default_overrides=dict(NEW_PIT), add=True, drag=True,
                         description="Pits: tap the flank to add one there (radius 1 mm, 1 mm deep), drag to move, "
                                     "select + Backspace to delete")
    fig.add_tools(draw)
    fig.toolbar.active_tap = draw
    fig.toolbar.active_drag = draw
    return fig
