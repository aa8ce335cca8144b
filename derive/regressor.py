"""The inverse dynamics written linear in the inertial parameters: the standard regressor of
the arm on its translating platform and of the whole hybrid robot (Khalil & Dombre, "Modeling,
Identification and Control of Robots", ch. 12; Atkeson, An & Hollerbach 1986).

Standard parameters, per arm link i in DH frame i, in Pinocchio's order
(``Inertia.toDynamicParameters``): ``m_i, mx_i, my_i, mz_i`` (mass, first moment m c) and
``XX_i, XY_i, YY_i, XZ_i, YZ_i, ZZ_i`` (rotational inertia about the frame origin,
J = I_C + m S(c)^T S(c), the tensor's entries). The wrench of link i about its frame origin
(w, dw, dv of the origin from the outward recursion of :mod:`hybrid8.rnea`, gravity folded in)
is linear in them:

    F = m dv + dw x h + w x (w x h),      N = J dw + w x (J w) + h x dv,      h = m c.

Each parameter's column is its coefficient wrench, carried inward (f' = R f, n' = R n + P x f');
its z moment at joint j <= i is the column's entry in row j, and its force at the arm base,
rotated into base axes, is minus the column of the force the arm exerts on the platform.
The parallel robot's lumped model (:mod:`hybrid8.lagrange`) is linear in ``m_p, m_a, m_b``;
the whole robot's actuator rows follow from Q = E_phi - jphi o lambda with
lambda = (dGamma/dp)^-T (E_p - F_P), all of it linear in the 53 parameters.

The base (identifiable) parameters are chosen in :mod:`hybrid8.base_parameters`.
"""
from __future__ import annotations

import functools

import sympy as sp

from .builder import Builder
from .kinematics import exact, parallel_of
from .lagrange import LEGS, LumpedModel, _mode, motion_steps
from .rnea import ArmDynamics, _link_frames, outward_steps
from .robot import Robot
from .serial import JOINTS

__all__ = ["LINK_PARAMETERS", "PARALLEL_PARAMETERS", "standard_parameter_names", "symbolic_mass_model",
           "standard_parameter_values", "arm_regressor_steps", "hybrid_regressor_steps"]

#: The ten standard parameters of a link, in Pinocchio's order.
LINK_PARAMETERS = ("m", "mx", "my", "mz", "XX", "XY", "YY", "XZ", "YZ", "ZZ")
#: The parallel robot's lumped masses.
PARALLEL_PARAMETERS = ("m_p", "m_a", "m_b")


def standard_parameter_names(whole: bool) -> list[str]:
    """(50,) names of the arm's standard parameters (``m_1 ... ZZ_5``), then for the whole
    robot (``whole``) the 3 parallel masses: (53,)."""
    names = [f"{p}_{i + 1}" for i in range(JOINTS) for p in LINK_PARAMETERS]
    return names + list(PARALLEL_PARAMETERS) if whole else names


def standard_parameter_values(robot: Robot, whole: bool) -> list[sp.Rational]:
    """The robot file's standard parameters, exact ((50,) or (53,) as the names)."""
    model = ArmDynamics(robot)
    values = []
    for m, h, J in zip(model.masses, model.firsts, model.origin_inertias):
        values += [m, h[0], h[1], h[2], J[0, 0], J[0, 1], J[1, 1], J[0, 2], J[1, 2], J[2, 2]]
    if whole:
        p = robot.parallel
        values += [exact(p.m_p), exact(p.m_a), exact(p.m_b)]
    return [sp.sympify(v) for v in values]


def _link_columns(w, dw, dv):
    """(10,) coefficient wrenches (f (3, 1), n (3, 1)) of one link's standard parameters."""
    z3 = sp.zeros(3, 1)
    e = [sp.Matrix([1, 0, 0]), sp.Matrix([0, 1, 0]), sp.Matrix([0, 0, 1])]
    columns = [(dv, z3)]                                        # m
    for k in range(3):                                          # mx, my, mz
        h = e[k]
        columns.append((dw.cross(h) + w.cross(w.cross(h)), h.cross(dv)))
    for r, c in ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)):  # XX XY YY XZ YZ ZZ
        J = sp.zeros(3, 3)
        J[r, c] = J[c, r] = 1
        columns.append((z3, J * dw + w.cross(J * w)))
    return columns


