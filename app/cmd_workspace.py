"""``hybrid8 workspace [--resolution M] [--singular-threshold S] [--json] [--plot FIG.png]
[--compare FILE] [--floor Z] [--quiet] [--robot FILE]``: the adapter of :func:`hybrid8.workspace` (the
method: :mod:`hybrid8.app.workspace`, docs/workspace.md)."""
from __future__ import annotations

import json
import sys
import time

from ..robot import RobotFileError, load_robot
from .api import workspace
from .common import robot_of
from .output import Outputs
from .plotting import render_workspace, require_matplotlib
from .workspace import (DEFAULT_RESOLUTION_M, DEFAULT_SINGULAR_THRESHOLD, MAX_LATTICE_POINTS,
                        WorkspaceError, check_floor, check_lattice_size, check_resolution,
                        check_threshold)

__all__ = ["add_parsers", "cmd_workspace"]


def cmd_workspace(args) -> int:
    """Print the volumes (or JSON) and write the plot."""
    outputs = Outputs("workspace", inputs={"robot": args.robot, "comparator": args.compare})
    outputs.file("--plot", args.plot)
    h = check_resolution(args.resolution)
    threshold = check_threshold(args.singular_threshold)
    floor_z = check_floor(args.floor)
    if args.plot is not None:
        require_matplotlib("--plot")
    compare = None
    if args.compare is not None:
        try:
            compare = load_robot(args.compare)
        except RobotFileError as error:
            raise WorkspaceError(f"--compare: {error}") from None
    robot = robot_of(args)
    check_lattice_size(robot, h)
    if compare is not None:
        check_lattice_size(compare, h)
    live = sys.stderr.isatty()

    def say(message, transient=False):
        if args.quiet or (transient and not live):
            return
        end = "\r" if transient else "\n"
        print(f"{message:<60s}", end=end, file=sys.stderr, flush=True)

    start = time.perf_counter()
    result = workspace(robot, h, threshold, compare=compare, progress=say, floor_z=floor_z)
    if args.plot is not None:
        outputs.put("--plot", render_workspace(robot.name, result, result.grids,
                                               compare.name if compare is not None else None))
        with outputs:
            outputs.commit()
        say(f"workspace: wrote {args.plot}")
    say(f"workspace: done in {time.perf_counter() - start:.1f} s")
    if args.json:
        print(json.dumps(result.as_json(), indent=2))
        return 0
    err = result.error_estimate_m3
    print(f"workspace of robot '{robot.name}', lattice {h:g} m (volumes in m^3, +- error estimate)")
    print(f"  platform positions     {result.platform_m3:9.4f} +- {err['platform']:.4f}")
    print(f"  arm tool points        {result.arm_m3:9.4f} +- {err['arm']:.4f}  (arm base frame)")
    print(f"  hybrid tool points     {result.hybrid_m3:9.4f} +- {err['hybrid']:.4f}")
    print(f"    extrapolated         {result.hybrid_extrapolated_m3:9.4f}  (2 V(h) - V(2h); the "
          "lattice sum is low to first order in h)")
    print(f"    via non-singular p   {result.hybrid_nonsingular_m3:9.4f} +- {err['hybrid_nonsingular']:.4f}")
    print(f"  singular fraction      {result.singular_fraction:9.4f} +- "
          f"{result.singular_fraction_error:.4f}  of the platform volume "
          f"(|direct measure| < {threshold:g} for every admissible leg-branch combination)")
    print(f"  arm singular fraction  {result.arm_singular_fraction:9.4f} +- "
          f"{result.arm_singular_fraction_error:.4f}  of the arm volume (no admissible solution "
          f"found with both |serial_singularity| measures >= {threshold:g})")
    if result.floor_z_m is not None:
        print(f"  (only platform positions and tool points at z >= {result.floor_z_m:g} m)")
    print("  working modes (leg combination, side of the direct-singular surface): platform / "
          "hybrid m^3, near-singular share, near-singular points inside (not on its boundary)")
    for w in sorted(result.by_working_set, key=lambda w: -w["hybrid_m3"]):
        print(f"    legs {''.join(map(str, w['legs']))} sign {w['sign']:+d}  {w['platform_m3']:7.3f} / "
              f"{w['hybrid_m3']:7.3f}  {w['singular_fraction']:6.3f}  {w['interior_singular_points']}")
    if result.compare is not None:
        c = result.compare
        ratio = result.hybrid_over_compare
        print(f"  comparator arm         {c['arm_m3']:9.4f} +- {c['error_estimate_m3']:.4f}  "
              f"('{c['robot']['name']}', fixed base; hybrid / comparator = "
              + (f"{ratio:.3f})" if ratio is not None else "undefined: it reaches nothing)"))
    return 0


def add_parsers(sub, with_robot):
    """Register ``hybrid8 workspace``."""
    w = with_robot(sub.add_parser(
        "workspace", help="volumes of the platform, arm and hybrid workspaces, singular fraction"))
    w.add_argument("--resolution", default=DEFAULT_RESOLUTION_M, metavar="M",
                   help=f"lattice spacing, m (default {DEFAULT_RESOLUTION_M:g}; finer costs "
                        f"memory: at most {MAX_LATTICE_POINTS:.1e} lattice points)")
    w.add_argument("--singular-threshold", default=DEFAULT_SINGULAR_THRESHOLD, metavar="S",
                   help="|singularity measure| below S counts as singular (dimensionless, in "
                        f"[0, 1); default {DEFAULT_SINGULAR_THRESHOLD:g})")
    w.add_argument("--json", action="store_true", help="print the result as JSON (volumes m^3)")
    w.add_argument("--plot", metavar="FIG.png", help="write a PNG of workspace slices (axes in m)")
    w.add_argument("--compare", metavar="FILE",
                   help="robot file of a fixed-base serial comparator (lengths m, angles deg)")
    w.add_argument("--floor", metavar="Z", default=None,
                   help="count only platform positions and tool points at or above z = Z (m), "
                        "e.g. 0 for the base plane")
    w.add_argument("--quiet", action="store_true", help="no progress on stderr")
    w.set_defaults(run=cmd_workspace)
    return w
