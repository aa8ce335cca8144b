"""The printers: C and NumPy expressions, statements of every step kind, line wrapping, the
vector sin/cos call, the macro prefix, and the texts handed to the templates.

The NumPy statements of a lowered program are executed here on arrays and compared with
:func:`hybrid8.program.evaluate` of the program (an independent interpreter of the IR).
"""
import math
import re

import numpy as np
import pytest
import sympy as sp

from hybrid8.builder import Builder
from hybrid8.generator.emit import lower
from hybrid8.generator.printers import (LINE_WIDTH, CPrinter, NumPyPrinter, ScalarPrinter,
                                        c_cos_sin_names, c_lines, float_literal,
                                        numpy_cos_sin_buffers, numpy_lines, scalar_lines, wrap)
from hybrid8.generator.render import print_program
from hybrid8.generated.kinematics import _cos_sin, _cos_sin_one     # the helpers printed code calls
from hybrid8.program import (STATUS, STATUS_MEANING, STATUS_TEXT, TOLERANCES, Array, CosSin,
                             Program, ProgramFailure, evaluate)

x, y, z = sp.symbols("x y z", real=True)


def test_c_printer_powers_numbers_functions_and_macro_prefix():
    c = CPrinter()
    assert c.doprint(x ** 3) == "(x*x*x)"
    assert c.doprint(x ** -2) == "(H8_R(1.0)/(x*x))"
    assert c.doprint(sp.sqrt(x)) == "H8_SQRT(x)"
    assert c.doprint(sp.atan2(y, x)) == "H8_ATAN2(y, x)"
    assert c.doprint(sp.Rational(1, 4) * x) in ("H8_R(0.25)*x", "(H8_R(0.25))*x")
    assert "pow" not in c.doprint((x + y) ** 5 + x ** 8)
    ab = CPrinter(macro="AB_").doprint(sp.cos(x) + sp.Abs(y) + 2 * x)
    assert "AB_COS(x)" in ab and "AB_FABS(y)" in ab and "AB_R(2.0)" in ab and "H8_" not in ab
    with pytest.raises(ValueError):
        c.doprint(sp.exp(x))
    with pytest.raises(ValueError):
        c.doprint(x ** sp.Rational(1, 3))


def test_numpy_printer():
    n = NumPyPrinter()
    assert n.doprint(sp.atan2(y, x)) == "np.arctan2(y, x)"
    assert n.doprint(x ** 2) == "(x*x)"
    assert n.doprint(sp.Rational(1, 8)) == "0.125"


def test_scalar_printer():
    n = ScalarPrinter()
    assert n.doprint(sp.atan2(y, x)) == "math.atan2(y, x)"
    assert n.doprint(sp.sqrt(x) + sp.Abs(y)) in ("math.sqrt(x) + abs(y)", "abs(y) + math.sqrt(x)")
    assert n.doprint(sp.Piecewise((x, y > 0), (z, True))) == "(x if (y > 0.0) else z)"
    assert n.doprint(x ** -2) == "(1.0/(x*x))"
    with pytest.raises(ValueError):
        n.doprint(sp.exp(x))


def test_float_literals_round_trip():
    rng = np.random.default_rng(0)
    for value in list(rng.standard_normal(200) * 10.0 ** rng.integers(-30, 30, 200)) + [1.0, 0.1, 3e-300]:
        text = float_literal(value)
        assert float(text) == value and ("." in text or "e" in text)
    with pytest.raises(ValueError):
        float_literal(float("inf"))


def _statement(rng, terms):
    names = [f"v{k}" for k in range(6)]
    parts = []
    for _ in range(terms):
        a, b = rng.choice(names, 2)
        parts.append(f"{rng.uniform(-9, 9):.6f}*{a}*np.cos({b})" if rng.random() < 0.5
                     else f"({a} - {b})*{b}")
    return " + ".join(parts)


@pytest.mark.parametrize("indent", [4, 12])
def test_wrapped_python_is_the_same_code(indent):
    rng = np.random.default_rng(indent)
    env = {"np": np, **{f"v{k}": rng.uniform(-2, 2) for k in range(6)}}
    for terms in (1, 5, 30, 80):
        statement = f"result = {_statement(rng, terms)}"
        lines = wrap(statement, indent, python=True)
        assert all(indent + len(line) <= LINE_WIDTH for line in lines), lines
        exec(compile(statement, "one", "exec"), env)
        expected = env["result"]
        exec(compile("\n".join(lines), "wrapped", "exec"), env)
        assert env["result"] == expected
        assert re.sub(r"[\s()]", "", "".join(lines)) == re.sub(r"[\s()]", "", statement)


