"""All kinematic programs of one robot, geometry folded into exact constants.

Each builder returns a :class:`hybrid8.program.Program`; :func:`kinematics_programs` lists them
in the order the generated files present them.
"""
from __future__ import annotations

import sympy as sp

from .parallel import ParallelRobot
from .builder import Builder
from .ik6 import compacting_programs, ik6_program, serial_ik6_program
from .program import Array, Output, Program, SharedSteps
from .robot import Robot
from .serial import SerialArm
from .serial_ik import derive_ik5, serial_ik5_program, serial_ik6_branches_program
from .trig import to_cos_sin

__all__ = ["exact", "arm_of", "parallel_of", "kinematics_programs", "geometry_programs",
           "GEOMETRY"]

#: The geometry a calibrated unit may change at run time: (name, robot-file key, doc).
GEOMETRY = [("L0", "serial.L0", "platform centre to arm base, along z, m"),
            ("L1", "serial.L1", "upper arm, m"), ("L2", "serial.L2", "forearm, m"),
            ("L3", "serial.L3", "wrist centre to tool point, m"),
            ("a", "parallel.a", "input link length, m"), ("b", "parallel.b", "rod length, m"),
            ("r", "parallel.r", "base radius, m"), ("h", "parallel.h", "platform radius, m")]


def exact(value: float) -> sp.Rational:
    """The decimal number as typed in the robot file, as an exact rational."""
    return sp.Rational(repr(float(value)))


def arm_of(robot: Robot) -> SerialArm:
    """The robot's arm with its lengths folded in."""
    s = robot.serial
    return SerialArm(exact(s.L1), exact(s.L2), exact(s.L3))


def parallel_of(robot: Robot) -> ParallelRobot:
    """The robot's parallel part with its geometry folded in (beta exact in degrees)."""
    p = robot.parallel
    beta = [sp.rad(exact(x)) for x in p.beta]
    return ParallelRobot(exact(p.a), exact(p.b), exact(p.r), exact(p.h), beta)


def frame_chain(arm: SerialArm, cos, sin, steps, prefix: str = "frame"):
    """Append the outward product of the link transforms to ``steps`` (a
    :class:`hybrid8.builder.Builder` or a step list; structure-aware: each entry is one product
    of the previous frame with a link transform full of known zeros, named unless trivial).
    Returns (rotations, origins): (7,) of (3, 3) and (7,) of (3,) matrices of expressions for
    frames 0..6 in the arm's base frame."""
    build = Builder.of(steps)
    rotations = [sp.eye(3)]
    origins = [sp.zeros(3, 1)]
    for i, link in enumerate(arm.link_transforms, start=1):
        link = to_cos_sin(link, arm.theta, cos, sin)
        rotation = rotations[-1] * link[:3, :3]
        origin = origins[-1] + rotations[-1] * link[:3, 3]
        rotations.append(build.matrix(f"{prefix}{i}_r", rotation))
        origins.append(build.vector(f"{prefix}{i}_o", origin, suffixes="012", sep=""))
    return rotations, origins


def serial_fk_program(arm: SerialArm) -> Program:
    theta = Array("theta", (5,), "joint angles theta1..theta5, rad")
    program = Program("serial_fk", "Tool pose T_06 in the arm's base frame (paper eqs. 2-4); "
                      "the tool axis is the first column", [theta],
                      [Array("T", (4, 4), "homogeneous tool pose, row-major")])
    build = Builder(program.steps)
    cos, sin = build.cos_sin("theta", theta.symbols())
    rotations, origins = frame_chain(arm, cos, sin, build)
    pose = sp.Matrix.vstack(sp.Matrix.hstack(rotations[6], origins[6]), sp.Matrix([[0, 0, 0, 1]]))
    build.output("T", pose)
    return program


def serial_jacobian_program(arm: SerialArm) -> Program:
    theta = Array("theta", (5,), "joint angles, rad")
    program = Program("serial_jacobian", "Geometric Jacobian of the tool point: rows 0-2 linear "
                      "velocity, rows 3-5 angular velocity, base axes", [theta],
                      [Array("J", (6, 5), "Jacobian, row-major, m/rad and 1")])
    build = Builder(program.steps)
    cos, sin = build.cos_sin("theta", theta.symbols())
    rotations, origins = frame_chain(arm, cos, sin, build)
    # Column i: (z_i x (o_6 - o_i), z_i), z_i the third column of R_0i.
    columns = []
    for i in range(1, 6):
        z = rotations[i][:, 2]
        columns.append(sp.Matrix.vstack(z.cross(origins[6] - origins[i]), z))
    build.output("J", sp.Matrix.hstack(*columns))
    return program


