"""The 5R arm, symbolic: modified-DH link transforms, forward kinematics, geometric Jacobian.

Paper Table I, rows (alpha_{i-1}, a_{i-1}, d_i, theta_i):
(0, 0, 0, t1), (+90deg, 0, 0, t2), (0, L1, 0, t3), (+90deg, 0, L2, t4), (+90deg, 0, 0, t5), and the
tool frame 6 = (0, L3, 0, 0). The arm's base frame 0 is the platform frame moved by L0 along z.

>>> arm = SerialArm()
>>> arm.tool_pose.shape, arm.jacobian.shape
((4, 4), (6, 5))
>>> import sympy as sp
>>> sp.simplify(arm.wrist_in_frame1[1])   # the wrist stays in joint 1's x-z plane
0
"""
from __future__ import annotations

from functools import cached_property

import sympy as sp

from .dh import modified_dh

__all__ = ["SerialArm", "JOINTS"]

JOINTS = 5


class SerialArm:
    """Symbolic arm. ``theta``: (5,) joint symbols; ``L1, L2, L3``: symbols by default, or the
    robot's numbers (exact rationals) to fold the geometry in."""

    def __init__(self, L1=None, L2=None, L3=None):
        self.L1 = sp.Symbol("L1", positive=True) if L1 is None else sp.sympify(L1)
        self.L2 = sp.Symbol("L2", positive=True) if L2 is None else sp.sympify(L2)
        self.L3 = sp.Symbol("L3", positive=True) if L3 is None else sp.sympify(L3)
        self.theta = sp.symbols("theta1:6", real=True)

    @property
    def dh_table(self) -> list[tuple]:
        """(6,) rows (alpha_{i-1}, a_{i-1}, d_i, theta_i), the last one the fixed tool frame."""
        t1, t2, t3, t4, t5 = self.theta
        half = sp.pi / 2
        return [(0, 0, 0, t1), (half, 0, 0, t2), (0, self.L1, 0, t3),
                (half, 0, self.L2, t4), (half, 0, 0, t5), (0, self.L3, 0, 0)]

    @cached_property
    def link_transforms(self) -> list[sp.Matrix]:
        """(6,) of (4, 4): T_{i-1,i} for i = 1..6 (6 = tool)."""
        return [modified_dh(*row) for row in self.dh_table]

    @cached_property
    def frames(self) -> list[sp.Matrix]:
        """(7,) of (4, 4): T_{0,i} for i = 0..6, in the arm's base frame (T_00 = I)."""
        out = [sp.eye(4)]
        for link in self.link_transforms:
            out.append((out[-1] * link).applyfunc(sp.expand))
        return out

    @property
    def tool_pose(self) -> sp.Matrix:
        """(4, 4) T_06: the tool frame in the arm's base frame; its x axis is the tool axis."""
        return self.frames[6]

    @property
    def tool_offset(self) -> sp.Expr:
        """Distance from the wrist centre (origin of frames 4 and 5) to the tool point, along the
        tool axis: read off T_56, which must be a pure translation along x5."""
        t56 = self.link_transforms[5]
        assert t56[:3, :3] == sp.eye(3) and t56[1, 3] == 0 and t56[2, 3] == 0
        return t56[0, 3]

    @cached_property
    def wrist_in_frame1(self) -> sp.Matrix:
        """(3,) the wrist centre (origin of frame 4) in frame 1: a function of theta2, theta3."""
        t = self.link_transforms[1] * self.link_transforms[2] * self.link_transforms[3]
        return t[:3, 3].applyfunc(sp.expand)

    @cached_property
    def jacobian(self) -> sp.Matrix:
        """(6, 5) geometric Jacobian of the tool point in the base axes: rows 0-2 the linear
        velocity, rows 3-5 the angular velocity; column i = (z_i x (o_6 - o_i), z_i)."""
        tool = self.frames[6][:3, 3]
        cols = []
        for i in range(1, JOINTS + 1):
            z = self.frames[i][:3, 2]
            o = self.frames[i][:3, 3]
            cols.append(sp.Matrix.vstack(z.cross(tool - o), z).applyfunc(sp.expand))
        return sp.Matrix.hstack(*cols)
