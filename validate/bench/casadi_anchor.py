"""Another code generator on the same model: CasADi-generated C of the arm's tool FK, Jacobian
and RNEA against ``h8_serial_fk``, ``h8_serial_jacobian``, ``h8_serial_rnea``, run on demand (not part of the test suite; ``pip install casadi``):

    python3 validate/bench/casadi_anchor.py [--seconds 10] [--flags "-O3 -march=native ..."]

The CasADi side is written here from the robot file (FK and the geometric Jacobian from the
modified-DH chain, RNEA as a Newton-Euler recursion in base axes with the file's gravity, no
tool wrench: a second formulation, checked against hybrid8's; the chain of
docs/conventions.md as SX matrix products from the arm's base frame, as ``h8_serial_fk``: per
joint RotX(alpha) TransX(a) TransZ(d) RotZ(theta), then L3 along x), an SX function with CasADi's own common-subexpression
elimination (``cse``), printed by ``casadi.CodeGenerator`` with libm's sin and cos. Both sides are
compiled by the same compiler with the same flags into one harness that times them interleaved
(batches of 256 random states, thread CPU time, rounds alternating) and checks that they agree.
Prints the Markdown rows that docs/performance.md quotes; exits 1 if the two sides disagree by
1e-12 (relative to the largest |value|, at least 1).
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FLAGS = "-O3 -march=native -DNDEBUG -ffp-contract=fast"

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <immintrin.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "h8_robot.h"
#include "casadi_arm.h"

#define N 256
static double theta[N][5], dtheta[N][5], ddtheta[N][5], base_acc[N][3];
static double out_h8[N][30], out_cas[N][30];
static double w[W_SIZE];
/* glibc's libmvec: 4 lanes of sin / cos (AVX2) */
__m256d _ZGVdN4v_sin(__m256d x);
__m256d _ZGVdN4v_cos(__m256d x);
static casadi_int iw[IW_SIZE + 1];

static double now(void) {
    struct timespec t; clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}
static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y);
}
static void run_h8(int f, int i) {
    if (f == 0 || f == 3) h8_serial_fk(theta[i], out_h8[i]);
    else if (f == 1) h8_serial_jacobian(theta[i], out_h8[i]);
    else h8_serial_rnea(theta[i], dtheta[i], ddtheta[i], base_acc[i], NULL, out_h8[i], NULL);
}
static void run_cas(int f, int i) {
    const double *arg[4] = {theta[i], dtheta[i], ddtheta[i], base_acc[i]};
    double *res[1] = {out_cas[i]};
    if (f == 0) casadi_fk(arg, res, iw, w, 0);
    else if (f == 1) casadi_jacobian(arg, res, iw, w, 0);
    else if (f == 2) casadi_rnea(arg, res, iw, w, 0);
    else {                   /* the 5 cosines and sines from libmvec, then CasADi's FK graph */
        double a[8] = {theta[i][0], theta[i][1], theta[i][2], theta[i][3], theta[i][4], 0, 0, 0};
        double cs[16];
        __m256d lo = _mm256_loadu_pd(a), hi = _mm256_loadu_pd(a + 4);
        _mm256_storeu_pd(cs, _ZGVdN4v_cos(lo)); _mm256_storeu_pd(cs + 4, _ZGVdN4v_cos(hi));
        _mm256_storeu_pd(cs + 8, _ZGVdN4v_sin(lo)); _mm256_storeu_pd(cs + 12, _ZGVdN4v_sin(hi));
        const double *arg2[2] = {cs, cs + 8};
        casadi_fk_cs(arg2, res, iw, w, 0);
    }
}
int main(int argc, char **argv) {
    double seconds = argc > 1 ? atof(argv[1]) : 10.0;
    const int size[4] = {16, 30, 5, 16};
    srand(20261222);
    for (int i = 0; i < N; i++) {
        for (int k = 0; k < 5; k++) {
            theta[i][k] = (2.0 * rand() / RAND_MAX - 1.0) * 3.14159;
            dtheta[i][k] = (2.0 * rand() / RAND_MAX - 1.0) * 2.0;
            ddtheta[i][k] = (2.0 * rand() / RAND_MAX - 1.0) * 5.0;
        }
        for (int k = 0; k < 3; k++) base_acc[i][k] = (2.0 * rand() / RAND_MAX - 1.0) * 3.0;
    }
    enum { ROUNDS = 3000 };
    static double h8[4][ROUNDS], cas[4][ROUNDS];
    for (int f = 0; f < 4; f++) {
        double worst = 0.0, scale = 0.0;
        for (int i = 0; i < N; i++) {
            run_h8(f, i); run_cas(f, i);
            for (int k = 0; k < size[f]; k++) {
                double d = fabs(out_h8[i][k] - out_cas[i][k]);
                if (d > worst) worst = d;
                if (fabs(out_h8[i][k]) > scale) scale = fabs(out_h8[i][k]);
            }
        }
        printf("agree %d %.3g\n", f, worst / (scale > 1.0 ? scale : 1.0));
    }
    int reps = 10, rounds = 0; double sink = 0.0, start = now();
    while (rounds < ROUNDS && now() - start < seconds) {
        for (int slot = 0; slot < 8; slot++) {
            int f = slot / 2, which = (rounds + slot) % 2;    /* alternate which side goes first */
            double t0 = now();
            for (int r = 0; r < reps; r++)
                for (int i = 0; i < N; i++) { if (which == 0) run_h8(f, i); else run_cas(f, i); }
            double ns = (now() - t0) * 1e9 / (reps * N);
            if (which == 0) h8[f][rounds] = ns; else cas[f][rounds] = ns;
            sink += out_h8[rounds % N][0] + out_cas[rounds % N][0];
        }
        rounds++;
    }
    for (int f = 0; f < 4; f++) {
        qsort(h8[f], rounds, sizeof(double), cmp); qsort(cas[f], rounds, sizeof(double), cmp);
        printf("time %d %d %.3f %.3f %.3f %.3f %.3f %.3f\n", f, rounds, h8[f][rounds / 2],
               h8[f][rounds / 4], h8[f][3 * rounds / 4], cas[f][rounds / 2], cas[f][rounds / 4],
               cas[f][3 * rounds / 4]);
    }
    return sink == 12345.678;
}
"""


