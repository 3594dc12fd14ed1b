"""The report renders into a document of its own: on a server the process's current Bokeh document can be a closed
session's, already destroyed, and the report must not depend on it."""

from __future__ import annotations

import re

import pytest
from bokeh.document import Document
from bokeh.io import curdoc
from bokeh.io.state import curstate

from gearviz.pipeline import shared_pipeline
from gearviz.report import scenario_report
from gearviz.scenario import Scenario
from gearviz.studies import damping_study, noise_study


@pytest.fixture(scope="module")
def study():
    sc = Scenario()
    return (shared_pipeline().run(sc), damping_study(sc, zetas=(0.05, 0.1)), noise_study(sc, snrs=(None, 0.0)))


def _without_ids(page: str) -> str:
    page = re.sub(r'"(id|root_id|elementid)":"[^"]*"', "", page)
    page = re.sub(r"p\d{4,}", "p", page)
    return re.sub(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}", "U", page)


def test_report_does_not_use_the_current_document(study):
    before = _without_ids(scenario_report(*study))
    doc = curdoc()

    def session(event) -> None:
        pass
    doc.on_change(session)
    doc.destroy(session)            # what a closed session leaves as the current document of a server thread
    try:
        with pytest.raises(AttributeError):
            doc.theme               # noqa: B018 - the destroyed document really is unusable
        after = _without_ids(scenario_report(*study))
    finally:
        curstate().document = Document()     # a usable current document for the tests that follow
    assert after == before          # the same page, model for model
    assert "Stiffness reduction per mesh period" in after
