"""One pint registry for the workbook, the vendor-spelling guards, and a
restricted unit grammar.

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

A unit string is never handed to pint's expression evaluator (which would
evaluate ``9**9**9*V``).  :func:`parse_unit` reads it with a small grammar::

    unit    := term (('*' | '/' | ' ' | '') term)*       at most 64 characters
    term    := factor [power]
    factor  := NUMBER | NAME | '(' unit ')'
    power   := ('^' | '**') ['('] ['-'] DIGITS [')']  |  superscript digits

where NAME is one of pint's unit names (with SI prefixes) and a power is a
small integer (|p| <= 4).  The Quantity is then built from pint ``Unit``
objects by multiplication and powers.  Because pint treats the radian as
dimensionless, the parser also counts the *angle exponent* of the unit (the
power of ``radian`` in pint's root units: ``rpm`` and ``rad/s`` carry one,
``Hz`` and ``1/minute`` none), so that a caller can refuse a bare frequency
where an angular speed belongs.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

__all__ = ["ureg", "UnitError", "ParsedUnit", "MAX_UNIT_LENGTH", "normalise_unit",
           "parse_unit", "conversion_factor", "parse_quantity", "convert", "to_si",
           "absolute_temperature_to_kelvin", "kelvin_to"]

#: Longest unit string accepted, in characters (before normalisation).
MAX_UNIT_LENGTH = 64
_MAX_POWER = 4
_MAX_NESTING = 4


@lru_cache(maxsize=1)
def _registry():
    import pint

    try:
        # pint's own cache of its parsed definitions (in the user's cache folder, keyed by the
        # definition files' contents): a new kernel or CLI builds the registry in a fifth of the time
        reg = pint.UnitRegistry(cache_folder=":auto:")
    except Exception:  # noqa: BLE001 - a cache that cannot be read or written: parse the definitions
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


class UnitError(ValueError):
    """A unit string that the restricted grammar refuses (one line, no pint internals)."""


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
    (re.compile(r"(?<=/)\s*(?:°\s*C|℃|degC)(?![A-Za-z])"), "delta_degC"),   # per degree: a difference
    (re.compile(r"%"), "percent"),
    (re.compile(r"°"), "degree"),
    (re.compile(r"[·⋅]"), "*"),
]


def normalise_unit(text: str) -> str:
    """Rewrite a unit as printed on a datasheet into a spelling pint reads right.

    Parameters
    ----------
    text : str
        The unit as printed (``"mNm"``, ``"min⁻¹"``, ``"gcm²"``, ``"%"``); ``str`` of anything else.

    Returns
    -------
    str
        The rewritten spelling; ``"dimensionless"`` for an empty unit.

    Examples
    --------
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


@dataclass(frozen=True)
class ParsedUnit:
    """A unit read by :func:`parse_unit`.

    Attributes
    ----------
    factor : float
        Numeric prefix (``1e3`` for ``·10³rad/s²``), dimensionless.
    unit : pint.Unit
        The product of the named units with their powers.
    angle : int
        Power of the radian in pint's root units (``rpm``: 1, ``Hz``: 0,
        ``N*m/rad``: -1).
    text : str
        The unit as written.
    """

    factor: float
    unit: object
    angle: int
    text: str

    @property
    def dimensionality(self):
        return self.unit.dimensionality


_TOKEN = re.compile(r"""\s*(?:
      (?P<num>(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)
    | (?P<name>[A-Za-z_]+)
    | (?P<op>\*\*|[*/^()])
    | (?P<sup>⁻?[⁰¹²³⁴⁵⁶⁷⁸⁹]+)
    | (?P<sign>[-+])
    )""", re.VERBOSE)
_SUPERSCRIPT = str.maketrans("⁻⁰¹²³⁴⁵⁶⁷⁸⁹", "-0123456789")


def _tokens(text: str) -> list[tuple[str, str]]:
    out, pos = [], 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise UnitError(f"cannot read unit at {text[pos:pos + 8]!r}")
        kind = m.lastgroup
        out.append((kind, m.group(kind)))
        pos = m.end()
    return out


