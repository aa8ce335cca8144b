"""The basic commands: ``generate`` (the code of a robot file), ``robot`` (the template robot
file), ``fk`` and ``ik`` (kinematics in degrees and metres) and ``example`` (the paper's
numerical example rebuilt). Angles in degrees and lengths in metres, as the paper prints them;
``--json`` gives machine-readable output with the units named in it."""
from __future__ import annotations

import contextlib
import json
import math
import os
import re
import sys
import time
from pathlib import Path

import numpy as np

from ..robot import default_robot_text, load_robot
from ..status import STATUS_TEXT
from .common import (TEMPLATE_NAME, Terminated, UsageError, finite as _finite, fmt as _fmt,
                     robot_json as _robot_json, robot_of as _robot, within as _within,
                     wrap as _wrap)
from .model import kinematics_of as _kinematics, store_numpy

__all__ = ["add_parsers", "default_out", "POSE_TOL", "template_text"]

#: the rotation (rad) about the tool axis by which a pose may miss the 5-DOF arm's reachable
#: set; large enough for the 6-decimal pose that ``fk`` prints (rounding: <= 1.5e-6)
POSE_TOL = 1e-5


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
    sys.stdout.write(template_text())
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


@contextlib.contextmanager
def workers_stopped_on_signals():
    """While the derivations run in worker processes: SIGINT and SIGTERM first kill the workers
    (so that the pool's shutdown does not wait for them), then raise KeyboardInterrupt or
    :class:`hybrid8.app.common.Terminated` as usual."""
    import multiprocessing
    import signal

    def handler(signum, frame):
        for child in multiprocessing.active_children():
            child.kill()
        raise KeyboardInterrupt() if signum == signal.SIGINT else Terminated()

    previous = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    except ValueError:                                 # not the main thread
        pass
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def cmd_generate(args) -> int:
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
    from .tree_cache import cached_tree
    with workers_stopped_on_signals():
        tree = cached_tree(robot, lambda: generate_tree(robot, progress=say), say)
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
    try:                  # the NumPy just written, for hybrid8.model(robot file) in any process
        if args.robot is not None:
            store_numpy(robot, {kind: tree.files[f"python/{kind}.py"] for kind in ("kinematics", "dynamics")})
    except (OSError, KeyError) as error:
        say(f"note: the NumPy cache was not updated ({type(error).__name__}: {error})")
    say("operation counts (mul, add, div, calls, selects) of the generated functions:")
    for name, ops in tree.operations.items():
        say(f"  {name:24s} {ops['mul']:5d} {ops['add']:5d} {ops['div']:4d} {ops['call']:4d}"
            f" {ops['select']:4d}")
    say(f"wrote {len(changed)} changed of {len(tree.files)} files under {out} in {elapsed:.1f} s "
        f"(derive {tree.seconds.get('derive', 0):.1f} s, CSE {tree.seconds.get('cse', 0):.1f} s, "
        f"render {tree.seconds.get('render', 0):.1f} s)")
    return 0


def radians_hint(command: str, values, options: str) -> None:
    """A one-line note on stderr when every angle given lies within +-2 pi and one is not
    zero: probably radians where degrees are expected."""
    if any(v != 0.0 for v in values) and all(abs(v) <= 2.0 * math.pi for v in values):
        print(f"hybrid8 {command}: note: every angle of {options} lies within +-2 pi: radians? "
              "they are read in degrees", file=sys.stderr)


def cmd_fk(args) -> int:
    robot = _robot(args)
    phi = _finite("--phi", args.phi)
    theta = _finite("--theta", args.theta)
    radians_hint("fk", phi + theta, "--phi/--theta")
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
    if args.pose is not None and (args.point or args.axis):
        raise UsageError("ik: give either --pose or --point/--axis, not both")
    robot = _robot(args)
    kin = _kinematics(robot)
    platform = np.array(_finite("--platform", args.platform))
    if np.abs(platform).max() > 100.0:
        raise UsageError(f"ik: --platform: a coordinate is {np.abs(platform).max():g} m (limit 100 m): "
                         "the position is read in metres; millimetres?")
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
        if np.abs(target_point).max() > 100.0:
            raise UsageError(f"ik: --point: a coordinate is {np.abs(target_point).max():g} m (limit "
                             "100 m): the point is read in metres; millimetres?")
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




