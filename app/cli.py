"""The ``hybrid8`` command line. Angles in degrees and lengths in metres, as the paper prints
them; ``--json`` gives machine-readable output with the units named in it. Errors are one line
on stderr and a non-zero exit, never a traceback."""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

from .. import __version__
from ..program import STATUS
from ..robot import RobotFileError, default_robot_text, load_robot

__all__ = ["main"]

STATUS_TEXT = {
    STATUS["NONFINITE"]: "an input is not a finite number",
    STATUS["UNREACHABLE"]: "the target is outside the workspace",
    STATUS["SINGULAR"]: "singular configuration",
    STATUS["BAD_ARGUMENT"]: "an argument is outside its domain (zero axis, mode not +-1)",
    STATUS["NOT_5DOF"]: "the pose is not reachable by the 5-DOF arm",
    STATUS["OVERFLOW"]: "a result is not finite (rates, accelerations or forces too large)",
}


class UsageError(Exception):
    """A problem with what the user typed; printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def _finite(name: str, values) -> list[float]:
    out = []
    for v in values:
        try:
            x = float(v)
        except ValueError:
            raise UsageError(f"{name}: {v!r} is not a number") from None
        if not math.isfinite(x):
            raise UsageError(f"{name}: {v!r} is not a finite number")
        out.append(x)
    return out


def _robot(args):
    robot = load_robot(args.robot) if args.robot is not None else load_robot()
    if args.robot is not None and robot.sha256 != load_robot().sha256:
        print(f"hybrid8: deriving the code of robot '{robot.name}' ({robot.source}) in memory, "
              "a few seconds", file=sys.stderr)
    return robot


def _kinematics(robot):
    from ..generator.runtime import numpy_module
    return numpy_module(robot, "kinematics")


def _fmt(values, digits=6) -> str:
    return "  ".join(f"{v: .{digits}f}" for v in values)


def _within(robot, q_deg) -> bool:
    limits = robot.joint_limits_deg
    return all(lo - 1e-9 <= v <= hi + 1e-9 for v, (lo, hi) in zip(q_deg, limits))


def _wrap(values):
    return [(v + 180.0) % 360.0 - 180.0 for v in values]


# --- commands ---------------------------------------------------------------------------------

def cmd_robot(args) -> int:
    sys.stdout.write(default_robot_text())
    return 0


def default_out(robot_file) -> Path:
    """Where ``generate`` writes without ``--out``: ``./generated`` for the embedded robot,
    ``./generated_<file stem>`` for a robot file, so that another robot never lands on the
    embedded robot's committed code."""
    if robot_file is None:
        return Path("generated")
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(robot_file).stem) or "robot"
    return Path(f"generated_{stem}")


def cmd_generate(args) -> int:
    from ..generator import OutputError, check_tree, generate_tree, write_tree
    robot = load_robot(args.robot, prefix=args.prefix) if args.robot is not None else load_robot(prefix=args.prefix)
    if args.out is not None and args.out == "":
        raise UsageError("generate: --out: the path is empty")
    out = Path(args.out) if args.out is not None else default_out(args.robot)
    start = time.perf_counter()
    say = (lambda m: print(m, file=sys.stderr)) if not args.quiet else (lambda m: None)
    say(f"hybrid8 generate: robot '{robot.name}' from {robot.source} into {out}")
    tree = generate_tree(robot, progress=say)
    elapsed = time.perf_counter() - start
    if args.check:
        problems = check_tree(tree, out)
        if problems:
            for p in problems:
                print(f"{out}/{p}", file=sys.stderr)
            print(f"hybrid8 generate --check: {out} is not what the derivations give "
                  f"({len(problems)} file(s)); run `hybrid8 generate` with the same options",
                  file=sys.stderr)
            return 1
        say(f"generate --check: {out} is up to date ({len(tree.files)} files, {elapsed:.1f} s)")
        return 0
    try:
        changed = write_tree(tree, out, robot, force=args.force)
    except OutputError as error:
        raise UsageError(f"generate: {error}") from None
    say("operation counts (mul, add, div, calls) of the generated functions:")
    for name, ops in tree.operations.items():
        say(f"  {name:24s} {ops['mul']:5d} {ops['add']:5d} {ops['div']:4d} {ops['call']:4d}")
    say(f"wrote {len(changed)} changed of {len(tree.files)} files under {out} in {elapsed:.1f} s "
        f"(derive {tree.seconds.get('derive', 0):.1f} s, CSE {tree.seconds.get('cse', 0):.1f} s, "
        f"render {tree.seconds.get('render', 0):.1f} s)")
    return 0


