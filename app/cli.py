"""The ``hybrid8`` command line. Angles in degrees and lengths in metres, as the paper prints
them; ``--json`` gives machine-readable output with the units named in it. Errors are one line
on stderr and a non-zero exit, never a traceback."""
from __future__ import annotations

import argparse
import io
import json
import math
import os
import re
import sys
import time
from pathlib import Path

import numpy as np

from .. import __version__
from ..status import STATUS_TEXT
from ..robot import RobotFileError, default_robot_text, load_robot

__all__ = ["main"]



class UsageError(Exception):
    """A problem with what the user typed; printed as one line, exit status 2."""


#: what counts as a number, not an option, after an option taking values: -1, -1.5, -.5, -1e-3,
#: -1E+3, -inf, -nan (argparse's own pattern misses exponents)
NEGATIVE_NUMBER = re.compile(r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|infinity|nan)$",
                             re.IGNORECASE)

#: default of ``ik --tol``: orthonormality of the pose's rotation (max |singular value - 1|) and
#: the rotation (rad) about the tool axis by which a pose may miss the 5-DOF arm's reachable
#: set; large enough for the 6-decimal pose that ``fk`` prints (rounding: <= 1.5e-6)
POSE_TOL = 1e-5


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def _finite(name: str, values) -> list[float]:
    out = []
    for v in values:
        try:
            x = float(v.replace("_", "x") if isinstance(v, str) else v)
        except (ValueError, TypeError):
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


def _robot_json(robot) -> dict:
    """The robot that a JSON result is about: name, robot file (display name) and the first 16
    hex digits of its SHA-256."""
    return {"name": robot.name, "file": robot.source, "sha256": robot.sha256[:16]}


def _kinematics(robot):
    """The generated NumPy kinematics of ``robot``: for the embedded robot the committed module,
    imported without the generator (SymPy takes about a second to import)."""
    if robot.sha256 == load_robot().sha256:
        from ..generated import kinematics
        return kinematics
    from ..generator.runtime import numpy_module
    return numpy_module(robot, "kinematics")


def _fmt(values, digits=6) -> str:
    return "  ".join(f"{v: .{digits}f}" for v in values)


def _within(robot, q_deg) -> bool:
    limits = robot.joint_limits_deg
    return all(lo - 1e-9 <= v <= hi + 1e-9 for v, (lo, hi) in zip(q_deg, limits))


def _wrap(values):
    return [(v + 180.0) % 360.0 - 180.0 for v in values]


def _tolerance(value) -> float:
    tol = _finite("--tol", [value])[0]
    if not 0.0 < tol <= 0.1:
        raise UsageError(f"--tol: {value!r} must be in (0, 0.1]")
    return tol


def _proper_pose(pose, tol: float):
    """The 4x4 pose with its rotation replaced by the nearest rotation matrix (polar factor),
    after checking that it is one to ``tol``: last row 0 0 0 1, every singular value of the
    rotation within tol of 1 and det > 0 (a reflection is refused)."""
    if np.abs(pose[3] - [0.0, 0.0, 0.0, 1.0]).max() > tol:
        raise UsageError("--pose: the last row must be 0 0 0 1 (a homogeneous rigid transform)")
    u, sigma, vt = np.linalg.svd(pose[:3, :3])
    if np.abs(sigma - 1.0).max() > tol:
        raise UsageError(f"--pose: the rotation is not orthonormal to --tol {tol:g} (singular values "
                         + ", ".join(f"{v:.9g}" for v in sigma) + ")")
    if np.linalg.det(pose[:3, :3]) <= 0.0:
        raise UsageError("--pose: the rotation has determinant -1 (a reflection, not a rotation)")
    proper = pose.copy()
    proper[:3, :3] = u @ vt
    proper[3] = [0.0, 0.0, 0.0, 1.0]
    return proper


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


