"""The Panel, Bokeh and Tornado internals gearviz leans on (gearviz/ui/compat) still behave as it assumes: each
replacement against the upstream function it replaces, on a whole dashboard page where it matters. The guard
around them is tested in tests/ui/test_compat_registry.py."""

from __future__ import annotations

import panel as pn
import pytest
from bokeh.document import Document
from bokeh.models import ImportedStyleSheet
from panel.io.resources import CDN_DIST

from gearviz.ui import compat
from gearviz.ui.compat import OfflineVanilla, one_model_walk
from gearviz.ui.compat import bokeh_defaults as bk
from gearviz.ui.compat import panel_patches as pp
from gearviz.ui.compat import server_and_page as srv


@pytest.fixture(autouse=True)
def upstream_first():
    """Each test starts from Panel's and Bokeh's own functions and leaves the registry as it found it (the tests
    apply the replacements directly, beside the registry)."""
    before = [e.name for e in compat.entries() if e.applied]
    compat.restore_all()
    yield
    for e in compat.entries():
        if e.restore is not None:
            e.restore()
        e.applied = False
    compat.apply_all(before)

def test_style_sheets_are_rewritten_from_the_cdn_to_this_server():
    doc = Document()
    col = pn.Column(pn.widgets.Button(label="x"), pn.pane.Markdown("y"))
    doc.add_root(col.get_root(doc))
    sheets = [s for r in doc.roots for s in r.select({"type": ImportedStyleSheet})]
    assert sheets and any(s.url.startswith(CDN_DIST) for s in sheets), "Panel no longer writes CDN URLs"
    pp.own_stylesheets(doc)
    urls = [s.url for r in doc.roots for s in r.select({"type": ImportedStyleSheet})]
    assert urls and not any("cdn.holoviz.org" in u for u in urls), urls
    assert all(u.startswith("static/extensions/panel/") for u in urls if "panel" in u), urls
    later = pn.pane.Markdown("made later in the session")     # Panel reads the prefix from the document
    model = later.get_root(doc)
    late = [s.url for s in model.select({"type": ImportedStyleSheet})]
    assert late and not any("cdn.holoviz.org" in u for u in late), late


def test_tornado_reads_its_accept_batch_size_from_the_module_global():
    import inspect

    import tornado.netutil

    src = inspect.getsource(tornado.netutil.add_accept_handler)
    assert "range(_DEFAULT_BACKLOG)" in src, "Tornado changed how many connections it accepts per wake-up"
    old = tornado.netutil._DEFAULT_BACKLOG
    try:
        srv.apply_accept()
        srv.apply_accept()
        assert tornado.netutil._DEFAULT_BACKLOG == 1
        srv.restore_accept()
        assert tornado.netutil._DEFAULT_BACKLOG == old
    finally:
        tornado.netutil._DEFAULT_BACKLOG = old


def _markdown_doc() -> Document:
    """A document with a Markdown pane as a root (Panel looks at the roots only: a template's items are roots)."""
    doc = Document()
    doc.add_root(pn.pane.Markdown("no LaTeX here").get_root(doc))
    return doc


def test_mathjax_is_left_out_of_a_page_with_markdown():
    import inspect

    import panel.io.resources as res

    assert "_panel_use_mathjax(roots)" in inspect.getsource(res.bundle_resources), \
        "Panel no longer decides on MathJax by panel.io.resources._panel_use_mathjax"
    doc = _markdown_doc()
    theirs = pp.panel_use_mathjax()
    assert theirs(doc.roots), "Panel no longer adds MathJax for a Markdown pane: the no_mathjax entry can go"
    old = res._panel_use_mathjax
    try:
        res._panel_use_mathjax = theirs
        with_it = res.bundle_resources(doc.roots, res.Resources(mode="server"))
        pp.restore_mathjax()
        pp.apply_mathjax()
        without = res.bundle_resources(doc.roots, res.Resources(mode="server"))
        pp.restore_mathjax()
        assert res._panel_use_mathjax is theirs
    finally:
        res._panel_use_mathjax = old
    assert any("mathjax" in str(f).lower() for f in with_it.js_files), "the bundle no longer names MathJax"
    assert not any("mathjax" in str(f).lower() for f in without.js_files), without.js_files


