"""A linear solve M x = b with M symmetric positive definite, as straight-line steps: the
Cholesky factor M = L L^T (Golub & Van Loan, "Matrix Computations", alg. 4.2.1), then forward
and back substitution; no loops, no heap, every division guarded.

Each pivot L_jj = sqrt(M_jj - sum_k L_jk^2) is a checked square root (:class:`Sqrt`) followed by
a :class:`Require` that it is not below TINY times its scale ``scale`` (the size of a diagonal
entry of L for the matrix at hand): a mass matrix that is not positive definite (a degenerate
robot, a numerically singular state) fails ``SINGULAR`` instead of returning huge
accelerations.

>>> import sympy as sp
>>> from hybrid8.builder import Builder
>>> from hybrid8.program import Program, Array, evaluate
>>> p = Program("solve2", "demo", [Array("m", (4,)), Array("b", (2,))], [Array("x", (2,))])
>>> m, b = p.inputs[0].symbols(), p.inputs[1].symbols()
>>> build = Builder(p.steps)
>>> build.output("x", cholesky_solve(build, sp.Matrix(2, 2, m), b, scale=1))
>>> evaluate(p, m=[4, 2, 2, 3], b=[2, 1])["x"]
[0.5, 0.0]
"""
from __future__ import annotations

import sympy as sp

from .builder import Builder

__all__ = ["cholesky_solve"]


def cholesky_solve(steps, M: sp.Matrix, b, scale, prefix: str = "ch_") -> list:
    """Append the steps of x = M^-1 b (M (n, n) symmetric positive definite, its lower
    triangle read; b (n,)); return the (n,) x. ``scale``: the size of sqrt(M_jj) away from a
    singularity (an expression or number, in the unit of sqrt(M))."""
    emit = Builder.of(steps).with_prefix(prefix)
    n = M.rows
    L = [[sp.S.Zero] * n for _ in range(n)]
    inverse = [None] * n
    for j in range(n):
        pivot2 = sp.expand(M[j, j] - sum((L[j][k] ** 2 for k in range(j)), sp.S.Zero))
        pivot = emit.sqrt(f"l{j}{j}", pivot2, scale ** 2, "SINGULAR")
        emit.require(pivot, "SINGULAR", scale)
        inverse[j] = emit.let(f"inv_l{j}{j}", 1 / pivot)
        L[j][j] = pivot
        for i in range(j + 1, n):
            value = M[i, j] - sum((L[i][k] * L[j][k] for k in range(j)), sp.S.Zero)
            L[i][j] = emit.name(f"l{i}{j}", value * inverse[j])
    y = [None] * n
    for i in range(n):
        value = b[i] - sum((L[i][k] * y[k] for k in range(i)), sp.S.Zero)
        y[i] = emit.name(f"y{i}", value * inverse[i])
    x = [None] * n
    for i in reversed(range(n)):
        value = y[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), sp.S.Zero)
        x[i] = emit.name(f"x{i}", value * inverse[i])
    return x
