"""Tsai's 3-DOF translational parallel robot (paper §II, eq. 37), symbolic.

Leg i sits at angle beta_i on the base. Its input joint A_i = r u_i (u_i = (cos beta_i,
sin beta_i, 0)); the input link of length a turns by phi_i from the base plane, so the elbow is
B_i = A_i + a (cos phi_i u_i + sin phi_i z); the parallelogram rods of length b join B_i to the
platform joint C_i = p + h u_i, the platform keeping its orientation. Constraint (eq. 37):

    Gamma_i = |C_i - B_i|^2 - b^2 = 0.

Inverse kinematics (p given): Gamma_i is linear in (cos phi_i, sin phi_i),
A cos phi + B sin phi = C, two branches per leg: branch 0 = g - d (the elbow below the line
A_i C_i), branch 1 = g + d (above it); all 8 combinations, leg i's branch = bit i.

Forward kinematics (phi given): the intersection of three spheres of radius b about
S_i = B_i - h u_i. Gamma_1 - Gamma_2 and Gamma_1 - Gamma_3 are linear in p and give X and Y as
linear functions of Z; Gamma_1 then is a quadratic in Z. Mode +1 takes the larger root.

Every singularity test of the generated code is relative to the robot's size (``Require`` and
the FK's Newton check take a scale): a divisor of unit m^k is compared with TINY times its size
away from the singularity: a power of ``size`` = |r - h| + a + b (the FK's spheres have
centres S_i = B_i - h u_i within |r - h| + a of the axis and radius b, so the platform moves
within that distance; the 2x2 determinant's rows are differences of the centres, of size
|r - h| + a), of ``2 b`` (the rows of dGamma/dp are 2 (C_i - B_i), of length 2 b on the
constraint) or of ``2 a (a + b)`` (the bound of |(A, B)| in a leg's IK equation). Not
a + b + r + h: with r = h = 100 m and a = b = 1 mm the mechanism moves by millimetres, and
TINY times (200 m)^2 refused it everywhere in float. Scaling every length by k scales each divisor and
its threshold alike, so a robot of 1 mm and one of 100 m fail at the same configurations.

>>> robot = ParallelRobot()
>>> sp.expand(robot.constraints[0] - robot.paper_constraint(0))
0
"""
from __future__ import annotations

import functools
from functools import cached_property

import sympy as sp

from .builder import Builder
from .trig import solve_cos_sin, trig_linear_coefficients

__all__ = ["ParallelRobot", "LEGS"]

LEGS = 3


@functools.lru_cache(maxsize=16)
def _jacobian_phi(a, b, r, h, beta) -> sp.Matrix:
    robot = ParallelRobot(a, b, r, h, beta)
    jac = sp.Matrix(robot.constraints).jacobian(sp.Matrix(robot.phi))
    return sp.ImmutableMatrix(jac.applyfunc(lambda e: sp.factor(sp.trigsimp(sp.expand(e)))))


