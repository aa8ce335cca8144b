"""The robot in other tools: an MJCF file (MuJoCo; the three leg loops closed by equality
constraints) and a URDF file (the tree that URDF holds, the loops stated in it), and the map
from hybrid8's actuator angles to MuJoCo's full ``qpos`` (docs/export.md).

Both files are written from one kinematic tree (:func:`robot_tree`), the same in both formats:

    base ─ input_link{i} (hinge phi{i}) ─ rod{i} (hinges rod{i}_pitch, rod{i}_yaw)   i = 1..3
    base ─ platform (slides platform_x, platform_y, platform_z) ─ arm_base ─ link1..link5 ─ tool

The platform's three slides stand for its translation: the parallelograms of the real
mechanism keep its orientation (ideal joints, as in the lumped model of docs/dynamics.md), so
the tree keeps it. Each leg's parallelogram is one equivalent rod B_i C_i hanging from the
elbow B_i by a universal joint (pitch about the actuator's axis, yaw about the rod's normal);
the loop closes where the rod's end meets the platform joint C_i: a point ``connect``
(MJCF) or a comment (URDF). On a platform that cannot turn, the three coincidence conditions
of a leg and the rod's two angles leave exactly one condition, |C_i - B_i| = b (eq. 37), so
the mobility is 3 + 3 + 6 - 9 = 3 translations, the robot's; a ``weld`` would also fix the
rod's direction to the platform's and lock the legs, and a ball joint instead of the universal
joint would add a free spin of each rod about its axis (three idle freedoms).

Masses are the robot file's: the platform m_p; each input link a uniform thin rod m_a about
its base joint (m_a a^2 / 3); each rod body carries the leg's two parallelogram rods' halves of
the lumped model as point masses m_b at B_i and m_b at C_i: mass 2 m_b at mid-rod, moment
m_b b^2 / 2 about both transverse axes, which gives exactly their kinetic energy
1/2 m_b (|dB_i|^2 + |dC_i|^2). The axial moments that point masses and thin rods lack are set
to :data:`AXIAL_FRACTION` of the transverse ones (MuJoCo refuses a zero moment); the arm's links
carry the robot file's masses, centres of mass and inertias in their DH frames.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Joint", "Body", "robot_tree", "mjcf_text", "urdf_text", "MujocoState",
           "mujoco_qpos", "AXIAL_FRACTION", "LOOP_SOLREF", "LOOP_SOLIMP", "TIMESTEP_S",
           "ACTUATED", "ExportError", "ExportResult", "export_robot", "FORMATS", "HOME_DEG"]

#: the export formats
FORMATS = ("mjcf", "urdf")
#: the MJCF keyframe ``home``: the paper's example (phi, theta in deg), where it assembles
HOME_DEG = ((70.0, 85.0, 65.0), (45.0, 50.0, 160.0, 60.0, 35.0))

#: axial moment of the input links and rods as a fraction of their transverse moment
AXIAL_FRACTION = 1e-6
#: MuJoCo's soft-constraint settings of the loop closures (time constant s, damping ratio;
#: impedance range and width): stiffer than MuJoCo's default (0.02 s, impedance 0.9-0.95)
#: so that the loops open by about 30 micrometres along a fast seam (docs/export.md)
LOOP_SOLREF = (0.005, 1.0)
LOOP_SOLIMP = (0.99, 0.999, 0.001)
#: the simulation time step of the exported MJCF, s (LOOP_SOLREF's time constant >= 2 steps)
TIMESTEP_S = 0.001
#: the length of the tool axis drawn beyond the tool point (a massless geom), m
TOOL_AXIS_DRAWN_M = 0.15
#: the actuated joints, hybrid8's q order
ACTUATED = ("phi1", "phi2", "phi3", "theta1", "theta2", "theta3", "theta4", "theta5")


class ExportError(ValueError):
    """A state that cannot be exported (the parallel robot does not assemble there) or a bad
    argument (angles, mode, format); one line naming it."""


@dataclass(frozen=True)
class Joint:
    """One joint: name, kind "hinge" or "slide", axis (3,) in its body's frame, range (lo, hi)
    in rad or m, actuated (a motor of hybrid8's q). The MJCF limits only the actuated joints
    (the robot file's limits); the passive joints' ranges are written only to the URDF, which
    requires them, and are never reached inside the workspace."""
    name: str
    kind: str
    axis: tuple
    range: tuple
    actuated: bool = False


@dataclass(frozen=True)
class Body:
    """One rigid body of the tree: name, parent (None: the world), pos (3,) m in the parent's
    frame, rotation (axis "x" or "z", angle rad) of its frame in the parent's, joints (in the
    order they act), mass kg, com (3,) m and inertia (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) kg m^2
    about the com in its frame, sites name -> (3,) m, and a drawing: segments of (3,) ends
    with a radius (m)."""
    name: str
    parent: str | None
    pos: tuple
    rotation: tuple = ("z", 0.0)
    joints: tuple = ()
    mass: float = 0.0
    com: tuple = (0.0, 0.0, 0.0)
    inertia: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    sites: tuple = ()
    segments: tuple = field(default=())


def _rod_inertia(transverse: float) -> tuple:
    """(Ixx, Iyy, Izz, 0, 0, 0) of a body along its x axis: ``transverse`` about y and z."""
    return (AXIAL_FRACTION * transverse, transverse, transverse, 0.0, 0.0, 0.0)


def robot_tree(robot) -> tuple[Body, ...]:
    """The bodies of the exported robot (:class:`hybrid8.robot.Robot`), parents first."""
    import sympy as sp
    from ..serial import SerialArm
    par, ser = robot.parallel, robot.serial
    size = abs(par.r - par.h) + par.a + par.b          # the platform stays within this distance
    bodies = [Body("base", None, (0.0, 0.0, 0.0),
                   segments=tuple(((0.0, 0.0, 0.0), (par.r * math.cos(math.radians(beta)),
                                                     par.r * math.sin(math.radians(beta)), 0.0),
                                   0.02) for beta in par.beta))]
    for i, beta in enumerate(par.beta, 1):
        u = (math.cos(math.radians(beta)), math.sin(math.radians(beta)), 0.0)
        lo, hi = (math.radians(x) for x in par.phi_limits[i - 1])
        bodies.append(Body(
            f"input_link{i}", "base", (par.r * u[0], par.r * u[1], 0.0), ("z", math.radians(beta)),
            (Joint(f"phi{i}", "hinge", (0.0, -1.0, 0.0), (lo, hi), True),),
            par.m_a, (par.a / 2, 0.0, 0.0), _rod_inertia(par.m_a * par.a**2 / 12),
            segments=(((0.0, 0.0, 0.0), (par.a, 0.0, 0.0), 0.02),)))
        bodies.append(Body(
            f"rod{i}", f"input_link{i}", (par.a, 0.0, 0.0), ("z", 0.0),
            (Joint(f"rod{i}_pitch", "hinge", (0.0, -1.0, 0.0), (-math.pi, math.pi)),
             Joint(f"rod{i}_yaw", "hinge", (0.0, 0.0, 1.0), (-math.pi / 2, math.pi / 2))),
            2 * par.m_b, (par.b / 2, 0.0, 0.0), _rod_inertia(par.m_b * par.b**2 / 2),
            sites=((f"rod{i}_end", (par.b, 0.0, 0.0)),),
            segments=(((0.0, 0.0, 0.0), (par.b, 0.0, 0.0), 0.01),)))
    platform_sites = tuple((f"platform_joint{i}", (par.h * math.cos(math.radians(beta)),
                                                   par.h * math.sin(math.radians(beta)), 0.0))
                           for i, beta in enumerate(par.beta, 1))
    moment = par.m_p * par.h**2 / 2                     # never used: the platform cannot turn
    bodies.append(Body(
        "platform", "base", (0.0, 0.0, 0.0), ("z", 0.0),
        tuple(Joint(f"platform_{axis}", "slide", tuple(float(k == j) for k in range(3)), (-size, size))
              for j, axis in enumerate("xyz")),
        par.m_p, (0.0, 0.0, 0.0), (moment, moment, moment, 0.0, 0.0, 0.0), platform_sites,
        segments=tuple(((0.0, 0.0, 0.0), site, 0.015) for _, site in platform_sites)
        + (((0.0, 0.0, 0.0), (0.0, 0.0, ser.L0), 0.03),)))
    bodies.append(Body("arm_base", "platform", (0.0, 0.0, ser.L0)))

    def origin(row) -> tuple:
        """The origin of the frame of DH row (alpha, a, d, theta) in the previous frame
        (RotX(alpha) TransX(a) RotZ(theta) TransZ(d); TransZ(d) commutes with RotZ), exact."""
        alpha, a, d = (sp.sympify(x) for x in row[:3])
        return tuple(float(x) for x in (a, -sp.sin(alpha) * d, sp.cos(alpha) * d))

    rows = SerialArm(ser.L1, ser.L2, ser.L3).dh_table     # (alpha_{i-1}, a_{i-1}, d_i, theta_i)
    parent = "arm_base"
    for k, (link, row) in enumerate(zip(ser.links, rows), 1):
        alpha = float(row[0])
        lo, hi = (math.radians(x) for x in link.limits)
        pos, tip = origin(row), origin(rows[k])           # rows[k]: the next frame (6: the tool)
        bodies.append(Body(
            f"link{k}", parent, pos, ("x", alpha),
            (Joint(f"theta{k}", "hinge", (0.0, 0.0, 1.0), (lo, hi), True),),
            link.mass, tuple(link.com), tuple(link.inertia),
            sites=(("tool", (ser.L3, 0.0, 0.0)),) if k == len(ser.links) else (),
            segments=(((0.0, 0.0, 0.0), tip, 0.025),) if any(tip) else ()))
        parent = f"link{k}"
    return tuple(bodies)


def _num(x: float) -> str:
    """Shortest round-trip text of a float (deterministic), -0 written as 0."""
    x = float(x)
    return "0" if x == 0 else repr(x)


def _nums(values) -> str:
    return " ".join(_num(v) for v in values)


def _quat(rotation) -> tuple:
    """(w, x, y, z) of a rotation about the x or z axis; exact at multiples of 90 degrees."""
    axis, angle = rotation
    quarter = round(angle / (math.pi / 2))
    if abs(angle - quarter * math.pi / 2) < 1e-15 and quarter % 4 in (0, 1, 2, 3):
        c, s = {0: (1.0, 0.0), 1: (math.sqrt(0.5), math.sqrt(0.5)), 2: (0.0, 1.0),
                3: (-math.sqrt(0.5), math.sqrt(0.5))}[quarter % 4]
    else:
        c, s = math.cos(angle / 2), math.sin(angle / 2)
    return (c, s, 0.0, 0.0) if axis == "x" else (c, 0.0, 0.0, s)


def _colour(body: str) -> str:
    """The drawing colour of a body (MJCF rgba): input links blue, rods grey, base and platform
    green, the arm red (as ``hybrid8 show`` draws them)."""
    for prefix, rgba in (("input_link", "0.12 0.47 0.71 1"), ("rod", "0.5 0.5 0.5 1"),
                         ("link", "0.84 0.15 0.16 1")):
        if body.startswith(prefix):
            return rgba
    return "0.17 0.63 0.17 1"


def _banner(robot, what: str) -> str:
    return (f"hybrid8 export: robot '{robot.name}' from {robot.source} (sha256 "
            f"{robot.sha256[:16]}), {what}; see docs/export.md")


def mjcf_text(robot, home=None) -> str:
    """The MJCF text of ``robot``: the tree, the loops closed by three ``connect`` equalities
    between the sites rod{i}_end and platform_joint{i}, a motor per actuated joint (named as
    the joint, hybrid8's q order), the robot file's limits on them (the passive joints are
    unlimited), a ``tool`` site, no contacts,
    and the keyframe ``home`` (qpos (nq,) of an assembled state, or None: none)."""
    bodies = robot_tree(robot)
    children: dict = {}
    for body in bodies:
        children.setdefault(body.parent, []).append(body)
    lines = [f"<!-- {_banner(robot, 'MuJoCo MJCF')} -->",
             "<!-- The platform translates on three slides (its orientation is what the parallelograms",
             "     keep); each leg's parallelogram is one rod on a universal joint at the elbow, its end",
             "     tied to the platform joint by a connect equality: mobility 3 (docs/export.md). -->",
             f'<mujoco model="{robot.name}">',
             '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
             f'  <option timestep="{_num(TIMESTEP_S)}" gravity="{_nums(robot.gravity)}" '
             'integrator="implicitfast">',
             '    <flag contact="disable"/>',
             "  </option>",
             "  <asset>",
             '    <texture name="sky" type="skybox" builtin="gradient" rgb1="1 1 1" '
             'rgb2="0.75 0.82 0.9" width="64" height="64"/>',
             "  </asset>",
             "  <default>",
             '    <geom type="capsule" contype="0" conaffinity="0"/>',
             '    <site size="0.012" rgba="0.9 0.3 0.1 1"/>',
             "  </default>",
             "  <worldbody>",
             '    <light pos="0 0 4" dir="0 0 -1" directional="true"/>',
             '    <geom name="floor" type="plane" size="2 2 0.01" rgba="0.9 0.9 0.9 1"/>']

    def emit(body: Body, depth: int):
        pad = "  " * depth
        quat = _quat(body.rotation)
        rot = "" if quat == (1.0, 0.0, 0.0, 0.0) else f' quat="{_nums(quat)}"'
        lines.append(f'{pad}<body name="{body.name}" pos="{_nums(body.pos)}"{rot}>')
        if body.mass > 0:
            lines.append(f'{pad}  <inertial pos="{_nums(body.com)}" mass="{_num(body.mass)}" '
                         f'fullinertia="{_nums(body.inertia)}"/>')
        for joint in body.joints:
            limits = f' range="{_nums(joint.range)}"' if joint.actuated else ""
            lines.append(f'{pad}  <joint name="{joint.name}" type="{joint.kind}" '
                         f'axis="{_nums(joint.axis)}"{limits}/>')
        for start, end, radius in body.segments:
            lines.append(f'{pad}  <geom fromto="{_nums(start + end)}" size="{_num(radius)}" '
                         f'rgba="{_colour(body.name)}"/>')
        for name, pos in body.sites:
            lines.append(f'{pad}  <site name="{name}" pos="{_nums(pos)}"/>')
            if name == "tool":                          # the torch's axis beyond the tool point
                tip = (pos[0] + TOOL_AXIS_DRAWN_M, pos[1], pos[2])
                lines.append(f'{pad}  <geom name="tool_axis" fromto="{_nums(tuple(pos) + tip)}" '
                             'size="0.008" rgba="1 0.5 0.05 1"/>')
        for child in children.get(body.name, []):
            emit(child, depth + 1)
        lines.append(f"{pad}</body>")

    for body in children[None]:
        emit(body, 2)
    lines += ["  </worldbody>", "  <equality>"]
    for i in range(1, 4):
        lines.append(f'    <connect name="leg{i}_loop" site1="rod{i}_end" site2="platform_joint{i}" '
                     f'solref="{_nums(LOOP_SOLREF)}" solimp="{_nums(LOOP_SOLIMP)}"/>')
    lines += ["  </equality>", "  <actuator>"]
    for name in ACTUATED:
        lines.append(f'    <motor name="{name}" joint="{name}"/>')
    lines.append("  </actuator>")
    if home is not None:
        lines += ["  <keyframe>", f'    <key name="home" qpos="{_nums(home)}"/>', "  </keyframe>"]
    lines += ["</mujoco>", ""]
    return "\n".join(lines)


def _rpy(rotation) -> tuple:
    axis, angle = rotation
    return (angle, 0.0, 0.0) if axis == "x" else (0.0, 0.0, angle)


def urdf_text(robot) -> str:
    """The URDF text of ``robot``: the same tree (a joint with several axes becomes a chain of
    single joints through massless links ``NAME__JOINT``), revolute and prismatic joints with
    the robot file's limits, the loop closures stated in comments. Effort and velocity limits
    are not in the robot file: written as 0 (URDF requires the attributes)."""
    lines = [f"<?xml version=\"1.0\"?>", f"<!-- {_banner(robot, 'URDF (a tree: the leg loops are open)')} -->",
             "<!-- Loop closures URDF cannot hold (each: the site on the first link coincides with the",
             "     point on the second, both in the link's frame, m):"]
    bodies = robot_tree(robot)
    sites = {name: (body.name, pos) for body in bodies for name, pos in body.sites}
    for i in range(1, 4):
        (b1, p1), (b2, p2) = sites[f"rod{i}_end"], sites[f"platform_joint{i}"]
        lines.append(f"     leg{i}_loop: {b1} ({_nums(p1)}) = {b2} ({_nums(p2)})")
    lines += ["     Actuated: " + ", ".join(ACTUATED) + "; every other joint is passive.",
              f"     Gravity (URDF has no element for it): {_nums(robot.gravity)} m/s^2 in the base frame. -->",
              f'<robot name="{robot.name}">']

    def link(name, body=None):
        lines.append(f'  <link name="{name}">')
        if body is not None and body.mass > 0:
            ixx, iyy, izz, ixy, ixz, iyz = body.inertia
            lines.extend(["    <inertial>", f'      <origin xyz="{_nums(body.com)}" rpy="0 0 0"/>',
                          f'      <mass value="{_num(body.mass)}"/>',
                          f'      <inertia ixx="{_num(ixx)}" ixy="{_num(ixy)}" ixz="{_num(ixz)}" '
                          f'iyy="{_num(iyy)}" iyz="{_num(iyz)}" izz="{_num(izz)}"/>', "    </inertial>"])
        if body is not None:
            for start, end, radius in body.segments:
                a, b = np.array(start), np.array(end)
                length = float(np.linalg.norm(b - a))
                d = (b - a) / length
                pitch = math.atan2(math.hypot(d[0], d[1]), d[2])
                yaw = math.atan2(d[1], d[0]) if math.hypot(d[0], d[1]) > 0 else 0.0
                lines.extend(["    <visual>", f'      <origin xyz="{_nums((a + b) / 2)}" '
                              f'rpy="0 {_num(pitch)} {_num(yaw)}"/>',
                              f'      <geometry><cylinder radius="{_num(radius)}" length="{_num(length)}"/></geometry>',
                              "    </visual>"])
        lines.append("  </link>")

    link("base", bodies[0])
    for body in bodies[1:]:
        parent, joints = body.parent, body.joints or (None,)
        for k, joint in enumerate(joints):
            last = k == len(joints) - 1
            child = body.name if last else f"{body.name}__{joint.name}"
            if not last:
                link(child)
            origin = (f'<origin xyz="{_nums(body.pos)}" rpy="{_nums(_rpy(body.rotation))}"/>' if k == 0
                      else '<origin xyz="0 0 0" rpy="0 0 0"/>')
            if joint is None:
                lines += [f'  <joint name="{body.name}_fixed" type="fixed">', f"    {origin}"]
            else:
                kind = "revolute" if joint.kind == "hinge" else "prismatic"
                lines += [f'  <joint name="{joint.name}" type="{kind}">', f"    {origin}",
                          f'    <axis xyz="{_nums(joint.axis)}"/>',
                          f'    <limit lower="{_num(joint.range[0])}" upper="{_num(joint.range[1])}" '
                          'effort="0" velocity="0"/>']
            lines += [f'    <parent link="{parent}"/>', f'    <child link="{child}"/>', "  </joint>"]
            parent = child
        link(body.name, body)
        for name, pos in body.sites:
            lines += [f'  <link name="{name}"/>', f'  <joint name="{name}_site" type="fixed">',
                      f'    <origin xyz="{_nums(pos)}" rpy="0 0 0"/>', f'    <parent link="{body.name}"/>',
                      f'    <child link="{name}"/>', "  </joint>"]
    lines += ["</robot>", ""]
    return "\n".join(lines)


@dataclass(frozen=True)
class MujocoState:
    """MuJoCo's full configuration of the exported MJCF for one state of hybrid8.

    qpos (nq,) in the MJCF's joint order (``names``, one entry per joint: every joint is a
    hinge or slide), platform (3,) m the platform position of hybrid8's FK, mode the assembly
    mode used."""
    qpos: np.ndarray = field(repr=False)
    names: tuple
    platform: np.ndarray = field(repr=False)
    mode: int

    def __getitem__(self, name: str) -> float:
        return float(self.qpos[self.names.index(name)])


def mujoco_qpos(model, phi, theta, mode=None) -> MujocoState:
    """The qpos of the exported MJCF that puts MuJoCo in hybrid8's state (phi (3,), theta (5,)
    rad, assembly mode +-1, default the robot file's): the platform from hybrid8's FK, each
    rod's universal-joint angles pointing it from the elbow B_i at the platform joint C_i
    (B_i and C_i placed by the tree's own frames). Raises ExportError where the robot does not
    assemble."""
    m = _as_model(model)
    robot = m.robot
    phi, theta = np.asarray(phi, dtype=float), np.asarray(theta, dtype=float)
    for name, value, size in (("phi", phi, 3), ("theta", theta, 5)):
        if value.shape != (size,) or not np.isfinite(value).all():
            raise ExportError(f"{name}: expected {size} finite angles (rad), got {value.tolist()!r}")
    mode = robot.parallel.mode if mode is None else mode
    if mode not in (1, -1) or isinstance(mode, bool):
        raise ExportError(f"mode: {mode!r} must be 1 (larger Z_p) or -1")
    p, status = m.kinematics.parallel_fk(phi, mode)
    if int(status) != 0:
        raise ExportError(f"phi = {np.degrees(phi).round(6).tolist()} deg: the parallel robot "
                          f"does not assemble in mode {mode:+d} (status {int(status)})")
    values = {name: value for name, value in zip(ACTUATED, list(phi) + list(theta))}
    values.update(platform_x=p[0], platform_y=p[1], platform_z=p[2])
    bodies = {body.name: body for body in robot_tree(robot)}
    for i in range(1, 4):
        link, rod = bodies[f"input_link{i}"], bodies[f"rod{i}"]
        beta = link.rotation[1]
        c, s = math.cos(beta), math.sin(beta)
        # C_i relative to the base joint A_i, in the input link's frame (Rz(beta), then the
        # hinge about -y by phi): x' = cos(phi) x + sin(phi) z, z' = -sin(phi) x + cos(phi) z
        site = dict(bodies["platform"].sites)[f"platform_joint{i}"]
        g = p + np.array(site) - np.array(link.pos)
        x, y, z = c * g[0] + s * g[1], -s * g[0] + c * g[1], g[2]
        cp, sp = math.cos(phi[i - 1]), math.sin(phi[i - 1])
        d = np.array([cp * x + sp * z, y, -sp * x + cp * z]) - np.array(rod.pos)
        d /= np.linalg.norm(d)
        # rod direction (cos(pitch) cos(yaw), sin(yaw), sin(pitch) cos(yaw)) in the link's frame
        values[f"rod{i}_yaw"] = math.asin(max(-1.0, min(1.0, d[1])))
        values[f"rod{i}_pitch"] = math.atan2(d[2], d[0])
    names = tuple(joint.name for body in robot_tree(robot) for joint in body.joints)
    return MujocoState(np.array([values[n] for n in names], dtype=float), names, np.asarray(p), mode)


def _as_model(value):
    """A :class:`hybrid8.app.model.Model` from a Model, a robot file path, a Robot or None."""
    from .model import Model, model, model_of
    if isinstance(value, Model):
        return value
    if hasattr(value, "parallel") and hasattr(value, "sha256"):
        return model_of(value)
    return model(value)


@dataclass(frozen=True)
class ExportResult:
    """An exported robot: format "mjcf" or "urdf", the file's text, the robot record, and the
    MJCF keyframe ``home`` as (phi (3,), theta (5,)) in degrees (None: no keyframe, as for
    URDF or where :data:`HOME_DEG` is outside the limits or does not assemble)."""
    format: str
    text: str = field(repr=False)
    robot: dict = field(default_factory=dict)
    home_deg: tuple | None = None


def export_robot(model=None, format: str = "mjcf") -> ExportResult:
    """The MJCF or URDF text of ``model`` (a Model, robot file path, Robot or None: the
    embedded robot); deterministic (a function of the robot file's text only). The MJCF's
    keyframe ``home`` is :data:`HOME_DEG` where it lies within the joint limits and the robot
    assembles there (else the MJCF has no keyframe)."""
    if format not in FORMATS:
        raise ExportError(f"format: {format!r} is not one of {', '.join(FORMATS)}")
    m = _as_model(model)
    record = {"name": m.robot.name, "file": m.robot.source, "sha256": m.robot.sha256}
    if format == "urdf":
        return ExportResult("urdf", urdf_text(m.robot), record)
    phi, theta = (np.radians(x) for x in HOME_DEG)
    home = home_deg = None
    inside = all(lo <= x <= hi for x, (lo, hi) in zip(HOME_DEG[0] + HOME_DEG[1],
                                                      m.robot.joint_limits_deg))
    try:
        if inside:
            home, home_deg = mujoco_qpos(m, phi, theta).qpos, HOME_DEG
    except ExportError:
        pass
    return ExportResult("mjcf", mjcf_text(m.robot, home), record, home_deg)
