"""The exercise core: answers, common mistakes, numeric parsing, the guard and the registry.

Every exercise check of the workbook (modules ``exercises``, ``exercises_bolt``,
``exercises_capability``, ``exercises_cascade``, ``exercises_heat``,
``exercises_frequency``, ``exercises_digital``) is built on
this public API:

* :class:`Answer`: what a check returns, truthy when the answer passes, with a
  one-line message; "NOT ANSWERED YET" while the answer is still ``None``;
* :class:`Mistake`: a common wrong answer, its name and what to tell the student;
* :func:`missing` and :func:`first_missing`: the reply to an answer that is not one
  finite real number (None, text, a bool, a list, a pint quantity, NaN ...);
* :func:`numeric`: one number against the check's own value, with the tolerance
  of :func:`tolerance` and the mistake it matches (:func:`match`);
* :func:`exercise`: the decorator that guards a check (:func:`never_raises`: it
  never raises, whatever it is given) and registers it; :func:`registry` lists
  every exercise of every module.

Tolerances of the numeric answers
---------------------------------
The answers are deterministic computations, so the tolerance is the
precision of the answer as a student writes it: half a unit in its third
significant digit (:func:`rounding_tol`).  Where a common mistake lies
closer than four times that, the tolerance shrinks to a quarter of the gap
between the right answer and the mistake (:func:`tolerance`), so that the
mistake is always rejected.  The message says which rule applied.
"""
from __future__ import annotations

import functools
import importlib
import inspect
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["Answer", "Mistake", "missing", "first_missing", "numeric", "match", "tolerance", "rounding_tol",
           "unit_slips", "never_raises", "exercise", "Exercise", "registry", "EXERCISE_MODULES", "SIG_DIGITS"]

SIG_DIGITS = 3           # an answer is expected to at least three significant digits
_CLOSE = 10              # "close" = within 10 tolerances: the message asks for more digits


class Answer:
    """Result of an exercise check: truthy when passed, with a one-line message.

    ``answered`` is False while an answer is still ``None`` (the exercise as a
    student receives it): the check then shows "NOT ANSWERED YET" and fails nothing.
    ``mistake`` is the name of the common mistake the answer matched (a
    :class:`Mistake`'s ``name``), or None.
    """

    def __init__(self, passed: bool, message: str, answered: bool = True, mistake: str | None = None):
        self.passed, self.message = bool(passed), message
        self.answered = bool(answered) or self.passed
        self.mistake = mistake

    def __bool__(self):
        return self.passed

    def __repr__(self):
        if not self.answered:
            return "NOT ANSWERED YET: " + self.message
        return ("PASS: " if self.passed else "NOT YET: ") + self.message


@dataclass(frozen=True)
class Mistake:
    """A common wrong answer: its value, a short name, and what to tell the student.

    ``tight`` mistakes set the tolerance (a quarter of their gap to the right
    answer); the others are only named when they match.  ``window`` is the
    relative half width within which an answer counts as this mistake
    (default: half the gap to the right answer, at most 2 %); ``abs_window``
    an absolute one, for a mistake whose value is about zero.
    """

    value: float
    name: str
    message: str
    tight: bool = True
    window: float | None = None
    abs_window: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "value", float(self.value))   # numpy scalars warn where floats give inf


# -- input validation -----------------------------------------------------------
def missing(answer, what: str = "your answer") -> Answer | None:
    """The message for an answer that is not one finite real number, else None.

    Parameters
    ----------
    answer : object
        What the student gave.
    what : str
        How the message names it.
    """
    if answer is None:
        return Answer(False, f"no answer in {what} yet: replace None with your value.", answered=False)
    if isinstance(answer, (bool, np.bool_)):
        return Answer(False, f"{what} is {answer!r}, a truth value: put a number.")
    if isinstance(answer, (str, bytes)):
        text = answer.decode(errors="replace") if isinstance(answer, bytes) else answer
        try:
            float(text)
            how = f" (write {text.strip()} without the quotes)"
        except ValueError:
            how = ""
        return Answer(False, f"{what} {text!r} is text: put a number, not text{how}.")
    if hasattr(answer, "magnitude") and hasattr(answer, "units"):
        return Answer(False, f"{what} is a pint quantity ({answer}): put a plain number in the "
                             "unit the exercise asks for, e.g. q.to('rad/s').magnitude.")
    if isinstance(answer, np.ndarray) and answer.ndim == 0:
        answer = answer[()]
    if isinstance(answer, (list, tuple, set, dict, np.ndarray)):
        return Answer(False, f"{what} holds {len(answer)} values: put one number, not a "
                             f"{type(answer).__name__}.")
    if isinstance(answer, numbers.Complex) and not isinstance(answer, numbers.Real):
        return Answer(False, f"{what} {answer!r} is complex: put a real number "
                             "(the real part or the magnitude, as the exercise asks).")
    if not isinstance(answer, numbers.Real):
        return Answer(False, f"{what} is a {type(answer).__name__}, not a number.")
    try:
        value = float(answer)
    except (TypeError, ValueError, OverflowError):
        return Answer(False, f"{what} {answer!r} is not a number.")
    if not math.isfinite(value):
        return Answer(False, f"{what} is {value}, not a finite number: look for a division by "
                             "zero or an overflow.")
    return None


