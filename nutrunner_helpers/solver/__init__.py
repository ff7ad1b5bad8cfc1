"""Solver: the one exact engine of every hybrid system.

``piecewise`` (one linear piece ``z' = M z``: exact samples, event location,
exact extrema and crossings) and ``hybrid`` (the event loop, the mode chosen by
the dynamics, sliding modes, guards, the one result type ``SimResult``).  It
knows no physics: it may import :mod:`nutrunner_helpers.loading` only (today it
imports neither), never models, studies, views, course or tools.
"""
