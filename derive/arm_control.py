"""Dynamics of the arm on its translating platform for control and simulation: the mass
matrix, gravity, nonlinear effects, the Coriolis matrix and forward dynamics (NumPy names
``serial_mass_matrix`` ...; C adds the prefix).

With theta the arm's joints and a the platform (arm base) acceleration,

    serial_rnea(theta, dtheta, ddtheta, a) = M(theta) ddtheta + h(theta, dtheta, a),

M from the composite-rigid-body algorithm (:mod:`hybrid8.crba`), h = serial_rnea with
ddtheta = 0 (``serial_nle``), g = serial_rnea(theta, 0, 0, 0) (``serial_gravity``, the torques
that hold the arm still on a still platform). The Coriolis matrix is the one of Christoffel
symbols of the first kind: the velocity terms c(theta, dtheta) = h(theta, dtheta, g) (the base
acceleration equal to gravity cancels it) are a quadratic form dtheta^T Gamma_i dtheta with
Gamma_i symmetric, so C_ij = sum_k Gamma_ijk dtheta_k = 1/2 dc_i/d(dtheta_j): C dtheta = c and
dM/dt - 2 C is skew-symmetric. The derivative is taken by forward mode over the Newton-Euler
steps (:mod:`hybrid8.tangent`). Forward dynamics solves M ddtheta = tau - h by a generated
Cholesky solve (:mod:`hybrid8.cholesky`): the 5x5 M has no useful closed-form inverse.
"""
from __future__ import annotations

import sympy as sp

from .builder import Builder
from .cholesky import cholesky_solve
from .crba import crba_steps
from .program import Array, Program
from .rnea import TOOL_WRENCH, ArmDynamics, rnea_steps
from .robot import Robot
from .serial import JOINTS
from .tangent import tangent

__all__ = ["arm_control_programs", "inertia_scale"]


def _theta(doc="joint angles theta1..theta5, rad"):
    return Array("theta", (5,), doc)


def _dtheta():
    return Array("dtheta", (5,), "joint rates, rad/s")


def _base_acc():
    return Array("base_acc", (3,), "platform (arm base) linear acceleration, base axes, m/s^2")


def inertia_scale(robot: Robot) -> sp.Rational:
    """A folded size of the arm's mass-matrix entries, kg m^2: sum of the link masses times
    the square of the arm's reach plus the traces of the link inertias (the scale of the
    Cholesky pivots' squares)."""
    from .kinematics import exact
    s = robot.serial
    reach = exact(s.L1) + exact(s.L2) + exact(s.L3)
    total = sum((exact(link.mass) for link in s.links), sp.S.Zero)
    trace = sum((sum(exact(x) for x in link.inertia[:3]) for link in s.links), sp.S.Zero)
    return total * reach ** 2 + trace


def serial_mass_matrix_program(robot: Robot) -> Program:
    theta = _theta()
    program = Program(
        "serial_mass_matrix", "Joint-space mass matrix of the arm (composite-rigid-body "
        "algorithm): the arm's kinetic energy on a still platform is 1/2 dtheta^T M dtheta",
        [theta], [Array("M", (5, 5), "mass matrix, kg m^2 (symmetric, row-major)")])
    build = Builder(program.steps)
    mass = crba_steps(ArmDynamics(robot), theta.symbols(), build)
    build.output("M", list(mass.M))
    return program


def serial_gravity_program(robot: Robot) -> Program:
    theta = _theta()
    program = Program(
        "serial_gravity", "Gravity torques of the arm: the joint torques that hold it still on "
        "a still platform (the robot file's gravity)", [theta],
        [Array("g", (5,), "joint torques, N m")])
    build = Builder(program.steps)
    zero = [sp.S.Zero] * JOINTS
    tau, _ = rnea_steps(ArmDynamics(robot), theta.symbols(), zero, zero, [0, 0, 0], None, build)
    build.output("g", tau)
    return program


