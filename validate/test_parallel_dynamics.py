"""The parallel robot's Lagrangian inverse dynamics (derive/lagrange.py, paper eqs. 35-52).

Checks, none of which reuses the derivation's own numbers:
(a) power balance along random smooth trajectories: sum Q_i dphi_i + F_P . dp = d/dt (T + V),
    the energy differentiated by 8th-order central differences;
(b) statics by virtual work: Q(F) - Q(0) = -J^T F (J = dp/dphi) in any state, and at rest
    Q(0) = dV/dphi (V the potential along the constraint manifold, by finite differences);
(c) a second, independent formulation in NumPy: Newton-Euler on the lumped bodies (the
    platform with the rods' upper halves; each input link with the rods' lower halves turning
    about its fixed joint axis; the rods' axial forces), compared on Q and lambda;
(d) the derived equations against eqs. 39-52 as printed: 39, 40, 43-45, 47-52 agree; 41 and 46
    as printed are wrong, and the tests show the equations they would give;
(e) platform_motion against finite differences of the platform position along trajectories.

Measured (seeds below): (a) power residual / max power 9.0e-12 (finite-difference limited),
(c) Q 1.9e-15 and lambda 2.2e-15 relative, (e) dp 8.7e-13 and ddp 7.0e-10 relative to
finite differences (their truncation and round-off), and 1e-11 / 1e-10 to the independent
closed-form motion.
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from hybrid8.lagrange import LumpedModel
from hybrid8.parallel import ParallelRobot
from hybrid8.robot import load_robot
from test_rnea import dynamics_module

# 8th-order central differences: first and second derivative weights for offsets -4..4.
D1 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])
D2 = np.array([-1 / 560, 8 / 315, -1 / 5, 8 / 5, -205 / 72, 8 / 5, -1 / 5, 8 / 315, -1 / 560])
OFFSETS = np.arange(-4, 5)


# --- independent NumPy model of the parallel robot (no derive/ numbers) ----------------------

class Legs:
    """Geometry of the robot file in NumPy: u_i, A_i, e_i(phi), e'_i(phi), d_i = C_i - B_i."""

    def __init__(self, robot):
        par = robot.parallel
        self.a, self.b, self.r, self.h = par.a, par.b, par.r, par.h
        beta = np.radians(par.beta)
        self.u = np.stack([np.cos(beta), np.sin(beta), np.zeros(3)], axis=-1)    # (3 legs, 3)
        self.z = np.array([0.0, 0.0, 1.0])
        self.m_p, self.m_a, self.m_b = par.m_p, par.m_a, par.m_b
        self.g = np.array(robot.gravity)

    def e(self, phi):
        phi = np.asarray(phi)[..., :, None]
        return np.cos(phi) * self.u + np.sin(phi) * self.z

    def de(self, phi):
        phi = np.asarray(phi)[..., :, None]
        return -np.sin(phi) * self.u + np.cos(phi) * self.z

    def d(self, phi, p):
        """(..., 3 legs, 3) C_i - B_i."""
        return (np.asarray(p)[..., None, :] + (self.h - self.r) * self.u - self.a * self.e(phi))

    def closure(self, phi, p):
        return np.sum(self.d(phi, p) ** 2, axis=-1) - self.b ** 2

    def polish(self, phi, p, iterations=3):
        """Newton steps on the closure: p to machine precision (one platform per row)."""
        p = np.array(p, dtype=float)
        for _ in range(iterations):
            jp = 2 * self.d(phi, p)
            p = p - np.linalg.solve(jp, self.closure(phi, p)[..., None])[..., 0]
        return p

    def motion(self, phi, dphi, ddphi, p):
        """(dp, ddp) from d_i . (dp - a dphi e'_i) = 0 and its time derivative."""
        d = self.d(phi, p)
        de = self.de(phi)
        rhs1 = self.a * np.asarray(dphi) * np.sum(d * de, axis=-1)
        dp = np.linalg.solve(d, rhs1[..., None])[..., 0]
        ddot = dp[..., None, :] - self.a * np.asarray(dphi)[..., None] * de
        d2e = -self.e(phi)    # d^2 e / dphi^2
        rhs2 = (-np.sum(ddot ** 2, axis=-1)
                + self.a * np.sum(d * (np.asarray(ddphi)[..., None] * de
                                       + np.asarray(dphi)[..., None] ** 2 * d2e), axis=-1))
        ddp = np.linalg.solve(d, rhs2[..., None])[..., 0]
        return dp, ddp

    def jacobian(self, phi, p):
        """(..., 3, 3) dp/dphi."""
        d = self.d(phi, p)
        diag = self.a * np.sum(d * self.de(phi), axis=-1)
        return np.linalg.solve(d, diag[..., :, None] * np.eye(3))

    def measures(self, phi, p):
        """(direct, inverse) singularity measures in [-1, 1]: det(d/b) and min |d . e'| / b."""
        d = self.d(phi, p) / self.b
        return np.linalg.det(d), np.abs(np.sum(d * self.de(phi), axis=-1)).min(axis=-1)

    def newton_euler(self, phi, dphi, ddphi, f_platform, p):
        """Q (3,) and lambda (3,) by Newton-Euler on the lumped bodies (see the module doc)."""
        dp, ddp = self.motion(phi, dphi, ddphi, p)
        d = self.d(phi, p)
        mass = self.m_p + 3 * self.m_b
        # Platform + C masses: mass ddp = F_P + mass g + sum mu_i d_i  (rod i pushes along d_i).
        rhs = mass * ddp - np.asarray(f_platform) - mass * self.g
        mu = np.linalg.solve(np.swapaxes(d, -1, -2), rhs[..., None])[..., 0]
        # Input link + B mass about the fixed axis n_i = e_i x e'_i through A_i.
        e, de = self.e(phi), self.de(phi)
        n = np.cross(e, de)
        inertia = self.m_a * self.a ** 2 / 3 + self.m_b * self.a ** 2
        gravity = (np.cross(self.a / 2 * e, self.m_a * self.g)
                   + np.cross(self.a * e, self.m_b * self.g))
        rod = np.cross(self.a * e, -mu[..., None] * d)
        Q = inertia * np.asarray(ddphi) - np.sum(n * (gravity + rod), axis=-1)
        return Q, mu / 2     # lambda dGamma/dp = 2 lambda d_i = mu d_i

    def energy(self, phi, dphi, p, dp):
        """Kinetic and potential energy of the lumped model."""
        mass = self.m_p + 3 * self.m_b
        inertia = self.m_a * self.a ** 2 / 3 + self.m_b * self.a ** 2
        kinetic = 0.5 * mass * np.sum(dp ** 2, -1) + 0.5 * inertia * np.sum(dphi ** 2, -1)
        e = self.e(phi)
        height = (mass * p + np.sum(self.m_a * (self.r * self.u + self.a / 2 * e)
                                    + self.m_b * (self.r * self.u + self.a * e)
                                    + self.m_b * self.h * self.u, axis=-2))
        return kinetic, -height @ self.g


