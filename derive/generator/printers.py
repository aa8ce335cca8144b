"""Expression printers for C99 and NumPy, the printing of lowered steps as statements, and the
wrapping of long statements.

C: numbers go through ``{M}R(x)`` (a ``double`` literal, or ``float`` with ``{M}FLOAT``), math
functions through ``{M}SIN`` etc. (``sin`` or ``sinf``), so nothing is silently computed in the
other precision; ``{M}`` is the macro prefix (the upper-case symbol prefix, ``H8_`` by
default). Small integer powers become products; no ``pow`` is ever printed.
NumPy: ``np.`` functions on arrays; the same powers rule. Scalar Python (the generated NumPy's
path for one configuration per call): ``math.`` functions on floats, conditional expressions.

Terms and factors print in SymPy's canonical argument order (``order="none"``: the order of
``Add.args``, fixed by ``Basic.compare``, not by hashes), not sorted again for display: the
sort cost a quarter of the printing time, and the order is as deterministic.

The statements of lowered steps (:func:`c_lines`, :func:`numpy_lines`, :func:`scalar_lines`)
are printed in :mod:`.statements` (importable from here too); :func:`wrap` breaks a statement longer than the line width at the operator of least
parenthesis depth.
"""
from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.pycode import PythonCodePrinter

from ..program import DTYPES, TOLERANCES, Call, CosSin
from .emit import Atan2s
# the statements, printed from the steps (names kept importable from here)
from .statements import (ATAN2_BLOCK, C_RULES, NUMPY_RULES, SCALAR_RULES,  # noqa: F401
                         StepContext, _element, c_lines, input_slice, numpy_cos_sin_buffers,
                         numpy_lines, numpy_overflow_lines, returns_status, scalar_lines,
                         scalar_supported, step_lines)

__all__ = ["CPrinter", "NumPyPrinter", "ScalarPrinter", "c_lines", "numpy_lines",
           "numpy_overflow_lines", "numpy_cos_sin_buffers", "scalar_lines", "scalar_supported",
           "float_literal", "wrap", "c_cos_sin_names", "c_call_names", "c_atan2_names",
           "numpy_call_names", "input_slice", "returns_status", "LINE_WIDTH", "StepContext",
           "C_RULES", "NUMPY_RULES", "SCALAR_RULES", "step_lines"]

#: Longest line of any generated file.
LINE_WIDTH = 100


def float_literal(value) -> str:
    """Shortest round-tripping decimal of a real number, always with a '.' or an exponent."""
    text = repr(float(value))
    if "inf" in text or "nan" in text:
        raise ValueError(f"non-finite constant {value!r}")
    if "." not in text and "e" not in text:
        text += ".0"
    return text


class _PowerMixin:
    """Integer and half-integer powers as products, divisions and square roots; numbers
    through :meth:`_number`."""

    sqrt_name = "sqrt"

    def _number(self, value) -> str:
        raise NotImplementedError

    def _print_Pow(self, expr, rational=False):
        base, exponent = expr.args
        b = self.parenthesize(base, sp.printing.precedence.PRECEDENCE["Pow"])
        if exponent == sp.S.Half:
            return f"{self.sqrt_name}({self._print(base)})"
        if exponent == -sp.S.Half:
            return f"({self._number(1)}/{self.sqrt_name}({self._print(base)}))"
        if exponent.is_Integer:
            n = int(exponent)
            if 0 < n <= 8:
                return "(" + "*".join([b] * n) + ")"
            if -8 <= n < 0:
                return f"({self._number(1)}/(" + "*".join([b] * (-n)) + "))"
        raise ValueError(f"unsupported power {expr}")

    def _print_Symbol(self, expr):
        return self.rename.get(expr.name, expr.name)

    def _print_Integer(self, expr):
        return self._number(int(expr))

    def _print_Rational(self, expr):
        return self._number(float(expr))

    def _print_Float(self, expr):
        return self._number(float(expr))

    def _print_NumberSymbol(self, expr):
        return self._number(float(expr))

    def _print(self, expr, **kwargs):
        # Every applied function through the table (exp, log, tan, ... are refused: no libm name
        # that would compute in double in a float build, no math.* call on arrays).
        if isinstance(expr, sp.Function) and not isinstance(expr, sp.Piecewise):
            return self._print_Function(expr)
        return super()._print(expr, **kwargs)

    def _print_Function(self, expr):
        name = type(expr).__name__
        if name not in self.functions:
            raise ValueError(f"function {name} has no {self.language} mapping")
        return f"{self.functions[name]}({', '.join(self._print(a) for a in expr.args)})"

    _print_sin = _print_cos = _print_atan2 = _print_Abs = _print_sign = _print_Function
    _print_angle_plus_pi = _print_pi_minus_angle = _print_Function


