"""The base (identifiable) parameters of the arm and of the whole robot: which combinations of
the standard inertial parameters (:mod:`hybrid8.regressor`) the torques determine.

A column of the standard regressor that is a linear combination of others, at every state,
cannot be told apart: its parameter is grouped into them. The grouping is found numerically
(Gautier 1990, "Numerical calculation of the base inertial parameters of robots"): the
standard regressor is evaluated at ``STATES`` seeded random states (joint angles over the
joint ranges, rates, accelerations and, for the arm, platform accelerations) in 40-digit
arithmetic (mpmath: the same digits on every machine, so the generated code does not depend on
the CPU), the columns are scaled to unit norm and scanned in :func:`scan_order`; a column is
kept when the part of it outside the span of the columns kept before it has a norm above
``TOLERANCE`` (1e-20; independent columns measure above 1e-4, dependent ones below 1e-35 on the
robots of the tests). Each dropped column d is Y_b k_d; the base parameters are

    beta = pi_b + K pi_d,

pi_b the kept standard parameters, pi_d the dropped ones, K the (b, d) coefficients. K is
solved at 40 digits and each entry is recovered as a rational with a denominator below 1e15;
the rationals are accepted only if Y_b K = Y_d holds to 1e-30 at fresh states (else K keeps
20 significant digits). The scan order keeps, as in SYMORO's rules, the XX, XY, XZ, YZ, ZZ,
mx, my of every link and groups YY, mz and m into them where they are dependent; the
platform mass m_p is kept before the arm's masses, which move with it.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from fractions import Fraction

import mpmath
import numpy as np
import sympy as sp
from sympy.printing.pycode import MpmathPrinter

from .builder import Builder
from .program import TOLERANCES, CosSin, Let, Normalize, Output, Require, Sqrt
from .regressor import (LINK_PARAMETERS, arm_regressor_steps, hybrid_regressor_steps,
                        standard_parameter_names, standard_parameter_values)
from .rnea import ArmDynamics
from .robot import Robot, RobotFileError

__all__ = ["BaseParameters", "base_parameters", "scan_order", "standard_regressor_steps",
           "STATES", "SELECTION_TOLERANCE", "RATIONAL_CHECK"]

STATES = 12
SELECTION_TOLERANCE = 1e-8
DIGITS_TOLERANCE = mpmath.mpf("1e-25")
#: the check of a combination that is not a rational of small denominator (the 40-digit least
#: squares of an ill-conditioned regressor lose digits with its condition number squared)
FLOAT_CHECK = mpmath.mpf("1e-20")
RATIONAL_CHECK = mpmath.mpf("1e-30")
#: a state is regular where every required divisor exceeds this fraction of its scale, and
#: a square root's argument is not below -SQRT_MARGIN times its scale
REGULAR_MARGIN = mpmath.mpf("1e-11")
SQRT_MARGIN = mpmath.mpf("1e-30")
_DIGITS = 40
FALLBACK_DIGITS = 100


@dataclass(frozen=True)
class BaseParameters:
    """The base parameters of one robot's arm (``whole`` False) or whole robot.

    names: (P,) base parameter names (the kept standard name, ``R`` appended where others are
    grouped into it); kept: (P,) indices of the kept standard parameters; standard: (S,) the
    standard names; grouping: (P, S) exact coefficients, beta = grouping . pi; values: (P,)
    the robot file's beta, exact; formulas: (P,) ``name = ...`` in the standard names."""
    whole: bool
    names: tuple
    kept: tuple
    standard: tuple
    grouping: tuple
    values: tuple
    formulas: tuple

    @property
    def count(self) -> int:
        return len(self.names)