def template_text() -> str:
    """The robot file that ``hybrid8 robot`` prints: the embedded robot's, with its name replaced
    by a placeholder (:data:`hybrid8.app.common.TEMPLATE_NAME`) to be changed, so that a copy
    never passes for the paper robot in the records of the files hybrid8 writes."""
    text = default_robot_text()
    return re.sub(r'^name = "[^"]*"', f'name = "{TEMPLATE_NAME}"             # name your robot: '
                  'every output records it', text, count=1, flags=re.MULTILINE)


def add_parsers(sub, with_robot) -> None:
    """Register generate, robot, fk, ik and example."""
    g = with_robot(sub.add_parser("generate", help="regenerate the C and NumPy code"))
    g.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (default: ./generated for the embedded robot, "
                        "./generated_<stem> for --robot <stem>.toml)")
    g.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 if DIR is not byte-identical to what the "
                        "derivations give (extra files count)")
    g.add_argument("--force", action="store_true",
                   help="replace DIR even if it holds code of another robot file or files "
                        "hybrid8 did not generate")
    g.add_argument("--prefix", default=None, metavar="P",
                   help="C symbol prefix (text, no unit), e.g. arm_ (default: [codegen] prefix, "
                        "else h8_)")
    g.add_argument("--quiet", action="store_true", help="no progress output on stderr")
    g.set_defaults(run=cmd_generate)

    sub.add_parser("robot", help="print a template robot file (the embedded robot's values, "
                   "a name to change)").set_defaults(run=cmd_robot)

    f = with_robot(sub.add_parser("fk", help="forward kinematics (degrees)"))
    f.add_argument("--phi", nargs=3, required=True, metavar=("P1", "P2", "P3"),
                   help="parallel actuator angles, deg")
    f.add_argument("--theta", nargs=5, required=True, metavar=("T1", "T2", "T3", "T4", "T5"),
                   help="arm joint angles, deg")
    f.add_argument("--mode", type=int, choices=(1, -1), default=1,
                   help="assembly mode (1: larger platform height Z_p, -1: smaller; no unit)")
    f.add_argument("--json", action="store_true", help="print JSON (units named in it)")
    f.set_defaults(run=cmd_fk)

    k = with_robot(sub.add_parser("ik", help="inverse kinematics for a platform position, every solution"))
    k.add_argument("--platform", nargs=3, required=True, metavar=("X", "Y", "Z"),
                   help="platform position, m (ground frame)")
    k.add_argument("--pose", nargs=16, metavar="T",
                   help="4x4 tool pose, row-major (ground frame; rotation dimensionless, position m)")
    k.add_argument("--point", nargs=3, metavar=("X", "Y", "Z"), help="tool point, m (ground frame)")
    k.add_argument("--axis", nargs=3, metavar=("UX", "UY", "UZ"),
                   help="tool axis direction (ground frame; dimensionless, normalised here)")
    k.add_argument("--within-limits", action="store_true", help="keep only solutions inside the joint limits")
    k.add_argument("--tol", default=POSE_TOL, metavar="TOL",
                   help=f"--pose: orthonormality of the rotation (max |singular value - 1|, "
                        f"dimensionless) and the rotation (rad) about the tool axis by which the "
                        f"pose may miss the arm's reachable set (default {POSE_TOL:g}, accepts "
                        "the pose fk prints)")
    k.add_argument("--json", action="store_true", help="print JSON (units named in it)")
    k.set_defaults(run=cmd_ik)

    e = with_robot(sub.add_parser("example", help="the paper's numerical example (§IV, Table II) rebuilt"))
    e.add_argument("--json", action="store_true", help="print JSON (units named in it)")
    e.set_defaults(run=cmd_example)
