"""The arm's IK at and near every singularity: 5-D and 6-D, generated NumPy, generated C and the
command line.

Targets are built by FK from joint angles swept towards each singular configuration, exactly at
it and 1e-12, 1e-10, 1e-8, 1e-6, 1e-3 rad away (both sides), the other joints random within the
limits:

- elbow stretched (theta3 = +90 deg) and folded (theta3 = -90 deg);
- wrist (theta5 = +-90 deg: the tool axis along joint 4's axis);
- shoulder (the wrist centre on joint 1's axis: theta2 chosen so that L1 cos2 + L2 sin23 = 0);
- the 6-D task's own singularities: theta4 = 0 or 180 deg (tool z axis along joints 2 and 3),
  the stretched elbow with theta4 = 0 (rank 4), the arm stretched straight up (shoulder and
  elbow at once).

Asserted: a reachable target is never refused; every returned solution reproduces the target
to ``ROUND_OFF`` = 1e-14 (largest error of the tool point in m, of the axis or rotation entries
in 1); C and NumPy agree to 1e-10 (angles modulo 2 pi) including the free-angle choices; the
number of solutions. Why 1e-14: the targets and the check are O(1) quantities (lengths below
0.82 m, unit vectors) computed through FK and IK chains of a few tens of roundings each, so
round-off is a few 1e-16; 1e-14 leaves a factor of about 20 over the largest error measured
(about 5e-15, see the printout) while an error of the kind the old IK made (sqrt(eps) = 1.5e-8
next to the stretched elbow, 1e-7 next to the wrist singularity) is six orders above it.

The float C build (-DH8_FLOAT) is swept the same way for the 6-D task: never refused (default
tolerance and FLOAT_TIGHT), best row within FLOAT_ROUND_OFF = 2e-6 of the float target, and the
double weight floor forced into it (-DH8_IK6_FLOOR) must refuse poses at the rank-4
configuration (the test is sensitive to the per-precision constant).
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

try:  # works with or without validate/__init__.py
    from validate import cbuild
except ImportError:  # pragma: no cover
    import cbuild

from hybrid8.generated import kinematics as kin
from hybrid8.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]
ROBOT = load_robot()
L1, L2, L3 = ROBOT.serial.L1, ROBOT.serial.L2, ROBOT.serial.L3
LIMITS = np.radians(np.array([link.limits for link in ROBOT.serial.links]))   # (5, 2)
ROUND_OFF = 1e-14
#: 6-D tolerance of the sweeps: well above the deviation of an exact solution (measured below
#: 1e-14) and far below any genuinely different pose, so the rows it accepts are exact.
TIGHT = 1e-13
OFFSETS = [0.0, 1e-12, 1e-10, 1e-8, 1e-6, 1e-3]
N = 24                      # random configurations per family and offset
WORST: dict[str, float] = {}


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _shoulder_theta2(theta3):
    """theta2 that puts the wrist centre on joint 1's axis: L1 cos2 + L2 sin(theta2 + theta3) =
    cos2 (L1 + L2 sin3) + sin2 L2 cos3 = 0 (a second formulation, written here)."""
    return np.arctan2(L1 + L2 * np.sin(theta3), -L2 * np.cos(theta3))


FAMILIES = {
    "elbow stretched": lambda q, e: q.__setitem__((slice(None), 2), np.pi / 2 + e),
    "elbow folded": lambda q, e: q.__setitem__((slice(None), 2), -np.pi / 2 + e),
    "wrist +90": lambda q, e: q.__setitem__((slice(None), 4), np.pi / 2 + e),
    "wrist -90": lambda q, e: q.__setitem__((slice(None), 4), -np.pi / 2 + e),
    "shoulder": lambda q, e: q.__setitem__((slice(None), 1), _shoulder_theta2(q[:, 2]) + e),
    "theta4 = 0": lambda q, e: q.__setitem__((slice(None), 3), e),
    "theta4 = 180": lambda q, e: q.__setitem__((slice(None), 3), np.pi + e),
    "stretched, theta4 = 0": lambda q, e: (q.__setitem__((slice(None), 2), np.pi / 2 + e),
                                           q.__setitem__((slice(None), 3), -e)),
    "straight up": lambda q, e: (q.__setitem__((slice(None), 1), np.pi / 2 + e),
                                 q.__setitem__((slice(None), 2), np.pi / 2 - e)),
}


def sweep(family: str, seed: int):
    """(len(OFFSETS) * 2 * N, 5) joint angles of ``family`` at every offset, both signs."""
    rng = np.random.default_rng([seed, len(family)])
    out = []
    for offset in OFFSETS:
        for sign in (1.0, -1.0):
            q = rng.uniform(LIMITS[:, 0], LIMITS[:, 1], (N, 5))
            FAMILIES[family](q, sign * offset)
            out.append(q)
    return np.concatenate(out)


def record(label: str, value: float) -> None:
    WORST[label] = max(WORST.get(label, 0.0), float(value))
    print(f"{label}: {value:.3g}")


def residual5(theta, T):
    """(n, 8) largest FK error of the tool point and the tool axis of every 5-D solution."""
    Tk = kin.serial_fk(theta)
    point = np.abs(Tk[..., :3, 3] - T[:, None, :3, 3]).max(axis=-1)
    axis = np.abs(Tk[..., :3, 0] - T[:, None, :3, 0]).max(axis=-1)
    return np.maximum(point, axis)


def residual6(theta, T):
    """(n, 4) largest FK error of the whole pose of every 6-D row."""
    return np.abs(kin.serial_fk(theta) - T[:, None]).max(axis=(-1, -2))


@pytest.fixture(scope="module")
def lib():
    if cbuild.missing(cbuild.default_cc()):
        pytest.skip(f"no C compiler ({cbuild.default_cc()!r} not on PATH)")
    return cbuild.load("double")


# --------------------------------------------------------------------------- 5-D task

@pytest.mark.parametrize("family", list(FAMILIES))
def test_ik5_exact_near_singularities(family):
    q = sweep(family, 5)
    T = kin.serial_fk(q)
    theta, status = kin.serial_ik5(T[:, :3, 3], T[:, :3, 0])
    assert np.all(status == 0), np.unique(status)
    worst = residual5(theta, T).max()
    record(f"ik5 {family}", worst)
    assert worst <= ROUND_OFF, f"{family}: a 5-D solution is {worst:.3g} off"
    # the generating configuration is one of the eight (up to the free angle at the wrist
    # singularity, where theta4 is not determined by point and axis)
    joints = [0, 1, 2] if family.startswith("wrist") else [0, 1, 2, 3, 4]
    if family in ("shoulder", "straight up"):
        joints = [2]                       # theta1 (and theta2 with it) free or ill-posed
    close = np.abs(_wrap(theta[..., joints] - q[:, None, joints])).max(axis=-1).min(axis=-1)
    assert np.all(close < 1e-6), close.max()


@pytest.mark.parametrize("family", list(FAMILIES))
def test_ik5_c_agrees_with_numpy(lib, family):
    q = sweep(family, 6)[::3]
    T = kin.serial_fk(q)
    status, out = lib.serial_ik5(T[:, :3, 3], T[:, :3, 0])
    theta, status_n = kin.serial_ik5(T[:, :3, 3], T[:, :3, 0])
    assert np.all(status == 8) and np.all(status_n == 0)
    # C and NumPy are printed from one program: the same branch and free-angle choices
    diff = np.abs(_wrap(out["theta"] - theta)).max()
    record(f"ik5 C-NumPy {family}", diff)
    assert diff <= 1e-10
    assert residual5(out["theta"], T).max() <= ROUND_OFF


def test_ik5_free_angle_rule():
    """Exactly singular targets whose free direction is exactly (0, 0): the documented rule
    (theta1 = 0 for shoulder 0, pi for shoulder 1) and still exact."""
    for axis in ([0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -4.0, 0.0]):
        for height in (0.2, 0.45, -0.3):
            a = np.array(axis) / np.abs(axis).sum()        # exactly a unit vector
            point = np.array([0.0, 0.0, height]) + L3 * a   # the wrist centre exactly on z
            theta, status = kin.serial_ik5(point, 4.0 * np.array(axis))
            assert status == 0
            Tk = kin.serial_fk(theta)
            assert np.abs(Tk[:, :3, 3] - point).max() <= ROUND_OFF
            assert np.abs(Tk[:, :3, 0] - a).max() <= ROUND_OFF
            shoulder = np.arange(8) & 1
            np.testing.assert_array_equal(theta[shoulder == 0, 0], 0.0)
            np.testing.assert_allclose(np.abs(theta[shoulder == 1, 0]), np.pi, rtol=0, atol=0)


def test_ik5_scaled_inputs(lib):
    """Any finite input either succeeds exactly or fails with a status: axes of any length
    (scaled before squaring), huge tool points (UNREACHABLE), axes too small to be a
    direction (zero, or the sum of the absolute components below about 2^-1021, where the
    reciprocal of a quarter of it overflows: BAD_ARGUMENT)."""
    q = sweep("wrist +90", 7)[::5]
    T = kin.serial_fk(q)
    for scale in (1e-300, 1e-150, 1e-11, 1e-3, 1e150, 1e300, 1.7e308):
        axis = T[:, :3, 0] * scale
        for call in (kin.serial_ik5, lambda p, a: lib.serial_ik5(p, a)):
            result = call(T[:, :3, 3], axis)
            status = np.asarray(result[1] if call is kin.serial_ik5 else result[0])
            theta = result[0] if call is kin.serial_ik5 else result[1]["theta"]
            assert np.all(status == (0 if call is kin.serial_ik5 else 8)), (scale, status)
            assert residual5(theta, T).max() <= ROUND_OFF, scale
    for point in ([1e300, 0.0, 0.0], [1e155, 1e155, -1e155], [1.7e308, -1.7e308, 1.0]):
        _, status = kin.serial_ik5(point, [1.0, 0.0, 0.0])
        assert status == kin.UNREACHABLE
        assert lib.serial_ik5(point, [1.0, 0.0, 0.0])[0] == lib.status["H8_E_UNREACHABLE"]
    for axis in ([2.0**-1022, 0.0, 0.0], [0.0, 0.0, 0.0], [1e-310, -1e-310, 1e-310],
                 [5e-324, 0.0, 0.0], [0.0, -0.0, 0.0], [5e-324, 5e-324, -5e-324]):
        _, status = kin.serial_ik5([0.3, 0.1, 0.2], axis)
        assert status == kin.BAD_ARGUMENT
        assert lib.serial_ik5([0.3, 0.1, 0.2], axis)[0] == lib.status["H8_E_BAD_ARGUMENT"]


#: Axis lengths of the scale-invariance test: powers of two (the scaling is then exact, so
#: the solutions must be bitwise those of the unit axis) and decimal ones (rounded: equal to
#: 1e-12 rad).
EXACT_SCALES = [2.0**-1010, 2.0**-990, 2.0**-500, 2.0**-35, 2.0**40, 2.0**600, 2.0**1000]
DECIMAL_SCALES = [2.0**-1018, 1e-300, 1e-150, 1e-10, 1e-3, 7.0, 1e200, 1e300]


def _targets_and_unit_solutions(seed: int):
    rng = np.random.default_rng(seed)
    q = rng.uniform(LIMITS[:, 0], LIMITS[:, 1], (40, 5))
    T = kin.serial_fk(q)
    point, axis = T[:, :3, 3], T[:, :3, 0]
    theta, status = kin.serial_ik5(point, axis)
    assert np.all(status == 0)
    return point, axis, theta


@pytest.mark.parametrize("scale", EXACT_SCALES + DECIMAL_SCALES)
def test_ik5_axis_length_does_not_matter(lib, scale):
    """The 5-D IK of a tool axis scaled by 1e-300 ... 1e300 (also 1e-10, 1e-150, 1e200, which
    were refused as zero or overflowed) gives the unit axis's solutions: serial_ik5,
    serial_ik5_frames and the whole robot's ik5, generated NumPy and C."""
    point, axis, theta = _targets_and_unit_solutions(11)
    exact = scale in EXACT_SCALES
    atol = 0.0 if exact else 1e-12

    def same(label, got, want):
        diff = np.abs(_wrap(got - want)).max()
        record(f"ik5 axis x {scale:g} {label}", diff)
        assert diff <= atol, f"{label}: {diff:.3g} rad off for an axis scaled by {scale:g}"

    got, status = kin.serial_ik5(point, axis * scale)
    assert np.all(status == 0), np.unique(status)
    same("NumPy", got, theta)
    frames, zaxis, status = kin.serial_ik5_frames(point, axis * scale)
    frames_unit, zaxis_unit, _ = kin.serial_ik5_frames(point, axis)
    assert np.all(status == 0)
    same("NumPy frames", frames, frames_unit)
    assert np.abs(zaxis - zaxis_unit).max() <= (0.0 if exact else 1e-12)
    c_status, out = lib.serial_ik5(point, axis * scale)
    assert np.all(c_status == 8)
    c_unit = lib.serial_ik5(point, axis)[1]["theta"]
    same("C", out["theta"], c_unit)
    platform = np.array([0.0, 0.0, 0.5])
    phi_unit, theta_unit, status_unit = kin.ik5(platform, point[:5], axis[:5])
    phi, theta_whole, status = kin.ik5(platform, point[:5], axis[:5] * scale)
    np.testing.assert_array_equal(status, status_unit)
    same("NumPy ik5", theta_whole[status == 0], theta_unit[status == 0])


