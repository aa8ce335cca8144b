"""The one way derivations write steps into a program: :class:`Builder`.

A builder appends :mod:`hybrid8.program` steps to a step list (a program's ``steps``, a plain
list, or a :class:`hybrid8.program.SharedSteps`) and hands back what it defined, so derivations
compose by passing symbols around instead of scanning step lists:

>>> import sympy as sp
>>> from hybrid8.program import Program, Array
>>> theta = Array("theta", (2,))
>>> program = Program("demo", "demo", [theta], [Array("y", (2,))])
>>> b = Builder(program.steps)
>>> cos, sin = b.cos_sin("theta", theta.symbols())
>>> r = b.vector("r", [2 * cos[0] * cos[1], 0])      # a zero stays a zero: no step
>>> r.T
Matrix([[r_x, 0]])
>>> b.output("y", [r[0], sin[1]])
>>> [type(step).__name__ for step in program.steps]
['CosSin', 'Let', 'Output', 'Output']

Naming rules: :meth:`name` and :meth:`vector` expand the expression and pass numbers, symbols
and negated symbols through without a step (known zeros and ones stay known, so no work is done
on them); :meth:`let` always makes a step. Every symbol is real and named ``{prefix}{name}``
(``cos_{prefix}{name}{k}`` for the cos/sin pairs), so step lists built with different prefixes
compose into one program.
"""
from __future__ import annotations

import sympy as sp

from .program import Call, Check, CosSin, Count, Let, Normalize, Output, Require, Sqrt

__all__ = ["Builder", "trivial"]


def trivial(expr) -> bool:
    """True for a number (exact or folded constant), a symbol or a negated symbol: values that
    need no step of their own."""
    expr = sp.sympify(expr)
    return bool(expr.is_number or expr.is_Symbol or (-expr).is_Symbol)


