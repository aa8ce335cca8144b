"""The library API of hybrid8: one :class:`Model` per robot file and the task functions, each
taking arrays or files and returning a frozen dataclass whose fields are named as the keys of
the matching command's JSON (docs/api.md). Nothing here prints, parses arguments or writes a
file; the commands (``hybrid8 plan``, ``workspace``, ``energy``, ``id``) are adapters over
these functions.

``model`` may be a :class:`Model`, a robot file path, a :class:`hybrid8.robot.Robot` or None
(the embedded paper robot) wherever a function takes one.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from .model import Model, ModelError, model, model_of

__all__ = ["model", "Model", "ModelError", "plan", "PlanResult", "workspace", "WorkspaceResult",
           "energy", "EnergyResult", "inverse_dynamics_trajectory", "DynamicsResult",
           "read_seam", "read_trajectory", "load_scenario", "robot_record", "as_model",
           "export_robot", "mujoco_qpos"]


def as_model(value) -> Model:
    """A :class:`Model` from a Model, a robot file path, a Robot or None."""
    if isinstance(value, Model):
        return value
    if value is None or isinstance(value, (str, Path)):
        return model(value)
    if hasattr(value, "parallel") and hasattr(value, "sha256"):
        return model_of(value)
    raise ModelError(f"model: expected a Model, a robot file path or None, got {type(value).__name__}")


def _robot_only(value):
    """The :class:`hybrid8.robot.Robot` of a Model, a robot file path, a Robot or None, without
    loading its generated code (a task that needs only the kinematics derives only those)."""
    from ..robot import load_robot
    if isinstance(value, Model):
        return value.robot
    if value is None or isinstance(value, (str, Path)):
        return load_robot(value) if value is not None else load_robot()
    if hasattr(value, "parallel") and hasattr(value, "sha256"):
        return value
    raise ModelError(f"model: expected a Model, a robot file path or None, got {type(value).__name__}")


def robot_record(robot) -> dict:
    """The robot that a result is about, as every JSON and CSV of hybrid8 records it: name,
    robot file (display name) and SHA-256 of its text (64 hex digits)."""
    return {"name": robot.name, "file": robot.source, "sha256": robot.sha256}


class _Result:
    """Frozen results: ``as_json()`` gives the command's JSON (the fields that are JSON keys)."""

    _not_json: tuple = ()

    def as_json(self) -> dict:
        out = {}
        for f in fields(self):
            if f.name in self._not_json:
                continue
            value = getattr(self, f.name)
            if value is None and f.metadata.get("optional"):
                continue
            out[f.name] = value
        return out


def _optional():
    return field(default=None, metadata={"optional": True})


# --- plan ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class PlanResult(_Result):
    """A planned joint trajectory and its report (the keys of ``hybrid8 plan --report``).

    t (n,) s; q, dq, ddq (n, 8) rad, rad/s, rad/s^2 (phi1..3, theta1..5); platform (n, 3) m;
    the report: robot, strategy, platform_m, branches, min_singularity_measures,
    joint_limit_margin_deg, peak_joint_rate_deg_s (deg, deg/s per joint), torch_roll_deg
    (travel and net rotation of the torch about its own axis), objective (with ``optimal``: its
    terms and every candidate), fk_residual_max (m and 1), rate_residual_max."""
    robot: dict
    strategy: str
    platform_m: object
    branches: dict
    min_singularity_measures: dict
    joint_limit_margin_deg: dict
    peak_joint_rate_deg_s: dict
    torch_roll_deg: dict
    objective: dict
    fk_residual_max: float
    rate_residual_max: float
    t: np.ndarray = field(repr=False, default=None)
    q: np.ndarray = field(repr=False, default=None)
    dq: np.ndarray = field(repr=False, default=None)
    ddq: np.ndarray = field(repr=False, default=None)
    platform: np.ndarray = field(repr=False, default=None)
    _not_json = ("t", "q", "dq", "ddq", "platform")


def read_seam(path):
    """A seam CSV file (columns t, x, y, z, ux, uy, uz) as a :class:`hybrid8.app.plan.Seam`."""
    from .plan import read_seam as read
    return read(path)


