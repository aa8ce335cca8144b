"""The parallel robot's inverse dynamics by Lagrange's equations with multipliers (paper §V,
eqs. 35-52), derived symbolically from the lumped model's energies.

Generalised coordinates (eq. 36): q = (phi_1, phi_2, phi_3, X_p, Y_p, Z_p), tied by the three
loop closures Gamma_i(phi_i, p) = |C_i - B_i|^2 - b^2 = 0 of eq. 37
(:attr:`hybrid8.parallel.ParallelRobot.constraints`). Eq. 35:

    d/dt dL/d(dq_j) - dL/dq_j = Q_j + sum_i lambda_i dGamma_i/dq_j,      j = 1..6,

where for the three platform coordinates Q_j is the given external force on the platform F_P
(e.g. what the arm exerts on it) and for the three actuated angles Q_j is the unknown actuator
torque. The three platform rows are linear in lambda: (dGamma/dp)^T lambda = E_p - F_P; the
actuator rows then give Q_i = E_phi_i - lambda_i dGamma_i/dphi_i (dGamma/dphi is diagonal).
Here E_j is the left-hand side; d/dt is taken by the chain rule over symbols for q, dq, ddq.

Lumped model (paper eqs. 38-45), derived here rather than typed in:
- the platform, a point mass m_p at p (it only translates);
- each input link a uniform thin rod of mass m_a turning about its base joint A_i:
  K_ai = integral over the rod of 1/2 |v|^2 dm = 1/2 (1/3 m_a a^2) dphi_i^2, its COM at
  A_i + a/2 e_i (e_i = cos phi_i u_i + sin phi_i z);
- each leg's two parallelogram rods, mass m_b each, split half to each end: m_b at the elbow
  B_i and m_b at the platform joint C_i = p + h u_i (which moves with p).
Potential U = -g . (sum of mass x position), g the robot file's gravity vector in ground axes
(the paper takes g = (0, 0, -g)); the ground origin is the base centre.

With the platform held to translation the mass matrix is constant in these coordinates, so
E_j has no velocity-product terms; those enter through the platform acceleration, which
follows from phi: p by forward kinematics (:meth:`ParallelRobot.fk_steps`, the robot file's
assembly mode folded in), dp = J dphi with J = -(dGamma/dp)^-1 dGamma/dphi, and, from
d^2 Gamma/dt^2 = 0,

    (dGamma/dp) ddp = -(dGamma/dphi ddphi + c),   c_i = dx^T (d^2 Gamma_i/dx^2) dx,  x = (phi, p).

The arm's moment on the platform does no work on a translating platform and does not appear:
the parallelograms carry it (ideal joints), it changes no actuator torque in this model.

Differences from the paper as printed (checked in validate/test_parallel_dynamics.py):

1. Eq. 41 prints K_bi = 0.5 m_p (dX_p^2 + dY_p^2 + dZ_p^2) + 0.5 m_b a^2 dphi_i^2: the first
   mass must be m_b (the rods' halves at C_i move with the platform); the derivation gives
   K_bi = 0.5 m_b |dp|^2 + 0.5 m_b a^2 dphi_i^2. With m_p there, the sum (38) would count the
   platform four times, (m_p + 3 m_p) instead of the (m_p + 3 m_b) that eqs. 46-49 print.
2. Eq. 46 prints the actuator kinetic term as 0.5 (1/3 m_a a^2 + m_b a^2)(dphi_11 + dphi_12 +
   dphi_13), not squared: it must be (dphi_11^2 + dphi_12^2 + dphi_13^2) (eq. 40 and 41 have the
   squares, and an energy linear in the rates gives no inertia term: eqs. 50-52 would lose
   (1/3 m_a a^2 + m_b a^2) ddphi, which they do print).
3. Eq. 36 numbers q_1..q_3 = phi and q_4..q_6 = (X_p, Y_p, Z_p), but the text and eqs. 47-52 call
   the actuator torques Q_4..Q_6 and the platform force components Q_1..Q_3 (= F_PX, F_PY,
   F_PZ): with eq. 35 indexed by eq. 36, the indices are swapped. Here the torques are ``Q`` and
   the force is ``F_P``, by name.
4. The text after eq. 42 says U_ai is "the potential energy of the two connecting rods"; eq. 44
   is the input link's (0.5 m_a g a sin phi_i: its COM at mid-length), U_bi (eq. 45) the rods'.
   "The acceleration of gravity points in the z direction" must read -z (U_p = +m_p g Z_p).
Eqs. 37, 39, 40, 42-45 and 47-52 agree with the derivation (eqs. 47-52 as the paper's
Q-indexing of item 3).
"""
from __future__ import annotations

