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
from hybrid8.app.model import model_of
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
    # through the disk cache of hybrid8.model: the command-line test below reuses it
    tau, status = model_of(perturbed).dynamics.inverse_dynamics(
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


def test_commands_excite_id_identify(tmp_path):
    """The README's pipeline through the command line: excite on the paper robot, id on the
    perturbed robot file (--other-robot: the trajectory was made with the nominal one), noise
    added to the torques, identify recovers the perturbed file's base parameters within 3
    standard deviations."""
    import csv
    import json
    import subprocess
    import sys

    perturbed = tmp_path / "perturbed.toml"
    perturbed.write_text(perturbed_text())
    hybrid8 = [sys.executable, "-m", "hybrid8"]

    def run(*args):
        out = subprocess.run(hybrid8 + list(args), cwd=tmp_path, capture_output=True, text=True,
                             timeout=600)
        assert out.returncode == 0, out.stderr
        return out.stdout

    run("excite", "-o", "traj.csv", "--duration", "20")
    refused = subprocess.run(hybrid8 + ["id", "traj.csv", "--robot", "perturbed.toml"],
                             cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert refused.returncode == 2 and "made for robot 'paper'" in refused.stderr
    run("id", "traj.csv", "--robot", "perturbed.toml", "--other-robot", "-o", "torques.csv",
        "--quiet")
    lines = (tmp_path / "torques.csv").read_text().splitlines()
    rows = list(csv.reader(line for line in lines if not line.startswith("#")))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    columns = [header.index(c) for c in ("Q1", "Q2", "Q3", "tau1", "tau2", "tau3", "tau4", "tau5")]
    rng = np.random.default_rng(11)
    tau = data[:, columns]
    data[:, columns] = tau + rng.normal(0.0, 0.02 * np.sqrt((tau ** 2).mean(0)), tau.shape)
    with open(tmp_path / "measured.csv", "w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        writer.writerows(data.tolist())
    result = json.loads(run("identify", "traj.csv", "--torques", "measured.csv", "--json"))
    truth = base_parameters(load_robot(perturbed), True)
    assert [p["name"] for p in result["parameters"]] == list(truth.names)
    z = [(p["estimate"] - float(v)) / p["std"] for p, v in zip(result["parameters"], truth.values)]
    assert max(map(abs, z)) < 3.0