def _seam(seam):
    from .plan import PlanError, Seam, read_seam as read
    if isinstance(seam, Seam):
        return seam
    if isinstance(seam, (str, Path)):
        return read(seam)
    if isinstance(seam, tuple) and len(seam) == 3:
        t, point, axis = (np.asarray(a, dtype=float) for a in seam)
    else:
        table = np.asarray(seam, dtype=float)
        if table.ndim != 2 or table.shape[1] != 7:
            raise PlanError(f"seam: expected a path, a Seam, (t, point, axis) or an (n, 7) array, "
                            f"got shape {table.shape}")
        t, point, axis = table[:, 0], table[:, 1:4], table[:, 4:7]
    if point.shape != (len(t), 3) or axis.shape != (len(t), 3):
        raise PlanError(f"seam: point and axis must have shape ({len(t)}, 3)")
    from .plan import check_seam
    return check_seam(t, point, axis, name="seam")


def plan(model=None, seam=None, strategy: str = "parked") -> PlanResult:
    """Plan the 8 joints of ``model`` for a welding ``seam`` (a path to a seam CSV, a
    :class:`~hybrid8.app.plan.Seam`, (t (n,), point (n, 3) m, axis (n, 3)) or an (n, 7) array
    t x y z ux uy uz). ``strategy``: "parked" (one platform position), "moving" (the platform
    follows the tool point) or "optimal" (the platform's share of the translation chosen by
    the drive energy and the torch roll travel; hybrid8.app.plan.plan_optimal). Raises :class:`hybrid8.app.plan.PlanError` (one line) when the
    seam cannot be planned."""
    from .plan import plan as plan_seam
    m = as_model(model)
    s = _seam(seam)
    result = plan_seam(m.robot, s, strategy, kin=m.kinematics, dyn=m.dynamics)
    report = result.report
    return PlanResult(robot=robot_record(m.robot), t=result.t, q=result.q, dq=result.dq,
                      ddq=result.ddq, platform=result.platform,
                      **{k: report[k] for k in ("strategy", "platform_m", "branches",
                                                "min_singularity_measures",
                                                "joint_limit_margin_deg", "peak_joint_rate_deg_s",
                                                "torch_roll_deg", "objective", "fk_residual_max",
                                                "rate_residual_max")})


# --- workspace ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class WorkspaceResult(_Result):
    """The workspace volumes and singular fractions (the keys of ``hybrid8 workspace --json``;
    their meaning: :mod:`hybrid8.app.workspace`). Volumes m^3, resolution m; ``grids`` (not in
    the JSON) holds the voxel sets ``platform``, ``arm``, ``hybrid`` (and ``compare_arm``)."""
    robot: dict
    units: dict
    resolution_m: float
    singular_threshold: float
    platform_m3: float
    arm_m3: float
    hybrid_m3: float
    hybrid_nonsingular_m3: float
    hybrid_extrapolated_m3: float
    singular_fraction: float
    arm_singular_fraction: float
    by_leg_branches: list
    error_estimate_m3: dict
    singular_fraction_error: float
    arm_singular_fraction_error: float
    arm_axis_gain_m3: float
    coarse_m3: dict
    lattice: dict
    method: dict
    compare: dict | None = _optional()
    hybrid_over_compare: float | None = _optional()
    floor_z_m: float | None = _optional()
    by_working_set: list | None = _optional()
    unresolved_points: list | None = _optional()
    grids: dict = field(repr=False, default=None, compare=False)
    _not_json = ("grids",)

    def as_json(self) -> dict:
        out = super().as_json()
        if self.compare is not None:          # with a comparator the ratio is there, null or not
            out["hybrid_over_compare"] = self.hybrid_over_compare
        return out

    def __getitem__(self, key):
        """``result["platform_m3"]``: the JSON keys, as the former dict result."""
        if key in self._not_json or key not in {f.name for f in fields(self)}:
            raise KeyError(key)
        return getattr(self, key)


