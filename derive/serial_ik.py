"""Closed-form inverse kinematics of the 5R arm, every branch, derived from the DH chain; exact
at and near every singularity.

**5-D task** (:func:`serial_ik5_program`): a tool point P and a tool axis u (the tool frame's x
axis), in the arm's base frame. The derivation, each equation obtained from the symbolic
forward kinematics (module serial):

1. The tool point is the wrist centre moved along the tool axis by the tool offset (T_56 is a
   pure translation along x5), so the wrist centre is W = P - L3 u. The axis is divided by the
   sum of its absolute components before it is squared (no overflow or underflow for any finite
   axis), so that its length does not matter; only an axis too small for that (zero, or its
   absolute components summing to less than about the smallest normal number, 2^-1022 in
   double, where the reciprocal overflows) is refused BAD_ARGUMENT.
2. The wrist centre seen from frame 1 has no y component (``SerialArm.wrist_in_frame1``), so
   ``(RotZ(theta1)^T W)_y = -sin(theta1) W_x + cos(theta1) W_y = 0``: (cos, sin) theta1 is the
   direction of (W_x, W_y), computed exactly down to the last representable offset
   (:func:`direction`); two shoulder branches (the direction and its opposite).
3. ``|W|^2`` depends on theta3 only (``|W|^2 = L1^2 + L2^2 + 2 L1 L2 sin(theta3)`` after
   trigsimp): two elbow branches.
4. With theta1 and theta3 known, the x and z rows of ``RotZ(theta1)^T W = wrist_in_frame1`` are
   linear in (cos theta2, sin theta2): one theta2 per shoulder and elbow branch (Cramer's rule).
5. The tool axis in frame 3, v = R_03^T u, equals the first column of R_35 =
   (cos4 cos5, -sin5, sin4 cos5): sin5 = -v_y, cos5 = +-|(v_x, v_z)| (the wrist branches) and
   theta4 = atan2(v_z, v_x) (+ pi in wrist branch 1). Taking cos5 from |(v_x, v_z)| rather than
   sqrt(1 - v_y^2) keeps the reconstructed axis exact next to cos5 = 0.

**6-D task** (:func:`serial_ik6_branches_program`): a full pose T. The 5-DOF arm reaches T only
when T's tool z axis is perpendicular to joint 4's axis; then theta4 and theta5 follow from the
whole rotation R_35 = R_03^T R (theta4 from its z column, theta5 from its y row: no wrist
singularity at all), one wrist branch per position branch. Next to the position singularities
the tool point alone fixes one angle badly (theta3 at the stretched or folded elbow: an error of
sqrt(eps); theta1 with the wrist centre on joint 1's axis: undetermined), while the orientation
fixes it well unless the pose is at a true singularity of the 6-D task. Both estimates are
combined without a switch: as direction vectors weighted by their own conditioning (|cos theta3|
for the elbow from the tool point, |sin theta4| from the orientation; the wrist centre's distance
from joint 1's axis for the shoulder, the discriminant of the orientation equation), so the
better one dominates and every returned solution reproduces T to round-off.

Branches: index = shoulder + 2 elbow + 4 wrist, where shoulder 0 has the wrist centre in front of
joint 1 (cos1 W_x + sin1 W_y >= 0), elbow 0 has cos(theta3) >= 0, and wrist 0 has cos(theta5) >= 0.

Singular rule (every returned solution still exact): a free angle is returned as 0 in branch 0
of its pair and pi in branch 1: theta1 = 0 (shoulder 0) or pi (shoulder 1) when the wrist centre
is on joint 1's axis; theta4 = 0 (wrist 0) or pi (wrist 1) when the tool axis is along joint 4's
axis (5-D task; the 6-D task has no free wrist angle). At the stretched or folded elbow the two
elbow branches coincide (duplicates are returned, the count stays 8).
"""
from __future__ import annotations

import math

import sympy as sp

