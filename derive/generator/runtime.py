"""The generated NumPy code of any robot, in memory: for the command line and the tests.

For the embedded default robot the committed modules under generated/python are used (they
are checked to be what the derivations give); any other robot file is derived and rendered on
the fly, through exactly the printers and templates that write generated/.
"""
from __future__ import annotations

import importlib
import types

from ..robot import Robot, load_robot
from .render import render_tree

__all__ = ["numpy_module", "module_from_source"]

_modules: dict[tuple[str, str], types.ModuleType] = {}   # (robot sha256, kind) -> module


def module_from_source(name: str, source: str) -> types.ModuleType:
    """Execute generated Python ``source`` as a fresh module called ``name``."""
    module = types.ModuleType(name)
    exec(compile(source, f"<generated {name}>", "exec"), module.__dict__)
    return module


def numpy_module(robot: Robot, kind: str = "kinematics", programs=None) -> types.ModuleType:
    """The generated NumPy module ``kind`` (a group of :data:`hybrid8.generator.groups.GROUPS`
    with a NumPy module: "kinematics", "dynamics", ...) of ``robot``.

    Without ``programs``: the committed module for the embedded robot, else the robot's
    programs derived and rendered in memory (once per robot file and kind; later calls return
    the same module). With ``programs`` (a list of :class:`hybrid8.program.Program`): exactly
    those rendered, every time (nothing is cached: for tests of the generator itself)."""
    if programs is not None:
        return _render(robot, kind, programs)
    key = (robot.sha256, kind)
    if key not in _modules:
        if robot.sha256 == load_robot().sha256:
            _modules[key] = importlib.import_module(f"hybrid8.generated.{kind}")
        else:                                   # derive only the group asked for
            from .groups import derive_group
            _modules[key] = _render(robot, kind, derive_group(kind, robot))
    return _modules[key]


def _render(robot: Robot, kind: str, programs) -> types.ModuleType:
    groups = {"kinematics": [], kind: programs}
    tree = render_tree(robot, groups)
    return module_from_source(kind, tree.files[f"python/{kind}.py"])