def cmd_fk(args) -> int:
    robot = _robot(args)
    phi = _finite("--phi", args.phi)
    theta = _finite("--theta", args.theta)
    kin = _kinematics(robot)
    p, T, status = kin.fk(np.radians(phi), np.radians(theta), args.mode)
    if status != 0:
        raise UsageError(f"fk: {STATUS_TEXT.get(int(status), int(status))} "
                         "(the parallel robot cannot assemble at these angles)")
    if args.json:
        print(json.dumps({"units": {"platform": "m", "T": "m (rotation dimensionless)",
                                    "phi": "deg", "theta": "deg"},
                          "mode": args.mode, "phi": phi, "theta": theta,
                          "platform": p.tolist(), "T": T.tolist()}, indent=2))
        return 0
    print(f"robot '{robot.name}', assembly mode {args.mode:+d}")
    print(f"platform position (m):  {_fmt(p)}")
    print("tool pose T (ground frame; rotation, position in m):")
    for row in T:
        print("  " + _fmt(row))
    return 0


def cmd_ik(args) -> int:
    robot = _robot(args)
    kin = _kinematics(robot)
    platform = np.array(_finite("--platform", args.platform))
    if args.pose is not None:
        pose = np.array(_finite("--pose", args.pose)).reshape(4, 4)
        if not np.allclose(pose[3], [0, 0, 0, 1]) or not np.allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-6):
            raise UsageError("--pose: not a homogeneous rigid transform (rotation not orthonormal "
                             "to 1e-6, or last row not 0 0 0 1)")
        phis, thetas, valid, branch, distance, status = kin.ik6(platform, pose)
        rows = [(k, thetas[k], int(branch[k])) for k in range(4) if valid[k]]
        target_point, target_axis = pose[:3, 3], pose[:3, 0]
        if status == 0 and not rows:
            raise UsageError(f"ik: the pose is not reachable by the 5-DOF arm: its tool z axis is "
                             f"{math.degrees(float(distance)):.6f} deg (rotation about the tool "
                             "axis) from the nearest reachable pose with the same tool point and "
                             "axis; use --point/--axis for the 5-D task")
    else:
        if args.point is None or args.axis is None:
            raise UsageError("ik: give --pose (16 numbers) or both --point and --axis")
        target_point = np.array(_finite("--point", args.point))
        target_axis = np.array(_finite("--axis", args.axis))
        if np.linalg.norm(target_axis) < 1e-12:
            raise UsageError("--axis: the tool axis must not be zero")
        target_axis = target_axis / np.linalg.norm(target_axis)
        pose = None
        phis, thetas, status = kin.ik5(platform, target_point, target_axis)
        rows = [(k, thetas[k], k) for k in range(8)]
    if status != 0:
        raise UsageError(f"ik: {STATUS_TEXT.get(int(status), int(status))} "
                         "(platform position or tool target)")
    solutions = []
    for legs in range(8):
        for _, theta, arm_branch in rows:
            q = np.concatenate([phis[legs], theta])
            p_fk, T_fk, st = kin.fk(phis[legs], theta, robot.parallel.mode)
            if pose is not None:
                residual = float(np.abs(T_fk - pose).max())
            else:
                residual = float(max(np.abs(T_fk[:3, 3] - target_point).max(),
                                     np.abs(T_fk[:3, 0] - target_axis).max()))
            residual = max(residual, float(np.abs(p_fk - platform).max()))
            q_deg = _wrap(np.degrees(q).tolist())
            solution = {
                "phi": q_deg[:3], "theta": q_deg[3:],
                "branch": {"legs": [(legs >> i) & 1 for i in range(3)],
                           "shoulder": arm_branch & 1, "elbow": (arm_branch >> 1) & 1,
                           "wrist": (arm_branch >> 2) & 1, "index": {"legs": legs, "arm": arm_branch}},
                "residual": residual, "within_limits": _within(robot, q_deg)}
            if args.within_limits and not solution["within_limits"]:
                continue
            solutions.append(solution)
    if args.json:
        print(json.dumps({"units": {"phi": "deg", "theta": "deg", "residual": "m and 1 (max abs "
                                    "FK error of position and axis/rotation entries)"},
                          "task": "6-D pose" if pose is not None else "5-D point + axis",
                          "solutions": solutions}, indent=2))
        return 0
    print(f"{len(solutions)} solution(s) ({'6-D pose' if pose is not None else '5-D point + axis'}"
          f"{', within limits only' if args.within_limits else ''}); angles in degrees")
    print("  legs  arm   phi1       phi2       phi3       theta1     theta2     theta3     "
          "theta4     theta5     residual  limits")
    for s in solutions:
        idx = s["branch"]["index"]
        print(f"  {idx['legs']:4d}  {idx['arm']:3d} " + " ".join(f"{v:10.4f}" for v in s["phi"] + s["theta"])
              + f"  {s['residual']:.1e}  {'ok' if s['within_limits'] else 'out'}")
    print("legs: bit i = leg i+1 branch (0: elbow below the base-joint/platform-joint line); "
          "arm: shoulder + 2 elbow + 4 wrist")
    return 0


