"""The generator's extension point: a step type defined here, in this file alone, goes through
the builder, lowering (CSE, liveness), the evaluator, the operation count, the C and NumPy
printers (array and one-configuration paths) and the templates; the generated C is compiled
and run, and C, NumPy and the evaluator agree at random inputs and fail alike.

``LogOf``: ``symbol = log(arg)``, failing BAD_ARGUMENT unless ``arg > 0`` -- a step the IR
does not have (no log in any derivation), with a status of its own.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
import sympy as sp

try:  # works with or without validate/__init__.py
    from validate import cbuild
except ImportError:  # pragma: no cover
    import cbuild

from hybrid8.builder import Builder
from hybrid8.generator.emit import count_operations, lower
from hybrid8.generator.render import render_tree
from hybrid8.generator.runtime import module_from_source
from hybrid8.program import Array, ProgramFailure, Program, Step, evaluate
from hybrid8.robot import load_robot


@dataclass(frozen=True)
class LogOf(Step):
    """``symbol = log(arg)``; fails ``status`` unless ``arg > 0``."""
    symbol: sp.Symbol
    arg: sp.Expr
    status: str = "BAD_ARGUMENT"

    @property
    def expressions(self):
        return (self.arg,)

    @property
    def defines(self):
        return (self.symbol,)

    def rebuilt(self, expressions):
        return LogOf(self.symbol, *expressions, self.status)

    def failures(self):
        return (self.status,)

    def evaluate(self, values, num, outputs):
        arg = num(self.arg)
        if not arg > 0:
            raise ProgramFailure(self.status)
        values[self.symbol] = math.log(arg)

    def operations(self):
        return {"call": 1}

    def c_lines(self, ctx):
        name = ctx.p(self.symbol)
        return [f"const {ctx.real} {name}_arg = {ctx.p(self.arg)};",
                f"if (!({name}_arg > {ctx.macro}R(0.0))) return {ctx.status_names[self.status]};",
                f"const {ctx.real} {name} = log({name}_arg);"]

    def numpy_lines(self, ctx):
        name = ctx.p(self.symbol)
        return [f"{name}_arg = {ctx.p(self.arg)}",
                f"_fail(status, ~({name}_arg > 0.0), {self.status})",
                f"{name} = np.log(np.where({name}_arg > 0.0, {name}_arg, 1.0))"]

    def scalar_lines(self, ctx):
        name = ctx.p(self.symbol)
        return [f"{name}_arg = {ctx.p(self.arg)}",
                f"if not ({name}_arg > 0.0): raise _Failed({self.status})",
                f"{name} = math.log({name}_arg)"]


def log_program() -> Program:
    """y = (log|x|, x0 log|x|^2 + log|x|) for x (2,): the log's argument shared by both."""
    x = Array("x", (2,))
    program = Program("log_norm", "log of the norm (a test of a new step type)", [x],
                      [Array("y", (2,))])
    b = Builder(program.steps)
    q = x.symbols()
    square = b.let("square", q[0] ** 2 + q[1] ** 2)
    (log_square,) = b.step(LogOf(b.symbol("log_square"), square))
    b.output("y", [log_square / 2, q[0] * log_square + log_square / 2])
    return program


def test_lowering_count_and_evaluation():
    program = log_program()
    lowered = lower(program)
    assert any(isinstance(step, LogOf) for step in lowered)
    tally = count_operations(lowered)
    assert tally["call"] == 1                                   # the log, from operations()
    assert evaluate(program, x=[3.0, 4.0])["y"] == pytest.approx([math.log(5.0),
                                                                  3 * math.log(25) + math.log(5)])
    with pytest.raises(ProgramFailure) as failure:
        evaluate(program, x=[0.0, 0.0])
    assert failure.value.status == "BAD_ARGUMENT"


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    robot = load_robot()
    tree = render_tree(robot, {"kinematics": [log_program()]})
    folder = tmp_path_factory.mktemp("new-step")
    for name in (f"{robot.prefix}robot.c", f"{robot.prefix}robot.h"):
        (folder / name).write_text(tree.files[f"c/{name}"], encoding="utf-8")
    numpy_module = module_from_source("kinematics", tree.files["python/kinematics.py"])
    if cbuild.missing(cbuild.default_cc()):
        pytest.skip(f"no C compiler ({cbuild.default_cc()!r})")
    library = cbuild.CLibrary(cbuild.build_library("double", c_dir=folder), "double",
                              folder / f"{robot.prefix}robot.h")
    return tree, numpy_module, library


def test_generated_c_and_numpy_run_it(generated):
    tree, numpy_module, library = generated
    header = tree.files["c/h8_robot.h"]
    assert "int h8_log_norm(const h8_real x[2], h8_real y[2]);" in header
    doc = header[header.index("/* h8_log_norm:"):header.index("int h8_log_norm(")]
    assert "fails with H8_E_NONFINITE, H8_E_BAD_ARGUMENT." in doc      # from failures()
    assert "1 calls" in doc                                            # from operations()
    rng = np.random.default_rng(3)
    x = rng.uniform(-3, 3, (200, 2))
    x[:5] = 0.0                                                 # log(0): BAD_ARGUMENT
    y, status = numpy_module.log_norm(x)
    c_status, out = library.log_norm(x)
    assert np.all((status == 0) == (c_status == 0))
    assert np.all(status[:5] == numpy_module.BAD_ARGUMENT) and np.all(np.isnan(y[:5]))
    assert np.all(c_status[:5] == library.status["H8_E_BAD_ARGUMENT"])
    good = status == 0
    assert good.sum() == 195
    expected = np.array([evaluate(log_program(), x=row)["y"] for row in x[good]])
    np.testing.assert_allclose(y[good], expected, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(out["y"][good], expected, rtol=1e-14, atol=1e-14)
    # the one-configuration path (Python floats) prints the step through scalar_lines
    assert "_log_norm_one" in tree.files["python/kinematics.py"]
    one, one_status = numpy_module.log_norm(x[7])
    assert one_status == 0
    np.testing.assert_allclose(one, expected[2], rtol=1e-14)
    assert numpy_module.log_norm(np.zeros(2))[1] == numpy_module.BAD_ARGUMENT
