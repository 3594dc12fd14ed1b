"""The dashboard (Panel), in folders by role; the core (``gearviz/*.py``) knows nothing of it.

* :mod:`~gearviz.ui.session`: one browser session's store (:class:`~gearviz.ui.session.state.SessionState`), its undo
  history, its link, and the words the page uses;
* :mod:`~gearviz.ui.editors`: the controls that change a session's inputs (sidebar, pit editor, player, Explore's
  sweep, the measured records);
* :mod:`~gearviz.ui.views`: what a session's result looks like (the linked figures, ranking, studies, Explore maps);
* :mod:`~gearviz.ui.page`: the page itself (template and layout, page script, downloads);
* :mod:`~gearviz.ui.compat`: the guarded Panel/Bokeh/Tornado internals (docs/internals.md);
* ``warm.py``: the classroom command's ``--setup`` script.
"""
