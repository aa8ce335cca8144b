"""All dynamics programs of one robot (filled in by derive/rnea.py and derive/lagrange.py)."""
from __future__ import annotations

from .program import Program
from .robot import Robot

__all__ = ["dynamics_programs"]


def dynamics_programs(robot: Robot) -> list[Program]:
    """Programs of the inverse dynamics (none yet)."""
    return []
