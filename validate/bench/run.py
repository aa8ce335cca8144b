"""The fair benchmark, run on demand (not part of the test suite):

    python3 validate/bench/run.py     # 1-2.5 minutes; the first run compiles Pinocchio (1-5 more)

Prints a Markdown table (machine, compiler, flags, every figure of issue 9 with its target and
pass/miss) and writes it to ``validate/bench/RESULTS.md``. See ``docs/performance.md``.

1. Generated C against Pinocchio **compiled from its headers** (the ``pin`` wheel's
   ``cmeel.prefix/include`` with ``cmeel-eigen``'s Eigen) by the same compiler with the same
   flags, without ``PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION`` (so no ``extern template``
   declaration sends a call to the wheel's precompiled library) and linked against no Pinocchio
   library (checked: ``NEEDED`` entries, undefined symbols). Pinocchio's fastest joint models
   (``JointModelRZ``; ``JointModelPX/PY/PZ`` for the base), the arm's DH frames as fixed
   placements: FK and the Jacobian on the 5-joint arm, RNEA on the arm behind three prismatic
   joints. The harness first checks that both sides compute the same numbers.
2. The same harness built the way the wheel is meant to be used (the precompiled
   ``libpinocchio_default``, ``PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION``), labelled as such.
3. The generated NumPy (``hybrid8.generated``) at 1e6 configurations beside
   ``sympy.lambdify(..., cse=True)`` of the same expressions (from the project's Programs) on
   8192-row chunks, single-call latency, and ``hybrid8.compiled`` if ``from hybrid8 import
   compiled`` works.

C timings: each case runs in batches of about 2 ms of thread CPU time, the cases interleaved in
a shuffled order in every round, on one core (``taskset``); medians, quartiles, min and max over
the batches. NumPy: thread CPU time of whole 1e6 runs, interleaved, median of the repeats.
``--instructions`` adds callgrind instruction counts (an ``x86-64-v3`` build: valgrind does not
decode AVX-512), which are repeatable where timings are not.
"""
from __future__ import annotations

import argparse
import datetime
import hashlib
import os
import platform
import random
import re
import shutil
import subprocess
import sys
import sysconfig
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
HARNESS = HERE / "pinocchio_bench.cpp"     # states, the hybrid8 side, agreement, timing
PIN_SIDE = HERE / "pinocchio_side.cpp"     # the Pinocchio models and calls
RESULTS = HERE / "RESULTS.md"
WORK = ROOT / "build" / "bench"          # builds kept between runs (git-ignored)

#: Flags of both sides (CMake's Release adds -DNDEBUG; without it Eigen keeps its assertions).
#: -ffp-contract=fast: both sides may fuse a*b + c into one FMA instruction. That is GCC's default
#: for C++ (so Pinocchio's side is compiled as without it) and not for ISO C (-std=c99), which the
#: flag aligns; the generated C is also timed without contraction (ISO_FLAG, the "iso" rows).
FLAGS = ["-O3", "-march=native", "-DNDEBUG", "-ffp-contract=fast"]
COUNT_FLAGS = ["-O3", "-march=x86-64-v3", "-DNDEBUG", "-ffp-contract=fast"]
ISO_FLAG = "-ffp-contract=off"
ISO_PREFIX = "h8iso_"                      # the no-contraction copy's names (h8_ renamed)
#: What Pinocchio's CMake exports to its users (pinocchioTargets.cmake), needed by its joint variant.
BOOST_DEFINES = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
                 "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]
#: The wheel's library only: its extern-template declarations, and Eigen's alignment of the
#: library's (baseline x86-64) build, without which -march=native objects disagree on layout.
WHEEL_DEFINES = ["-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "-DEIGEN_MAX_ALIGN_BYTES=16",
                 "-DEIGEN_MAX_STATIC_ALIGN_BYTES=16", "-DEIGEN_MALLOC_ALREADY_ALIGNED=1"]
CHUNK = 8192                              # rows per lambdify call
C_DIR: Path | None = None                 # --c-dir: another folder of generated C (h8_ prefix)

#: (case, label, target kind, target value) of the C table; kinds: "ratio" (>= x: Pinocchio's
#: time over ours, median over the rounds), "ns" (<= ns per call, median over the batches).
C_FIGURES = [("fk", "tool FK (5-joint arm)", "ratio", 6.0),
             ("jacobian", "6x5 Jacobian (5-joint arm)", "ratio", 6.0),
             ("rnea", "RNEA (arm behind 3 prismatic joints)", "ratio", 12.0),
             ("ik5_8", "IK: all 8 arm branches, 5-D task (`h8_serial_ik5`)", "ns", 130.0),
             ("ik5_64", "IK: all 64 hybrid 5-D solutions (`h8_ik5`)", "ns", 250.0),
             ("mass_matrix", "mass matrix (arm, still platform; `crba`)", "ratio", 5.0),
             ("gravity", "gravity torques (arm; `computeGeneralizedGravity`)", "ratio", 5.0),
             ("forward_dynamics", "forward dynamics (arm, still platform; `aba`)", "ratio", 4.0),
             ("regressor", "regressor (arm: 31 base columns vs `computeJointTorqueRegressor`'s "
              "50 standard)", "ratio", 5.0),
             ("hybrid_forward_dynamics", "forward dynamics, whole robot (`h8_forward_dynamics`)",
              "ns", 1000.0)]


class BenchError(Exception):
    """A one-line reason the benchmark cannot run."""