class _Parser:
    """Recursive descent over the tokens; builds (factor, pint Unit, angle)."""

    def __init__(self, tokens, reg):
        self.toks, self.i, self.reg, self.depth = tokens, 0, reg, 0

    def peek(self):
        return self.toks[self.i] if self.i < len(self.toks) else (None, None)

    def take(self):
        tok = self.peek()
        self.i += 1
        return tok

    def unit(self):
        factor, unit, angle = self.term()
        while True:
            kind, tok = self.peek()
            if tok in ("*", "/"):
                self.take()
                f, u, a = self.term()
                if tok == "*":
                    factor, unit, angle = factor * f, unit * u, angle + a
                else:
                    if f == 0:
                        raise UnitError("division by zero in the unit")
                    factor, unit, angle = factor / f, unit / u, angle - a
            elif kind == "name" or tok == "(":
                f, u, a = self.term()             # implicit product: 'N m'
                factor, unit, angle = factor * f, unit * u, angle + a
            else:
                return factor, unit, angle

    def term(self):
        factor, unit, angle = self.factor()
        p = self.power()
        if p is None:
            return factor, unit, angle
        return factor ** p, unit ** p, angle * p

    def power(self):
        kind, tok = self.peek()
        if kind == "sup":
            self.take()
            p = int(tok.translate(_SUPERSCRIPT))
        elif tok in ("^", "**"):
            self.take()
            paren = self.peek()[1] == "("
            if paren:
                self.take()
            sign = 1
            if self.peek()[0] == "sign":
                sign = -1 if self.take()[1] == "-" else 1
            kind, tok = self.take()
            if kind != "num" or not tok.isdigit():
                raise UnitError("a power must be a small whole number")
            p = sign * int(tok)
            if paren and self.take()[1] != ")":
                raise UnitError("unbalanced parentheses")
        else:
            return None
        if abs(p) > _MAX_POWER:
            raise UnitError(f"power {p} is too large (at most {_MAX_POWER})")
        if self.peek()[0] == "sup" or self.peek()[1] in ("^", "**"):
            raise UnitError("a power of a power is not a unit")
        return p

    def factor(self):
        kind, tok = self.take()
        reg = self.reg
        if kind == "num":
            return float(tok), reg.dimensionless, 0
        if kind == "name":
            try:
                unit = reg.Unit(tok)
                root = reg.get_root_units(unit)[1]
                multiplicative = reg.Quantity(1.0, unit)._is_multiplicative
            except Exception:
                raise UnitError(f"'{tok}' is not a unit name") from None
            if not multiplicative:
                raise UnitError(f"'{tok}' is an offset unit (like degC): write kelvin")
            return 1.0, unit, int(dict(root._units).get("radian", 0))
        if tok == "(":
            self.depth += 1
            if self.depth > _MAX_NESTING:
                raise UnitError("parentheses nested too deep")
            out = self.unit()
            if self.take()[1] != ")":
                raise UnitError("unbalanced parentheses")
            self.depth -= 1
            return out
        raise UnitError(f"expected a unit name, got {tok!r}" if tok else "the unit ends too early")


def parse_unit(text: str) -> ParsedUnit:
    """Read a unit string with the restricted grammar (see the module docstring).

    Parameters
    ----------
    text : str
        The unit as printed (``"mNm/min⁻¹"``, ``"N m"``), at most :data:`MAX_UNIT_LENGTH` characters.

    Returns
    -------
    ParsedUnit
        Its numeric factor, pint unit and power of the radian.

    Raises
    ------
    UnitError
        Too long, not a product/quotient of known unit names with small
        integer powers, or not a unit at all.  The message is one line.
    """
    if not isinstance(text, str):
        raise UnitError(f"a unit must be text, got {type(text).__name__}")
    if len(text) > MAX_UNIT_LENGTH:
        raise UnitError(f"unit too long ({len(text)} characters, at most {MAX_UNIT_LENGTH})")
    return _parse_unit(text)


@lru_cache(maxsize=512)
def _parse_unit(text: str) -> ParsedUnit:
    norm = normalise_unit(text)
    parser = _Parser(_tokens(norm), _registry())
    factor, unit, angle = parser.unit()
    if parser.i != len(parser.toks):
        raise UnitError(f"cannot read unit at {parser.toks[parser.i][1]!r}")
    if getattr(unit, "_units", None) is None:            # a bare number: dimensionless
        unit = _registry().dimensionless
    return ParsedUnit(factor=float(factor), unit=unit, angle=int(angle), text=text)


def parse_quantity(value, unit: str):
    """Return a pint quantity of ``value`` in the datasheet unit ``unit``.

    The unit is read by :func:`parse_unit` (never by pint's expression
    evaluator); ``value`` may be a float or an array.

    Parameters
    ----------
    value : float or array_like
        The magnitude in ``unit``.
    unit : str
        The datasheet's unit, read by :func:`parse_unit`.

    Returns
    -------
    pint.Quantity
        ``value`` with ``unit``'s numeric factor applied, in its pint unit.
    """
    pu = parse_unit(unit)
    return _registry().Quantity(value * pu.factor, pu.unit)