# --------------------------------------------------------------------------- 6-D task

@pytest.mark.parametrize("family", list(FAMILIES))
def test_ik6_never_refuses_and_is_exact(family):
    q = sweep(family, 8)
    T = kin.serial_fk(q)
    # default tolerance: a reachable pose is never refused
    _, valid, _, distance, status = kin.serial_ik6(T)
    assert np.all(status == 0) and np.all(valid.any(axis=-1)), family
    assert np.all(distance == 0.0)
    # round-off tolerance: still never refused; a solution reproduces the pose to round-off
    theta, valid, branch, distance, status = kin.serial_ik6(T, TIGHT)
    assert np.all(valid.any(axis=-1)), f"{family}: {np.mean(~valid.any(axis=-1)):.2%} refused"
    res = residual6(theta, T)
    best = np.where(valid, res, np.inf).min(axis=-1)
    record(f"ik6 {family}", best.max())
    assert best.max() <= ROUND_OFF, f"{family}: the best 6-D solution is {best.max():.3g} off"
    # every other row returned is a genuine solution too: within 1e-12 of a singular
    # configuration a second branch can come within TIGHT, and its error is bounded by its
    # deviation (test_ik6_rows_within_tol_reproduce_within_tol)
    _, _, deviation, _, _ = kin.serial_ik6_branches(T.reshape(-1, 16))
    assert np.all(res[valid] <= ROUND_OFF + 2 * deviation[valid])
    record(f"ik6 {family} (any row)", res[valid].max())
    # the number of solutions: the shoulder-and-elbow flipped pair, or all four rows where the
    # elbow branches coincide (the stretched or folded elbow exactly)
    count = valid.sum(axis=-1)
    assert set(np.unique(count)) <= {2, 4}, np.unique(count)
    # the branch index says the wrist branch: cos(theta5) >= 0 is wrist 0 (not tested where
    # cos(theta5) is round-off)
    cos5 = np.cos(theta[..., 4])
    clear = valid & (np.abs(cos5) > 1e-9)
    wrist = np.where(cos5 < 0, 4, 0)
    np.testing.assert_array_equal(branch[clear], (np.arange(4) + wrist)[clear])


