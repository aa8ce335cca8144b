"""Generated C (double build, through ctypes) against generated NumPy.

Both are printed from the same lowered SymPy program, so on the same inputs they must agree to
round-off: here to 1e-10, absolute on O(1) quantities and relative beyond (|c - n| <= 1e-10 *
max(1, |n|)); angles are compared modulo 2 pi. Status codes must agree too (a C count >= 0
corresponds to NumPy status 0), including non-finite inputs (H8_E_NONFINITE), unreachable
targets (H8_E_UNREACHABLE), bad modes (H8_E_BAD_ARGUMENT) and singular configurations.

- ``test_generated_function``: every generated function of the header (found by parsing it, so
  functions added later, e.g. dynamics, are covered without edits) on random inputs across the
  robot's joint ranges, both assembly modes;
- ``test_nonfinite_inputs`` / ``test_bad_mode``: NaN/Inf in every element of every input, mode
  0/2/-2; failing calls must leave the outputs untouched (header promise);
- ``test_serial_ik5_*`` / ``test_parallel_*``: every IK branch, reachable targets from FK,
  unreachable ones, singular configurations (theta3, theta5 = +-90 deg, wrist on the joint-1
  axis), zero axis;
- ``test_serial_ik6*`` / ``test_ik5`` / ``test_ik6``: the 6-D selection (``h8_serial_ik6_masked``
  and ``h8_ik6_masked`` are NumPy's ``serial_ik6`` and ``ik6``, output for output, ``distance``
  also where both fail NOT_5DOF; the C conveniences ``h8_serial_ik6_ex``, ``h8_serial_ik6``,
  ``h8_ik6`` write the valid rows compacted, in position-branch order) and the hybrid
  compositions against NumPy. Singular sweeps: validate/test_ik_singular.py.

The largest difference per function is printed (``pytest -s``) and collected in ``MEASURED``.
"""
from __future__ import annotations

import dataclasses
import importlib
import inspect
import re

import numpy as np
import pytest

try:  # works with or without validate/__init__.py
    from validate import cbuild
except ImportError:  # pragma: no cover
    import cbuild

from hybrid8.base_parameters import base_parameters
from hybrid8.generated import kinematics as kin
from hybrid8.robot import load_robot

if cbuild.missing(cbuild.default_cc()):
    pytest.skip(f"no C compiler ({cbuild.default_cc()!r} not on PATH)", allow_module_level=True)

TOL = 1e-10
N = 300
ROBOT = load_robot()
LIMITS = np.radians(np.array(ROBOT.joint_limits_deg))          # (8, 2): phi1..3, theta1..5
NUMPY_MODULES = [kin] + [m for m in (importlib.import_module("hybrid8.generated.dynamics"),)
                         if getattr(m, "__all__", None)]
HEADER_FUNCTIONS = cbuild.parse_header(cbuild.HEADER.read_text())
#: the C conveniences that compact the valid 6-D rows (no NumPy function of their own: tested
#: below against NumPy serial_ik6 and ik6, not by the generic test)
COMPACTING = {"serial_ik6_ex", "serial_ik6", "ik6"}
#: outputs written also where the function fails, with the status at which they are
WRITTEN_ON_FAILURE = {("serial_ik6_masked", "distance"): "H8_E_NOT_5DOF",
                      ("ik6_masked", "distance"): "H8_E_NOT_5DOF",
                      ("serial_ik6_ex", "distance"): "H8_E_NOT_5DOF"}
#: outputs that are angles (compared modulo 2 pi)
ANGLE_OUTPUTS = {("serial_ik5", "theta"), ("serial_ik5_frames", "theta"),
                 ("parallel_ik", "phi"), ("serial_ik6_ex", "theta"), ("serial_ik6", "theta"),
                 ("ik5", "phi"), ("ik5", "theta"), ("ik6", "phi"), ("ik6", "theta"),
                 ("serial_ik6_masked", "theta"), ("ik6_masked", "phi"), ("ik6_masked", "theta")}
MEASURED: dict[str, float] = {}


@pytest.fixture(scope="module")
def lib():
    return cbuild.load("double")


@pytest.fixture
def libm_lib(monkeypatch):
    """The library with libm's sin and cos instead of the vector kernel (H8_SINCOS_LIBM), and
    the NumPy modules with libm's too (LIBM_COS_SIN): the same IEEE operations on both sides,
    for comparisons so ill-conditioned that the last-bit differences between the kernel, the
    NumPy's half-angle tangents and libm would show (next to a singularity)."""
    for module in NUMPY_MODULES:
        monkeypatch.setattr(module, "LIBM_COS_SIN", True)
    return cbuild.load("double", ("-DH8_SINCOS_LIBM",))


def _rng(name: str) -> np.random.Generator:
    """A generator seeded from the test's name: reproducible, independent per test."""
    return np.random.default_rng(list(name.encode()))


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _numpy_status(c_status):
    """C status (count >= 0 or negative code) -> NumPy status (0 or the same code)."""
    return np.where(np.asarray(c_status) >= 0, 0, c_status)


