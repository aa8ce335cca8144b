"""Programs for identification and for dynamics with run-time parameters.

- ``serial_regressor(theta, dtheta, ddtheta, base_acc) -> Y (5, P)`` and
  ``regressor(q, dq, ddq) -> Y (8, P8)``: the inverse dynamics is Y beta, beta the base
  parameters of :mod:`hybrid8.base_parameters` (the kept columns of the standard regressor
  of :mod:`hybrid8.regressor`);
- the dynamics functions with beta as an input instead of the robot file's masses, so that an
  identified unit needs no regeneration: ``serial_rnea_beta``, ``serial_gravity_beta``,
  ``serial_mass_matrix_beta``, ``serial_forward_dynamics_beta`` and ``inverse_dynamics_beta``
  (C ``id_beta``), ``gravity_beta``, ``mass_matrix_beta``, ``forward_dynamics_beta``.

The variants run the algorithms written in the standard parameters (Newton-Euler,
:mod:`hybrid8.rnea_standard`; composite rigid bodies, :mod:`hybrid8.crba`; the lumped parallel
model with symbolic masses) on the standard parameters pi' that equal beta at the kept
parameters and 0 elsewhere: Y pi' = Y_b beta = Y pi at every state, so pi' has the same
inverse dynamics, and therefore the same mass matrix, as the robot's pi (pi' need not be
physical; M(pi') = M(pi) is). No tool wrench in these variants.
"""
from __future__ import annotations

import sympy as sp

from .arm_control import inertia_scale
from .base_parameters import base_parameters, standard_regressor_steps
from .builder import Builder
from .cholesky import cholesky_solve
from .crba import crba_steps
from .dynamics import hybrid_id_steps
from .hybrid_control import _pivot_scale, hybrid_mass_matrix_steps
from .lagrange import _mode, lumped_model, motion_steps
from .program import Array, Constant, Program
from .rnea import ArmDynamics
from .rnea_standard import rnea_standard_steps
from .robot import Robot
from .serial import JOINTS

__all__ = ["identification_programs", "beta_programs"]


def _beta(robot: Robot, whole: bool) -> Array:
    bp = base_parameters(robot, whole)
    which = "whole robot's" if whole else "arm's"
    return Array("beta", (bp.count,), f"the {which} base parameters, SI units, in the order "
                 f"{', '.join(bp.names)}")


def _parametric(robot: Robot, whole: bool, beta_symbols) -> list:
    """(S,) standard parameters equal to ``beta_symbols`` at the kept ones, 0 elsewhere."""
    bp = base_parameters(robot, whole)
    values = [sp.S.Zero] * len(bp.standard)
    for index, symbol in zip(bp.kept, beta_symbols):
        values[index] = symbol
    return values


def _arrays(whole: bool):
    if whole:
        return [Array("q", (8,), "actuated joints phi1..phi3, theta1..theta5, rad"),
                Array("dq", (8,), "joint rates, rad/s"),
                Array("ddq", (8,), "joint accelerations, rad/s^2")]
    return [Array("theta", (5,), "joint angles theta1..theta5, rad"),
            Array("dtheta", (5,), "joint rates, rad/s"),
            Array("ddtheta", (5,), "joint accelerations, rad/s^2"),
            Array("base_acc", (3,), "platform (arm base) linear acceleration, base axes, m/s^2")]


def regressor_program(robot: Robot, whole: bool) -> Program:
    bp = base_parameters(robot, whole)
    rows = 8 if whole else JOINTS
    what = ("the hybrid robot's actuator torques Q1..Q3, tau1..tau5" if whole
            else "the arm's joint torques on the translating platform")
    program = Program(
        "regressor" if whole else "serial_regressor",
        f"Regressor of {what} in the base parameters: inverse dynamics = Y beta, beta in the "
        f"order {', '.join(bp.names)} (gravity of the robot file folded in)",
        _arrays(whole), [Array("Y", (rows, bp.count), "regressor, row-major (rows: torques; "
                               "columns: base parameters), SI units")])
    inputs, steps, Y = standard_regressor_steps(robot, whole)
    program.steps.extend(steps)
    Builder(program.steps).output("Y", [Y[r, c] for r in range(rows) for c in bp.kept])
    program.constants.append(Constant(
        "base_parameters" if whole else "serial_base_parameters",
        f"The {'whole robot' if whole else 'arm'}'s base parameters (the regressor's columns; "
        "kg, kg m, kg m^2; the defaults of the *_beta functions' beta)",
        tuple(bp.names), tuple(float(v) for v in bp.values)))
    return program


