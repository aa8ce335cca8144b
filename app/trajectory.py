"""Inverse dynamics along a sampled trajectory: the streaming engine behind ``hybrid8 id``
and :func:`hybrid8.inverse_dynamics_trajectory`.

Trajectory checks (each refuses the whole trajectory, naming the line and the reason)
    * **Assembly branch, tracked by continuity.** The parallel robot has two assembly modes for
      given actuator angles (mirror images through the plane of the three sphere centres). The
      mode is chosen at the first row (``--mode``, else the robot file's ``mode``; +1 = the
      larger Z_p there) and then *followed*: along one branch the sign of the direct
      singularity measure det(dGamma/dp) never changes, so each row takes the FK solution
      whose measure has the first row's sign. The label "larger Z_p" is not continuous (it
      swaps where the two solutions have equal heights); the tracked branch is, and the
      dynamics of that branch are used at every row (the other label's dynamics are derived in
      memory when a trajectory needs them, with a note on stderr). The CSV has no mode column;
      :func:`inverse_dynamics_along` returns the label per row.
    * **Direct singularity.** A row where the branch's FK fails (the two solutions meet) is
      refused; so is a trajectory whose squared measure (near a singularity linear, to first
      order, in the distance to it), extrapolated linearly from the two previous rows, would
      cross zero before the row while the row's squared measure is not below half the previous
      row's (it did not keep approaching): it passes through, or
      within one sample step of, a direct singularity, where the platform's motion is not
      determined by the actuators (sample it finer or avoid the singularity).
    * **Workspace.** A row where the parallel robot cannot assemble is refused
      (``the parallel robot cannot assemble at phi = (...) deg: the trajectory leaves the
      workspace``).
    * **Jumps.** A step of a joint between two rows that is larger than 0.05 rad and more than
      4 times both neighbouring steps of that joint is a discontinuity (an angle wrapped at
      +-pi, a branch switch in the data): it is refused with both lines, because the
      differentiated rates and the torques across it would be meaningless. Smooth data can
      not trigger it: for a sampled smooth motion consecutive steps differ by O(h^2).


Streaming. The file is read, checked, differentiated, solved and written in blocks of
:data:`CHUNK_ROWS` rows; consecutive blocks overlap by two rows on each side (the stencils'
reach), and the cumulative energies, the tracked branch and the jump check carry across
blocks, so the result is bit-identical to processing the whole file at once while the memory
stays bounded (1e6 rows: see docs/robustness.md for the measured time and peak memory).


Library: :func:`inverse_dynamics_along` (arrays in, dict of arrays out), :func:`demo_trajectory`;
the CSV files: :mod:`hybrid8.app.trajectory_csv`; the derivatives: :mod:`hybrid8.app.differentiate`.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .differentiate import acceleration, velocity
from .trajectory_csv import (ACCELERATION_COLUMNS, CHUNK_ROWS, INPUT_COLUMNS, JOINTS,
                             MIN_ROWS_TO_DIFFERENTIATE, OUTPUT_COLUMNS, POWER_COLUMNS,
                             TORQUE_COLUMNS, VELOCITY_COLUMNS, Trajectory, TrajectoryError,
                             _time_order_error, _write_rows, format_rows, read_csv, write_csv)

__all__ = ["TrajectoryError", "Trajectory", "inverse_dynamics_along", "read_csv", "write_csv",
           "write_results", "output_table", "demo_trajectory", "velocity", "acceleration",
           "format_rows", "JOINTS", "INPUT_COLUMNS", "VELOCITY_COLUMNS", "ACCELERATION_COLUMNS",
           "TORQUE_COLUMNS", "POWER_COLUMNS", "OUTPUT_COLUMNS"]

#: rows of context on each side of a block: the reach of the stencils and of the jump check
CONTEXT = 2
#: a joint step larger than this (rad) and JUMP_FACTOR times both neighbouring steps is a jump
JUMP_MIN_RAD = 0.05
JUMP_FACTOR = 4.0

#: The paper's example configuration (§IV): phi = (70, 85, 65) deg, theta = (45, 50, 160, 60, 35) deg.
DEMO_CENTRE_DEG = (70.0, 85.0, 65.0, 45.0, 50.0, 160.0, 60.0, 35.0)
DEMO_AMPLITUDE_DEG = (6.0, 5.0, 6.0, 20.0, 15.0, 8.0, 25.0, 20.0)
DEMO_FREQUENCY_HZ = (0.25, 0.35, 0.3, 0.2, 0.3, 0.4, 0.5, 0.45)
DEMO_PHASE_RAD = (0.0, 1.0, 2.0, 0.5, 1.5, 2.5, 3.0, 0.7)

_STATUS_REASON = {
    -1: "an input of the dynamics is not a finite number",
    -2: "the parallel robot cannot assemble at {phi}: the trajectory leaves the workspace",
    -3: "the parallel robot is singular at {phi} (its Jacobian cannot be inverted)",
    -6: "a result overflowed at {phi} (rates or accelerations too large?)",
}
_FK_REASON = {
    -2: "the parallel robot cannot assemble at {phi}: the trajectory leaves the workspace",
    -3: "the parallel robot is at a direct singularity at {phi} (its two assembly modes meet); "
        "the platform's motion is not determined there",
}



# --- the streaming computation ------------------------------------------------------------------

def _where(lines, k: int, source: str | None = None) -> str:
    where = f"line {int(lines[k])}" if lines is not None else f"sample {k}"
    return f"{source}, {where}" if source else where



def _phi_text(phi) -> str:
    return "phi = (" + ", ".join(f"{v:.6g}" for v in np.degrees(phi)) + ") deg"


def _flipped(robot):
    """The same robot with the other assembly-mode label (for the dynamics of the branch that
    the robot file's label does not name at some rows); a distinct cache key."""
    parallel = dataclasses.replace(robot.parallel, mode=-robot.parallel.mode)
    return dataclasses.replace(robot, parallel=parallel,
                               sha256=f"{robot.sha256}-mode{-robot.parallel.mode:+d}")


def _solver(dyn):
    """The coupled inverse dynamics of a generated dynamics module, (q, dq, ddq) -> (tau,
    status)."""
    return dyn.inverse_dynamics


class _Engine:
    """Streams blocks of rows (t, q, dq, ddq, lines) through differentiation, the trajectory
    checks, the dynamics and the energy integrals; ``feed`` and ``finish`` return the output
    rows that are complete, as dicts of arrays. The result does not depend on the block sizes."""

    def __init__(self, robot, *, mode=None, has_dq: bool, has_ddq: bool, source=None,
                 with_lines: bool = True, note=None):
        from .model import dynamics_of, kinematics_of
        self.robot, self.source, self.note = robot, source, note or (lambda message: None)
        self.mode0 = int(robot.parallel.mode if mode is None else mode)
        if self.mode0 not in (1, -1):
            raise TrajectoryError(f"mode must be +1 or -1, got {mode!r}")
        self.has_dq, self.has_ddq, self.with_lines = has_dq, has_ddq, with_lines
        self.kin = kinematics_of(robot)
        self.dyn = {robot.parallel.mode: _solver(dynamics_of(robot))}
        self.pending = None          # rows read, not yet emitted (dict of arrays)
        self.left = None             # the last CONTEXT emitted rows (context)
        self.emitted = 0             # rows emitted so far
        self.sign = None             # sign of the direct measure on the tracked branch
        self.prev_measure = []       # |measure| of the last two emitted rows
        self.prev_t = None           # t and per-joint power of the last emitted row
        self.prev_power = None
        self.E_total = 0.0
        self.E_joint = np.zeros(8)
        self.differentiated = tuple(x for x, given in (("dq", has_dq), ("ddq", has_ddq))
                                    if not given)

    # -- helpers
    def _row(self, lines, k) -> str:
        return f"{'line' if self.with_lines else 'sample'} {int(lines[k])}"

    def _fail(self, lines, k, text):
        where = self._row(lines, k)
        raise TrajectoryError(f"{self.source}, {where}: {text}" if self.source else f"{where}: {text}")

    def _dynamics(self, mode):
        if mode not in self.dyn:
            from .model import dynamics_of
            self.note(f"note: the trajectory follows its assembly branch onto rows where the robot "
                      f"file's mode {mode:+d} names it (the larger/smaller Z_p labels swap there); "
                      "deriving that label's dynamics in memory, a few seconds")
            self.dyn[mode] = _solver(dynamics_of(_flipped(self.robot)))
        return self.dyn[mode]

    @staticmethod
    def _concat(parts):
        parts = [p for p in parts if p is not None]
        if len(parts) == 1:
            return dict(parts[0])
        return {key: (None if parts[0][key] is None else
                      np.concatenate([p[key] for p in parts])) for key in parts[0]}

    @staticmethod
    def _slice(rows, a, b):
        return {key: (None if v is None else v[a:b]) for key, v in rows.items()}

    # -- streaming
    def feed(self, t, q, dq=None, ddq=None, lines=None):
        block = {"t": t, "q": q, "dq": dq, "ddq": ddq,
                 "lines": lines if lines is not None else
                 np.arange(self.emitted + self._pending_rows(), self.emitted + self._pending_rows() + len(t))}
        self.pending = self._concat([self.pending, block])
        return self._emit(final=False)

    def _pending_rows(self):
        return 0 if self.pending is None else len(self.pending["t"])

    def finish(self):
        total = self.emitted + self._pending_rows()
        if total == 0:
            raise TrajectoryError("no data rows")
        if self.differentiated and total < MIN_ROWS_TO_DIFFERENTIATE:
            lines = self.pending["lines"]
            missing = {("dq", "ddq"): "velocities and accelerations", ("dq",): "velocities",
                       ("ddq",): "accelerations"}[self.differentiated]
            where = self._row(lines, len(lines) - 1)
            where = f"{self.source}, {where}" if self.source else where
            raise TrajectoryError(f"{where}: only {total} data row(s); at least "
                                  f"{MIN_ROWS_TO_DIFFERENTIATE} are needed to differentiate the "
                                  f"{missing} (give the rate columns or more rows)")
        return self._emit(final=True)

    def _emit(self, final: bool):
        pending = self.pending
        if pending is None:
            return None
        n_pending = len(pending["t"])
        if not final and n_pending < 2 * CONTEXT + 4:
            return None                  # wait for enough rows for the stencils
        ready = n_pending if final else n_pending - CONTEXT
        if ready <= 0:
            return None
        window = self._concat([self.left, pending])
        a = 0 if self.left is None else len(self.left["t"])
        b = a + ready
        out = self._compute(window, a, b)
        self.emitted += ready
        self.left = self._slice(window, max(0, b - CONTEXT), b)
        self.pending = self._slice(pending, ready, n_pending) if ready < n_pending else None
        return out

    def _compute(self, w, a, b):
        """Rows a..b-1 of the window w (rows before a are emitted context, rows from b on are
        look-ahead)."""
        t, q, lines = w["t"], w["q"], w["lines"]
        nw = len(t)
        if self.differentiated and nw >= 4:
            dq = w["dq"] if self.has_dq else velocity(t, q)
            ddq = w["ddq"] if self.has_ddq else (velocity(t, dq) if self.has_dq else acceleration(t, q))
        elif self.differentiated:
            raise TrajectoryError(f"only {nw} data row(s); at least {MIN_ROWS_TO_DIFFERENTIATE} "
                                  "are needed to differentiate")
        else:
            dq, ddq = w["dq"], w["ddq"]
        jump = self._check_jumps(q, lines, a, b)
        modes, branch = self._track(q[a:b, :3], lines, a)
        failures = [f for f in (branch, jump) if f is not None]     # the earliest row first;
        if failures:                                                # the branch's on a tie
            row, text = min(failures, key=lambda f: f[0])
            self._fail(lines, row, text)
        qs, dqs, ddqs = q[a:b], dq[a:b], ddq[a:b]
        tau = np.empty((b - a, 8))
        for mode in (1, -1):
            rows = np.flatnonzero(modes == mode)
            if rows.size == 0:
                continue
            solve = self._dynamics(mode)
            if rows.size == b - a:
                tau[:], status = solve(qs, dqs, ddqs)
            else:
                tau[rows], status = solve(qs[rows], dqs[rows], ddqs[rows])
            status = np.asarray(status).reshape(-1)
            failed = np.flatnonzero(status != 0)
            if failed.size:
                k = int(rows[failed[0]]) if rows.size != b - a else int(failed[0])
                code = int(status[failed[0]])
                reason = _STATUS_REASON.get(code, f"the dynamics failed with status {code} at {{phi}}")
                self._fail(lines, a + k, reason.format(phi=_phi_text(q[a + k, :3])))
        power = tau * dqs
        p_total = power.sum(axis=1)
        ts = t[a:b]
        if self.prev_t is None:
            prev_t, prev_power, prev_total = ts[:1], power[:1], p_total[:1]
        else:
            prev_t, prev_power = np.array([self.prev_t]), self.prev_power[None, :]
            prev_total = prev_power.sum(axis=1)
        dt = np.diff(np.concatenate([prev_t, ts]))
        positive = np.maximum(power, 0.0)
        prev_positive = np.maximum(prev_power, 0.0)
        inc_joint = 0.5 * (positive + np.concatenate([prev_positive, positive[:-1]])) * dt[:, None]
        inc_total = 0.5 * (p_total + np.concatenate([prev_total, p_total[:-1]])) * dt
        if self.prev_t is None:     # the first row: the integrals start at 0
            inc_joint[0] = 0.0
            inc_total[0] = 0.0
        E_joint = np.cumsum(np.vstack([self.E_joint[None, :], inc_joint]), axis=0)[1:]
        E_total = np.cumsum(np.concatenate([[self.E_total], inc_total]))[1:]
        self.E_joint, self.E_total = E_joint[-1].copy(), float(E_total[-1])
        self.prev_t, self.prev_power = float(ts[-1]), power[-1].copy()
        return {"t": ts, "q": qs, "dq": dqs, "ddq": ddqs, "tau": tau, "power": power,
                "P_total": p_total, "E_total": E_total, "E_consumed_joint": E_joint,
                "E_consumed": E_joint.sum(axis=1), "mode": modes, "lines": lines[a:b]}

    def _check_jumps(self, q, lines, a, b):
        """Discontinuities at rows a <= k < b, per joint, with d_k = q[k] - q[k-1]: a jump into
        row k when |d_k| > JUMP_MIN_RAD and > JUMP_FACTOR x both neighbouring steps (those that
        exist); a spike at row k (one sample off) when d_k and d_k+1 are such steps of opposite
        signs compared with d_k-1 and d_k+2."""
        n = len(q)
        lo = max(a, 1)
        if b <= lo or n < 3:
            return None
        d = np.diff(q, axis=0)                     # d[k - 1] = q[k] - q[k - 1]
        size = np.abs(d)
        if not (size > JUMP_MIN_RAD).any():        # the usual case: no step large enough
            return None
        none = np.full((1, q.shape[1]), -np.inf)
        padded = np.vstack([none, none, size, none, none])     # padded[k + 1] = |d_k|
        k = np.arange(lo, b)
        here, before, after = padded[k + 1], padded[k], padded[k + 2]
        neighbour = np.maximum(before, after)
        big = here > JUMP_MIN_RAD
        jump = big & (here > JUMP_FACTOR * neighbour) & np.isfinite(neighbour)
        after2 = padded[k + 3]
        pair = np.minimum(here, after)
        outer = np.maximum(before, after2)
        signs = np.sign(np.vstack([d, np.zeros((1, q.shape[1]))]))
        spike = (big & (after > JUMP_MIN_RAD) & (pair > JUMP_FACTOR * outer) & np.isfinite(outer)
                 & (signs[k - 1] * signs[np.minimum(k, n - 1)] < 0))
        bad = jump | spike
        if not bad.any():
            return None
        r, j = np.argwhere(bad)[0]
        row = int(k[r])
        delta = q[row, j] - q[row - 1, j]
        previous = self._row(lines, row - 1)
        if spike[r, j] and not jump[r, j]:
            back = q[row + 1, j] - q[row, j]
            return row, (f"{JOINTS[j]} jumps by {math.degrees(delta):.6g} deg from "
                         f"{previous} and by {math.degrees(back):.6g} deg to {self._row(lines, row + 1)} "
                         f"(other steps at most {math.degrees(outer[r, j]):.3g} deg): one sample is "
                         "off; torques across a jump would be meaningless")
        hint = " (an angle wrapped at +-180 deg? unwrap it)" if abs(abs(delta) - 2 * math.pi) < 0.5 else ""
        return row, (f"{JOINTS[j]} jumps by {math.degrees(delta):.6g} deg from "
                     f"{previous} (neighbouring steps at most {math.degrees(neighbour[r, j]):.3g} deg)"
                     f"{hint}: not a continuous trajectory; torques across a jump would be "
                     "meaningless")

    def _track(self, phi, lines, a):
        """(labels, failure): the assembly-mode label (+1/-1) of the tracked branch at each row
        (module docstring), and None or (row, reason) for the first row at or through a direct
        singularity, or outside the workspace."""
        _, measures, status = self.kin.parallel_jacobian(phi, 1)
        status = np.asarray(status).reshape(-1)
        failed = np.flatnonzero(status != 0)
        failure = None
        good = len(phi)
        if failed.size:
            good = int(failed[0])
            code = int(status[good])
            reason = _FK_REASON.get(code, "the parallel robot's forward kinematics failed "
                                          f"(status {code}) at {{phi}}")
            failure = (a + good, reason.format(phi=_phi_text(phi[good])))
        m = np.asarray(measures)[:good, 0]
        if good == 0:
            return None, failure
        if self.sign is None:
            self.sign = float(np.sign(m[0])) * self.mode0
        modes = np.where(np.sign(m) == self.sign, 1, -1).astype(np.int8)
        # near a fold the squared measure is, to first order, linear in the distance to it
        history = np.concatenate([self.prev_measure, m * m])
        offset = len(self.prev_measure)
        if history.size >= 3:
            i = np.arange(max(2, offset), history.size)
            predicted = 2.0 * history[i - 1] - history[i - 2]
            through = (predicted < 0.0) & (history[i] >= 0.5 * history[i - 1])
            if through.any():
                first = int(i[np.argmax(through)])
                k = first - offset
                return None, (a + k, "the trajectory passes through (or within one sample step "
                              "of) a direct singularity of the parallel robot before this row "
                              f"(singularity measure {math.sqrt(history[first - 1]):.3g} on the "
                              f"previous row, {abs(m[k]):.3g} here), where the platform's motion "
                              "is not determined by the actuators; sample it finer or avoid the "
                              "singularity")
        if failure is not None:
            return None, failure
        self.prev_measure = list(history[-2:])
        return modes, None


def inverse_dynamics_along(robot, t, q, dq=None, ddq=None, *, lines=None, progress=None,
                           chunk: int = CHUNK_ROWS, source: str | None = None, mode=None) -> dict:
    """Actuator torques, powers and energies along a sampled trajectory.

    robot: a :class:`hybrid8.robot.Robot` (its generated NumPy dynamics are used);
    t: (n,) strictly increasing times, s; q: (n, 8) phi1..3, theta1..5, rad;
    dq, ddq: (n, 8) rates in rad/s and rad/s^2, or None to differentiate (see the module
    docstring: velocities by ``numpy.gradient``, accelerations from the given velocities by
    ``numpy.gradient`` or from the positions by 4-point second differences);
    mode: the assembly mode at the first sample (+1 = larger Z_p, -1), default the robot file's;
    the branch is then tracked by continuity (module docstring);
    lines: optional (n,) file line numbers, used in error messages instead of sample indices
    (0-based), and ``source`` an optional file name to put before them;
    progress: optional callable(fraction in [0, 1]) called after each block of ``chunk`` rows.

    Returns a dict of arrays: ``t`` (n,), ``q``, ``dq``, ``ddq``, ``tau`` (Q1..Q3, tau1..tau5,
    N m), ``power`` (torque x rate, W), ``E_consumed_joint`` (cumulative integral of max(P_i, 0),
    J), all (n, 8); ``P_total``, ``E_total``, ``E_consumed`` (n,); ``mode`` (n,) int8, the
    robot file's label (+1 larger Z_p, -1 smaller) of the tracked branch at each row; and
    ``differentiated``, a tuple naming what was computed here ("dq", "ddq"). Raises
    :class:`TrajectoryError` when the input is malformed or a trajectory check or the dynamics
    fail at a sample (naming the first one).
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise TrajectoryError(f"t must be a non-empty 1-D array, got shape {t.shape}")
    n = t.size
    if not np.isfinite(t).all():
        k = int(np.argmin(np.isfinite(t)))
        raise TrajectoryError(f"{_where(lines, k)}: t = {t[k]} is not a finite number")
    error = _time_order_error(t, lambda k: _where(lines, k), lambda k: _where(lines, k))
    if error:
        raise TrajectoryError(error)
    q = _check_array("q", q, n, lines)
    dq = None if dq is None else _check_array("dq", dq, n, lines)
    ddq = None if ddq is None else _check_array("ddq", ddq, n, lines)
    if (dq is None or ddq is None) and n < MIN_ROWS_TO_DIFFERENTIATE:
        missing = "velocities and accelerations" if dq is None and ddq is None else (
            "velocities" if dq is None else "accelerations")
        raise TrajectoryError(f"{n} row(s): at least {MIN_ROWS_TO_DIFFERENTIATE} are needed to "
                              f"differentiate the {missing}; give the rate columns or more rows")
    engine = _Engine(robot, mode=mode, has_dq=dq is not None, has_ddq=ddq is not None,
                     source=source, with_lines=lines is not None)
    parts = []
    chunk = max(1, int(chunk))
    for start in range(0, n, chunk):
        stop = min(n, start + chunk)
        out = engine.feed(t[start:stop], q[start:stop],
                          None if dq is None else dq[start:stop],
                          None if ddq is None else ddq[start:stop],
                          None if lines is None else np.asarray(lines)[start:stop])
        if out is not None:
            parts.append(out)
        if progress is not None:
            progress(stop / n)
    last = engine.finish()
    if last is not None:
        parts.append(last)
    result = {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
    result.pop("lines")
    result["differentiated"] = engine.differentiated
    return result


def _check_array(name, value, n, lines):
    array = np.asarray(value, dtype=float)
    if array.shape != (n, 8):
        raise TrajectoryError(f"{name} must have shape ({n}, 8), got {array.shape}")
    bad = ~np.isfinite(array)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise TrajectoryError(f"{_where(lines, k)}: {name}[{JOINTS[j]}] = {array[k, j]} is not a finite number")
    return array


def output_table(result: dict) -> np.ndarray:
    """The (n, 20) array of the output CSV, columns :data:`OUTPUT_COLUMNS`."""
    return np.column_stack([result["t"], result["tau"], result["power"], result["P_total"],
                            result["E_total"], result["E_consumed"]])



def write_results(result: dict, stream, progress=None) -> None:
    """Write the output CSV of :func:`inverse_dynamics_along`'s result to a text stream;
    ``progress(fraction)`` is called after each block of rows."""
    _write_rows(stream, OUTPUT_COLUMNS, output_table(result), progress)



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
        from .model import dynamics_of
        lo, hi = np.radians(np.array(robot.joint_limits_deg)).T
        if ((q < lo) | (q > hi)).any():
            raise ValueError("demo_trajectory: outside the joint limits of this robot file")
        status = dynamics_of(robot).platform_motion(q[:, :3], dq[:, :3], ddq[:, :3])[3]
        if np.any(status != 0):
            raise ValueError("demo_trajectory: the parallel robot of this robot file does not "
                             "assemble along the demo trajectory")
    return t, q, dq, ddq
