"""The arm: FK and Jacobian against Pinocchio and SymPy; IK (5-D and 6-D) every branch by FK."""
import math

import numpy as np
import sympy as sp
from hypothesis import given, settings, strategies as st

from conftest import random_theta
from hybrid8.kinematics import arm_of, kinematics_programs
from hybrid8.program import STATUS, evaluate
from hybrid8.serial import SerialArm

TOL = 1e-9


def test_fk_and_jacobian_match_pinocchio(robot, kin, reference):
    rng = np.random.default_rng(1)
    theta = random_theta(robot, rng, 300)
    T = kin.serial_fk(theta)
    J = kin.serial_jacobian(theta)
    worst_T = max(np.abs(T[k] - reference.serial_tool_pose(theta[k])).max() for k in range(len(theta)))
    worst_J = max(np.abs(J[k] - reference.serial_jacobian(theta[k])).max() for k in range(len(theta)))
    assert worst_T < 1e-12 and worst_J < 1e-12, (worst_T, worst_J)


def test_hybrid_fk_matches_pinocchio(robot, kin, reference):
    rng = np.random.default_rng(2)
    from conftest import random_phi
    phi, theta = random_phi(robot, rng, 100), random_theta(robot, rng, 100)
    p, T, status = kin.fk(phi, theta, 1)
    ok = status == 0
    assert ok.sum() > 30  # about 65 % of uniform random actuator angles assemble
    worst = max(np.abs(T[k] - reference.tool_pose(p[k], theta[k])).max() for k in np.flatnonzero(ok))
    assert worst < 1e-12


def test_fk_matches_sympy_model(robot, kin):
    """Generated NumPy against the symbolic model evaluated with 30 digits."""
    arm = arm_of(robot)
    rng = np.random.default_rng(3)
    for theta in random_theta(robot, rng, 4):
        exact = arm.tool_pose.evalf(30, subs=dict(zip(arm.theta, map(sp.Float, theta))))
        jac = arm.jacobian.evalf(30, subs=dict(zip(arm.theta, map(sp.Float, theta))))
        assert np.abs(np.array(exact, dtype=float) - kin.serial_fk(theta)).max() < 1e-14
        assert np.abs(np.array(jac, dtype=float) - kin.serial_jacobian(theta)).max() < 1e-14


def test_symbolic_wrist_reach_identity():
    """|W|^2 = L1^2 + L2^2 + 2 L1 L2 sin(theta3): the identity the elbow branches rest on."""
    arm = SerialArm()
    reach = sum(e**2 for e in arm.wrist_in_frame1)
    assert sp.simplify(reach - (arm.L1**2 + arm.L2**2 + 2 * arm.L1 * arm.L2 * sp.sin(arm.theta[2]))) == 0
    assert sp.simplify(arm.wrist_in_frame1[1]) == 0


def _angles_close(a, b):
    return np.abs((np.asarray(a) - np.asarray(b) + np.pi) % (2 * np.pi) - np.pi)


def _check_ik5(kin, theta):
    T = kin.serial_fk(theta)
    solutions, status = kin.serial_ik5(T[:3, 3], T[:3, 0])
    assert status == 0
    T_all = kin.serial_fk(solutions)
    point_err = np.abs(T_all[:, :3, 3] - T[:3, 3]).max()
    axis_err = np.abs(T_all[:, :3, 0] - T[:3, 0]).max()
    assert point_err < TOL and axis_err < TOL, (point_err, axis_err)
    return solutions, T


@settings(max_examples=150, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=5, max_size=5))
def test_ik5_every_branch_reproduces_the_target(kin, robot, unit):
    lo, hi = np.radians(np.array([link.limits for link in robot.serial.links])).T
    theta = lo + (np.asarray(unit) + 1.0) / 2.0 * (hi - lo)
    solutions, T = _check_ik5(kin, theta)
    # The configuration itself is among the branches unless it is singular.
    arm_singularity, _ = kin.serial_singularity(theta), None
    if abs(arm_singularity[0]) > 1e-6 and abs(arm_singularity[1]) > 1e-6:
        assert _angles_close(solutions, theta).max(axis=1).min() < 1e-7


def test_ik5_batched_random(kin, robot):
    rng = np.random.default_rng(4)
    theta = random_theta(robot, rng, 20000)
    T = kin.serial_fk(theta)
    solutions, status = kin.serial_ik5(T[:, :3, 3], T[:, :3, 0])
    assert (status == 0).all()
    T_all = kin.serial_fk(solutions)
    err = max(np.abs(T_all[..., :3, 3] - T[:, None, :3, 3]).max(), np.abs(T_all[..., :3, 0] - T[:, None, :3, 0]).max())
    assert err < TOL, err


