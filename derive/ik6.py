"""The 6-D task's solutions: which candidates of ``serial_ik6_branches`` reproduce the pose,
as programs composed of calls (no mathematics of their own beyond comparisons).

``serial_ik6_branches`` (:mod:`hybrid8.serial_ik`) gives one candidate per arm position
k = shoulder + 2 elbow with its deviation; a candidate is a solution when its deviation is at
most ``tol`` (round-off for a reachable pose; default ``IK6_TOL``). The one semantics, in C and
NumPy alike (:func:`serial_ik6_program`, :func:`ik6_program`):

- theta (4, 5): the four candidates, row k = arm position k; valid (4,): row k is a solution;
  branch (4,): its serial_ik5 index; distance: 0 when some row is valid, else the smallest
  rotation about the tool axis (rad) between T and a pose the arm reaches with the same tool
  point and axis;
- no valid row: the function fails ``NOT_5DOF`` and writes ``distance`` only (an early output);
- any other failure (NONFINITE, BAD_ARGUMENT, UNREACHABLE, OVERFLOW): nothing is written (C),
  NaN / False / -1 (NumPy); the C returns the number of valid rows (1..4) on success.

The C keeps its compacting conveniences (:func:`compacting_programs`, C only): the valid rows
written to theta[0..n-1] in increasing k, n returned: ``{prefix}serial_ik6_ex(T, tol, theta,
branch, distance)``, ``{prefix}serial_ik6(T, theta)`` (tol = IK6_TOL) and ``{prefix}ik6(p, T,
phi, theta)``, the C API of earlier versions.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .builder import Builder
from .program import Array, Program, tolerance_symbol
from .serial_ik import BRANCHES6

__all__ = ["serial_ik6_program", "ik6_program", "compacting_programs", "Selection"]

ROWS = BRANCHES6        # one candidate per arm position
ANGLES = 5


@dataclass(frozen=True)
class Selection:
    """What :func:`_select` defines: the candidates' angles (ROWS, ANGLES) and branch indices
    (ROWS,) as the call gave them, valid (ROWS,) 0/1 values, count (their sum) and distance."""
    theta: list
    branch: list
    valid: list
    count: sp.Symbol
    distance: sp.Expr


def _pose_input() -> Array:
    return Array("T", (4, 4), "tool pose, row-major")


def _tol_input() -> Array:
    return Array("tol", (), "the largest deviation (dimensionless, docs/ik.md) "
                 "of a row that counts as a solution", default="IK6_TOL")


def _select(build: Builder, branches: Program, pose, tol) -> Selection:
    """A call of ``branches`` (serial_ik6_branches) on ``pose`` (16 expressions, arm-base
    frame), the rows within ``tol``, the early ``distance`` and the NOT_5DOF check."""
    out = build.call("cand", branches, T=list(pose))
    theta = [out["theta"][ANGLES * k:ANGLES * (k + 1)] for k in range(ROWS)]
    valid = [build.let(f"valid{k}", sp.Piecewise((1, sp.Le(out["deviation"][k], tol)),
                                                 (0, True))) for k in range(ROWS)]
    count = build.let("valid_rows", sum(valid))
    nearest = build.minimum("nearest", out["distance"])
    distance = sp.Piecewise((0, sp.Gt(count, 0)), (nearest, True))
    return Selection(theta, out["branch"], valid, count, distance)


def _fixed_outputs(build: Builder, chosen: Selection) -> None:
    """distance (early), the NOT_5DOF check, then the four rows with valid and branch."""
    build.output("distance", [chosen.distance], early=True)
    build.check(sp.Gt(chosen.count, 0), "NOT_5DOF")
    build.output("theta", [a for row in chosen.theta for a in row])
    build.output("valid", chosen.valid)
    build.output("branch", chosen.branch)
    build.count(chosen.count, "the number of valid rows (1..4)")


def _compacted(build: Builder, chosen: Selection, array: str, rows: list) -> None:
    """Slot r of ``array`` is the r-th valid row of ``rows`` (increasing k), written only when
    there are more than r valid rows."""
    before = [sum(chosen.valid[:k]) for k in range(ROWS)]      # valid rows ahead of row k
    width = len(rows[0])
    for r in range(ROWS):
        pieces = [(k, sp.And(sp.Eq(chosen.valid[k], 1), sp.Eq(before[k], r)))
                  for k in range(r, ROWS)]
        values = [sp.Piecewise(*[(rows[k][j], condition) for k, condition in pieces[:-1]],
                               (rows[pieces[-1][0]][j], True)) for j in range(width)]
        build.output(array, values, start=width * r, when=sp.Gt(chosen.count, r))


def _hybrid_pose(build: Builder, parallel_ik: Program, p, T, L0):
    """A call of ``parallel_ik`` on p; the pose T moved into the arm's base frame (the platform
    position and L0 taken off its translation, paper eq. 3). Returns (phi (24,), pose (16,))."""
    phi = build.call("legs", parallel_ik, p=list(p))["phi"]
    offset = {3: p[0], 7: p[1], 11: p[2] + L0}
    return phi, [t - offset.get(k, 0) for k, t in enumerate(T)]


def _fixed_arrays(hybrid: bool) -> list[Array]:
    phi = [Array("phi", (8, 3), "actuator angles per leg combination (as parallel_ik), rad",
                 flat=False)] if hybrid else []
    return phi + [
        Array("theta", (ROWS, ANGLES), "row k: the candidate of arm position k = shoulder + "
              "2 elbow, rad", flat=False),
        Array("valid", (ROWS,), "row k reproduces T (deviation <= tol)", dtype="bool"),
        Array("branch", (ROWS,), "serial_ik5 branch index of each row (0..7)", dtype="int"),
        Array("distance", (), "0 when a row is valid, else the smallest rotation about the tool "
              "axis to a reachable pose with the same tool point and axis, rad; written also "
              "when the function fails NOT_5DOF")]


def serial_ik6_program(branches: Program) -> Program:
    """serial_ik6 (C ``serial_ik6_masked``): the four candidates of ``branches`` with the
    valid mask (module docstring)."""
    T, tol = _pose_input(), _tol_input()
    program = Program(
        "serial_ik6", "Inverse kinematics of the arm for a full tool pose (arm-base frame), exact "
        "at and near every singularity: the candidates of serial_ik6_branches, row k valid when "
        "its deviation is at most tol; fails NOT_5DOF (distance written) when no row is valid",
        [T, tol], _fixed_arrays(False), c_name="serial_ik6_masked")
    build = Builder(program.steps)
    _fixed_outputs(build, _select(build, branches, T.symbols(), tol.symbols()[0]))
    return program


def ik6_program(branches: Program, parallel_ik: Program, L0) -> Program:
    """ik6 (C ``ik6_masked``): parallel_ik of p and serial_ik6 of T moved into the arm's base
    frame, with the valid mask (module docstring); parallel_ik's failure first."""
    p = Array("p", (3,), "platform position (ground frame), m")
    T, tol = _pose_input(), _tol_input()
    program = Program(
        "ik6", "Hybrid inverse kinematics for a platform position p and a full tool pose T "
        "(ground frame): phi as parallel_ik, theta, valid, branch and distance as serial_ik6 of "
        "T in the arm's base frame", [p, T, tol], _fixed_arrays(True), c_name="ik6_masked")
    build = Builder(program.steps)
    phi, pose = _hybrid_pose(build, parallel_ik, p.symbols(), T.symbols(), L0)
    chosen = _select(build, branches, pose, tol.symbols()[0])
    _fixed_outputs(build, chosen)
    build.output("phi", phi)
    return program


