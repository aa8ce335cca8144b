"""Inverse dynamics along a sampled trajectory: ``hybrid8 id`` and its library functions.

``hybrid8 id TRAJECTORY.csv [-o TORQUES.csv] [--plot FIG.png] [--mode 1|-1] [--quiet]
[--robot FILE]`` reads joint positions sampled in time, computes the actuator torques with the
generated NumPy dynamics of the robot (``id`` of ``generated/python/dynamics.py``, or of the
robot file given), and writes torques, actuator powers and the energy bookkeeping as CSV
(standard output without ``-o``). This is the computation behind the paper's Figs. 4-11
(torques along a trajectory) and Table III (consumed energy), for the robot file's masses.

Input CSV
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
      differentiated, and the trajectory checks below. The command then exits with status 2
      and writes nothing (no ``-o`` file, no plot, nothing on standard output).
    * A warning (not an error) when rows lie outside the joint limits of the robot file; it says
      so when the values look like degrees.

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

Streaming. The file is read, checked, differentiated, solved and written in blocks of
:data:`CHUNK_ROWS` rows; consecutive blocks overlap by two rows on each side (the stencils'
reach), and the cumulative energies, the tracked branch and the jump check carry across
blocks, so the result is bit-identical to processing the whole file at once while the memory
stays bounded (1e6 rows: see docs/robustness.md for the measured time and peak memory).

Output CSV: the header row, then one row per input row, every value written as the shortest
decimal text that reads back to the same double (``orjson``'s float formatting when it is
installed, else Python's ``repr``: the same digits, the exponent may be spelt differently)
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

Outputs are complete or absent: ``-o`` and ``--plot`` are written to temporary files in their
folders and renamed over the destinations only when every row succeeded and the plot was
rendered; standard output receives the CSV only then (spooled to a temporary file meanwhile).
An error or an interrupt leaves no partial file.

Standard error: notes about how the input was read (ignored columns, differentiated rates,
joint-limit warnings) always; a progress bar ``\\r[#####.....] 45%`` when stderr is a terminal
or the trajectory has more than 2000 rows; a closing summary (rows, time span, peak |torque|
per joint, consumed energy of the parallel robot and of the arm). ``--quiet`` silences the bar
and the summary, not the notes.

``--plot FIG.png``: a PNG (matplotlib, Agg backend) with four panels on a shared time axis:
parallel torques Q1..Q3, arm torques tau1..tau5, powers (per part and total), and cumulative
energy (E_total and E_consumed).

Library: :func:`inverse_dynamics_along` (arrays in, dict of arrays out, used by the command and
by notebooks), :func:`read_csv`, :func:`write_csv`, :func:`demo_trajectory`, :func:`velocity`,
:func:`acceleration`, :func:`plot_results`.
"""
from __future__ import annotations

import csv
import dataclasses
import errno
import io
import itertools
import math
import os
import re
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

try:  # the fast shortest-round-trip float formatter (optional)
    import orjson as _orjson
except ImportError:  # pragma: no cover - depends on the environment
    _orjson = None

