"""Dynamics of the whole hybrid robot in actuator coordinates q = (phi1..3, theta1..5) for
control and simulation: mass matrix, gravity, nonlinear effects and forward dynamics.

The closed chain is reduced through the parallel robot's velocity Jacobian, derived, not
inverted numerically: dp = J dphi with J = -(dGamma/dp)^-1 diag(dGamma_i/dphi_i)
= -adj(dGamma/dp) diag(dGamma_i/dphi_i) / det(dGamma/dp) (:func:`hybrid8.lagrange.motion_steps`;
the one division is guarded: a direct singularity fails ``SINGULAR``). The lumped parallel
model's kinetic energy is a constant quadratic form in (dphi, dp) with blocks K_φφ, K_φp, K_pp
(:class:`hybrid8.lagrange.LumpedModel`); the arm's, in (dp, dtheta), has the blocks m I, M_pθ,
M (:mod:`hybrid8.crba`). With dp = J dphi the robot's kinetic energy is 1/2 dq^T M8 dq,

    M8 = [[K_φφ + K_φp J + J^T K_φp^T + J^T (K_pp + m I) J,  J^T M_pθ],
          [M_pθ^T J,                                          M      ]].

Gravity and nonlinear effects are the inverse dynamics with zero rates and accelerations, or
zero accelerations (:func:`hybrid8.dynamics.hybrid_id_steps`, Newton-Euler and Lagrange with
multipliers): a second derivation, so that id = M8 ddq + h checks the mass matrix against the
equations of motion. Forward dynamics solves M8 ddq = tau - h by a generated Cholesky solve.
"""
from __future__ import annotations

import sympy as sp

from .arm_control import inertia_scale
from .builder import Builder
from .cholesky import cholesky_solve
from .crba import crba_steps, symmetric_matrix
from .dynamics import hybrid_id_steps
from .kinematics import exact
from .lagrange import LEGS, _mode, lumped_model, motion_steps
from .program import Array, Program
from .rnea import TOOL_WRENCH, ArmDynamics
from .robot import Robot

__all__ = ["hybrid_control_programs", "hybrid_mass_matrix_steps", "kinetic_blocks"]


def kinetic_blocks(robot: Robot, masses=None) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """(K_φφ, K_φp, K_pp), each (3, 3), of the lumped parallel model's kinetic energy
    1/2 [dphi; dp]^T K [dphi; dp]: exact numbers, or for ``masses`` (m_p, m_a, m_b
    expressions) linear in them; raises if the energy depends on the configuration."""
    if masses is None:
        model = lumped_model(robot)
        K = sp.hessian(model.kinetic, model.dq)
    else:
        from .regressor import symbolic_mass_model
        model = symbolic_mass_model(robot)
        K = sp.hessian(model.kinetic, model.dq).xreplace(
            dict(zip((model.m_p, model.m_a, model.m_b), masses)))
    if any(sp.sympify(k).free_symbols & set(model.q + model.dq) for k in K):
        raise ValueError("the lumped model's mass matrix depends on the configuration")
    return K[:3, :3], K[:3, 3:], K[3:, 3:]


def hybrid_mass_matrix_steps(robot: Robot, motion, theta, build: Builder, trig=None,
                             arm_model: ArmDynamics | None = None, masses=None):
    """Append the steps of M8 (module docstring) for the platform ``motion`` (from
    :func:`hybrid8.lagrange.motion_steps` at the actuator angles) and the arm angles ``theta``;
    return M8 as an (8, 8) matrix of expressions. ``arm_model`` and ``masses`` (m_p, m_a, m_b):
    other inertial data than the robot file's (e.g. run-time parameters)."""
    emit = build.with_prefix("mm_")
    arm = crba_steps(arm_model or ArmDynamics(robot), theta, build, trig=trig)
    J = emit.matrix("J", sp.Matrix(3, LEGS, lambda k, i: -motion.adj[k, i] * motion.jphi[i]
                                   * motion.inv))
    K_aa, K_ap, K_pp = kinetic_blocks(robot, masses)
    Kp = K_pp + arm.total_mass * sp.eye(3)
    KpJ = emit.matrix("KpJ", Kp * J)
    top = K_aa + K_ap * J + J.T * K_ap.T + J.T * KpJ
    M_aa = symmetric_matrix(emit, "Mphi", top)
    M_at = emit.matrix("Mphitheta", J.T * arm.coupling)
    return sp.Matrix(sp.BlockMatrix([[M_aa, M_at], [M_at.T, arm.M]]))