import functools
from functools import cached_property

import sympy as sp

from .kinematics import exact, parallel_of
from .parallel import LEGS, ParallelRobot
from .builder import Builder
from .program import Array, Program
from .robot import Robot

__all__ = ["LumpedModel", "lumped_model", "motion_steps", "parallel_id_steps",
           "platform_motion_program", "parallel_id_program", "parallel_energy_program"]


class LumpedModel:
    """The lumped Lagrangian model of the parallel robot.

    par: the :class:`ParallelRobot` (symbolic or folded geometry); m_p, m_a, m_b: masses
    (symbols or numbers); gravity: (3,) gravity vector in ground axes (symbolic default
    (0, 0, -g)). Attributes: ``q`` (6,) = (phi_1..3, X_p, Y_p, Z_p), ``dq``, ``ddq`` their rate
    and acceleration symbols; ``kinetic``, ``potential``, ``lagrangian``; ``lhs`` (6,) the
    left-hand sides of eq. 35; ``grad_gamma`` (3, 6) dGamma_i/dq_j."""

    def __init__(self, par: ParallelRobot, m_p=None, m_a=None, m_b=None, gravity=None):
        self.par = par
        pos = dict(positive=True)
        self.m_p = sp.Symbol("m_p", **pos) if m_p is None else sp.sympify(m_p)
        self.m_a = sp.Symbol("m_a", **pos) if m_a is None else sp.sympify(m_a)
        self.m_b = sp.Symbol("m_b", **pos) if m_b is None else sp.sympify(m_b)
        self.gravity = (sp.Matrix([0, 0, -sp.Symbol("g", **pos)]) if gravity is None
                        else sp.Matrix(gravity))
        self.q = list(par.phi) + list(par.p)
        self.dq = (list(sp.symbols("dphi1:4", real=True))
                   + list(sp.symbols("dX_p dY_p dZ_p", real=True)))
        self.ddq = (list(sp.symbols("ddphi1:4", real=True))
                    + list(sp.symbols("ddX_p ddY_p ddZ_p", real=True)))

    def rate(self, expr):
        """d/dt of an expression of q and dq (chain rule; ddq symbols for the accelerations)."""
        return sum((sp.diff(expr, x) * dx for x, dx in zip(self.q, self.dq)), sp.S.Zero) + \
            sum((sp.diff(expr, dx) * ddx for dx, ddx in zip(self.dq, self.ddq)), sp.S.Zero)

    def _velocity(self, point: sp.Matrix) -> sp.Matrix:
        return point.applyfunc(self.rate)

    @cached_property
    def parts(self) -> dict:
        """Kinetic and potential energy of each body: {"K_p", "K_a", "K_b", "U_p", "U_a",
        "U_b"}, the last four (3,) lists over the legs."""
        par, s = self.par, sp.Symbol("s", nonnegative=True)
        z = sp.Matrix([0, 0, 1])
        dp = sp.Matrix(self.dq[3:])
        g = self.gravity
        out = {"K_p": self.m_p * (dp.T * dp)[0] / 2, "U_p": -self.m_p * (g.T * par.p)[0],
               "K_a": [], "K_b": [], "U_a": [], "U_b": []}
        for i in range(LEGS):
            u = par.radial(i)
            joint = par.r * u
            direction = sp.cos(par.phi[i]) * u + sp.sin(par.phi[i]) * z
            # Input link: a uniform rod, the point at distance s from A_i, density m_a / a.
            v = self._velocity(joint + s * direction)
            k_a = sp.integrate(sp.trigsimp(sp.expand((v.T * v)[0])) * self.m_a / par.a / 2,
                               (s, 0, par.a))
            com = sp.integrate((joint + s * direction) * self.m_a / par.a, (s, 0, par.a))
            out["K_a"].append(sp.factor(k_a))
            out["U_a"].append(-(g.T * com)[0])
            # Rods: m_b at B_i (two halves), m_b at C_i (two halves).
            b_dot = self._velocity(par.elbow(i))
            c_dot = self._velocity(par.platform_joint(i))
            out["K_b"].append(sp.trigsimp(sp.expand(self.m_b * (b_dot.T * b_dot)[0] / 2))
                              + self.m_b * (c_dot.T * c_dot)[0] / 2)
            out["U_b"].append(-self.m_b * (g.T * (par.elbow(i) + par.platform_joint(i)))[0])
        return out

    @cached_property
    def kinetic(self) -> sp.Expr:
        parts = self.parts
        return sp.expand(parts["K_p"] + sum(parts["K_a"]) + sum(parts["K_b"]))

    @cached_property
    def potential(self) -> sp.Expr:
        parts = self.parts
        return sp.expand(parts["U_p"] + sum(parts["U_a"]) + sum(parts["U_b"]))

    @cached_property
    def lagrangian(self) -> sp.Expr:
        return self.kinetic - self.potential

    @cached_property
    def lhs(self) -> list[sp.Expr]:
        """(6,) d/dt dL/d(dq_j) - dL/dq_j."""
        L = self.lagrangian
        return [sp.expand(self.rate(sp.diff(L, dx)) - sp.diff(L, x))
                for x, dx in zip(self.q, self.dq)]

    @cached_property
    def grad_gamma(self) -> sp.Matrix:
        """(3, 6) dGamma_i/dq_j."""
        return sp.Matrix(self.par.constraints).jacobian(sp.Matrix(self.q))

    @cached_property
    def velocity_products(self) -> list[sp.Expr]:
        """(3,) c_i = dq^T (d^2 Gamma_i / dq^2) dq: d^2 Gamma_i/dt^2 = grad Gamma_i . ddq + c_i."""
        dq = sp.Matrix(self.dq)
        out = []
        for gamma in self.par.constraints:
            hessian = sp.hessian(gamma, self.q)
            out.append(sp.expand((dq.T * hessian * dq)[0]))
        return out


