"""Expression printers for C99 and NumPy, and the lowering of operations to lines of code.

C: numbers go through ``H8_R(x)`` (a ``double`` literal, or ``float`` with ``H8_FLOAT``), math
functions through ``H8_SIN`` etc. (``sin`` or ``sinf``), so nothing is silently computed in the
other precision. Small integer powers become products; no ``pow`` is ever printed.
NumPy: ``np.`` functions on arrays; the same powers rule.
"""
from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["CPrinter", "NumPyPrinter", "c_lines", "numpy_lines", "float_literal"]


def float_literal(value) -> str:
    """Shortest round-tripping decimal of a real number, always with a '.' or an exponent."""
    text = repr(float(value))
    if "inf" in text or "nan" in text:
        raise ValueError(f"non-finite constant {value!r}")
    if "." not in text and "e" not in text:
        text += ".0"
    return text


class _PowerMixin:
    """Integer and half-integer powers as products, divisions and square roots."""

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


class CPrinter(_PowerMixin, C99CodePrinter):
    """C99 printer for the generated firmware code (see the module docstring)."""

    sqrt_name = "H8_SQRT"
    _functions = {"sin": "H8_SIN", "cos": "H8_COS", "atan2": "H8_ATAN2", "sqrt": "H8_SQRT",
                  "Abs": "H8_FABS", "sign": "H8_SIGN", "angle_plus_pi": "H8_PLUS_PI",
                  "pi_minus_angle": "H8_PI_MINUS"}

    def __init__(self, rename: dict | None = None):
        super().__init__({"strict": True})
        self.rename = rename or {}

    def _number(self, value) -> str:
        return f"H8_R({float_literal(value)})"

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

    def _print_Function(self, expr):
        name = type(expr).__name__
        if name not in self._functions:
            raise ValueError(f"function {name} has no C mapping")
        return f"{self._functions[name]}({', '.join(self._print(a) for a in expr.args)})"

    _print_sin = _print_cos = _print_atan2 = _print_Abs = _print_sign = _print_Function
    _print_angle_plus_pi = _print_pi_minus_angle = _print_Function

    def _print_Piecewise(self, expr):
        (value, condition), (otherwise, default) = expr.args
        if default is not sp.true:
            raise ValueError(f"unsupported Piecewise {expr}")
        return f"(({self._print(condition)}) ? ({self._print(value)}) : ({self._print(otherwise)}))"


class NumPyPrinter(_PowerMixin, PythonCodePrinter):
    """NumPy printer for the generated analysis modules."""

    def _print_Piecewise(self, expr):
        (value, condition), (otherwise, default) = expr.args
        if default is not sp.true:
            raise ValueError(f"unsupported Piecewise {expr}")
        return (f"np.where({self._print(condition)}, {self._print(value)}, "
                f"{self._print(otherwise)})")

    sqrt_name = "np.sqrt"
    _functions = {"sin": "np.sin", "cos": "np.cos", "atan2": "np.arctan2", "sqrt": "np.sqrt",
                  "Abs": "np.abs", "sign": "_sign", "angle_plus_pi": "_plus_pi",
                  "pi_minus_angle": "_pi_minus"}

    def __init__(self, rename: dict | None = None):
        super().__init__({"fully_qualified_modules": False})
        self.rename = rename or {}

    def _number(self, value) -> str:
        return float_literal(value)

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

    def _print_Function(self, expr):
        name = type(expr).__name__
        if name not in self._functions:
            raise ValueError(f"function {name} has no NumPy mapping")
        return f"{self._functions[name]}({', '.join(self._print(a) for a in expr.args)})"

    _print_sin = _print_cos = _print_atan2 = _print_Abs = _print_sign = _print_Function
    _print_angle_plus_pi = _print_pi_minus_angle = _print_Function


def _element(array_shapes: dict, name: str, index: int, flat: bool) -> str:
    shape = array_shapes[name]
    if flat or len(shape) == 1:
        return f"{name}[{index}]"
    cols = shape[-1]
    return f"{name}[{index // cols}][{index % cols}]"


