"""The float build on a Cortex-M4F: stack, code size, and accuracy on the target (QEMU).

- ``test_stack_usage``: ``arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16
  -mfloat-abi=hard -O2 -fstack-usage -ffunction-sections`` on ``generated/c``; every function's
  frame (the ``.su`` files) is static and <= 1024 bytes, and so is the deepest call chain inside
  the library (``-fcallgraph-info``: e.g. ik6_masked -> serial_ik6_branches);
- ``test_code_size``: code size per function (``arm-none-eabi-nm --size-sort -S``), printed;
  the float object needs no double-precision helper (``__aeabi_d*``: the FPv4-SP FPU has no
  double instructions, so any double operation would be a slow software call);
- ``test_qemu_float_accuracy``: a semihosting program (``validate/cortex_m/``) runs every
  function of the header on ``qemu-system-arm -M mps2-an386 -cpu cortex-m4`` (or mps2-an385 /
  cortex-m3 with soft float if the M4 board is missing) over inputs written by this test (random
  well-conditioned states plus NaN, unreachable and bad-mode cases; no expected values are baked
  in). It prints its float outputs as bit patterns; the test evaluates the generated NumPy module
  in double on the same float-rounded inputs and checks

  * statuses equal;
  * error bounds, the error being max |float - double| / max(1, max |double| of that output
    array), angles modulo 2 pi (so: absolute for O(1) quantities, relative beyond), away from
    singularities (|cos theta3|, |cos theta5| >= 0.2 on all eight arm branches, wrist centre
    >= 0.1 m from the joint-1 axis, both parallel singularity measures >= 0.05):

      IK angles (serial, parallel, hybrid)          1e-5 rad   (measured max 1.3e-6)
      FK poses T, platform positions p              1e-5       (measured max 8.9e-7)
      other kinematics (Jacobians, measures, ...)   5e-5       (measured max 5.6e-6)
      dynamics (torques, multipliers, energies)     3e-4       (measured max 4.3e-5)

    measured over 4 seeds x 150 cases per function with libm's sinf/cosf; with the generated
    sincos_n kernel (docs/c_runtime.md), 40 cases: 5.3e-7, 4.3e-7, 2.1e-6, 7.1e-6. Float
    round-off is 6e-8, the rest is the conditioning (the parallel part's Jacobian inverse,
    twice for accelerations);
  * the stack measured on the target by painting (including newlib's libm) <= 1024 bytes.

The measured numbers are printed (``pytest -s``).
"""
from __future__ import annotations

import importlib
import re
import subprocess

import numpy as np
import pytest

try:  # works with or without validate/__init__.py
    from validate import cbuild
except ImportError:  # pragma: no cover
    import cbuild

from hybrid8.base_parameters import base_parameters
from hybrid8.generated import kinematics as kin
from hybrid8.program import TOLERANCES
from hybrid8.robot import load_robot

ARM_CC = "arm-none-eabi-gcc"
ARM_NM = "arm-none-eabi-nm"
QEMU = "qemu-system-arm"
HARNESS = cbuild.ROOT / "validate" / "cortex_m"
CM4_FLAGS = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-O2"]
CM3_FLAGS = ["-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft", "-O2"]
STACK_LIMIT = 1024
#: float error bounds (see the module docstring); measured maxima over 4 x 150 cases per
#: function in brackets
FLOAT_BOUND_ANGLE = 1e-5      # IK angles, rad                       [1.3e-6]
FLOAT_BOUND_POSITION = 1e-5   # FK poses and platform positions      [8.9e-7]
FLOAT_BOUND_KINEMATICS = 5e-5 # Jacobians, measures, other kinematics [5.6e-6]
FLOAT_BOUND_DYNAMICS = 3e-4   # torques, forces, energies, rates     [4.3e-5]
POSITION_OUTPUTS = {("serial_fk", "T"), ("fk", "p"), ("fk", "T"), ("parallel_fk", "p"),
                    ("platform_motion", "p")}
FLOAT_IK6_TOL = 1e-4          # H8_IK6_TOL of the float build (checked against the source)
QEMU_TIMEOUT = 30.0
CASES = 40                    # random well-conditioned cases per function

