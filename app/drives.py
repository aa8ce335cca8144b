"""The drive model of ``hybrid8 energy``: what the joints' motors draw from the electrical bus.

Per joint i (the 8 columns phi1..phi3, theta1..theta5) a gear ratio G, a motor torque constant
k_t (N m/A), a winding resistance R (ohm), viscous friction b (N m s/rad) and Coulomb friction
c (N m), both on the motor side. From the joint torque tau (N m) and rate omega (rad/s):

    omega_m = G omega,  tau_m = tau / G + b omega_m + c sign(omega_m),
    P_e = tau_m omega_m + R (tau_m / k_t)^2                                   (W)

An axis whose rate is zero over a whole step (|omega| <= STILL_RAD_S at every sample) is held
by its brake when ``brake`` is on: it draws 0 W in that step. Consumed energy without
regeneration: the trapezoid integral of sum_i max(P_e,i, 0); with a shared bus that returns
braking power with efficiency eta: the trapezoid integral of
max(sum_i max(P_e,i, 0) - eta sum_i max(-P_e,i, 0), 0).

The defaults (:data:`DEFAULTS`) are illustrative values of a 0.2-1 kW servo class with
harmonic or planetary gears, not a catalogue entry: the scenario's ``[drive]`` table sets them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Drives", "DriveError", "DEFAULTS", "DRIVE_KEYS", "STILL_RAD_S", "drives_from_table",
           "electrical_power", "braked_axes", "consumed", "bus_consumed", "FORMULA"]

#: an axis is still in a step when |joint rate| stays at or below this (rad/s) at every sample
STILL_RAD_S = 1e-12

#: the per-joint keys: key -> (unit, lower bound, strictly above the bound?)
DRIVE_KEYS = {"gear_ratio": ("", 0.0, True), "torque_constant": ("N m/A", 0.0, True),
              "resistance": ("ohm", 0.0, False), "viscous_friction": ("N m s/rad", 0.0, False),
              "coulomb_friction": ("N m", 0.0, False)}

#: default per-joint values (phi1..phi3, theta1..theta5), the same for both robots' arms
DEFAULTS = {"gear_ratio": (100.0,) * 6 + (50.0, 50.0),
            "torque_constant": (0.25,) * 3 + (0.12,) * 3 + (0.05, 0.05),
            "resistance": (0.6,) * 3 + (1.2,) * 3 + (2.5, 2.5),
            "viscous_friction": (2e-5,) * 3 + (1e-5,) * 3 + (5e-6, 5e-6),
            "coulomb_friction": (0.02,) * 3 + (0.01,) * 3 + (0.005, 0.005),
            "brake": True, "regeneration_efficiency": 0.7}

FORMULA = {
    "power": "P_e = tau_m*omega_m + R*(tau_m/k_t)^2, omega_m = G*omega, tau_m = tau/G + "
             "b*omega_m + c*sign(omega_m); 0 W on an axis held by its brake (brake on and "
             f"|omega| <= {STILL_RAD_S:g} rad/s over the whole step)",
    "consumed": "trapezoid integral of sum_i max(P_e,i, 0) dt (no regeneration)",
    "bus": "trapezoid integral of max(sum_i max(P_e,i, 0) - eta*sum_i max(-P_e,i, 0), 0) dt "
           "(a shared bus returning braking power with efficiency eta)",
}


class DriveError(ValueError):
    """A drive table that cannot be used; the message names the key."""


@dataclass(frozen=True)
class Drives:
    """One robot's drives: per-joint tuples (8,) in the order phi1..phi3, theta1..theta5, the
    brake switch and the bus's regeneration efficiency eta in [0, 1]."""
    gear_ratio: tuple
    torque_constant: tuple
    resistance: tuple
    viscous_friction: tuple
    coulomb_friction: tuple
    brake: bool
    regeneration_efficiency: float

    def as_json(self) -> dict:
        return {key: (list(v) if isinstance(v, tuple) else v) for key, v in self.__dict__.items()}

    def replace(self, **changes) -> "Drives":
        import dataclasses
        return dataclasses.replace(self, **changes)


