"""A derived function as a straight-line program: the form in which derivations hand results
to the generator.

A :class:`Program` has named real input arrays, named real output arrays and a list of steps.
Each step defines new scalar symbols from SymPy expressions of earlier ones:

- :class:`Let`: ``symbol = expr``;
- :class:`CosSin`: cos and sin of several angles at once (one vector call in C);
- :class:`Sqrt`: ``symbol = sqrt(arg)`` where ``arg >= -tol * scale`` is required (round-off
  below zero is clamped to 0; beyond the tolerance the function fails with ``status``);
- :class:`Normalize`: ``(cos, sin) = (x, y) / |(x, y)|``, or ``(1, 0)`` when ``|(x, y)|`` is
  not above ``TINY`` times its scale (the angle is then free: a singular configuration);
- :class:`Require`: fail with ``status`` unless ``|expr| > TINY * scale`` (a division that
  follows);
- :class:`Check`: fail with ``status`` unless a condition holds (a result verified);
- :class:`Output`: one element of an output array (``early``: written before the checks that
  follow it, so also when one of them fails; ``when``: written only where a condition holds);
- :class:`Call`: another program called on expressions, its outputs bound to symbols (its
  failure is the caller's);
- :class:`Count`: the integer the C function returns on success (e.g. the number of exact
  solutions), instead of the constant ``Program.solutions``.

Inside a program every value is real: integer and boolean output arrays (``Array.dtype``) are
written through an explicit conversion, and the integer outputs of a called program are read
back as reals. A scalar input (``Array`` of shape ``()``) is a real passed by value.

Programs carry no numbers of their own beyond the folded geometry: the generator prints them as
C or NumPy, after common-subexpression elimination. :func:`evaluate` runs a program on one
numeric input with plain Python floats, for tests and for the command line's SymPy path.
Derivations build steps through :class:`hybrid8.builder.Builder`.

The status codes (:data:`STATUS`, their texts :data:`STATUS_MEANING` by name and
:data:`STATUS_TEXT` by value) and the tolerances (:data:`TOLERANCES`) are defined here once:
the generated C and NumPy, the evaluator and the command line all read them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import sympy as sp

from .status import STATUS, STATUS_MEANING, STATUS_TEXT

__all__ = ["Array", "Constant", "Step", "Let", "CosSin", "Sqrt", "Normalize", "Require", "Check", "Output",
           "Call", "Count", "Program", "DTYPES", "STATUS", "STATUS_MEANING", "STATUS_TEXT",
           "TOLERANCES", "Tolerance",
           "SQRT_TOLERANCE", "TINY", "IK6_TOLERANCE", "evaluate", "ProgramFailure", "SharedSteps",
           "tolerance_symbol"]

@dataclass(frozen=True)
class Tolerance:
    """A tolerance of the generated code: its value in double and in single precision (the C's
    ``{PREFIX}FLOAT`` build; the NumPy is double only) and what it bounds."""
    double: float
    single: float
    doc: str


#: The tolerances, by the name the generated code gives them (C: ``{PREFIX}{name}``, overridable
#: with -D; NumPy: a module constant).
TOLERANCES = {
    "SQRT_TOL": Tolerance(1e-10, 1e-5, "relative: a square-root argument >= -SQRT_TOL * scale is "
                          "round-off and clamped to 0, below it the target is unreachable"),
    "TINY": Tolerance(1e-12, 1e-9, "relative: a divisor or a direction's length not above TINY "
                      "times its scale (the size it has away from the singularity) is singular"),
    "IK6_TOL": Tolerance(1e-9, 1e-4, "serial_ik6: largest deviation (dimensionless, "
                         "docs/ik.md) of a row that counts as a solution"),
    # sqrt of the epsilon: 2^-26 = sqrt(DBL_EPSILON = 2^-52); 2^-12 = sqrt(2^-24), the float
    # unit round-off (within sqrt 2 of sqrt(FLT_EPSILON = 2^-23)).
    "IK6_FLOOR": Tolerance(2.0**-26, 2.0**-12, "serial_ik6: smallest weight (dimensionless) of "
                           "the tool point's theta23 in the elbow blend, about sqrt(epsilon) "
                           "(docs/ik.md)"),
}


def tolerance_symbol(name: str) -> sp.Symbol:
    """The symbol standing for tolerance ``name`` of :data:`TOLERANCES` in a derived
    expression (a positive real scalar): printed as the macro ``{PREFIX}{name}`` in C (its
    double or float value) and as the module constant ``name`` in NumPy; :func:`evaluate` uses
    the double value."""
    if name not in TOLERANCES:
        raise KeyError(f"no tolerance {name!r}")
    return sp.Symbol(name, positive=True)


#: The element types of an array: (C type, the value a NumPy output holds where the function
#: fails, the NumPy dtype it is returned as).
DTYPES = {"real": ("real", "np.nan", None), "int": ("int", "-1", "np.int64"),
          "bool": ("int", "0", "bool")}


@dataclass(frozen=True)
class Array:
    """A named array of the function's signature: ``shape`` and the flat, row-major list of
    the SymPy symbols standing for its elements (inputs) or a placeholder (outputs).

    ``shape == ()``: a real scalar passed by value (inputs only; C ``real tol``), one symbol.
    ``dtype``: "real", or for outputs "int" / "bool" (C ``int``; NumPy int64 / bool, -1 /
    False where the function fails); the program computes them as reals (exact small
    integers, 0 or 1). ``default``: the name of a tolerance of :data:`TOLERANCES` that a NumPy
    caller gets when it omits this scalar input (C has no default arguments)."""
    name: str
    shape: tuple[int, ...]
    doc: str = ""
    flat: bool = True   # C: a flat row-major array (T[16]); False: a 2-D array (phi[8][3])
    optional: bool = False  # input: NULL / None means zeros; output: NULL skips it (C)
    dtype: str = "real"
    default: str | None = None

    def __post_init__(self):
        if self.dtype not in DTYPES:
            raise ValueError(f"{self.name}: dtype {self.dtype!r} is not one of {list(DTYPES)}")
        if self.default is not None and (self.shape != () or self.default not in TOLERANCES):
            raise ValueError(f"{self.name}: a default must name a tolerance of a scalar input")

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    @property
    def scalar(self) -> bool:
        """A real passed by value (shape ``()``)."""
        return self.shape == ()

    def symbols(self) -> list[sp.Symbol]:
        """(size,) real symbols named ``{name}_{k}`` for the flat index k."""
        return [sp.Symbol(f"{self.name}_{k}", real=True) for k in range(self.size)]

    def matrix(self) -> sp.Matrix:
        """The symbols as a matrix of ``shape`` (a column for 1-D arrays)."""
        rows = self.shape[0]
        cols = self.size // rows
        return sp.Matrix(rows, cols, self.symbols())


class Step:
    """A step of a program. Every step knows the SymPy expressions it reads
    (:attr:`expressions`), the symbols it defines (:attr:`defines`) and how to rebuild itself
    with other expressions in their place (:meth:`rebuilt`): the generator's lowering (CSE) and
    liveness work on any step through these three. It runs itself in :func:`evaluate`
    (:meth:`evaluate`) and names the statuses it may fail with (:meth:`failures`).

    The extension point: a new kind of step is one subclass. Besides the members above it
    defines ``c_lines(ctx)``, ``numpy_lines(ctx)`` and ``scalar_lines(ctx)`` (the C, NumPy
    and one-configuration Python statements, ``ctx`` a
    :class:`hybrid8.generator.statements.StepContext`) and optionally ``operations()`` (the
    calls and operations it prints beyond its expressions'); the printers use these for every
    step type they have no rule of their own for (the step types of this module)."""

    @property
    def expressions(self) -> tuple:
        raise NotImplementedError

    @property
    def defines(self) -> tuple:
        return ()

    def rebuilt(self, expressions) -> "Step":
        raise NotImplementedError

    def failures(self) -> tuple[str, ...]:
        """The statuses this step fails with (none: it cannot fail)."""
        return ()

    def evaluate(self, values: dict, num, outputs: dict) -> None:
        """Run the step in :func:`evaluate`: read ``values`` (symbol -> float; ``num(expr)``
        evaluates an expression there), add the symbols it defines, write ``outputs`` (array
        name -> list), raise :class:`ProgramFailure` where it fails."""
        raise TypeError(f"unknown step {self!r}: it has no evaluate()")


@dataclass(frozen=True)
class Let(Step):
    """``symbol = expr``."""
    symbol: sp.Symbol
    expr: sp.Expr

    @property
    def expressions(self):
        return (self.expr,)

    @property
    def defines(self):
        return (self.symbol,)

    def rebuilt(self, expressions):
        return Let(self.symbol, *expressions)

    def evaluate(self, values, num, outputs):
        values[self.symbol] = num(self.expr)


@dataclass(frozen=True)
class CosSin(Step):
    """``cos[k], sin[k] = cos(angles[k]), sin(angles[k])`` for all k at once (C: one call of the
    vector kernel ``{prefix}sincos_n``; NumPy: ``np.cos``, ``np.sin``). ``name`` names the pair of
    arrays in C (``cos_{name}``, ``sin_{name}``); angles in radians."""
    name: str
    angles: tuple
    cos: tuple
    sin: tuple

    def __post_init__(self):
        if not len(self.angles) == len(self.cos) == len(self.sin):
            raise ValueError(f"CosSin {self.name}: angles, cos and sin differ in length")

    @property
    def expressions(self):
        return tuple(self.angles)

    @property
    def defines(self):
        return tuple(self.cos) + tuple(self.sin)

    def rebuilt(self, expressions):
        return CosSin(self.name, tuple(expressions), self.cos, self.sin)

    def evaluate(self, values, num, outputs):
        for angle, c, s in zip(self.angles, self.cos, self.sin):
            x = num(angle)
            values[c], values[s] = math.cos(x), math.sin(x)


@dataclass(frozen=True)
class Sqrt(Step):
    """``symbol = sqrt(arg)``, failing ``status`` unless ``arg >= -SQRT_TOL * scale``."""
    symbol: sp.Symbol
    arg: sp.Expr
    scale: sp.Expr
    status: str = "UNREACHABLE"

    @property
    def expressions(self):
        return (self.arg, self.scale)

    @property
    def defines(self):
        return (self.symbol,)

    def rebuilt(self, expressions):
        return Sqrt(self.symbol, *expressions, self.status)

    def failures(self):
        return (self.status,)

    def evaluate(self, values, num, outputs):
        arg = num(self.arg)
        if arg < -SQRT_TOLERANCE * num(self.scale):
            raise ProgramFailure(self.status)
        values[self.symbol] = math.sqrt(max(arg, 0.0))


@dataclass(frozen=True)
class Normalize(Step):
    """``(cos, sin) = (x, y) / |(x, y)|``, or ``(1, 0)`` where ``|(x, y)| <= TINY * scale``.
    ``scale``: the size of ``|(x, y)|`` away from the singularity, in its unit (folded from the
    robot file or computed from the inputs), so that the test is dimensionless; 1 when x and y
    are."""
    cos: sp.Symbol
    sin: sp.Symbol
    x: sp.Expr
    y: sp.Expr
    scale: sp.Expr = sp.S.One

    @property
    def expressions(self):
        return (self.x, self.y, self.scale)

    @property
    def defines(self):
        return (self.cos, self.sin)

    def rebuilt(self, expressions):
        return Normalize(self.cos, self.sin, *expressions)

    def evaluate(self, values, num, outputs):
        x, y = num(self.x), num(self.y)
        n = math.hypot(x, y)
        free = not n > TINY * num(self.scale)
        values[self.cos], values[self.sin] = (1.0, 0.0) if free else (x / n, y / n)


@dataclass(frozen=True)
class Require(Step):
    """Fail with ``status`` unless ``|expr| > TINY * scale`` (a division by ``expr`` follows).
    ``scale``: the size of ``|expr|`` away from the singularity, in its unit (folded from the
    robot file or computed from the inputs), so that the test is dimensionless: a robot of 1 mm
    and one of 100 m fail at the same configurations; 1 when ``expr`` is dimensionless."""
    expr: sp.Expr
    status: str = "SINGULAR"
    scale: sp.Expr = sp.S.One

    @property
    def expressions(self):
        return (self.expr, self.scale)

    def rebuilt(self, expressions):
        expr, scale = expressions
        return Require(expr, self.status, scale)

    def failures(self):
        return (self.status,)

    def evaluate(self, values, num, outputs):
        if not abs(num(self.expr)) > TINY * num(self.scale):
            raise ProgramFailure(self.status)


@dataclass(frozen=True)
class Check(Step):
    """Fail with ``status`` unless ``condition`` (a SymPy relational) holds; NaN fails."""
    condition: sp.Basic
    status: str = "SINGULAR"

    @property
    def expressions(self):
        return (self.condition,)

    def rebuilt(self, expressions):
        return Check(*expressions, self.status)

    def failures(self):
        return (self.status,)

    def evaluate(self, values, num, outputs):
        if not _holds(self.condition, values):
            raise ProgramFailure(self.status)


@dataclass(frozen=True)
class Output(Step):
    """Element ``index`` (flat, row-major) of the output array ``array`` is ``expr``.

    ``early``: written where the step stands, before the checks that follow it, so that it is
    written also when one of them fails (other outputs come after every check);
    ``when``: a condition (SymPy boolean): the element is written only where it holds (C:
    untouched elsewhere; NumPy: the array's failure value there)."""
    array: str
    index: int
    expr: sp.Expr
    early: bool = False
    when: sp.Basic | None = None

    @property
    def expressions(self):
        return (self.expr,) if self.when is None else (self.expr, self.when)

    def rebuilt(self, expressions):
        expr, *when = expressions
        return Output(self.array, self.index, expr, self.early, when[0] if when else None)

    def evaluate(self, values, num, outputs):
        if self.when is None or _holds(self.when, values):
            outputs[self.array][self.index] = num(self.expr)


@dataclass(frozen=True, eq=False)
class Call(Step):
    """The program ``program`` called on ``inputs``, its outputs bound to ``outputs``.

    name: names the call's locals (C: ``{name}_{array}``); inputs: one expression per element
    of each input of ``program``, in its order (flat; a scalar input one); outputs: one real
    symbol per element of each output of ``program``, in its order. Where ``program`` fails,
    the caller fails with the same status. ``program`` must take no integer inputs."""
    name: str
    program: "Program"
    inputs: tuple
    outputs: tuple

    def __post_init__(self):
        if self.program.int_inputs or self.program.parameters:
            raise ValueError(f"Call {self.name}: {self.program.name} takes integer inputs or "
                             "run-time geometry")
        if len(self.inputs) != sum(a.size for a in self.program.inputs):
            raise ValueError(f"Call {self.name}: {len(self.inputs)} inputs for "
                             f"{self.program.name}")
        if len(self.outputs) != sum(a.size for a in self.program.outputs):
            raise ValueError(f"Call {self.name}: {len(self.outputs)} outputs for "
                             f"{self.program.name}")

    @property
    def expressions(self):
        return tuple(self.inputs)

    @property
    def defines(self):
        return tuple(self.outputs)

    def rebuilt(self, expressions):
        return Call(self.name, self.program, tuple(expressions), self.outputs)

    def evaluate(self, values, num, outputs):
        called = evaluate(self.program, **{name: [num(e) for e in exprs] for name, exprs
                                           in self.by_array(self.inputs).items()})
        flat = [v for array in self.program.outputs for v in called[array.name]]
        values.update(zip(self.outputs, flat))

    def by_array(self, values) -> dict:
        """``values`` (flat, one per input or output element) split by the callee's arrays:
        name -> list; ``values`` is ``self.inputs`` or ``self.outputs``."""
        arrays = self.program.inputs if values is self.inputs else self.program.outputs
        out, start = {}, 0
        for array in arrays:
            out[array.name] = list(values[start:start + array.size])
            start += array.size
        return out


@dataclass(frozen=True)
class Count(Step):
    """On success the C function returns the integer ``expr`` (e.g. the number of exact
    solutions: a sum of 0/1 values) instead of ``Program.solutions``; ``doc`` says what it
    counts (the header's "Returns ..."). The NumPy returns no count (status 0)."""
    expr: sp.Expr
    doc: str

    @property
    def expressions(self):
        return (self.expr,)

    def rebuilt(self, expressions):
        return Count(*expressions, self.doc)

    def evaluate(self, values, num, outputs):
        num(self.expr)


@dataclass(frozen=True)
class Constant:
    """A named array of numbers that the generated code exposes beside its functions (C: a
    function filling it, ``int {prefix}{name}(real out[n])``, and ``{PREFIX}{NAME}_COUNT``;
    NumPy: ``{NAME}_NAMES`` and a function ``name()`` returning it): ``names`` (n,) of the
    elements, ``values`` (n,) floats, ``doc`` one sentence with the unit."""
    name: str
    doc: str
    names: tuple
    values: tuple


@dataclass
class Program:
    """One generated function.

    name: the function's name (NumPy; C without prefix unless ``c_name`` says otherwise);
    doc: one paragraph for the header and docstring;
    inputs / outputs: the signature (real arrays); int_inputs: names of integer arguments that
    must be +1 or -1 (available in expressions as the real symbol of the same name);
    steps: the body; solutions: for IK, the number of solution slots (returned on success).
    """
    name: str
    doc: str
    inputs: list[Array]
    outputs: list[Array]
    steps: list = field(default_factory=list)
    int_inputs: list[str] = field(default_factory=list)
    solutions: int | None = None
    check_outputs: bool = False   # fail OVERFLOW rather than return a non-finite result
    parameters: list[tuple[str, str]] = field(default_factory=list)  # runtime geometry (C)
    c_name: str | None = None     # the C function's name without prefix, if not ``name``
    numpy: bool = True            # False: a C convenience only (no NumPy function)
    constants: list = field(default_factory=list)   # :class:`Constant` s printed beside it

    @property
    def c_function(self) -> str:
        """The C function's name without prefix."""
        return self.c_name or self.name

    def output_array(self, name: str) -> Array:
        return next(a for a in self.outputs if a.name == name)


class ProgramFailure(Exception):
    """Raised by :func:`evaluate` when a program fails; ``status`` names the reason and
    ``outputs`` holds what the function wrote before it failed (its early outputs; NaN
    elsewhere)."""

    def __init__(self, status: str, outputs: dict | None = None):
        super().__init__(status)
        self.status = status
        self.outputs = outputs or {}


_EVALUATION = {
    "sign": lambda x: 1.0 if x >= 0 else -1.0,
    "angle_plus_pi": lambda x: x - math.pi if x > 0 else x + math.pi,
    "pi_minus_angle": lambda x: math.pi - x if x >= 0 else -math.pi - x,
}

SQRT_TOLERANCE = TOLERANCES["SQRT_TOL"].double   # relative: arg >= -tol * scale is clamped to 0
TINY = TOLERANCES["TINY"].double                   # relative: below TINY * scale, singular
IK6_TOLERANCE = TOLERANCES["IK6_TOL"].double


def evaluate(program: Program, **inputs) -> dict[str, list[float]]:
    """Run ``program`` on one numeric input (plain floats, high precision via SymPy's evalf is
    not used: this mirrors the generated code). Returns the flat outputs by name.

    Raises ProgramFailure(status) where the generated code returns an error.
    """
    values: dict[sp.Symbol, float] = {tolerance_symbol(name): t.double
                                      for name, t in TOLERANCES.items()}
    for array in program.inputs:
        if array.scalar and array.name not in inputs and array.default is not None:
            inputs = {**inputs, array.name: TOLERANCES[array.default].double}
        flat = [float(v) for v in _flatten(inputs[array.name])]
        if len(flat) != array.size:
            raise ValueError(f"{array.name}: expected {array.size} numbers, got {len(flat)}")
        if not all(math.isfinite(v) for v in flat):
            raise ProgramFailure("NONFINITE")
        values.update(zip(array.symbols(), flat))
    for name in program.int_inputs:
        if inputs[name] not in (1, -1):
            raise ProgramFailure("BAD_ARGUMENT")
        values[sp.Symbol(name, real=True)] = float(inputs[name])
    outputs = {a.name: [math.nan] * a.size for a in program.outputs}

    def num(expr):
        expr = sp.sympify(expr)
        if not expr.free_symbols:
            return float(expr)
        args = sorted(expr.free_symbols, key=str)
        function = sp.lambdify(args, expr, [_EVALUATION, "math"])
        return float(function(*[values[a] for a in args]))

    try:
        for step in program.steps:
            step.evaluate(values, num, outputs)
    except ProgramFailure as failure:
        early = {step.array for step in program.steps if isinstance(step, Output) and step.early}
        raise ProgramFailure(failure.status, {name: value if name in early else
                                              [math.nan] * len(value)
                                              for name, value in outputs.items()}) from None
    if program.check_outputs and not all(math.isfinite(v) for a in outputs.values() for v in a):
        raise ProgramFailure("OVERFLOW")
    return outputs


def _holds(condition, values) -> bool:
    """Whether the SymPy boolean ``condition`` holds at ``values`` (NaN compares false)."""
    condition = sp.sympify(condition)
    if condition in (sp.true, sp.false):
        return bool(condition)
    args = sorted(condition.free_symbols, key=str)
    return bool(sp.lambdify(args, condition, [_EVALUATION, "math"])(*[values[a] for a in args]))


def _flatten(value):
    if isinstance(value, (list, tuple)):
        for item in value:
            yield from _flatten(item)
    elif hasattr(value, "tolist"):
        yield from _flatten(value.tolist())
    else:
        yield value


class SharedSteps(list):
    """A step list that recognises a value it already has, up to sign.

    ``sympy.cse`` shares identical subexpressions but not ``x`` and ``-x``. Branches of the
    inverse kinematics are full of such pairs (the flipped shoulder negates cos and sin of
    theta1, the shoulder flip with the other elbow gives cos theta2 -> -cos theta2, ...). A
    ``Let`` whose expanded expression equals +-(an earlier one) becomes an alias, as does a
    ``Sqrt`` of an argument already taken and a ``Normalize`` of +-(x, y) already normalised;
    a ``Let`` of a number or a lone symbol is no step at all. Later steps see the alias
    substituted, so known zeros propagate. :meth:`resolve` applies the aliases to any
    expression built from the symbols of skipped steps.
    """

    def __init__(self):
        super().__init__()
        self.aliases: dict = {}
        self._lets: dict = {}
        self._roots: dict = {}
        self._directions: dict = {}

    def resolve(self, expr):
        return sp.sympify(expr).xreplace(self.aliases) if self.aliases else sp.sympify(expr)

    def append(self, step):
        if isinstance(step, Let):
            expr = sp.expand(self.resolve(step.expr))
            if expr.is_number or expr.is_Symbol or (-expr).is_Symbol:
                self.aliases[step.symbol] = expr       # a known value: no step, no work
                return
            if expr in self._lets:
                self.aliases[step.symbol] = self._lets[expr]
                return
            negated = sp.expand(-expr)
            if negated in self._lets:
                self.aliases[step.symbol] = -self._lets[negated]
                return
            self._lets[expr] = step.symbol
            super().append(Let(step.symbol, expr))
        elif isinstance(step, Sqrt):
            arg = sp.expand(self.resolve(step.arg))
            if arg in self._roots:
                self.aliases[step.symbol] = self._roots[arg]
                return
            self._roots[arg] = step.symbol
            super().append(Sqrt(step.symbol, arg, self.resolve(step.scale), step.status))
        elif isinstance(step, Normalize):
            x, y = sp.expand(self.resolve(step.x)), sp.expand(self.resolve(step.y))
            for sign in (1, -1):
                key = (sp.expand(sign * x), sp.expand(sign * y))
                if key in self._directions:
                    c, s = self._directions[key]
                    self.aliases[step.cos], self.aliases[step.sin] = sign * c, sign * s
                    return
            self._directions[(x, y)] = (step.cos, step.sin)
            super().append(Normalize(step.cos, step.sin, x, y, self.resolve(step.scale)))
        elif isinstance(step, Require):
            expr = sp.expand(self.resolve(step.expr))
            scale = self.resolve(step.scale)
            if any(isinstance(s, Require) and s.scale == scale
                   and (s.expr == expr or s.expr == sp.expand(-expr)) for s in self):
                return
            super().append(Require(expr, step.status, scale))
        elif isinstance(step, CosSin):
            super().append(step.rebuilt([self.resolve(a) for a in step.angles]))
        elif isinstance(step, Check):
            super().append(Check(self.resolve(step.condition), step.status))
        else:                       # Output, Call, Count and any other step: its aliases resolved
            super().append(step.rebuilt([self.resolve(e) for e in step.expressions]))