HEADER_TEXT = cbuild.HEADER.read_text()
PREFIX = cbuild.real_prefix(HEADER_TEXT)
#: the float build's symbols carry this suffix behind the public names (header's ABI macros)
SUFFIX = cbuild.symbol_suffix(HEADER_TEXT, "float")
FUNCTIONS = cbuild.parse_header(HEADER_TEXT)
#: C results in the C layout (a count, compacted rows): compared through _compacted
COMPACTING = {"serial_ik6_ex", "serial_ik6", "ik5", "ik6"}
#: C functions whose NumPy counterpart has another name
NUMPY_NAMES = {"id": "inverse_dynamics", "serial_ik6_masked": "serial_ik6", "ik6_masked": "ik6"}
ANGLE_OUTPUTS = {("serial_ik5", "theta"), ("serial_ik5_frames", "theta"),
                 ("parallel_ik", "phi"), ("serial_ik6_ex", "theta"), ("serial_ik6", "theta"),
                 ("ik5", "phi"), ("ik5", "theta"), ("ik6", "phi"), ("ik6", "theta"),
                 ("serial_ik6_masked", "theta"), ("ik6_masked", "phi"), ("ik6_masked", "theta")}
ROBOT = load_robot()
LIMITS = np.radians(np.array(ROBOT.joint_limits_deg))
NUMPY_MODULES = [kin] + [m for m in (importlib.import_module("hybrid8.generated.dynamics"),)
                         if getattr(m, "__all__", None)]

if cbuild.missing(ARM_CC):
    pytest.skip(f"{ARM_CC} not on PATH (install: .ci/install-firmware-tools.sh)",
                allow_module_level=True)


def _run(cmd, **kw):
    return cbuild.compile_c(cmd, **kw)


# --------------------------------------------------------------------------- static analysis

@pytest.fixture(scope="module")
def cm4_object(tmp_path_factory):
    """The float build for the Cortex-M4F: object, .su and .ci files."""
    out = tmp_path_factory.mktemp("cm4")
    objects = []
    for src in cbuild.SOURCES:
        obj = out / (src.stem + ".o")
        _run([ARM_CC, *CM4_FLAGS, "-std=c99", f"-D{PREFIX.upper()}FLOAT", "-fstack-usage",
              "-fcallgraph-info=su", "-ffunction-sections", f"-I{cbuild.C_DIR}", "-c", src,
              "-o", obj], cwd=out)
        objects.append(obj)
    return out, objects


def _stack_frames(out):
    frames = {}
    for su in out.glob("*.su"):
        for line in su.read_text().splitlines():
            where, size, qualifier = line.rsplit("\t", 2) if line.count("\t") >= 2 else (
                line, "0", "?")
            name = where.rsplit(":", 1)[-1]
            frames[name] = (int(size), qualifier.strip())
    return frames


def _call_graph(out):
    edges = {}
    for ci in out.glob("*.ci"):
        for m in re.finditer(r'edge: \{ sourcename: "(\w+)" targetname: "(\w+)"', ci.read_text()):
            edges.setdefault(m.group(1), set()).add(m.group(2))
    return edges


