"""Scenario files of ``hybrid8 energy`` (:mod:`hybrid8.app.energy`) and the comparator serial
robot's file, made from the hybrid robot by the stated scaling rule.

Scenario TOML (``validate/data/welding_process.toml`` is the shipped one; docs/tasks.md lists the
keys): ``[scenario]`` name, description, hybrid_robot, serial_robot, sample_time (s),
weld_speed (m/s), transfer_time (s); ``[comparator]`` length_scale, mass_exponent, rule;
``[[area]]`` name, points (k x [x, y, z] m), axes (k x [ux, uy, uz], ground frame);
optional ``[scenario]`` closed_cycle (bool, default false: the paper's Table III, no return
transfer) and ``[drive]`` brake, regeneration_efficiency, ``[drive.hybrid]`` and
``[drive.serial]`` per-joint drive keys (:mod:`hybrid8.app.drives`, its defaults).
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["ScenarioError", "Scenario", "load_scenario", "comparator_text", "check_comparator",
           "check_size", "samples", "SCHEMA", "MAX_SAMPLES"]

class ScenarioError(ValueError):
    """A scenario that cannot be used; the message names the file and the key or step."""


@dataclass
class Scenario:
    """A parsed scenario: robot files (None = the embedded robot), sample_time (s), weld_speed
    (m/s), transfer_time (s), the comparator rule (length_scale, mass_exponent) and the areas:
    a list of (name, points (k, 3) m, axes (k, 3) unit)."""
    name: str
    source: Path
    hybrid_robot: Path | None
    serial_robot: Path
    sample_time: float
    weld_speed: float
    transfer_time: float
    length_scale: float
    mass_exponent: float
    areas: list
    closed_cycle: bool = False
    drives: dict | None = None
    """kind ("hybrid", "serial") -> :class:`hybrid8.app.drives.Drives`"""


#: the keys of each table: key -> (type, (lo, hi) bounds or None, unit, hint above hi)
SCHEMA = {
    "scenario": {"name": (str, None, "", ""), "description": (str, None, "", ""),
                 "hybrid_robot": (str, None, "", ""), "serial_robot": (str, None, "", ""),
                 "sample_time": (float, (1e-4, 10.0), "s", "seconds, not milliseconds?"),
                 "weld_speed": (float, (1e-4, 2.0), "m/s", "metres per second, not mm/s?"),
                 "transfer_time": (float, (0.05, 3600.0), "s", "seconds, not milliseconds?"),
                 "closed_cycle": (bool, None, "", "")},
    "comparator": {"length_scale": (float, (0.1, 10.0), "", ""),
                   "mass_exponent": (float, (0.0, 5.0), "", ""), "rule": (str, None, "", "")},
    "area": {"name": (str, None, "", ""), "points": (list, None, "m", ""),
             "axes": (list, None, "", "")},
    "drive": {"brake": (bool, None, "", ""), "regeneration_efficiency": (float, (0.0, 1.0), "", ""),
              "hybrid": (dict, None, "", ""), "serial": (dict, None, "", "")},
}
OPTIONAL = {"description", "rule", "closed_cycle", "brake", "regeneration_efficiency", "hybrid",
            "serial"}
MAX_COORDINATE_M = 100.0
MAX_SAMPLES = 2_000_000
"""The most trajectory samples a scenario may ask for, summed over both robots and the
sensitivity's runs (``energy --max-samples`` raises it): about 1 kB each."""


