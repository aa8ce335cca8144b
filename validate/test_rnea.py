"""The arm's Newton-Euler inverse dynamics (derive/rnea.py, paper eqs. 30-34) against the
independent Pinocchio model (validate/reference_pinocchio.py), on the translating platform,
with and without a tool wrench; for the paper robot and for a robot with products of inertia,
COM offsets in every direction, other lengths and a tilted gravity vector.

Measured (seed 0, 300 states per case, both robots, with and without tool wrench): largest
relative disagreement with Pinocchio 2.2e-15 for tau, 9.3e-16 for f_base, 9.5e-16 for the
energies (tolerance 1e-9; relative = |difference| / max(1, max |Pinocchio's|) per state).
"""
from __future__ import annotations

import functools
import tomllib

import numpy as np
import pytest

from hybrid8.dynamics import dynamics_programs
from hybrid8.generator import runtime
from hybrid8.program import evaluate
from hybrid8.rnea import serial_rnea_program
from hybrid8.robot import default_robot_text, load_robot

reference_pinocchio = pytest.importorskip("reference_pinocchio")

TOL = 1e-9

# A robot whose links have products of inertia and COM offsets in all three axes, other
# lengths, and gravity not along -z (the platform only translates, so any direction works).
CUSTOM_ROBOT = """
[robot]
name = "skewed"
gravity = [0.4, -0.7, -9.75]

[parallel]
a = 0.9
b = 1.1
r = 0.2
h = 0.08
beta = [0.0, 120.0, 240.0]
mode = 1
m_p = 4.2
m_a = 0.7
m_b = 0.3

[serial]
L0 = 0.07
L1 = 0.28
L2 = 0.41
L3 = 0.12

[[serial.link]]
mass = 2.5
com = [0.01, -0.02, 0.03]
inertia = [8e-3, 9e-3, 6e-3, 2e-4, -1e-4, 3e-4]
limits = [-170.0, 170.0]

[[serial.link]]
mass = 3.0
com = [0.15, 0.01, -0.02]
inertia = [4e-3, 1.2e-2, 1.1e-2, -3e-4, 2e-4, 1e-4]
limits = [-90.0, 90.0]

[[serial.link]]
mass = 1.8
com = [0.02, -0.03, 0.12]
inertia = [9e-3, 8e-3, 2e-3, 1e-4, 2e-4, -2e-4]
limits = [-150.0, 150.0]

[[serial.link]]
mass = 1.2
com = [-0.01, 0.02, 0.015]
inertia = [2e-3, 1.5e-3, 1.8e-3, 5e-5, -5e-5, 1e-4]
limits = [-180.0, 180.0]

[[serial.link]]
mass = 1.0
com = [0.06, 0.005, -0.01]
inertia = [1e-3, 2.5e-3, 2.2e-3, -1e-4, 1e-4, 5e-5]
limits = [-120.0, 120.0]
"""


@functools.cache
def dynamics_module(text: str | None = None):
    """The generated NumPy dynamics module of the robot (default: the paper's), rendered in
    memory from the derivations through the generator (exactly the committed code)."""
    robot = load_robot(text=text) if text is not None else load_robot()
    return runtime.numpy_module(robot, "dynamics", programs=dynamics_programs(robot))


def robot_and_reference(text: str | None):
    text = default_robot_text() if text is None else text
    return load_robot(text=text), reference_pinocchio.build(tomllib.loads(text))


def random_states(robot, rng, n):
    lo, hi = np.radians(np.array([link.limits for link in robot.serial.links])).T
    theta = rng.uniform(lo, hi, size=(n, 5))
    dtheta = rng.uniform(-3.0, 3.0, size=(n, 5))
    ddtheta = rng.uniform(-10.0, 10.0, size=(n, 5))
    base_acc = rng.uniform(-8.0, 8.0, size=(n, 3))
    f_tool = np.concatenate([rng.uniform(-50, 50, (n, 3)), rng.uniform(-5, 5, (n, 3))], axis=1)
    return theta, dtheta, ddtheta, base_acc, f_tool


def relative(a, b):
    """max |a - b| / max(1, |b|) over the last axis, worst over the batch."""
    a, b = np.asarray(a), np.asarray(b)
    scale = np.maximum(1.0, np.abs(b).max(axis=-1, keepdims=True))
    return float((np.abs(a - b) / scale).max())


@pytest.mark.parametrize("text", [None, CUSTOM_ROBOT], ids=["paper", "skewed"])
@pytest.mark.parametrize("with_tool", [False, True], ids=["free", "tool_wrench"])
def test_serial_rnea_matches_pinocchio(text, with_tool):
    robot, ref = robot_and_reference(text)
    dyn = dynamics_module(text)
    rng = np.random.default_rng(0)
    n = 300
    theta, dtheta, ddtheta, base_acc, f_tool = random_states(robot, rng, n)
    if with_tool:
        tau, f_base, status = dyn.serial_rnea(theta, dtheta, ddtheta, base_acc, f_tool)
    else:                                   # f_tool is optional: None = no wrench
        tau, f_base, status = dyn.serial_rnea(theta, dtheta, ddtheta, base_acc)
        tau_0, f_0, _ = dyn.serial_rnea(theta, dtheta, ddtheta, base_acc, np.zeros(6))
        assert np.array_equal(tau, tau_0) and np.array_equal(f_base, f_0)
    assert tau.shape == (n, 5) and f_base.shape == (n, 6)
    tau_ref, f_ref = np.empty((n, 5)), np.empty((n, 6))
    base_pos = rng.uniform(-0.5, 0.5, size=(n, 3))     # any: only the acceleration matters
    base_vel = rng.uniform(-1.0, 1.0, size=(n, 3))
    for k in range(n):
        wrench = (f_tool[k, :3], f_tool[k, 3:]) if with_tool else None
        tau_ref[k], f_ref[k] = ref.rnea(base_pos[k], base_vel[k], base_acc[k], theta[k],
                                        dtheta[k], ddtheta[k], wrench)
    err_tau, err_f = relative(tau, tau_ref), relative(f_base, f_ref)
    print(f"max relative disagreement with Pinocchio: tau {err_tau:.1e}, f_base {err_f:.1e}")
    assert err_tau < TOL and err_f < TOL


