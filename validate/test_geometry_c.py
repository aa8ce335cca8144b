"""The runtime-geometry C variant (generated/c/h8_robot_geometry.{h,c}), validated like the folded
one: with the robot file's geometry it equals the folded C; with another geometry it equals the
NumPy generated (folded) for a robot file with that geometry; bad geometry is refused."""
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
