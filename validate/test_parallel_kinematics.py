"""The parallel robot: eq. 37, FK and IK against each other and against an independent
evaluation of the loop-closure constraints, the Jacobian against finite differences."""
import numpy as np
import sympy as sp

from conftest import random_phi
from hybrid8.parallel import ParallelRobot
from hybrid8.program import STATUS


def closure(robot, phi, p):
    """(..., 3) |C_i - B_i|^2 - b^2, written here independently of derive/ (numpy)."""
    par = robot.parallel
    beta = np.radians(par.beta)
    u = np.stack([np.cos(beta), np.sin(beta), np.zeros(3)], axis=-1)          # (3, 3)
    phi = np.asarray(phi)[..., :, None]
    B = (par.r + par.a * np.cos(phi)) * u + par.a * np.sin(phi) * np.array([0, 0, 1.0])
    C = np.asarray(p)[..., None, :] + par.h * u
    return np.sum((C - B) ** 2, axis=-1) - par.b ** 2


def test_constraint_is_eq37():
    robot = ParallelRobot()
    for i in range(3):
        assert sp.expand(robot.constraints[i] - robot.paper_constraint(i)) == 0


def test_dgamma_dphi_simplifies_as_eqs_50_to_52():
    """dGamma_i/dphi_i = 2a[(X cb + Y sb + h - r) sin phi - Z cos phi] (the a^2 terms cancel)."""
    robot = ParallelRobot()
    X, Y, Z = robot.p
    for i in range(3):
        cb, sb, f = sp.cos(robot.beta[i]), sp.sin(robot.beta[i]), robot.phi[i]
        printed = 2 * robot.a * ((X * cb + Y * sb + robot.h - robot.r) * sp.sin(f) - Z * sp.cos(f))
        assert sp.simplify(robot.jacobian_phi[i, i] - printed) == 0


def test_fk_satisfies_the_constraints_and_mode_orders_heights(robot, kin):
    rng = np.random.default_rng(10)
    phi = random_phi(robot, rng, 5000)
    up, st_up = kin.parallel_fk(phi, 1)
    down, st_down = kin.parallel_fk(phi, -1)
    ok = (st_up == 0) & (st_down == 0)
    assert ok.sum() > 2000
    assert np.abs(closure(robot, phi[ok], up[ok])).max() < 1e-12
    assert np.abs(closure(robot, phi[ok], down[ok])).max() < 1e-12
    assert (up[ok, 2] >= down[ok, 2]).all()
    # Where FK fails, the three spheres really do not meet: no nearby platform closes the loops.
    assert set(np.unique(st_up[~ok])) <= {STATUS["UNREACHABLE"]}


def test_ik_all_eight_combinations_reproduce_the_platform(robot, kin):
    rng = np.random.default_rng(11)
    phi = random_phi(robot, rng, 20000)
    p, status = kin.parallel_fk(phi, 1)
    p = p[status == 0]
    phis, st = kin.parallel_ik(p)
    assert (st == 0).all()
    # Each leg closes its loop for each of its two branches (the IK's own target).
    assert np.abs(closure(robot, phis, p[:, None, :])).max() < 1e-12
    # And FK of every combination, in the right assembly mode, returns the platform.
    errors, measures, singular = [], [], 0
    for mode in (1, -1):
        back, st_back = kin.parallel_fk(phis, mode)
        _, measure, _ = kin.parallel_jacobian(phis, mode)
        errors.append(np.where(st_back == 0, np.abs(back - p[:, None, :]).max(axis=-1), np.inf))
        measures.append(np.abs(measure[..., 0]))
        singular += np.count_nonzero(st_back == STATUS["SINGULAR"])
    nearer = errors[0] <= errors[1]
    worst = np.where(nearer, errors[0], errors[1])
    direct = np.where(nearer, measures[0], measures[1])
    # A combination whose FK is singular sits where the two assembly modes meet (the rod sphere
    # centres' plane is vertical); such combinations are rare.
    assert singular < 1e-4 * worst.size
    finite = np.isfinite(worst)
    # FK is ill-conditioned next to a direct singularity: the error grows as 1/|det measure|
    # (measured: error * |measure| <= 1.9e-11 over 1.1e6 combinations). Away from it, 1e-9.
    assert (worst[finite] * direct[finite]).max() < 1e-10
    conditioned = finite & (direct > 0.01)
    assert worst[conditioned].max() < 1e-9, worst[conditioned].max()
    # The original actuator angles are among the combinations.
    found = np.abs(phis - phi[status == 0][:, None, :]).max(axis=-1).min(axis=-1)
    assert found.max() < 1e-9


def test_unreachable_platform_and_nonfinite(kin):
    assert kin.parallel_ik([0.0, 0.0, 5.0])[1] == STATUS["UNREACHABLE"]
    assert kin.parallel_ik([0.0, np.inf, 1.0])[1] == STATUS["NONFINITE"]
    assert kin.parallel_fk([0.1, 0.2, 0.3], 0)[1] == STATUS["BAD_ARGUMENT"]


def test_jacobian_matches_finite_differences(robot, kin):
    rng = np.random.default_rng(12)
    phi = random_phi(robot, rng, 400)
    J, measures, status = kin.parallel_jacobian(phi, 1)
    h = 1e-6
    checked = 0
    for k in np.flatnonzero((status == 0) & (np.abs(measures[:, 0]) > 0.05)):
        cols = []
        for e in np.eye(3):
            plus, s1 = kin.parallel_fk(phi[k] + h * e, 1)
            minus, s2 = kin.parallel_fk(phi[k] - h * e, 1)
            cols.append((plus - minus) / (2 * h))
        assert np.abs(np.column_stack(cols) - J[k]).max() < 1e-6
        checked += 1
    assert checked > 50


def test_singularity_measures_are_normalised_determinants(robot, kin):
    rng = np.random.default_rng(13)
    phi = random_phi(robot, rng, 200)
    p, status = kin.parallel_fk(phi, 1)
    J, measures, st = kin.parallel_jacobian(phi, 1)
    par = robot.parallel
    beta = np.radians(par.beta)
    for k in np.flatnonzero(status == 0):
        u = np.stack([np.cos(beta), np.sin(beta), np.zeros(3)], axis=-1)
        B = (par.r + par.a * np.cos(phi[k]))[:, None] * u + (par.a * np.sin(phi[k]))[:, None] * [0, 0, 1]
        rods = p[k] + par.h * u - B                          # C_i - B_i, length b
        assert abs(measures[k, 0] - np.linalg.det(rods) / par.b**3) < 1e-12
        link = B - par.r * u                                  # A_i -> B_i, length a
        inverse = np.prod([2 * rods[i] @ (np.cross([-np.sin(beta[i]), np.cos(beta[i]), 0], link[i]))
                           for i in range(3)]) / (2 * par.a * par.b) ** 3
        assert abs(abs(measures[k, 1]) - abs(inverse)) < 1e-12
