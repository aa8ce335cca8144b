"""The C's gathering of atan2 into vector calls (``hybrid8.generator.emit.gather_atan2``): which
atan2 are gathered, where the groups go, and that the gathered steps compute what the lowered
ones do (a small interpreter of the steps below, with ``math.atan2`` for both forms).

The generated functions' own results are compared with the NumPy in validate/test_c_numpy.py and
the kernel's accuracy in validate/test_c_atan2.py; these are the lowering's rules on small
programs built here.
"""
from __future__ import annotations

import math

import sympy as sp

from hybrid8.generator.emit import Atan2s, gather_atan2, lower
from hybrid8.generator.printers import CPrinter, c_atan2_names, c_lines
from hybrid8.program import Array, Let, Output, Program


def _symbols(names):
    return [sp.Symbol(n, real=True) for n in names.split()]


def _run(steps, inputs: dict) -> dict:
    """Values of every symbol and output after ``steps`` (Let, Atan2s, Output only)."""
    values = dict(inputs)
    outputs = {}

    def num(expr):
        expr = sp.sympify(expr)
        args = sorted(expr.free_symbols, key=str)
        return float(sp.lambdify(args, expr, "math")(*[values[a] for a in args]))

    for step in steps:
        if isinstance(step, Let):
            values[step.symbol] = num(step.expr)
        elif isinstance(step, Atan2s):
            for v, y, x in zip(step.values, step.ys, step.xs):
                values[v] = math.atan2(num(y), num(x))
        elif isinstance(step, Output):
            outputs[(step.array, step.index)] = num(step.expr)
        else:
            raise TypeError(step)
    return outputs


def _program(n_out, exprs):
    x = Array("x", (4,), "inputs")
    program = Program("f", "test", [x], [Array("y", (n_out,), "outputs")])
    program.steps = [Output("y", k, e) for k, e in enumerate(exprs)]
    return program, dict(zip(x.symbols(), [0.3, -1.7, 2.2, -0.4]))


def test_independent_atan2_become_one_call_and_compute_the_same():
    x0, x1, x2, x3 = Array("x", (4,), "").symbols()
    exprs = [sp.atan2(x0, x1), sp.atan2(x1 * x2, x3) + 1, sp.atan2(-x3, x0) * x2,
             sp.atan2(x0, x1) - sp.atan2(x2, x3)]
    program, inputs = _program(len(exprs), exprs)
    lowered = lower(program)
    gathered = gather_atan2(lowered)
    groups = [s for s in gathered if isinstance(s, Atan2s)]
    assert len(groups) == 1 and len(groups[0].values) == 4          # atan2(x0, x1) once (CSE)
    assert not any(isinstance(s, Let) and s.expr.has(sp.atan2) for s in gathered)
    assert not any(isinstance(s, Output) and s.expr.has(sp.atan2) for s in gathered)
    assert _run(gathered, inputs) == _run(lowered, inputs)


def test_dependent_atan2_stay_scalar_and_groups_wait_for_their_arguments():
    x0, x1, x2, x3 = Array("x", (4,), "").symbols()
    inner = sp.atan2(x0, x1)
    exprs = [sp.atan2(inner, x2), inner, sp.atan2(x2, x3)]       # atan2 of an atan2
    program, inputs = _program(len(exprs), exprs)
    lowered = lower(program)
    gathered = gather_atan2(lowered)
    groups = [s for s in gathered if isinstance(s, Atan2s)]
    assert [len(g.values) for g in groups] == [2]                  # inner and atan2(x2, x3)
    outer = [s for s in gathered if isinstance(s, Let) and isinstance(s.expr, sp.atan2)]
    assert len(outer) == 1 and outer[0].expr.args[0] in groups[0].values
    assert gathered.index(groups[0]) < gathered.index(outer[0])
    assert _run(gathered, inputs) == _run(lowered, inputs)


def test_groups_of_at_most_eight_each_placed_after_its_arguments():
    xs = Array("x", (4,), "").symbols()
    late = _symbols("late")[0]
    program, inputs = _program(11, [])
    # 10 atan2 of inputs and one of a value computed after the first output's use of them
    steps = [Output("y", k, sp.atan2(xs[k % 4] + k, xs[(k + 1) % 4])) for k in range(10)]
    steps.insert(1, Let(late, xs[0] * xs[1]))
    steps.append(Output("y", 10, sp.atan2(late, xs[2])))
    gathered = gather_atan2(steps)
    sizes = [len(s.values) for s in gathered if isinstance(s, Atan2s)]
    assert sizes == [8, 2] or sorted(sizes) == [2, 8]
    assert sum(sizes) == 10
    position = {id(s): k for k, s in enumerate(gathered)}
    let_at = next(k for k, s in enumerate(gathered) if isinstance(s, Let) and s.symbol == late)
    last = [s for s in gathered if isinstance(s, Let) and isinstance(s.expr, sp.atan2)]
    assert len(last) == 1 and position[id(last[0])] > let_at      # a single one stays scalar
    assert _run(gathered, inputs) == _run(steps, inputs)


def test_c_prints_one_kernel_call_per_group():
    x0, x1, x2, x3 = Array("x", (4,), "").symbols()
    program, _ = _program(2, [sp.atan2(x0, x1), sp.atan2(x2, -x3)])
    gathered = gather_atan2(lower(program))
    group = next(s for s in gathered if isinstance(s, Atan2s))
    printer = CPrinter(c_atan2_names(group))
    text = "\n".join(c_lines(gathered, printer, {a.name: a for a in program.outputs}, {}, "h8_real"))
    assert text.count("h8_atan2_n(8, atan2_0_y, atan2_0_x, atan2_0);") == 1   # padded to 8
    assert text.count("h8_atan2_n(") == 1
    assert "atan2_0_y[8] = {x_0, x_2, " + ", ".join(["H8_R(0.0)"] * 6) + "}" in text
    assert "atan2_0_x[8] = {x_1, -x_3, " + ", ".join(["H8_R(1.0)"] * 6) + "}" in text
    assert "H8_ATAN2(" not in text
    assert "y[0] = atan2_0[0];" in text and "y[1] = atan2_0[1];" in text
