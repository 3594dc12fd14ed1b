"""Two Bokeh replacements that skip computing property defaults Bokeh would compute and then not use.

* :func:`apply_serialise` — ``HasProps.query_properties_with_values(include_defaults=False)``, what serialising a
  model asks for, without first reading (computing and validating) every default it then leaves out;
* :func:`apply_walk` — ``bokeh.model.util.visit_immediate_value_references``, the model-graph walk, without reading
  the unset properties whose immutable default holds no model.

Each has an ``apply``/``restore`` pair (idempotent; restore puts Bokeh's own function back) and a self-check that
compares the replacement with Bokeh's function on a small page (:mod:`gearviz.ui.compat.probe`).
"""

from __future__ import annotations

import functools
from typing import Any

_ORIGINAL: dict[str, Any] = {}


def bokeh_query_properties() -> Any:
    """Bokeh's own ``HasProps.query_properties_with_values`` (whether or not the replacement is applied)."""
    from bokeh.core.has_props import HasProps
    return _ORIGINAL.get("query", HasProps.query_properties_with_values)


def bokeh_visit_references() -> Any:
    """Bokeh's own ``bokeh.model.util.visit_immediate_value_references``."""
    from bokeh.model import util
    return _ORIGINAL.get("visit", util.visit_immediate_value_references)


def _make_query(original: Any) -> Any:
    from bokeh.core.property.descriptors import UnsetValueError
    from bokeh.core.property.singletons import Undefined
    from bokeh.core.property.wrappers import PropertyValueContainer

    def query_properties_with_values(self: Any, query: Any, *, include_defaults: bool = True,
                                     include_undefined: bool = False) -> dict[str, Any]:
        if include_defaults:
            return original(self, query, include_defaults=True, include_undefined=include_undefined)
        themed = self.themed_values()
        themed_keys = set(themed) if themed is not None else set()
        selected = set(self._property_values) | set(self._unstable_default_values) | themed_keys
        result: dict[str, Any] = {}
        for key in self.properties(_with_props=True):
            descriptor = self.lookup(key)
            if not query(descriptor):
                continue
            if key not in selected and descriptor.property._default is not Undefined:
                continue                      # a default Bokeh would compute and then leave out
            try:
                value = descriptor.get_value(self)
            except UnsetValueError:
                if not include_undefined:
                    raise
                value = Undefined
            else:
                if key not in selected:
                    continue
                if (key not in themed_keys and isinstance(value, PropertyValueContainer)
                        and key in self._unstable_default_values):
                    continue                  # an unmodified mutable default
            result[key] = value
        return result

    return query_properties_with_values


def apply_serialise() -> None:
    """Serialising a model no longer computes, for every property it leaves out, that property's default.

    Bokeh 3 reads *every* property first (computing and validating each default: it learns so whether a required
    property is unset) and only then keeps the set ones, the mutable defaults and the theme's values. The
    replacement skips a property that is not selected and has a default before reading it; a property without a
    default is read as before, so an unset required property still raises. ``include_defaults=True`` is Bokeh's.
    """
    from bokeh.core.has_props import HasProps
    if "query" in _ORIGINAL:
        return
    original = HasProps.__dict__["query_properties_with_values"]
    _ORIGINAL["query"] = original
    HasProps.query_properties_with_values = _make_query(original)  # type: ignore[method-assign]


def restore_serialise() -> None:
    from bokeh.core.has_props import HasProps
    if "query" in _ORIGINAL:
        HasProps.query_properties_with_values = _ORIGINAL.pop("query")  # type: ignore[method-assign]


def _holds_a_model(value: Any) -> bool:
    from bokeh.core.has_props import HasProps
    if isinstance(value, HasProps):
        return True
    if isinstance(value, (list, tuple, set, frozenset)):
        return any(_holds_a_model(v) for v in value)
    if isinstance(value, dict):
        return any(_holds_a_model(k) or _holds_a_model(v) for k, v in value.items())
    return False


