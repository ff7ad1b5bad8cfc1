"""The package's layering, read from its imports.

``loading < solver < models < studies < views < course < tools``: a module
imports its own layer and the layers below, never one above (relative or
absolute imports of ``nutrunner_helpers.*``, at the top of a file or inside a
function), and the package never imports a notebook.  The package's own
``__init__``, ``__main__`` (the command line) and the ``bench`` shim sit above
every layer.
"""
import ast
from pathlib import Path

import pytest

import nutrunner_helpers

PACKAGE = "nutrunner_helpers"
ROOT = Path(nutrunner_helpers.__file__).resolve().parent
LAYERS = ("loading", "solver", "models", "studies", "views", "course", "tools")
#: The folder of the notebooks as a package, and the packages that import a notebook as a module.
NOTEBOOK_IMPORTERS = {"notebooks", "importnb", "nbimporter", "ipynb"}
TOP = len(LAYERS)        # the package's own modules (__init__, __main__, bench): above every layer


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join((PACKAGE,) + parts)


def rank(module: str) -> int | None:
    """The layer of ``nutrunner_helpers.<layer>...`` (its index), TOP for the package's own modules, else None."""
    parts = module.split(".")
    if parts[0] != PACKAGE:
        return None
    if len(parts) > 1 and parts[1] in LAYERS:
        return LAYERS.index(parts[1])
    return TOP


def imported_modules(source: str, module: str, is_package: bool) -> list[tuple[int, str]]:
    """Every module ``source`` (the text of ``module``) imports, as absolute names, with its line."""
    package = module if is_package else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            found.append((node.lineno, target))
            # from . import tasks / from ..studies import tasks: the names may be modules too
            found += [(node.lineno, f"{target}.{alias.name}") for alias in node.names if alias.name != "*"]
    return found


def violations(source: str, module: str, is_package: bool = False) -> list[str]:
    """The imports of ``module`` that go up a layer, or to a notebook."""
    own = rank(module)
    bad = []
    for line, target in imported_modules(source, module, is_package):
        parts = target.split(".")
        if parts[0] in NOTEBOOK_IMPORTERS:
            bad.append(f"{module}:{line} imports a notebook ({target})")
            continue
        layer = rank(target)
        if layer is not None and layer > own:
            bad.append(f"{module}:{line} imports {target}, a higher layer ({LAYERS[own]} < {_name(layer)})")
    return bad


def _name(layer: int) -> str:
    return LAYERS[layer] if layer < TOP else "the package itself"


def _modules():
    return sorted(ROOT.rglob("*.py"))


def test_every_module_is_in_a_layer():
    """Apart from the package's own __init__, __main__ and the bench shim, every module is in a layer."""
    loose = [p.name for p in _modules() if p.parent == ROOT and p.name not in ("__init__.py", "__main__.py",
                                                                               "bench.py")]
    strays = [str(p.relative_to(ROOT)) for p in _modules() if p.parent != ROOT and p.parent.name not in LAYERS]
    assert loose == [] and strays == []
    assert {p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists()} == set(LAYERS)


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_imports_a_higher_layer(path):
    assert violations(path.read_text(encoding="utf-8"), module_name(path), path.name == "__init__.py") == []


def test_every_layer_docstring_says_what_it_may_import():
    for layer in LAYERS:
        doc = ast.get_docstring(ast.parse((ROOT / layer / "__init__.py").read_text(encoding="utf-8")))
        assert doc and "import" in doc, layer


# -- the test can fail -------------------------------------------------------------
@pytest.mark.parametrize("source", [
    "from ..studies.tasks import limits\n",                 # relative, from a module
    "def f():\n    from ..views import plots\n",           # inside a function
    "import nutrunner_helpers.course.checks\n",             # absolute
    "from nutrunner_helpers.tools import website as W\n",
    "from .. import tasks\n",                               # through the package's lazy names
])
def test_an_upward_import_is_flagged(source):
    assert violations(source, "nutrunner_helpers.models.motor") != []


@pytest.mark.parametrize("source", [
    "from .drivetrain import gear_ratio\n",                 # same layer
    "from ..loading.parameters import MotorParams\n",       # below
    "from ..solver import hybrid\n",
    "import numpy as np\nfrom scipy.linalg import expm\n",  # third party
])
def test_a_sideways_or_downward_import_passes(source):
    assert violations(source, "nutrunner_helpers.models.motor") == []


@pytest.mark.parametrize("source", ["from notebooks import solutions\n", "import importnb\n",
                                    "def f():\n    import notebooks.speed_pi\n"])
def test_a_notebook_import_is_flagged(source):
    assert violations(source, "nutrunner_helpers.views.widgets") != []


def test_a_name_with_notebook_in_it_is_no_notebook():
    assert violations("from .edition import notebook_paths\n", "nutrunner_helpers.tools.website") == []


def test_the_layers_of_an_init():
    """A subpackage's own ``__init__`` resolves ``from . import x`` inside itself."""
    assert violations("from . import piecewise\n", "nutrunner_helpers.solver", is_package=True) == []
    assert violations("from ..models import motor\n", "nutrunner_helpers.solver", is_package=True) != []
