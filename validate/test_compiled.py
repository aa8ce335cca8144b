"""The compiled batch path (``from hybrid8 import compiled``) against the generated NumPy and
against the scalar C library.

- every public function of ``hybrid8.generated.kinematics`` / ``.dynamics`` (found from the
  modules, so functions added later are covered): random states across the joint ranges plus
  boundary and singular states (joint limits, theta3 / theta5 = +-90 deg, a tool point on the
  joint-1 axis, unreachable targets, zero axes, NaN / Inf inputs, bad modes): the same return
  structure, shapes and dtypes, statuses equal, NaN rows equal, values within
  ``REL_TOL * max(1, |NumPy value|)`` -- the agreement of the generated C with the generated
  NumPy that the project states (README, Validation; validate/test_c_numpy.py), since the
  compiled path *is* that C: the C's own sin/cos kernel is not bitwise libm's, and near the
  parallel robot's singular configurations (torques of 1e6-1e7 N m) its round-off is amplified
  (measured: bitwise equal on most outputs; 6.5e-13 relative on parallel_id there; the
  largest difference in ulp of max(1, |value|) is printed per function);
- every batch entry point against the scalar C function of the same library source
  (validate/cbuild.py, a Python loop over single calls): bitwise equal, statuses equal -- the
  property of the batch path itself;
- batch shapes and broadcasting, keyword arguments, a single state, an empty batch, strided,
  reversed, Fortran-ordered and broadcast inputs read in place, wrong dtypes converted;
- a second robot file (other lengths, masses and C prefix) through ``compiled.load``;
- the cache: a second process reuses the build without deriving or compiling (and without
  importing SymPy), a changed flag gives another cache entry, and no compiler gives a one-line
  error.

The builds go to the tests' own cache folder (``HYBRID8_CACHE`` = ``<tmp>/hybrid8-test-compiled-
<uid>``): a tree whose C, derivations or batch generator changed is built afresh, an unchanged
one is reused.
"""
from __future__ import annotations

import inspect
import json
import os
import re
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import numpy as np
import pytest

try:  # works with or without validate/__init__.py
    from validate import cbuild
except ImportError:  # pragma: no cover
    import cbuild

from conftest import environment_variable  # noqa: E402

from hybrid8.generated import dynamics as numpy_dynamics
from hybrid8.generated import kinematics as numpy_kinematics
from hybrid8.robot import default_robot_text, load_robot

if cbuild.missing(cbuild.default_cc()):
    pytest.skip(f"no C compiler ({cbuild.default_cc()!r} not on PATH)", allow_module_level=True)

#: Largest allowed difference to NumPy, relative to max(1, |NumPy value|) (the C's stated
#: agreement with the NumPy, see the module docstring).
REL_TOL = 1e-10
N = 400
ROBOT = load_robot()
LIMITS = np.radians(np.array(ROBOT.joint_limits_deg))        # (8, 2): phi1..3, theta1..5
NUMPY = {"kinematics": numpy_kinematics, "dynamics": numpy_dynamics}
MEASURED: dict[str, float] = {}


@pytest.fixture(scope="module")
def cache():
    """The build cache of these tests: ``<tmp>/hybrid8-test-compiled-<uid>`` (entries are keyed
    by the hash of their sources, so a change of the C, the derivations or the batch generator
    builds afresh; an unchanged tree reuses the build)."""
    uid = os.getuid() if hasattr(os, "getuid") else 0
    folder = Path(tempfile.gettempdir()) / f"hybrid8-test-compiled-{uid}"
    folder.mkdir(exist_ok=True)
    with environment_variable("HYBRID8_CACHE", str(folder)):
        yield folder


@pytest.fixture(scope="module")
def compiled(cache):
    from hybrid8 import compiled as module
    return module


@pytest.fixture(scope="module")
def default(compiled):
    return compiled.load()


def _rng(name: str) -> np.random.Generator:
    return np.random.default_rng(list(name.encode()))


# --------------------------------------------------------------------------- input samplers