def test_offline_template_has_vanillas_files_without_the_web_font():
    vanilla = pn.template.VanillaTemplate
    assert any("fonts.googleapis.com" in u for u in vanilla._resources["css"].values()), \
        "Vanilla no longer loads a web font: OfflineVanilla can go"
    theirs = vanilla().resolve_resources(cdn=False)
    pp.apply_vanilla()
    ours = OfflineVanilla().resolve_resources(cdn=False)
    assert not any("googleapis" in u for u in ours["css"].values()), ours["css"]
    assert ours["css"] == {k: u for k, u in theirs["css"].items() if "googleapis" not in u}
    assert ours["js"] == theirs["js"] and ours["js_modules"] == theirs["js_modules"]
    assert any("bundled/vanillatemplate/" in u for u in ours["css"].values()), ours["css"]
    page = OfflineVanilla(title="t", main=[pn.pane.Markdown("x")])
    assert page._template == vanilla._template, "the subclass must render Vanilla's page"


def test_one_model_walk_defers_the_model_graph_to_its_end():
    doc = Document()
    with one_model_walk(doc):
        doc.add_root(pn.Column(pn.pane.Markdown("a"), pn.widgets.Button(label="b")).get_root(doc))
        doc.add_root(pn.Row(pn.pane.Markdown("c")).get_root(doc))
        inside = len(doc.models)
    assert inside == 0, "Bokeh recomputed the model graph inside Document.models.freeze()"
    assert len(doc.models) > 2


def test_a_detached_model_is_updated_with_this_servers_style_sheets(monkeypatch):
    import inspect

    import panel.reactive

    src = inspect.getsource(panel.reactive.Reactive._get_properties)
    assert "dist_url = CDN_DIST" in src, "Panel changed its style-sheet fallback"
    monkeypatch.setattr(panel.reactive, "CDN_DIST", panel.reactive.CDN_DIST)   # restored after the test
    md = pn.pane.Markdown("a")
    model = md.get_root(None)                       # no document, as a pane on a hidden tab
    before = [s.url for s in model.stylesheets if isinstance(s, ImportedStyleSheet)]
    assert any("cdn.holoviz.org" in u for u in before), before
    pp.apply_detached()
    md.object = "b"
    after = [s.url for s in md.get_root(None).stylesheets if isinstance(s, ImportedStyleSheet)]
    assert after and not any("cdn.holoviz.org" in u for u in after), after
    pp.restore_detached()


def test_a_plain_text_description_is_its_tooltips_text_and_markup_keeps_panels_rendering():
    from bokeh.models import Tooltip
    from bokeh.models.dom import HTML

    pp.apply_tooltips()
    pp.apply_tooltips()                         # idempotent: wrapped once
    doc = Document()
    text = "Module m [mm], range [0.5, 20]; Code name: module_mm (1…Z1, f_m·h < f_s/2)"
    tip = pn.widgets.TextInput(label="m", description=text).get_root(doc).description
    assert isinstance(tip, Tooltip) and tip.content == text, tip.content
    marked = pn.widgets.TextInput(label="b", description="The report of `gearviz reproduce`").get_root(doc).description
    assert isinstance(marked.content, HTML) and "<code>gearviz reproduce</code>" in str(marked.content.html)
    assert pn.widgets.TextInput(label="n").get_root(doc).description is None


def _references(d):
    return d.serialized and d.has_ref


def _serialised(d):
    return d.serialized