def test_ik6_rows_within_tol_reproduce_within_tol():
    """With the default tolerance, extra rows next to a singularity are accepted only when they
    reproduce the pose to about the tolerance: every row's FK error is at most twice its
    deviation plus round-off (the deviation bounds the error)."""
    for family in FAMILIES:
        q = sweep(family, 9)
        T = kin.serial_fk(q)
        theta, valid, _, _, _ = kin.serial_ik6(T)
        T6 = kin.serial_fk(theta)
        _, _, deviation, _, _ = kin.serial_ik6_branches(T.reshape(-1, 16))
        res = np.abs(T6 - T[:, None]).max(axis=(-1, -2))
        assert np.all(res[valid] <= 2 * deviation[valid] + ROUND_OFF), family


@pytest.mark.parametrize("family", list(FAMILIES))
def test_ik6_c_agrees_with_numpy(lib, family):
    q = sweep(family, 10)[::3]
    T = kin.serial_fk(q)
    n = len(T)
    status, out = lib.serial_ik6_ex(T.reshape(n, 16), np.full(n, TIGHT))
    theta, valid, branch, _, _ = kin.serial_ik6(T, TIGHT)
    np.testing.assert_array_equal(status, valid.sum(axis=-1))
    worst = 0.0
    for i in range(n):
        k = status[i]
        np.testing.assert_array_equal(out["branch"][i][:k], branch[i][valid[i]])
        worst = max(worst, np.abs(_wrap(out["theta"][i][:k] - theta[i][valid[i]])).max())
    record(f"ik6 C-NumPy {family}", worst)
    assert worst <= 1e-10
    # the C of NumPy's serial_ik6 (h8_serial_ik6_masked), every output, on the poses and on
    # the poses rotated about the tool axis (mostly NOT_5DOF: the distance written in both)
    c, s_ = np.cos(0.3), np.sin(0.3)
    rotated = T @ np.array([[1, 0, 0, 0], [0, c, -s_, 0], [0, s_, c, 0], [0, 0, 0, 1.0]])
    for poses in (T, rotated):
        status, out = lib.serial_ik6_masked(poses.reshape(n, 16), np.full(n, TIGHT))
        theta, valid, branch, distance, status_n = kin.serial_ik6(poses, TIGHT)
        np.testing.assert_array_equal(np.where(status > 0, 0, status), status_n)
        ok = status > 0
        np.testing.assert_array_equal(status[ok], valid[ok].sum(axis=-1))
        np.testing.assert_array_equal(out["valid"][ok].astype(bool), valid[ok])
        np.testing.assert_array_equal(out["branch"][ok], branch[ok])
        assert np.abs(_wrap(out["theta"][ok] - theta[ok])).max(initial=0.0) <= 1e-10
        written = ok | (status == kin.NOT_5DOF)
        assert np.abs(out["distance"][written, 0] - distance[written]).max(initial=0.0) <= 1e-10
        assert np.all(np.isnan(distance[~written])) and np.all(np.isnan(theta[~ok]))
    # the generated candidates agree one by one as well
    s2, o2 = lib.serial_ik6_branches(T.reshape(n, 16))
    th, br, dev, dist, st = kin.serial_ik6_branches(T.reshape(n, 16))
    assert np.all(s2 == 4) and np.all(st == 0)
    assert np.abs(_wrap(o2["theta"] - th)).max() <= 1e-10
    np.testing.assert_array_equal(o2["branch"], br)
    assert np.abs(o2["deviation"] - dev).max() <= 1e-12