from .builder import Builder
from .program import Array, Program, SharedSteps, tolerance_symbol
from .serial import SerialArm
from .trig import (angle_plus_pi, cos_sin_symbols, pi_minus_angle, solve_cos_sin, to_cos_sin,
                   trig_linear_coefficients)

__all__ = ["serial_ik5_program", "serial_ik6_branches_program", "derive_ik5", "derive_ik6",
           "direction", "BRANCHES5", "BRANCHES6"]

BRANCHES5 = 8
BRANCHES6 = 4

#: Smallest weight of the tool point's estimate in the 6-D blends: sqrt of the epsilon of the
#: precision (TOLERANCES["IK6_FLOOR"]: 2^-26 in double, 2^-12 in float), the error of the tool
#: point's theta3 at the stretched elbow. Below it an orientation estimate is no better than its
#: round-off (a true 6-D singularity), and the tool point's value stands.
FLOOR = tolerance_symbol("IK6_FLOOR")
#: pi as the double nearest to it (a number every printer prints as a literal).
PI = sp.Float(math.pi)
#: The shoulder's floor: the tool point's direction of (W_x, W_y) carries no information at all
#: on joint 1's axis, so it only breaks ties there (the singular rule theta1 = 0 where neither
#: estimate says anything), at the level of the double epsilon.
EPS = sp.Rational(1, 2**52)


