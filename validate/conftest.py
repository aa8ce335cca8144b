"""Shared fixtures: the default robot, its generated NumPy kinematics, the Pinocchio reference,
and random states drawn across the joint limits."""
from __future__ import annotations

import contextlib
import tomllib

import numpy as np
import pytest

from hybrid8.robot import default_robot_text, load_robot


@pytest.fixture(scope="session", autouse=True)
def tree_cache(tmp_path_factory):
    """One tree cache for the run (``$HYBRID8_TREE_CACHE``, inherited by every ``hybrid8
    generate`` the tests start; shared by pytest-xdist's workers): the commands' file handling
    is tested on trees derived once. The tests of the derivation itself (``--check``, hash
    seeds, interrupts, concurrent runs) remove it from their processes' environment."""
    import os
    base = tmp_path_factory.getbasetemp()
    folder = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "tree-cache"
    folder.mkdir(exist_ok=True)
    os.environ["HYBRID8_TREE_CACHE"] = str(folder)
    yield folder
    os.environ.pop("HYBRID8_TREE_CACHE", None)


@contextlib.contextmanager
def environment_variable(name: str, value: str):
    """``os.environ[name] = value`` for the block (for a fixture's lifetime), then as before."""
    import os
    saved = os.environ.get(name)
    os.environ[name] = value
    try:
        yield value
    finally:
        if saved is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = saved


def fresh_environment(**extra) -> dict:
    """The environment of a ``hybrid8 generate`` that must derive (no tree cache)."""
    import os
    env = {k: v for k, v in os.environ.items() if k != "HYBRID8_TREE_CACHE"}
    env.update(extra)
    return env


@pytest.fixture(scope="session")
def default_tree():
    """The generated tree of the embedded robot, derived once for the tests that only read it."""
    from hybrid8.generator import generate_tree
    return generate_tree(load_robot())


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
