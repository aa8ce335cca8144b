"""Inverse dynamics along a sampled trajectory: ``hybrid8 id`` and its library functions.

``hybrid8 id TRAJECTORY.csv [-o TORQUES.csv] [--plot FIG.png] [--quiet] [--robot FILE]`` reads
joint positions sampled in time, computes the actuator torques with the generated NumPy
dynamics of the robot (``id`` of ``generated/python/dynamics.py``, or of the robot file given),
and writes torques, actuator powers and the energy bookkeeping as CSV (standard output without
``-o``). This is the computation behind the paper's Figs. 4-11 (torques along a trajectory) and
Table III (consumed energy), for the robot file's masses.

Input CSV (read with the ``csv`` module)
    * The first row that is not blank and not a comment is the header; lines whose first
      non-blank character is ``#`` are comments, blank lines are skipped. UTF-8 (a BOM is
      accepted); ``-`` reads standard input.
    * Required columns: ``t`` (s), ``phi1 phi2 phi3`` (parallel actuators) and
      ``theta1 .. theta5`` (arm joints), angles in **radians**, names exact (case-sensitive).
    * Optional rate columns: ``dphi1..3`` and ``dtheta1..5`` (rad/s), ``ddphi1..3`` and
      ``ddtheta1..5`` (rad/s^2). Each set (the 8 velocities, the 8 accelerations) is all or
      nothing: a partial set is an error that lists the missing names, because mixing given and
      differentiated rates across joints is almost always a misspelt column. A missing set is
      differentiated from the next lower one that is there: velocities from the positions;
      accelerations from the given velocities when they are there (one differentiation),
      otherwise from the positions. One line on stderr says what was differentiated and how.
    * Other columns are ignored (they need not be numeric), with a note on stderr naming them.
    * Errors name the file, the line number (1-based, comments and blank lines counted) and the
      column: missing columns (all listed), a duplicated column, a row with a different number of
      fields than the header, a non-numeric or non-finite value, time not strictly increasing
      (both lines named), no data rows, fewer than 5 rows when something must be
      differentiated, and a row where the dynamics have no result (the parallel robot cannot
      assemble at those angles, or is singular there), e.g. ``line 12: the parallel robot
      cannot assemble at phi = (70, 85, 200) deg``. The command then exits with status 2 and
      writes nothing.
    * A warning (not an error) when rows lie outside the joint limits of the robot file; it says
      so when the values look like degrees.

Differentiation (when rates are absent), per joint, on the possibly non-uniform time grid
    * velocity: ``numpy.gradient(x, t, edge_order=2)``, second-order accurate on any grid, the
      ends included (error h^2/6 x''' inside, h^2/3 x''' at the two end samples, uniform h).
    * acceleration from positions: the second derivative at each sample of the cubic through
      four neighbouring samples, averaged over the two stencils (i-2..i+1 and i-1..i+2;
      shifted inward at the ends). Second-order accurate on any grid, the ends included; on a
      uniform grid it is the classic ``(x[i-1] - 2 x[i] + x[i+1]) / h^2`` (error h^2/12 x'''')
      inside and ``(2 x0 - 5 x1 + 4 x2 - x3) / h^2`` (error 11/12 h^2 x'''') at the ends.
      Applying ``numpy.gradient`` twice, the obvious alternative, is only first-order accurate
      in the two end samples at each end (measured: at 801 samples of a 0.5 Hz sinusoid its end
      error is 140 times its interior error) and in the interior of irregular grids; this
      scheme is not.
    * acceleration from given velocities: ``numpy.gradient(dx, t, edge_order=2)``.
    Finite differences amplify noise (as 1/h^2 for accelerations): filter measured data first.

Output CSV: the header row, then one row per input row, every value written as Python's
``repr`` of the double (the shortest text that reads back to the same double; as precise as
``%.17g``, shorter)
    * ``t`` (s, as read); ``Q1 Q2 Q3``, the parallel actuator torques (the paper's Q4..Q6), and
      ``tau1 .. tau5``, the arm joint torques, N m;
    * ``P_Q1 .. P_Q3, P_tau1 .. P_tau5``: actuator powers, torque x joint rate, W (positive when
      the actuator delivers work to the robot); ``P_total``, their sum, W;
    * ``E_total``: cumulative trapezoidal integral of ``P_total`` from the first sample, J,
      signed: without external forces it equals the change of the robot's kinetic plus
      potential energy (checked by the tests to integration accuracy);
    * ``E_consumed``: cumulative trapezoidal integral of ``sum_i max(P_i, 0)``, J: the energy the
      actuators deliver, the measure the paper's Table III compares. Energy that an actuator
      absorbs (negative power, braking) is counted as lost, not regenerated, and no joint's
      surplus pays for another's demand; friction and motor losses are not modelled.

Standard error: notes about how the input was read (ignored columns, differentiated rates,
joint-limit warnings) always; a progress bar ``\\r[#####.....] 45%`` when stderr is a terminal
or the trajectory has more than 2000 rows; a closing summary (rows, time span, peak |torque|
per joint, consumed energy of the parallel robot and of the arm). ``--quiet`` silences the bar
and the summary, not the notes. Rows are processed in chunks of 5000 (the dynamics are
vectorised); 100 000 rows take about 3 s, most of it reading and writing the CSV text.

``--plot FIG.png``: a PNG (matplotlib, Agg backend) with four panels on a shared time axis:
parallel torques Q1..Q3, arm torques tau1..tau5, powers (per part and total), and cumulative
energy (E_total and E_consumed).

Library: :func:`inverse_dynamics_along` (arrays in, dict of arrays out, used by the command and
by notebooks), :func:`read_csv`, :func:`write_csv`, :func:`demo_trajectory`, :func:`velocity`,
:func:`acceleration`, :func:`plot_results`.
"""
from __future__ import annotations