def scan_order(whole: bool) -> list[int]:
    """Indices of the standard parameters in the order they are tried (module docstring)."""
    names = standard_parameter_names(whole)
    first = [i for i, n in enumerate(names) if n in ("m_p", "m_a", "m_b")]
    late = ("YY", "mz", "m")
    arm = [i for i, n in enumerate(names) if "_" in n and n.rsplit("_", 1)[0] in LINK_PARAMETERS]
    keep = [i for i in arm if names[i].rsplit("_", 1)[0] not in late]
    grouped = sorted((i for i in arm if names[i].rsplit("_", 1)[0] in late),
                     key=lambda i: (late.index(names[i].rsplit("_", 1)[0]), i))
    return first + keep + grouped


class _Printer(MpmathPrinter):
    def _print_Symbol(self, expr):
        return expr.name


class _Irregular(ArithmeticError):
    """A state where a checked square root or a required divisor fails (with a margin)."""


def _check_sqrt(arg, scale):
    if arg < -SQRT_MARGIN * scale:
        raise _Irregular
    return mpmath.sqrt(max(arg, 0))


_MARGIN = [REGULAR_MARGIN]          # the margin in force (lowered for ill-conditioned robots)


def _check_divisor(value, scale):
    if not abs(value) > _MARGIN[0] * scale:
        raise _Irregular


def _compile(steps, inputs, outputs):
    """A Python function of the input symbols' values returning the flat outputs, evaluating
    the Let / CosSin / Sqrt / Normalize steps in mpmath; a Sqrt below its tolerance or a
    Require within REGULAR_MARGIN of zero raises :class:`_Irregular` (the state is not used)."""
    printer = _Printer({"fully_qualified_modules": True})
    lines = [f"def run({', '.join(s.name for s in inputs)}):"]
    for step in steps:
        if isinstance(step, Let):
            lines.append(f"    {step.symbol.name} = {printer.doprint(step.expr)}")
        elif isinstance(step, CosSin):
            for angle, c, s in zip(step.angles, step.cos, step.sin):
                a = printer.doprint(angle)
                lines.append(f"    {c.name} = mpmath.cos({a}); {s.name} = mpmath.sin({a})")
        elif isinstance(step, Sqrt):
            lines.append(f"    {step.symbol.name} = check_sqrt({printer.doprint(step.arg)}, "
                         f"{printer.doprint(step.scale)})")
        elif isinstance(step, Require):
            lines.append(f"    check_divisor({printer.doprint(step.expr)}, "
                         f"{printer.doprint(step.scale)})")
        elif isinstance(step, Normalize):
            x, y = printer.doprint(step.x), printer.doprint(step.y)
            lines.append(f"    _n = mpmath.hypot({x}, {y}); {step.cos.name} = ({x}) / _n; "
                         f"{step.sin.name} = ({y}) / _n")
    lines.append(f"    return [{', '.join(printer.doprint(e) for e in outputs)}]")
    namespace = {"mpmath": mpmath, "check_sqrt": _check_sqrt, "check_divisor": _check_divisor}
    namespace.update((name, mpmath.mpf(t.double)) for name, t in TOLERANCES.items())
    exec("\n".join(lines), namespace)
    return namespace["run"]


@functools.lru_cache(maxsize=16)
def standard_regressor_steps(robot: Robot, whole: bool):
    """(inputs, steps, Y): the steps of the standard regressor of the arm (``whole`` False:
    inputs theta, dtheta, ddtheta, base_acc) or of the whole robot (q, dq, ddq), on the symbols
    of those input arrays, and Y (5, 50) or (8, 53) of their expressions (derived once per
    robot for the base-parameter analysis and the generated programs)."""
    build = Builder([])
    if whole:
        inputs = [sp.Symbol(f"{n}_{k}", real=True) for n in ("q", "dq", "ddq") for k in range(8)]
        Y, _ = hybrid_regressor_steps(robot, inputs[:8], inputs[8:16], inputs[16:], build)
    else:
        inputs = [sp.Symbol(f"{n}_{k}", real=True)
                  for n, size in (("theta", 5), ("dtheta", 5), ("ddtheta", 5), ("base_acc", 3))
                  for k in range(size)]
        Y, _ = arm_regressor_steps(ArmDynamics(robot), inputs[:5], inputs[5:10], inputs[10:15],
                                   inputs[15:], build)
    return tuple(inputs), tuple(build.steps), Y