def test_wrapped_c_keeps_every_token():
    rng = np.random.default_rng(7)
    statement = "const h8_real t1 = " + _statement(rng, 60).replace("np.cos", "H8_COS") + ";"
    lines = wrap(statement, 4)
    assert len(lines) > 3 and all(4 + len(line) <= LINE_WIDTH for line in lines)
    assert re.sub(r"\s", "", "".join(lines)) == re.sub(r"\s", "", statement)
    assert all(line.startswith("    ") for line in lines[1:])
    assert wrap("short = 1;", 4) == ["short = 1;"]


def _program_of_every_kind() -> Program:
    q = Array("q", (6,))
    program = Program("demo", "demo", [q], [Array("out", (2, 3), flat=False)])
    b = Builder(program.steps)
    s = q.symbols()
    cos, sin = b.cos_sin("q", s[2:5])                 # consecutive input elements 2..4
    r = b.sqrt("r", s[0] ** 2 + 1 - sin[0] ** 2, s[0] ** 2 + 1)
    b.require(r)
    c, sn = b.normalize("dir", cos[1] * r + s[1], sin[2] - s[5])
    b.check(sp.Abs(s[5]) < 5, "BAD_ARGUMENT")
    b.output("out", [r * cos[0], sp.sqrt(3) * c / 2, sp.atan2(sn, c), sin[1] / r,
                     (cos[2] + s[1]) ** 3, s[0] * s[1]])
    return program


def _run_numpy(program, lowered, q, rows: bool = False):
    """Execute the printed NumPy statements on a batch (the generated modules' helpers
    written out here). ``rows``: the input as the (6, n) array ``q`` (the generated code's work
    buffer), so that a CosSin of its consecutive elements is printed on its rows."""
    env = {"np": np, "SQRT_TOL": TOLERANCES["SQRT_TOL"].double, "TINY": TOLERANCES["TINY"].double,
           **STATUS}
    n = q.shape[0]
    status = np.zeros(n, dtype=np.int8)

    def _fail(st, condition, code):
        st[(st == 0) & np.broadcast_to(condition, st.shape)] = code

    def _normalize(a, b):
        norm = np.sqrt(a * a + b * b)
        free = ~(norm > env["TINY"])
        safe = np.where(free, 1.0, norm)
        return np.where(free, 1.0, a / safe), np.where(free, 0.0, b / safe)

    env.update(_fail=_fail, _normalize=_normalize, _cos_sin=_cos_sin, status=status,
               out=np.empty((n, 6)))
    env.update({f"q_{k}": q[:, k] for k in range(6)})
    inputs = {"q": (6, False)} if rows else None
    if rows:
        env["q"] = np.ascontiguousarray(q.T)
        for name, size in numpy_cos_sin_buffers(lowered, inputs):
            env[name] = np.full((2, size, n), np.nan)
    lines = numpy_lines(lowered, NumPyPrinter(), {"out": Array("out", (2, 3), flat=False)},
                        inputs)
    with np.errstate(all="ignore"):
        exec(compile("\n".join(lines), "printed", "exec"), env)
    return env["out"], status, lines


def _run_scalar(lowered, row):
    """Execute the printed scalar statements on one row: (out, 0) or (None, failed status)."""
    class Failed(Exception):
        pass

    def _normalize_one(a, b):
        norm = math.sqrt(a * a + b * b)
        return (a / norm, b / norm) if norm > TOLERANCES["TINY"].double else (1.0, 0.0)

    env = {"math": math, "SQRT_TOL": TOLERANCES["SQRT_TOL"].double,
           "TINY": TOLERANCES["TINY"].double, **STATUS, "_Failed": Failed,
           "_normalize_one": _normalize_one, "_cos_sin_one": _cos_sin_one, "out": [0.0] * 6}
    env.update({f"q_{k}": float(v) for k, v in enumerate(row)})
    lines = scalar_lines(lowered, ScalarPrinter(), ["out"])
    try:
        exec(compile("\n".join(lines), "printed", "exec"), env)
    except Failed as failure:
        return None, failure.args[0]
    return np.array(env["out"]), 0


def test_numpy_statements_compute_what_the_program_says():
    program = _program_of_every_kind()
    lowered = lower(program)
    rng = np.random.default_rng(11)
    q = rng.uniform(-3, 3, (300, 6))
    q[:20, 5] = 7.0                                   # BAD_ARGUMENT rows
    out, status, _ = _run_numpy(program, lowered, q)
    for k in range(len(q)):
        try:
            expected = evaluate(program, q=q[k])["out"]
        except ProgramFailure as failure:
            assert status[k] == STATUS[failure.status], k
            continue
        assert status[k] == 0
        np.testing.assert_allclose(out[k], expected, rtol=1e-12, atol=1e-12)
    assert (status[:20] == STATUS["BAD_ARGUMENT"]).all()


