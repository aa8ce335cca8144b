"""Closed-form inverse kinematics of the 5R arm, every branch, derived from the DH chain.

Task (5-D): a tool point P and a tool axis u (the tool frame's x axis), in the arm's base frame.
The derivation, each equation obtained from the symbolic forward kinematics (module serial):

1. The tool point is the wrist centre moved along the tool axis by the tool offset (T_56 is a
   pure translation along x5), so the wrist centre is W = P - L3 u.
2. The wrist centre seen from frame 1 has no y component (``SerialArm.wrist_in_frame1``), so
   ``(RotZ(theta1)^T W)_y = -sin(theta1) W_x + cos(theta1) W_y = 0``: two shoulder branches.
3. ``|W|^2`` depends on theta3 only (``|W|^2 = L1^2 + L2^2 + 2 L1 L2 sin(theta3)`` after
   trigsimp): two elbow branches.
4. With theta1 and theta3 known, the x and z rows of ``RotZ(theta1)^T W = wrist_in_frame1`` are
   linear in (cos theta2, sin theta2): one theta2 per shoulder and elbow branch (Cramer's rule).
5. The tool axis in frame 3, v = R_03^T u, equals the first column of R_35 =
   (cos4 cos5, -sin5, sin4 cos5): its y row gives two wrist branches for theta5, and the x and z
   rows give theta4.

Branches: index = shoulder + 2 elbow + 4 wrist, where shoulder 0 has the wrist centre in front of
joint 1 (cos1 W_x + sin1 W_y >= 0), elbow 0 has cos(theta3) >= 0, and wrist 0 has cos(theta5) >= 0.
At a singular configuration (wrist centre on joint 1's axis; tool axis along joint 4's axis) the
free angle is returned as 0: every returned solution is still exact.
"""
from __future__ import annotations

import sympy as sp

from .program import Array, Let, Normalize, Output, Program, Require, SharedSteps, Sqrt
from .serial import SerialArm
from .trig import (angle_plus_pi, cos_sin_symbols, pi_minus_angle, solve_cos_sin, to_cos_sin,
                   trig_linear_coefficients)

__all__ = ["serial_ik5_program", "BRANCHES5"]

BRANCHES5 = 8


def _branch_name(index: int) -> str:
    return f"b{index}"


def _angle(c, s, known: dict):
    """atan2(s, c), or, when (c, s) is (-c0, -s0) or (-c0, s0) of an angle already computed,
    that angle + pi or pi - that angle (no second atan2: the identity pays)."""
    for (c0, s0), angle in known.items():
        if c == c0 and s == s0:
            return angle
        if sp.expand(c + c0) == 0 and sp.expand(s + s0) == 0:
            return angle_plus_pi(angle)
        if sp.expand(c + c0) == 0 and sp.expand(s - s0) == 0:
            return pi_minus_angle(angle)
        if c == c0 and sp.expand(s + s0) == 0:
            return -angle
    angle = sp.atan2(s, c)
    known[(c, s)] = angle
    return angle


