"""One schema: a parameter declared only in :class:`~gearviz.dynamics.DynamicsConfig` reaches every layer.

The test copies the package, adds one made-up parameter to the dynamic model's schema (one line, nothing else) and
checks, in a fresh interpreter on the copy, that the parameter is a sidebar field with its label and bounds, a
``gearviz simulate --set`` field in the CLI help, a sweep axis, a field of the scenario in the dashboard's link, a
field of the snapshot the pipeline caches on (so it is in the cache key), and refused outside its bounds by name.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ANCHOR = "    # not dashboard fields: the reference ODE solver takes 15–40 s a record\n"
MADE_UP = ('    made_up = Number(1.5, bounds=(0.5, 2.5), unit="N", label="Made-up preload P [N]",\n'
           '                     doc="A preload only this test declares [N]")\n')

CHECKS = textwrap.dedent('''
    import contextlib, io
    import gearviz
    from gearviz.cli import build_parser
    from gearviz.errors import InputError
    from gearviz.pipeline import Pipeline
    from gearviz.scenario import Scenario
    from gearviz.sweep.axes import axis_fields
    from gearviz.ui.session.links import decode_scenario, encode_scenario
    from gearviz.ui.editors.scenario_panel import ScenarioPanel
    from gearviz.ui.session.state import SessionState

    assert gearviz.__file__.startswith(COPY), gearviz.__file__

    # the sidebar: a field with the schema's label, range and default; a value typed is submitted, one out of
    # range refused naming the range
    state = SessionState(scenario=Scenario())
    panel = ScenarioPanel(state)
    w = panel.widgets["made_up"]
    assert w.label == "Made-up preload P [N]", w.label
    assert "Allowed range [0.5, 2.5]" in w.description and "default 1.5" in w.description, w.description
    assert w.value == "1.5"
    w.value = "2"
    assert dict(state.scenario.dynamics)["made_up"] == 2.0, state.scenario.dynamics
    assert state.scenario.dynamics_params().made_up == 2.0
    w.value = "9"
    assert "2.5" in state.error and "made_up" in state.error, state.error
    assert dict(state.scenario.dynamics)["made_up"] == 2.0 and w.value == "2"

    # the CLI: a --set field of `gearviz simulate` (its help lists it) and a sweep axis with its bounds
    sub = next(a for a in build_parser()._actions if a.dest == "cmd").choices["simulate"]
    assert "made_up" in " ".join(sub.format_help().split()), sub.format_help()
    assert axis_fields(Scenario())["made_up"][2:4] == (0.5, 2.5)

    # the link: the scenario travels with it and comes back equal
    sc = state.scenario
    assert decode_scenario(encode_scenario(sc)) == sc

    # the cache key: the snapshot carries it, so two values are two records
    pipe = Pipeline()
    geo, lay = sc.geometry(), sc.conditions[0].layout
    other = sc.replace(dynamics={"made_up": 1.0})
    assert pipe._record_key(geo, lay, sc.dynamics_params()) != pipe._record_key(geo, lay, other.dynamics_params())

    # the API and a scenario file: refused outside the bounds, naming the field
    try:
        Scenario(dynamics={"made_up": 3.0})
    except InputError as e:
        assert e.field == "made_up" and "[0.5, 2.5]" in e.message, (e.field, e.message)
    else:
        raise AssertionError("out-of-range made_up accepted")
    print("ok")
''')


def test_a_parameter_declared_only_in_the_schema_reaches_widget_cli_link_and_cache_key(tmp_path):
    copy = tmp_path / "pkg"
    shutil.copytree(ROOT / "gearviz", copy / "gearviz", ignore=shutil.ignore_patterns("__pycache__"))
    params = copy / "gearviz" / "dynamics" / "parameters.py"
    text = params.read_text(encoding="utf-8")
    assert text.count(ANCHOR) == 1
    params.write_text(text.replace(ANCHOR, MADE_UP + ANCHOR), encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": str(copy), "GEARVIZ_COMPAT": os.environ.get("GEARVIZ_COMPAT", "")}
    run = subprocess.run([sys.executable, "-c", f"COPY = {str(copy)!r}\n" + CHECKS], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and run.stdout.strip().endswith("ok"), run.stdout[-2000:] + run.stderr[-4000:]