def _key(table, key, where, kind=float, positive=True):
    if key not in table:
        raise ScenarioError(f"{where}: missing key '{key}'")
    value = table[key]
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ScenarioError(f"{where}: '{key}' must be a finite number, got {value!r}")
        if positive and value <= 0:
            raise ScenarioError(f"{where}: '{key}' must be positive, got {value!r}")
        return float(value)
    if not isinstance(value, kind):
        raise ScenarioError(f"{where}: '{key}' must be a {kind.__name__}, got {_short(value)}")
    return value


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _table(raw, label, where):
    """The table ``label`` checked against SCHEMA: unknown keys refused, missing ones named,
    numbers finite and within their bounds (a unit hint above them)."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where}: must be a table, got {_short(raw)}")
    schema = SCHEMA[label]
    extra = sorted(set(raw) - set(schema))
    if extra:
        raise ScenarioError(f"{where}: unknown key(s) {', '.join(map(repr, extra))} (allowed: "
                            f"{', '.join(schema)})")
    out = {}
    for key, (kind, bounds, unit, hint) in schema.items():
        if key not in raw and key in OPTIONAL:
            continue
        value = _key(raw, key, where, kind, positive=False)
        if bounds is not None:
            lo, hi = bounds
            if not lo <= value <= hi:
                more = f" ({hint})" if hint and value > hi else ""
                raise ScenarioError(f"{where}: '{key}' = {value!r} {unit} is outside "
                                    f"[{lo:g}, {hi:g}] {unit}{more}".replace("  ", " "))
        out[key] = value
    return out


def _vectors(value, key, where):
    """(k, 3) float array of a list of [x, y, z] numbers, or ScenarioError naming the key."""
    if not isinstance(value, list) or len(value) < 2:
        raise ScenarioError(f"{where}: '{key}' must be a list of at least 2 [x, y, z], got {_short(value)}")
    for i, item in enumerate(value, 1):
        if (not isinstance(item, list) or len(item) != 3
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in item)):
            raise ScenarioError(f"{where}: '{key}' entry {i} must be [x, y, z] (three numbers), "
                                f"got {_short(item)}")
    array = np.array(value, dtype=float)
    if not np.isfinite(array).all():
        raise ScenarioError(f"{where}: '{key}' entry {int(np.argwhere(~np.isfinite(array))[0][0]) + 1} "
                            "is not finite")
    return array


def load_scenario(path) -> Scenario:
    """Read and check a scenario TOML file (one-line ScenarioError naming the key)."""
    path = Path(path)
    if str(path) in ("", "."):
        raise ScenarioError("scenario: the path is empty")
    if "\0" in str(path):
        raise ScenarioError("scenario: the path contains a NUL character")
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise ScenarioError(f"cannot read {path}: {error.strerror or error}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: not a valid TOML file ({' '.join(str(error).split())})") from None
    name = path.name
    unknown = sorted(set(raw) - {"scenario", "comparator", "area", "drive"})
    if unknown:
        raise ScenarioError(f"{name}: unknown table(s) {', '.join(unknown)} (allowed: scenario, "
                            "comparator, area, drive)")
    for table in ("scenario", "comparator"):
        if table not in raw:
            raise ScenarioError(f"{name}: missing table [{table}]")
    sc = _table(raw["scenario"], "scenario", f"{name} [scenario]")
    cmp_ = _table(raw["comparator"], "comparator", f"{name} [comparator]")
    if sc["weld_speed"] * sc["sample_time"] > 0.05:
        raise ScenarioError(f"{name} [scenario]: weld_speed x sample_time = "
                            f"{sc['weld_speed'] * sc['sample_time']:.3g} m per sample; at most 0.05 m "
                            "(a smaller sample_time)")
    if not sc["serial_robot"].strip():
        raise ScenarioError(f"{name} [scenario]: 'serial_robot' is empty; name the comparator's "
                            "robot file (relative to the scenario file)")
    areas_raw = raw.get("area")
    if not isinstance(areas_raw, list) or len(areas_raw) < 1:
        raise ScenarioError(f"{name}: no [[area]] tables")
    areas = []
    for i, area in enumerate(areas_raw, 1):
        where = f"{name} [[area]] {i}"
        if not isinstance(area, dict):
            raise ScenarioError(f"{where}: must be a table [[area]], got {_short(area)}")
        table = _table(area, "area", where)
        pts = _vectors(table["points"], "points", where)
        axes = _vectors(table["axes"], "axes", where)
        if axes.shape != pts.shape:
            raise ScenarioError(f"{where}: 'points' has {len(pts)} entries, 'axes' {len(axes)}; "
                                "one axis per point")
        far = np.abs(pts).max()
        if far > MAX_COORDINATE_M:
            raise ScenarioError(f"{where}: a point lies {far:.6g} m from the origin (limit "
                                f"{MAX_COORDINATE_M:g} m): points are in metres; millimetres?")
        scale = np.abs(axes).max(axis=1)
        if (scale == 0).any():
            raise ScenarioError(f"{where}: axis {int(np.argmax(scale == 0)) + 1} is zero")
        unit = axes / scale[:, None]
        unit = unit / np.linalg.norm(unit, axis=1, keepdims=True)
        if (np.linalg.norm(np.diff(pts, axis=0), axis=1) < 1e-6).any():
            raise ScenarioError(f"{where}: two consecutive points coincide")
        areas.append((table["name"], pts, unit))
    drives = _drives(raw.get("drive", {}), f"{name} [drive]")
    return Scenario(
        name=sc["name"], source=path,
        hybrid_robot=(path.parent / sc["hybrid_robot"]) if sc["hybrid_robot"] else None,
        serial_robot=path.parent / sc["serial_robot"],
        sample_time=sc["sample_time"], weld_speed=sc["weld_speed"],
        transfer_time=sc["transfer_time"], length_scale=cmp_["length_scale"],
        mass_exponent=cmp_["mass_exponent"], areas=areas,
        closed_cycle=sc.get("closed_cycle", False), drives=drives)


def _drives(raw, where) -> dict:
    """kind -> :class:`hybrid8.app.drives.Drives` from the optional ``[drive]`` table."""
    from .drives import DEFAULTS, DriveError, drives_from_table
    table = _table(raw, "drive", where)
    shared = {key: table.get(key, DEFAULTS[key]) for key in ("brake", "regeneration_efficiency")}
    try:
        return {kind: drives_from_table(table.get(kind), shared, where.replace("]", f".{kind}]"))
                for kind in ("hybrid", "serial")}
    except DriveError as error:
        raise ScenarioError(str(error)) from None


def samples(scenario, sensitivity: bool = True) -> int:
    """The number of trajectory samples a run of ``scenario`` builds (both robots; with the
    sensitivity's process-speed runs), estimated from its inputs before any allocation."""
    per_run = 0
    for _, pts, _ in scenario.areas:
        lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        per_run += int(np.sum(np.maximum(4, np.ceil(lengths / scenario.weld_speed
                                                    / scenario.sample_time))))
    transfers = len(scenario.areas) - 1 + bool(scenario.closed_cycle)
    per_run += transfers * max(4, math.ceil(scenario.transfer_time / scenario.sample_time))
    # both robots once, the speed rows (x0.5 doubles the samples), the grid's comparator
    runs = 2.0 * (1.0 + (2.0 + 0.5 if sensitivity else 0.0)) + (1.0 if sensitivity else 0.0)
    return int(per_run * runs)


def check_size(scenario, sensitivity: bool, limit: int = MAX_SAMPLES) -> None:
    """ScenarioError when the run would build more than ``limit`` samples."""
    n = samples(scenario, sensitivity)
    if n > limit:
        raise ScenarioError(f"{scenario.source.name}: the process needs about {n:.3g} trajectory "
                            f"samples (limit {limit:.3g}, about 1 kB each): a larger sample_time, "
                            "a larger weld_speed, a shorter transfer_time, or --max-samples")


def check_comparator(scenario) -> None:
    """ScenarioError when the comparator robot file contradicts the scenario's ``[comparator]``
    keys: its arm is not the hybrid's scaled by length_scale and mass_exponent (the rule of
    :func:`comparator_text`), compared key by key to 1e-9 relative."""
    from ..robot import RobotFileError, load_robot
    try:
        hybrid = load_robot(scenario.hybrid_robot) if scenario.hybrid_robot else load_robot()
        serial = load_robot(scenario.serial_robot)
    except RobotFileError as error:
        raise ScenarioError(f"{scenario.source.name}: {error}") from None
    expected = load_robot(text=comparator_text(hybrid, scenario.length_scale, scenario.mass_exponent))
    where = f"{scenario.source.name} [comparator]"

    def close(a, b):
        return abs(a - b) <= 1e-9 * max(abs(a), abs(b), 1e-300)

    pairs = [("L1", serial.serial.L1, expected.serial.L1, "length_scale"),
             ("L2", serial.serial.L2, expected.serial.L2, "length_scale")]
    for i, (got, want) in enumerate(zip(serial.serial.links, expected.serial.links), 1):
        pairs.append((f"link {i} mass", got.mass, want.mass, "mass_exponent"))
        pairs += [(f"link {i} inertia", g, w, "mass_exponent")
                  for g, w in zip(got.inertia, want.inertia)]
    for label, got, want, key in pairs:
        if not close(got, want):
            raise ScenarioError(f"{where}: {key} contradicts {scenario.serial_robot.name}: its "
                                f"{label} is {got:.9g}, the hybrid's scaled by length_scale = "
                                f"{scenario.length_scale:g}, mass_exponent = "
                                f"{scenario.mass_exponent:g} gives {want:.9g}")


# --- the comparator robot ---------------------------------------------------------------------

def comparator_text(robot, length_scale: float, mass_exponent: float, name="serial_comparator",
                    platform_payload_kg: float = 0.0) -> str:
    """Robot-file text of the comparator: ``robot`` with its arm scaled. Upper arm and forearm
    lengths (L1, L2) x s; the structural links 1-4: mass x s^k, centre of mass x s, inertia
    x s^(k+2); the torch (L3, link 5) and the parallel robot unchanged (the parallel robot is
    parked for the whole process, its platform the serial robot's fixed base).
    ``platform_payload_kg`` is added to the platform mass m_p (the hybrid with a wire feeder:
    s = 1, k = 0)."""
    s, k = float(length_scale), float(mass_exponent)
    par, ser = robot.parallel, robot.serial
    f = lambda v: repr(float(v))                                  # noqa: E731
    vec = lambda vs: "[" + ", ".join(f(v) for v in vs) + "]"       # noqa: E731
    lines = [f"# {name}: the comparator serial robot of hybrid8 energy, generated by",
             f"# hybrid8.app.energy.comparator_text from robot '{robot.name}': arm lengths L1, L2 x s,",
             f"# links 1-4 mass x s^k, com x s, inertia x s^(k+2), with s = {s!r}, k = {k!r};",
             "# torch (L3, link 5) and parallel robot unchanged. The platform never moves.",
             "", "[robot]", f'name = "{name}"', f"gravity = {vec(robot.gravity)}", "",
             "[parallel]"]
    lines += [f"{key} = {f(getattr(par, key))}" for key in ("a", "b", "r", "h")]
    lines += [f"beta = {vec(par.beta)}", f"mode = {par.mode}",
              "phi_limits = [" + ", ".join(vec(p) for p in par.phi_limits) + "]"]
    lines += [f"m_p = {f(par.m_p + float(platform_payload_kg))}"]
    lines += [f"{key} = {f(getattr(par, key))}" for key in ("m_a", "m_b")]
    lines += ["", "[serial]", f"L0 = {f(ser.L0)}", f"L1 = {f(ser.L1 * s)}", f"L2 = {f(ser.L2 * s)}",
              f"L3 = {f(ser.L3)}"]
    for i, link in enumerate(ser.links):
        structural = i < 4
        lines += ["", "[[serial.link]]",
                  f"mass = {f(link.mass * s ** k if structural else link.mass)}",
                  f"com = {vec([c * s if structural else c for c in link.com])}",
                  f"inertia = {vec([c * s ** (k + 2) if structural else c for c in link.inertia])}",
                  f"limits = {vec(link.limits)}"]
    return "\n".join(lines) + "\n"