__all__ = ["TrajectoryError", "Trajectory", "command_id", "inverse_dynamics_along", "read_csv",
           "write_csv", "write_results", "demo_trajectory", "velocity", "acceleration",
           "plot_results", "format_rows", "JOINTS", "INPUT_COLUMNS", "VELOCITY_COLUMNS",
           "ACCELERATION_COLUMNS", "TORQUE_COLUMNS", "POWER_COLUMNS", "OUTPUT_COLUMNS"]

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
#: rows per block of the stream (the generated NumPy is fastest on blocks that fit the cache)
CHUNK_ROWS = 8192
PROGRESS_MIN_ROWS = 2000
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
    """d x / d t along axis 0 of ``x`` (n, ...), n >= 3: the three-point formulas of
    ``numpy.gradient(x, t, edge_order=2)`` for a non-uniform grid (used on every grid, so that
    a value depends only on its neighbours, not on whether a block's steps happen to be equal):
    second-order accurate on any strictly increasing grid, the ends included."""
    t = np.asarray(t, dtype=float)
    f = np.asarray(x, dtype=float)
    if t.shape[0] < 3:
        raise ValueError("velocity: at least 3 samples are needed")
    tail = (1,) * (f.ndim - 1)
    dx = np.diff(t)
    out = np.empty_like(f)
    dx1, dx2 = dx[:-1].reshape((-1,) + tail), dx[1:].reshape((-1,) + tail)
    a = -dx2 / (dx1 * (dx1 + dx2))
    b = (dx2 - dx1) / (dx1 * dx2)
    c = dx1 / (dx2 * (dx1 + dx2))
    out[1:-1] = a * f[:-2] + b * f[1:-1] + c * f[2:]
    dx1, dx2 = dx[0], dx[1]
    out[0] = (-(2.0 * dx1 + dx2) / (dx1 * (dx1 + dx2)) * f[0] + (dx1 + dx2) / (dx1 * dx2) * f[1]
              - dx1 / (dx2 * (dx1 + dx2)) * f[2])
    dx1, dx2 = dx[-2], dx[-1]
    out[-1] = (dx2 / (dx1 * (dx1 + dx2)) * f[-3] - (dx2 + dx1) / (dx1 * dx2) * f[-2]
               + (2.0 * dx2 + dx1) / (dx2 * (dx1 + dx2)) * f[-1])
    return out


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
    tail = (1,) * (x.ndim - 1)
    for start in (np.clip(i - 2, 0, n - 4), np.clip(i - 1, 0, n - 4)):
        s = [t[start + k] - t for k in range(4)]            # offsets of the stencil, (n,) each
        sum_s = s[0] + s[1] + s[2] + s[3]
        # Lagrange basis L_k(x) = prod_{j != k} (x - s_j) / (s_k - s_j):
        # L_k''(0) = -2 (sum_{j != k} s_j) / prod_{j != k} (s_k - s_j)
        for k in range(4):
            others = [s[j] for j in range(4) if j != k]
            weight = -2.0 * (sum_s - s[k]) / ((s[k] - others[0]) * (s[k] - others[1])
                                                * (s[k] - others[2]))
            total += weight.reshape((n,) + tail) * x[start + k]
    return 0.5 * total


# --- the streaming computation ------------------------------------------------------------------

def _where(lines, k: int, source: str | None = None) -> str:
    where = f"line {int(lines[k])}" if lines is not None else f"sample {k}"
    return f"{source}, {where}" if source else where


def _time_order_error(t, at, previous) -> str | None:
    """The message for the first sample of ``t`` (n,) whose time is not greater than the one
    before it, or None: ``at(k)`` names sample k, ``previous(k)`` the sample before it."""
    steps = np.diff(t)
    if not (steps <= 0).any():
        return None
    k = int(np.argmax(steps <= 0)) + 1
    return (f"{at(k)}: t = {float(t[k])!r} s is not greater than t = {float(t[k - 1])!r} s on "
            f"{previous(k - 1)} (time must increase strictly)")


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
        from ..generator.runtime import numpy_module
        self.robot, self.source, self.note = robot, source, note or (lambda message: None)
        self.mode0 = int(robot.parallel.mode if mode is None else mode)
        if self.mode0 not in (1, -1):
            raise TrajectoryError(f"mode must be +1 or -1, got {mode!r}")
        self.has_dq, self.has_ddq, self.with_lines = has_dq, has_ddq, with_lines
        self.kin = numpy_module(robot, "kinematics")
        self.dyn = {robot.parallel.mode: _solver(numpy_module(robot, "dynamics"))}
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
            from ..generator.runtime import numpy_module
            self.note(f"note: the trajectory follows its assembly branch onto rows where the robot "
                      f"file's mode {mode:+d} names it (the larger/smaller Z_p labels swap there); "
                      "deriving that label's dynamics in memory, a few seconds")
            self.dyn[mode] = _solver(numpy_module(_flipped(self.robot), "dynamics"))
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
                "E_consumed": E_joint.sum(axis=1), "mode": modes}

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


# --- CSV text ---------------------------------------------------------------------------------

def format_rows(table) -> str:
    """CSV text of the finite (m, k) float array ``table``, one line per row, each value the
    shortest decimal text that reads back to the same double."""
    return format_rows_bytes(table).decode("ascii")