def progress(message: str) -> None:
    print(f"[bench {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------------------------
# The C side


def model_header(robot) -> str:
    """bench_model.h: the numbers of the Pinocchio models, from the robot file."""
    s, p = robot.serial, robot.parallel
    rows = [(0.0, 0.0, 0.0), (np.pi / 2, 0.0, 0.0), (0.0, s.L1, 0.0), (np.pi / 2, 0.0, s.L2),
            (np.pi / 2, 0.0, 0.0)]     # (alpha_{i-1}, a_{i-1}, d_i), the README's Table I
    array = lambda values: ", ".join(repr(float(v)) for v in values)
    lines = ["/* written by validate/bench/run.py from the robot file */",
             f"static const double GRAVITY[3] = {{{array(robot.gravity)}}};",
             f"static const double L0 = {float(s.L0)!r}, L3 = {float(s.L3)!r};",
             "static const double DH[5][3] = {" + ", ".join("{%s}" % array(r) for r in rows) + "};",
             f"static const double MASS[5] = {{{array(l.mass for l in s.links)}}};",
             "static const double COM[5][3] = {" + ", ".join("{%s}" % array(l.com) for l in s.links) + "};",
             "static const double INERTIA[5][6] = {" + ", ".join("{%s}" % array(l.inertia) for l in s.links) + "};",
             f"static const double PHI_LO[3] = {{{array(np.radians([l[0] for l in p.phi_limits]))}}};",
             f"static const double PHI_HI[3] = {{{array(np.radians([l[1] for l in p.phi_limits]))}}};",
             f"static const int MODE = {int(p.mode)};"]
    from hybrid8.base_parameters import base_parameters
    kept = base_parameters(robot, False).kept
    lines += [f"#define H8_SERIAL_BASE {len(kept)}",
              f"static const int SERIAL_KEPT[{len(kept)}] = {{{', '.join(map(str, kept))}}};"]
    return "\n".join(lines) + "\n"


def cmeel_include() -> Path:
    include = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "include"
    if not (include / "pinocchio" / "config.hpp").is_file():
        raise BenchError(f"Pinocchio's headers not found in {include}: pip install pin")
    if not (include / "eigen3" / "Eigen" / "Core").is_file():
        raise BenchError(f"Eigen's headers not found in {include / 'eigen3'}: pip install cmeel-eigen")
    return include


def header_version(path: Path, names: list[str]) -> str:
    text = path.read_text()
    values = [re.search(rf"#\s*define {n}\s+(\S+)", text) for n in names]
    return ".".join(v.group(1).strip('"') for v in values if v)


def compiler_version(compiler: str) -> str:
    try:
        return subprocess.run([compiler, "--version"], capture_output=True, text=True,
                              check=True).stdout.splitlines()[0]
    except (OSError, subprocess.CalledProcessError) as error:
        raise BenchError(f"compiler {compiler} not usable: {error}") from None


def run_logged(command: list[str], log, what: str) -> None:
    log.write("$ " + " ".join(command) + "\n")
    log.flush()
    if subprocess.run(command, stdout=log, stderr=subprocess.STDOUT).returncode:
        raise BenchError(f"{what} failed: see {log.name}")


def pinocchio_object(name: str, flags: list[str], wheel: bool, include: Path) -> Path:
    """pinocchio_side.cpp compiled with ``flags`` (the long part: about a minute, several under
    load), cached by a hash of everything it depends on. ``wheel``: with the wheel library's
    defines, else from the headers alone."""
    defines = BOOST_DEFINES + (WHEEL_DEFINES if wheel else [])
    obj = WORK / f"pinocchio_side_{name}.o"
    versions = [header_version(include / "pinocchio/config.hpp", ["PINOCCHIO_VERSION"]),
                header_version(include / "eigen3/Eigen/src/Core/util/Macros.h",
                               ["EIGEN_WORLD_VERSION", "EIGEN_MAJOR_VERSION", "EIGEN_MINOR_VERSION"])]
    key = hashlib.sha256("\0".join([" ".join(flags + defines), compiler_version("g++"), str(include), *versions,
                                    (WORK / "bench_model.h").read_text(), PIN_SIDE.read_text(),
                                    (HERE / "pin_side.h").read_text()]).encode()).hexdigest()
    stamp = obj.with_suffix(".sha256")
    if obj.exists() and stamp.exists() and stamp.read_text() == key:
        return obj
    start = time.perf_counter()
    with open(obj.with_suffix(".log"), "w") as log:
        run_logged(["g++", "-std=c++17", *flags, *defines, "-w", f"-I{include}", f"-I{include / 'eigen3'}",
                    f"-I{HERE}", f"-I{WORK}", "-c", str(PIN_SIDE), "-o", str(obj)], log,
                   f"compiling Pinocchio ({name})")
    progress(f"compiled Pinocchio's side ({name}: {' '.join(flags)}"
             f"{', wheel defines' if wheel else ', headers only'}) in {time.perf_counter() - start:.0f} s")
    stamp.write_text(key)
    return obj


def build_harness(name: str, flags: list[str], wheel: bool, include: Path, c_extra: list[str]) -> Path:
    """The benchmark executable: the generated C (gcc) and the harness (g++), both with
    ``flags`` (seconds; redone every run so the generated C measured is the tree's), linked with
    Pinocchio's side (cached) and, for ``wheel``, the wheel's library."""
    import hybrid8
    c_dir = C_DIR or hybrid8.c_sources()
    pin_obj = pinocchio_object(name, flags, wheel, include)
    lib = include.parent / "lib"
    link = [f"-L{lib}", "-lpinocchio_default", f"-Wl,-rpath,{lib}"] if wheel else []
    exe = WORK / f"bench_{name}"
    iso_dir = iso_copy(c_dir)
    iso_flags = [f for f in flags if not f.startswith("-ffp-contract")] + [ISO_FLAG]
    objects = []
    with open(exe.with_suffix(".log"), "w") as log:
        for source in sorted(c_dir.glob("*.c")):
            obj = WORK / f"{source.stem}_{name}.o"
            run_logged(["gcc", "-std=c99", *flags, *c_extra, f"-I{c_dir}", "-c", str(source), "-o", str(obj)], log,
                       f"compiling {source.name}")
            objects.append(str(obj))
        obj = WORK / f"{ISO_PREFIX}robot_{name}.o"
        run_logged(["gcc", "-std=c99", *iso_flags, *c_extra, f"-I{iso_dir}", "-c",
                    str(iso_dir / f"{ISO_PREFIX}robot.c"), "-o", str(obj)], log, f"compiling {ISO_PREFIX}robot.c")
        objects.append(str(obj))
        run_logged(["g++", "-std=c++17", *flags, f"-I{c_dir}", f"-I{iso_dir}", f"-I{HERE}", f"-I{WORK}", str(HARNESS),
                    *objects, str(pin_obj), *link, "-lm", "-o", str(exe)], log, f"building the {name} harness")
    return exe


def iso_copy(c_dir: Path) -> Path:
    """A copy of ``h8_robot.c``/``.h`` with every ``h8_`` name renamed ``h8iso_`` (and the
    include guard), so that the harness links it beside the original: the same code compiled
    with another contraction setting, timed in the same run."""
    out = WORK / "iso"
    out.mkdir(parents=True, exist_ok=True)
    for suffix in ("c", "h"):
        text = (c_dir / f"h8_robot.{suffix}").read_text()
        text = re.sub(r"\bh8_", ISO_PREFIX, text).replace("H8_ROBOT_H", ISO_PREFIX.upper() + "ROBOT_H")
        (out / f"{ISO_PREFIX}robot.{suffix}").write_text(text)
    return out


ALGORITHMS = ("forwardKinematics", "updateFramePlacement", "computeFrameJacobian", "computeJointJacobians", "rnea")


def pinocchio_imports(exe: Path) -> tuple[list[str], int]:
    """What ``exe`` takes from a shared Pinocchio library (its undefined dynamic symbols): the
    timed algorithms by name, and the number of all Pinocchio symbols."""
    if not shutil.which("nm"):
        raise BenchError("nm not found on PATH (binutils): needed to check what links Pinocchio")
    out = subprocess.run(["nm", "-C", "--undefined-only", str(exe)], capture_output=True, text=True).stdout
    lines = [line for line in out.splitlines() if "pinocchio::" in line]
    algorithms = [name for name in ALGORITHMS if any(re.search(rf"pinocchio::(impl::)?{name}<", l) for l in lines)]
    return algorithms, len(lines)


def needed_libraries(exe: Path) -> list[str]:
    if not shutil.which("readelf"):
        return []
    out = subprocess.run(["readelf", "-d", str(exe)], capture_output=True, text=True).stdout
    return re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", out)


def quietest_core(sample: float = 0.5) -> int:
    """The allowed CPU with the most idle time over ``sample`` seconds (/proc/stat), else the last."""
    allowed = sorted(os.sched_getaffinity(0))

    def idle() -> dict:
        values = {}
        for line in Path("/proc/stat").read_text().splitlines():
            parts = line.split()
            if re.fullmatch(r"cpu\d+", parts[0]):
                values[int(parts[0][3:])] = int(parts[4]) + int(parts[5])   # idle + iowait
        return values
    try:
        before = idle()
        time.sleep(sample)
        after = idle()
        return max(allowed, key=lambda c: (after.get(c, 0) - before.get(c, 0), c))
    except (OSError, ValueError, IndexError):
        return allowed[-1]


def run_harness(exe: Path, core: int, seconds: float) -> dict:
    command = ["taskset", "-c", str(core), str(exe), f"{seconds:g}"]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode:
        raise BenchError(f"{exe.name} failed with status {result.returncode}: {result.stderr.strip()[:200]}")
    cases, agree, ratios, build = {}, {}, {}, "?"
    for line in result.stdout.splitlines():
        parts = line.split()
        if parts and parts[0] == "case":
            cases[parts[1]] = dict(batches=int(parts[2]), calls=int(parts[3]),
                                   **dict(zip(["median", "q1", "q3", "min", "max"], map(float, parts[4:9]))))
        elif parts and parts[0] == "build":
            build = " ".join(parts[1:])
        elif parts and parts[0] == "ratio":
            ratios[parts[1]] = tuple(map(float, parts[2:5]))
        elif parts and parts[0] == "agree":
            agree[parts[1]] = float(parts[2])
    for name, error in agree.items():
        if not error < 1e-9:
            raise BenchError(f"{exe.name}: hybrid8 and Pinocchio disagree on {name} ({error:.3g}): "
                             "the timings would compare different work")
    return {"cases": cases, "agree": agree, "ratios": ratios, "build": build}


def instruction_counts(exe: Path, calls: int = 400) -> dict:
    """Instructions per call of each case under callgrind: (Ir(calls) - Ir(0)) / calls."""
    def total(name: str, n: int) -> int:
        out = exe.parent / "callgrind.out"
        result = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe),
                                 "count", name, str(n)], capture_output=True, text=True)
        match = re.search(r"Collected : (\d+)", result.stderr)
        if not match:
            raise BenchError(f"callgrind failed on {name}: {result.stderr.strip()[-200:]}")
        return int(match.group(1))
    base = total("none", 0)
    counts = {}
    for case, *_ in C_FIGURES:
        for side in ("hybrid8", "pinocchio"):
            if (case.startswith("ik") or case.startswith("hybrid_")) and side == "pinocchio":
                continue
            counts[f"{case}/{side}"] = (total(f"{case}/{side}", calls) - base) / calls
    return counts


