"""Text a student reads: units in pint's pretty form, numbers to their meaningful digits,
and values made safe to insert into generated Markdown.

Generated Markdown (a discussion built from computed values, the report's table)
is rendered by a Markdown parser, which reads ``*`` and ``_`` as emphasis: the unit
``N*m*s/rad`` shows as "Nms/rad" with an italic m, and ``P*r = 0.22*12`` as
"Pr = 0.2212".  So a unit is never written with ``*`` (:func:`pretty_unit` gives
``N·m·s/rad``) and inserted text goes through :func:`md_escape`.

>>> pretty_unit("N*m*s/rad")
'N·m·s/rad'
>>> pretty_unit("rad/s/(N*m)")
'rad/(s·N·m)'
>>> md_escape("P*r = 0.22*12, d_j")
'P\\\\*r = 0.22\\\\*12, d\\\\_j'
>>> sig(0.0001794, 3), sig(55.18, 3), sig(1234.5, 3)
('0.000179', '55.2', '1230')
"""
from __future__ import annotations

import math
import re
from functools import lru_cache

from .units import UnitError, parse_unit

__all__ = ["pretty_unit", "md_escape", "sig", "with_unit", "rounded"]

#: Symbols pint abbreviates in a way a student does not read as meant.
_SYMBOL = {"revolution": "rev", "turn": "rev", "delta_degree_Celsius": "K"}
#: Units the grammar leaves to pint's offset units, written as a student reads them.
_FIXED = {"degC": "°C", "delta_degC": "K", "percent": "%", "%": "%"}
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _power(symbol: str, p) -> str:
    p = int(p) if float(p).is_integer() else p
    return symbol if p == 1 else symbol + str(p).translate(_SUPERSCRIPT)


@lru_cache(maxsize=512)
def pretty_unit(unit: str, dimensionless: str = "") -> str:
    """A unit in pint's pretty form, in the order it is written: ``N*m*s/rad`` -> ``N·m·s/rad``.

    Parameters
    ----------
    unit : str
        A unit as the data files write it (``N*m/rad``, ``rad/s^2``, ``kg*m^2``, ``percent``).
    dimensionless : str
        What a dimensionless unit shows as (``""`` in running text, ``"-"`` in an axis label).

    Returns
    -------
    str
        Products with ``·``, powers as superscripts, one ``/`` (several denominators in
        parentheses).  A unit the grammar of :func:`~.units.parse_unit` does not read (a
        display scale such as ``10³ rad/s²``) keeps its text, with ``·`` for ``*``.
    """
    text = str(unit).strip()
    if text in ("", "-", "dimensionless", "1"):
        return dimensionless
    if text in _FIXED:
        return _FIXED[text]
    try:
        parsed = parse_unit(text)
    except (UnitError, ValueError, KeyError, AttributeError):
        return text.replace("**", "^").replace("*", "·")
    if parsed.factor != 1.0:
        return text.replace("**", "^").replace("*", "·")
    from .units import ureg

    num, den = [], []
    for name, p in parsed.unit._units.items():          # insertion order: the order written
        symbol = _SYMBOL.get(name) or ureg.get_symbol(name)
        symbol = _SYMBOL.get(symbol, symbol)
        (num if p > 0 else den).append(_power(symbol, abs(p)))
    if not num and not den:
        return {"percent": "%"}.get(text, dimensionless)
    top = "·".join(num) or "1"
    if not den:
        return top
    bottom = den[0] if len(den) == 1 else "(" + "·".join(den) + ")"
    return f"{top}/{bottom}"


_MD_ACTIVE = re.compile(r"([\\`*_\[\]<>|~#])")


def md_escape(text: str) -> str:
    """``text`` with the characters Markdown acts on backslash-escaped, so it shows as written.

    For values inserted into a Markdown template (a unit, a note from a data file),
    never for the template itself (its ``$...$`` and ``**bold**`` are meant).

    Parameters
    ----------
    text : str
        The value to insert (converted with ``str``).
    """
    return _MD_ACTIVE.sub(r"\\\1", str(text))


def sig(x, digits: int = 3) -> str:
    """``x`` to ``digits`` significant digits, without an exponent for 1e-4 <= |x| < 1e6.

    ``nan``/``inf`` show as ``n/a``; ``None`` as ``-``.

    Parameters
    ----------
    x : float or None
        The number [any unit].
    digits : int
        Significant digits.
    """
    if x is None:
        return "-"
    x = float(x)
    if not math.isfinite(x):
        return "n/a"
    if x == 0:
        return "0"
    mag = abs(x)
    if mag < 1e-4 or mag >= 1e6:
        return f"{x:.{digits - 1}e}"
    places = digits - 1 - math.floor(math.log10(mag))      # decimal places of the last meaningful digit
    rounded = round(x, places)
    if rounded and math.floor(math.log10(abs(rounded))) > math.floor(math.log10(mag)):
        places -= 1                                          # 0.99999 -> 1.00, not 1.000
    return f"{round(x, places):.{max(0, places)}f}"


def with_unit(x, unit: str, digits: int = 3) -> str:
    """``'55.2 ms'``: :func:`sig` and :func:`pretty_unit`, with a non-breaking space.

    Parameters
    ----------
    x : float or None
        The number [in ``unit``].
    unit : str
        Its unit as pint writes it (``"N*m"``), shown pretty (N·m).
    digits : int
        Significant digits.
    """
    u = pretty_unit(unit)
    return sig(x, digits) + (f"\u00a0{u}" if u else "")


def rounded(doc, digits: int = 10):
    """A JSON-like document with every float rounded to ``digits`` significant digits, for display:
    60 rpm converted to rad/s and back reads 59.99999999999999, and a student should see 60.0.

    Parameters
    ----------
    doc : dict, list or scalar
        The document (as ``json.loads`` gives it).
    digits : int, optional
        Significant digits kept (default 10).

    Returns
    -------
    dict, list or scalar
        The same structure; floats rounded, everything else as it was.
    """
    if isinstance(doc, float):
        return float(f"{doc:.{digits}g}")
    if isinstance(doc, dict):
        return {k: rounded(v, digits) for k, v in doc.items()}
    if isinstance(doc, list):
        return [rounded(v, digits) for v in doc]
    return doc
