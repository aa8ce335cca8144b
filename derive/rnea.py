"""The 5R arm's inverse dynamics by the iterative Newton-Euler method (paper eqs. 30-34; Craig,
"Introduction to Robotics", ch. 6), derived symbolically, on a translating base.

Frames are the modified-DH frames of :class:`hybrid8.serial.SerialArm` (frame 0 = the arm base,
the platform frame moved by L0 along z; frame 6 = the tool). Link i's mass m_i, centre of mass
``P_Ci`` and inertia ``I_Ci`` (about the centre of mass) are given in frame i by the robot file;
the off-diagonal entries are used as tensor entries (``I[0][1] = Ixy``).

Outward recursion, i = 0..4, with R = R_{i,i+1}, P = P_{i,i+1} (the origin of frame i+1 in
frame i), z = (0, 0, 1):

    w_{i+1}  = R^T w_i + dtheta_{i+1} z
    dw_{i+1} = R^T dw_i + (R^T w_i) x dtheta_{i+1} z + ddtheta_{i+1} z
    dv_{i+1} = R^T (dw_i x P + w_i x (w_i x P) + dv_i)
    dv_C     = dw x P_C + w x (w x P_C) + dv                       (the COM acceleration)
    F        = m dv_C                                              (eq. 30)
    N        = I_C dw + w x I_C w                                  (eq. 31)

started from the base: the platform only translates, so w_0 = dw_0 = 0 and
``dv_0 = base_acc - g`` (gravity folded in as an upward acceleration of the base, Craig §6.5;
g is the robot file's gravity in ground axes, which are the base axes since the platform never
rotates). The base velocity does not enter: a uniform translation changes no force.

Inward recursion, i = 5..1, with R = R_{i,i+1}, P = P_{i,i+1}:

    f_i = R f_{i+1} + F_i                                          (eq. 32)
    n_i = N_i + R n_{i+1} + P_Ci x F_i + P x R f_{i+1}              (eq. 33)
    tau_i = n_i . z                                                (eq. 34)

f_i, n_i are the force and moment that link i-1 exerts on link i (moment about frame i's origin).
The recursion starts at the tool frame 6 with (f_6, n_6) = the wrench the tool exerts on the
environment = minus ``f_tool`` (the wrench applied BY the environment TO the tool, in tool axes,
moment about the tool point). The arm exerts on the platform minus what the platform (link 0)
exerts on link 1: ``f_base = -(R_01 f_1, R_01 n_1 + P_01 x R_01 f_1)``, force and moment about
the arm-base origin, base axes.

Every non-trivial component of every link's vectors becomes a ``Let`` step (symbols
``rn_w3_x`` ...; zeros and single symbols are passed through), so the
expressions stay small: products of one rotation (entries cos/sin of one joint) and a vector of
symbols. Nothing is simplified; the generator's CSE works over the whole program.

Notes on the paper's printing of eqs. 30-34 (typography, no change of content): eq. 32 writes
the rotation as ``^{i+1}R``, meaning Craig's ``^i_{i+1}R`` (frame i+1 into frame i, the R
above); eq. 33 writes ``^iN`` for ``^iN_i``. §V says the base's "position, velocity and
acceleration" enter; on a translating base only its acceleration does (and gravity).

The energy program (:func:`serial_energy_program`) gives the arm's kinetic energy
``sum_i 1/2 m_i |v_Ci|^2 + 1/2 w_i . I_Ci w_i`` (with the platform velocity ``base_vel``) and the
potential energy ``-sum_i m_i g . c_i`` with ``c_i`` the COM in the ground frame
(``c_i = base_pos + (0, 0, L0) + T_0i P_Ci``, ``base_pos`` the platform position): zero at the
ground origin, as Pinocchio's ``computePotentialEnergy``.
"""
from __future__ import annotations

import sympy as sp

from .kinematics import arm_of, exact
from .builder import Builder
from .program import Array, Program
from .robot import Robot
from .serial import JOINTS, SerialArm
from .trig import to_cos_sin

__all__ = ["ArmDynamics", "outward_steps", "rnea_steps", "energy_steps", "serial_rnea_program",
           "serial_energy_program"]

_AXES = "xyz"