def workspace(model=None, resolution_m: float | None = None, singular_threshold: float | None = None,
              compare=None, progress=None, floor_z=None) -> WorkspaceResult:
    """Volumes of the platform, arm and hybrid workspaces of ``model`` on lattices of spacing
    ``resolution_m`` (m, default 0.05) and the singular fraction for ``singular_threshold``
    (1, in [0, 1), default 0.1), in total and per working mode (``by_working_set``).
    ``compare``: a robot file, Robot or Model of a fixed-base serial comparator whose arm
    workspace is mapped too. ``floor_z`` (m): only platform positions and tool points at or
    above it. ``progress``: None or callable(message, transient=False). Raises
    :class:`hybrid8.app.workspace.WorkspaceError` (one line)."""
    from . import workspace as ws
    robot = _robot_only(model)                 # the map needs the kinematics alone
    other = None if compare is None else _robot_only(compare)
    data = ws.workspace(robot, ws.DEFAULT_RESOLUTION_M if resolution_m is None else resolution_m,
                        ws.DEFAULT_SINGULAR_THRESHOLD if singular_threshold is None
                        else singular_threshold, compare=other, progress=progress,
                        floor_z=floor_z)
    data = dict(data, grids=data.grids)
    data["robot"] = robot_record(robot)
    if "compare" in data:
        data["compare"] = dict(data["compare"], robot=robot_record(other))
    return WorkspaceResult(**data)


# --- energy -------------------------------------------------------------------------------------

@dataclass(frozen=True)
class EnergyResult(_Result):
    """The energy of a welding process, hybrid against a serial comparator (the keys of
    ``hybrid8 energy --json``): units, scenario, measure, like_with_like (the step count
    against Table III's), robots (the two robots' records), steps (name, kind, duration_s,
    hybrid_J, serial_J mechanical; hybrid_electrical_J, serial_electrical_J, hybrid_bus_J,
    serial_bus_J the drive model; hybrid_braked, serial_braked), total, saving,
    saving_electrical, saving_bus (% of the serial energy), welds, drives (parameters and
    formula), parking (the parked positions tried and their drive energy), hybrid_platforms,
    serial_platform (m), comparator, sensitivity (rows, or None
    when not computed), paper_comparator (the comparator matching the paper's weld ratio),
    comparator_grid (the other comparator length scales' plans: platform, limit margin).
    ``run`` (not in the JSON): the planned trajectories of every step."""
    units: dict
    scenario: str
    measure: str
    like_with_like: str
    robots: dict
    steps: list
    total: dict
    saving: float
    saving_electrical: float
    saving_bus: float
    welds: dict
    drives: dict
    parking: dict
    hybrid_platforms: list
    serial_platform: list
    comparator: dict
    sensitivity: list | None = _optional()
    paper_comparator: dict | None = _optional()
    comparator_grid: list | None = _optional()
    run: dict = field(repr=False, default=None, compare=False)
    _not_json = ("run",)


def load_scenario(path):
    """A scenario TOML file as a :class:`hybrid8.app.energy_scenario.Scenario`."""
    from .energy_scenario import load_scenario as load
    return load(path)


def energy(scenario, *, robot=None, sensitivity: bool = True, progress=None,
           max_samples: int | None = None) -> EnergyResult:
    """Plan a welding ``scenario`` (a path or a Scenario) for the hybrid robot and its serial
    comparator and compute every step's consumed actuating energy (J). ``robot``: a robot file
    replacing the scenario's hybrid robot; ``sensitivity``: also the sensitivity rows (slower);
    ``max_samples``: the most trajectory samples accepted (default
    :data:`hybrid8.app.energy_scenario.MAX_SAMPLES`), estimated before any work.
    Raises :class:`hybrid8.app.energy_scenario.ScenarioError` (one line)."""
    from . import energy as en
    from .energy_scenario import MAX_SAMPLES, Scenario, check_comparator, check_size
    s = scenario if isinstance(scenario, Scenario) else en.load_scenario(scenario)
    if robot is not None:
        s = en.with_hybrid_robot(s, robot)
    check_size(s, sensitivity, MAX_SAMPLES if max_samples is None else max_samples)
    check_comparator(s)
    run = en.run_scenario(s, progress=progress)
    rows = en.sensitivity(s, run, progress=progress) if sensitivity else None
    data = en.result_json(s, run, rows)
    return EnergyResult(run=run, **data)