def _boundary_joints() -> np.ndarray:
    """(k, 8) joints at the limits and at arm singularities (theta3, theta5 = +-90 deg,
    theta2 putting the wrist on the joint-1 axis region)."""
    rows = [LIMITS[:, 0], LIMITS[:, 1], LIMITS.mean(axis=1)]
    for index, value in ((5, np.pi / 2), (5, -np.pi / 2), (7, np.pi / 2), (7, -np.pi / 2),
                         (4, np.pi / 2), (3, 0.0)):
        row = LIMITS.mean(axis=1).copy()
        row[index] = value
        rows.append(row)
    return np.array(rows)


def joints(rng, n):
    """(n, 8) q = (phi1..3, theta1..5): uniform within the limits, boundary rows first."""
    q = rng.uniform(LIMITS[:, 0], LIMITS[:, 1], size=(n, 8))
    boundary = _boundary_joints()
    q[:min(n, len(boundary))] = boundary[:n]
    return q


def _spoil(rng, array, fraction=0.03):
    """A copy with NaN or +-Inf in a random element of a few rows."""
    array = np.array(array, dtype=float)
    flat = array.reshape(len(array), -1)
    rows = np.flatnonzero(rng.random(len(array)) < fraction)
    for row in rows:
        flat[row, rng.integers(flat.shape[1])] = rng.choice([np.nan, np.inf, -np.inf])
    return array


def arguments(module: str, name: str, rng, n, parameters=None, sizes=None):
    """Arguments of NumPy function ``name`` by parameter name: joints within limits, reachable
    tasks (with unreachable, singular and degenerate rows), rates N(0, 1), a few NaN/Inf rows,
    modes +-1 with a few invalid ones; returns (args, kwargs). ``parameters``: the
    :class:`inspect.Parameter` list (default: the NumPy function's); ``sizes``: input name ->
    flat size where the function takes a flat array (a pose as (..., 16))."""
    sizes = dict(sizes or {})
    if not sizes and hasattr(NUMPY[module], name):      # the documented "name: (..., size)"
        doc = getattr(NUMPY[module], name).__doc__ or ""
        sizes = {m.group(1): int(m.group(2))
                 for m in re.finditer(r"^\s*(\w+): \(\.\.\., (\d+)\)", doc, re.M)}
    if parameters is None:
        parameters = inspect.signature(getattr(NUMPY[module], name)).parameters.values()
    q = joints(rng, n)
    p, T, status = numpy_kinematics.fk(q[:, :3], q[:, 3:])
    p = np.where(status[:, None] == 0, p, [0.0, 0.0, 1.0])
    T = np.where(status[:, None, None] == 0, T, np.eye(4))
    arm = numpy_kinematics.serial_fk(q[:, 3:])
    point, axis = arm[:, :3, 3].copy(), arm[:, :3, 0].copy()
    far = rng.random(n) < 0.15
    point[far] = rng.uniform(-1.5, 1.5, (far.sum(), 3))              # mostly unreachable
    point[-3] = [0.0, 0.0, 0.3]                                       # on the joint-1 axis
    axis[-2] = 0.0                                                    # zero axis
    tool_pose = arm.copy()
    tool_pose[:, :3, 3] = point
    hybrid = name in ("ik5", "ik6")
    known = {"theta": q[:, 3:], "phi": q[:, :3], "q": q, "p": p,
             "point": T[:, :3, 3] if hybrid else point, "axis": T[:, :3, 0] if hybrid else axis,
             "T": T if hybrid else tool_pose, "base_pos": p}
    rate_sizes = {"dtheta": 5, "ddtheta": 5, "dphi": 3, "ddphi": 3, "dq": 8, "ddq": 8,
             "base_acc": 3, "base_vel": 3, "f_platform": 3, "f_tool": 6}
    args, kwargs = [], {}
    for parameter in parameters:
        if parameter.name == "mode":
            mode = rng.choice([1, -1], n)
            mode[rng.random(n) < 0.05] = rng.choice([0, 2, -3])
            kwargs["mode"] = mode
        elif parameter.default is not inspect.Parameter.empty and parameter.default is not None:
            continue                                                  # tolerances
        elif parameter.name in known:
            value = known[parameter.name]
            if sizes.get(parameter.name) == value[0].size and value.ndim > 2:
                value = value.reshape(n, -1)
            args.append(_spoil(rng, value))
        elif parameter.name in rate_sizes or parameter.name in sizes:     # rates, torques
            size = rate_sizes.get(parameter.name) or sizes[parameter.name]
            value = _spoil(rng, rng.standard_normal((n, size)))
            if parameter.default is None:
                kwargs[parameter.name] = value
            else:
                args.append(value)
        else:
            raise AssertionError(f"{module}.{name}: no sampler for parameter {parameter.name!r}")
    return args, kwargs


