"""Modified (Craig) Denavit-Hartenberg transforms, symbolic.

Convention (Craig, "Introduction to Robotics", ch. 3; the paper's Table I): the transform from
frame i-1 to frame i is ``RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)``;
joint i turns about z_i.

>>> import sympy as sp
>>> t = sp.Symbol("t")
>>> modified_dh(sp.pi / 2, 0, 0, t)[:3, :3]
Matrix([
[cos(t), -sin(t),  0],
[     0,       0, -1],
[sin(t),  cos(t),  0]])
"""
from __future__ import annotations

import sympy as sp

__all__ = ["modified_dh", "rot_x", "rot_z", "translation"]


def rot_x(angle) -> sp.Matrix:
    """(4, 4) homogeneous rotation about x."""
    c, s = sp.cos(angle), sp.sin(angle)
    return sp.Matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def rot_z(angle) -> sp.Matrix:
    """(4, 4) homogeneous rotation about z."""
    c, s = sp.cos(angle), sp.sin(angle)
    return sp.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def translation(x=0, y=0, z=0) -> sp.Matrix:
    """(4, 4) homogeneous translation."""
    return sp.Matrix([[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]])


def modified_dh(alpha, a, d, theta) -> sp.Matrix:
    """(4, 4) transform from frame i-1 to frame i for the row
    (alpha_{i-1}, a_{i-1}, d_i, theta_i)."""
    return rot_x(alpha) * translation(x=a) * rot_z(theta) * translation(z=d)