def test_stack_usage(cm4_object):
    out, _ = cm4_object
    frames = _stack_frames(out)
    ours = {k: v for k, v in frames.items() if k.startswith(PREFIX)}
    assert set(f.cname + SUFFIX for f in FUNCTIONS.values()) <= set(ours), \
        "functions missing in .su"
    edges = _call_graph(out)

    def chain(name, seen=()):
        """Deepest stack from entering ``name``, through callees inside the library."""
        if name in seen:
            raise AssertionError(f"recursion through {name}")
        below = [chain(c, seen + (name,)) for c in edges.get(name, ()) if c in ours]
        best = max(below, key=lambda t: t[0], default=(0, ()))
        return ours[name][0] + best[0], (name,) + best[1]

    print(f"\n{'function':28s} {'frame':>6s} {'chain':>6s}  deepest path (Cortex-M4F, -O2)")
    rows = []
    for name, (size, qualifier) in sorted(ours.items(), key=lambda kv: -kv[1][0]):
        total, path = chain(name)
        rows.append((name, size, qualifier, total, path))
        print(f"{name:28s} {size:6d} {total:6d}  {' -> '.join(path)}")
    largest = max(rows, key=lambda r: r[1])
    deepest = max(rows, key=lambda r: r[3])
    print(f"largest frame: {largest[0]} {largest[1]} bytes; deepest chain: {deepest[3]} bytes "
          f"({' -> '.join(deepest[4])}), libm not included")
    bad = [r for r in rows if r[2] != "static"]
    assert not bad, f"dynamic or bounded stack (VLA/alloca?): {[(r[0], r[2]) for r in bad]}"
    over = [r[:2] for r in rows if r[1] > STACK_LIMIT]
    assert not over, f"stack frame over {STACK_LIMIT} bytes: {over}"
    over = [(r[0], r[3]) for r in rows if r[3] > STACK_LIMIT]
    assert not over, f"call chain over {STACK_LIMIT} bytes: {over}"


def test_code_size(cm4_object):
    _, objects = cm4_object
    if cbuild.missing(ARM_NM):
        pytest.skip(f"{ARM_NM} not on PATH")
    sizes, undefined = {}, set()
    for obj in objects:
        text = _run([ARM_NM, "--size-sort", "-S", obj]).stdout
        for line in text.splitlines():
            parts = line.split()
            if len(parts) == 4 and parts[2] in "Tt":
                sizes[parts[3]] = int(parts[1], 16)
        undefined |= {line.split()[-1] for line in _run([ARM_NM, "-u", obj]).stdout.splitlines()
                      if line.strip()}
    print(f"\n{'function':28s} {'bytes':>7s}  (Thumb-2, -O2, float build)")
    for name, size in sorted(sizes.items(), key=lambda kv: -kv[1]):
        print(f"{name:28s} {size:7d}")
    print(f"{'total':28s} {sum(sizes.values()):7d}; undefined: {sorted(undefined)}")
    missing_fns = {f.cname + SUFFIX for f in FUNCTIONS.values()} - set(sizes)
    assert not missing_fns, f"no code for {missing_fns}"
    soft_double = sorted(s for s in undefined if s.startswith("__aeabi_d") or s.endswith("df3")
                         or s.endswith("df2") or s in ("__aeabi_f2d", "__aeabi_d2f"))
    assert not soft_double, f"double-precision software helpers in the float build: {soft_double}"
    double_math = sorted(s for s in undefined if s in ("sin", "cos", "sqrt", "atan2", "fabs",
                                                       "sincos", "pow"))
    assert not double_math, f"double math functions in the float build: {double_math}"


# --------------------------------------------------------------------------- inputs

def _joints(rng, n):
    return rng.uniform(LIMITS[:, 0], LIMITS[:, 1], size=(n, 8))


def well_conditioned_arm(rng, n):
    """(n, 5) arm joints whose FK task is well conditioned on all eight IK branches."""
    keep = []
    while sum(len(k) for k in keep) < n:
        theta = _joints(rng, 4 * n)[:, 3:]
        T = kin.serial_fk(theta)
        branches, status = kin.serial_ik5(T[:, :3, 3], T[:, :3, 0])
        wrist = T[:, :3, 3] - ROBOT.serial.L3 * T[:, :3, 0]
        ok = ((status == 0)
              & np.all(np.abs(np.cos(branches[..., 2])) >= 0.2, axis=-1)
              & np.all(np.abs(np.cos(branches[..., 4])) >= 0.2, axis=-1)
              & (np.hypot(wrist[:, 0], wrist[:, 1]) >= 0.1))
        keep.append(theta[ok])
    theta = np.concatenate(keep)[:n]
    return theta


def well_conditioned_phi(rng, n, mode):
    keep = []
    while sum(len(k) for k in keep) < n:
        phi = _joints(rng, 4 * n)[:, :3]
        _, measures, status = kin.parallel_jacobian(phi, mode)
        ok = (status == 0) & np.all(np.abs(measures) >= 0.05, axis=-1)
        keep.append(phi[ok])
    return np.concatenate(keep)[:n]


