"""Studies: results over one or many runs of the models.

``tasks`` (each task of the report as a function), ``report`` (the reproduction
report), ``capability`` (the Monte-Carlo capability test), ``workshift`` (repeated
tightenings from the battery pack), ``metrics`` (peaks, overshoot, settling,
errors) and ``thermal`` (the two-node heat model: it sits here, not in models,
because it uses ``tasks``' ``SearchError`` and ``run_failure``).  It may import
loading, solver and models, never views, course or tools.
"""
