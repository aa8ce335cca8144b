"""Lowered steps as statements: C, NumPy (arrays over the batch) and Python on floats (one
configuration), each step printed by the rule of its type (:data:`C_RULES`,
:data:`NUMPY_RULES`, :data:`SCALAR_RULES`, keyed on the class) or, for a step type without
one, by the step itself (``Step.c_lines``, ``numpy_lines``, ``scalar_lines``; see
:class:`hybrid8.program.Step`). The expression printers are in :mod:`.printers`.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import sympy as sp

from ..program import DTYPES, Call, Check, CosSin, Count, Let, Normalize, Output, Require, Sqrt
from .emit import Atan2s

if TYPE_CHECKING:
    from .printers import CPrinter, NumPyPrinter, ScalarPrinter

__all__ = ["StepContext", "C_RULES", "NUMPY_RULES", "SCALAR_RULES", "step_lines", "c_lines",
           "numpy_lines", "scalar_lines", "scalar_supported", "numpy_cos_sin_buffers",
           "numpy_overflow_lines", "input_slice", "returns_status", "ATAN2_BLOCK"]

#: The C atan2 kernel's block (``{PREFIX}ATAN2_BLOCK`` in templates/c/_math.c.jinja): its
#: argument arrays are padded to a multiple of it.
ATAN2_BLOCK = 8


def _element(shape: tuple, name: str, index: int, flat: bool) -> str:
    if flat or len(shape) == 1:
        return f"{name}[{index}]"
    cols = shape[-1]
    return f"{name}[{index // cols}][{index % cols}]"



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