class CPrinter(_PowerMixin, C99CodePrinter):
    """C99 printer for the generated firmware code (see the module docstring).

    rename: symbol name -> printed name; macro: the macro prefix (``H8_``). A tolerance's symbol
    (:func:`hybrid8.program.tolerance_symbol`) prints as its macro ``{macro}{name}``."""

    language = "C"

    def __init__(self, rename: dict | None = None, macro: str = "H8_"):
        super().__init__({"strict": True, "order": "none"})
        self.rename = {**{name: f"{macro}{name}" for name in TOLERANCES}, **(rename or {})}
        self.macro = macro
        self.sqrt_name = f"{macro}SQRT"
        self.functions = {name: f"{macro}{suffix}" for name, suffix in (
            ("sin", "SIN"), ("cos", "COS"), ("atan2", "ATAN2"), ("sqrt", "SQRT"),
            ("Abs", "FABS"), ("sign", "SIGN"), ("angle_plus_pi", "PLUS_PI"),
            ("pi_minus_angle", "PI_MINUS"))}

    def _number(self, value) -> str:
        return f"{self.macro}R({float_literal(value)})"

    def _print_Piecewise(self, expr):
        *pieces, (otherwise, default) = expr.args
        if default is not sp.true:
            raise ValueError(f"unsupported Piecewise {expr}")
        text = f"({self._print(otherwise)})"
        for value, condition in reversed(pieces):
            text = f"(({self._print(condition)}) ? ({self._print(value)}) : {text})"
        return text


class NumPyPrinter(_PowerMixin, PythonCodePrinter):
    """NumPy printer for the generated analysis modules."""

    language = "NumPy"
    sqrt_name = "np.sqrt"
    functions = {"sin": "np.sin", "cos": "np.cos", "atan2": "np.arctan2", "sqrt": "np.sqrt",
                 "Abs": "np.abs", "sign": "_sign", "angle_plus_pi": "_plus_pi",
                 "pi_minus_angle": "_pi_minus"}

    def __init__(self, rename: dict | None = None):
        super().__init__({"fully_qualified_modules": False, "order": "none"})
        self.rename = rename or {}

    def _number(self, value) -> str:
        return float_literal(value)

    def _print_Piecewise(self, expr):
        *pieces, (otherwise, default) = expr.args
        if default is not sp.true:
            raise ValueError(f"unsupported Piecewise {expr}")
        text = self._print(otherwise)
        for value, condition in reversed(pieces):
            text = f"np.where({self._print(condition)}, {self._print(value)}, {text})"
        return text


class ScalarPrinter(NumPyPrinter):
    """Python printer for one configuration (floats, not arrays): ``math`` functions and
    conditional expressions, the same expressions otherwise (so that the scalar path computes
    what the array path computes, operation for operation)."""

    language = "scalar Python"
    sqrt_name = "math.sqrt"
    functions = {"sin": "math.sin", "cos": "math.cos", "atan2": "math.atan2",
                 "sqrt": "math.sqrt", "Abs": "abs", "sign": "_sign_one",
                 "angle_plus_pi": "_plus_pi_one", "pi_minus_angle": "_pi_minus_one"}

    def _print_Piecewise(self, expr):
        *pieces, (otherwise, default) = expr.args
        if default is not sp.true:
            raise ValueError(f"unsupported Piecewise {expr}")
        text = self._print(otherwise)
        for value, condition in reversed(pieces):
            text = f"({self._print(value)} if {self._print(condition)} else {text})"
        return text


# --- wrapping ----------------------------------------------------------------------------

_OPENING, _CLOSING = "([{", ")]}"
# Break before these (a space precedes them in printed code) ...
_BEFORE = (" + ", " - ", " && ", " || ", " ? ", " : ", " < ", " > ", " <= ", " >= ", " == ")


