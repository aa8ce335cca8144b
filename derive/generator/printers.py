"""Expression printers for C99 and NumPy, the printing of lowered steps as statements, and the
wrapping of long statements.

C: numbers go through ``{M}R(x)`` (a ``double`` literal, or ``float`` with ``{M}FLOAT``), math
functions through ``{M}SIN`` etc. (``sin`` or ``sinf``), so nothing is silently computed in the
other precision; ``{M}`` is the macro prefix (the upper-case symbol prefix, ``H8_`` by
default). Small integer powers become products; no ``pow`` is ever printed.
NumPy: ``np.`` functions on arrays; the same powers rule. Scalar Python (the generated NumPy's
path for one configuration per call): ``math.`` functions on floats, conditional expressions.

:func:`c_lines`, :func:`numpy_lines` and :func:`scalar_lines` dispatch on the step types of :mod:`hybrid8.program`;
:func:`wrap` breaks a statement longer than the line width at the operator of least
parenthesis depth.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.pycode import PythonCodePrinter

from ..program import (DTYPES, TOLERANCES, Call, Check, CosSin, Count, Let, Normalize, Output,
                       Require, Sqrt)
from .emit import Atan2s

__all__ = ["CPrinter", "NumPyPrinter", "ScalarPrinter", "c_lines", "numpy_lines",
           "numpy_overflow_lines", "numpy_cos_sin_buffers", "scalar_lines", "scalar_supported",
           "float_literal", "wrap", "c_cos_sin_names", "c_call_names", "c_atan2_names",
           "numpy_call_names", "input_slice", "returns_status", "LINE_WIDTH", "StepContext",
           "C_RULES", "NUMPY_RULES", "SCALAR_RULES", "step_lines"]

#: Longest line of any generated file.
LINE_WIDTH = 100
#: The C atan2 kernel's block (``{PREFIX}ATAN2_BLOCK`` in templates/c/_math.c.jinja): its
#: argument arrays are padded to a multiple of it.
ATAN2_BLOCK = 8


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
        super().__init__({"strict": True})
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
        super().__init__({"fully_qualified_modules": False})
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

def _element(shape: tuple, name: str, index: int, flat: bool) -> str:
    if flat or len(shape) == 1:
        return f"{name}[{index}]"
    cols = shape[-1]
    return f"{name}[{index // cols}][{index % cols}]"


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


def returns_status(program) -> bool:
    """Whether the generated NumPy function returns a ``status`` array: the program can fail
    otherwise than on a non-finite input (a checked square root, a required non-zero, a
    check, a call, an integer input, or its outputs checked for overflow)."""
    return (any(step.failures() or isinstance(step, Call) for step in program.steps)
            or bool(program.int_inputs) or program.check_outputs)


def _c_call(step: Call, p, real: str, prefix: str, inputs: dict) -> list[str]:
    """The lines of a Call: the callee's output arrays as locals, its array inputs passed as
    the caller's input array itself or gathered into a local, the call, its failure returned."""
    lines, arguments = [], []
    values = step.by_array(step.inputs)
    for array in step.program.inputs:
        exprs = values[array.name]
        if array.scalar:
            arguments.append(p(exprs[0]))
            continue
        source = input_slice(exprs, inputs) if len(exprs) == array.size else None
        if source is None:
            source = f"{step.name}_{array.name}"
            lines.append(f"const {real} {source}[{array.size}] = "
                         f"{{{', '.join(p(e) for e in exprs)}}};")
        arguments.append(source)
    for array in step.program.outputs:
        ctype = real if DTYPES[array.dtype][0] == "real" else "int"
        dims = (f"[{array.size}]" if array.flat or len(array.shape) == 1
                else "".join(f"[{n}]" for n in array.shape))
        lines.append(f"{ctype} {step.name}_{array.name}{dims};")
        arguments.append(f"{step.name}_{array.name}")
    callee = f"{prefix}{step.program.c_function}"
    lines.append(f"const int {step.name}_status = {callee}({', '.join(arguments)});")
    lines.append(f"if ({step.name}_status < 0) return {step.name}_status;")
    return lines