# ----------------------------------------------------------------------------------------------
# The NumPy side


def lambdified(program):
    """``sympy.lambdify(..., cse=True)`` of a Program's outputs, every intermediate symbol
    substituted (the same expressions the generator prints, handed over as one expression per
    output). Sqrt -> sqrt(max(arg, 0)); Normalize -> (x, y) / |(x, y)| (no singular fallback);
    CosSin -> cos, sin; Piecewise -> where (NumPy 2's ``select`` refuses lambdify's scalar True
    condition); Require and Check dropped (lambdify returns no status); optional inputs (f_tool)
    fixed at zero. Substitution runs unevaluated (SymPy's automatic simplification of the
    substituted trees would take minutes and change nothing of what is computed).
    Returns (function of one (size, n) array per remaining input, names of those inputs, the
    number of outputs)."""
    import sympy as sp
    where = sp.Function("where3")
    clamped_sqrt = sp.Function("clamped_sqrt")

    def fold(*pieces):
        otherwise = pieces[-1][1] == sp.true
        result = pieces[-1][0] if otherwise else sp.nan
        for expr, condition in reversed(pieces[:-1] if otherwise else pieces):
            result = where(condition, expr, result)
        return result

    values = {}
    for array in program.inputs:
        if array.optional:
            values.update({s: sp.S.Zero for s in array.symbols()})

    def sub(expr):
        expr = sp.sympify(expr)
        if expr.has(sp.Piecewise):
            expr = expr.replace(sp.Piecewise, fold)
        with sp.evaluate(False):
            return expr.xreplace(values)

    outputs = {a.name: [None] * a.size for a in program.outputs}
    for step in program.steps:
        kind = type(step).__name__
        if kind == "Let":
            values[step.symbol] = sub(step.expr)
        elif kind == "Sqrt":
            values[step.symbol] = clamped_sqrt(sub(step.arg))
        elif kind == "Normalize":
            x, y = sub(step.x), sub(step.y)
            with sp.evaluate(False):
                norm = sp.sqrt(x**2 + y**2)
                values[step.cos], values[step.sin] = x / norm, y / norm
        elif kind == "CosSin":                     # cos and sin of several angles at once
            for angle, c, s in zip(step.angles, step.cos, step.sin):
                angle = sub(angle)
                values[c], values[s] = sp.cos(angle), sp.sin(angle)
        elif kind == "Output":
            outputs[step.array][step.index] = sub(step.expr)
        elif kind not in ("Require", "Check"):
            raise BenchError(f"lambdify of {program.name}: step type {kind} not handled")
    inputs = [a for a in program.inputs if not a.optional]
    flat = [e for a in program.outputs for e in outputs[a.name]]
    modules = [{"where3": lambda c, a, b: np.where(c, a, b), "clamped_sqrt": lambda x: np.sqrt(np.maximum(x, 0.0)),
                "angle_plus_pi": lambda x: np.where(x > 0, x - np.pi, x + np.pi),
                "pi_minus_angle": lambda x: np.where(x >= 0, np.pi - x, -np.pi - x)}, "numpy"]
    function = sp.lambdify([a.symbols() for a in inputs], flat, modules=modules, cse=True)
    return function, [a.name for a in inputs], len(flat)