def compare(label: str, c, n, *, angle: bool = False, tol: float = TOL) -> float:
    """Assert |c - n| <= tol * max(1, |n|) elementwise (mod 2 pi for angles); record the max."""
    c = np.asarray(c, dtype=float).reshape(np.shape(n))
    n = np.asarray(n, dtype=float)
    if c.size == 0:
        return 0.0
    diff = np.abs(_wrap(c - n)) if angle else np.abs(c - n)
    both_nan = np.isnan(c) & np.isnan(n)
    diff = np.where(both_nan, 0.0, diff)
    scaled = diff / np.maximum(1.0, np.abs(np.nan_to_num(n)))
    worst = float(np.max(np.where(np.isnan(scaled), np.inf, scaled)))
    MEASURED[label] = max(MEASURED.get(label, 0.0), worst)
    print(f"{label}: max scaled |C - NumPy| = {worst:.3g}")
    assert worst <= tol, f"{label}: C and NumPy differ by {worst:.3g} (> {tol:g})"
    return worst


# --------------------------------------------------------------------------- input samplers

def joint_samples(rng, n):
    """(n, 8) actuated joints q = (phi1..3, theta1..5) uniform within the robot's limits."""
    return rng.uniform(LIMITS[:, 0], LIMITS[:, 1], size=(n, 8))


def platform_samples(rng, n, mode=1):
    """(n, 3) reachable platform positions: parallel_fk of random phi (failures dropped)."""
    out = []
    while sum(len(o) for o in out) < n:
        p, status = kin.parallel_fk(joint_samples(rng, 2 * n)[:, :3], mode)
        out.append(p[status == 0])
    return np.concatenate(out)[:n]


def arm_tasks(rng, n):
    """Tool point, tool axis and pose (arm-base frame) of random arm joints: reachable."""
    T = kin.serial_fk(joint_samples(rng, n)[:, 3:])
    return T[:, :3, 3], T[:, :3, 0], T


def sample_inputs(fn: cbuild.CFunction, rng, n):
    """Inputs of a C function by parameter name: joint arrays within limits, platform and task
    inputs reachable (with 20 % random, mostly unreachable, points), everything else N(0, 1)."""
    point, axis, T = arm_tasks(rng, n)
    unreachable = rng.random(n) < 0.2
    point = np.where(unreachable[:, None], rng.uniform(-1.2, 1.2, (n, 3)), point)
    q = joint_samples(rng, n)
    known = {"theta": q[:, 3:], "phi": q[:, :3], "q": q, "p": platform_samples(rng, n),
             "point": point, "axis": axis, "T": T.reshape(n, 16)}
    values = []
    for p in fn.inputs:
        if p.name == "beta":                  # run-time base parameters: the robot file's
            values.append(np.broadcast_to(BETA[fn.name.startswith("serial_")], (n, p.size)).copy())
        elif p.kind == "scalar":
            values.append(np.where(rng.random(n) < 0.5, 1, -1) if p.base == "int"
                          else rng.uniform(1e-9, 1e-3, n))
        elif p.name in known and known[p.name].shape[-1] == p.size:
            values.append(known[p.name].reshape((n,) + p.shape))
        else:
            values.append(rng.standard_normal((n,) + p.shape))
    return values


def valid_inputs(name, rng, n):
    """Inputs for which the function succeeds (mostly): sample_inputs for generated functions,
    FK-made tasks for the compacting C conveniences."""
    if name not in COMPACTING:
        return sample_inputs(HEADER_FUNCTIONS[name], rng, n)
    _, _, T = arm_tasks(rng, n)
    p, Tg = _hybrid_tasks(rng, 4 * n)
    return {"serial_ik6_ex": [T.reshape(n, 16), np.full(n, 1e-9)],
            "serial_ik6": [T.reshape(n, 16)],
            "ik6": [p[:n], Tg[:n].reshape(n, 16)]}[name]


#: C functions whose NumPy counterpart has another name (NumPy does not shadow builtins).
NUMPY_NAMES = {"id": "inverse_dynamics", "serial_ik6_masked": "serial_ik6", "ik6_masked": "ik6"}


#: the robot file's base parameters (arm, whole robot), the run-time input of the C-only
#: ``*_beta`` functions, whose NumPy counterpart is the function of the folded robot file
BETA = {True: np.array([float(v) for v in base_parameters(ROBOT, False).values]),
        False: np.array([float(v) for v in base_parameters(ROBOT, True).values])}


def numpy_call(name, c_inputs, fn: cbuild.CFunction):
    """Call the NumPy function of the same name with the C inputs (NumPy's order: arrays, then
    int inputs); return (outputs, status or None). A ``*_beta`` function is compared with the
    function without the suffix, the base parameters dropped (its first outputs)."""
    if name.endswith("_beta"):
        keep = [k for k, p in enumerate(fn.inputs) if p.name != "beta"]
        twin = dataclasses.replace(fn, params=[p for p in fn.params if p.name != "beta"])
        return _numpy_call(name[:-len("_beta")], [c_inputs[k] for k in keep], twin,
                           prefix_outputs=True)
    return _numpy_call(name, c_inputs, fn)