def c_atan2_names(step: Atan2s) -> dict[str, str]:
    """The C names of an Atan2s step's symbols: elements of the array ``{name}``."""
    return {v.name: f"{step.name}[{k}]" for k, v in enumerate(step.values)}


@dataclass
class StepContext:
    """What printing one step needs (the argument of a step's ``c_lines``, ``numpy_lines``
    and ``scalar_lines``): ``p`` prints an expression; ``printer`` the printer itself (its
    ``_number``); ``real``, ``macro`` and ``prefix`` the C real type, macro prefix
    (``H8_``) and symbol prefix (C only); ``status_names`` status -> C macro (C only; NumPy
    and Python name statuses as they are); ``outputs`` name -> output
    :class:`hybrid8.program.Array`; ``inputs`` name -> (size, optional) of the input arrays;
    ``check_outputs`` and ``pending`` (C: outputs computed into locals, written after the
    overflow check)."""
    p: Callable
    printer: object
    outputs: dict
    inputs: dict = field(default_factory=dict)
    real: str = "double"
    macro: str = ""
    prefix: str = ""
    status_names: dict = field(default_factory=dict)
    check_outputs: bool = False
    pending: list = field(default_factory=list)


#: The printing rules of the step types of hybrid8.program (and Atan2s), by language: type ->
#: function(step, ctx) -> lines. Other step types print themselves (Step.c_lines, ...).
C_RULES: dict[type, Callable] = {}
NUMPY_RULES: dict[type, Callable] = {}
SCALAR_RULES: dict[type, Callable] = {}


def _rule(rules: dict, *types):
    def register(function):
        for kind in types:
            rules[kind] = function
        return function
    return register


def step_lines(rules: dict, method: str, step, ctx: StepContext) -> list[str]:
    """The lines of one step: the rule of its type, else the step's own ``method``."""
    rule = rules.get(type(step))
    if rule is not None:
        return rule(step, ctx)
    own = getattr(step, method, None)
    if own is None:
        raise TypeError(f"unknown step {step!r}: no {method}()")
    return own(ctx)


@_rule(C_RULES, Let)
def _c_let(step, ctx):
    p = ctx.p
    boolean = (isinstance(step.expr, sp.logic.boolalg.Boolean)      # a CSE'd condition
               and not isinstance(step.expr, sp.Expr))
    return [f"const {'int' if boolean else ctx.real} {p(step.symbol)} = {p(step.expr)};"]


@_rule(C_RULES, CosSin)
def _c_cos_sin(step, ctx):
    p, real, lines = ctx.p, ctx.real, []
    n = len(step.angles)
    source = input_slice(step.angles, ctx.inputs)
    if source is None:
        source = f"angles_{step.name}"
        lines.append(f"const {real} {source}[{n}] = "
                     f"{{{', '.join(p(a) for a in step.angles)}}};")
    lines.append(f"{real} cos_{step.name}[{n}], sin_{step.name}[{n}];")
    lines.append(f"{ctx.prefix}sincos_n({n}, {source}, cos_{step.name}, sin_{step.name});")
    return lines