def _regressor_function(robot: Robot, whole: bool):
    """(run, shape): the standard regressor as a compiled mpmath function of the inputs."""
    inputs, steps, Y = standard_regressor_steps(robot, whole)
    return _compile(steps, inputs, list(Y)), Y.shape


def _states(robot: Robot, whole: bool, count: int, seed: int, run):
    """(count,) input lists: arm angles uniform inside the joint ranges, rates and
    accelerations uniform, and for the whole robot actuator angles from the parallel inverse
    kinematics of uniform platform positions (a box of half-width a + b: the legs' reach);
    states where ``run`` meets a singular or unreachable configuration (within REGULAR_MARGIN
    of a singularity) are drawn again. Identifiability is a property of the regressor's
    functions, which are analytic: any regular states serve, inside the actuators' limits or
    not."""
    import random
    generator = random.Random(seed)
    limits = robot.joint_limits_deg
    reach = robot.parallel.a + robot.parallel.b
    inverse = _parallel_inverse(robot) if whole else None
    centres = _equal_angles(robot) if whole else []

    def uniform(lo, hi):
        return mpmath.mpf(generator.uniform(lo, hi))
    for margin in (REGULAR_MARGIN, mpmath.mpf("1e-14"), mpmath.mpf(0)):
        _MARGIN[0] = margin
        try:
            return _draw_states(robot, whole, count, run, generator, limits, reach, inverse,
                                centres, uniform)
        except RobotFileError:
            continue
        finally:
            _MARGIN[0] = REGULAR_MARGIN
    raise RobotFileError(f"robot file {robot.source}: the parallel robot assembles at too few "
                         "platform positions to choose its base parameters")


def _draw_states(robot, whole, count, run, generator, limits, reach, inverse, centres, uniform):
    """(count,) regular states (see :func:`_states`) or RobotFileError."""
    out = []
    for _ in range(2000 * count):
        theta = [mpmath.radians(uniform(*limits[3 + k])) for k in range(5)]
        try:
            if whole:
                if centres and generator.random() < 0.5:      # near equal actuator angles
                    centre = centres[generator.randrange(len(centres))]
                    spread = (0.3, 0.1, 0.03, 0.01, 0.003)[generator.randrange(5)]
                    phi = [mpmath.mpf(centre + generator.uniform(-spread, spread))
                           for _ in range(3)]
                else:                                         # the IK of a platform position
                    phi = inverse(*[uniform(-reach, reach) for _ in range(3)])[:3]
                state = list(phi) + theta + [uniform(-1, 1) for _ in range(16)]
            else:
                state = theta + [uniform(-2, 2) for _ in range(10)] + \
                    [uniform(-5, 5) for _ in range(3)]
            run(*state)
        except (_Irregular, ZeroDivisionError):
            continue
        out.append(state)
        if len(out) == count:
            return out
    raise RobotFileError(f"robot file {robot.source}: the parallel robot assembles at too few "
                         "platform positions to choose its base parameters")


def _equal_angles(robot: Robot) -> list[float]:
    """Equal actuator angles (rad) at which the platform assembles with room to spare: the rod
    spheres' centres then lie on a circle of radius |r - h + a cos phi| (derive/robot.py's
    assembly check), and they meet where it is below b; the ones with the most room first."""
    p = robot.parallel
    grid = [-math.pi + 2 * math.pi * k / 720 for k in range(720)]
    room = [(abs(p.r - p.h + p.a * math.cos(phi)) / p.b, phi) for phi in grid]
    return [phi for ratio, phi in sorted(room) if ratio < 1 - 1e-9][:40]