def _numpy_call(name, c_inputs, fn, prefix_outputs=False):
    name = NUMPY_NAMES.get(name, name)
    module = next((m for m in NUMPY_MODULES if name in getattr(m, "__all__", ())), None)
    if module is None:
        pytest.fail(f"{name}: no NumPy counterpart in hybrid8.generated")
    arrays = [v for p, v in zip(fn.inputs, c_inputs) if p.kind != "scalar"]
    ints = [v for p, v in zip(fn.inputs, c_inputs) if p.kind == "scalar"]
    result = getattr(module, name)(*arrays, *ints)
    if not isinstance(result, tuple):
        result = (result,)
    n_out = len(fn.outputs)
    if prefix_outputs and len(result) > n_out + 1:              # the first outputs, the status
        return list(result[:n_out]), np.asarray(result[-1])
    if len(result) == n_out + 1:
        return list(result[:n_out]), np.asarray(result[-1])
    assert len(result) == n_out, f"{name}: NumPy returns {len(result)} values, C has {n_out} outputs"
    return list(result), None


def check_against_numpy(lib, name, inputs, label=None):
    fn = HEADER_FUNCTIONS[name]
    status, out = getattr(lib, name)(*inputs)
    n_out, n_status = numpy_call(name, inputs, fn)
    ok = status >= 0
    if n_status is not None:
        np.testing.assert_array_equal(_numpy_status(status), n_status,
                                      err_msg=f"{name}: C and NumPy status differ")
    else:
        assert np.all(ok), f"{name}: C fails where NumPy has no status: {np.unique(status)}"
    for p, nv in zip(fn.outputs, n_out):
        cv = out[p.name]
        nv = np.asarray(nv)
        written = ok.copy()
        if (name, p.name) in WRITTEN_ON_FAILURE:
            written |= status == lib.status[WRITTEN_ON_FAILURE[name, p.name]]
        compare(f"{label or name}.{p.name}", cv.reshape(nv.shape)[written], nv[written],
                angle=(name, p.name) in ANGLE_OUTPUTS)
        # failing calls leave the outputs untouched (pre-filled NaN, integers INT_FILL)
        untouched = np.isnan(cv) if p.base == "real" else cv == cbuild.INT_FILL
        assert np.all(untouched[~written]), f"{name}: {p.name} written although the call failed"
    return status, out


# --------------------------------------------------------------------------- generic tests

#: the functions without inputs: the constants the generated code exposes (the robot file's
#: base parameters), compared below with the NumPy module's
CONSTANTS = sorted(name for name, fn in HEADER_FUNCTIONS.items() if not fn.inputs)
GENERATED = sorted(set(HEADER_FUNCTIONS) - COMPACTING - set(CONSTANTS))


@pytest.mark.parametrize("name", CONSTANTS)
def test_constants(lib, name):
    """The C fills exactly the NumPy module's values (the same printed literals)."""
    status, out = getattr(lib, name)()
    assert int(np.asarray(status)) == 0
    numpy = next(m for m in NUMPY_MODULES if name in getattr(m, "__all__", ()))
    expected = getattr(numpy, name)()
    np.testing.assert_array_equal(np.asarray(out["out"]).reshape(-1), expected)
    names = getattr(numpy, name.upper() + "_NAMES")
    assert len(names) == len(expected) == len(set(names))


@pytest.mark.parametrize("name", GENERATED)
def test_generated_function(lib, name):
    """Random inputs across the joint ranges: C == NumPy (outputs and status)."""
    inputs = sample_inputs(HEADER_FUNCTIONS[name], _rng(name), N)
    status, _ = check_against_numpy(lib, name, inputs)
    print(f"{name}: statuses {dict(zip(*np.unique(status, return_counts=True)))}")


@pytest.mark.parametrize("name", sorted(HEADER_FUNCTIONS))
def test_nonfinite_inputs(lib, name):
    """NaN, +Inf, -Inf in each element of each real input: H8_E_NONFINITE (= -1) in C and
    NumPy, unless the function never reads that element (then both still agree)."""
    fn = HEADER_FUNCTIONS[name]
    rng = _rng("nonfinite" + name)
    base = valid_inputs(name, rng, 1)
    nonfinite = lib.status["H8_E_NONFINITE"]
    cases = []
    for k, p in enumerate(fn.inputs):
        if p.base != "real":
            continue
        for e in range(p.size):
            for bad in (np.nan, np.inf, -np.inf):
                values = [np.array(v, dtype=float, copy=True)[0] for v in base]
                values[k] = np.array(values[k], dtype=float)
                values[k].reshape(-1)[e] = bad
                cases.append((p.name, e, bad, values))
    for pname, e, bad, values in cases:
        status, out = getattr(lib, name)(*values)
        if name in COMPACTING:
            expected = _numpy_status_of_compacting(name, values)
            assert _numpy_status(status) == expected, (
                f"{name}: {pname}[{e}] = {bad}: C status {status}, NumPy {expected}")
        else:
            assert status == nonfinite, f"{name}: {pname}[{e}] = {bad} gives status {status}"
            n_out, n_status = numpy_call(name, [np.asarray(v)[None] for v in values], fn)
            if pname == "beta":                   # the NumPy twin has the folded parameters
                pass
            elif n_status is not None:
                assert n_status[0] == nonfinite, f"NumPy {name}: {pname}[{e}] = {bad}"
            else:
                assert any(np.isnan(np.asarray(o)).any() for o in n_out)
        if status < 0:
            for p in fn.outputs:
                assert np.all(np.isnan(out[p.name]) if p.base == "real"
                              else out[p.name] == cbuild.INT_FILL), \
                    f"{name}: {p.name} written although status {status}"


