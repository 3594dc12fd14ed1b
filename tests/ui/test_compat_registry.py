"""The guard of gearviz's Panel/Bokeh/Tornado internals (gearviz/ui/compat): each entry on and off gives the same
dashboard document, an unverified version or a failed self-check keeps the upstream behaviour with one warning,
GEARVIZ_COMPAT switches entries off, and applying and restoring are idempotent."""

from __future__ import annotations

import logging
from importlib import metadata

import pytest
from compat_pages import canonical, first_difference, page_json

from gearviz.ui import compat
from gearviz.ui.compat import registry

ENTRIES = [e.name for e in compat.entries()]


@pytest.fixture
def guard(monkeypatch):
    """The registry as the test found it afterwards: same entries applied, real versions, decisions forgotten."""
    monkeypatch.delenv(registry.ENV, raising=False)
    monkeypatch.delenv(registry.ENV_VERSIONS, raising=False)
    before = {e.name: e.applied for e in compat.entries()}
    registry.reset()
    yield registry
    registry.force_versions(None)
    compat.restore_all()
    monkeypatch.undo()
    registry.reset()
    compat.apply_all([n for n, on in before.items() if on])


def test_every_entry_is_documented_and_verified_on_the_installed_versions():
    assert set(compat.PAGE_ENTRIES) | set(compat.SERVER_ENTRIES) == set(ENTRIES)
    for e in compat.entries():
        for field in ("touches", "replaces", "why", "buys", "upstream"):
            assert getattr(e, field).strip(), (e.name, field)
        assert e.verified and all(registry._within(metadata.version(p), v) for p, v in e.verified.items()), e.name
        assert (e.apply is None) == (e.restore is None), e.name


def test_the_version_line_is_major_minor():
    assert registry._release("3.9.0rc1") == (3, 9, 0) and registry._release("1.10.2.post1") == (1, 10, 2)
    assert registry._within("3.9.2", "3.9") and registry._within("3.9.0rc1", "3.9")
    assert not registry._within("3.10.0", "3.9") and not registry._within("4.0", "3.9")
    assert not registry._within("not installed", "3.9") and not registry._within("3.9.2", "")


def test_the_self_checks_pass_here(guard):
    for e in compat.entries():
        assert e.check() is None, e.name


def test_an_unknown_version_disables_every_entry_with_one_warning_each(guard, caplog):
    from bokeh.core.has_props import HasProps
    from bokeh.model import util
    from panel.widgets.base import Widget

    compat.restore_all()
    theirs = (HasProps.query_properties_with_values, util.visit_immediate_value_references,
              Widget._process_param_change)
    guard.force_versions({"panel": "1.10.0", "bokeh": "4.0.0", "tornado": "7.0"})
    with caplog.at_level(logging.WARNING, logger="gearviz"):
        assert compat.apply_all() == dict.fromkeys(ENTRIES, False)
        compat.apply_all()                                   # decided once: no second warning
        compat.local_styles_for_detached_models()
        compat.accept_one_connection_per_wakeup()
    lines = [r for r in caplog.records if r.name == "gearviz"]
    assert len(lines) == len(ENTRIES) and all(r.levelno == logging.WARNING for r in lines)
    for name in ENTRIES:
        (line,) = [r.getMessage() for r in lines if repr(name) in r.getMessage()]
        assert "unverified version" in line and "verified on" in line, line
    assert (HasProps.query_properties_with_values, util.visit_immediate_value_references,
            Widget._process_param_change) == theirs
    assert not compat.page_script_allowed()


def test_the_versions_can_be_forced_from_the_environment(guard, monkeypatch):
    monkeypatch.setenv(registry.ENV_VERSIONS, "bokeh=3.10.1")
    assert not compat.is_on("serialise_skip_defaults") and not compat.is_on("walk_skip_defaults")
    assert compat.is_on("no_mathjax")                         # a Panel entry: Panel's version is the real one


@pytest.mark.parametrize("value, off", [("off", set(ENTRIES)), ("plain_tooltips, no_mathjax",
                                                                  {"plain_tooltips", "no_mathjax"}), ("on", set())])
def test_the_environment_variable_switches_entries_off(guard, monkeypatch, caplog, value, off):
    compat.restore_all()
    monkeypatch.setenv(registry.ENV, value)
    with caplog.at_level(logging.WARNING, logger="gearviz"):
        got = compat.apply_all()
    assert {n for n, on in got.items() if not on} == off
    assert len([r for r in caplog.records if r.name == "gearviz"]) == len(off)
    assert all(registry.ENV in r.getMessage() for r in caplog.records if r.name == "gearviz")


