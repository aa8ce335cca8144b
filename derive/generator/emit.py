"""Common-subexpression elimination over a whole program, and the order of emission.

:func:`lower` takes a :class:`hybrid8.program.Program`, runs ``sympy.cse`` once over every
expression in it, and returns the flat list of operations that a printer turns into code:

- ``("let", symbol, expr)``               a constant local
- ``("sqrt", symbol, arg, scale, status)`` a checked square root
- ``("normalize", cos, sin, x, y)``       a unit direction (1, 0 when singular)
- ``("require", expr, status)``           a non-zero check
- ``("check", condition, status)``        a condition that must hold
- ``("output", array, index, expr)``      one output element

CSE temporaries are emitted on demand, just before the first operation that needs them, so a
temporary that depends on a checked square root comes after its check, and every check comes
before the outputs (outputs are written only once nothing can fail any more).
"""
from __future__ import annotations

from collections import Counter

import sympy as sp

from ..program import Check, Let, Normalize, Output, Program, Require, Sqrt

__all__ = ["lower", "count_operations"]


def _expressions(step):
    if isinstance(step, Let):
        return [step.expr]
    if isinstance(step, Sqrt):
        return [step.arg, step.scale]
    if isinstance(step, Normalize):
        return [step.x, step.y]
    if isinstance(step, Require):
        return [step.expr]
    if isinstance(step, Check):
        return [step.condition]
    if isinstance(step, Output):
        return [step.expr]
    raise TypeError(step)


def lower(program: Program, temp_prefix: str = "t", cse: bool = True) -> list[tuple]:
    """The program's operations after CSE, in emission order (see the module docstring).
    ``cse=False`` skips the elimination (for operation counts before CSE). SymPy's CSE with and
    without its "basic" pre-optimisations wins on different programs: both are tried and the
    one with fewer operations is kept (the first on a tie, so the choice is deterministic)."""
    if not cse:
        return _lower(program, temp_prefix, "no cse")
    best = None
    for mode in ("basic", "plain"):
        ops = _lower(program, temp_prefix, mode)
        tally = count_operations(ops)
        cost = tally["mul"] + tally["add"] + tally["div"] + tally["call"]
        if best is None or cost < best[0]:
            best = (cost, ops)
    return best[1]


def _lower(program: Program, temp_prefix: str, mode: str) -> list[tuple]:
    """``mode``: "basic" (sympy.cse with its basic optimisations), "plain" (without), or
    "no cse"."""
    steps = sorted(program.steps, key=lambda s: isinstance(s, Output))  # stable: outputs last
    exprs = []
    for step in steps:
        exprs.extend(sp.sympify(e) for e in _expressions(step))
    taken = {str(s) for e in exprs for s in e.free_symbols}
    names = (sp.Symbol(f"{temp_prefix}{k}", real=True) for k in range(10**7)
             if f"{temp_prefix}{k}" not in taken)
    if mode == "no cse":
        replacements, reduced = [], exprs
    else:
        replacements, reduced = sp.cse(exprs, symbols=names,
                                       optimizations="basic" if mode == "basic" else None)
    definition = dict(replacements)
    order = {sym: k for k, (sym, _) in enumerate(replacements)}
    emitted: set = set()
    ops: list[tuple] = []

    def need(expr):
        pending = sorted((s for s in expr.free_symbols if s in definition and s not in emitted),
                         key=order.__getitem__)
        for sym in pending:
            if sym in emitted:
                continue
            need(definition[sym])
            emitted.add(sym)
            ops.append(("let", sym, definition[sym]))

    position = 0
    for step in steps:
        count = len(_expressions(step))
        parts = reduced[position:position + count]
        position += count
        for part in parts:
            need(part)
        if isinstance(step, Let):
            ops.append(("let", step.symbol, parts[0]))
        elif isinstance(step, Sqrt):
            ops.append(("sqrt", step.symbol, parts[0], parts[1], step.status))
        elif isinstance(step, Normalize):
            ops.append(("normalize", step.cos, step.sin, parts[0], parts[1]))
        elif isinstance(step, Require):
            ops.append(("require", parts[0], step.status))
        elif isinstance(step, Check):
            ops.append(("check", parts[0], step.status))
        else:
            ops.append(("output", step.array, step.index, parts[0]))
    return _live(ops)


def _live(ops: list[tuple]) -> list[tuple]:
    """Drop lets and normalisations whose results nothing uses (checks always stay)."""
    used: set = set()
    kept = []
    for op in reversed(ops):
        kind = op[0]
        if kind == "let" and op[1] not in used:
            continue
        if kind == "normalize" and op[1] not in used and op[2] not in used:
            continue
        kept.append(op)
        exprs = {"let": op[2:3], "sqrt": op[2:4], "normalize": op[3:5], "require": op[1:2],
                 "check": op[1:2], "output": op[3:4]}[kind]
        for expr in exprs:
            used |= sp.sympify(expr).free_symbols
    return kept[::-1]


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
    elif isinstance(expr, sp.Function):
        tally["call"] += 1
    for arg in expr.args:
        _count(arg, tally)


def count_operations(ops: list[tuple]) -> Counter:
    """Multiplications, additions, divisions and function calls of the lowered program; each
    checked square root and normalisation counts as the calls and operations it prints to."""
    tally: Counter = Counter(mul=0, add=0, div=0, call=0)
    for op in ops:
        kind = op[0]
        if kind == "let":
            _count(op[2], tally)
        elif kind == "sqrt":
            _count(op[2], tally)
            tally["call"] += 1
        elif kind == "normalize":
            _count(op[3], tally)
            _count(op[4], tally)
            tally["mul"] += 2
            tally["add"] += 1
            tally["div"] += 2
            tally["call"] += 1
        elif kind in ("require", "check"):
            _count(op[1], tally)
        elif kind == "output":
            _count(op[3], tally)
    return tally