# --- trajectories ---------------------------------------------------------------------------

def trajectory(phi0, rng, harmonics=2):
    """phi(t) = phi0 + sum_k A_k sin(w_k t + c_k) per leg; returns a function t -> (phi, dphi,
    ddphi), each (len(t), 3)."""
    amp = rng.uniform(0.05, 0.2, size=(harmonics, 3))
    freq = rng.uniform(0.5, 3.0, size=(harmonics, 3))
    phase = rng.uniform(0, 2 * np.pi, size=(harmonics, 3))

    def at(t):
        arg = freq[None] * np.asarray(t)[:, None, None] + phase[None]
        phi = phi0 + np.sum(amp * np.sin(arg), axis=1)
        dphi = np.sum(amp * freq * np.cos(arg), axis=1)
        ddphi = -np.sum(amp * freq ** 2 * np.sin(arg), axis=1)
        return phi, dphi, ddphi
    return at


def good_trajectories(robot, dyn, rng, count, times=np.linspace(0.0, 1.0, 41), margin=0.25):
    """``count`` trajectories that stay reachable and away from both singularities."""
    legs = Legs(robot)
    lo, hi = np.radians(np.array(robot.parallel.phi_limits)).T
    found = []
    while len(found) < count:
        phi0 = rng.uniform(lo + 0.3, hi - 0.3)
        at = trajectory(phi0, rng)
        phi, dphi, ddphi = at(np.concatenate([times, times[[0, -1]] + [-0.01, 0.01]]))
        p, _, _, status = dyn.platform_motion(phi, dphi, ddphi)
        if (status != 0).any():
            continue
        direct, inverse = legs.measures(phi, p)
        if np.abs(direct).min() > margin and inverse.min() > margin:
            found.append(at)
    return found


