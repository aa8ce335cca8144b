"""Shared fixtures: the default robot, its generated NumPy kinematics, the Pinocchio reference,
and random states drawn across the joint limits."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from hybrid8.robot import default_robot_text, load_robot


@pytest.fixture(scope="session")
def robot():
    return load_robot()


@pytest.fixture(scope="session")
def robot_dict():
    return tomllib.loads(default_robot_text())


@pytest.fixture(scope="session")
def kin():
    from hybrid8.generated import kinematics as kinematics
    return kinematics


@pytest.fixture(scope="session")
def reference(robot_dict):
    reference_pinocchio = pytest.importorskip("reference_pinocchio")
    return reference_pinocchio.build(robot_dict)


def random_theta(robot, rng, n):
    """(n, 5) arm angles uniform within the joint limits, rad."""
    lo, hi = np.radians(np.array([link.limits for link in robot.serial.links])).T
    return rng.uniform(lo, hi, size=(n, 5))


def random_phi(robot, rng, n):
    """(n, 3) actuator angles uniform within the limits, rad."""
    lo, hi = np.radians(np.array(robot.parallel.phi_limits)).T
    return rng.uniform(lo, hi, size=(n, 3))