def derive_ik5(arm: SerialArm, point, axis, steps: list, with_frames=False):
    """Append the IK steps for target (point (3,), axis (3,) expressions) to ``steps``.

    Returns ``(thetas, zaxes)``: thetas (8,) of 5-tuples of angle expressions (atan2 of the
    derived cos and sin), zaxes (8,) of (3,) tool z axes (R_05 e_z) when ``with_frames``.
    """
    theta = arm.theta
    cos, sin = cos_sin_symbols("theta", 5)

    # Unit tool axis (any non-zero vector is accepted and normalised).
    norm = sp.Symbol("axis_norm", real=True)
    steps.append(Sqrt(norm, sum(a**2 for a in axis), 1, "BAD_ARGUMENT"))
    steps.append(Require(norm, "BAD_ARGUMENT"))
    unit = [sp.Symbol(f"unit_axis_{k}", real=True) for k in range(3)]
    for k in range(3):
        steps.append(Let(unit[k], axis[k] / norm))

    # 1. Wrist centre.
    wrist = [sp.Symbol(f"wrist_{k}", real=True) for k in range(3)]
    for k in range(3):
        steps.append(Let(wrist[k], point[k] - arm.tool_offset * unit[k]))
    W = sp.Matrix(wrist)

    # 2. Shoulder: y of the wrist in frame 1 equals the derived (zero) y of wrist_in_frame1.
    rot1 = to_cos_sin(arm.link_transforms[0][:3, :3], theta, cos, sin)
    in_frame1 = rot1.T * W
    eq1 = in_frame1[1] - arm.wrist_in_frame1[1]
    # Sign chosen so that branch 0 puts the wrist in front of the shoulder.
    A1, B1, C1 = trig_linear_coefficients(-eq1, cos[0], sin[0])
    shoulder = solve_cos_sin(A1, B1, C1, "theta1", steps)

    # 3. Elbow: |W|^2 = f(theta3).
    reach = sp.expand(sp.expand_trig(sp.trigsimp(sp.expand(sum(e**2 for e in arm.wrist_in_frame1)))))
    reach = to_cos_sin(reach, theta, cos, sin)
    assert reach.free_symbols.isdisjoint({cos[1], sin[1], *theta}), reach
    wrist_sq = sp.Symbol("wrist_sq", real=True)
    steps.append(Let(wrist_sq, sum(w**2 for w in wrist)))
    A3, B3, C3 = trig_linear_coefficients(wrist_sq - reach, cos[2], sin[2])
    A3, B3, C3 = -A3, -B3, -C3
    elbow = solve_cos_sin(A3, B3, C3, "theta3", steps)

    angles: dict = {}
    thetas = [None] * BRANCHES5
    zaxes = [None] * BRANCHES5
    frame1_model = to_cos_sin(arm.wrist_in_frame1, theta, cos, sin)
    r35 = to_cos_sin((arm.link_transforms[3] * arm.link_transforms[4])[:3, :3], theta, cos, sin)
    r03_model = to_cos_sin(arm.frames[3][:3, :3], theta, cos, sin)
    for sh in range(2):
        c1, s1 = shoulder[sh]
        for el in range(2):
            c3, s3 = elbow[el]
            tag = f"s{sh}e{el}"
            # 4. theta2 from the x and z rows, linear in cos2, sin2.
            lhs = in_frame1.xreplace({cos[0]: c1, sin[0]: s1})
            rows = [frame1_model[k].xreplace({cos[2]: c3, sin[2]: s3}) - lhs[k] for k in (0, 2)]
            m = [[sp.expand(r).coeff(cos[1]), sp.expand(r).coeff(sin[1])] for r in rows]
            m_model = [[sp.expand(frame1_model[k]).coeff(cos[1]), sp.expand(frame1_model[k]).coeff(sin[1])]
                       for k in (0, 2)]
            rhs = [-sp.expand(r - m[i][0] * cos[1] - m[i][1] * sin[1]) for i, r in enumerate(rows)]
            det = sp.Symbol(f"det_theta2_{tag}", real=True)
            # cos3^2 + sin3^2 = 1 makes the determinant |W|^2, known: no work on it.
            det_model = sp.expand(sp.expand(
                (m_model[0][0] * m_model[1][1] - m_model[0][1] * m_model[1][0])
            ).subs(cos[2]**2, 1 - sin[2]**2))
            steps.append(Let(det, det_model.xreplace({cos[2]: c3, sin[2]: s3})))
            steps.append(Require(det, "SINGULAR"))
            c2 = sp.Symbol(f"cos_theta2_{tag}", real=True)
            s2 = sp.Symbol(f"sin_theta2_{tag}", real=True)
            steps.append(Let(c2, (rhs[0] * m[1][1] - m[0][1] * rhs[1]) / det))
            steps.append(Let(s2, (m[0][0] * rhs[1] - rhs[0] * m[1][0]) / det))
            position = {cos[0]: c1, sin[0]: s1, cos[1]: c2, sin[1]: s2, cos[2]: c3, sin[2]: s3}
            # 5. Tool axis in frame 3.
            r03 = r03_model.xreplace(position)
            v = [sp.Symbol(f"axis3_{k}_{tag}", real=True) for k in range(3)]
            for k in range(3):
                steps.append(Let(v[k], (r03.T * sp.Matrix(unit))[k]))
            x5 = r35[:, 0]
            eq5 = x5[1] - v[1]           # depends on theta5 only
            A5, B5, C5 = trig_linear_coefficients(eq5, cos[4], sin[4])
            A5, B5, C5 = -A5, -B5, -C5
            wrist_branches = solve_cos_sin(A5, B5, C5, f"theta5_{tag}", steps, "UNREACHABLE")
            for wr in range(2):
                c5, s5 = wrist_branches[wr]
                index = sh + 2 * el + 4 * wr
                # theta4: x5 rows 0 and 2 are (cos4, sin4) times cos5.
                num_c = sp.expand(x5[0]).coeff(cos[3]).xreplace({cos[4]: c5, sin[4]: s5})
                num_s = sp.expand(x5[2]).coeff(sin[3]).xreplace({cos[4]: c5, sin[4]: s5})
                if wr == 0:
                    c4 = sp.Symbol(f"cos_theta4_{_branch_name(index)}", real=True)
                    s4 = sp.Symbol(f"sin_theta4_{_branch_name(index)}", real=True)
                    steps.append(Normalize(c4, s4, v[0] * num_c, v[2] * num_s))
                    first = (c4, s4, num_c, num_s)
                else:
                    # The other wrist branch flips cos5, hence the direction (cos4, sin4).
                    assert sp.expand(num_c + first[2]) == 0 and sp.expand(num_s + first[3]) == 0
                    c4, s4 = -first[0], -first[1]
                resolve = steps.resolve if isinstance(steps, SharedSteps) else sp.sympify
                thetas[index] = tuple(_angle(resolve(c), resolve(s_), angles) for c, s_ in
                                      ((c1, s1), (c2, s2), (c3, s3), (c4, s4), (c5, s5)))
                if with_frames:
                    z5 = r03 * r35[:, 2].xreplace({cos[3]: c4, sin[3]: s4})
                    zaxes[index] = [resolve(z) for z in z5]
    return thetas, zaxes


