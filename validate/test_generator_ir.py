"""The middle layer: the typed program IR, the step builder, lowering (constant folding, CSE,
emission order, liveness) and the operation count.

Semantics are checked by running programs with :func:`hybrid8.program.evaluate` before and
after lowering at random inputs (the lowered steps are a program too); counts against
hand-counted expressions.
"""
import math

import numpy as np
import pytest
import sympy as sp

from hybrid8.builder import Builder, trivial
from hybrid8.generator.emit import count_operations, fold_constants, live, lower
from hybrid8.program import (Array, Check, CosSin, Let, Normalize, Output, Program, ProgramFailure,
                             Require, SharedSteps, Sqrt, evaluate)

x, y, z = sp.symbols("x y z", real=True)


def demo_program() -> Program:
    """Every step kind, with repeated subexpressions, known zeros and an unused value."""
    a = Array("a", (4,))
    program = Program("demo", "demo", [a], [Array("out", (6,))])
    b = Builder(program.steps)
    q = a.symbols()
    cos, sin = b.cos_sin("q", q[:3])
    r = b.sqrt("r", q[3] ** 2 + 1 - sin[0] ** 2, q[3] ** 2 + 1)
    b.require(r)
    n = b.let("n", (cos[0] * cos[1] + sin[2]) / r)
    c, s = b.normalize("dir", cos[0] * r + n, sin[1] * r - n)
    b.let("unused", cos[2] * 7)
    b.check(sp.Abs(q[3]) < 10, "BAD_ARGUMENT")
    b.output("out", [n, c, s, sp.sqrt(3) * cos[0] * cos[1] / 2, sp.atan2(s, c),
                     (cos[0] * cos[1] + sin[2]) ** 2])
    return program


def run_lowered(program, steps, **inputs):
    return evaluate(Program(program.name, program.doc, program.inputs, program.outputs,
                            list(steps), program.int_inputs), **inputs)


def test_lowering_preserves_the_values():
    program = demo_program()
    lowered = lower(program)
    plain = lower(program, cse=False)
    rng = np.random.default_rng(1)
    for _ in range(40):
        a = rng.uniform(-3, 3, 4)
        expected = evaluate(program, a=a)["out"]
        for steps in (lowered, plain):
            np.testing.assert_allclose(run_lowered(program, steps, a=a)["out"], expected,
                                       rtol=1e-13, atol=1e-13)


def test_lowering_keeps_the_failures():
    program = demo_program()
    lowered = lower(program)
    with pytest.raises(ProgramFailure) as direct:
        evaluate(program, a=[0.1, 0.2, 0.3, 20.0])
    with pytest.raises(ProgramFailure) as after:
        run_lowered(program, lowered, a=[0.1, 0.2, 0.3, 20.0])
    assert direct.value.status == after.value.status == "BAD_ARGUMENT"


def test_emission_order_defines_before_use_and_checks_before_outputs():
    lowered = lower(demo_program())
    defined = {s for s in Array("a", (4,)).symbols()}
    first_output = next(k for k, step in enumerate(lowered) if isinstance(step, Output))
    for k, step in enumerate(lowered):
        for expr in step.expressions:
            assert sp.sympify(expr).free_symbols <= defined, (k, step)
        defined |= set(step.defines)
        if isinstance(step, (Sqrt, Require, Check)):
            assert k < first_output, step
    assert all(isinstance(step, Output) or isinstance(step, Let) for step in lowered[first_output:])


def test_cse_shares_and_never_costs_more():
    program = demo_program()
    after, before = count_operations(lower(program)), count_operations(lower(program, cse=False))
    cost = lambda t: t["mul"] + t["add"] + t["div"] + t["call"] + t["select"]   # noqa: E731
    assert cost(after) < cost(before)
    # cos0*cos1 + sin2 appears in n and in the last output: computed once after CSE
    temps = [s for s in lower(program) if isinstance(s, Let) and s.symbol.name.startswith("t")]
    assert temps, "CSE made no temporary"