import csv
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["TrajectoryError", "Trajectory", "command_id", "inverse_dynamics_along", "read_csv",
           "write_csv", "write_results", "demo_trajectory", "velocity", "acceleration",
           "plot_results", "JOINTS", "INPUT_COLUMNS", "VELOCITY_COLUMNS", "ACCELERATION_COLUMNS",
           "TORQUE_COLUMNS", "POWER_COLUMNS", "OUTPUT_COLUMNS"]

PARALLEL_JOINTS = ("phi1", "phi2", "phi3")
ARM_JOINTS = ("theta1", "theta2", "theta3", "theta4", "theta5")
JOINTS = PARALLEL_JOINTS + ARM_JOINTS
INPUT_COLUMNS = ("t",) + JOINTS
VELOCITY_COLUMNS = tuple("d" + j for j in JOINTS)
ACCELERATION_COLUMNS = tuple("dd" + j for j in JOINTS)
TORQUE_COLUMNS = ("Q1", "Q2", "Q3", "tau1", "tau2", "tau3", "tau4", "tau5")
POWER_COLUMNS = tuple("P_" + c for c in TORQUE_COLUMNS)
OUTPUT_COLUMNS = ("t",) + TORQUE_COLUMNS + POWER_COLUMNS + ("P_total", "E_total", "E_consumed")

MIN_ROWS_TO_DIFFERENTIATE = 5
CHUNK_ROWS = 5000
PROGRESS_MIN_ROWS = 2000
_COMPUTE_SHARE = 0.35

#: The paper's example configuration (§IV): phi = (70, 85, 65) deg, theta = (45, 50, 160, 60, 35) deg.
DEMO_CENTRE_DEG = (70.0, 85.0, 65.0, 45.0, 50.0, 160.0, 60.0, 35.0)
DEMO_AMPLITUDE_DEG = (6.0, 5.0, 6.0, 20.0, 15.0, 8.0, 25.0, 20.0)
DEMO_FREQUENCY_HZ = (0.25, 0.35, 0.3, 0.2, 0.3, 0.4, 0.5, 0.45)
DEMO_PHASE_RAD = (0.0, 1.0, 2.0, 0.5, 1.5, 2.5, 3.0, 0.7)

_STATUS_REASON = {
    -1: "an input of the dynamics is not a finite number",
    -2: "the parallel robot cannot assemble at {phi}",
    -3: "the parallel robot is singular at {phi} (its Jacobian cannot be inverted)",
    -6: "a result overflowed at {phi} (rates or accelerations too large?)",
}


