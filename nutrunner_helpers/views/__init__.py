"""Views: what the notebooks show.

``plots`` (figures and units on axes), ``widgets`` (the slider panel and the
notebook 03-09 views), ``bolt_view``, ``heat_view``, ``tightening_views``,
``tuning_maps`` (P-I tuning maps; named so as not to collide with
``cascade.tuning()``) and ``diagrams`` (circuit and free-body pictures).  It may
import loading, solver, models and studies, never course or tools.
"""