@functools.lru_cache(maxsize=8)
def lumped_model(robot: Robot) -> LumpedModel:
    """The model of ``robot``: geometry, masses and gravity folded in as exact numbers. One
    model per robot (cached: its energies, integrals and simplifications are derived once for
    all the programs that use it; the model is never modified)."""
    p = robot.parallel
    return LumpedModel(parallel_of(robot), exact(p.m_p), exact(p.m_a), exact(p.m_b),
                       [exact(x) for x in robot.gravity])


class Motion:
    """The symbols of the platform motion emitted by :func:`motion_steps`.

    p, dp, ddp: (3,) platform position, velocity, acceleration (ddp None if not asked for);
    jp (3, 3) dGamma/dp and jphi (3,) the diagonal of dGamma/dphi, as step symbols; adj the
    adjugate of jp and inv = 1 / det(jp); trig: cos/sin of the model's phi -> step symbols;
    sub: the model's q, dq, ddq -> step symbols."""

    def __init__(self, p, dp, ddp, jp, jphi, adj, inv, trig, sub):
        self.p, self.dp, self.ddp = p, dp, ddp
        self.jp, self.jphi, self.adj, self.inv = jp, jphi, adj, inv
        self.trig, self.sub = trig, sub


def motion_steps(model: LumpedModel, mode, phi, dphi, ddphi, steps, prefix: str = "pm_",
                 accelerations: bool = True) -> Motion:
    """Append the steps of the platform position, velocity and (optionally) acceleration for
    actuated angles ``phi``, rates ``dphi``, accelerations ``ddphi`` ((3,) expressions) to
    ``steps`` (a :class:`hybrid8.builder.Builder` or a step list). The forward kinematics'
    symbols (``cos_phi1``, ``det_xy``, ...) carry no prefix, the motion's carry ``prefix``."""
    par = model.par
    build = Builder.of(steps, "")
    geometry, platform, trig, jp, jphi, inv, adj = _motion_geometry(
        model, sp.sympify(mode), tuple(sp.sympify(x) for x in phi), prefix)
    build.steps.extend(geometry)
    emit = build.with_prefix(prefix)
    sub = dict(trig)
    sub.update(zip(par.phi, phi))
    sub.update(zip(par.p, platform))
    # dp = -(Jp^-1) Jphi dphi
    rhs = sp.Matrix([jphi[i] * dphi[i] for i in range(LEGS)])
    dp = [emit.name(f"dp{k}", -(adj[k, :] * rhs)[0] * inv) for k in range(3)]
    sub.update(zip(model.dq[:3], dphi))
    sub.update(zip(model.dq[3:], dp))
    ddp = None
    if accelerations:
        rhs = []
        for i in range(LEGS):
            c = model.velocity_products[i].xreplace(trig).xreplace(sub)
            rhs.append(jphi[i] * ddphi[i] + emit.name(f"vp{i}", c))
        rhs = sp.Matrix(rhs)
        ddp = [emit.name(f"ddp{k}", -(adj[k, :] * rhs)[0] * inv) for k in range(3)]
        sub.update(zip(model.ddq[:3], ddphi))
        sub.update(zip(model.ddq[3:], ddp))
    return Motion(platform, dp, ddp, jp, jphi, adj, inv, trig, sub)


