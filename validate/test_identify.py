"""Identification end to end (app/identification.py): an excitation trajectory of the paper
robot, the torques of a perturbed robot file (masses x1.3, centres of mass moved by
centimetres) computed by its inverse dynamics (Newton-Euler + Lagrange, not the regressor),
Gaussian noise of 2 % of each actuator's RMS torque added; the weighted least squares on the
nominal robot's regressor recovers the perturbed file's base parameters within 3 standard
deviations, and the estimated noise matches the noise added.
"""
from __future__ import annotations

import re

import numpy as np
import pytest

from hybrid8.app.identification import (excite, identify, robot_file_text,
                                        standard_from_base, unphysical_links)
from hybrid8.base_parameters import base_parameters
from hybrid8.generator.runtime import numpy_module
from hybrid8.robot import default_robot_text, load_robot



def perturbed_text() -> str:
    """The embedded robot file with every mass x1.3 and the links' centres of mass moved."""
    text = default_robot_text()
    text = re.sub(r"^(m_[pab]|mass) = ([0-9.]+)",
                  lambda m: f"{m.group(1)} = {float(m.group(2)) * 1.3!r}", text, flags=re.M)
    offsets = iter([(0.02, -0.01, 0.015), (-0.015, 0.02, 0.01), (0.01, 0.01, -0.02),
                    (-0.02, 0.015, 0.01), (0.015, -0.02, 0.02)])

    def move(match):
        com = [float(x) for x in match.group(1).split(",")]
        return "com = [" + ", ".join(repr(c + d) for c, d in zip(com, next(offsets))) + "]"
    text = re.sub(r"^com = \[([^\]]*)\]", move, text, flags=re.M)
    return text.replace('name = "paper"', 'name = "perturbed"')


@pytest.fixture(scope="module")
def experiment():
    robot = load_robot()
    perturbed = load_robot(text=perturbed_text())
    excitation = excite(robot, duration=20.0)
    tau, status = numpy_module(perturbed, "dynamics").inverse_dynamics(
        excitation.q, excitation.dq, excitation.ddq)
    assert (status == 0).all()
    rng = np.random.default_rng(7)
    sigma = 0.02 * np.sqrt((tau ** 2).mean(0))
    measured = tau + rng.normal(0.0, sigma, tau.shape)
    return robot, perturbed, excitation, sigma, identify(robot, excitation.q, excitation.dq,
                                                         excitation.ddq, measured)


def test_excitation_stays_inside_the_limits_and_is_well_conditioned(experiment):
    robot, _, excitation, _, _ = experiment
    limits = np.radians(np.array(robot.joint_limits_deg))
    assert (excitation.q >= limits[:, 0]).all() and (excitation.q <= limits[:, 1]).all()
    assert np.abs(excitation.dq).max() <= 1.5 + 1e-9
    assert np.abs(excitation.ddq).max() <= 6.0 + 1e-9
    assert excitation.condition_number < 1e3
    # the rates are the positions' derivatives
    dt = excitation.t[1] - excitation.t[0]
    numeric = np.gradient(excitation.q, dt, axis=0, edge_order=2)
    assert np.abs(numeric - excitation.dq)[2:-2].max() < 1e-2      # O(dt^2) differences


def test_identification_recovers_the_perturbed_base_parameters(experiment):
    robot, perturbed, _, sigma, result = experiment
    truth = np.array([float(v) for v in base_parameters(perturbed, True).values])
    assert result.names == base_parameters(perturbed, True).names
    z = (result.estimate - truth) / result.std
    print(f"max |estimate - truth| / std = {np.abs(z).max():.2f}; condition number "
          f"{result.condition_number:.1f}")
    assert np.abs(z).max() < 3.0
    # the nominal file is far from the truth for the masses: the fit moved, it did not stay
    mass = result.names.index("mR_p")
    assert abs(result.estimate[mass] - truth[mass]) < abs(result.prior[mass] - truth[mass]) / 5
    np.testing.assert_allclose(result.noise_std, sigma, rtol=0.1)


def test_base_to_standard_parameters(experiment):
    """The standard parameters made from base parameters have exactly those base parameters;
    physical ones give a robot file that loads with them, others are refused in one line."""
    robot, perturbed, _, _, result = experiment
    bp = base_parameters(robot, True)
    G = np.array([[float(x) for x in row] for row in bp.grouping])
    truth = np.array([float(v) for v in base_parameters(perturbed, True).values])
    for beta in (truth, result.estimate):
        pi = standard_from_base(robot, beta)
        np.testing.assert_allclose(G @ pi, beta, rtol=1e-12, atol=1e-12)
    prior = np.array([float(v) for v in bp.values])
    same = standard_from_base(robot, prior)              # the file itself: no change
    text = robot_file_text(robot, same, "identified", "the robot file again")
    back = np.array([float(v) for v in base_parameters(load_robot(text=text), True).values])
    np.testing.assert_allclose(back, prior, rtol=1e-12, atol=1e-15)
    pi = standard_from_base(robot, truth)
    if unphysical_links(pi):
        with pytest.raises(ValueError, match="not a physical rigid body"):
            robot_file_text(robot, pi, "identified", "test")


def test_too_few_samples_are_refused():
    robot = load_robot()
    q = np.tile(np.radians([70, 85, 65, 45, 50, 160, 60, 35]), (3, 1))
    with pytest.raises(ValueError, match="at least"):
        identify(robot, q, np.zeros_like(q), np.zeros_like(q), np.zeros_like(q))
