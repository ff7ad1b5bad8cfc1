"""One pint registry for the workbook, and the vendor-spelling guards.

pint is used at the edges only: when a YAML file is loaded (to SI floats) and
when a result is shown (SI float to a display unit such as rpm or mN*m).
Models and simulations never see a pint quantity.

Three traps of pint are guarded here (see ``normalise_unit``):

* ``Nm`` and ``mNm`` parse as a *textile yarn count* (``Nm`` is pint's
  "number metric"), not as newton-metres;
* ``min^-1`` and ``1/min`` are 1/minute, which pint converts to rad/s
  *without* the factor 2*pi because it treats the radian as dimensionless.
  Datasheets mean revolutions per minute, which is pint's ``rpm``;
* ``Ohm`` (capital O) and ``gcm^2`` are undefined.
"""
from __future__ import annotations

import re
from functools import lru_cache

__all__ = ["ureg", "normalise_unit", "parse_quantity", "convert", "to_si"]


@lru_cache(maxsize=1)
def _registry():
    import pint

    reg = pint.UnitRegistry()
    reg.formatter.default_format = "~P"
    return reg


class _LazyRegistry:
    """Create the (slow to build) pint registry on first use."""

    def __getattr__(self, name):
        return getattr(_registry(), name)

    def __call__(self, *args, **kwargs):
        return _registry()(*args, **kwargs)


ureg = _LazyRegistry()

# Ordered rewrites from vendor spellings to pint spellings.
_REWRITES = [
    (re.compile(r"·\s*10³\s*"), "1e3*"),          # '·10³rad/s²'
    (re.compile(r"·\s*10\^?3\s*"), "1e3*"),
    (re.compile(r"[Ωω]|(?<![A-Za-z])Ohm(?![A-Za-z])"), "ohm"),
    (re.compile(r"[μµ]"), "u"),                   # micro sign and Greek mu
    (re.compile(r"min\s*(⁻¹|\^\s*-\s*1|\*\*\s*-\s*1|-1)"), "rpm"),
    (re.compile(r"(?<![A-Za-z0-9.])1\s*/\s*min(?![A-Za-z])"), "rpm"),
    (re.compile(r"(?<![A-Za-z])(m|k)?Nm(?![A-Za-z])"), r"(\1N*m)"),
    (re.compile(r"(?<![A-Za-z])(m|k)?Wh(?![A-Za-z])"), r"(\1W*h)"),
    (re.compile(r"(?<![A-Za-z])(rev|rotations?|turns?)(?![A-Za-z])"), "revolution"),
    (re.compile(r"(?<![A-Za-z])gcm²"), "(g*cm^2)"),
    (re.compile(r"(?<![A-Za-z])gcm\^2"), "(g*cm^2)"),
    (re.compile(r"²"), "^2"),
    (re.compile(r"³"), "^3"),
    (re.compile(r"%"), "percent"),
    (re.compile(r"·"), "*"),
]


def normalise_unit(text: str) -> str:
    """Rewrite a unit as printed on a datasheet into a spelling pint reads right.

    >>> normalise_unit("mNm/min⁻¹")
    '(mN*m)/rpm'
    >>> normalise_unit("min⁻¹/mNm")
    'rpm/(mN*m)'
    >>> normalise_unit("gcm²")
    '(g*cm^2)'
    """
    out = str(text).strip()
    for pattern, repl in _REWRITES:
        out = pattern.sub(repl, out)
    return out or "dimensionless"


def parse_quantity(value: float, unit: str):
    """Return a pint quantity of ``value`` in the datasheet unit ``unit``."""
    reg = _registry()
    expr = reg.parse_expression(normalise_unit(unit))
    if not isinstance(expr, reg.Quantity):   # a bare number such as '1e3'
        expr = reg.Quantity(expr, "dimensionless")
    return value * expr


def convert(value_si, si_unit: str, display_unit: str):
    """Convert an SI float (or array) to ``display_unit`` through pint.

    ``display_unit`` may use vendor spellings such as ``mNm`` or ``min⁻¹``.
    """
    q = parse_quantity(value_si, si_unit)
    return q.to(normalise_unit(display_unit)).magnitude


def to_si(value, unit: str, si_unit: str) -> float:
    """Convert ``value`` given in ``unit`` to the float magnitude in ``si_unit``."""
    return parse_quantity(value, unit).to(normalise_unit(si_unit)).magnitude