def _numpy_status_of_compacting(name, values):
    """NumPy status of the function that a C compacting convenience compacts."""
    if name in ("serial_ik6_ex", "serial_ik6"):
        tol = values[1] if name == "serial_ik6_ex" else kin.IK6_TOL
        return int(kin.serial_ik6(values[0], tol)[-1])
    return int(kin.ik6(values[0], values[1])[-1])


@pytest.mark.parametrize("name", [n for n in sorted(HEADER_FUNCTIONS)
                                  if any(p.kind == "scalar" and p.base == "int"
                                         for p in HEADER_FUNCTIONS[n].inputs)])
def test_bad_mode(lib, name):
    """mode not +-1: H8_E_BAD_ARGUMENT in C and NumPy, outputs untouched."""
    fn = HEADER_FUNCTIONS[name]
    values = sample_inputs(fn, _rng("mode" + name), 1)
    k = next(i for i, p in enumerate(fn.inputs) if p.kind == "scalar" and p.base == "int")
    for mode in (0, 2, -2, 3, 100):
        v = [np.asarray(x)[0] for x in values]
        v[k] = mode
        status, out = getattr(lib, name)(*v)
        assert status == lib.status["H8_E_BAD_ARGUMENT"], f"{name}(mode={mode}): {status}"
        assert all(np.all(np.isnan(o)) for o in out.values() if o is not None)
        _, n_status = numpy_call(name, [np.asarray(x)[None] for x in v], fn)
        assert n_status is not None and n_status[0] == kin.BAD_ARGUMENT


def test_bad_mode_and_nonfinite_precedence(lib):
    """NaN and a bad mode together: both report NONFINITE first."""
    status, _ = lib.parallel_fk([np.nan, 0.0, 0.0], 0)
    _, n_status = kin.parallel_fk([np.nan, 0.0, 0.0], 0)
    assert status == n_status


# --------------------------------------------------------------------------- serial IK

def _check_serial_ik5(lib, point, axis, label):
    status, _ = check_against_numpy(lib, "serial_ik5", [point, axis], label)
    check_against_numpy(lib, "serial_ik5_frames", [point, axis], label + "_frames")
    return status


def test_serial_ik5_reachable_all_branches(lib):
    """FK targets: all eight branches agree; each target is reached by the branch it came from."""
    rng = _rng("ik5")
    q = joint_samples(rng, N)[:, 3:]
    T = kin.serial_fk(q)
    status = _check_serial_ik5(lib, T[:, :3, 3], T[:, :3, 0], "serial_ik5.reachable")
    assert np.all(status == 8)
    # the C solutions reproduce the target (all eight branches)
    _, out = lib.serial_ik5(T[:, :3, 3], T[:, :3, 0])
    Tk = kin.serial_fk(out["theta"])
    err = np.abs(Tk[..., :3, 3] - T[:, None, :3, 3]).max()
    assert err < 1e-9, f"C IK does not reproduce the tool point: {err:.3g} m"


def test_serial_ik5_unreachable_and_bad_axis(lib):
    rng = _rng("ik5u")
    n = 200
    direction = rng.standard_normal((n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    far = direction * rng.uniform(0.9, 5.0, (n, 1))           # beyond L1 + L2 + L3 = 0.82 m
    axis = rng.standard_normal((n, 3))
    status = _check_serial_ik5(lib, far, axis, "serial_ik5.unreachable")
    assert np.all(status == lib.status["H8_E_UNREACHABLE"])
    # near the inner/outer workspace boundary: a mix of both outcomes
    _, _, T = arm_tasks(rng, n)
    shell = T[:, :3, 3] + rng.uniform(-0.05, 0.05, (n, 3))
    status = _check_serial_ik5(lib, shell, T[:, :3, 0], "serial_ik5.edge")
    zero = _check_serial_ik5(lib, T[:8, :3, 3], np.zeros((8, 3)), "serial_ik5.zero_axis")
    assert np.all(zero == lib.status["H8_E_BAD_ARGUMENT"])
    tiny = _check_serial_ik5(lib, T[:8, :3, 3], np.full((8, 3), 5e-324), "serial_ik5.tiny_axis")
    assert np.all(tiny == lib.status["H8_E_BAD_ARGUMENT"])


def test_serial_ik5_singular_configurations(lib):
    """theta3 = +-90 deg (elbow stretched/folded: the two elbow branches coincide), theta5 =
    +-90 deg (wrist: theta4 free), wrist on the joint-1 axis (shoulder: theta1 free), exactly
    and nearly; C and NumPy take the same branch of every 'free angle' test."""
    rng = _rng("ik5s")
    n = 60
    q = joint_samples(rng, n)[:, 3:]
    cases = []
    for j, value in ((2, np.pi / 2), (2, -np.pi / 2), (4, np.pi / 2), (4, -np.pi / 2)):
        for eps in (0.0, 1e-9, -1e-7):
            qq = q.copy()
            qq[:, j] = value + eps
            T = kin.serial_fk(qq)
            cases.append((f"theta{j + 1}={np.degrees(value):+.0f}{eps:+.0e}",
                          T[:, :3, 3], T[:, :3, 0]))
    # wrist centre exactly on the joint-1 (z) axis
    z = rng.uniform(0.1, 0.6, n) * np.where(rng.random(n) < 0.5, -1, 1)   # |L2 - L1| < |z| < L1 + L2
    for axis in ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]):
        a = np.tile(axis, (n, 1))
        L3 = ROBOT.serial.L3
        point = np.column_stack([L3 * a[:, 0], L3 * a[:, 1], z + L3 * a[:, 2]])
        cases.append((f"wrist_on_axis{axis}", point, a))
    for label, point, axis in cases:
        status = _check_serial_ik5(lib, point, axis, "serial_ik5.singular")
        assert np.all(status == 8), (label, np.unique(status))