# --------------------------------------------------------------------------- comparison

def _tuple(result):
    return result if isinstance(result, tuple) else (result,)


def assert_same(label, got, want, tol=REL_TOL):
    """Same structure, shapes and dtypes; NaN where NumPy has NaN; values within
    ``tol * max(1, |want|)``; integer and boolean results equal. Records the largest difference
    in units in the last place of max(1, |want|)."""
    got, want = _tuple(got), _tuple(want)
    assert len(got) == len(want), f"{label}: {len(got)} results, NumPy gives {len(want)}"
    worst = relative = 0.0
    for k, (g, w) in enumerate(zip(got, want)):
        g, w = np.asarray(g), np.asarray(w)
        assert g.shape == w.shape, f"{label}[{k}]: shape {g.shape}, NumPy {w.shape}"
        assert g.dtype == w.dtype, f"{label}[{k}]: dtype {g.dtype}, NumPy {w.dtype}"
        if w.dtype.kind != "f":
            np.testing.assert_array_equal(g, w, err_msg=f"{label}[{k}]")
            continue
        np.testing.assert_array_equal(np.isnan(g), np.isnan(w), err_msg=f"{label}[{k}]: NaN rows")
        finite = ~np.isnan(w)
        np.testing.assert_array_equal(np.isinf(g[finite]), np.isinf(w[finite]))
        ok = np.isfinite(w)
        if ok.any():
            scale = np.maximum(np.abs(w[ok]), 1.0)
            error = np.abs(g[ok] - w[ok])
            worst = max(worst, float((error / np.spacing(scale)).max()))
            relative = max(relative, float((error / scale).max()))
    MEASURED[label] = relative
    print(f"{label}: largest difference {relative:.3g} of max(1, |NumPy|) = {worst:g} ulp")
    assert relative <= tol, f"{label}: differs from NumPy by {relative:.3g} (> {tol:g})"
    return relative


def input_sizes(library, name):
    """Input name -> flat size of the batch entry point ``name`` of ``library`` (empty for the
    compositions)."""
    signatures = json.loads((library.folder / "signatures.json").read_text())
    entry = next((e for e in signatures["functions"] if e["name"] == name), None)
    return {} if entry is None else {array: size for array, size, *_ in entry["inputs"]}


def public_functions():
    """(module, name) of the public functions (the constants' names tuples excluded; the
    constants' functions, without inputs, are compared like the others)."""
    return [(module, name) for module, numpy_module in NUMPY.items()
            for name in numpy_module.__all__ if callable(getattr(numpy_module, name))]


# --------------------------------------------------------------------------- against NumPy

@pytest.mark.parametrize("module,name", public_functions())
def test_matches_numpy(default, module, name):
    """Random and boundary states: results, statuses and NaN rows as the NumPy module's."""
    args, kwargs = arguments(module, name, _rng(name), N, sizes=input_sizes(default, name))
    want = getattr(NUMPY[module], name)(*args, **kwargs)
    got = getattr(getattr(default, module), name)(*args, **kwargs)
    assert_same(f"{module}.{name}", got, want)
    status = np.asarray(_tuple(want)[-1])
    if status.dtype == np.int8:
        print(f"{name}: statuses {dict(zip(*np.unique(status, return_counts=True)))}")