def c_lines(ops, printer: CPrinter, outputs: dict, status_names: dict, real: str,
            check_outputs: bool = False) -> list[str]:
    """C statements for lowered ``ops``. ``outputs``: name -> (shape, flat); ``real``: the
    real type's name; ``check_outputs``: compute the outputs into locals, return OVERFLOW if any
    is not finite, and only then write them."""
    lines = []
    pending = []
    for op in ops:
        kind = op[0]
        if kind == "let":
            boolean = (isinstance(op[2], sp.logic.boolalg.Boolean)         # a CSE'd condition
                       and not isinstance(op[2], sp.Expr))
            lines.append(f"const {'int' if boolean else real} {printer._print(op[1])} = "
                         f"{printer._print(op[2])};")
        elif kind == "sqrt":
            name = printer._print(op[1])
            lines.append(f"const {real} {name}_arg = {printer._print(op[2])};")
            lines.append(f"if (!({name}_arg >= -H8_SQRT_TOL*({printer._print(op[3])}))) "
                         f"return {status_names[op[4]]};")
            lines.append(f"const {real} {name} = ({name}_arg > H8_R(0.0)) ? "
                         f"H8_SQRT({name}_arg) : H8_R(0.0);")
        elif kind == "normalize":
            c, s = printer._print(op[1]), printer._print(op[2])
            lines.append(f"const {real} {c}_x = {printer._print(op[3])};")
            lines.append(f"const {real} {c}_y = {printer._print(op[4])};")
            lines.append(f"const {real} {c}_n = H8_SQRT({c}_x*{c}_x + {c}_y*{c}_y);")
            lines.append(f"const int {c}_free = !({c}_n > H8_TINY);")
            lines.append(f"const {real} {c} = {c}_free ? H8_R(1.0) : {c}_x/{c}_n;")
            lines.append(f"const {real} {s} = {c}_free ? H8_R(0.0) : {c}_y/{c}_n;")
        elif kind == "require":
            lines.append(f"if (!(H8_FABS({printer._print(op[1])}) > H8_TINY)) "
                         f"return {status_names[op[2]]};")
        elif kind == "check":
            lines.append(f"if (!({printer._print(op[1])})) return {status_names[op[2]]};")
        elif kind == "output":
            shapes = {k: v[0] for k, v in outputs.items()}
            target = _element(shapes, op[1], op[2], outputs[op[1]][1])
            if check_outputs:
                local = f"out_{op[1]}_{op[2]}"
                lines.append(f"const {real} {local} = {printer._print(op[3])};")
                pending.append((target, local))
            else:
                lines.append(f"{target} = {printer._print(op[3])};")
    if pending:
        lines.append("if (!(" + " && ".join(f"isfinite({local})" for _, local in pending)
                     + f")) return {status_names['OVERFLOW']};")
        lines.extend(f"{target} = {local};" for target, local in pending)
    return lines


def numpy_lines(ops, printer: NumPyPrinter, outputs: dict) -> list[str]:
    """Python statements for lowered ``ops``: arrays over the batch, ``status`` updated in place
    (first failure wins), outputs written into preallocated ``(batch..., size)`` arrays."""
    lines = []
    for op in ops:
        kind = op[0]
        if kind == "let":
            lines.append(f"{printer._print(op[1])} = {printer._print(op[2])}")
        elif kind == "sqrt":
            name = printer._print(op[1])
            lines.append(f"{name}_arg = {printer._print(op[2])}")
            lines.append(f"_fail(status, ~({name}_arg >= -SQRT_TOL*({printer._print(op[3])})), "
                         f"{op[4]})")
            lines.append(f"{name} = np.sqrt(np.maximum({name}_arg, 0.0))")
        elif kind == "normalize":
            c, s = printer._print(op[1]), printer._print(op[2])
            lines.append(f"{c}, {s} = _normalize({printer._print(op[3])}, {printer._print(op[4])})")
        elif kind == "require":
            lines.append(f"_fail(status, ~(np.abs({printer._print(op[1])}) > TINY), {op[2]})")
        elif kind == "check":
            lines.append(f"_fail(status, ~({printer._print(op[1])}), {op[2]})")
        elif kind == "output":
            lines.append(f"{op[1]}[..., {op[2]}] = {printer._print(op[3])}")
    return lines


def numpy_overflow_lines(outputs) -> list[str]:
    """Lines that fail OVERFLOW where an output is not finite (see ``Program.check_outputs``)."""
    return [f"_fail(status, ~np.isfinite({name}).all(axis=-1), OVERFLOW)" for name in outputs]
