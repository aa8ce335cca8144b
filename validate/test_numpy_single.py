"""The generated NumPy's path for one configuration per call (``_<name>_one``: the same lowered
program printed on Python floats with ``math``) against its array path (chunks of arrays).

A call whose inputs are all 1-D float64 arrays (or lists/tuples of floats) of the documented
sizes, with mode the int 1 or -1, is evaluated on floats; anything else goes through arrays.
Both must give the same statuses, NaN in every output of a failed call, the same shapes and
dtypes, and the same numbers: bitwise, except in the functions that call atan2, where
``math.atan2`` (libm) and NumPy's ``arctan2`` (NumPy's own loops) differ in the last bit for
about 8 % of arguments; there the outputs may differ by at most ATAN2_TOL (relative to
max(1, |value|); measured on these states: 4.4e-16). The other functions take sin, cos and
sqrt from libm on both paths (``np.sin``/``np.cos`` of float64 call libm; measured equal to
``math.sin``/``math.cos`` on 2.2 million arguments).
"""
from __future__ import annotations

import inspect
import re

import numpy as np
import pytest

from hybrid8.generated import dynamics as dyn
from hybrid8.generated import kinematics as kin
from hybrid8.robot import load_robot

ATAN2_TOL = 1e-15
N = 40
LIMITS = np.radians(np.array(load_robot().joint_limits_deg))          # phi1..3, theta1..5
FUNCTIONS = [(m, name) for m in (kin, dyn) for name in m.__all__ if hasattr(m, f"_{name}_one")]


def _sizes(function) -> dict[str, int]:
    """Array parameter -> its last-axis size, from the generated docstring."""
    doc = function.__doc__
    sizes = {}
    for p, v in inspect.signature(function).parameters.items():
        if v.default is inspect.Parameter.empty or v.default is None:
            shape = re.search(rf"\n    {p}: \(\.\.\., ([\d, ]+)\)", doc).group(1)
            sizes[p] = int(np.prod([int(n) for n in shape.split(",")]))
    return sizes


def _inputs(name: str, sizes: dict, rng) -> dict:
    """N rows of inputs: joints within the robot's limits, reachable IK targets (FK of random
    joints), platform positions from parallel_fk, other inputs uniform; NaN or an infinity in
    rows 0 and 1 of the first input."""
    q = rng.uniform(LIMITS[:, 0], LIMITS[:, 1], size=(N, 8))
    T = kin.serial_fk(q[:, 3:])
    p, _ = kin.parallel_fk(q[:, :3])
    known = {"theta": q[:, 3:], "phi": q[:, :3], "q": q, "T": T.reshape(N, 16),
             "point": T[:, :3, 3], "axis": T[:, :3, 0], "p": p}
    values = {a: np.array(known[a] if a in known else rng.uniform(-3.0, 3.0, (N, size)))
              for a, size in sizes.items()}
    first = next(iter(values))
    values[first][0, 0] = np.nan
    values[first][1, -1] = -np.inf
    return values


def _tuple(result):
    return result if isinstance(result, tuple) else (result,)


def _compare(label, single, batch, exact):
    assert type(single) is np.ndarray and single.shape == batch.shape, label
    assert single.dtype == batch.dtype, label
    if exact or single.dtype != np.float64:
        np.testing.assert_array_equal(single, batch, err_msg=label)
        return 0.0
    np.testing.assert_array_equal(np.isnan(single), np.isnan(batch), err_msg=label)
    worst = float(np.nanmax(np.abs(single - batch) / np.maximum(1.0, np.abs(batch)),
                            initial=0.0))
    assert worst <= ATAN2_TOL, f"{label}: {worst:.3g}"
    return worst


@pytest.mark.parametrize("module, name", FUNCTIONS, ids=[n for _, n in FUNCTIONS])
def test_one_configuration_equals_the_array_path(module, name, monkeypatch):
    function = getattr(module, name)
    exact = "math.atan2" not in inspect.getsource(getattr(module, f"_{name}_one"))
    rng = np.random.default_rng(list(name.encode()))
    values = _inputs(name, _sizes(function), rng)
    modes = (1, -1) if "mode" in inspect.signature(function).parameters else (None,)
    calls = []
    one = getattr(module, f"_{name}_one")
    monkeypatch.setattr(module, f"_{name}_one", lambda *a: calls.append(1) or one(*a))
    statuses = set()
    for mode in modes:
        extra = {} if mode is None else {"mode": mode}
        batch = _tuple(function(**values, **extra))
        count = len(calls)
        for k in range(N):
            single = _tuple(function(**{a: v[k] for a, v in values.items()}, **extra))
            assert len(single) == len(batch)
            for j, (s, b) in enumerate(zip(single, batch)):
                _compare(f"{name}[{k}] result {j} mode {mode}", s, b[k], exact)
        assert len(calls) == count + N, "the single path was not taken"
        if batch[-1].dtype == np.int8:
            statuses |= set(batch[-1].tolist())
            assert batch[-1][0] == kin.NONFINITE and np.isnan(batch[0][0]).all()
    assert len(statuses) >= 2 if "status" in (function.__doc__ or "") else True