# --------------------------------------------------------------------------- 6-D task, float C

#: Float round-off of the 6-D task in the float build (-DH8_FLOAT): the double bound's reasoning
#: with FLT_EPSILON = 2^-23 = 1.19e-7 for the double epsilon. O(1) targets through chains of a
#: few tens of float roundings: the best row's error measured is about 3.3e-7 (2.8 FLT_EPSILON,
#: see the printout); 2e-6 (17 FLT_EPSILON) leaves a factor of 6, while the double weight floor
#: (2^-26) in float gave 3e-5 on the poses it did accept at the stretched elbow with theta4 = 0.
FLOAT_ROUND_OFF = 2e-6
#: A 6-D tolerance ten times below the float default (H8_IK6_TOL = 1e-4): the smallest
#: deviation of an exact pose in float is measured below 1.3e-6 on these sweeps.
#: Known exception (not in these sweeps, not from the weight floor; docs/ik.md): a pose at the
#: shoulder singularity next to the folded elbow (|cos theta3| ~ 0.006) measured once in 25 920
#: poses of seeds 20-39 at deviation 2.2e-5 and 1e-5 off (accepted at the default 1e-4).
FLOAT_TIGHT = 1e-5


@pytest.fixture(scope="module")
def lib_float():
    if cbuild.missing(cbuild.default_cc()):
        pytest.skip(f"no C compiler ({cbuild.default_cc()!r} not on PATH)")
    return cbuild.load("float")


