"""Lowering: constants folded, one common-subexpression elimination over a whole program, the
order of emission, and the operation count.

:func:`lower` takes a :class:`hybrid8.program.Program` and returns its steps after CSE, in the
order a printer emits them: the same typed steps of :mod:`hybrid8.program` (``Let``,
``CosSin``, ``Sqrt``, ``Normalize``, ``Require``, ``Check``, ``Output``, ``Call``, ``Count``) with reduced
expressions, and a ``Let`` for each CSE temporary (``t0``, ``t1``, ...).

- Numeric subexpressions that are not rational (``sqrt(3)``, ``cos(pi/6)``, ``pi``) are folded
  into one high-precision ``Float`` before CSE (:func:`fold_constants`): printed as one literal,
  rounded once, never counted as a call.
- CSE temporaries are emitted on demand, just before the first step that needs them, so a
  temporary that depends on a checked square root comes after its check, and every check comes
  before the outputs (outputs are written only once nothing can fail any more), except an
  ``early`` output, which stays where the derivation put it.
- Steps whose results nothing uses are dropped (:func:`live`; a ``Call`` stays, it may fail);
  a ``CosSin`` keeps only the angles whose cos or sin is used.
- For the C only, :func:`gather_atan2` puts the ``atan2`` of independent values (the branches of
  an inverse kinematics) into :class:`Atan2s` steps, one call of the C's vector kernel each.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import sympy as sp

from ..program import (Call, Check, CosSin, Count, Let, Normalize, Output, Program, Require,
                       Sqrt, Step)

__all__ = ["lower", "live", "fold_constants", "count_operations", "operation_cost",
           "CSE_OPTIMIZATIONS", "Atan2s", "gather_atan2"]

#: The ``optimizations`` argument of ``sympy.cse`` (None: its plain algorithm). Measured on the
#: 22 functions of the paper robot: one plain CSE per function gives 8538 operations in all in
#: 1.5 s; "basic" 8493 (-0.5 %) in 3.5 s; the better of both per function 8417 (-1.4 %) in 5 s.
#: Plain is as good or better on the functions that matter for speed (serial_fk 79 = 79,
#: serial_ik5 174 < 176, serial_rnea 400 < 406), so one plain CSE per function is run.
CSE_OPTIMIZATIONS = None

#: Significant digits of a folded constant (more than a double holds: rounded once, on printing).
FOLD_DIGITS = 30


def fold_constants(expr):
    """``expr`` with each maximal numeric subexpression that is not a rational number replaced
    by a ``Float`` of :data:`FOLD_DIGITS` digits (rationals stay exact: the printers round them
    once). Raises ValueError for a constant that is not a finite real number."""
    expr = sp.sympify(expr)
    if expr.is_Atom:
        return _folded(expr) if expr.is_number and not expr.is_Rational else expr
    found = {}
    walk = sp.preorder_traversal(expr)
    for node in walk:
        if node.is_number:
            walk.skip()
            if not (node.is_Rational or node.is_Float):
                found[node] = _folded(node)
    return expr.xreplace(found) if found else expr


#: float's normal range (FLT_MIN = 2^-126, FLT_MAX): every non-zero folded constant must lie in
#: it, since the C's float build prints the same literals.
FLOAT_NORMAL = (2.0**-126, (2.0 - 2.0**-23) * 2.0**127)


class FoldedConstantError(ValueError):
    """A folded constant of ``function`` (``value``, a float) outside float's normal range."""

    def __init__(self, function: str, value: float):
        super().__init__(function, value)
        self.function, self.value = function, value

    def __str__(self) -> str:
        return (f"the generated {self.function} would fold the constant {self.value:.3g}, "
                f"outside float's normal range ({FLOAT_NORMAL[0]:.3g} .. {FLOAT_NORMAL[1]:.3g})")


