"""The precision a source prints: half a unit of a number's last significant digit.

One function, :func:`printed_half_unit`, for every check that takes its
tolerance from the digits its source prints: the report's stated results
(:mod:`.parameters`, ``ReportResult.tolerance``), the datasheet rows
(``MotorParams.half_units``, read from the file's printed text by
:func:`.schema.read_yaml_printed`) and the notebooks.
"""
from __future__ import annotations

import re
from decimal import Decimal, InvalidOperation

__all__ = ["printed_half_unit"]

#: A number as a data file prints it: sign, digits with an optional point, an optional exponent.
_PRINTED = re.compile(r"[+-]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)(?:[eE][+-]?[0-9]+)?")


def printed_half_unit(printed: str | int | float, whole_zeros_significant: bool = False) -> float:
    """Half a unit of the last significant digit of a number as its source prints it.

    ``"0.456"`` -> 0.0005, ``"4.9"`` -> 0.05, ``"7"`` -> 0.5, ``"7.72e-4"`` ->
    0.005e-4, ``"1.10"`` -> 0.005 (a trailing zero after the point is printed,
    so it counts).  A whole number's trailing zeros count only when
    ``whole_zeros_significant``: ``"680"`` -> 5 and ``"2000"`` -> 500 by the
    usual convention (the report's numbers), 0.5 for a datasheet that prints
    every digit it means (``"9650"`` min⁻¹ -> 0.5 min⁻¹).  ``"0"`` -> 0.5.

    Parameters
    ----------
    printed : str or int or float
        The number as printed: best its text (``"1.10"``), which keeps every
        digit; a number is read through ``repr`` (``1.1``: a trailing zero
        that YAML dropped is lost; ``170.0`` keeps its ``.0``)
        [the source's own unit].
    whole_zeros_significant : bool
        Whether the trailing zeros of a whole number (no point, no exponent)
        are significant digits (default ``False``, the usual convention).

    Returns
    -------
    float
        Half a unit of the last significant digit, in the unit of ``printed`` [same unit].

    Raises
    ------
    TypeError
        ``printed`` is not a number or its printed text (``True``, ``None``, ``"abc"``).
    """
    if isinstance(printed, bool) or not isinstance(printed, (str, int, float)):
        raise TypeError(f"printed_half_unit: expected a number or its printed text, got {printed!r}")
    text = printed.strip() if isinstance(printed, str) else repr(printed)
    if not _PRINTED.fullmatch(text):
        raise TypeError(f"printed_half_unit: {printed!r} is not a printed number (like 0.22, 9650 or 7.72e-4)")
    try:
        d = Decimal(text.replace("_", ""))
    except InvalidOperation:          # pragma: no cover - the pattern admits only decimal numbers
        raise TypeError(f"printed_half_unit: {printed!r} is not a printed number") from None
    whole = "." not in text and "e" not in text.lower()
    if whole and not whole_zeros_significant:
        d = d.normalize() if d else Decimal(0)          # 680 -> 6.8E+2: the zero is not significant
    return 0.5 * 10.0 ** int(d.as_tuple().exponent)