def d_dt(function, t, step):
    """(len(t), ...) 8th-order central first derivative of ``function`` (batched over t)."""
    samples = np.stack([function(t + k * step) for k in OFFSETS])     # (9, len(t), ...)
    return np.tensordot(D1, samples, axes=1) / step


@pytest.fixture(scope="module")
def setup():
    robot = load_robot()
    return robot, dynamics_module(None), Legs(robot)


# --- (a) power balance ------------------------------------------------------------------------

def test_power_balance_along_random_trajectories(setup):
    robot, dyn, _ = setup
    rng = np.random.default_rng(20)
    times = np.linspace(0.0, 1.0, 41)
    worst = 0.0
    for at in good_trajectories(robot, dyn, rng, 6, times):
        f0, f1, w = rng.uniform(-40, 40, 3), rng.uniform(-20, 20, 3), rng.uniform(1, 4)

        def force(t):
            return f0 + f1 * np.sin(w * np.asarray(t))[:, None]

        def total_energy(t):
            phi, dphi, ddphi = at(t)
            energy, status = dyn.parallel_energy(phi, dphi)
            assert (status == 0).all()
            return energy.sum(axis=-1)

        phi, dphi, ddphi = at(times)
        Q, lam, status = dyn.parallel_id(phi, dphi, ddphi, force(times))
        _, dp, _, _ = dyn.platform_motion(phi, dphi, ddphi)
        assert (status == 0).all()
        power = np.sum(Q * dphi, -1) + np.sum(force(times) * dp, -1)
        rate = d_dt(total_energy, times, 1e-3)
        residual = np.abs(power - rate).max() / np.abs(power).max()
        worst = max(worst, residual)
    print(f"parallel power balance: max |sum Q dphi + F.dp - dE/dt| / max |power| = {worst:.1e}")
    assert worst < 1e-8


def test_energy_program_matches_independent_energy(setup):
    robot, dyn, legs = setup
    rng = np.random.default_rng(21)
    at = good_trajectories(robot, dyn, rng, 1)[0]
    phi, dphi, ddphi = at(np.linspace(0, 1, 20))
    energy, status = dyn.parallel_energy(phi, dphi)
    p, dp, _, _ = dyn.platform_motion(phi, dphi, ddphi)
    kinetic, potential = legs.energy(phi, dphi, p, dp)
    assert np.allclose(energy[:, 0], kinetic, rtol=1e-12)
    assert np.allclose(energy[:, 1], potential, rtol=1e-12)


# --- (b) statics by virtual work --------------------------------------------------------------

def test_platform_force_enters_as_minus_jacobian_transpose(setup):
    """Q(F) - Q(0) = -J^T F (J = dp/dphi): the actuators hold the force against the platform."""
    robot, dyn, legs = setup
    rng = np.random.default_rng(22)
    for at in good_trajectories(robot, dyn, rng, 3):
        phi, dphi, ddphi = at(np.linspace(0, 1, 10))
        force = rng.uniform(-100, 100, size=(10, 3))
        Q_f, _, _ = dyn.parallel_id(phi, dphi, ddphi, force)
        Q_0, _, _ = dyn.parallel_id(phi, dphi, ddphi, np.zeros(3))
        p, _, _, _ = dyn.platform_motion(phi, dphi, ddphi)
        J = legs.jacobian(phi, legs.polish(phi, p))
        expected = -np.einsum("nij,ni->nj", J, force)
        assert np.allclose(Q_f - Q_0, expected, rtol=1e-11, atol=1e-9)


