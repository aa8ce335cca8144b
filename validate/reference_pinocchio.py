"""Independent Pinocchio reference model of the hybrid8 serial arm.

This module deliberately imports nothing from the project (no ``derive``, no
``generated``).  It takes the plain robot dict (the parsed robot TOML) and
builds a Pinocchio model of

    world --PX--PY--PZ--> platform --(L0 along z)--> arm base frame 0
          --R1--R2--R3--R4--R5--> frame 5 --(L3 along x5)--> "tool"

so that tests can compare the project's symbolic kinematics / dynamics with a
completely separate implementation.

Conventions
-----------
* Configuration ``q = (X, Y, Z, th1, ..., th5)`` (8,), velocity ``v`` (8,)
  likewise.  SI units, radians.  ``p = (X, Y, Z)`` is the platform position in
  the world (= parallel-robot ground) frame; the platform only translates.
* Kinematics: modified (Craig) DH.  Link transform ``i-1 -> i`` is
  ``RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)`` with rows
  ``(alpha_{i-1}, a_{i-1}, d_i)``::

      1: (0,     0,  0 )      2: (+90deg, 0,  0)      3: (0, L1, 0)
      4: (+90deg, 0, L2)      5: (+90deg, 0,  0)      tool: TransX(L3)

  ``TransZ(d_i)`` commutes with ``RotZ(theta_i)`` so it is folded into the
  placement of joint ``i``: Pinocchio's joint-``i`` frame *is* DH frame ``i``.
* Link ``i`` (i = 1..5) inertial data: ``mass``, ``com`` (3,) in DH frame
  ``i``, ``inertia = [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` about the COM in DH frame
  ``i``.  The off-diagonal entries are used *as the entries of the inertia
  tensor* (i.e. ``I[0, 1] = Ixy``, which for the usual definition means
  ``Ixy = -int(x*y dm)``).  A missing ``serial.link`` list, a missing link
  table or a missing ``mass`` gives a zero-mass, zero-inertia link; a missing
  ``com`` / ``inertia`` defaults to zeros.  Pinocchio (4.1) accepts exactly
  zero masses/inertias for RNEA, kinematics and energies, so no regularisation
  is applied (only ``crba``-based inversions such as ABA would need a positive
  definite mass matrix).  PX/PY/PZ bodies are massless.
* Potential energy is Pinocchio's ``-sum_i m_i g . c_i`` with ``c_i`` the
  world COM position, i.e. zero at the world origin.

Pinocchio conventions relied upon (verified by the self-test)
-------------------------------------------------------------
* After ``pin.rnea``, ``data.f[i]`` is the spatial force that the *parent* of
  joint ``i`` exerts on the subtree supported by joint ``i``, transmitted
  through joint ``i``; expressed in joint ``i``'s local frame, moment about the
  joint-``i`` origin.  ``tau_i = S_i^T data.f[i]``.
* ``fext[i]`` passed to ``pin.rnea`` is the spatial force applied *to* body
  ``i`` by the environment, expressed in joint ``i``'s local frame (moment
  about the joint-``i`` origin).  RNEA then solves
  ``tau = M a + b(q, v) - sum_i J_i^T fext_i``.
* ``pin.rnea`` does NOT update ``data.oMi`` (only ``data.liMi``); world
  placements must be recomputed (``pin.updateGlobalPlacements``) before
  rotating ``data.f`` to world axes.
* ``pin.Force`` and ``pin.Motion`` vectors are ordered (linear, angular);
  ``SE3.act(Force)`` maps a force from the child frame to the parent frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

__all__ = ["Reference", "build", "build_fixed_arm", "dh_rows"]

N_ARM = 5  #: number of revolute arm joints
N_Q = 8  #: 3 prismatic + 5 revolute


def dh_rows(serial: dict) -> list[tuple[float, float, float]]:
    """Modified-DH rows ``(alpha_{i-1}, a_{i-1}, d_i)`` for joints 1..5.

    ``theta_i`` is the joint variable.  Returns a list of 5 tuples (radians,
    metres).  The tool frame is an additional pure ``TransX(L3)`` from frame 5.
    """
    L1 = float(serial["L1"])
    L2 = float(serial["L2"])
    h = np.pi / 2.0
    return [
        (0.0, 0.0, 0.0),
        (h, 0.0, 0.0),
        (0.0, L1, 0.0),
        (h, 0.0, L2),
        (h, 0.0, 0.0),
    ]


def _rotx(alpha: float) -> np.ndarray:
    c, s = np.cos(alpha), np.sin(alpha)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _link_inertia(link: dict | None) -> pin.Inertia:
    """``pin.Inertia`` of one link table (frame = DH frame of that link)."""
    if not link or link.get("mass") is None:
        return pin.Inertia.Zero()
    mass = float(link["mass"])
    com = np.asarray(link.get("com", [0.0, 0.0, 0.0]), dtype=float).reshape(3)
    ixx, iyy, izz, ixy, ixz, iyz = (
        float(x) for x in link.get("inertia", [0.0] * 6)
    )
    inertia = np.array(
        [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float
    )
    return pin.Inertia(mass, com, inertia)


@dataclass
class Reference:
    """Pinocchio model + data of the platform-mounted serial arm.

    Attributes
    ----------
    model, data : pinocchio Model / Data.
    L0 : arm-base offset along the platform z axis [m].
    prismatic_ids : joint ids of PX, PY, PZ (in that order).
    arm_ids : joint ids of revolute joints 1..5.
    tool_frame_id : frame id of the operational frame ``"tool"``.
    """

    model: pin.Model
    data: pin.Data
    L0: float
    prismatic_ids: tuple[int, int, int]
    arm_ids: tuple[int, ...]
    tool_frame_id: int
    check_tol: float = field(default=1e-9)

    # ------------------------------------------------------------------ utils
    @staticmethod
    def q_of(p, theta) -> np.ndarray:
        """Stack platform position ``p`` (3,) and arm angles ``theta`` (5,)
        into the Pinocchio configuration / velocity / acceleration (8,)."""
        p = np.asarray(p, dtype=float).reshape(3)
        theta = np.asarray(theta, dtype=float).reshape(N_ARM)
        return np.concatenate([p, theta])

    @property
    def arm_v_idx(self) -> np.ndarray:
        """Velocity indices (5,) of the revolute joints (= 3..7)."""
        return np.array([self.model.joints[j].idx_v for j in self.arm_ids])

    # ------------------------------------------------------------- kinematics
    def tool_pose(self, p, theta) -> np.ndarray:
        """Tool-frame pose in the world frame, homogeneous (4, 4).

        p : (3,) platform position, theta : (5,) joint angles [rad].
        """
        q = self.q_of(p, theta)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacement(self.model, self.data, self.tool_frame_id)
        return self.data.oMf[self.tool_frame_id].homogeneous.copy()

    def serial_tool_pose(self, theta) -> np.ndarray:
        """``T_0_6``: tool pose in the arm base frame 0, homogeneous (4, 4).

        theta : (5,).  Frame 0 = platform frame shifted by L0 along z, with
        the same orientation as the world frame.
        """
        T = self.tool_pose(np.zeros(3), theta)
        T[2, 3] -= self.L0
        return T

    def serial_jacobian(self, theta) -> np.ndarray:
        """Geometric Jacobian (6, 5) of the tool frame w.r.t. th1..th5.

        Rows 0-2: linear velocity of the tool origin, rows 3-5: angular
        velocity; both in arm-base (= world) axes (LOCAL_WORLD_ALIGNED).
        Independent of the platform position.
        """
        q = self.q_of(np.zeros(3), theta)
        J = pin.computeFrameJacobian(
            self.model,
            self.data,
            q,
            self.tool_frame_id,
            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        )
        return np.array(J[:, self.arm_v_idx])

    # --------------------------------------------------------------- dynamics
    def _tool_fext(self, f_tool) -> list[pin.Force]:
        """External-force vector (one ``pin.Force`` per joint) for a wrench
        ``f_tool = (force (3,), moment (3,))`` applied to the tool, expressed
        in the tool frame at the tool origin."""
        fext = [pin.Force.Zero() for _ in range(self.model.njoints)]
        if f_tool is None:
            return fext
        force, moment = f_tool
        w_tool = pin.Force(
            np.asarray(force, dtype=float).reshape(3),
            np.asarray(moment, dtype=float).reshape(3),
        )
        frame = self.model.frames[self.tool_frame_id]
        # frame.placement = jMf (joint-5 frame <- tool frame); act() moves the
        # wrench into joint-5 axes with the moment about the joint-5 origin.
        fext[frame.parentJoint] = frame.placement.act(w_tool)
        return fext

    def rnea(self, p, dp, ddp, theta, dtheta, ddtheta, f_tool=None):
        """Inverse dynamics of the arm on the moving platform.

        Parameters
        ----------
        p, dp, ddp : (3,) platform position / velocity / acceleration (world).
        theta, dtheta, ddtheta : (5,) joint angles / rates / accelerations.
        f_tool : None or ``(force (3,), moment (3,))`` applied TO the tool BY
            the environment, in tool-frame axes, moment about the tool origin.

        Returns
        -------
        tau : (5,) torques of revolute joints 1..5.
        f_base : (6,) ``(force, moment)`` the ARM EXERTS ON THE PLATFORM at the
            arm-base origin (platform + L0 z), in world axes.

        Internally checks that the (massless) PX/PY/PZ joint efforts equal
        ``-f_base[:3]``.
        """
        q = self.q_of(p, theta)
        v = self.q_of(dp, dtheta)
        a = self.q_of(ddp, ddtheta)
        tau_full = pin.rnea(
            self.model, self.data, q, v, a, self._tool_fext(f_tool)
        )
        # pin.rnea works in local frames only: it fills data.liMi but leaves
        # data.oMi stale, so recompose the world placements from liMi.
        pin.updateGlobalPlacements(self.model, self.data)
        j1 = self.arm_ids[0]
        # data.f[j1]: force exerted by the PZ body ON the arm, joint-1 axes,
        # about the joint-1 origin (= arm base origin, joint 1 has no offset
        # w.r.t. frame 0).  Rotate to world axes and flip the sign.
        R = self.data.oMi[j1].rotation
        f_on_arm = self.data.f[j1]
        f_base = -np.concatenate([R @ f_on_arm.linear, R @ f_on_arm.angular])
        tau = np.array(tau_full[self.arm_v_idx])
        tau_prism = np.array(
            [tau_full[self.model.joints[j].idx_v] for j in self.prismatic_ids]
        )
        scale = 1.0 + np.abs(f_base[:3]).max()
        assert np.allclose(
            tau_prism, -f_base[:3], atol=self.check_tol * scale, rtol=0.0
        ), (tau_prism, f_base)
        return tau, f_base

    def mass_matrix(self, p, theta) -> np.ndarray:
        """Full joint-space mass matrix (8, 8) (order X, Y, Z, th1..th5)."""
        q = self.q_of(p, theta)
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def energy(self, p, dp, theta, dtheta) -> tuple[float, float]:
        """``(kinetic, potential)`` energy of the arm [J] (scalars).

        Potential uses the dict's gravity, zero at the world origin:
        ``V = -sum_i m_i g . c_i``.
        """
        q = self.q_of(p, theta)
        v = self.q_of(dp, dtheta)
        kin = pin.computeKineticEnergy(self.model, self.data, q, v)
        pot = pin.computePotentialEnergy(self.model, self.data, q)
        return float(kin), float(pot)


def build_fixed_arm(robot: dict, gravity) -> tuple[pin.Model, pin.Data]:
    """The arm alone on a fixed base (5 revolute joints, the same placements and inertias), with
    ``gravity`` (3,): for algorithms on the arm whose base does not move (e.g. ``aba``; on a
    base accelerating by a, pass g - a)."""
    full = build(robot).model
    model = pin.Model()
    model.gravity = pin.Motion(np.asarray(gravity, dtype=float).reshape(3), np.zeros(3))
    parent = 0
    for j in range(4, full.njoints):                    # joints 4..8 are R1..R5
        parent = model.addJoint(parent, pin.JointModelRZ(), full.jointPlacements[j], f"R{j - 3}")
        model.appendBodyToJoint(parent, full.inertias[j], pin.SE3.Identity())
    return model, model.createData()


def build(robot: dict) -> Reference:
    """Build the Pinocchio reference from the parsed robot TOML dict."""
    serial = robot["serial"]
    L0 = float(serial["L0"])
    L3 = float(serial["L3"])
    links = list(serial.get("link") or [])
    links += [None] * (N_ARM - len(links))

    model = pin.Model()
    model.name = str(robot.get("robot", {}).get("name", "hybrid8"))
    gravity = robot.get("robot", {}).get("gravity", [0.0, 0.0, -9.81])
    model.gravity = pin.Motion(
        np.asarray(gravity, dtype=float).reshape(3), np.zeros(3)
    )

    # Platform translation: massless PX -> PY -> PZ along the world axes.
    parent = 0
    prismatic_ids = []
    for name, jm in (
        ("PX", pin.JointModelPX()),
        ("PY", pin.JointModelPY()),
        ("PZ", pin.JointModelPZ()),
    ):
        parent = model.addJoint(parent, jm, pin.SE3.Identity(), name)
        prismatic_ids.append(parent)

    # Arm: the fixed L0 offset goes into the placement of joint 1.
    arm_ids = []
    for i, ((alpha, a, d), link) in enumerate(zip(dh_rows(serial), links), 1):
        placement = pin.SE3(_rotx(alpha), _rotx(alpha) @ np.array([a, 0.0, d]))
        if i == 1:
            placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, L0])) * placement
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"R{i}")
        arm_ids.append(parent)
        model.appendBodyToJoint(parent, _link_inertia(link), pin.SE3.Identity())
        lims = (link or {}).get("limits")
        if lims is not None:
            iq = model.joints[parent].idx_q
            model.lowerPositionLimit[iq] = np.deg2rad(float(lims[0]))
            model.upperPositionLimit[iq] = np.deg2rad(float(lims[1]))

    tool_id = model.addFrame(
        pin.Frame(
            "tool",
            arm_ids[-1],
            pin.SE3(np.eye(3), np.array([L3, 0.0, 0.0])),
            pin.FrameType.OP_FRAME,
        )
    )
    assert model.nq == N_Q and model.nv == N_Q
    return Reference(
        model=model,
        data=model.createData(),
        L0=L0,
        prismatic_ids=tuple(prismatic_ids),
        arm_ids=tuple(arm_ids),
        tool_frame_id=tool_id,
    )