def _writable_folder(out: Path) -> None:
    """Refuse, before the derivation (seconds), an output folder that cannot be written: a
    file, a path under a file, a folder where no file can be created (permission, read-only
    file system). The writing itself stays atomic (``hybrid8.generator.files``)."""
    import tempfile
    from ..generator.files import describe
    if out.exists() and not out.is_dir():
        raise UsageError(f"generate: --out {out}: not a directory")
    ancestor = out
    while not ancestor.exists():
        if ancestor.parent == ancestor:
            break
        ancestor = ancestor.parent
    if ancestor.exists() and not ancestor.is_dir():
        raise UsageError(f"generate: --out {out}: {ancestor} is not a directory")
    try:
        descriptor, probe = tempfile.mkstemp(prefix=".hybrid8-probe-", dir=ancestor)
        os.close(descriptor)
        os.unlink(probe)
    except OSError as error:
        raise UsageError(f"generate: --out {out}: cannot write in {ancestor} ({describe(error)})") from None


def cmd_generate(args) -> int:
    """``generate``; an interrupt (Ctrl-C, SIGTERM) ends it with one line and 130/143, its
    worker processes killed and the folder whole (old or new)."""
    from ..generator.interrupt import exit_status, interrupts_raise
    stage = ["before writing"]
    try:
        with interrupts_raise():
            return _generate(args, stage)
    except KeyboardInterrupt as interrupt:
        where = ("nothing was written" if stage[0] == "before writing" else
                 f"{stage[0]} holds its old or its new files, never a mix")
        print(f"hybrid8 generate: interrupted; {where}", file=sys.stderr)
        return exit_status(interrupt)


