"""Models: the physics of each subsystem, built on the solver.

``motor``, ``drivetrain``, ``screw``, ``pi`` (PI with saturation and anti-windup;
named so as not to shadow python-control's ``control``), ``cascade``,
``tightening``, ``vdi2230``, ``battery``, ``energy``, ``symbolic`` (the sympy
derivations), ``program`` (a program's speeds for one motor, and the joints: it
computes with ``drivetrain`` and ``screw``; the file itself is read by
``loading.programs``) and ``simulation`` (the closed loops as systems of the
engine: it composes ``motor``, ``drivetrain``, ``screw`` and ``pi``).  A model
reads no file: what it needs comes in the ``Parameters`` that ``load_parameters``
loaded (``tests/test_data_reading.py``).  It may import
:mod:`~nutrunner_helpers.loading` and :mod:`~nutrunner_helpers.solver`, never
studies, views, course or tools.
"""
