"""Course: the check cells and the exercises' check functions.

``checks`` (the check-cell helpers the notebooks call; it re-exports every
exercise check) and ``exercises``, ``exercises_bolt``, ``exercises_capability``,
``exercises_cascade``, ``exercises_heat`` (each check returns an ``Answer`` and
never raises).  It may import every layer below (loading, solver, models,
studies, views), never tools.
"""