def _parallel_inverse(robot: Robot):
    """The parallel robot's inverse kinematics (its generated program) as an mpmath function
    of the platform position: the actuator angles of every leg-branch combination, (24,)."""
    from .kinematics import parallel_ik_program, parallel_of
    program = parallel_ik_program(parallel_of(robot))
    inputs = program.inputs[0].symbols()
    outputs = [step.expr for step in program.steps if isinstance(step, Output)]
    return _compile([s for s in program.steps if not isinstance(s, Output)], inputs, outputs)


def _stack(run, shape, states):
    rows = []
    for state in states:
        flat = run(*state)
        rows += [flat[r * shape[1]:(r + 1) * shape[1]] for r in range(shape[0])]
    return mpmath.matrix(rows)


def _to_rational(value, denominator: int = 10 ** 15) -> sp.Rational:
    """The rational of denominator at most ``denominator`` nearest to ``value`` (mpf or
    float)."""
    sign, mantissa, exponent, _ = mpmath.mpf(value)._mpf_
    mantissa = -mantissa if sign else mantissa
    fraction = (Fraction(mantissa * 2 ** exponent) if exponent >= 0
                else Fraction(mantissa, 2 ** -exponent)).limit_denominator(denominator)
    return sp.Rational(fraction.numerator, fraction.denominator)


def _mpf(value):
    """An exact rational or a SymPy float as an mpf of the working precision."""
    return mpmath.mpf(value.p) / value.q if value.is_Rational else mpmath.mpf(str(value))


def _verified(check, kept, d, coefficients, tolerance=None):
    """``coefficients`` if column d of ``check`` equals the kept columns combined with them
    to RATIONAL_CHECK relative, else None."""
    scale = max(abs(check[r, d]) for r in range(check.rows))
    worst = max(abs(check[r, d] - mpmath.fsum(_mpf(e) * check[r, c]
                                              for e, c in zip(coefficients, kept) if e != 0))
                for r in range(check.rows))
    return coefficients if worst <= (tolerance or RATIONAL_CHECK) * scale else None


def _grouping(Y, check, values, kept):
    """The (P, S) grouping coefficients of the columns of ``Y`` (mpmath) given the ``kept``
    ones: each other non-zero column as an exact rational combination of the kept ones when
    one is verified at the ``check`` states, else the 40-digit least-squares one, verified
    to RATIONAL_CHECK as well; None where a column is not reproduced (the kept ones are
    not independent enough for the decision)."""
    cols = Y.cols
    dropped = [c for c in range(cols) if c not in kept and np.any(values[:, c])]
    grouping = [[sp.S.Zero] * cols for _ in kept]
    for b, c in enumerate(kept):
        grouping[b][c] = sp.S.One
    guesses = np.linalg.lstsq(values[:, kept], values[:, dropped], rcond=None)[0]
    solve = None
    for j, d in enumerate(dropped):
        coefficients = _verified(check, kept, d, [_to_rational(x, 10 ** 8) for x in guesses[:, j]])
        if coefficients is None:                      # not a rational of small denominator
            if solve is None:                         # columns scaled to unit norm
                norms = [mpmath.norm(Y[:, c]) for c in kept]
                Yb = mpmath.matrix([[Y[r, c] / s for c, s in zip(kept, norms)]
                                    for r in range(Y.rows)])
                try:
                    inverse = mpmath.inverse(Yb.T * Yb)
                except ZeroDivisionError:
                    return None

                def solve(column, Yb=Yb, inverse=inverse, norms=norms):
                    scaled = inverse * (Yb.T * column)
                    return [x / s for x, s in zip(scaled, norms)]
            k = solve(Y[:, d])
            coefficients = _verified(check, kept, d, [_to_rational(x) for x in k])
            if coefficients is None:
                floats = [sp.Float(mpmath.nstr(x, 30), 30) for x in k]
                if _verified(check, kept, d, floats, FLOAT_CHECK) is None:
                    return None
                coefficients = [sp.Float(mpmath.nstr(x, 20), 20) for x in k]
        for b in range(len(kept)):
            grouping[b][d] = coefficients[b]
    return grouping