def serial_singularity_program(arm: SerialArm) -> Program:
    """measures[0] = det(dW/d(theta1..3)) / (L1 L2 (L1 + L2)) (zero at shoulder and elbow
    singularities; W the wrist centre), measures[1] = cos(theta5) (zero when the tool axis lies
    along joint 4's axis: the wrist singularity)."""
    theta = Array("theta", (5,), "joint angles, rad")
    program = Program("serial_singularity", "Singularity measures of the arm: measures[0] = "
                      "det(dW/d(theta1..3)) / (L1 L2 (L1 + L2)), W the wrist centre (zero at shoulder "
                      "and elbow singularities); measures[1] = cos(theta5) (zero when the tool axis "
                      "lies along joint 4's axis)", [theta],
                      [Array("measures", (2,), "position and wrist singularity measures, 1")])
    wrist = arm.frames[4][:3, 3]
    # W = RotZ(theta1) w(theta2, theta3): the three columns of dW/d(theta1..3) turn alike with
    # theta1, so the determinant does not depend on it; theta1 = 0 makes trigsimp 4x cheaper.
    jacobian = wrist.jacobian(sp.Matrix(arm.theta[:3])).subs(arm.theta[0], 0)
    det = sp.factor(sp.trigsimp(jacobian.det()))
    build = Builder(program.steps)
    cos, sin = build.cos_sin("theta", theta.symbols())
    scale = arm.L1 * arm.L2 * (arm.L1 + arm.L2)
    build.output("measures", [to_cos_sin(sp.expand_trig(det / scale), arm.theta, cos, sin), cos[4]])
    return program


def parallel_ik_program(par: ParallelRobot) -> Program:
    p = Array("p", (3,), "platform position (X_p, Y_p, Z_p), m")
    program = Program("parallel_ik", "Actuator angles for a platform position: all 8 "
                      "combinations, leg i's branch = bit i of the index (branch 0: elbow below "
                      "the line from the base joint to the platform joint)", [p],
                      [Array("phi", (8, 3), "actuator angles per combination, rad", flat=False)],
                      solutions=8)
    build = Builder(program.steps)
    legs = par.ik_steps(p.symbols(), build)
    build.output("phi", [sp.atan2(s, c) for combo in range(8)
                         for c, s in (legs[i][(combo >> i) & 1] for i in range(3))])
    return program


def parallel_fk_program(par: ParallelRobot) -> Program:
    phi = Array("phi", (3,), "actuator angles, rad")
    program = Program("parallel_fk", "Platform position for actuator angles (intersection of "
                      "three spheres); mode +1 gives the larger Z_p", [phi],
                      [Array("p", (3,), "platform position, m")], int_inputs=["mode"])
    build = Builder(program.steps)
    platform = par.fk_steps(phi.symbols(), sp.Symbol("mode", real=True), build)
    build.output("p", platform)
    return program


def parallel_jacobian_program(par: ParallelRobot) -> Program:
    phi = Array("phi", (3,), "actuator angles, rad")
    program = Program("parallel_jacobian", "Velocity Jacobian dp/dphi of the parallel robot at "
                      "(phi, mode) and two singularity measures in [-1, 1] (0 = singular): "
                      "det(dGamma/dp)/(2b)^3 (direct) and prod(dGamma_i/dphi_i/(2ab)) (inverse)",
                      [phi], [Array("J", (3, 3), "dp/dphi, row-major, m/rad"),
                              Array("measures", (2,), "direct and inverse singularity measures")],
                      int_inputs=["mode"])
    build = Builder(program.steps)
    trig = build.cos_sin("phi", phi.symbols())
    platform = par.fk_steps(phi.symbols(), sp.Symbol("mode", real=True), build, trig)
    jac, measures = par.jacobian_steps(phi.symbols(), platform, build, trig)
    build.output("J", jac)
    build.output("measures", measures)
    return program