# --- inverse dynamics along a trajectory -------------------------------------------------------

@dataclass(frozen=True)
class DynamicsResult(_Result):
    """Actuator torques, powers and energies along a trajectory (the columns of ``hybrid8 id``'s
    CSV): t (n,) s; q, dq, ddq (n, 8) rad, rad/s, rad/s^2; tau (n, 8) N m (Q1..Q3, tau1..tau5);
    power (n, 8) W; P_total (n,) W; E_total, E_consumed (n,) J; E_consumed_joint (n, 8) J; mode
    (n,) the assembly-mode label of the tracked branch; differentiated: what was computed here
    ("dq", "ddq"); robot: the robot record."""
    robot: dict
    t: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    dq: np.ndarray = field(repr=False)
    ddq: np.ndarray = field(repr=False)
    tau: np.ndarray = field(repr=False)
    power: np.ndarray = field(repr=False)
    P_total: np.ndarray = field(repr=False)
    E_total: np.ndarray = field(repr=False)
    E_consumed: np.ndarray = field(repr=False)
    E_consumed_joint: np.ndarray = field(repr=False)
    mode: np.ndarray = field(repr=False)
    differentiated: tuple = ()

    def table(self) -> np.ndarray:
        """(n, 20): the CSV columns of ``hybrid8 id`` (:data:`hybrid8.app.trajectory.OUTPUT_COLUMNS`)."""
        return np.column_stack([self.t, self.tau, self.power, self.P_total, self.E_total,
                                self.E_consumed])


def read_trajectory(path):
    """A trajectory CSV file as a :class:`hybrid8.app.trajectory.Trajectory`."""
    from .trajectory_csv import read_csv
    return read_csv(path)


def inverse_dynamics_trajectory(model=None, trajectory=None, *, mode=None) -> DynamicsResult:
    """Inverse dynamics of ``model`` along ``trajectory``: a trajectory CSV path, a
    :class:`~hybrid8.app.trajectory.Trajectory`, or a tuple (t (n,) s, q (n, 8) rad[, dq, ddq]);
    missing rates are differentiated (second order). ``mode``: the assembly mode at the first
    sample (default the robot file's). Raises :class:`hybrid8.app.trajectory.TrajectoryError`."""
    from .trajectory import Trajectory, inverse_dynamics_along
    from .trajectory_csv import read_csv
    m = as_model(model)
    lines = source = None
    if isinstance(trajectory, (str, Path)):
        trajectory = read_csv(trajectory)
    if isinstance(trajectory, Trajectory):
        t, q, dq, ddq = trajectory.t, trajectory.q, trajectory.dq, trajectory.ddq
        lines, source = trajectory.lines, trajectory.source
    else:
        t, q, *rates = trajectory
        dq, ddq = (list(rates) + [None, None])[:2]
    r = inverse_dynamics_along(m.robot, t, q, dq, ddq, lines=lines, source=source, mode=mode)
    return DynamicsResult(robot=robot_record(m.robot), **r)


# --- export to MuJoCo and URDF ------------------------------------------------------------------

def export_robot(model=None, format: str = "mjcf"):
    """The robot as an MJCF (MuJoCo, leg loops closed by equality constraints) or URDF (the
    tree) text: :class:`hybrid8.app.export.ExportResult` (docs/export.md)."""
    from .export import export_robot as export
    return export(as_model(model), format)


def mujoco_qpos(model=None, phi=None, theta=None, mode=None):
    """MuJoCo's full qpos of the exported MJCF for phi (3,), theta (5,) rad and an assembly
    mode (default the robot file's): :class:`hybrid8.app.export.MujocoState`."""
    from .export import mujoco_qpos as qpos
    return qpos(as_model(model), phi, theta, mode)