def _arm(robot: Robot, beta_symbols) -> ArmDynamics:
    """The arm with the standard parameters pi' of the arm's base parameters (module doc)."""
    return ArmDynamics.from_standard(robot, _parametric(robot, False, beta_symbols))


def _hybrid(robot: Robot, beta_symbols):
    """(arm model, (m_p, m_a, m_b)) of the whole robot's pi' (module docstring)."""
    values = _parametric(robot, True, beta_symbols)
    return ArmDynamics.from_standard(robot, values[:10 * JOINTS]), values[10 * JOINTS:]


def serial_rnea_beta_program(robot: Robot) -> Program:
    theta, dtheta, ddtheta, base_acc = _arrays(False)
    beta = _beta(robot, False)
    program = Program(
        "serial_rnea_beta", "Inverse dynamics of the arm on the translating platform with the "
        "base parameters beta given at run time (Newton-Euler in the standard parameters; "
        "equals serial_regressor times beta)", [theta, dtheta, ddtheta, base_acc, beta],
        [Array("tau", (5,), "joint torques, N m")])
    build = Builder(program.steps)
    tau, _ = rnea_standard_steps(_arm(robot, beta.symbols()), theta.symbols(), dtheta.symbols(),
                                 ddtheta.symbols(), base_acc.symbols(), build)
    build.output("tau", tau)
    return program


def serial_gravity_beta_program(robot: Robot) -> Program:
    theta, beta = _arrays(False)[0], _beta(robot, False)
    program = Program(
        "serial_gravity_beta", "Gravity torques of the arm with the base parameters beta given "
        "at run time", [theta, beta], [Array("g", (5,), "joint torques, N m")])
    build = Builder(program.steps)
    zero = [sp.S.Zero] * JOINTS
    tau, _ = rnea_standard_steps(_arm(robot, beta.symbols()), theta.symbols(), zero, zero,
                                 [0, 0, 0], build)
    build.output("g", tau)
    return program


def serial_mass_matrix_beta_program(robot: Robot) -> Program:
    theta, beta = _arrays(False)[0], _beta(robot, False)
    program = Program(
        "serial_mass_matrix_beta", "Mass matrix of the arm with the base parameters beta given "
        "at run time", [theta, beta], [Array("M", (5, 5), "mass matrix, kg m^2 (row-major)")])
    build = Builder(program.steps)
    build.output("M", list(crba_steps(_arm(robot, beta.symbols()), theta.symbols(), build).M))
    return program


def serial_forward_dynamics_beta_program(robot: Robot) -> Program:
    theta, dtheta, _, base_acc = _arrays(False)
    beta = _beta(robot, False)
    tau = Array("tau", (5,), "joint torques, N m")
    program = Program(
        "serial_forward_dynamics_beta", "Forward dynamics of the arm on the translating "
        "platform with the base parameters beta given at run time (Cholesky solve; SINGULAR "
        "if the mass matrix of beta is not positive definite)",
        [theta, dtheta, tau, base_acc, beta], [Array("ddtheta", (5,), "joint accelerations, "
                                                      "rad/s^2")])
    build = Builder(program.steps)
    trig = build.with_prefix("fd_").cos_sin("theta", theta.symbols())
    model = _arm(robot, beta.symbols())
    M = crba_steps(model, theta.symbols(), build, trig=trig).M
    h, _ = rnea_standard_steps(model, theta.symbols(), dtheta.symbols(), [sp.S.Zero] * JOINTS,
                               base_acc.symbols(), build, trig=trig)
    rhs = [t - hi for t, hi in zip(tau.symbols(), h)]
    build.output("ddtheta", cholesky_solve(build, M, rhs, sp.sqrt(inertia_scale(robot))))
    return program