def chunked(function, size: int):
    """Evaluate ``function`` over (n, k) input arrays in CHUNK-row chunks into an (n, size) array."""
    def evaluate(*arrays):
        n = arrays[0].shape[0]
        out = np.empty((n, size))
        with np.errstate(all="ignore"):
            for start in range(0, n, CHUNK):
                stop = min(start + CHUNK, n)
                values = function(*[a[start:stop].T for a in arrays])
                for k, value in enumerate(values):
                    out[start:stop, k] = value
        return out
    return evaluate


def thread_seconds(call) -> float:
    start = time.thread_time()
    call()
    return time.thread_time() - start


def numpy_modules(folder: str | None):
    """(kinematics, dynamics): hybrid8.generated's, or the two modules of ``folder`` (they
    import only numpy), e.g. an older commit's generated/python for before/after figures."""
    if folder is None:
        from hybrid8.generated import dynamics, kinematics
        return kinematics, dynamics
    import importlib.util
    loaded = []
    for name in ("kinematics", "dynamics"):
        path = Path(folder) / f"{name}.py"
        if not path.is_file():
            raise BenchError(f"--numpy-dir {folder}: no {name}.py there")
        spec = importlib.util.spec_from_file_location(f"bench_numpy_{name}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        loaded.append(module)
    return tuple(loaded)


def warm_memory(count: int) -> float:
    """Touch, once, as much memory as the NumPy runs hold at a time (inputs, the largest
    result and the work buffers: under 600 bytes per configuration; 1 KiB touched), then
    free it; returns the seconds it took. On this project's VM the first touch of memory that
    the guest has not used since boot costs the hypervisor about 1.3 ms per MB (a 320 MB fill:
    0.42 s the first time, 0.02 s after), charged as system time to whichever side of the
    comparison happens to receive such pages; freed pages are handed out again, so after this
    both sides fault only pages the guest has touched."""
    start = time.perf_counter()
    blocks = [np.ones(count * 16) for _ in range(8)]               # 8 x 16 doubles per configuration
    del blocks
    return time.perf_counter() - start


def run_numpy(count: int, repeats: int, latency_calls: int = 300, numpy_dir: str | None = None,
              all_cores: set | None = None) -> dict:
    os.environ["HYBRID8_THREADS"] = "1"      # thread CPU time measures one thread's work
    kin, dyn = numpy_modules(numpy_dir)
    warmed = warm_memory(count)
    from hybrid8.kinematics import arm_of, serial_fk_program
    from hybrid8.rnea import serial_rnea_program
    from hybrid8.robot import load_robot
    from hybrid8.serial_ik import serial_ik5_program

    robot = load_robot()
    rng = np.random.default_rng(20261215)
    theta = rng.uniform(-np.pi, np.pi, (count, 5))
    dtheta = rng.uniform(-2.0, 2.0, (count, 5))
    ddtheta = rng.uniform(-5.0, 5.0, (count, 5))
    base_acc = rng.uniform(-3.0, 3.0, (count, 3))
    T = kin.serial_fk(theta)
    point, axis = np.ascontiguousarray(T[:, :3, 3]), np.ascontiguousarray(T[:, :3, 0])
    del T
    progress("lambdify of the project's Programs (serial_fk, serial_ik5, serial_rnea) ...")
    start = time.perf_counter()
    lam = {}
    for name, program in (("fk", serial_fk_program(arm_of(robot))), ("ik5_8", serial_ik5_program(arm_of(robot))),
                          ("rnea", serial_rnea_program(robot))):
        function, names, size = lambdified(program)
        lam[name] = (chunked(function, size), names)
    lambdify_seconds = time.perf_counter() - start
    data = {"theta": theta, "dtheta": dtheta, "ddtheta": ddtheta, "base_acc": base_acc, "point": point, "axis": axis}

    generated = {"fk": lambda: kin.serial_fk(theta), "ik5_8": lambda: kin.serial_ik5(point, axis),
                 "rnea": lambda: dyn.serial_rnea(theta, dtheta, ddtheta, base_acc)}
    lambdify = {name: (lambda f=f, names=names: f(*[data[n] for n in names])) for name, (f, names) in lam.items()}

    # Do both compute the same thing? (on the first chunk)
    m = CHUNK
    agree = {}
    fk_l = lam["fk"][0](theta[:m])
    agree["fk"] = float(np.abs(kin.serial_fk(theta[:m]).reshape(m, 16) - fk_l).max())
    ik_g, ik_status = kin.serial_ik5(point[:m], axis[:m])
    ik_l = lam["ik5_8"][0](point[:m], axis[:m]).reshape(m, 8, 5)
    ok = ik_status == 0
    agree["ik5_8"] = float(np.abs(np.angle(np.exp(1j * (ik_g[ok] - ik_l[ok])))).max())
    tau_g, fbase_g, _ = dyn.serial_rnea(theta[:m], dtheta[:m], ddtheta[:m], base_acc[:m])
    rn_l = lam["rnea"][0](theta[:m], dtheta[:m], ddtheta[:m], base_acc[:m])
    both = np.concatenate([tau_g, fbase_g], axis=1)
    agree["rnea"] = float(np.abs(both - rn_l).max() / np.abs(both).max())

    runs = {("generated", k): v for k, v in generated.items()}
    runs.update({("lambdify", k): v for k, v in lambdify.items()})
    compiled_note = None
    try:                                  # `from hybrid8 import compiled` (a lazy attribute of hybrid8)
        from hybrid8 import compiled
    except ImportError:
        compiled = None
    if compiled is not None:
        try:
            ck, cd = compiled.kinematics, compiled.dynamics
            ck.serial_fk(theta[:4]), ck.serial_ik5(point[:4], axis[:4])       # builds on first use
            cd.serial_rnea(theta[:4], dtheta[:4], ddtheta[:4], base_acc[:4])
            runs[("compiled", "fk")] = lambda: ck.serial_fk(theta)
            runs[("compiled", "ik5_8")] = lambda: ck.serial_ik5(point, axis)
            runs[("compiled", "rnea")] = lambda: cd.serial_rnea(theta, dtheta, ddtheta, base_acc)
            c_fk = ck.serial_fk(theta[:m])
            agree["compiled fk"] = float(np.abs(np.asarray(c_fk) - kin.serial_fk(theta[:m])).max())
            c_tau = cd.serial_rnea(theta[:m], dtheta[:m], ddtheta[:m], base_acc[:m])[0]
            agree["compiled rnea"] = float(np.abs(np.asarray(c_tau) - tau_g).max() / np.abs(tau_g).max())
        except Exception as error:        # report, do not hide: the table says why
            compiled_note = f"`hybrid8.compiled` present but failed: {type(error).__name__}: {error}"[:300]
    else:
        compiled_note = "`hybrid8.compiled` does not exist (yet) in this tree"

    progress(f"NumPy at {count:,} configurations, {repeats} interleaved repeats ...")
    seconds = {key: [] for key in runs}
    order = list(runs)
    # a new order every run (printed): a fixed seed repeated one order, and a position effect
    # (what ran and was freed just before) with it
    shuffle_seed = int.from_bytes(os.urandom(4), "little")
    shuffle = random.Random(shuffle_seed)
    for _ in range(repeats):
        shuffle.shuffle(order)
        for key in order:
            seconds[key].append(thread_seconds(runs[key]))
    rates = {key: sorted(count / s for s in values) for key, values in seconds.items()}
    # the thread rows above are one thread's CPU time (HYBRID8_THREADS=1, set by main); the
    # batch split over every core is measured in wall time, interleaved with one thread
    threaded = {}
    if ("compiled", "fk") in runs:
        pinned = os.sched_getaffinity(0)
        os.sched_setaffinity(0, all_cores or pinned)          # the one-core pin lifted
        cores = len(os.sched_getaffinity(0))
        walls = {(case, k): [] for case in ("fk", "rnea") for k in sorted({1, cores})}
        try:
            for _ in range(repeats):
                for case, k in walls:
                    os.environ["HYBRID8_THREADS"] = str(k)
                    start = time.perf_counter()
                    runs[("compiled", case)]()
                    walls[(case, k)].append(time.perf_counter() - start)
        finally:
            os.environ["HYBRID8_THREADS"] = "1"
            os.sched_setaffinity(0, pinned)
        threaded = {"cores": cores, "rates": {key: sorted(count / s for s in v) for key, v in walls.items()}}

    # One configuration per call (1-D inputs), median over batches of calls.
    single = {"fk": lambda: kin.serial_fk(theta[0]), "ik5_8": lambda: kin.serial_ik5(point[0], axis[0]),
              "rnea": lambda: dyn.serial_rnea(theta[0], dtheta[0], ddtheta[0], base_acc[0])}
    if ("compiled", "fk") in runs:
        single.update({"compiled fk": lambda: ck.serial_fk(theta[0]),
                       "compiled ik5_8": lambda: ck.serial_ik5(point[0], axis[0]),
                       "compiled rnea": lambda: cd.serial_rnea(theta[0], dtheta[0], ddtheta[0], base_acc[0])})
    latency = {}
    for name, call in single.items():
        call()
        per_call = []
        for _ in range(15):
            start = time.thread_time()
            for _ in range(latency_calls):
                call()
            per_call.append((time.thread_time() - start) / latency_calls)
        per_call.sort()
        latency[name] = (per_call[len(per_call) // 2], per_call[0], per_call[-1])
    return {"rates": rates, "latency": latency, "agree": agree, "compiled_note": compiled_note,
            "threaded": threaded,
            "lambdify_seconds": lambdify_seconds, "count": count, "repeats": repeats, "warmed": warmed,
            "shuffle_seed": shuffle_seed}


# ----------------------------------------------------------------------------------------------
# The table


def verdict(ok: bool) -> str:
    return "**pass**" if ok else "**miss**"


def ns_cell(c: dict) -> str:
    return f"{c['median']:.1f} ({c['q1']:.1f}–{c['q3']:.1f}; {c['min']:.1f}–{c['max']:.1f})"


def machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, Linux {platform.release()}"


def git_state() -> str:
    try:
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no", "--",
                                "generated"], capture_output=True, text=True).stdout.strip()
        return head + (" (generated/ modified)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def table(info: dict, header_run: dict, wheel_run: dict | None, numpy: dict | None, counts: dict | None) -> str:
    lines = [f"# Benchmark results ({info['date']})", "",
             f"- machine: {info['machine']}; pinned to CPU {info['core']} (`taskset`, the idler of the allowed "
             f"CPUs); load average (1 min) {info['load'][0]:.1f} at the start, {info['load'][1]:.1f} at the end",
             f"- compiler: `{info['gcc']}` (C, `-std=c99`) and `{info['gxx']}` (C++, `-std=c++17`); flags "
             f"`{' '.join(info['flags'])}` on both sides" + (" (GCC's defaults then contract a*b+c into FMA in the C++ "
             "but not in ISO C: Pinocchio gets fused multiply-adds, the generated C does not, its `H8_USE_FMA` "
             "option aside)" if "-ffp-contract" not in " ".join(info['flags']) else
             " (`-ffp-contract=fast`, GCC's default in C++ but not in ISO C: both sides may fuse a*b + c)")
             + (f"; the generated C also `{' '.join(info['c_extra'])}`" if info['c_extra'] else ""),
             f"- Pinocchio {info['pinocchio']} from the `pin` wheel's headers, Eigen {info['eigen']} (`cmeel-eigen`), "
             f"Boost defines of Pinocchio's CMake export `{' '.join(BOOST_DEFINES)}`; no "
             f"`PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION`; executable links {', '.join(info['needed']) or '?'} "
             "(no Pinocchio library)",
             f"- tree: {info['git']}" + (f", generated C from `{C_DIR}`" if C_DIR else "") + f"; Python {platform.python_version()}, NumPy {np.__version__}, SymPy {info['sympy']}",
             f"- C: ns per call, median (quartiles; min–max) over {info['batches']} interleaved batches of about "
             f"2 ms of thread CPU time per case ({info['seconds']:g} s of wall time for this build); 256 random states, joint "
             "angles over ±180°", ""]
    cases = header_run["cases"]
    lines += ["Ratio: Pinocchio's time over ours, median (quartiles) over the rounds, each round's two "
              "batches run back to back.", "","## Generated C against Pinocchio compiled from its headers (same compiler, same flags)", "",
              "| figure | hybrid8 C (ns) | Pinocchio, headers (ns) | ratio | target | |", "|---|---|---|---|---|---|"]
    for case, label, kind, target in C_FIGURES:
        ours = cases[f"{case}/hybrid8"]
        theirs = cases.get(f"{case}/pinocchio")
        if kind == "ratio":
            ratio, q1, q3 = header_run["ratios"][case]
            lines.append(f"| {label} | {ns_cell(ours)} | {ns_cell(theirs)} | {ratio:.2f}x ({q1:.2f}–{q3:.2f}) | "
                         f"≥ {target:g}x | {verdict(ratio >= target)} |")
        else:
            lines.append(f"| {label} | {ns_cell(ours)} | — | — | ≤ {target:g} ns | {verdict(ours['median'] <= target)} |")
    iso = [f for f in info["flags"] if not f.startswith("-ffp-contract")] + [ISO_FLAG]
    lines += ["", f"The same generated C compiled without contraction (`{' '.join(iso)}`, ISO C's default and the "
              "generated CMake build's without `H8_USE_FMA`), timed in the same rounds against the same Pinocchio "
              "batches (for reference; the targets are the rows above):", "",
              "| figure | hybrid8 C, no contraction (ns) | ratio |", "|---|---|---|"]
    for case, label, kind, _ in C_FIGURES:
        ours = cases.get(f"{case}/hybrid8-iso")
        if ours is None:
            continue
        cell = "—"
        if kind == "ratio" and f"{case}-iso" in header_run["ratios"]:
            ratio, q1, q3 = header_run["ratios"][f"{case}-iso"]
            cell = f"{ratio:.2f}x ({q1:.2f}–{q3:.2f})"
        lines.append(f"| {label} | {ns_cell(ours)} | {cell} |")
    agree = header_run["agree"]
    lines += ["", f"Both sides agree (max abs difference over the 256 states): FK {agree['fk']:.1e}, Jacobian "
              f"{agree['jacobian']:.1e}, RNEA tau {agree['rnea_tau']:.1e} and base force {agree['rnea_force']:.1e} "
              "(relative); mass matrix {:.1e}, gravity {:.1e}, forward dynamics {:.1e}, regressor (the base "
              "columns against the same standard columns) {:.1e} (relative to the largest |value|). The dynamics "
              "rows compare the arm on a still platform (Pinocchio's 5-joint fixed-base model, the robot file's "
              "gravity), the quantity `h8_serial_mass_matrix`, `h8_serial_gravity`, `h8_serial_forward_dynamics` "
              "(base_acc = 0) and `h8_serial_regressor` compute; `computeJointTorqueRegressor` fills 50 standard "
              "columns where `h8_serial_regressor` computes the 31 base ones.".format(
                  agree["mass_matrix"], agree["gravity"], agree["forward_dynamics"], agree["regressor"])]
    if wheel_run:
        w = wheel_run["cases"]
        lines += ["", "## For reference only: Pinocchio's precompiled wheel library (`libpinocchio_default`)", "",
                  f"The same harness with `{' '.join(WHEEL_DEFINES)}`, linked to the wheel's library (compiled by "
                  "the wheel's builders with their own flags, not ours); the executable takes "
                  f"{', '.join(f'`{n}`' for n in info['wheel_imports'][0])} (and {info['wheel_imports'][1]} Pinocchio "
                  "symbols in all, with model and data construction) from the library; the rest is inlined from the headers. "
                  "Not the comparison of the targets.", "",
                  "| figure | hybrid8 C (ns) | Pinocchio, wheel library (ns) | ratio |", "|---|---|---|---|"]
        for case, label, kind, _ in C_FIGURES:
            if kind == "ratio":
                ours, theirs = w[f"{case}/hybrid8"], w[f"{case}/pinocchio"]
                ratio, q1, q3 = wheel_run["ratios"][case]
                lines.append(f"| {label} | {ns_cell(ours)} | {ns_cell(theirs)} | {ratio:.2f}x ({q1:.2f}–{q3:.2f}) |")
    if counts:
        lines += ["", "## Instructions per call (callgrind, `-O3 -march=x86-64-v3 -DNDEBUG` headers-only build)", "",
                  "| figure | hybrid8 C | Pinocchio, headers | ratio |", "|---|---|---|---|"]
        for case, label, kind, _ in C_FIGURES:
            ours = counts[f"{case}/hybrid8"]
            theirs = counts.get(f"{case}/pinocchio")
            lines.append(f"| {label} | {ours:.0f} | {theirs:.0f} | {theirs / ours:.2f}x |" if theirs
                         else f"| {label} | {ours:.0f} | — | — |")
    if numpy:
        r, n = numpy["rates"], numpy["count"]
        mcell = lambda v: f"{np.median(v) / 1e6:.2f} ({v[0] / 1e6:.2f}–{v[-1] / 1e6:.2f})"
        lines += ["", f"## NumPy at {n:,} configurations (one core, thread CPU time, median (min–max) of "
                  f"{numpy['repeats']} interleaved runs, M configurations/s)", "",
                  "| figure | `hybrid8.generated` | `lambdify(cse=True)`, 8192-row chunks | ratio | target | |",
                  "|---|---|---|---|---|---|"]
        for case, label, target in (("fk", "tool FK", "≥ 5 M/s and ≥ 1.5x lambdify"),
                                    ("ik5_8", "IK, all 8 branches", "≥ 2 M/s"), ("rnea", "RNEA", "≥ 2 M/s")):
            g, l = r[("generated", case)], r[("lambdify", case)]
            rate, ratio = np.median(g), np.median(g) / np.median(l)
            ok = rate >= (5e6 if case == "fk" else 2e6) and (ratio >= 1.5 if case == "fk" else True)
            lines.append(f"| {label} | {mcell(g)} | {mcell(l)} | {ratio:.2f}x | {target} | {verdict(ok)} |")
        lines += ["", "| one configuration per call | µs per call, median (min–max) | target | |", "|---|---|---|---|"]
        for case, label in (("fk", "tool FK"), ("ik5_8", "IK, all 8 branches"), ("rnea", "RNEA")):
            med, lo, hi = numpy["latency"][case]
            lines.append(f"| {label} | {med * 1e6:.1f} ({lo * 1e6:.1f}–{hi * 1e6:.1f}) | ≤ 15 µs | "
                         f"{verdict(med <= 15e-6)} |")
        for case, label in (("fk", "tool FK"), ("ik5_8", "IK, all 8 branches"), ("rnea", "RNEA")):
            if f"compiled {case}" in numpy["latency"]:
                med, lo, hi = numpy["latency"][f"compiled {case}"]
                lines.append(f"| {label}, `hybrid8.compiled` | {med * 1e6:.1f} ({lo * 1e6:.1f}–{hi * 1e6:.1f}) | — | |")
        a = numpy["agree"]
        lines += ["", f"lambdify and the generated NumPy agree on the first chunk: FK {a['fk']:.1e}, IK angles "
                  f"{a['ik5_8']:.1e} rad, RNEA {a['rnea']:.1e} (relative). lambdify gets no input checks and no "
                  f"statuses, f_tool = 0 folded in; building the three took {numpy['lambdify_seconds']:.1f} s. "
                  f"Before the runs, {numpy['count'] * 1024 / 2**30:.2g} GiB were touched once and freed "
                  f"({numpy['warmed']:.2f} s; `warm_memory`: the VM's first touch of fresh memory is "
                  f"charged to whichever run receives it). Order of the runs: shuffled by `random.Random({numpy['shuffle_seed']})`.", "",
                  "## `hybrid8.compiled` (batch entry points in C, called from NumPy)", ""]
        if ("compiled", "fk") in r:
            lines += ["| figure | M configurations/s, median (min–max) | target | |", "|---|---|---|---|"]
            for case, label, target in (("fk", "tool FK", 20e6), ("ik5_8", "IK, all 8 branches", None),
                                        ("rnea", "RNEA", 5e6)):
                v = r[("compiled", case)]
                lines.append(f"| {label} | {mcell(v)} | " + (f"≥ {target / 1e6:g} M/s | "
                             f"{verdict(np.median(v) >= target)} |" if target else "— | |"))
            t = numpy.get("threaded")
            if t:
                k = t["cores"]
                lines += ["", f"Split over every core ({k} here, `os.sched_getaffinity`; wall time of the same "
                          f"{numpy['count']:,}-state batches, interleaved with one thread):", "",
                          "| figure | 1 thread, M/s (wall) | all cores, M/s (wall) | ratio | target | |",
                          "|---|---|---|---|---|---|"]
                for case, label in (("fk", "tool FK"), ("rnea", "RNEA")):
                    one, every = t["rates"][(case, 1)], t["rates"][(case, k)]
                    ratio = np.median(every) / np.median(one)
                    target = 0.9 * k
                    lines.append(f"| {label} | {mcell(one)} | {mcell(every)} | {ratio:.2f}x | "
                                 f"≥ {target:.2g}x | {verdict(ratio >= target)} |")
            if "compiled fk" in a:
                lines += ["", f"Against `hybrid8.generated` on the first chunk: FK {a['compiled fk']:.1e}, RNEA tau "
                          f"{a['compiled rnea']:.1e} (relative)."]
        else:
            lines.append(f"Not measured: {numpy['compiled_note']}.")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="The fair benchmark (issue 9): generated C against Pinocchio "
                                     "from its headers, NumPy against lambdify; writes validate/bench/RESULTS.md")
    parser.add_argument("--seconds", type=float, default=30.0,
                        help="wall seconds of the headers-only C run (the wheel run gets half); default 30")
    parser.add_argument("--flags", help=f"compiler flags of both sides instead of '{' '.join(FLAGS)}' "
                        "(Pinocchio is then compiled again, once)")
    parser.add_argument("--c-flags", help="extra flags for the generated C only, e.g. -DH8_USE_FMA (stated in the table)")
    parser.add_argument("--c-dir", help="benchmark this folder of generated C (prefix h8_, the embedded robot) "
                        "instead of the tree's, e.g. an older commit's for before/after figures")
    parser.add_argument("--numpy-dir", help="benchmark the NumPy modules kinematics.py and dynamics.py of this "
                        "folder instead of hybrid8.generated, e.g. an older commit's generated/python")
    parser.add_argument("--numpy-count", type=int, default=1_000_000, help="configurations per NumPy run")
    parser.add_argument("--repeats", type=int, default=5, help="NumPy runs per figure (median); default 5")
    parser.add_argument("--no-wheel", action="store_true", help="skip the wheel-library build")
    parser.add_argument("--no-numpy", action="store_true", help="skip the NumPy side")
    parser.add_argument("--instructions", action="store_true", help="add callgrind instruction counts")
    parser.add_argument("--no-write", action="store_true", help=f"print only, do not write {RESULTS.name}")
    args = parser.parse_args(argv)
    try:
        return run(args)
    except BenchError as error:
        print(f"validate/bench/run.py: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("validate/bench/run.py: interrupted", file=sys.stderr)
        return 2


def run(args) -> int:
    import sympy

    from hybrid8.robot import load_robot
    for tool in ("gcc", "g++", "taskset"):
        if not shutil.which(tool):
            raise BenchError(f"{tool} not found on PATH")
    if args.seconds <= 0 or args.numpy_count < CHUNK or args.repeats < 1:
        raise BenchError("--seconds must be > 0, --numpy-count >= 8192, --repeats >= 1")
    if args.instructions and not shutil.which("valgrind"):
        raise BenchError("--instructions needs valgrind")
    began = time.perf_counter()
    load_start = os.getloadavg()[0]
    include = cmeel_include()
    WORK.mkdir(parents=True, exist_ok=True)
    (WORK / "bench_model.h").write_text(model_header(load_robot()))
    global C_DIR
    if args.c_dir:
        C_DIR = Path(args.c_dir).resolve()
        if not (C_DIR / "h8_robot.h").is_file():
            raise BenchError(f"--c-dir {args.c_dir}: no h8_robot.h there")
    flags = args.flags.split() if args.flags else FLAGS
    c_extra = args.c_flags.split() if args.c_flags else []
    tag = "" if flags == FLAGS else "_" + hashlib.sha256(" ".join(flags).encode()).hexdigest()[:8]
    builds = [("headers" + tag, flags, False)]
    if not args.no_wheel:
        builds.append(("wheel" + tag, flags, True))
    if args.instructions:
        builds.append(("headers_v3", COUNT_FLAGS, False))
    progress("building the C harnesses (Pinocchio's side cached when nothing changed) ...")
    with ThreadPoolExecutor(max_workers=2) as pool:
        exes = dict(zip([b[0] for b in builds], pool.map(lambda b: build_harness(b[0], b[1], b[2], include, c_extra), builds)))
    needed = needed_libraries(exes["headers" + tag])
    if any("pinocchio" in lib for lib in needed) or pinocchio_imports(exes["headers" + tag])[1]:
        raise BenchError(f"the headers-only harness links a Pinocchio library: {needed}, "
                         f"{pinocchio_imports(exes['headers' + tag])}")
    wheel_imports = pinocchio_imports(exes["wheel" + tag]) if "wheel" + tag in exes else ([], 0)
    core = quietest_core()
    progress(f"timing C, Pinocchio from headers, {args.seconds:g} s on CPU {core} ...")
    header_run = run_harness(exes["headers" + tag], core, args.seconds)
    if header_run["build"] != "headers":
        raise BenchError(f"{exes['headers' + tag].name} reports a {header_run['build']} build")
    wheel_run = None
    if not args.no_wheel:
        progress(f"timing C, Pinocchio wheel library, {args.seconds / 2:g} s ...")
        wheel_run = run_harness(exes["wheel" + tag], core, args.seconds / 2)
        if wheel_run["build"] != "wheel library" or not wheel_imports[0]:
            raise BenchError(f"{exes['wheel' + tag].name}: not a wheel-library build ({wheel_run['build']}, "
                             f"imports {wheel_imports})")
    counts = None
    if args.instructions:
        progress("callgrind instruction counts ...")
        counts = instruction_counts(exes["headers_v3"])
    numpy = None
    if not args.no_numpy:
        affinity = os.sched_getaffinity(0)
        os.sched_setaffinity(0, {core})
        try:
            numpy = run_numpy(args.numpy_count, args.repeats, numpy_dir=args.numpy_dir, all_cores=affinity)
        finally:
            os.sched_setaffinity(0, affinity)
    info = {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "machine": machine(), "core": core, "gcc": compiler_version("gcc"), "gxx": compiler_version("g++"),
            "pinocchio": header_version(include / "pinocchio/config.hpp", ["PINOCCHIO_VERSION"]),
            "eigen": header_version(include / "eigen3/Eigen/src/Core/util/Macros.h",
                                    ["EIGEN_WORLD_VERSION", "EIGEN_MAJOR_VERSION", "EIGEN_MINOR_VERSION"]),
            "needed": needed, "wheel_imports": wheel_imports, "git": git_state(), "sympy": sympy.__version__, "seconds": args.seconds,
            "flags": flags, "c_extra": c_extra, "load": (load_start, os.getloadavg()[0]),
            "batches": min(c["batches"] for c in header_run["cases"].values())}
    text = table(info, header_run, wheel_run, numpy, counts)
    command = " ".join(["python3 validate/bench/run.py", *sys.argv[1:]]) if Path(sys.argv[0]).name == "run.py" \
        else "python3 validate/bench/run.py"
    text += f"\nThe whole run took {time.perf_counter() - began:.0f} s (`{command}`).\n"
    print(text)
    if not args.no_write:
        from hybrid8.generator.files import atomic_write
        atomic_write(RESULTS, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