def test_serial_ik5_frames_zaxis_is_fk(lib):
    """zaxis of h8_serial_ik5_frames is the tool z axis of FK at each branch's angles."""
    _, _, T = arm_tasks(_rng("frames"), 50)
    status, out = lib.serial_ik5_frames(T[:, :3, 3], T[:, :3, 0])
    assert np.all(status == 8)
    Tk = kin.serial_fk(out["theta"])
    compare("serial_ik5_frames.zaxis_vs_fk", out["zaxis"], Tk[..., :3, 2], tol=1e-9)


# --------------------------------------------------------------------------- parallel part

@pytest.mark.parametrize("mode", [1, -1])
def test_parallel_fk_ik_branches(lib, mode):
    """parallel_fk over the whole phi box (reachable and not), both modes; parallel_ik of the
    resulting platform positions (all 8 leg-branch combinations) and of unreachable points."""
    rng = _rng(f"par{mode}")
    phi = joint_samples(rng, 3 * N)[:, :3]
    status, out = check_against_numpy(lib, "parallel_fk", [phi, np.full(len(phi), mode)],
                                      f"parallel_fk.mode{mode:+d}")
    codes = set(np.unique(status))
    assert 0 in codes and lib.status["H8_E_UNREACHABLE"] in codes, codes
    p = out["p"][status == 0]
    s_ik, o_ik = check_against_numpy(lib, "parallel_ik", [p], "parallel_ik.reachable")
    assert np.all(s_ik == 8)
    # one of the eight combinations gives back the original phi
    back = np.abs(_wrap(o_ik["phi"] - phi[status == 0][:, None, :])).max(axis=-1).min(axis=-1)
    assert back.max() < 1e-8, back.max()
    check_against_numpy(lib, "parallel_jacobian", [phi, np.full(len(phi), mode)],
                        f"parallel_jacobian.mode{mode:+d}")


def test_parallel_ik_unreachable(lib):
    rng = _rng("pik_u")
    direction = rng.standard_normal((200, 3))
    far = direction / np.linalg.norm(direction, axis=1, keepdims=True) * rng.uniform(
        2.6, 10.0, (200, 1))                                   # beyond a + b + r + h
    status, _ = check_against_numpy(lib, "parallel_ik", [far], "parallel_ik.unreachable")
    assert np.all(status == lib.status["H8_E_UNREACHABLE"])
    p = platform_samples(rng, 200)
    edge = p * rng.uniform(0.95, 1.05, (200, 1))
    status, _ = check_against_numpy(lib, "parallel_ik", [edge], "parallel_ik.edge")


def test_parallel_singular_inputs(lib):
    """phi at which the rods are folded flat or the sphere intersection degenerates: whatever
    the status (0, UNREACHABLE, SINGULAR), C and NumPy agree."""
    angles = np.radians([-60.0, -30.0, 0.0, 30.0, 60.0, 90.0, 120.0, 150.0])
    grid = np.stack(np.meshgrid(angles, angles, angles), axis=-1).reshape(-1, 3)
    for mode in (1, -1):
        m = np.full(len(grid), mode)
        check_against_numpy(lib, "parallel_fk", [grid, m], "parallel_fk.grid")
        check_against_numpy(lib, "parallel_jacobian", [grid, m], "parallel_jacobian.grid")
    p = np.array([[0.0, 0.0, z] for z in (0.0, 1e-3, 0.5, 1.0, 1.5, 1.8, 2.03, 2.04, 2.1)])
    check_against_numpy(lib, "parallel_ik", [p], "parallel_ik.axis")


