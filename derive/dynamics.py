"""All dynamics programs of one robot: the arm by Newton-Euler (derive/rnea.py), the parallel
robot by Lagrange with multipliers (derive/lagrange.py), and the coupled hybrid inverse
dynamics that composes them (``inverse_dynamics`` in NumPy, ``{prefix}id`` in C).

Coupling (paper section V): the platform only translates, so the arm sees its base accelerate by the
platform acceleration ddp (which follows from the actuator motion), and the parallel robot
sees the force that the arm exerts on the platform, ``f_base[:3]``, as its external platform
force F_P. The arm's moment on the platform ``f_base[3:]`` does no work on a translating
platform; the parallelograms carry it and it changes no actuator torque of the (ideal, lumped)
model. The step lists of the two parts are composed into one program; their intermediate
symbols carry distinct prefixes (``pm_`` platform motion, ``rn_`` Newton-Euler, ``pid_``
Lagrange).
"""
from __future__ import annotations

import sympy as sp

from .lagrange import (_mode, lumped_model, motion_steps, parallel_energy_program,
                       parallel_id_program, parallel_id_steps, platform_motion_program)
from .builder import Builder
from .program import Array, Program
from .rnea import TOOL_WRENCH, ArmDynamics, rnea_steps, serial_energy_program, serial_rnea_program
from .robot import Robot

__all__ = ["dynamics_programs", "inverse_dynamics_program", "hybrid_id_steps"]


def inverse_dynamics_program(robot: Robot) -> Program:
    """The hybrid robot's inverse dynamics: q = (phi1..3, theta1..5) -> tau = (Q1..3, tau1..5).
    NumPy ``inverse_dynamics``, C ``{prefix}id``."""
    q = Array("q", (8,), "actuated joints phi1..phi3, theta1..theta5, rad")
    dq = Array("dq", (8,), "joint rates, rad/s")
    ddq = Array("ddq", (8,), "joint accelerations, rad/s^2")
    f_tool = TOOL_WRENCH
    program = Program(
        "inverse_dynamics",
        "Inverse dynamics of the hybrid robot (paper section V): the platform motion from the "
        "actuators, the arm by Newton-Euler on the accelerating platform, the parallel robot by "
        "Lagrange with the arm's force on the platform; gravity of the robot file folded in",
        [q, dq, ddq, f_tool], [Array("tau", (8,), "actuator torques Q1..Q3, tau1..tau5, N m")],
        c_name="id")
    build = Builder(program.steps)
    tau, _ = hybrid_id_steps(robot, q.symbols(), dq.symbols(), ddq.symbols(), f_tool.symbols(),
                             build)
    build.output("tau", tau)
    return program


def hybrid_id_steps(robot: Robot, q, dq, ddq, f_tool, build: Builder, trig=None,
                    arm_model: ArmDynamics | None = None, masses=None):
    """Append the steps of the hybrid robot's inverse dynamics for (8,) expressions q, dq, ddq
    and the (6,) tool wrench (or None); return ((8,) tau, the platform :class:`Motion`).
    ``trig``: the (cos, sin) symbols of the arm's angles if already computed. ``arm_model``
    (in the standard parameters, :meth:`ArmDynamics.from_standard`; then no tool wrench) and
    ``masses`` (m_p, m_a, m_b expressions): other inertial data than the robot file's."""
    model = lumped_model(robot)
    motion = motion_steps(model, _mode(robot), q[:3], dq[:3], ddq[:3], build, prefix="pm_")
    if arm_model is None:
        tau_arm, f_base = rnea_steps(ArmDynamics(robot), q[3:], dq[3:], ddq[3:], motion.ddp,
                                     f_tool, build, prefix="rn_", trig=trig)
    else:
        from .rnea_standard import rnea_standard_steps
        tau_arm, f_base = rnea_standard_steps(arm_model, q[3:], dq[3:], ddq[3:], motion.ddp,
                                              build, prefix="rs_", trig=trig)
    if masses is not None:
        from .regressor import symbolic_mass_model
        model = _WithMasses(symbolic_mass_model(robot), masses)
    Q, _ = parallel_id_steps(model, motion, f_base[:3], build, prefix="pid_")
    return list(Q) + list(tau_arm), motion


class _WithMasses:
    """The left-hand sides of the lumped model with its mass symbols replaced (for
    :func:`hybrid8.lagrange.parallel_id_steps`)."""

    def __init__(self, symbolic, masses):
        swap = dict(zip((symbolic.m_p, symbolic.m_a, symbolic.m_b), masses))
        self.lhs = [sp.expand(e.xreplace(swap)) for e in symbolic.lhs]


def dynamics_programs(robot: Robot) -> list[Program]:
    """(17,) programs: serial_rnea, serial_energy, platform_motion, parallel_id,
    parallel_energy, inverse_dynamics (C: id); the arm's serial_mass_matrix, serial_gravity,
    serial_nle, serial_coriolis_matrix, serial_forward_dynamics (:mod:`hybrid8.arm_control`);
    the whole robot's mass_matrix, gravity, nle, forward_dynamics
    (:mod:`hybrid8.hybrid_control`); serial_regressor, regressor (:mod:`hybrid8.identification`,
    whose ``*_beta`` variants are a program group of their own)."""
    from .arm_control import arm_control_programs
    from .hybrid_control import hybrid_control_programs
    programs = [serial_rnea_program(robot), serial_energy_program(robot),
                platform_motion_program(robot), parallel_id_program(robot),
                parallel_energy_program(robot), inverse_dynamics_program(robot)]
    from .identification import identification_programs
    programs += arm_control_programs(robot) + hybrid_control_programs(robot)
    programs += identification_programs(robot)
    for program in programs:
        # Rates, accelerations and forces are unbounded: overflow fails instead of returning
        # an infinite torque.
        program.check_outputs = True
    return programs