def test_liveness_drops_unused_values_and_prunes_cos_sin():
    lowered = lower(demo_program())
    names = {sym.name for step in lowered for sym in step.defines}
    assert "unused" not in names
    (trig,) = [s for s in lowered if isinstance(s, CosSin)]
    assert [c.name for c in trig.cos] == ["cos_q1", "cos_q2", "cos_q3"]   # all used
    a, b = sp.symbols("a b", real=True)
    steps = [CosSin("v", (a, b), (sp.Symbol("ca"), sp.Symbol("cb")), (sp.Symbol("sa"), sp.Symbol("sb"))),
             Let(sp.Symbol("w"), sp.Symbol("sb") * 2), Output("o", 0, sp.Symbol("w")),
             Require(a)]
    kept = live(steps)
    assert kept[0] == CosSin("v", (b,), (sp.Symbol("cb"),), (sp.Symbol("sb"),))
    assert [type(s) for s in kept] == [CosSin, Let, Output, Require]


def test_constants_are_folded_once_and_rationals_stay_exact():
    expr = fold_constants(sp.sqrt(3) * x / 2 + sp.cos(sp.pi / 5) * y + sp.Rational(1, 3) * z)
    coefficients = {s: expr.coeff(s) for s in (x, y, z)}
    assert coefficients[z] == sp.Rational(1, 3)
    assert float(coefficients[x]) == math.sqrt(3) / 2
    assert abs(float(coefficients[y]) - math.cos(math.pi / 5)) <= 1e-16
    assert not any(isinstance(a, (sp.Pow, sp.cos)) for a in sp.preorder_traversal(expr)
                   if not a.free_symbols and not a.is_Atom)
    # folded: sqrt(3) is no call any more
    assert count_operations([Output("o", 0, expr)])["call"] == 0
    assert count_operations([Output("o", 0, sp.sqrt(3) * x)])["call"] == 1
    with pytest.raises(ValueError):
        fold_constants(x + sp.zoo)


@pytest.mark.parametrize("expr, expected", [
    (x * y + z, dict(mul=1, add=1, div=0, call=0, select=0)),
    (x * y * z - 2 * x, dict(mul=3, add=1, div=0, call=0, select=0)),
    ((x + y) ** 3, dict(mul=2, add=1, div=0, call=0, select=0)),
    (x / (y + z), dict(mul=0, add=1, div=1, call=0, select=0)),
    (1 / sp.sqrt(x), dict(mul=0, add=0, div=1, call=1, select=0)),
    (sp.atan2(y, x) + sp.cos(z), dict(mul=0, add=1, div=0, call=2, select=0)),
    (x ** -2, dict(mul=1, add=0, div=1, call=0, select=0)),
    (sp.Piecewise((x * y, x > 0), (y, y > 1), (z, True)), dict(mul=1, add=0, div=0, call=0, select=2)),
    (sp.Piecewise((sp.cos(x), x > y + z), (x, True)), dict(mul=0, add=1, div=0, call=1, select=1)),
])
def test_operation_count_by_hand(expr, expected):
    assert dict(count_operations([Output("o", 0, expr)])) == expected


def test_operation_count_of_compound_steps():
    c, s = sp.symbols("c s", real=True)
    assert dict(count_operations([Normalize(c, s, x, y)])) == dict(mul=2, add=1, div=2, call=1, select=0)
    assert dict(count_operations([Sqrt(c, x * y, 1)])) == dict(mul=1, add=0, div=0, call=1, select=0)
    trig = CosSin("v", (x, y, z), sp.symbols("c1:4"), sp.symbols("s1:4"))
    assert dict(count_operations([trig])) == dict(mul=0, add=0, div=0, call=6, select=0)


def test_steps_rebuild_with_other_expressions():
    c, s = sp.symbols("c s", real=True)
    for step in [Let(c, x), Sqrt(c, x, y, "SINGULAR"), Normalize(c, s, x, y), Require(x, "BAD_ARGUMENT"),
                 Check(x < 1, "OVERFLOW"), Output("o", 2, x),
                 CosSin("v", (x, y), (c, s), (sp.Symbol("u"), sp.Symbol("w")))]:
        again = step.rebuilt(step.expressions)
        assert again == step and type(again) is type(step)
        swapped = step.rebuilt([z] * len(step.expressions))
        assert all(e == z for e in swapped.expressions) and swapped.defines == step.defines
    with pytest.raises(ValueError):
        CosSin("v", (x, y), (c,), (s,))