def conversion_factor(src: ParsedUnit, dst: ParsedUnit) -> float:
    """Multiplier from ``src`` to ``dst``; refuses a change of dimension or of angle.

    Parameters
    ----------
    src : ParsedUnit
        The unit converted from.
    dst : ParsedUnit
        The unit converted to.

    Returns
    -------
    float
        The factor ``f`` with ``value_in_dst = value_in_src * f``.

    Raises
    ------
    UnitError
        The units differ in dimension, or in the power of the radian (``rpm`` to ``Hz``).
    """
    if src.angle != dst.angle:
        raise UnitError(f"cannot convert {src.text!r} to {dst.text!r}: pint would drop the 2*pi"
                        f" (angle power {src.angle} against {dst.angle})")
    reg = _registry()
    try:
        return float(reg.Quantity(src.factor, src.unit).to(dst.unit).magnitude) / dst.factor
    except Exception:
        raise UnitError(f"cannot convert {src.text!r} to {dst.text!r}: different dimensions") from None


def convert(value_si, si_unit: str, display_unit: str):
    """Convert an SI float (or array) to ``display_unit``.

    ``display_unit`` may use vendor spellings such as ``mNm`` or ``min⁻¹``.

    Parameters
    ----------
    value_si : float or array_like
        The value in ``si_unit``.
    si_unit : str
        The SI unit of ``value_si`` (``""``: dimensionless).
    display_unit : str
        The unit to show it in (``""``: dimensionless).

    Returns
    -------
    float or ndarray
        The value in ``display_unit``.
    """
    return value_si * conversion_factor(parse_unit(si_unit or "dimensionless"),
                              parse_unit(display_unit or "dimensionless"))


def to_si(value, unit: str, si_unit: str) -> float:
    """Convert ``value`` given in ``unit`` to the float magnitude in ``si_unit``.

    Parameters
    ----------
    value : float or array_like
        The value in ``unit``.
    unit : str
        The unit it is given in (``""``: dimensionless).
    si_unit : str
        The SI unit to convert to (``""``: dimensionless).

    Returns
    -------
    float or ndarray
        The value in ``si_unit`` (an array for an array ``value``).
    """
    return value * conversion_factor(parse_unit(unit or "dimensionless"), parse_unit(si_unit or "dimensionless"))


# -- absolute temperatures (pint's offset units, handled without pint) ----------
# An absolute temperature printed in degC must not be converted with a factor
# (22 degC is 295.15 K, not 22 K); pint's offset units refuse products, so the
# few spellings a datasheet uses are read here, and nothing else.
_ABSOLUTE = {"K": (1.0, 0.0), "kelvin": (1.0, 0.0),
             "°C": (1.0, 273.15), "degC": (1.0, 273.15), "℃": (1.0, 273.15), "degree_Celsius": (1.0, 273.15),
             "°F": (5.0 / 9.0, 273.15 - 32.0 * 5.0 / 9.0), "degF": (5.0 / 9.0, 273.15 - 32.0 * 5.0 / 9.0)}


def _absolute_unit(unit: str) -> tuple[float, float]:
    key = str(unit).strip().replace("° C", "°C")
    if key not in _ABSOLUTE:
        raise UnitError(f"{unit!r} is not an absolute temperature unit: write °C, degC or K")
    return _ABSOLUTE[key]


def absolute_temperature_to_kelvin(value, unit: str):
    """An absolute temperature in ``unit`` (°C, degC, K, °F) in kelvin: 22 °C -> 295.15 K.

    Parameters
    ----------
    value : float or array_like
        The temperature in ``unit``.
    unit : str
        ``"°C"``, ``"degC"``, ``"℃"``, ``"degree_Celsius"``, ``"K"``, ``"kelvin"``, ``"°F"`` or ``"degF"``.

    Returns
    -------
    float or ndarray
        The temperature [K].

    Raises
    ------
    UnitError
        ``unit`` is none of these.
    """
    scale, offset = _absolute_unit(unit)
    return value * scale + offset


def kelvin_to(value_k, unit: str):
    """An absolute temperature [K] shown in ``unit``: 398.15 K -> 125 °C.

    Parameters
    ----------
    value_k : float or array_like
        The temperature [K].
    unit : str
        The unit to show it in, one of :func:`absolute_temperature_to_kelvin`'s.

    Returns
    -------
    float or ndarray
        The temperature in ``unit``.
    """
    scale, offset = _absolute_unit(unit)
    return (value_k - offset) / scale