def _symbol(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


def _let(steps, name: str, expr):
    """A Let step ``name = expr`` (through the builder); returns the symbol."""
    return Builder(steps).let(name, expr)


def _resolve(steps, expr):
    return steps.resolve(expr) if isinstance(steps, SharedSteps) else sp.sympify(expr)


#: Directions (x, y) with (|x| + |y|) / 2 at or below this are taken as zero (the singular rule).
DIRECTION_FLOOR = sp.Integer(2) ** -100


def direction(x, y, name: str, steps):
    """Append the unit direction of (x, y) to ``steps``; returns (cos, sin) symbols.

    (x, y) is first divided by (|x| + |y|) / 2 (so that squaring can neither overflow nor lose
    digits to underflow), then normalised: exact for any finite (x, y) with (|x| + |y|) / 2 above
    DIRECTION_FLOOR (2^-100); at or below it the singular rule gives (1, 0), which moves a
    result by less than 1e-30."""
    halves = [_let(steps, f"{name}_half_{k}", sp.Abs(v) / 2) for k, v in enumerate((x, y))]
    scale = _let(steps, f"{name}_scale", halves[0] + halves[1])           # cannot overflow
    # A scale below DIRECTION_FLOOR (2^-100, about 7.9e-31, normal in float and double) counts
    # as zero: its reciprocal could overflow (a subnormal wrist offset gave NaN with status 0),
    # and taking the singular direction instead moves the result by less than 1e-30.
    safe = _let(steps, f"{name}_scale_safe",
                sp.Piecewise((scale, sp.Gt(scale, DIRECTION_FLOOR)), (DIRECTION_FLOOR, True)))
    inv = _let(steps, f"{name}_inv_scale", 1 / safe)
    xs = _let(steps, f"{name}_xs", x * inv)
    ys = _let(steps, f"{name}_ys", y * inv)
    norm = _let(steps, f"{name}_norm", sp.sqrt(xs**2 + ys**2))
    free = sp.Gt(scale, DIRECTION_FLOOR)
    c = _let(steps, f"cos_{name}", sp.Piecewise((xs / norm, free), (1, True)))
    s = _let(steps, f"sin_{name}", sp.Piecewise((ys / norm, free), (0, True)))
    return c, s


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


class _Model:
    """The pieces of the symbolic arm the IK reads, in cos/sin symbols (cached per arm)."""

    def __init__(self, arm: SerialArm):
        theta = arm.theta
        self.cos, self.sin = cos, sin = cos_sin_symbols("theta", 5)
        self.rot1 = to_cos_sin(arm.link_transforms[0][:3, :3], theta, cos, sin)
        self.wrist1 = to_cos_sin(arm.wrist_in_frame1, theta, cos, sin)
        self.r03 = to_cos_sin(arm.frames[3][:3, :3], theta, cos, sin)
        self.r35 = to_cos_sin((arm.link_transforms[3] * arm.link_transforms[4])[:3, :3], theta,
                              cos, sin)
        reach = sp.expand(sp.expand_trig(sp.trigsimp(sp.expand(sum(e**2 for e in arm.wrist_in_frame1)))))
        self.reach = to_cos_sin(reach, theta, cos, sin)
        assert self.reach.free_symbols.isdisjoint({cos[1], sin[1], *theta}), self.reach
        # The structure of R_35 that steps 5 (5-D) and the 6-D wrist rest on, read off the model.
        c4, s4, c5, s5 = cos[3], sin[3], cos[4], sin[4]
        r = self.r35
        assert (r[1, 0], r[1, 1], r[1, 2]) == (-s5, -c5, 0), r
        assert (r[0, 2], r[2, 2]) == (s4, -c4), r
        assert sp.expand(r[0, 0] - c4 * c5) == 0 and sp.expand(r[2, 0] - s4 * c5) == 0, r
        # theta2 and theta3 enter R_03, the wrist centre and joint 4's axis through theta2 and
        # theta23 = theta2 + theta3 only (joints 2 and 3 are parallel): the 6-D task solves for
        # theta23 directly.
        t23 = sp.Symbol("theta23", real=True)
        self.cos23, self.sin23 = _symbol("cos_theta23"), _symbol("sin_theta23")

        def in23(expr):
            expr = sp.expand(sp.expand_trig(sp.trigsimp(sp.expand(expr).subs(theta[2], t23 - theta[1]))))
            expr = to_cos_sin(expr, theta, cos, sin)
            return expr.xreplace({sp.cos(t23): self.cos23, sp.sin(t23): self.sin23})

        self.r03_23 = arm.frames[3][:3, :3].applyfunc(in23)
        self.wrist1_23 = arm.wrist_in_frame1.applyfunc(in23)
        self.z4_23 = arm.frames[4][:3, 2].applyfunc(in23)
        for e in list(self.r03_23) + list(self.wrist1_23) + list(self.z4_23):
            assert e.free_symbols.isdisjoint({cos[2], sin[2], *theta, t23}), e


_MODELS: dict = {}


def _model(arm: SerialArm) -> _Model:
    key = (arm.L1, arm.L2, arm.L3)
    if key not in _MODELS:
        _MODELS[key] = _Model(arm)
    return _MODELS[key]


def _unit_axis(axis, steps, name="axis"):
    """The unit tool axis, scaled before squaring (by a quarter of the sum of the absolute
    components: no overflow for any finite axis, no underflow), so the same for any length;
    BAD_ARGUMENT where the axis is zero, or so small that the reciprocal of the quarter sum
    overflows (then the scaled norm, in [4/sqrt3, 4] otherwise, is not below 5: inf or NaN).
    No tolerance: the same rule in float and double. Returns (3,) symbols."""
    # Each quarter is its own step, so that no common-subexpression pass can sum first.
    quarters = [_let(steps, f"{name}_quarter_{k}", sp.Abs(axis[k]) / 4) for k in range(3)]
    scale = _let(steps, f"{name}_scale", sum(quarters))          # cannot overflow
    Builder(steps).check(sp.Gt(scale, 0), "BAD_ARGUMENT")      # zero (inf passes)
    inv = _let(steps, f"{name}_inv_scale", 1 / scale)
    scaled = [_let(steps, f"{name}_scaled_{k}", axis[k] * inv) for k in range(3)]
    norm = _let(steps, f"{name}_norm", sp.sqrt(sum(s**2 for s in scaled)))   # in [4/sqrt3, 4]
    Builder(steps).check(sp.Lt(norm, 5), "BAD_ARGUMENT")     # 1/scale overflowed: inf or NaN
    inv_norm = _let(steps, f"{name}_inv_norm", 1 / norm)
    return [_let(steps, f"unit_{name}_{k}", scaled[k] * inv_norm) for k in range(3)]


def _position_branches(arm: SerialArm, point, unit, steps):
    """Steps 1-4: the wrist centre and, per (shoulder, elbow), cos/sin of theta1..theta3.

    Returns (wrist (3,) symbols, shoulder [(c1, s1)] x2, elbow [(c3, s3)] x2 plus |cos theta3|,
    theta2 {(sh, el): (c2, s2)}, frame-1 view of W as a function of (c1, s1))."""
    m = _model(arm)
    cos, sin = m.cos, m.sin
    wrist = [_let(steps, f"wrist_{k}", point[k] - arm.tool_offset * unit[k]) for k in range(3)]
    W = sp.Matrix(wrist)

    # 2. Shoulder: y of the wrist in frame 1 equals the derived (zero) y of wrist_in_frame1.
    in_frame1 = m.rot1.T * W
    eq1 = in_frame1[1] - m.wrist1[1]
    # Sign chosen so that branch 0 puts the wrist in front of the shoulder.
    A1, B1, C1 = trig_linear_coefficients(-eq1, cos[0], sin[0])
    assert C1 == 0, C1
    c1, s1 = direction(B1, -A1, "theta1", steps)
    shoulder = [(c1, s1), (-c1, -s1)]

    # 3. Elbow: |W|^2 = f(theta3).
    wrist_sq = _let(steps, "wrist_sq", sum(w**2 for w in wrist))
    A3, B3, C3 = trig_linear_coefficients(wrist_sq - m.reach, cos[2], sin[2])
    A3, B3, C3 = -A3, -B3, -C3
    elbow = solve_cos_sin(A3, B3, C3, "theta3", steps)

    theta2 = {}
    m_model = [[sp.expand(m.wrist1[k]).coeff(cos[1]), sp.expand(m.wrist1[k]).coeff(sin[1])]
               for k in (0, 2)]
    # cos3^2 + sin3^2 = 1 makes the determinant |W|^2, known: no work on it.
    det_model = sp.expand(sp.expand(
        (m_model[0][0] * m_model[1][1] - m_model[0][1] * m_model[1][0])
    ).subs(cos[2]**2, 1 - sin[2]**2))
    for sh in range(2):
        cs1, ss1 = shoulder[sh]
        for el in range(2):
            c3, s3 = elbow[el]
            tag = f"s{sh}e{el}"
            # 4. theta2 from the x and z rows, linear in cos2, sin2.
            lhs = in_frame1.xreplace({cos[0]: cs1, sin[0]: ss1})
            rows = [m.wrist1[k].xreplace({cos[2]: c3, sin[2]: s3}) - lhs[k] for k in (0, 2)]
            mm = [[sp.expand(r).coeff(cos[1]), sp.expand(r).coeff(sin[1])] for r in rows]
            rhs = [-sp.expand(r - mm[i][0] * cos[1] - mm[i][1] * sin[1]) for i, r in enumerate(rows)]
            det = _let(steps, f"det_theta2_{tag}", det_model.xreplace({cos[2]: c3, sin[2]: s3}))
            # det = |W|^2 (m^2), at most (L1 + L2)^2: singular relative to the arm's size
            Builder(steps).require(det, "SINGULAR", (arm.L1 + arm.L2)**2)
            c2 = _let(steps, f"cos_theta2_{tag}", (rhs[0] * mm[1][1] - mm[0][1] * rhs[1]) / det)
            s2 = _let(steps, f"sin_theta2_{tag}", (mm[0][0] * rhs[1] - rhs[0] * mm[1][0]) / det)
            theta2[sh, el] = (c2, s2)
    return wrist, shoulder, elbow, theta2, in_frame1, (B1, -A1)


def derive_ik5(arm: SerialArm, point, axis, steps: list, with_frames=False):
    """Append the 5-D IK steps for target (point (3,), axis (3,) expressions) to ``steps``.

    Returns ``(thetas, zaxes)``: thetas (8,) of 5-tuples of angle expressions, zaxes (8,) of
    (3,) tool z axes (R_05 e_z) when ``with_frames``.
    """
    m = _model(arm)
    cos, sin = m.cos, m.sin
    unit = _unit_axis(axis, steps)
    wrist, shoulder, elbow, theta2, _, _ = _position_branches(arm, point, unit, steps)
    angles: dict = {}
    thetas = [None] * BRANCHES5
    zaxes = [None] * BRANCHES5
    for sh in range(2):
        c1, s1 = shoulder[sh]
        for el in range(2):
            c3, s3 = elbow[el]
            c2, s2 = theta2[sh, el]
            tag = f"s{sh}e{el}"
            position = {cos[0]: c1, sin[0]: s1, cos[1]: c2, sin[1]: s2, cos[2]: c3, sin[2]: s3}
            # 5. Tool axis in frame 3 = first column of R_35 = (cos4 cos5, -sin5, sin4 cos5).
            r03 = m.r03.xreplace(position)
            v = [_let(steps, f"axis3_{k}_{tag}", (r03.T * sp.Matrix(unit))[k]) for k in range(3)]
            # wrist 0: cos5 = |(v_x, v_z)| >= 0, sin5 = -v_y; theta4 = atan2(v_z, v_x).
            c5 = _let(steps, f"cos_theta5_{tag}", sp.sqrt(v[0]**2 + v[2]**2))
            free = sp.Gt(_resolve(steps, c5), 0)
            theta5 = _angle(_resolve(steps, c5), _resolve(steps, -v[1]), angles)
            theta4 = _angle(_resolve(steps, v[0]), _resolve(steps, v[2]), angles)
            if with_frames:
                c4 = _let(steps, f"cos_theta4_{tag}", sp.Piecewise((v[0] / c5, free), (1, True)))
                s4 = _let(steps, f"sin_theta4_{tag}", sp.Piecewise((v[2] / c5, free), (0, True)))
            for wr in range(2):
                index = sh + 2 * el + 4 * wr
                # The other wrist branch flips cos5, hence the direction (cos4, sin4).
                t4 = theta4 if wr == 0 else angle_plus_pi(theta4)
                t5 = theta5 if wr == 0 else pi_minus_angle(theta5)
                t4 = sp.Piecewise((t4, free), (0 if wr == 0 else PI, True))
                thetas[index] = tuple(_angle(_resolve(steps, c), _resolve(steps, s_), angles)
                                      for c, s_ in ((c1, s1), (c2, s2), (c3, s3))) + (t4, t5)
                if with_frames:
                    sign = 1 if wr == 0 else -1
                    z5 = r03 * m.r35[:, 2].xreplace({cos[3]: sign * c4, sin[3]: sign * s4})
                    zaxes[index] = [_resolve(steps, z) for z in z5]
    return thetas, zaxes


def derive_ik6(arm: SerialArm, pose, steps: list):
    """Append the 6-D IK steps for a pose (16 row-major expressions of T) to ``steps``.

    Returns per position branch k = shoulder + 2 elbow (4,): (thetas (5,) angle expressions,
    branch index (the serial_ik5 index of the solution), deviation, distance):

    - deviation: |z.y3| + (|W.y1| + ||v| - L1|) / L1 of the returned solution, dimensionless:
      the tool z axis's component along joint 3's y axis (zero for a reachable pose: joint 4's
      axis is -y3 and the tool z axis is perpendicular to it), the wrist centre's distance from
      the arm plane and the elbow's closing error, relative to the upper arm. Zero (to round-off)
      exactly when the solution reproduces T; an upper bound of its orientation error and, times
      L1, of its wrist-centre error.
    - distance: the rotation about the tool axis (rad) between T and the nearest pose with the
      same tool point and axis that this position branch reaches (from the tool point and axis
      alone, as the 5-D task).
    """
    m = _model(arm)
    cos, sin = m.cos, m.sin
    T = sp.Matrix(4, 4, list(pose))
    point = list(T[:3, 3])
    y_axis, z_axis = T[:3, 1], T[:3, 2]
    unit = _unit_axis(list(T[:3, 0]), steps)
    x_axis = sp.Matrix(unit)
    wrist, shoulder, elbow, theta2, in_frame1, shoulder_dir = _position_branches(
        arm, point, unit, steps)
    # Lengths that make the blended direction vectors dimensionless.
    reach = arm.L1 + arm.L2
    results = []
    angles: dict = {}
    for k in range(BRANCHES6):
        sh, el = k & 1, k >> 1
        tag = f"s{sh}e{el}"
        c1p, s1p = shoulder[sh]
        c3p, s3p = elbow[el]
        c2p, s2p = theta2[sh, el]
        c23p = _let(steps, f"cos_theta23p_{tag}", c2p * c3p - s2p * s3p)
        s23p = _let(steps, f"sin_theta23p_{tag}", s2p * c3p + c2p * s3p)

        # Shoulder: the tool point gives (W_x, W_y) (weight: its length over L1 + L2); the
        # orientation gives z . z4(theta1, theta23) = 0, A cos1 + B sin1 = C, whose root nearest
        # the tool point's direction has weight D |cos3|, D = sqrt(A^2 + B^2 - C^2) (0 if
        # unreachable).
        z4 = m.z4_23.xreplace({m.cos23: c23p, m.sin23: s23p})
        A, B, C = trig_linear_coefficients(sp.expand((z_axis.T * z4)[0]), cos[0], sin[0])
        r2 = _let(steps, f"r2_shoulder_{tag}", A**2 + B**2)
        disc = _let(steps, f"disc_shoulder_{tag}", r2 - C**2)
        root = _let(steps, f"root_shoulder_{tag}",
                    sp.sqrt(sp.Piecewise((disc, sp.Gt(disc, 0)), (0, True))))
        # The orientation's theta1 rests on the tool point's theta23: weight it by |cos3| too.
        weight = _let(steps, f"weight_shoulder_{tag}",
                      sp.Piecewise((root * sp.Abs(c3p) / r2, sp.Gt(r2, 0)), (0, True)))
        roots = [((A * C + B * root) * weight, (B * C - A * root) * weight),
                 ((A * C - B * root) * weight, (B * C + A * root) * weight)]
        ux = [_let(steps, f"shoulder_root{j}_x_{tag}", roots[j][0]) for j in range(2)]
        uy = [_let(steps, f"shoulder_root{j}_y_{tag}", roots[j][1]) for j in range(2)]
        first = sp.Ge(ux[0] * c1p + uy[0] * s1p, ux[1] * c1p + uy[1] * s1p)
        sign = 1 if sh == 0 else -1
        qx = (sign * shoulder_dir[0] / reach + EPS * c1p
              + sp.Piecewise((ux[0], first), (ux[1], True)))
        qy = (sign * shoulder_dir[1] / reach + EPS * s1p
              + sp.Piecewise((uy[0], first), (uy[1], True)))
        c1, s1 = direction(qx, qy, f"theta1r_{tag}", steps)

        # Elbow: the tool point gives theta23 with weight |cos theta3|; the orientation gives
        # z . y3(theta1, theta23) = 0, a direction of (cos23, sin23) with weight |sin theta4|,
        # signed to agree with the tool point's.
        r03 = m.r03_23.xreplace({cos[0]: c1, sin[0]: s1})
        a23, b23, c23 = trig_linear_coefficients(sp.expand((z_axis.T * r03[:, 1])[0]),
                                                 m.cos23, m.sin23)
        assert c23 == 0, c23
        ox = _let(steps, f"orient23_x_{tag}", b23)
        oy = _let(steps, f"orient23_y_{tag}", -a23)
        agree = sp.Ge(ox * c23p + oy * s23p, 0)
        o_sign = sp.Piecewise((1, agree), (-1, True))
        weight3 = sp.Abs(c3p) + FLOOR
        c23, s23 = direction(o_sign * ox + weight3 * c23p, o_sign * oy + weight3 * s23p,
                             f"theta23r_{tag}", steps)

        # theta2 from the wrist centre given theta23: L1 (cos2, sin2) = (W1x, W1z) - L2 (...).
        lhs = in_frame1.xreplace({cos[0]: c1, sin[0]: s1})
        wrist1 = m.wrist1_23.xreplace({m.cos23: c23, m.sin23: s23})
        rows = [sp.expand(wrist1[j] - lhs[j]) for j in (0, 2)]
        coeff = [[r.coeff(cos[1]), r.coeff(sin[1])] for r in rows]
        assert coeff == [[arm.L1, 0], [0, arm.L1]], coeff
        vx = _let(steps, f"elbow_x_{tag}", -(rows[0] - arm.L1 * cos[1]))
        vz = _let(steps, f"elbow_z_{tag}", -(rows[1] - arm.L1 * sin[1]))
        c2, s2 = direction(vx, vz, f"theta2r_{tag}", steps)
        c3 = _let(steps, f"cos_theta3r_{tag}", c23 * c2 + s23 * s2)
        s3 = _let(steps, f"sin_theta3r_{tag}", s23 * c2 - c23 * s2)

        # The wrist: R_35 = R_03^T R, theta4 from its z column, theta5 from its y row.
        r03 = m.r03_23.xreplace({cos[0]: c1, sin[0]: s1, m.cos23: c23, m.sin23: s23})
        x3, y3, z3 = r03[:, 0], r03[:, 1], r03[:, 2]
        m02 = _let(steps, f"r35_02_{tag}", (x3.T * z_axis)[0])
        m22 = _let(steps, f"r35_22_{tag}", (z3.T * z_axis)[0])
        m10 = _let(steps, f"r35_10_{tag}", (y3.T * x_axis)[0])
        m11 = _let(steps, f"r35_11_{tag}", (y3.T * y_axis)[0])
        m12 = _let(steps, f"r35_12_{tag}", (y3.T * z_axis)[0])
        # R_35 = [[c4 c5, -c4 s5, s4], [-s5, -c5, 0], [s4 c5, -s4 s5, -c4]] (asserted in _Model).
        theta4 = sp.atan2(m02, -m22)
        theta5 = sp.atan2(-m10, -m11)
        wrist_branch = sp.Piecewise((1, sp.Gt(m11, 0)), (0, True))
        off_plane = sp.Abs(lhs[1] - m.wrist1[1])
        closing = sp.Abs(sp.sqrt(vx**2 + vz**2) - arm.L1)
        deviation = sp.Abs(m12) + (off_plane + closing) / arm.L1
        # The 5-D view: rotation about the tool axis to the reachable z of this position branch.
        y3p = m.r03_23.xreplace({cos[0]: c1p, sin[0]: s1p, m.cos23: c23p, m.sin23: s23p})[:, 1]
        distance = sp.atan2(sp.Abs((y3p.T * z_axis)[0]), sp.Abs((y3p.T * y_axis)[0]))
        thetas = tuple(_angle(_resolve(steps, c), _resolve(steps, s_), angles)
                       for c, s_ in ((c1, s1), (c2, s2), (c3, s3))) + (theta4, theta5)
        results.append((thetas, k + 4 * wrist_branch, deviation, distance))
    return results


def serial_ik5_program(arm: SerialArm, with_frames=False) -> Program:
    """The 5-D task IK: inputs point (3,), axis (3,) in the arm's base frame; output
    theta (8, 5) (branch index = shoulder + 2 elbow + 4 wrist) and, ``with_frames``, the tool
    z axis of each branch zaxis (8, 3). Returns 8 solutions or fails UNREACHABLE."""
    point = Array("point", (3,), "tool point in the arm's base frame, m")
    axis = Array("axis", (3,), "tool axis (tool frame x axis), base axes; any length, normalised "
                 "inside")
    theta = Array("theta", (8, 5), "joint angles per branch, rad; branch = shoulder + 2 elbow + 4 wrist",
                  flat=False)
    outputs = [theta]
    if with_frames:
        outputs.append(Array("zaxis", (8, 3), "tool frame z axis of each branch, base axes", flat=False))
    program = Program(
        name="serial_ik5_frames" if with_frames else "serial_ik5",
        doc=("Inverse kinematics of the arm for a tool point and tool axis: all eight branches "
             "(shoulder front/back, elbow cos(theta3) >= 0 / < 0, wrist cos(theta5) >= 0 / < 0), "
             "exact at singularities (a free angle is 0 in branch 0 of its pair, pi in branch 1)"
             + ("; also each branch's tool z axis" if with_frames else "")),
        inputs=[point, axis], outputs=outputs, solutions=8)
    program.steps = SharedSteps()
    thetas, zaxes = derive_ik5(arm, point.symbols(), axis.symbols(), program.steps, with_frames)
    builder = Builder(program.steps)
    for b, angles in enumerate(thetas):
        builder.output("theta", angles, start=5 * b)
    if with_frames:
        for b, z in enumerate(zaxes):
            builder.output("zaxis", z[:3], start=3 * b)
    return program


def serial_ik6_branches_program(arm: SerialArm) -> Program:
    """The 6-D task IK, one candidate per position branch: input T (16,) (arm-base frame);
    outputs theta (4, 5), branch (4,), deviation (4,), distance (4,) (see :func:`derive_ik6`).
    Fails NONFINITE, BAD_ARGUMENT (zero tool axis), UNREACHABLE (tool point out of reach) or
    OVERFLOW (a T so far from a rotation that a result would not be finite)."""
    T = Array("T", (4, 4), "tool pose in the arm's base frame, row-major")
    program = Program(
        name="serial_ik6_branches",
        doc=("Inverse kinematics of the arm for a full tool pose, one candidate per position "
             "branch k = shoulder + 2 elbow: theta[k] is exact when deviation[k] is round-off "
             "(the pose is reachable through that branch), exact also at every singularity; "
             "branch[k] is its serial_ik5 index k + 4 wrist; distance[k] is the rotation about "
             "the tool axis from T to the nearest pose with the same tool point and axis that "
             "branch k reaches"),
        inputs=[T],
        outputs=[Array("theta", (4, 5), "joint angles per position branch, rad", flat=False),
                 Array("branch", (4,), "serial_ik5 branch index of each row (0..7)"),
                 Array("deviation", (4,), "|z . y3| + (|W . y1| + elbow closing error) / L1 of "
                       "the row's solution, 1 (0 = T reproduced)"),
                 Array("distance", (4,), "rotation about the tool axis to the nearest reachable "
                       "pose with the same tool point and axis, rad")],
        solutions=4)
    # A T far from any rotation with entries near DBL_MAX (found by the fuzz run, seed 8) makes
    # inf - inf inside R_35: fail OVERFLOW rather than succeed with NaN.
    program.check_outputs = True
    program.steps = SharedSteps()
    builder = Builder(program.steps)
    for k, (thetas, branch, deviation, distance) in enumerate(
            derive_ik6(arm, T.symbols(), program.steps)):
        builder.output("theta", thetas, start=5 * k)
        builder.output("branch", [branch], start=k)
        builder.output("deviation", [deviation], start=k)
        builder.output("distance", [distance], start=k)
    return program