def first_missing(*answers, names=None) -> Answer | None:
    """The message for the first answer that is not a usable number, if any.

    Parameters
    ----------
    *answers : object
        What the student gave, in order.
    names : list of str, optional
        How the messages name them; default "value 1", "value 2", ...
    """
    names = names or [f"value {k + 1}" for k in range(len(answers))]
    for a, name in zip(answers, names):
        miss = missing(a, name)
        if miss is not None:
            return miss
    return None


# -- tolerances and messages ----------------------------------------------------
def rounding_tol(expected: float, digits: int = SIG_DIGITS) -> float:
    """Half a unit in the ``digits``-th significant digit of ``expected``, relative.

    Parameters
    ----------
    expected : float
        The right value [any unit].
    digits : int
        Significant digits the answer is judged to.
    """
    if expected == 0 or not math.isfinite(expected):
        return 0.0
    unit = 10.0 ** (math.floor(math.log10(abs(expected))) - (digits - 1))
    return 0.5 * unit / abs(expected)


def tolerance(expected: float, mistakes=()) -> tuple[float, str]:
    """Relative tolerance and the sentence that says where it comes from.

    Half a unit in the third significant digit, unless a ``tight`` mistake
    lies within four times that: then a quarter of the gap to it.

    Parameters
    ----------
    expected : float
        The right value [any unit].
    mistakes : sequence of Mistake
        The named wrong answers.
    """
    tol = rounding_tol(expected)
    why = f"half a unit in the {_ordinal(SIG_DIGITS)} significant digit"
    for mk in mistakes:
        if not mk.tight or expected == 0:
            continue
        gap = abs(mk.value / expected - 1)
        if gap / 4 < tol:
            tol = gap / 4
            why = f"a quarter of the {100 * gap:.2g} % between the right answer and {mk.name}"
    return tol, why


def _ordinal(k: int) -> str:
    return {1: "first", 2: "second", 3: "third", 4: "fourth"}.get(k, f"{k}th")


def unit_slips(expected: float) -> list:
    """Mistakes by a unit factor; each a :class:`Mistake` that never sets the tolerance.

    Parameters
    ----------
    expected : float
        The right value [any unit].
    """
    slips = []
    for factor, cause in ((2 * math.pi, "a factor 2π: rad/s against rev/s, or rad against turns?"),
                          (60 / (2 * math.pi), "a factor 60/2π: rpm against rad/s?"),
                          (180 / math.pi, "a factor 180/π: degrees against rad?"),
                          (1e3, "a factor 1000: a milli prefix (ms, mA, N·mm)?"),
                          (3.6, "a factor 3.6: Wh against kJ?"),
                          (3.6e3, "a factor 3600: Wh against J, or A·h against A·s?"),
                          (100, "a factor 100: a percentage against a fraction?")):
        for f in (factor, 1 / factor):
            slips.append(Mistake(expected * f, cause, f"your value is off by {cause}",
                                  tight=False, window=0.02))
    return slips


def match(a: float, expected: float, mistakes) -> Mistake | None:
    """The mistake ``a`` matches best, if it matches one.

    Parameters
    ----------
    a : float
        The answer [the unit of ``expected``].
    expected : float
        The right value [any unit].
    mistakes : sequence of Mistake
        The named wrong answers (values in the same unit).
    """
    best, best_d = None, math.inf
    for mk in mistakes:
        if mk.abs_window is not None:
            d = abs(a - mk.value)
            ok = d <= mk.abs_window
            d = d / mk.abs_window
        else:
            if mk.value == 0:
                continue
            gap = abs(mk.value / expected - 1) if expected else math.inf
            window = mk.window if mk.window is not None else min(0.5 * gap, 0.02)
            d = abs(a / mk.value - 1)
            ok = d <= window
            d = d / window if window else math.inf
        if ok and d < best_d:
            best, best_d = mk, d
    return best


