"""Forward-mode derivatives of a straight-line step list: the derivative of every symbol a
list of :class:`~hybrid8.program.Let` and :class:`~hybrid8.program.CosSin` steps defines,
with respect to one input symbol, appended as further steps.

For a step ``s = e(x_1, ..., x_n)`` the tangent is ``ds = sum_k (de/dx_k) dx_k`` (the chain
rule over the symbols already defined); the input symbol has tangent 1, every other input 0.
A CosSin step's angles must not depend on the input (its cos/sin then have tangent 0): the
derivatives taken here are with respect to joint rates, never angles. Zero tangents make no
step, so the derivative costs only what depends on the input.

>>> import sympy as sp
>>> from hybrid8.builder import Builder
>>> x, y = sp.symbols("x y", real=True)
>>> b = Builder()
>>> u = b.let("u", x * y)
>>> v = b.let("v", u * u + x)
>>> dv = tangent(b, b.steps[:], {x: 1})[v]
>>> [(str(s.symbol), str(s.expr)) for s in b.steps[2:]]
[('d_v', '2*u*y + 1')]
"""
from __future__ import annotations

import sympy as sp

from .builder import Builder
from .program import CosSin, Let

__all__ = ["tangent"]


def tangent(steps: Builder, source: list, seeds: dict, prefix: str = "d_") -> dict:
    """Append to ``steps`` (a builder) the tangents of the symbols defined by ``source`` (a list
    of Let / CosSin steps) given the tangents ``seeds`` of input symbols (symbol -> expression);
    return every known tangent by symbol (seeds included; a symbol without an entry has tangent
    0). Step symbols are named ``{prefix}{symbol}``."""
    emit = Builder.of(steps).with_prefix(prefix)
    known = {s: sp.sympify(t) for s, t in seeds.items()}
    for step in source:
        if isinstance(step, CosSin):
            if any(sp.sympify(a).free_symbols & set(known) for a in step.angles):
                raise ValueError(f"tangent: the angles of {step.name} depend on the input")
            continue
        if not isinstance(step, Let):
            raise TypeError(f"tangent: cannot differentiate a {type(step).__name__} step")
        free = step.expr.free_symbols & set(known)
        if not free:
            continue
        value = sum((sp.diff(step.expr, x) * known[x] for x in sorted(free, key=str)),
                    sp.S.Zero)
        value = emit.name(str(step.symbol), value)
        if value != 0:
            known[step.symbol] = value
    return known


def derivative_of(expr, known: dict):
    """d expr via the tangents ``known`` (from :func:`tangent`)."""
    expr = sp.sympify(expr)
    free = expr.free_symbols & set(known)
    return sum((sp.diff(expr, x) * known[x] for x in sorted(free, key=str)), sp.S.Zero)
