"""The whole robot's control dynamics in actuator coordinates (derive/hybrid_control.py):
the mass matrix (CRBA of the arm and the lumped parallel model, reduced through the derived
parallel Jacobian) against the equations of motion of a second derivation (Newton-Euler on the
platform + Lagrange with multipliers, ``inverse_dynamics``), against the energies, and the
forward dynamics against the inverse, along random trajectories of all eight joints, for the
paper robot and a skewed one; SINGULAR at the parallel robot's direct singularity.

Checks: inverse_dynamics = M ddq + h; gravity = inverse_dynamics(q, 0, 0); M symmetric
positive definite; 1/2 dq^T M dq = the kinetic energy of parallel_energy + serial_energy;
forward_dynamics(q, dq, inverse_dynamics(q, dq, ddq, f)) = ddq, with and without a tool wrench.
"""
from __future__ import annotations

import numpy as np
import pytest

from hybrid8.robot import load_robot
from test_coupled_dynamics import whole_trajectories
from test_rnea import CUSTOM_ROBOT, dynamics_module, relative

ROBOTS = pytest.mark.parametrize("text", [None, CUSTOM_ROBOT], ids=["paper", "skewed"])


def _states(text, seed, count=6):
    robot = load_robot(text=text) if text else load_robot()
    dyn = dynamics_module(text)
    rng = np.random.default_rng(seed)
    times = np.linspace(0.0, 1.0, 25)
    states = [at(times) for at in whole_trajectories(robot, dyn, rng, count, times)]
    q, dq, ddq = (np.concatenate([s[k] for s in states]) for k in range(3))
    wrench = np.concatenate([rng.uniform(-50, 50, (len(q), 3)), rng.uniform(-5, 5, (len(q), 3))],
                            axis=1)
    return robot, dyn, q, dq, ddq, wrench


@ROBOTS
def test_inverse_dynamics_is_mass_matrix_times_acceleration_plus_nle(text):
    robot, dyn, q, dq, ddq, _ = _states(text, 40)
    tau, status = dyn.inverse_dynamics(q, dq, ddq)
    assert (status == 0).all()
    M, status = dyn.mass_matrix(q)
    assert M.shape == (len(q), 8, 8) and (status == 0).all()
    h, status = dyn.nle(q, dq)
    assert (status == 0).all()
    assert relative(np.einsum("nij,nj->ni", M, ddq) + h, tau) < 1e-9


@ROBOTS
def test_gravity_holds_the_robot_still(text):
    robot, dyn, q, *_ = _states(text, 41)
    g, status = dyn.gravity(q)
    assert (status == 0).all()
    zero = np.zeros_like(q)
    tau, _ = dyn.inverse_dynamics(q, zero, zero)
    assert relative(g, tau) < 1e-12
    h, _ = dyn.nle(q, zero)
    assert relative(h, g) < 1e-12


@ROBOTS
def test_mass_matrix_is_symmetric_positive_definite_and_gives_the_kinetic_energy(text):
    robot, dyn, q, dq, *_ = _states(text, 42)
    M, _ = dyn.mass_matrix(q)
    assert np.array_equal(M, np.swapaxes(M, 1, 2))
    assert np.linalg.eigvalsh(M).min() > 0
    p, dp, _, _ = dyn.platform_motion(q[:, :3], dq[:, :3], np.zeros((len(q), 3)))
    parallel, _ = dyn.parallel_energy(q[:, :3], dq[:, :3])
    arm, _ = dyn.serial_energy(q[:, 3:], dq[:, 3:], p, dp)
    kinetic = parallel[:, 0] + arm[:, 0]
    quadratic = 0.5 * np.einsum("ni,nij,nj->n", dq, M, dq)
    assert np.abs(quadratic - kinetic).max() < 1e-12 * max(1.0, np.abs(kinetic).max())


@ROBOTS
def test_forward_dynamics_inverts_inverse_dynamics(text):
    robot, dyn, q, dq, ddq, wrench = _states(text, 43)
    for f_tool in (None, wrench):
        tau, _ = dyn.inverse_dynamics(q, dq, ddq, f_tool)
        back, status = dyn.forward_dynamics(q, dq, tau, f_tool)
        assert (status == 0).all()
        assert relative(back, ddq) < 1e-8


def test_direct_singularity_is_singular_not_huge():
    """Bisect from an assembling phi towards one that does not, down to where the assembly
    modes meet (det dGamma/dp = 0): there mass_matrix, gravity, nle and forward_dynamics
    fail SINGULAR (or the parallel FK does) and never return a non-finite or huge result."""
    dyn = dynamics_module(None)
    from hybrid8.generated import kinematics as kin
    robot = load_robot()
    limits = np.radians(np.array(robot.joint_limits_deg))
    rng = np.random.default_rng(44)
    found = 0
    for _ in range(400):
        a, b = rng.uniform(limits[:3, 0], limits[:3, 1], size=(2, 3))
        if kin.parallel_fk(a, robot.parallel.mode)[1] != 0:
            continue
        if kin.parallel_fk(b, robot.parallel.mode)[1] != kin.UNREACHABLE:
            continue
        lo, hi = a, b
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            status = kin.parallel_fk(mid, robot.parallel.mode)[1]
            if status == kin.SINGULAR:
                break
            lo, hi = (mid, hi) if status == 0 else (lo, mid)
        if status != kin.SINGULAR:
            continue
        q = np.concatenate([mid, np.radians([10, 20, 30, 40, 50])])
        zero = np.zeros(8)
        for result in (dyn.mass_matrix(q), dyn.gravity(q), dyn.nle(q, zero),
                       dyn.forward_dynamics(q, zero, zero)):
            assert result[-1] == kin.SINGULAR and np.isnan(result[0]).all()
        found += 1
        if found == 3:
            break
    assert found == 3


def test_nonfinite_inputs_fail():
    dyn = dynamics_module(None)
    q = np.radians([70, 85, 65, 45, 50, 160, 60, 35])
    bad = q.copy()
    bad[4] = np.inf
    for result in (dyn.mass_matrix(bad), dyn.gravity(bad), dyn.nle(bad, np.zeros(8)),
                   dyn.forward_dynamics(q, np.full(8, np.nan), np.zeros(8))):
        assert result[-1] == -1 and np.isnan(result[0]).all()
