"""hybrid8: symbolic derivations of the 8-DOF hybrid manipulator and the generator of its C and
NumPy code (see docs/layout.md for how the repository's folders map onto this package).

The generated NumPy of the embedded robot (the paper's) is ``hybrid8.generated``:

>>> from hybrid8.generated import kinematics
>>> p, status = kinematics.parallel_fk([1.2217, 1.4835, 1.1345])
>>> int(status), p.shape
(0, (3,))

Any robot file: :func:`model` (a frozen :class:`hybrid8.app.model.Model` with the robot, its
kinematics and dynamics modules and its limits; derived once, then cached on disk). The task
functions :func:`plan`, :func:`workspace`, :func:`energy` and
:func:`inverse_dynamics_trajectory` return frozen dataclasses (docs/api.md). The generated C
of the embedded robot ships inside the package: :func:`c_sources`.
"""
from __future__ import annotations

from pathlib import Path

__version__ = "0.2.0"
#: the names of the library API (hybrid8.app.api), imported on first use
_API = ("model", "Model", "plan", "PlanResult", "workspace", "WorkspaceResult", "energy",
        "EnergyResult", "inverse_dynamics_trajectory", "DynamicsResult", "read_seam",
        "read_trajectory", "load_scenario", "export_robot", "mujoco_qpos")
__all__ = ["__version__", "c_sources", "load_numpy", "compiled", *_API]


def __getattr__(name: str):
    """``hybrid8.compiled`` (the compiled batch path, hybrid8.app.compiled) and the library API
    (hybrid8.app.api), imported lazily so that importing hybrid8 stays cheap."""
    if name == "compiled":
        from .app import compiled
        return compiled
    if name in _API:
        from .app import api
        return getattr(api, name)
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
    """The NumPy :class:`Model` of a robot file (an alias of ``hybrid8.model(robot_file)``):
    ``.robot``, ``.kinematics``, ``.dynamics``."""
    from .app.model import model
    return model(robot_file)
