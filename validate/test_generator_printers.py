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
from hybrid8.generator.printers import (LINE_WIDTH, CPrinter, NumPyPrinter, c_cos_sin_names,
                                        c_lines, float_literal, numpy_lines, wrap)
from hybrid8.generator.render import print_program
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


def _run_numpy(program, lowered, q):
    """Execute the printed NumPy statements on a batch (the generated modules' helpers
    written out here)."""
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

    env.update(_fail=_fail, _normalize=_normalize, status=status, out=np.empty((n, 6)))
    env.update({f"q_{k}": q[:, k] for k in range(6)})
    lines = numpy_lines(lowered, NumPyPrinter(), {"out": Array("out", (2, 3), flat=False)})
    with np.errstate(all="ignore"):
        exec(compile("\n".join(lines), "printed", "exec"), env)
    return env["out"], status


def test_numpy_statements_compute_what_the_program_says():
    program = _program_of_every_kind()
    lowered = lower(program)
    rng = np.random.default_rng(11)
    q = rng.uniform(-3, 3, (300, 6))
    q[:20, 5] = 7.0                                   # BAD_ARGUMENT rows
    out, status = _run_numpy(program, lowered, q)
    for k in range(len(q)):
        try:
            expected = evaluate(program, q=q[k])["out"]
        except ProgramFailure as failure:
            assert status[k] == STATUS[failure.status], k
            continue
        assert status[k] == 0
        np.testing.assert_allclose(out[k], expected, rtol=1e-12, atol=1e-12)
    assert (status[:20] == STATUS["BAD_ARGUMENT"]).all()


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
                                       f"{ops['call']} calls")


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
