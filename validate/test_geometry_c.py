"""The runtime-geometry C variant (generated/c/h8_robot_geometry.{h,c}), validated like the folded
one: with the robot file's geometry it equals the folded C; with another geometry it equals the
NumPy generated (folded) for a robot file with that geometry; bad geometry is refused: NULL,
non-finite entries, and lengths outside the robot file's bounds (1e-3..100 m, L0 0..100 m) give
a status and leave the outputs untouched. Within the bounds, at random geometries, every success
is finite and satisfies the kinematics (a modified-DH product and the legs' loop closure,
written in this file) to the stated error model."""
import ctypes

import numpy as np
import pytest

import cbuild
from conftest import random_phi, random_theta
from hybrid8.generator.runtime import numpy_module
from hybrid8.kinematics import GEOMETRY
from hybrid8.robot import default_robot_text, load_robot

pytestmark = pytest.mark.skipif(bool(cbuild.missing(cbuild.default_cc())), reason="no C compiler")
NAMES = [name for name, _, _ in GEOMETRY]


class Geometry(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in NAMES]


@pytest.fixture(scope="module")
def lib():
    return ctypes.CDLL(str(cbuild.build_library("double")))


def _array(values):
    return np.ascontiguousarray(values, dtype=np.float64)


def _ptr(array):
    return array.ctypes.data_as(ctypes.c_void_p)


def call(lib, name, geometry, inputs, mode=None, outputs=()):
    """Call h8_<name>(geometry, inputs..., [mode], outputs...) -> (status, outputs)."""
    outs = [np.full(n, np.nan) for n in outputs]
    args = [ctypes.byref(geometry) if geometry is not None else None]
    args += [_ptr(a) for a in inputs]
    if mode is not None:
        args.append(ctypes.c_int(mode))
    args += [_ptr(o) for o in outs]
    function = getattr(lib, f"h8_{name}")
    function.restype = ctypes.c_int
    return function(*args), outs


# name, input builders, mode?, output sizes, the folded NumPy function's outputs
CASES = [("serial_fk", 1, False, (16,)), ("serial_jacobian", 1, False, (30,)),
         ("serial_ik5", 2, False, (40,)), ("parallel_fk", 1, True, (3,)),
         ("parallel_ik", 1, False, (24,)), ("parallel_jacobian", 1, True, (9, 2)),
         ("fk", 2, True, (3, 16))]


def _inputs(name, kin, robot, rng):
    theta = random_theta(robot, rng, 1)[0]
    phi = random_phi(robot, rng, 1)[0]
    if name in ("serial_fk", "serial_jacobian"):
        return [theta]
    if name == "serial_ik5":
        T = kin.serial_fk(theta)
        return [T[:3, 3].copy(), T[:3, 0].copy()]
    if name in ("parallel_fk", "parallel_jacobian"):
        return [phi]
    if name == "parallel_ik":
        p, status = kin.parallel_fk(phi, 1)
        return [p] if status == 0 else None
    return [phi, theta]


def _numpy(kin, name, inputs, mode):
    """(status, flat outputs) of the folded NumPy function ``name``."""
    result = getattr(kin, name)(*inputs, *([mode] if mode is not None else []))
    if name in ("serial_fk", "serial_jacobian"):        # cannot fail: no status
        return 0, [np.ravel(result)]
    *arrays, status = result
    return int(status), [np.ravel(a) for a in arrays]


def _check(lib, kin, robot, geometry, seed, count=40):
    rng = np.random.default_rng(seed)
    worst, compared = 0.0, 0
    for name, _, has_mode, sizes in CASES:
        for _ in range(count):
            inputs = _inputs(name, kin, robot, rng)
            if inputs is None:
                continue
            mode = 1 if has_mode else None
            status, outs = call(lib, f"{name}_g", geometry, [_array(x) for x in inputs], mode, sizes)
            n_status, expected = _numpy(kin, name, inputs, mode)
            assert status >= 0 if n_status == 0 else status == n_status, (name, status, n_status)
            if n_status == 0:
                for got, want in zip(outs, expected):
                    worst = max(worst, float(np.abs(got - want).max()))
                compared += 1
    assert compared > 200
    return worst


