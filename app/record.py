"""The robot record: the leading ``#`` line of every CSV file hybrid8 writes, naming the robot
(name, robot file, SHA-256 of its text), so that data never meets the wrong robot. The readers
skip ``#`` lines; ``hybrid8 id`` checks the record against the robot it runs on."""
from __future__ import annotations

import re

__all__ = ["record_line", "parse_record"]

_RECORD = re.compile(r"^#\s*hybrid8-robot:\s*name=(?P<name>\S*)\s+file=(?P<file>\S*)\s+"
                     r"sha256=(?P<sha256>[0-9a-f]{64})\s*$")


def record_line(robot) -> str:
    """The leading ``#`` line of every CSV hybrid8 writes: the robot's name, file and SHA-256."""
    name = re.sub(r"\s", "_", robot.name)
    return f"# hybrid8-robot: name={name} file={robot.source} sha256={robot.sha256}\n"


def parse_record(line: str):
    """``{"name", "file", "sha256"}`` of a robot record line, or None."""
    found = _RECORD.match(line.strip())
    return found.groupdict() if found else None
