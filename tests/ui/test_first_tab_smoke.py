"""The dashboard's first tab with data, in a real browser: the smoke test that tools/run-tests.sh also runs in a
venv of the declared minimum versions (constraints/minimum.txt).

``panel serve app.py --address 127.0.0.1`` (the ``app_url`` fixture), one page; read back from the Bokeh document:
the mesh stiffness and the vibration of every condition are plotted, with plausible values. Writes no file.
"""

from __future__ import annotations

import math

import pytest
from helpers import NAMES, cds, no_traceback, open_dashboard, wait_sources

pytestmark = pytest.mark.ui


def test_first_tab_plots_the_stiffness_and_the_vibration_of_every_condition(page, app_url):
    open_dashboard(page, app_url)
    wait_sources(page, [f"kt:{n}:source" for n in NAMES] + [f"wave:{n}:source" for n in NAMES])
    k = cds(page, "kt:perfect:source")["k_t"]
    assert 1.0 < min(k) < 1.2 and 1.8 < max(k) < 1.9, "healthy k_t should span ~1.12–1.86 GN/m (docs/model.md §10)"
    for n in NAMES:
        wave = cds(page, f"wave:{n}:source")
        w = wave["w"]
        assert len(w) > 100 and len(wave["angle"]) == len(w), f"the {n} waveform has too few points"
        assert all(math.isfinite(x) for x in w), f"the {n} waveform holds NaN or inf"
        assert max(w) > min(w), f"the {n} waveform is flat"
    assert page.locator("canvas").count() >= 4
    no_traceback(page)
