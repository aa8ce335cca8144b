"""hybrid8: symbolic derivations of the 8-DOF hybrid manipulator and the generator of its C and
NumPy code (see docs/layout.md for how the repository's folders map onto this package).

The generated NumPy of the embedded robot (the paper's) is ``hybrid8.generated``:

>>> from hybrid8.generated import kinematics
>>> p, status = kinematics.parallel_fk([1.2217, 1.4835, 1.1345])
>>> int(status), p.shape
(0, (3,))

Any other robot file: :func:`load_numpy` (derives and renders it in memory, a few seconds).
The generated C of the embedded robot ships inside the package: :func:`c_sources`.
"""
from __future__ import annotations

from pathlib import Path

__version__ = "0.2.0"
__all__ = ["__version__", "c_sources", "load_numpy", "compiled"]


def __getattr__(name: str):
    """``hybrid8.compiled`` (the compiled batch path, hybrid8.app.compiled), imported lazily so
    that importing hybrid8 stays cheap."""
    if name == "compiled":
        from .app import compiled
        return compiled
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def c_sources() -> Path:
    """The folder holding the embedded robot's generated C (h8_robot.h, h8_robot.c, the
    runtime-geometry pair and CMakeLists.txt): ``generated/c`` of a checkout, ``hybrid8/c`` of
    an installed wheel."""
    from . import generated
    folder = Path(generated.__file__).resolve().parent.parent / "c"
    if not (folder / "CMakeLists.txt").is_file():
        raise FileNotFoundError(f"hybrid8: the generated C is missing from {folder}")
    return folder


def load_numpy(robot_file=None):
    """The generated NumPy modules of a robot file, as an object with ``kinematics`` and
    ``dynamics`` attributes (the same functions as ``hybrid8.generated``).

    ``robot_file``: a path, or None for the embedded robot (then ``hybrid8.generated`` itself).
    Raises :class:`hybrid8.robot.RobotFileError` for a bad file."""
    from types import SimpleNamespace

    from .generator.runtime import numpy_module
    from .robot import load_robot
    robot = load_robot(robot_file) if robot_file is not None else load_robot()
    return SimpleNamespace(robot=robot, kinematics=numpy_module(robot, "kinematics"),
                           dynamics=numpy_module(robot, "dynamics"))