def inverse_dynamics_beta_program(robot: Robot) -> Program:
    q, dq, ddq = _arrays(True)
    beta = _beta(robot, True)
    program = Program(
        "inverse_dynamics_beta", "Inverse dynamics of the hybrid robot with the base "
        "parameters beta given at run time (equals regressor times beta)", [q, dq, ddq, beta],
        [Array("tau", (8,), "actuator torques Q1..Q3, tau1..tau5, N m")], c_name="id_beta")
    build = Builder(program.steps)
    arm, masses = _hybrid(robot, beta.symbols())
    tau, _ = hybrid_id_steps(robot, q.symbols(), dq.symbols(), ddq.symbols(), None, build,
                             arm_model=arm, masses=masses)
    build.output("tau", tau)
    return program


def gravity_beta_program(robot: Robot) -> Program:
    q, beta = _arrays(True)[0], _beta(robot, True)
    program = Program(
        "gravity_beta", "Gravity torques of the hybrid robot with the base parameters beta "
        "given at run time", [q, beta],
        [Array("g", (8,), "actuator torques Q1..Q3, tau1..tau5, N m")])
    build = Builder(program.steps)
    zero = [sp.S.Zero] * 8
    arm, masses = _hybrid(robot, beta.symbols())
    tau, _ = hybrid_id_steps(robot, q.symbols(), zero, zero, None, build, arm_model=arm,
                             masses=masses)
    build.output("g", tau)
    return program


def mass_matrix_beta_program(robot: Robot) -> Program:
    q, beta = _arrays(True)[0], _beta(robot, True)
    program = Program(
        "mass_matrix_beta", "Mass matrix of the hybrid robot in actuator coordinates with the "
        "base parameters beta given at run time; SINGULAR at a direct singularity of the "
        "parallel robot", [q, beta], [Array("M", (8, 8), "mass matrix, kg m^2 (row-major)")])
    qs = q.symbols()
    build = Builder(program.steps)
    motion = motion_steps(lumped_model(robot), _mode(robot), qs[:3], [0, 0, 0], None, build,
                          accelerations=False)
    arm, masses = _hybrid(robot, beta.symbols())
    build.output("M", list(hybrid_mass_matrix_steps(robot, motion, qs[3:], build,
                                                    arm_model=arm, masses=masses)))
    return program


def forward_dynamics_beta_program(robot: Robot) -> Program:
    q, dq, _ = _arrays(True)
    beta = _beta(robot, True)
    tau = Array("tau", (8,), "actuator torques Q1..Q3, tau1..tau5, N m")
    program = Program(
        "forward_dynamics_beta", "Forward dynamics of the hybrid robot with the base "
        "parameters beta given at run time (Cholesky solve; SINGULAR at a direct singularity "
        "or where the mass matrix of beta is not positive definite)", [q, dq, tau, beta],
        [Array("ddq", (8,), "joint accelerations, rad/s^2")])
    qs = q.symbols()
    build = Builder(program.steps)
    trig = build.with_prefix("fd_").cos_sin("theta", qs[3:])
    arm, masses = _hybrid(robot, beta.symbols())
    h, motion = hybrid_id_steps(robot, qs, dq.symbols(), [sp.S.Zero] * 8, None, build,
                                trig=trig, arm_model=arm, masses=masses)
    M = hybrid_mass_matrix_steps(robot, motion, qs[3:], build, trig=trig, arm_model=arm,
                                 masses=masses)
    rhs = [t - hi for t, hi in zip(tau.symbols(), h)]
    build.output("ddq", cholesky_solve(build, M, rhs, _pivot_scale(robot)))
    return program


def identification_programs(robot: Robot) -> list[Program]:
    """(2,) programs: serial_regressor and regressor (C and NumPy)."""
    return [regressor_program(robot, False), regressor_program(robot, True)]


def beta_programs(robot: Robot) -> list[Program]:
    """(8,) the ``*_beta`` variants (C only: firmware's run-time parameters; their own program
    group, derived beside the others)."""
    variants = [serial_rnea_beta_program(robot), serial_gravity_beta_program(robot),
                serial_mass_matrix_beta_program(robot), serial_forward_dynamics_beta_program(robot),
                inverse_dynamics_beta_program(robot), gravity_beta_program(robot),
                mass_matrix_beta_program(robot), forward_dynamics_beta_program(robot)]
    for program in variants:
        program.numpy = False
        program.check_outputs = True    # huge parameters fail OVERFLOW, never an infinite torque
    return variants