def _ik6_float(lib, T, tol=None):
    """The float build's serial_ik6 (default H8_IK6_TOL) or serial_ik6_ex(tol) on the targets
    rounded to float. Returns (status (n,), branch (n, 4) (-1 where not written, serial_ik6),
    (n, 4) FK error of each row, in double, against the float target, accepted (n, 4))."""
    T32 = T.astype(np.float32)
    n = len(T)
    if tol is None:
        status, out = lib.serial_ik6(T32.reshape(n, 16))
        branch = np.full((n, 4), -1)
    else:
        status, out = lib.serial_ik6_ex(T32.reshape(n, 16), np.full(n, tol, dtype=np.float32))
        branch = out["branch"]
    theta = out["theta"].astype(np.float64)
    res = np.abs(kin.serial_fk(theta) - T32.astype(np.float64)[:, None]).max(axis=(-1, -2))
    accepted = np.arange(4)[None, :] < np.maximum(status, 0)[:, None]
    return status, branch, res, accepted


@pytest.mark.parametrize("family", list(FAMILIES))
def test_ik6_float_never_refuses_and_is_exact(lib_float, family):
    """The float build accepts every FK-made pose at and next to each singular family, at the
    default tolerance and at FLOAT_TIGHT, and its best row reproduces the (float) target to
    FLOAT_ROUND_OFF; every row accepted at the float default 1e-4 is within twice its
    deviation (the float C's own) plus FLOAT_ROUND_OFF."""
    q = sweep(family, 8)
    T = kin.serial_fk(q)
    for tol in (None, FLOAT_TIGHT):
        status, _, res, accepted = _ik6_float(lib_float, T, tol)
        refused = np.mean(status <= 0)
        assert refused == 0.0, f"{family}, tol {tol}: {refused:.1%} refused ({np.unique(status)})"
        best = np.where(accepted, res, np.inf).min(axis=-1)
        record(f"ik6 float {family} (tol {tol})", best.max())
        assert best.max() <= FLOAT_ROUND_OFF, f"{family}: best float row {best.max():.3g} off"
    status, branch, res, accepted = _ik6_float(lib_float, T, 1e-4)
    n = len(T)
    s2, o2 = lib_float.serial_ik6_branches(T.astype(np.float32).reshape(n, 16))
    assert np.all(s2 == 4)
    position = np.where(accepted, branch & 3, 0)             # shoulder + 2 elbow of each row
    deviation = np.take_along_axis(o2["deviation"].astype(np.float64), position, axis=-1)
    assert np.all(deviation[accepted] <= 1e-4)
    assert np.all(res[accepted] <= FLOAT_ROUND_OFF + 2 * deviation[accepted]), family
    record(f"ik6 float {family} (any row)", res[accepted].max())


