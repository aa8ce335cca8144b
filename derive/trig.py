"""Small symbolic tools shared by the derivations: equations linear in (cos x, sin x), and the
replacement of sin/cos of joint angles by plain symbols.

The one transcendental equation kind that the kinematics of this robot needs is

    A cos(x) + B sin(x) = C.

Write (A, B) = R (cos g, sin g); then cos(x - g) = C / R and x = g -+ d with d = acos(C / R) in
[0, pi]. Branch 0 is x = g - d, branch 1 is x = g + d; with D = sqrt(R^2 - C^2):

    branch 0: cos x = (A C + B D) / R^2,  sin x = (B C - A D) / R^2
    branch 1: cos x = (A C - B D) / R^2,  sin x = (B C + A D) / R^2

>>> import sympy as sp
>>> c, s, k = sp.symbols("c s k")
>>> trig_linear_coefficients(3*c - 2*s*k + 5, c, s)
(3, -2*k, -5)
"""
from __future__ import annotations

import sympy as sp

from .builder import Builder

__all__ = ["trig_linear_coefficients", "solve_cos_sin", "cos_sin_symbols", "to_cos_sin",
           "angle_plus_pi", "pi_minus_angle"]


class angle_plus_pi(sp.Function):
    """x + pi wrapped into (-pi, pi]: atan2(-s, -c) from atan2(s, c) without a second atan2."""
    nargs = 1


class pi_minus_angle(sp.Function):
    """pi - x wrapped into (-pi, pi]: atan2(s, -c) from atan2(s, c) without a second atan2."""
    nargs = 1


def trig_linear_coefficients(expr: sp.Expr, c: sp.Symbol, s: sp.Symbol):
    """(A, B, C) such that ``expr == A c + B s - C``; raises ValueError if expr is not linear
    in c and s."""
    poly = sp.Poly(sp.expand(expr), c, s)
    if poly.total_degree() > 1:
        raise ValueError(f"not linear in {c}, {s}: {expr}")
    coeff = dict(poly.terms())
    a = coeff.get((1, 0), sp.S.Zero)
    b = coeff.get((0, 1), sp.S.Zero)
    k = coeff.get((0, 0), sp.S.Zero)
    return a, b, -k


def solve_cos_sin(A, B, C, name: str, steps, status: str = "UNREACHABLE", scale=1):
    """Append the solution of ``A cos x + B sin x = C`` to ``steps`` (a
    :class:`hybrid8.builder.Builder` or a step list); return the two branches
    ``[(cos0, sin0), (cos1, sin1)]`` as expressions (see the module docstring).

    ``scale``: the size of |(A, B)| away from the singularity, in the unit of A and B (1 if they
    are dimensionless): A = B = 0 (singular) is detected relative to it, |(A, B)| <= TINY scale.

    Special forms are recognised so that no work is done on known zeros: C = 0 (the angle of a
    direction; singular when A = B = 0, then x = 0 is returned as representative) and A = 0 or
    B = 0 with a constant other coefficient (a plain sine or cosine equation).
    """
    build = Builder.of(steps)
    A, B, C = sp.sympify(A), sp.sympify(B), sp.sympify(C)
    if C == 0:
        # x = g -+ pi/2: branch 0 = (B, -A)/R, branch 1 = -(B, -A)/R.
        cos0, sin0 = build.normalize(name, B, -A, scale)
        return [(cos0, sin0), (-cos0, -sin0)]

    def named(k, c, s):
        return build.let(f"cos_{name}_{k}", c), build.let(f"sin_{name}_{k}", s)

    if A == 0 and (B.is_number or B.is_positive):
        # Branches (+-D/B, C/B): the second mirrors the first (cos flips, sin stays).
        root = build.sqrt(f"root_{name}", B**2 - C**2, B**2, status)
        c0, s0 = named(0, root / B, C / B)
        return [(c0, s0), (-c0, s0)]
    if B == 0 and (A.is_number or A.is_positive):
        root = build.sqrt(f"root_{name}", A**2 - C**2, A**2, status)
        c0, s0 = named(0, C / A, -root / A)
        return [(c0, s0), (c0, -s0)]
    # C named before it is squared: expanded, C^2 would fold its constant term squared (e.g.
    # ((h - r)^2 + a^2 - b^2)^2 of the parallel IK, 2.8e-39 for h - r = 2.3e-10 m: below the
    # float range) into a literal
    C = build.name(f"rhs_{name}", C)
    r2 = build.let(f"r2_{name}", A**2 + B**2)
    build.require(r2, "SINGULAR", scale**2)
    root = build.sqrt(f"root_{name}", r2 - C**2, r2, status)
    inv = build.let(f"inv_r2_{name}", 1 / r2)
    return [named(0, (A * C + B * root) * inv, (B * C - A * root) * inv),
            named(1, (A * C - B * root) * inv, (B * C + A * root) * inv)]


def cos_sin_symbols(prefix: str, count: int):
    """The symbols that :meth:`hybrid8.builder.Builder.cos_sin` defines, without a step (for
    derivations that solve for cos and sin). Two lists of ``count`` real symbols: cos_{prefix}{i}, sin_{prefix}{i} for i = 1..count."""
    cos = [sp.Symbol(f"cos_{prefix}{i + 1}", real=True) for i in range(count)]
    sin = [sp.Symbol(f"sin_{prefix}{i + 1}", real=True) for i in range(count)]
    return cos, sin


def to_cos_sin(expr, angles, cos, sin):
    """Replace cos(angle_i), sin(angle_i) in ``expr`` (expression or matrix) by symbols."""
    mapping = {}
    for angle, c, s in zip(angles, cos, sin):
        mapping[sp.cos(angle)] = c
        mapping[sp.sin(angle)] = s
    return expr.xreplace(mapping)