def compacting_programs(branches: Program, parallel_ik: Program, L0) -> list[Program]:
    """The C conveniences (no NumPy function): serial_ik6_ex, serial_ik6, ik6 with the valid
    rows compacted (module docstring)."""
    T, tol = _pose_input(), _tol_input()
    theta = Array("theta", (ROWS, ANGLES), "the valid rows in increasing arm position k, "
                  "rad; rows beyond the count untouched", flat=False)
    returns = "the number n of solutions (1..4)"
    programs = []

    ex = Program("serial_ik6_ex", "Inverse kinematics of the arm for a full tool pose (arm-base "
                 "frame): the rows of serial_ik6_masked that are valid, in theta[0..n-1]; fails "
                 "NOT_5DOF when none is (then only distance is written)", [T, tol],
                 [theta, Array("branch", (ROWS,), "serial_ik5 branch index of each written row "
                               "(may be NULL)", dtype="int", optional=True),
                  Array("distance", (), "as serial_ik6_masked (may be NULL); written also "
                        "when the function fails NOT_5DOF", optional=True)], numpy=False)
    build = Builder(ex.steps)
    chosen = _select(build, branches, T.symbols(), tol.symbols()[0])
    build.output("distance", [chosen.distance], early=True)
    build.check(sp.Gt(chosen.count, 0), "NOT_5DOF")
    _compacted(build, chosen, "theta", chosen.theta)
    _compacted(build, chosen, "branch", [[b] for b in chosen.branch])
    build.count(chosen.count, returns)
    programs.append(ex)

    plain = Program("serial_ik6_compact", "serial_ik6_ex with tol = IK6_TOL, without branch "
                    "and distance", [T], [theta], c_name="serial_ik6", numpy=False)
    build = Builder(plain.steps)
    chosen = _select(build, branches, T.symbols(), tolerance_symbol("IK6_TOL"))
    build.check(sp.Gt(chosen.count, 0), "NOT_5DOF")
    _compacted(build, chosen, "theta", chosen.theta)
    build.count(chosen.count, returns)
    programs.append(plain)

    p = Array("p", (3,), "platform position (ground frame), m")
    hybrid = Program("ik6_compact", "Hybrid inverse kinematics for a platform position p and a "
                     "full tool pose T (ground frame): phi as parallel_ik, theta as serial_ik6 "
                     "of T in the arm's base frame", [p, T],
                     [Array("phi", (8, 3), "actuator angles per leg combination, rad",
                            flat=False), theta], c_name="ik6", numpy=False)
    build = Builder(hybrid.steps)
    phi, pose = _hybrid_pose(build, parallel_ik, p.symbols(), T.symbols(), L0)
    chosen = _select(build, branches, pose, tolerance_symbol("IK6_TOL"))
    build.check(sp.Gt(chosen.count, 0), "NOT_5DOF")
    build.output("phi", phi)
    _compacted(build, chosen, "theta", chosen.theta)
    build.count(chosen.count, returns)
    programs.append(hybrid)
    return programs