class ArmDynamics:
    """The arm's geometry (folded lengths) and inertial data (exact rationals) of one robot.

    ``masses`` (5,), ``coms`` (5,) of (3, 1), ``inertias`` (5,) of (3, 3) in DH frame i;
    ``gravity`` (3, 1) in ground (= base) axes; ``L0`` the platform-to-arm-base offset."""

    def __init__(self, robot: Robot):
        self.arm: SerialArm = arm_of(robot)
        links = robot.serial.links
        self.masses = [exact(link.mass) for link in links]
        self.coms = [sp.Matrix([exact(x) for x in link.com]) for link in links]
        self.inertias = []
        for link in links:
            ixx, iyy, izz, ixy, ixz, iyz = (exact(x) for x in link.inertia)
            self.inertias.append(sp.Matrix([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
        self.gravity = sp.Matrix([exact(x) for x in robot.gravity])
        self.L0 = exact(robot.serial.L0)
        #: (5,) of (3, 1) first moments m c and (5,) of (3, 3) rotational inertias about the
        #: frame origins, J = I_C + m S(c)^T S(c) (the standard parameters' form)
        self.firsts = [m * c for m, c in zip(self.masses, self.coms)]
        self.origin_inertias = [
            inertia + m * ((c.T * c)[0] * sp.eye(3) - c * c.T)
            for m, c, inertia in zip(self.masses, self.coms, self.inertias)]

    @classmethod
    def from_standard(cls, robot: Robot, values) -> "ArmDynamics":
        """The robot's arm geometry and gravity with the inertial data given by (50,) standard
        parameters (expressions, :func:`hybrid8.regressor.standard_parameter_names` order:
        m, mx, my, mz, XX, XY, YY, XZ, YZ, ZZ per link). Only ``masses``, ``firsts`` and
        ``origin_inertias`` are set (``coms`` and ``inertias`` are None): for the algorithms
        written in the standard parameters (:mod:`hybrid8.crba`)."""
        model = cls(robot)
        model.masses, model.firsts, model.origin_inertias = [], [], []
        for i in range(JOINTS):
            m, mx, my, mz, xx, xy, yy, xz, yz, zz = values[10 * i:10 * i + 10]
            model.masses.append(m)
            model.firsts.append(sp.Matrix([mx, my, mz]))
            model.origin_inertias.append(sp.Matrix([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))
        model.coms = model.inertias = None
        return model


def _link_frames(arm: SerialArm, cos, sin):
    """(6,) of (R (3, 3), P (3, 1)) of T_{i-1,i}, i = 1..6, in cos/sin symbols."""
    out = []
    for t in arm.link_transforms:
        t = to_cos_sin(t, arm.theta, cos, sin)
        out.append((t[:3, :3], t[:3, 3]))
    return out


def outward_steps(model: ArmDynamics, frames, dtheta, ddtheta, base_acc, emit: Builder):
    """Append the outward recursion (module docstring) and yield, for links 1..5 in turn, the
    (3, 1) angular velocity w, angular acceleration dw and linear acceleration dv of the frame
    origin (gravity folded in as an upward base acceleration), in link axes. ``frames``: the
    link transforms of :func:`_link_frames`."""
    z = sp.Matrix([0, 0, 1])
    w = sp.zeros(3, 1)
    dw = sp.zeros(3, 1)
    dv = emit.vector("dv0", sp.Matrix(base_acc) - model.gravity)
    for i in range(JOINTS):
        R, P = frames[i]
        Rt = R.T
        j = i + 1
        dv = emit.vector(f"dv{j}", Rt * (dw.cross(P) + w.cross(w.cross(P)) + dv))
        rw = Rt * w
        w_next = emit.vector(f"w{j}", rw + dtheta[i] * z)
        dw = emit.vector(f"dw{j}", Rt * dw + rw.cross(dtheta[i] * z) + ddtheta[i] * z)
        w = w_next
        yield w, dw, dv


def rnea_steps(model: ArmDynamics, theta, dtheta, ddtheta, base_acc, f_tool, steps,
               prefix: str = "rn_", record: dict | None = None, trig=None):
    """Append the Newton-Euler steps; return ((5,) tau, (6,) f_base) expressions.

    theta, dtheta, ddtheta: (5,) expressions (usually input symbols); base_acc: (3,) platform
    acceleration, base axes; f_tool: (6,) force then moment applied to the tool by the
    environment (tool axes, about the tool point) or None for none. ``steps``: a
    :class:`hybrid8.builder.Builder` or a step list. Symbols are prefixed with ``prefix`` so
    that several step lists compose into one program. ``record``, if given, receives
    every vector as built, by its derivation name (dv0, w1, dw1, dv1, dvc1, F1, N1, ..., f1, n1):
    each component a step symbol, or the symbol or zero passed through without a step.
    ``trig``: the (cos, sin) symbols of ``theta`` if already computed (else one CosSin step)."""
    emit = Builder.of(steps).with_prefix(prefix)
    if record is not None:
        emit.record = record
    cos, sin = emit.cos_sin("theta", theta) if trig is None else trig
    frames = _link_frames(model.arm, cos, sin)
    forces, moments = [], []
    for i, (w, dw, dv) in enumerate(outward_steps(model, frames, dtheta, ddtheta, base_acc,
                                                  emit)):
        j = i + 1
        pc, inertia, mass = model.coms[i], model.inertias[i], model.masses[i]
        dvc = emit.vector(f"dvc{j}", dw.cross(pc) + w.cross(w.cross(pc)) + dv)
        forces.append(emit.vector(f"F{j}", mass * dvc))
        moments.append(emit.vector(f"N{j}", inertia * dw + w.cross(inertia * w)))
    if f_tool is None:
        f, n = sp.zeros(3, 1), sp.zeros(3, 1)
    else:
        f = -sp.Matrix(f_tool[:3])
        n = -sp.Matrix(f_tool[3:])
    tau = [None] * JOINTS
    for i in reversed(range(JOINTS)):
        R, P = frames[i + 1]          # T_{i+1, i+2}: from link i+1 (index i) to the next frame
        j = i + 1
        rf = R * f
        f_new = emit.vector(f"f{j}", rf + forces[i])
        n = emit.vector(f"n{j}", moments[i] + R * n + model.coms[i].cross(forces[i]) + P.cross(rf))
        f = f_new
        tau[i] = n[2]
    R, P = frames[0]
    rf = R * f
    force = -rf
    moment = -(R * n + P.cross(rf))
    f_base = [sp.expand(e) for e in list(force) + list(moment)]
    return tau, f_base


def energy_steps(model: ArmDynamics, theta, dtheta, base_pos, base_vel, steps,
                 prefix: str = "en_"):
    """Append the steps of the arm's energy; return (kinetic, potential) expressions (see the
    module docstring for the potential's reference)."""
    emit = Builder.of(steps).with_prefix(prefix)
    cos, sin = emit.cos_sin("theta", theta)
    frames = _link_frames(model.arm, cos, sin)
    z = sp.Matrix([0, 0, 1])
    w = sp.zeros(3, 1)
    v = sp.Matrix(base_vel)
    rot = sp.eye(3)                   # R_0i
    origin = sp.zeros(3, 1)           # o_i in base axes
    kinetic, potential = sp.S.Zero, sp.S.Zero
    base = sp.Matrix(base_pos) + sp.Matrix([0, 0, model.L0])
    for i in range(JOINTS):
        R, P = frames[i]
        j = i + 1
        v = emit.vector(f"v{j}", R.T * (v + w.cross(P)))
        w = emit.vector(f"w{j}", R.T * w + dtheta[i] * z)
        origin = emit.vector(f"o{j}", origin + rot * P)
        rot = sp.Matrix(3, 3, list(emit.vector(f"R{j}_r0", (rot * R)[0, :]))
                        + list(emit.vector(f"R{j}_r1", (rot * R)[1, :]))
                        + list(emit.vector(f"R{j}_r2", (rot * R)[2, :])))
        pc, inertia, mass = model.coms[i], model.inertias[i], model.masses[i]
        vc = emit.vector(f"vc{j}", v + w.cross(pc))
        kinetic += mass * (vc.T * vc)[0] / 2 + (w.T * inertia * w)[0] / 2
        com = base + origin + rot * pc
        potential += -mass * (model.gravity.T * com)[0]
    return sp.expand(kinetic), sp.expand(potential)


#: The tool wrench argument of the arm's and the hybrid robot's inverse dynamics.
TOOL_WRENCH = Array("f_tool", (6,), "force (N) then moment (N m) applied to the tool by the "
                    "environment, tool axes, moment about the tool point; NULL / None = none",
                    optional=True)


def serial_rnea_program(robot: Robot) -> Program:
    model = ArmDynamics(robot)
    theta = Array("theta", (5,), "joint angles theta1..theta5, rad")
    dtheta = Array("dtheta", (5,), "joint rates, rad/s")
    ddtheta = Array("ddtheta", (5,), "joint accelerations, rad/s^2")
    base_acc = Array("base_acc", (3,), "platform (arm base) linear acceleration, base axes, m/s^2")
    f_tool = TOOL_WRENCH
    program = Program(
        "serial_rnea", "Inverse dynamics of the arm on the translating platform by iterative "
        "Newton-Euler (paper eqs. 30-34), gravity of the robot file folded in: joint torques and "
        "the wrench the arm exerts on the platform",
        [theta, dtheta, ddtheta, base_acc, f_tool],
        [Array("tau", (5,), "joint torques, N m"),
         Array("f_base", (6,), "force (N) then moment (N m) the arm exerts on the platform, at "
               "the arm-base origin, base axes; C: NULL skips it", optional=True)])
    build = Builder(program.steps)
    tau, f_base = rnea_steps(model, theta.symbols(), dtheta.symbols(), ddtheta.symbols(),
                             base_acc.symbols(), f_tool.symbols(), build)
    build.output("tau", tau)
    build.output("f_base", f_base)
    return program


def serial_energy_program(robot: Robot) -> Program:
    model = ArmDynamics(robot)
    theta = Array("theta", (5,), "joint angles, rad")
    dtheta = Array("dtheta", (5,), "joint rates, rad/s")
    base_pos = Array("base_pos", (3,), "platform position p in the ground frame (the arm base "
                     "is L0 above it), m")
    base_vel = Array("base_vel", (3,), "platform velocity, ground axes, m/s")
    program = Program(
        "serial_energy", "Kinetic and potential energy of the arm on the translating platform; "
        "potential -sum m_i g . c_i with the COMs c_i in the ground frame (zero at the ground "
        "origin)", [theta, dtheta, base_pos, base_vel],
        [Array("energy", (2,), "kinetic, potential energy, J")])
    build = Builder(program.steps)
    kinetic, potential = energy_steps(model, theta.symbols(), dtheta.symbols(),
                                      base_pos.symbols(), base_vel.symbols(), build)
    build.output("energy", [kinetic, potential])
    return program
