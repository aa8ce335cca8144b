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
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .plan_search import GRID_M, JUMP_RAD, REACH_FRACTION, evaluate, grid, ranked, search, subsample
from .differentiate import velocity
from .trajectory_csv import INPUT_COLUMNS, joints_csv_text

__all__ = ["PlanError", "Seam", "Plan", "read_seam", "check_seam", "plan", "plan_parked",
           "plan_moving", "joints_csv_text", "SEAM_COLUMNS", "MAX_SAMPLES"]

SEAM_COLUMNS = ("t", "x", "y", "z", "ux", "uy", "uz")
FK_TOLERANCE = 1e-9          #: m and 1 (axis components)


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

#: the bounds of a seam's values: |coordinate| (m), the time step (s) and the samples
MAX_COORDINATE_M = 100.0
MIN_TIME_STEP_S = 1e-6
MAX_SAMPLES = 200_000
"""The most samples a seam may have (``plan --max-samples`` raises it): the full-resolution
check holds about 2 kB per sample and candidate."""


def check_seam(t, point, axis, name="seam", lines=None, max_samples=MAX_SAMPLES) -> Seam:
    """A :class:`Seam` from arrays t (n,) s, point (n, 3) m, axis (n, 3) (normalised here),
    after checking them (PlanError naming the sample or line): finite, at least 5 samples, at
    most ``max_samples``, t strictly increasing by at least :data:`MIN_TIME_STEP_S`, every
    coordinate within :data:`MAX_COORDINATE_M` (a hint when the seam looks like millimetres),
    no zero axis."""
    t, point, axis = (np.asarray(a, dtype=float) for a in (t, point, axis))
    where = (lambda k: f"{name}, line {int(lines[k])}") if lines is not None else \
        (lambda k: f"{name}: sample {k}")
    n = len(t)
    if n < 5:
        raise PlanError(f"{name}: {n} data row(s); at least 5 are needed to differentiate")
    if n > max_samples:
        raise PlanError(f"{name}: {n} samples, more than the limit {max_samples} (about 2 kB "
                        "each in the search; raise it with --max-samples)")
    for label, values in (("t", t[:, None]), ("point", point), ("axis", axis)):
        bad = ~np.isfinite(values)
        if bad.any():
            raise PlanError(f"{where(int(np.argwhere(bad)[0][0]))}: {label} is not finite")
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise PlanError(f"{where(k)}: t does not increase strictly")
    if (steps < MIN_TIME_STEP_S).any():
        k = int(np.argmax(steps < MIN_TIME_STEP_S)) + 1
        raise PlanError(f"{where(k)}: time step {steps[k - 1]:.3g} s is below {MIN_TIME_STEP_S:g} s "
                        "(t is in seconds: milliseconds divided by 1000?)")
    far = np.abs(point).max(axis=1)
    if (far > MAX_COORDINATE_M).any():
        k = int(np.argmax(far > MAX_COORDINATE_M))
        raise PlanError(f"{where(k)}: a coordinate of the tool point is {far[k]:.6g} m (limit "
                        f"{MAX_COORDINATE_M:g} m): x, y, z are read in metres; is the seam in "
                        "millimetres?")
    scale = np.abs(axis).max(axis=1)              # relative: any scale of the axis is valid
    if (scale == 0).any():
        k = int(np.argmax(scale == 0))
        raise PlanError(f"{where(k)}: the tool axis (ux, uy, uz) is zero")
    unit = axis / scale[:, None]
    unit = unit / np.linalg.norm(unit, axis=1, keepdims=True)
    return Seam(t=t, point=point, axis=unit, name=name, lines=lines)