def _generate(args, stage: list) -> int:
    from ..generator import OutputError, check_tree, generate_tree, write_tree
    robot = load_robot(args.robot, prefix=args.prefix) if args.robot is not None else load_robot(prefix=args.prefix)
    if args.out is not None and args.out == "":
        raise UsageError("generate: --out: the path is empty")
    out = Path(args.out) if args.out is not None else default_out(args.robot)
    if not args.check:
        _writable_folder(out)
        from ..generator.files import check_replaceable
        try:
            check_replaceable(out)
        except OutputError as error:
            raise UsageError(f"generate: {error}") from None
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
    stage[0] = str(out)
    try:
        changed = write_tree(tree, out, robot, force=args.force)
    except OutputError as error:
        raise UsageError(f"generate: {error}") from None
    say("operation counts (mul, add, div, calls, selects) of the generated functions:")
    for name, ops in tree.operations.items():
        say(f"  {name:24s} {ops['mul']:5d} {ops['add']:5d} {ops['div']:4d} {ops['call']:4d}"
            f" {ops['select']:4d}")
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
        print(json.dumps({"robot": _robot_json(robot),
                          "units": {"platform": "m", "T": "m (rotation dimensionless)",
                                    "phi": "deg", "theta": "deg", "mode": "1 = larger Z_p, -1 = smaller"},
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
    tol = _tolerance(args.tol)
    if args.pose is not None:
        pose = _proper_pose(np.array(_finite("--pose", args.pose)).reshape(4, 4), tol)
        phis, thetas, valid, branch, distance, status = kin.ik6(platform, pose, tol)
        rows = [(k, thetas[k], int(branch[k])) for k in range(4) if valid[k]]
        target_point, target_axis = pose[:3, 3], pose[:3, 0]
        if status == kin.NOT_5DOF:           # no row valid: distance says how far
            raise UsageError(f"ik: the pose is not reachable by the 5-DOF arm: its tool z axis is "
                             f"{math.degrees(float(distance)):.6f} deg (rotation about the tool "
                             "axis) from the nearest reachable pose with the same tool point and "
                             "axis; use --point/--axis for the 5-D task")
    else:
        if args.point is None or args.axis is None:
            raise UsageError("ik: give --pose (16 numbers) or both --point and --axis")
        target_point = np.array(_finite("--point", args.point))
        target_axis = np.array(_finite("--axis", args.axis))
        scale = np.abs(target_axis).max()
        if not scale > 0.0:
            raise UsageError("--axis: the tool axis must not be zero")
        target_axis = target_axis / scale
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
        print(json.dumps({"robot": _robot_json(robot),
                          "units": {"phi": "deg", "theta": "deg", "platform": "m", "point": "m",
                                    "residual": "m and 1 (max abs FK error of position and "
                                    "axis/rotation entries)", "tol": "1 and rad"},
                          "tol": tol,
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
        result["robot"] = _robot_json(robot)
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
        return command_id(robot, args, stdout=_REAL_STDOUT[-1] if _REAL_STDOUT else None)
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
    k.add_argument("--tol", default=POSE_TOL, metavar="TOL",
                   help=f"--pose: orthonormality of the rotation (max |singular value - 1|) and the "
                        f"rotation (rad) about the tool axis by which the pose may miss the arm's "
                        f"reachable set (default {POSE_TOL:g}, accepts the pose fk prints)")
    k.add_argument("--json", action="store_true")
    k.set_defaults(run=cmd_ik)

    d = with_robot(sub.add_parser("id", help="inverse dynamics along a trajectory (CSV in, CSV out)"))
    d.add_argument("trajectory", metavar="TRAJECTORY.csv",
                   help="columns t (s), phi1..phi3, theta1..theta5 (rad); optional dphi*, ddphi*, dtheta*, ddtheta*")
    d.add_argument("-o", "--output", metavar="TORQUES.csv", help="output CSV (default: standard output)")
    d.add_argument("--plot", metavar="FIG.png", help="write a PNG plot of torques and powers")
    d.add_argument("--mode", type=int, choices=(1, -1), default=None,
                   help="assembly mode at the first row (default: the robot file's); then "
                        "followed by continuity")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.set_defaults(run=cmd_id)

    e = with_robot(sub.add_parser("example", help="the paper's numerical example (§IV, Table II) rebuilt"))
    e.add_argument("--json", action="store_true")
    e.set_defaults(run=cmd_example)

    from .workspace import add_parser as add_workspace_parser
    add_workspace_parser(sub, with_robot)
    from .plan import add_parser as add_plan_parser
    add_plan_parser(sub, with_robot)
    from .energy import add_parser as add_energy_parser
    add_energy_parser(sub, with_robot)
    return parser


#: the real standard output while a command runs (its text is collected, then written once)
_REAL_STDOUT: list = []


def _write_stdout(stream, text: str) -> str | None:
    """Write ``text`` to ``stream`` at once; None, or the reason it could not be written."""
    from ..generator.files import describe
    try:
        stream.write(text)
        stream.flush()
        return None
    except BrokenPipeError:
        return "the reader closed the pipe"
    except OSError as error:
        return describe(error)


def _silence_stdout():
    """After a failed write: point file descriptor 1 at /dev/null so that the interpreter's
    final flush does not print a second error."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        pass


def _run(parser, argv) -> int:
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    if args.command == "ik" and args.pose is not None and (args.point or args.axis):
        raise UsageError("ik: give either --pose or --point/--axis, not both")
    return args.run(args)


def main(argv=None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 ``generate --check`` found a
    difference, 2 an error reported in one line on stderr, 130 interrupted). Whatever a command
    prints on standard output is collected and written once at the end, so an error leaves
    nothing half-printed; a failing write (a full disk, a closed pipe) is an error too."""
    parser = build_parser()
    real = sys.stdout
    buffer = io.StringIO()
    _REAL_STDOUT.append(real)
    sys.stdout = buffer
    code = 2
    try:
        try:
            code = _run(parser, argv)
        finally:
            sys.stdout = real
            _REAL_STDOUT.pop()
    except UsageError as error:
        print(error, file=sys.stderr)
        return 2
    except RobotFileError as error:
        print(f"hybrid8: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hybrid8: interrupted; nothing was written", file=sys.stderr)
        return 130
    except OSError as error:                         # a file-system error no command named
        from ..generator.files import describe
        where = f"{error.filename}: " if error.filename else ""
        print(f"hybrid8: {where}{describe(error)}", file=sys.stderr)
        return 2
    except Exception as error:                       # a bug: still one line, exit 3
        if os.environ.get("HYBRID8_DEBUG"):
            raise
        print(f"hybrid8: internal error ({type(error).__name__}: {error}); please report it "
              "(HYBRID8_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 3
    except SystemExit as exit_:                      # --help, --version
        text = buffer.getvalue()
        problem = _write_stdout(real, text) if text else None
        if problem:
            print(f"hybrid8: cannot write to standard output ({problem})", file=sys.stderr)
            _silence_stdout()
            return 2
        return exit_.code if isinstance(exit_.code, int) else 0
    text = buffer.getvalue()
    if text:
        problem = _write_stdout(real, text)
        if problem:
            print(f"hybrid8: cannot write to standard output ({problem})", file=sys.stderr)
            _silence_stdout()
            return 2
    return code


if __name__ == "__main__":
    sys.exit(main())