def _f32(x):
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def build_cases(rng):
    """Per function: a list of cases, each a list of input values (float-rounded arrays,
    ints), in the order of the C prototype's inputs."""
    n = CASES
    theta = well_conditioned_arm(rng, n)
    T_arm = kin.serial_fk(theta)
    modes = np.where(rng.random(n) < 0.5, 1, -1)
    phi = np.array([well_conditioned_phi(rng, 1, m)[0] for m in modes])
    p, status = kin.parallel_fk(phi, modes)
    assert np.all(status == 0)
    _, T_ground, _ = kin.fk(phi, theta, modes)
    far = np.array([5.0, 5.0, 5.0])
    cases = {}
    for name, fn in FUNCTIONS.items():
        known = {"theta": theta, "phi": phi, "q": np.hstack([phi, theta]), "p": p,
                 "point": T_arm[:, :3, 3], "axis": T_arm[:, :3, 0],
                 "T": T_arm.reshape(n, 16), "mode": modes, "tol": np.full(n, FLOAT_IK6_TOL),
                 "beta": np.tile(BETA[name.startswith("serial_")], (n, 1))}
        if name in ("ik5", "ik6", "ik6_masked"):
            known.update(point=T_ground[:, :3, 3], axis=T_ground[:, :3, 0],
                         T=T_ground.reshape(n, 16))
        rows = []
        for i in range(n):
            row = []
            for prm in fn.inputs:
                if prm.name in known and (prm.kind == "scalar" or
                                          known[prm.name].shape[-1] == prm.size):
                    value = known[prm.name][i]
                elif prm.kind == "scalar":
                    value = 1 if prm.base == "int" else 1e-3
                else:
                    value = rng.standard_normal(prm.shape)
                row.append(int(value) if prm.base == "int" else _f32(value))
            rows.append(row)
        # failure cases: NaN in the first real input, a bad mode, an unreachable target
        base = rows[0]
        first = next(k for k, prm in enumerate(fn.inputs) if prm.base == "real")
        bad = [np.array(v, copy=True) if not isinstance(v, int) else v for v in base]
        bad[first] = np.array(bad[first], dtype=float)
        bad[first].reshape(-1)[0 if fn.inputs[first].size == 1 else
                               (3 if fn.inputs[first].name == "T" else 0)] = np.nan
        rows.append(bad)
        for k, prm in enumerate(fn.inputs):
            if prm.kind == "scalar" and prm.base == "int":
                rows.append([0 if j == k else v for j, v in enumerate(base)])
            if prm.name in ("point", "p") and name not in ("serial_fk",):
                rows.append([far if j == k else v for j, v in enumerate(base)])
            if prm.name == "T":
                Tf = np.array(base[k], copy=True).reshape(4, 4)
                Tf[:3, 3] = far
                rows.append([Tf.reshape(16) if j == k else v for j, v in enumerate(base)])
        cases[name] = rows
    return cases


# --------------------------------------------------------------------------- vectors.c

def _c_real(x):
    x = float(np.float32(x))
    if np.isnan(x):
        return "__builtin_nanf(\"\")"
    if np.isinf(x):
        return "__builtin_inff()" if x > 0 else "-__builtin_inff()"
    return float.hex(x) + "f"


def _c_init(value):
    a = np.asarray(value)
    if a.ndim == 0:
        return _c_real(a)
    return "{" + ", ".join(_c_init(v) for v in a) + "}"