def read_seam(path, max_samples=MAX_SAMPLES) -> Seam:
    """Read SEAM.csv (module docstring); PlanError names the file, line and column. Unknown
    columns are ignored, a duplicated column is refused; values are checked by
    :func:`check_seam`."""
    name = str(path)
    if name == "":
        raise PlanError("seam: the path is empty")
    if "\0" in name:
        raise PlanError("seam: the path contains a NUL character")
    if os.path.isdir(name):
        raise PlanError(f"cannot read {name}: is a directory")
    try:
        with open(path, newline="", encoding="utf-8-sig") as stream:
            rows = [(i, r) for i, r in enumerate(csv.reader(stream), 1)
                    if r and "".join(r).strip() and not r[0].lstrip().startswith("#")]
    except OSError as error:
        raise PlanError(f"cannot read {name}: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise PlanError(f"{name}: not UTF-8 text ({error.reason})") from None
    except csv.Error as error:
        raise PlanError(f"{name}: not a readable CSV file ({error})") from None
    if not rows:
        raise PlanError(f"{name}: no header row")
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    seen = {}
    for k, column in enumerate(header):
        if column in seen:
            raise PlanError(f"{name}, line {header_line}: column {column!r} appears twice "
                            f"(columns {seen[column] + 1} and {k + 1})")
        seen[column] = k
    missing = [c for c in SEAM_COLUMNS if c not in header]
    if missing:
        raise PlanError(f"{name}, line {header_line}: missing column(s) {', '.join(missing)} "
                        f"(need {', '.join(SEAM_COLUMNS)})")
    if len(rows) - 1 > max_samples:
        raise PlanError(f"{name}: {len(rows) - 1} samples, more than the limit {max_samples} "
                        "(about 2 kB each in the search; raise it with --max-samples)")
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
                raise PlanError(f"{name}, line {line}, column {c}: {row[j][:40]!r} is not a number") from None
            if not math.isfinite(v):
                raise PlanError(f"{name}, line {line}, column {c}: {row[j]!r} is not finite")
            values.append(v)
        data.append(values)
        lines.append(line)
    if len(data) < 5:
        raise PlanError(f"{name}: {len(data)} data row(s); at least 5 are needed to differentiate")
    data, lines = np.array(data), np.array(lines)
    return check_seam(data[:, 0], data[:, 1:4], data[:, 4:7], name=Path(name).name, lines=lines,
                      max_samples=max_samples)


def _rates(seam: Seam):
    """(dpoint, ddpoint, daxis) (n, 3): given, or differentiated to second order."""
    dx = seam.dpoint if seam.dpoint is not None else velocity(seam.t, seam.point)
    ddx = seam.ddpoint if seam.ddpoint is not None else velocity(seam.t, dx)
    du = seam.daxis if seam.daxis is not None else velocity(seam.t, seam.axis)
    du = du - np.sum(du * seam.axis, axis=1, keepdims=True) * seam.axis   # tangent to the sphere
    return dx, ddx, du


def _refusal(seams, failure, strategy, extra="", recheck=None):
    """The PlanError for the candidate that got furthest (seam, then sample). ``recheck``:
    (robot, kin, dyn, platform_of, candidates) to track that candidate at every sample, so
    that the sample named is its first failing one, not the first of the sub-sampled search."""
    got = sorted(((f, c) for c, f in enumerate(failure) if f is not None),
                 key=lambda fc: (fc[0][0], fc[0][1]), reverse=True)
    s_i, k, text = got[0][0]
    if recheck is not None:          # the 8 furthest candidates, every sample
        robot, kin, dyn, platform_of, candidates = recheck
        top = np.array([c for _, c in got[:8]])
        full = [f for f in evaluate(robot, kin, dyn, seams, platform_of, candidates[top],
                                    JUMP_RAD, full=True)[5] if f is not None]
        if full:
            s_i, k, text = max(full, key=lambda f: (f[0], f[1]))
    thing = "platform position" if strategy == "parked" else "platform offset"
    return PlanError(f"{strategy}: no {thing} searched does the whole seam; the best fails at "
                     f"{seams[s_i].where(k)}: {text}{extra}")


def _finish(robot, kin, dyn, seams, platform_of, c, candidates, strategy, share=1.0):
    """Full-resolution track of candidate c; the plans of the seams, with rates and checks
    (``share``: the platform's share of the seam's translation, strategy ``optimal``)."""
    res = evaluate(robot, kin, dyn, seams, platform_of, candidates[c:c + 1], JUMP_RAD, full=True)
    feasible, S, tau, legs, branches, failure, tracks = res
    if not feasible[0]:
        return None, failure[0]
    plans = []
    for s_i, seam in enumerate(seams):
        idx, P, phi, theta = tracks[s_i]
        phi = phi[0, :, legs[0]]
        theta = theta[0, branches[0, s_i]]
        P = P[0]
        plans.append(_rates_and_check(robot, kin, seam, P, phi, theta, strategy, share))
    for p in plans:
        p.report.update(_report(robot, kin, p, strategy, float(S[0]), float(tau[0]),
                                int(legs[0]), branches[0].tolist()))
    return plans, None


def _rates_and_check(robot, kin, seam, P, phi, theta, strategy, share=1.0):
    t = seam.t
    n = len(t)
    dx, ddx, du = _rates(seam)
    if strategy == "parked" or share == 0.0:
        dp, ddp = np.zeros((n, 3)), np.zeros((n, 3))
        dphi, ddphi = np.zeros((n, 3)), np.zeros((n, 3))
    else:
        dp, ddp = share * dx, share * ddx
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
    roll = torch_roll(kin, robot, plan.q)
    return {
        "torch_roll_deg": {"travel": float(np.degrees(np.abs(roll).sum())),
                           "net": float(np.degrees(roll.sum())),
                           "rule": "rotation of the tool frame about the torch axis between "
                                   "samples, atan2(y_k+1 . z_k, y_k+1 . y_k), summed"},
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


def torch_roll(kin, robot, q):
    """(n - 1,) rad: the tool frame's rotation about the torch axis (its x axis) from each
    sample to the next, atan2(y_k+1 . z_k, y_k+1 . y_k), for joints q (n, 8) (forward
    kinematics). The torch's roll twists the cable package; it is not part of the 5-D task."""
    _, T, _ = kin.fk(q[:, :3], q[:, 3:], robot.parallel.mode)
    y, z = T[:, :3, 1], T[:, :3, 2]
    return np.arctan2(np.sum(y[1:] * z[:-1], axis=1), np.sum(y[1:] * y[:-1], axis=1))


# --- the strategies ---------------------------------------------------------------------------

def plan_parked(robot, kin, dyn, seams, platform=None, keep=1):
    """One platform position for all ``seams`` (a list of :class:`Seam`); each seam gets its
    own arm start branch (the arm moves freely between seams). ``platform`` (3,) m fixes the
    position instead of searching. Returns the list of :class:`Plan` (one per seam); with
    ``keep`` > 1, a list of up to ``keep`` such lists, the objective's best first."""
    def platform_of(seam, idx, cand):
        return np.repeat(cand[:, None, :], len(idx), axis=1)

    base = np.array([0.0, 0.0, robot.serial.L0])
    if platform is not None:
        cands = np.asarray(platform, dtype=float).reshape(1, 3)
        chosen = 0
    else:
        reach = REACH_FRACTION * (robot.serial.L1 + robot.serial.L2)
        wrists = np.concatenate([s.point[subsample(len(s.t))] - robot.serial.L3 * s.axis[subsample(len(s.t))]
                                 for s in seams])
        if (wrists.max(0) - wrists.min(0)).max() > 2.0 * reach:     # before the grid is built
            span = float(np.linalg.norm(wrists.max(0) - wrists.min(0)))
            raise PlanError(f"parked: no single platform position reaches the whole seam (its "
                            f"wrist points span {span:.3f} m, the arm reaches {reach:.3f} m "
                            "around its shoulder); use --strategy moving")
        lo, hi = wrists.min(0) - reach - base, wrists.max(0) + reach - base
        cands = grid(lo, hi, GRID_M)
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
        cands, res, chosen = search(robot, kin, dyn, seams, platform_of, cands, GRID_M)
        if chosen is None:
            raise _refusal(seams, res[5], "parked", "; use --strategy moving if the seam is "
                           "too long for one position",
                           recheck=(robot, kin, dyn, platform_of, cands))
        order = ranked(res)
    else:
        order = [0]
    failures, found = [], []
    for c in order[:max(8, 2 * keep)]:
        plans, failure = _finish(robot, kin, dyn, seams, platform_of, c, cands, "parked")
        if plans is not None:
            if keep == 1:
                return plans
            found.append(plans)
            if len(found) == keep:
                break
            continue
        failures.append(failure)
    if found:
        return found
    raise _refusal(seams, failures, "parked")


def plan_moving(robot, kin, dyn, seam):
    """Plan ``seam`` with the platform following the tool point, p(t) = x(t) - d: the tool
    point stays at d - (0, 0, L0) in the arm's base frame; the offset d (3,) m is searched by
    the objective (module docstring). Returns the :class:`Plan`."""
    def platform_of(s, idx, cand):
        return s.point[idx][None, :, :] - cand[:, None, :]

    base = np.array([0.0, 0.0, robot.serial.L0])
    reach = REACH_FRACTION * (robot.serial.L1 + robot.serial.L2)
    idx = subsample(len(seam.t))
    # d = x - p: the tool point relative to the platform; rel = d - base in the arm frame
    rel = grid([-reach - robot.serial.L3] * 3, [reach + robot.serial.L3] * 3, GRID_M)
    w = rel[:, None, :] - robot.serial.L3 * seam.axis[idx][None]
    dist = np.linalg.norm(w, axis=2)
    ok = (dist <= reach).all(1) & (dist >= abs(robot.serial.L1 - robot.serial.L2)).all(1)
    cands = rel[ok] + base
    if not len(cands):
        raise PlanError(f"moving: {seam.name}: the tool axis turns too far for any fixed tool "
                        "point in the arm's frame")
    cands, res, chosen = search(robot, kin, dyn, [seam], platform_of, cands, GRID_M)
    if chosen is None:
        raise _refusal([seam], res[5], "moving", recheck=(robot, kin, dyn, platform_of, cands))
    failures = []
    for c in ranked(res)[:8]:
        plans, failure = _finish(robot, kin, dyn, [seam], platform_of, c, cands, "moving")
        if plans is not None:
            return plans[0]
        failures.append(failure)
    raise _refusal([seam], failures, "moving")


#: strategy ``optimal``: the platform's shares of the seam's translation searched
PLATFORM_SHARES = tuple(i / 10 for i in range(11))
#: then the shares this far either side of the best one
SHARE_REFINE = 0.05
#: the feasible candidates per share whose energy is computed (best margin score first)
ENERGY_CANDIDATES = 3
#: objective weight of the torch roll travel, J per rad: a full turn of the torch about its axis
#: (which twists the cable package) weighs as much as 63 J of drive energy
ROLL_J_PER_RAD = 10.0
#: the margin score S a plan of strategy ``optimal`` must keep (the same S as ``parked``)
S_FLOOR = 0.1


def _consumed(robot, plan_):
    """Mechanical consumed energy (hybrid8 id's E_consumed, J) and the drive model's (default
    drives, brakes on; :mod:`hybrid8.app.drives`) of a plan."""
    from .drives import DEFAULTS, consumed, drives_from_table, electrical_power
    from .trajectory import inverse_dynamics_along
    r = inverse_dynamics_along(robot, plan_.t, plan_.q, plan_.dq, plan_.ddq)
    drives = drives_from_table(None, DEFAULTS, "drive")
    return float(r["E_consumed"][-1]), consumed(r["t"], electrical_power(r["tau"], r["dq"], drives))


def plan_optimal(robot, kin, dyn, seam, shares=PLATFORM_SHARES):
    """Plan ``seam`` resolving the 3 redundant degrees of freedom by an objective over the
    platform path p(t) = c + w (x(t) - x(0)): the platform carries the share w of the seam's
    translation (w = 0: parked, w = 1: ``moving``'s constant offset), the arm the rest; w over
    ``shares``, then :data:`SHARE_REFINE` either side of the best. For each w the start c is
    searched as in ``parked`` (feasibility, margin score S, static torque);
    the best :data:`ENERGY_CANDIDATES` feasible ones with S >= :data:`S_FLOOR` are planned in
    full and scored by J = E_drive + ROLL_J_PER_RAD x torch roll travel (E_drive the drive
    model's consumed energy with the default drives, J). The smallest J wins. Returns the
    :class:`Plan`; its report holds every term of every candidate."""
    base = np.array([0.0, 0.0, robot.serial.L0])
    reach = REACH_FRACTION * (robot.serial.L1 + robot.serial.L2)
    idx = subsample(len(seam.t))
    wrists = seam.point[idx] - robot.serial.L3 * seam.axis[idx]
    tried, best = [], None

    def try_share(w):
        nonlocal best

        def platform_of(s, ix, cand, w=w):
            return cand[:, None, :] + w * (s.point[ix] - s.point[0])[None]

        moved = wrists - w * (seam.point[idx] - seam.point[0])
        lo, hi = moved.min(0) - reach - base, moved.max(0) + reach - base
        if (hi - lo).max() > 4 * reach + 2.0:
            return
        cands = grid(lo, hi, GRID_M)
        dist = np.linalg.norm(moved[None] - (cands[:, None] + base), axis=2)
        ok = (dist <= reach).all(1) & (dist >= abs(robot.serial.L1 - robot.serial.L2)).all(1)
        if not ok.any():
            return
        cands, res, chosen = search(robot, kin, dyn, [seam], platform_of, cands[ok], GRID_M)
        if chosen is None:
            return
        done = 0
        for c in ranked(res):
            if done == ENERGY_CANDIDATES or res[1][c] < S_FLOOR:
                break
            plans, failure = _finish(robot, kin, dyn, [seam], platform_of, c, cands, "optimal", w)
            if plans is None:
                continue
            done += 1
            p_ = plans[0]
            e_mech, e_drive = _consumed(robot, p_)
            roll = float(np.abs(torch_roll(kin, robot, p_.q)).sum())
            J = e_drive + ROLL_J_PER_RAD * roll
            tried.append({"share": w, "start_m": cands[c].tolist(), "S": float(res[1][c]),
                          "max_joint_step_rad": float(np.abs(np.diff(p_.q, axis=0)).max()),
                          "E_mechanical_J": e_mech, "E_drive_J": e_drive,
                          "torch_roll_travel_rad": roll, "J": J})
            if best is None or J < best[0]:
                best = (J, p_, tried[-1])

    for w in shares:
        try_share(w)
    if best is not None:
        for w in (best[2]["share"] - SHARE_REFINE, best[2]["share"] + SHARE_REFINE):
            if 0.0 <= w <= 1.0 and all(abs(w - c["share"]) > 1e-12 for c in tried):
                try_share(round(w, 12))
    if best is None:
        raise PlanError(f"optimal: {seam.name}: no platform share w in "
                        f"{', '.join(f'{w:g}' for w in shares)} gives a feasible plan with margin "
                        f"score S >= {S_FLOOR:g}")
    _, chosen_plan, terms = best
    chosen_plan.report["objective"] = {
        "S": terms["S"], "static_arm_torque_rms_Nm": chosen_plan.report["objective"]["static_arm_torque_rms_Nm"],
        "share": terms["share"], "E_mechanical_J": terms["E_mechanical_J"],
        "E_drive_J": terms["E_drive_J"], "torch_roll_travel_rad": terms["torch_roll_travel_rad"],
        "J": terms["J"], "candidates": tried,
        "rule": "p(t) = c + w (x(t) - x(0)); per w, c by parked's rule (feasible, S, static "
                f"torque); feasible plans with S >= {S_FLOOR:g} scored by J = E_drive (default "
                f"drives, brakes on, J) + {ROLL_J_PER_RAD:g} J/rad x torch roll travel; "
                "smallest J"}
    return chosen_plan


def plan(robot, seam, strategy="parked", kin=None, dyn=None) -> Plan:
    """Plan one seam with ``strategy`` ("parked", "moving" or "optimal"); modules default to
    the robot's."""
    from .model import kinematics_of, dynamics_of
    kin = kin or kinematics_of(robot)
    dyn = dyn or dynamics_of(robot)
    if strategy == "parked":
        return plan_parked(robot, kin, dyn, [seam])[0]
    if strategy == "moving":
        return plan_moving(robot, kin, dyn, seam)
    if strategy == "optimal":
        return plan_optimal(robot, kin, dyn, seam)
    raise PlanError(f"--strategy: {strategy!r} is not parked, moving or optimal")