def test_every_function_is_there(default, compiled):
    """The compiled modules have exactly the NumPy modules' public names, with the same
    signatures; the programs' functions are batch entry points (not the NumPy code)."""
    signatures = json.loads((default.folder / "signatures.json").read_text())
    entry_names = {entry["name"] for entry in signatures["functions"]}
    for entry in signatures["functions"]:
        assert entry["name"] in NUMPY[entry["module"]].__all__, (
            f"{entry['name']}: a program without a NumPy function of that name (generated/ stale?)")
    for module, numpy_module in NUMPY.items():
        compiled_module = getattr(default, module)
        assert compiled_module.__all__ == numpy_module.__all__
        for name in numpy_module.__all__:
            if not callable(getattr(numpy_module, name)):        # a constant's names
                assert getattr(compiled_module, name) == getattr(numpy_module, name), name
                continue
            assert (inspect.signature(getattr(compiled_module, name))
                    == inspect.signature(getattr(numpy_module, name))), name
            function = getattr(compiled_module, name)
            if name in entry_names:
                assert function is not getattr(numpy_module, name)
            else:
                # a composition: the NumPy code, calling the compiled functions
                called = set(function.__code__.co_names) & entry_names
                for callee in called:
                    assert function.__globals__[callee] is getattr(compiled_module, callee), (name, callee)
    assert {"serial_fk", "serial_rnea", "parallel_fk"} <= entry_names
    from hybrid8.generator.batch import ABI_VERSION
    assert signatures["abi"] == ABI_VERSION == compiled.ABI_VERSION


# --------------------------------------------------------------------------- against scalar C

def test_matches_scalar_c(default):
    """Each batch entry point equals its scalar C function called state by state (same
    source, built separately by validate/cbuild.py): bitwise, statuses included."""
    library = cbuild.load("double")
    signatures = json.loads((default.folder / "signatures.json").read_text())
    for entry in signatures["functions"]:
        module, name = entry["module"], entry["name"]
        if not hasattr(library, entry["c_name"]):
            pytest.fail(f"{entry['c_name']}: not in the scalar C library")
        parameters = [inspect.Parameter(array_name, inspect.Parameter.POSITIONAL_OR_KEYWORD,
                                        default=None if optional else inspect.Parameter.empty)
                      for array_name, _, optional, _ in entry["inputs"]]
        parameters += [inspect.Parameter(int_name, inspect.Parameter.POSITIONAL_OR_KEYWORD, default=1)
                       for int_name in entry["int_inputs"]]
        args, kwargs = arguments(module, name, _rng("c" + name), 60, parameters,
                                 {array: size for array, size, *_ in entry["inputs"]})
        values = dict(zip([p.name for p in parameters if p.default is inspect.Parameter.empty],
                          args)) | kwargs
        function = getattr(getattr(default, module), name, None)
        if function is None:       # not a public name of the NumPy module (see the test below)
            function = getattr(default, module).compiled[name]
        compiled_result = _tuple(function(**values))
        values |= {scalar: default for scalar, default in entry["scalars"]}    # (tolerances)
        c_inputs = [values.get(input_name) for input_name in entry["order"]]
        c_inputs += [values.get(int_name, 1) for int_name in entry["int_inputs"]]
        c_status, outputs = getattr(library, entry["c_name"])(*c_inputs)
        expected_status = np.where(c_status >= 0, 0, c_status)
        if entry["status"]:
            np.testing.assert_array_equal(compiled_result[-1], expected_status, err_msg=name)
        for (output, shape, dtype, early), value in zip(entry["outputs"], compiled_result):
            scalar = np.asarray(outputs[output]).reshape(value.shape).astype(value.dtype)
            # an early output is written also where the function fails after it (NOT_5DOF)
            ok = (expected_status == 0) | (early & (expected_status == library.status["H8_E_NOT_5DOF"]))
            np.testing.assert_array_equal(value[ok], scalar[ok], err_msg=f"{name}.{output}")
            fill = {"real": np.nan, "int": -1, "bool": False}[dtype]
            assert (np.isnan(value[~ok]).all() if dtype == "real" else (value[~ok] == fill).all()), \
                f"{name}.{output}: failed states not {fill}"


# --------------------------------------------------------------------------- shapes, views