def arm_regressor_steps(model: ArmDynamics, theta, dtheta, ddtheta, base_acc, build: Builder,
                        prefix: str = "rg_", trig=None):
    """Append the steps of the arm's standard regressor; return (Y (5, 50), F (3, 50)) with
    Y tau-rows and F the force the arm exerts on the platform (base axes), both linear maps of
    the standard parameters (:func:`standard_parameter_names`)."""
    emit = build.with_prefix(prefix)
    cos, sin = emit.cos_sin("theta", theta) if trig is None else trig
    frames = _link_frames(model.arm, cos, sin)
    Y = sp.zeros(JOINTS, 10 * JOINTS)
    F = sp.zeros(3, 10 * JOINTS)
    for i, (w, dw, dv) in enumerate(outward_steps(model, frames, dtheta, ddtheta, base_acc,
                                                  emit)):
        for p, (f, n) in enumerate(_link_columns(w, dw, dv)):
            column = 10 * i + p
            tag = f"{LINK_PARAMETERS[p]}{i + 1}"
            f = emit.vector(f"f{i + 1}_{tag}", f)
            n = emit.vector(f"n{i + 1}_{tag}", n)
            Y[i, column] = n[2]
            for j in reversed(range(i)):                        # carry into frame j + 1
                R, P = frames[j + 1]
                f = emit.vector(f"f{j + 1}_{tag}", R * f)
                n = emit.vector(f"n{j + 1}_{tag}", R * n + P.cross(f))
                Y[j, column] = n[2]
            R, _ = frames[0]
            force = -(R * f)
            for r in range(3):
                F[r, column] = emit.name(f"fb{r}_{tag}", force[r])
    return Y, F


@functools.lru_cache(maxsize=8)
def symbolic_mass_model(robot: Robot) -> LumpedModel:
    """The lumped model with the robot's geometry and gravity and symbolic masses."""
    return LumpedModel(parallel_of(robot), None, None, None, [exact(x) for x in robot.gravity])


def hybrid_regressor_steps(robot: Robot, q, dq, ddq, build: Builder, prefix: str = "hr_"):
    """Append the steps of the whole robot's standard regressor at (8,) q, dq, ddq; return
    (Y (8, 53), the platform :class:`~hybrid8.lagrange.Motion`): rows Q1..Q3, tau1..tau5,
    columns :func:`standard_parameter_names` (whole)."""
    from .lagrange import lumped_model
    model = lumped_model(robot)
    motion = motion_steps(model, _mode(robot), q[:3], dq[:3], ddq[:3], build, prefix="pm_")
    Y_arm, F = arm_regressor_steps(ArmDynamics(robot), q[3:], dq[3:], ddq[3:], motion.ddp, build)
    emit = build.with_prefix(prefix)
    symbolic = symbolic_mass_model(robot)
    masses = [symbolic.m_p, symbolic.m_a, symbolic.m_b]

    def fold(expr):
        return sp.expand(sp.expand(expr).xreplace(motion.trig).xreplace(motion.sub))

    # lambda = adj(Jp)^T (E_p - F_P) / det;  Q_i = E_phi_i - jphi_i lambda_i
    adj_t = motion.adj.T
    Y = sp.zeros(8, 10 * JOINTS + 3)
    Y[3:, :10 * JOINTS] = Y_arm
    for c in range(10 * JOINTS):
        column = F[:, c]
        if all(x == 0 for x in column):
            continue
        lam = [emit.name(f"lam{i}_{c}", -(adj_t[i, :] * column)[0] * motion.inv)
               for i in range(LEGS)]
        for i in range(LEGS):
            Y[i, c] = sp.expand(-motion.jphi[i] * lam[i])
    for k, mass in enumerate(masses):
        lhs = [emit.name(f"e{j}_{mass}", fold(sp.diff(symbolic.lhs[j], mass))) for j in range(6)]
        residual = sp.Matrix(lhs[3:])
        for i in range(LEGS):
            lam = (adj_t[i, :] * residual)[0] * motion.inv
            Y[i, 10 * JOINTS + k] = emit.name(f"y{i}_{mass}", lhs[i] - motion.jphi[i] * lam)
    return Y, motion