def test_default_geometry_equals_the_folded_code(lib):
    robot = load_robot()
    kin = numpy_module(robot)
    geometry = Geometry()
    assert lib.h8_geometry_default(ctypes.byref(geometry)) == 0
    assert [getattr(geometry, n) for n in NAMES] == [robot.serial.L0, robot.serial.L1, robot.serial.L2,
                                                     robot.serial.L3, robot.parallel.a, robot.parallel.b,
                                                     robot.parallel.r, robot.parallel.h]
    assert _check(lib, kin, robot, geometry, seed=1) < 1e-11


def test_another_geometry_equals_numpy_generated_for_it(lib):
    """A calibrated unit: every length changed; the reference is the folded NumPy generated
    from a robot file with those lengths (a separate derivation)."""
    text = default_robot_text()
    values = {"L0 = 0.05": "L0 = 0.062", "L1 = 0.310": "L1 = 0.3137", "L2 = 0.370": "L2 = 0.3655",
              "L3 = 0.140": "L3 = 0.1512", "a = 1.0 ": "a = 1.013 ", "b = 1.04": "b = 1.0371",
              "r = 0.19": "r = 0.1932", "h = 0.1 ": "h = 0.0987 "}
    for old, new in values.items():
        assert old in text, old
        text = text.replace(old, new, 1)
    robot = load_robot(text=text)
    kin = numpy_module(robot)
    geometry = Geometry(L0=0.062, L1=0.3137, L2=0.3655, L3=0.1512, a=1.013, b=1.0371, r=0.1932, h=0.0987)
    assert _check(lib, kin, robot, geometry, seed=2) < 1e-11


def test_bad_geometry_is_refused(lib):
    theta = _array(np.zeros(5))
    assert call(lib, "serial_fk_g", None, [theta], None, (16,))[0] == -4
    geometry = Geometry()
    lib.h8_geometry_default(ctypes.byref(geometry))
    geometry.L1 = -0.3
    status, (T,) = call(lib, "serial_fk_g", geometry, [theta], None, (16,))
    assert status == -4 and np.isnan(T).all()
    geometry.L1 = float("nan")
    assert call(lib, "serial_fk_g", geometry, [theta], None, (16,))[0] == -1
    lib.h8_geometry_default(ctypes.byref(geometry))
    geometry.L0 = 0.0
    assert call(lib, "serial_fk_g", geometry, [theta], None, (16,))[0] == 0
    assert lib.h8_geometry_default(None) == -4


# --------------------------------------------------------------------------- the length bounds
#: The robot file's bounds (derive/robot_schema.py), which the C enforces at run time.
LENGTH_BOUNDS = {name: ((0.0, 100.0) if name == "L0" else (1e-3, 100.0)) for name in NAMES}
#: every function of the geometry header: name, number of inputs (sizes), mode?, output sizes
G_FUNCTIONS = [("serial_fk_g", (5,), False, (16,)), ("serial_jacobian_g", (5,), False, (30,)),
               ("serial_ik5_g", (3, 3), False, (40,)), ("parallel_fk_g", (3,), True, (3,)),
               ("parallel_ik_g", (3,), False, (24,)), ("parallel_jacobian_g", (3,), True, (9, 2)),
               ("fk_g", (3, 5), True, (3, 16))]
BAD_ARGUMENT, UNREACHABLE, SINGULAR = -4, -2, -3


def _default_geometry(lib):
    geometry = Geometry()
    assert lib.h8_geometry_default(ctypes.byref(geometry)) == 0
    return geometry


def test_schema_bounds_are_the_c_bounds():
    """The bounds asserted here are the robot file's (a second statement, checked against it)."""
    from hybrid8.robot_schema import key_of
    for name, key, _ in GEOMETRY:
        assert tuple(key_of(*key.split(".")).bounds) == LENGTH_BOUNDS[name], name


@pytest.mark.parametrize("name", NAMES)
def test_lengths_outside_the_bounds_are_refused(lib, name):
    lo, hi = LENGTH_BOUNDS[name]
    bad = [np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf), -1e-3, 1e300, 1e-300, -1e300]
    inputs = {3: _array([0.3, 0.2, 0.1]), 5: _array([0.1, 0.5, 0.3, 0.2, 0.4])}
    for value in bad:
        if name == "L0" and value == 1e-300:
            continue                              # within [0, 100]
        geometry = _default_geometry(lib)
        setattr(geometry, name, value)
        for fname, sizes, has_mode, outputs in G_FUNCTIONS:
            status, outs = call(lib, fname, geometry, [inputs[n] for n in sizes],
                                1 if has_mode else None, outputs)
            assert status == BAD_ARGUMENT, (fname, name, value, status)
            assert all(np.isnan(o).all() for o in outs), (fname, "outputs written on failure")
    for value in (lo, hi):                        # the bounds themselves are accepted
        geometry = _default_geometry(lib)
        setattr(geometry, name, value)
        status, _ = call(lib, "serial_fk_g", geometry, [inputs[5]], None, (16,))
        assert status == 0, (name, value)