def test_static_torques_are_the_potential_gradient(setup):
    """At rest (dphi = ddphi = 0, F = 0): Q = dV/dphi, V the potential as a function of phi."""
    robot, dyn, _ = setup
    rng = np.random.default_rng(23)
    at = good_trajectories(robot, dyn, rng, 1)[0]
    phi = at(np.linspace(0, 1, 8))[0]
    zero = np.zeros_like(phi)
    Q, _, _ = dyn.parallel_id(phi, zero, zero, np.zeros(3))
    step = 1e-4
    grad = np.empty_like(phi)
    for j in range(3):
        shifted = np.stack([phi + k * step * np.eye(3)[j] for k in OFFSETS])
        potential = dyn.parallel_energy(shifted, np.zeros_like(shifted))[0][..., 1]
        grad[:, j] = np.tensordot(D1, potential, axes=1) / step
    assert np.allclose(Q, grad, rtol=1e-8, atol=1e-8), np.abs(Q - grad).max()


# --- (c) Newton-Euler on the lumped bodies ----------------------------------------------------

def test_lagrange_matches_newton_euler_on_lumped_bodies(setup):
    robot, dyn, legs = setup
    rng = np.random.default_rng(24)
    worst_q = worst_l = 0.0
    for at in good_trajectories(robot, dyn, rng, 5):
        phi, dphi, ddphi = at(np.linspace(0, 1, 30))
        dphi = dphi * rng.uniform(0.5, 4.0)        # faster: strong velocity terms
        force = rng.uniform(-80, 80, size=(30, 3))
        Q, lam, status = dyn.parallel_id(phi, dphi, ddphi, force)
        assert (status == 0).all()
        p, _, _, _ = dyn.platform_motion(phi, dphi, ddphi)
        Q_ne, lam_ne = legs.newton_euler(phi, dphi, ddphi, force, legs.polish(phi, p))
        worst_q = max(worst_q, np.abs(Q - Q_ne).max() / np.abs(Q_ne).max())
        worst_l = max(worst_l, np.abs(lam - lam_ne).max() / np.abs(lam_ne).max())
    print(f"Lagrange vs Newton-Euler: Q {worst_q:.1e}, lambda {worst_l:.1e} (relative)")
    assert worst_q < 1e-10 and worst_l < 1e-10


# --- (d) the paper's equations as printed -----------------------------------------------------

@pytest.fixture(scope="module")
def symbolic():
    return LumpedModel(ParallelRobot())


def _printed(model):
    """Eqs. 39, 40, 41, 43-47, 49, 50 as printed, in the model's symbols (eq. 46: rates as
    printed, not squared)."""
    par = model.par
    X, Y, Z = par.p
    dX, dY, dZ = model.dq[3:]
    m_p, m_a, m_b, a = model.m_p, model.m_a, model.m_b, par.a
    g = sp.Symbol("g", positive=True)
    speed2 = dX**2 + dY**2 + dZ**2
    dphi = model.dq[:3]
    return {
        "39": sp.Rational(1, 2) * m_p * speed2,
        "40": [sp.Rational(1, 2) * (m_a * a**2 / 3) * dphi[i]**2 for i in range(3)],
        "41": [sp.Rational(1, 2) * m_p * speed2 + sp.Rational(1, 2) * m_b * a**2 * dphi[i]**2
               for i in range(3)],
        "43": m_p * g * Z,
        "44": [sp.Rational(1, 2) * m_a * g * a * sp.sin(par.phi[i]) for i in range(3)],
        "45": [m_b * g * (Z + a * sp.sin(par.phi[i])) for i in range(3)],
        "46": (sp.Rational(1, 2) * (m_p + 3 * m_b) * speed2
               + sp.Rational(1, 2) * (m_a * a**2 / 3 + m_b * a**2) * sum(dphi)
               - (m_p + 3 * m_b) * g * Z
               - (m_a / 2 + m_b) * g * a * sum(sp.sin(f) for f in par.phi)),
    }


