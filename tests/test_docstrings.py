"""Every public function documents its parameters, and every float parameter names its unit.

In the manner of python-control's ``control/tests/docstrings_test.py``: walk
every module of the package, take each public function defined there (and
each public method of its public classes), read its numpydoc ``Parameters``
section with numpydoc's own parser, and require

* every argument of the signature (not ``self``, ``*args``, ``**kwargs``) listed;
* every float argument (annotated ``float``, or with a float default) to name
  its unit in its type or description: ``[N m]``, ``[s]``, ``[-]`` or
  ``dimensionless``.

Functions written before this test are listed in ``docstrings_pending.txt``
beside it, one ``module.function: problem`` a line, until their docstrings are
written.  The list only shrinks: a new function must pass, and an entry that
passes (or no longer exists) must leave the list, so the test fails either way.
"""
import importlib
import inspect
import pkgutil
import re
import warnings
from pathlib import Path

import pytest

import nutrunner_helpers

numpydoc = pytest.importorskip("numpydoc.docscrape")

PENDING_FILE = Path(__file__).with_name("docstrings_pending.txt")
#: A unit as the docstrings write it: in brackets, or the word for a pure number.
UNIT = re.compile(r"\[[^\]]+\]|dimensionless|\bper unit\b")
#: Modules that are no library: the command line's entry point.
SKIP_MODULES = {"nutrunner_helpers.__main__", "nutrunner_helpers.bench"}


def _modules():
    for info in pkgutil.walk_packages(nutrunner_helpers.__path__, "nutrunner_helpers."):
        if info.name not in SKIP_MODULES:
            yield importlib.import_module(info.name)


def _public_functions():
    """``(qualified name, function)`` of every public function and public method defined in the package."""
    for mod in _modules():
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
                continue
            if inspect.isfunction(obj):
                yield f"{mod.__name__}.{name}", obj
            elif inspect.isclass(obj):
                for meth_name, meth in vars(obj).items():
                    if not meth_name.startswith("_") and inspect.isfunction(meth):
                        yield f"{mod.__name__}.{name}.{meth_name}", meth


def _is_float(par: inspect.Parameter) -> bool:
    ann = par.annotation
    text = ann if isinstance(ann, str) else getattr(ann, "__name__", "") if ann is not inspect.Parameter.empty else ""
    if re.search(r"\bfloat\b", str(text)):
        return True
    return isinstance(par.default, float)


def problems(func) -> list[str]:
    """What the docstring of ``func`` lacks: undocumented arguments, float arguments without a unit."""
    args = [(name, par) for name, par in inspect.signature(func).parameters.items()
            if name not in ("self", "cls") and not name.startswith("_")
            and par.kind not in (par.VAR_POSITIONAL, par.VAR_KEYWORD)]
    if not args:
        return []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")            # numpydoc warns about sections it does not know
        doc = numpydoc.FunctionDoc(func)
    listed = {}
    for p in doc["Parameters"]:
        for name in p.name.replace("*", "").split(","):
            listed[name.strip()] = p.type + " " + " ".join(p.desc)
    out = []
    for name, par in args:
        if name not in listed:
            out.append(f"{name} not documented")
        elif _is_float(par) and not UNIT.search(listed[name]):
            out.append(f"{name} (a float) names no unit")
    return out


def _found() -> dict[str, list[str]]:
    return {qual: p for qual, func in _public_functions() if (p := problems(func))}


def _pending() -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for line in PENDING_FILE.read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("#"):
            qual, _, what = line.partition(": ")
            out.setdefault(qual, []).append(what)
    return out


def test_every_public_function_documents_its_parameters_with_units():
    found, pending = _found(), _pending()
    new = {q: [w for w in ws if w not in pending.get(q, [])] for q, ws in found.items()}
    new = {q: ws for q, ws in new.items() if ws}
    assert not new, "document these parameters (numpydoc 'Parameters' section, a unit for every float):\n" + \
        "\n".join(f"{q}: {w}" for q, ws in sorted(new.items()) for w in ws)


def test_the_pending_list_only_shrinks():
    found, pending = _found(), _pending()
    done = [f"{q}: {w}" for q, ws in pending.items() for w in ws if w not in found.get(q, [])]
    assert not done, f"documented now (or gone): remove from {PENDING_FILE.name}:\n" + "\n".join(done)


def test_the_checker_finds_what_is_missing():
    """The check can fail: a missing argument, a float without a unit, and a complete docstring."""
    def undocumented(a, b: float = 1.0):
        """Summary.

        Parameters
        ----------
        a : int
            A count.
        """

    def unitless(torque: float):
        """Summary.

        Parameters
        ----------
        torque : float
            The torque.
        """

    def complete(torque: float, ratio=0.5, name: str = ""):
        """Summary.

        Parameters
        ----------
        torque : float
            The torque [N m].
        ratio : float
            A share [-].
        name : str
            A name.
        """

    assert problems(undocumented) == ["b not documented"]
    assert problems(unitless) == ["torque (a float) names no unit"]
    assert problems(complete) == []