def test_shapes_and_broadcasting(default):
    kin, dyn = default.kinematics, default.dynamics
    rng = _rng("shapes")
    theta = joints(rng, 24)[:, 3:]
    # one state, no batch axes: shapes and the 0-d status as NumPy
    assert_same("one state fk", kin.fk(theta[0, :3], theta[0]), numpy_kinematics.fk(theta[0, :3], theta[0]))
    assert_same("one state rnea", dyn.serial_rnea(theta[0], theta[1], theta[2], [0, 0, 1.0]),
                numpy_dynamics.serial_rnea(theta[0], theta[1], theta[2], [0, 0, 1.0]))
    # several batch axes, broadcast against each other, a broadcast single row
    a, b, c = theta[:6].reshape(2, 3, 5), theta[6:8].reshape(2, 1, 5), theta[9]
    assert_same("rnea broadcast", dyn.serial_rnea(a, b, c, [0.0, 0.0, 2.0], f_tool=theta[10, :1].repeat(6)),
                numpy_dynamics.serial_rnea(a, b, c, [0.0, 0.0, 2.0], f_tool=theta[10, :1].repeat(6)))
    T = kin.serial_fk(a)
    assert T.shape == (2, 3, 4, 4)
    # the mode broadcasts over the batch; keywords in any order
    phi = joints(rng, 6)[:, :3].reshape(2, 3, 3)
    mode = np.array([1, -1, 0])
    assert_same("parallel_fk mode", kin.parallel_fk(mode=mode, phi=phi), numpy_kinematics.parallel_fk(phi, mode))
    # an empty batch
    assert_same("empty", kin.serial_ik5(np.empty((0, 3)), np.empty((0, 3))),
                numpy_kinematics.serial_ik5(np.empty((0, 3)), np.empty((0, 3))))
    assert kin.serial_fk(np.empty((0, 2, 5))).shape == (0, 2, 4, 4)
    # bad arguments: the NumPy module's exception and message
    bad_calls = {
        "short last axis": lambda m: m.serial_fk(np.zeros(4)),
        "scalar": lambda m: m.serial_fk(1.0),
        "str": lambda m: m.serial_fk(["a"] * 5),
        "bool": lambda m: m.serial_fk(np.ones(5, dtype=bool)),
        "complex": lambda m: m.serial_fk(np.ones(5) * 1j),
        "masked": lambda m: m.serial_fk(np.ma.masked_array(np.ones(5))),
        "ragged": lambda m: m.serial_fk([[1.0] * 5, [1.0] * 4]),
        "no broadcast": lambda m: m.serial_rnea(np.zeros((2, 5)), np.zeros((3, 5)), np.zeros(5), np.zeros(3)),
        "mode shape": lambda m: m.parallel_fk(np.zeros((2, 3)), np.array([1, 1, 1])),
        "mode dtype": lambda m: m.parallel_fk(np.zeros(3), "up"),
        "missing": lambda m: m.serial_fk(),
        "unknown keyword": lambda m: m.serial_fk(theta, theta_dot=1),
        "twice": lambda m: m.serial_fk(theta, theta=theta),
        "too many": lambda m: m.serial_fk(theta, theta),
    }
    for label, call in bad_calls.items():
        module = numpy_dynamics if "rnea" in inspect.getsource(call) else numpy_kinematics
        with pytest.raises(Exception) as numpy_error:
            call(module)
        with pytest.raises(Exception) as compiled_error:
            call(dyn if module is numpy_dynamics else kin)
        assert type(compiled_error.value) is type(numpy_error.value), label
        assert str(compiled_error.value) == str(numpy_error.value), label


