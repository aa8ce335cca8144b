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
S_i = B_i - h u_i (read off the constraints, :meth:`ParallelRobot.sphere_centres`).
Gamma_1 - Gamma_2 and Gamma_1 - Gamma_3 are linear in p: two planes, whose line is written
without a pivot (direction d = e_2 x e_3 with e_k = S_k - S_1, through the circumcentre of the
three centres); Gamma_1 on it is t^2 |d|^2 + |v_c|^2 - b^2. Mode +1 takes the larger Z_p. No
division but by |d|^2, which vanishes only where the centres are collinear (a direct
singularity); eliminating X and Y as functions of Z divided by d_z instead, small wherever the
line is nearly horizontal, however well-conditioned the mechanism.

Every singularity test of the generated code is relative to the robot's size (``Require`` and
the FK's Newton check take a scale): a divisor of unit m^k is compared with TINY times its size
away from the singularity: a power of ``size`` = |r - h| + a + b (the FK's spheres have
centres S_i = B_i - h u_i within |r - h| + a of the axis and radius b, so the platform moves
within that distance; the line's direction d is the cross product of two differences of the
centres, of size (|r - h| + a)^2: |d| > TINY (|r - h| + a)^2, tested on |d|^2), of ``2 b``
(the rows of dGamma/dp are 2 (C_i - B_i), of length 2 b on the constraint) or of
``2 a (a + b)`` (the bound of |(A, B)| in a leg's IK equation). Not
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
from .program import tolerance_symbol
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

    def sphere_centres(self, gammas, cos, sin) -> list[list[sp.Expr]]:
        """(3, 3) the centres S_i of the spheres Gamma_i = |p - S_i|^2 - b^2 = 0, read off
        ``gammas`` (the constraints in the (cos, sin) symbols of phi, expanded): S_i = minus
        half the linear coefficients in p. Asserts the sphere form (quadratic part |p|^2,
        radius b) so that the FK's geometry follows from the constraints, not beside them."""
        pythagoras = {cos[i]**2: 1 - sin[i]**2 for i in range(LEGS)}
        pythagoras.update({sp.sin(x)**2: 1 - sp.cos(x)**2 for x in self.beta})
        centres = []
        for gamma in gammas:
            poly = sp.Poly(gamma, *self.p)
            quadratic = {m: k for m, k in poly.terms() if sum(m) == 2}
            assert quadratic == {(2, 0, 0): 1, (0, 2, 0): 1, (0, 0, 2): 1}, "not a sphere in p"
            centre = [-poly.coeff_monomial(x) / 2 for x in self.p]
            radius_sq = sum(c**2 for c in centre) - poly.coeff_monomial(1)
            radius_sq = sp.expand(sp.expand(radius_sq).xreplace(pythagoras))
            assert sp.expand(radius_sq - self.b**2) == 0, "sphere radius is not b"
            centres.append([sp.expand(c) for c in centre])
        return centres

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
        centres = self.sphere_centres(gammas, cos, sin)
        # The two planes Gamma_1 - Gamma_k = 0 (k = 2, 3), relative to S_1: 2 e_k . v = |e_k|^2
        # with v = p - S_1 and e_k = S_k - S_1. Their line, pivot-free: direction d = e_2 x e_3
        # (zero only where the three centres are collinear, a direct singularity), through the
        # circumcentre v_c = (|e_2|^2 (e_3 x d) + |e_3|^2 (d x e_2)) / (2 |d|^2) of S_1 S_2 S_3.
        # No choice of pivot or of eliminated coordinates: the old elimination of X and Y
        # divided by d_z, small where the line is nearly horizontal (well-conditioned
        # mechanisms, 1e-4 of its size for one explored robot, whose float FK it refused).
        edges = [build.vector(f"edge{k + 1}", [sp.expand(centres[k][j] - centres[0][j])
                                                 for j in range(3)]) for k in (1, 2)]
        normal = build.vector("normal_fk", edges[0].cross(edges[1]))
        normal_sq = build.let("normal_sq", normal.dot(normal))
        # |d| > TINY (|r - h| + a)^2 (m^2): the edges are differences of centres within
        # |r - h| + a of the axis
        build.require(normal_sq, "SINGULAR", tolerance_symbol("TINY") * self.centre_radius**4)
        inv_sq = build.let("inv_normal_sq", 1 / normal_sq)
        weight = [build.let(f"edge{k + 2}_weight", e.dot(e) * inv_sq / 2)
                  for k, e in enumerate(edges)]
        towards = [build.vector("towards_edge2", edges[1].cross(normal)),   # in the plane, _|_ e_3
                   build.vector("towards_edge3", normal.cross(edges[0]))]   # _|_ e_2
        circum = build.vector("circumcentre", weight[0] * towards[0] + weight[1] * towards[1])
        # On the line v = v_c + t d, Gamma_1 = |v|^2 - b^2 = |v_c|^2 + t^2 |d|^2 - b^2 (v_c is
        # perpendicular to d): t = +-sqrt((b^2 - |v_c|^2) / |d|^2), no cancellation but the
        # unavoidable one at the tangency (the two assembly modes meet).
        radius_sq = build.let("circumradius_sq", circum.dot(circum))
        root = build.sqrt("root_fk", (self.b**2 - radius_sq) * inv_sq,
                          (self.b**2 + radius_sq) * inv_sq, "UNREACHABLE")
        # Mode +1 takes the larger Z_p: t of the sign of mode d_z (SIGN(0) = 1: at d_z = 0 both
        # have the same height and either is taken).
        t = build.let("line_t", mode * sp.sign(normal[2]) * root)
        px, py, pz = [build.let(f"platform_{axis}", centres[0][j] + circum[j] + t * normal[j])
                      for j, axis in enumerate("xyz")]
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
