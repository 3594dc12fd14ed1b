"""gearviz dashboard: ``panel serve app.py --address 127.0.0.1``. Only assembles the ui components."""

import panel as pn

from gearviz.ui.first_page import StiffnessPreview

pn.extension(sizing_mode="stretch_width")

pn.template.FastListTemplate(
    title="gearviz: spur-gear pitting lab",
    main=[StiffnessPreview()],
).servable()