def check_float_range(name: str, steps) -> None:
    """Raise :class:`FoldedConstantError` for the first non-zero number of ``steps`` (lowered)
    whose magnitude lies outside :data:`FLOAT_NORMAL`: the float build would hold a subnormal
    (digits lost, flushed to 0 on some targets) or an infinity. Products and near-cancellations
    of small robot-file numbers are what makes such constants."""
    lo, hi = FLOAT_NORMAL
    for step in steps:
        for expr in step.expressions:
            for atom in sp.sympify(expr).atoms(sp.Number):
                value = abs(float(atom))
                if value != 0 and not lo <= value <= hi:
                    raise FoldedConstantError(name, float(atom))


def _folded(number):
    try:
        value = sp.Float(sp.N(number, FOLD_DIGITS), FOLD_DIGITS)
    except (TypeError, ValueError):       # zoo, nan, a complex number
        value = None
    if value is None or not (value.is_real and value.is_finite):
        raise ValueError(f"constant {number} is not a finite real number")
    return value


def lower(program: Program, temp_prefix: str = "t", cse: bool = True) -> list[Step]:
    """The program's steps after constant folding and CSE, in emission order (see the module
    docstring). ``cse=False`` skips the elimination (for operation counts before CSE)."""
    steps = sorted(program.steps, key=_last)  # stable: outputs last (early ones stay in place)
    exprs = []
    for step in steps:
        exprs.extend(fold_constants(e) for e in step.expressions)
    if not cse:
        return live([step.rebuilt(exprs[k:k + len(step.expressions)])
                     for k, step in zip(_offsets(steps), steps)])
    taken = {str(s) for e in exprs for s in e.free_symbols}
    names = (sp.Symbol(f"{temp_prefix}{k}", real=True) for k in range(10**7)
             if f"{temp_prefix}{k}" not in taken)
    replacements, reduced = sp.cse(exprs, symbols=names, optimizations=CSE_OPTIMIZATIONS)
    definition = dict(replacements)
    order = {sym: k for k, (sym, _) in enumerate(replacements)}
    emitted: set = set()
    lowered: list[Step] = []

    def need(expr):
        pending = sorted((s for s in expr.free_symbols if s in definition and s not in emitted),
                         key=order.__getitem__)
        for sym in pending:
            if sym in emitted:
                continue
            need(definition[sym])
            emitted.add(sym)
            lowered.append(Let(sym, definition[sym]))

    for start, step in zip(_offsets(steps), steps):
        parts = reduced[start:start + len(step.expressions)]
        for part in parts:
            need(part)
        lowered.append(step.rebuilt(parts))
    return live(lowered)


def _last(step) -> bool:
    return isinstance(step, Output) and not step.early


def _offsets(steps):
    start = 0
    for step in steps:
        yield start
        start += len(step.expressions)


def live(steps: list[Step]) -> list[Step]:
    """Drop the steps whose results nothing uses (checks and outputs always stay); a CosSin
    keeps the angles whose cos or sin is used, in their order."""
    used: set = set()
    kept = []
    for step in reversed(steps):
        if isinstance(step, CosSin):
            keep = [k for k in range(len(step.angles))
                    if step.cos[k] in used or step.sin[k] in used]
            if not keep:
                continue
            if len(keep) < len(step.angles):
                step = CosSin(step.name, tuple(step.angles[k] for k in keep),
                              tuple(step.cos[k] for k in keep), tuple(step.sin[k] for k in keep))
        elif (step.defines and not isinstance(step, Call)      # a call may fail: kept
              and not any(symbol in used for symbol in step.defines)):
            continue
        kept.append(step)
        for expr in step.expressions:
            used |= sp.sympify(expr).free_symbols
    return kept[::-1]


@dataclass(frozen=True)
class Atan2s(Step):
    """``values[k] = atan2(ys[k], xs[k])`` for all k at once: a lowering step of the C only (one
    call of the vector kernel ``{prefix}atan2_n``; ``name`` names its C arrays), made by
    :func:`gather_atan2` from ``Let`` steps of the lowered program."""
    name: str
    values: tuple
    ys: tuple
    xs: tuple

    @property
    def expressions(self):
        return tuple(self.ys) + tuple(self.xs)

    @property
    def defines(self):
        return tuple(self.values)

    def rebuilt(self, expressions):
        n = len(self.values)
        return Atan2s(self.name, self.values, tuple(expressions[:n]), tuple(expressions[n:]))