@_rule(C_RULES, Atan2s)
def _c_atan2s(step, ctx):
    p, real, printer = ctx.p, ctx.real, ctx.printer
    # padded to the kernel's block (8) with atan2(0, 1); the arguments in a block of
    # their own, so that their stack is free again after the call
    n = -(-len(step.values) // ATAN2_BLOCK) * ATAN2_BLOCK
    pad = [printer._number(0)] * (n - len(step.values))
    ys = [p(e) for e in step.ys] + pad
    xs = [p(e) for e in step.xs] + [printer._number(1)] * len(pad)
    return [f"{real} {step.name}[{n}];", "{",
            f"    const {real} {step.name}_y[{n}] = {{{', '.join(ys)}}};",
            f"    const {real} {step.name}_x[{n}] = {{{', '.join(xs)}}};",
            f"    {ctx.prefix}atan2_n({n}, {step.name}_y, {step.name}_x, {step.name});", "}"]


@_rule(C_RULES, Sqrt)
def _c_sqrt(step, ctx):
    p, real, macro = ctx.p, ctx.real, ctx.macro
    name = p(step.symbol)
    return [f"const {real} {name}_arg = {p(step.arg)};",
            f"if (!({name}_arg >= -{macro}SQRT_TOL*({p(step.scale)}))) "
            f"return {ctx.status_names[step.status]};",
            f"const {real} {name} = ({name}_arg > {macro}R(0.0)) ? "
            f"{macro}SQRT({name}_arg) : {macro}R(0.0);"]


@_rule(C_RULES, Normalize)
def _c_normalize(step, ctx):
    p, real, macro = ctx.p, ctx.real, ctx.macro
    c, s = p(step.cos), p(step.sin)
    return [f"const {real} {c}_x = {p(step.x)};",
            f"const {real} {c}_y = {p(step.y)};",
            f"const {real} {c}_n = {macro}SQRT({c}_x*{c}_x + {c}_y*{c}_y);",
            f"const int {c}_free = !({c}_n > {macro}TINY{_times(step.scale, p)});",
            f"const {real} {c} = {c}_free ? {macro}R(1.0) : {c}_x/{c}_n;",
            f"const {real} {s} = {c}_free ? {macro}R(0.0) : {c}_y/{c}_n;"]


@_rule(C_RULES, Require)
def _c_require(step, ctx):
    p, macro = ctx.p, ctx.macro
    tiny = f"{macro}TINY{_times(step.scale, p)}"
    return [f"if (!({macro}FABS({p(step.expr)}) > {tiny})) "
            f"return {ctx.status_names[step.status]};"]


@_rule(C_RULES, Check)
def _c_check(step, ctx):
    return [f"if (!({ctx.p(step.condition)})) return {ctx.status_names[step.status]};"]


@_rule(C_RULES, Output)
def _c_output(step, ctx):
    p = ctx.p
    array = ctx.outputs[step.array]
    target = _element(array.shape, step.array, step.index, array.flat)
    tests = ([f"{step.array} != NULL"] if array.optional else []) + (
        [p(step.when)] if step.when is not None else [])
    guard = f"if ({' && '.join(tests)}) " if tests else ""
    value = p(step.expr)
    if DTYPES[array.dtype][0] == "int":
        value = f"(int)({value})"
    if ctx.check_outputs:
        if step.early or step.when is not None or array.dtype != "real":
            raise ValueError(f"{step.array}: checked outputs are plain real outputs")
        local = f"out_{step.array}_{step.index}"
        ctx.pending.append((f"{guard}{target}", local))
        return [f"const {ctx.real} {local} = {value};"]
    return [f"{guard}{target} = {value};"]


@_rule(C_RULES, Call)
def _c_call_rule(step, ctx):
    return _c_call(step, ctx.p, ctx.real, ctx.prefix, ctx.inputs)


@_rule(C_RULES, Count)
def _c_count(step, ctx):
    return [f"const int count = (int)({ctx.p(step.expr)});"]


def c_lines(steps, printer: CPrinter, outputs: dict, status_names: dict, real: str,
            check_outputs: bool = False, inputs: dict | None = None) -> list[str]:
    """C statements (unwrapped, unindented) for lowered ``steps``.

    outputs: name -> :class:`hybrid8.program.Array`; status_names: status -> C macro; real:
    the real type's name; check_outputs: compute the outputs into locals, return OVERFLOW if
    any is not finite, and only then write them; inputs: name -> (size, optional) of the input
    arrays, so that a CosSin of consecutive elements of a required input passes the array
    itself to the vector kernel ``{prefix}sincos_n`` (else the angles are gathered into a
    local array), and a Call the array itself. A Count becomes ``const int count``, which
    the function returns. The printer's renames must already hold :func:`c_cos_sin_names` of
    every CosSin, :func:`c_call_names` of every Call and :func:`c_atan2_names` of every
    Atan2s (printed as one call of the vector kernel ``{prefix}atan2_n`` on local arrays).
    Each step is printed by its rule in :data:`C_RULES`, else by its own ``c_lines``."""
    ctx = StepContext(p=printer._print, printer=printer, outputs=outputs, inputs=inputs or {},
                      real=real, macro=printer.macro, prefix=printer.macro.lower(),
                      status_names=status_names, check_outputs=check_outputs)
    lines = []
    for step in steps:
        lines.extend(step_lines(C_RULES, "c_lines", step, ctx))
    if ctx.pending:
        lines.append("if (!(" + " && ".join(f"isfinite({local})" for _, local in ctx.pending)
                     + f")) return {status_names['OVERFLOW']};")
        lines.extend(f"{target} = {local};" for target, local in ctx.pending)
    return lines


def _times(scale, p) -> str:
    """``*(scale)`` printed, or nothing for a scale of 1 (Require, Normalize: TINY * scale)."""
    return "" if scale == 1 else f"*({p(scale)})"


def input_slice(angles, inputs: dict) -> str | None:
    """``name`` or ``name + k0`` when ``angles`` are the consecutive elements k0.. of a required
    input array ``name`` (symbols ``name_k``), else None."""
    if not all(isinstance(a, sp.Symbol) for a in angles):
        return None
    array, _, first = angles[0].name.rpartition("_")
    if array not in inputs or not first.isdigit() or inputs[array][1]:
        return None
    k0 = int(first)
    if k0 + len(angles) > inputs[array][0]:
        return None
    if [a.name for a in angles] != [f"{array}_{k0 + k}" for k in range(len(angles))]:
        return None
    return array if k0 == 0 else f"{array} + {k0}"


def _numpy_call(step: Call, p) -> list[str]:
    """The lines of a Call: the callee's NumPy function on the stacked input columns, its
    status merged (first failure wins), its outputs flattened to (..., size)."""
    values = step.by_array(step.inputs)
    lines, arguments = [], []
    for array in step.program.inputs:
        if array.scalar:
            arguments.append(p(values[array.name][0]))
            continue
        arguments.append(f"{step.name}_{array.name}")
        lines.append(f"{step.name}_{array.name} = np.stack(np.broadcast_arrays("
                     f"{', '.join(p(e) for e in values[array.name])}), axis=-1)")
    names = [f"{step.name}_{a.name}" for a in step.program.outputs]
    fails = returns_status(step.program)
    results = names + ([f"{step.name}_status"] if fails else [])
    lines.append(f"({', '.join(results)},) = {step.program.name}({', '.join(arguments)})")
    if fails:
        lines.append(f"np.copyto(status, {step.name}_status, where=status == OK)")
    for array, name in zip(step.program.outputs, names):
        if len(array.shape) > 1:
            lines.append(f"{name} = {name}.reshape({name}.shape[:{name}.ndim - "
                         f"{len(array.shape)}] + ({array.size},))")
    return lines


def numpy_lines(steps, printer: NumPyPrinter, outputs: dict, inputs: dict | None = None
                ) -> list[str]:
    """Python statements (unwrapped, unindented) for lowered ``steps``: arrays over the batch,
    ``status`` updated in place (first failure wins), outputs written into preallocated
    ``(batch..., size)`` arrays (integer ones as reals: the template converts them).
    ``outputs``: name -> :class:`hybrid8.program.Array`. An early output holds its failure
    value where the status has failed already; a Count prints nothing (NumPy returns no
    count). The printer's renames must hold :func:`numpy_call_names` of every Call.
    ``inputs``: name -> (size, optional) of the input arrays, each a ``(size, batch)`` array: a
    CosSin of consecutive elements of a required input is two ufunc calls on its rows, into the
    rows of the work buffer ``cos_sin_{name}`` ((2, n, batch), see :func:`numpy_cos_sin_buffers`).
    Each value is deleted (``del``) after the statement that uses it last, so that its array is
    freed and its memory reused by the next temporaries while still in cache."""
    inputs = inputs or {}
    p = printer._print
    ctx = StepContext(p=p, printer=printer, outputs=outputs, inputs=inputs)
    lines = []
    last_use = {}
    for k, step in enumerate(steps):
        for expr in step.expressions:
            last_use.update((symbol, k) for symbol in sp.sympify(expr).free_symbols)
    defined = []
    for k, step in enumerate(steps):
        defined.extend(step.defines)
        dead = {p(symbol) for symbol in defined if last_use.get(symbol) == k}
        if isinstance(step, Sqrt):
            dead.add(f"{p(step.symbol)}_arg")
        dead = sorted(name for name in dead if name.isidentifier())     # not a Call's elements
        lines.extend(step_lines(NUMPY_RULES, "numpy_lines", step, ctx))
        for start in range(0, len(dead), 6):
            lines.append("del " + ", ".join(dead[start:start + 6]))
    return lines


@_rule(NUMPY_RULES, Let)
def _numpy_let(step, ctx):
    return [f"{ctx.p(step.symbol)} = {ctx.p(step.expr)}"]


@_rule(NUMPY_RULES, CosSin)
def _numpy_cos_sin(step, ctx):
    p, lines = ctx.p, []
    rows = _numpy_rows(step, ctx.inputs)
    if rows is not None:
        buffer = f"cos_sin_{step.name}"
        lines.append(f"_cos_sin({rows}, out={buffer})")
        for k, names in enumerate((step.cos, step.sin)):
            lines.append(f"({', '.join(p(n) for n in names)},) = {buffer}[{k}]")
        return lines
    for angle, c, s in zip(step.angles, step.cos, step.sin):
        lines.append(f"{p(c)}, {p(s)} = _cos_sin({p(angle)})")
    return lines


@_rule(NUMPY_RULES, Sqrt)
def _numpy_sqrt(step, ctx):
    p = ctx.p
    name = p(step.symbol)
    return [f"{name}_arg = {p(step.arg)}",
            f"_fail(status, ~({name}_arg >= -SQRT_TOL*({p(step.scale)})), {step.status})",
            f"{name} = np.sqrt(np.maximum({name}_arg, 0.0))"]


@_rule(NUMPY_RULES, Normalize)
def _numpy_normalize(step, ctx):
    p = ctx.p
    scale = "" if step.scale == 1 else f", {p(step.scale)}"
    return [f"{p(step.cos)}, {p(step.sin)} = _normalize({p(step.x)}, {p(step.y)}{scale})"]


@_rule(NUMPY_RULES, Require)
def _numpy_require(step, ctx):
    p = ctx.p
    return [f"_fail(status, ~(np.abs({p(step.expr)}) > TINY{_times(step.scale, p)}), "
            f"{step.status})"]


@_rule(NUMPY_RULES, Check)
def _numpy_check(step, ctx):
    return [f"_fail(status, ~({ctx.p(step.condition)}), {step.status})"]


@_rule(NUMPY_RULES, Output)
def _numpy_output(step, ctx):
    p = ctx.p
    fill = DTYPES[ctx.outputs[step.array].dtype][1]
    value = p(step.expr)
    if step.when is not None:
        value = f"np.where({p(step.when)}, {value}, {fill})"
    if step.early:
        value = f"np.where(status == OK, {value}, {fill})"
    return [f"{step.array}[..., {step.index}] = {value}"]


@_rule(NUMPY_RULES, Call)
def _numpy_call_rule(step, ctx):
    return _numpy_call(step, ctx.p)


@_rule(NUMPY_RULES, Count)
def _numpy_count(step, ctx):
    return []                                   # a Count prints nothing


def _numpy_rows(step: CosSin, inputs: dict) -> str | None:
    """The rows of an input array that a CosSin step takes (``theta``, ``q[3:8]``), or None."""
    source = input_slice(step.angles, inputs)
    if source is None:
        return None
    array, _, first = source.partition(" + ")
    if not first and len(step.angles) == inputs[array][0]:
        return array
    k0 = int(first or 0)
    return f"{array}[{k0}:{k0 + len(step.angles)}]"


def numpy_cos_sin_buffers(steps, inputs: dict) -> list[tuple[str, int]]:
    """(name, n) of the work buffers ``cos_sin_{name}`` that :func:`numpy_lines` writes the
    cosines and sines of n input elements into."""
    return [(f"cos_sin_{step.name}", len(step.angles)) for step in steps
            if isinstance(step, CosSin) and _numpy_rows(step, inputs) is not None]


def numpy_overflow_lines(outputs) -> list[str]:
    """Lines that fail OVERFLOW where an output is not finite (see ``Program.check_outputs``)."""
    return [f"_fail(status, ~np.isfinite({name}).all(axis=-1), OVERFLOW)" for name in outputs]


def scalar_supported(program, steps) -> bool:
    """Whether :func:`scalar_lines` prints ``program`` (lowered ``steps``): real vector or
    matrix inputs (no scalar), real outputs, no Call, Count, early or conditional output."""
    arrays = list(program.inputs) + list(program.outputs)
    return (all(not a.scalar for a in program.inputs)
            and all(a.dtype == "real" for a in arrays)
            and not any(isinstance(step, (Call, Count)) or getattr(step, "early", False)
                        or getattr(step, "when", None) is not None
                        or (type(step) not in SCALAR_RULES and not hasattr(step, "scalar_lines"))
                        for step in steps))


def scalar_lines(steps, printer: ScalarPrinter, outputs: dict, check_outputs: bool = False
                 ) -> list[str]:
    """Python statements (unwrapped, unindented) for lowered ``steps`` on floats: one
    configuration, as the C computes it: a failing check raises ``_Failed(status)`` (the first
    failure wins), outputs are elements of Python lists named after the output arrays (created
    by the caller); ``check_outputs``: ``_Failed(OVERFLOW)`` unless every output is finite.
    ``outputs``: the output arrays' names. Only programs that :func:`scalar_supported` accepts
    (no Call, Count, early or conditional output)."""
    ctx = StepContext(p=printer._print, printer=printer, outputs=outputs)
    lines = []
    for step in steps:
        lines.extend(step_lines(SCALAR_RULES, "scalar_lines", step, ctx))
    if check_outputs:
        lines.extend(f"if not _finite_one({name}): raise _Failed(OVERFLOW)" for name in outputs)
    return lines


@_rule(SCALAR_RULES, Let)
def _scalar_let(step, ctx):
    return [f"{ctx.p(step.symbol)} = {ctx.p(step.expr)}"]


@_rule(SCALAR_RULES, CosSin)
def _scalar_cos_sin(step, ctx):
    p = ctx.p
    names = ", ".join(p(n) for n in step.cos + step.sin)
    return [f"({names},) = _cos_sin_one({', '.join(p(a) for a in step.angles)})"]


@_rule(SCALAR_RULES, Sqrt)
def _scalar_sqrt(step, ctx):
    p = ctx.p
    name = p(step.symbol)
    return [f"{name}_arg = {p(step.arg)}",
            f"if not ({name}_arg >= -SQRT_TOL*({p(step.scale)})): raise _Failed({step.status})",
            f"{name} = math.sqrt({name}_arg) if {name}_arg > 0.0 else 0.0"]


@_rule(SCALAR_RULES, Normalize)
def _scalar_normalize(step, ctx):
    p = ctx.p
    scale = "" if step.scale == 1 else f", {p(step.scale)}"
    return [f"{p(step.cos)}, {p(step.sin)} = _normalize_one({p(step.x)}, {p(step.y)}{scale})"]


@_rule(SCALAR_RULES, Require)
def _scalar_require(step, ctx):
    p = ctx.p
    return [f"if not (abs({p(step.expr)}) > TINY{_times(step.scale, p)}): "
            f"raise _Failed({step.status})"]


@_rule(SCALAR_RULES, Check)
def _scalar_check(step, ctx):
    return [f"if not ({ctx.p(step.condition)}): raise _Failed({step.status})"]


@_rule(SCALAR_RULES, Output)
def _scalar_output(step, ctx):
    if step.early or step.when is not None:
        raise ValueError(f"no scalar printing of {step!r}")
    return [f"{step.array}[{step.index}] = {ctx.p(step.expr)}"]


def _no_scalar(step, ctx):
    raise ValueError(f"no scalar printing of {step!r}")


SCALAR_RULES.update({Call: _no_scalar, Count: _no_scalar, Atan2s: _no_scalar})
