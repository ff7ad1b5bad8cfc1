"""Views: what the notebooks show.

``plots`` (figures, units on axes, the status colours), ``panel`` (the one live
panel: controls, readout, blitting, static image; every slider view is a subclass),
``widgets`` (the time-response panel and the notebook 03-10 views), ``bolt_view``,
``heat_view``, ``tightening_views``,
``tuning_maps`` (P-I tuning maps; named so as not to collide with
``cascade.tuning()``) and ``diagrams`` (circuit and free-body pictures).  It may
import loading, solver, models and studies, never course or tools.
"""
