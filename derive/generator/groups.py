"""The program groups of a robot: the one registry that the generator, the in-memory NumPy
modules and the compiled path read.

A group is a list of programs derived from the robot by one function. A group with a NumPy
module (``numpy``) becomes ``generated/python/NAME.py`` (template ``python/NAME.py.jinja``,
imported by ``hybrid8.generated``), its programs C functions of ``{prefix}robot.{h,c}`` and
batch entry points of the compiled path (``hybrid8.compiled.NAME``); the runtime-geometry group
(``numpy`` false) becomes the C pair ``{prefix}robot_geometry.{h,c}`` only. Adding a group is
one entry of :data:`GROUPS` (and its NumPy template, where it has a module).

Importing this module imports neither SymPy nor the derivations (the compiled path reads it
when it loads a cached library): ``derivation`` names the function, imported on first use.

>>> [group.name for group in GROUPS]
['kinematics', 'dynamics', 'geometry', 'dynamics_beta']
>>> numpy_groups()
('kinematics', 'dynamics')
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass

__all__ = ["Group", "GROUPS", "group", "numpy_groups", "derive_group", "derive_order"]


@dataclass(frozen=True)
class Group:
    """One program group.

    name: the NumPy module's name (or, without one, the group's); derivation:
    ``"module:function"`` inside the hybrid8 package, the function taking the robot and
    returning its programs; numpy: whether the group is a NumPy module (and batch entry points
    of the compiled path); parallel_keys, serial_keys: the robot-file keys folded into the
    group's ``parallel_*``/``platform_*`` and ``serial_*`` functions (named in the one-line
    error of a folded constant out of range), the whole robot's functions naming both (and L0)
    unless ``all_keys`` says otherwise; derive_rank: the derivations run longest first (lower
    first), so that parallel workers finish together."""
    name: str
    derivation: str
    numpy: bool = True
    parallel_keys: str = "[parallel] a, b, r, h, beta"
    serial_keys: str = "[serial] L1, L2, L3"
    all_keys: str | None = None
    derive_rank: int = 0

    @property
    def template(self) -> str:
        """The NumPy module's template (groups with a module)."""
        return f"python/{self.name}.py.jinja"

    def keys_of(self, function: str) -> str:
        """The robot-file keys folded into ``function`` of this group."""
        if function.startswith(("parallel_", "platform_")):
            return self.parallel_keys
        if function.startswith("serial_"):
            return self.serial_keys
        return self.all_keys or f"{self.parallel_keys}; {self.serial_keys}, L0"


#: The groups, in the order in which their functions appear in the generated files.
GROUPS = (
    Group("kinematics", "kinematics:kinematics_programs", derive_rank=1),
    Group("dynamics", "dynamics:dynamics_programs",
          parallel_keys="[parallel] a, b, r, h, beta, m_p, m_a, m_b, [robot] gravity",
          serial_keys="[serial] L1, L2, L3, [serial.link] mass, com, inertia, [robot] gravity",
          derive_rank=0),
    Group("geometry", "kinematics:geometry_programs", numpy=False,
          parallel_keys="[parallel] beta", serial_keys="[parallel] beta",
          all_keys="[parallel] beta", derive_rank=2),      # the lengths are read at run time
    Group("dynamics_beta", "identification:beta_programs", numpy=False,
          parallel_keys="[parallel] a, b, r, h, beta, [robot] gravity",
          serial_keys="[serial] L1, L2, L3, [robot] gravity", derive_rank=0),
)


def group(name: str) -> Group:
    """The group called ``name``; KeyError naming the groups otherwise."""
    for candidate in GROUPS:
        if candidate.name == name:
            return candidate
    raise KeyError(f"no program group {name!r} (groups: {', '.join(g.name for g in GROUPS)})")


def numpy_groups() -> tuple[str, ...]:
    """The names of the groups with a NumPy module, in registry order."""
    return tuple(g.name for g in GROUPS if g.numpy)


def derive_order() -> list[str]:
    """The group names in the order their derivations are started (longest first)."""
    return [g.name for g in sorted(GROUPS, key=lambda g: g.derive_rank)]


def derive_group(name: str, robot) -> list:
    """The programs of group ``name`` for ``robot`` (imports the derivation: SymPy)."""
    module, function = group(name).derivation.split(":")
    return getattr(importlib.import_module(f"hybrid8.{module}"), function)(robot)