def test_what_takes_the_single_path(monkeypatch):
    """Lists or tuples of floats and 1-D float64 arrays take it; int elements, float32, 2-D
    arrays of one row and a mode that is not the int 1 or -1 go through arrays, with the same
    results (bitwise) or the array path's errors."""
    calls = []
    one = kin._fk_one
    monkeypatch.setattr(kin, "_fk_one", lambda *a: calls.append(1) or one(*a))
    phi, theta = [0.5, 0.6, 0.7], (0.5, 0.4, -0.3, 0.2, 0.1)
    p_ref, T_ref, s_ref = kin.fk(np.array(phi), np.array(theta))
    assert len(calls) == 1 and s_ref == kin.OK
    cases = [((phi, theta), True, ()), ((np.array(phi), list(theta)), True, ()),
             (([1, 0, 0], theta), False, ()),                         # int elements
             ((np.array(phi, np.float32), theta), False, ()),
             ((np.array([phi]), np.array([theta])), False, (1,))]     # one row, 2-D
    for args, single, batch in cases:
        before = len(calls)
        p, T, status = kin.fk(*args)
        assert len(calls) == before + single, args
        assert p.shape == batch + (3,) and T.shape == batch + (4, 4) and status.shape == batch
        exact = kin.fk(*[np.asarray(a, dtype=np.float64)[None] for a in args])
        for got, want in zip((p, T, status), exact):
            np.testing.assert_array_equal(got, want.reshape(got.shape))
        if batch == (1,):
            np.testing.assert_array_equal(T[0], T_ref)
    for mode in (0, 2, 1.0, np.int64(-1)):
        before = len(calls)
        p, T, status = kin.fk(phi, theta, mode)
        assert len(calls) == before, mode
        if mode in (0, 2):
            assert status == kin.BAD_ARGUMENT and np.isnan(p).all() and np.isnan(T).all()
        else:
            np.testing.assert_array_equal(T, kin.fk(np.array(phi), np.array(theta), int(mode))[1])
    with pytest.raises(TypeError, match="mode"):
        kin.fk(phi, theta, True)
    with pytest.raises(ValueError, match="theta"):
        kin.fk(phi, [0.1, 0.2])


def test_a_matrix_input_as_a_matrix_or_flat(monkeypatch):
    """serial_ik6_branches takes T as (4, 4) or (16,): both take the single path, same results."""
    calls = []
    one = kin._serial_ik6_branches_one
    monkeypatch.setattr(kin, "_serial_ik6_branches_one", lambda *a: calls.append(1) or one(*a))
    T = kin.serial_fk(np.array([0.3, 0.5, 0.7, -0.4, 0.2]))
    flat = kin.serial_ik6_branches(T.reshape(16))
    matrix = kin.serial_ik6_branches(T)
    batch = kin.serial_ik6_branches(T[None])
    assert len(calls) == 2 and flat[-1] == kin.OK
    for a, b, c in zip(flat, matrix, batch):
        np.testing.assert_array_equal(a, b)
        assert np.allclose(a, c[0], rtol=0, atol=ATAN2_TOL * np.maximum(1, np.abs(c[0])).max())


def test_a_float_exception_falls_back_to_arrays(monkeypatch):
    """A division by zero or a math domain error inside _<name>_one (where arrays give inf or
    NaN) hands the call to the array path, which decides the result."""
    rng = np.random.default_rng(3)
    args = [rng.uniform(-1, 1, 5), rng.uniform(-1, 1, 5), rng.uniform(-1, 1, 5),
            rng.uniform(-1, 1, 3)]
    expected = dyn.serial_rnea(*[a[None] for a in args])
    for error in (ZeroDivisionError, ValueError, OverflowError):
        def raising(*_, error=error):
            raise error("math")
        monkeypatch.setattr(dyn, "_serial_rnea_one", raising)
        for got, want in zip(dyn.serial_rnea(*args), expected):
            np.testing.assert_array_equal(got, want[0])


def test_single_results_are_fresh_arrays():
    """Each call returns new, writeable arrays (no cache shared between calls)."""
    theta = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    first = kin.serial_fk(theta)
    first[0, 0] = 7.0
    second = kin.serial_fk(theta)
    assert second[0, 0] != 7.0 and second.flags.writeable
