"""Benchmarks, run on demand: ``python3 validate/bench/run.py [--write-readme]``.

1. Generated C against Pinocchio's C++ (same compiler family, same flags, same model built from
   the same robot file, the arm's base as three prismatic joints): tool FK, 6x5 Jacobian, RNEA
   with base motion, closed-form IK (all branches) against damped-least-squares IK (one branch).
2. Generated C, double against float (-DH8_FLOAT), our functions alone.
3. Generated NumPy over 1e6 configurations against a Python loop over Pinocchio calls.
4. Operation counts before and after CSE.

Medians of interleaved repetitions in one run; the machine has 2 cores and is noisy, so
ratios of medians measured side by side are what to quote. Needs g++, the ``pin`` wheel and
``cmeel-eigen`` (``pip install cmeel-eigen``) for part 1.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import platform
import re
import subprocess
import sys
import shutil
import sysconfig
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "validate"))

FLAGS = ["-O3", "-march=native"]
COUNT_FLAGS = ["-O3", "-march=x86-64-v3"]
# The pin wheel's library is built for baseline x86-64: keep Eigen's alignment at 16 bytes.
EIGEN_DEFINES = ["-DEIGEN_MAX_ALIGN_BYTES=16", "-DEIGEN_MAX_STATIC_ALIGN_BYTES=16",
                 "-DEIGEN_MALLOC_ALREADY_ALIGNED=1"]
PIN_DEFINES = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
               "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
               "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"]


def model_header(robot) -> str:
    s = robot.serial
    rows = [(0.0, 0.0, 0.0), (np.pi / 2, 0.0, 0.0), (0.0, s.L1, 0.0), (np.pi / 2, 0.0, s.L2), (np.pi / 2, 0.0, 0.0)]
    lines = ["/* written by validate/bench/run.py from the robot file */",
             f"static const double GRAVITY[3] = {{{', '.join(map(repr, robot.gravity))}}};",
             f"static const double L0 = {s.L0!r}, L3 = {s.L3!r};",
             "static const double DH[5][3] = {" + ", ".join("{%r, %r, %r}" % r for r in rows) + "};",
             "static const double MASS[5] = {" + ", ".join(repr(l.mass) for l in s.links) + "};",
             "static const double COM[5][3] = {" + ", ".join("{%r, %r, %r}" % l.com for l in s.links) + "};",
             "static const double INERTIA[5][6] = {" + ", ".join("{" + ", ".join(map(repr, l.inertia)) + "}" for l in s.links) + "};",
             "static const double LIMIT_LO[5] = {" + ", ".join(repr(float(np.radians(l.limits[0]))) for l in s.links) + "};",
             "static const double LIMIT_HI[5] = {" + ", ".join(repr(float(np.radians(l.limits[1]))) for l in s.links) + "};"]
    return "\n".join(lines) + "\n"


def cmeel_prefix() -> Path:
    return Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"


def run_pinocchio_bench(robot, work: Path, repetitions: int) -> dict:
    prefix = cmeel_prefix()
    (work / "bench_model.h").write_text(model_header(robot))
    includes = [f"-I{prefix / 'include'}", f"-I{prefix / 'include/eigen3'}", f"-I{ROOT / 'generated/c'}", f"-I{work}"]

    def build(name, flags):
        exe = work / f"pinocchio_bench_{name}"
        key = hashlib.sha256("\0".join([" ".join(flags), (work / "bench_model.h").read_text(),
                                         (ROOT / "generated/c/h8_robot.c").read_text(),
                                         (ROOT / "generated/c/h8_robot.h").read_text(),
                                         (ROOT / "validate/bench/pinocchio_bench.cpp").read_text()]).encode()).hexdigest()
        stamp = work / f"pinocchio_bench_{name}.sha256"
        if exe.exists() and stamp.exists() and stamp.read_text() == key:
            return exe                      # same sources, same flags: reuse the build
        c_obj = work / f"h8_robot_{name}.o"
        subprocess.run(["gcc", "-std=c99", *flags, "-c", str(ROOT / "generated/c/h8_robot.c"), "-o", str(c_obj)], check=True)
        start = time.perf_counter()
        subprocess.run(["g++", "-std=c++17", *flags, *EIGEN_DEFINES, *PIN_DEFINES, *includes,
                        str(ROOT / "validate/bench/pinocchio_bench.cpp"), str(c_obj), f"-L{prefix / 'lib'}",
                        "-lpinocchio_default", f"-Wl,-rpath,{prefix / 'lib'}", "-o", str(exe)], check=True)
        print(f"  built the Pinocchio benchmark ({' '.join(flags)}) in {time.perf_counter() - start:.0f} s",
              file=sys.stderr)
        stamp.write_text(key)
        return exe

    exe = build("native", FLAGS)
    # Pinned to one core: on this 2-core virtual machine migrations between cores are the main
    # source of noise (unpinned medians varied by 3x between runs; pinned, by a few per cent).
    pin_core = ["taskset", "-c", "1"] if shutil.which("taskset") and (os.cpu_count() or 1) > 1 else []
    out = subprocess.run([*pin_core, str(exe), str(repetitions)], check=True, capture_output=True,
                         text=True).stdout
    # valgrind does not decode AVX-512: instruction counts come from an AVX2 (x86-64-v3) build.
    instructions = instruction_counts(build("v3", COUNT_FLAGS)) if shutil.which("valgrind") else {}
    results = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4:
            results[parts[0]] = tuple(map(float, parts[1:]))
        elif len(parts) == 2:
            results[parts[0]] = float(parts[1])
    results["compiler"] = subprocess.run(["g++", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    results["instructions"] = instructions
    return results


CASES = ["fk/hybrid8", "fk/pinocchio", "jacobian/hybrid8", "jacobian/pinocchio", "rnea/hybrid8",
         "rnea/pinocchio", "ik5_all8/hybrid8", "ik6/hybrid8", "ik_dls_one_branch/pinocchio"]


def instruction_counts(exe: Path, calls: int = 512) -> dict:
    """Instructions per call of each case under callgrind: (Ir(calls) - Ir(0)) / calls."""
    def total(name, n):
        out = exe.parent / "callgrind.out"
        result = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                                 str(exe), "0", name, str(n)], capture_output=True, text=True)
        match = re.search(r"Collected : (\d+)", result.stderr)
        return int(match.group(1))
    counts = {}
    base = total("none", 0)
    for name in CASES:
        n = calls // 16 if "dls" in name else calls
        counts[name] = (total(name, n) - base) / n
    return counts


C_FLOAT_BENCH = r"""
#include <stdio.h>
#include <time.h>
#include <stdlib.h>
#include "h8_robot.h"
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec * 1e9 + t.tv_nsec; }
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }
volatile h8_real sink;
int main(void) {
    enum { N = 256, B = 4096, R = 31 };
    static const h8_real zero6[6] = {0, 0, 0, 0, 0, 0};
    static h8_real th[N][5], dth[N][5], ddth[N][5], acc[N][3], pt[N][3], ax[N][3], T[16], J[30], tau[5], fb[6], sol[8][5];
    unsigned s = 12345u;
    for (int k = 0; k < N; ++k) {
        for (int j = 0; j < 5; ++j) { s = s * 1103515245u + 12345u; th[k][j] = (h8_real)((s >> 8) % 2000) / (h8_real)1000 - (h8_real)1; dth[k][j] = th[k][j]; ddth[k][j] = th[k][j]; }
        for (int j = 0; j < 3; ++j) acc[k][j] = th[k][j];
        h8_serial_fk(th[k], T);
        for (int j = 0; j < 3; ++j) { pt[k][j] = T[4 * j + 3]; ax[k][j] = T[4 * j]; }
    }
    double t[4][R];
    for (int r = 0; r < R; ++r) {
        double t0 = now(); for (int i = 0; i < B; ++i) { h8_serial_fk(th[i % N], T); sink = T[3]; }
        double t1 = now(); for (int i = 0; i < B; ++i) { h8_serial_jacobian(th[i % N], J); sink = J[3]; }
        double t2 = now(); for (int i = 0; i < B; ++i) { h8_serial_rnea(th[i % N], dth[i % N], ddth[i % N], acc[i % N], zero6, tau, fb); sink = tau[1]; }
        double t3 = now(); for (int i = 0; i < B; ++i) { h8_serial_ik5(pt[i % N], ax[i % N], sol); sink = sol[1][1]; }
        double t4 = now();
        t[0][r] = (t1 - t0) / B; t[1][r] = (t2 - t1) / B; t[2][r] = (t3 - t2) / B; t[3][r] = (t4 - t3) / B;
    }
    const char *names[4] = {"fk", "jacobian", "rnea", "ik5_all8"};
    for (int k = 0; k < 4; ++k) { qsort(t[k], R, sizeof(double), cmp); printf("%s %.2f\n", names[k], t[k][R / 2]); }
    return 0;
}
"""


def run_float_double(work: Path) -> dict:
    (work / "c_bench.c").write_text(C_FLOAT_BENCH)
    results = {}
    for label, defines in (("double", []), ("float", ["-DH8_FLOAT"])):
        exe = work / f"c_bench_{label}"
        subprocess.run(["gcc", "-std=gnu99", *FLAGS, *defines, f"-I{ROOT / 'generated/c'}", str(work / "c_bench.c"),
                        str(ROOT / "generated/c/h8_robot.c"), "-lm", "-o", str(exe)], check=True)
        pin_core = ["taskset", "-c", "1"] if shutil.which("taskset") and (os.cpu_count() or 1) > 1 else []
        out = subprocess.run([*pin_core, str(exe)], check=True, capture_output=True, text=True).stdout
        results[label] = {line.split()[0]: float(line.split()[1]) for line in out.splitlines()}
    return results


def run_numpy(robot, count: int) -> dict:
    from hybrid8.generated import dynamics as dyn
    from hybrid8.generated import kinematics as kin
    import tomllib
    from conftest import random_theta
    from hybrid8.robot import default_robot_text
    import reference_pinocchio
    reference = reference_pinocchio.build(tomllib.loads(default_robot_text()))
    rng = np.random.default_rng(0)
    theta = random_theta(robot, rng, count)
    rates = {}
    start = time.perf_counter()
    T = kin.serial_fk(theta)
    rates["fk/numpy"] = count / (time.perf_counter() - start)
    start = time.perf_counter()
    kin.serial_ik5(T[:, :3, 3], T[:, :3, 0])
    rates["ik5_all8/numpy"] = count / (time.perf_counter() - start)
    zeros = np.zeros((count, 3))
    start = time.perf_counter()
    dyn.serial_rnea(theta, theta, theta, zeros, np.zeros((count, 6)))
    rates["rnea/numpy"] = count / (time.perf_counter() - start)
    loop = 20000
    p0 = np.zeros(3)
    start = time.perf_counter()
    for k in range(loop):
        reference.serial_tool_pose(theta[k])
    rates["fk/pinocchio python loop"] = loop / (time.perf_counter() - start)
    start = time.perf_counter()
    for k in range(loop):
        reference.rnea(p0, p0, p0, theta[k], theta[k], theta[k])
    rates["rnea/pinocchio python loop"] = loop / (time.perf_counter() - start)
    return rates


def operation_counts(robot) -> dict:
    from hybrid8.dynamics import dynamics_programs
    from hybrid8.generator.emit import count_operations, lower
    from hybrid8.kinematics import kinematics_programs
    counts = {}
    for program in kinematics_programs(robot) + dynamics_programs(robot):
        before = count_operations(lower(program, cse=False))
        after = count_operations(lower(program))
        counts[program.name] = (before, after)
    return counts


def table(robot, pin_results, float_results, numpy_rates, counts) -> str:
    lines = ["<!-- bench:start -->",
             f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
             f"compiler: {pin_results.get('compiler', '?')}; flags `{' '.join(FLAGS)}` for both sides "
             f"(Pinocchio also `{' '.join(EIGEN_DEFINES)}`); pinned to one core with `taskset`. Median ns "
             "per call (interquartile range) of interleaved repetitions in one run.", "",
             "| function | hybrid8 C (ns) | Pinocchio C++ (ns) | ratio |", "|---|---|---|---|"]
    for ours, theirs, label in (("fk/hybrid8", "fk/pinocchio", "tool forward kinematics"),
                                ("jacobian/hybrid8", "jacobian/pinocchio", "6x5 Jacobian"),
                                ("rnea/hybrid8", "rnea/pinocchio", "inverse dynamics (RNEA, base motion)"),
                                ("ik5_all8/hybrid8", "ik_dls_one_branch/pinocchio", "IK: all 8 branches (5-D) vs DLS, one branch"),
                                ("ik6/hybrid8", "ik_dls_one_branch/pinocchio", "IK: 6-D pose, exact branches vs DLS, one branch")):
        a, b = pin_results[ours], pin_results[theirs]
        lines.append(f"| {label} | {a[0]:.1f} ({a[1]:.1f}–{a[2]:.1f}) | {b[0]:.1f} ({b[1]:.1f}–{b[2]:.1f}) | "
                     f"{b[0] / a[0]:.1f}x |")
    instr = pin_results.get("instructions", {})
    if instr:
        lines += ["", "Instructions per call (valgrind callgrind on a `-O3 -march=x86-64-v3` build of the same "
                  "harness; repeatable where the timings above are not):", "",
                  "| function | hybrid8 C | Pinocchio C++ | ratio |", "|---|---|---|---|"]
        for ours, theirs, label in (("fk/hybrid8", "fk/pinocchio", "tool forward kinematics"),
                                    ("jacobian/hybrid8", "jacobian/pinocchio", "6x5 Jacobian"),
                                    ("rnea/hybrid8", "rnea/pinocchio", "inverse dynamics (RNEA, base motion)"),
                                    ("ik5_all8/hybrid8", "ik_dls_one_branch/pinocchio", "IK all 8 branches vs DLS one branch")):
            lines.append(f"| {label} | {instr[ours]:.0f} | {instr[theirs]:.0f} | {instr[theirs] / instr[ours]:.1f}x |")
    lines += ["", f"DLS IK: {pin_results.get('dls_mean_iterations', 0):.1f} iterations on average from a start "
              f"0.2 rad off, tolerance 1e-10 on log6; {int(pin_results.get('dls_failures', 0))} did not converge.", "",
              "| function | double (ns) | float (ns) |", "|---|---|---|"]
    for name in float_results["double"]:
        lines.append(f"| {name} | {float_results['double'][name]:.1f} | {float_results['float'][name]:.1f} |")
    lines += ["", "| NumPy, 1e6 configurations | configurations per second |", "|---|---|"]
    for name, rate in numpy_rates.items():
        lines.append(f"| {name} | {rate:,.0f} |")
    lines += ["", "| generated function | mul / add / div / calls before CSE | after CSE |", "|---|---|---|"]
    for name, (before, after) in counts.items():
        lines.append(f"| `{name}` | {before['mul']} / {before['add']} / {before['div']} / {before['call']} | "
                     f"{after['mul']} / {after['add']} / {after['div']} / {after['call']} |")
    lines.append("<!-- bench:end -->")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--write-readme", action="store_true", help="replace the table in README.md")
    parser.add_argument("--repetitions", type=int, default=41)
    parser.add_argument("--numpy-count", type=int, default=1_000_000)
    args = parser.parse_args()
    from hybrid8.robot import load_robot
    robot = load_robot()
    work = ROOT / "build" / "bench"          # kept between runs (git-ignored) for inspection
    work.mkdir(parents=True, exist_ok=True)
    print("Pinocchio side by side ...", file=sys.stderr)
    pin_results = run_pinocchio_bench(robot, work, args.repetitions)
    print("float against double ...", file=sys.stderr)
    float_results = run_float_double(work)
    print("NumPy throughput ...", file=sys.stderr)
    numpy_rates = run_numpy(robot, args.numpy_count)
    print("operation counts ...", file=sys.stderr)
    counts = operation_counts(robot)
    text = table(robot, pin_results, float_results, numpy_rates, counts)
    print(text)
    if args.write_readme:
        readme = ROOT / "README.md"
        content = readme.read_text()
        pattern = re.compile(r"<!-- bench:start.*?<!-- bench:end -->", re.S)
        content = pattern.sub(lambda m: text, content) if pattern.search(content) else content + "\n" + text + "\n"
        readme.write_text(content)
    return 0


if __name__ == "__main__":
    sys.exit(main())