class TrajectoryError(ValueError):
    """A trajectory that cannot be processed; the message names the line (or sample) and the
    reason. The command line prints it as one line and exits with status 2."""


@dataclass
class Trajectory:
    """A trajectory read from a CSV file: times (n,) s, positions q (n, 8) rad, the rates dq and
    ddq (n, 8) or None when not in the file, the file line of each row (n,), the ignored
    columns, and the file's display name."""
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray | None
    ddq: np.ndarray | None
    lines: np.ndarray
    source: str
    ignored: list[str] = field(default_factory=list)


# --- differentiation --------------------------------------------------------------------------

def velocity(t, x) -> np.ndarray:
    """d x / d t along axis 0 of ``x`` (n, ...), by ``numpy.gradient(x, t, edge_order=2)``:
    second-order accurate on any (strictly increasing) grid, the ends included."""
    return np.gradient(np.asarray(x, dtype=float), np.asarray(t, dtype=float), axis=0, edge_order=2)


def acceleration(t, x) -> np.ndarray:
    """d^2 x / d t^2 along axis 0 of ``x`` (n, ...), n >= 4: at each sample, the second
    derivative of the cubic through four neighbouring samples, averaged over the stencils
    starting at i-2 and i-1 (clipped to the ends). Second-order accurate on any grid, ends
    included; on a uniform grid the interior value is (x[i-1] - 2 x[i] + x[i+1]) / h^2."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    n = t.shape[0]
    if n < 4:
        raise ValueError("acceleration: at least 4 samples are needed")
    i = np.arange(n)
    total = np.zeros_like(x)
    for start in (np.clip(i - 2, 0, n - 4), np.clip(i - 1, 0, n - 4)):
        index = start[:, None] + np.arange(4)              # (n, 4) stencil
        s = t[index] - t[:, None]                           # offsets from the sample
        gaps = s[:, :, None] - s[:, None, :]                # s_k - s_j
        gaps[:, np.arange(4), np.arange(4)] = 1.0
        # Lagrange basis L_k(x) = prod_{j != k} (x - s_j) / (s_k - s_j):
        # L_k''(0) = -2 (sum_{j != k} s_j) / prod_{j != k} (s_k - s_j)
        weights = -2.0 * (s.sum(axis=1, keepdims=True) - s) / gaps.prod(axis=2)
        total += np.einsum("nk,nk...->n...", weights, x[index])
    return 0.5 * total


# --- the computation --------------------------------------------------------------------------

def _cumtrapz(t, y):
    """Cumulative trapezoidal integral of y (n, ...) over t (n,), starting at 0."""
    out = np.zeros_like(y)
    if len(t) > 1:
        dt = np.diff(t).reshape((-1,) + (1,) * (y.ndim - 1))
        out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * dt, axis=0)
    return out


def _where(lines, k: int, source: str | None = None) -> str:
    where = f"line {int(lines[k])}" if lines is not None else f"sample {k}"
    return f"{source}, {where}" if source else where


def _check_array(name, value, n, lines):
    array = np.asarray(value, dtype=float)
    if array.shape != (n, 8):
        raise TrajectoryError(f"{name} must have shape ({n}, 8), got {array.shape}")
    bad = ~np.isfinite(array)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise TrajectoryError(f"{_where(lines, k)}: {name}[{JOINTS[j]}] = {array[k, j]} is not a finite number")
    return array


def inverse_dynamics_along(robot, t, q, dq=None, ddq=None, *, lines=None, progress=None,
                           chunk: int = CHUNK_ROWS, source: str | None = None) -> dict:
    """Actuator torques, powers and energies along a sampled trajectory.

    robot: a :class:`hybrid8.robot.Robot` (its generated NumPy dynamics are used);
    t: (n,) strictly increasing times, s; q: (n, 8) phi1..3, theta1..5, rad;
    dq, ddq: (n, 8) rates in rad/s and rad/s^2, or None to differentiate (see the module
    docstring: velocities by ``numpy.gradient``, accelerations from the given velocities by
    ``numpy.gradient`` or from the positions by 4-point second differences);
    lines: optional (n,) file line numbers, used in error messages instead of sample indices
    (0-based), and ``source`` an optional file name to put before them;
    progress: optional callable(fraction in [0, 1]) called after each chunk of ``chunk`` rows.

    Returns a dict of arrays: ``t`` (n,), ``q``, ``dq``, ``ddq``, ``tau`` (Q1..Q3, tau1..tau5,
    N m), ``power`` (torque x rate, W), ``E_consumed_joint`` (cumulative integral of max(P_i, 0),
    J), all (n, 8); ``P_total``, ``E_total``, ``E_consumed`` (n,); and ``differentiated``, a
    tuple naming what was computed here ("dq", "ddq"). Raises :class:`TrajectoryError` when
    the input is malformed or the dynamics have no result at a sample (naming the first one).
    """
    from ..generator.runtime import numpy_module

    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise TrajectoryError(f"t must be a non-empty 1-D array, got shape {t.shape}")
    n = t.size
    if not np.isfinite(t).all():
        k = int(np.argmin(np.isfinite(t)))
        raise TrajectoryError(f"{_where(lines, k)}: t = {t[k]} is not a finite number")
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise TrajectoryError(f"{_where(lines, k)}: t = {float(t[k])!r} s is not greater than "
                              f"t = {float(t[k - 1])!r} s on {_where(lines, k - 1)} "
                              "(time must increase strictly)")
    q = _check_array("q", q, n, lines)
    differentiated = []
    if dq is None or ddq is None:
        if n < MIN_ROWS_TO_DIFFERENTIATE:
            missing = "velocities and accelerations" if dq is None and ddq is None else (
                "velocities" if dq is None else "accelerations")
            raise TrajectoryError(f"{n} row(s): at least {MIN_ROWS_TO_DIFFERENTIATE} are needed to "
                                  f"differentiate the {missing}; give the rate columns or more rows")
    if dq is None:
        dq = velocity(t, q)
        differentiated.append("dq")
    else:
        dq = _check_array("dq", dq, n, lines)
    if ddq is None:
        ddq = velocity(t, dq) if "dq" not in differentiated else acceleration(t, q)
        differentiated.append("ddq")
    else:
        ddq = _check_array("ddq", ddq, n, lines)

    dyn = numpy_module(robot, "dynamics")
    tau = np.empty((n, 8))
    chunk = max(1, int(chunk))
    for start in range(0, n, chunk):
        stop = min(n, start + chunk)
        tau_chunk, status = dyn.id(q[start:stop], dq[start:stop], ddq[start:stop])
        status = np.asarray(status).reshape(-1)
        failed = np.flatnonzero(status != 0)
        if failed.size:
            k = start + int(failed[0])
            code = int(status[failed[0]])
            phi = "phi = (" + ", ".join(f"{v:.6g}" for v in np.degrees(q[k, :3])) + ") deg"
            reason = _STATUS_REASON.get(code, f"the dynamics failed with status {code} at {{phi}}")
            more = int(np.count_nonzero(dyn.id(q[k:], dq[k:], ddq[k:])[1]))
            extra = f" ({more - 1} later row(s) fail too)" if more > 1 else ""
            raise TrajectoryError(f"{_where(lines, k, source)}: {reason.format(phi=phi)}{extra}")
        tau[start:stop] = tau_chunk
        if progress is not None:
            progress(stop / n)

    power = tau * dq
    p_total = power.sum(axis=1)
    consumed_joint = _cumtrapz(t, np.maximum(power, 0.0))
    return {
        "t": t, "q": q, "dq": dq, "ddq": ddq, "tau": tau, "power": power,
        "P_total": p_total, "E_total": _cumtrapz(t, p_total),
        "E_consumed_joint": consumed_joint, "E_consumed": consumed_joint.sum(axis=1),
        "differentiated": tuple(differentiated),
    }


def output_table(result: dict) -> np.ndarray:
    """The (n, 21) array of the output CSV, columns :data:`OUTPUT_COLUMNS`."""
    return np.column_stack([result["t"], result["tau"], result["power"], result["P_total"],
                            result["E_total"], result["E_consumed"]])


# --- CSV in and out ---------------------------------------------------------------------------

def _write_rows(stream, columns, table, progress=None) -> None:
    stream.write(",".join(columns) + "\n")
    line = ",".join(["%r"] * len(columns)) + "\n"
    block = CHUNK_ROWS
    for start in range(0, len(table), block):
        stream.write("".join(line % tuple(row) for row in table[start:start + block].tolist()))
        if progress is not None:
            progress(min(len(table), start + block) / len(table))


def _open_out(path):
    try:
        return open(path, "w", newline="", encoding="utf-8")
    except OSError as error:
        raise TrajectoryError(f"cannot write {path}: {error.strerror or error}") from None


def write_csv(path, t, q, dq=None, ddq=None, *, comment: str | None = None) -> None:
    """Write a trajectory CSV that ``hybrid8 id`` reads: columns t, phi1..3, theta1..5 and,
    when given, the velocity and acceleration columns (rad, rad/s, rad/s^2; full precision);
    ``comment`` (lines of text) goes first as ``#`` lines."""
    t = np.asarray(t, dtype=float).reshape(-1, 1)
    parts, columns = [t, np.asarray(q, dtype=float)], list(INPUT_COLUMNS)
    if dq is not None:
        parts.append(np.asarray(dq, dtype=float))
        columns += VELOCITY_COLUMNS
    if ddq is not None:
        parts.append(np.asarray(ddq, dtype=float))
        columns += ACCELERATION_COLUMNS
    table = np.hstack(parts)
    with _open_out(path) as stream:
        if comment:
            stream.write("".join(f"# {line}".rstrip() + "\n" for line in comment.splitlines()))
        _write_rows(stream, columns, table)