def _candidates(text: str) -> list[tuple[int, int]]:
    """(position, depth) where ``text`` may be broken: before a binary operator (the space in
    front of it is dropped), after ", ", and after "*" or "/" as a last resort (depth + 1000).
    The depth counts the brackets open at the position."""
    out = []
    depth = 0
    for i, char in enumerate(text):
        if char in _OPENING:
            depth += 1
        elif char in _CLOSING:
            depth -= 1
        elif char == " ":
            if text.startswith(_BEFORE, i):
                out.append((i, depth))
            elif i > 0 and text[i - 1] == ",":
                out.append((i, depth))
        elif char in "*/" and 0 < i < len(text) - 1 and text[i + 1] not in "*/ ":
            out.append((i + 1, depth + 1000))
    return out


def wrap(statement: str, indent: int, width: int = LINE_WIDTH, python: bool = False) -> list[str]:
    """``statement`` (one line, without its indentation) as lines that fit ``width`` once
    indented by ``indent`` spaces: broken at the operator of least bracket depth in the right
    two thirds of the room (after a product's ``*`` only where there is no operator),
    continuation lines indented 4 more. ``python``: breaks only inside brackets (implicit line
    joining), an assignment's right-hand side put in parentheses when it has a break point
    outside brackets. A statement without a break point stays one line."""
    room = width - indent
    if len(statement) <= room:
        return [statement]
    if python:
        head, sep, tail = statement.partition(" = ")
        if sep and "(" not in head and any(d % 1000 == 0 for _, d in _candidates(tail)):
            statement = f"{head} = ({tail})"
    candidates = [(p, d) for p, d in _candidates(statement)
                  if not (python and d % 1000 == 0)]
    lines = []
    start = 0                      # where the current line begins in ``statement``
    while True:
        first = start == 0
        limit = start + (room if first else room - 4)
        if len(statement) <= limit:
            break
        points = [(p, d) for p, d in candidates if start < p <= limit]
        if not points:
            break
        operators = [(p, d) for p, d in points if d < 1000]
        right = [(p, d) for p, d in operators if p >= start + room // 3]
        position, _ = min(right or operators or points, key=lambda pd: (pd[1], -pd[0]))
        lines.append(statement[start:position].rstrip())
        start = position + (1 if statement[position] == " " else 0)
    lines.append(statement[start:])
    more = " " * (4 + len(statement) - len(statement.lstrip(" ")))   # under a statement's own indent
    return [line if k == 0 else more + line.lstrip(" ") for k, line in enumerate(lines)]


# --- statements ----------------------------------------------------------------------------

def c_cos_sin_names(step: CosSin) -> dict[str, str]:
    """The C names of a CosSin step's symbols: elements of the arrays ``cos_{name}`` and
    ``sin_{name}`` (printer renames)."""
    names = {}
    for k, (c, s) in enumerate(zip(step.cos, step.sin)):
        names[c.name] = f"cos_{step.name}[{k}]"
        names[s.name] = f"sin_{step.name}[{k}]"
    return names


def c_call_names(step: Call, real: str) -> dict[str, str]:
    """The C names of a Call step's output symbols: elements of the local arrays
    ``{name}_{array}`` (integer ones read as ``real``; printer renames)."""
    names = {}
    for array in step.program.outputs:
        for k, symbol in enumerate(step.by_array(step.outputs)[array.name]):
            element = _element(array.shape, f"{step.name}_{array.name}", k, array.flat)
            names[symbol.name] = (element if DTYPES[array.dtype][0] == "real"
                                  else f"(({real}){element})")
    return names


def numpy_call_names(step: Call) -> dict[str, str]:
    """The NumPy names of a Call step's output symbols: ``{name}_{array}[..., k]`` of the
    callee's results, flattened to (..., size)."""
    return {symbol.name: f"{step.name}_{array.name}[..., {k}]"
            for array in step.program.outputs
            for k, symbol in enumerate(step.by_array(step.outputs)[array.name])}


def c_atan2_names(step: Atan2s) -> dict[str, str]:
    """The C names of an Atan2s step's symbols: elements of the array ``{name}``."""
    return {v.name: f"{step.name}[{k}]" for k, v in enumerate(step.values)}