def _pivot_scale(robot: Robot):
    """The size of sqrt of a diagonal entry of M8 (kg^(1/2) m): the arm's inertia scale plus
    the moving masses at the input-link length."""
    p = robot.parallel
    moving = exact(p.m_p) + 3 * (exact(p.m_a) + 2 * exact(p.m_b)) + sum(
        (exact(link.mass) for link in robot.serial.links), sp.S.Zero)
    return sp.sqrt(inertia_scale(robot) + moving * exact(p.a) ** 2)


def _q():
    return Array("q", (8,), "actuated joints phi1..phi3, theta1..theta5, rad")


def _dq():
    return Array("dq", (8,), "joint rates, rad/s")


def mass_matrix_program(robot: Robot) -> Program:
    q = _q()
    program = Program(
        "mass_matrix", "Mass matrix of the hybrid robot in actuator coordinates, the closed "
        "chain reduced through the parallel robot's Jacobian: its kinetic energy is "
        "1/2 dq^T M dq; SINGULAR at a direct singularity of the parallel robot", [q],
        [Array("M", (8, 8), "mass matrix, kg m^2 (symmetric, row-major)")])
    qs = q.symbols()
    build = Builder(program.steps)
    motion = motion_steps(lumped_model(robot), _mode(robot), qs[:3], [0, 0, 0], None, build,
                          accelerations=False)
    build.output("M", list(hybrid_mass_matrix_steps(robot, motion, qs[3:], build)))
    return program


def gravity_program(robot: Robot) -> Program:
    q = _q()
    program = Program(
        "gravity", "Gravity torques of the hybrid robot: the actuator torques that hold it "
        "still (inverse_dynamics at zero rates and accelerations)", [q],
        [Array("g", (8,), "actuator torques Q1..Q3, tau1..tau5, N m")])
    build = Builder(program.steps)
    zero = [sp.S.Zero] * 8
    tau, _ = hybrid_id_steps(robot, q.symbols(), zero, zero, None, build)
    build.output("g", tau)
    return program


def nle_program(robot: Robot) -> Program:
    q, dq = _q(), _dq()
    program = Program(
        "nle", "Nonlinear effects of the hybrid robot (Coriolis, centrifugal and gravity): "
        "inverse_dynamics at zero accelerations, so that inverse_dynamics = M ddq + h",
        [q, dq], [Array("h", (8,), "actuator torques Q1..Q3, tau1..tau5, N m")])
    build = Builder(program.steps)
    tau, _ = hybrid_id_steps(robot, q.symbols(), dq.symbols(), [sp.S.Zero] * 8, None, build)
    build.output("h", tau)
    return program


def forward_dynamics_program(robot: Robot) -> Program:
    q, dq = _q(), _dq()
    tau = Array("tau", (8,), "actuator torques Q1..Q3, tau1..tau5, N m")
    program = Program(
        "forward_dynamics", "Forward dynamics of the hybrid robot: the joint accelerations "
        "under actuator torques tau (and a tool wrench), M ddq = tau - h by a Cholesky solve; "
        "SINGULAR at a direct singularity of the parallel robot",
        [q, dq, tau, TOOL_WRENCH], [Array("ddq", (8,), "joint accelerations, rad/s^2")])
    qs = q.symbols()
    build = Builder(program.steps)
    trig = build.with_prefix("fd_").cos_sin("theta", qs[3:])
    h, motion = hybrid_id_steps(robot, qs, dq.symbols(), [sp.S.Zero] * 8,
                                TOOL_WRENCH.symbols(), build, trig=trig)
    M = hybrid_mass_matrix_steps(robot, motion, qs[3:], build, trig=trig)
    rhs = [t - hi for t, hi in zip(tau.symbols(), h)]
    build.output("ddq", cholesky_solve(build, M, rhs, _pivot_scale(robot)))
    return program


def hybrid_control_programs(robot: Robot) -> list[Program]:
    """(4,) programs: mass_matrix, gravity, nle, forward_dynamics."""
    return [mass_matrix_program(robot), gravity_program(robot), nle_program(robot),
            forward_dynamics_program(robot)]
