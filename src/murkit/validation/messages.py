"""Numbers and names in the error messages of the validation tools: plain, with units, safe for a terminal.

A NumPy scalar formatted with ``!r`` reads ``np.float64(5.05)``; a cell or column name copied from a
user's file may hold raw control bytes. Messages use :func:`number` for values (the shortest text that reads
back as the same double, then the unit) and :func:`murkit.results.printable` for text from files.
"""

from __future__ import annotations

import math
from typing import Any

from murkit.results import printable

__all__ = ["number", "printable"]


def number(value: Any, unit: str = "") -> str:
    """A value as plain text with its unit: ``5.05 s``, never ``np.float64(5.05) s``.

    Parameters
    ----------
    value : any
        A Python or NumPy real number (anything else is shown as its escaped ``repr``).
    unit : str
        Appended after a space when given (e.g. ``"s"``).

    Returns
    -------
    str
        The shortest decimal text that reads back as the same double (``repr(float(value))``; ``nan``,
        ``inf`` as such), then the unit.
    """
    try:
        as_float = float(value)
    except (TypeError, ValueError):
        text = printable(repr(value))
    else:
        text = repr(as_float) if math.isfinite(as_float) else str(as_float)
        if as_float.is_integer() and abs(as_float) < 1e15:
            text = str(int(as_float))
    return f"{text} {unit}" if unit else text
