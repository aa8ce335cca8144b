"""The helpers every command shares: the argument parser class, one-line usage errors, number
parsing, the robot of a command (``--robot``) and the robot record that travels with the data.
Commands import this module and :mod:`hybrid8.app.output`, never :mod:`hybrid8.app.cli`.
"""
from __future__ import annotations

import argparse
import math
import re
import sys

from ..robot import load_robot
from .record import parse_record, record_line

__all__ = ["UsageError", "Parser", "NEGATIVE_NUMBER", "finite", "number", "robot_of",
           "robot_json", "record_line", "parse_record", "check_record", "say", "fmt",
           "within", "wrap", "TEMPLATE_NAME", "ROBOT_HELP"]


class UsageError(Exception):
    """A problem with what the user typed; printed as one line, exit status 2."""


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that every ``finally`` (temporary files) runs;
    exit status 143."""


#: what counts as a number, not an option, after an option taking values: -1, -1.5, -.5, -1e-3,
#: -1E+3, -inf, -nan (argparse's own pattern misses exponents)
NEGATIVE_NUMBER = re.compile(r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|infinity|nan)$",
                             re.IGNORECASE)

#: the robot name that ``hybrid8 robot`` prints: a placeholder to be replaced by the user's own
TEMPLATE_NAME = "my_robot"
ROBOT_HELP = ("robot TOML file (lengths m, angles deg, masses kg, inertias kg m^2; default: the "
              "embedded paper robot)")


class Parser(argparse.ArgumentParser):
    """argparse with errors as :class:`UsageError` and negative numbers (with exponents) read
    as values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def finite(name: str, values) -> list[float]:
    """The values as finite floats, or UsageError naming ``name``."""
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


def number(name: str, value, lo: float, hi: float, unit: str) -> float:
    """One finite number in [lo, hi] (``unit`` named in the message), or UsageError."""
    x = finite(name, [value])[0]
    if not lo <= x <= hi:
        raise UsageError(f"{name}: {value!r} must lie in [{lo:g}, {hi:g}] {unit}")
    return x


def say(command: str, quiet: bool = False):
    """A one-argument function printing ``hybrid8 COMMAND: message`` lines on stderr."""
    if quiet:
        return lambda message: None
    return lambda message: print(f"hybrid8 {command}: {message}", file=sys.stderr, flush=True)


def robot_of(args, option: str = "--robot"):
    """The robot a command runs on: ``args.robot`` (a file) or the embedded robot. A note on
    stderr when a robot file still has the template's placeholder name."""
    path = getattr(args, "robot", None)
    robot = load_robot(path) if path is not None else load_robot()
    if path is not None and robot.name == TEMPLATE_NAME:
        print(f"hybrid8: note: robot file {path} still has the template's name '{TEMPLATE_NAME}'; "
              "name your robot in [robot] name (every output records it)", file=sys.stderr)
    return robot


def robot_json(robot) -> dict:
    """The robot that a JSON result is about: name, robot file (display name), SHA-256 of its
    text (64 hex digits)."""
    return {"name": robot.name, "file": robot.source, "sha256": robot.sha256}


# --- the robot record of CSV files ----------------------------------------------------------------

def check_record(record, robot, what: str, given: bool) -> None:
    """Refuse (UsageError, one line naming both robots) data made for another robot: ``record``
    (from the data's file, or None: nothing to check) against the ``robot`` the command runs
    on (``given``: whether ``--robot`` named it)."""
    if record is None or record["sha256"] == robot.sha256:
        return
    how = "--robot names" if given else "without --robot, the command uses"
    raise UsageError(f"{what} was made for robot '{record['name']}' ({record['file']}, sha256 "
                     f"{record['sha256'][:16]}), but {how} robot '{robot.name}' ({robot.source}, "
                     f"sha256 {robot.sha256[:16]}); give --robot with the robot file it was made for")


#: the real standard output while a command runs (its text is collected, then written once)
_REAL_STDOUT: list = []


def real_stdout():
    """The process's standard output while a command runs (for commands that stream, ``id``)."""
    return _REAL_STDOUT[-1] if _REAL_STDOUT else sys.stdout


def fmt(values, digits=6) -> str:
    return "  ".join(f"{v: .{digits}f}" for v in values)


def within(robot, q_deg) -> bool:
    limits = robot.joint_limits_deg
    return all(lo - 1e-9 <= v <= hi + 1e-9 for v, (lo, hi) in zip(q_deg, limits))


def wrap(values):
    return [(v + 180.0) % 360.0 - 180.0 for v in values]