def _arm(robot: dict, cos_sin=None):
    """SX frames of the arm (base frame = the arm base, as h8_serial_*): per joint i the
    rotation R_i and origin o_i of DH frame i, and the tool point. ``cos_sin``: (c, s) SX
    symbols (5,) each standing for the joint angles' cosines and sines (a graph fed by another
    library's sin and cos)."""
    import casadi as ca
    serial = robot["serial"]
    L1, L2, L3 = (float(serial[k]) for k in ("L1", "L2", "L3"))
    half = math.pi / 2
    rows = [(0.0, 0.0, 0.0), (half, 0.0, 0.0), (0.0, L1, 0.0), (half, 0.0, L2), (half, 0.0, 0.0)]
    theta = ca.SX.sym("theta", 5)

    def rot_x(a):
        c, s = round(math.cos(a), 15), round(math.sin(a), 15)     # exact 0 and 1 at pi/2
        return ca.SX(ca.DM([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]]))

    def trans(x, y, z):
        return ca.SX(ca.DM([[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]]))

    def rot_z(k):
        c, s = (ca.cos(theta[k]), ca.sin(theta[k])) if cos_sin is None else (cos_sin[0][k], cos_sin[1][k])
        return ca.vertcat(ca.horzcat(c, -s, 0, 0), ca.horzcat(s, c, 0, 0),
                          ca.horzcat(0, 0, 1, 0), ca.horzcat(0, 0, 0, 1))
    T, frames = ca.SX.eye(4), []
    for k, (alpha, a, d) in enumerate(rows):
        T = T @ rot_x(alpha) @ trans(a, 0, d) @ rot_z(k)
        frames.append(T)
    tool = T @ trans(L3, 0, 0)
    return theta, frames, tool