def format_rows_bytes(table) -> bytes:
    """:func:`format_rows` as ASCII bytes (the fast path of the command)."""
    table = np.ascontiguousarray(table, dtype=np.float64)
    if table.shape[0] == 0:
        return b""
    if _orjson is not None:
        # b"[[a,b],[c,d]]": the comma after each row's "]" becomes a newline, brackets go
        text = np.frombuffer(_orjson.dumps(table, option=_orjson.OPT_SERIALIZE_NUMPY),
                             dtype=np.uint8).copy()
        closes = np.flatnonzero(text == 93)                 # "]": row ends, then the outer one
        text[closes[:-2] + 1] = 10
        return text.tobytes().translate(None, b"[]") + b"\n"
    return (repr(table.tolist())[2:-2].replace("], [", "\n").replace(", ", ",") + "\n").encode("ascii")


def _write_rows(stream, columns, table, progress=None) -> None:
    stream.write(",".join(columns) + "\n")
    block = CHUNK_ROWS
    for start in range(0, len(table), block):
        stream.write(format_rows(table[start:start + block]))
        if progress is not None:
            progress(min(len(table), start + block) / len(table))


def write_csv(path, t, q, dq=None, ddq=None, *, comment: str | None = None) -> None:
    """Write a trajectory CSV that ``hybrid8 id`` reads: columns t, phi1..3, theta1..5 and,
    when given, the velocity and acceleration columns (rad, rad/s, rad/s^2; full precision);
    ``comment`` (lines of text) goes first as ``#`` lines. Written atomically (a temporary file
    renamed when complete); TrajectoryError names the path when it cannot be written."""
    from ..generator.files import OutputError, atomic_write
    t = np.asarray(t, dtype=float).reshape(-1, 1)
    parts, columns = [t, np.asarray(q, dtype=float)], list(INPUT_COLUMNS)
    if dq is not None:
        parts.append(np.asarray(dq, dtype=float))
        columns += VELOCITY_COLUMNS
    if ddq is not None:
        parts.append(np.asarray(ddq, dtype=float))
        columns += ACCELERATION_COLUMNS
    table = np.hstack(parts)
    stream = io.StringIO()
    if comment:
        stream.write("".join(f"# {line}".rstrip() + "\n" for line in comment.splitlines()))
    _write_rows(stream, columns, table)
    try:
        atomic_write(path, stream.getvalue(), "trajectory file")
    except OutputError as error:
        raise TrajectoryError(str(error)) from None


def write_results(result: dict, stream, progress=None) -> None:
    """Write the output CSV of :func:`inverse_dynamics_along`'s result to a text stream;
    ``progress(fraction)`` is called after each block of rows."""
    _write_rows(stream, OUTPUT_COLUMNS, output_table(result), progress)


# --- CSV in -------------------------------------------------------------------------------------

_BLANK_LINE = re.compile(r"\n[ \t\r\f\v]*\n")