@functools.lru_cache(maxsize=32)
def _motion_geometry(model: LumpedModel, mode, phi: tuple, prefix: str):
    """The steps of the platform position and of the constraint Jacobians at ``phi`` (they
    depend on the angles only, so every program of a robot that needs them at the same input
    symbols gets the same steps, derived once); returns (steps, platform, trig, jp, jphi,
    inv_det, adjugate)."""
    par = model.par
    fk = Builder([], "")
    cos_sin = fk.cos_sin("phi", phi)
    platform = par.fk_steps(list(phi), mode, fk, cos_sin)
    trig = par.trig(*cos_sin)
    emit = fk.with_prefix(prefix)
    sub = dict(trig)
    sub.update(zip(par.phi, phi))
    sub.update(zip(par.p, platform))

    def fold(expr):
        return sp.expand(sp.expand(expr).xreplace(trig).xreplace(sub))

    jp = emit.matrix("jp", par.jacobian_p.applyfunc(fold))
    jphi = [emit.name(f"jphi{i}", fold(par.jacobian_phi[i, i])) for i in range(LEGS)]
    det = emit.let("det_jp", sp.expand(jp.det(method="berkowitz")))
    emit.require(det, "SINGULAR", (2 * par.b)**3)      # m^3: rows of length 2 b (parallel.py)
    inv = emit.let("inv_det_jp", 1 / det)
    adj = jp.adjugate()
    return tuple(fk.steps), platform, trig, jp, jphi, inv, adj


