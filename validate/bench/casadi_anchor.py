"""Another code generator on the same model: CasADi-generated C of the arm's tool FK against
``h8_serial_fk``, run on demand (not part of the test suite; ``pip install casadi``):

    python3 validate/bench/casadi_anchor.py [--seconds 10] [--flags "-O3 -march=native ..."]

The CasADi side is written here from the robot file (the modified-DH chain of
docs/conventions.md as SX matrix products from the arm's base frame, as ``h8_serial_fk``: per
joint RotX(alpha) TransX(a) TransZ(d) RotZ(theta), then L3 along x), an SX function with CasADi's own common-subexpression
elimination (``cse``), printed by ``casadi.CodeGenerator`` with libm's sin and cos. Both sides are
compiled by the same compiler with the same flags into one harness that times them interleaved
(batches of 256 random states, thread CPU time, rounds alternating) and checks that they agree.
Prints the Markdown row that docs/performance.md quotes.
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
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "h8_robot.h"
#include "casadi_fk.h"

#define N 256
static double now(void) {
    struct timespec t; clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}
static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y);
}
int main(int argc, char **argv) {
    double seconds = argc > 1 ? atof(argv[1]) : 10.0;
    static double theta[N][5], T[N][16], U[N][16], w[W_SIZE];
    casadi_int iw[IW_SIZE + 1];
    srand(20261222);
    for (int i = 0; i < N; i++)
        for (int k = 0; k < 5; k++) theta[i][k] = (2.0 * rand() / RAND_MAX - 1.0) * 3.14159;
    double worst = 0.0;
    for (int i = 0; i < N; i++) {
        const double *arg[1] = {theta[i]}; double *res[1] = {U[i]};
        h8_serial_fk(theta[i], T[i]);
        casadi_fk(arg, res, iw, w, 0);
        for (int k = 0; k < 16; k++) {
            double d = fabs(T[i][k] - U[i][k]); if (d > worst) worst = d;
        }
    }
    enum { ROUNDS = 4000 };
    static double h8[ROUNDS], cas[ROUNDS];
    int reps = 20, rounds = 0; double sink = 0.0, start = now();
    while (rounds < ROUNDS && now() - start < seconds) {
        for (int side = 0; side < 2; side++) {
            int which = (rounds + side) % 2;       /* alternate which side goes first */
            double t0 = now();
            for (int r = 0; r < reps; r++)
                for (int i = 0; i < N; i++) {
                    if (which == 0) h8_serial_fk(theta[i], T[i]);
                    else { const double *arg[1] = {theta[i]}; double *res[1] = {U[i]};
                           casadi_fk(arg, res, iw, w, 0); }
                }
            double ns = (now() - t0) * 1e9 / (reps * N);
            if (which == 0) h8[rounds] = ns; else cas[rounds] = ns;
            sink += T[rounds % N][3] + U[rounds % N][3];
        }
        rounds++;
    }
    qsort(h8, rounds, sizeof(double), cmp); qsort(cas, rounds, sizeof(double), cmp);
    printf("%d %.3f %.3f %.3f %.3f %.3f %.3f %.3g %g\n", rounds, h8[rounds / 2], h8[rounds / 4],
           h8[3 * rounds / 4], cas[rounds / 2], cas[rounds / 4], cas[3 * rounds / 4], worst, sink);
    return 0;
}
"""


def casadi_fk(robot: dict, folder: Path) -> tuple[int, int]:
    """Write casadi_fk.c/.h for the arm of ``robot`` into ``folder``; (sz_iw, sz_w)."""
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

    def rot_z(q):
        c, s = ca.cos(q), ca.sin(q)
        return ca.vertcat(ca.horzcat(c, -s, 0, 0), ca.horzcat(s, c, 0, 0),
                          ca.horzcat(0, 0, 1, 0), ca.horzcat(0, 0, 0, 1))
    T = ca.SX.eye(4)
    for (alpha, a, d), q in zip(rows, ca.vertsplit(theta)):
        T = T @ rot_x(alpha) @ trans(a, 0, d) @ rot_z(q)
    T = T @ trans(L3, 0, 0)
    flat = ca.reshape(T.T, 16, 1)                     # row-major, as h8_serial_fk's T[16]
    function = ca.Function("casadi_fk", [theta], [flat], {"cse": True})
    generator = ca.CodeGenerator("casadi_fk.c", {"with_header": True})
    generator.add(function)
    generator.generate(str(folder) + os.sep)
    return function.sz_iw(), function.sz_w()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--flags", default=FLAGS)
    args = parser.parse_args(argv)
    robot = tomllib.loads((ROOT / "derive" / "default_robot.toml").read_text())
    with tempfile.TemporaryDirectory(prefix="hybrid8-casadi-") as tmp:
        folder = Path(tmp)
        sz_iw, sz_w = casadi_fk(robot, folder)
        (folder / "harness.c").write_text(HARNESS)
        exe = folder / "harness"
        subprocess.run(["gcc", *args.flags.split(), "-std=c99", f"-DW_SIZE={max(sz_w, 1)}",
                        f"-DIW_SIZE={max(sz_iw, 1)}", f"-I{ROOT / 'generated' / 'c'}",
                        f"-I{folder}", str(folder / "harness.c"), str(folder / "casadi_fk.c"),
                        str(ROOT / "generated" / "c" / "h8_robot.c"), "-o", str(exe), "-lm"],
                       check=True)
        out = subprocess.run(["taskset", "-c", "1", str(exe), f"{args.seconds:g}"], check=True,
                             capture_output=True, text=True).stdout.split()
    rounds, h_med, h_lo, h_hi, c_med, c_lo, c_hi, worst = (float(v) for v in out[:8])
    gcc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    import casadi
    print(f"machine: {platform.processor() or platform.machine()}, "
          f"avx512f: {'avx512f' in Path('/proc/cpuinfo').read_text()}; {gcc}; CasADi "
          f"{casadi.__version__}; flags `{args.flags}` on both sides; {int(rounds)} interleaved rounds")
    print("| function | hybrid8, ns (quartiles) | CasADi (cse, libm), ns (quartiles) | ratio | agree |")
    print("|---|---|---|---|---|")
    print(f"| tool FK | {h_med:.1f} ({h_lo:.1f}–{h_hi:.1f}) | {c_med:.1f} ({c_lo:.1f}–{c_hi:.1f}) | "
          f"{c_med / h_med:.2f}x | {worst:.1e} |")
    return 0 if worst < 1e-12 else 1


if __name__ == "__main__":
    raise SystemExit(main())
