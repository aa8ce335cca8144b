"""The hybrid robot's coupled inverse dynamics ``id`` (derive/dynamics.py).

- Power balance of the whole robot along random smooth trajectories of all eight joints:
  sum_j tau_j dq_j (+ the tool wrench's power) = d/dt (parallel + arm energy), the arm's
  potential in the ground frame (its base rides on the platform), the energy differentiated by
  8th-order central differences. Measured: residual / max power 3.3e-12 (seed 30), 2.1e-12 with
  a tool wrench (seed 31).
- ``id`` equals the composition of its parts: serial_rnea with base_acc = the platform
  acceleration of platform_motion, then parallel_id with F_P = the arm's force on the platform.
- The arm part of ``id`` against Pinocchio's RNEA on the platform's motion.
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from hybrid8.robot import default_robot_text, load_robot
from test_parallel_dynamics import D1, OFFSETS, good_trajectories
from test_rnea import dynamics_module

reference_pinocchio = pytest.importorskip("reference_pinocchio")


@pytest.fixture(scope="module")
def setup():
    robot = load_robot()
    return robot, dynamics_module(None)


@pytest.fixture(scope="module")
def reference():
    return reference_pinocchio.build(tomllib.loads(default_robot_text()))


def arm_trajectory(robot, rng):
    lo, hi = np.radians(np.array([link.limits for link in robot.serial.links])).T
    theta0 = rng.uniform(lo + 0.3, hi - 0.3)
    amp = rng.uniform(0.1, 0.5, size=(2, 5))
    freq = rng.uniform(0.5, 4.0, size=(2, 5))
    phase = rng.uniform(0, 2 * np.pi, size=(2, 5))

    def at(t):
        arg = freq[None] * np.asarray(t)[:, None, None] + phase[None]
        return (theta0 + np.sum(amp * np.sin(arg), axis=1),
                np.sum(amp * freq * np.cos(arg), axis=1),
                -np.sum(amp * freq**2 * np.sin(arg), axis=1))
    return at


def whole_trajectories(robot, dyn, rng, count, times):
    out = []
    for parallel in good_trajectories(robot, dyn, rng, count, times):
        serial = arm_trajectory(robot, rng)

        def at(t, parallel=parallel, serial=serial):
            (phi, dphi, ddphi), (th, dth, ddth) = parallel(t), serial(t)
            return (np.concatenate([phi, th], -1), np.concatenate([dphi, dth], -1),
                    np.concatenate([ddphi, ddth], -1))
        out.append(at)
    return out


def total_energy(dyn, q, dq):
    """(n,) parallel + arm energy (kinetic + potential), the arm's potential in the ground frame."""
    p, dp, _, status = dyn.platform_motion(q[..., :3], dq[..., :3], np.zeros_like(q[..., :3]))
    assert (status == 0).all()
    parallel, status = dyn.parallel_energy(q[..., :3], dq[..., :3])
    assert (status == 0).all()
    arm, _ = dyn.serial_energy(q[..., 3:], dq[..., 3:], p, dp)
    return parallel.sum(-1) + arm.sum(-1)


def test_whole_robot_power_balance(setup):
    robot, dyn = setup
    rng = np.random.default_rng(30)
    times = np.linspace(0.0, 1.0, 41)
    worst = 0.0
    for at in whole_trajectories(robot, dyn, rng, 5, times):
        q, dq, ddq = at(times)
        tau, status = dyn.inverse_dynamics(q, dq, ddq, np.zeros(6))
        assert (status == 0).all()
        power = np.sum(tau * dq, axis=-1)
        step = 1e-3
        samples = np.stack([total_energy(dyn, *at(times + k * step)[:2]) for k in OFFSETS])
        rate = np.tensordot(D1, samples, axes=1) / step
        worst = max(worst, np.abs(power - rate).max() / np.abs(power).max())
    print(f"whole-robot power balance: max |sum tau dq - dE/dt| / max |power| = {worst:.1e}")
    assert worst < 1e-8


def test_whole_robot_power_balance_with_tool_wrench(setup, reference):
    """With a tool wrench w (tool axes, at the tool point), the environment's power w . twist
    adds to the actuators': sum tau dq + w . (v_tool, omega_tool) = dE/dt."""
    robot, dyn = setup
    rng = np.random.default_rng(31)
    times = np.linspace(0.0, 1.0, 21)
    worst = 0.0
    for at in whole_trajectories(robot, dyn, rng, 3, times):
        q, dq, ddq = at(times)
        wrench = np.concatenate([rng.uniform(-30, 30, 3), rng.uniform(-3, 3, 3)])
        tau, status = dyn.inverse_dynamics(q, dq, ddq, wrench)
        assert (status == 0).all()
        _, dp, _, _ = dyn.platform_motion(q[:, :3], dq[:, :3], ddq[:, :3])
        tool_power = np.empty(len(times))
        for k in range(len(times)):
            rot = reference.serial_tool_pose(q[k, 3:])[:3, :3]
            twist = reference.serial_jacobian(q[k, 3:]) @ dq[k, 3:]
            v, w = rot.T @ (twist[:3] + dp[k]), rot.T @ twist[3:]     # tool axes
            tool_power[k] = wrench[:3] @ v + wrench[3:] @ w
        power = np.sum(tau * dq, axis=-1) + tool_power
        step = 1e-3
        samples = np.stack([total_energy(dyn, *at(times + k * step)[:2]) for k in OFFSETS])
        rate = np.tensordot(D1, samples, axes=1) / step
        worst = max(worst, np.abs(power - rate).max() / np.abs(power).max())
    print(f"whole-robot power balance with tool wrench: residual / max power = {worst:.1e}")
    assert worst < 1e-8


