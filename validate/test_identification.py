"""The regressors and base parameters (derive/regressor.py, derive/base_parameters.py,
derive/identification.py) against independent paths.

- The arm's base regressor equals Pinocchio's ``computeJointTorqueRegressor`` (the arm behind
  three prismatic joints, the same standard parameters in the same order) at the kept columns,
  and Pinocchio's standard regressor times Pinocchio's own standard parameters
  (``Inertia.toDynamicParameters``) equals our base regressor times our base parameters: the
  grouping is checked against a model that shares no code with it.
- Y beta equals the inverse dynamics (serial_rnea; the whole robot's inverse_dynamics, Newton-Euler
  + Lagrange) at random states of both robots; the stacked regressors have full column rank.
- The grouping follows the rules of the physics: the platform carries the arm, so the platform
  mass absorbs the arm's link masses; the last link's XX and YY only appear as XX - YY.
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from hybrid8.base_parameters import base_parameters
from hybrid8.robot import default_robot_text, load_robot
from test_coupled_dynamics import whole_trajectories
from test_rnea import CUSTOM_ROBOT, dynamics_module, random_states, relative

pin = pytest.importorskip("pinocchio")
reference_pinocchio = pytest.importorskip("reference_pinocchio")

ROBOTS = pytest.mark.parametrize("text", [None, CUSTOM_ROBOT], ids=["paper", "skewed"])


def _robot(text):
    return load_robot(text=text) if text else load_robot()


def _beta(robot, whole):
    return np.array([float(v) for v in base_parameters(robot, whole).values])


@ROBOTS
def test_arm_regressor_matches_pinocchio(text):
    robot = _robot(text)
    ref = reference_pinocchio.build(tomllib.loads(text or default_robot_text()))
    dyn = dynamics_module(text)
    bp = base_parameters(robot, False)
    theta, dtheta, ddtheta, base_acc, _ = random_states(robot, np.random.default_rng(50), 80)
    Y, status = dyn.serial_regressor(theta, dtheta, ddtheta, base_acc)
    assert Y.shape == (80, 5, bp.count) and (status == 0).all()
    pi_pin = np.concatenate([ref.model.inertias[j].toDynamicParameters()
                             for j in ref.arm_ids])
    rng = np.random.default_rng(0)
    worst_columns, worst_product = 0.0, 0.0
    for k in range(len(theta)):
        q = ref.q_of(np.zeros(3), theta[k])
        v = ref.q_of(rng.uniform(-1, 1, 3), dtheta[k])
        a = ref.q_of(base_acc[k], ddtheta[k])
        full = pin.computeJointTorqueRegressor(ref.model, ref.data, q, v, a)
        standard = full[3:, 30:80]                     # arm rows, arm bodies' parameters
        worst_columns = max(worst_columns, relative(Y[k].T, standard[:, list(bp.kept)].T))
        worst_product = max(worst_product, relative(Y[k] @ _beta(robot, False),
                                                    standard @ pi_pin))
    assert worst_columns < 1e-10 and worst_product < 1e-10


@ROBOTS
def test_arm_regressor_times_beta_is_newton_euler(text):
    robot, dyn = _robot(text), dynamics_module(text)
    theta, dtheta, ddtheta, base_acc, _ = random_states(robot, np.random.default_rng(51), 200)
    Y, _ = dyn.serial_regressor(theta, dtheta, ddtheta, base_acc)
    tau, _, _ = dyn.serial_rnea(theta, dtheta, ddtheta, base_acc)
    assert relative(Y @ _beta(robot, False), tau) < 1e-12


@ROBOTS
def test_whole_regressor_times_beta_is_the_inverse_dynamics(text):
    robot, dyn = _robot(text), dynamics_module(text)
    rng = np.random.default_rng(52)
    times = np.linspace(0, 1, 20)
    states = [at(times) for at in whole_trajectories(robot, dyn, rng, 5, times)]
    q, dq, ddq = (np.concatenate([s[k] for s in states]) for k in range(3))
    Y, status = dyn.regressor(q, dq, ddq)
    assert (status == 0).all()
    tau, _ = dyn.inverse_dynamics(q, dq, ddq)
    assert relative(Y @ _beta(robot, True), tau) < 1e-11
    # identifiable: the stacked regressor has full column rank, well above round-off
    stacked = Y.reshape(-1, Y.shape[-1])
    stacked = stacked / np.linalg.norm(stacked, axis=0)
    singular = np.linalg.svd(stacked, compute_uv=False)
    assert singular[-1] / singular[0] > 1e-6


@ROBOTS
def test_grouping_is_exact_and_physical(text):
    robot = _robot(text)
    whole = base_parameters(robot, True)
    arm = base_parameters(robot, False)
    for bp in (whole, arm):
        assert all(getattr(x, "is_Rational", False) for row in bp.grouping for x in row)
        assert len(set(bp.names)) == bp.count
    # the platform carries every arm link: its mass is grouped with theirs
    row = whole.grouping[whole.names.index("mR_p")]
    for i in range(1, 6):
        assert row[whole.standard.index(f"m_{i}")] == 1
    # the last joint only sees XX_5 - YY_5 about its own axis (SYMORO's rule for a revolute
    # joint: YY_j is grouped into XX_j with the coefficient -1)
    row = arm.grouping[arm.names.index("XXR_5")]
    assert row[arm.standard.index("XX_5")] == 1 and row[arm.standard.index("YY_5")] == -1
    assert sum(1 for x in row if x != 0) == 2


def test_base_parameters_are_deterministic_and_machine_independent():
    """The same robot gives the same exact grouping when derived again (the scan and the
    rational recovery use seeded states and 40-digit arithmetic)."""
    robot = load_robot()
    first = base_parameters(robot, True)
    base_parameters.cache_clear()
    again = base_parameters(robot, True)
    assert first == again