def test_numpy_cos_sin_of_input_rows_is_one_call_per_function():
    """A CosSin of consecutive input elements, printed on the rows of the input's work buffer
    (one _cos_sin call into cos_sin_<name>): the same numbers, bitwise, as one call per angle."""
    program = _program_of_every_kind()
    lowered = lower(program)
    q = np.random.default_rng(12).uniform(-3, 3, (200, 6))
    out, status, lines = _run_numpy(program, lowered, q)
    out_rows, status_rows, lines_rows = _run_numpy(program, lowered, q, rows=True)
    assert "_cos_sin(q[2:5], out=cos_sin_q)" in lines_rows
    assert "(cos_q1, cos_q2, cos_q3,) = cos_sin_q[0]" in lines_rows
    assert "(sin_q1, sin_q2, sin_q3,) = cos_sin_q[1]" in lines_rows
    assert not any("_cos_sin(q_" in line for line in lines_rows)
    assert "cos_q1, sin_q1 = _cos_sin(q_2)" in lines
    np.testing.assert_array_equal(out_rows, out)
    np.testing.assert_array_equal(status_rows, status)
    # every value is deleted after its last use (executing the lines proves none is used later)
    deleted = {n for line in lines if line.startswith("del ") for n in line[4:].split(", ")}
    assigned = {line.split(" = ")[0] for line in lines if " = " in line and "[" not in
                line.split(" = ")[0] and "," not in line.split(" = ")[0]}
    assert assigned and assigned <= deleted | {"out"}, assigned - deleted
    assert numpy_cos_sin_buffers(lowered, {"q": (6, False)}) == [("cos_sin_q", 3)]
    assert numpy_cos_sin_buffers(lowered, {"q": (6, True)}) == []      # optional: not rows


def test_scalar_statements_compute_what_the_numpy_statements_do():
    """The statements for one configuration (floats, math, conditional expressions, _Failed at
    the first failed check) give the NumPy statements' statuses and numbers, bitwise except
    through math.atan2 (NumPy's arctan2 may differ in the last bit)."""
    program = _program_of_every_kind()
    lowered = lower(program)
    rng = np.random.default_rng(13)
    q = rng.uniform(-3, 3, (300, 6))
    q[:20, 5] = 7.0                                   # BAD_ARGUMENT rows
    out, status, _ = _run_numpy(program, lowered, q)
    assert len(set(status.tolist())) >= 2
    lines = scalar_lines(lowered, ScalarPrinter(), ["out"])
    assert any("raise _Failed(" in line for line in lines)
    assert not any("np." in line for line in lines)
    for k in range(len(q)):
        values, code = _run_scalar(lowered, q[k])
        assert code == status[k], k
        if code == 0:
            np.testing.assert_array_equal(np.delete(values, 2), np.delete(out[k], 2))
            assert abs(values[2] - out[k, 2]) <= 4e-16 * max(1.0, abs(out[k, 2]))   # atan2
    checked = scalar_lines(lowered, ScalarPrinter(), ["out"], check_outputs=True)
    assert checked[-1] == "if not _finite_one(out): raise _Failed(OVERFLOW)"


def test_c_statements_of_every_kind_and_the_vector_sincos_call():
    program = _program_of_every_kind()
    lowered = lower(program)
    rename = {}
    for step in lowered:
        if isinstance(step, CosSin):
            rename.update(c_cos_sin_names(step))
    printer = CPrinter(rename, "AB_")
    status = {k: f"AB_E_{k}" for k in STATUS if k != "OK"}
    lines = c_lines(lowered, printer, {"out": Array("out", (2, 3), flat=False)}, status, "ab_real",
                    check_outputs=True, inputs={"q": (6, False)})
    text = "\n".join(lines)
    assert "ab_sincos_n(3, q + 2, cos_q, sin_q);" in text
    assert "ab_real cos_q[3], sin_q[3];" in text
    assert "cos_q1" not in text and "cos_q[0]" in text
    assert "AB_SQRT_TOL" in text and "AB_TINY" in text and "return AB_E_BAD_ARGUMENT;" in text
    assert "out[1][2] = out_out_5;" in text and "isfinite(out_out_0)" in text
    assert "H8_" not in text and "h8_" not in text
    # angles that are not consecutive input elements are gathered into a local array
    gathered = c_lines([CosSin("w", (x, z), sp.symbols("c1 c2"), sp.symbols("s1 s2"))],
                       printer, {}, status, "ab_real", inputs={"q": (6, False)})
    assert gathered[0] == "const ab_real angles_w[2] = {x, z};"
    assert gathered[-1] == "ab_sincos_n(2, angles_w, cos_w, sin_w);"