def test_libm_trigonometry_on_both_sides_is_bitwise(libm_lib):
    """With libm's sin and cos on both sides (the C's H8_SINCOS_LIBM, the NumPy's
    LIBM_COS_SIN) every function whose NumPy calls no arctan2 computes the same IEEE operations:
    statuses and every written output bitwise equal (the C prints the same expressions)."""
    checked = []
    for name, fn in HEADER_FUNCTIONS.items():
        if name in COMPACTING or name.endswith("_beta") or name in CONSTANTS:
            continue                                          # beta: another formulation
        module = next(m for m in NUMPY_MODULES if NUMPY_NAMES.get(name, name) in m.__all__)
        source = inspect.getsource(getattr(module, NUMPY_NAMES.get(name, name)))
        called = [getattr(module, f) for f in re.findall(r"\b(\w+)\(", source)
                  if f in module.__all__]                  # a program calling another one
        if any("arctan2" in inspect.getsource(f) for f in called) or "arctan2" in source:
            continue
        inputs = valid_inputs(name, _rng(f"bitwise {name}"), 200)
        status, out = getattr(libm_lib, name)(*inputs)
        n_out, n_status = numpy_call(name, inputs, fn)
        ok = status >= 0
        if n_status is not None:
            np.testing.assert_array_equal(_numpy_status(status), n_status, err_msg=name)
        for p, nv in zip(fn.outputs, n_out):
            nv = np.asarray(nv)
            np.testing.assert_array_equal(out[p.name].reshape(nv.shape)[ok], nv[ok],
                                          err_msg=f"{name}.{p.name}")
        assert ok.any(), name
        checked.append(name)
    assert {"serial_fk", "serial_jacobian", "parallel_fk", "fk", "serial_rnea", "id"} <= set(checked)


def test_parallel_mode_label_swap(libm_lib):
    """Bisect (on NumPy's direct singularity measure) between reachable phi whose measures
    have opposite signs, in one mode: along such a segment "mode +1 = the larger Z_p" swaps
    from one assembly branch to the other where both have the same height (the measure's sign
    follows the branch), which is no singularity: the two solutions stay apart. Every bracket
    is solved, by the C and the NumPy alike (the last 20, down to 2^-60 of the segment; J
    grows as 1 / det(dGamma/dp) near a singularity, so compared with libm's sin/cos in the C).
    The FK's old elimination of X and Y divided by the z component of the planes' line, zero
    exactly there, and returned SINGULAR at each of these four swaps."""
    lib = libm_lib
    rng = _rng("psing")
    found = 0
    for mode in (1, -1):
        for _ in range(300):
            a, b = joint_samples(rng, 2)[:, :3]
            _, m, s = kin.parallel_jacobian(a + np.linspace(0, 1, 33)[:, None] * (b - a), mode)
            if np.any(s != 0) or np.sign(m[0, 0]) == np.sign(m[-1, 0]):
                continue
            lo, hi, brackets = a, b, []
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                _, mm, sm = kin.parallel_jacobian(mid, mode)
                brackets.append(mid)
                assert sm == 0, (mode, mid, sm)
                lo, hi = (mid, hi) if np.sign(mm[0]) == np.sign(m[0, 0]) else (lo, mid)
            pts = np.array(brackets[-20:])
            modes = np.full(len(pts), mode)
            st, _ = check_against_numpy(lib, "parallel_jacobian", [pts, modes],
                                        "parallel_jacobian.near_singular")
            st_fk, _ = check_against_numpy(lib, "parallel_fk", [pts, modes],
                                           "parallel_fk.near_singular")
            assert (st == 0).all() and (st_fk == 0).all(), (st, st_fk)
            upper, _ = kin.parallel_fk(pts[-1], 1)
            lower, _ = kin.parallel_fk(pts[-1], -1)
            assert abs(upper[2] - lower[2]) < 1e-9 < np.linalg.norm(upper - lower) - 0.1
            found += 1
            if found in (2, 4):
                break
    assert found == 4


def test_parallel_direct_singularity(libm_lib):
    """Bisect (on the status) from reachable phi towards unreachable phi, in each mode, down to
    the workspace's boundary, where the two assembly modes meet (the line of the sphere
    differences touches the spheres, det(dGamma/dp) = 0): there both report H8_E_SINGULAR,
    and near it (the last brackets) the same statuses and results (compared with libm's
    sin/cos in the C, as J grows as 1 / det there)."""
    lib = libm_lib
    rng = _rng("pboundary")
    singular = lib.status["H8_E_SINGULAR"]
    for mode in (1, -1):
        found = 0
        for _ in range(300):
            a, b = joint_samples(rng, 2)[:, :3]
            _, sa = kin.parallel_fk(a, mode)
            _, sb = kin.parallel_fk(b, mode)
            if sa != 0 or sb != kin.UNREACHABLE:
                continue
            lo, hi, brackets, statuses = a, b, [], []
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                _, sm = kin.parallel_fk(mid, mode)
                brackets.append(mid)
                statuses.append(sm)
                if sm == kin.SINGULAR:
                    break
                lo, hi = (mid, hi) if sm == 0 else (lo, mid)
            pts = np.array(brackets[-20:])
            modes = np.full(len(pts), mode)
            check_against_numpy(lib, "parallel_jacobian", [pts, modes],
                                "parallel_jacobian.near_singular")
            st, _ = check_against_numpy(lib, "parallel_fk", [pts, modes],
                                        "parallel_fk.near_singular")
            if st[-1] != singular:        # the path crossed an inverse singularity or the like
                continue
            # towards it the two modes meet and the direct measure vanishes
            solved = pts[st == 0]
            _, measures, _ = kin.parallel_jacobian(solved, mode)
            upper, _ = kin.parallel_fk(solved, 1)
            lower, _ = kin.parallel_fk(solved, -1)
            assert np.abs(measures[:, 0]).min() < 1e-3
            assert np.linalg.norm(upper - lower, axis=-1).min() < 1e-3     # m; a + b = 2.04 m
            found += 1
            if found == 2:
                break
        assert found == 2, mode