def test_views_and_dtypes(default, compiled):
    """Strided, reversed, Fortran-ordered and broadcast inputs are read in place (no copy)
    and give the NumPy results; other dtypes are converted."""
    kin, dyn = default.kinematics, default.dynamics
    rng = _rng("views")
    wide = joints(rng, 300)                                    # (300, 8)
    theta = wide[:, 3:]                                        # rows 64 bytes apart
    cases = {"row-strided": theta, "reversed": theta[::-1], "every other": theta[::2],
             "Fortran": np.asfortranarray(theta), "columns reversed": theta[:, ::-1],
             "broadcast": np.broadcast_to(theta[0], (50, 5))}
    for label, array in cases.items():
        rows = compiled._rows(np.asarray(array), array.shape[:-1], len(array), 5)
        assert np.shares_memory(rows, array), f"{label}: copied"
        assert_same(f"fk {label}", kin.serial_fk(array), numpy_kinematics.serial_fk(array))
    for label, array in {"float32": theta.astype(np.float32), "int": np.rint(theta).astype(int),
                         "list": theta[:3].tolist()}.items():
        assert_same(f"fk {label}", kin.serial_fk(array), numpy_kinematics.serial_fk(array))
    assert_same("rnea strided", dyn.serial_rnea(np.asfortranarray(theta), wide[::-1, :5],
                                                wide[:, 2:7] * 0.5, wide[:, :3]),
                numpy_dynamics.serial_rnea(np.asfortranarray(theta), wide[::-1, :5],
                                           wide[:, 2:7] * 0.5, wide[:, :3]))


def test_threads(default, monkeypatch):
    """HYBRID8_THREADS=3 splits a batch into chunks on three threads: the same results bitwise
    as HYBRID8_THREADS=1 (strided, broadcast and mode-array inputs included)."""
    kin, dyn = default.kinematics, default.dynamics
    rng = _rng("threads")
    n = 50_001
    q = joints(rng, n)
    mode = rng.choice([1, -1, 0], n)
    calls = {"serial_fk": lambda: kin.serial_fk(q[:, 3:]),
             "parallel_fk": lambda: kin.parallel_fk(q[:, :3], mode),
             "serial_rnea": lambda: dyn.serial_rnea(q[:, 3:], q[::-1, 3:], np.ones(5), [0.0, 0.0, 1.0],
                                                    f_tool=q[:, :6])}
    monkeypatch.setenv("HYBRID8_THREADS", "1")
    single = {name: _tuple(call()) for name, call in calls.items()}
    monkeypatch.setenv("HYBRID8_THREADS", "3")
    for name, call in calls.items():
        for got, want in zip(_tuple(call()), single[name]):
            np.testing.assert_array_equal(got, want, err_msg=name)


def test_thread_count_follows_affinity_and_environment(monkeypatch):
    """Unset (or not a positive integer): the cores the process may run on; set: its value."""
    from hybrid8 import compiled
    cores = len(os.sched_getaffinity(0))
    monkeypatch.delenv("HYBRID8_THREADS", raising=False)
    assert compiled.threads() == cores
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3, 4})
    assert compiled.threads() == 5
    for text, want in (("2", 2), ("0", 5), ("many", 5), ("", 5)):
        monkeypatch.setenv("HYBRID8_THREADS", text)
        assert compiled.threads() == want, text


# --------------------------------------------------------------------------- another robot

#: The C symbol prefix of the second robot: not the default, so that the batch source, the
#: symbols and the wrappers are checked to follow the robot file's prefix.
PREFIX = "second_"
SECOND_ROBOT = {'L1 = 0.310': 'L1 = 0.330', 'a = 1.0 ': 'a = 0.9 ', 'mass = 1.6': 'mass = 1.9',
                'm_p = 3.0': 'm_p = 3.5', 'prefix = "h8_"': f'prefix = "{PREFIX}"',
                'name = "paper"': 'name = "second"'}


