"""The former home of gearviz's Panel/Bokeh internals, kept as an alias: they are registered and guarded in
:mod:`gearviz.ui.compat` now (docs/internals.md)."""

from .compat import (  # noqa: F401 - re-exported
    OfflineVanilla,
    accept_one_connection_per_wakeup,
    local_styles_for_detached_models,
    one_model_walk,
    serve_own_stylesheets,
)