def _euler_lagrange(model, L):
    return [sp.expand(model.rate(sp.diff(L, dx)) - sp.diff(L, x)) for x, dx in zip(model.q, model.dq)]


def _equations_47_to_52(model):
    """(6,) printed (LHS - RHS) of eqs. 50-52 (phi rows) and 47-49 (X, Y, Z rows), in eq. 36's
    order; lambda, F_P, Q_4..6 as symbols."""
    par = model.par
    X, Y, Z = par.p
    m_p, m_a, m_b, a, h, r = model.m_p, model.m_a, model.m_b, par.a, par.h, par.r
    g = sp.Symbol("g", positive=True)
    lam = sp.symbols("lambda1:4")
    F = sp.symbols("F_PX F_PY F_PZ")
    Q = sp.symbols("Q4:7")
    ddX, ddY, ddZ = model.ddq[3:]
    cb = [sp.cos(b) for b in par.beta]
    sb = [sp.sin(b) for b in par.beta]
    c = [sp.cos(f) for f in par.phi]
    s = [sp.sin(f) for f in par.phi]
    out = []
    for i in range(3):                                     # eqs. 50-52
        out.append((m_a * a**2 / 3 + m_b * a**2) * model.ddq[i]
                   + (m_a / 2 + m_b) * g * a * c[i]
                   - Q[i] - 2 * a * lam[i] * ((X * cb[i] + Y * sb[i] + h - r) * s[i] - Z * c[i]))
    out.append((m_p + 3 * m_b) * ddX - F[0]                  # eq. 47
               - 2 * sum(lam[i] * (X + h * cb[i] - r * cb[i] - a * cb[i] * c[i]) for i in range(3)))
    out.append((m_p + 3 * m_b) * ddY - F[1]                  # eq. 48
               - 2 * sum(lam[i] * (Y + h * sb[i] - r * sb[i] - a * sb[i] * c[i]) for i in range(3)))
    out.append((m_p + 3 * m_b) * ddZ + (m_p + 3 * m_b) * g - F[2]   # eq. 49
               - 2 * sum(lam[i] * (Z - a * s[i]) for i in range(3)))
    return out, lam, F, Q


def _matches_printed_equations(model, lhs) -> list[bool]:
    """Per row of eq. 35 (eq. 36's order), whether ``lhs`` (the Euler-Lagrange side) with the
    constraint terms gives the printed eq. 50-52 / 47-49."""
    printed, lam, F, Q = _equations_47_to_52(model)
    forces = list(Q) + list(F)              # Q_j of eq. 35: actuator torques, then F_P
    out = []
    for j in range(6):
        ours = lhs[j] - forces[j] - sum(lam[i] * model.grad_gamma[i, j] for i in range(3))
        out.append(sp.simplify(sp.expand(ours - printed[j])) == 0)
    return out


def test_derived_energies_match_eqs_39_40_43_44_45(symbolic):
    printed, parts = _printed(symbolic), symbolic.parts
    assert sp.expand(parts["K_p"] - printed["39"]) == 0
    assert sp.expand(parts["U_p"] - printed["43"]) == 0
    for i in range(3):
        assert sp.simplify(parts["K_a"][i] - printed["40"][i]) == 0
        assert sp.simplify(parts["U_a"][i] - printed["44"][i]) == 0
        assert sp.simplify(parts["U_b"][i] - printed["45"][i]) == 0


