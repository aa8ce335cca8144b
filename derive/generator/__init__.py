"""The generator: programs of the derivations -> CSE -> C and NumPy printers -> templates.

>>> from derive.robot import load_robot
>>> tree = generate_tree(load_robot())
>>> sorted(tree.files)[:3]
['__init__.py', 'c/CMakeLists.txt', 'c/h8_robot.c']
"""
from __future__ import annotations

import time
from pathlib import Path

from ..dynamics import dynamics_programs
from ..kinematics import geometry_programs, kinematics_programs
from ..robot import Robot
from .render import GeneratedTree, render_tree

__all__ = ["generate_tree", "write_tree", "check_tree", "GeneratedTree"]


def generate_tree(robot: Robot, progress=None) -> GeneratedTree:
    """Derive every program of ``robot`` and render the generated tree (relative paths)."""
    say = progress or (lambda message: None)
    start = time.perf_counter()
    say("deriving kinematics")
    groups = {"kinematics": kinematics_programs(robot)}
    say(f"  {len(groups['kinematics'])} kinematic functions in {time.perf_counter() - start:.1f} s")
    say("deriving dynamics")
    groups["dynamics"] = dynamics_programs(robot)
    groups["geometry"] = geometry_programs(robot)
    derive_seconds = time.perf_counter() - start
    say(f"  {len(groups['dynamics'])} dynamics functions, {len(groups['geometry'])} with runtime "
        f"geometry; {derive_seconds:.1f} s in all; CSE and rendering")
    tree = render_tree(robot, groups, {"L0": robot.serial.L0})
    tree.seconds["derive"] = derive_seconds
    return tree


def write_tree(tree: GeneratedTree, out: Path) -> list[str]:
    """Write the tree under ``out``; return the relative paths that changed."""
    changed = []
    for relative, text in sorted(tree.files.items()):
        path = out / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
            changed.append(relative)
    return changed


def check_tree(tree: GeneratedTree, out: Path) -> list[str]:
    """Relative paths under ``out`` that differ from ``tree`` (missing, changed, or extra files
    in the generated folders)."""
    problems = []
    for relative, text in sorted(tree.files.items()):
        path = out / relative
        if not path.exists():
            problems.append(f"{relative}: missing")
        elif path.read_text(encoding="utf-8") != text:
            problems.append(f"{relative}: differs from what the derivations give")
    if out.exists():
        for path in sorted(out.rglob("*")):
            relative = path.relative_to(out).as_posix()
            if path.is_file() and "__pycache__" not in relative and relative not in tree.files:
                problems.append(f"{relative}: not produced by the generator")
    return problems