def _rot_x(alpha):
    c, s = np.cos(alpha), np.sin(alpha)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _rot_z_trans(theta, a, d):
    """TransX(a) RotZ(theta) TransZ(d)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0, a], [s, c, 0, 0], [0, 0, 1, d], [0, 0, 0, 1.0]])


def dh_fk(theta, L1, L2, L3):
    """Tool pose of the arm (modified DH, README table), written here independently."""
    table = [(0, 0, 0, theta[0]), (np.pi / 2, 0, 0, theta[1]), (0, L1, 0, theta[2]),
             (np.pi / 2, 0, L2, theta[3]), (np.pi / 2, 0, 0, theta[4]), (0, L3, 0, 0.0)]
    T = np.eye(4)
    for alpha, a, d, th in table:
        T = T @ _rot_x(alpha) @ _rot_z_trans(th, a, d)
    return T


def leg_residuals(phi, p, g, beta):
    """| |C_i - B_i| - b | of the three legs (derive/parallel.py's geometry, written here)."""
    out = []
    for i in range(3):
        u = np.array([np.cos(beta[i]), np.sin(beta[i]), 0.0])
        B = g["r"] * u + g["a"] * (np.cos(phi[i]) * u + np.sin(phi[i]) * np.array([0, 0, 1.0]))
        C = np.asarray(p) + g["h"] * u
        out.append(abs(np.linalg.norm(C - B) - g["b"]))
    return np.array(out)


def test_dh_reference_is_the_paper_arm(kin):
    rng = np.random.default_rng(5)
    robot = load_robot()
    for theta in random_theta(robot, rng, 20):
        np.testing.assert_allclose(dh_fk(theta, robot.serial.L1, robot.serial.L2, robot.serial.L3),
                                   kin.serial_fk(theta), atol=1e-14)


#: Accuracy at random geometries within the bounds. The error grows like eps (Lmax/Lmin)^2 with
#: the ratio of the largest to the smallest length of the arm (L1, L2, L3) or of the parallel
#: robot (a, b, r, h): the worst of error / (eps (10 + ratio^2)) over 600 geometries is printed
#: (measured: arm IK away from its singularities 1.8, serial FK 0.08, parallel FK/IK 0.16);
#: asserted: ERROR_MODEL = 4, i.e. error <= 4 eps (10 + ratio^2), and error <= 1e-11 for
#: geometries with ratio <= 100 (realistic robots; measured 1.2e-12). Near the arm's
#: singularities (|cos theta3| or |cos theta5| < 0.2, wrist centre within 0.1 of the largest
#: arm length from joint 1's axis) the arm IK's error is printed, not asserted here.
#: Position errors are relative to the largest length, rotation and axis errors absolute.
ERROR_MODEL = 4.0
REL_TOL_REALISTIC = 1e-11
EPS = float(np.finfo(np.float64).eps)


def _random_geometry(rng):
    return {n: float(np.exp(rng.uniform(np.log(lo), np.log(hi)))) if lo > 0
            else float(rng.uniform(lo, hi)) for n, (lo, hi) in LENGTH_BOUNDS.items()}


def test_success_is_accurate_within_the_bounds(lib):
    """Random geometries, each length log-uniform over its bounds (L0 uniform): whatever
    succeeds is finite and satisfies the kinematics (independent formulas above) to the error
    model; whatever fails fails with a status and leaves its outputs untouched."""
    robot = load_robot()
    beta = np.radians(robot.parallel.beta)
    rng = np.random.default_rng(11)
    worst = {}          # quantity -> (worst error / model, worst error at ratio <= 100)
    counts = {"parallel_fk ok": 0, "parallel_fk refused": 0, "serial_ik5 ok": 0}

    def record(name, error, ratio):
        model, realistic = worst.get(name, (0.0, 0.0))
        worst[name] = (max(model, error / (EPS * (10.0 + ratio ** 2))),
                       max(realistic, error) if ratio <= 100 else realistic)

    for _ in range(600):
        g = _random_geometry(rng)
        geometry = Geometry(**g)
        arm = max(g["L1"], g["L2"], g["L3"])
        arm_ratio = arm / min(g["L1"], g["L2"], g["L3"])
        legs = [g[n] for n in "abrh"]
        leg_ratio = max(legs) / min(legs)
        theta = rng.uniform(-np.pi, np.pi, 5)
        status, (T,) = call(lib, "serial_fk_g", geometry, [_array(theta)], None, (16,))
        assert status == 0 and np.isfinite(T).all()
        reference = dh_fk(theta, g["L1"], g["L2"], g["L3"])
        record("serial_fk R", np.abs(T.reshape(4, 4)[:3, :3] - reference[:3, :3]).max(), arm_ratio)
        record("serial_fk point", np.abs(T.reshape(4, 4)[:3, 3] - reference[:3, 3]).max() / arm,
               arm_ratio)
        point, axis = T.reshape(4, 4)[:3, 3].copy(), T.reshape(4, 4)[:3, 0].copy()
        status, (sol,) = call(lib, "serial_ik5_g", geometry, [_array(point), _array(axis)], None,
                              (40,))
        assert status == 8 or status in (SINGULAR, UNREACHABLE), status
        if status == 8:
            counts["serial_ik5 ok"] += 1
            assert np.isfinite(sol).all()
            # away from the arm's singularities (as test_cortex_m): asserted; near them: printed
            # only (their accuracy is the IK tests' subject)
            wrist = point - g["L3"] * axis
            conditioned = (min(abs(np.cos(theta[2])), abs(np.cos(theta[4]))) >= 0.2
                           and np.hypot(wrist[0], wrist[1]) >= 0.1 * arm)
            label = "serial_ik5" if conditioned else "serial_ik5 near singular (not asserted)"
            for row in sol.reshape(8, 5):
                Tr = dh_fk(row, g["L1"], g["L2"], g["L3"])
                record(f"{label} point", np.abs(Tr[:3, 3] - point).max() / arm, arm_ratio)
                record(f"{label} axis", np.abs(Tr[:3, 0] - axis).max(), arm_ratio)
        else:
            assert np.isnan(sol).all()
        phi = rng.uniform(np.radians(-60), np.radians(150), 3)
        for mode in (1, -1):
            status, (p,) = call(lib, "parallel_fk_g", geometry, [_array(phi)], mode, (3,))
            if status != 0:
                assert status in (UNREACHABLE, SINGULAR) and np.isnan(p).all(), status
                counts["parallel_fk refused"] += 1
                continue
            counts["parallel_fk ok"] += 1
            assert np.isfinite(p).all()
            record("parallel_fk", leg_residuals(phi, p, g, beta).max() / max(legs), leg_ratio)
            status, (solutions,) = call(lib, "parallel_ik_g", geometry, [_array(p)], None, (24,))
            if status >= 0:
                assert np.isfinite(solutions).all()
                for row in solutions.reshape(8, 3):
                    record("parallel_ik", leg_residuals(row, p, g, beta).max() / max(legs),
                           leg_ratio)
            else:
                assert status in (UNREACHABLE, SINGULAR) and np.isnan(solutions).all(), status
            status, (p2, T2) = call(lib, "fk_g", geometry, [_array(phi), _array(theta)], mode,
                                    (3, 16))
            assert status == 0 and np.isfinite(T2).all()
            expected = reference.copy()
            expected[:3, 3] += p + np.array([0.0, 0.0, g["L0"]])
            record("fk R", np.abs(T2.reshape(4, 4)[:3, :3] - expected[:3, :3]).max(), arm_ratio)
            record("fk point", np.abs(T2.reshape(4, 4)[:3, 3] - expected[:3, 3]).max()
                   / max(arm, max(legs), g["L0"]), max(arm_ratio, leg_ratio))
    print("\nrandom geometries, worst error / (eps (10 + ratio^2)) and worst error at ratio <= 100:")
    for name, (model, realistic) in worst.items():
        print(f"  {name:18s} {model:8.3f} {realistic:9.2e}")
    print(f"  {counts}")
    assert counts["parallel_fk ok"] > 50 and counts["serial_ik5 ok"] > 100, counts
    bad = {k: v for k, v in worst.items() if "not asserted" not in k
           and not (v[0] <= ERROR_MODEL and v[1] <= REL_TOL_REALISTIC)}
    assert not bad, bad