class _Reader:
    """Reads a trajectory CSV block by block: ``header()`` parses up to the header row, then
    ``blocks()`` yields (t, q, dq, ddq, lines) of up to CHUNK_ROWS rows, every value checked.
    ``fraction`` is the share of the file read so far (None for standard input)."""

    def __init__(self, stream, name: str, size: int | None = None):
        self.stream, self.name, self.size = stream, name, size
        self.line_number = 0
        self.consumed = 0
        self.last_t = None
        self.last_t_line = None
        self.rows = 0

    @property
    def fraction(self):
        if not self.size:
            return None
        return min(1.0, self.consumed / self.size)

    def _lines(self, count):
        lines = list(itertools.islice(self.stream, count))
        self.consumed += sum(map(len, lines))
        return lines

    def header(self):
        name = self.name
        while True:
            lines = self._lines(1)
            if not lines:
                raise TrajectoryError(f"{name}: no header row (expected the columns "
                                      f"{', '.join(INPUT_COLUMNS)})")
            self.line_number += 1
            text = lines[0]
            if self.line_number == 1:
                text = text.lstrip("\ufeff")
            if not text.strip() or text.lstrip().startswith("#"):
                continue
            row = next(csv.reader([text]))
            if not any(cell.strip() for cell in row):
                continue
            break
        header = [cell.strip().lstrip("\ufeff") for cell in row]
        header_line = self.line_number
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
                    f"{name}, line {header_line}: incomplete set of {label} columns: "
                    f"{', '.join(present)} given, {', '.join(absent)} missing (give all "
                    f"{len(columns)} or none; missing sets are differentiated)")
            sets[label] = bool(present)
        self.has_dq, self.has_ddq = sets["velocity"], sets["acceleration"]
        self.used = list(INPUT_COLUMNS) + (list(VELOCITY_COLUMNS) if self.has_dq else []) + (
            list(ACCELERATION_COLUMNS) if self.has_ddq else [])
        self.ignored = [c for c in header if c not in self.used]
        self.index = [where[c] for c in self.used]
        self.width = len(header)
        self.header_line = header_line

    def blocks(self):
        while True:
            raw = self._lines(CHUNK_ROWS)
            if not raw:
                break
            first = self.line_number + 1
            self.line_number += len(raw)
            joined = "".join(raw)
            if ("#" not in joined and not _BLANK_LINE.search(joined) and raw[0].strip()
                    and raw[-1].strip()):
                kept, numbers = raw, np.arange(first, first + len(raw))
            else:
                kept, numbers = [], []
                for offset, text in enumerate(raw):
                    stripped = text.strip()
                    if not stripped or stripped[0] == "#":
                        continue
                    kept.append(text)
                    numbers.append(first + offset)
            if not len(kept):
                continue
            values = self._parse_fast(kept, joined if kept is raw else None)
            if values is None:
                values, numbers = self._parse_slow(kept, numbers)
                if values is None:
                    continue
            numbers = np.asarray(numbers)
            self._check_values(values, numbers)
            self.rows += len(numbers)
            q = values[:, 1:9]
            rest = values[:, 9:]
            dq = ddq = None
            if self.has_dq:
                dq, rest = rest[:, :8], rest[:, 8:]
            if self.has_ddq:
                ddq = rest[:, :8]
            yield values[:, 0], q, dq, ddq, numbers
        if self.rows == 0:
            raise TrajectoryError(f"{self.name}: no data rows after the header (line {self.header_line})")

    def _parse_fast(self, kept, joined=None):
        """The block by numpy's C parser, or None when any line needs the careful parser
        (quotes, a different field count, a value numpy does not read)."""
        commas = self.width - 1
        if joined is not None:
            if '"' in joined or joined.count(",") != commas * len(kept):
                return None
        elif any(text.count(",") != commas or '"' in text for text in kept):
            return None
        try:
            with np.errstate(all="ignore"):
                values = np.loadtxt(kept, delimiter=",", dtype=np.float64, usecols=self.index,
                                    ndmin=2, comments=None, encoding=None)
        except (ValueError, TypeError):
            return None
        if values.shape != (len(kept), len(self.index)):
            return None
        return values

    def _parse_slow(self, kept, numbers):
        """The csv module and float() per cell: exact error messages (line and column)."""
        rows, lines = [], []
        for text, number in zip(kept, numbers):
            row = next(csv.reader([text]))
            if not row or not any(cell.strip() for cell in row):
                continue
            if len(row) != self.width:
                raise TrajectoryError(f"{self.name}, line {number}: {len(row)} field(s), but the "
                                      f"header (line {self.header_line}) has {self.width} column(s)")
            cells = []
            for k in self.index:
                cell = row[k]
                try:
                    x = float(cell)
                except ValueError:
                    raise TrajectoryError(f"{self.name}, line {number}, column {self.used[len(cells)]}: "
                                          f"{cell.strip()!r} is not a number") from None
                cells.append(x)
            rows.append(cells)
            lines.append(number)
        if not rows:
            return None, None
        return np.array(rows, dtype=np.float64), lines

    def _check_values(self, values, numbers):
        finite = np.isfinite(values)
        if not finite.all():
            r, k = np.argwhere(~finite)[0]
            raise TrajectoryError(f"{self.name}, line {numbers[r]}, column {self.used[k]}: "
                                  f"{values[r, k]!r} is not a finite number")
        t = values[:, 0]
        if self.last_t is not None:
            t = np.concatenate([[self.last_t], t])
            lines = np.concatenate([[self.last_t_line], numbers])
        else:
            lines = numbers
        error = _time_order_error(t, lambda k: f"{self.name}, line {lines[k]}, column t",
                                  lambda k: f"line {lines[k]}")
        if error:
            raise TrajectoryError(error)
        self.last_t, self.last_t_line = float(values[-1, 0]), int(numbers[-1])