def parallel_id_steps(model: LumpedModel, motion: Motion, f_platform, steps,
                      prefix: str = "pid_"):
    """Append the solution of eq. 35 for (lambda, Q) to ``steps`` (a builder or a step list);
    return ((3,) Q, (3,) lambda)."""
    emit = Builder.of(steps, prefix)

    def fold(expr):
        return sp.expand(sp.expand(expr).xreplace(motion.trig).xreplace(motion.sub))

    lhs = [emit.name(f"lhs{j}", fold(model.lhs[j])) for j in range(6)]
    # (dGamma/dp)^T lambda = E_p - F_P  ->  lambda = (Jp^T)^-1 (E_p - F_P) = adj(Jp)^T (...) / det
    residual = sp.Matrix([lhs[3 + k] - f_platform[k] for k in range(3)])
    adj_t = motion.adj.T
    lam = [emit.name(f"lam{i}", (adj_t[i, :] * residual)[0] * motion.inv) for i in range(LEGS)]
    Q = [sp.expand(lhs[i] - lam[i] * motion.jphi[i]) for i in range(LEGS)]
    return Q, lam


def _mode(robot: Robot):
    return sp.Integer(robot.parallel.mode)


def platform_motion_program(robot: Robot) -> Program:
    model = lumped_model(robot)
    phi = Array("phi", (3,), "actuator angles, rad")
    dphi = Array("dphi", (3,), "actuator rates, rad/s")
    ddphi = Array("ddphi", (3,), "actuator accelerations, rad/s^2")
    program = Program(
        "platform_motion", "Platform position, velocity and acceleration from the actuator "
        "motion (the robot file's assembly mode): FK, dp = J dphi, and ddp from the twice "
        "differentiated loop closures",
        [phi, dphi, ddphi],
        [Array("p", (3,), "platform position, m"), Array("dp", (3,), "platform velocity, m/s"),
         Array("ddp", (3,), "platform acceleration, m/s^2")])
    build = Builder(program.steps)
    motion = motion_steps(model, _mode(robot), phi.symbols(), dphi.symbols(), ddphi.symbols(),
                          build)
    for name, values in (("p", motion.p), ("dp", motion.dp), ("ddp", motion.ddp)):
        build.output(name, values)
    return program


def parallel_id_program(robot: Robot) -> Program:
    model = lumped_model(robot)
    phi = Array("phi", (3,), "actuator angles, rad")
    dphi = Array("dphi", (3,), "actuator rates, rad/s")
    ddphi = Array("ddphi", (3,), "actuator accelerations, rad/s^2")
    f_platform = Array("f_platform", (3,), "external force on the platform (e.g. by the arm), "
                       "ground axes, N")
    program = Program(
        "parallel_id", "Inverse dynamics of the parallel robot by Lagrange's equations with "
        "multipliers (paper eqs. 35-52, lumped model, gravity folded in): actuator torques and "
        "the multipliers of the loop closures",
        [phi, dphi, ddphi, f_platform],
        [Array("Q", (3,), "actuator torques, N m"),
         Array("lam", (3,), "Lagrange multipliers of Gamma_i (eq. 35), N/m")])
    build = Builder(program.steps)
    motion = motion_steps(model, _mode(robot), phi.symbols(), dphi.symbols(), ddphi.symbols(),
                          build)
    Q, lam = parallel_id_steps(model, motion, f_platform.symbols(), build)
    build.output("Q", Q)
    build.output("lam", lam)
    return program


def parallel_energy_program(robot: Robot) -> Program:
    model = lumped_model(robot)
    phi = Array("phi", (3,), "actuator angles, rad")
    dphi = Array("dphi", (3,), "actuator rates, rad/s")
    program = Program(
        "parallel_energy", "Kinetic and potential energy of the parallel robot's lumped model "
        "(potential -sum m g . x, zero at the base centre)", [phi, dphi],
        [Array("energy", (2,), "kinetic, potential energy, J")])
    build = Builder(program.steps)
    motion = motion_steps(model, _mode(robot), phi.symbols(), dphi.symbols(), None, build,
                          accelerations=False)

    def fold(expr):
        return sp.expand(sp.expand(expr).xreplace(motion.trig).xreplace(motion.sub))

    build.output("energy", [fold(model.kinetic), fold(model.potential)])
    return program