def write_vectors(cases, path):
    real = f"{PREFIX}real"
    lines = ["/* Test vectors written by validate/test_cortex_m.py: inputs only. */",
             f'#include "{cbuild.HEADER.name}"', '#include "harness.h"', ""]
    runners = []
    for name, rows in cases.items():
        fn = FUNCTIONS[name]
        n = len(rows)
        for k, prm in enumerate(fn.inputs):
            var = f"v_{name}_{prm.name}"
            if prm.kind == "scalar":
                ctype = "int" if prm.base == "int" else real
                init = ", ".join(str(r[k]) if prm.base == "int" else _c_real(r[k]) for r in rows)
                lines.append(f"static const {ctype} {var}[{n}] = {{{init}}};")
            else:
                dims = "".join(f"[{d}]" for d in prm.shape)
                init = ",\n    ".join(_c_init(np.asarray(r[k]).reshape(prm.shape)) for r in rows)
                lines.append(f"static const {real} {var}[{n}]{dims} = {{\n    {init}}};")
        body = [f"static void run_{name}(void)", "{", "    int i;", "    h8h_stack_paint();",
                f"    for (i = 0; i < {n}; ++i) {{"]
        args = []
        for prm in fn.params:
            if prm.kind in ("in", "scalar"):
                args.append(f"v_{name}_{prm.name}[i]")
                continue
            ctype = "int" if prm.base == "int" else real
            dims = "".join(f"[{d}]" for d in prm.shape)
            body.append(f"        {ctype} o_{prm.name}{dims or '[1]'};")
            args.append(f"o_{prm.name}" if prm.shape else f"&o_{prm.name}[0]")
        body.append("        int status;")
        for prm in fn.outputs:
            fill = "h8h_fill_int" if prm.base == "int" else "h8h_fill"
            ptr = "(int *)(void *)" if prm.base == "int" else f"({real} *)(void *)"
            body.append(f"        {fill}({ptr}o_{prm.name}, {prm.size});")
        body.append(f"        status = {fn.cname}({', '.join(args)});")
        body.append(f'        h8h_begin("{name}", i, status);')
        for prm in fn.outputs:
            if prm.base == "int":
                body.append(f"        h8h_ints((const int *)(const void *)o_{prm.name}, "
                            f"{prm.size});")
            else:
                body.append(f"        h8h_reals((const {real} *)(const void *)o_{prm.name}, "
                            f"{prm.size});")
        body += ["        h8h_end();", "    }", f'    h8h_stack_report("{name}");', "}", ""]
        lines += [""] + body
        runners.append(f"    run_{name}();")
    lines += ["void h8h_run_vectors(void)", "{", *runners, "}", ""]
    path.write_text("\n".join(lines))


# --------------------------------------------------------------------------- qemu

def _board():
    """(machine, cpu, compiler flags) for QEMU: mps2-an386/cortex-m4 if available."""
    machines = subprocess.run([QEMU, "-M", "help"], capture_output=True, text=True,
                              timeout=30).stdout
    if re.search(r"^mps2-an386\b", machines, re.M):
        return "mps2-an386", "cortex-m4", CM4_FLAGS
    if re.search(r"^mps2-an385\b", machines, re.M):
        return "mps2-an385", "cortex-m3", CM3_FLAGS
    pytest.skip("qemu-system-arm has neither mps2-an386 nor mps2-an385")


