"""Self-test of the Pinocchio reference model (validate/reference_pinocchio.py).

Everything here is checked against independent numpy formulas or physical
identities, never against the project's own symbolic model.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

try:  # works with or without validate/__init__.py
    from validate.reference_pinocchio import build
except ImportError:  # pragma: no cover - depends on pytest rootdir layout
    from reference_pinocchio import build

L0, L1, L2, L3 = 0.05, 0.31, 0.37, 0.14

ROBOT = {
    "robot": {"name": "test", "gravity": [0.0, 0.0, -9.81]},
    "parallel": {},
    "serial": {
        "L0": L0,
        "L1": L1,
        "L2": L2,
        "L3": L3,
        "link": [
            {"mass": 2.5, "com": [0.01, -0.02, 0.03],
             "inertia": [8e-3, 9e-3, 6e-3, 2e-4, -1e-4, 3e-4],
             "limits": [-170.0, 170.0]},
            {"mass": 3.0, "com": [0.15, 0.01, -0.02],
             "inertia": [4e-3, 1.2e-2, 1.1e-2, -3e-4, 2e-4, 1e-4],
             "limits": [-90.0, 90.0]},
            {"mass": 1.8, "com": [0.02, -0.03, 0.12],
             "inertia": [9e-3, 8e-3, 2e-3, 1e-4, 2e-4, -2e-4],
             "limits": [-150.0, 150.0]},
            {"mass": 1.2, "com": [-0.01, 0.02, 0.015],
             "inertia": [2e-3, 1.5e-3, 1.8e-3, 5e-5, -5e-5, 1e-4],
             "limits": [-180.0, 180.0]},
            {"mass": 1.0, "com": [0.06, 0.005, -0.01],
             "inertia": [1e-3, 2.5e-3, 2.2e-3, -1e-4, 1e-4, 5e-5],
             "limits": [-120.0, 120.0]},
        ],
    },
}


def zero_gravity(robot: dict) -> dict:
    r = copy.deepcopy(robot)
    r["robot"]["gravity"] = [0.0, 0.0, 0.0]
    return r


@pytest.fixture(scope="module")
def ref():
    return build(ROBOT)


@pytest.fixture(scope="module")
def ref0():
    return build(zero_gravity(ROBOT))


def rand_state(rng):
    """(p, dp, ddp) (3,) each, (theta, dtheta, ddtheta) (5,) each."""
    return (rng.uniform(-0.3, 0.3, 3), rng.normal(size=3), rng.normal(size=3),
            rng.uniform(-np.pi, np.pi, 5), rng.normal(size=5), rng.normal(size=5))


# ------------------------------------------------------------ numpy helpers
def rotx(a):
    c, s = np.cos(a), np.sin(a)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def rotz(a):
    c, s = np.cos(a), np.sin(a)
    T = np.eye(4)
    T[0:2, 0:2] = [[c, -s], [s, c]]
    return T


def trans(x, y, z):
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


def mdh(alpha, a, d, theta):
    """Modified DH: RotX(alpha) TransX(a) RotZ(theta) TransZ(d), (4, 4)."""
    return rotx(alpha) @ trans(a, 0, 0) @ rotz(theta) @ trans(0, 0, d)


def numpy_T06(theta):
    h = np.pi / 2
    rows = [(0, 0, 0), (h, 0, 0), (0, L1, 0), (h, 0, L2), (h, 0, 0)]
    T = np.eye(4)
    for (alpha, a, d), th in zip(rows, theta):
        T = T @ mdh(alpha, a, d, th)
    return T @ mdh(0, L3, 0, 0)


def skew_inv(S):
    return np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]) / 2


# -------------------------------------------------------------------- tests
def test_model_shape(ref):
    assert ref.model.nq == 8 and ref.model.nv == 8
    assert list(ref.arm_v_idx) == [3, 4, 5, 6, 7]
    assert np.isclose(ref.model.lowerPositionLimit[3], np.deg2rad(-170))
    total = sum(l["mass"] for l in ROBOT["serial"]["link"])
    assert np.isclose(sum(I.mass for I in ref.model.inertias), total)


def test_serial_pose_vs_numpy_dh(ref):
    rng = np.random.default_rng(1)
    for _ in range(20):
        th = rng.uniform(-np.pi, np.pi, 5)
        np.testing.assert_allclose(ref.serial_tool_pose(th), numpy_T06(th),
                                   atol=1e-12)


def test_world_pose_is_translated_serial_pose(ref):
    rng = np.random.default_rng(2)
    for _ in range(5):
        p, th = rng.normal(size=3), rng.uniform(-np.pi, np.pi, 5)
        expected = trans(*p) @ trans(0, 0, L0) @ numpy_T06(th)
        np.testing.assert_allclose(ref.tool_pose(p, th), expected, atol=1e-12)


def test_jacobian_vs_finite_differences(ref):
    rng = np.random.default_rng(3)
    h = 1e-6
    p = rng.normal(size=3)
    for _ in range(5):
        th = rng.uniform(-np.pi, np.pi, 5)
        J = ref.serial_jacobian(th)
        assert J.shape == (6, 5)
        T = ref.tool_pose(p, th)
        for k in range(5):
            e = np.zeros(5)
            e[k] = h
            Tp, Tm = ref.tool_pose(p, th + e), ref.tool_pose(p, th - e)
            dpos = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h)
            omega = skew_inv(dR @ T[:3, :3].T)
            np.testing.assert_allclose(J[:3, k], dpos, atol=1e-8)
            np.testing.assert_allclose(J[3:, k], omega, atol=1e-8)


def test_rnea_prismatic_equals_minus_base_force(ref):
    """Checked by the assert inside rnea(); here against the full vector too."""
    rng = np.random.default_rng(4)
    for _ in range(5):
        p, dp, ddp, th, dth, ddth = rand_state(rng)
        f_tool = (rng.normal(size=3), rng.normal(size=3))
        tau, f_base = ref.rnea(p, dp, ddp, th, dth, ddth, f_tool)
        assert tau.shape == (5,) and f_base.shape == (6,)
        tau_full = np.array(ref.data.tau)
        np.testing.assert_allclose(tau_full[:3], -f_base[:3], atol=1e-10)
        np.testing.assert_allclose(tau_full[3:], tau, atol=0)


def test_rnea_zero_velocity_zero_gravity_is_M_qdd(ref0):
    rng = np.random.default_rng(5)
    for _ in range(5):
        p, _, ddp, th, _, ddth = rand_state(rng)
        tau, f_base = ref0.rnea(p, np.zeros(3), ddp, th, np.zeros(5), ddth)
        M = ref0.mass_matrix(p, th)  # pin.crba, symmetrised
        np.testing.assert_allclose(M, M.T, atol=0)
        rhs = M @ np.concatenate([ddp, ddth])
        np.testing.assert_allclose(tau, rhs[3:], atol=1e-10)
        np.testing.assert_allclose(-f_base[:3], rhs[:3], atol=1e-10)


def test_rnea_static_tool_wrench(ref0):
    """Environment applies w to the tool: joints supply tau = -J^T w, and the
    arm passes w on to the platform (force w_f, moment m + r x w_f)."""
    rng = np.random.default_rng(6)
    z3, z5 = np.zeros(3), np.zeros(5)
    for _ in range(5):
        p, th = rng.normal(size=3), rng.uniform(-np.pi, np.pi, 5)
        f, m = rng.normal(size=3), rng.normal(size=3)
        tau, f_base = ref0.rnea(p, z3, z3, th, z5, z5, (f, m))
        T = ref0.tool_pose(p, th)
        R = T[:3, :3]
        w = np.concatenate([R @ f, R @ m])
        np.testing.assert_allclose(tau, -ref0.serial_jacobian(th).T @ w,
                                   atol=1e-10)
        r = T[:3, 3] - (p + [0, 0, L0])
        np.testing.assert_allclose(f_base[:3], w[:3], atol=1e-10)
        np.testing.assert_allclose(f_base[3:], w[3:] + np.cross(r, w[:3]),
                                   atol=1e-10)


def test_rnea_static_gravity_base_wrench(ref):
    """At rest the arm's weight presses on the platform: f_base = (m g,
    sum m_i c_i x g) about the arm-base origin, c_i from the numpy DH chain."""
    rng = np.random.default_rng(7)
    g = np.array(ROBOT["robot"]["gravity"])
    z3, z5 = np.zeros(3), np.zeros(5)
    h = np.pi / 2
    rows = [(0, 0, 0), (h, 0, 0), (0, L1, 0), (h, 0, L2), (h, 0, 0)]
    for _ in range(5):
        p, th = rng.normal(size=3), rng.uniform(-np.pi, np.pi, 5)
        _, f_base = ref.rnea(p, z3, z3, th, z5, z5)
        T = np.eye(4)
        force, moment = np.zeros(3), np.zeros(3)
        for (alpha, a, d), t, link in zip(rows, th, ROBOT["serial"]["link"]):
            T = T @ mdh(alpha, a, d, t)
            c = T[:3, :3] @ np.array(link["com"]) + T[:3, 3]
            force += link["mass"] * g
            moment += np.cross(c, link["mass"] * g)
        np.testing.assert_allclose(f_base[:3], force, atol=1e-10)
        np.testing.assert_allclose(f_base[3:], moment, atol=1e-10)


def test_rnea_power_balance(ref):
    """Along q(t) = q + t v + t^2/2 a (no external force):
    d(T+V)/dt = tau . dtheta + (-f_base[:3]) . dp  (central difference)."""
    rng = np.random.default_rng(8)
    h = 1e-4
    for _ in range(5):
        p, dp, ddp, th, dth, ddth = rand_state(rng)
        tau, f_base = ref.rnea(p, dp, ddp, th, dth, ddth)
        power = tau @ dth + (-f_base[:3]) @ dp

        def E(t):
            kin, pot = ref.energy(p + t * dp + t * t / 2 * ddp, dp + t * ddp,
                                  th + t * dth + t * t / 2 * ddth,
                                  dth + t * ddth)
            return kin + pot

        dE = (E(h) - E(-h)) / (2 * h)
        assert abs(dE - power) < 1e-6 * (1 + abs(power)), (dE, power)


def test_zero_mass_robot_dicts():
    rng = np.random.default_rng(9)
    no_links = copy.deepcopy(ROBOT)
    del no_links["serial"]["link"]
    no_mass = copy.deepcopy(ROBOT)
    for link in no_mass["serial"]["link"]:
        del link["mass"]
    for robot in (no_links, no_mass):
        r = build(robot)
        p, dp, ddp, th, dth, ddth = rand_state(rng)
        tau, f_base = r.rnea(p, dp, ddp, th, dth, ddth)
        np.testing.assert_allclose(tau, 0, atol=1e-14)
        np.testing.assert_allclose(f_base, 0, atol=1e-14)
        assert r.energy(p, dp, th, dth) == (0.0, 0.0)
        np.testing.assert_allclose(r.serial_tool_pose(th), numpy_T06(th),
                                   atol=1e-12)
