"""The arm's joint-space mass matrix by the composite-rigid-body algorithm (Featherstone,
"Rigid Body Dynamics Algorithms", ch. 6; Walker & Orin 1982), derived symbolically, and its
coupling to the translating platform.

Frames are the modified-DH frames of :class:`hybrid8.serial.SerialArm`, link data as in
:mod:`hybrid8.rnea`. For link i, in frame i about its origin: mass m_i, first moment
h_i = m_i c_i, rotational inertia J_i = I_Ci + m_i S(c_i)^T S(c_i) (S(x) y = x x y). The
composite body i..5 (links i to 5 rigidly joined) is built from the tip inward, moving the
composite of i+1..5 from frame i+1 into frame i with R = R_{i,i+1}, P = P_{i,i+1}:

    m^c_i = m_i + m^c_{i+1}
    h^c_i = h_i + R h^c_{i+1} + m^c_{i+1} P
    J^c_i = J_i + R J^c_{i+1} R^T + m^c_{i+1} S(P)^T S(P) + S(P)^T S(R h^c_{i+1})
            + S(R h^c_{i+1})^T S(P)

(the parallel-axis theorem written with the first moment, no division). A unit acceleration of
joint k with every rate zero accelerates the composite k..5 only: the wrench at frame k's origin
is f = z x h^c_k, n = J^c_k z. Carried inward (f' = R f, n' = R n + P x f'), its z moment at
each frame j <= k is M[j, k]; at the arm base, rotated into base axes, its force is column k of
the platform coupling M_pθ = d(linear momentum of the arm)/d(dtheta). The platform's own block
is the arm's total mass times the identity, so the arm on the platform has the kinetic energy

    T = 1/2 [dp; dtheta]^T [[m I, M_pθ], [M_pθ^T, M]] [dp; dtheta].

The result is checked against Pinocchio's ``crba`` and against the Newton-Euler recursion
(M ddtheta + h = serial_rnea) in validate/test_arm_control.py; it is a second derivation of the
same physics, not a rewrite of :mod:`hybrid8.rnea`.
"""
from __future__ import annotations

import sympy as sp

from .builder import Builder
from .rnea import ArmDynamics, _link_frames
from .serial import JOINTS

__all__ = ["ArmMassMatrix", "crba_steps", "symmetric_matrix"]


def _skew_product_sum(p: sp.Matrix, x: sp.Matrix) -> sp.Matrix:
    """S(p)^T S(x) + S(x)^T S(p) = 2 (p . x) E - x p^T - p x^T, (3, 3)."""
    return 2 * (p.T * x)[0] * sp.eye(3) - x * p.T - p * x.T


class ArmMassMatrix:
    """The symbols of :func:`crba_steps`: ``M`` (5, 5) the arm's joint-space mass matrix,
    ``coupling`` (3, 5) M_pθ in base axes, ``total_mass`` the arm's mass (a number)."""

    def __init__(self, M, coupling, total_mass):
        self.M, self.coupling, self.total_mass = M, coupling, total_mass


def symmetric_matrix(emit: Builder, name: str, matrix: sp.Matrix) -> sp.Matrix:
    """A symmetric (3, 3) matrix with its 6 distinct entries (of the upper triangle of
    ``matrix``) named ``{name}{r}{c}``, r <= c."""
    entries = {}
    for r in range(3):
        for c in range(r, 3):
            entries[(r, c)] = entries[(c, r)] = emit.name(f"{name}{r}{c}", matrix[r, c])
    return sp.Matrix(3, 3, lambda r, c: entries[(r, c)])


def crba_steps(model: ArmDynamics, theta, steps, prefix: str = "cr_",
               trig=None) -> ArmMassMatrix:
    """Append the composite-rigid-body steps for joint angles ``theta`` ((5,) expressions);
    return the :class:`ArmMassMatrix` of step symbols. ``trig``: the (cos, sin) symbols of
    ``theta`` if already computed (else one CosSin step)."""
    emit = Builder.of(steps).with_prefix(prefix)
    cos, sin = emit.cos_sin("theta", theta) if trig is None else trig
    frames = _link_frames(model.arm, cos, sin)
    z = sp.Matrix([0, 0, 1])
    masses, firsts, inertias = [], [], []
    for i in reversed(range(JOINTS)):
        m, h, J = model.masses[i], model.firsts[i], model.origin_inertias[i]
        if masses:
            R, P = frames[i + 1]                       # T_{i+1, i+2}
            m_next, h_next, J_next = masses[0], firsts[0], inertias[0]
            rh = R * h_next
            m = m + m_next
            h = h + rh + m_next * P
            J = J + R * J_next * R.T + m_next * ((P.T * P)[0] * sp.eye(3) - P * P.T) \
                + _skew_product_sum(P, rh)
        masses.insert(0, m)
        firsts.insert(0, emit.vector(f"hc{i + 1}", h))
        inertias.insert(0, symmetric_matrix(emit, f"Jc{i + 1}_", J))
    M = [[None] * JOINTS for _ in range(JOINTS)]
    coupling = [[None] * JOINTS for _ in range(3)]
    for k in range(JOINTS):
        f = emit.vector(f"f{k + 1}_{k + 1}", z.cross(firsts[k]))
        n = emit.vector(f"n{k + 1}_{k + 1}", inertias[k] * z)
        M[k][k] = n[2]
        for j in reversed(range(k)):                   # carry into frame j + 1
            R, P = frames[j + 1]
            f = emit.vector(f"f{j + 1}_{k + 1}", R * f)
            n = emit.vector(f"n{j + 1}_{k + 1}", R * n + P.cross(f))
            M[j][k] = M[k][j] = n[2]
        R, _ = frames[0]
        force = emit.vector(f"fb_{k + 1}", R * f)
        for r in range(3):
            coupling[r][k] = force[r]
    return ArmMassMatrix(sp.Matrix(M), sp.Matrix(coupling), masses[0])