def _open_trajectory(path, stdin=None):
    """(text stream, display name, size in characters or None, needs closing)."""
    name = "<stdin>" if str(path) == "-" else str(path)
    if str(path) == "-":
        return (stdin if stdin is not None else sys.stdin), name, None, False
    if str(path) == "":
        raise TrajectoryError("the trajectory path is empty")
    try:
        if os.path.isdir(path):
            raise TrajectoryError(f"cannot read {name}: is a directory")
        stream = open(path, newline="", encoding="utf-8-sig")
        size = os.fstat(stream.fileno()).st_size
    except OSError as error:
        raise TrajectoryError(f"cannot read {name}: {error.strerror or error}") from None
    return stream, name, size, True


def _guard_read(name, reader, action):
    try:
        return action()
    except OSError as error:
        raise TrajectoryError(f"cannot read {name}: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise TrajectoryError(f"{name}: not UTF-8 text (after line {reader.line_number}: "
                              f"{error.reason})") from None
    except csv.Error as error:
        raise TrajectoryError(f"{name}: not a readable CSV file ({error})") from None


def read_csv(path, *, stdin=None) -> Trajectory:
    """Read a whole trajectory CSV (format: the module docstring); ``-`` is standard input.
    Raises :class:`TrajectoryError` naming the file, line and column of the first problem."""
    stream, name, size, close = _open_trajectory(path, stdin)
    try:
        reader = _Reader(stream, name, size)
        _guard_read(name, reader, reader.header)
        blocks = _guard_read(name, reader, lambda: list(reader.blocks()))
    finally:
        if close:
            stream.close()
    t, q, dq, ddq, lines = (np.concatenate([b[i] for b in blocks]) if blocks[0][i] is not None
                            else None for i in range(5))
    if (dq is None or ddq is None) and len(t) < MIN_ROWS_TO_DIFFERENTIATE:
        raise TrajectoryError(f"{name}, line {lines[-1]}: only {len(t)} data row(s); at least "
                              f"{MIN_ROWS_TO_DIFFERENTIATE} are needed to differentiate the rates "
                              "(or give the dphi*/dtheta* and ddphi*/ddtheta* columns)")
    return Trajectory(t=t, q=q, dq=dq, ddq=ddq, lines=lines, source=name, ignored=reader.ignored)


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

def _render_plot(result: dict, title: str | None = None) -> bytes:
    """PNG bytes of the torques, powers and energies (``result`` as inverse_dynamics_along's,
    or the reduced dict the command keeps: t, tau, power_parallel, power_arm, P_total, E_total,
    E_consumed, consumed_parallel, consumed_arm)."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise TrajectoryError("--plot needs matplotlib (pip install matplotlib)") from None
    t, tau = result["t"], result["tau"]
    if "power" in result:
        power_parallel = result["power"][:, :3].sum(axis=1)
        power_arm = result["power"][:, 3:].sum(axis=1)
        consumed_parallel = result["E_consumed_joint"][:, :3].sum(axis=1)
        consumed_arm = result["E_consumed_joint"][:, 3:].sum(axis=1)
    else:
        power_parallel, power_arm = result["power_parallel"], result["power_arm"]
        consumed_parallel, consumed_arm = result["consumed_parallel"], result["consumed_arm"]
    fig, axes = plt.subplots(4, 1, figsize=(10, 12), sharex=True, constrained_layout=True)
    try:
        colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for j, name in enumerate(("$Q_1$", "$Q_2$", "$Q_3$")):
            axes[0].plot(t, tau[:, j], color=colors[j], label=name)
        axes[0].set_ylabel("parallel actuator\ntorque (N m)")
        for j, name in enumerate((r"$\tau_1$", r"$\tau_2$", r"$\tau_3$", r"$\tau_4$", r"$\tau_5$")):
            axes[1].plot(t, tau[:, 3 + j], color=colors[(3 + j) % len(colors)], label=name)
        axes[1].set_ylabel("arm joint\ntorque (N m)")
        axes[2].plot(t, power_parallel, label="parallel, $\\Sigma\\, Q_i\\,\\dot\\phi_i$")
        axes[2].plot(t, power_arm, label="arm, $\\Sigma\\, \\tau_i\\,\\dot\\theta_i$")
        axes[2].plot(t, result["P_total"], color="k", lw=1.2, label="total, $P_{total}$")
        axes[2].axhline(0.0, color="0.6", lw=0.6)
        axes[2].set_ylabel("actuator power (W)")
        axes[3].plot(t, result["E_total"], color="k", lw=1.2, label="$E_{total}$ (net, signed)")
        axes[3].plot(t, result["E_consumed"], color="C3", lw=1.2, label="$E_{consumed}$ (total)")
        axes[3].plot(t, consumed_parallel, color="C0", ls="--", label="consumed, parallel")
        axes[3].plot(t, consumed_arm, color="C1", ls="--", label="consumed, arm")
        axes[3].axhline(0.0, color="0.6", lw=0.6)
        axes[3].set_ylabel("cumulative energy (J)")
        axes[3].set_xlabel("time t (s)")
        for ax in axes:
            ax.grid(True, lw=0.4, alpha=0.6)
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9, frameon=False)
        axes[-1].set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)
        if title:
            fig.suptitle(title)
        buffer = io.BytesIO()
        fig.savefig(buffer, dpi=110, format="png")
        return buffer.getvalue()
    finally:
        plt.close(fig)


def plot_results(result: dict, path, title: str | None = None) -> None:
    """Write a PNG of the torques, powers and energies of :func:`inverse_dynamics_along`
    (rendered completely first, then written atomically)."""
    from ..generator.files import OutputError, atomic_write
    data = _render_plot(result, title)
    try:
        atomic_write(path, data, "--plot")
    except OutputError as error:
        raise TrajectoryError(str(error)) from None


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


class _Limits:
    """Counts rows outside the joint limits; warns once, at the first."""

    def __init__(self, robot, note):
        self.robot, self.note = robot, note
        self.limits = np.radians(np.array(robot.joint_limits_deg))
        self.count = 0
        self.warned = False

    def __call__(self, q, lines):
        outside = (q < self.limits[:, 0] - 1e-12) | (q > self.limits[:, 1] + 1e-12)
        if not outside.any():
            return
        rows = np.flatnonzero(outside.any(axis=1))
        self.count += rows.size
        if self.warned:
            return
        self.warned = True
        k = rows[0]
        j = int(np.flatnonzero(outside[k])[0])
        lo, hi = self.robot.joint_limits_deg[j]
        text = (f"warning: rows outside the joint limits of robot '{self.robot.name}' "
                f"(first: line {lines[k]}, {JOINTS[j]} = {math.degrees(q[k, j]):.6g} deg, "
                f"limits [{lo:g}, {hi:g}] deg); torques are computed anyway")
        if np.abs(q).max() > 2.0 * math.pi + 1e-9:
            text += "; angles are read in radians: are these degrees?"
        self.note(text)


def _describe(error: OSError) -> str:
    from ..generator.files import describe
    return "file too large" if error.errno == errno.EFBIG else describe(error)


def _temporary_beside(path, what):
    """A temporary file in the destination's folder (after checking the destination):
    (file object, temporary path, destination)."""
    from ..generator.files import OutputError, check_destination, describe
    try:
        destination = check_destination(path, what)
    except OutputError as error:
        raise TrajectoryError(str(error)) from None
    if destination.exists() and not destination.is_file():
        raise TrajectoryError(f"{what} {destination}: not a regular file (a device, pipe or "
                              "socket is not replaced; give a file path)")
    folder = destination.parent if str(destination.parent) else Path(".")
    try:
        descriptor, temporary = tempfile.mkstemp(prefix=f".{destination.name}.", suffix=".part",
                                                 dir=folder)
    except OSError as error:
        raise TrajectoryError(f"{what} {destination}: cannot write it ({describe(error)})") from None
    return os.fdopen(descriptor, "wb"), temporary, destination


def _keep_freed_memory() -> None:
    """Ask glibc's malloc to reuse freed blocks of up to 32 MB instead of returning them to the
    system: the stream allocates the same few-MB buffers block after block, and without this
    each one costs fresh page faults (measured: 886 000 minor faults and 1.7 s of system time
    per 1e6 rows, against 30 000 and 0.4 s). The command's process only; a no-op elsewhere."""
    try:
        import ctypes
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return
    M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
    mallopt(M_MMAP_THRESHOLD, 32 << 20)
    mallopt(M_TRIM_THRESHOLD, 64 << 20)


def command_id(robot, args, stdout=None) -> int:
    """``hybrid8 id``: stream ``args.trajectory`` through the dynamics; write the torque CSV to
    ``args.output`` (or ``stdout``), the PNG to ``args.plot`` when given, all or nothing; notes,
    progress and the summary on stderr. Returns 0; raises :class:`TrajectoryError` for bad
    input and unwritable outputs (the CLI exits 2)."""
    from ..generator.files import describe
    err = sys.stderr
    stdout = stdout if stdout is not None else sys.stdout
    quiet = bool(getattr(args, "quiet", False))
    output = getattr(args, "output", None)
    plot = getattr(args, "plot", None)
    mode = getattr(args, "mode", None)
    if output is not None and str(output) == "":
        raise TrajectoryError("-o: the path is empty")
    if plot is not None and str(plot) == "":
        raise TrajectoryError("--plot: the path is empty")
    if output and plot and os.path.abspath(output) == os.path.abspath(plot):
        raise TrajectoryError(f"-o and --plot name the same file {output}")
    if output and str(args.trajectory) != "-" and os.path.exists(output) and \
            os.path.exists(args.trajectory) and os.path.samefile(output, args.trajectory):
        raise TrajectoryError(f"-o {output} is the trajectory file itself; choose another output")

    held = []          # notes wait until the first block went through: an error comes alone

    def note(message):
        if held is not None:
            held.append(message)
        else:
            print(message, file=err)

    def release():
        nonlocal held
        if held:
            err.write("".join(m + "\n" for m in held))
        held = None

    stream, name, size, close = _open_trajectory(args.trajectory)
    _keep_freed_memory()
    temporaries = []
    sink = None
    try:
        reader = _Reader(stream, name, size)
        _guard_read(name, reader, reader.header)
        if reader.ignored:
            note(f"note: {name}: ignoring column(s) {', '.join(reader.ignored)} "
                 "(not used by hybrid8 id)")
        if not reader.has_dq and not reader.has_ddq:
            note(f"note: {name} has no rate columns: velocities differentiated from the positions "
                 "(numpy.gradient, edge_order=2), accelerations by 4-point second differences; "
                 "both second-order accurate in the time step")
        elif not reader.has_dq:
            note(f"note: {name} has accelerations but no velocities: velocities differentiated "
                 "from the positions (numpy.gradient, edge_order=2, second-order accurate)")
        elif not reader.has_ddq:
            note(f"note: {name} has velocities but no accelerations: accelerations differentiated "
                 "from the velocities (numpy.gradient, edge_order=2, second-order accurate)")
        if output:
            sink, temporary, destination = _temporary_beside(output, "-o")
            temporaries.append((temporary, destination))
        else:
            sink = tempfile.SpooledTemporaryFile(max_size=32 << 20, mode="w+b")
        plot_temporary = None
        if plot:
            handle, plot_temporary, plot_destination = _temporary_beside(plot, "--plot")
            handle.close()
            temporaries.append((plot_temporary, plot_destination))
        engine = _Engine(robot, mode=mode, has_dq=reader.has_dq, has_ddq=reader.has_ddq,
                         source=name, note=note)
        limits = _Limits(robot, lambda message: print(message, file=err))   # not held
        bar = _Progress(err, False)
        tty = hasattr(err, "isatty") and err.isatty()
        kept = [] if plot else None
        summary = {"rows": 0, "t0": None, "t1": None, "peak": np.zeros(8)}

        def consume(out):
            if out is None:
                return
            table = np.column_stack([out["t"], out["tau"], out["power"], out["P_total"],
                                     out["E_total"], out["E_consumed"]])
            sink.write(format_rows_bytes(table))
            summary["rows"] += len(out["t"])
            summary["t0"] = out["t"][0] if summary["t0"] is None else summary["t0"]
            summary["t1"] = out["t"][-1]
            summary["peak"] = np.maximum(summary["peak"], np.abs(out["tau"]).max(axis=0))
            if kept is not None:
                kept.append({"t": out["t"], "tau": out["tau"],
                             "power_parallel": out["power"][:, :3].sum(axis=1),
                             "power_arm": out["power"][:, 3:].sum(axis=1),
                             "P_total": out["P_total"], "E_total": out["E_total"],
                             "E_consumed": out["E_consumed"],
                             "consumed_parallel": out["E_consumed_joint"][:, :3].sum(axis=1),
                             "consumed_arm": out["E_consumed_joint"][:, 3:].sum(axis=1)})

        try:
            sink.write((",".join(OUTPUT_COLUMNS) + "\n").encode("ascii"))
            blocks = reader.blocks()
            while True:
                block = _guard_read(name, reader, lambda: next(blocks, None))
                if block is None:
                    break
                t, q, dq, ddq, lines = block
                limits(q, lines)
                consume(engine.feed(t, q, dq, ddq, lines))
                if held is not None and engine.emitted:
                    release()
                if not quiet and not bar.enabled and (tty or reader.rows > PROGRESS_MIN_ROWS):
                    bar.enabled = True
                fraction = reader.fraction
                bar(0.99 * fraction if fraction is not None else 0.0)
            consume(engine.finish())
            release()
            bar(1.0)
        except OSError as error:            # writing the spool or the temporary file
            where = f"-o {output}" if output else "standard output (its temporary spool)"
            raise TrajectoryError(f"{where}: cannot write it ({_describe(error)})") from None
        finally:
            bar.close()
        figure = None
        if plot:
            data = {key: np.concatenate([part[key] for part in kept]) for key in kept[0]}
            figure = _render_plot(data, title=f"hybrid8 id: {Path(name).name}, robot '{robot.name}'")
        # everything computed and rendered: now write, then rename
        try:
            if plot:
                with open(plot_temporary, "wb") as handle:
                    handle.write(figure)
                    handle.flush()
                    os.fsync(handle.fileno())
            sink.flush()
            if output:
                os.fsync(sink.fileno())
                sink.close()
                sink = None
                os.chmod(temporaries[0][0], 0o644)
            if plot:
                os.chmod(plot_temporary, 0o644)
        except OSError as error:
            raise TrajectoryError(f"cannot write the output ({_describe(error)})") from None
        for temporary, destination in temporaries:
            try:
                os.replace(temporary, destination)
            except OSError as error:
                raise TrajectoryError(f"{destination}: cannot write it ({describe(error)})") from None
        temporaries = []
        if not output:
            sink.seek(0)
            try:
                binary = getattr(stdout, "buffer", None)
                if binary is not None:
                    stdout.flush()
                    shutil.copyfileobj(sink, binary, 1 << 20)
                    binary.flush()
                else:
                    for piece in iter(lambda: sink.read(1 << 20), b""):
                        stdout.write(piece.decode("ascii"))
                stdout.flush()
            except BrokenPipeError:
                raise TrajectoryError("cannot write to standard output (the reader closed the "
                                      "pipe)") from None
            except OSError as error:
                raise TrajectoryError(f"cannot write to standard output ({describe(error)})") from None
    finally:
        if close:
            stream.close()
        if sink is not None:
            try:
                sink.close()
            except OSError:
                pass
        for temporary, _ in temporaries:
            try:
                os.unlink(temporary)
            except OSError:
                pass

    if not quiet:
        n = summary["rows"]
        t0, t1 = summary["t0"], summary["t1"]
        consumed = engine.E_joint
        print(f"hybrid8 id: {n} rows, t = {t0:.6g} .. {t1:.6g} s ({t1 - t0:.6g} s), "
              f"robot '{robot.name}'" + (f", wrote {output}" if output else "")
              + (f" and {plot}" if plot else ""), file=err)
        if limits.count:
            print(f"  {limits.count} row(s) outside the joint limits", file=err)
        print("  peak |torque| (N m): " + "  ".join(f"{c} {v:.4g}" for c, v in
                                                   zip(TORQUE_COLUMNS, summary["peak"])), file=err)
        print(f"  consumed energy (J; positive actuator power only, absorbed energy not recovered): "
              f"parallel {consumed[:3].sum():.6g}, arm {consumed[3:].sum():.6g}, "
              f"total {consumed.sum():.6g}; net E_total {engine.E_total:.6g}", file=err)
    return 0