class ParallelRobot:
    """Symbolic parallel robot. Geometry a, b, r, h and beta (radians, (3,)) are symbols by
    default, or numbers to fold in. ``phi`` (3,) and ``p`` (3,) are the symbols of the
    actuated angles and of the platform position (X_p, Y_p, Z_p)."""

    def __init__(self, a=None, b=None, r=None, h=None, beta=None):
        pos = dict(positive=True)
        self.a = sp.Symbol("a", **pos) if a is None else sp.sympify(a)
        self.b = sp.Symbol("b", **pos) if b is None else sp.sympify(b)
        self.r = sp.Symbol("r", **pos) if r is None else sp.sympify(r)
        self.h = sp.Symbol("h", **pos) if h is None else sp.sympify(h)
        self.beta = (sp.symbols("beta1:4", real=True) if beta is None
                     else tuple(sp.sympify(x) for x in beta))
        self.phi = sp.symbols("phi1:4", real=True)
        self.p = sp.Matrix(sp.symbols("X_p Y_p Z_p", real=True))

    @property
    def size(self) -> sp.Expr:
        """|r - h| + a + b, m: the length scale of the FK's singularity tests (the platform's
        distance from the base axis and its height are within it)."""
        return sp.Abs(self.r - self.h) + self.a + self.b

    @property
    def centre_radius(self) -> sp.Expr:
        """|r - h| + a, m: a bound on the distance of the FK's sphere centres from the axis."""
        return sp.Abs(self.r - self.h) + self.a

    def radial(self, i: int) -> sp.Matrix:
        """(3,) u_i, the unit radial direction of leg i."""
        return sp.Matrix([sp.cos(self.beta[i]), sp.sin(self.beta[i]), 0])

    def elbow(self, i: int) -> sp.Matrix:
        """(3,) B_i in the ground frame."""
        u = self.radial(i)
        up = sp.Matrix([0, 0, 1])
        return self.r * u + self.a * (sp.cos(self.phi[i]) * u + sp.sin(self.phi[i]) * up)

    def platform_joint(self, i: int) -> sp.Matrix:
        """(3,) C_i in the ground frame."""
        return self.p + self.h * self.radial(i)

    @cached_property
    def constraints(self) -> list[sp.Expr]:
        """(3,) Gamma_i(phi, p) = |C_i - B_i|^2 - b^2 (eq. 37). With numeric leg angles,
        sin(beta_i)^2 is replaced by 1 - cos(beta_i)^2 (expanded): SymPy does not reduce
        cos^2 + sin^2 of an angle such as -35.47197543765803 deg, and folding the unreduced
        zero left 30-digit round-off (1e-40) as constants of the FK."""
        out = []
        for i in range(LEGS):
            d = self.platform_joint(i) - self.elbow(i)
            gamma = (d.T * d)[0] - self.b**2
            if self.beta[i].is_number:
                sin2 = {sp.sin(self.beta[i])**2: 1 - sp.cos(self.beta[i])**2}
                gamma = sp.expand(sp.expand(gamma).xreplace(sin2))
            out.append(gamma)
        return out

    def paper_constraint(self, i: int) -> sp.Expr:
        """Eq. 37 as printed in the paper (for comparison only)."""
        X, Y, Z = self.p
        cb, sb = sp.cos(self.beta[i]), sp.sin(self.beta[i])
        a, r, h, f = self.a, self.r, self.h, self.phi[i]
        return ((X + h * cb - r * cb - a * cb * sp.cos(f))**2
                + (Y + h * sb - r * sb - a * sb * sp.cos(f))**2
                + (Z - a * sp.sin(f))**2 - self.b**2)

    @cached_property
    def jacobian_p(self) -> sp.Matrix:
        """(3, 3) dGamma/dp."""
        return sp.Matrix(self.constraints).jacobian(self.p)

    @cached_property
    def jacobian_phi(self) -> sp.Matrix:
        """(3, 3) dGamma/dphi, diagonal; simplified (the a^2 sin cos terms cancel). Derived once
        per geometry (robots with the same a, b, r, h, beta share it)."""
        return _jacobian_phi(self.a, self.b, self.r, self.h, self.beta)

    # --- the steps that generated code runs -----------------------------------------------

    def ik_steps(self, platform, steps):
        """Append IK steps for ``platform`` (3,) expressions to ``steps`` (a
        :class:`hybrid8.builder.Builder` or a step list); return (3,) legs of two branches
        [(cos, sin), (cos, sin)]."""
        build = Builder.of(steps)
        legs = []
        sub = dict(zip(self.p, platform))
        c, s = sp.symbols("c_phi s_phi", real=True)
        for i in range(LEGS):
            gamma = self.constraints[i].xreplace(sub)
            gamma = sp.expand(gamma.xreplace({sp.cos(self.phi[i]): c, sp.sin(self.phi[i]): s}))
            gamma = sp.expand(gamma.subs(c**2, 1 - s**2))   # cos^2 + sin^2 = 1
            poly = sp.Poly(gamma, c, s)
            gamma = sum(sp.trigsimp(k) * c**m[0] * s**m[1] for m, k in poly.terms())
            A, B, C = trig_linear_coefficients(gamma, c, s)   # now linear in (c, s)
            # Gamma = C0 - A' c - B' s: the sign that makes branch 0 the elbow below A_i C_i.
            # |(A, B)| = 2 a |C_i - A_i in the leg's plane| <= 2 a (a + b) where reachable
            legs.append(solve_cos_sin(-A, -B, -C, f"phi{i + 1}", build,
                                      scale=2 * self.a * (self.a + self.b)))
        return legs

    def trig(self, cos, sin) -> dict:
        """{cos(phi_i): cos[i], sin(phi_i): sin[i]}: this robot's angle symbols' cos and sin
        replaced by step symbols (``cos``, ``sin``: (3,) each)."""
        mapping = {}
        for i in range(LEGS):
            mapping[sp.cos(self.phi[i])] = cos[i]
            mapping[sp.sin(self.phi[i])] = sin[i]
        return mapping

    def fk_steps(self, phi, mode, steps, trig=None):
        """Append FK steps for actuated angles ``phi`` (3,) symbols and ``mode`` (+1 / -1, a
        symbol) to ``steps`` (a :class:`hybrid8.builder.Builder` or a step list); return (3,)
        symbols of the platform position. ``trig``: the (cos, sin) symbols of ``phi`` if the
        caller has them already, else one :class:`CosSin` step defines ``cos_phi1``...."""
        build = Builder.of(steps)
        cos, sin = trig if trig is not None else build.cos_sin("phi", phi)
        pythagoras = {cos[i]**2: 1 - sin[i]**2 for i in range(LEGS)}
        gammas = [sp.expand(sp.expand(g.xreplace(self.trig(cos, sin))).xreplace(pythagoras))
                  for g in self.constraints]
        X, Y, Z = self.p
        linear = [sp.expand(gammas[0] - gammas[k]) for k in (1, 2)]
        for eq in linear:
            assert sp.Poly(eq, X, Y, Z).total_degree() <= 1, "sphere differences must be linear"
        m = [[eq.coeff(X), eq.coeff(Y)] for eq in linear]
        zc = [eq.coeff(Z) for eq in linear]
        k0 = [-sp.expand(eq - m[i][0] * X - m[i][1] * Y - zc[i] * Z) for i, eq in enumerate(linear)]
        det = build.let("det_xy", m[0][0] * m[1][1] - m[0][1] * m[1][0])
        build.require(det, "SINGULAR", self.centre_radius**2)          # m^2
        inv = build.let("inv_det_xy", 1 / det)
        # m [X, Y] = k0 - zc Z  ->  X = x0 + x1 Z, Y = y0 + y1 Z.
        x0 = build.let("x0_fk", (k0[0] * m[1][1] - m[0][1] * k0[1]) * inv)
        x1 = build.let("x1_fk", (-zc[0] * m[1][1] + m[0][1] * zc[1]) * inv)
        y0 = build.let("y0_fk", (m[0][0] * k0[1] - k0[0] * m[1][0]) * inv)
        y1 = build.let("y1_fk", (-m[0][0] * zc[1] + zc[0] * m[1][0]) * inv)
        quadratic = sp.Poly(sp.expand(gammas[0].xreplace({X: x0 + x1 * Z, Y: y0 + y1 * Z})), Z)
        qa, qb, qc = [quadratic.coeff_monomial(Z**k) for k in (2, 1, 0)]
        qa_s, qb_s, qc_s = build.let("quad_a", qa), build.let("quad_b", qb), build.let("quad_c", qc)
        root = build.sqrt("root_fk", qb_s**2 - 4 * qa_s * qc_s, qb_s**2 + 4 * sp.Abs(qa_s * qc_s),
                          "UNREACHABLE")
        # Roots without cancellation: q = -(b + sign(b) root) / 2, z = q / a and c / q.
        # Mode +1 takes the larger, -1 the smaller: mean +- half the distance.
        half = build.let("quad_q", -(qb_s + sp.sign(qb_s) * root) / 2)
        build.require(half, "SINGULAR", self.size)                     # m
        z_one = build.let("root_z1", half / qa_s)
        z_two = build.let("root_z2", qc_s / half)
        pz = build.let("platform_z", (z_one + z_two) / 2 + mode * sp.Abs(z_one - z_two) / 2)
        px = build.let("platform_x", x0 + x1 * pz)
        py = build.let("platform_y", y0 + y1 * pz)
        # One Newton step on Gamma(p) = 0 removes the round-off that the elimination amplifies
        # near a direct singularity (where the two assembly modes meet).
        at = {X: px, Y: py, Z: pz}
        residual = [build.let(f"closure_{i + 1}", gammas[i].xreplace(at)) for i in range(LEGS)]
        # The step must be a correction of round-off size (under 1e-5 of size = |r - h| + a + b:
        # 21 micrometres for the paper's robot): a larger one means the elimination lost the
        # solution next to a direct singularity, where the two assembly modes meet; then the
        # function fails SINGULAR instead of returning it. Relative, so that the float build of
        # a 100 m robot (round-off about 1e-4 m) is not refused where it is well-conditioned.
        jp = sp.Matrix(gammas).jacobian(self.p).xreplace(at)
        det_jp = build.let("det_newton", sp.expand(jp.det(method="berkowitz")))
        build.require(det_jp, "SINGULAR", (2 * self.b)**3)             # m^3, rows of length 2b
        adjugate_step = jp.adjugate() * sp.Matrix(residual)
        inv_det = build.let("inv_det_newton", 1 / det_jp)
        step = [build.let(f"newton_step_{axis}", adjugate_step[k] * inv_det)
                for k, axis in enumerate("xyz")]
        build.check(sum(d**2 for d in step) < sp.Rational(1, 10**10) * self.size**2, "SINGULAR")
        return [build.let(f"platform_{axis}_refined", [px, py, pz][k] - step[k])
                for k, axis in enumerate("xyz")]

    def jacobian_steps(self, phi, platform, steps, trig=None):
        """Append the steps of dp/dphi = -(dGamma/dp)^-1 dGamma/dphi at (phi, platform); return
        ((3, 3) Jacobian expressions, (2,) singularity measures). ``trig``: the (cos, sin)
        symbols of ``phi`` (as :meth:`fk_steps`), else cos and sin are left as calls.

        measures[0] = det(dGamma/dp) / (2 b)^3, in [-1, 1], zero at a direct (forward)
        singularity; measures[1] = prod_i (dGamma_i/dphi_i) / (2 a b), in [-1, 1], zero at an
        inverse singularity (an input link along its rods)."""
        build = Builder.of(steps)
        sub = dict(zip(self.p, platform))
        sub.update(zip(self.phi, phi))
        jp, jphi = self.jacobian_p, self.jacobian_phi
        if trig is not None:
            jp, jphi = jp.xreplace(self.trig(*trig)), jphi.xreplace(self.trig(*trig))
        jp, jphi = jp.xreplace(sub), jphi.xreplace(sub)
        det = build.let("det_jacobian_p", sp.expand(jp.det(method="berkowitz")))
        build.require(det, "SINGULAR", (2 * self.b)**3)        # measures[0] > TINY
        inv = build.let("inv_det_jacobian_p", 1 / det)
        jac = (-jp.adjugate() * jphi * inv)
        measures = [det / (2 * self.b)**3,
                    sp.Mul(*[jphi[i, i] / (2 * self.a * self.b) for i in range(LEGS)])]
        return jac, measures

    def output_platform(self, platform, steps, array="p"):
        """Output steps: ``array`` (3,) = ``platform``."""
        Builder.of(steps).output(array, platform)