class Builder:
    """Appends steps to ``steps`` and names their results.

    steps: the step list (a new list when None); prefix: put before every name;
    record: if a dict, receives every vector built by :meth:`vector` under its name (for
    notebooks that show the intermediate quantities of a derivation)."""

    def __init__(self, steps: list | None = None, prefix: str = "", record: dict | None = None):
        self.steps = [] if steps is None else steps
        self.prefix = prefix
        self.record = record

    @classmethod
    def of(cls, steps, prefix: str | None = None) -> "Builder":
        """``steps`` itself if it is a builder (with ``prefix`` if given), else a builder
        appending to the list ``steps`` (prefix "" by default)."""
        if isinstance(steps, Builder):
            return steps if prefix is None else steps.with_prefix(prefix)
        return cls(steps, prefix or "")

    def with_prefix(self, prefix: str) -> "Builder":
        """A builder on the same step list (and record) with another prefix."""
        return Builder(self.steps, prefix, self.record)

    def symbol(self, name: str) -> sp.Symbol:
        """The real symbol ``{prefix}{name}`` (no step)."""
        return sp.Symbol(f"{self.prefix}{name}", real=True)

    # --- values -------------------------------------------------------------------------

    def let(self, name: str, expr) -> sp.Symbol:
        """A step ``{prefix}{name} = expr``; returns the symbol."""
        symbol = self.symbol(name)
        self.steps.append(Let(symbol, sp.sympify(expr)))
        return symbol

    def name(self, name: str, expr) -> sp.Expr:
        """``expr`` expanded, named by a step unless it is :func:`trivial`."""
        expr = sp.expand(expr)
        if trivial(expr):
            return expr
        return self.let(name, expr)

    def vector(self, name: str, exprs, suffixes="xyz", sep: str = "_") -> sp.Matrix:
        """A column of :meth:`name`\\ d components ``{name}{sep}{suffix}``; (n, 1) matrix."""
        exprs = list(exprs)
        if len(exprs) > len(suffixes):
            raise ValueError(f"{name}: {len(exprs)} components, {len(suffixes)} suffixes")
        result = sp.Matrix([self.name(f"{name}{sep}{suffix}", e)
                            for e, suffix in zip(exprs, suffixes)])
        if self.record is not None:
            self.record[name] = result
        return result

    def matrix(self, name: str, matrix) -> sp.Matrix:
        """Each entry (r, c) :meth:`name`\\ d ``{name}{r}{c}``; same shape."""
        matrix = sp.Matrix(matrix)
        return sp.Matrix(matrix.rows, matrix.cols,
                         lambda r, c: self.name(f"{name}{r}{c}", matrix[r, c]))

    def cos_sin(self, name: str, angles) -> tuple[list[sp.Symbol], list[sp.Symbol]]:
        """One :class:`CosSin` step for ``angles`` (radians); returns the (n,) cos and (n,) sin
        symbols ``cos_{prefix}{name}{k}``, ``sin_{prefix}{name}{k}``, k = 1..n."""
        angles = [sp.sympify(a) for a in angles]
        full = f"{self.prefix}{name}"
        cos = [sp.Symbol(f"cos_{full}{k + 1}", real=True) for k in range(len(angles))]
        sin = [sp.Symbol(f"sin_{full}{k + 1}", real=True) for k in range(len(angles))]
        self.steps.append(CosSin(full, tuple(angles), tuple(cos), tuple(sin)))
        return cos, sin

    def minimum(self, name: str, values) -> sp.Expr:
        """The smallest of ``values`` as comparisons, printed alike in C (``?:``) and NumPy
        (``np.where``): ``{name}{k} = values[k] if values[k] <= {name}{k+1} else {name}{k+1}``
        from the last value back (the earlier of equal values; a NaN compares false, so a
        NaN is passed over unless it is the last); returns ``{name}0``."""
        values = [sp.sympify(v) for v in values]
        smallest = values[-1]
        for k in range(len(values) - 2, -1, -1):
            smallest = self.let(f"{name}{k}", sp.Piecewise((values[k], sp.Le(values[k], smallest)),
                                                           (smallest, True)))
        return smallest

    def sqrt(self, name: str, arg, scale, status: str = "UNREACHABLE") -> sp.Symbol:
        """A checked square root (:class:`Sqrt`): fails ``status`` where ``arg`` is below
        ``-SQRT_TOL * scale``; returns the symbol."""
        symbol = self.symbol(name)
        self.steps.append(Sqrt(symbol, sp.sympify(arg), sp.sympify(scale), status))
        return symbol

    def normalize(self, name: str, x, y, scale=1) -> tuple[sp.Symbol, sp.Symbol]:
        """The unit direction of (x, y) (:class:`Normalize`, (1, 0) when ``|(x, y)|`` is not
        above TINY times ``scale``, its size away from the singularity; 1 if dimensionless);
        returns the symbols ``cos_{prefix}{name}``, ``sin_{prefix}{name}``."""
        cos = sp.Symbol(f"cos_{self.prefix}{name}", real=True)
        sin = sp.Symbol(f"sin_{self.prefix}{name}", real=True)
        self.steps.append(Normalize(cos, sin, sp.sympify(x), sp.sympify(y), sp.sympify(scale)))
        return cos, sin

    # --- checks and outputs ---------------------------------------------------------------

    def require(self, expr, status: str = "SINGULAR", scale=1) -> None:
        """Fail ``status`` unless ``|expr| > TINY * scale`` (a division by ``expr`` follows);
        ``scale``: the size of ``|expr|`` away from the singularity, in its unit (1 if
        dimensionless), so that the test does not depend on the robot's size."""
        self.steps.append(Require(sp.sympify(expr), status, sp.sympify(scale)))

    def check(self, condition, status: str = "SINGULAR") -> None:
        """Fail ``status`` unless the SymPy relational ``condition`` holds."""
        self.steps.append(Check(condition, status))

    def output(self, array: str, values, start: int = 0, early: bool = False,
               when=None) -> None:
        """Output steps: element ``start + k`` of ``array`` is ``values[k]`` (flat order);
        ``early`` and ``when`` (one condition, or one per value) as :class:`Output`."""
        values = list(values)
        conditions = when if isinstance(when, (list, tuple)) else [when] * len(values)
        for k, (value, condition) in enumerate(zip(values, conditions)):
            self.steps.append(Output(array, start + k, sp.sympify(value), early, condition))

    # --- composition ----------------------------------------------------------------------

    def call(self, name: str, program, **inputs) -> dict[str, list[sp.Symbol]]:
        """A :class:`Call` of ``program`` on ``inputs`` (input name -> its flat expressions, a
        scalar input one expression or a list of one); returns output name -> the (size,)
        symbols ``{prefix}{name}_{output}_{k}`` bound to its elements."""
        missing = [a.name for a in program.inputs if a.name not in inputs]
        if missing or set(inputs) - {a.name for a in program.inputs}:
            raise ValueError(f"call {name}: {program.name} takes {[a.name for a in program.inputs]}")
        flat = []
        for array in program.inputs:
            value = inputs[array.name]
            values = list(value) if isinstance(value, (list, tuple, sp.MatrixBase)) else [value]
            if len(values) != array.size:
                raise ValueError(f"call {name}: {array.name} needs {array.size} values")
            flat.extend(sp.sympify(v) for v in values)
        full = f"{self.prefix}{name}"
        outputs = {a.name: [sp.Symbol(f"{full}_{a.name}_{k}", real=True) for k in range(a.size)]
                   for a in program.outputs}
        self.steps.append(Call(full, program, tuple(flat),
                               tuple(s for a in program.outputs for s in outputs[a.name])))
        return outputs

    def count(self, expr, doc: str) -> None:
        """The C function's return value on success (:class:`Count`)."""
        self.steps.append(Count(sp.sympify(expr), doc))

    def step(self, step) -> tuple:
        """Append a step of any type (one that the methods above do not build: a step type
        defined elsewhere, see :class:`hybrid8.program.Step`); returns the symbols it
        defines."""
        self.steps.append(step)
        return tuple(step.defines)