@functools.cache
def _must_read(cls: type) -> frozenset[str]:
    """The reference properties of ``cls`` whose unset value may hold a model (read as Bokeh does)."""
    return frozenset(name for name, prop in cls.properties_with_refs().items()
                     if prop._may_have_unstable_default() or _holds_a_model(prop._default))


def _make_visit(original: Any) -> Any:
    from bokeh.core.has_props import HasProps
    from bokeh.model import util

    visit_value = util.visit_value_and_its_immediate_references

    def visit_immediate_value_references(value: Any, visitor: Any) -> None:
        if not isinstance(value, HasProps) or value.themed_values() is not None:
            original(value, visitor)
            return
        held, unstable, read = value._property_values, value._unstable_default_values, _must_read(type(value))
        for attr in value.properties_with_refs():
            if attr in held:
                visit_value(held[attr], visitor)
            elif attr in unstable:
                visit_value(unstable[attr], visitor)
            elif attr in read:
                visit_value(getattr(value, attr), visitor)

    return visit_immediate_value_references


def apply_walk() -> None:
    """The model-graph walk (every root added, every patch with new models) reads only the values a model holds
    and the unset properties whose default may hold a model (decided once per class); a model with theme values
    is walked by Bokeh's own function."""
    from bokeh.model import util
    if "visit" in _ORIGINAL:
        return
    original = util.visit_immediate_value_references
    _ORIGINAL["visit"] = original
    util.visit_immediate_value_references = _make_visit(original)


def restore_walk() -> None:
    from bokeh.model import util
    if "visit" in _ORIGINAL:
        util.visit_immediate_value_references = _ORIGINAL.pop("visit")


def _serialised(d: Any) -> bool:
    return d.serialized


def check_serialise() -> str | None:
    """The probe page serialised by Bokeh's function and by the replacement: same JSON, and the same values for
    every model under a theme (theme values are sent like set ones)."""
    from bokeh.core.has_props import HasProps
    from bokeh.themes import Theme

    from .probe import document_json, probe_document

    doc = probe_document()
    own = bokeh_query_properties()
    mine = _make_query(own)
    was = HasProps.__dict__["query_properties_with_values"]
    try:
        HasProps.query_properties_with_values = own  # type: ignore[method-assign]
        want = document_json(doc)
        HasProps.query_properties_with_values = mine  # type: ignore[method-assign]
        got = document_json(doc)
    finally:
        HasProps.query_properties_with_values = was  # type: ignore[method-assign]
    if got != want:
        return "the probe page serialises differently"
    theme = doc.theme
    doc.theme = Theme(json={"attrs": {"Plot": {"min_border": 7}, "Title": {"text_font_size": "15px"}}})
    try:
        for m in doc.models:          # the whole matrix of queries is in tests/ui/test_panel_compat.py
            a = own(m, _serialised, include_defaults=False)
            b = mine(m, _serialised, include_defaults=False)
            if a.keys() != b.keys() or any(a[k] is not b[k] and a[k] != b[k] for k in a):
                return f"{type(m).__name__} queried differently"
    finally:
        doc.theme = theme
    return None


def check_walk() -> str | None:
    """The models of the probe page found by Bokeh's walk and by the replacement: the same set, and the same
    immediate references model by model."""
    from bokeh.model import util

    from .probe import probe_document

    doc = probe_document()
    own = bokeh_visit_references()
    mine = _make_visit(own)
    was = util.visit_immediate_value_references
    try:
        util.visit_immediate_value_references = own
        want = {m.id for m in util.collect_models(*doc.roots)}
        util.visit_immediate_value_references = mine
        got = {m.id for m in util.collect_models(*doc.roots)}
    finally:
        util.visit_immediate_value_references = was
    if got != want or len(want) < 10:
        return f"the walk found {len(got)} models, Bokeh's {len(want)}"
    for m in doc.models:
        a: list[Any] = []
        b: list[Any] = []
        own(m, a.append)
        mine(m, b.append)
        if sorted(x.id for x in a) != sorted(x.id for x in b):
            return f"{type(m).__name__} walked differently"
    return None
