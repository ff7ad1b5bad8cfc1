"""Helper package of the nutrunner workbook.

One module per physical subsystem or job: ``parameters`` (data/ to SI),
``units``, ``motor``, ``drivetrain``, ``screw``, ``control``,
``simulation``, ``metrics``, ``energy``, ``symbolic``, ``plots``,
``widgets``, ``checks``, ``report`` and ``bench``.  Notebooks import it; it
never imports a notebook.
"""
from .parameters import ParameterError, load_parameters  # noqa: F401

__version__ = "0.1.0"
