"""The generated NumPy code of any robot, in memory: for the command line and the tests.

For the embedded default robot the committed modules under generated/python are used (they
are checked to be what the derivations give); any other robot file is derived and rendered on
the fly, through exactly the printers and templates that write generated/.
"""
from __future__ import annotations

import types

from ..robot import Robot, load_robot
from .render import render_tree

__all__ = ["numpy_module", "module_from_source"]

_cache: dict[str, types.ModuleType] = {}


def module_from_source(name: str, source: str) -> types.ModuleType:
    """Execute generated Python ``source`` as a fresh module called ``name``."""
    module = types.ModuleType(name)
    exec(compile(source, f"<generated {name}>", "exec"), module.__dict__)
    return module


def numpy_module(robot: Robot, kind: str = "kinematics", programs=None) -> types.ModuleType:
    """The generated NumPy module ``kind`` of ``robot`` ("kinematics", or "dynamics")."""
    key = f"{robot.sha256}:{kind}"
    if key in _cache:
        return _cache[key]
    if programs is None and robot.sha256 == load_robot().sha256:
        import importlib
        module = importlib.import_module(f"hybrid8.generated.{kind}")
    else:
        if programs is None:                 # derive only the group asked for
            from ..dynamics import dynamics_programs
            from ..kinematics import kinematics_programs
            programs = {"kinematics": kinematics_programs, "dynamics": dynamics_programs}[kind](robot)
        groups = {"kinematics": [], kind: programs}
        tree = render_tree(robot, groups, {"L0": robot.serial.L0})
        module = module_from_source(kind, tree.files[f"python/{kind}.py"])
    _cache[key] = module
    return module