def test_ik6_float_weight_floor_is_per_precision():
    """The weight floor is the float value in the float build: forcing the double value
    (2^-26, -DH8_IK6_FLOOR) into it refuses a large share of the exact poses at the stretched
    elbow with theta4 = 0, which the float value accepts (the test above)."""
    if cbuild.missing(cbuild.default_cc()):
        pytest.skip(f"no C compiler ({cbuild.default_cc()!r} not on PATH)")
    lib = cbuild.load("float", ("-DH8_IK6_FLOOR=0x1p-26f",))
    T = kin.serial_fk(sweep("stretched, theta4 = 0", 8))
    status, _, _, _ = _ik6_float(lib, T)
    refused = np.mean(status <= 0)
    record("ik6 float stretched, theta4 = 0, double floor: refused share", refused)
    assert refused > 0.1, refused


def test_ik6_not_reachable_is_still_refused():
    """The other side: poses rotated about the tool axis (same point and axis) are refused
    with the rotation as the distance, also next to the singularities."""
    for family in FAMILIES:
        q = sweep(family, 11)
        T = kin.serial_fk(q)
        c, s = np.cos(0.3), np.sin(0.3)
        rotated = T @ np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])
        _, valid, _, distance, status = kin.serial_ik6(rotated)
        refused = ~valid.any(axis=-1)
        np.testing.assert_array_equal(status, np.where(refused, kin.NOT_5DOF, 0))
        # next to the wrist singularity another theta4 reaches other rolls, next to the
        # shoulder singularity another theta1: elsewhere the rotated poses are refused, and the
        # distance (a diagnostic from the tool point and axis alone, so only as accurate as the
        # tool point's theta3: sqrt(eps) at the stretched elbow) is the rotation
        if not family.startswith("wrist") and family != "shoulder":
            assert refused.mean() > 0.9, (family, refused.mean())
            assert np.all(distance[refused] > 0.0) and np.all(distance[refused] <= 0.3 + 1e-7)