def test_builder_names_and_passes_trivial_values():
    steps = []
    b = Builder(steps, prefix="p_")
    assert b.name("zero", x - x) == 0 and b.name("neg", -y) == -y and b.name("num", sp.sqrt(2)) == sp.sqrt(2)
    assert steps == []
    v = b.vector("v", [x * y, 0, -z])
    assert list(v) == [sp.Symbol("p_v_x", real=True), 0, -z]
    assert steps == [Let(sp.Symbol("p_v_x", real=True), x * y)]
    m = b.matrix("m", sp.Matrix([[x * y, 1], [0, x + z]]))
    assert m[0, 0].name == "p_m00" and m[0, 1] == 1 and m[1, 1].name == "p_m11"
    cos, sin = b.with_prefix("").cos_sin("a", [x, y])
    assert steps[-1] == CosSin("a", (x, y), tuple(cos), tuple(sin)) and cos[0].name == "cos_a1"
    b.output("o", sp.Matrix([[x, y], [z, 1]]))
    assert [(s.index, s.expr) for s in steps if isinstance(s, Output)] == [(0, x), (1, y), (2, z), (3, 1)]
    assert Builder.of(steps).steps is steps and Builder.of(b) is b
    assert trivial(-x) and trivial(sp.pi) and not trivial(2 * x)


def test_shared_steps_alias_up_to_sign_without_changing_values():
    """SharedSteps (the IK's step list) aliases x and -x, equal roots and opposite directions;
    the program computes the same values with fewer steps."""
    a = Array("a", (2,))
    p, q = a.symbols()

    def build(steps):
        program = Program("s", "s", [a], [Array("o", (5,))])
        program.steps = steps
        b = Builder(steps)
        u = b.let("u", p * q + 1)
        w = b.let("w", -p * q - 1)
        r1 = b.sqrt("r1", p * p + 2, 1)
        r2 = b.sqrt("r2", 2 + p * p, 1)
        c1, s1 = b.normalize("d1", p, q)
        c2, s2 = b.normalize("d2", -p, -q)
        b.output("o", [u + w, r1 - r2, c1 + c2, s1 + s2, u * r2 + s2])
        return program

    shared, plain = build(SharedSteps()), build([])
    assert len(shared.steps) < len(plain.steps)
    rng = np.random.default_rng(3)
    for _ in range(20):
        value = rng.uniform(-2, 2, 2)
        np.testing.assert_allclose(evaluate(shared, a=value)["o"], evaluate(plain, a=value)["o"],
                                   rtol=1e-14, atol=1e-14)


def test_real_programs_lower_to_the_evaluated_values():
    """The paper robot's serial FK and RNEA: lowered (folded, CSE'd, pruned) steps give what the
    derivation's own steps give, at random states."""
    from hybrid8.kinematics import arm_of, serial_fk_program
    from hybrid8.rnea import serial_rnea_program
    from hybrid8.robot import load_robot
    robot = load_robot()
    rng = np.random.default_rng(4)
    for program in (serial_fk_program(arm_of(robot)), serial_rnea_program(robot)):
        lowered = lower(program)
        for _ in range(5):
            inputs = {arr.name: rng.uniform(-3, 3, arr.size) for arr in program.inputs}
            expected = evaluate(program, **inputs)
            got = run_lowered(program, lowered, **inputs)
            for name in expected:
                np.testing.assert_allclose(got[name], expected[name], rtol=1e-12, atol=1e-12,
                                           err_msg=f"{program.name}.{name}")


# --------------------------------------------------------------------------- composition

def _callee() -> Program:
    """y = (sqrt(x0), x0 * x1), failing UNREACHABLE for x0 < 0."""
    x_in = Array("x", (2,))
    program = Program("callee", "callee", [x_in], [Array("y", (2,))])
    b = Builder(program.steps)
    x0, x1 = x_in.symbols()
    root = b.sqrt("root", x0, 1)
    b.output("y", [root, x0 * x1])
    return program


def _caller(callee: Program) -> Program:
    """A call on (2 a0, a1), a scalar input s with a default, an early output, a check after
    it, integer and boolean outputs, conditional outputs and a count."""
    a, s = Array("a", (2,)), Array("s", (), default="IK6_TOL")
    program = Program("caller", "caller", [a, s],
                      [Array("early", ()), Array("big", (2,), dtype="bool"),
                       Array("index", (1,), dtype="int"), Array("kept", (2,))])
    b = Builder(program.steps)
    a0, a1 = a.symbols()
    y = b.call("sub", callee, x=[2 * a0, a1])["y"]
    big = [b.let(f"big{k}", sp.Piecewise((1, y[k] > s.symbols()[0]), (0, True))) for k in range(2)]
    count = b.let("n_big", big[0] + big[1])
    b.output("early", [b.minimum("least", y)], early=True)
    b.check(sp.Gt(count, 0), "NOT_5DOF")
    b.output("big", big)
    b.output("index", [sp.Piecewise((0, sp.Eq(big[0], 1)), (1, True))])
    b.output("kept", y, when=[sp.Eq(big[0], 1), sp.Eq(big[1], 1)])
    b.count(count, "the number of big values")
    return program