def fk_program(par: ParallelRobot, arm: SerialArm, L0) -> Program:
    phi = Array("phi", (3,), "actuator angles, rad")
    theta = Array("theta", (5,), "arm joint angles, rad")
    program = Program("fk", "Hybrid forward kinematics (paper eq. 3): platform position and the "
                      "tool pose in the ground frame", [phi, theta],
                      [Array("p", (3,), "platform position, m"),
                       Array("T", (4, 4), "tool pose in the ground frame, row-major")],
                      int_inputs=["mode"])
    build = Builder(program.steps)
    platform = par.fk_steps(phi.symbols(), sp.Symbol("mode", real=True), build)
    build.output("p", platform)
    cos, sin = build.cos_sin("theta", theta.symbols())
    rotations, origins = frame_chain(arm, cos, sin, build)
    offset = sp.Matrix([platform[0], platform[1], platform[2] + L0])
    pose = sp.Matrix.vstack(sp.Matrix.hstack(rotations[6], origins[6] + offset),
                            sp.Matrix([[0, 0, 0, 1]]))
    build.output("T", pose)
    return program


def ik5_program(par: ParallelRobot, arm: SerialArm, L0) -> Program:
    """Hybrid IK for a platform position and a 5-D task in the ground frame: the parallel IK of
    p and the arm's 5-D IK of the task moved into the arm's base frame (the platform frame moved
    by L0 along z, paper eq. 3). Checks in that order: the first failing status is returned."""
    p = Array("p", (3,), "platform position (ground frame), m")
    point = Array("point", (3,), "tool point, ground frame, m")
    axis = Array("axis", (3,), "tool axis (tool frame x axis), ground axes; any length")
    program = Program("ik5", "Hybrid inverse kinematics for a platform position p and a 5-D task "
                      "(tool point, tool axis; ground frame): phi as parallel_ik, theta as "
                      "serial_ik5 (every pair phi[i], theta[j] is a solution)", [p, point, axis],
                      [Array("phi", (8, 3), "actuator angles per leg combination, rad", flat=False),
                       Array("theta", (8, 5), "arm angles per arm branch, rad", flat=False)],
                      solutions=8)
    program.steps = SharedSteps()
    legs = par.ik_steps(p.symbols(), program.steps)
    for combo in range(8):
        for i in range(3):
            c, s = legs[i][(combo >> i) & 1]
            program.steps.append(Output("phi", 3 * combo + i, sp.atan2(s, c)))
    offset = [p.symbols()[0], p.symbols()[1], p.symbols()[2] + L0]
    local = [q - o for q, o in zip(point.symbols(), offset)]
    thetas, _ = derive_ik5(arm, local, axis.symbols(), program.steps)
    for b, angles in enumerate(thetas):
        for j, angle in enumerate(angles):
            program.steps.append(Output("theta", 5 * b + j, angle))
    return program


def kinematics_programs(robot: Robot) -> list[Program]:
    """(16,) programs: serial FK, Jacobian, singularity, IK (5-D, with frames, 6-D candidates,
    6-D solutions), parallel FK, IK, Jacobian, hybrid FK, hybrid 5-D and 6-D IK, and the C's
    compacting 6-D conveniences (:func:`hybrid8.ik6.compacting_programs`)."""
    arm, par = arm_of(robot), parallel_of(robot)
    L0 = exact(robot.serial.L0)
    branches, legs = serial_ik6_branches_program(arm), parallel_ik_program(par)
    return [serial_fk_program(arm), serial_jacobian_program(arm), serial_singularity_program(arm),
            serial_ik5_program(arm), serial_ik5_program(arm, with_frames=True),
            branches, serial_ik6_program(branches),
            parallel_fk_program(par), legs, parallel_jacobian_program(par),
            fk_program(par, arm, L0), ik5_program(par, arm, L0),
            ik6_program(branches, legs, L0), *compacting_programs(branches, legs, L0)]


def geometry_programs(robot: Robot) -> list[Program]:
    """The kinematic programs again, with the lengths of :data:`GEOMETRY` kept as symbols, for
    units calibrated one by one: the C reads them from a ``const`` struct at run time. The leg
    angles beta stay folded (they fix the structure). Names end in ``_g``."""
    p = robot.parallel
    beta = [sp.rad(exact(x)) for x in p.beta]
    arm, par = SerialArm(), ParallelRobot(beta=beta)
    L0 = sp.Symbol("L0", nonnegative=True)
    programs = [serial_fk_program(arm), serial_jacobian_program(arm), serial_ik5_program(arm),
                parallel_fk_program(par), parallel_ik_program(par),
                parallel_jacobian_program(par), fk_program(par, arm, L0)]
    for program in programs:
        program.name += "_g"
        program.parameters = [(name, doc) for name, _, doc in GEOMETRY]
        program.doc += "; geometry read from *geometry at run time"
    return programs