def write_results(result: dict, stream, progress=None) -> None:
    """Write the output CSV of :func:`inverse_dynamics_along`'s result to a text stream;
    ``progress(fraction)`` is called after each block of rows."""
    _write_rows(stream, OUTPUT_COLUMNS, output_table(result), progress)


def _uncommented(stream):
    """The lines of ``stream``, comment lines turned blank so that line numbers stay right."""
    for text in stream:
        yield "\n" if text.lstrip().startswith("#") else text


def read_csv(path, *, stdin=None) -> Trajectory:
    """Read a trajectory CSV (format: the module docstring); ``-`` is standard input.
    Raises :class:`TrajectoryError` naming the file, line and column of the first problem."""
    name = "<stdin>" if str(path) == "-" else str(path)
    try:
        if str(path) == "-":
            stream = stdin if stdin is not None else sys.stdin
            return _parse(stream, name)
        with open(path, newline="", encoding="utf-8-sig") as stream:
            return _parse(stream, name)
    except OSError as error:
        raise TrajectoryError(f"cannot read {name}: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise TrajectoryError(f"{name}: not UTF-8 text ({error.reason} at byte {error.start})") from None
    except csv.Error as error:
        raise TrajectoryError(f"{name}: not a readable CSV file ({error})") from None


def _parse(stream, name) -> Trajectory:
    reader = csv.reader(_uncommented(stream))
    header = None
    for row in reader:
        if row and any(cell.strip() for cell in row):
            header = [cell.strip().lstrip("\ufeff") for cell in row]
            header_line = reader.line_num
            break
    if header is None:
        raise TrajectoryError(f"{name}: no header row (expected the columns {', '.join(INPUT_COLUMNS)})")
    where = {}
    for k, column in enumerate(header):
        if column in where and column in INPUT_COLUMNS + VELOCITY_COLUMNS + ACCELERATION_COLUMNS:
            raise TrajectoryError(f"{name}, line {header_line}: column {column!r} appears twice "
                                  f"(columns {where[column] + 1} and {k + 1})")
        where.setdefault(column, k)
    missing = [c for c in INPUT_COLUMNS if c not in where]
    if missing:
        lower = {c.lower(): c for c in header}
        hints = [f"{lower[c.lower()]!r} for {c!r}" for c in missing if c.lower() in lower]
        hint = f"; names are case-sensitive (found {', '.join(hints)})" if hints else ""
        raise TrajectoryError(f"{name}, line {header_line}: missing column(s) {', '.join(missing)} "
                              f"(the header has {', '.join(header) or 'nothing'}){hint}")
    sets = {}
    for label, columns in (("velocity", VELOCITY_COLUMNS), ("acceleration", ACCELERATION_COLUMNS)):
        present = [c for c in columns if c in where]
        if present and len(present) < len(columns):
            absent = [c for c in columns if c not in where]
            raise TrajectoryError(
                f"{name}, line {header_line}: incomplete set of {label} columns: {', '.join(present)} "
                f"given, {', '.join(absent)} missing (give all {len(columns)} or none; missing sets "
                "are differentiated)")
        sets[label] = bool(present)
    used = list(INPUT_COLUMNS) + (list(VELOCITY_COLUMNS) if sets["velocity"] else []) + (
        list(ACCELERATION_COLUMNS) if sets["acceleration"] else [])
    ignored = [c for c in header if c not in used]
    index = [where[c] for c in used]

    cells, lines = [], []
    width = len(header)
    for row in reader:
        if not row or not any(cell.strip() for cell in row):
            continue
        if len(row) != width:
            raise TrajectoryError(f"{name}, line {reader.line_num}: {len(row)} field(s), but the "
                                  f"header (line {header_line}) has {width} column(s)")
        cells.append([row[k] for k in index])
        lines.append(reader.line_num)
    if not cells:
        raise TrajectoryError(f"{name}: no data rows after the header (line {header_line})")
    try:
        values = np.array(cells, dtype=float)
    except ValueError:
        values = None
    if values is None or not np.isfinite(values).all():
        for r, row in enumerate(cells):
            for k, cell in enumerate(row):
                try:
                    x = float(cell)
                except ValueError:
                    raise TrajectoryError(f"{name}, line {lines[r]}, column {used[k]}: "
                                          f"{cell.strip()!r} is not a number") from None
                if not math.isfinite(x):
                    raise TrajectoryError(f"{name}, line {lines[r]}, column {used[k]}: "
                                          f"{cell.strip()!r} is not a finite number")
    lines = np.array(lines)
    t = values[:, 0]
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise TrajectoryError(f"{name}, line {lines[k]}, column t: t = {float(t[k])!r} s is not "
                              f"greater than t = {float(t[k - 1])!r} s on line {lines[k - 1]} "
                              "(time must increase strictly)")
    q = values[:, 1:9]
    rest = values[:, 9:]
    dq = ddq = None
    if sets["velocity"]:
        dq, rest = rest[:, :8], rest[:, 8:]
    if sets["acceleration"]:
        ddq = rest[:, :8]
    if (dq is None or ddq is None) and len(t) < MIN_ROWS_TO_DIFFERENTIATE:
        raise TrajectoryError(f"{name}, line {lines[-1]}: only {len(t)} data row(s); at least "
                              f"{MIN_ROWS_TO_DIFFERENTIATE} are needed to differentiate the rates "
                              "(or give the dphi*/dtheta* and ddphi*/ddtheta* columns)")
    return Trajectory(t=t, q=q, dq=dq, ddq=ddq, lines=lines, source=name, ignored=ignored)


# --- demo trajectory --------------------------------------------------------------------------

def demo_trajectory(robot=None, n: int = 401, duration: float = 4.0):
    """A smooth trajectory for tests and notebooks: per joint a sinusoid around the paper's
    example configuration (:data:`DEMO_CENTRE_DEG`) with amplitudes :data:`DEMO_AMPLITUDE_DEG`,
    frequencies :data:`DEMO_FREQUENCY_HZ` (0.2-0.5 Hz), ``n`` uniform samples over ``duration``
    s. Returns ``t`` (n,), and the exact ``q``, ``dq``, ``ddq`` (n, 8) in rad, rad/s, rad/s^2.
    With ``robot`` given it is checked to lie inside the joint limits and to assemble at every
    sample (ValueError otherwise)."""
    t = np.linspace(0.0, float(duration), int(n))
    centre, amplitude = np.radians(DEMO_CENTRE_DEG), np.radians(DEMO_AMPLITUDE_DEG)
    omega, phase = 2.0 * np.pi * np.array(DEMO_FREQUENCY_HZ), np.array(DEMO_PHASE_RAD)
    angle = omega * t[:, None] + phase
    q = centre + amplitude * np.sin(angle)
    dq = amplitude * omega * np.cos(angle)
    ddq = -amplitude * omega ** 2 * np.sin(angle)
    if robot is not None:
        from ..generator.runtime import numpy_module
        lo, hi = np.radians(np.array(robot.joint_limits_deg)).T
        if ((q < lo) | (q > hi)).any():
            raise ValueError("demo_trajectory: outside the joint limits of this robot file")
        status = numpy_module(robot, "dynamics").platform_motion(q[:, :3], dq[:, :3], ddq[:, :3])[3]
        if np.any(status != 0):
            raise ValueError("demo_trajectory: the parallel robot of this robot file does not "
                             "assemble along the demo trajectory")
    return t, q, dq, ddq


# --- plot -------------------------------------------------------------------------------------

def plot_results(result: dict, path, title: str | None = None) -> None:
    """Write a PNG of the torques, powers and energies of :func:`inverse_dynamics_along`."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise TrajectoryError("--plot needs matplotlib (pip install matplotlib)") from None
    t, tau, power = result["t"], result["tau"], result["power"]
    fig, axes = plt.subplots(4, 1, figsize=(10, 12), sharex=True, constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, name in enumerate(("$Q_1$", "$Q_2$", "$Q_3$")):
        axes[0].plot(t, tau[:, j], color=colors[j], label=name)
    axes[0].set_ylabel("parallel actuator\ntorque (N m)")
    for j, name in enumerate((r"$\tau_1$", r"$\tau_2$", r"$\tau_3$", r"$\tau_4$", r"$\tau_5$")):
        axes[1].plot(t, tau[:, 3 + j], color=colors[(3 + j) % len(colors)], label=name)
    axes[1].set_ylabel("arm joint\ntorque (N m)")
    axes[2].plot(t, power[:, :3].sum(axis=1), label="parallel, $\\Sigma\\, Q_i\\,\\dot\\phi_i$")
    axes[2].plot(t, power[:, 3:].sum(axis=1), label="arm, $\\Sigma\\, \\tau_i\\,\\dot\\theta_i$")
    axes[2].plot(t, result["P_total"], color="k", lw=1.2, label="total, $P_{total}$")
    axes[2].axhline(0.0, color="0.6", lw=0.6)
    axes[2].set_ylabel("actuator power (W)")
    consumed = result["E_consumed_joint"]
    axes[3].plot(t, result["E_total"], color="k", lw=1.2, label="$E_{total}$ (net, signed)")
    axes[3].plot(t, result["E_consumed"], color="C3", lw=1.2, label="$E_{consumed}$ (total)")
    axes[3].plot(t, consumed[:, :3].sum(axis=1), color="C0", ls="--", label="consumed, parallel")
    axes[3].plot(t, consumed[:, 3:].sum(axis=1), color="C1", ls="--", label="consumed, arm")
    axes[3].axhline(0.0, color="0.6", lw=0.6)
    axes[3].set_ylabel("cumulative energy (J)")
    axes[3].set_xlabel("time t (s)")
    for ax in axes:
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9, frameon=False)
    axes[-1].set_xlim(t[0], t[-1])
    if title:
        fig.suptitle(title)
    try:
        fig.savefig(path, dpi=110, format="png")
    except OSError as error:
        raise TrajectoryError(f"cannot write {path}: {error.strerror or error}") from None
    finally:
        plt.close(fig)


# --- the command ------------------------------------------------------------------------------

class _Progress:
    """``\\r[#####.....] 45%`` on a stream; silent when disabled."""

    def __init__(self, stream, enabled: bool, width: int = 30):
        self.stream, self.enabled, self.width, self.shown = stream, enabled, width, -1

    def __call__(self, fraction: float) -> None:
        if not self.enabled:
            return
        percent = int(100 * fraction)
        if percent == self.shown:
            return
        self.shown = percent
        filled = int(round(self.width * fraction))
        self.stream.write(f"\r[{'#' * filled}{'.' * (self.width - filled)}] {percent:3d}%")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.shown >= 0:
            self.stream.write("\n")
            self.stream.flush()


def _limit_warning(robot, trajectory: Trajectory) -> str | None:
    limits = np.radians(np.array(robot.joint_limits_deg))
    q = trajectory.q
    outside = (q < limits[:, 0] - 1e-12) | (q > limits[:, 1] + 1e-12)
    if not outside.any():
        return None
    rows = np.flatnonzero(outside.any(axis=1))
    k = rows[0]
    j = int(np.flatnonzero(outside[k])[0])
    lo, hi = robot.joint_limits_deg[j]
    text = (f"warning: {rows.size} row(s) outside the joint limits of robot '{robot.name}' "
            f"(first: line {trajectory.lines[k]}, {JOINTS[j]} = {math.degrees(q[k, j]):.6g} deg, "
            f"limits [{lo:g}, {hi:g}] deg); torques are computed anyway")
    if np.abs(q).max() > 2.0 * math.pi + 1e-9:
        text += "; angles are read in radians: are these degrees?"
    return text


def command_id(robot, args) -> int:
    """``hybrid8 id``: read ``args.trajectory``, write the torque CSV to ``args.output`` (or
    standard output), the PNG to ``args.plot`` when given; notes, progress and the summary on
    stderr. Returns 0; raises :class:`TrajectoryError` for bad input (the CLI exits 2)."""
    err = sys.stderr
    quiet = bool(getattr(args, "quiet", False))
    output = getattr(args, "output", None)
    plot = getattr(args, "plot", None)
    trajectory = read_csv(args.trajectory)
    name = trajectory.source
    n = trajectory.t.size
    if trajectory.ignored:
        print(f"note: {name}: ignoring column(s) {', '.join(trajectory.ignored)} "
              "(not used by hybrid8 id)", file=err)
    if trajectory.dq is None and trajectory.ddq is None:
        print(f"note: {name} has no rate columns: velocities differentiated from the positions "
              "(numpy.gradient, edge_order=2), accelerations by 4-point second differences; "
              "both second-order accurate in the time step", file=err)
    elif trajectory.dq is None:
        print(f"note: {name} has accelerations but no velocities: velocities differentiated "
              "from the positions (numpy.gradient, edge_order=2, second-order accurate)", file=err)
    elif trajectory.ddq is None:
        print(f"note: {name} has velocities but no accelerations: accelerations differentiated "
              "from the velocities (numpy.gradient, edge_order=2, second-order accurate)", file=err)
    warning = _limit_warning(robot, trajectory)
    if warning:
        print(warning, file=err)

    enabled = not quiet and (n > PROGRESS_MIN_ROWS or (hasattr(err, "isatty") and err.isatty()))
    bar = _Progress(err, enabled)
    # the bar spans computing (about a third of the time) and writing the CSV text
    try:
        result = inverse_dynamics_along(robot, trajectory.t, trajectory.q, trajectory.dq,
                                        trajectory.ddq, lines=trajectory.lines, source=name,
                                        progress=lambda f: bar(_COMPUTE_SHARE * f))
        writing = lambda f: bar(_COMPUTE_SHARE + (1.0 - _COMPUTE_SHARE) * f)  # noqa: E731
        if output:
            with _open_out(output) as stream:
                write_results(result, stream, writing)
        else:
            write_results(result, sys.stdout, writing)
            sys.stdout.flush()
    finally:
        bar.close()
    if plot:
        plot_results(result, plot, title=f"hybrid8 id: {Path(name).name}, robot '{robot.name}'")

    if not quiet:
        t = result["t"]
        peak = np.abs(result["tau"]).max(axis=0)
        consumed = result["E_consumed_joint"][-1]
        print(f"hybrid8 id: {n} rows, t = {t[0]:.6g} .. {t[-1]:.6g} s ({t[-1] - t[0]:.6g} s), "
              f"robot '{robot.name}'" + (f", wrote {output}" if output else "")
              + (f" and {plot}" if plot else ""), file=err)
        print("  peak |torque| (N m): " + "  ".join(f"{c} {v:.4g}" for c, v in zip(TORQUE_COLUMNS, peak)),
              file=err)
        print(f"  consumed energy (J; positive actuator power only, absorbed energy not recovered): "
              f"parallel {consumed[:3].sum():.6g}, arm {consumed[3:].sum():.6g}, "
              f"total {consumed.sum():.6g}; net E_total {result['E_total'][-1]:.6g}", file=err)
    return 0