def test_a_failing_self_check_keeps_bokehs_serialiser(guard, monkeypatch, caplog):
    from bokeh.core.has_props import HasProps

    from gearviz.ui.compat import bokeh_defaults

    compat.restore_all()
    make = bokeh_defaults._make_query

    def dropping(original):                                 # a replacement that loses one property
        fn = make(original)

        def query(self, q, **kw):
            out = fn(self, q, **kw)
            out.pop("name", None)
            return out
        return query

    monkeypatch.setattr(bokeh_defaults, "_make_query", dropping)
    own = HasProps.query_properties_with_values
    with caplog.at_level(logging.WARNING, logger="gearviz"):
        assert not compat.apply("serialise_skip_defaults")
    assert HasProps.query_properties_with_values is own
    (line,) = [r.getMessage() for r in caplog.records if r.name == "gearviz"]
    assert "serialise_skip_defaults" in line and "self-check failed" in line, line


def test_a_failing_self_check_keeps_bokehs_walk(guard, monkeypatch):
    from bokeh.model import util

    from gearviz.ui.compat import bokeh_defaults

    compat.restore_all()
    make = bokeh_defaults._make_visit

    def missing(original):                                  # a walk that misses the sources' selections
        fn = make(original)
        return lambda value, visitor: fn(value, lambda m: None if type(m).__name__ == "Selection" else visitor(m))

    monkeypatch.setattr(bokeh_defaults, "_make_visit", missing)
    own = util.visit_immediate_value_references
    ok, why = registry.decide("walk_skip_defaults")
    assert not ok and "self-check failed" in why, why
    assert not compat.apply("walk_skip_defaults") and util.visit_immediate_value_references is own


def test_a_check_that_raises_counts_as_failed(guard, monkeypatch):
    def broken():
        raise AttributeError("no such internal")
    monkeypatch.setattr(compat.entry("no_mathjax"), "check", broken)
    ok, why = registry.decide("no_mathjax")
    assert not ok and "AttributeError: no such internal" in why


def test_apply_and_restore_are_idempotent_and_put_the_upstream_objects_back(guard):
    import panel.io.resources as res
    import panel.reactive
    import tornado.netutil
    from bokeh.core.has_props import HasProps
    from bokeh.model import util
    from panel.widgets.base import Widget

    def upstream():
        return (HasProps.__dict__["query_properties_with_values"], util.visit_immediate_value_references,
                res._panel_use_mathjax, Widget.__dict__["_process_param_change"], panel.reactive.CDN_DIST,
                tornado.netutil._DEFAULT_BACKLOG, compat.OfflineVanilla.__dict__.get("_resources"))

    compat.restore_all()
    theirs = upstream()
    assert theirs[-1] is None and theirs[5] == 128
    compat.apply_all()
    once = upstream()
    compat.apply_all()
    assert upstream() == once                               # applied twice: not wrapped twice
    assert all(a is not b for a, b in zip(once, theirs, strict=True)), "an entry changed nothing"
    compat.restore_all()
    compat.restore_all()
    assert upstream() == theirs


# --------------------------------------------------------------------------------------------------
# the same document with each entry on and off
# --------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def upstream_page():
    """The dashboard page with every entry restored (Panel's and Bokeh's own behaviour), and the entries that
    were applied before."""
    before = [e.name for e in compat.entries() if e.applied]
    compat.restore_all()
    try:
        yield page_json()
    finally:
        compat.apply_all(before)


DIFFERS = {"plain_tooltips": {"tooltips_as_text": True}, "own_stylesheets": {"cdn_as_local": True},
           "detached_stylesheets": {"cdn_as_local": True}, "page_script": {"drop_page_script": True},
           "repull_buffers": {"drop_page_script": True}}
"""The documented difference of an entry, written away before the comparison (tests/ui/compat_pages.py)."""


@pytest.mark.parametrize("name", compat.PAGE_ENTRIES)
def test_each_entry_on_and_off_gives_the_same_document(upstream_page, guard, name):
    compat.restore_all()
    assert compat.apply(name)
    on = page_json()
    compat.restore_all()
    kw = DIFFERS.get(name, {})
    a, b = canonical(upstream_page, **kw), canonical(on, **kw)
    assert a == b, first_difference(a, b)
    if kw:                                                   # the documented difference is there, and only it
        assert canonical(upstream_page) != canonical(on), f"{name} no longer changes the page"


def test_every_entry_on_gives_the_same_document_as_every_entry_off(upstream_page, guard):
    compat.apply_all(compat.PAGE_ENTRIES)
    on = page_json()
    kw = {k: True for d in DIFFERS.values() for k in d}
    a, b = canonical(upstream_page, **kw), canonical(on, **kw)
    assert a == b, first_difference(a, b)
    assert on["callbacks"] and len(on["roots"]) == len(upstream_page["roots"]) > 3
    assert "cdn.holoviz.org" in canonical(upstream_page) and "cdn.holoviz.org" not in canonical(on)
