"""``hybrid8 show (--phi P1 P2 P3 --theta T1..T5 | --trajectory TRAJ.csv [--frames N]) -o
POSE.png [--mode M] [--renderer R] [--robot FILE]``: the adapter of
:func:`hybrid8.app.show.render_robot` (a picture of a configuration or a few frames along a
trajectory; docs/export.md)."""
from __future__ import annotations

import numpy as np

from .common import UsageError, check_record, finite, robot_of, say
from .model import model_of
from .output import Outputs
from .plotting import require_matplotlib
from .show import MAX_FRAMES, RENDERERS, render_robot

__all__ = ["add_parsers", "cmd_show"]


def _frames(value) -> int:
    try:
        count = int(value)
    except (TypeError, ValueError):
        raise UsageError(f"show: --frames: {value!r} is not a whole number") from None
    if not 2 <= count <= MAX_FRAMES:
        raise UsageError(f"show: --frames: {value!r} must lie in [2, {MAX_FRAMES}]")
    return count


def cmd_show(args) -> int:
    """Write the picture."""
    if (args.trajectory is None) == (args.phi is None and args.theta is None):
        raise UsageError("show: give either --phi and --theta, or --trajectory")
    if args.trajectory is None and (args.phi is None or args.theta is None):
        raise UsageError("show: give both --phi (3 angles) and --theta (5 angles), in degrees")
    outputs = Outputs("show", inputs={"robot": args.robot, "trajectory": args.trajectory})
    outputs.file("-o", args.output)
    require_matplotlib("show")
    robot = robot_of(args)
    if args.trajectory is not None:
        from .api import read_trajectory
        trajectory = read_trajectory(args.trajectory)
        check_record(trajectory.record, robot, args.trajectory, given=args.robot is not None)
        count = _frames(args.frames)
        index = np.unique(np.linspace(0, len(trajectory.t) - 1, count).round().astype(int))
        q = trajectory.q[index]
    else:
        phi, theta = finite("--phi", args.phi), finite("--theta", args.theta)
        q = np.radians(phi + theta)
    png, used = render_robot(model_of(robot), q, args.mode, args.renderer)
    outputs.put("-o", png)
    with outputs:
        outputs.commit()
    say("show", args.quiet)(f"wrote {outputs.path('-o')} ({used})")
    return 0


def add_parsers(sub, with_robot):
    """Register ``hybrid8 show``."""
    s = with_robot(sub.add_parser(
        "show", help="a picture of the robot: legs, platform, arm, tool axis (PNG)"))
    s.add_argument("--phi", nargs=3, metavar=("P1", "P2", "P3"), help="actuator angles, deg")
    s.add_argument("--theta", nargs=5, metavar=("T1", "T2", "T3", "T4", "T5"),
                   help="arm joint angles, deg")
    s.add_argument("--trajectory", metavar="TRAJ.csv",
                   help="a trajectory CSV (hybrid8 plan's: t s, phi/theta rad): draw --frames "
                        "configurations along it")
    s.add_argument("--frames", default=4, metavar="N",
                   help=f"configurations drawn along --trajectory (a count, 2..{MAX_FRAMES}, default 4)")
    s.add_argument("--mode", type=int, choices=(1, -1), default=None,
                   help="assembly mode (1: larger Z_p, -1: smaller; default the robot file's)")
    s.add_argument("--renderer", choices=RENDERERS, default="auto",
                   help="text: mujoco (off-screen, needs EGL or OSMesa), matplotlib, or auto "
                        "(MuJoCo where it renders headless, else matplotlib; default)")
    s.add_argument("-o", "--output", required=True, metavar="POSE.png", help="the PNG to write")
    s.add_argument("--quiet", action="store_true", help="no notes on stderr")
    s.set_defaults(run=cmd_show)
    return s
