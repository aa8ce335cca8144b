"""The arm's control dynamics (derive/arm_control.py, derive/crba.py) against Pinocchio's
independent algorithms on the arm behind three prismatic joints (validate/reference_pinocchio.py):
``crba``, ``computeGeneralizedGravity``, ``nonLinearEffects``, ``computeCoriolisMatrix`` and
``aba`` (on the model with the prismatic joints locked, gravity minus the platform's
acceleration), for the paper robot and a robot with products of inertia, COM offsets in every
direction and a tilted gravity; and the identities that tie them together: serial_rnea =
M ddtheta + h, dM/dt - 2C skew-symmetric (dM/dt by central differences of our M), C dtheta = h
minus the gravity and platform terms, forward dynamics inverting Newton-Euler with a tool wrench.
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

import reference_pinocchio
from hybrid8.robot import default_robot_text
from test_rnea import CUSTOM_ROBOT, dynamics_module, random_states, relative, robot_and_reference

pin = pytest.importorskip("pinocchio")

TOL = 1e-9
ROBOTS = pytest.mark.parametrize("text", [None, CUSTOM_ROBOT], ids=["paper", "skewed"])


def _states(text, seed, n=120):
    robot, ref = robot_and_reference(text)
    return robot, ref, dynamics_module(text), random_states(robot, np.random.default_rng(seed), n)


def _q(ref, theta, p=None):
    return ref.q_of(np.zeros(3) if p is None else p, theta)


@ROBOTS
def test_mass_matrix_matches_crba(text):
    robot, ref, dyn, (theta, *_) = _states(text, 10)
    M, status = dyn.serial_mass_matrix(theta)
    assert M.shape == (len(theta), 5, 5) and (status == 0).all()
    expected = np.array([ref.mass_matrix(np.zeros(3), t) for t in theta])
    assert relative(M.reshape(-1, 25), expected[:, 3:, 3:].reshape(-1, 25)) < TOL
    assert np.array_equal(M, np.swapaxes(M, 1, 2))
    assert np.linalg.eigvalsh(M).min() > 0


@ROBOTS
def test_gravity_matches_pinocchio(text):
    robot, ref, dyn, (theta, *_) = _states(text, 11)
    g, status = dyn.serial_gravity(theta)
    assert (status == 0).all()
    expected = np.array([pin.computeGeneralizedGravity(ref.model, ref.data, _q(ref, t))[3:]
                         for t in theta])
    assert relative(g, expected) < TOL


@ROBOTS
def test_nle_matches_pinocchio_on_the_accelerating_platform(text):
    robot, ref, dyn, (theta, dtheta, _, base_acc, _) = _states(text, 12)
    h, status = dyn.serial_nle(theta, dtheta, base_acc)
    assert (status == 0).all()
    rng = np.random.default_rng(0)
    expected = []
    for k in range(len(theta)):
        v = ref.q_of(rng.uniform(-1, 1, 3), dtheta[k])        # the platform's velocity: any
        a = ref.q_of(base_acc[k], np.zeros(5))
        expected.append(pin.rnea(ref.model, ref.data, _q(ref, theta[k]), v, a)[3:])
    assert relative(h, np.array(expected)) < TOL
    still, _ = dyn.serial_nle(theta, dtheta, np.zeros(3))
    expected = [pin.nonLinearEffects(ref.model, ref.data, _q(ref, t),
                                     ref.q_of(np.zeros(3), dt))[3:] for t, dt in zip(theta, dtheta)]
    assert relative(still, np.array(expected)) < TOL


@ROBOTS
def test_rnea_is_mass_matrix_times_acceleration_plus_nle(text):
    robot, ref, dyn, (theta, dtheta, ddtheta, base_acc, f_tool) = _states(text, 13)
    tau, _, _ = dyn.serial_rnea(theta, dtheta, ddtheta, base_acc)
    M, _ = dyn.serial_mass_matrix(theta)
    h, _ = dyn.serial_nle(theta, dtheta, base_acc)
    assert relative(np.einsum("nij,nj->ni", M, ddtheta) + h, tau) < TOL


@ROBOTS
def test_coriolis_matrix_matches_pinocchio_and_is_christoffel(text):
    robot, ref, dyn, (theta, dtheta, *_) = _states(text, 14, n=60)
    C, status = dyn.serial_coriolis_matrix(theta, dtheta)
    assert C.shape == (len(theta), 5, 5) and (status == 0).all()
    expected = np.array([pin.computeCoriolisMatrix(ref.model, ref.data, _q(ref, t),
                                                   ref.q_of(np.zeros(3), dt))[3:, 3:]
                         for t, dt in zip(theta, dtheta)])
    assert relative(C.reshape(-1, 25), expected.reshape(-1, 25)) < TOL
    # C dtheta: the velocity terms of h (gravity removed by a base acceleration equal to g)
    h_velocity, _ = dyn.serial_nle(theta, dtheta, np.broadcast_to(robot.gravity, (len(theta), 3)))
    assert relative(np.einsum("nij,nj->ni", C, dtheta), h_velocity) < TOL
    # dM/dt - 2 C is skew-symmetric; dM/dt by central differences along dtheta
    step = 1e-6
    plus, _ = dyn.serial_mass_matrix(theta + step * dtheta)
    minus, _ = dyn.serial_mass_matrix(theta - step * dtheta)
    N = (plus - minus) / (2 * step) - 2 * C
    scale = np.abs(C).max()
    assert np.abs(N + np.swapaxes(N, 1, 2)).max() < 1e-7 * scale


@ROBOTS
def test_forward_dynamics_matches_aba(text):
    robot, ref, dyn, (theta, dtheta, ddtheta, base_acc, _) = _states(text, 15, n=60)
    rng = np.random.default_rng(1)
    tau = rng.uniform(-20, 20, theta.shape)
    ddtheta, status = dyn.serial_forward_dynamics(theta, dtheta, tau, base_acc)
    assert (status == 0).all()
    robot_dict = tomllib.loads(text or default_robot_text())
    expected = []
    for k in range(len(theta)):
        # on a base accelerating by a the arm feels gravity g - a
        arm, data = reference_pinocchio.build_fixed_arm(robot_dict,
                                                        np.asarray(robot.gravity) - base_acc[k])
        expected.append(pin.aba(arm, data, theta[k], dtheta[k], tau[k]))
    assert relative(ddtheta, np.array(expected)) < 1e-8


@ROBOTS
def test_forward_dynamics_inverts_newton_euler_with_a_tool_wrench(text):
    robot, ref, dyn, (theta, dtheta, ddtheta, base_acc, f_tool) = _states(text, 16)
    tau, _, _ = dyn.serial_rnea(theta, dtheta, ddtheta, base_acc, f_tool)
    back, status = dyn.serial_forward_dynamics(theta, dtheta, tau, base_acc, f_tool)
    assert (status == 0).all()
    assert relative(back, ddtheta) < 1e-8


def test_at_the_arm_singularities_the_mass_matrix_stays_regular():
    """Stretched / folded elbow and the wrist singularity are kinematic: M stays positive
    definite and forward dynamics solves (status 0)."""
    dyn = dynamics_module(None)
    theta = np.radians([[0, 0, 0, 0, 0], [30, 45, 90, 0, 90], [0, 90, -90, 180, -90],
                        [170, -90, 180, 0, 0]])
    M, status = dyn.serial_mass_matrix(theta)
    assert (status == 0).all() and np.linalg.eigvalsh(M).min() > 0
    dd, status = dyn.serial_forward_dynamics(theta, np.ones((4, 5)), np.ones((4, 5)), np.zeros(3))
    assert (status == 0).all() and np.isfinite(dd).all()


def test_nonfinite_and_huge_inputs_fail():
    dyn = dynamics_module(None)
    theta = np.zeros(5)
    _, status = dyn.serial_mass_matrix(np.array([np.nan, 0, 0, 0, 0]))
    assert status == -1
    out, status = dyn.serial_forward_dynamics(theta, np.full(5, 1e200), theta, np.zeros(3))
    assert status == -6 and np.isnan(out).all()