# --------------------------------------------------------------------------- command line

def _hybrid8(*args):
    return subprocess.run([sys.executable, "-m", "hybrid8", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("theta", [
    [45.0, 50.0, 90.0, 60.0, 35.0],           # elbow stretched
    [45.0, 50.0, 160.0, 60.0, 90.0],          # wrist: tool axis along joint 4's axis
    [45.0, 90.0, 90.0, 0.0, 35.0],            # straight up: shoulder and elbow, theta4 = 0
])
def test_cli_ik_pose_at_singularities(theta):
    fk = json.loads(_hybrid8("fk", "--phi", "70", "85", "65", "--theta",
                             *map(str, theta), "--json").stdout)
    T = np.array(fk["T"])
    result = _hybrid8("ik", "--platform", *map(repr, fk["platform"]),
                      "--pose", *map(repr, T.ravel().tolist()), "--json")
    assert result.returncode == 0, result.stderr
    solutions = json.loads(result.stdout)["solutions"]
    assert len(solutions) >= 16                       # 8 leg combinations x >= 2 arm rows
    worst = max(s["residual"] for s in solutions)
    record(f"cli ik --pose {theta}", worst)
    assert worst <= ROUND_OFF * 10                    # parallel FK and degree round trips too
    result = _hybrid8("ik", "--platform", *map(repr, fk["platform"]),
                      "--point", *map(repr, T[:3, 3].tolist()), "--axis", *map(repr, T[:3, 0].tolist()), "--json")
    solutions = json.loads(result.stdout)["solutions"]
    assert len(solutions) == 64 and max(s["residual"] for s in solutions) <= ROUND_OFF * 10