def test_printed_function_texts_fit_the_line_width():
    """Programs of the paper robot as the templates receive them: body lines fit 100 columns at
    the templates' indentation, the op count is the count of the lowered steps."""
    from hybrid8.generator.emit import count_operations
    from hybrid8.generator.render import C_BODY_INDENT, NUMPY_BODY_INDENT
    from hybrid8.kinematics import arm_of, parallel_of, parallel_fk_program, serial_jacobian_program
    from hybrid8.robot import load_robot
    robot = load_robot()
    for program in (serial_jacobian_program(arm_of(robot)), parallel_fk_program(parallel_of(robot))):
        printed = print_program(program, "h8_")
        assert all(C_BODY_INDENT + len(line) <= LINE_WIDTH for line in printed["c"]["lines"])
        assert all(NUMPY_BODY_INDENT + len(line) <= LINE_WIDTH for line in printed["numpy"]["lines"])
        assert all(len(line) <= LINE_WIDTH for line in printed["c"]["signature"].splitlines())
        assert printed["operations"] == dict(count_operations(lower(program)))
        ops = printed["operations"]
        assert printed["c"]["ops"] == (f"{ops['mul']} mul, {ops['add']} add, {ops['div']} div, "
                                       f"{ops['call']} calls, {ops['select']} selects")


def test_one_table_of_statuses_and_tolerances():
    assert set(STATUS) == set(STATUS_MEANING)
    assert STATUS_TEXT == {STATUS[k]: STATUS_MEANING[k] for k in STATUS}
    assert len(set(STATUS.values())) == len(STATUS) and STATUS["OK"] == 0
    for tolerance in TOLERANCES.values():
        assert 0 < tolerance.double < tolerance.single < 1


def test_generated_tree_uses_the_tables_and_the_prefix():
    """The committed NumPy constants are the tables' values; the C of another prefix names no
    h8_ / H8_ symbol."""
    from hybrid8.generated import dynamics, kinematics
    for module in (kinematics, dynamics):
        for name, value in STATUS.items():
            assert getattr(module, name) == value
        for name in ("SQRT_TOL", "TINY"):
            assert getattr(module, name) == TOLERANCES[name].double
    assert kinematics.IK6_TOL == TOLERANCES["IK6_TOL"].double


def test_no_generated_line_is_over_100_characters():
    """The committed generated tree (C, CMake and NumPy), every line."""
    from pathlib import Path

    import hybrid8
    from hybrid8 import generated
    files = sorted(hybrid8.c_sources().iterdir()) + sorted(Path(generated.__file__).parent.glob("*.py"))
    assert len(files) >= 8
    for path in files:
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            assert len(line) <= LINE_WIDTH, f"{path.name}:{number}: {len(line)} characters"


# --------------------------------------------------------------------------- composition

def _composed():
    """A callee (y = (sqrt(x0), x0 x1), UNREACHABLE for x0 < 0) and a caller with a scalar
    input, an early output, a check, integer and boolean outputs, conditional outputs and a
    count (the pieces of the 6-D selection)."""
    x_in = Array("x", (2,))
    callee = Program("callee", "callee", [x_in], [Array("y", (2,))])
    b = Builder(callee.steps)
    root = b.sqrt("root", x_in.symbols()[0], 1)
    b.output("y", [root, x_in.symbols()[0] * x_in.symbols()[1]])
    a, s = Array("a", (2,)), Array("s", (), default="IK6_TOL")
    caller = Program("caller", "caller", [a, s],
                     [Array("early", ()), Array("big", (2,), dtype="bool"),
                      Array("index", (1,), dtype="int"), Array("kept", (2,))])
    b = Builder(caller.steps)
    y = b.call("sub", callee, x=[2 * a.symbols()[0], a.symbols()[1]])["y"]
    big = [b.let(f"big{k}", sp.Piecewise((1, y[k] > s.symbols()[0]), (0, True))) for k in range(2)]
    count = b.let("n_big", big[0] + big[1])
    b.output("early", [b.minimum("least", y)], early=True)
    b.check(sp.Gt(count, 0), "NOT_5DOF")
    b.output("big", big)
    b.output("index", [sp.Piecewise((0, sp.Eq(big[0], 1)), (1, sp.Eq(big[1], 1)), (2, True))])
    b.output("kept", y, when=[sp.Eq(big[0], 1), sp.Eq(big[1], 1)])
    b.count(count, "the number of big values")
    return callee, caller