def serial_nle_program(robot: Robot) -> Program:
    theta, dtheta, base_acc = _theta(), _dtheta(), _base_acc()
    program = Program(
        "serial_nle", "Nonlinear effects of the arm: serial_rnea with zero joint "
        "accelerations (Coriolis, centrifugal, gravity and the platform's acceleration), so "
        "that serial_rnea = M ddtheta + h", [theta, dtheta, base_acc],
        [Array("h", (5,), "joint torques, N m")])
    build = Builder(program.steps)
    tau, _ = rnea_steps(ArmDynamics(robot), theta.symbols(), dtheta.symbols(),
                        [sp.S.Zero] * JOINTS, base_acc.symbols(), None, build)
    build.output("h", tau)
    return program


def coriolis_steps(model: ArmDynamics, theta, dtheta, build: Builder, prefix: str = "co_"):
    """Append the steps of the Coriolis matrix (module docstring); return (5, 5) entries."""
    start = len(build.steps)
    tau, _ = rnea_steps(model, theta, dtheta, [sp.S.Zero] * JOINTS, list(model.gravity), None,
                        build, prefix=prefix)
    source = build.steps[start:]
    C = [[None] * JOINTS for _ in range(JOINTS)]
    for j in range(JOINTS):
        known = tangent(build, source, {dtheta[j]: sp.S.One}, prefix=f"{prefix}d{j + 1}_")
        for i in range(JOINTS):
            free = sp.sympify(tau[i]).free_symbols & set(known)
            value = sum((sp.diff(tau[i], x) * known[x] for x in sorted(free, key=str)),
                        sp.S.Zero)
            C[i][j] = sp.expand(value / 2)
    return C


def serial_coriolis_matrix_program(robot: Robot) -> Program:
    theta, dtheta = _theta(), _dtheta()
    program = Program(
        "serial_coriolis_matrix", "Coriolis matrix of the arm from Christoffel symbols of the "
        "first kind: C dtheta is the velocity part of serial_nle and dM/dt - 2 C is "
        "skew-symmetric", [theta, dtheta],
        [Array("C", (5, 5), "Coriolis matrix, kg m^2/s (row-major)")])
    build = Builder(program.steps)
    C = coriolis_steps(ArmDynamics(robot), theta.symbols(), dtheta.symbols(), build)
    build.output("C", [C[i][j] for i in range(JOINTS) for j in range(JOINTS)])
    return program


def serial_forward_dynamics_program(robot: Robot) -> Program:
    theta, dtheta, base_acc = _theta(), _dtheta(), _base_acc()
    tau = Array("tau", (5,), "joint torques, N m")
    program = Program(
        "serial_forward_dynamics", "Forward dynamics of the arm on the translating platform: "
        "the joint accelerations under joint torques tau, M ddtheta = tau - h (Cholesky solve "
        "of the mass matrix; SINGULAR if M is not positive definite)",
        [theta, dtheta, tau, base_acc, TOOL_WRENCH],
        [Array("ddtheta", (5,), "joint accelerations, rad/s^2")])
    model = ArmDynamics(robot)
    build = Builder(program.steps)
    cos, sin = build.with_prefix("fd_").cos_sin("theta", theta.symbols())
    mass = crba_steps(model, theta.symbols(), build, trig=(cos, sin))
    h, _ = rnea_steps(model, theta.symbols(), dtheta.symbols(), [sp.S.Zero] * JOINTS,
                      base_acc.symbols(), TOOL_WRENCH.symbols(), build, trig=(cos, sin))
    rhs = [t - hi for t, hi in zip(tau.symbols(), h)]
    ddtheta = cholesky_solve(build, mass.M, rhs, sp.sqrt(inertia_scale(robot)))
    build.output("ddtheta", ddtheta)
    return program


def arm_control_programs(robot: Robot) -> list[Program]:
    """(5,) programs: serial_mass_matrix, serial_gravity, serial_nle, serial_coriolis_matrix,
    serial_forward_dynamics."""
    return [serial_mass_matrix_program(robot), serial_gravity_program(robot),
            serial_nle_program(robot), serial_coriolis_matrix_program(robot),
            serial_forward_dynamics_program(robot)]
