"""``hybrid8 plan``: a welding seam (tool point + tool axis in time) turned into a joint
trajectory of all 8 joints that ``hybrid8 id`` reads.

``hybrid8 plan SEAM.csv [-o JOINTS.csv] [--robot FILE] [--strategy parked|moving]
[--report REPORT.json] [--plot FIG.png]``

SEAM.csv: columns ``t`` (s, strictly increasing), ``x y z`` (tool point, ground frame, m),
``ux uy uz`` (tool axis, ground frame; normalised here); ``#`` lines are comments, other columns
are ignored. The task is 5-D (point + axis): with the platform fixed the arm's five joints are
determined by it up to the 8 IK branches; the 3 extra degrees of freedom are the platform's.

Redundancy resolution (the objective; documented in docs/tasks.md)
    Feasibility first: every sample reachable, inside every joint limit, no arm measure
    (``serial_singularity``: position measure and cos(theta5)) and no parallel measure (direct
    and inverse, ``parallel_jacobian``) below :data:`SINGULAR_THRESHOLD` in absolute value, and
    the branch continuous (no joint moves more than :data:`JUMP_RAD` between samples). Among the
    feasible choices, maximise the margin score
    ``S = min(limit margin / 20 deg, |measures| / 0.2)`` (each term capped at 1, limit margin the
    smallest distance of any of the 8 joints to its limit along the seam); among the choices
    within 0.05 of the best S, minimise the RMS static arm torque (gravity only, N m) along the
    seam. ``parked`` searches one platform position p (grid of :data:`GRID_M`, then a local
    refinement to a quarter of it) and keeps the platform still (phi rates zero). ``moving``
    makes the platform follow the tool point with a constant offset, p(t) = x(t) - d: the arm
    holds the tool point fixed in its base frame and only turns the tool axis, the parallel
    robot carries every translation; the offset d is searched like p. The leg-branch
    combination of the parallel robot (consistent with the robot file's assembly mode) and the
    arm's starting branch are chosen once by the same objective; the arm is then tracked by
    continuity (the nearest of the 8 IK solutions to the previous sample, angles unwrapped).

Rates: the seam's point and axis rates by second-order differentiation of the samples
(:func:`hybrid8.app.trajectory.velocity`) unless given analytically (library use); the arm's
joint rates from the 6x5 Jacobian, [J_v; -[u]x J_w] dtheta = [dx - dp; du] (exact for the
given task rates); phi rates from the parallel Jacobian, dphi = J_p^-1 dp; accelerations by
second-order differentiation of the rates. Every output row is checked by forward kinematics
(point and axis to :data:`FK_TOLERANCE`).
"""
from __future__ import annotations

import csv
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .trajectory import ACCELERATION_COLUMNS, INPUT_COLUMNS, VELOCITY_COLUMNS, velocity

__all__ = ["PlanError", "Seam", "Plan", "read_seam", "plan", "plan_parked", "plan_moving",
           "joints_csv_text", "plot_plan", "add_parser", "SEAM_COLUMNS"]

SEAM_COLUMNS = ("t", "x", "y", "z", "ux", "uy", "uz")
JUMP_RAD = 0.2               #: largest joint change between consecutive samples, rad
SEARCH_JUMP_RAD = 0.6        #: the same on the coarse sub-sampled seam used by the search
SINGULAR_THRESHOLD = 0.02    #: |singularity measure| below this refuses the sample
FK_TOLERANCE = 1e-9          #: m and 1 (axis components)
LIMIT_SCALE_DEG = 20.0
MEASURE_SCALE = 0.2
S_TIE = 0.05
GRID_M = 0.1
SEARCH_SAMPLES = 150         #: samples per seam in the search (then every sample is checked)
SCREEN_SAMPLES = 16          #: samples per seam when screening many candidates
SCREEN_KEEP = 150            #: candidates kept after screening
REACH_FRACTION = 0.995


class PlanError(ValueError):
    """A seam that cannot be planned (the message names the sample and the reason)."""


