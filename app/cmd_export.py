"""``hybrid8 export [--mjcf ROBOT.xml] [--urdf ROBOT.urdf] [--robot FILE]``: the adapter of
:func:`hybrid8.export_robot` (the robot for MuJoCo with its leg loops closed, and the tree for
URDF tools; docs/export.md)."""
from __future__ import annotations

from .common import UsageError, robot_of, say
from .export import export_robot
from .model import model_of
from .output import Outputs

__all__ = ["add_parsers", "cmd_export"]


def cmd_export(args) -> int:
    """Write the requested files (all or nothing)."""
    if args.mjcf is None and args.urdf is None:
        raise UsageError("export: give --mjcf ROBOT.xml and/or --urdf ROBOT.urdf")
    outputs = Outputs("export", inputs={"robot": args.robot})
    outputs.file("--mjcf", args.mjcf)
    outputs.file("--urdf", args.urdf)
    model = model_of(robot_of(args))
    note = say("export", args.quiet)
    for option, fmt in (("--mjcf", "mjcf"), ("--urdf", "urdf")):
        if outputs.requested(option):
            result = export_robot(model, fmt)
            outputs.put(option, result.text)
            if fmt == "mjcf" and result.home_deg is None:
                note("note: the paper's example angles are outside the joint limits or do not "
                     "assemble: the MJCF has no keyframe 'home' (hybrid8.mujoco_qpos gives a state)")
    with outputs:
        outputs.commit()
    for option in ("--mjcf", "--urdf"):
        if outputs.requested(option):
            note(f"wrote {outputs.path(option)}")
    return 0


def add_parsers(sub, with_robot):
    """Register ``hybrid8 export``."""
    e = with_robot(sub.add_parser(
        "export", help="the robot as MJCF (MuJoCo, leg loops closed) and URDF (the tree)"))
    e.add_argument("--mjcf", metavar="ROBOT.xml",
                   help="write the MJCF: the whole robot, the leg loops closed by connect "
                        "equalities, motors phi1..3, theta1..5 (SI units, rad)")
    e.add_argument("--urdf", metavar="ROBOT.urdf",
                   help="write the URDF: the tree (platform on three prismatic joints, legs "
                        "open), the loop closures stated in a comment (SI units, rad)")
    e.add_argument("--quiet", action="store_true", help="no notes on stderr")
    e.set_defaults(run=cmd_export)
    return e