@pytest.mark.parametrize("text", [None, CUSTOM_ROBOT], ids=["paper", "skewed"])
def test_serial_energy_matches_pinocchio(text):
    robot, ref = robot_and_reference(text)
    dyn = dynamics_module(text)
    rng = np.random.default_rng(1)
    n = 200
    theta, dtheta, _, _, _ = random_states(robot, rng, n)
    base_pos = rng.uniform(-0.5, 0.5, size=(n, 3)) + [0, 0, 1.5]
    base_vel = rng.uniform(-1.0, 1.0, size=(n, 3))
    energy, status = dyn.serial_energy(theta, dtheta, base_pos, base_vel)
    assert (status == 0).all()
    expected = np.array([ref.energy(base_pos[k], base_vel[k], theta[k], dtheta[k])
                         for k in range(n)])
    err = relative(energy, expected)
    print(f"max relative energy disagreement with Pinocchio: {err:.1e}")
    assert err < TOL


def test_static_arm_weighs_on_the_platform():
    """At rest on a still platform the arm pushes on the platform with its weight, and the
    moment is the weight's about the arm-base origin."""
    robot = load_robot()
    dyn = dynamics_module(None)
    rng = np.random.default_rng(2)
    theta = random_states(robot, rng, 50)[0]
    zero = np.zeros((50, 5))
    _, f_base, _ = dyn.serial_rnea(theta, zero, zero, np.zeros(3), np.zeros(6))
    total = sum(link.mass for link in robot.serial.links)
    g = np.array(robot.gravity)
    assert np.allclose(f_base[:, :3], total * g, atol=1e-12)
    assert np.abs(f_base[:, 3:] @ g).max() < 1e-12      # a moment of a force along g


def test_tool_wrench_enters_as_jacobian_transpose():
    """tau(f_tool) - tau(0) = -J^T w with w the tool wrench in base axes (moment about the tool
    point): the environment's wrench is opposed by the joints."""
    robot, ref = robot_and_reference(None)
    dyn = dynamics_module(None)
    rng = np.random.default_rng(3)
    theta, dtheta, ddtheta, base_acc, f_tool = random_states(robot, rng, 40)
    tau_f, _, _ = dyn.serial_rnea(theta, dtheta, ddtheta, base_acc, f_tool)
    tau_0, _, _ = dyn.serial_rnea(theta, dtheta, ddtheta, base_acc, np.zeros(6))
    for k in range(len(theta)):
        rot = ref.serial_tool_pose(theta[k])[:3, :3]
        wrench = np.concatenate([rot @ f_tool[k, :3], rot @ f_tool[k, 3:]])
        J = ref.serial_jacobian(theta[k])
        assert np.allclose(tau_f[k] - tau_0[k], -J.T @ wrench, atol=1e-11, rtol=0)


def test_sympy_evaluation_matches_generated_numpy():
    """The program evaluated step by step (SymPy path) equals the generated NumPy."""
    robot = load_robot()
    dyn = dynamics_module(None)
    rng = np.random.default_rng(4)
    theta, dtheta, ddtheta, base_acc, f_tool = (x[0] for x in random_states(robot, rng, 1))
    out = evaluate(serial_rnea_program(robot), theta=theta, dtheta=dtheta, ddtheta=ddtheta,
                   base_acc=base_acc, f_tool=f_tool)
    tau, f_base, status = dyn.serial_rnea(theta, dtheta, ddtheta, base_acc, f_tool)
    assert np.allclose(out["tau"], tau, rtol=1e-12, atol=1e-12)
    assert np.allclose(out["f_base"], f_base, rtol=1e-12, atol=1e-12)


def test_batched_over_leading_dimensions():
    robot = load_robot()
    dyn = dynamics_module(None)
    rng = np.random.default_rng(5)
    states = random_states(robot, rng, 12)
    tau, f_base, _ = dyn.serial_rnea(*(x.reshape(3, 4, -1) for x in states))
    flat_tau, flat_f, _ = dyn.serial_rnea(*states)
    assert tau.shape == (3, 4, 5) and f_base.shape == (3, 4, 6)
    assert np.array_equal(tau.reshape(12, 5), flat_tau)
    bad = [x.copy() for x in states]
    bad[0][3, 2] = np.nan
    tau_bad, _, status_bad = dyn.serial_rnea(*bad)
    assert np.isnan(tau_bad[3]).all() and np.isfinite(np.delete(tau_bad, 3, axis=0)).all()
    assert status_bad[3] == -1 and (np.delete(status_bad, 3) == 0).all()


def test_huge_rates_fail_overflow_instead_of_returning_infinity():
    dyn = dynamics_module(None)
    theta = np.zeros(5)
    tau, f_base, status = dyn.serial_rnea(theta, np.full(5, 1e200), theta, np.zeros(3))
    assert status == -6 and np.isnan(tau).all() and np.isnan(f_base).all()
    tau, status = dyn.inverse_dynamics(np.radians([70, 85, 65, 45, 50, 160, 60, 35]), np.full(8, 1e200), np.zeros(8))
    assert status == -6