def _hoist_atan2(steps: list[Step]) -> list[Step]:
    """Every atan2 inside an expression (not already a whole ``Let``) named by a ``Let``
    (``atan2_v0``, ...) placed just before its step; an atan2 holding another stays inline."""
    out: list[Step] = []
    count = 0
    for step in steps:
        if isinstance(step, Let) and isinstance(step.expr, sp.atan2):
            out.append(step)
            continue
        found: dict = {}
        for expr in step.expressions:
            for node in sp.preorder_traversal(sp.sympify(expr)):
                if (isinstance(node, sp.atan2) and node not in found
                        and not any(a.has(sp.atan2) for a in node.args)):
                    found[node] = sp.Symbol(f"atan2_v{count}", real=True)
                    count += 1
        if not found:
            out.append(step)
            continue
        out.extend(Let(symbol, node) for node, symbol in found.items())
        out.append(step.rebuilt([sp.sympify(e).xreplace(found) for e in step.expressions]))
    return out


def gather_atan2(steps: list[Step], smallest: int = 2, largest: int = 8) -> list[Step]:
    """Lowered ``steps`` with their ``Let(t, atan2(y, x))`` gathered into as few
    :class:`Atan2s` steps as the dependencies allow (groups of at least ``smallest``, the others
    stay ``Let`` steps; at most ``largest`` per step, the C kernel's block, so that the
    arguments of a large group never take more stack than one block at a time). An atan2 may move anywhere between the step that defines the last of its
    arguments and the first step that uses it; each group is placed just before the first use
    of any of its members and takes every atan2 whose arguments are ready there (the fewest
    groups: intervals stabbed greedily by their ends). An atan2 whose arguments depend on
    another atan2 is left in place."""
    def is_atan2(step):
        return isinstance(step, Let) and isinstance(step.expr, sp.atan2)

    steps = _hoist_atan2(steps)
    after_atan2: set = set()        # symbols computed from an atan2's result
    candidates = []
    for step in steps:
        reads = set().union(*(sp.sympify(e).free_symbols for e in step.expressions))
        if reads & after_atan2:
            after_atan2 |= set(step.defines)
        elif is_atan2(step):
            candidates.append(step)
        if is_atan2(step):
            after_atan2 |= set(step.defines)
    chosen = set(map(id, candidates))
    rest = [step for step in steps if id(step) not in chosen]
    defined_at = {sym: k for k, step in enumerate(rest) for sym in step.defines}
    first_use: dict = {}
    for k, step in enumerate(rest):
        for expr in step.expressions:
            for sym in sp.sympify(expr).free_symbols:
                first_use.setdefault(sym, k)
    ready, needed = {}, {}
    for step in candidates:
        args = step.expr.free_symbols
        ready[id(step)] = max((defined_at[s] + 1 for s in args if s in defined_at), default=0)
        needed[id(step)] = first_use.get(step.symbol, len(rest))
    groups: dict[int, list] = {}
    remaining = sorted(candidates, key=lambda step: needed[id(step)])
    while remaining:
        position = needed[id(remaining[0])]
        members = [step for step in remaining if ready[id(step)] <= position]
        groups[position] = members
        remaining = [step for step in remaining if ready[id(step)] > position]
    order = {id(step): k for k, step in enumerate(steps)}
    out = []
    for k, step in enumerate(rest + [None]):
        members = sorted(groups.get(k, []), key=lambda m: order[id(m)])
        if len(members) < smallest:
            out.extend(members)
        for start in range(0, len(members) if len(members) >= smallest else 0, largest):
            part = members[start:start + largest]
            out.append(Atan2s(f"atan2_{sum(isinstance(s, Atan2s) for s in out)}",
                              tuple(m.symbol for m in part),
                              tuple(m.expr.args[0] for m in part),
                              tuple(m.expr.args[1] for m in part)))
        if step is not None:
            out.append(step)
    return out