def run_on_qemu(tmp_path, cases):
    machine, cpu, flags = _board()
    vectors = tmp_path / "vectors.c"
    write_vectors(cases, vectors)
    elf = tmp_path / "prog.elf"
    _run([ARM_CC, *flags, "-std=c99", f"-D{PREFIX.upper()}FLOAT", "-ffunction-sections",
          "-fdata-sections", f"-I{cbuild.C_DIR}", f"-I{HARNESS}", HARNESS / "startup.c",
          HARNESS / "main.c", vectors, *cbuild.SOURCES, "-T", HARNESS / "mps2.ld",
          "-nostartfiles", "--specs=nano.specs", "--specs=nosys.specs", "-Wl,--gc-sections",
          "-lm", "-o", elf])
    cmd = [QEMU, "-M", machine, "-cpu", cpu, "-nographic", "-monitor", "none",
           "-semihosting-config", "enable=on,target=native", "-kernel", str(elf)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=QEMU_TIMEOUT,
                              stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as exc:   # subprocess.run has killed qemu
        raise AssertionError(f"qemu did not finish within {QEMU_TIMEOUT} s: {' '.join(cmd)}\n"
                             f"{(exc.stdout or b'')[-2000:]!r}") from None
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"qemu exit {proc.returncode}:\n{output[-3000:]}"
    assert "H8 END" in output and "FAULT" not in output, output[-3000:]
    return machine, cpu, output


def parse_output(output):
    results, stack = {}, {}
    for line in output.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "R":
            name, index, status = parts[1], int(parts[2]), int(parts[3])
            words = np.array([int(w, 16) for w in parts[4:]], dtype=np.uint32)
            fn = FUNCTIONS[name]
            outs, offset = {}, 0
            for prm in fn.outputs:
                chunk = words[offset:offset + prm.size]
                offset += prm.size
                view = chunk.view(np.int32) if prm.base == "int" else chunk.view(np.float32)
                outs[prm.name] = view.astype(np.float64 if prm.base == "real" else np.int64)
            assert offset == len(words), f"{name}: {len(words)} words, expected {offset}"
            results.setdefault(name, {})[index] = (status, outs)
        elif parts[0] == "S":
            stack[parts[1]] = int(parts[2])
    return results, stack


# --------------------------------------------------------------------------- reference

#: the robot file's base parameters (arm, whole robot): the run-time input of the C-only
#: ``*_beta`` functions, compared with the function of the folded robot file
BETA = {True: np.array([float(v) for v in base_parameters(load_robot(), False).values]),
        False: np.array([float(v) for v in base_parameters(load_robot(), True).values])}


def _numpy(name, row, fn):
    if name.endswith("_beta"):               # outputs: the first of the twin's, then status
        twin = NUMPY_NAMES.get(name[:-len("_beta")], name[:-len("_beta")])
        module = next(m for m in NUMPY_MODULES if twin in getattr(m, "__all__", ()))
        arrays = [np.asarray(v, dtype=float) for p, v in zip(fn.inputs, row) if p.name != "beta"]
        result = getattr(module, twin)(*arrays)
        return [np.asarray(r) for r in result[:len(fn.outputs)]], int(result[-1])
    name = NUMPY_NAMES.get(name, name)
    module = next((m for m in NUMPY_MODULES if name in getattr(m, "__all__", ())), None)
    if module is None:
        return None
    arrays = [np.asarray(v, dtype=float) for p, v in zip(fn.inputs, row) if p.kind != "scalar"]
    ints = [v for p, v in zip(fn.inputs, row) if p.kind == "scalar"]
    result = getattr(module, name)(*arrays, *ints)
    result = result if isinstance(result, tuple) else (result,)
    n_out = len(fn.outputs)
    if len(result) == n_out + 1:
        return [np.asarray(r) for r in result[:n_out]], int(result[-1])
    return [np.asarray(r) for r in result], (0 if all(np.isfinite(np.asarray(v)).all()
                                                     for v in arrays) else kin.NONFINITE)


def _compacted(name, row):
    """NumPy reference of the compositions, in the C layout: (status, {output: array})."""
    if name in ("serial_ik6_ex", "serial_ik6"):
        T = np.asarray(row[0]).reshape(4, 4)
        tol = float(row[1]) if name == "serial_ik6_ex" else FLOAT_IK6_TOL
        theta, valid, branch, distance, status = kin.serial_ik6(T, tol)
        phi = None
    elif name == "ik6":
        phi, theta, valid, branch, distance, status = kin.ik6(
            row[0], np.asarray(row[1]).reshape(4, 4), FLOAT_IK6_TOL)
    else:   # ik5
        phi, theta, status = kin.ik5(*row)
        return (8 if status == 0 else int(status)), {"phi": phi, "theta": theta}
    if status == kin.NOT_5DOF:
        return kin.NOT_5DOF, {"distance": distance}
    if status != 0:
        return int(status), {}
    order = np.argsort(branch[valid])
    rows = theta[valid][order]
    out = {"theta": rows, "branch": branch[valid][order], "distance": np.float64(0.0)}
    if phi is not None:
        out["phi"] = phi
    return len(rows), out


def _bound(name, key):
    if (name, key) in ANGLE_OUTPUTS:
        return FLOAT_BOUND_ANGLE
    if (name, key) in POSITION_OUTPUTS:
        return FLOAT_BOUND_POSITION
    if name in kin.__all__:
        return FLOAT_BOUND_KINEMATICS
    return FLOAT_BOUND_DYNAMICS        # dynamics, and functions added later


def _error(c, n, angle):
    c = np.asarray(c, dtype=float).reshape(np.shape(n))
    n = np.asarray(n, dtype=float)
    if n.size == 0:
        return 0.0
    scale = max(1.0, float(np.max(np.abs(n))))
    d = np.abs((c - n + np.pi) % (2 * np.pi) - np.pi) if angle else np.abs(c - n)
    return float(np.max(d)) / scale


def test_qemu_float_accuracy(tmp_path, monkeypatch):
    missing_tools = cbuild.missing(QEMU)
    if missing_tools:
        pytest.skip(f"{QEMU} not on PATH (install: .ci/install-firmware-tools.sh)")
    # The double reference computes the float build's function: the 6-D elbow blend's weight
    # floor is a per-precision constant (2^-12 in float, 2^-26 in double) that moves the rows of
    # serial_ik6_branches that are not solutions by about its size (the solutions not at all).
    monkeypatch.setattr(kin, "IK6_FLOOR", TOLERANCES["IK6_FLOOR"].single)
    source = "\n".join(p.read_text() for p in cbuild.SOURCES)
    assert re.search(r"IK6_TOL\s+\w*R\(1e-4\)", source), "float H8_IK6_TOL changed: update"
    cases = build_cases(np.random.default_rng(20240601))
    machine, cpu, output = run_on_qemu(tmp_path, cases)
    results, stack = parse_output(output)
    report, failures = [], []
    for name, rows in cases.items():
        fn = FUNCTIONS[name]
        got = results.get(name, {})
        assert len(got) == len(rows), f"{name}: {len(got)} results for {len(rows)} cases"
        worst = {}
        for i, row in enumerate(rows):
            status, outs = got[i]
            if name in COMPACTING:                  # C-style: count or negative code
                ref_status, ref = _compacted(name, row)
                c_status = status
            else:                                     # NumPy-style: 0 or negative code
                ref_all = _numpy(name, row, fn)
                assert ref_all is not None, f"{name}: no NumPy counterpart to compare the float C with"
                ref = {p.name: v for p, v in zip(fn.outputs, ref_all[0])}
                ref_status = ref_all[1]
                c_status = 0 if status >= 0 else status
            if c_status != ref_status:
                failures.append(f"{name}[{i}]: float status {status}, double {ref_status}")
                continue
            if status < 0:
                written = [k for k, v in outs.items()
                           if k != "distance" and not np.all(np.isnan(v) | (v == -999999))]
                if written:
                    failures.append(f"{name}[{i}]: {written} written although status {status}")
                continue
            for key, nv in ref.items():
                if key not in outs:
                    continue
                cv = outs[key]
                if key == "branch":
                    if not np.array_equal(cv[:len(nv)], nv):
                        failures.append(f"{name}[{i}]: branches {cv} vs {nv}")
                    continue
                if key == "theta" and name in ("serial_ik6_ex", "serial_ik6", "ik6"):
                    cv = np.asarray(cv).reshape(4, 5)[:len(nv)]
                angle = (name, key) in ANGLE_OUTPUTS
                err = _error(cv, nv, angle)
                worst[key] = max(worst.get(key, 0.0), err)
                bound = _bound(name, key)
                if not err <= bound:
                    failures.append(f"{name}[{i}].{key}: float error {err:.3g} > {bound:g}")
        report.append((name, worst, stack.get(name)))
    print(f"\nqemu {machine} ({cpu}), float build; error = max |float - double| / "
          f"max(1, |double|), angles in rad")
    for name, worst, st in report:
        items = ", ".join(f"{k} {v:.2e}" for k, v in worst.items())
        print(f"{name:22s} stack {st if st is not None else '?':>5} B   {items}")
    deepest = max(stack.items(), key=lambda kv: kv[1])
    print(f"deepest measured stack (incl. libm): {deepest[0]} {deepest[1]} bytes")
    assert not failures, "\n".join(failures[:30])
    over = {k: v for k, v in stack.items() if v > STACK_LIMIT}
    assert not over, f"measured stack over {STACK_LIMIT} bytes: {over}"