def _independent_columns_digits(Y, order) -> list[int]:
    """:func:`_independent_columns` in the working precision (mpmath), with the tolerance
    DIGITS_TOLERANCE: for regressors too ill-conditioned for the float decision."""
    norms = [mpmath.norm(Y[:, c]) for c in range(Y.cols)]
    basis, kept = [], []
    for c in order:
        if norms[c] == 0:
            continue
        v = Y[:, c] / norms[c]
        for _ in range(2):
            for u in basis:
                v = v - mpmath.fdot(u, v) * u
        residual = mpmath.norm(v)
        if residual > DIGITS_TOLERANCE:
            basis.append(v / residual)
            kept.append(c)
    return kept


def _independent_columns(Y: np.ndarray, order) -> list[int]:
    """Indices of ``Y``'s columns, in ``order``, each independent of those before it
    (module docstring; the columns scaled to unit norm)."""
    norms = np.linalg.norm(Y, axis=0)
    basis, kept = np.zeros((Y.shape[0], 0)), []
    for c in order:
        if norms[c] == 0:
            continue
        v = Y[:, c] / norms[c]
        for _ in range(2):                          # twice is enough (Giraud et al. 2005)
            v = v - basis @ (basis.T @ v)
        residual = np.linalg.norm(v)
        if residual > SELECTION_TOLERANCE:
            basis = np.column_stack([basis, v / residual])
            kept.append(c)
    return kept


@functools.lru_cache(maxsize=16)
def base_parameters(robot: Robot, whole: bool) -> BaseParameters:
    """The :class:`BaseParameters` of ``robot``'s arm (``whole`` False) or whole robot."""
    with mpmath.workdps(_DIGITS):
        run, shape = _regressor_function(robot, whole)
        Y = _stack(run, shape, _states(robot, whole, STATES, 1, run))
        check = _stack(run, shape, _states(robot, whole, 3, 2, run))
        cols = Y.cols
        values = np.array([[float(Y[r, c]) for c in range(cols)] for r in range(Y.rows)])
        kept = _independent_columns(values, scan_order(whole))
        grouping = _grouping(Y, check, values, kept)
    if grouping is None:                      # an ill-conditioned regressor: float decided wrong
        with mpmath.workdps(FALLBACK_DIGITS):  # decide and solve with more digits
            Y = _stack(run, shape, _states(robot, whole, STATES, 1, run))
            check = _stack(run, shape, _states(robot, whole, 3, 2, run))
            kept = _independent_columns_digits(Y, scan_order(whole))
            grouping = _grouping(Y, check, values, kept)
            if grouping is None:
                raise RobotFileError(f"robot file {robot.source}: the base parameters cannot be "
                                     "separated (the regressor is too close to singular at every "
                                     "state tried: legs that nearly coincide?)")
    standard = standard_parameter_names(whole)
    pi = standard_parameter_values(robot, whole)
    names, formulas, values = [], [], []
    for b, c in enumerate(kept):
        others = [d for d in range(cols) if d != c and grouping[b][d] != 0]
        name = standard[c].replace("_", "R_", 1) if others else standard[c]
        names.append(name)
        terms = " ".join(f"{'+' if grouping[b][d] > 0 else '-'} {_coefficient(abs(grouping[b][d]))}"
                         f"{standard[d]}" for d in others)
        formulas.append(f"{name} = {standard[c]}" + (f" {terms}" if terms else ""))
        values.append(sum((grouping[b][d] * pi[d] for d in range(cols)), sp.S.Zero))
    return BaseParameters(whole, tuple(names), tuple(kept), tuple(standard),
                          tuple(tuple(row) for row in grouping), tuple(values), tuple(formulas))


def _coefficient(value) -> str:
    return "" if value == 1 else f"{value} "