def casadi_arm(robot: dict, folder: Path) -> tuple[int, int]:
    """Write casadi_arm.c/.h (casadi_fk, casadi_jacobian, casadi_rnea) for the arm of ``robot``
    into ``folder``; returns (sz_iw, sz_w), the largest of the three. RNEA: the Newton-Euler
    recursion written here in base axes (an independent formulation), gravity from the robot
    file, no tool wrench."""
    import casadi as ca
    theta, frames, tool = _arm(robot)
    dtheta, ddtheta, base_acc = ca.SX.sym("dtheta", 5), ca.SX.sym("ddtheta", 5), ca.SX.sym("base_acc", 3)
    rotation = [F[:3, :3] for F in frames]
    origin = [F[:3, 3] for F in frames]
    axis = [R[:, 2] for R in rotation]
    point = tool[:3, 3]
    fk = ca.reshape(tool.T, 16, 1)                    # row-major, as h8_serial_fk's T[16]
    J = ca.vertcat(ca.horzcat(*[ca.cross(z, point - o) for z, o in zip(axis, origin)]),
                   ca.horzcat(*axis))
    jacobian = ca.reshape(J.T, 30, 1)                 # row-major 6x5
    gravity = ca.DM([float(v) for v in robot["robot"]["gravity"]])
    omega, alpha, acc, previous = ca.SX.zeros(3), ca.SX.zeros(3), base_acc - gravity, ca.SX.zeros(3)
    forces, moments, coms = [], [], []
    for i, link in enumerate(robot["serial"]["link"]):
        R, o, z = rotation[i], origin[i], axis[i]
        acc = acc + ca.cross(alpha, o - previous) + ca.cross(omega, ca.cross(omega, o - previous))
        alpha = alpha + ddtheta[i] * z + ca.cross(omega, dtheta[i] * z)
        omega = omega + dtheta[i] * z
        c = R @ ca.DM([float(v) for v in link["com"]])
        Ixx, Iyy, Izz, Ixy, Ixz, Iyz = (float(v) for v in link["inertia"])
        inertia = R @ ca.DM([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]]) @ R.T
        a_com = acc + ca.cross(alpha, c) + ca.cross(omega, ca.cross(omega, c))
        forces.append(float(link["mass"]) * a_com)
        moments.append(inertia @ alpha + ca.cross(omega, inertia @ omega))
        coms.append(c)
        previous = o
    f_next, n_next, tau = ca.SX.zeros(3), ca.SX.zeros(3), [None] * 5
    for i in reversed(range(5)):
        lever = origin[i + 1] - origin[i] if i < 4 else ca.SX.zeros(3)
        n_next = moments[i] + n_next + ca.cross(coms[i], forces[i]) + ca.cross(lever, f_next)
        f_next = forces[i] + f_next
        tau[i] = ca.dot(n_next, axis[i])
    rnea = ca.vertcat(*tau)
    generator = ca.CodeGenerator("casadi_arm.c", {"with_header": True})
    sizes = []
    c, s = ca.SX.sym("c", 5), ca.SX.sym("s", 5)
    fk_cs = ca.reshape(_arm(robot, (c, s))[2].T, 16, 1)
    for name, inputs, output in (("casadi_fk", [theta], fk), ("casadi_jacobian", [theta], jacobian),
                                 ("casadi_rnea", [theta, dtheta, ddtheta, base_acc], rnea),
                                 ("casadi_fk_cs", [c, s], fk_cs)):
        function = ca.Function(name, inputs, [output], {"cse": True})
        generator.add(function)
        sizes.append((function.sz_iw(), function.sz_w()))
    generator.generate(str(folder) + os.sep)
    return max(s[0] for s in sizes), max(s[1] for s in sizes)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--flags", default=FLAGS)
    args = parser.parse_args(argv)
    robot = tomllib.loads((ROOT / "derive" / "default_robot.toml").read_text())
    with tempfile.TemporaryDirectory(prefix="hybrid8-casadi-") as tmp:
        folder = Path(tmp)
        sz_iw, sz_w = casadi_arm(robot, folder)
        (folder / "harness.c").write_text(HARNESS)
        exe = folder / "harness"
        subprocess.run(["gcc", *args.flags.split(), "-std=c99", f"-DW_SIZE={max(sz_w, 1)}",
                        f"-DIW_SIZE={max(sz_iw, 1)}", f"-I{ROOT / 'generated' / 'c'}",
                        f"-I{folder}", str(folder / "harness.c"), str(folder / "casadi_arm.c"),
                        str(ROOT / "generated" / "c" / "h8_robot.c"), "-o", str(exe), "-lmvec", "-lm"],
                       check=True)
        lines = subprocess.run(["taskset", "-c", "1", str(exe), f"{args.seconds:g}"], check=True,
                               capture_output=True, text=True).stdout.splitlines()
    agree = {int(l.split()[1]): float(l.split()[2]) for l in lines if l.startswith("agree")}
    times = {int(l.split()[1]): [float(v) for v in l.split()[2:]] for l in lines if l.startswith("time")}
    gcc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    import casadi
    print(f"machine: {platform.machine()}, avx512f: {'avx512f' in Path('/proc/cpuinfo').read_text()}; "
          f"{gcc}; CasADi {casadi.__version__}; flags `{args.flags}` on both sides; "
          f"{int(times[0][0])} interleaved rounds")
    print("| function | hybrid8, ns (quartiles) | CasADi (cse, libm), ns (quartiles) | ratio | agree |")
    print("|---|---|---|---|---|")
    for f, label in enumerate(("tool FK", "Jacobian (6x5)", "RNEA (no tool wrench)",
                               "tool FK, CasADi's graph fed by libmvec's sin and cos")):
        _, hm, hl, hh, cm, cl, ch = times[f]
        print(f"| {label} | {hm:.1f} ({hl:.1f}–{hh:.1f}) | {cm:.1f} ({cl:.1f}–{ch:.1f}) | "
              f"{cm / hm:.2f}x | {agree[f]:.1e} |")
    return 0 if max(agree.values()) < 1e-12 else 1


if __name__ == "__main__":
    raise SystemExit(main())