def test_call_evaluates_the_callee_and_fails_with_its_status():
    caller = _caller(_callee())
    out = evaluate(caller, a=[2.0, 3.0], s=0.5)            # y = (2, 12)
    assert out == {"early": [2.0], "big": [1.0, 1.0], "index": [0.0], "kept": [2.0, 12.0]}
    out = evaluate(caller, a=[2.0, -3.0])                  # s defaults to IK6_TOL; y = (2, -12)
    assert out["big"] == [1.0, 0.0] and out["kept"][0] == 2.0 and math.isnan(out["kept"][1])
    with pytest.raises(ProgramFailure) as failure:
        evaluate(caller, a=[-1.0, 3.0], s=0.5)             # the callee's square root of -2
    assert failure.value.status == "UNREACHABLE"
    assert all(math.isnan(v) for values in failure.value.outputs.values() for v in values)


def test_early_output_is_written_before_the_check_that_follows_it():
    caller = _caller(_callee())
    with pytest.raises(ProgramFailure) as failure:
        evaluate(caller, a=[0.01, -3.0], s=0.5)            # y = (0.141, -0.06): none big
    assert failure.value.status == "NOT_5DOF"
    assert failure.value.outputs["early"] == pytest.approx([-0.06])
    assert math.isnan(failure.value.outputs["big"][0])
    lowered = lower(caller)
    kinds = [type(step).__name__ for step in lowered]
    early = next(k for k, s in enumerate(lowered) if isinstance(s, Output) and s.early)
    check = kinds.index("Check")
    later = [k for k, s in enumerate(lowered) if isinstance(s, Output) and not s.early]
    assert kinds.index("Call") < early < check < min(later)
    rng = np.random.default_rng(3)
    for _ in range(30):                                     # lowering keeps the semantics
        a = rng.uniform(-1, 2, 2)
        try:
            expected = evaluate(caller, a=a, s=0.3)
        except ProgramFailure as failure:
            with pytest.raises(ProgramFailure) as after:
                run_lowered(caller, lowered, a=a, s=0.3)
            assert after.value.status == failure.status
            continue
        got = run_lowered(caller, lowered, a=a, s=0.3)
        for name, values in expected.items():
            np.testing.assert_allclose(got[name], values, rtol=1e-14)


def test_a_call_stays_when_its_outputs_are_unused():
    program = Program("p", "p", [Array("a", (2,))], [Array("z", (1,))])
    b = Builder(program.steps)
    b.call("sub", _callee(), x=Array("a", (2,)).symbols())
    b.output("z", [1])
    assert [type(s).__name__ for s in lower(program)] == ["Call", "Output"]


def test_call_and_array_arguments_are_checked():
    callee = _callee()
    with pytest.raises(ValueError, match="takes"):
        Builder().call("sub", callee, z=[x, y])
    with pytest.raises(ValueError, match="needs 2 values"):
        Builder().call("sub", callee, x=[x])
    with pytest.raises(ValueError, match="dtype"):
        Array("v", (2,), dtype="complex")
    with pytest.raises(ValueError, match="default"):
        Array("v", (2,), default="IK6_TOL")
    assert Array("s", ()).scalar and Array("s", ()).size == 1


def test_minimum_is_comparisons_in_named_steps():
    values = sp.symbols("d0:4", real=True)
    steps = []
    least = Builder(steps).minimum("m", values)
    assert [s.symbol.name for s in steps] == ["m2", "m1", "m0"] and least == steps[-1].symbol
    assert all(isinstance(s.expr, sp.Piecewise) for s in steps)
    program = Program("p", "p", [Array("d", (4,))], [Array("m", (1,))], steps=list(steps))
    program.steps = [Let(v, sp.Symbol(f"d_{k}", real=True)) for k, v in enumerate(values)] + steps
    Builder(program.steps).output("m", [least])
    rng = np.random.default_rng(4)
    for _ in range(20):
        d = rng.uniform(-1, 1, 4)
        assert evaluate(program, d=d)["m"] == [d.min()]