def numeric(answer, expected: float, what: str, unit: str, hint: str, mistakes=(),
             positive: str | None = None, tol: tuple[float, str] | None = None) -> Answer:
    """Check one number against ``expected`` and name the mistake it matches.

    Parameters
    ----------
    answer : object
        What the student gave.
    expected : float
        The check's own value [in the unit ``unit``].
    what, unit, hint : str
        The quantity's name, its unit (for the message) and a hint for a wrong answer.
    mistakes : sequence of Mistake
        Common wrong answers; unit slips are added.
    positive : str, optional
        If given, an answer <= 0 is rejected with this reason.
    tol : (float, str), optional
        Relative tolerance [-] and its reason; default :func:`tolerance`.
    """
    miss = missing(answer)
    if miss is not None:
        return miss
    a = float(answer)
    tol, why = tolerance(expected, mistakes) if tol is None else tol
    shown = f" {unit}" if unit else ""
    if abs(a - expected) <= tol * abs(expected):
        return Answer(True, f"{what} = {a:.5g}{shown} is right (within {100 * tol:.2g} %: {why}).")
    mk = match(a, expected, list(mistakes) + unit_slips(expected))
    if mk is not None:
        return Answer(False, f"{what} = {a:.5g}{shown} is not it: {mk.message}. Hint: {hint}", mistake=mk.name)
    if positive is not None and a <= 0:
        return Answer(False, f"{what} = {a:.5g}{shown} cannot be right: it must be positive, {positive}.")
    off = abs(a / expected - 1) if expected else math.inf
    if off <= _CLOSE * tol:
        return Answer(False, f"{what} = {a:.5g}{shown} is close but {100 * off:.2g} % off; the "
                             f"tolerance is {100 * tol:.2g} % ({why}): compute it rather than read "
                             "it off a plot, and keep at least three significant digits.")
    return Answer(False, f"{what} = {a:.5g}{shown} is not it. Hint: {hint}")


def never_raises(check):
    """A check never raises: an unexpected error becomes a NOT YET that says so.

    Parameters
    ----------
    check : callable
        The exercise check to wrap.
    """
    @functools.wraps(check)
    def wrapper(*args, **kwargs):
        try:
            return check(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - a check speaks, it does not raise
            return Answer(False, f"the check could not evaluate this answer ({type(exc).__name__}: "
                                 f"{exc}); check its type and size.")
    return wrapper


# -- the registry of every exercise ---------------------------------------------------
@dataclass(frozen=True)
class Exercise:
    """One exercise of the workbook.

    Parameters
    ----------
    name : str
        The check's name, ``exercise_NN_...`` (as :mod:`.checks` exports it).
    notebook : str
        The notebook that asks it (``NN_name``, without ``.ipynb``).
    check : callable
        The check, guarded by :func:`never_raises`.
    context : str
        What the check's first argument is: ``"params"`` (the loaded parameters)
        or ``"bolt"`` (notebook 15's bolt, :func:`~nutrunner_helpers.loading.parameters.load_bolt`).
    answers : tuple of str
        The names of the arguments after the first: what the student gives.
    """

    name: str
    notebook: str
    check: Callable
    context: str
    answers: tuple


#: Every exercise by its check's name; filled as the exercise modules are imported
#: (use :func:`registry`, which imports them all).
_REGISTRY: dict[str, Exercise] = {}

#: The modules that hold the exercises, each registering its own.
EXERCISE_MODULES = ("exercises", "exercises_bolt", "exercises_capability", "exercises_cascade", "exercises_heat",
                    "exercises_frequency", "exercises_digital")


def exercise(notebook: str, context: str = "params"):
    """Decorator of a check: guard it (:func:`never_raises`) and put it in the registry.

    Parameters
    ----------
    notebook : str
        The notebook that asks the exercise (``NN_name``).
    context : str
        What the check's first argument is (see :class:`Exercise`).
    """
    if context not in ("params", "bolt"):
        raise ValueError(f"exercise: context must be 'params' or 'bolt', got {context!r}")

    def register(check):
        params = list(inspect.signature(check).parameters.values())[1:]
        answers = tuple(p.name for p in params if p.default is p.empty)
        guarded = never_raises(check)
        if check.__name__ in _REGISTRY:
            raise ValueError(f"exercise: {check.__name__} is registered twice")
        _REGISTRY[check.__name__] = Exercise(check.__name__, notebook, guarded, context, answers)
        return guarded
    return register


def registry() -> dict[str, Exercise]:
    """Every exercise of the workbook, by its check's name, in the order of the notebooks."""
    for module in EXERCISE_MODULES:
        importlib.import_module(f"{__package__}.{module}")
    return dict(sorted(_REGISTRY.items(), key=lambda kv: kv[1].notebook))
