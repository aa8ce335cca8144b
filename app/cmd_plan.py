"""``hybrid8 plan SEAM.csv [-o JOINTS.csv] [--strategy parked|moving|optimal] [--report REPORT.json]
[--plot FIG.png] [--max-samples N] [--robot FILE]``: the adapter of :func:`hybrid8.plan`
(the seam format and the objective: :mod:`hybrid8.app.plan`, docs/tasks.md)."""
from __future__ import annotations

import json

from .api import plan
from .common import robot_of, say
from .output import Outputs
from .plan import MAX_SAMPLES, read_seam
from .plotting import render_plan, require_matplotlib
from .trajectory_csv import joints_csv_text

__all__ = ["add_parsers", "cmd_plan"]


def cmd_plan(args) -> int:
    outputs = Outputs("plan", inputs={"seam": args.seam, "robot": args.robot})
    outputs.file("-o", args.output)
    outputs.file("--report", args.report)
    outputs.file("--plot", args.plot)
    if args.plot is not None:
        require_matplotlib("--plot")
    note = say("plan", args.quiet)
    max_samples = int(args.max_samples)
    seam = read_seam(args.seam, max_samples=max_samples)
    robot = robot_of(args)
    note(f"{seam.name}, {len(seam.t)} samples, strategy {args.strategy}, robot '{robot.name}' "
         f"({robot.source}): searching ...")
    result = plan(robot, seam, args.strategy)
    text = joints_csv_text(result.t, result.q, result.dq, result.ddq, robot=robot,
                           comment=f"hybrid8 plan {seam.name} --strategy {args.strategy}, "
                                   f"robot '{robot.name}'; rad, rad/s, rad/s^2")
    report = json.dumps(result.as_json(), indent=2) + "\n"
    if args.output:
        outputs.put("-o", text)
    if args.report:
        outputs.put("--report", report)
    if args.plot:
        outputs.put("--plot", render_plan(result.t, result.q, result.dq, result.platform,
                                          f"hybrid8 plan {seam.name} ({args.strategy}), robot "
                                          f"'{robot.name}'"))
    with outputs:
        outputs.commit()
    if not args.output:
        print(text, end="")
    o = result.objective
    note(f"{len(result.t)} rows; platform {result.platform_m}; objective S = {o['S']:.3f}, "
         f"static arm torque RMS {o['static_arm_torque_rms_Nm']:.3f} N m; FK residual "
         f"{result.fk_residual_max:.1e}")
    return 0


def _positive_int(text):
    import argparse
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 5:
        raise argparse.ArgumentTypeError(f"{text!r} must be at least 5")
    return value


def add_parsers(sub, with_robot) -> None:
    """Register ``hybrid8 plan``."""
    p = with_robot(sub.add_parser("plan", help="plan the 8 joints for a welding seam "
                                  "(tool point + axis); CSV for hybrid8 id"))
    p.add_argument("seam", metavar="SEAM.csv",
                   help="columns t (s), x y z (tool point, m), ux uy uz (tool axis, dimensionless)")
    p.add_argument("-o", "--output", metavar="JOINTS.csv",
                   help="joint trajectory CSV: t (s), angles (rad), rates (rad/s), accelerations "
                        "(rad/s^2) (default: standard output)")
    p.add_argument("--strategy", choices=("parked", "moving", "optimal"), default="parked",
                   help="parked: one platform position for the whole seam; moving: the "
                        "platform follows the tool point with a constant offset; optimal: the "
                        "platform carries the share of the translation that minimises the "
                        "drive energy plus the torch roll travel (no unit)")
    p.add_argument("--report", metavar="REPORT.json",
                   help="write the plan's report as JSON (units in its key names: _m, _deg, _Nm)")
    p.add_argument("--plot", metavar="FIG.png",
                   help="PNG of joint angles (deg), rates (deg/s) and the platform (m)")
    p.add_argument("--max-samples", type=_positive_int, default=MAX_SAMPLES, metavar="N",
                   help=f"the most seam samples accepted (count; default {MAX_SAMPLES})")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(run=cmd_plan)

