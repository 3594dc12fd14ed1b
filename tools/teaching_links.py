"""The links of docs/teaching.md, one per step of the lesson (``python tools/teaching_links.py [BASE_URL]``).

Each link opens the dashboard on one exercise: the scenario (``s=``, :func:`gearviz.ui.session.links.encode_scenario`),
the view (``tab``, ``signal``, ``cond``, ``tooth``, ``h``, ``unit``, ``focus``, ``diff``: :mod:`gearviz.ui.session.url_state`)
and the part of the page scrolled into view (``at``: :data:`gearviz.ui.views.lesson.LANDINGS`), so that the step's plots are
on the first screen. Step 2 has two links: its stiffness, then its vibration. ``tests/ui/test_teaching.py`` checks
that docs/teaching.md holds exactly these links, opens each in Chromium at 1400 × 1000 and 900 × 800, checks that
the step's plots are in view and writes the lesson's screenshots (docs/teaching_<step>.png, _900.png).
"""

from __future__ import annotations

import sys
from urllib.parse import urlencode

from gearviz.geometry import derive
from gearviz.pitting import Pit, PitLayout
from gearviz.scenario import Condition, Scenario
from gearviz.ui.session.links import encode_scenario

BASE = "http://127.0.0.1:5006/app"
ONE_PIT_TOOTH = 9
"""0-based tooth carrying the single pit of step 2 (the page calls it tooth 10)."""


def one_pit_scenario() -> Scenario:
    """perfect; one pit (radius 1 mm, depth 1 mm, mid-face on the pitch line of tooth 10); the same pit 2 mm deep.
    The damage labels are the depths (0, 1, 2 mm), so the ranking correlates the features with the depth."""
    geo = derive()
    healthy = PitLayout.healthy(geo.pinion.Z)

    def pit(depth_mm: float) -> PitLayout:
        p = Pit(u_mm=geo.pinion.pitch_height * 1e3, z_mm=geo.L * 1e3 / 2, radius_mm=1.0, depth_mm=depth_mm)
        return healthy.with_tooth(ONE_PIT_TOOTH, (p,))
    # labels: the pit's depth in mm (both pitted conditions have the same pitted area, which cannot rank them)
    return Scenario(conditions=(Condition("perfect", healthy, 0.0), Condition("one pit", pit(1.0), 1.0),
                                Condition("2 mm deep", pit(2.0), 2.0)))


def steps() -> list[tuple[str, Scenario | None, dict[str, str]]]:
    """(step key, scenario or None for the default propagation, view arguments) of each lesson step."""
    one = one_pit_scenario()
    pit = {"tab": "teeth", "cond": "one pit", "tooth": str(ONE_PIT_TOOTH + 1), "diff": "1"}
    return [
        ("1-pits", None, {"tab": "teeth", "cond": "severe", "tooth": "4", "at": "pits"}),
        ("2-one-pit", one, {**pit, "at": "stiffness"}),
        ("2-one-pit-vibration", one, {**pit, "at": "waveform"}),
        ("3-vibration", None, {"tab": "teeth", "signal": "raw", "focus": "severe", "at": "waveform"}),
        ("4-spectrum", None, {"tab": "spectrum", "signal": "raw", "h": "1", "unit": "order", "at": "spectrum"}),
        ("5-features", None, {"tab": "ranking", "at": "ranking"}),
        ("6-robustness", None, {"tab": "studies", "at": "studies"}),
    ]


def link(scenario: Scenario | None, view: dict[str, str], base: str = BASE) -> str:
    """The dashboard link of one step."""
    args = dict(view)
    if scenario is not None:
        args["s"] = encode_scenario(scenario)
    return f"{base}?{urlencode(args)}"


def links(base: str = BASE) -> dict[str, str]:
    """Step key → link."""
    return {key: link(sc, view, base) for key, sc, view in steps()}


if __name__ == "__main__":
    for key, url in links(sys.argv[1] if len(sys.argv) > 1 else BASE).items():
        print(f"{key}\t{url}")