def serial_ik5_program(arm: SerialArm, with_frames=False) -> Program:
    """The 5-D task IK: inputs point (3,), axis (3,) in the arm's base frame; output
    theta (8, 5) (branch index = shoulder + 2 elbow + 4 wrist) and, ``with_frames``, the tool
    z axis of each branch zaxis (8, 3). Returns 8 solutions or fails UNREACHABLE."""
    point = Array("point", (3,), "tool point in the arm's base frame, m")
    axis = Array("axis", (3,), "tool axis (tool frame x axis), base axes; normalised inside")
    theta = Array("theta", (8, 5), "joint angles per branch, rad; branch = shoulder + 2 elbow + 4 wrist",
                  flat=False)
    outputs = [theta]
    if with_frames:
        outputs.append(Array("zaxis", (8, 3), "tool frame z axis of each branch, base axes", flat=False))
    program = Program(
        name="serial_ik5_frames" if with_frames else "serial_ik5",
        doc=("Inverse kinematics of the arm for a tool point and tool axis: all eight branches "
             "(shoulder front/back, elbow cos(theta3) >= 0 / < 0, wrist cos(theta5) >= 0 / < 0)"
             + ("; also each branch's tool z axis (used by the 6-D task)" if with_frames else "")),
        inputs=[point, axis], outputs=outputs, solutions=8)
    program.steps = SharedSteps()
    thetas, zaxes = derive_ik5(arm, point.symbols(), axis.symbols(), program.steps, with_frames)
    for b, angles in enumerate(thetas):
        for j, angle in enumerate(angles):
            program.steps.append(Output("theta", 5 * b + j, angle))
    if with_frames:
        for b, z in enumerate(zaxes):
            for k in range(3):
                program.steps.append(Output("zaxis", 3 * b + k, z[k]))
    return program