def test_serialising_without_reading_defaults_returns_what_bokeh_returns_for_every_model_of_a_page():
    from bokeh.core.has_props import HasProps
    from bokeh.themes import Theme

    from gearviz.ui.page.layout import build_dashboard
    from gearviz.ui.session.links import session_state

    bk.apply_serialise()
    bk.apply_serialise()                                       # a second call does not wrap the first
    bokeh_own = bk.bokeh_query_properties()
    assert bokeh_own.__module__ == "bokeh.core.has_props" and HasProps.query_properties_with_values is not bokeh_own
    doc = Document()
    with pn.io.server.set_curdoc(doc):
        page = build_dashboard(session_state(None))
        with one_model_walk(doc):
            page.template.server_doc(doc)
    # a theme gives every model theme values, which are sent like set values
    doc.theme = Theme(json={"attrs": {"Plot": {"min_border": 7}, "Title": {"text_font_size": "15px"}}})
    models = list(doc.models)
    assert len(models) > 300
    for m in models:
        for query in (_serialised, _references):
            for undefined in (False, True):
                want = bokeh_own(m, query, include_defaults=False, include_undefined=undefined)
                got = m.query_properties_with_values(query, include_defaults=False, include_undefined=undefined)
                assert got.keys() == want.keys(), m
                assert all(got[k] is want[k] or got[k] == want[k] for k in want), m
        assert m.properties_with_values(include_defaults=True) == bokeh_own(m, _serialised, include_defaults=True)
    themed = [m for m in models if m.themed_values()]
    assert themed and all("min_border" in m.query_properties_with_values(_serialised, include_defaults=False)
                          for m in themed if "min_border" in m.themed_values())
    # fewer property reads: only what is sent is read (the point of the replacement)
    fig = next(m for m in models if type(m).__name__ == "figure")
    assert len(fig.properties(_with_props=True)) > len(fig.query_properties_with_values(_serialised, include_defaults=False))


def test_a_required_property_left_unset_still_fails_serialisation():
    import pytest
    from bokeh.core.property.descriptors import UnsetValueError
    from bokeh.core.property.singletons import Undefined

    bk.apply_serialise()
    sheet = ImportedStyleSheet()                                 # url is required and has no default
    with pytest.raises(UnsetValueError):
        sheet.query_properties_with_values(_serialised, include_defaults=False)
    assert sheet.query_properties_with_values(_serialised, include_defaults=False,
                                              include_undefined=True)["url"] is Undefined


def test_the_model_walk_without_reading_defaults_finds_the_models_bokehs_walk_finds(monkeypatch):
    from bokeh.model import util
    from bokeh.models import Plot

    from gearviz.ui.page.layout import build_dashboard
    from gearviz.ui.session.links import session_state

    bk.apply_walk()
    bk.apply_walk()                                            # a second call does not wrap the first
    ours, bokeh_own = util.visit_immediate_value_references, bk.bokeh_visit_references()
    assert bokeh_own.__module__ == "bokeh.model.util" and ours.__module__ == bk.__name__
    doc = Document()
    kinds = set()
    with pn.io.server.set_curdoc(doc):
        page = build_dashboard(session_state(None))
        with one_model_walk(doc):
            page.template.server_doc(doc)
        for i in range(len(page.tabs.objects)):                 # each tab shown (and built) in turn
            page.tabs.active = i
            monkeypatch.setattr(util, "visit_immediate_value_references", ours)
            found = {m.id: type(m).__name__ for m in util.collect_models(*doc.roots)}
            monkeypatch.setattr(util, "visit_immediate_value_references", bokeh_own)
            want = {m.id: type(m).__name__ for m in util.collect_models(*doc.roots)}
            assert len(want) > 150 and found == want, page.tabs.objects[i].name
            kinds |= set(want.values())
    assert {"DataTabulator", "figure", "TextInput", "CustomJS", "PointDrawTool"} <= kinds
    # model by model too
    monkeypatch.setattr(util, "visit_immediate_value_references", ours)
    plot = next(m for m in doc.models if isinstance(m, Plot))
    for model in (plot, plot.toolbar, *plot.renderers):
        seen: dict[str, list[str]] = {"ours": [], "bokeh": []}
        ours(model, seen["ours"].append)
        bokeh_own(model, seen["bokeh"].append)
        assert sorted(m.id for m in seen["ours"]) == sorted(m.id for m in seen["bokeh"]) and seen["bokeh"]


def test_the_measured_overlays_attributes_on_a_view_are_not_panels_or_params():
    """measured_overlay.py keeps its parts on gearviz's own view objects (``_measured``, ``_measured_attach``): not
    an upstream internal, as long as Panel and param use neither name."""
    import param

    for cls in (pn.viewable.Viewer, param.Parameterized, pn.viewable.Viewable):
        for name in ("_measured", "_measured_attach"):
            assert not any(name in vars(k) for k in cls.__mro__), (cls, name)