def _count(expr, tally: Counter) -> None:
    if expr.is_Atom:
        return
    if isinstance(expr, sp.Add):
        tally["add"] += len(expr.args) - 1
    elif isinstance(expr, sp.Mul):
        coefficient, rest = expr.as_coeff_Mul()
        if coefficient not in (1, -1):
            tally["mul"] += 1
            _count(rest, tally)
            return
        numer, denom = expr.as_numer_denom()
        if denom != 1:
            tally["div"] += 1
            _count(numer, tally)
            _count(denom, tally)
            return
        factors = [a for a in expr.args if a not in (sp.S.NegativeOne,)]
        tally["mul"] += max(len(factors) - 1, 0)
    elif isinstance(expr, sp.Pow):
        base, exponent = expr.args
        if exponent == sp.S.Half or exponent == -sp.S.Half:
            tally["call"] += 1
            if exponent < 0:
                tally["div"] += 1
        elif exponent.is_Integer and exponent > 0:
            tally["mul"] += int(exponent) - 1
        elif exponent.is_Integer:
            tally["div"] += 1
            tally["mul"] += int(-exponent) - 1
        else:
            tally["call"] += 1
        _count(base, tally)
        return
    elif isinstance(expr, sp.Piecewise):
        tally["select"] += len(expr.args) - 1       # a ?: / np.where per condition, no call
    elif isinstance(expr, sp.Function):
        tally["call"] += 1
    for arg in expr.args:
        _count(arg, tally)


def count_operations(steps: list[Step]) -> Counter:
    """Multiplications, additions, divisions, function calls and selects of lowered steps
    (``Counter`` with keys mul, add, div, call, select: a Piecewise of n pieces is n - 1 selects,
    its comparisons not counted). A checked square root counts its call, a normalisation the
    2 mul, 1 add, 2 div and 1 call it prints to, a CosSin one cos and one sin call per angle,
    a Call one call (plus its input expressions; the callee's operations are counted with the
    callee); the comparisons of checks are not counted."""
    tally: Counter = Counter(mul=0, add=0, div=0, call=0, select=0)
    for step in steps:
        for expr in _counted_expressions(step):
            _count(expr, tally)
        tally.update(_printed_operations(step))
    return tally


#: Per step type: (the expressions its printed code evaluates -- a Sqrt's scale, a check's
#: tolerance scale and an output's condition are comparisons, not counted --, the operations
#: it prints beyond them). A step type not listed counts all its expressions and its own
#: ``operations()``, if it has one.
OPERATION_RULES: dict = {
    Let: (lambda s: s.expressions, lambda s: {}),
    CosSin: (lambda s: s.expressions, lambda s: {"call": 2 * len(s.angles)}),
    Sqrt: (lambda s: s.expressions[:1], lambda s: {"call": 1}),
    Normalize: (lambda s: (s.x, s.y), lambda s: {"mul": 2, "add": 1, "div": 2, "call": 1}),
    Require: (lambda s: s.expressions[:1], lambda s: {}),
    Check: (lambda s: s.expressions[:1], lambda s: {}),
    Count: (lambda s: s.expressions[:1], lambda s: {}),
    Output: (lambda s: s.expressions[:1], lambda s: {}),
    Call: (lambda s: s.expressions, lambda s: {"call": 1}),  # the callee's count is its own
    Atan2s: (lambda s: s.expressions, lambda s: {"call": len(s.values)}),
}


def _counted_expressions(step: Step) -> tuple:
    rule = OPERATION_RULES.get(type(step))
    return rule[0](step) if rule else step.expressions


def _printed_operations(step: Step) -> dict:
    rule = OPERATION_RULES.get(type(step))
    if rule:
        return rule[1](step)
    return dict(step.operations()) if hasattr(step, "operations") else {}


def operation_cost(tally) -> int:
    """One number for a tally: mul + add + div + call + select."""
    return tally["mul"] + tally["add"] + tally["div"] + tally["call"] + tally["select"]
