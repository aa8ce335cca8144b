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

from .lagrange import (_mode, lumped_model, motion_steps, parallel_energy_program,
                       parallel_id_program, parallel_id_steps, platform_motion_program)
from .builder import Builder
from .program import Array, Program
from .rnea import TOOL_WRENCH, ArmDynamics, rnea_steps, serial_energy_program, serial_rnea_program
from .robot import Robot

__all__ = ["dynamics_programs", "inverse_dynamics_program", "id_program"]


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
    qs, dqs, ddqs = q.symbols(), dq.symbols(), ddq.symbols()
    model = lumped_model(robot)
    build = Builder(program.steps)
    motion = motion_steps(model, _mode(robot), qs[:3], dqs[:3], ddqs[:3], build, prefix="pm_")
    tau_arm, f_base = rnea_steps(ArmDynamics(robot), qs[3:], dqs[3:], ddqs[3:], motion.ddp,
                                 f_tool.symbols(), build, prefix="rn_")
    Q, _ = parallel_id_steps(model, motion, f_base[:3], build, prefix="pid_")
    build.output("tau", list(Q) + list(tau_arm))
    return program


#: The former name of :func:`inverse_dynamics_program`.
id_program = inverse_dynamics_program


def dynamics_programs(robot: Robot) -> list[Program]:
    """(6,) programs: serial_rnea, serial_energy, platform_motion, parallel_id,
    parallel_energy, inverse_dynamics (C: id)."""
    programs = [serial_rnea_program(robot), serial_energy_program(robot),
                platform_motion_program(robot), parallel_id_program(robot),
                parallel_energy_program(robot), inverse_dynamics_program(robot)]
    for program in programs:
        # Rates, accelerations and forces are unbounded: overflow fails instead of returning
        # an infinite torque.
        program.check_outputs = True
    return programs