def test_fk_hybrid(lib):
    rng = _rng("fk")
    q = joint_samples(rng, N)
    for mode in (1, -1):
        status, _ = check_against_numpy(lib, "fk", [q[:, :3], q[:, 3:], np.full(N, mode)],
                                        f"fk.mode{mode:+d}")
        assert 0 in set(np.unique(status))


# --------------------------------------------------------------------------- 6-D task

def _rotate_about_x(T, alpha):
    c, s = np.cos(alpha), np.sin(alpha)
    R = np.zeros(alpha.shape + (4, 4))
    R[..., 0, 0] = R[..., 3, 3] = 1.0
    R[..., 1, 1], R[..., 1, 2], R[..., 2, 1], R[..., 2, 2] = c, -s, s, c
    return T @ R


def _check_serial_ik6(lib, T, tol, label):
    """C h8_serial_ik6_masked against NumPy serial_ik6 (every output, the distance also where
    both fail NOT_5DOF); C h8_serial_ik6_ex (the valid rows compacted in position-branch order,
    branch indices, distance) against the same."""
    n = len(T)
    masked, _ = check_against_numpy(lib, "serial_ik6_masked", [T.reshape(n, 16), np.full(n, tol)],
                                    label + ".masked")
    status, out = lib.serial_ik6_ex(T.reshape(n, 16), np.full(n, tol))
    np.testing.assert_array_equal(status, masked)
    theta_n, valid, branch_n, distance_n, status_n = kin.serial_ik6(T, tol)
    not5 = lib.status["H8_E_NOT_5DOF"]
    for i in range(n):
        if status_n[i] != 0:
            assert status[i] == status_n[i], (label, i, status[i], status_n[i])
            if status[i] == not5:
                assert not valid[i].any()
                compare(f"{label}.distance", out["distance"][i], distance_n[i], angle=True)
            continue
        rows = theta_n[i][valid[i]]
        branches = branch_n[i][valid[i]]
        assert status[i] == len(rows), (label, i, status[i], branches)
        np.testing.assert_array_equal(out["branch"][i][:len(rows)], branches)
        compare(f"{label}.theta", out["theta"][i][:len(rows)], rows, angle=True)
        assert out["distance"][i] == 0.0
        assert np.all(np.isnan(out["theta"][i][len(rows):]))    # rows beyond n untouched
        assert np.all(out["branch"][i][len(rows):] == cbuild.INT_FILL)
    # h8_serial_ik6 (default tolerance) gives the same rows
    if tol == kin.IK6_TOL:
        s2, o2 = lib.serial_ik6(T.reshape(n, 16))
        np.testing.assert_array_equal(s2, status)
        np.testing.assert_array_equal(np.isnan(o2["theta"]), np.isnan(out["theta"]))
        compare(f"{label}.serial_ik6", o2["theta"][status > 0], out["theta"][status > 0],
                angle=True, tol=0.0)
    return status, out


def test_serial_ik6_reachable(lib):
    _, _, T = arm_tasks(_rng("ik6"), N)
    status, _ = _check_serial_ik6(lib, T, kin.IK6_TOL, "serial_ik6.reachable")
    assert np.all(status >= 1), np.unique(status)


def test_serial_ik6_not_5dof(lib):
    """Poses rotated about the tool axis away from the arm's: H8_E_NOT_5DOF and the distance
    (the rotation angle, modulo the other branches); small rotations within a looser tol."""
    rng = _rng("ik6n")
    _, _, T = arm_tasks(rng, N)
    alpha = rng.uniform(1e-3, np.pi, N) * np.where(rng.random(N) < 0.5, -1, 1)
    status, _ = _check_serial_ik6(lib, _rotate_about_x(T, alpha), kin.IK6_TOL,
                                  "serial_ik6.rotated")
    assert np.mean(status == lib.status["H8_E_NOT_5DOF"]) > 0.9
    small = _rotate_about_x(T, rng.uniform(-1e-5, 1e-5, N))
    status, _ = _check_serial_ik6(lib, small, 1e-4, "serial_ik6.tol")
    assert np.all(status >= 1)
    _check_serial_ik6(lib, small, 1e-7, "serial_ik6.tight")


def test_serial_ik6_unreachable_and_singular(lib):
    rng = _rng("ik6u")
    _, _, T = arm_tasks(rng, 100)
    far = T.copy()
    far[:, :3, 3] *= 2.0 / np.linalg.norm(far[:, :3, 3], axis=1, keepdims=True)
    status, _ = _check_serial_ik6(lib, far, kin.IK6_TOL, "serial_ik6.unreachable")
    assert np.all(status == lib.status["H8_E_UNREACHABLE"])
    q = joint_samples(rng, 100)[:, 3:]
    q[:50, 4] = np.pi / 2
    q[50:, 2] = -np.pi / 2
    _check_serial_ik6(lib, kin.serial_fk(q), kin.IK6_TOL, "serial_ik6.singular")


