"""Scenario files of ``hybrid8 energy`` (:mod:`hybrid8.app.energy`) and the comparator serial
robot's file, made from the hybrid robot by the stated scaling rule.

Scenario TOML (``validate/data/welding_process.toml`` is the shipped one; docs/tasks.md lists the
keys): ``[scenario]`` name, description, hybrid_robot, serial_robot, sample_time (s),
weld_speed (m/s), transfer_time (s); ``[comparator]`` length_scale, mass_exponent, rule;
``[[area]]`` name, points (k x [x, y, z] m), axes (k x [ux, uy, uz], ground frame).
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["ScenarioError", "Scenario", "load_scenario", "comparator_text"]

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
        raise ScenarioError(f"{where}: '{key}' must be a {kind.__name__}, got {value!r}")
    return value


def load_scenario(path) -> Scenario:
    """Read and check a scenario TOML file (one-line ScenarioError naming the key)."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise ScenarioError(f"cannot read {path}: {error.strerror or error}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: not a valid TOML file ({error})") from None
    name = path.name
    for table in ("scenario", "comparator"):
        if not isinstance(raw.get(table), dict):
            raise ScenarioError(f"{name}: missing table [{table}]")
    unknown = sorted(set(raw) - {"scenario", "comparator", "area"})
    if unknown:
        raise ScenarioError(f"{name}: unknown table(s) {', '.join(unknown)}")
    sc, cmp_ = raw["scenario"], raw["comparator"]
    known = {"name", "description", "hybrid_robot", "serial_robot", "sample_time", "weld_speed",
             "transfer_time"}
    for table, keys, label in ((sc, known, "scenario"), (cmp_, {"length_scale", "mass_exponent",
                                                                "rule"}, "comparator")):
        extra = sorted(set(table) - keys)
        if extra:
            raise ScenarioError(f"{name}: [{label}] unknown key(s) {', '.join(extra)}")
    hybrid = _key(sc, "hybrid_robot", f"{name} [scenario]", str)
    serial = _key(sc, "serial_robot", f"{name} [scenario]", str)
    areas = []
    if not isinstance(raw.get("area"), list) or len(raw["area"]) < 1:
        raise ScenarioError(f"{name}: no [[area]] tables")
    for i, area in enumerate(raw["area"], 1):
        where = f"{name} [[area]] {i}"
        label = _key(area, "name", where, str)
        pts = np.array(_key(area, "points", where, list), dtype=float)
        axes = np.array(_key(area, "axes", where, list), dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2 or axes.shape != pts.shape:
            raise ScenarioError(f"{where}: 'points' and 'axes' must be lists of the same number "
                                "(at least 2) of [x, y, z]")
        if not (np.isfinite(pts).all() and np.isfinite(axes).all()):
            raise ScenarioError(f"{where}: a point or axis is not finite")
        norm = np.linalg.norm(axes, axis=1)
        if (norm < 1e-9).any():
            raise ScenarioError(f"{where}: axis {int(np.argmax(norm < 1e-9)) + 1} is zero")
        if (np.linalg.norm(np.diff(pts, axis=0), axis=1) < 1e-6).any():
            raise ScenarioError(f"{where}: two consecutive points coincide")
        areas.append((label, pts, axes / norm[:, None]))
    return Scenario(
        name=_key(sc, "name", f"{name} [scenario]", str), source=path,
        hybrid_robot=(path.parent / hybrid) if hybrid else None, serial_robot=path.parent / serial,
        sample_time=_key(sc, "sample_time", f"{name} [scenario]"),
        weld_speed=_key(sc, "weld_speed", f"{name} [scenario]"),
        transfer_time=_key(sc, "transfer_time", f"{name} [scenario]"),
        length_scale=_key(cmp_, "length_scale", f"{name} [comparator]"),
        mass_exponent=_key(cmp_, "mass_exponent", f"{name} [comparator]", positive=False),
        areas=areas)


# --- the comparator robot ---------------------------------------------------------------------

def comparator_text(robot, length_scale: float, mass_exponent: float, name="serial_comparator") -> str:
    """Robot-file text of the comparator: ``robot`` with its arm scaled. Upper arm and forearm
    lengths (L1, L2) x s; the structural links 1-4: mass x s^k, centre of mass x s, inertia
    x s^(k+2); the torch (L3, link 5) and the parallel robot unchanged (the parallel robot is
    parked for the whole process, its platform the serial robot's fixed base)."""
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
    lines += [f"{key} = {f(getattr(par, key))}" for key in ("m_p", "m_a", "m_b")]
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