def test_second_robot_file(compiled, tmp_path):
    """A robot file with other lengths, masses and C prefix: built on request by load(), its
    compiled functions equal its NumPy functions and differ from the embedded robot's."""
    text = default_robot_text()
    for old, new in SECOND_ROBOT.items():
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / "second.toml"
    path.write_text(text)
    second = compiled.load(path)
    assert second.robot.name == "second" and second.robot.prefix == PREFIX
    assert compiled.load(str(path)) is second                  # cached in the process
    signatures = json.loads((second.folder / "signatures.json").read_text())
    assert all(entry["symbol"].startswith(f"{PREFIX}batch_") for entry in signatures["functions"])
    for module in ("kinematics", "dynamics"):
        numpy_module = getattr(second, module).numpy_module
        assert numpy_module.__all__ == NUMPY[module].__all__
        for name in numpy_module.__all__:
            if not callable(getattr(numpy_module, name)):         # a constant's names
                continue
            args, kwargs = arguments(module, name, _rng("second" + name), 120,
                                     sizes=input_sizes(second, name))
            assert_same(f"second {module}.{name}", getattr(getattr(second, module), name)(*args, **kwargs),
                        getattr(numpy_module, name)(*args, **kwargs))
    theta = np.zeros(5)
    tool = second.kinematics.serial_fk(theta)
    assert not np.allclose(tool, numpy_kinematics.serial_fk(theta))   # L1 changed
    theta, zero = np.radians([45, 50, 160, 60, 35]), np.zeros(5)       # static: gravity torques
    assert not np.allclose(second.dynamics.serial_rnea(theta, zero, zero, np.zeros(3))[0],
                           numpy_dynamics.serial_rnea(theta, zero, zero, np.zeros(3))[0])   # a mass


# --------------------------------------------------------------------------- the cache

def _run(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=120, env={**os.environ, **env})


def test_cache_reuse(default, compiled, cache):
    """A second process finds the build: no derivation, no compile, no SymPy import; the same
    library folder. Importing hybrid8 imports neither the compiled path nor SymPy."""
    entries = sorted(p.name for p in cache.iterdir())
    done = _run("""
        import sys
        import hybrid8
        assert "hybrid8.app.compiled" not in sys.modules and "sympy" not in sys.modules
        from hybrid8 import compiled
        T = compiled.kinematics.serial_fk([0.1, 0.2, 0.3, 0.4, 0.5])
        assert T.shape == (4, 4)
        print(compiled.load().folder)
        print("sympy" in sys.modules)
    """, HYBRID8_CACHE=str(cache))
    assert done.returncode == 0, done.stderr
    folder, sympy_loaded = done.stdout.split()
    assert folder == str(default.folder)
    assert sympy_loaded == "False"
    assert "building" not in done.stderr and "compiled in" not in done.stderr, done.stderr
    assert default.folder.name in entries
    assert not set(entries) - {p.name for p in cache.iterdir()}
    assert compiled.load() is default
    # the key follows the flags and the sources
    key = compiled._key(b"header", b"source")
    os.environ["HYBRID8_CFLAGS"] = "-O1"
    try:
        assert compiled._key(b"header", b"source") != key
    finally:
        del os.environ["HYBRID8_CFLAGS"]
    assert compiled._key(b"header", b"source") == key
    assert compiled._key(b"header", b"other source") != key


def test_no_compiler(tmp_path):
    """Without a C compiler: a one-line CompilerError naming the fallback."""
    done = _run("""
        from hybrid8 import compiled
        try:
            compiled.kinematics
        except compiled.CompilerError as error:
            print(error)
        else:
            raise SystemExit("no error")
    """, HYBRID8_CACHE=str(tmp_path), CC="no-such-compiler-h8")
    assert done.returncode == 0, done.stderr
    message = done.stdout.strip()
    assert len(message.splitlines()) == 1
    assert "no C compiler" in message and "hybrid8.generated.kinematics" in message
    assert not any(tmp_path.iterdir())


def test_prebuild_command(default, cache, tmp_path):
    """``python3 -m hybrid8.app.compiled [ROBOT_FILE]`` prints the cache folder (here: the
    existing build); a bad robot file is one line on stderr and status 2."""
    done = subprocess.run([sys.executable, "-m", "hybrid8.app.compiled"], capture_output=True,
                          text=True, timeout=120, env={**os.environ, "HYBRID8_CACHE": str(cache)})
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str(default.folder)
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot]\nname = 3\n")
    done = subprocess.run([sys.executable, "-m", "hybrid8.app.compiled", str(bad)],
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "HYBRID8_CACHE": str(cache)})
    assert done.returncode == 2 and done.stdout == ""
    assert len(done.stderr.strip().splitlines()) == 1 and "bad.toml" in done.stderr