def test_derived_equations_are_eqs_47_to_52(symbolic):
    """Eq. 35 with the derived Lagrangian gives eqs. 47-52 exactly as printed (with the paper's
    naming: actuator torques Q_4..6 on the phi rows, F_P on the X, Y, Z rows; see erratum 3)."""
    assert _matches_printed_equations(symbolic, symbolic.lhs) == [True] * 6


def test_eq41_as_printed_is_wrong(symbolic):
    """Eq. 41 prints m_p where m_b belongs: the derived K_bi has m_b, and the printed one would
    make the platform rows (m_p + 3 m_p) ddp, not the (m_p + 3 m_b) ddp of eqs. 47-49."""
    printed, parts = _printed(symbolic), symbolic.parts
    for i in range(3):
        assert sp.simplify(parts["K_b"][i] - printed["41"][i]) != 0
        fixed = printed["41"][i].subs(symbolic.m_p, symbolic.m_b)
        assert sp.simplify(parts["K_b"][i] - fixed) == 0
    kinetic = parts["K_p"] + sum(parts["K_a"]) + sum(printed["41"])
    lagrangian = kinetic - symbolic.potential
    rows = _matches_printed_equations(symbolic, _euler_lagrange(symbolic, lagrangian))
    assert rows == [True, True, True, False, False, False]


def test_eq46_as_printed_is_wrong(symbolic):
    """Eq. 46 prints the actuator rates unsquared: its Euler-Lagrange equations lose the
    inertia term (1/3 m_a a^2 + m_b a^2) ddphi that eqs. 50-52 print; squared, eq. 46 is the
    derived Lagrangian exactly."""
    printed = _printed(symbolic)["46"]
    rows = _matches_printed_equations(symbolic, _euler_lagrange(symbolic, printed))
    assert rows == [False, False, False, True, True, True]
    squared = printed.subs({dx: dx**2 for dx in symbolic.dq[:3]})
    assert sp.simplify(sp.expand(squared - symbolic.lagrangian)) == 0


# --- (e) platform motion against finite differences -------------------------------------------

def test_platform_motion_matches_finite_differences(setup):
    robot, dyn, legs = setup
    rng = np.random.default_rng(25)
    times = np.linspace(0.0, 1.0, 25)
    worst_v = worst_a = 0.0
    for at in good_trajectories(robot, dyn, rng, 5, times):
        phi, dphi, ddphi = at(times)
        p, dp, ddp, status = dyn.platform_motion(phi, dphi, ddphi)
        assert (status == 0).all()
        assert np.abs(legs.closure(phi, p)).max() < 1e-12

        def position(t):
            return dyn.platform_motion(*at(t))[0]

        step = 2e-3
        samples = np.stack([position(times + k * step) for k in OFFSETS])
        fd_v = np.tensordot(D1, samples, axes=1) / step
        fd_a = np.tensordot(D2, samples, axes=1) / step**2
        worst_v = max(worst_v, np.abs(dp - fd_v).max() / np.abs(dp).max())
        worst_a = max(worst_a, np.abs(ddp - fd_a).max() / np.abs(ddp).max())
        # and the independent closed-form motion
        ind_v, ind_a = legs.motion(phi, dphi, ddphi, legs.polish(phi, p))
        assert np.allclose(dp, ind_v, rtol=1e-11, atol=1e-11)
        assert np.allclose(ddp, ind_a, rtol=1e-10, atol=1e-10)
    print(f"platform motion vs finite differences: dp {worst_v:.1e}, ddp {worst_a:.1e} (relative)")
    assert worst_v < 1e-8 and worst_a < 1e-6


def test_parallel_id_reports_failures(setup):
    robot, dyn, _ = setup
    phi = np.array([[np.radians(150.0)] * 3, [np.nan, 0.5, 0.5]])
    Q, lam, status = dyn.parallel_id(phi, np.zeros(3), np.zeros(3), np.zeros(3))
    assert status[1] == -1                     # NONFINITE
    if status[0] != 0:                          # unreachable or singular: NaN, not garbage
        assert np.isnan(Q[0]).all()
