"""Models: the physics of each subsystem, built on the solver.

``motor``, ``drivetrain``, ``screw``, ``pi`` (PI with saturation and anti-windup;
named so as not to shadow python-control's ``control``), ``cascade``,
``tightening``, ``vdi2230``, ``battery``, ``energy``, ``symbolic`` (the sympy
derivations), ``program`` (the tightening-program and joint loader: it sits here,
not in loading, because it computes with ``drivetrain`` and ``screw``) and
``simulation`` (the closed loops as systems of the engine: it composes ``motor``,
``drivetrain``, ``screw`` and ``pi``).  It may import :mod:`~nutrunner_helpers.loading`
and :mod:`~nutrunner_helpers.solver`, never studies, views, course or tools.
"""
