"""An alias of :mod:`gearviz.ui.compat` under the module name that older imports use; the Panel, Bokeh and Tornado
internals are registered and guarded there (docs/internals.md)."""

from .compat import (  # noqa: F401 - re-exported
    OfflineVanilla,
    accept_one_connection_per_wakeup,
    local_styles_for_detached_models,
    one_model_walk,
    serve_own_stylesheets,
)