def _per_joint(value, key, where):
    unit, low, strict = DRIVE_KEYS[key]
    values = value if isinstance(value, list) else [value]
    if isinstance(value, list) and len(value) != 8:
        raise DriveError(f"{where}: '{key}' must be one number or 8 (phi1..phi3, theta1..theta5), "
                         f"got {len(value)}")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise DriveError(f"{where}: '{key}' must be finite numbers, got {v!r}")
        if v < low or (strict and v == low):
            raise DriveError(f"{where}: '{key}' = {v!r} {unit} must be "
                             f"{'positive' if strict else 'non-negative'}".replace("  ", " "))
        out.append(float(v))
    return tuple(out * 8 if len(out) == 1 else out)


def drives_from_table(table, shared, where) -> Drives:
    """The :class:`Drives` of one robot from its scenario table ``table`` (per-joint keys, or
    None for all defaults) and the shared keys ``shared`` (brake, regeneration_efficiency);
    unknown keys are refused naming them."""
    table = {} if table is None else table
    if not isinstance(table, dict):
        raise DriveError(f"{where}: must be a table, got {table!r}"[:120])
    extra = sorted(set(table) - set(DRIVE_KEYS))
    if extra:
        raise DriveError(f"{where}: unknown key(s) {', '.join(map(repr, extra))} (allowed: "
                         f"{', '.join(DRIVE_KEYS)})")
    values = {key: _per_joint(table[key], key, where) if key in table else DEFAULTS[key]
              for key in DRIVE_KEYS}
    return Drives(**values, brake=shared["brake"],
                  regeneration_efficiency=shared["regeneration_efficiency"])


def braked_axes(dq, drives: Drives):
    """(8,) bool: the axes held by their brake over a step with joint rates ``dq`` (n, 8)."""
    still = np.all(np.abs(np.asarray(dq)) <= STILL_RAD_S, axis=0)
    return still & bool(drives.brake)


def electrical_power(tau, dq, drives: Drives, braked=None, driven=None):
    """(n, 8) W: the electrical power of each joint's motor for joint torques ``tau`` (n, 8)
    N m and rates ``dq`` (n, 8) rad/s (the formula of the module docstring); ``braked`` (8,)
    bool (default :func:`braked_axes`) and ``driven`` (8,) bool (False: not a drive, 0 W,
    e.g. the serial comparator's bolted base) switch axes off."""
    tau, dq = np.asarray(tau, dtype=float), np.asarray(dq, dtype=float)
    G = np.asarray(drives.gear_ratio)
    omega_m = G * dq
    tau_m = (tau / G + np.asarray(drives.viscous_friction) * omega_m
             + np.asarray(drives.coulomb_friction) * np.sign(omega_m))
    power = tau_m * omega_m + np.asarray(drives.resistance) * (tau_m / np.asarray(drives.torque_constant)) ** 2
    off = braked_axes(dq, drives) if braked is None else np.asarray(braked, dtype=bool)
    if driven is not None:
        off = off | ~np.asarray(driven, dtype=bool)
    return np.where(off, 0.0, power)


def _trapezoid(y, t):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def consumed(t, power) -> float:
    """J: trapezoid integral over ``t`` (n,) of sum_i max(power_i, 0), ``power`` (n, 8) W."""
    return _trapezoid(np.maximum(power, 0.0).sum(axis=1), np.asarray(t))


def bus_consumed(t, power, efficiency: float) -> float:
    """J: trapezoid integral of max(sum_i P_i+ - eta sum_i P_i-, 0), a shared bus."""
    drawn = np.maximum(power, 0.0).sum(axis=1)
    returned = np.maximum(-power, 0.0).sum(axis=1)
    return _trapezoid(np.maximum(drawn - efficiency * returned, 0.0), np.asarray(t))