@pytest.mark.parametrize("name", ["serial_ik6_ex", "serial_ik6", "ik6", "tol"])
def test_serial_ik6_nonfinite_z_column(lib, name):
    if name == "tol":
        T = arm_tasks(_rng("znan"), 1)[2].reshape(16)
        status, _ = lib.serial_ik6_ex(T, np.nan)
        assert _numpy_status(status) == _numpy_status_of_compacting("serial_ik6_ex", [T, np.nan])
        return
    if name == "ik6":
        T = _hybrid_tasks(_rng("znan"), 4)[1][0].reshape(16).copy()
    else:
        T = arm_tasks(_rng("znan"), 1)[2].reshape(16).copy()
    T[2] = np.nan
    args = {"serial_ik6_ex": [T, 1e-9], "serial_ik6": [T],
            "ik6": [_hybrid_tasks(_rng("znan"), 4)[0][0], T]}[name]
    status, _ = getattr(lib, name)(*args)
    assert _numpy_status(status) == _numpy_status_of_compacting(name, args)


# --------------------------------------------------------------------------- hybrid IK

def _hybrid_tasks(rng, n):
    q = joint_samples(rng, n)
    p, T, status = kin.fk(q[:, :3], q[:, 3:], 1)
    keep = status == 0
    return p[keep], T[keep]


def test_ik5(lib):
    rng = _rng("hik5")
    p, T = _hybrid_tasks(rng, N)
    n = len(p)
    # a few unreachable platform positions and tool points
    p_bad = p.copy()
    p_bad[: n // 10, 2] += 3.0
    point = T[:, :3, 3].copy()
    point[n // 10: n // 5] += 3.0
    status, out = lib.ik5(p_bad, point, T[:, :3, 0])
    phi_n, theta_n, status_n = kin.ik5(p_bad, point, T[:, :3, 0])
    np.testing.assert_array_equal(_numpy_status(status), status_n)
    ok = status >= 0
    assert np.all(status[ok] == 8) and ok.sum() > n // 2
    assert set(np.unique(status[~ok])) == {lib.status["H8_E_UNREACHABLE"]}
    compare("ik5.phi", out["phi"][ok], phi_n[ok], angle=True)
    compare("ik5.theta", out["theta"][ok], theta_n[ok], angle=True)
    assert np.all(np.isnan(out["phi"][~ok])) and np.all(np.isnan(out["theta"][~ok]))


def test_ik6(lib):
    rng = _rng("hik6")
    p, T = _hybrid_tasks(rng, N)
    n = len(p)
    T = T.copy()
    T[: n // 10] = _rotate_about_x(T[: n // 10], np.full(n // 10, 0.3))   # not 5-DOF
    p_bad = p.copy()
    p_bad[n // 10: n // 5, 2] += 3.0                                      # unreachable
    masked, _ = check_against_numpy(lib, "ik6_masked", [p_bad, T.reshape(n, 16), np.full(n, 1e-9)])
    status, out = lib.ik6(p_bad, T.reshape(n, 16))
    np.testing.assert_array_equal(status, masked)
    phi_n, theta_n, valid, branch_n, _, status_n = kin.ik6(p_bad, T)
    for i in range(n):
        if status_n[i] != 0:
            assert status[i] == status_n[i]
            continue
        rows = theta_n[i][valid[i]]
        assert status[i] == len(rows)
        compare("ik6.phi", out["phi"][i], phi_n[i], angle=True)
        compare("ik6.theta", out["theta"][i][:len(rows)], rows, angle=True)
    assert np.sum(status == lib.status["H8_E_NOT_5DOF"]) >= n // 10
    assert np.sum(status == lib.status["H8_E_UNREACHABLE"]) >= n // 10
    assert np.sum(status > 0) > n // 2


NULLABLE = [(name, p.name) for name, fn in sorted(HEADER_FUNCTIONS.items())
            for p in fn.params if p.nullable]


@pytest.mark.parametrize("name,param", NULLABLE)
def test_null_pointers(lib, name, param):
    """Pointers the header documents as optional: NULL for an output skips it and changes no
    other output; NULL for an input means zeros ("none")."""
    fn = HEADER_FUNCTIONS[name]
    prm = next(p for p in fn.params if p.name == param)
    inputs = valid_inputs(name, _rng("null" + name + param), 50)
    status, full = getattr(lib, name)(*inputs)
    assert np.any(status >= 0)
    if prm.kind == "out":
        s2, part = getattr(lib, name)(*inputs, **{param: None})
        assert part[param] is None
    else:
        k = [p.name for p in fn.inputs].index(param)
        s2, part = getattr(lib, name)(*[None if j == k else v for j, v in enumerate(inputs)])
        zeros = [np.zeros_like(v) if j == k else v for j, v in enumerate(inputs)]
        status, full = getattr(lib, name)(*zeros)
    np.testing.assert_array_equal(s2, status)
    for key, value in part.items():
        if value is not None:
            np.testing.assert_array_equal(value, full[key], err_msg=f"{name}.{key}")


def test_every_header_function_is_covered():
    """Every prototype of the header is exercised here (generic or compacting tests)."""
    names = set(HEADER_FUNCTIONS)
    assert names == set(GENERATED) | (COMPACTING & names) | set(CONSTANTS)
    assert COMPACTING <= names, f"conveniences missing from the header: {COMPACTING - names}"