@dataclass
class Seam:
    """A tool path: t (n,) s; point (n, 3) m and axis (n, 3) unit, ground frame; optional
    analytic rates dpoint, ddpoint (m/s, m/s^2) and daxis (1/s), all (n, 3)."""
    t: np.ndarray
    point: np.ndarray
    axis: np.ndarray
    dpoint: np.ndarray | None = None
    ddpoint: np.ndarray | None = None
    daxis: np.ndarray | None = None
    name: str = "seam"
    lines: np.ndarray | None = None

    def where(self, k: int) -> str:
        line = f", line {int(self.lines[k])}" if self.lines is not None else ""
        return f"{self.name}: sample {k} (t = {self.t[k]:.6g} s{line})"


@dataclass
class Plan:
    """A planned joint trajectory: t (n,), q, dq, ddq (n, 8) rad, rad/s, rad/s^2 (phi1..3,
    theta1..5); platform (n, 3) m; the report (JSON-ready dict)."""
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    platform: np.ndarray
    report: dict = field(default_factory=dict)


# --- seam input -------------------------------------------------------------------------------

def read_seam(path) -> Seam:
    """Read SEAM.csv (module docstring); PlanError names the file, line and column."""
    name = str(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as stream:
            rows = [(i, r) for i, r in enumerate(csv.reader(stream), 1)
                    if r and "".join(r).strip() and not r[0].lstrip().startswith("#")]
    except OSError as error:
        raise PlanError(f"cannot read {name}: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise PlanError(f"{name}: not UTF-8 text ({error.reason})") from None
    if not rows:
        raise PlanError(f"{name}: no header row")
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    missing = [c for c in SEAM_COLUMNS if c not in header]
    if missing:
        raise PlanError(f"{name}, line {header_line}: missing column(s) {', '.join(missing)} "
                        f"(need {', '.join(SEAM_COLUMNS)})")
    index = [header.index(c) for c in SEAM_COLUMNS]
    data, lines = [], []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise PlanError(f"{name}, line {line}: {len(row)} fields, the header has {len(header)}")
        values = []
        for c, j in zip(SEAM_COLUMNS, index):
            try:
                v = float(row[j])
            except ValueError:
                raise PlanError(f"{name}, line {line}, column {c}: {row[j]!r} is not a number") from None
            if not math.isfinite(v):
                raise PlanError(f"{name}, line {line}, column {c}: {row[j]!r} is not finite")
            values.append(v)
        data.append(values)
        lines.append(line)
    if len(data) < 5:
        raise PlanError(f"{name}: {len(data)} data row(s); at least 5 are needed to differentiate")
    data, lines = np.array(data), np.array(lines)
    steps = np.diff(data[:, 0])
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise PlanError(f"{name}, line {lines[k]}: t does not increase strictly")
    norm = np.linalg.norm(data[:, 4:7], axis=1)
    if (norm < 1e-9).any():
        k = int(np.argmax(norm < 1e-9))
        raise PlanError(f"{name}, line {lines[k]}: the tool axis (ux, uy, uz) is zero")
    return Seam(t=data[:, 0], point=data[:, 1:4], axis=data[:, 4:7] / norm[:, None],
                name=Path(name).name, lines=lines)


def _rates(seam: Seam):
    """(dpoint, ddpoint, daxis) (n, 3): given, or differentiated to second order."""
    dx = seam.dpoint if seam.dpoint is not None else velocity(seam.t, seam.point)
    ddx = seam.ddpoint if seam.ddpoint is not None else velocity(seam.t, dx)
    du = seam.daxis if seam.daxis is not None else velocity(seam.t, seam.axis)
    du = du - np.sum(du * seam.axis, axis=1, keepdims=True) * seam.axis   # tangent to the sphere
    return dx, ddx, du


# --- evaluation of candidates -----------------------------------------------------------------

def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _score(margin_deg, measures):
    return np.minimum(np.minimum(margin_deg / LIMIT_SCALE_DEG, 1.0),
                      np.minimum(np.abs(measures) / MEASURE_SCALE, 1.0).min(axis=-1))


def _legs(robot, kin, P):
    """Leg-branch combinations along platform paths P (C, m, 3). Returns phi (C, m, 8, 3),
    feasible (C, 8), score (C, 8), first failing sample and reason (C, 8)."""
    C, m = P.shape[:2]
    mode = robot.parallel.mode
    phi, status = kin.parallel_ik(P)
    lim = np.radians(np.array(robot.parallel.phi_limits))
    pf, st_fk = kin.parallel_fk(np.nan_to_num(phi), mode)
    _, measures, st_j = kin.parallel_jacobian(np.nan_to_num(phi), mode)
    ok_ik = (status == 0)[..., None] & np.isfinite(phi).all(-1)
    mode_ok = (st_fk == 0) & (np.abs(pf - P[:, :, None]).max(-1) < 1e-7)
    margin = np.degrees(np.minimum(phi - lim[:, 0], lim[:, 1] - phi)).min(-1)
    bad = np.stack([~ok_ik, ~mode_ok, margin < 0,
                    (st_j != 0) | (np.abs(np.nan_to_num(measures)) < SINGULAR_THRESHOLD).any(-1)])
    bad_any = bad.any(0)                                             # (C, m, 8)
    first = np.where(bad_any.any(1), bad_any.argmax(1), m)           # (C, 8)
    reason = np.take_along_axis(bad.argmax(0), np.minimum(first, m - 1)[:, None], 1)[:, 0]
    score = _score(np.nan_to_num(margin, nan=-1.0).min(1), np.abs(np.nan_to_num(measures)).min(1))
    return phi, first == m, np.where(first == m, score, -1.0), first, reason


LEG_REASONS = ("the platform position is outside the parallel robot's workspace",
               "no leg combination in the robot file's assembly mode",
               "an actuator angle phi is outside its limits",
               "the parallel robot is singular (|measure| < %g)" % SINGULAR_THRESHOLD)
ARM_REASONS = ("the tool target is unreachable by the arm",
               "the arm's IK branch jumps (no IK solution near the previous sample's)",
               "an arm joint angle is outside its limits",
               "the arm is singular (|measure| < %g)" % SINGULAR_THRESHOLD)


def _arm(robot, kin, rel, axis, jump):
    """Track the 8 arm branches along rel (C, m, 3) (tool point in the arm-base frame) and
    axis (m, 3). Returns theta (C, 8, m, 5), first failing sample (C, 8), reason (C, 8),
    limit margin (C, 8) deg, measures (C, 8, 2)."""
    C, m = rel.shape[:2]
    sols, status = kin.serial_ik5(rel, np.broadcast_to(axis, rel.shape))   # (C, m, 8, 5)
    theta = np.empty((C, 8, m, 5))
    cur = np.nan_to_num(sols[:, 0].copy(), nan=0.0)
    theta[:, :, 0] = cur
    first = np.full((C, 8), m)
    reason = np.zeros((C, 8), dtype=int)
    unreach = status != 0
    fr = np.where(unreach.any(1), unreach.argmax(1), m)
    first[:] = fr[:, None]
    for i in range(1, m):
        d = _wrap(sols[:, i, None, :, :] - cur[:, :, None, :])           # (C, 8 tracks, 8 sols, 5)
        dist = np.nan_to_num(np.abs(d).max(-1), nan=np.inf)
        j = dist.argmin(-1)
        step = np.take_along_axis(d, j[..., None, None], 2)[:, :, 0]
        jumped = (np.take_along_axis(dist, j[..., None], 2)[..., 0] > jump) & (first > i)
        first[jumped], reason[jumped] = i, 1
        cur = cur + np.nan_to_num(step)
        theta[:, :, i] = cur
    lim = np.radians(np.array([link.limits for link in robot.serial.links]))
    # shift each joint's whole path by -2pi, 0 or 2pi to fit its limits best
    shifts = np.array([-2 * np.pi, 0.0, 2 * np.pi])
    lo = theta.min(2)[..., None] + shifts            # (C, 8, 5, 3)
    hi = theta.max(2)[..., None] + shifts
    fit = np.minimum(lo - lim[:, 0, None], lim[:, 1, None] - hi)
    theta = theta + shifts[fit.argmax(-1)][:, :, None, :]
    inside = (theta >= lim[:, 0] - 1e-12) & (theta <= lim[:, 1] + 1e-12)
    out = ~inside.all(-1)
    fo = np.where(out.any(2), out.argmax(2), m)
    upd = fo < first
    first[upd], reason[upd] = fo[upd], 2
    measures = kin.serial_singularity(theta)                           # (C, 8, m, 2)
    sing = (np.abs(measures) < SINGULAR_THRESHOLD).any(-1)
    fs = np.where(sing.any(2), sing.argmax(2), m)
    upd = fs < first
    first[upd], reason[upd] = fs[upd], 3
    margin = np.degrees(np.minimum(theta - lim[:, 0], lim[:, 1] - theta)).min(axis=(2, 3))
    return theta, first, reason, margin, np.abs(measures).min(2)


def _static_torque_rms(robot, dyn, theta):
    """RMS over samples and joints of the gravity torques of the arm, theta (..., m, 5)."""
    tau, _, _ = dyn.serial_rnea(theta, np.zeros(5), np.zeros(5), np.zeros(3))
    return np.sqrt(np.mean(tau ** 2, axis=(-2, -1)))


def _subsample(n, samples=SEARCH_SAMPLES):
    """Indices of about ``samples`` samples spread evenly over n, both ends included."""
    return np.unique(np.linspace(0, n - 1, min(n, samples)).round().astype(int))


def _evaluate(robot, kin, dyn, seams, platform_of, candidates, jump, full=False,
              samples=SEARCH_SAMPLES):
    """Evaluate candidates (C, 3) over seams; platform_of(seam, idx, candidates) gives the
    platform paths (C, m, 3) at the sample indices idx. Returns feasible (C,), S (C,; -1 where
    infeasible), tau_rms (C,) N m, the leg combination (C,), the arm start branch per seam
    (C, n_seams), the failure of each infeasible candidate ((seam index, sample, reason) or
    None) and the tracks per seam (idx, P, phi, theta)."""
    C = len(candidates)
    S = np.full(C, np.inf)
    sq = np.zeros(C)
    count = 0
    branches = np.zeros((C, len(seams)), dtype=int)
    feasible = np.ones(C, dtype=bool)
    failure = [None] * C            # (seam index, sample, reason)
    tracks = []
    leg_choice = np.zeros(C, dtype=int)
    for s_i, seam in enumerate(seams):
        idx = np.arange(len(seam.t)) if full else _subsample(len(seam.t), samples)
        P = platform_of(seam, idx, candidates)                      # (C, m, 3)
        if P.shape[1] > 1 and np.array_equal(P, np.broadcast_to(P[:, :1], P.shape)):
            phi, leg_ok, leg_score, leg_first, leg_reason = _legs(robot, kin, P[:, :1])
            phi = np.broadcast_to(phi, (C, P.shape[1]) + phi.shape[2:])   # parked: one position
        else:
            phi, leg_ok, leg_score, leg_first, leg_reason = _legs(robot, kin, P)
        rel = seam.point[idx] - P - np.array([0.0, 0.0, robot.serial.L0])
        theta, first, reason, margin, measures = _arm(robot, kin, rel, seam.axis[idx], jump)
        arm_ok = first == len(idx)
        arm_score = np.where(arm_ok, _score(margin, measures), -1.0)
        tau = np.full((C, 8), np.inf)
        if arm_ok.any():
            c8 = np.argwhere(arm_ok)
            tau[arm_ok] = _static_torque_rms(robot, dyn, theta[c8[:, 0], c8[:, 1]])
        best_arm = np.where(arm_score >= arm_score.max(1, keepdims=True) - S_TIE, tau, np.inf).argmin(1)
        branches[:, s_i] = best_arm
        if s_i == 0:                 # one leg combination for all seams (parked: one position)
            leg_choice = np.where(leg_ok.any(1), leg_score.argmax(1), leg_first.argmax(1))
        lc = leg_choice
        legs_fine = leg_ok[np.arange(C), lc]
        arm_fine = arm_ok.any(1)
        S = np.minimum(S, np.minimum(leg_score[np.arange(C), lc], arm_score.max(1)))
        sq += tau[np.arange(C), best_arm] ** 2 * len(idx)
        count += len(idx)
        for c in np.flatnonzero(feasible & ~(legs_fine & arm_fine)):
            if not legs_fine[c]:
                k = int(leg_first[c, lc[c]])
                text = LEG_REASONS[int(leg_reason[c, lc[c]])]
            else:
                best = int(first[c].argmax())
                k, text = int(first[c, best]), ARM_REASONS[int(reason[c, best])]
            failure[c] = (s_i, int(idx[min(k, len(idx) - 1)]), text)
        feasible &= legs_fine & arm_fine
        tracks.append((idx, P, phi, theta))
    tau_rms = np.sqrt(sq / max(count, 1))
    return feasible, np.where(feasible, S, -1.0), tau_rms, leg_choice, branches, failure, tracks


def _choose(feasible, S, tau):
    if not feasible.any():
        return None
    near = feasible & (S >= S[feasible].max() - S_TIE)
    return int(np.where(near, tau, np.inf).argmin())


def _grid(lo, hi, step):
    axes = [np.arange(a, b + 1e-12, step) for a, b in zip(lo, hi)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def _search(robot, kin, dyn, seams, platform_of, candidates, step):
    """Screening of many candidates on :data:`SCREEN_SAMPLES` samples (no jump check), the
    best :data:`SCREEN_KEEP` evaluated on :data:`SEARCH_SAMPLES`, then a local refinement
    around the best. Returns the candidates, their results and the chosen index (or None)."""
    if len(candidates) > SCREEN_KEEP:
        res = _evaluate(robot, kin, dyn, seams, platform_of, candidates, np.inf,
                        samples=SCREEN_SAMPLES)
        if not res[0].any():
            return candidates, res, None
        candidates = candidates[_ranked(res)[:SCREEN_KEEP]]
    res = _evaluate(robot, kin, dyn, seams, platform_of, candidates, SEARCH_JUMP_RAD)
    best = _choose(res[0], res[1], res[2])
    if best is None:
        return candidates, res, None
    fine = candidates[best] + _grid([-step / 2] * 3, [step / 2] * 3, step / 4)
    res2 = _evaluate(robot, kin, dyn, seams, platform_of, fine, SEARCH_JUMP_RAD)
    allc = np.concatenate([candidates, fine])
    merged = tuple(np.concatenate([a, b]) if isinstance(a, np.ndarray) else a + b
                   for a, b in zip(res[:6], res2[:6]))
    return allc, merged, _choose(merged[0], merged[1], merged[2])


def _refusal(seams, failure, strategy, extra=""):
    got = [f for f in failure if f is not None]
    s_i, k, text = max(got, key=lambda f: (f[0], f[1]))
    return PlanError(f"{strategy}: {seams[s_i].where(k)}: {text}, for every "
                     f"{'platform position' if strategy == 'parked' else 'platform offset'} "
                     f"searched{extra}")


def _finish(robot, kin, dyn, seams, platform_of, c, candidates, strategy):
    """Full-resolution track of candidate c; the plans of the seams, with rates and checks."""
    res = _evaluate(robot, kin, dyn, seams, platform_of, candidates[c:c + 1], JUMP_RAD, full=True)
    feasible, S, tau, legs, branches, failure, tracks = res
    if not feasible[0]:
        return None, failure[0]
    plans = []
    for s_i, seam in enumerate(seams):
        idx, P, phi, theta = tracks[s_i]
        phi = phi[0, :, legs[0]]
        theta = theta[0, branches[0, s_i]]
        P = P[0]
        plans.append(_rates_and_check(robot, kin, seam, P, phi, theta, strategy))
    for p in plans:
        p.report.update(_report(robot, kin, p, strategy, float(S[0]), float(tau[0]),
                                int(legs[0]), branches[0].tolist()))
    return plans, None


def _rates_and_check(robot, kin, seam, P, phi, theta, strategy):
    t = seam.t
    n = len(t)
    dx, ddx, du = _rates(seam)
    if strategy == "parked":
        dp, ddp = np.zeros((n, 3)), np.zeros((n, 3))
        dphi, ddphi = np.zeros((n, 3)), np.zeros((n, 3))
    else:
        dp, ddp = dx, ddx
        J, _, _ = kin.parallel_jacobian(phi, robot.parallel.mode)
        dphi = np.linalg.solve(J, dp[..., None])[..., 0]
        ddphi = velocity(t, dphi)
    J6 = kin.serial_jacobian(theta)
    u = seam.axis
    skew = np.zeros((n, 3, 3))
    skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -u[:, 2], u[:, 1], -u[:, 0]
    skew[:, 1, 0], skew[:, 2, 0], skew[:, 2, 1] = u[:, 2], -u[:, 1], u[:, 0]
    A = np.concatenate([J6[:, :3], -skew @ J6[:, 3:]], axis=1)           # (n, 6, 5)
    b = np.concatenate([dx - dp, du], axis=1)
    dtheta = (np.linalg.pinv(A) @ b[..., None])[..., 0]
    ddtheta = velocity(t, dtheta)
    q = np.concatenate([phi, theta], axis=1)
    p_fk, T, status = kin.fk(phi, theta, robot.parallel.mode)
    err = np.maximum(np.abs(T[:, :3, 3] - seam.point).max(1), np.abs(T[:, :3, 0] - u).max(1))
    err = np.maximum(err, np.abs(p_fk - P).max(1))
    if (status != 0).any() or not (err <= FK_TOLERANCE).all():
        k = int(np.argmax((status != 0) | ~(err <= FK_TOLERANCE)))
        raise PlanError(f"{seam.where(k)}: internal check failed: forward kinematics of the "
                        f"planned joints misses the seam by {err[k]:.3g} (tolerance {FK_TOLERANCE:g})")
    plan = Plan(t=t, q=q, dq=np.concatenate([dphi, dtheta], 1),
                ddq=np.concatenate([ddphi, ddtheta], 1), platform=P)
    plan.report["fk_residual_max"] = float(err.max())
    plan.report["rate_residual_max"] = float(np.abs((A @ dtheta[..., None])[..., 0] - b).max())
    return plan


def _report(robot, kin, plan, strategy, S, tau, legs, branches):
    lim = np.radians(np.array(robot.joint_limits_deg))
    margin = np.degrees(np.minimum(plan.q - lim[:, 0], lim[:, 1] - plan.q)).min(0)
    _, pm, _ = kin.parallel_jacobian(plan.q[:, :3], robot.parallel.mode)
    am = kin.serial_singularity(plan.q[:, 3:])
    names = INPUT_COLUMNS[1:]
    still = bool(np.all(plan.platform == plan.platform[0]))
    return {
        "strategy": strategy,
        "platform_m": plan.platform[0].tolist() if still else
        {"start": plan.platform[0].tolist(), "end": plan.platform[-1].tolist(),
         "min": plan.platform.min(0).tolist(), "max": plan.platform.max(0).tolist()},
        "branches": {"legs": legs, "arm_start": branches},
        "min_singularity_measures": {"parallel_direct": float(np.abs(pm[:, 0]).min()),
                                     "parallel_inverse": float(np.abs(pm[:, 1]).min()),
                                     "arm_position": float(np.abs(am[:, 0]).min()),
                                     "arm_wrist_cos_theta5": float(np.abs(am[:, 1]).min())},
        "joint_limit_margin_deg": dict(zip(names, margin.tolist())),
        "peak_joint_rate_deg_s": dict(zip(names, np.degrees(np.abs(plan.dq).max(0)).tolist())),
        "objective": {"S": S, "static_arm_torque_rms_Nm": tau,
                      "rule": "feasible first; maximise S = min(limit margin/20 deg, "
                              "|measures|/0.2) (terms capped at 1); within 0.05 of the best S "
                              "minimise the RMS static arm torque"},
    }


# --- the strategies ---------------------------------------------------------------------------

def plan_parked(robot, kin, dyn, seams, platform=None):
    """One platform position for all ``seams`` (a list of :class:`Seam`); each seam gets its
    own arm start branch (the arm moves freely between seams). ``platform`` (3,) m fixes the
    position instead of searching. Returns the list of :class:`Plan` (one per seam)."""
    def platform_of(seam, idx, cand):
        return np.repeat(cand[:, None, :], len(idx), axis=1)

    base = np.array([0.0, 0.0, robot.serial.L0])
    if platform is not None:
        cands = np.asarray(platform, dtype=float).reshape(1, 3)
        chosen = 0
    else:
        reach = REACH_FRACTION * (robot.serial.L1 + robot.serial.L2)
        wrists = np.concatenate([s.point[_subsample(len(s.t))] - robot.serial.L3 * s.axis[_subsample(len(s.t))]
                                 for s in seams])
        lo, hi = wrists.min(0) - reach - base, wrists.max(0) + reach - base
        cands = _grid(lo, hi, GRID_M)
        dist = np.linalg.norm(wrists[None] - (cands[:, None] + base), axis=2)
        ok = (dist <= reach).all(1) & (dist >= abs(robot.serial.L1 - robot.serial.L2)).all(1)
        if not ok.any():
            span = float(np.linalg.norm(wrists.max(0) - wrists.min(0)))
            raise PlanError(f"parked: no single platform position reaches the whole seam (its "
                            f"wrist points span {span:.3f} m, the arm reaches {reach:.3f} m "
                            "around its shoulder); use --strategy moving")
        cands = cands[ok]
        chosen = None
    if chosen is None:
        cands, res, chosen = _search(robot, kin, dyn, seams, platform_of, cands, GRID_M)
        if chosen is None:
            raise _refusal(seams, res[5], "parked", "; no single platform position does the "
                           "whole seam: use --strategy moving")
        order = _ranked(res)
    else:
        order = [0]
    last = None
    for c in order[:8]:
        plans, last = _finish(robot, kin, dyn, seams, platform_of, c, cands, "parked")
        if plans is not None:
            return plans
    raise _refusal(seams, [last], "parked")


def _ranked(res):
    feasible, S, tau = res[0], res[1], res[2]
    best = S[feasible].max()
    key = np.where(feasible, np.where(S >= best - S_TIE, tau, 1e6 - S), np.inf)
    return [int(i) for i in np.argsort(key) if feasible[i]]


def plan_moving(robot, kin, dyn, seam):
    """Plan ``seam`` with the platform following the tool point, p(t) = x(t) - d: the tool
    point stays at d - (0, 0, L0) in the arm's base frame; the offset d (3,) m is searched by
    the objective (module docstring). Returns the :class:`Plan`."""
    def platform_of(s, idx, cand):
        return s.point[idx][None, :, :] - cand[:, None, :]

    base = np.array([0.0, 0.0, robot.serial.L0])
    reach = REACH_FRACTION * (robot.serial.L1 + robot.serial.L2)
    idx = _subsample(len(seam.t))
    # d = x - p: the tool point relative to the platform; rel = d - base in the arm frame
    rel = _grid([-reach - robot.serial.L3] * 3, [reach + robot.serial.L3] * 3, GRID_M)
    w = rel[:, None, :] - robot.serial.L3 * seam.axis[idx][None]
    dist = np.linalg.norm(w, axis=2)
    ok = (dist <= reach).all(1) & (dist >= abs(robot.serial.L1 - robot.serial.L2)).all(1)
    cands = rel[ok] + base
    if not len(cands):
        raise PlanError(f"moving: {seam.name}: the tool axis turns too far for any fixed tool "
                        "point in the arm's frame")
    cands, res, chosen = _search(robot, kin, dyn, [seam], platform_of, cands, GRID_M)
    if chosen is None:
        raise _refusal([seam], res[5], "moving")
    last = None
    for c in _ranked(res)[:8]:
        plans, last = _finish(robot, kin, dyn, [seam], platform_of, c, cands, "moving")
        if plans is not None:
            return plans[0]
    raise _refusal([seam], [last], "moving")


def plan(robot, seam, strategy="parked", kin=None, dyn=None) -> Plan:
    """Plan one seam with ``strategy`` ("parked" or "moving"); modules default to the robot's."""
    from ..generator.runtime import numpy_module
    kin = kin or numpy_module(robot, "kinematics")
    dyn = dyn or numpy_module(robot, "dynamics")
    if strategy == "parked":
        return plan_parked(robot, kin, dyn, [seam])[0]
    if strategy == "moving":
        return plan_moving(robot, kin, dyn, seam)
    raise PlanError(f"--strategy: {strategy!r} is not parked or moving")


# --- output -----------------------------------------------------------------------------------

def joints_csv_text(t, q, dq, ddq, comment: str | None = None) -> str:
    """The CSV text ``hybrid8 id`` reads: t, q, dq, ddq (full precision, ``repr``)."""
    columns = INPUT_COLUMNS + VELOCITY_COLUMNS + ACCELERATION_COLUMNS
    table = np.column_stack([t, q, dq, ddq])
    head = "".join(f"# {line}\n" for line in comment.splitlines()) if comment else ""
    line = ",".join(["%r"] * len(columns)) + "\n"
    return head + ",".join(columns) + "\n" + "".join(line % tuple(r) for r in table.tolist())


def plot_plan(plan: Plan, path, title="") -> None:
    """PNG: joint angles, joint rates and the platform path of a plan."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = INPUT_COLUMNS[1:]
    fig, axes = plt.subplots(3, 1, figsize=(10, 10), sharex=True, constrained_layout=True)
    for j in range(8):
        axes[0].plot(plan.t, np.degrees(plan.q[:, j]), label=names[j])
        axes[1].plot(plan.t, np.degrees(plan.dq[:, j]), label=names[j])
    for j, c in enumerate("xyz"):
        axes[2].plot(plan.t, plan.platform[:, j], label=f"platform {c}")
    axes[0].set_ylabel("joint angle (deg)")
    axes[1].set_ylabel("joint rate (deg/s)")
    axes[2].set_ylabel("platform (m)")
    axes[2].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(True, lw=0.4)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1), fontsize=8, frameon=False)
    fig.suptitle(title)
    from ..generator.files import atomic_write
    import io
    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=100, format="png")
    plt.close(fig)
    atomic_write(path, buffer.getvalue(), "--plot")


# --- command line -----------------------------------------------------------------------------

def command_plan(args) -> int:
    from ..generator.files import OutputError, atomic_write
    from .cli import UsageError, _robot
    robot = _robot(args)
    try:
        seam = read_seam(args.seam)
        print(f"hybrid8 plan: {seam.name}, {len(seam.t)} samples, strategy {args.strategy}, "
              f"robot '{robot.name}': searching ...", file=sys.stderr)
        result = plan(robot, seam, args.strategy)
        text = joints_csv_text(result.t, result.q, result.dq, result.ddq,
                               comment=f"hybrid8 plan {seam.name} --strategy {args.strategy}, "
                                       f"robot '{robot.name}'; rad, rad/s, rad/s^2")
        if args.output:
            atomic_write(args.output, text, "-o")
        else:
            sys.stdout.write(text)
        if args.report:
            atomic_write(args.report, json.dumps(result.report, indent=2) + "\n", "--report")
        if args.plot:
            plot_plan(result, args.plot, f"hybrid8 plan {seam.name} ({args.strategy})")
    except (PlanError, OutputError) as error:
        raise UsageError(f"plan: {error}") from None
    r = result.report
    print(f"hybrid8 plan: {len(result.t)} rows; platform {r['platform_m']}; objective S = "
          f"{r['objective']['S']:.3f}, static arm torque RMS "
          f"{r['objective']['static_arm_torque_rms_Nm']:.3f} N m; FK residual "
          f"{r['fk_residual_max']:.1e}", file=sys.stderr)
    return 0


def add_parser(subparsers, with_robot) -> None:
    p = with_robot(subparsers.add_parser("plan", help="plan the 8 joints for a welding seam "
                                         "(tool point + axis); CSV for hybrid8 id"))
    p.add_argument("seam", metavar="SEAM.csv", help="columns t (s), x y z (m), ux uy uz (tool axis)")
    p.add_argument("-o", "--output", metavar="JOINTS.csv", help="output (default: standard output)")
    p.add_argument("--strategy", choices=("parked", "moving"), default="parked",
                   help="parked: one platform position for the whole seam; moving: the "
                        "platform follows the tool point with a constant offset")
    p.add_argument("--report", metavar="REPORT.json", help="write the plan's report as JSON")
    p.add_argument("--plot", metavar="FIG.png", help="PNG of joint angles, rates, platform")
    p.set_defaults(run=command_plan)