def test_numpy_of_a_composed_program_is_the_program():
    """The rendered NumPy module (both programs) against evaluate at random inputs: values,
    dtypes, statuses, the early output where the check fails, the failure fills."""
    from hybrid8.generator.runtime import numpy_module
    from hybrid8.robot import load_robot
    callee, caller = _composed()
    module = numpy_module(load_robot(), "kinematics", programs=[callee, caller])
    rng = np.random.default_rng(5)
    a = rng.uniform(-0.5, 1.5, (100, 2))
    s = rng.uniform(0.0, 1.0, 100)
    early, big, index, kept, status = module.caller(a, s)
    assert big.dtype == bool and index.dtype == np.int64 and early.shape == (100,)
    seen = set()
    for k in range(len(a)):
        try:
            expected = evaluate(caller, a=a[k], s=s[k])
        except ProgramFailure as failure:
            seen.add(failure.status)
            assert status[k] == STATUS[failure.status]
            np.testing.assert_allclose(early[k], failure.outputs["early"][0], rtol=1e-15)
            assert not big[k].any() and (index[k] == -1).all() and np.isnan(kept[k]).all()
            continue
        seen.add("OK")
        assert status[k] == 0
        np.testing.assert_allclose(early[k], expected["early"][0], rtol=1e-15)
        np.testing.assert_array_equal(big[k], np.array(expected["big"]) == 1)
        np.testing.assert_array_equal(index[k], expected["index"])
        np.testing.assert_allclose(kept[k], expected["kept"], rtol=1e-15)      # NaN = not kept
    assert seen == {"OK", "UNREACHABLE", "NOT_5DOF"}, seen
    one = module.caller(a[0], s[0])                 # one row (a batch of one: no scalar path)
    assert one[2].shape == (1,) and one[-1].shape == ()
    assert module.caller(a[:3])[-1].shape == (3,)            # s defaults to IK6_TOL


def test_c_of_a_composed_program():
    """The call's locals, the array passed whole or gathered, its status returned, integer
    outputs cast, conditional and early outputs, the count returned."""
    from hybrid8.generator.render import print_program
    callee, caller = _composed()
    c = print_program(caller, "ab_")["c"]
    text = "\n".join(c["lines"])
    assert c["signature"] == ("int ab_caller(const ab_real a[2], ab_real s, ab_real early[1], "
                              "int big[2], int index[1],\n" + " " * 14 + "ab_real kept[2])")
    assert re.search(r"const ab_real sub_x\[2\] = \{AB_R\(2\.0\)\*a_0, a_1\};", text), text
    assert "ab_real sub_y[2];" in text
    assert "const int sub_status = ab_callee(sub_x, sub_y);" in text
    assert "if (sub_status < 0) return sub_status;" in text
    assert "isfinite(s)" in text and "s_0" not in text
    assert re.search(r"big\[0\] = \(int\)\(", text) and re.search(r"index\[0\] = \(int\)\(", text)
    assert re.search(r"if \(\w+\) kept\[0\] = sub_y\[0\];", text)
    assert text.index("early[0] =") < text.index("return AB_E_NOT_5DOF;") < text.index("big[0] =")
    assert "const int count = (int)(" in text and c["success"] == "count"
    assert c["returns"] == "the number of big values on success"
    assert "AB_E_UNREACHABLE" in c["failures"] and "AB_E_NOT_5DOF" in c["failures"]
    # an input array passed whole (T of the 6-D selection): no element locals, no gathering
    whole = Program("whole", "whole", [Array("x", (2,))], [Array("z", (1,))])
    b = Builder(whole.steps)
    b.output("z", [b.call("sub", callee, x=Array("x", (2,)).symbols())["y"][1]])
    text = "\n".join(print_program(whole, "ab_")["c"]["lines"])
    assert "ab_callee(x, sub_y)" in text and "x_0" not in text and "sub_x" not in text
    assert "z[0] = sub_y[1];" in text


def test_n_way_piecewise_prints_nested_selections():
    value = sp.Piecewise((x, x > 0), (y, y > 0), (z, True))
    assert (CPrinter({}, "AB_")._print(value)
            == "((x > AB_R(0.0)) ? (x) : ((y > AB_R(0.0)) ? (y) : (z)))")
    assert NumPyPrinter()._print(value) == "np.where((x > 0.0), x, np.where((y > 0.0), y, z))"