def test_ik5_singular_configurations_are_exact(kin):
    # Tool axis along joint 4's axis (cos theta5 = 0: theta4 free), and the zero configuration.
    for theta in ([0.3, 1.0, 0.4, 0.2, np.pi / 2], [0.0, 0.0, 0.0, 0.0, 0.0]):
        _check_ik5(kin, np.array(theta))
    # Wrist centre on joint 1's axis (theta1 free): W = (0, 0, 0.5), the tool pointing up.
    L1, L2, L3 = 0.31, 0.37, 0.14
    theta3 = math.asin((0.5**2 - L1**2 - L2**2) / (2 * L1 * L2))
    solutions, status = kin.serial_ik5([0.0, 0.0, 0.5 + L3], [0.0, 0.0, 1.0])
    assert status == 0
    T_all = kin.serial_fk(solutions)
    assert np.abs(T_all[:, :3, 3] - [0, 0, 0.5 + L3]).max() < TOL
    assert np.abs(T_all[:, :3, 0] - [0, 0, 1]).max() < TOL
    elbow = np.minimum(_angles_close(solutions[:, 2], theta3), _angles_close(solutions[:, 2], math.pi - theta3))
    assert elbow.max() < 1e-9


def test_ik_failures_have_their_status(kin):
    assert kin.serial_ik5([5.0, 0.0, 0.0], [1.0, 0.0, 0.0])[1] == STATUS["UNREACHABLE"]
    assert kin.serial_ik5([0.3, 0.0, 0.0], [0.0, 0.0, 0.0])[1] == STATUS["BAD_ARGUMENT"]
    assert kin.serial_ik5([np.nan, 0.0, 0.0], [1.0, 0.0, 0.0])[1] == STATUS["NONFINITE"]
    theta, status = kin.serial_ik5([5.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    assert np.isnan(theta).all()


def test_ik6_exact_branches_and_distance(kin, robot):
    rng = np.random.default_rng(5)
    for theta in random_theta(robot, rng, 300):
        T = kin.serial_fk(theta)
        solutions, valid, branch, distance, status = kin.serial_ik6(T)
        assert status == 0 and valid.any() and distance == 0.0
        assert np.abs(kin.serial_fk(solutions[valid]) - T).max() < TOL
        # Rotating the pose about its tool axis keeps point and axis: not reachable any more.
        angle = 0.2
        c, s = math.cos(angle), math.sin(angle)
        rotated = T.copy()
        rotated[:3, :3] = T[:3, :3] @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
        solutions, valid, branch, distance, status = kin.serial_ik6(rotated)
        if not valid.any():
            assert 0.0 < distance <= angle + 1e-12


def test_ik6_of_the_paper_example_has_two_exact_branches(kin):
    T = kin.serial_fk(np.radians([45, 50, 160, 60, 35]))
    solutions, valid, branch, distance, status = kin.serial_ik6(T)
    assert valid.sum() == 2
    found = np.degrees(solutions[valid])
    assert np.abs(_angles_close(np.radians(found), np.radians([45, 50, 160, 60, 35]))).max(axis=1).min() < 1e-9


def test_sympy_program_evaluation_equals_numpy(robot, kin):
    programs = {p.name: p for p in kinematics_programs(robot)}
    rng = np.random.default_rng(6)
    theta = random_theta(robot, rng, 2)
    for t in theta:
        T = kin.serial_fk(t)
        sym = np.array(evaluate(programs["serial_ik5"], point=T[:3, 3], axis=T[:3, 0])["theta"]).reshape(8, 5)
        num, _ = kin.serial_ik5(T[:3, 3], T[:3, 0])
        assert np.abs(sym - num).max() < 1e-12


def test_singularity_measure_is_the_wrist_jacobian_determinant(robot, kin):
    rng = np.random.default_rng(7)
    L1, L2, L3 = robot.serial.L1, robot.serial.L2, robot.serial.L3
    for theta in random_theta(robot, rng, 20):
        def wrist(t):
            T = kin.serial_fk(t)
            return T[:3, 3] - L3 * T[:3, 0]
        h = 1e-6
        J = np.column_stack([(wrist(theta + h * e) - wrist(theta - h * e)) / (2 * h) for e in np.eye(5)[:3]])
        measures = kin.serial_singularity(theta)
        assert abs(measures[0] - np.linalg.det(J) / (L1 * L2 * (L1 + L2))) < 1e-7
        assert abs(measures[1] - math.cos(theta[4])) < 1e-15
