"""The status codes of the generated C and NumPy and their one-line texts, without SymPy.

:data:`STATUS` gives each code by name (0 = ok, negative = error), :data:`STATUS_MEANING` its
text by name and :data:`STATUS_TEXT` the same texts by value (what a C or NumPy function
returns). Defined once here: the generator (through :mod:`hybrid8.program`, which re-exports
them), the evaluator and the command line read them. A module of its own so that the command
line's ``fk`` and ``ik`` print a status without importing SymPy (about a second).

>>> STATUS["OK"], STATUS_TEXT[STATUS["SINGULAR"]].split(":")[0]
(0, 'a singular configuration')
"""
from __future__ import annotations

__all__ = ["STATUS", "STATUS_MEANING", "STATUS_TEXT"]

#: Status codes shared by the C, the NumPy and the evaluator (0 = ok, negative = error).
STATUS = {
    "OK": 0,
    "NONFINITE": -1,      # an input is NaN or infinite
    "UNREACHABLE": -2,    # the target lies outside the workspace (a square root of < 0)
    "SINGULAR": -3,       # a singular configuration: a division by ~0 would follow
    "BAD_ARGUMENT": -4,   # an argument outside its domain (mode not +-1, zero axis, ...)
    "NOT_5DOF": -5,       # a 6-D pose that the 5-DOF arm cannot reach exactly
    "OVERFLOW": -6,       # finite inputs so large that a result is not finite
}

#: One line per status, for headers and messages.
STATUS_MEANING = {
    "OK": "success",
    "NONFINITE": "an input is NaN or infinite",
    "UNREACHABLE": "the target lies outside the workspace (a square root of a negative number "
                   "beyond the tolerance)",
    "SINGULAR": "a singular configuration: a division by about zero would follow",
    "BAD_ARGUMENT": "an argument outside its domain (mode not +-1, zero tool axis)",
    "NOT_5DOF": "a 6-D pose that the 5-DOF arm cannot reach exactly",
    "OVERFLOW": "finite inputs so large that a result would not be finite",
}

#: The same texts by status value (what a C or NumPy function returns), 0 included.
STATUS_TEXT = {STATUS[name]: text for name, text in STATUS_MEANING.items()}