def test_id_is_the_composition_of_its_parts(setup):
    robot, dyn = setup
    rng = np.random.default_rng(32)
    times = np.linspace(0.0, 1.0, 30)
    for at in whole_trajectories(robot, dyn, rng, 3, times):
        q, dq, ddq = at(times)
        f_tool = np.concatenate([rng.uniform(-50, 50, (30, 3)), rng.uniform(-5, 5, (30, 3))], 1)
        tau, status = dyn.inverse_dynamics(q, dq, ddq, f_tool)
        assert (status == 0).all()
        _, _, ddp, _ = dyn.platform_motion(q[:, :3], dq[:, :3], ddq[:, :3])
        tau_arm, f_base, _ = dyn.serial_rnea(q[:, 3:], dq[:, 3:], ddq[:, 3:], ddp, f_tool)
        Q, _, _ = dyn.parallel_id(q[:, :3], dq[:, :3], ddq[:, :3], f_base[:, :3])
        assert np.allclose(tau[:, :3], Q, rtol=1e-12, atol=1e-10)
        assert np.allclose(tau[:, 3:], tau_arm, rtol=1e-12, atol=1e-12)


def test_arm_part_matches_pinocchio_on_the_moving_platform(setup, reference):
    robot, dyn = setup
    rng = np.random.default_rng(33)
    at = whole_trajectories(robot, dyn, rng, 1, np.linspace(0, 1, 15))[0]
    q, dq, ddq = at(np.linspace(0, 1, 15))
    tau, _ = dyn.inverse_dynamics(q, dq, ddq, np.zeros(6))
    p, dp, ddp, _ = dyn.platform_motion(q[:, :3], dq[:, :3], ddq[:, :3])
    for k in range(len(q)):
        tau_ref, _ = reference.rnea(p[k], dp[k], ddp[k], q[k, 3:], dq[k, 3:], ddq[k, 3:])
        assert np.allclose(tau[k, 3:], tau_ref, rtol=1e-9, atol=1e-9)


def test_id_fails_cleanly():
    dyn = dynamics_module(None)
    q = np.zeros((2, 8))
    q[0, :3] = np.radians(60.0)
    q[1, 2] = np.inf
    tau, status = dyn.inverse_dynamics(q, np.zeros(8), np.zeros(8), np.zeros(6))
    assert status[1] == -1 and np.isnan(tau[1]).all()


def test_sympy_evaluation_of_every_dynamics_program_matches_numpy(setup):
    """The programs evaluated step by step (the command line's SymPy path) equal the generated
    NumPy at one state."""
    from hybrid8.dynamics import dynamics_programs
    from hybrid8.program import evaluate
    robot, dyn = setup
    rng = np.random.default_rng(34)
    at = whole_trajectories(robot, dyn, rng, 1, np.linspace(0, 1, 3))[0]
    q, dq, ddq = (x[1] for x in at(np.linspace(0, 1, 3)))
    p, dp, _, _ = dyn.platform_motion(q[:3], dq[:3], ddq[:3])
    wrench = rng.uniform(-10, 10, 6)
    args = {"serial_rnea": dict(theta=q[3:], dtheta=dq[3:], ddtheta=ddq[3:], base_acc=ddq[:3],
                                f_tool=wrench),
            "serial_energy": dict(theta=q[3:], dtheta=dq[3:], base_pos=p, base_vel=dp),
            "platform_motion": dict(phi=q[:3], dphi=dq[:3], ddphi=ddq[:3]),
            "parallel_id": dict(phi=q[:3], dphi=dq[:3], ddphi=ddq[:3], f_platform=wrench[:3]),
            "parallel_energy": dict(phi=q[:3], dphi=dq[:3]),
            "inverse_dynamics": dict(q=q, dq=dq, ddq=ddq, f_tool=wrench),
            "serial_mass_matrix": dict(theta=q[3:]),
            "serial_gravity": dict(theta=q[3:]),
            "serial_nle": dict(theta=q[3:], dtheta=dq[3:], base_acc=ddq[:3]),
            "serial_coriolis_matrix": dict(theta=q[3:], dtheta=dq[3:]),
            "serial_forward_dynamics": dict(theta=q[3:], dtheta=dq[3:], tau=ddq[3:],
                                            base_acc=ddq[:3], f_tool=wrench),
            "mass_matrix": dict(q=q),
            "gravity": dict(q=q),
            "nle": dict(q=q, dq=dq),
            "forward_dynamics": dict(q=q, dq=dq, tau=10 * ddq, f_tool=wrench),
            "serial_regressor": dict(theta=q[3:], dtheta=dq[3:], ddtheta=ddq[3:],
                                     base_acc=ddq[:3]),
            "regressor": dict(q=q, dq=dq, ddq=ddq)}
    programs = dynamics_programs(robot)
    assert [p.name for p in programs] == list(args)
    for program in programs:
        out = evaluate(program, **args[program.name])
        generated = getattr(dyn, program.name)(*args[program.name].values())
        if not isinstance(generated, tuple):
            generated = (generated,)
        for array, value in zip(program.outputs, generated):
            assert np.allclose(out[array.name], np.ravel(value), rtol=1e-12, atol=1e-12), \
                program.name
