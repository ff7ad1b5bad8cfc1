"""Helper package of the nutrunner workbook, in subpackages by layer.

``loading`` (data/ to SI) < ``solver`` (the one engine) < ``models`` (the
physics) < ``studies`` (tasks, report, capability, ...) < ``views`` (figures and
slider panels) < ``course`` (checks and exercises) < ``tools`` (editions, site,
bench): a module imports its own layer and the layers below, never one above
(``tests/test_layers.py``).  Notebooks import it; it never imports a notebook.

Every module is also reachable by its own name from the package, imported on
first use: ``from nutrunner_helpers import tasks, widgets`` is
``nutrunner_helpers.studies.tasks`` and ``nutrunner_helpers.views.widgets``.
"""
import importlib as _importlib

# The workbook's matrices are 2x2 to 8x8: BLAS threads only add overhead, and on a
# busy machine (a shared JupyterHub, CI with other jobs) their wake-ups made a
# 20 ms simulation take seconds.  One thread, for numpy and scipy alike.
# scipy ships its own OpenBLAS: load it first, so that the limit reaches it too.
import numpy as _np  # noqa: F401
import scipy.linalg as _scipy_linalg  # noqa: F401
from threadpoolctl import threadpool_limits as _threadpool_limits

_threadpool_limits(limits=1, user_api="blas")

from .loading.parameters import ParameterError, load_parameters  # noqa: E402,F401

__version__ = "0.1.0"

#: Each module's subpackage: ``from nutrunner_helpers import tasks`` imports ``studies.tasks`` on first use
#: (lazily: ``import nutrunner_helpers`` stays cheap, and no layer is imported before it is needed).
_LAYER_OF = {
    **dict.fromkeys(["units", "schema", "parameters", "precision", "programs"], "loading"),
    **dict.fromkeys(["piecewise", "hybrid"], "solver"),
    **dict.fromkeys(["motor", "drivetrain", "screw", "pi", "cascade", "tightening", "vdi2230", "battery",
                     "energy", "symbolic", "program", "simulation", "winding", "loops"], "models"),
    **dict.fromkeys(["tasks", "report", "capability", "workshift", "metrics", "thermal", "sweep", "margins"], "studies"),
    **dict.fromkeys(["plots", "panel", "widgets", "bolt_view", "heat_view", "tightening_views", "tuning_maps",
                     "diagrams", "frequency_view"], "views"),
    **dict.fromkeys(["checks", "core", "exercises", "exercises_bolt", "exercises_capability", "exercises_cascade",
                     "exercises_heat", "exercises_frequency"], "course"),
    **dict.fromkeys(["edition", "website"], "tools"),
}


def __getattr__(name):
    layer = _LAYER_OF.get(name)
    if layer is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = _importlib.import_module(f"{__name__}.{layer}.{name}")
    globals()[name] = module
    return module


def __dir__():
    return sorted(set(globals()) | set(_LAYER_OF))