def cmd_example(args) -> int:
    from .example import rebuild_example
    robot = _robot(args)
    result = rebuild_example(robot, _kinematics(robot))
    if args.json:
        result = dict(result)
        result["units"] = {"angles": "deg", "platform": "m", "T": "m", "residual": "max of m and rad",
                           "platform_error": "m"}
        print(json.dumps(result, indent=2))
        return 0
    d = result["direct"]
    print("Paper §IV numerical example, rebuilt (angles in degrees, lengths in metres)")
    print(f"direct data: phi = {d['phi']}, theta = {d['theta']}, assembly mode {robot.parallel.mode:+d}")
    print(f"platform position: {_fmt(result['platform'])}")
    print("tool pose T (ground frame):")
    for row in result["T"]:
        print("  " + _fmt(row))
    print(f"\nthe toolkit's exact solutions for this pose and platform position: "
          f"{len(result['solutions'])}")
    for s in result["solutions"]:
        print(f"  legs {s['branch']['legs']} arm {s['branch']['arm']}: "
              + " ".join(f"{v:9.4f}" for v in _wrap(s["phi"] + s["theta"])) + f"   FK residual {s['residual']:.1e}")
    print("\nTable II, printed rows checked by forward kinematics:")
    for i, row in enumerate(result["rows"], 1):
        print(f"  {i}: " + " ".join(f"{v:9.4f}" for v in row["paper"]))
        print(f"     {row['status']}, residual {row['residual']:.3e}; {row['cause']}")
    return 0


def cmd_id(args) -> int:
    from .trajectory import TrajectoryError, command_id
    robot = _robot(args)
    try:
        return command_id(robot, args)
    except TrajectoryError as error:
        raise UsageError(f"id: {error}") from None


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hybrid8", description="Symbolic derivation and code generation for "
                     "the 8-DOF hybrid manipulator (3-DOF parallel + 5-DOF serial).")
    parser.add_argument("--version", action="version", version=f"hybrid8 {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    def with_robot(p):
        p.add_argument("--robot", metavar="FILE", help="robot TOML file (default: the embedded paper robot)")
        return p

    g = with_robot(sub.add_parser("generate", help="regenerate the C and NumPy code"))
    g.add_argument("--out", default=None, metavar="DIR",
                   help="output tree (default: ./generated for the embedded robot, "
                        "./generated_<stem> for --robot <stem>.toml)")
    g.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 if DIR is not byte-identical to what the "
                        "derivations give (extra files count)")
    g.add_argument("--force", action="store_true",
                   help="replace DIR even if it holds code of another robot file or files "
                        "hybrid8 did not generate")
    g.add_argument("--prefix", default=None, metavar="P",
                   help="C symbol prefix, e.g. arm_ (default: [codegen] prefix, else h8_)")
    g.add_argument("--quiet", action="store_true", help="no progress output on stderr")
    g.set_defaults(run=cmd_generate)

    sub.add_parser("robot", help="print the embedded default robot file").set_defaults(run=cmd_robot)

    f = with_robot(sub.add_parser("fk", help="forward kinematics (degrees)"))
    f.add_argument("--phi", nargs=3, required=True, metavar=("P1", "P2", "P3"))
    f.add_argument("--theta", nargs=5, required=True, metavar=("T1", "T2", "T3", "T4", "T5"))
    f.add_argument("--mode", type=int, choices=(1, -1), default=1)
    f.add_argument("--json", action="store_true")
    f.set_defaults(run=cmd_fk)

    k = with_robot(sub.add_parser("ik", help="inverse kinematics for a platform position, every solution"))
    k.add_argument("--platform", nargs=3, required=True, metavar=("X", "Y", "Z"))
    k.add_argument("--pose", nargs=16, metavar="T", help="4x4 tool pose, row-major (ground frame)")
    k.add_argument("--point", nargs=3, metavar=("X", "Y", "Z"), help="tool point (ground frame)")
    k.add_argument("--axis", nargs=3, metavar=("UX", "UY", "UZ"), help="tool axis (ground frame)")
    k.add_argument("--within-limits", action="store_true", help="keep only solutions inside the joint limits")
    k.add_argument("--json", action="store_true")
    k.set_defaults(run=cmd_ik)

    d = with_robot(sub.add_parser("id", help="inverse dynamics along a trajectory (CSV in, CSV out)"))
    d.add_argument("trajectory", metavar="TRAJECTORY.csv",
                   help="columns t (s), phi1..phi3, theta1..theta5 (rad); optional dphi*, ddphi*, dtheta*, ddtheta*")
    d.add_argument("-o", "--output", metavar="TORQUES.csv", help="output CSV (default: standard output)")
    d.add_argument("--plot", metavar="FIG.png", help="write a PNG plot of torques and powers")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.set_defaults(run=cmd_id)

    e = with_robot(sub.add_parser("example", help="the paper's numerical example (§IV, Table II) rebuilt"))
    e.add_argument("--json", action="store_true")
    e.set_defaults(run=cmd_example)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "command", None):
            parser.print_help()
            return 2
        if args.command == "ik" and args.pose is not None and (args.point or args.axis):
            raise UsageError("ik: give either --pose or --point/--axis, not both")
        return args.run(args)
    except UsageError as error:
        print(error, file=sys.stderr)
        return 2
    except RobotFileError as error:
        print(f"hybrid8: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hybrid8: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
